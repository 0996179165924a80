"""The env arguments, grouped and typed: every field declared once with its default, unit, range and doc.

``AttitudeCore`` (``attitude_gym.envs.core``) takes the flat keyword arguments that ``gym.make`` passes (every name
it accepted before stays) and groups them into the frozen dataclasses below (``EnvConfig.from_kwargs``); its
signature, its docstring's argument list, ``LIMITS`` and the README's Limits table (``limits_table``) are
generated from these declarations. The core checks each value against its declared range when it is built. An
actuator's own arguments are declared with ``arg`` by the actuator (its ``Arguments``, e.g.
``attitude_gym.envs.wheels.WheelArguments``), a task's by its core class.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from attitude_gym.envs.arguments import arg
from attitude_gym.envs.dynamics import MAX_RATE_DT

__all__ = [
    "DEFAULT_INERTIA",
    "LIMITS",
    "ActuatorConfig",
    "EnvConfig",
    "ObservationConfig",
    "RewardConfig",
    "SpacecraftConfig",
    "UncertaintyConfig",
    "arg",
    "limits_table",
]

#: Nominal inertia of a 50 kg class microsatellite [kg m^2], deliberately not diagonal.
DEFAULT_INERTIA = np.array([[10.0, 0.2, -0.1], [0.2, 9.0, 0.15], [-0.1, 0.15, 7.0]])


@dataclass(frozen=True)
class SpacecraftConfig:
    """The body, its torque limit, the integration and the disturbances."""

    inertia: Any = arg(
        DEFAULT_INERTIA,
        "kg m^2",
        "symmetric, positive definite, physical, principal moments in [1e-4, 1e5]",
        "nominal inertia tensor (3, 3)",
        limit=("inertia", (1e-4, 1e5)),
    )
    max_torque: Any = arg(
        0.05, "N m", "(0, 100], scalar or (3,)", "per-axis torque limit; action 1 maps to it", limit=("max_torque", 100.0)
    )
    dt: float = arg(0.1, "s", "[1e-4, 10]", "RK4 integration step", limit=("dt", (1e-4, 10.0)))
    control_period: float = arg(
        1.0,
        "s",
        "(0, 3600], a whole number (at most 10,000) of dt",
        "env step; the torque is held constant over it",
        limit=("control_period", 3600.0),
    )
    max_initial_rate: float = arg(
        0.02,
        "rad/s",
        "[0, 0.25 / dt] (half the RK4's accurate range)",
        "initial body rates are uniform in the ball of this radius",
        limit=("commanded_rate_dt", MAX_RATE_DT / 2.0),
    )
    inertia_randomization: float = arg(0.0, "-", "[0, 1)", "each principal moment is scaled by U(1 - a, 1 + a) at reset")
    max_torque_randomization: float = arg(0.0, "-", "[0, 1)", "each axis' torque limit is scaled by U(1 - b, 1 + b) at reset")
    disturbance_torque: Any = arg((0.0, 0.0, 0.0), "N m", "(3,), entries within +-100", "constant body disturbance torque")
    disturbance_torque_std: float = arg(0.0, "N m", "[0, 100]", "standard deviation of a random body torque drawn each step")
    gravity_gradient: bool = arg(False, "-", "True or False", "whether to apply the gravity-gradient torque")


@dataclass(frozen=True)
class RewardConfig:
    """The weights of the reward's terms (ARCHITECTURE.md, "The step")."""

    attitude_weight: float = arg(1.0, "-", "[0, 1000]", "w_att of the attitude term", limit=("weight", 1e3))
    attitude_exponent: float = arg(0.5, "-", "(0, 2]", "exponent p of the attitude term")
    rate_weight: float = arg(0.1, "-", "[0, 1000]", "w_rate of the rate term")
    control_weight: float = arg(0.01, "-", "[0, 1000]", "w_ctrl of the control (effort) term")
    action_rate_weight: float = arg(0.0, "-", "[0, 1000]", "w_du of the action-rate term (the action's changes)")


@dataclass(frozen=True)
class ObservationConfig:
    """How the guidance message and the extra entries are observed (``attitude_gym.envs.observation``)."""

    rate_scale: float = arg(0.5, "rad/s", "> 0", "rates are divided by this in the observation and the reward")
    accel_scale: float = arg(0.01, "rad/s^2", "> 0", "reference accelerations are divided by this in the observation")
    observation_scaling: str = arg("hybrid", "-", '"hybrid", "linear" or "sqrt"', "the map of the guidance entries")
    observe_action: bool = arg(False, "-", "True or False", "whether the observation ends with the previous action")
    observe_error_integral: bool = arg(
        False,
        "-",
        "True or False",
        "whether the observation ends with the conditional integral of sigma_BR (3 entries, after the previous action)",
    )
    integral_gate_deg: float = arg(2.0, "deg", "(0, 180]", "attitude error below which the integral runs")
    integral_time: float = arg(100.0, "s", "(0, 1e6]", "time scale of the integral's observation", limit=("integral_time", 1e6))


@dataclass(frozen=True)
class ActuatorConfig:
    """The actuator (``attitude_gym.envs.actuators``) and its own arguments (its ``Arguments``; ``None``: the default).

    Every registered actuator's arguments are env arguments; another actuator's, given, are a ``ValueError``.
    """

    actuator: str = arg("torque", "-", "a key of envs.actuators.ACTUATORS", '"torque" (body torque) or "wheels" (reaction wheels)')
    arguments: Mapping[str, Any] = field(default_factory=dict, metadata={"actuators": True})


@dataclass(frozen=True)
class UncertaintyConfig:
    """The uncertainty options (``attitude_gym.envs.uncertainty``): all off by default and hidden from the controllers."""

    disturbance_torque_randomization: float = arg(0.0, "N m", "[0, 100]", "radius of the ball of a constant torque drawn per episode")
    attitude_noise_deg: float = arg(0.0, "deg", "[0, 180]", "star-tracker noise, 1-sigma per axis")
    gyro_noise_std: float = arg(0.0, "rad/s", "[0, 1]", "gyro noise per step, 1-sigma per axis")
    gyro_bias_std: float = arg(0.0, "rad/s", "[0, 1]", "gyro bias per episode, 1-sigma per axis")
    actuator_misalignment_deg: float = arg(0.0, "deg", "[0, 180]", "1-sigma per axis of the torque-axis / wheel-axis rotation")
    control_delay: int = arg(0, "control periods", "0 to 3 (an integer)", "how late the action is applied")
    control_delay_max: int | None = arg(
        None, "control periods", "None or control_delay to 3 (an integer)", "per episode, the delay is uniform in control_delay .. this"
    )
    wheel_failure_probability: float = arg(0.0, "-", "[0, 1], wheels only", "probability per episode that one wheel fails")
    wheel_failure_window: float | tuple[float, float] | None = arg(
        None,
        "s",
        "(0, 1e7], or a pair (start, end) with 0 <= start < end <= 1e7; None: 150 control periods",
        "the failure time is U(0, window), or U(start, end)",
    )


@dataclass(frozen=True)
class EnvConfig:
    """Every argument of ``AttitudeCore`` but the task's, grouped."""

    spacecraft: SpacecraftConfig = field(default_factory=SpacecraftConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)

    @classmethod
    def from_kwargs(cls, kwargs: Mapping[str, Any]) -> EnvConfig:
        """The groups of the flat keyword arguments ``kwargs`` (unset ones at their defaults); ``TypeError`` for an unknown name."""
        names = [name for name, _, _ in fields()]
        unknown = sorted(set(kwargs) - set(names))
        if unknown:
            raise TypeError(f"unexpected keyword arguments {unknown}; the arguments are {names}.")
        own = {name for cls_ in _actuators() for name in _names(cls_.Arguments)}
        groups: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            group: Any = f.default_factory
            values = {g.name: kwargs[g.name] for g in dataclasses.fields(group) if g.name in kwargs}
            if group is ActuatorConfig:
                values["arguments"] = {k: v for k, v in kwargs.items() if k in own}
            groups[f.name] = group(**values)
        return cls(**groups)


def _actuators() -> list[Any]:
    from attitude_gym.envs.actuators import ACTUATORS  # the registry imports this module (its arguments use ``arg``)

    return list(ACTUATORS.values())


def _names(group: Any) -> list[str]:
    return [f.name for f in dataclasses.fields(group)]


def fields(group: Any = EnvConfig, *, actuators: bool = True) -> Iterator[tuple[str, dataclasses.Field[Any], Any]]:
    """``(name, field, default)`` of every flat argument of ``group`` (and every registered actuator's), in declaration order."""
    for f in dataclasses.fields(group):
        factory: Any = f.default_factory
        if group is EnvConfig:
            yield from fields(factory, actuators=actuators)
        elif f.metadata.get("actuators"):
            for actuator in _actuators() if actuators else []:
                yield from fields(actuator.Arguments)
        else:
            yield f.name, f, f.default if factory is dataclasses.MISSING else factory()


def parameters() -> list[inspect.Parameter]:
    """The flat arguments as keyword-only parameters with their declared defaults (``AttitudeCore``'s signature)."""
    return [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default) for name, _, default in fields()]


def args_doc(indent: str = "        ") -> str:
    """The arguments' docs (``name: doc [unit], accepted; default``), one per line, for a docstring."""
    lines = []
    for name, f, default in fields():
        m = f.metadata
        unit = "" if m["unit"] == "-" else f" [{m['unit']}]"
        shown = "the nominal microsatellite" if name == "inertia" else repr(default)
        lines.append(f"{indent}{name}: {m['doc']}{unit}; {m['accepted']}; default {shown}.")
    return "\n".join(lines)


def limits_table() -> str:
    """The Limits table (markdown): every argument, what it accepts, its unit and default."""
    rows = ["| argument | accepted | unit | default | meaning |", "|---|---|---|---|---|"]
    for name, f, default in fields():
        m = f.metadata
        shown = "see `DEFAULT_INERTIA`" if name == "inertia" else f"`{default!r}`"
        rows.append(f"| `{name}` | {m['accepted']} | {m['unit']} | {shown} | {m['doc']} |")
    return "\n".join(rows)


def _limits() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for _, f, _ in fields(actuators=False):  # an actuator's ranges are its own (envs.wheels.WHEEL_LIMITS)
        if f.metadata.get("limit") is not None:
            key, bound = f.metadata["limit"]
            out[key] = bound
    return out


#: The accepted ranges of the spacecraft, reward and observation arguments, from the declarations above (beyond
#: them a step would be inaccurate, overflow or take minutes): principal moments of inertia [kg m^2]; torque limit and
#: disturbance torques [N m]; RK4 step dt [s]; control period [s]; |rate| dt [rad] of the commanded rates and of
#: max_initial_rate (half the RK4's accurate range); reward weights; integral time scale [s]. Also: integration steps
#: per env step, and |omega_BN_B| dt [rad] of a reset state and of every RK4 step (the RK4's accurate range).
LIMITS: dict[str, Any] = {**_limits(), "substeps": 10_000, "rate_dt": MAX_RATE_DT}
