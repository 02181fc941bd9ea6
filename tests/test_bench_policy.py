"""etsmc bench --controller module:callable: a Gymnasium policy scored as an entry
(etsmc.bench.policy), on the environment's observation and action space."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import cli
from test_bench import _one_line_error, tiny  # noqa: F401  (the fixture, used by name)

gym = pytest.importorskip("gymnasium")

from etsmc.bench import load_suite, runner  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

POLICIES = textwrap.dedent('''
    """Policies for the tests: badly shaped, NaN, raising, failing late, diverging, recording."""
    import numpy as np
    from policy import proportional  # examples/policy.py

    SEEN = []


    def recorded(obs):
        SEEN.append(np.array(obs))
        return proportional(obs)


    def wide(obs):
        return np.zeros(3)


    def nan(obs):
        return np.array([np.nan, 0.0])


    def broken(obs):
        raise RuntimeError("no weights loaded")


    def late_nan(obs):
        return np.array([np.nan if obs[3] > 1.0 else 0.5, 0.0])


    def late_raise(obs):
        if obs[3] > 1.0:
            raise RuntimeError("lost the network")
        return np.array([0.5, 0.0])


    def runaway(obs):
        return np.array([100.0, 0.0])  # clipped to the action space's 8 m/s: leaves any path


    class Scaled:
        """A policy as an instance with __call__ (the name of its class names the entry)."""

        def __init__(self, k):
            self.k = k

        def __call__(self, obs):
            return np.array([self.k * obs[7], obs[8]])  # (v_r, omega_r) scaled


    scaled = Scaled(1.0)


    class NotAComponent:
        pass
    ''')


@pytest.fixture
def pols(tiny, monkeypatch):  # noqa: F811
    """The tiny suite, the test policies and the examples folder on the path."""
    (tiny / "mods" / "bench_policies_mod.py").write_text(POLICIES)
    monkeypatch.syspath_prepend(str(EXAMPLES))
    return tiny


def _rows(out: Path) -> dict[str, dict[str, str]]:
    lines = (out / "leaderboard.csv").read_text().splitlines()
    head = lines[0].split(",")
    return {r.split(",")[3]: dict(zip(head, r.split(","), strict=True)) for r in lines[1:]
            if r.split(",")[2] == "all"}


def test_the_example_policy_enters_through_the_cli(pols):
    out = pols / "out"
    proc = cli("bench", "--out", out, "--no-progress", "--controller", "kanayama",
               "--controller", "policy:proportional")
    assert proc.returncode == 0, proc.stderr
    rows = _rows(out)
    assert set(rows) == {"kanayama", "proportional"}
    assert rows["proportional"]["runs"] == "8" and rows["proportional"]["diverged"] == "0"
    assert int(rows["proportional"]["success"]) > 0
    md = (out / "leaderboard.md").read_text()
    assert "- `proportional`: proportional (Gymnasium policy policy:proportional)" in md
    assert json.loads((out / "bench.json").read_text())["imported"] == ["policy:proportional"]


def test_the_example_policy_runs_an_episode_of_the_environment(pols):
    import policy

    assert np.isfinite(policy.main(duration=2.0))


def test_the_policy_sees_the_environment_observation_and_gives_its_trajectory(pols):
    """A bench task's scenario run with the policy entry by etsmc.simulate, and an episode of
    etsmc/Tracking-v0 on the same scenario from the same pose driven by the same policy: the
    same observations, actions and poses (to round-off). The task has the ideal sensor: the
    environment draws its own sensor noise from reset(seed=), not the run's."""
    from etsmc import components, simulate
    from etsmc.interop.gym import TrackingEnv

    suite = load_suite("v1")
    entries, _ = runner.select_entries(suite, ["bench_policies_mod:recorded"], print)
    task = next(t for t in suite.tasks("quick") if t.name == "polyline-nominal")
    data, sc = task.scenario("recorded", entries["recorded"])
    pose = data["robot"]["initial_pose"]
    sc = sc.replace(**{"robot.initial_pose": pose})
    import bench_policies_mod as mod

    assert getattr(components.get("controller", "recorded"), "policy", None) == \
        "bench_policies_mod:recorded"
    mod.SEEN.clear()
    res = simulate(sc, checks=False)
    assert res.status == "ok" and len(res.t) == sc.simulation.n_steps + 1
    engine_obs = list(mod.SEEN)
    mod.SEEN.clear()
    env = TrackingEnv(sc)
    obs, info = env.reset(seed=0, options={"initial_pose": pose})
    poses, actions = [info["pose"]], []
    while True:
        a = mod.recorded(obs)
        actions.append(np.clip(a, env.action_space.low, env.action_space.high))
        obs, _, terminated, truncated, info = env.step(a)
        poses.append(info["pose"])
        if terminated or truncated:
            break
    seen = mod.SEEN
    # the engine computes a command at every instant, the last one included; the episode steps
    assert len(engine_obs) == len(seen) + 1 == len(res.t)
    np.testing.assert_allclose(np.array(engine_obs[:-1]), np.array(seen), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(poses), res.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.array(actions), res.V[:-1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("spec, says", [
    ("bench_policies_mod:wide", "the policy's action must be shape (2,), got shape (3,)"),
    ("bench_policies_mod:nan", "the policy's action has a non-finite value nan at index 0 (v)"),
    ("bench_policies_mod:broken", "the policy raised RuntimeError on the first observation of "
                                  "the suite: no weights loaded"),
    ("bench_policies_mod:NotAComponent", "a class must be a controller component (role = None); "
                                         "a Gymnasium policy is a function or an instance"),
    ("bench_policies_mod.np", "not an entry"),
    ("bench_policies_mod:np", "neither a controller class nor a callable policy (module)"),
])
def test_a_bad_policy_is_one_line_exit_2_before_anything_runs(pols, spec, says):
    out = pols / "out"
    line = _one_line_error(cli("bench", "--out", out, "--no-progress", "--controller", spec))
    assert says in line, line
    assert spec.split(":")[0] in line
    assert not (out / "results").exists()


def test_a_policy_that_diverges_or_fails_on_a_task_is_scored_so_and_the_bench_goes_on(pols):
    out = pols / "out"
    proc = cli("bench", "--out", out, "--no-progress", "--controller", "kanayama",
               "--controller", "bench_policies_mod:late_nan",
               "--controller", "bench_policies_mod:late_raise",
               "--controller", "bench_policies_mod:runaway")
    assert proc.returncode == 0, proc.stderr
    rows = _rows(out)
    for name in ("late_nan", "late_raise", "runaway"):
        assert rows[name]["diverged"] == rows[name]["runs"] == "8", name
    assert rows["kanayama"]["diverged"] == "0"
    # a NaN action stops the run as singular (status 3), a huge one leaves max_error (2)
    status = lambda name: {r[json.loads(p.read_text())["columns"].index("status")]
                           for p in (out / "results" / name).glob("*.json")
                           for r in json.loads(p.read_text())["rows"]}
    assert status("late_nan") == {3}
    assert status("runaway") == {2}
    failed = json.loads((out / "results" / "late_raise" / "circle-nominal.json").read_text())
    assert failed["error"] == "RuntimeError: lost the network"
    assert "- `late_raise` on `circle-nominal`: RuntimeError: lost the network" in \
        (out / "leaderboard.md").read_text()


def test_a_policy_instance_enters_by_its_class_name_and_in_worker_processes(pols):
    one, two = pols / "one", pols / "two"
    args = ("--no-progress", "--controller", "bench_policies_mod:scaled",
            "--controller", "policy:proportional")
    assert cli("bench", "--out", one, *args).returncode == 0
    proc = cli("bench", "--out", two, "--workers", "2", *args)
    assert proc.returncode == 0, proc.stderr
    assert set(_rows(one)) == {"scaled", "proportional"}
    for name in ("leaderboard.md", "leaderboard.csv"):
        assert (two / name).read_text() == (one / name).read_text()


def test_the_action_space_is_the_environments(pols):
    """The policy component packs the bounds of the environment's action space for the task's
    scenario: the actuator's body limits where it has them, else the environment's defaults."""
    import etsmc
    from etsmc.components.contract import Context
    from etsmc.interop.gym import OMEGA_MAX, V_MAX, action_space

    runner.import_entry("bench_policies_mod:runaway")
    cls = etsmc.components.get("controller", "runaway")
    sc = etsmc.load_scenario("exp1_case1")
    assert list(cls().pack(Context.of(sc))) == [V_MAX, OMEGA_MAX]
    etsmc.components.check_component(cls)  # the wrapper meets the contract of a controller
    limited = sc.replace(actuator={"kind": "limited", "v_max": 1.5, "omega_max": 2.5})
    assert list(cls().pack(Context.of(limited))) == [1.5, 2.5]
    assert list(action_space(limited).high) == [1.5, 2.5]
