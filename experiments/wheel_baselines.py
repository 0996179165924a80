"""The classical baselines on the wheel ids: the grid search's best points (on the grid's edge or not) and the residual's base.

For each wheel id, on the run's tuning seeds (24 .. 39 of a default ``train.py`` run, never the held-out ones):

1. :func:`agents.control.tuning.grid_search` of PD and of MRP steering (the families of
   ``agents.control.families``, gains from the wheel law's own inertia); prints the best point and
   which of its coordinates sit on the grid's edge;
2. the residual base candidates of ``agents/hyperparams/residual.yml``: the tuned PD with the
   integral gain ``Ki`` [1/s] of ``KI`` (``observe_error_integral=True``) and the tuned steering law,
   each by its mean return, steady-state RMS error [deg] and the fraction of steps with a wheel at
   its speed limit.

    python experiments/wheel_baselines.py [env id ...] [--seeds 16]   (default: both wheel ids, the 16 tuning seeds 24-39; JSON to stdout)
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

from attitude_gym import envs
from attitude_gym.agents.control.families import PD, STEERING
from attitude_gym.agents.control.tuning import grid_search
from attitude_gym.agents.evaluation import evaluate

SEEDS = list(range(24, 40))  # RunSeeds.make(0, 16, ...).tuning
KI = (0.0, 0.005, 0.01, 0.02)  # [1/s]


def edges(family, point, env_id):
    """The axes on which ``point`` is the first or last value of the family's grid on ``env_id``."""
    out = []
    env = gym.make(env_id)
    axes = family.axes_for(env)
    env.close()
    for k, values in axes.items():
        vals = list(values)
        if len(vals) > 1 and point[k] in (vals[0], vals[-1]):
            out.append(f"{k}={point[k]} ({'low' if point[k] == vals[0] else 'high'} edge)")
    return out


def summary(metrics):
    """Means over seeds of the figures the base is chosen by."""
    return {k: float(np.mean(metrics[k])) for k in ("return", "steady_state_rms_error_deg", "control_effort", "wheel_speed_saturation")}


def main(ids, seeds=SEEDS):
    """Search and compare on each id with ``seeds``; print a line per result, then the JSON."""
    doc = {}
    for env_id in ids:
        t0 = time.perf_counter()
        rec = {}
        tuned = {}
        for family in (PD, STEERING):
            tuning = grid_search(family, env_id, seeds)
            tuned[family.name] = tuning
            rec[family.name] = {
                "point": tuning.point,
                "gains": tuning.gains,
                "mean_return": tuning.mean_return,
                "edges": edges(family, tuning.point, env_id),
            }
            print(
                env_id,
                family.name,
                tuning.point,
                f"return {tuning.mean_return:.4f}",
                "edges:",
                rec[family.name]["edges"] or "none",
                flush=True,
            )
        bases = {}
        for ki in KI:
            kw = {"observe_error_integral": True} if ki > 0 else {}
            env = gym.make(env_id, **kw)
            law = tuned["pd"].controller(env)
            law = law.with_integral_gain(ki) if ki > 0 else law
            env.close()
            bases[f"pd Ki={ki:g}"] = summary(evaluate(law, env_id, seeds, kw)[1])
        env = gym.make(env_id)
        bases["steering"] = summary(evaluate(tuned["steering"].controller(env), env_id, seeds)[1])
        env.close()
        for name, s in bases.items():
            print(env_id, name, {k: round(v, 6) for k, v in s.items()}, flush=True)
        rec["bases"] = bases
        rec["seconds"] = time.perf_counter() - t0
        doc[env_id] = rec
    print(json.dumps(doc, indent=1, default=str))


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("ids", nargs="*", default=list(envs.WHEEL_ENV_IDS), help="env ids (default both wheel ids)")
    p.add_argument("--seeds", type=int, default=len(SEEDS), help=f"the first N tuning seeds 24, 25, ... (default {len(SEEDS)})")
    a = p.parse_args()
    main(a.ids, SEEDS[: a.seeds])
