"""Simulation results and their on-disk form (NPZ arrays + JSON sidecar), and the one way
etsmc writes its output files.

A :class:`Result` holds, per logged instant ``t_k = k dt`` (``k = 0 .. n-1``; time is the first
axis of every array): the pose, the reference pose, the error ``E``, the command ``V`` applied over
``[t_k, t_k + dt)``, the controller's sliding variable ``s``, the disturbance ``d(t_k)``, its
estimate ``d_hat``, the observer gains ``r`` and whether a new sample was sent (``event``).

A result folder is input too: :func:`load_result` (and :meth:`Result.load`, which calls it)
validates both files before anything reads them (:data:`RESULT_FORMAT`, :data:`SIDECAR_KEYS`,
:data:`SHAPES`) and refuses a defect in one line naming the file and the array or key
(:class:`ResultError`); ``etsmc export``, ``etsmc animate`` and the output index read runs only
through it.

Output files: every JSON file is standard JSON (:func:`dumps_json`: ``NaN`` and infinities become
``null``, NumPy values become plain numbers and lists), and every file is written atomically
(:class:`atomic_path`) with the permissions a plain ``open`` would give it
(``0o666 & ~umask``).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ARRAYS = {
    "t": "time, s; shape (n,)",
    "q": "pose [x, y, theta] (m, m, rad); shape (n, 3)",
    "q_ref": "reference pose [x_r, y_r, theta_r]; shape (n, 3)",
    "E": "posture error [E_x, E_y, E_theta] of (2.2) of the true pose; shape (n, 3)",
    "E_meas": "posture error of the measured pose, as the controller saw it; shape (n, 3)",
    "V": "command [v, omega] (m/s, rad/s) held over [t_k, t_k + dt); shape (n, 2)",
    "V_applied": "command the actuator applied (limits, faults); shape (n, 2)",
    "s": "controller's sliding variable; shape (n, 2)",
    "d": "disturbance [d_1, d_2] of (2.4); shape (n, 2)",
    "d_hat": "disturbance estimate; shape (n, 2)",
    "r": "observer switching gains r(t) of (3.23) (nan if the observer has none); shape (n, 2)",
    "event": "True where a new sample was sent; shape (n,)",
    "lost": "True where the sent sample was lost by the channel; shape (n,)",
}

COLUMNS: dict[str, tuple[tuple[str, str], ...]] = {
    "t": (("t", "s"),),
    "q": (("x", "m"), ("y", "m"), ("theta", "rad")),
    "q_ref": (("x_ref", "m"), ("y_ref", "m"), ("theta_ref", "rad")),
    "E": (("E_x", "m"), ("E_y", "m"), ("E_theta", "rad")),
    "E_meas": (("E_x_meas", "m"), ("E_y_meas", "m"), ("E_theta_meas", "rad")),
    "V": (("v", "m/s"), ("omega", "rad/s")),
    "V_applied": (("v_applied", "m/s"), ("omega_applied", "rad/s")),
    "s": (("s_1", "m"), ("s_2", "rad")),
    "d": (("d_1", "m/s"), ("d_2", "rad/s")),
    "d_hat": (("d_hat_1", "m/s"), ("d_hat_2", "rad/s")),
    "r": (("r_1", "m/s"), ("r_2", "rad/s")),
    "event": (("event", ""),),
    "lost": (("lost", ""),),
}
"""Table columns of each array of :data:`ARRAYS`: ``(name, unit)`` per column (``""``: no
unit). An array not listed here becomes ``name_0, name_1, ...`` without unit."""

SHAPES: dict[str, tuple[int, ...]] = {
    "t": (), "q": (3,), "q_ref": (3,), "E": (3,), "E_meas": (3,), "V": (2,), "V_applied": (2,),
    "s": (2,), "d": (2,), "d_hat": (2,), "r": (2,), "event": (), "lost": (),
}
"""Shape of each array of :data:`ARRAYS` after its first axis (time, ``n`` rows)."""
BOOLEAN = ("event", "lost")
"""The arrays of booleans; every other array holds real numbers."""
OPTIONAL = ("E_meas", "V_applied")
"""Arrays a saved run may lack (written before they were logged): ``E`` and ``V`` stand for
them, as in :class:`Result`."""
RESULT_FORMAT = "etsmc.result/1"
"""The ``format`` key of a run's JSON sidecar. A sidecar without it was written before the key
existed, in this same layout, and is read as this format; one with another value is refused."""
SIDECAR_KEYS = ("dt", "status", "message", "steps", "config")
"""Keys every JSON sidecar holds (besides ``format``, ``etsmc_version``, ``diagnostics``,
``arrays``)."""

STATUS_OK = "ok"
STATUS_DIVERGED = "diverged"
STATUS_SINGULAR = "singular"
STATUS_DEGRADED = "degraded"
"""The run reached its end but its observer or its tracking visibly broke down (the result is
complete, its numbers are not to be trusted as a success)."""
STATUSES = (STATUS_OK, STATUS_DIVERGED, STATUS_SINGULAR, STATUS_DEGRADED)


class ResultError(ValueError):
    """A result folder that cannot be read as a run: one line naming the file and the array or
    key (``run1/result.npz: array 'q' must be numbers of shape (501, 3), got shape (501, 2)``)."""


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
    diagnostics: dict = field(default_factory=dict)
    """What the theory checks found before the run (``"violated"``: the warnings of
    :func:`etsmc.checks.guard`) and after it (``"run"``: :func:`etsmc.checks.diagnose`)."""
    E_meas: np.ndarray | None = None
    """The measured error; ``None`` means the same as ``E`` (an ideal sensor)."""
    V_applied: np.ndarray | None = None
    """The applied command; ``None`` means the same as ``V`` (an ideal actuator)."""

    def __post_init__(self):
        if self.E_meas is None:
            self.E_meas = self.E
        if self.V_applied is None:
            self.V_applied = self.V

    @property
    def ok(self) -> bool:
        """True only for a run that finished and did not degrade (status ``"ok"``)."""
        return self.status == STATUS_OK

    @property
    def finished(self) -> bool:
        """True for a run that reached its end: status ``"ok"`` or ``"degraded"``."""
        return self.status in (STATUS_OK, STATUS_DEGRADED)

    def event_times(self) -> np.ndarray:
        """Times of the samples sent to the actuator, s (the sample at ``t = 0`` included)."""
        return self.t[np.asarray(self.event, dtype=bool)]

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: getattr(self, name) for name in ARRAYS}

    def save(self, directory: str | Path, stem: str = "result",
             events: bool = False) -> tuple[Path, Path]:
        """Write ``stem.npz`` and ``stem.json`` atomically into ``directory``.

        With ``events=True`` also write ``stem_events.csv`` (:func:`write_events_csv`: one row
        per transmission with its time, the interval since the previous one and whether it was
        lost), the per-event data that do not belong in ``metrics.json``.
        """
        from etsmc import __version__

        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        npz = directory / f"{stem}.npz"
        with atomic_path(npz) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **self.arrays())
        meta = {"format": RESULT_FORMAT, "etsmc_version": __version__, "status": self.status,
                "message": self.message,
                "dt": self.dt, "steps": len(self.t), "diagnostics": self.diagnostics,
                "arrays": ARRAYS, "config": self.config}
        sidecar = directory / f"{stem}.json"
        write_json_atomic(sidecar, meta)
        if events:
            write_events_csv(self, directory / f"{stem}_events.csv")
        return npz, sidecar

    def columns(self) -> list[tuple[str, str, np.ndarray]]:
        """``(name, unit, values)`` of every table column (:data:`COLUMNS`), time first."""
        out = []
        for key in ARRAYS:
            arr = np.asarray(getattr(self, key, np.zeros(0)))
            if arr.shape[:1] != (len(self.t),):
                continue  # an array a run did not log (an empty "lost", say)
            cols = arr.reshape(len(self.t), -1)
            names = COLUMNS.get(key) or tuple((f"{key}_{i}", "") for i in range(cols.shape[1]))
            if len(names) != cols.shape[1]:
                names = tuple((f"{key}_{i}", "") for i in range(cols.shape[1]))
            out += [(name, unit, cols[:, i]) for i, (name, unit) in enumerate(names)]
        return out

    def to_dataframe(self, units_in_names: bool = True):
        """The run as a :class:`pandas.DataFrame`, one row per logged instant.

        Column names carry their unit (``"E_x [m]"``, ``"omega [rad/s]"``; without a unit:
        ``"event"``) unless ``units_in_names=False``; ``df.attrs`` holds ``units`` (column ->
        unit), ``dt``, ``status``, ``message`` and ``etsmc_version``. Needs pandas
        (``pip install 'etsmc[tables]'``).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_dataframe needs pandas: pip install 'etsmc[tables]'") \
                from None
        from etsmc import __version__

        data, units = {}, {}
        for name, unit, values in self.columns():
            col = f"{name} [{unit}]" if unit and units_in_names else name
            data[col] = values
            units[col] = unit
        df = pd.DataFrame(data)
        df.attrs.update({"units": units, "dt": self.dt, "status": self.status,
                         "message": self.message, "etsmc_version": __version__})
        return df

    @classmethod
    def load(cls, directory: str | Path, stem: str = "result") -> Result:
        """Read ``stem.npz`` and ``stem.json``, validated (:func:`load_result`)."""
        return load_result(directory, stem)


def check_arrays(arrays: dict, dt: float, name: str, key: str = "{}") -> dict[str, np.ndarray]:
    """The arrays of one run checked against :data:`SHAPES` and :data:`BOOLEAN`: every array of
    :data:`ARRAYS` present (but :data:`OPTIONAL` ones), ``n`` rows each (``n >= 1``, the length of
    ``t``), real numbers (``float64``) or booleans, ``t`` finite and increasing by ``dt``. Other
    values may be non-finite: a diverged run logs its last, non-finite instant, and ``r`` is NaN
    for an observer without gains.

    Raises :class:`ResultError` ``name: KEY must be ..., got ...`` (``key`` formats the array's
    name: ``"array {!r}"`` for a file). Returns the arrays as ``float64`` / ``bool`` arrays.
    """
    from etsmc import arguments

    missing = [a for a in ARRAYS if a not in arrays and a not in OPTIONAL]
    if missing:
        raise ResultError(f"{name}: {key.format(missing[0])} missing (a run holds "
                          f"{', '.join(a for a in ARRAYS if a not in OPTIONAL)})")
    out: dict[str, np.ndarray] = {}
    try:
        t = arguments.array(arrays["t"], name, (None,), key=key.format("t"), finite=True)
        n = len(t)
        if n == 0:
            arguments.fail(name, "at least one instant", "none", key=key.format("t"),
                           shown="0 rows")
        gaps = np.diff(t)
        if gaps.size and not np.all(np.abs(gaps - dt) <= 1e-6 * dt):
            i = int(np.argmax(np.abs(gaps - dt) > 1e-6 * dt))
            arguments.fail(name, f"increasing by dt = {dt:g} s", None, key=key.format("t"),
                           shown=f"t[{i + 1}] - t[{i}] = {gaps[i]:g} s")
        out["t"] = t
        for a in ARRAYS:
            if a == "t" or a not in arrays:
                continue
            out[a] = arguments.array(arrays[a], name, (n, *SHAPES[a]), key=key.format(a),
                                     kind="bool" if a in BOOLEAN else "real")
    except arguments.ArgumentError as exc:
        raise ResultError(str(exc)) from None
    return out


def load_result(directory: str | Path, stem: str = "result") -> Result:
    """The run saved as ``stem.npz`` + ``stem.json`` in ``directory``, validated before use.

    The sidecar: a JSON object (``null`` for non-finite values, or the ``NaN`` tokens older
    versions wrote) of format :data:`RESULT_FORMAT` with every key of :data:`SIDECAR_KEYS`: ``dt``
    a finite number > 0 (s), ``status`` one of :data:`STATUSES`, ``message`` a string, ``steps``
    the number of logged instants, ``config`` and ``diagnostics`` objects. The archive: a readable
    NPZ file (no pickled objects) whose arrays pass :func:`check_arrays` with ``steps`` rows.

    Raises :class:`ResultError`, one line naming the file and the array or key.
    """
    base = Path(directory) / stem
    meta = _sidecar(base.with_name(f"{stem}.json"))
    npz = base.with_name(f"{stem}.npz")
    arrays = check_arrays(_npz(npz), meta["dt"], str(npz), "array {!r}")
    if len(arrays["t"]) != meta["steps"]:
        raise ResultError(f"{base.with_name(stem + '.json')}: key 'steps' = {meta['steps']} "
                          f"disagrees with {npz} (array 't' has {len(arrays['t'])} rows)")
    return Result(**arrays, dt=meta["dt"], status=meta["status"], message=meta["message"],
                  config=meta["config"], diagnostics=meta["diagnostics"])


def _read(path: Path, what: str) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ResultError(f"{path}: no such file (a saved run is STEM.npz with STEM.json "
                          "beside it: 'etsmc run SCENARIO --out DIR' writes one)") from None
    except IsADirectoryError:
        raise ResultError(f"{path}: a directory, not {what}") from None
    except OSError as exc:
        raise ResultError(f"{path}: cannot read ({exc.strerror or exc})") from None


def _sidecar(path: Path) -> dict:
    """The checked keys of a run's JSON sidecar (:func:`load_result`)."""
    from etsmc import arguments

    raw = _read(path, "a JSON file")
    try:
        meta = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ResultError(f"{path}: not UTF-8 text (byte {raw[exc.start]:#04x} at offset "
                          f"{exc.start}): not a result sidecar") from None
    except json.JSONDecodeError as exc:
        raise ResultError(f"{path}: not valid JSON ({exc.msg}: line {exc.lineno}, column "
                          f"{exc.colno}; truncated or corrupted?)") from None
    if not isinstance(meta, dict):
        kind = {list: "an array", str: "a string", type(None): "null", bool: "a boolean"}.get(
            type(meta), "a number")
        raise ResultError(f"{path}: expected a JSON object (a result sidecar), got {kind}")
    fmt = meta.get("format", RESULT_FORMAT)
    if fmt != RESULT_FORMAT:
        raise ResultError(f"{path}: key 'format' = {arguments.show(fmt, plain=True)} is not the "
                          f"format this etsmc reads ({RESULT_FORMAT!r}; the file says etsmc "
                          f"{arguments.show(meta.get('etsmc_version'), plain=True)} wrote it)")
    missing = [k for k in SIDECAR_KEYS if k not in meta]
    if missing:
        raise ResultError(f"{path}: key {missing[0]!r} missing (a result sidecar holds "
                          f"{', '.join(SIDECAR_KEYS)})")
    name = str(path)
    try:
        out = {"dt": arguments.number(meta["dt"], name, key="key 'dt'", gt=0.0, unit="s"),
               "steps": arguments.integer(meta["steps"], name, key="key 'steps'", ge=1,
                                          le=None),
               "status": arguments.choice(meta["status"], name, STATUSES, key="key 'status'")}
        for k, kind, default in (("message", str, None), ("config", dict, None),
                                 ("diagnostics", dict, {})):
            value = meta.get(k, default)
            if not isinstance(value, kind):
                arguments.fail(name, "a string" if kind is str else "an object", value,
                               key=f"key {k!r}")
            out[k] = value
    except arguments.ArgumentError as exc:
        raise ResultError(str(exc)) from None
    return out


def _npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of :data:`ARRAYS` in the NPZ archive ``path``, read without pickles."""
    if not path.is_file():
        _read(path, "an NPZ archive")  # the one-line error of a missing file or a folder
    if path.stat().st_size == 0:
        raise ResultError(f"{path}: empty file, not an NPZ archive")
    bad = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, KeyError)
    try:
        data = np.load(path, allow_pickle=False)
    except bad as exc:
        raise ResultError(f"{path}: not a readable NPZ archive ({_reason(exc)})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise ResultError(f"{path}: a single NumPy array, not an NPZ archive of a run's arrays")
    arrays = {}
    with data:
        for name in ARRAYS:
            if name not in data.files:
                continue
            try:
                arrays[name] = data[name]
            except bad as exc:
                raise ResultError(f"{path}: array {name!r} unreadable ({_reason(exc)})") from None
    return arrays


def _reason(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if "allow_pickle" in text:
        return "it holds pickled Python objects, which etsmc never writes and does not load"
    return f"truncated or corrupted: {text}"


def jsonable(obj):
    """``obj`` made of plain JSON values: non-finite floats become ``None``, NumPy scalars and
    arrays plain numbers and (nested) lists, tuples lists, paths strings, dict keys strings."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps_json(obj, indent: int | None = 2) -> str:
    """Standard JSON text of ``obj`` (see :func:`jsonable`): never ``NaN`` or ``Infinity``.

    Raises ``TypeError`` for a value JSON cannot hold; ``allow_nan=False`` makes a non-finite
    value that escaped the conversion an error instead of a non-standard token.
    """
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False, default=_json_default)


def write_json_atomic(path: str | Path, obj) -> Path:
    """Write ``obj`` to ``path`` as standard JSON (:func:`dumps_json`), atomically."""
    return write_text_atomic(path, dumps_json(obj) + "\n")


def write_events_csv(result: Result, path: str | Path) -> Path:
    """One row per sent sample: ``k`` (step index), ``t`` (s), ``interval`` (s since the previous
    sent sample; empty for the first) and ``lost`` (0/1); written atomically."""
    ks = np.flatnonzero(np.asarray(result.event, dtype=bool))
    times = result.t[ks]
    lost = (np.asarray(result.lost, dtype=bool)[ks] if len(result.lost)
            else np.zeros(len(ks), dtype=bool))
    gaps = [""] + [repr(g) for g in np.diff(times).tolist()]
    rows = (f"{k},{tk!r},{g},{int(lk)}" for k, tk, g, lk in
            zip(ks.tolist(), times.tolist(), gaps[:len(ks)], lost.tolist(), strict=True))
    return write_text_atomic(path, "k,t,interval,lost\n" + "".join(r + "\n" for r in rows))


def _json_default(obj):
    raise TypeError(f"cannot serialise {type(obj).__name__} as JSON")


def _umask() -> int:
    """The process's umask, read without changing it where the system allows (Linux)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class atomic_path:
    """Context manager yielding a temporary path next to ``target``, moved onto it on success.

    The temporary file is created by ``mkstemp`` (mode 0600); before the move it gets the mode a
    plain ``open`` would have given it, ``0o666 & ~umask``.
    """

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
            try:
                os.chmod(self.tmp, 0o666 & ~_umask())
                os.replace(self.tmp, self.target)
            except BaseException:
                self.tmp.unlink(missing_ok=True)
                raise
        else:
            self.tmp.unlink(missing_ok=True)
        return False


OUTPUTS_FILE = ".etsmc-outputs.json"
"""The record, in a run's folder, of the files etsmc wrote there for that run: its results and
figures (``etsmc run``), its exports (``etsmc export``) and animations (``etsmc animate``) of it.
A new run into the folder removes them (:func:`replace_outputs`), and the output index lists the
files it does not name apart, as not written by etsmc. A dot file: the index does not list it."""
OUTPUTS_FORMAT = "etsmc.outputs/1"
"""The ``format`` key of :data:`OUTPUTS_FILE`."""


def recorded_outputs(folder: str | Path) -> set[str] | None:
    """The files (POSIX paths relative to ``folder``) its :data:`OUTPUTS_FILE` names; ``None``
    where there is no record, or one etsmc cannot read (a folder of an older etsmc)."""
    try:
        data = json.loads((Path(folder) / OUTPUTS_FILE).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != OUTPUTS_FORMAT \
            or not isinstance(data.get("files"), list):
        return None
    return {f for f in data["files"] if isinstance(f, str)}


def _inside(folder: Path, path: Path) -> str | None:
    """``path`` relative to ``folder`` (POSIX), or ``None`` when it is not a file below it."""
    try:
        rel = Path(os.path.abspath(path)).relative_to(os.path.abspath(folder))
    except ValueError:
        return None
    return rel.as_posix() if rel.parts and ".." not in rel.parts else None


def record_outputs(folder: str | Path, paths, *, new: bool = False) -> None:
    """Add ``paths`` (those inside ``folder``) to ``folder``'s :data:`OUTPUTS_FILE`, atomically.

    ``new=True`` starts the record with them (a run); otherwise only a folder that already has
    a record gets them (an export or an animation of the run there)."""
    folder = Path(folder)
    old = set() if new else recorded_outputs(folder)
    if old is None:
        return
    names = old | {rel for p in paths if (rel := _inside(folder, Path(p))) is not None}
    write_json_atomic(folder / OUTPUTS_FILE, {"format": OUTPUTS_FORMAT, "files": sorted(names)})


def replace_outputs(folder: str | Path, written, legacy=()) -> list[Path]:
    """Make the files ``written`` (paths inside ``folder``) the folder's whole run: remove every
    other file the previous run's record names, or, in a folder without a record (written by an
    older etsmc), those of ``legacy`` (names relative to ``folder``: the files a run writes under
    fixed names); then record ``written`` (:func:`record_outputs`). A file etsmc did not write is
    never removed. Returns the files removed."""
    folder = Path(folder)
    keep = {rel for p in written if (rel := _inside(folder, Path(p))) is not None}
    previous = recorded_outputs(folder)
    stale = sorted((previous if previous is not None else set(legacy)) - keep)
    removed = []
    for rel in stale:
        path = folder / rel
        if _inside(folder, path) is None or path.name == OUTPUTS_FILE or not path.is_file():
            continue  # a record edited by hand cannot point outside the folder
        path.unlink(missing_ok=True)
        removed.append(path)
    record_outputs(folder, written, new=True)
    return removed


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` so that readers see either the old or the new file, never half."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path
