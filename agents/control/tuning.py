"""Gain search of the classical controllers on the env reward over training seeds: baselines tuned on the agents' own objective.

The agents maximise the env's return; the classical baselines get the same chance, by one
protocol for every controller family (:func:`grid_search`; the families are in
:mod:`agents.control.families`): each point of a grid of design parameters makes a controller for
the env's nominal spacecraft, every candidate is scored by its mean return over the training seeds
(never the held-out evaluation seeds), and the best is returned with the whole table.
Grids: PD 7 x 5 points (settling time x damping ratio); steering 4 x 3 x 4 x 3 (times the rate
limit and the servo's integral time), on a wheel env 3 x 3 x 6 x 5 (``STEERING.wheel_axes``:
softer and less damped, see :mod:`agents.control.families`). Gains come from the inertia the law
assumes (on a wheel env ``[I_env] - sum Js g g^T``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym

from attitude_gym.agents.control.families import FAMILIES, INTEGRAL_TORQUE_FRACTION, PD, STEERING, ControllerFamily, Gains, Point
from attitude_gym.agents.evaluation import rollout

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

DEFAULT_SETTLING_TIMES = PD.axes["settling_time"]  # [s]
DEFAULT_DAMPING_RATIOS = PD.axes["damping_ratio"]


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
        """JSON-friendly form, the record's nesting (``agents.control.families``): gains, design point, mean return and table."""
        return {
            "gains": dict(self.gains),
            "point": dict(self.point),
            "mean_return": self.mean_return,
            "table": [dict(row) for row in self.table],
        }


def grid_search(
    family: ControllerFamily, env_id: str, seeds: Sequence[int], env_kwargs: dict[str, Any] | None = None, progress: bool = False
) -> GridTuning:
    """The design point of ``family`` maximising the mean return over ``seeds`` (training seeds), one episode each.

    ``progress``: a progress bar over the grid points (tqdm, on stderr).
    """
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one training seed.")
    probe = gym.make(env_id, **(env_kwargs or {}))
    try:
        rows, axes = [], family.axes_for(probe)
        points = family.points(probe)
        if progress:
            from tqdm import tqdm

            points = tqdm(points, desc=f"{family.name} grid search", unit="point", leave=False)
        for point in points:
            gains = family.gains(probe.unwrapped, point)
            ret = float(rollout(family.build(probe, gains), env_id, seeds, env_kwargs).reward.sum(axis=0).mean())
            rows.append({**point, **gains, "mean_return": ret})
    finally:
        probe.close()
    best = max(rows, key=lambda row: row["mean_return"])
    point = {k: best[k] for k in axes}
    gains = {k: v for k, v in best.items() if k not in point and k != "mean_return"}
    return GridTuning(family, point, gains, best["mean_return"], tuple(rows))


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
