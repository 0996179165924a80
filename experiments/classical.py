"""The two classical baselines against each other: tuned MRP PD and tuned MRP steering on the held-out seeds of every env.

    python experiments/classical.py [--env AttitudeGym/OpNavPoint-v0 ...] [--seed 0] [--n-envs 16] [--eval-episodes 20] [--tuning-seeds 16]

Each baseline is tuned exactly as ``train.py`` tunes it for a run with these flags (grid search of
``agents.control.tuning`` on the run's training-side tuning seeds, 16 of them), then both are evaluated on
the run's held-out seeds ``10_000_000 + k``, one deterministic episode each, and the table
(with the paired verdict PD or steering) and the tuned gains are printed.
"""

from __future__ import annotations

import argparse
import time

from attitude_gym import envs
from attitude_gym.agents.control.tuning import PD, STEERING
from attitude_gym.agents.runs import baselines, comparison, config

N_CALLBACK, N_TUNING = 8, 16  # as train.py: EvalCallback episodes (at most 8) and tuning seeds


def main(argv: list[str] | None = None) -> None:
    """Tune both baselines per env, compare them on the held-out seeds, print tables and gains."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", nargs="+", default=list(envs.ENV_IDS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=16)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--tuning-seeds", type=int, default=N_TUNING, help=f"seeds of each grid search (default {N_TUNING}, as train.py)")
    a = p.parse_args(argv)
    seeds = config.RunSeeds.make(a.seed, a.n_envs, min(a.eval_episodes, N_CALLBACK), a.tuning_seeds, a.eval_episodes)
    for env_id in a.env:
        t0 = time.perf_counter()
        pd, pd_rec = baselines.classical_baseline(PD, env_id, {}, "grid", seeds.tuning)
        t1 = time.perf_counter()
        steering, st_rec = baselines.classical_baseline(STEERING, env_id, {}, "grid", seeds.tuning)
        t2 = time.perf_counter()
        cmp = comparison.compare({"pd": pd, "steering": steering}, env_id, seeds.held_out)
        tuned, held = f"{seeds.tuning[0]}..{seeds.tuning[-1]}", f"{seeds.held_out[0]}..{seeds.held_out[-1]}"
        print(f"\n## {env_id}: tuned on seeds {tuned}, held out {held}\n")
        print(comparison.comparison_table(cmp), "\n")
        print("\n".join(comparison.verdict_lines(cmp)), "\n")
        print(baselines.gains_line("pd", pd_rec), f"[search {t1 - t0:.1f} s]")
        print(baselines.gains_line("steering", st_rec), f"[search {t2 - t1:.1f} s]")


if __name__ == "__main__":
    main()
