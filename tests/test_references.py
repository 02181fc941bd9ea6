"""Reference kinds (etsmc.references): each kind's columns against finite differences of its own
pose, the unicycle kind against the unicycle ODE solved independently, the figure-eight's closed forms, the
spline kinds' interpolation and smoothing, every bad input, the robot limits, and the staged
scenario files."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

import etsmc
from etsmc.references import (
    CsvReference,
    FigureEightReference,
    LineReference,
    PolylineReference,
    ReferenceInputError,
    ReferenceWarning,
    UnicycleReference,
    WaypointsReference,
)
from etsmc.simulate import reference_of

# The shared test course bulges 7 % outside its points' hull: the hull warning is tested below.
pytestmark = pytest.mark.filterwarnings("ignore::etsmc.references.ReferenceWarning")

KINDS = {c.kind: c for c in (UnicycleReference, LineReference, FigureEightReference,
                             WaypointsReference, PolylineReference, CsvReference)}
PACKAGE = Path(etsmc.__file__).parent
LOOP_CSV = PACKAGE / "scenarios" / "paths" / "recorded_loop.csv"
COURSE = ((0.0, 0.0), (3.0, 0.0), (5.0, 1.5), (4.0, 4.0), (1.0, 4.0), (-1.0, 2.0))
RECT = ((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0))
"""The tutorial's rectangle."""


def validate(table: dict, base_dir: Path | None = None):
    """A ``[reference]`` table validated as :mod:`etsmc.config` does (JSON mode, by ``kind``)."""
    cls = KINDS[table.get("kind", "unicycle")]
    context = {"base_dir": str(base_dir)} if base_dir else None
    return TypeAdapter(cls).validate_json(json.dumps(table), context=context)


def message(exc: pytest.ExceptionInfo) -> str:
    """The one-line message a reference error carries (pydantic's wrapper stripped)."""
    err = exc.value
    text = err.errors()[0]["msg"].removeprefix("Value error, ") if isinstance(
        err, ValidationError) else str(err)
    assert "\n" not in text
    return text


def fd_residuals(ref, t: np.ndarray, h: float) -> np.ndarray:
    """``|column - central difference of the pose/rates|`` at ``t``: the unicycle model
    (``x' = v cos theta``, ``y' = v sin theta``, ``theta' = omega``) and ``v'``, ``omega'``;
    shape ``(len(t), 5)``."""
    s, sp, sm = ref.sample(t), ref.sample(t + h), ref.sample(t - h)
    d = (sp - sm) / (2.0 * h)
    return np.abs(np.column_stack([
        d[:, 0] - s[:, 3] * np.cos(s[:, 2]), d[:, 1] - s[:, 3] * np.sin(s[:, 2]),
        d[:, 2] - s[:, 4], d[:, 3] - s[:, 5], d[:, 4] - s[:, 6]]))


def interior(ref, n: int = 400, margin: float = 0.01) -> np.ndarray:
    end = ref.end_time if math.isfinite(ref.end_time) else 90.0
    return np.linspace(margin, end - margin, n)


def sinusoidal_unicycle() -> UnicycleReference:
    return validate({"initial_pose": [1.0, -0.5, 0.3],
                     "v": {"constant": 0.5, "sinusoids": [{"amplitude": 0.1, "frequency": 0.2}]},
                     "omega": {"constant": 0.4,
                               "sinusoids": [{"amplitude": 0.2, "frequency": 0.3}]}})


REFS = {
    "unicycle": sinusoidal_unicycle,
    "line": lambda: LineReference(start=(1.0, 2.0), heading=0.7, speed=0.8),
    "figure_eight": lambda: FigureEightReference(centre=(1.0, -1.0), half_width=3.0,
                                                 half_height=1.2, period=30.0, rotation=0.4),
    "waypoints_open5": lambda: WaypointsReference(points=COURSE, speed=0.5),
    "waypoints_times": lambda: WaypointsReference(
        points=COURSE, times=(0.0, 5.0, 9.0, 15.0, 21.0, 26.0)),
    "waypoints_closed": lambda: WaypointsReference(points=COURSE, speed=0.5, closed=True),
    "csv": lambda: CsvReference(file=str(LOOP_CSV)),
}


# --------------------------------------------------------------------------- consistency

@pytest.mark.parametrize("name", sorted(REFS))
def test_columns_match_finite_differences_of_the_pose(name):
    """Every kind obeys the unicycle model and its rate columns are the derivatives of its own
    samples: central differences with h = 1e-4 s agree to 1e-6 (the difference's own error,
    h^2 f''' / 6, and rounding, 1e-16 / h)."""
    ref = REFS[name]()
    t = interior(ref)
    res = fd_residuals(ref, t, 1e-4)
    scale = 1.0 + np.abs(ref.sample(t)[:, 3:]).max()
    assert res.max() < 1e-6 * scale, res.max(axis=0)


def test_cubic_waypoint_spline_rates_away_from_the_knots():
    """Degree 3: omega_r' jumps at the waypoints (and, smaller, at the knots of the spline that
    drives the curve at its speed), so it matches finite differences only between knots; x, y,
    theta and v_r everywhere."""
    ref = WaypointsReference(points=COURSE, speed=0.5, degree=3)
    knots = ref.waypoint_times
    t = interior(ref, 2000)
    h = 1e-5
    res = fd_residuals(ref, t, h)
    assert res[:, :4].max() < 1e-6
    every = np.unique(ref.path.spline.t)
    away = np.min(np.abs(t[:, None] - every[None]), axis=1) > 2 * h
    assert res[away, 4].max() < 1e-5
    s = ref.sample(knots[1:-1] + 1e-9) - ref.sample(knots[1:-1] - 1e-9)
    assert np.abs(s[:, 6]).max() > 1e-3  # the jump is real


def unicycle_by_solver(q0, v, v_dot, omega, omega_dot, t: np.ndarray) -> np.ndarray:
    """An independent reference: Section 4's unicycle ODE written out here and integrated by
    scipy's DOP853 at rtol = atol = 1e-13 (forward from 0 to the sorted times ``t >= 0``), the
    velocity columns from the given functions of time; shape ``(len(t), 7)``."""
    from scipy.integrate import solve_ivp

    def rhs(tt, q):
        return [v(tt) * math.cos(q[2]), v(tt) * math.sin(q[2]), omega(tt)]

    sol = solve_ivp(rhs, (0.0, float(t[-1])), list(q0), method="DOP853", t_eval=t, rtol=1e-13,
                    atol=1e-13)
    assert sol.success
    return np.column_stack([sol.y.T, [v(x) for x in t], [omega(x) for x in t],
                            [v_dot(x) for x in t], [omega_dot(x) for x in t]])


def sinusoidal_by_solver(t: np.ndarray) -> np.ndarray:
    """:func:`sinusoidal_unicycle` by :func:`unicycle_by_solver`."""
    return unicycle_by_solver(
        (1.0, -0.5, 0.3), lambda x: 0.5 + 0.1 * math.sin(0.2 * x),
        lambda x: 0.02 * math.cos(0.2 * x), lambda x: 0.4 + 0.2 * math.sin(0.3 * x),
        lambda x: 0.06 * math.cos(0.3 * x), t)


def test_time_varying_unicycle_against_an_independent_solver():
    """On the grid and off it, past the first chunk of the pose table (100 s): the pose within
    1e-9 of the ODE solved here (measured: 3.8e-13 m), the velocity columns to rounding; one time
    alone is the same row as in a batch."""
    ref = sinusoidal_unicycle()
    grid = np.arange(25001) * 0.01
    rng = np.random.default_rng(3)
    off = np.sort(rng.uniform(0.0, 250.0, 300))
    for t in (grid, off):
        err = np.abs(ref.sample(t) - sinusoidal_by_solver(t))
        assert err[:, :3].max() < 1e-9, err.max(axis=0)
        assert err[:, 3:].max() < 1e-14
    alone = np.array([ref.sample(np.array([x]))[0] for x in off[::10]])
    assert np.abs(alone - ref.sample(off[::10])).max() < 1e-13


def test_shipped_unicycle_references_against_an_independent_solver():
    """Every shipped scenario of the default kind (constant velocities: the closed-form arc)
    against the ODE solved here, on its simulation grid and at one off-grid time."""
    seen = set()
    for name in etsmc.shipped_scenarios():
        sc = etsmc.load_scenario(name)
        if sc.reference.kind != "unicycle":
            continue
        r = sc.reference
        assert not r.v.sinusoids and not r.omega.sinusoids, name  # else: extend this test
        key = (r.initial_pose, r.v.constant, r.omega.constant, sc.simulation.duration)
        if key in seen:
            continue
        seen.add(key)
        n = int(round(sc.simulation.duration / sc.simulation.dt))
        t = np.append(np.arange(n + 1) * sc.simulation.dt, 12.3456)
        t.sort()
        v, w = r.v.constant, r.omega.constant
        truth = unicycle_by_solver(r.initial_pose, lambda x, v=v: v, lambda x: 0.0,
                                   lambda x, w=w: w, lambda x: 0.0, t)
        assert np.abs(reference_of(sc).sample(t) - truth).max() < 1e-9, name
        assert np.array_equal(reference_of(sc).sample(np.array([0.0]))[0, :3], r.initial_pose)
    assert seen


def test_unicycle_one_time_costs_the_same_at_any_time():
    """One sample far from the grid and from 0 reads the cached pose table: after the first
    request at that time, it takes well under a millisecond (before, each call integrated from
    0: about 40 ms at t = 45 s on the shared 2-core machine), and the table does not grow."""
    import time

    ref = sinusoidal_unicycle()
    ref.sample(np.array([45.0]))
    table = ref.generator().dense
    chunks = dict(table.chunks)
    costs = []
    for x in np.random.default_rng(0).uniform(30.0, 60.0, 51):
        t0 = time.perf_counter()
        ref.sample(np.array([x]))
        costs.append(time.perf_counter() - t0)
    assert float(np.median(costs)) < 1e-3
    assert table.chunks.keys() == chunks.keys()


def test_unicycle_table_does_not_depend_on_the_order_of_requests():
    """A time jump first (t = 1234 s, then back to 3 s) or the times in order: the same numbers,
    bit for bit; negative times integrate backwards from q_r(0); the cache survives pickling and
    takes no part in equality."""
    import pickle

    t = np.array([1234.5, 3.0, -150.25, 250.0])
    a, b = sinusoidal_unicycle(), sinusoidal_unicycle()
    first = a.sample(t)
    second = np.array([b.sample(np.array([x]))[0] for x in np.sort(t)])
    assert np.array_equal(first[np.argsort(t)], second)
    back = np.array([-150.25, -75.0, -0.01, 0.0])
    s = a.sample(back)
    h = 1e-4
    d = (a.sample(back + h) - a.sample(back - h)) / (2 * h)
    assert np.abs(d[:, 0] - s[:, 3] * np.cos(s[:, 2])).max() < 1e-7
    assert np.abs(d[:, 1] - s[:, 3] * np.sin(s[:, 2])).max() < 1e-7
    assert np.array_equal(s[-1, :3], [1.0, -0.5, 0.3])
    c = pickle.loads(pickle.dumps(a))
    assert c == a == b and np.array_equal(c.sample(t), first)


# --------------------------------------------------------------------------- figure-eight

def test_figure_eight_closed_forms_against_its_own_samples():
    """Gerono: x = a sin(wt), y = a sin(wt) cos(wt) for b = a / 2; the path closes after a period,
    starts at the centre heading atan2(2b, a), never winds, and its derivatives of the pose (not
    only of the rate columns) match: x'' from differences of x against v' cos - v omega sin."""
    a, T = 2.0, 40.0
    ref = FigureEightReference(half_width=a, half_height=a / 2, period=T)
    t = np.linspace(0.0, 3 * T, 30001)
    s = ref.sample(t)
    w = 2 * math.pi / T
    assert np.allclose(s[:, 0], a * np.sin(w * t), atol=1e-12)
    assert np.allclose(s[:, 1], a * np.sin(w * t) * np.cos(w * t), atol=1e-12)
    assert s[0, 2] == pytest.approx(math.atan2(2 * 1.0, a))
    assert np.abs(np.diff(s[:, 2])).max() < 0.01  # continuous: no 2 pi jumps
    assert np.allclose(ref.sample(t + T), s, atol=1e-9)  # periodic, heading included
    assert s[:, 3].min() > 0.0
    h = t[1] - t[0]
    x2 = (s[2:, 0] - 2 * s[1:-1, 0] + s[:-2, 0]) / h**2
    m = s[1:-1]
    x2_model = m[:, 5] * np.cos(m[:, 2]) - m[:, 3] * m[:, 4] * np.sin(m[:, 2])
    assert np.abs(x2 - x2_model).max() < 1e-6
    # omega_r changes sign at the crossing: Assumption 1's g is zero
    assert ref.bounds(T, 4001).g == 0.0


def test_figure_eight_rotation_and_centre_move_the_pose_only():
    base = FigureEightReference().sample(np.linspace(0, 40, 101))
    moved = FigureEightReference(centre=(2.0, 3.0), rotation=1.0).sample(np.linspace(0, 40, 101))
    assert np.allclose(moved[:, 3:], base[:, 3:])
    assert np.allclose(moved[:, 2], base[:, 2] + 1.0)
    c, s = math.cos(1.0), math.sin(1.0)
    assert np.allclose(moved[:, 0], 2.0 + c * base[:, 0] - s * base[:, 1])


# --------------------------------------------------------------------------- waypoints

def test_waypoint_spline_passes_through_its_points_at_their_times():
    times = (0.0, 5.0, 9.0, 15.0, 21.0, 26.0)
    ref = WaypointsReference(points=COURSE, times=times)
    assert np.allclose(ref.sample(np.array(times))[:, :2], COURSE, atol=1e-10)
    closed = WaypointsReference(points=COURSE, speed=0.5, closed=True)
    at = closed.sample(closed.waypoint_times)
    assert np.allclose(at[:-1, :2], COURSE, atol=1e-10)
    assert np.allclose(at[-1, :2], COURSE[0], atol=1e-10)


def pose_speed(ref, n: int = 4000, h: float = 1e-4) -> np.ndarray:
    """|p'| from central differences of the sampled position alone (not the v_r column)."""
    end = ref.end_time if math.isfinite(ref.end_time) else ref.path.end
    t = np.linspace(2 * h, end - 2 * h, n)
    d = (ref.sample(t + h)[:, :2] - ref.sample(t - h)[:, :2]) / (2 * h)
    return np.hypot(d[:, 0], d[:, 1])


@pytest.mark.parametrize(("closed", "degree", "tol"), [(True, 5, 1e-5), (False, 5, 1e-5),
                                                       (False, 3, 1e-3), (True, 3, 1e-3)])
def test_speed_course_runs_at_its_speed(closed, degree, tol):
    """The curve driven along its arc length: the speed is the asked one everywhere, at the
    natural ends of an open spline too (before: 0.444 to 0.554 m/s on the closed course at
    0.5 m/s; asked: 1 %; measured: below 1e-6 for degree 5, 2e-5 for degree 3), and each
    waypoint is passed at its time."""
    ref = WaypointsReference(points=COURSE, speed=0.5, closed=closed, degree=degree)
    assert np.abs(pose_speed(ref) / 0.5 - 1.0).max() < tol
    assert np.abs(ref.sample(np.linspace(0, ref.path.end, 5001))[:, 3] / 0.5 - 1).max() < tol
    at = ref.sample(ref.waypoint_times)[:, :2]
    assert np.allclose(at[:len(COURSE)], COURSE, atol=1e-9)


def test_five_point_course_and_open_ends_at_the_asked_speed():
    """The reported courses: five points at 0.4 m/s (before: up to 0.528 m/s, 32 % over) and a
    zigzag's natural ends, within 0.1 % of the speed (measured: 3e-5)."""
    five = ((0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0), (4.0, 0.0))
    for ref in (WaypointsReference(points=five, speed=0.4, degree=3),
                WaypointsReference(points=five, speed=0.4, degree=3, closed=True),
                WaypointsReference(points=((0, 0), (1, 1), (2, 0), (3, 1), (4, 0), (5, 1)),
                                   speed=0.4, degree=3)):
        assert np.abs(pose_speed(ref) / 0.4 - 1.0).max() < 1e-3


def test_a_spline_that_leaves_the_hull_of_its_points_warns():
    """The tutorial's rectangle as a spline bulges 0.98 m outside it: one warning naming the
    points and the excursion; the polyline of the same points stays inside and says nothing,
    and a looser hull_tolerance silences the spline's warning."""
    import warnings

    with pytest.warns(ReferenceWarning) as caught:
        WaypointsReference(points=RECT, speed=0.4, closed=True)
    text = str(caught[0].message)
    assert re.search(r"reference\.points: the waypoints spline leaves the convex hull of its "
                     r"points by 0\.981 m \(19\.6 % of their 5 m extent, more than "
                     r"hull_tolerance = 0\.05\) near t = .* \(between reference\.points\.\d and "
                     r"reference\.points\.\d\)", text), text
    with warnings.catch_warnings():
        warnings.simplefilter("error", ReferenceWarning)
        PolylineReference(points=RECT, speed=0.4, closed=True)
        WaypointsReference(points=RECT, speed=0.4, closed=True, hull_tolerance=0.2)
        etsmc.load_scenario("waypoints")  # the shipped course accepts its 6.8 %


@pytest.mark.parametrize(("table", "pattern"), [
    ({"points": [[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]], "speed": 0.4, "closed": True},
     r"reference\.points: the degree-5 spline through these points swings away between "
     r"reference\.points\.4 and reference\.points\.0 \(an arc of .* m over a 4 m chord\).*"
     r"try degree = 3"),
    ({"points": [list(p) for p in COURSE], "times": [0, 1, 2, 3, 4, 1e300]},
     r"reference\.points: no open degree-5 spline passes through these 6 points at the given "
     r"times, t = \[0, 1, 2, 3, 4, 1e\+300\] s \(scipy: Colocation matrix is singular\.\)"),
    ({"points": [list(p) for p in COURSE], "times": [0, 0.01, 0.02, 0.03, 0.04, 0.05]},
     r"the waypoints spline's speed reaches .* m/s .* more than the 100 m/s a reference may"),
    ({"points": [[0, 0], [1e7, 0], [2e7, 1], [3e7, 0], [4e7, 1], [5e7, 0]], "speed": 1.0},
     r"less than or equal to 1000000"),
])
def test_spline_failures_in_terms_of_the_course(table, pattern):
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "waypoints", **table})
    assert re.search(pattern, message(exc)), message(exc)


@pytest.mark.parametrize(("kind", "table", "pattern"), [
    ("unicycle", {"v": {"constant": 1e300}}, r"reference\.v: .*1e\+300 m/s, more than the 100"),
    ("unicycle", {"omega": {"constant": 0.5, "sinusoids": [{"amplitude": 500.0,
                                                             "frequency": 1.0}]}},
     r"reference\.omega: .*500\.5 rad/s, more than the 100 rad/s"),
    ("unicycle", {"omega": {"sinusoids": [{"amplitude": 0.1, "frequency": 1e4}]}},
     r"reference\.omega\.sinusoids\.0\.frequency = 10000 rad/s, more than the 1000"),
    ("unicycle", {"initial_pose": [0.0, 1e200, 0.0]}, r"less than or equal to 1000000"),
    ("line", {"speed": 1e300}, r"less than or equal to 100"),
    ("line", {"start": [1e200, 0.0]}, r"less than or equal to 1000000"),
    ("figure_eight", {"half_height": 1e200}, r"less than or equal to 1000000"),
    ("figure_eight", {"period": 0.01},
     r"reference\.period = 0\.01 s makes the figure's peak speed 1777 m/s.*at least 0\.1777 s"),
])
def test_references_beyond_physical_sense_are_refused(kind, table, pattern):
    """Before, these ran and "diverged" at t = 0 (with numpy overflow warnings)."""
    with pytest.raises(ValidationError) as exc:
        validate({"kind": kind, **table})
    assert re.search(pattern, message(exc)), message(exc)


def test_closed_course_repeats_with_a_continuous_heading():
    ref = WaypointsReference(points=COURSE, speed=0.5, closed=True)
    lap = ref.path.end
    t = np.linspace(0, 0.9 * lap, 1001)
    s, s2 = ref.sample(t), ref.sample(t + 2 * lap)
    assert np.allclose(s2[:, :2], s[:, :2], atol=1e-9)
    assert np.allclose(s2[:, 3:], s[:, 3:], atol=1e-9)
    assert np.allclose(s2[:, 2], s[:, 2] + 2 * 2 * math.pi, atol=1e-9)  # one turn a lap
    dense = ref.sample(np.linspace(0, 3 * lap, 30001))[:, 2]
    assert np.abs(np.diff(dense)).max() < 0.05
    ref.check_horizon(1e6)  # a closed course never ends


def test_open_course_ends_and_refuses_a_longer_run():
    ref = WaypointsReference(points=COURSE, speed=0.5)
    with pytest.raises(ReferenceInputError) as exc:
        ref.check_horizon(ref.end_time + 1.0)
    assert "ends at t =" in message(exc) and "simulation.duration" in message(exc)
    with pytest.raises(ReferenceInputError, match="not extrapolated"):
        ref.sample(np.array([0.0, ref.end_time + 0.1]))
    ref.check_horizon(ref.end_time)


@pytest.mark.parametrize(("table", "pattern"), [
    ({"points": [[0, 0], [1, 0], [2, 1]], "speed": 0.5},
     r"reference\.points has 3 point\(s\); an open degree-5 spline needs at least 6"),
    ({"points": [[0, 0], [1, 0], [2, 1]], "speed": 0.5, "degree": 3}, r"needs at least 4"),
    ({"points": [[0, 0], [1, 0]], "speed": 0.5, "closed": True}, r"closed course needs at least 3"),
    ({"points": [[0, 0], [1, 0], [1, 0], [2, 1], [3, 1], [4, 0]], "speed": 0.5},
     r"reference\.points\.2 = \[1, 0\] repeats reference\.points\.1"),
    ({"points": [[0, 0], [1, 0], [1, 1], [0, 0]], "speed": 0.5, "closed": True},
     r"reference\.points\.3 repeats reference\.points\.0"),
    ({"points": [list(p) for p in COURSE], "times": [0, 1, 2, 2, 3, 4]},
     r"reference\.times\.3 = 2 must exceed reference\.times\.2 = 2"),
    ({"points": [list(p) for p in COURSE], "times": [0, 1, 2, 3, 4]},
     r"reference\.times has 5 value\(s\), needs 6"),
    ({"points": [list(p) for p in COURSE], "times": [1, 2, 3, 4, 5, 6]},
     r"reference\.times\.0 must be 0"),
    ({"points": [list(p) for p in COURSE], "times": [0, 1, 2, 3, 4, 5], "speed": 1.0},
     r"either times .* or speed .*not both"),
    ({"points": [list(p) for p in COURSE]}, r"not neither"),
    ({"points": [[0, 0], [1, 0], [2, 0], [1, 0], [0, 0], [-1, 0]], "speed": 0.5},
     r"speed falls to .* at t = .* \(between reference\.points\.\d and reference\.points\.\d"),
    ({"points": [list(p) for p in COURSE], "speed": 0.0}, r"greater than 0"),
])
def test_bad_waypoints(table, pattern):
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "waypoints", **table})
    assert re.search(pattern, message(exc)), message(exc)


# --------------------------------------------------------------------------- limits

def test_limits_name_the_time_where_they_are_exceeded():
    ref = FigureEightReference()  # peak speed 0.444 m/s at t = 0, 20, 40 ...
    ref.check_limits(60.0, v_max=0.5, omega_max=1.0)
    with pytest.raises(ReferenceInputError) as exc:
        ref.check_limits(60.0, v_max=0.4)
    text = message(exc)
    assert "|v_r| = 0.4443 m/s at t = 0 s exceeds the robot's v_max = 0.4 m/s" in text
    w_peak = np.abs(ref.sample(np.linspace(0, 40, 40001))[:, 4]).max()
    with pytest.raises(ReferenceInputError, match=r"\|omega_r\| = .* rad/s at t = .* s exceeds"):
        ref.check_limits(60.0, omega_max=0.9 * w_peak)
    course = WaypointsReference(points=COURSE, times=(0.0, 1.0, 2.0, 3.0, 4.0, 5.0))
    with pytest.raises(ReferenceInputError, match=r"v_max = 1 m/s"):
        course.check_limits(5.0, v_max=1.0)
    with pytest.raises(ReferenceInputError, match="ends at t = 5 s"):
        course.check_limits(6.0, v_max=10.0)


# --------------------------------------------------------------------------- CSV

def truth() -> UnicycleReference:
    """The unicycle that generated recorded_loop.csv (its header comment)."""
    return sinusoidal_unicycle()


def test_recorded_path_recovers_the_generating_unicycle():
    """2 mm position noise at 20 Hz, smoothing = 2 mm: pose within 3 mm and 0.01 rad, v_r within
    5 mm/s and omega_r within 0.015 rad/s away from the ends (measured: 1.5 mm, 3.3e-3 rad,
    1.7 mm/s, 7.1e-3 rad/s); within 0.05 rad/s everywhere (the ends are one-sided)."""
    ref = CsvReference(file=str(LOOP_CSV))
    assert ref.end_time == pytest.approx(60.0)
    t = np.linspace(0.0, 60.0, 6001)
    err = np.abs(ref.sample(t) - truth().sample(t))
    mid = (t > 2.0) & (t < 58.0)
    assert err[mid, :2].max() < 3e-3
    assert err[mid, 2].max() < 0.01
    assert err[mid, 3].max() < 5e-3
    assert err[mid, 4].max() < 0.015
    assert err[:, 4].max() < 0.05


def write(tmp_path: Path, text: str, name: str = "p.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def rows(n: int = 20, dt: float = 0.1, theta: bool = False) -> list[str]:
    out = []
    for i in range(n):
        t = i * dt
        x, y = math.cos(0.5 * t), math.sin(0.5 * t)
        out.append(f"{t:g},{x:.6f},{y:.6f}" + (f",{0.5 * t + math.pi / 2:.6f}" if theta else ""))
    return out


def test_csv_header_comments_and_relative_path(tmp_path):
    path = write(tmp_path, "# comment\n\nt,x,y\n" + "\n".join(rows()) + "\n")
    ref = validate({"kind": "csv", "file": path.name, "smoothing": 0.0}, base_dir=tmp_path)
    assert Path(ref.file) == path and ref.end_time == pytest.approx(1.9)
    assert np.allclose(ref.sample(np.array([0.0]))[0, :3], [1.0, 0.0, math.pi / 2], atol=1e-3)
    with_theta = write(tmp_path, "\n".join(rows(theta=True)) + "\n", "q.csv")
    ref = CsvReference(file=str(with_theta), smoothing=0.0)
    assert ref.sample(np.array([1.0]))[0, 2] == pytest.approx(0.5 + math.pi / 2, abs=1e-4)


@pytest.mark.parametrize(("text", "pattern"), [
    (None, r"p\.csv: file not found"),
    ("\n".join([*rows()[:5], "0.5,abc,1", *rows()[6:]]),
     r"p\.csv: line 6: x = 'abc' is not a number"),
    ("t,x,y\n" + "\n".join([*rows()[:3], "0.3,1,nan", *rows()[4:]]),
     r"p\.csv: line 5: y = nan is not a finite number"),
    ("\n".join([*rows()[:3], "0.3,1,2,3,4", *rows()[4:]]),
     r"line 4: 5 column\(s\), expected 3 \(t, x, y\[, theta\]\)"),
    ("1,2\n3,4", r"line 1: 2 column\(s\), expected 3 or 4"),
    ("\n".join([*rows()[:4], rows()[5], rows()[4], *rows()[6:]]),
     r"line 6: t = 0.4 does not follow t = 0.5 of line 5; rows must be sorted in time"),
    ("\n".join([*rows()[:4], rows()[3], *rows()[4:]]), r"line 5: t = 0.3 does not follow t = 0.3"),
    ("\n".join(rows()[:8] + rows()[14:]),
     r"lines 8-9: a gap of 0.7 s .*more than max_gap = 5 times the median step 0.1 s"),
    ("\n".join(rows()[:5]), r"5 data row\(s\), a recorded path needs at least 8"),
    ("\n".join(r.rsplit(",", 1)[0] + "," + r.rsplit(",", 1)[1] + ",3.0" for r in rows()),
     r"line 1: theta = 3 differs from the smoothed path's heading .* heading_tolerance = 0.5"),
    ("\n".join(f"{i * 0.1:g},1.0,2.0" for i in range(20)), r"speed falls to .* \(near line \d+\)"),
])
def test_bad_csv(tmp_path, text, pattern):
    path = tmp_path / "p.csv"
    if text is not None:
        path.write_text(text + "\n")
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "csv", "file": str(path), "smoothing": 0.0})
    assert re.search(pattern, message(exc)), message(exc)
    assert message(exc).startswith(f"reference.file: {path}")


def test_csv_directory_and_empty_name(tmp_path):
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "csv", "file": str(tmp_path)})
    assert "is a directory" in message(exc)
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "csv", "file": " "})
    assert "must name a CSV file" in message(exc)


def test_csv_refuses_a_longer_run():
    ref = CsvReference(file=str(LOOP_CSV))
    with pytest.raises(ReferenceInputError, match=r"the csv path ends at t = 60 s"):
        ref.check_horizon(61.0)


def test_csv_out_of_range_and_too_many_rows_are_refused_quickly(tmp_path):
    """A coordinate beyond 1000 km names its line; a recording longer than MAX_ROWS is refused
    as the reader passes the limit (before: 20,000 rows took about a minute in the fit)."""
    import time

    from etsmc.references.recorded import MAX_ROWS

    far = write(tmp_path, "\n".join([*rows()[:3], "0.3,2e9,0", *rows()[4:]]) + "\n")
    with pytest.raises(ValidationError, match=r"line 4: x = 2e9 is beyond the 1e\+06 m"):
        validate({"kind": "csv", "file": str(far)})
    n = 4 * MAX_ROWS
    t = np.arange(n) * 0.05
    long = tmp_path / "long.csv"
    np.savetxt(long, np.column_stack([t, np.cos(0.05 * t), np.sin(0.05 * t)]), delimiter=",",
               fmt="%.6f")
    t0 = time.perf_counter()
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "csv", "file": str(long)})
    assert time.perf_counter() - t0 < 10.0
    assert re.search(rf"long\.csv: more than {MAX_ROWS:,} data rows \(line {MAX_ROWS + 1}\), "
                     r"the most a recorded path may have", message(exc)), message(exc)


def test_scenarios_copy_takes_the_recorded_path_along(tmp_path):
    """etsmc scenarios --copy recorded: the CSV the scenario names is copied beside the copy,
    where the copy looks for it (before: the copy failed to load), and never overwritten."""
    from typer.testing import CliRunner

    from etsmc.cli import app

    r = CliRunner().invoke(app, ["scenarios", "--copy", "recorded", str(tmp_path / "mine.toml")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "paths" / "recorded_loop.csv").read_bytes() == LOOP_CSV.read_bytes()
    assert etsmc.load_scenario(tmp_path / "mine.toml").reference.kind == "csv"
    r = CliRunner().invoke(app, ["scenarios", "--copy", "recorded", str(tmp_path / "b.toml")])
    assert r.exit_code == 2 and "recorded_loop.csv: already exists (not overwritten)" in r.output
    assert not (tmp_path / "b.toml").exists()


# --------------------------------------------------------------------------- staged scenarios

@pytest.mark.parametrize("name", ["figure_eight", "waypoints", "line", "recorded"])
def test_shipped_reference_scenarios_load_and_cover_their_run(name):
    """The shipped scenarios of each kind load (a recorded path found beside the scenario file),
    and their reference covers the run."""
    sc = etsmc.load_scenario(name)
    T, dt = sc.simulation.duration, sc.simulation.dt
    t = np.arange(int(round(T / dt)) + 1) * dt
    s = sc.reference.sample(t)
    assert s.shape == (len(t), 7) and np.isfinite(s).all()
    assert sc.reference.kind == {"recorded": "csv"}.get(name, name)


def test_a_relative_path_is_found_beside_the_scenario_file(tmp_path):
    import shutil

    src = PACKAGE / "scenarios"
    (tmp_path / "paths").mkdir()
    shutil.copy(src / "paths" / "recorded_loop.csv", tmp_path / "paths")
    shutil.copy(src / "recorded.toml", tmp_path / "mine.toml")
    assert etsmc.load_scenario(tmp_path / "mine.toml").reference.kind == "csv"
    (tmp_path / "paths" / "recorded_loop.csv").unlink()
    with pytest.raises(etsmc.ScenarioError, match=r"recorded_loop\.csv"):
        etsmc.load_scenario(tmp_path / "mine.toml")


# --------------------------------------------------------------------------- polyline


def joins(ref) -> np.ndarray:
    """Times at which the polyline's pieces meet (over two laps of a closed course)."""
    p = ref.path
    laps = 2 if p.closed else 1
    return np.concatenate([(p.s0 + k * p.length) / p.speed for k in range(laps)])


def away_from_joins(ref, n: int, margin: float) -> np.ndarray:
    end = 2 * ref.path.end if ref.path.closed else ref.path.end
    t = np.linspace(margin, end - margin, n)
    return t[np.min(np.abs(t[:, None] - joins(ref)[None]), axis=1) > margin]


@pytest.mark.parametrize("transition", [0.0, 0.4])
def test_polyline_rectangle_is_the_rectangle_at_its_speed(transition):
    """The tutorial's rectangle: the path stays inside it and runs along its sides (every
    straight sample lies on a side), at 0.4 m/s to 1e-6 (measured from the pose alone, by
    central differences; asked: 0.1 %), each column consistent with the pose away from the
    joins, the pose continuous across them, and one lap adds 2 pi to the heading."""
    ref = PolylineReference(points=RECT, speed=0.4, radius=0.5, transition=transition,
                            closed=True)
    lap = ref.path.end
    t = np.linspace(0.0, 2 * lap, 20001)
    s = ref.sample(t)
    assert s[:, 0].min() > -1e-12 and s[:, 0].max() < 4.0 + 1e-12
    assert s[:, 1].min() > -1e-12 and s[:, 1].max() < 3.0 + 1e-12
    straight = s[:, 4] == 0.0
    side = np.minimum.reduce([np.abs(s[:, 0]), np.abs(s[:, 0] - 4), np.abs(s[:, 1]),
                              np.abs(s[:, 1] - 3)])
    assert straight.mean() > 0.5 and side[straight].max() < 1e-12
    h = 1e-4
    tt = away_from_joins(ref, 4000, 2 * h)
    res = fd_residuals(ref, tt, h)
    assert res.max() < 1e-6, res.max(axis=0)
    d = (ref.sample(tt + h)[:, :2] - ref.sample(tt - h)[:, :2]) / (2 * h)
    assert np.abs(np.hypot(d[:, 0], d[:, 1]) / 0.4 - 1.0).max() < 1e-6
    j = joins(ref)
    gap = np.abs(ref.sample(j + 1e-9)[:, :3] - ref.sample(j - 1e-9)[:, :3])
    assert gap.max() < 1e-8
    assert np.allclose(ref.sample(t + lap)[:, 2], s[:, 2] + 2 * math.pi, atol=1e-9)
    assert np.allclose(ref.sample(t + lap)[:, :2], s[:, :2], atol=1e-9)
    assert lap == pytest.approx((14.0 - 8 * 0.5 + 2 * math.pi * 0.5) / 0.4) if not transition \
        else lap < (14.0 - 8 * 0.5 + 2 * math.pi * 0.5) / 0.4


def test_polyline_corners_arcs_jump_clothoids_do_not():
    """A circular corner: omega_r = speed / radius on the arc and jumps from 0 to it; with
    clothoids omega_r is continuous and omega_r' = speed^2 / (radius transition) on them."""
    arc = PolylineReference(points=RECT, speed=0.4, radius=0.5, closed=True)
    clo = PolylineReference(points=RECT, speed=0.4, radius=0.5, transition=0.4, closed=True)
    t = np.linspace(0.0, arc.path.end, 200001)
    w_arc, w_clo = arc.sample(t)[:, 4], clo.sample(t)[:, 4]
    assert w_arc.max() == pytest.approx(0.8) and np.abs(np.diff(w_arc)).max() == pytest.approx(0.8)
    dt = t[1] - t[0]
    assert np.abs(np.diff(w_clo)).max() <= 0.4**2 / (0.5 * 0.4) * dt * (1 + 1e-9)
    assert np.abs(clo.sample(t)[:, 6]).max() == pytest.approx(0.8)
    assert arc.bounds(60.0, 6001).omega_dot_m == math.inf
    b = clo.bounds(60.0, 6001)
    assert (b.g, b.v_m, b.omega_m) == (0.0, 0.4, pytest.approx(0.8))
    assert b.omega_dot_m == pytest.approx(0.8)


def test_polyline_open_runs_from_first_to_last_point_and_ends():
    pts = ((0.0, 0.0), (3.0, 0.0), (3.0, 2.0), (6.0, 5.0))
    ref = PolylineReference(points=pts, speed=0.5, radius=0.8, transition=0.3)
    s = ref.sample(np.array([0.0, ref.end_time]))
    assert np.allclose(s[0, :3], [0.0, 0.0, 0.0], atol=1e-12)
    assert np.allclose(s[1, :3], [6.0, 5.0, math.pi / 4], atol=1e-9)
    with pytest.raises(ReferenceInputError, match="the polyline path ends at t ="):
        ref.check_horizon(ref.end_time + 1.0)
    with pytest.raises(ReferenceInputError, match="not extrapolated"):
        ref.sample(np.array([ref.end_time + 1.0]))
    two = PolylineReference(points=((1.0, 1.0), (4.0, 5.0)), speed=1.0)
    assert two.end_time == pytest.approx(5.0)
    t = np.linspace(0, 5, 11)
    assert np.allclose(two.sample(t)[:, :2], np.column_stack([1 + 0.6 * t, 1 + 0.8 * t]))


def test_polyline_one_time_is_the_batch_row():
    ref = PolylineReference(points=RECT, speed=0.4, radius=0.5, transition=0.4, closed=True)
    t = np.random.default_rng(2).uniform(0.0, 200.0, 300)
    alone = np.array([ref.sample(np.array([x]))[0] for x in t])
    assert np.abs(alone - ref.sample(t)).max() < 1e-12


def test_polyline_radius_that_does_not_fit_names_the_corner_and_the_largest_that_does():
    pts = [[0, 0], [4, 0], [4, 1], [0, 1]]
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "polyline", "points": pts, "speed": 0.5, "radius": 0.8,
                  "closed": True})
    text = message(exc)
    assert re.search(r"reference\.radius = 0\.8 m does not fit the corners at reference\.points"
                     r"\.1 and reference\.points\.2: they need 1\.6 m of the 1 m segment from "
                     r"reference\.points\.1 to reference\.points\.2; the largest radius that fits "
                     r"every corner is 0\.5 m", text), text
    for transition in (0.0, 0.3):
        with pytest.raises(ValidationError) as exc:
            validate({"kind": "polyline", "points": pts, "speed": 0.5, "radius": 0.8,
                      "transition": transition, "closed": True})
        largest = float(re.search(r"fits every corner is ([0-9.]+) m", message(exc)).group(1))
        validate({"kind": "polyline", "points": pts, "speed": 0.5, "radius": largest,
                  "transition": transition, "closed": True})  # the quoted radius fits
        with pytest.raises(ValidationError):
            validate({"kind": "polyline", "points": pts, "speed": 0.5,
                      "radius": largest * 1.001, "transition": transition, "closed": True})


@pytest.mark.parametrize(("table", "pattern"), [
    ({"points": [[0, 0]], "speed": 0.5}, r"reference\.points has 1 point\(s\); an open course "
                                         r"needs at least 2"),
    ({"points": [[0, 0], [1, 0]], "speed": 0.5, "closed": True}, r"closed course needs at least 3"),
    ({"points": [[0, 0], [2, 0], [2, 0], [2, 2]], "speed": 0.5},
     r"reference\.points\.2 = \[2, 0\] repeats reference\.points\.1"),
    ({"points": [[0, 0], [2, 0], [1, 0]], "speed": 0.5},
     r"reference\.points\.1: the course turns back on itself"),
    ({"points": [[0, 0], [5, 0], [5, 5]], "speed": 0.5, "radius": 1.0, "transition": 2.0},
     r"reference\.transition = 2 m is too long for the corner at reference\.points\.1 .*at most "
     r"1\.571 m"),
    ({"points": [[0, 0], [5, 0], [5, 5]], "speed": 50.0, "radius": 0.1},
     r"reference\.radius = 0\.1 m at speed = 50 m/s turns at 500 rad/s.*at least 0\.5 m"),
    ({"points": [[0, 0], [5, 0]], "speed": 1e300}, r"less than or equal to 100"),
    ({"points": [[0, 0], [5e200, 0]], "speed": 1.0}, r"less than or equal to 1000000"),
])
def test_bad_polyline(table, pattern):
    with pytest.raises(ValidationError) as exc:
        validate({"kind": "polyline", **table})
    assert re.search(pattern, message(exc)), message(exc)


def test_polyline_scenario_fails_assumption1_g_as_documented(tmp_path):
    """The tutorial's course: etsmc check reports assumption1.g (omega_r = 0 on the sides)."""
    from etsmc.checks import check

    sc = etsmc.load_scenario("waypoints").replace(reference={
        "kind": "polyline", "points": [list(p) for p in RECT], "speed": 0.4, "radius": 0.5,
        "closed": True})
    rows = {r.key: r for r in check(sc).rows}
    assert rows["assumption1.g"].holds is False


def test_the_tutorials_course_is_the_polyline_rectangle():
    """docs/tutorials/own-path.md: its [reference] table is a valid scenario's, the rectangle
    as a polyline, and the starting point it quotes is the path's."""
    root = Path(__file__).parent.parent
    text = (root / "docs" / "tutorials" / "own-path.md").read_text()
    block = re.findall(r"```toml\n(.*?)```", text, re.S)[0]
    sc = etsmc.parse_scenario(block, source="own-path.md")
    assert sc.reference.kind == "polyline" and sc.reference.points == RECT
    x0 = sc.reference.sample(np.array([0.0]))[0, 0]
    assert f"x = {x0:.2f} m" in text


@pytest.mark.parametrize("name", sorted(REFS))
def test_one_time_is_the_batch_row(name):
    """sample of one time (the online tracker's call) and of many agree, for every kind."""
    ref = REFS[name]()
    t = interior(ref, 200)
    alone = np.array([ref.sample(np.array([x]))[0] for x in t])
    batch = ref.sample(t)
    assert np.abs(alone - batch).max() < 1e-9 * (1.0 + np.abs(batch).max())
