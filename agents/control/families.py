"""The classical controller families: how a point of design parameters makes gains, how gains make a controller, and their records.

Families (:class:`ControllerFamily`), searched by :func:`agents.control.tuning.grid_search`:

* :data:`PD` (:class:`agents.MRPFeedback`): the settling time and damping ratio of
  :func:`agents.control.mrp_feedback.gains_from_settling_time` fix ``K`` [N m] and ``P`` [N m s].
* :data:`STEERING` (:class:`agents.MRPSteering`): the same two parameters fix ``K1`` [rad/s] and the
  servo's ``P`` [N m s] (:func:`agents.control.mrp_steering.steering_gains_from_settling_time`: the
  small-error loop is that PD), times the slew rate limit ``omega_max_deg`` [deg/s] and the servo's
  integral time ``integral_time`` [s] (``Ki = P / T_i`` [N m]; ``None``: no integral), with the
  integral's torque bounded to ``INTEGRAL_TORQUE_FRACTION`` of the smallest torque limit
  (``integral_limit = 0.2 min_j tau_j / Ki`` [rad], ``tau`` from :func:`torque_authority`); ``K3 = 0``.

Reaction wheels (decisions). The gains come from the inertia the law itself assumes,
``agents.control.mrp_feedback.wheel_setup(env)[1]`` (``[I_env] - sum Js g g^T`` on a wheel env, the
nominal inertia in torque mode), so the design point means the same closed loop as the law's own
model. The torque limit the steering integral is bounded against is what the wheels can exert on
each body axis ``j``, ``tau_j = sum_i u_max,i |g_ij|`` [N m] (every motor at its limit with the sign of
its axis' component: the largest body torque along ``j``); the env's ``max_torque`` is unused in
wheel mode. PD's grid is the torque mode's (its best point on both wheel ids, 30 s and 0.9, is inside
it). Steering's torque-mode grid put the best wheel point on three edges (settling time 25 s, damping
0.7, rate limit 8 deg/s: the wheels' torque authority is about half the torque mode's and their momentum
caps the slew near 0.05 rad/s, so softer, less damped loops win), so on a wheel env it searches
``wheel_axes`` (3 x 3 x 6 x 5): settling times 15 .. 40 s, damping ratios 0.55 .. 0.9, rate limits
16 .. 512 deg/s, integral times none, 2.5 .. 30 s. Measured (``experiments/wheel_baselines.py``; the
rate-limit line at 25 s, 0.7 and the best integral time by hand): 25 s and 0.7 are inside on both ids,
the integral time is 5 s on OpNavPointWheels and 2.5 s on OrbitAxisSpinWheels (the low edge, but flat:
5 s returns 0.004 less). The rate limit kept rising to the top of the narrower grids: on
OrbitAxisSpinWheels -40.55, -40.02, -39.76, -39.69, -39.81 at 32, 64, 128, 256 and 1e4 deg/s
(OpNavPointWheels -26.36, -26.24, -26.21, -26.20, -26.20: flat from 128 deg/s, within 0.01), so the
grid goes to 512 deg/s, past OrbitAxisSpinWheels' maximum (the grid's best there: 256 deg/s). The
wheels cap the body rate near 3 deg/s, so the limit does not bind in the slew; it shapes
``(2 omega_max / pi) atan(pi K1 sigma / (2 omega_max))`` at large errors, which tends to the unlimited
law ``K1 sigma``.

Fault-tolerant wheel laws (:data:`FDI_FAMILIES`, wheel envs only): :data:`PD_FDI` and :data:`STEERING_FDI`
are PD and steering on the L-infinity (minimax) wheel map (``allocation="minimax"``,
:mod:`agents.control.allocation`) inside the wheel fault detection, isolation and reallocation of
:class:`agents.control.fault_detection.WheelFaultDetection` (its default threshold and persistence). They
have their base family's design parameters and gains (``gains_of``): a run reuses its tuned PD or
steering record for them, so a column shows what FDI and L-infinity add to the same loop; a grid search
of them searches the base's grid with the FDI in the loop. :data:`FAMILIES` stays the two base laws (the
bases a residual may sit on).

Units of ``Ki``: PD's integral gain (mrpFeedback) is in [1/s], steering's (rateServoFullNonlinear)
in [N m]; each family's gains carry their own law's units.

A tuning record (``{name}_tuning.json`` in a run folder) nests what it holds::

    {"mode": "grid" | "rule", "seeds": [...], "gains": {...}, "point": {...}, "mean_return": ..., "table": [...]}

Records written before the nesting had the gains and the point at the top level; :func:`read_record`
reads both (the one place that knows which keys of a record are not gains).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from attitude_gym.agents.control.fault_detection import WheelFaultDetection
from attitude_gym.agents.control.mrp_feedback import MRPFeedback, gains_from_settling_time, wheel_setup
from attitude_gym.agents.control.mrp_steering import MRPSteering, steering_gains_from_settling_time

__all__ = [
    "ALL_FAMILIES",
    "FAMILIES",
    "FDI_FAMILIES",
    "INTEGRAL_TORQUE_FRACTION",
    "PD",
    "PD_FDI",
    "RECORD_KEYS",
    "STEERING",
    "STEERING_FDI",
    "ControllerFamily",
    "read_record",
    "torque_authority",
]

#: bound of the steering servo's integral torque ``Ki |z_i|`` as a fraction of the smallest torque limit
INTEGRAL_TORQUE_FRACTION = 0.2
#: the keys of a tuning record besides its gains and its design point
RECORD_KEYS = ("mode", "seeds", "gains", "point", "mean_return", "table")

Point = dict[str, Any]
Gains = dict[str, Any]


@dataclass(frozen=True)
class ControllerFamily:
    """A controller searched on a grid of design parameters.

    Attributes:
        name: short name (``"pd"``, ``"steering"``); the run folder keeps ``{name}_tuning.json``.
        axes: grid axis name -> values (the search is over their Cartesian product).
        rule: the design point of the ``rule`` mode (no search).
        gains: ``(spacecraft, point) -> gains`` for an env's nominal spacecraft (``envs.base``: inertia, torque limit).
        build: ``(env, gains) -> controller`` for an env; the gains may come from a saved record.
        wheel_axes: the grid on a wheel env (``actuator == "wheels"``), the same axis names; ``None``: ``axes``.
        wheels_only: the family needs a wheel env (``build`` refuses a torque env).
        gains_of: the family whose tuned record gives this one's gains (the FDI laws: their base); ``None``: its own.
    """

    name: str
    axes: Mapping[str, Sequence[Any]]
    rule: Mapping[str, Any]
    gains: Callable[[Any, Point], Gains]
    build: Callable[[Any, Mapping[str, Any]], Any]
    wheel_axes: Mapping[str, Sequence[Any]] | None = None
    wheels_only: bool = False
    gains_of: str | None = None

    def axes_for(self, env: Any = None) -> Mapping[str, Sequence[Any]]:
        """The grid axes for ``env``: :attr:`wheel_axes` on a wheel env when set, else :attr:`axes`."""
        wheels = getattr(getattr(env, "unwrapped", env), "actuator", "torque") == "wheels"
        return self.wheel_axes if wheels and self.wheel_axes is not None else self.axes

    def controller(self, env: Any, point: Mapping[str, Any]) -> Any:
        """The controller of a design point for ``env``."""
        return self.build(env, self.gains(getattr(env, "unwrapped", env), dict(point)))

    def points(self, env: Any = None) -> list[Point]:
        """Every grid point (of :meth:`axes_for` ``env``), in a fixed order."""
        axes = self.axes_for(env)
        names = list(axes)
        return [dict(zip(names, values, strict=True)) for values in itertools.product(*(axes[n] for n in names))]


def read_record(family: ControllerFamily, record: Mapping[str, Any]) -> dict[str, Any]:
    """A tuning record in the nested form (``gains``, ``point``, ...), from either form (older folders: flat)."""
    if "gains" in record:
        return {**record, "gains": dict(record["gains"]), "point": dict(record.get("point") or {})}
    out = {k: record[k] for k in RECORD_KEYS if k in record}
    out["point"] = {k: record[k] for k in family.axes if k in record}
    out["gains"] = {k: v for k, v in record.items() if k not in RECORD_KEYS and k not in family.axes}
    return out


def torque_authority(env: Any) -> Any:
    """The largest body torque [N m] per body axis, (3,): the env's ``max_torque``, or with wheels ``sum_i u_max,i |g_ij|``."""
    sc = getattr(env, "unwrapped", env)
    if getattr(sc, "actuator", "torque") != "wheels":
        return np.asarray(sc.max_torque, dtype=np.float64)
    axes = np.asarray(sc.wheel_axes, dtype=np.float64)
    return np.broadcast_to(np.asarray(sc.wheel_max_torque, dtype=np.float64), (axes.shape[0],)) @ np.abs(axes)


# ------------------------------------------------------------------------------ PD
def _pd_gains(sc: Any, point: Point) -> Gains:
    K, P = gains_from_settling_time(wheel_setup(sc)[1], point["settling_time"], point["damping_ratio"])
    return {"K": K, "P": P}


def _pd_build(env: Any, gains: Mapping[str, Any], allocation: str = "min_norm") -> MRPFeedback:
    return MRPFeedback.from_env(env, K=float(gains["K"]), P=float(gains["P"]), allocation=allocation)


PD = ControllerFamily(
    name="pd",
    axes={"settling_time": (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0), "damping_ratio": (0.5, 0.7, 0.9, 1.2, 1.6)},
    rule={"settling_time": 20.0, "damping_ratio": 0.9},
    gains=_pd_gains,
    build=_pd_build,
)


# ------------------------------------------------------------------------ steering
def _steering_gains(sc: Any, point: Point) -> Gains:
    K1, P = steering_gains_from_settling_time(wheel_setup(sc)[1], point["settling_time"], point["damping_ratio"])
    t_i = point["integral_time"]
    Ki = 0.0 if t_i is None else P / t_i
    limit = None if t_i is None else INTEGRAL_TORQUE_FRACTION * float(torque_authority(sc).min()) / Ki
    return {"K1": K1, "K3": 0.0, "omega_max": math.radians(point["omega_max_deg"]), "P": P, "Ki": Ki, "integral_limit": limit}


def _steering_build(env: Any, gains: Mapping[str, Any], allocation: str = "min_norm") -> MRPSteering:
    limit = gains.get("integral_limit")
    return MRPSteering.from_env(
        env,
        K1=float(gains["K1"]),
        omega_max=float(gains["omega_max"]),
        P=float(gains["P"]),
        K3=float(gains.get("K3", 0.0)),
        Ki=float(gains.get("Ki", 0.0)),
        integral_limit=math.inf if limit is None else float(limit),  # None (JSON null): no limit, for no integral
        allocation=allocation,
    )


STEERING = ControllerFamily(
    name="steering",
    axes={
        "settling_time": (7.0, 10.0, 15.0, 25.0),
        "damping_ratio": (0.7, 0.9, 1.2),
        "omega_max_deg": (3.0, 4.0, 6.0, 8.0),
        "integral_time": (None, 10.0, 30.0),
    },
    rule={"settling_time": 20.0, "damping_ratio": 0.9, "omega_max_deg": 4.0, "integral_time": None},
    gains=_steering_gains,
    build=_steering_build,
    wheel_axes={
        "settling_time": (15.0, 25.0, 40.0),
        "damping_ratio": (0.55, 0.7, 0.9),
        "omega_max_deg": (16.0, 32.0, 64.0, 128.0, 256.0, 512.0),
        "integral_time": (None, 2.5, 5.0, 10.0, 30.0),
    },
)

#: the classical families by name (the bases a residual may sit on)
FAMILIES = {f.name: f for f in (PD, STEERING)}


# ------------------------------------------------------------- FDI + L-infinity
def _fdi(base: ControllerFamily, build: Callable[..., Any]) -> ControllerFamily:
    """``base`` on the minimax wheel map inside the wheel FDI (module docstring), with ``base``'s grid, rule and gains."""

    def build_fdi(env: Any, gains: Mapping[str, Any]) -> WheelFaultDetection:
        return WheelFaultDetection.from_env(env, build(env, gains, allocation="minimax"))

    return ControllerFamily(
        name=f"{base.name}_fdi",
        axes=base.axes,
        rule=base.rule,
        gains=base.gains,
        build=build_fdi,
        wheel_axes=base.wheel_axes,
        wheels_only=True,
        gains_of=base.name,
    )


PD_FDI = _fdi(PD, _pd_build)
STEERING_FDI = _fdi(STEERING, _steering_build)
#: the fault-tolerant wheel laws by name (wheel envs only)
FDI_FAMILIES = {f.name: f for f in (PD_FDI, STEERING_FDI)}
#: every classical family by name
ALL_FAMILIES = {**FAMILIES, **FDI_FAMILIES}
