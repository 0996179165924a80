"""Where a vector-env step's time goes: each phase of the fused step kernel timed on its own, per env id and N.

Run: ``python bench/phases.py [--quick] [--options] [--threads 1,0] [--ids ...] [--n 1,64,1024,16384]`` (0 threads:
all cores; ``--options``: every uncertainty option on at its moderate level).

The step kernel (``attitude_gym.envs.dispatch``) runs, block by block: the actuator's ``advance_block`` (clip,
lane RK4, then ``_advance_orbit_and_time``: the Kepler orbit), ``_navigate`` (the sensors' errors: noise), the
task's guidance (OpNav: the camera model too), then the task's finish (observation and reward). Each phase is
compiled here as its own loop over the same blocks (serial, or ``prange`` over blocks as the env's parallel
step), on a live env's arrays, and timed over repeated windows (medians). Rows:

* ``rk4``: the actuator's ``advance_block`` minus ``orbit`` (clipping, loads and stores, the lane RK4);
* ``orbit``: ``_advance_orbit_and_time`` of every spacecraft;
* ``nav``: ``_navigate`` (zero cost unless a navigation option is on);
* ``guid``: the task's guidance kernel; ``fin``: the task's finish kernel;
* ``kernel``: the env's own fused step kernel, ``step()``: ``VectorEnv.step`` (its Python side: action
  conversion, checks, reward copy, truncation, info), ``py``: ``step()`` minus ``kernel``;
* ``floor``: the plain-RK4 floor (``bench/physics_floor.py``) at the same N and threads, in the same run, as
  [us per env step]; ``step/floor`` is the env's throughput as a fraction of the floor's.

Every figure is microseconds per step of all N spacecraft (median of windows). The phases run on an env
whose state the windows keep advancing (the figures are the cost of the work, not a rollout).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import gymnasium as gym  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

from attitude_gym import envs  # noqa: E402
from attitude_gym.envs.dispatch import _specialize  # noqa: E402
from attitude_gym.envs.layout import C_PERIOD  # noqa: E402
from attitude_gym.envs.step import BLOCK, _advance_orbit_and_time, _navigate  # noqa: E402
from attitude_gym.guidance.compiler import jit, jit_parallel  # noqa: E402
from bench.physics_floor import physics_floor  # noqa: E402

__all__ = ["phase_table"]

IDS = (envs.ENV_IDS[0], envs.ENV_IDS[1], *envs.WHEEL_ENV_IDS)
PHASES = ("rk4", "orbit", "nav", "guid", "fin", "kernel", "step()", "py")

# bound per specialisation (``_specialize``), as in envs.dispatch
advance: Any = None
guidance: Any = None
finish: Any = None


def _advance_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    for start in range(0, x.shape[0], BLOCK):
        advance(x, p, y, keys, steps, cfg, ix, actions, start, min(start + BLOCK, x.shape[0]))


def _advance_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    for b in numba.prange((x.shape[0] + BLOCK - 1) // BLOCK):
        advance(x, p, y, keys, steps, cfg, ix, actions, b * BLOCK, min((b + 1) * BLOCK, x.shape[0]))


def _orbit_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in range(x.shape[0]):
        _advance_orbit_and_time(x, y, cfg, n)


def _orbit_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in numba.prange(x.shape[0]):
        _advance_orbit_and_time(x, y, cfg, n)


def _nav_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in range(x.shape[0]):
        _navigate(x, p, y, keys, steps[n], cfg, ix, n)


def _nav_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in numba.prange(x.shape[0]):
        _navigate(x, p, y, keys, steps[n], cfg, ix, n)


def _guid_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in range(x.shape[0]):
        guidance(x, y, keys, cfg, ix, n, steps[n], cfg[C_PERIOD])


def _guid_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in numba.prange(x.shape[0]):
        guidance(x, y, keys, cfg, ix, n, steps[n], cfg[C_PERIOD])


def _fin_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in range(x.shape[0]):
        finish(y, n, cfg, ix, obs)


def _fin_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    for n in numba.prange(x.shape[0]):
        finish(y, n, cfg, ix, obs)


_COMPILED: dict[tuple[str, str, str], Any] = {}


def _phase_kernels(core: Any) -> dict[str, tuple[Any, Any]]:
    """``phase -> (serial, parallel)`` loops of the env's own kernels (compiled once per task and actuator)."""
    task, act = core.kernels.task, core.actuator_model
    bound = {"advance": act.advance_block, **core.kernels._kernels}
    out = {}
    for phase, (s, p) in {
        "advance": (_advance_serial, _advance_parallel),
        "orbit": (_orbit_serial, _orbit_parallel),
        "nav": (_nav_serial, _nav_parallel),
        "guid": (_guid_serial, _guid_parallel),
        "fin": (_fin_serial, _fin_parallel),
    }.items():
        key = (task, act.name, phase)
        if key not in _COMPILED:
            tag = f"{task}__{act.name}"
            _COMPILED[key] = (
                _specialize(s, f"_bench_{phase}_serial__{tag}", jit, **bound),
                _specialize(p, f"_bench_{phase}_parallel__{tag}", jit_parallel, **bound),
            )
        out[phase] = _COMPILED[key]
    return out


def _window_us(fn: Any, repeats: int, inner: int) -> float:
    """Median over ``repeats`` windows of the mean time of ``inner`` calls [us]."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner * 1e6)
    return statistics.median(samples)


def phases(env_id: str, n: int, repeats: int = 5, budget_s: float = 0.05, env_kwargs: dict | None = None) -> dict[str, float]:
    """Per-phase cost [us per step of all ``n``] of ``env_id``'s vector env at the current numba thread count."""
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    vec.reset(seed=0)
    core = vec.unwrapped.core if hasattr(vec, "unwrapped") else vec.core
    actions = np.full((n, core.action_dim), 0.3)
    for _ in range(3):
        vec.step(actions)
    kernels = _phase_kernels(core)
    parallel = core._step_kernel is core.kernels.step(core.actuator, core.actuator_model.advance_block)[1]
    args = (core._x, core._p, core._y, core._keys, core._steps, core._cfg, core._ix, actions, core._obs.copy())

    def call(k: Any) -> Any:
        return lambda: k(*args)

    def step_kernel() -> None:
        core._step_kernel(*args)

    fns = {name: call(pair[1] if parallel else pair[0]) for name, pair in kernels.items()}
    fns["kernel"] = step_kernel
    fns["step()"] = lambda: vec.step(actions)
    out = {}
    for name, fn in fns.items():
        fn()  # compiled / loaded
        t0 = time.perf_counter()
        fn()
        once = max(time.perf_counter() - t0, 1e-7)
        out[name] = _window_us(fn, repeats, max(1, int(budget_s / once)))
    out["rk4"] = out.pop("advance") - out["orbit"]
    out["py"] = out["step()"] - out["kernel"]
    vec.close()
    return out


def phase_table(
    ids: tuple[str, ...], sizes: tuple[int, ...], threads: tuple[int, ...], repeats: int, budget_s: float, options: bool = False
) -> list[str]:
    """Print and return the table's markdown lines: one per id, N and thread count (``options``: every option on)."""
    from bench.run import options_on

    lines = [f"load average (1, 5, 15 min): {', '.join(f'{v:.2f}' for v in os.getloadavg())}; {os.cpu_count()} CPUs"]
    head = ["id", "N", "thr", *PHASES, "floor", "step/floor"]
    lines += ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    print("\n".join(lines), flush=True)
    for t in threads:
        numba.set_num_threads(t or numba.config.NUMBA_NUM_THREADS)
        for n in sizes:
            floor_us = n / physics_floor(n, repeats=repeats, steps=max(3, int(budget_s * 3e6 / n)), kind="plain") * 1e6
            for env_id in ids:
                r = phases(env_id, n, repeats, budget_s, options_on(env_id) if options else {})
                row = [env_id.split("/")[-1], str(n), str(numba.get_num_threads())]
                row += [f"{r[p]:.1f}" for p in PHASES] + [f"{floor_us:.1f}", f"{floor_us / r['step()']:.2f}"]
                lines.append("| " + " | ".join(row) + " |")
                print(lines[-1], flush=True)
    lines.append(f"load average after: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(lines[-1])
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer, shorter windows")
    parser.add_argument("--threads", default="1,0", help="numba thread counts, comma-separated (0: all cores)")
    parser.add_argument("--n", default="1,64,1024,16384", help="num_envs, comma-separated")
    parser.add_argument("--ids", default=",".join(IDS), help="env ids, comma-separated")
    parser.add_argument("--options", action="store_true", help="every uncertainty option on, moderate (bench/run.py's options_on)")
    args = parser.parse_args()
    repeats, budget = (3, 0.03) if args.quick else (7, 0.1)
    ids = tuple(args.ids.split(","))
    sizes = tuple(int(v) for v in args.n.split(","))
    threads = tuple(int(v) for v in args.threads.split(","))
    phase_table(ids, sizes, threads, repeats, budget, args.options)  # prints each row as it is measured


if __name__ == "__main__":
    main()
