"""Fitted references kept by their section's data (issue 21): two records of the same data share
one fit, bit-identical to a fit of their own, read-only; a changed section or file fits anew."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from pydantic import TypeAdapter

from etsmc.references import (
    CsvReference,
    PolylineReference,
    ReferenceWarning,
    WaypointsReference,
    polyline,
    recorded,
    waypoints,
)
from etsmc.references.base import FITS_KEPT, data_key

COURSES = {
    "waypoints_times": {"kind": "waypoints", "points": [[0, 0], [2, 1], [4, 0], [6, 1], [8, 0],
                                                         [10, 1]],
                        "times": [0, 2, 4, 6, 8, 10]},
    "waypoints_speed_closed": {"kind": "waypoints", "points": [[0, 0], [3, 0], [5, 1.5], [4, 4],
                                                               [1, 4], [-1, 2]],
                               "speed": 0.5, "closed": True, "hull_tolerance": 0.1},
    "polyline": {"kind": "polyline", "points": [[0, 0], [4, 0], [4, 3], [0, 3]], "speed": 0.5,
                 "radius": 0.5, "transition": 0.3, "closed": True},
}
# The test courses bulge outside their points' hull: the warning is tested on its own below.
pytestmark = pytest.mark.filterwarnings("ignore::etsmc.references.ReferenceWarning")

KINDS = {"waypoints": (WaypointsReference, waypoints._FITS),
         "polyline": (PolylineReference, polyline._PATHS),
         "csv": (CsvReference, recorded._FITS)}


def _build(table: dict, base_dir=None):
    """A ``[reference]`` table validated as :mod:`etsmc.config` does (JSON mode, by ``kind``)."""
    cls = KINDS[table["kind"]][0]
    context = {"base_dir": str(base_dir)} if base_dir else None
    return TypeAdapter(cls).validate_json(json.dumps(table), context=context)


def _fresh(ref):
    """The fit of ``ref`` computed anew, past the cache."""
    if isinstance(ref, CsvReference):
        return CsvReference._fit((ref, recorded._read_bytes(recorded.Path(ref.file))))[1]
    if isinstance(ref, WaypointsReference):
        return ref._fit()[1]
    return ref._build()


def _arrays(path) -> list[np.ndarray]:
    if isinstance(path, polyline.PolylinePath):
        return [path.s0, path.kinds, path.start]
    return [path.spline.t, path.spline.c, path.table_t, path.table_theta]


def _recording(tmp_path, shift: float = 0.0):
    t = np.linspace(0.0, 10.0, 201)
    rows = [f"{a:.6f},{2 * math.cos(0.3 * a) + shift:.6f},{2 * math.sin(0.3 * a):.6f}"
            for a in t]
    (tmp_path / "path.csv").write_text("t,x,y\n" + "\n".join(rows) + "\n")
    return {"kind": "csv", "file": "path.csv"}


@pytest.fixture
def tables(tmp_path):
    return {**COURSES, "csv": _recording(tmp_path)}


@pytest.mark.parametrize("name", [*COURSES, "csv"])
def test_same_data_fits_once_bit_identical_to_its_own_fit(name, tables, tmp_path):
    """Two records of one section share the path object (fitted once: one miss, then a hit), and
    it is the very same numbers, bit for bit, as a fit computed past the cache."""
    table = tables[name]
    cache = KINDS[table["kind"]][1]
    cache.cache_clear()
    a, b = _build(table, tmp_path), _build(table, tmp_path)
    assert a is not b and a.path is b.path
    info = cache.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    fresh = _fresh(a)
    assert fresh is not a.path
    for mine, theirs in zip(_arrays(a.path), _arrays(fresh), strict=True):
        assert mine.dtype == theirs.dtype and mine.tobytes() == theirs.tobytes()
    t = np.linspace(0.0, 9.5, 1901)
    assert a.sample(t).tobytes() == fresh.sample(t).tobytes()
    assert a.path.row(3.3) == fresh.row(3.3)


@pytest.mark.parametrize("name", [*COURSES, "csv"])
def test_a_shared_fit_cannot_be_written_into(name, tables, tmp_path):
    ref = _build(tables[name], tmp_path)
    arrays = _arrays(ref.path)
    if isinstance(ref, WaypointsReference):
        arrays.append(ref.waypoint_times)
    if isinstance(ref, CsvReference):
        arrays += [ref.recording.data, ref.recording.lines]
    for a in arrays:
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1
    before = ref.sample(np.array([0.0, 1.0]))
    before[:] = 0.0  # what sample() returns is the caller's own
    assert not np.array_equal(ref.sample(np.array([0.0, 1.0])), before)


def test_another_section_fits_anew():
    """A key is the section's whole data: one changed value, or -0.0 for 0.0, is another fit."""
    table = COURSES["waypoints_times"]
    a = _build(table)
    moved = {**table, "points": [[0, 0], [2, 1.5], *table["points"][2:]]}
    assert _build(moved).path is not a.path
    signed = {**table, "points": [[-0.0, 0], *table["points"][1:]]}
    assert data_key(_build(signed)) != data_key(a)
    assert _build(signed).path is not a.path
    assert waypoints._FITS.cache_info().maxsize == FITS_KEPT


def test_a_changed_recording_is_fitted_again(tmp_path):
    """The file's contents are part of the key: the same section over a rewritten file is a
    new fit, not the old file's."""
    table = _recording(tmp_path)
    a = _build(table, tmp_path)
    _recording(tmp_path, shift=0.5)
    b = _build(table, tmp_path)
    assert b.path is not a.path
    assert b.sample(np.array([0.0, 1.0]))[0, 0] == pytest.approx(a.sample(
        np.array([0.0, 1.0]))[0, 0] + 0.5, abs=1e-3)


def test_a_cached_course_still_warns():
    """The hull warning of a course is said by every record of it, the cached ones too."""
    table = {"kind": "waypoints", "points": [[0, 0], [1, 0], [1.05, 1], [2, 1]],
             "times": [0, 1, 1.1, 4], "degree": 3}
    said = []
    for _ in range(2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            _build(table)
        said.append([str(w.message) for w in caught if w.category is ReferenceWarning])
    assert said[0] and said[1] == said[0]


def test_a_refused_course_is_refused_every_time():
    """A failure is not kept: the same bad section is refused again with its message."""
    table = {"kind": "waypoints", "points": [[0, 0], [1, 0], [0, 0.001], [1, 0.002]],
             "speed": 1.0, "degree": 3}
    messages = []
    for _ in range(2):
        with pytest.raises(ValueError) as err:
            _build(table)
        messages.append(str(err.value).splitlines()[0])
    assert messages[0] == messages[1]


def test_two_scenarios_of_one_reference_fit_it_once():
    """What the benchmark and a Monte Carlo batch do: the same scenario text validated twice
    (two entries, or a batch's worker) fits its reference once."""
    from etsmc.config import load_scenario

    waypoints._FITS.cache_clear()
    a, b = load_scenario("waypoints"), load_scenario("waypoints")
    assert a.reference is not b.reference and a.reference.path is b.reference.path
    assert waypoints._FITS.cache_info().misses == 1
