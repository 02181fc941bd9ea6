"""The article's experiments: data (scenarios, published values) plus thin runners."""

from __future__ import annotations

import tomllib
from importlib import resources


def article_values() -> dict:
    """Published values of the article's tables (``experiments/article_values.toml``)."""
    return tomllib.loads((resources.files("etsmc") / "experiments" / "article_values.toml")
                         .read_text())


EXPERIMENTS = ("exp1", "exp2")
"""Experiments implemented so far, in the order ``etsmc reproduce`` runs them."""
