"""RLlib PPO against SB3 PPO on OrbitAxisSpin-v0, in one run on this machine: training throughput and wall time to PD's return.

Run: ``python bench/rllib_throughput.py [--quick] [--cap SECONDS]`` (needs the ``rllib`` extra).

1. Throughput [env-steps/s]: SB3 PPO from ``bench/sb3_throughput.py`` (``ppo_fps``: the project's
   training env, one torch thread, ``learn`` timed), and RLlib PPO (``agents.runs.rllib``: the
   same ppo.yml settings, 16 sub-envs in all split over K = 1 and 2 remote env runners on a local
   Ray with K CPUs, the learner in the driver). For RLlib the algorithm is built and one iteration
   run untimed (Ray start, actors, numba kernels), then whole iterations (4096 env steps each) are
   timed. Pure RL on both sides, as in ``bench/sb3_throughput.py``.
2. Wall time to a PD-level return: residual PPO (the default of ``train.py``: 1M planned steps,
   whose learning-rate schedule decays over them) on each backend; every 4 iterations (16384 env
   steps) the deterministic policy
   is scored on the run's 8 EvalCallback seeds and the clock (training time only) stops when its
   mean return reaches that of the grid-tuned PD on the same seeds. Capped at ``--cap`` seconds of
   training per backend; a backend that does not reach PD by then is reported as not reached,
   with its best mean return.

The machine has 2 cores shared with other sessions: the load average is printed before and after.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[1]
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from attitude_gym import envs  # noqa: E402, F401  (registers the ids)
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy  # noqa: E402
from attitude_gym.agents.evaluation import NormalizedPolicy, rollout  # noqa: E402
from attitude_gym.agents.runs import config, files  # noqa: E402
from attitude_gym.agents.runs import rllib as rb  # noqa: E402
from attitude_gym.agents.runs.baselines import pd_baseline  # noqa: E402
from attitude_gym.agents.runs.hyperparams import load_hyperparams, load_residual_settings  # noqa: E402
from attitude_gym.agents.runs.sb3_backend import build_model, make_training_env  # noqa: E402
from bench.sb3_throughput import ppo_fps  # noqa: E402

ENV_ID = "AttitudeGym/OrbitAxisSpin-v0"
CHUNK_ITERATIONS = 4  # iterations (rollouts of 4096 env steps) between evaluations of the time-to-PD runs


def run_config(kind: str, env_runners: int, n_timesteps: int, seed: int = 0) -> dict[str, Any]:
    """A train.py-like run config of the project's PPO settings (the fields ``agents.runs.rllib`` reads)."""
    hp = files.yaml_safe(load_hyperparams("ppo", ENV_ID))
    hp["n_timesteps"] = n_timesteps
    seeds = config.RunSeeds.make(seed, hp["n_envs"], 8, 16, 1)
    cfg = {"algo": "ppo", "kind": kind, "env_id": ENV_ID, "env_kwargs": {}, "seed": seed, "n_timesteps": n_timesteps}
    cfg |= {"n_envs": hp["n_envs"], "hyperparams": hp, "env_runners": env_runners, "seeds": seeds.as_dict()}
    if kind == "residual":
        # residual on PD (the SB3 comparison below builds that law), whatever base the env's default names
        cfg["residual"] = ResidualConfig.from_dict({**load_residual_settings(ENV_ID), "base": "pd"}).as_dict()
    return cfg


def rllib_fps(env_runners: int, iterations: int) -> float:
    """RLlib PPO env-steps/s over ``iterations`` timed iterations after one untimed one (pure RL, local Ray)."""
    import ray

    cfg = run_config("pure", env_runners, 10**9)
    rb.start_ray(None, env_runners)
    try:
        algo = rb.build_algorithm(config.RunConfig.from_dict(cfg))
        algo.train()  # untimed: actors, kernels, first sample
        steps, t0 = 0, time.perf_counter()
        for _ in range(iterations):
            steps += int(algo.train()["env_runners"]["num_env_steps_sampled"])
        fps = steps / (time.perf_counter() - t0)
        algo.stop()
    finally:
        ray.shutdown()
    return fps


def _eval_return(policy: Any, seeds: config.RunSeeds) -> float:
    return float(rollout(policy, ENV_ID, seeds.eval_callback).reward.sum(axis=0).mean())


class _UntilPD(BaseCallback):
    """Score the policy every ``every`` rollouts (at a rollout start, after an update); stop at ``target`` or after ``cap`` s."""

    def __init__(self, every: int, score: Any, target: float, cap: float) -> None:
        super().__init__()
        self.every, self.score, self.target, self.cap = every, score, target, cap
        self.rollouts, self.eval_time, self.trained, self.best, self.reached, self.stop = 0, 0.0, 0.0, -np.inf, False, False

    def _on_training_start(self) -> None:
        self.t0 = time.perf_counter()

    def _on_rollout_start(self) -> None:
        self.rollouts += 1
        if self.rollouts == 1 or (self.rollouts - 1) % self.every:
            return
        t = time.perf_counter()
        self.trained = t - self.t0 - self.eval_time
        ret = self.score(self.model)
        self.eval_time += time.perf_counter() - t
        self.best = max(self.best, ret)
        print(f"  sb3   step {self.num_timesteps:7d}  {self.trained:6.1f} s  return {ret:.4g}  (PD {self.target:.4g})")
        self.reached = ret >= self.target
        self.stop = self.reached or self.trained >= self.cap

    def _on_step(self) -> bool:
        return not self.stop


def sb3_time_to_pd(cfg: dict[str, Any], pd: Any, target: float, cap: float) -> tuple[bool, float, int, float]:
    """SB3 residual PPO, one ``learn`` of the run's total as in train.py: (reached ``target``, training seconds, env steps, best return)."""
    seeds, hp = config.RunSeeds.from_config(cfg["seeds"]), cfg["hyperparams"]
    residual = ResidualConfig.from_dict(cfg["residual"])
    env = make_training_env(ENV_ID, hp["n_envs"], seeds.train[0], hp.get("normalize", False), residual=(pd, residual))
    model = build_model("ppo", env, hp, cfg["seed"])

    def score(m: Any) -> float:
        norm = m.get_vec_normalize_env()
        agent = NormalizedPolicy(m, norm.obs_rms, norm.clip_obs, norm.epsilon) if norm is not None else NormalizedPolicy(m)
        return _eval_return(ResidualPolicy(pd, agent, residual), seeds)

    until = _UntilPD(CHUNK_ITERATIONS, score, target, cap)
    model.learn(cfg["n_timesteps"], callback=until, progress_bar=False)
    env.close()
    return until.reached, until.trained, model.num_timesteps, until.best


def rllib_time_to_pd(cfg: dict[str, Any], pd: Any, target: float, cap: float) -> tuple[bool, float, int, float]:
    """RLlib residual PPO on ``cfg["env_runners"]`` runners: (reached ``target``, training seconds, env steps, best mean return)."""
    import ray

    seeds, residual = config.RunSeeds.from_config(cfg["seeds"]), ResidualConfig.from_dict(cfg["residual"])
    rb.start_ray(None, cfg["env_runners"])
    trained, steps, best, algo = 0.0, 0, -np.inf, None
    try:
        algo = rb.build_algorithm(config.RunConfig.from_dict(cfg), {"K": pd.K, "P": pd.P})
        while trained < cap:
            t0 = time.perf_counter()
            for _ in range(CHUNK_ITERATIONS):
                steps += int(algo.train()["env_runners"]["num_env_steps_sampled"])
            trained += time.perf_counter() - t0
            best = max(best, ret := _eval_return(ResidualPolicy(pd, rb.policy_from_algorithm(algo, steps), residual), seeds))
            print(f"  rllib K={cfg['env_runners']} step {steps:7d}  {trained:6.1f} s  return {ret:.4g}  (PD {target:.4g})")
            if ret >= target:
                return True, trained, steps, best
    finally:
        if algo is not None:
            algo.stop()
        ray.shutdown()
    return False, trained, steps, best


def main(argv: list[str] | None = None) -> None:
    """Print the throughput and time-to-PD tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one short repetition of each (a smoke run, not for quoting)")
    parser.add_argument("--cap", type=float, default=300.0, help="training seconds per backend for the time-to-PD runs (default 300)")
    args = parser.parse_args(argv)
    rb.require_ray()
    import ray

    torch.set_num_threads(1)
    load0 = os.getloadavg()
    print(
        f"machine: {platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}, torch {torch.__version__} "
        f"(1 thread), Ray {ray.__version__}; load average at start {load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f} (1/5/15 min)"
    )
    sb3_steps, iterations, cap = (4_096, 1, min(args.cap, 20.0)) if args.quick else (49_152, 12, args.cap)
    print(f"\nthroughput, pure PPO, 16 sub-envs, 4096 env steps per rollout; SB3 learn({sb3_steps}), RLlib {iterations} iterations")
    rows = [("SB3 PPO (1 process)", ppo_fps(ENV_ID, sb3_steps, repeats=1)["fps"])]
    for k in (1, 2):
        rows.append((f"RLlib PPO, {k} env runner{'s' if k > 1 else ''} ({16 // k} sub-envs each)", rllib_fps(k, iterations)))
    print(f"{'engine':44} {'env-steps/s':>12} {'/ SB3':>7}")
    for name, fps in rows:
        print(f"{name:44} {fps:12.0f} {fps / rows[0][1]:7.2f}")

    print(f"\nwall time to PD's return, residual PPO, evaluation every {CHUNK_ITERATIONS} iterations, cap {cap:g} s of training each")
    cfg = run_config("residual", 1, 10**6)
    seeds = config.RunSeeds.from_config(cfg["seeds"])
    pd, _ = pd_baseline(ENV_ID, {}, "grid", seeds.tuning)
    target = _eval_return(pd, seeds)
    results = [("SB3 PPO", sb3_time_to_pd(cfg, pd, target, cap))]
    for k in (1, 2):
        results.append((f"RLlib PPO, {k} env runner{'s' if k > 1 else ''}", rllib_time_to_pd({**cfg, "env_runners": k}, pd, target, cap)))
    print(f"\nPD mean return on the 8 EvalCallback seeds: {target:.4g}")
    print(f"{'engine':28} {'reached':>8} {'train time [s]':>15} {'env steps':>10} {'best return':>12}")
    for name, (reached, seconds, steps, best) in results:
        print(f"{name:28} {'yes' if reached else 'no':>8} {seconds:15.1f} {steps:10d} {best:12.4g}")
    load1 = os.getloadavg()
    print(f"\nload average at the end {load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} (1/5/15 min)")


if __name__ == "__main__":
    main()
