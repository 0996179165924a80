"""Stable-Baselines3 PPO training throughput on our env and on gymnasium's ``Pendulum-v1``, measured in one run on this machine.

Run: ``python bench/sb3_throughput.py [--quick]``. For each env, a fresh PPO model is built
(untimed) with the project's hyperparameters (``agents/hyperparams/ppo.yml``: n_envs,
n_steps, batch size, epochs, network, ...) and only ``model.learn(total_timesteps)`` is
timed, with one torch thread, ``verbose=0``, no callbacks and no progress bar. Reported,
as medians over repetitions:

* fps: env steps collected (``model.num_timesteps``; PPO rounds up to whole rollouts of
  n_steps * n_envs) per second of ``learn``;
* env share: the wall time spent in the VecEnv's ``reset``/``step_async``/``step_wait``
  over the time of ``learn``. The timer is the OUTERMOST VecEnv layer, the one ``learn``
  calls, so the env time includes ``VecNormalize`` and the episode monitor; the rest is
  the policy forward passes during rollouts, GAE and the gradient updates.

Our env is the project's training env (``attitude_gym.agents.runs.sb3_backend.make_training_env``: the batched
``SB3VecEnv`` in ``VecMonitor`` and ``VecNormalize``). ``Pendulum-v1`` gets the same PPO
settings, the same n_envs and the same ``VecNormalize`` arguments on SB3's
``make_vec_env`` (a ``DummyVecEnv`` of ``Monitor``-wrapped envs, stepped one by one in
Python), so the env is the only difference.

Reaction wheels: the default run also measures ``AttitudeGym/OrbitAxisSpinWheels-v0`` (4 wheels, the
same PPO settings, pure PPO on the wheels' motor torques) and prints its fps over the torque id's,
both from the same run; the target (issue 18) is within 10 % (:data:`WHEEL_FPS_TARGET`).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from typing import Any

import numpy as np
import stable_baselines3
import torch
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from attitude_gym import envs  # registers the AttitudeGym ids
from attitude_gym.agents.runs.hyperparams import load_hyperparams
from attitude_gym.agents.runs.sb3_backend import build_model, make_training_env

__all__ = ["DEFAULT_IDS", "DEFAULT_TIMESTEPS", "PENDULUM_ID", "REFERENCE_ID", "WHEEL_FPS_TARGET", "TimedVecEnv", "make_env", "ppo_fps"]

PENDULUM_ID = "Pendulum-v1"
#: the ppo.yml entry whose settings envs without an entry of their own (Pendulum-v1) use
REFERENCE_ID = "AttitudeGym/OrbitAxisSpin-v0"
#: 12 rollouts of the ppo.yml settings (16 envs x 256 steps, 80 minibatch updates each): 6-20 s per learn on 2 shared cores
DEFAULT_TIMESTEPS = 49_152
#: the envs of a default run: the first two tasks and the first on reaction wheels
DEFAULT_IDS = (*envs.ENV_IDS[:2], envs.WHEEL_ENV_IDS[0])
#: a wheel id's PPO fps over its torque id's, at least
WHEEL_FPS_TARGET = 0.9
#: every id this bench knows
_OUR_IDS = (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS)


class TimedVecEnv(VecEnvWrapper):
    """Pass-through VecEnv that accumulates the wall time of ``reset``, ``step_async`` and ``step_wait`` in ``env_time`` [s]."""

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self.env_time = 0.0

    def reset(self) -> VecEnvObs:
        t0 = time.perf_counter()
        obs = self.venv.reset()
        self.env_time += time.perf_counter() - t0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        t0 = time.perf_counter()
        self.venv.step_async(actions)
        self.env_time += time.perf_counter() - t0

    def step_wait(self) -> VecEnvStepReturn:
        t0 = time.perf_counter()
        out = self.venv.step_wait()
        self.env_time += time.perf_counter() - t0
        return out


def _hyperparams(env_id: str) -> dict[str, Any]:
    """The PPO hyperparameters of ``env_id``, or of :data:`REFERENCE_ID` for an env without a ppo.yml entry."""
    return load_hyperparams("ppo", env_id if env_id in _OUR_IDS else REFERENCE_ID)


def make_env(env_id: str, hp: dict[str, Any], seed: int) -> VecEnv:
    """The training VecEnv of ``env_id`` with ``hp``'s n_envs and normalisation: the project's for ours, ``make_vec_env`` otherwise."""
    normalize = hp.get("normalize", False)
    if env_id in _OUR_IDS:
        return make_training_env(env_id, hp["n_envs"], seed, normalize)
    venv: VecEnv = make_vec_env(env_id, n_envs=hp["n_envs"], seed=seed)
    if normalize:
        venv = VecNormalize(venv, **({} if normalize is True else dict(normalize)))
    return venv


def _warm_up(env_id: str, hp: dict[str, Any], seed: int, max_steps: int = 1_000) -> None:
    """Step a throwaway env with random actions until an episode ends, untimed: loads compiled kernels (numba) and imports."""
    env = make_env(env_id, hp, seed)
    env.reset()
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    for _ in range(max_steps):
        _, _, dones, _ = env.step(rng.uniform(low, high, (env.num_envs, *env.action_space.shape)).astype(np.float32))
        if dones.any():
            break
    env.close()


def _one_run(env_id: str, hp: dict[str, Any], total_timesteps: int, seed: int) -> tuple[float, float]:
    """(fps, env share) of one ``learn`` of a fresh model."""
    env = TimedVecEnv(make_env(env_id, hp, seed))
    model = build_model("ppo", env, hp, seed)
    t0 = time.perf_counter()
    model.learn(total_timesteps, progress_bar=False)
    elapsed = time.perf_counter() - t0
    steps = model.num_timesteps
    env.close()
    return steps / elapsed, env.env_time / elapsed


def ppo_fps(env_id: str, total_timesteps: int = DEFAULT_TIMESTEPS, repeats: int = 3, seed: int = 0) -> dict[str, float]:
    """Median over repeats of {'fps': ..., 'env_share': ...} for PPO.learn(total_timesteps) on env_id ('Pendulum-v1' or an AttitudeGym id).

    AttitudeGym ids use their own ppo.yml entry, other ids that of :data:`REFERENCE_ID`.
    A throwaway env is stepped first, untimed, so one-off costs (compiling or loading numba kernels) stay out.
    Runs with one torch thread (the previous count is restored afterwards).
    """
    if repeats < 1 or total_timesteps < 1:
        raise ValueError(f"repeats and total_timesteps must be positive, got {repeats} and {total_timesteps}.")
    hp = _hyperparams(env_id)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        _warm_up(env_id, hp, seed)
        runs = [_one_run(env_id, hp, total_timesteps, seed) for _ in range(repeats)]
    finally:
        torch.set_num_threads(threads)
    return {"fps": statistics.median(r[0] for r in runs), "env_share": statistics.median(r[1] for r in runs)}


def main(argv: list[str] | None = None) -> None:
    """Print the throughput table; the envs take turns in each repetition, so slow spells of the machine hit all of them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one repetition of one rollout (a smoke run, not for quoting)")
    parser.add_argument(
        "--env", nargs="+", default=list(DEFAULT_IDS), choices=_OUR_IDS, help="our envs (default the first two and the first wheel id)"
    )
    args = parser.parse_args(argv)
    total, repeats = (4_096, 1) if args.quick else (DEFAULT_TIMESTEPS, 3)
    hp = _hyperparams(args.env[0])
    print(
        f"machine: {platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"torch {torch.__version__} (1 thread), SB3 {stable_baselines3.__version__}"
    )
    print(
        f"PPO ({args.env[0]} in ppo.yml, also for {PENDULUM_ID}): n_envs {hp['n_envs']}, n_steps {hp['n_steps']}, "
        f"batch {hp['batch_size']}, epochs {hp['n_epochs']}, net {hp['policy_kwargs']['net_arch']}, normalize {hp.get('normalize', False)}"
    )
    print(f"learn({total}) timed, medians over {repeats} repetitions; env share timed at the outermost VecEnv (incl. VecNormalize)\n")
    ids = [*args.env, PENDULUM_ID]
    samples: dict[str, list[dict[str, float]]] = {env_id: [] for env_id in ids}
    for _ in range(repeats):
        for env_id in ids:
            samples[env_id].append(ppo_fps(env_id, total, repeats=1))
    results = {k: {m: statistics.median(s[m] for s in v) for m in ("fps", "env_share")} for k, v in samples.items()}
    pendulum = results[PENDULUM_ID]["fps"]
    print(f"{'env':36} {'fps':>8} {'env share':>10} {'fps / Pendulum':>15}")
    for env_id in ids:
        r = results[env_id]
        print(f"{env_id:36} {r['fps']:8.0f} {r['env_share']:10.1%} {r['fps'] / pendulum:15.2f}")
    for wheel_id in (i for i in ids if i in envs.WHEEL_ENV_IDS):
        torque_id = wheel_id.replace("Wheels-", "-")
        if torque_id in results:
            ratio = results[wheel_id]["fps"] / results[torque_id]["fps"]
            verdict = "met" if ratio >= WHEEL_FPS_TARGET else "missed"
            print(f"\n{wheel_id} fps / {torque_id} fps = {ratio:.3f} (target >= {WHEEL_FPS_TARGET:g}: {verdict})")
    print(f"load average at the end (1, 5, 15 min): {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
