"""Metric definitions at their edges, standard JSON output and the permissions of output files."""

import json
import math
import os
import stat

import numpy as np
import pytest

from etsmc.metrics import (
    MetricsParams,
    chattering,
    error_metrics,
    estimation_metrics,
    event_metrics,
    max_steady,
    settling_time,
    settling_time_k,
    tracking_metrics,
)
from etsmc.result import (
    STATUS_DEGRADED,
    STATUS_DIVERGED,
    STATUS_OK,
    Result,
    dumps_json,
    write_json_atomic,
    write_text_atomic,
)
from etsmc.result import atomic_path as _atomic_path

DT = 0.01


def _reject(token: str):
    raise ValueError(f"non-standard JSON token {token}")


def strict_loads(text: str):
    """``json.loads`` that refuses ``NaN``, ``Infinity`` and ``-Infinity``."""
    return json.loads(text, parse_constant=_reject)


def synthetic(n: int, dt: float = DT, status: str = STATUS_OK, events=None) -> Result:
    t = np.arange(n) * dt
    decay = np.exp(-t)
    E = np.column_stack([decay, 0.5 * decay, 0.1 * decay])
    event = np.ones(n, bool) if events is None else np.asarray(events, bool)
    return Result(t=t, q=np.zeros((n, 3)), q_ref=np.zeros((n, 3)), E=E,
                  V=np.column_stack([np.ones(n), np.zeros(n)]), s=np.zeros((n, 2)),
                  d=np.zeros((n, 2)), d_hat=np.zeros((n, 2)), r=np.full((n, 2), np.nan),
                  event=event, lost=np.zeros(n, bool), dt=dt, status=status)


# --------------------------------------------------------------------------- settling time

def test_settles_where_the_error_enters_the_band_for_good():
    t = np.arange(6) * DT
    e = np.array([1.0, 0.5, 0.2, 0.05, 0.01, 0.0])
    assert settling_time(t, e, 0.1) == pytest.approx(3 * DT)
    m = error_metrics(t, e, MetricsParams(settle_band=0.1, steady_start=0.0, settle_hold=0.0))
    assert m["settled"] is True and m["settling_time"] == pytest.approx(3 * DT)


def test_leaving_the_band_again_resets_the_settling_time():
    t = np.arange(6) * DT
    e = np.array([1.0, 0.01, 0.5, 0.01, 0.01, 0.01])
    assert settling_time(t, e, 0.1) == pytest.approx(3 * DT)


def test_never_settles_is_none_with_settled_false():
    t = np.arange(5) * DT
    e = np.ones(5)
    assert settling_time(t, e, 0.1) is None
    m = error_metrics(t, e, MetricsParams(settle_band=0.1, settle_hold=0.0))
    assert m["settling_time"] is None and m["settled"] is False


def test_entering_the_band_only_at_the_last_sample_is_not_settling():
    t = np.arange(5) * DT
    e = np.array([1.0, 1.0, 1.0, 1.0, 0.0])
    assert settling_time(t, e, 0.1) is None
    assert error_metrics(t, e, MetricsParams(settle_band=0.1, settle_hold=0.0))["settled"] is False
    # one more in-band sample, and it has settled at the first of the two
    e2 = np.array([1.0, 1.0, 1.0, 0.0, 0.0])
    assert settling_time(t, e2, 0.1) == pytest.approx(3 * DT)


def test_relative_band_last_sample_case():
    # peak 1, band 1 %: only the last sample is inside
    t = np.arange(4) * DT
    e = np.array([1.0, 0.5, 0.2, 0.001])
    assert error_metrics(t, e, MetricsParams(settle_hold=0.0))["settled"] is False


def test_nan_samples_are_outside_the_band():
    t = np.arange(6) * DT
    e = np.array([1.0, 0.0, 0.0, 0.0, np.nan, np.nan])
    assert settling_time(t, e, 0.1) is None
    e2 = np.array([1.0, np.nan, 0.0, 0.0, 0.0, 0.0])
    assert settling_time(t, e2, 0.1) == pytest.approx(2 * DT)


def test_kernel_uses_nan_for_never():
    assert math.isnan(settling_time_k(DT, np.array([1.0, 0.0]), 0.1, 0.0))
    assert settling_time_k(DT, np.array([1.0, 0.0, 0.0]), 0.1, 0.0) == pytest.approx(DT)
    assert math.isnan(settling_time_k(DT, np.array([0.0]), 0.1, 0.0))  # one sample cannot settle


def test_settling_needs_the_hold_time_in_the_band():
    """An error that enters the band only in the last samples has not been seen to settle: it
    must stay there ``settle_hold`` seconds to the end (default 1 s)."""
    t = np.arange(6001) * DT  # 60 s
    e = np.full(6001, 1.0)
    e[-2:] = 0.001  # in the band at the last two samples only
    m = error_metrics(t, e, MetricsParams(settle_band=0.01))
    assert m["settled"] is False and m["settling_time"] is None
    assert error_metrics(t, e, MetricsParams(settle_band=0.01, settle_hold=0.0))["settled"]
    e[-101:] = 0.001  # in the band for the last 1.00 s: settled at 59 s
    m = error_metrics(t, e, MetricsParams(settle_band=0.01))
    assert m["settled"] is True and m["settling_time"] == pytest.approx(59.0)
    e[-101] = 1.0  # 0.99 s: not yet
    assert error_metrics(t, e, MetricsParams(settle_band=0.01))["settled"] is False
    # an error that sits just under the band's edge for most of the run, then leaves it once
    # near the end, settles only after that last excursion (and not in the last second)
    e = np.full(6001, 0.009)
    e[0] = 1.0
    e[5950] = 0.02
    assert error_metrics(t, e, MetricsParams(settle_fraction=0.01))["settled"] is False


# --------------------------------------------------------------------------- other metrics

def test_max_steady_before_steady_start_is_none():
    t = np.arange(100) * DT  # ends at 0.99 s
    assert max_steady(t, np.ones(100), 30.0) is None
    assert max_steady(t, np.linspace(0, 1, 100), 0.5) == pytest.approx(1.0)
    e = np.ones(100)
    e[80] = np.nan
    assert max_steady(t, e, 0.5) is None


def test_short_run_metrics_are_json_safe():
    res = synthetic(50)  # 0.49 s, all windows of the default parameters are empty
    m = tracking_metrics(res)
    assert all(m[k]["max"] is None for k in ("E_x", "E_y", "E_theta"))
    assert chattering(res) == {"tv_v": None, "tv_omega": None}
    est = estimation_metrics(res)
    assert set(est.values()) == {None}
    text = dumps_json({"tracking": m, "estimation": est})
    assert strict_loads(text)["tracking"]["E_x"]["max"] is None


def test_event_metrics_with_only_the_first_event():
    events = np.zeros(100, bool)
    events[0] = True
    ev = event_metrics(synthetic(100, events=events))
    assert ev["events"] == 1 and ev["inter_event"] == {"min": None, "mean": None, "max": None}
    assert strict_loads(dumps_json(ev))["inter_event"]["mean"] is None


def test_diverged_metrics_are_standard_json():
    res = synthetic(200, status=STATUS_DIVERGED)
    res.E[150:, 0] = np.inf
    res.E[180:, 1] = np.nan
    m = tracking_metrics(res, MetricsParams(steady_start=1.0))
    assert m["E_x"]["settled"] is False and m["E_y"]["settled"] is False
    assert m["E_y"]["iae"] is None and m["E_y"]["max"] is None
    assert m["E_x"]["iae"] == math.inf  # in memory; null in JSON
    parsed = strict_loads(dumps_json(m))
    assert parsed["E_x"]["iae"] is None and parsed["E_x"]["settling_time"] is None


# --------------------------------------------------------------------------- JSON

def test_dumps_json_never_writes_non_standard_tokens():
    obj = {"a": math.nan, "b": [math.inf, -math.inf, 1.5], "c": np.float64("nan"),
           "d": np.array([1.0, np.nan]), "e": np.int64(3), "f": np.bool_(True), 4: (1, 2),
           "g": np.float32(0.5)}
    text = dumps_json(obj)
    assert "NaN" not in text and "Infinity" not in text
    assert strict_loads(text) == {"a": None, "b": [None, None, 1.5], "c": None,
                                  "d": [1.0, None], "e": 3, "f": True, "4": [1, 2], "g": 0.5}


def test_dumps_json_rejects_unknown_objects():
    with pytest.raises(TypeError, match="cannot serialise"):
        dumps_json({"x": object()})


def test_result_save_load_round_trip_with_nulls(tmp_path):
    res = synthetic(20, status=STATUS_DEGRADED)
    res.config = {"simulation": {"max_error": math.inf}, "note": math.nan}
    res.message = "observer gain saturated"
    _, sidecar = res.save(tmp_path)
    meta = strict_loads(sidecar.read_text())
    assert meta["config"] == {"simulation": {"max_error": None}, "note": None}
    back = Result.load(tmp_path)
    assert back.status == STATUS_DEGRADED and back.finished and not back.ok
    assert back.config["note"] is None
    np.testing.assert_array_equal(back.E, res.E)
    np.testing.assert_array_equal(back.r, res.r)  # nan arrays stay in the NPZ


def test_status_properties():
    assert synthetic(3).ok and synthetic(3).finished
    assert not synthetic(3, status=STATUS_DIVERGED).finished


def test_events_csv(tmp_path):
    events = np.zeros(10, bool)
    events[[0, 3, 7]] = True
    res = synthetic(10, events=events)
    res.lost[7] = True
    res.save(tmp_path, events=True)
    rows = (tmp_path / "result_events.csv").read_text().splitlines()
    assert rows[0] == "k,t,interval,lost"
    assert [r.split(",")[0] for r in rows[1:]] == ["0", "3", "7"]
    assert rows[1].split(",")[2] == "" and float(rows[2].split(",")[2]) == pytest.approx(3 * DT)
    assert rows[3].endswith(",1")
    assert not (tmp_path / "other_events.csv").exists()
    res.save(tmp_path, stem="other")
    assert not (tmp_path / "other_events.csv").exists()


# --------------------------------------------------------------------------- permissions

@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_output_files_get_the_umask_permissions(tmp_path, mask):
    old = os.umask(mask)
    try:
        files = [write_text_atomic(tmp_path / "a.txt", "x"),
                 write_json_atomic(tmp_path / "b.json", {"v": 1})]
        files += list(synthetic(5).save(tmp_path / "run", events=True))
        files.append(tmp_path / "run" / "result_events.csv")
    finally:
        os.umask(old)
    for path in files:
        assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask, path


def test_failed_write_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "x.json"
    with pytest.raises(RuntimeError), _atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_rounding_noise_all_along_has_settled():
    """An error that is rounding noise from the start (a robot started on its reference) has
    settled at once: the relative band has a floor (metrics.SETTLE_FLOOR)."""
    from etsmc.metrics import MetricsParams, error_metrics

    t = np.arange(1001) * 0.01
    e = 1e-16 * np.sin(37.0 * t)
    m = error_metrics(t, e, MetricsParams())
    assert m["settled"] and m["settling_time"] == 0.0
