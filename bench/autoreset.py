"""The autoreset's share of a native vector env's time: every step of three episodes timed on its own.

Run: ``python bench/autoreset.py [--n 16384] [--action 0.3] [--ids ID ...]`` (all numba threads). A vector env whose
sub-envs all end together (the time limit) resets every one of them in the step after the last; that step is an
outlier (> 5x the median). Printed per id: the median step [ms], the autoreset steps' mean [ms], the mean step with
and without them [ms], and the autoreset's share of the time: the part of bench/run.py's windows of one episode
(autoresets included) that is not the step.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from attitude_gym import envs  # noqa: E402


def autoreset_share(env_id: str, n: int, action: float, episodes: int = 3) -> dict[str, float]:
    """Per-step wall times over ``episodes`` episodes after a 20-step warm-up [ms], split at the autoreset steps."""
    env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    try:
        env.reset(seed=0)
        a = np.full(env.action_space.shape, action, dtype=np.float32)
        for _ in range(20):
            env.step(a)
        ts = []
        for _ in range(episodes * int(env.unwrapped.max_episode_steps)):
            t0 = time.perf_counter()
            env.step(a)
            ts.append(time.perf_counter() - t0)
    finally:
        env.close()
    ms = np.array(ts) * 1e3
    med = float(np.median(ms))
    reset = ms > 5.0 * med
    return {
        "median_ms": med,
        "autoresets": int(reset.sum()),
        "autoreset_ms": float(ms[reset].mean()) if reset.any() else 0.0,
        "mean_ms": float(ms.mean()),
        "mean_without_ms": float(ms[~reset].mean()),
        "share": float(ms[reset].sum() / ms.sum()),
    }


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=16384)
    p.add_argument("--action", type=float, default=0.3, help="the constant action (bench/run.py's vector rows: 0.3)")
    p.add_argument("--ids", nargs="+", default=list(envs.ENV_IDS[:2]))
    p.add_argument("--episodes", type=int, default=3)
    a = p.parse_args(argv)
    print("| id | N | median step [ms] | autoresets | autoreset step [ms] | mean step [ms] | without autoresets [ms] | share |")
    print("|---|---|---|---|---|---|---|---|")
    for env_id in a.ids:
        r = autoreset_share(env_id, a.n, a.action, a.episodes)
        print(
            f"| {env_id} | {a.n} | {r['median_ms']:.2f} | {r['autoresets']} | {r['autoreset_ms']:.0f} | {r['mean_ms']:.2f} | "
            f"{r['mean_without_ms']:.2f} | {r['share']:.1%} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
