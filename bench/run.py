"""Environment throughput benchmark: prints the figures, measured in one run on this machine.

Run: ``python bench/run.py [--quick]``. Reports, as medians over repetitions:

1. single-env step cost [us] through the gymnasium API (``gym.make``, with its wrappers),
   default settings (1 s control period, 10 RK4 steps of 0.1 s);
2. single-env reset cost [us];
3. native vector env throughput [env-steps/s] at N = 1, 64, 1024, 16384 and the
   memory of the core's state per env at N = 16384 [bytes].

Timed unit tests are flaky on shared machines; figures belong here.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import gymnasium as gym
import numpy as np

import envs  # registers the ids


def _median_time(fn, repeats: int, inner: int) -> float:
    """Median over ``repeats`` of the mean time of ``inner`` calls [s]."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    return statistics.median(samples)


def single_env(env_id: str, repeats: int, inner: int) -> tuple[float, float]:
    """(step [us], reset [us]) of a made env."""
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.full(3, 0.3, dtype=np.float32)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    step_s = _median_time(step, repeats, inner)
    reset_s = _median_time(lambda: env.reset(), repeats, max(1, inner // 4))
    env.close()
    return step_s * 1e6, reset_s * 1e6


def vector_env(env_id: str, n: int, repeats: int, inner: int) -> tuple[float, int]:
    """(env-steps/s, core state bytes per env) of the native vector env with ``n`` sub-envs."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = np.full((n, 3), 0.3, dtype=np.float32)
    step_s = _median_time(lambda: venv.step(actions), repeats, inner)
    core = venv.unwrapped.core
    state_bytes = sum(v.nbytes for v in vars(core).values() if isinstance(v, np.ndarray))
    venv.close()
    return n / step_s, state_bytes // n


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run, not for quoting)")
    args = parser.parse_args(argv)
    repeats, inner = (3, 20) if args.quick else (7, 100)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}")
    print(f"medians over {repeats} repetitions\n")
    print(f"{'env':32} {'step [us]':>10} {'reset [us]':>11}")
    for env_id in envs.ENV_IDS[:2]:
        step_us, reset_us = single_env(env_id, repeats, inner)
        print(f"{env_id:32} {step_us:10.0f} {reset_us:11.0f}")
    print(f"\n{'vector env':32} {'N':>6} {'env-steps/s':>12} {'bytes/env':>10}")
    for env_id in envs.ENV_IDS[:2]:
        for n in (1, 64, 1024, 16384):
            rate, per_env = vector_env(env_id, n, repeats, max(2, inner // (1 + n // 256)))
            print(f"{env_id:32} {n:6d} {rate:12.0f} {per_env:10d}")


if __name__ == "__main__":
    main()
