"""Bit-for-bit check of a performance change: rollouts of every registered id, recorded once, compared after.

Run: ``python bench/bitcheck.py record PATH`` on the commit before a change, then ``python bench/bitcheck.py
compare PATH`` after it. Every registered id (``envs.ENV_IDS`` and ``envs.WHEEL_ENV_IDS``) runs ``STEPS`` steps
of seeded random actions (beyond [-1, 1] at times, so the clipping runs; with resets at termination or
truncation), as a single env through ``gym.make`` (its wrappers included) and as native vector envs of
``VECTOR_SIZES`` sub-envs (the serial and the parallel step kernel), in three settings: every option off,
every option at its moderate level with the observation and reward options on (``on``), and the severe levels
(``severe``). What is recorded: observations, rewards, terminated and truncated flags, and every info entry.
``compare`` prints, per case, whether every array is equal bit for bit, and else the largest difference of
each array that differs (absolute, and relative to the array's largest magnitude). Exit status 1 if any differs.

The reference is an ``.npz`` file (tens of MB); it belongs in no commit: the bits are those of this machine's CPU.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from attitude_gym import envs  # noqa: E402

__all__ = ["SETTINGS", "rollouts"]

STEPS = 320  # past the 300-step truncation of most ids, so an autoreset is compared too
VECTOR_SIZES = (5, 260)  # serial and parallel step kernel (envs.step.PARALLEL_MIN_ENVS = 256)
IDS = (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS)
#: the observation and reward options of the ``on`` and ``severe`` settings
EXTRA = {
    "observe_action": True,
    "observe_error_integral": True,
    "action_rate_weight": 0.05,
    "disturbance_torque_std": 1e-5,
    "gravity_gradient": True,
    "max_torque_randomization": 0.1,  # torque ids only
}


def _level(env_id: str, level: str) -> dict[str, Any]:
    from attitude_gym.envs.uncertainty_levels import FAMILIES

    out: dict[str, Any] = dict(EXTRA)
    if env_id in envs.WHEEL_ENV_IDS:
        del out["max_torque_randomization"]  # torque mode only
    for family in FAMILIES:
        if not family.wheels_only or env_id in envs.WHEEL_ENV_IDS:
            out.update(family.levels[OLD_NAMES.get((family.name, level), level)])
    return out


#: (family, level) -> the level's name today, where it was renamed after a reference could have been recorded
OLD_NAMES = {("wheel failure", "severe"): "early"}  # the same env kwargs


#: setting name -> env kwargs of an id
SETTINGS = {"off": lambda env_id: {}, "on": lambda env_id: _level(env_id, "moderate"), "severe": lambda env_id: _level(env_id, "severe")}


def _actions(rng: np.random.Generator, shape: tuple[int, ...], t: int) -> np.ndarray:
    """Seeded actions: uniform in [-1.2, 1.2] for 25 steps, zero for 25, float32 every third step."""
    a = rng.uniform(-1.2, 1.2, shape) if t % 50 < 25 else np.zeros(shape)
    return a.astype(np.float32) if t % 3 == 0 else a


def _record_info(rec: dict[str, list[Any]], info: dict[str, Any]) -> None:
    for key, value in info.items():
        rec.setdefault(f"info.{key}", []).append(np.asarray(value))


def _record_step(rec: dict[str, list[Any]], obs: Any, r: Any, term: Any, trunc: Any, info: dict[str, Any]) -> None:
    """One step's outputs appended to the recording (the single env's and the vector env's alike)."""
    rec["obs"].append(obs)
    rec["reward"].append(r)
    rec["terminated"].append(term)
    rec["truncated"].append(trunc)
    _record_info(rec, info)


def _single(env_id: str, kwargs: dict[str, Any]) -> dict[str, np.ndarray]:
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(7)
    obs, info = env.reset(seed=11)
    rec: dict[str, list[Any]] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    _record_info(rec, info)
    for t in range(STEPS):
        obs, r, term, trunc, info = env.step(_actions(rng, env.action_space.shape, t))
        _record_step(rec, obs, r, term, trunc, info)
        if term or trunc:
            obs, info = env.reset()
            rec["obs"].append(obs)
    env.close()
    return {k: np.asarray(v) for k, v in rec.items()}


def _vector(env_id: str, n: int, kwargs: dict[str, Any]) -> dict[str, np.ndarray]:
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    rng = np.random.default_rng(8)
    obs, info = venv.reset(seed=12)
    rec: dict[str, list[Any]] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    for t in range(STEPS):
        obs, r, term, trunc, info = venv.step(_actions(rng, venv.action_space.shape, t))
        _record_step(rec, obs, r, term, trunc, info)
    venv.close()
    return {k: np.asarray(v) for k, v in rec.items()}


def rollouts(ids: tuple[str, ...] = IDS) -> dict[str, np.ndarray]:
    """``"id|mode|setting|array" -> array`` of every case."""
    out = {}
    for env_id in ids:
        for setting, kwargs_of in SETTINGS.items():
            kwargs = kwargs_of(env_id)
            cases = {"single": _single(env_id, kwargs), **{f"vector{n}": _vector(env_id, n, kwargs) for n in VECTOR_SIZES}}
            for mode, arrays in cases.items():
                for key, value in arrays.items():
                    out[f"{env_id}|{mode}|{setting}|{key}"] = value
            print(f"{env_id} {setting}: done", flush=True)
    return out


def compare(reference: dict[str, np.ndarray], now: dict[str, np.ndarray]) -> bool:
    """Print per case whether it is bit for bit; True if every array is."""
    ok = True
    missing = sorted(set(reference) ^ set(now))
    if missing:
        ok = False
        print(f"arrays in one recording only: {missing[:10]}{' ...' if len(missing) > 10 else ''}")
    cases: dict[str, list[str]] = {}
    for key in sorted(set(reference) & set(now)):
        case, name = key.rsplit("|", 1)
        a, b = reference[key], now[key]
        same = a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()
        if not same:
            ok = False
            if a.shape != b.shape:
                cases.setdefault(case, []).append(f"{name}: shape {a.shape} -> {b.shape}")
            else:
                fa, fb = a.astype(np.float64), b.astype(np.float64)
                diff = float(np.nanmax(np.abs(fa - fb))) if a.size else 0.0
                scale = float(np.nanmax(np.abs(fa))) if a.size else 0.0
                cases.setdefault(case, []).append(f"{name}: max |diff| {diff:.3g} (relative {diff / scale if scale else diff:.3g})")
        else:
            cases.setdefault(case, [])
    for case, problems in cases.items():
        print(f"{case}: {'bit for bit' if not problems else 'DIFFERS: ' + '; '.join(problems)}")
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action", choices=("record", "compare"))
    parser.add_argument("path", type=Path, help="the reference .npz")
    parser.add_argument("--ids", default=",".join(IDS), help="env ids, comma-separated")
    args = parser.parse_args()
    now = rollouts(tuple(args.ids.split(",")))
    if args.action == "record":
        np.savez(args.path, **now)  # type: ignore[arg-type]
        print(f"recorded {len(now)} arrays to {args.path}")
        return
    with np.load(args.path) as data:
        reference = {k: data[k] for k in data.files if k.split("|")[0] in args.ids.split(",")}
    sys.exit(0 if compare(reference, now) else 1)


if __name__ == "__main__":
    main()
