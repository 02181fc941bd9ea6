"""Gymnasium adapter (etsmc.interop.gym): etsmc/Tracking-v0 passes Gymnasium's checker, the
article's controller as a policy reproduces etsmc.simulate inside it, the reward is the
documented cost, and seeding is reproducible."""

from __future__ import annotations

import math
import warnings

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
