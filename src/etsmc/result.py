"""Simulation results and their on-disk form (NPZ arrays + JSON sidecar).

A :class:`Result` holds, per logged instant ``t_k = k dt`` (``k = 0 .. n-1``; time is the first
axis of every array): the pose, the reference pose, the error ``E``, the command ``V`` applied over
``[t_k, t_k + dt)``, the controller's sliding variable ``s``, the disturbance ``d(t_k)``, its
estimate ``d_hat``, the observer gains ``r`` and whether a new sample was sent (``event``).
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ARRAYS = {
    "t": "time, s; shape (n,)",
    "q": "pose [x, y, theta] (m, m, rad); shape (n, 3)",
    "q_ref": "reference pose [x_r, y_r, theta_r]; shape (n, 3)",
    "E": "posture error [E_x, E_y, E_theta] of (2.2); shape (n, 3)",
    "V": "command [v, omega] (m/s, rad/s) held over [t_k, t_k + dt); shape (n, 2)",
    "s": "controller's sliding variable; shape (n, 2)",
    "d": "disturbance [d_1, d_2] of (2.4); shape (n, 2)",
    "d_hat": "disturbance estimate; shape (n, 2)",
    "r": "observer switching gains r(t) of (3.23) (nan if the observer has none); shape (n, 2)",
    "event": "True where a new sample was sent; shape (n,)",
    "lost": "True where the sent sample was lost by the channel; shape (n,)",
}

STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"
STATUS_SINGULAR = "singular"


@dataclass
class Result:
    """Arrays of one run (see :data:`ARRAYS`) plus its status and configuration."""

    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    E: np.ndarray
    V: np.ndarray
    s: np.ndarray
    d: np.ndarray
    d_hat: np.ndarray
    r: np.ndarray
    event: np.ndarray
    lost: np.ndarray
    dt: float
    status: str = STATUS_OK
    message: str = ""
    config: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == STATUS_OK

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in ARRAYS}

    def save(self, directory: str | Path, stem: str = "result") -> tuple[Path, Path]:
        """Write ``stem.npz`` and ``stem.json`` atomically into ``directory``."""
        from etsmc import __version__

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        npz = directory / f"{stem}.npz"
        with atomic_path(npz) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **self.arrays())
        meta = {"etsmc_version": __version__, "status": self.status, "message": self.message,
                "dt": self.dt, "steps": len(self.t), "arrays": ARRAYS, "config": self.config}
        sidecar = directory / f"{stem}.json"
        write_text_atomic(sidecar, json.dumps(meta, indent=2, default=_json_default) + "\n")
        return npz, sidecar

    @classmethod
    def load(cls, directory: str | Path, stem: str = "result") -> Result:
        directory = Path(directory)
        meta = json.loads((directory / f"{stem}.json").read_text())
        with np.load(directory / f"{stem}.npz") as data:
            arrays = {name: data[name] for name in ARRAYS if name in data}
        return cls(**arrays, dt=meta["dt"], status=meta["status"], message=meta["message"],
                   config=meta["config"])


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    raise TypeError(f"cannot serialise {type(obj).__name__}")


class atomic_path:
    """Context manager yielding a temporary path next to ``target``, moved onto it on success."""

    def __init__(self, target: Path):
        self.target = Path(target)

    def __enter__(self) -> Path:
        self.target.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(dir=self.target.parent, prefix=f".{self.target.name}.",
                                    suffix=".tmp")
        os.close(fd)
        self.tmp = Path(name)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            os.replace(self.tmp, self.target)
        else:
            self.tmp.unlink(missing_ok=True)
        return False


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` so that readers see either the old or the new file, never half."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
