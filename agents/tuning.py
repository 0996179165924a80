"""PD gain search on the env reward over training seeds: a baseline tuned on the agents' own objective.

The agents maximise the env's return; the PD baseline gets the same chance. The
search is over the two parameters of :func:`agents.mrp_feedback.gains_from_settling_time`
(settling time and damping ratio), which fix ``K`` and ``P`` for the env's nominal
inertia; every candidate is scored by its mean return over the training seeds
(never the held-out evaluation seeds) and the best is returned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from agents.evaluation import rollout
from agents.mrp_feedback import MRPFeedback, gains_from_settling_time

__all__ = ["DEFAULT_DAMPING_RATIOS", "DEFAULT_SETTLING_TIMES", "PDTuning", "tune_pd_gains"]

DEFAULT_SETTLING_TIMES = (10.0, 15.0, 20.0, 30.0, 45.0, 60.0, 90.0)  # [s]
DEFAULT_DAMPING_RATIOS = (0.5, 0.7, 0.9, 1.2, 1.6)


@dataclass(frozen=True)
class PDTuning:
    """Result of a gain search: the best gains and every candidate's mean return."""

    K: float  # [N m]
    P: float  # [N m s]
    settling_time: float  # [s]
    damping_ratio: float
    mean_return: float
    table: tuple[tuple[float, float, float, float, float], ...]  # (t_s, zeta, K, P, mean return)

    def controller(self, env: Any) -> MRPFeedback:
        """The tuned baseline for ``env``."""
        return MRPFeedback.from_env(env, K=self.K, P=self.P)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form."""
        return {
            "K": self.K,
            "P": self.P,
            "settling_time": self.settling_time,
            "damping_ratio": self.damping_ratio,
            "mean_return": self.mean_return,
            "table": [dict(zip(("settling_time", "damping_ratio", "K", "P", "mean_return"), row, strict=True)) for row in self.table],
        }


def tune_pd_gains(
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    settling_times: Sequence[float] = DEFAULT_SETTLING_TIMES,
    damping_ratios: Sequence[float] = DEFAULT_DAMPING_RATIOS,
) -> PDTuning:
    """Grid search of PD gains maximising the mean return over ``seeds`` (training seeds)."""
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one training seed.")
    probe = gym.make(env_id, **(env_kwargs or {}))
    inertia = probe.unwrapped.core.inertia_nominal
    rows = []
    for t_s in settling_times:
        for zeta in damping_ratios:
            K, P = gains_from_settling_time(inertia, t_s, zeta)
            pd = MRPFeedback.from_env(probe, K=K, P=P)
            ret = float(rollout(pd, env_id, seeds, env_kwargs).reward.sum(axis=0).mean())
            rows.append((float(t_s), float(zeta), K, P, ret))
    probe.close()
    best = max(rows, key=lambda row: row[4])
    return PDTuning(K=best[2], P=best[3], settling_time=best[0], damping_ratio=best[1], mean_return=best[4], table=tuple(rows))
