"""Start-up of Stable-Baselines3's ``SubprocVecEnv``: where the time goes, and what it costs per start method.

Run: ``python bench/subproc_startup.py [--n 16] [--repeats 5] [--start-methods fork forkserver spawn]
[--envs ID ...] [--compare OTHER_CHECKOUT]``. Every figure is the median over fresh interpreters (numba's state is per
process), each running what a user's training script runs: ``import gymnasium`` and ``attitude_gym.envs`` at the top, then
``SubprocVecEnv([lambda: gym.make(env_id)] * n, start_method=...)`` and its first ``reset()``.

1. One process, step by step: ``import attitude_gym.envs``; the first numba kernel call of the process (numba
   starting its compiler: its registries and the BLAS lookup, paid once per process); the first
   ``gym.make`` (its kernels loaded from the cache); a second ``gym.make``.
2. ``SubprocVecEnv(n)`` creation and its first ``reset()`` [s], for Pendulum-v1 and both envs, per
   start method (default ``fork``, what the issue measured). With ``fork`` the workers inherit what the
   parent did at import; with ``forkserver`` (SB3's default on Linux) they inherit what the server did
   when it imported the main script, which it does once, again, at the first ``SubprocVecEnv`` (with
   torch, seconds: the same for Pendulum-v1); ``spawn`` workers start from nothing.

``--compare`` runs the same children on another checkout of the project (e.g. the commit before a
change), alternating with this one in every repetition, so that a slow spell of a shared machine hits
both; each checkout uses its own numba cache (named by its kernel sources), warmed before timing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
ENV_IDS = ("Pendulum-v1", "AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0")

# A user's script: gymnasium and envs imported at the top, the vector env made under __main__.
_VEC_SCRIPT = """
import json, sys, time
t0 = time.perf_counter()
import gymnasium as gym
from attitude_gym import envs
from stable_baselines3.common.vec_env import SubprocVecEnv
env_id, n, method = sys.argv[1], int(sys.argv[2]), sys.argv[3]

def make():
    return gym.make(env_id)

if __name__ == "__main__":
    t1 = time.perf_counter()
    venv = SubprocVecEnv([make] * n, start_method=method)
    t2 = time.perf_counter()
    venv.reset()
    t3 = time.perf_counter()
    venv.close()
    print(json.dumps({"import": t1 - t0, "create": t2 - t1, "first_reset": t3 - t2, "envs": envs.__file__}))
"""

_STEPS_SCRIPT = """
import json, time
t0 = time.perf_counter()
import gymnasium as gym
from attitude_gym import envs
t1 = time.perf_counter()
from attitude_gym.guidance.kinematics import _dot
_dot((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
t2 = time.perf_counter()
env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
t3 = time.perf_counter()
gym.make("AttitudeGym/OrbitAxisSpin-v0")
t4 = time.perf_counter()
steps = {"import attitude_gym.envs": t1 - t0, "first kernel call": t2 - t1, "first gym.make": t3 - t2, "second gym.make": t4 - t3}
print(json.dumps(steps))
"""


def _run(tree: Path, script: str, args: list[str]) -> dict[str, float]:
    """Run ``script`` as a script file (as a user does: ``forkserver`` imports it) in a fresh interpreter on ``tree``."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")])}
    with tempfile.TemporaryDirectory() as tmp:
        file = Path(tmp) / "train_script.py"
        file.write_text(script)
        cmd = [sys.executable, str(file), *args]
        out = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=600, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"benchmark child failed on {tree}:\n{out.stderr[-3000:]}")
    result = json.loads(out.stdout.strip().splitlines()[-1])
    if "envs" in result and not Path(result.pop("envs")).resolve().is_relative_to(tree.resolve()):
        raise RuntimeError(f"the child imported envs from outside {tree}; run it from that checkout.")
    return result


def startup_steps(tree: Path = REPO_ROOT) -> dict[str, float]:
    """Item 1: ``import attitude_gym.envs``, the first kernel call, the first and the second ``gym.make`` [s]."""
    return _run(tree, _STEPS_SCRIPT, [])


def subproc_startup(env_id: str, n: int, start_method: str, tree: Path = REPO_ROOT) -> dict[str, float]:
    """Item 2: ``SubprocVecEnv(n)`` creation and first reset [s] (and the script's imports)."""
    return _run(tree, _VEC_SCRIPT, [env_id, str(n), start_method])


def _median(samples: list[dict[str, float]], key: str) -> float:
    return statistics.median(s[key] for s in samples)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=16, help="workers of the SubprocVecEnv")
    parser.add_argument("--repeats", type=int, default=5, help="fresh interpreters per figure")
    parser.add_argument("--start-methods", nargs="+", default=["fork"], choices=["fork", "forkserver", "spawn"])
    parser.add_argument("--envs", nargs="+", default=list(ENV_IDS), help="env ids to measure")
    parser.add_argument("--compare", type=Path, default=None, help="another checkout of the project to alternate with")
    args = parser.parse_args(argv)
    trees = [REPO_ROOT] if args.compare is None else [REPO_ROOT, args.compare.resolve()]
    names = {t: ("this" if t == REPO_ROOT else str(t)) for t in trees}
    for tree in trees:  # warm each checkout's numba cache (compiles on a cold one), untimed
        subproc_startup(ENV_IDS[1], 1, "fork", tree)
        subproc_startup(ENV_IDS[2], 1, "fork", tree)

    print(f"Medians of {args.repeats} fresh interpreters; SubprocVecEnv with {args.n} workers.\n")
    steps: dict[Path, list[dict[str, float]]] = {t: [] for t in trees}
    for _ in range(args.repeats):
        for tree in trees:
            steps[tree].append(startup_steps(tree))
    keys = list(steps[trees[0]][0])
    print("| checkout | " + " | ".join(f"{k} [s]" for k in keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for tree in trees:
        print(f"| {names[tree]} | " + " | ".join(f"{_median(steps[tree], k):.3f}" for k in keys) + " |")

    print("\n| env | start method | checkout | create [s] | first reset [s] | script imports [s] |")
    print("|---|---|---|---|---|---|")
    for env_id in args.envs:
        for method in args.start_methods:
            runs: dict[Path, list[dict[str, float]]] = {t: [] for t in trees}
            for _ in range(args.repeats):
                for tree in trees:
                    runs[tree].append(subproc_startup(env_id, args.n, method, tree))
            for tree in trees:
                r = runs[tree]
                print(
                    f"| {env_id} | {method} | {names[tree]} | {_median(r, 'create'):.2f} | {_median(r, 'first_reset'):.2f} "
                    f"| {_median(r, 'import'):.2f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
