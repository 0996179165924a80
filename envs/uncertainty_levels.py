"""The documented perturbation levels of the uncertainty options, and the robust (domain-randomised) training distribution.

Each family of ``envs.uncertainty``'s options has two levels (the wheel failure four, one per mechanism), chosen from
the physics of this 50 kg class spacecraft (inertia 7-10 kg m^2, torque limit 0.05 N m, control period 1 s, LEO at
400-800 km):

* inertia (``inertia_randomization``): principal moments x U(1 - a, 1 + a); +-10 % (a mass model before the
  spacecraft is measured), +-20 % (propellant, deployed appendages, a grossly wrong model; near the largest spread
  for which every draw of the moments 7.0, 9.0, 10.0 kg m^2 stays a physical body: (I1 + I2)(1 - a) >= I3 (1 + a)
  holds up to a = 0.23).
* disturbance (``disturbance_torque_randomization``): a constant unknown body torque in a ball of radius 1e-5 N m
  (the gravity gradient in this orbit, ``1.5 n^2 |I_i - I_j|`` ~ 6e-6 N m with n = 1.1e-3 rad/s and a 3 kg m^2
  spread, plus ~1e-6 N m of solar pressure, drag and residual magnetic torque) and 1e-4 N m (10x: a 1 A m^2
  residual dipole, a leaking thruster); 1e-4 N m is 0.2 % of the torque limit.
* sensor noise (``attitude_noise_deg``, ``gyro_noise_std``, ``gyro_bias_std``, one navigation suite per level):
  a 10 arcsec star tracker with a tactical-grade gyro (1e-5 rad/s per 1 s sample, ARW 0.034 deg/sqrt(h); bias
  5e-6 rad/s, 1 deg/h); a 1 arcmin tracker with a MEMS gyro (5e-5 rad/s per sample, ARW 0.17 deg/sqrt(h); bias
  5e-5 rad/s, 10 deg/h).
* misalignment (``actuator_misalignment_deg``): 0.5 deg 1-sigma per axis (a mounting tolerance), 2 deg (an
  uncalibrated or shifted actuator).
* delay (``control_delay``): 1 and 2 control periods (1 s, 2 s) between the measurement and the torque.
* wheel failure (``wheel_failure_probability`` 1, wheel mode only: every episode loses one wheel), one level per
  mechanism, since what decides the outcome is the momentum stranded in the dead wheel (it keeps its absolute spin
  momentum) and what the three others must still hold (``agents.wheel_failure``'s momentum-feasibility bound):

  - *moderate*: a random wheel at U(0, 150 s), during or after the slew: the mixture of the three below (the robust
    training distribution's, and the level of issue 27's goal);
  - *early*: a random wheel at U(0, 1 s) (``wheel_failure_window`` 1 s): the slew flown on three wheels from the
    start, with almost nothing stranded (the wheels start below ``max_initial_wheel_speed``): a degraded slew;
  - *loaded*: the most-loaded wheel at its peak speed, the GNC worst case: per seed, the wheel and the time of the
    largest ``|Omega_i| / Omega_max,i`` of that seed's nominal episode under the reference law (MRP PD on the
    minimum-norm map), passed at reset as the options ``failed_wheel`` and ``failure_time``
    (``agents.wheel_failure.loaded_failures``; the decision, scheduled rather than triggered in the kernel, and
    why, is that module's docstring: every controller meets the same failure on a seed). Its env kwargs alone
    would draw a moderate failure: the level is the kwargs plus the schedule (``Family.scheduled``);
  - *settled*: a random wheel at U(150 s, 300 s) (``wheel_failure_window`` (150, 300)): after the slew, on the
    reference, with the settled momentum stranded; a failure at or after 299 s takes effect after the registered
    300 s episode.

The robust training distribution (``robust_env_kwargs``, ``python train.py --robust``) turns on the moderate level
of every family whose value the flight software cannot know, all at once in every episode: inertia, disturbance,
sensor noise and misalignment, and on wheels a failure in half of the episodes (``wheel_failure_probability``
0.5, so the policy also learns the four-wheel case it flies most of the time). Decisions:

* The control delay is not in it. A latency is a property of the avionics that the designer measures and designs
  for (a classical law is tuned for it, as the benchmark's retuned laws are), not an unknown of the flight; and the
  env's delay is one value per env, so a mixture would need per-episode delays. A controller for a known latency is
  trained with it, seeing the commands still in flight: ``--robust --env-kwargs control_delay:1 observe_action:True``
  (the previous command is the one applied next with a one-period delay, so the state is Markov again); the
  benchmark flies such a run on its own delay row only.
* All families at once, not one per episode: a real spacecraft has all these errors together, and each benchmark
  row (one family alone) is then a milder case than the training one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from attitude_gym.envs.uncertainty import UNCERTAINTY_LIMITS

__all__ = ["FAMILIES", "LEVELS", "ROBUST_FAMILIES", "Family", "is_wheel_env", "registered_id", "robust_env_kwargs", "task_kwargs"]

#: the two documented levels of every family but the wheel failure, mildest first (each family's own: ``Family.levels``)
LEVELS = ("moderate", "severe")


@dataclass(frozen=True)
class Family:
    """One perturbation family: its name and short key, the env kwargs of each level (in order), what each stands for, wheels only.

    ``scheduled``: the levels whose failure is set per seed at reset from the seed's nominal episode
    (``agents.wheel_failure.loaded_failures``) on top of their env kwargs.
    """

    name: str
    key: str
    levels: dict[str, dict[str, Any]]
    meaning: dict[str, str] = field(default_factory=dict)
    wheels_only: bool = False
    scheduled: tuple[str, ...] = ()


FAMILIES: tuple[Family, ...] = (
    Family(
        "inertia",
        "inertia",
        {"moderate": {"inertia_randomization": 0.1}, "severe": {"inertia_randomization": 0.2}},
        {"moderate": "moments +-10 %", "severe": "moments +-20 %"},
    ),
    Family(
        "disturbance",
        "disturbance",
        {"moderate": {"disturbance_torque_randomization": 1e-5}, "severe": {"disturbance_torque_randomization": 1e-4}},
        {"moderate": "|d| <= 1e-5 N m (gravity gradient class)", "severe": "|d| <= 1e-4 N m (10x)"},
    ),
    Family(
        "sensor noise",
        "sensor",
        {
            "moderate": {"attitude_noise_deg": 10.0 / 3600.0, "gyro_noise_std": 1e-5, "gyro_bias_std": 5e-6},
            "severe": {"attitude_noise_deg": 1.0 / 60.0, "gyro_noise_std": 5e-5, "gyro_bias_std": 5e-5},
        },
        {
            "moderate": "10 arcsec tracker, tactical gyro (1e-5 rad/s noise, 5e-6 rad/s bias)",
            "severe": "1 arcmin tracker, MEMS gyro (5e-5 rad/s noise, 5e-5 rad/s bias)",
        },
    ),
    Family(
        "misalignment",
        "misalignment",
        {"moderate": {"actuator_misalignment_deg": 0.5}, "severe": {"actuator_misalignment_deg": 2.0}},
        {"moderate": "0.5 deg per axis", "severe": "2 deg per axis"},
    ),
    Family(
        "delay",
        "delay",
        {"moderate": {"control_delay": 1}, "severe": {"control_delay": 2}},
        {"moderate": "1 control period (1 s)", "severe": "2 control periods (2 s)"},
    ),
    Family(
        "wheel failure",
        "wheel-failure",
        {
            "moderate": {"wheel_failure_probability": 1.0},
            "early": {"wheel_failure_probability": 1.0, "wheel_failure_window": 1.0},
            "loaded": {"wheel_failure_probability": 1.0},
            "settled": {"wheel_failure_probability": 1.0, "wheel_failure_window": (150.0, 300.0)},
        },
        {
            "moderate": "a random wheel lost at U(0, 150 s)",
            "early": "a random wheel lost within the first second: a degraded slew",
            "loaded": "the most-loaded wheel lost at its peak speed (the reference PD's nominal episode): the worst case",
            "settled": "a random wheel lost at U(150 s, 300 s), on the reference",
        },
        wheels_only=True,
        scheduled=("loaded",),
    ),
)
FAMILY_BY_NAME = {f.name: f for f in FAMILIES}
#: the families of the robust training distribution, at their moderate level (the delay is left out: see above)
ROBUST_FAMILIES = ("inertia", "disturbance", "sensor noise", "misalignment", "wheel failure")
#: the robust distribution's wheel failure: half of the episodes lose a wheel
ROBUST_WHEEL_FAILURE_PROBABILITY = 0.5


def registered_id(env_id: str) -> str:
    """``env_id`` without the ``"module:"`` prefix that ``gymnasium.make`` accepts (the module imported first, as it does).

    Raises:
        ValueError: ``env_id`` is not a registered Gymnasium id (or its module cannot be imported).
    """
    import importlib

    import gymnasium as gym

    name = env_id
    if isinstance(env_id, str) and ":" in env_id:
        module, name = env_id.split(":", 1)
        try:
            importlib.import_module(module)
        except ImportError as exc:
            raise ValueError(f"env_id: {env_id!r} names module {module!r}, which cannot be imported ({exc}).") from None
    if name not in gym.registry:
        raise ValueError(f"env_id: {env_id!r} is not a registered env id; give one of attitude_gym.envs.ENV_IDS or your own registered id.")
    return name


def is_wheel_env(env_id: str, env_kwargs: dict[str, Any] | None = None) -> bool:
    """Whether ``env_id`` with ``env_kwargs`` flies reaction wheels (a wheel id, or ``actuator="wheels"``).

    ``env_id`` may carry the ``"module:"`` prefix ``gymnasium.make`` accepts (``"attitude_gym.envs:AttitudeGym/..."``).

    Raises:
        ValueError: ``env_id`` is not a registered Gymnasium id.
    """
    from attitude_gym.envs import WHEEL_ENV_IDS

    return registered_id(env_id) in WHEEL_ENV_IDS or (env_kwargs or {}).get("actuator") == "wheels"


def robust_env_kwargs(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The env kwargs of the robust training distribution for ``env_id`` with the task's ``env_kwargs``."""
    wheels = is_wheel_env(env_id, env_kwargs)
    out: dict[str, Any] = {}
    for name in ROBUST_FAMILIES:
        family = FAMILY_BY_NAME[name]
        if family.wheels_only and not wheels:
            continue
        out.update(family.levels["moderate"])
    if wheels:
        out["wheel_failure_probability"] = ROBUST_WHEEL_FAILURE_PROBABILITY
    return out


def task_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``env_kwargs`` without its uncertainty options: the task a run flies, to which a benchmark row adds its own."""
    return {k: v for k, v in env_kwargs.items() if k not in UNCERTAINTY_LIMITS and k != "inertia_randomization"}
