"""Basilisk-flown episodes per second against the env's, in the same run: the cost of the proof (issue 28).

For each pointing id, the same closed loop (MRP PD, ``MRPFeedback.from_env``, the registered 300 control periods of
1 s, 10 RK4 steps of 0.1 s each) is run three ways, alternating within each round so that a slow spell of the
machine hits all three:

* **Basilisk**: :func:`attitude_gym.basilisk.fly`, the episode as a Basilisk scenario (Spacecraft, ExtForceTorque
  or ReactionWheelStateEffector, SimpleNav, the guidance modules, the policy as a Python ``SysModel``), scenario
  build included;
* **env, one episode**: :func:`attitude_gym.basilisk.env_rollout`, the same episode in ``gym.make``'s env with the
  policy called the same way (a batch of one per step), env creation included;
* **env, vector of 20**: ``agents.evaluation.rollout`` on 20 seeds at once (``train.py --eval-only``'s evaluation),
  per episode.

Each figure is episodes per second, the median over the rounds; the first call of each (imports, numba kernels,
Basilisk's libraries) is made before timing. Run: ``python bench/basilisk_episodes.py [--rounds R] [--ids ...]``;
``bench/run.py`` prints the same table (section 8) unless ``--no-basilisk``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

IDS = ("AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0", "AttitudeGym/OrbitAxisSpinWheels-v0", "AttitudeGym/OpNavPointWheels-v0")
VECTOR_SEEDS = tuple(range(10_000_000, 10_000_020))  # 20 held-out seeds, as a run's evaluation


def _seconds(fn: Callable[..., Any], *args: Any) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def episode_rates(env_id: str, rounds: int) -> dict[str, float]:
    """Episodes per second of ``env_id``'s PD closed loop: ``basilisk``, ``env`` (one episode), ``vector`` (20 at once)."""
    import gymnasium as gym

    from attitude_gym.agents import MRPFeedback
    from attitude_gym.agents.evaluation import rollout
    from attitude_gym.basilisk import env_rollout, fly

    env = gym.make(env_id)
    steps = int(env.spec.max_episode_steps) if env.spec and env.spec.max_episode_steps else 300
    pd = MRPFeedback.from_env(env)
    env.close()
    fly(pd, env_id, 0, 2), env_rollout(pd, env_id, 0, 2), rollout(pd, env_id, VECTOR_SEEDS[:2])  # warm up
    times: dict[str, list[float]] = {"basilisk": [], "env": [], "vector": []}
    for r in range(rounds):
        seed = 10_000_000 + r
        times["basilisk"].append(_seconds(fly, pd, env_id, seed, steps))
        times["env"].append(_seconds(env_rollout, pd, env_id, seed, steps))
        times["vector"].append(_seconds(rollout, pd, env_id, VECTOR_SEEDS) / len(VECTOR_SEEDS))
    return {k: 1.0 / statistics.median(v) for k, v in times.items()}


def episode_rows(rounds: int, ids: Sequence[str] = IDS) -> dict[str, dict[str, float]]:
    """Print the table (Markdown) and return its figures, per id."""
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"\n## 8. Episodes per second flown in Basilisk and in the env (PD, 300 s episodes; median of {rounds} rounds, alternating)\n")
    print(f"Load average {load} on {os.cpu_count()} cores at the start.\n")
    print("| env | Basilisk | env, one episode | env, vector of 20 (per episode) | env / Basilisk | vector / Basilisk |")
    print("|---|---|---|---|---|---|")
    out = {}
    for env_id in ids:
        r = out[env_id] = episode_rates(env_id, rounds)
        print(
            f"| {env_id} | {r['basilisk']:.2f} | {r['env']:.1f} | {r['vector']:.0f} | {r['env'] / r['basilisk']:.0f}x | "
            f"{r['vector'] / r['basilisk']:.0f}x |",
            flush=True,
        )
    return out


def main(argv: list[str] | None = None) -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds, each one episode of each kind (default 3)")
    parser.add_argument("--ids", nargs="+", default=list(IDS), choices=IDS, help="env ids (default: the four pointing ids)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be a positive integer, got {args.rounds}")
    try:
        import Basilisk  # noqa: F401
    except ImportError:
        parser.exit(2, 'this benchmark needs Basilisk: pip install "attitude-gym[bsk]"\n')
    episode_rows(args.rounds, args.ids)


if __name__ == "__main__":
    main()
