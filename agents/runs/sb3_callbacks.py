"""The SB3 backend's files: models and ``VecNormalize`` statistics saved atomically, rollout checkpoints, the evaluation callback.

Checkpoints are taken at rollout boundaries (:class:`RolloutCheckpoint`), where the
model has been trained on exactly ``num_timesteps`` steps, so a resumed run collects
the same number of steps as an uninterrupted one. A resume that finds the newest checkpoint
unreadable falls back to the previous one (:func:`complete_checkpoints`,
``agents.runs.backend.readable_checkpoint``). :class:`EvalOnSeeds` draws the learning curve on the
run's fixed ``EvalCallback`` seeds.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from functools import partial
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

from attitude_gym.agents.runs.config import read_config
from attitude_gym.agents.runs.files import CHECKPOINTS, atomic_save, atomic_write_text

__all__ = [
    "EvalOnSeeds",
    "RolloutCheckpoint",
    "complete_checkpoints",
    "latest_checkpoint",
    "restore_last_checkpoint",
    "save_final",
    "save_model",
    "save_vecnormalize",
    "vecnormalize_path_for",
]

_CKPT_RE = re.compile(r"^rl_model_(\d+)_steps\.zip$")


def save_model(model: BaseAlgorithm, path: str | Path) -> Path:
    """``model.save`` atomically (SB3 wants a ``.zip`` suffix on the temporary file)."""
    return atomic_save(path, lambda tmp: model.save(tmp), suffix=".zip")


def save_vecnormalize(env: VecEnv | None, path: str | Path) -> Path | None:
    """Save the ``VecNormalize`` statistics of ``env`` atomically; ``None`` when ``env`` is not normalised."""
    if env is None:
        return None
    return atomic_save(path, lambda tmp: env.save(str(tmp)))  # type: ignore[attr-defined]


def vecnormalize_path_for(model_path: str | Path) -> Path:
    """The statistics file saved with a model.

    ``model.zip`` -> ``vecnormalize.pkl``, ``best_model.zip`` -> ``best_vecnormalize.pkl``,
    ``rl_model_N_steps.zip`` -> ``rl_model_vecnormalize_N_steps.pkl``, ``x.zip`` -> ``x_vecnormalize.pkl``.
    """
    p = Path(model_path)
    if m := _CKPT_RE.match(p.name):
        return p.with_name(f"rl_model_vecnormalize_{m.group(1)}_steps.pkl")
    stem = p.name.removesuffix(".zip")
    if stem == "model":
        return p.with_name("vecnormalize.pkl")
    return p.with_name(f"{stem.removesuffix('model')}vecnormalize.pkl" if stem.endswith("_model") else f"{stem}_vecnormalize.pkl")


def complete_checkpoints(run_dir: str | Path) -> list[tuple[Path, int]]:
    """Every complete checkpoint (model and, if the run normalises, its statistics), newest first, with its step count."""
    ckpt = Path(run_dir) / CHECKPOINTS
    normalised = (Path(run_dir) / "config.yml").is_file() and bool(read_config(run_dir).hyperparams.get("normalize"))
    found = sorted(((int(m.group(1)), p) for p in ckpt.glob("rl_model_*_steps.zip") if (m := _CKPT_RE.match(p.name))), reverse=True)
    return [(path, steps) for steps, path in found if not normalised or vecnormalize_path_for(path).is_file()]


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, int] | None:
    """The newest complete checkpoint and its step count, or None."""
    found = complete_checkpoints(run_dir)
    return found[0] if found else None


class RolloutCheckpoint(BaseCallback):
    """Checkpoint every ``save_every`` env steps, at the start of a rollout (the model is then trained on all steps so far).

    Writes ``checkpoints/rl_model_{steps}_steps.zip``, its ``VecNormalize`` statistics, for
    off-policy models the replay buffer (latest only), and ``checkpoints/last.json``.
    ``trained_steps`` is the step count at the latest rollout start.
    """

    def __init__(self, run_dir: str | Path, save_every: int, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.dir = Path(run_dir) / CHECKPOINTS
        self.save_every = int(save_every)
        self.trained_steps = 0
        self.next_save = self.save_every

    def _init_callback(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        self.trained_steps = self.model.num_timesteps
        self.next_save = (self.model.num_timesteps // self.save_every + 1) * self.save_every

    def _on_rollout_start(self) -> None:
        self.trained_steps = self.model.num_timesteps
        if self.trained_steps >= self.next_save:
            self.save()
            self.next_save = (self.trained_steps // self.save_every + 1) * self.save_every

    def _on_step(self) -> bool:
        return True

    def save(self) -> Path:
        """Write a checkpoint at the model's current ``num_timesteps``."""
        steps = self.model.num_timesteps
        path = save_model(self.model, self.dir / f"rl_model_{steps}_steps.zip")
        save_vecnormalize(self.model.get_vec_normalize_env(), vecnormalize_path_for(path))
        replay = None
        if getattr(self.model, "replay_buffer", None) is not None:
            replay = atomic_save(self.dir / "replay_buffer.pkl", lambda tmp: self.model.save_replay_buffer(tmp), suffix=".pkl")  # type: ignore[attr-defined]
        last = {"steps": steps, "model": path.name, "replay_buffer_steps": steps if replay else None}
        atomic_write_text(self.dir / "last.json", json.dumps(last, indent=2) + "\n")
        if self.verbose:
            print(f"checkpoint: {path}")
        return path


def save_final(model: BaseAlgorithm, run_dir: str | Path, checkpoint: RolloutCheckpoint) -> None:
    """Save ``model.zip``, ``vecnormalize.pkl`` and, unless one exists at this step, a checkpoint."""
    save_model(model, Path(run_dir) / "model.zip")
    save_vecnormalize(model.get_vec_normalize_env(), Path(run_dir) / "vecnormalize.pkl")
    latest = latest_checkpoint(run_dir)
    if latest is None or latest[1] != model.num_timesteps:
        checkpoint.save()


def keep_best_model(run_dir: str | Path, step: int) -> None:
    """Make ``best_model.zip`` and its statistics the run's ``model.zip`` (``ResidualConfig.keep_best``); ``step``: its step, printed."""
    run_dir = Path(run_dir)
    for src, dst in (("best_model.zip", "model.zip"), ("best_vecnormalize.pkl", "vecnormalize.pkl")):
        if (run_dir / src).is_file():
            atomic_save(run_dir / dst, partial(shutil.copyfile, run_dir / src), suffix=Path(dst).suffix)
    print(f"keep_best: model.zip is the best EvalCallback evaluation's model, step {step}")


def restore_last_checkpoint(run_dir: str | Path) -> int | None:
    """After an interruption: make ``model.zip`` and ``vecnormalize.pkl`` the newest complete checkpoint; its steps.

    The model in memory may be half-way through a gradient phase (weights partly updated) and its
    normalisation statistics part-way through a rollout, so neither is saved: the run folder only
    ever holds a state that training actually reached. ``None`` (and nothing written) when no
    checkpoint exists yet.
    """
    latest = latest_checkpoint(run_dir)
    if latest is None:
        return None
    path, steps = latest
    run_dir = Path(run_dir)
    atomic_save(run_dir / "model.zip", lambda tmp: tmp.write_bytes(path.read_bytes()), suffix=".zip")
    stats = vecnormalize_path_for(path)
    if stats.is_file():
        atomic_save(run_dir / "vecnormalize.pkl", lambda tmp: tmp.write_bytes(stats.read_bytes()), suffix=".pkl")
    return steps


class EvalOnSeeds(EvalCallback):
    """``EvalCallback`` every ``eval_every`` env steps (counted in total steps, not calls) on the fixed ``seeds``.

    The eval env is reseeded before each evaluation, so every point of the learning curve
    scores the same episodes. ``evaluations.npz``, ``best_model.zip`` and
    ``best_vecnormalize.pkl`` are written atomically; an existing ``evaluations.npz`` (a
    resumed run) is continued from the evaluations up to the resumed step.
    """

    def __init__(
        self, eval_env: VecEnv, run_dir: str | Path, eval_every: int, seeds: tuple[int, ...], verbose: int = 0, at_start: bool = False
    ) -> None:
        if list(seeds) != list(range(seeds[0], seeds[0] + len(seeds))) or eval_env.num_envs != len(seeds):
            raise ValueError("EvalOnSeeds needs consecutive seeds, one per eval sub-env.")
        super().__init__(eval_env, n_eval_episodes=len(seeds), eval_freq=1, deterministic=True, verbose=verbose, warn=False)
        self.run_dir, self.eval_every, self.seeds = Path(run_dir), int(eval_every), seeds
        self.final = self.run_dir / "evaluations.npz"
        self.log_path = str(self.run_dir / ".evaluations.tmp")  # EvalCallback appends .npz, then we move it
        self.next_eval = self.eval_every
        self.at_start = at_start

    def _on_training_start(self) -> None:
        """With ``at_start``, a new run's first evaluation is at step 0, before any update (the do-no-harm residual's base law)."""
        if self.at_start and self.model.num_timesteps == 0:
            self.next_eval = 0
            self.on_step()

    def best_step(self) -> int | None:
        """The step of the best evaluation (the first of equal ones, as ``best_model.zip``); None before any."""
        if not self.evaluations_results:
            return None
        means = [float(np.mean(r)) for r in self.evaluations_results]
        return int(self.evaluations_timesteps[int(np.argmax(means))])

    def _init_callback(self) -> None:
        super()._init_callback()
        done = self.model.num_timesteps
        self.next_eval = (done // self.eval_every + 1) * self.eval_every
        if done > 0 and self.final.is_file():  # a resumed run: keep the evaluations up to its checkpoint
            try:
                with np.load(self.final) as data:
                    keep = [i for i, t in enumerate(data["timesteps"]) if t <= done]
                    timesteps = [int(data["timesteps"][i]) for i in keep]
                    results = [list(data["results"][i]) for i in keep]
                    lengths = [list(data["ep_lengths"][i]) for i in keep]
            except Exception as exc:  # a truncated or foreign file: zipfile, pickle, key or value errors
                keep_as = self.final.with_name("evaluations.npz.corrupt")
                os.replace(self.final, keep_as)
                print(f"warning: {self.final} is unreadable ({type(exc).__name__}: {exc}); kept as {keep_as.name}, starting a new record.")
                return
            self.evaluations_timesteps, self.evaluations_results, self.evaluations_length = timesteps, results, lengths
            self.best_mean_reward = max((float(np.mean(r)) for r in self.evaluations_results), default=-np.inf)

    def evaluate_final(self) -> None:
        """Evaluate at the model's step unless the last evaluation was there (a run shorter than ``eval_every`` gets a point)."""
        if self.evaluations_timesteps and self.evaluations_timesteps[-1] == self.model.num_timesteps:
            return
        self.next_eval = 0
        self.on_step()

    def _on_step(self) -> bool:
        if self.num_timesteps < self.next_eval:
            return True
        self.next_eval = (self.num_timesteps // self.eval_every + 1) * self.eval_every
        self.eval_env.seed(self.seeds[0])  # sub-env i gets seeds[0] + i
        best = self.best_mean_reward
        keep_going = super()._on_step()
        os.replace(f"{self.log_path}.npz", self.final)
        if self.verbose == 0:
            r = self.evaluations_results[-1]
            print(f"step {self.num_timesteps}: EvalCallback mean return {np.mean(r):.4g} ± {np.std(r):.3g} ({len(r)} episodes)")
        if self.best_mean_reward > best:
            save_model(self.model, self.run_dir / "best_model.zip")
            save_vecnormalize(self.model.get_vec_normalize_env(), self.run_dir / "best_vecnormalize.pkl")
        return keep_going
