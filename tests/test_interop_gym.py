"""Gymnasium adapter (etsmc.interop.gym): etsmc/Tracking-v0 passes Gymnasium's checker, the
article's controller as a policy reproduces etsmc.simulate inside it, the reward is the
documented cost, and seeding is reproducible."""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
import warnings
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import etsmc  # noqa: E402
from etsmc.interop.gym import ENV_ID, TrackerPolicy, TrackingEnv  # noqa: E402
from etsmc.metrics import control_energy  # noqa: E402


def episode(env, policy, seed=0, **reset):
    obs, info = env.reset(seed=seed, **reset)
    poses, rewards, sent = [info["pose"]], [], []
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs))
        poses.append(info["pose"])
        rewards.append(r)
        sent.append(info["sent"])
        if terminated or truncated:
            return np.array(poses), np.array(rewards), np.array(sent), terminated


def test_check_env_passes_for_the_registered_environment():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, scenario="exp2_proposed_et", start_spread=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # advice on unbounded / unnormalised boxes
        check_env(env.unwrapped)
    assert env.observation_space.shape == (13,)


def test_policy_reproduces_simulate_and_the_return_is_the_documented_cost():
    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 5.0})
    env = TrackingEnv(sc, effort_weight=0.5, transmission_cost=0.01)
    poses, rewards, sent, terminated = episode(env, TrackerPolicy(sc))
    res = etsmc.simulate(sc, checks=False)
    assert not terminated and len(poses) == len(res.t)
    assert float(np.max(np.abs(poses - res.q))) < 1e-9
    dt = sc.simulation.dt
    iae = np.sum(np.abs(res.E[:-1, 0]) + np.abs(res.E[:-1, 1])) * dt
    energy = control_energy(res.V_applied, dt)  # (4.9), over the applied steps
    expected = -(iae + 0.5 * energy + 0.01 * sent.sum())
    assert math.isclose(rewards.sum(), expected, rel_tol=1e-9)
    assert sent[0] and sent.sum() == len(sent)  # every-step triggering: a new command each step


def test_event_triggered_policy_transmits_at_the_events():
    sc = etsmc.load_scenario("exp2_proposed_et").replace(**{"simulation.duration": 3.0})
    env = TrackingEnv(sc)
    _, _, sent, _ = episode(env, TrackerPolicy(sc))
    res = etsmc.simulate(sc, checks=False)
    assert np.array_equal(sent, res.event[:-1])
    assert 0 < sent.sum() < len(sent)


def test_seeding_and_the_random_start():
    env = TrackingEnv("exp1_case1", start_spread=0.5)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    _, info = env.reset(options={"initial_pose": (1.0, 2.0, 0.5)})
    assert np.array_equal(info["pose"], [1.0, 2.0, 0.5])
    with pytest.raises(ValueError, match=r"^options: "):
        env.reset(options={"initial_pose": (1.0, 2.0)})


def test_policy_restarts_with_a_new_episode():
    env = TrackingEnv(etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.5}))
    policy = TrackerPolicy("exp1_case1")
    first = episode(env, policy)[0]
    second = episode(env, policy)[0]
    assert np.array_equal(first, second)


def test_action_limits_and_bad_arguments():
    env = TrackingEnv("exp1_case1", v_max=1.0, omega_max=0.5)
    assert np.array_equal(env.action_space.high, [1.0, 0.5])
    env.reset(seed=0)
    obs, _, _, _, _ = env.step(np.array([10.0, -10.0]))
    assert np.array_equal(obs[11:], [1.0, -0.5])  # the last command: clipped to the limits
    limited = TrackingEnv(etsmc.load_scenario("exp1_case1").replace(
        actuator={"kind": "limited", "v_max": 2.0, "omega_max": 1.0}))
    assert np.array_equal(limited.action_space.high, [2.0, 1.0])
    with pytest.raises(ValueError, match=r"^v_max: "):
        TrackingEnv("exp1_case1", v_max=-1.0)
    with pytest.raises(ValueError, match=r"^obs: "):
        TrackerPolicy("exp1_case1")(np.zeros(5))


def test_gymnasium_order_rules():
    from gymnasium.error import ResetNeeded

    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.03})
    env = TrackingEnv(sc)
    with pytest.raises(ResetNeeded, match=r"^step: no episode has started; call reset\(\)"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[3] for _ in range(3)]
    assert ends == [False, False, True]
    with pytest.raises(ResetNeeded, match=r"^step: the episode was truncated after 3 steps"):
        env.step(np.zeros(2))
    env.reset(options={"initial_pose": (500.0, 0.0, 0.0)})
    assert env.step(np.zeros(2))[2]  # terminated: |E| above max_error
    with pytest.raises(ResetNeeded, match=r"^step: the episode terminated at t = 0.01 s"):
        env.step(np.zeros(2))
    obs, _ = env.reset(seed=0)  # a reset starts a new episode
    assert env.step(np.zeros(2))[0].shape == obs.shape


def test_a_bad_action_is_refused_and_the_episode_goes_on():
    env, ref = TrackingEnv("exp1_case1"), TrackingEnv("exp1_case1")
    for e in (env, ref):
        e.reset(seed=0)
        e.step(np.array([0.5, 0.0]))
    for action, message in (([math.nan, 0.0], r"^action: non-finite value nan at index 0 \(v\)"),
                            (np.zeros(3), r"^action: expected shape \(2,\), got shape \(3,\)$"),
                            (np.zeros((1, 2)), r"^action: expected shape \(2,\), got shape "),
                            ("go", r"^action: expected numbers of shape \(2,\), got 'go'")):
        with pytest.raises(ValueError, match=message):
            env.step(action)
    a, b = env.step(np.array([0.3, 0.1])), ref.step(np.array([0.3, 0.1]))
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]


def test_rgb_array_rendering_and_check_env_in_that_mode():
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, scenario="exp1_case1", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 480, 3) and first.dtype == np.uint8
    for _ in range(50):
        env.step(np.array([2.0, 1.0]))
    later = env.render()
    assert np.abs(first.astype(int) - later).sum() > 0  # the robot moved, its trail grew
    assert env.unwrapped.metadata["render_fps"] == 60  # dt = 0.01 s: 100 steps/s, capped
    env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(gym.make(ENV_ID, scenario="exp1_case1", render_mode="rgb_array").unwrapped)


def test_human_rendering_needs_a_display(monkeypatch):
    import etsmc.interop.gym as module

    assert "human" not in TrackingEnv("exp1_case1").metadata["render_modes"]  # headless here
    with pytest.raises(ValueError, match=r"^render_mode: 'human' needs a display"):
        TrackingEnv("exp1_case1", render_mode="human")
    # where a display exists: a window redrawn at reset and at every step
    import matplotlib.pyplot as plt

    pauses = []
    monkeypatch.setattr(module, "_display", lambda: True)
    monkeypatch.setattr(plt, "pause", pauses.append)
    env = TrackingEnv(etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": 0.05}),
                      render_mode="human")
    assert env.metadata["render_modes"] == ["human", "rgb_array"]
    env.reset(seed=0)
    env.step(np.zeros(2))
    assert env.render() is None and len(pauses) == 3 and pauses[0] == pytest.approx(1 / 60)
    assert plt.get_fignums()  # the window (the test starts with none open: tests/conftest.py)
    env.close()
    assert not plt.get_fignums()  # closed with the environment


def _entry_point():
    pyproject = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    (name, value), = pyproject["project"]["entry-points"]["gymnasium.envs"].items()
    return metadata.EntryPoint(name=name, value=value, group="gymnasium.envs")


def test_the_gymnasium_entry_point_registers_the_environment(monkeypatch):
    """The entry point as Gymnasium's plugin loader (0.26-0.29) ran it: loaded, then called
    inside the namespace named by its key, with nothing registered yet."""
    from gymnasium.envs import registration

    ep = _entry_point()
    assert (ep.name, ep.value) == ("etsmc", "etsmc.interop.gym:register")
    monkeypatch.setattr(registration, "registry", {k: v for k, v in gym.registry.items()
                                                   if k != ENV_ID})
    monkeypatch.setattr(gym, "registry", registration.registry)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Gymnasium warns about a plugin overriding a namespace
        with registration.namespace(ep.name):
            ep.load()()
    assert ENV_ID in registration.registry
    assert registration.registry[ENV_ID].entry_point == "etsmc.interop.gym:TrackingEnv"


def test_gym_make_with_the_module_prefix_registers_without_an_import():
    code = ("import gymnasium as gym; env = gym.make('etsmc.interop.gym:etsmc/Tracking-v0', "
            "scenario='exp1_case1'); print(env.unwrapped.scenario.name)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and p.stdout.strip() == "exp1_case1", p.stderr[-2000:]
