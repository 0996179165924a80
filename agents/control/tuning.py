"""Gain search of the classical controllers on the env reward over training seeds: baselines tuned on the agents' own objective.

The agents maximise the env's return; the classical baselines get the same chance, by one
protocol for every controller family (:func:`grid_search`): each point of a grid of design
parameters makes a controller for the env's nominal spacecraft, every candidate is scored by
its mean return over the training seeds (never the held-out evaluation seeds), and the best is
returned with the whole table.

Families (:class:`ControllerFamily`):

* :data:`PD` (:class:`agents.MRPFeedback`): the settling time and damping ratio of
  :func:`agents.mrp_feedback.gains_from_settling_time` fix ``K`` and ``P``; 7 x 5 points.
* :data:`STEERING` (:class:`agents.MRPSteering`): the same two parameters fix ``K1`` and the
  servo's ``P`` (:func:`agents.mrp_steering.steering_gains_from_settling_time`: the small-error
  loop is that PD), times the slew rate limit ``omega_max`` [deg/s] and the servo's integral
  time ``T_i`` [s] (``Ki = P / T_i``; ``None``: no integral), with the integral's torque bounded
  to ``INTEGRAL_TORQUE_FRACTION`` of the smallest torque limit (``integral_limit = 0.2
  max_torque / Ki`` [rad]) so that a slew cannot wind it up further; ``K3 = 0`` (on these envs
  the cubic term changed the best mean return by less than 0.3 %); 4 x 3 x 4 x 3 points.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym

from agents.control.mrp_feedback import MRPFeedback, gains_from_settling_time
from agents.control.mrp_steering import MRPSteering, steering_gains_from_settling_time
from agents.evaluation import rollout

__all__ = [
    "DEFAULT_DAMPING_RATIOS",
    "DEFAULT_SETTLING_TIMES",
    "FAMILIES",
    "INTEGRAL_TORQUE_FRACTION",
    "PD",
    "STEERING",
    "ControllerFamily",
    "GridTuning",
    "grid_search",
    "tune_pd_gains",
]

DEFAULT_SETTLING_TIMES = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)  # [s]
DEFAULT_DAMPING_RATIOS = (0.5, 0.7, 0.9, 1.2, 1.6)
#: bound of the steering servo's integral torque ``Ki |z_i|`` as a fraction of the smallest torque limit
INTEGRAL_TORQUE_FRACTION = 0.2

Point = dict[str, Any]
Gains = dict[str, Any]


@dataclass(frozen=True)
class ControllerFamily:
    """A controller searched on a grid of design parameters.

    Attributes:
        name: short name (``"pd"``, ``"steering"``); the run folder keeps ``{name}_tuning.json``.
        axes: grid axis name -> values (the search is over their Cartesian product).
        rule: the design point of the ``rule`` mode (no search).
        gains: ``(core, point) -> gains`` for an env's batched core (nominal inertia, torque limit).
        build: ``(env, gains) -> controller`` for an env; the gains may come from a saved record.
    """

    name: str
    axes: Mapping[str, Sequence[Any]]
    rule: Mapping[str, Any]
    gains: Callable[[Any, Point], Gains]
    build: Callable[[Any, Mapping[str, Any]], Any]

    def controller(self, env: Any, point: Mapping[str, Any]) -> Any:
        """The controller of a design point for ``env``."""
        return self.build(env, self.gains(getattr(env, "unwrapped", env).core, dict(point)))

    def points(self) -> list[Point]:
        """Every grid point, in a fixed order."""
        names = list(self.axes)
        return [dict(zip(names, values, strict=True)) for values in itertools.product(*(self.axes[n] for n in names))]


@dataclass(frozen=True)
class GridTuning:
    """Result of a grid search: the best design point, its gains, and every candidate's mean return."""

    family: ControllerFamily
    point: Point
    gains: Gains
    mean_return: float
    table: tuple[dict[str, Any], ...]  # per candidate: its point, its gains, "mean_return"

    def controller(self, env: Any) -> Any:
        """The tuned controller for ``env``."""
        return self.family.build(env, self.gains)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form: the gains, the design point, the mean return and the table."""
        return {**self.gains, **self.point, "mean_return": self.mean_return, "table": [dict(row) for row in self.table]}


def grid_search(family: ControllerFamily, env_id: str, seeds: Sequence[int], env_kwargs: dict[str, Any] | None = None) -> GridTuning:
    """The design point of ``family`` maximising the mean return over ``seeds`` (training seeds), one episode each."""
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one training seed.")
    probe = gym.make(env_id, **(env_kwargs or {}))
    try:
        rows = []
        for point in family.points():
            gains = family.gains(probe.unwrapped.core, point)
            ret = float(rollout(family.build(probe, gains), env_id, seeds, env_kwargs).reward.sum(axis=0).mean())
            rows.append({**point, **gains, "mean_return": ret})
    finally:
        probe.close()
    best = max(rows, key=lambda row: row["mean_return"])
    point = {k: best[k] for k in family.axes}
    gains = {k: v for k, v in best.items() if k not in family.axes and k != "mean_return"}
    return GridTuning(family, point, gains, best["mean_return"], tuple(rows))


# ------------------------------------------------------------------------------ PD
def _pd_gains(core: Any, point: Point) -> Gains:
    K, P = gains_from_settling_time(core.inertia_nominal, point["settling_time"], point["damping_ratio"])
    return {"K": K, "P": P}


def _pd_build(env: Any, gains: Mapping[str, Any]) -> MRPFeedback:
    return MRPFeedback.from_env(env, K=float(gains["K"]), P=float(gains["P"]))


PD = ControllerFamily(
    name="pd",
    axes={"settling_time": DEFAULT_SETTLING_TIMES, "damping_ratio": DEFAULT_DAMPING_RATIOS},
    rule={"settling_time": 20.0, "damping_ratio": 0.9},
    gains=_pd_gains,
    build=_pd_build,
)


# ------------------------------------------------------------------------ steering
def _steering_gains(core: Any, point: Point) -> Gains:
    K1, P = steering_gains_from_settling_time(core.inertia_nominal, point["settling_time"], point["damping_ratio"])
    t_i = point["integral_time"]
    Ki = 0.0 if t_i is None else P / t_i
    limit = None if t_i is None else INTEGRAL_TORQUE_FRACTION * float(core.max_torque_nominal.min()) / Ki
    return {"K1": K1, "K3": 0.0, "omega_max": math.radians(point["omega_max_deg"]), "P": P, "Ki": Ki, "integral_limit": limit}


def _steering_build(env: Any, gains: Mapping[str, Any]) -> MRPSteering:
    limit = gains.get("integral_limit")
    return MRPSteering.from_env(
        env,
        K1=float(gains["K1"]),
        omega_max=float(gains["omega_max"]),
        P=float(gains["P"]),
        K3=float(gains.get("K3", 0.0)),
        Ki=float(gains.get("Ki", 0.0)),
        integral_limit=math.inf if limit is None else float(limit),  # None (JSON null): no limit, for no integral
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
)

#: the classical families by name
FAMILIES = {f.name: f for f in (PD, STEERING)}


def tune_pd_gains(
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    settling_times: Sequence[float] = DEFAULT_SETTLING_TIMES,
    damping_ratios: Sequence[float] = DEFAULT_DAMPING_RATIOS,
) -> GridTuning:
    """Grid search of PD gains maximising the mean return over ``seeds`` (training seeds): :func:`grid_search` on :data:`PD`."""
    family = replace(PD, axes={"settling_time": tuple(settling_times), "damping_ratio": tuple(damping_ratios)})
    return grid_search(family, env_id, seeds, env_kwargs)
