"""Fly any policy in Basilisk: the env's episode rebuilt as a Basilisk scenario, the policy as a flight-software module.

``pip install "attitude-gym[bsk]"`` installs Basilisk (``bsk``); without it this package does not import.

* :mod:`attitude_gym.basilisk.policy_module`: :class:`PolicyModule`, a Basilisk Python ``SysModel`` that wraps a
  policy (the project's policy protocol ``predict``, an SB3 model, a residual policy, or a plain callable). Each
  control period it reads ``NavAttMsg``, ``AttGuidMsg`` (and on wheels ``RWSpeedMsg`` and ``RWArrayConfigMsg``),
  builds the env's observation (:mod:`attitude_gym.basilisk.observation`) and writes ``CmdTorqueBodyMsg`` or
  ``ArrayMotorTorqueMsg``.
* :mod:`attitude_gym.basilisk.guidance_modules`: the guidance Basilisk does not ship as the env runs it:
  ``orbitAxisSpin`` (dropped from Basilisk), the env's opNav camera (heading measurement, noise, field of view) and
  its search (``opNavPoint``'s ``timeOut`` per period, the spiral scan).
* :mod:`attitude_gym.basilisk.errors`: the env's sensor and actuator errors with the env's draws (star tracker and
  gyro, command delay, torque-axis misalignment), which Basilisk's modules cannot reproduce.
* :mod:`attitude_gym.basilisk.scenario`: :func:`build_scenario` and :func:`fly`: for a registered id, its kwargs
  and a seed, the Basilisk simulation of that episode (Spacecraft, ExtForceTorque or ReactionWheelStateEffector,
  SimpleNav, guidance, attTrackingError, the orbit, the initial state of the seed), and :func:`env_rollout`, the
  same episode in the env, logged the same way.
* :mod:`attitude_gym.basilisk.env_state`: the one function that reads what the scenario needs from an env.
* :mod:`attitude_gym.basilisk.evaluation`: ``agents.evaluation``'s ``Rollout`` flown in Basilisk
  (``basilisk_rollout``, the same signature as ``agents.evaluation.rollout``), and its comparison with the env's.
* ``python -m attitude_gym.basilisk fly RUN_FOLDER [--seeds S ...]`` (:mod:`attitude_gym.basilisk.__main__`): the
  run folder's ``train.py --eval-only`` report with every episode flown in Basilisk, plus the env's and
  Basilisk's trajectories over each other (``trajectories.png``) and their differences (``basilisk.json``).

Equality and its limit: with the messages equal to round-off (~1e-16), the float32 observation has the same bits
and so the policy the same action, and the trajectories agree to ~1e-13 or better. Rarely an observation entry
sits within round-off of a float32 rounding boundary and rounds the other way (seen once in 240 steps of a learned
policy): the action then differs by one float32 ulp and the trajectories by ~1e-12 (attitude) and ~1e-7 rad/s
(wheel speeds, 1e-10 of their limit) over the rest of a 120 s episode.

Example::

    from attitude_gym.agents import MRPFeedback
    from attitude_gym.basilisk import env_rollout, fly

    import gymnasium as gym

    env_id = "AttitudeGym/OrbitAxisSpin-v0"
    pd = MRPFeedback.from_env(gym.make(env_id))
    flown = fly(pd, env_id, seed=3, n_steps=60)  # in Basilisk
    ref = env_rollout(pd, env_id, seed=3, n_steps=60)  # in the env
    print(flown.max_differences(ref))  # sigma_BN, omega_BN_B ~1e-16
"""

from __future__ import annotations

INSTALL_HINT = 'attitude_gym.basilisk needs Basilisk: pip install "attitude-gym[bsk]" (the bsk wheel).'

try:
    from Basilisk.architecture import messaging as _messaging  # noqa: F401
except ImportError as _exc:  # pragma: no cover - exercised by tests/test_basilisk_flight.py with Basilisk hidden
    raise ImportError(INSTALL_HINT) from _exc

from attitude_gym.basilisk.policy_module import PolicyModule  # noqa: E402  (after the install check)
from attitude_gym.basilisk.scenario import FlightLog, Scenario, build_scenario, env_rollout, fly  # noqa: E402

__all__ = ["INSTALL_HINT", "FlightLog", "PolicyModule", "Scenario", "build_scenario", "env_rollout", "fly"]
