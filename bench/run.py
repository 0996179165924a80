"""Performance benchmark: prints the figures, measured in one run on this machine.

Run: ``python bench/run.py [--quick] [--no-basilisk] [--no-ppo] [--json PATH]`` (``make bench``). Medians over
repetitions throughout; timed unit tests are flaky on shared machines, so figures live here. Every printed row
also goes to a machine-readable record (``bench/record.py``; by default ``bench/results/latest.json``, with the
machine, the versions, the date and the load average per section), from which ``docs/gen_benchmarks.py``
generates ``docs/benchmarks.md``.

1. Single-env step cost [us] through the gymnasium API (``gym.make``, with its wrappers), default
   settings (1 s control period, 10 RK4 steps of 0.1 s), and reset cost [us]; each in fresh
   subprocesses pinned to one CPU (the first this process may use) and unpinned, after one discarded
   warm-up subprocess.
2. The same work done by Basilisk (``bench/basilisk_step.py``: Spacecraft + ExtForceTorque + SimpleNav
   + guidance + mrpFeedback, a torque written and the guidance read per 1 s step), pinned and
   unpinned, and its ratio to item 1 under the same pinning.
3. Native vector env throughput [env-steps/s] at N = 1, 64, 1024, 16384 over windows of one episode
   (300 steps), so every sub-env's autoreset is included, and memory per env at N = 16384: the
   core's arrays, and the peak of numpy allocations of making, resetting and stepping the env
   (tracemalloc, in a separate untimed pass) divided by N.
4. Stable-Baselines3 PPO training throughput (fps) on our envs and on Pendulum-v1 with the same PPO
   settings, and the share of training time spent in the env (``bench/sb3_throughput.py``).
5. Import and compile time: a fresh interpreter that imports ``envs``, makes both envs, resets and
   steps them and a 256-env vector env (every kernel of a default run), with an empty numba cache
   (cold) and with the cache it left (cached).
6. Reaction wheels and the physics floor: the single-env step with 4 wheels (``actuator="wheels"``)
   against the torque-mode step, pinned, alternating in fresh subprocesses; the physics floor
   (``bench/physics_floor.py``: a bare, allocation-free RK4 of N rigid bodies, 10 steps of 0.1 s per env
   step, all cores; the envs' SIMD-lane integrator and a plain per-body one) at N = 16384, and both
   vector envs in torque and wheel mode at N = 16384 as a fraction of it, measured alternately in this
   process. The machine's load (``os.getloadavg``) is printed with the table: the ratios are same-run
   figures, the absolute ones move with the load.
7. Issue 25's targets, each a same-run ratio marked met or missed: the vector envs at N = 16384 against the
   plain-RK4 floor (torque >= 0.8, wheels >= 0.6, from item 6); every uncertainty option on (its moderate level) against off (>= 0.9,
   alternating); the pinned single step (<= 10 us, >= 30x Basilisk's, from items 1-2); a full reset at N = 16384
   with every option on against none (<= 2x, alternating); PPO fps (from item 4). ``--only-targets``: the option
   and reset rows alone. ``bench/phases.py`` shows which phase of a step holds a row back.
8. Episodes flown in Basilisk (``attitude_gym.basilisk.fly``) against the env's, per second, alternating in this
   process (``bench/basilisk_episodes.py``): the cost of the proof; skipped with ``--no-basilisk``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from attitude_gym import envs  # noqa: E402  (registers the ids)
from bench.basilisk_step import run_isolated  # noqa: E402
from bench.record import DEFAULT_PATH, Record  # noqa: E402

SPIN, POINT = envs.ENV_IDS[:2]
BASILISK_TASK = {SPIN: "orbit_axis_spin", POINT: "opnav_point"}
EPISODE = 300  # steps of both ids
#: the run's rows (``bench.record``), saved by ``main``; None outside ``main``
RECORD: Record | None = None


def _add(section: str, **row: Any) -> None:
    """Add a printed row to the run's record (nothing outside ``main``)."""
    if RECORD is not None:
        RECORD.add(section, **row)


def _target(target: str, value: float, text: str, bound: str, met: bool | None) -> None:
    """A section-7 row of the record: the figure as a number and as printed, the bound, met (None: no fixed bound)."""
    _add("targets", target=target, value=value, text=text, bound=bound, met=met)


def _section(name: str) -> None:
    if RECORD is not None:
        RECORD.section(name)


def _median_time(fn, repeats: int, inner: int) -> float:
    """Median over ``repeats`` of the mean time of ``inner`` calls [s]."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    return statistics.median(samples)


def single_env(env_id: str, repeats: int = 7, inner: int = 3000, env_kwargs: dict | None = None) -> list[float]:
    """``[step us, reset us]`` of a made env (its wrappers included), autoresetting at truncation."""
    env = gym.make(env_id, **(env_kwargs or {}))
    env.reset(seed=0)
    action = np.full(env.action_space.shape, 0.3, dtype=np.float32)

    def step() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    for _ in range(EPISODE):  # warm: compiled kernels loaded, caches filled
        step()
    step_s = _median_time(step, repeats, inner)
    reset_s = _median_time(lambda: env.reset(), repeats, max(1, inner // 10))
    env.close()
    return [step_s * 1e6, reset_s * 1e6]


def vector_env(env_id: str, n: int, repeats: int, env_kwargs: dict | None = None) -> float:
    """Env-steps/s of the native vector env with ``n`` sub-envs, over windows of one episode (autoresets included)."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    venv.reset(seed=0)
    actions = np.full(venv.action_space.shape, 0.3, dtype=np.float32)
    venv.step(actions)
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(EPISODE):
            venv.step(actions)
        samples.append(n * EPISODE / (time.perf_counter() - t0))
    venv.close()
    return statistics.median(samples)


def vector_env_memory(env_id: str, n: int) -> tuple[float, float]:
    """(core array bytes per env, peak numpy bytes per env of making, resetting and stepping it 10 times)."""
    gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point").reset(seed=0)  # kernels loaded first
    tracemalloc.start()
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    actions = np.full((n, 3), 0.3, dtype=np.float32)
    for _ in range(10):
        venv.step(actions)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    core = venv.unwrapped.core
    core_bytes = sum(a.nbytes for a in (core._x, core._p, core._y, core._keys, core._steps, core._obs))
    venv.close()
    return core_bytes / n, peak / n


_WARM_SCRIPT = """
import time
t0 = time.perf_counter()
import gymnasium as gym, numpy as np; from attitude_gym import envs
t_import = time.perf_counter() - t0
for env_id in envs.ENV_IDS[:2]:
    env = gym.make(env_id); env.reset(seed=0); env.step(np.zeros(3, dtype=np.float32))
    venv = gym.make_vec(env_id, num_envs=256, vectorization_mode="vector_entry_point"); venv.reset(seed=0)
    venv.step(np.zeros((256, 3), dtype=np.float32))
print(t_import, time.perf_counter() - t0)
"""


def startup(cache_dir: str) -> tuple[float, float]:
    """(import s, import + first reset/step of every default kernel s) in a fresh interpreter using ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    out = subprocess.run([sys.executable, "-c", _WARM_SCRIPT], cwd=REPO_ROOT, env=env, capture_output=True, text=True, check=True)
    t_import, t_total = (float(x) for x in out.stdout.split())
    return t_import, t_total


def _machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba

    versions = f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, gymnasium {gym.__version__}"
    return f"{platform.machine()} {model}, {os.cpu_count()} cores; {versions}"


def wheel_rows(repeats: int, inner: int, rounds: int, n: int = 16384) -> dict[str, float]:
    """Section 6: single env with wheels / torque mode (pinned), the physics floor and the vector envs as a fraction of it."""
    from bench.physics_floor import physics_floor

    wheels = {"actuator": "wheels"}
    _section("wheels")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\n## 6. Reaction wheels and the physics floor (load average {load} on {os.cpu_count()} cores at the start)\n")
    pin = min(os.sched_getaffinity(0))
    print(f"Single env step [us], CPU {pin}, median of {rounds} fresh subprocesses each, torque and wheels alternating:\n")
    print("| env | torque step | 4-wheel step | wheels / torque |")
    print("|---|---|---|---|")
    for env_id in (SPIN, POINT):
        torque, wheel = [], []
        for _ in range(rounds):
            torque.append(run_isolated("bench.run:single_env", [env_id, repeats, inner], pin)[0])
            wheel.append(run_isolated("bench.run:single_env", [env_id, repeats, inner, wheels], pin)[0])
        t, w = statistics.median(torque), statistics.median(wheel)
        print(f"| {env_id} | {t:.1f} | {w:.1f} | {w / t:.2f}x |", flush=True)
        _add("wheels_single", env=env_id, torque_us=t, wheels_us=w)
    print(f"\nN = {n}, all cores, env-steps/s; median of {rounds} rounds, floor and envs alternating within a round:\n")
    figures: dict[str, list[float]] = {}
    for _ in range(rounds):
        figures.setdefault("floor", []).append(physics_floor(n, repeats=3))
        figures.setdefault("plain", []).append(physics_floor(n, repeats=3, kind="plain"))
        for env_id in (SPIN, POINT):
            figures.setdefault(f"{env_id} torque", []).append(vector_env(env_id, n, 3))
            figures.setdefault(f"{env_id} wheels", []).append(vector_env(env_id, n, 3, wheels))
    floor, plain = statistics.median(figures["floor"]), statistics.median(figures["plain"])
    for key, values in figures.items():
        _add("floor", what=key, rate=statistics.median(values))
    print("| what | env-steps/s | / floor (SIMD lanes) | / floor (plain RK4) |")
    print("|---|---|---|---|")
    print(f"| physics floor, the envs' SIMD-lane RK4 | {floor:,.0f} | 1.00 | {floor / plain:.2f} |")
    print(f"| physics floor, plain per-body RK4 | {plain:,.0f} | {plain / floor:.2f} | 1.00 |")
    for key, values in figures.items():
        if key not in ("floor", "plain"):
            rate = statistics.median(values)
            print(f"| {key} | {rate:,.0f} | {rate / floor:.2f} | {rate / plain:.2f} |", flush=True)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nload average at the end: {load}")
    return {key: statistics.median(values) for key, values in figures.items()}


def options_on(env_id: str) -> dict[str, Any]:
    """Every uncertainty option on, at its documented moderate level (``envs.uncertainty_levels.FAMILIES``)."""
    from attitude_gym.envs.uncertainty_levels import FAMILIES

    out: dict[str, Any] = {}
    for family in FAMILIES:
        if not family.wheels_only or env_id in envs.WHEEL_ENV_IDS:
            out.update(family.levels["moderate"])
    return out


def _on_off(env_id: str, rounds: int, measure: Callable[[dict[str, Any]], float]) -> tuple[float, float]:
    """Medians of ``measure(kwargs)`` with every option on and with none, alternating over ``rounds``."""
    on, off = [], []
    for _ in range(rounds):
        off.append(measure({}))
        on.append(measure(options_on(env_id)))
    return statistics.median(on), statistics.median(off)


def reset_us(env_id: str, n: int, repeats: int, env_kwargs: dict | None = None) -> float:
    """Median time of a full reset (every sub-env) of the native vector env with ``n`` sub-envs [us]."""
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    venv.reset(seed=0)
    out = _median_time(lambda: venv.reset(seed=1), repeats, 1) * 1e6
    venv.close()
    return out


def _verdict(ok: bool) -> str:
    return "met" if ok else "MISSED"


def target_rows(rounds: int, n: int, wheel: dict[str, float] | None, single: dict[str, tuple[float, float]], ppo: dict[str, float]) -> None:
    """Section 7: issue 25's targets, each a same-run ratio, met or missed."""
    wheel_ids = dict(zip((SPIN, POINT), envs.WHEEL_ENV_IDS, strict=True))
    _section("targets")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\n## 7. Targets (issue 25; load average {load} on {os.cpu_count()} cores at the start)\n")
    print(f"Medians of {rounds} rounds; the option and reset rows alternate on and off within a round, N = {n}.\n")
    print("| target | figure | bound | |")
    print("|---|---|---|---|")
    if wheel is not None:
        plain = wheel["plain"]
        for env_id in (SPIN, POINT):
            r = wheel[f"{env_id} torque"] / plain
            print(f"| {env_id} torque, N = {n} / plain-RK4 floor | {r:.2f} | >= 0.8 | {_verdict(r >= 0.8)} |")
            _target(f"{env_id} torque, N = {n} / plain-RK4 floor", r, f"{r:.2f}", ">= 0.8", r >= 0.8)
        for env_id in (SPIN, POINT):
            r = wheel[f"{env_id} wheels"] / plain
            print(f"| {wheel_ids[env_id]}, N = {n} / plain-RK4 floor | {r:.2f} | >= 0.6 | {_verdict(r >= 0.6)} |", flush=True)
            _target(f"{wheel_ids[env_id]}, N = {n} / plain-RK4 floor", r, f"{r:.2f}", ">= 0.6", r >= 0.6)
    for env_id in (*wheel_ids, *wheel_ids.values()):
        on, off = _on_off(env_id, rounds, lambda kwargs, env_id=env_id: vector_env(env_id, n, 3, kwargs))
        r = on / off
        print(f"| {env_id}, N = {n}: every uncertainty option on / off | {r:.2f} | >= 0.9 | {_verdict(r >= 0.9)} |", flush=True)
        _target(f"{env_id}, N = {n}: every uncertainty option on / off", r, f"{r:.2f}", ">= 0.9", r >= 0.9)
    for env_id, (step_us, basilisk_us) in single.items():
        print(f"| {env_id} single step, pinned [us] | {step_us:.1f} | <= 10 | {_verdict(step_us <= 10.0)} |")
        _target(f"{env_id} single step, pinned [us]", step_us, f"{step_us:.1f}", "<= 10", step_us <= 10.0)
        if basilisk_us > 0.0:
            r = basilisk_us / step_us
            print(f"| {env_id} single step: Basilisk / env, pinned | {r:.0f}x | >= 30x | {_verdict(r >= 30.0)} |", flush=True)
            _target(f"{env_id} single step: Basilisk / env, pinned", r, f"{r:.0f}x", ">= 30x", r >= 30.0)
    for env_id in (*wheel_ids, *wheel_ids.values()):
        on, off = _on_off(env_id, rounds, lambda kwargs, env_id=env_id: reset_us(env_id, n, 1, kwargs))
        cell = f"{on / off:.2f} ({on / 1e3:,.0f} / {off / 1e3:,.0f} ms)"
        print(f"| {env_id}, N = {n}: reset, every option on / none | {cell} | <= 2 | {_verdict(on / off <= 2.0)} |", flush=True)
        _target(f"{env_id}, N = {n}: reset, every option on / none", on / off, cell, "<= 2", on / off <= 2.0)
    for env_id, fps in ppo.items():
        print(f"| {env_id} PPO fps | {fps:.0f} | unchanged or better | against the last quoted run |")
        _target(f"{env_id} PPO fps", fps, f"{fps:.0f}", "unchanged or better", None)
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"\nload average at the end: {load}")


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run, not for quoting)")
    parser.add_argument("--no-basilisk", action="store_true", help="skip the Basilisk comparison (needs the bsk extra)")
    parser.add_argument("--no-ppo", action="store_true", help="skip the PPO training throughput")
    parser.add_argument("--only-wheels", action="store_true", help="only section 6 (reaction wheels and the physics floor)")
    parser.add_argument("--only-targets", action="store_true", help="only section 7's option and reset rows (no floor, Basilisk or PPO)")
    parser.add_argument(
        "--json",
        type=Path,
        help=f"where to write the figures (default: {DEFAULT_PATH.relative_to(REPO_ROOT)} for a run of every section, none for --only-*)",
    )
    args = parser.parse_args(argv)
    path = args.json or (None if args.only_wheels or args.only_targets else DEFAULT_PATH)
    global RECORD
    command = "python bench/run.py" + "".join(f" {a}" for a in (sys.argv[1:] if argv is None else argv))
    record = RECORD = Record(command, args.quick)
    try:
        _run(args)
    finally:
        RECORD = None
    if path is not None:
        record.save(path)
        print(f"\nfigures written to {path} (docs/benchmarks.md: python docs/gen_benchmarks.py)")


def _run(args: argparse.Namespace) -> None:
    """The sections ``args`` asks for."""
    repeats = 3 if args.quick else 7
    inner = 300 if args.quick else 3000
    print(f"machine: {_machine()}")
    print(f"medians over {repeats} repetitions; command: python bench/run.py{' --quick' if args.quick else ''}\n")
    rounds = 1 if args.quick else 3
    if args.only_wheels:
        wheel_rows(repeats, inner, rounds)
        return
    if args.only_targets:
        target_rows(rounds, 16384, None, {}, {})
        return

    _section("single")
    print("## 1-2. Single env step (gym.make, wrappers included) and Basilisk doing the same work [us]\n")
    print(f"Each figure: the median of {rounds} fresh subprocesses, env and Basilisk alternating (a slow spell hits both).\n")
    print("| env | pinning | step | reset | Basilisk step | Basilisk / env |")
    print("|---|---|---|---|---|---|")
    single: dict[str, tuple[float, float]] = {}  # pinned (env step, Basilisk step) [us], for section 7
    # one discarded subprocess first: the first one of a run loads the caches (numba's, the disk's) and meets the
    # machine's slow start, so the measured ones all start alike
    run_isolated("bench.run:single_env", [SPIN, repeats, inner], min(os.sched_getaffinity(0)))
    for env_id in (SPIN, POINT):
        pin = min(os.sched_getaffinity(0))
        for cpu, label in ((pin, f"CPU {pin}"), (None, "unpinned")):
            ours, theirs = [], []
            for _ in range(rounds):
                ours.append(run_isolated("bench.run:single_env", [env_id, repeats, inner], cpu))
                if not args.no_basilisk:
                    theirs.append(run_isolated("bench.basilisk_step:basilisk_step_us", [BASILISK_TASK[env_id], 300, repeats], cpu))
            step_us, reset_us = (statistics.median(o[k] for o in ours) for k in (0, 1))
            if theirs:
                b = statistics.median(theirs)
                bsk, ratio = f"{b:.0f}", f"{b / step_us:.0f}x"
            else:
                b, bsk, ratio = 0.0, "-", "-"
            if cpu is not None:
                single[env_id] = (step_us, b)
            print(f"| {env_id} | {label} | {step_us:.1f} | {reset_us:.1f} | {bsk} | {ratio} |", flush=True)
            _add("single", env=env_id, pinning=label, step_us=step_us, reset_us=reset_us, basilisk_us=b if theirs else None)

    _section("vector")
    print("\n## 3. Native vector env, windows of one episode (autoresets included)\n")
    print("| env | N = 1 | N = 64 | N = 1024 | N = 16384 | bytes/env at 16384: core arrays, peak |")
    print("|---|---|---|---|---|---|")
    for env_id in (SPIN, POINT):
        rates = [vector_env(env_id, n, 3 if n >= 1024 or args.quick else repeats) for n in (1, 64, 1024, 16384)]
        core_bytes, peak = vector_env_memory(env_id, 16384)
        cells = " | ".join(f"{r:,.0f}" for r in rates)
        print(f"| {env_id} | {cells} | {core_bytes:.0f}, {peak:.0f} |", flush=True)
        sizes = ("1", "64", "1024", "16384")
        _add("vector", env=env_id, rates=dict(zip(sizes, rates, strict=True)), core_bytes=core_bytes, peak_bytes=peak)

    ppo: dict[str, float] = {}
    if not args.no_ppo:
        from bench.sb3_throughput import ppo_fps

        _section("ppo")
        print("\n## 4. Stable-Baselines3 PPO training throughput (same PPO settings, one torch thread)\n")
        print("| env | fps | env share of training time | fps / Pendulum-v1 |")
        print("|---|---|---|---|")
        timesteps = 4096 if args.quick else 49_152
        results = {env_id: ppo_fps(env_id, timesteps, 1 if args.quick else 3) for env_id in ("Pendulum-v1", SPIN, POINT)}
        pendulum = results["Pendulum-v1"]["fps"]
        for env_id, r in results.items():
            print(f"| {env_id} | {r['fps']:.0f} | {100 * r['env_share']:.0f} % | {r['fps'] / pendulum:.2f} |", flush=True)
            ppo[env_id] = r["fps"]
            _add("ppo", env=env_id, fps=r["fps"], env_share=r["env_share"])

    _section("startup")
    print("\n## 5. Import and compile time (fresh interpreter; every default kernel compiled or loaded) [s]\n")
    print("| numba cache | import attitude_gym.envs | import + first reset/step of both envs and a 256-env vector env |")
    print("|---|---|---|")
    with tempfile.TemporaryDirectory() as cache:
        cold = startup(cache)
        cached = [startup(cache) for _ in range(1 if args.quick else 3)]
    print(f"| cold (empty) | {cold[0]:.2f} | {cold[1]:.2f} |")
    print(f"| cached | {statistics.median(c[0] for c in cached):.2f} | {statistics.median(c[1] for c in cached):.2f} |")
    _add("startup", cache="cold", import_s=cold[0], total_s=cold[1])
    _add("startup", cache="cached", import_s=statistics.median(c[0] for c in cached), total_s=statistics.median(c[1] for c in cached))
    target_rows(rounds, 16384, wheel_rows(repeats, inner, rounds), single, ppo)
    if not args.no_basilisk:  # section 8 (issue 28)
        from bench.basilisk_episodes import episode_rows

        _section("basilisk_episodes")
        for env_id, r in episode_rows(rounds).items():
            _add("basilisk_episodes", env=env_id, basilisk=r["basilisk"], env_one=r["env"], env_vector=r["vector"])


if __name__ == "__main__":
    main()
