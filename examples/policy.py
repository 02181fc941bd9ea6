"""A Gymnasium policy for ``etsmc/Tracking-v0``, entered in the benchmark by its name.

``proportional(obs)`` maps an observation of the environment (:mod:`etsmc.interop.gym`: the
posture error ``E``, the time, the reference row, the last command) to an action ``(v, omega)``
with a proportional law on the error, Kanayama et al.'s form::

    v = v_r cos E_theta + k_x E_x,    omega = omega_r + v_r (k_y E_y + k_theta sin E_theta)

It runs in the environment (``python examples/policy.py`` runs one episode and prints its
return) and in the benchmark, scored on the same tasks, draws and stages as every other entry::

    PYTHONPATH=examples etsmc bench --suite quick --controller policy:proportional --out out/policy

(``docs/bench.md``, "Enter your controller"). Any callable from observation to action works:
a function, or an instance whose ``__call__`` is the policy (a trained network's forward pass).
"""

from __future__ import annotations

import math

import numpy as np

from etsmc.interop.gym import I_E, I_REF
from etsmc.reference import REF

K_X, K_Y, K_THETA = 2.0, 4.0, 3.0
"""The gains: of ``E_x`` (1/s), of ``v_r E_y`` (1/m^2), of ``v_r sin E_theta`` (1/m)."""


def proportional(obs: np.ndarray) -> np.ndarray:
    """The action ``(v, omega)`` (m/s, rad/s) for observation ``obs`` (13 values)."""
    e_x, e_y, e_theta = obs[I_E], obs[I_E + 1], obs[I_E + 2]
    v_r, omega_r = obs[I_REF + REF.v_r], obs[I_REF + REF.omega_r]
    v = v_r * math.cos(e_theta) + K_X * e_x
    omega = omega_r + v_r * (K_Y * e_y + K_THETA * math.sin(e_theta))
    return np.array([v, omega])


def main(duration: float = 20.0) -> float:
    """One episode of ``duration`` s of the environment on the article's Experiment 1 scenario;
    its return."""
    import gymnasium as gym

    import etsmc

    sc = etsmc.load_scenario("exp1_case1").replace(**{"simulation.duration": duration,
                                                      "metrics.steady_start": duration / 2})
    env = gym.make("etsmc/Tracking-v0", scenario=sc)
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(proportional(obs))
        total += reward
        done = terminated or truncated
    env.close()
    print(f"return {total:.4f}")
    return total


if __name__ == "__main__":
    main()
