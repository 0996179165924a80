"""The SB3 backend (``agents.runs.backend``): SB3 agents (PPO, SAC, TD3, A2C; sb3-contrib's RecurrentPPO) on the native vector envs.

The model is built from the zoo-schema hyperparameters (``agents.runs.hyperparams``: checked
there, turned into SB3's constructor arguments here, with the zoo's ``lin_`` schedules as
:class:`LinearSchedule`), trained by :func:`train` with the rollout checkpoints and the evaluation
callback of ``agents.runs.sb3_callbacks``, and loaded by :func:`load_policy`.

Training envs are ``attitude_gym.envs.sb3.SB3VecEnv`` (the batched core, no per-env Python
loop) wrapped in ``VecMonitor`` and, if ``normalize``, ``VecNormalize``, whose
statistics are saved beside the model.

``ppo_lstm`` (rl-zoo3's name) is sb3-contrib's ``RecurrentPPO``: its ``predict`` returns the LSTM state, which
every evaluation carries from step to step and restarts at each episode start (``agents.evaluation.rollout``,
``agents.control.residual.ResidualPolicy``, ``attitude_gym.basilisk``'s ``PolicyModule``), as SB3's
``evaluate_policy`` does in the evaluation callback.
"""

from __future__ import annotations

import json
import pickle
import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np
from sb3_contrib import RecurrentPPO
from stable_baselines3 import A2C, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecMonitor, VecNormalize

from attitude_gym.agents.control.residual import ResidualConfig, ResidualVectorWrapper
from attitude_gym.agents.evaluation import NormalizedPolicy
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs import sb3_callbacks as cb
from attitude_gym.agents.runs.baselines import residual_law
from attitude_gym.agents.runs.caps import CAPSPPO, check_caps
from attitude_gym.agents.runs.config import RunConfig, RunSeeds
from attitude_gym.agents.runs.files import CHECKPOINTS
from attitude_gym.agents.runs.frame_stack import FrameStackPolicy, check_frame_stack
from attitude_gym.agents.runs.hyperparams import (
    ALGO_NAMES,
    METHOD_KEYS,
    ZOO_KEYS,
    check_algo,
    check_hyperparams,
    normalize_kwargs,
    parse_schedule,
)
from attitude_gym.agents.runs.legacy import old_module_names
from attitude_gym.agents.runs.privileged_critic import ActorOnly, PrivilegedCriticPolicy, PrivilegedObservation, check_privileged_critic
from attitude_gym.envs.sb3 import SB3VecEnv, make_sb3_vec_env

__all__ = [
    "ALGOS",
    "MODEL",
    "MODEL_IS_DIR",
    "LinearSchedule",
    "build_model",
    "check_model",
    "check_settings",
    "complete_checkpoints",
    "keep_checkpoint",
    "load_policy",
    "make_training_env",
    "start_at_base",
    "train",
]

#: the run folder's model (its statistics: ``vecnormalize.pkl``), a file
MODEL, MODEL_IS_DIR = "model.zip", False
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3, "a2c": A2C, "ppo_lstm": RecurrentPPO}
assert sorted(ALGOS) == sorted(ALGO_NAMES), "every algorithm with a hyperparameter file trains here"


def make_training_env(
    env_id: str,
    n_envs: int,
    seed: int,
    normalize: Any = False,
    env_kwargs: dict[str, Any] | None = None,
    training: bool = True,
    stats_path: str | Path | None = None,
    residual: tuple[Any, ResidualConfig] | None = None,
    frame_stack: int | None = None,
    privileged: tuple[str, ...] | None = None,
) -> VecEnv:
    """SB3 VecEnv of ``n_envs`` sub-envs (sub-env i seeded ``seed + i``), monitored and optionally normalised.

    With ``stats_path`` the ``VecNormalize`` statistics are loaded from that file. With
    ``residual = (baseline, settings)`` the agent's actions are residuals on that tuned classical
    law (``agents.control.residual.ResidualVectorWrapper`` on the native vector env, below SB3's
    adapter and the normalisation). ``frame_stack`` (> 1): ``VecFrameStack`` on top of it all
    (``agents.runs.frame_stack``). ``privileged`` (feature names): the critic's privileged features appended below the
    normalisation (``agents.runs.privileged_critic.PrivilegedObservation``).
    """
    venv = _monitored_env(env_id, n_envs, seed, normalize, env_kwargs, training, stats_path, residual, privileged)
    n_stack = check_frame_stack(frame_stack)
    return venv if n_stack is None else VecFrameStack(venv, n_stack)


def _monitored_env(
    env_id: str,
    n_envs: int,
    seed: int,
    normalize: Any,
    env_kwargs: dict[str, Any] | None,
    training: bool,
    stats_path: str | Path | None,
    residual: tuple[Any, ResidualConfig] | None,
    privileged: tuple[str, ...] | None = None,
) -> VecEnv:
    """:func:`make_training_env` below the frame stack."""
    sb3 = cast(SB3VecEnv, make_sb3_vec_env(env_id, n_envs, seed=seed, monitor=False, **(env_kwargs or {})))  # monitored below
    if residual is not None:
        sb3 = SB3VecEnv(ResidualVectorWrapper(sb3.vector_env, *residual))
        sb3.seed(seed)
    venv: VecEnv = VecMonitor(sb3)
    if privileged:
        venv = PrivilegedObservation(venv, privileged)
    if stats_path is not None:
        with old_module_names():
            venv = VecNormalize.load(str(stats_path), venv)
        venv.training = training
        return venv
    norm = normalize_kwargs(normalize)
    if norm is not None:
        venv = VecNormalize(venv, training=training, **norm)
    return venv


class LinearSchedule:
    """Zoo's ``lin_<value>``: decays linearly from ``initial`` to 0 over training (SB3 passes progress 1 -> 0)."""

    def __init__(self, initial: float) -> None:
        self.initial = initial

    def __call__(self, progress_remaining: float) -> float:
        """The value at ``progress_remaining`` (1 at the start, 0 at the end)."""
        return progress_remaining * self.initial

    def __repr__(self) -> str:
        return f"lin_{self.initial:g}"


def _algo_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """SB3's constructor arguments of the checked zoo hyperparameters ``hp`` (schedules, policy classes, action noise)."""
    policy_kwargs = check_hyperparams(algo, hp)
    kwargs = {k: v for k, v in hp.items() if k not in ZOO_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            initial, linear = parse_schedule(key, kwargs[key])
            kwargs[key] = LinearSchedule(initial) if linear else kwargs[key]
    kwargs.pop("policy_kwargs", None)
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    noise_type = hp.get("noise_type")
    if noise_type is not None:
        if algo not in ("td3", "sac") or noise_type != "normal":
            raise ValueError(f"noise_type {noise_type!r} is supported only as 'normal' for td3/sac.")
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), float(hp.get("noise_std", 0.1)) * np.ones(n_actions))
    return kwargs


def build_model(
    algo: str,
    env: VecEnv,
    hyperparams: dict[str, Any],
    seed: int,
    tensorboard_log: str | None = None,
    verbose: int = 0,
) -> BaseAlgorithm:
    """A new ``algo`` model on ``env`` with the zoo-schema ``hyperparams``; CPU, seeded."""
    cls = ALGOS[check_algo(algo)]
    kwargs = _algo_kwargs(algo, hyperparams, int(np.prod(env.action_space.shape or (1,))))
    cls, policy = _learned_methods(algo, hyperparams, env, cls, kwargs)
    try:
        return cls(policy, env, seed=seed, tensorboard_log=tensorboard_log, verbose=verbose, device="cpu", **kwargs)
    except (TypeError, AssertionError, RuntimeError, OverflowError) as exc:  # SB3 asserts some constraints (n_steps * n_envs > 1, ...)
        raise ValueError(f"bad hyperparameter for {algo}: {exc}") from exc


def start_at_base(model: BaseAlgorithm, log_std: float | None = None) -> None:
    """The do-no-harm start of a residual (``ResidualConfig.zero_init``): the actor's output layer zeroed, in place.

    The deterministic action (the policy's mean; ``tanh`` of it for SAC and TD3) is then exactly 0 for
    every observation, so the residual agent acts as its base law; training moves the layer from there
    (its weights' gradient is not zero). ``log_std`` [log of the action std] sets the initial
    spread: PPO/A2C/RecurrentPPO's state-independent ``log_std``, SAC's log-std layer (weights 0, bias ``log_std``);
    TD3's exploration is its action noise, so ``log_std`` is refused there.
    """
    import torch as th

    policy: Any = model.policy
    with th.no_grad():
        if isinstance(model, PPO | A2C | RecurrentPPO):
            layers, std = [policy.action_net], policy.log_std
        elif isinstance(model, SAC):
            layers, std = [policy.actor.mu], None
            if log_std is not None:
                policy.actor.log_std.weight.zero_()
                policy.actor.log_std.bias.fill_(log_std)
        elif isinstance(model, TD3):
            if log_std is not None:
                raise ValueError("td3 explores by its action noise (noise_std), not a policy log-std: drop init_log_std.")
            layers, std = [policy.actor.mu[-2], policy.actor_target.mu[-2]], None  # the last Linear before tanh
        else:
            raise ValueError(f"the do-no-harm start (zero_init) is defined for {sorted(ALGOS)}, not {type(model).__name__}.")
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()
        if std is not None and log_std is not None:
            std.fill_(log_std)


# ------------------------------------------------------------------------------ learned-controller options (issue 27 part 5)
def privileged_features_of(algo: str, hyperparams: dict[str, Any]) -> tuple[str, ...] | None:
    """The critic's privileged features of the ``privileged_critic`` setting (``agents.runs.privileged_critic``), None when off."""
    return check_privileged_critic(hyperparams.get("privileged_critic"), algo, hyperparams.get("frame_stack"))


def _learned_methods(
    algo: str, hp: dict[str, Any], env: VecEnv, cls: type[BaseAlgorithm], kwargs: dict[str, Any]
) -> tuple[type[BaseAlgorithm], Any]:
    """The algorithm class and policy of ``hp``'s ``caps`` and ``privileged_critic`` options; ``kwargs`` completed in place."""
    for key in METHOD_KEYS:
        kwargs.pop(key, None)
    policy: Any = hp["policy"]
    caps = check_caps(hp.get("caps"), algo)
    if caps is not None:
        cls = CAPSPPO
        kwargs.update(caps_temporal=caps["temporal"], caps_spatial=caps["spatial"], caps_sigma=caps["sigma"])
    if privileged_features_of(algo, hp) is not None:
        if policy != "MlpPolicy":
            raise ValueError(f"privileged_critic builds on MlpPolicy (its actor and critic MLPs), got policy {policy!r}.")
        inner: Any = env
        while not isinstance(inner, PrivilegedObservation):
            if not hasattr(inner, "venv"):
                raise ValueError(
                    "privileged_critic needs the training env with the privileged features (make_training_env(privileged=...))."
                )
            inner = inner.venv
        policy = PrivilegedCriticPolicy
        kwargs["policy_kwargs"] = {**kwargs.get("policy_kwargs", {}), "n_flyable": inner.n_flyable}
    return cls, policy


# ------------------------------------------------------------------------------ the backend contract
def check_settings(algo: str, hyperparams: dict[str, Any], env_runners: int | None) -> None:
    """Every SB3 algorithm of :data:`ALGOS` trains here; the hyperparameters are checked by building the model (``run.new_run``)."""
    check_algo(algo)


def check_model(algo: str, hyperparams: dict[str, Any], env_id: str, env_kwargs: dict[str, Any], seed: int) -> None:
    """Build the model once on a copy of the training env: every bad hyperparameter is found before the run folder exists."""
    probe = make_training_env(
        env_id,
        hyperparams["n_envs"],
        0,
        hyperparams.get("normalize", False),
        env_kwargs,
        frame_stack=hyperparams.get("frame_stack"),
        privileged=privileged_features_of(algo, hyperparams),
    )
    try:
        build_model(algo, probe, hyperparams, seed)
    finally:
        probe.close()


def load_algorithm(algo: str, path: str | Path, hyperparams: dict[str, Any] | None = None, **kwargs: Any) -> BaseAlgorithm:
    """``ALGOS[algo].load(path, **kwargs)``, also for a model saved under old module paths (``agents.runs.legacy``).

    With the run's ``hyperparams``, a CAPS run loads as :class:`~attitude_gym.agents.runs.caps.CAPSPPO` (to train on).
    """
    cls = CAPSPPO if hyperparams is not None and algo == "ppo" and check_caps(hyperparams.get("caps")) is not None else ALGOS[algo]
    with old_module_names():
        return cls.load(str(path), **kwargs)


def load_policy(model_path: str | Path, cfg: RunConfig) -> tuple[BaseAlgorithm, NormalizedPolicy]:
    """Load a model of the run ``cfg`` (CPU) and wrap it with the observation normalisation saved beside it, if any.

    A run with ``frame_stack`` stacks the normalised observations as its training did (``FrameStackPolicy``).
    """
    model = load_algorithm(cfg.algo, model_path, device="cpu")
    n_stack = check_frame_stack(cfg.hyperparams.get("frame_stack"))
    acting: Any = model if n_stack is None else FrameStackPolicy(model, n_stack)
    if isinstance(model.policy, PrivilegedCriticPolicy):  # the actor alone, on the flyable observation
        acting = ActorOnly(model)
    stats = cb.vecnormalize_path_for(model_path)
    if not stats.is_file():
        return model, NormalizedPolicy(acting)
    with stats.open("rb") as f, old_module_names():
        vn = pickle.load(f)  # the pickled VecNormalize without its venv
    obs_rms = vn.obs_rms if vn.norm_obs else None
    if isinstance(acting, ActorOnly) and obs_rms is not None:
        obs_rms = acting.flyable_statistics(obs_rms)
    return model, NormalizedPolicy(acting, obs_rms, clip_obs=vn.clip_obs, epsilon=vn.epsilon)


#: every complete checkpoint of an SB3 run, newest first
complete_checkpoints = cb.complete_checkpoints
#: after an interruption: ``model.zip`` and its statistics become the newest complete checkpoint
keep_checkpoint = cb.restore_last_checkpoint


def residual_base(run_dir: Path, cfg: RunConfig, seeds: RunSeeds, progress: bool = False) -> tuple[Any, ResidualConfig] | None:
    """``(tuned baseline, settings)`` of a residual run (tuned now on the training-side seeds, or its record reused); None if pure."""
    settings = cfg.residual_settings
    if settings is None:
        return None
    return residual_law(run_dir, run_dir, cfg, seeds, progress=progress), settings


def train(run_dir: Path, cfg: RunConfig, signals: bk.Signals, resume: bool, options: bk.TrainOptions) -> int:
    """Train (or continue training) to ``cfg.n_timesteps``; 0 when done, 130/143 when interrupted."""
    algo, env_id, hp, kw, seeds = cfg.algo, cfg.env_id, cfg.hyperparams, cfg.env_kwargs, cfg.seeds
    ckpt = bk.readable_checkpoint(_SELF, run_dir, cfg) if resume else None
    if resume and ckpt is None:
        print(f"{run_dir}: no complete checkpoint; starting the run from step 0.")
    stats = cb.vecnormalize_path_for(ckpt[0]) if ckpt and hp.get("normalize") else None
    residual = residual_base(run_dir, cfg, seeds, options.progress)
    norm = hp.get("normalize", False)
    stack = hp.get("frame_stack")
    priv = privileged_features_of(algo, hp)
    env = make_training_env(
        env_id, cfg.n_envs, seeds.train[0], norm, kw, training=True, stats_path=stats, residual=residual, frame_stack=stack, privileged=priv
    )
    eval_env = make_training_env(
        env_id,
        len(seeds.eval_callback),
        seeds.eval_callback[0],
        norm,
        kw,
        training=False,
        residual=residual,
        frame_stack=stack,
        privileged=priv,
    )
    if ckpt:
        model = load_algorithm(algo, ckpt[0], hp, env=env, device="cpu", tensorboard_log=cfg.tensorboard_log, verbose=options.verbose)
        last = run_dir / CHECKPOINTS / "last.json"
        buffer = run_dir / CHECKPOINTS / "replay_buffer.pkl"
        if buffer.is_file() and last.is_file() and json.loads(last.read_text()).get("replay_buffer_steps") == ckpt[1]:
            model.load_replay_buffer(str(buffer))  # type: ignore[attr-defined]
        print(f"resuming {run_dir} from step {model.num_timesteps} of {cfg.n_timesteps} ({ckpt[0].name})")
        bk.note_killed_segment(run_dir, ckpt[1])
    else:
        model = build_model(algo, env, hp, cfg.seed, cfg.tensorboard_log, options.verbose)
        if residual is not None and residual[1].zero_init:
            start_at_base(model, residual[1].init_log_std)
    checkpoint = cb.RolloutCheckpoint(run_dir, cfg.save_freq, verbose=options.verbose)
    keep_best = residual is not None and residual[1].keep_best
    evaluator = cb.EvalOnSeeds(eval_env, run_dir, cfg.eval_freq, seeds.eval_callback, verbose=options.verbose, at_start=keep_best)
    start_steps, t0 = model.num_timesteps, time.perf_counter()
    remaining = cfg.n_timesteps - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=[checkpoint, evaluator], progress_bar=options.progress, reset_num_timesteps=ckpt is None)
            evaluator.evaluate_final()  # the learning curve ends at the final step, and a short run has one
    except KeyboardInterrupt:
        return bk.note_interruption(_SELF, run_dir, signals, model.num_timesteps, cfg.n_timesteps, start_steps, t0)
    except OSError as exc:  # a checkpoint or evaluation could not be written (disk full, read-only)
        return bk.note_save_failure(_SELF, run_dir, exc, model.num_timesteps, start_steps, t0)
    finally:
        env.close()
        eval_env.close()
    try:
        cb.save_final(model, run_dir, checkpoint)
        best = evaluator.best_step()
        if keep_best and best is not None and best != model.num_timesteps:
            cb.keep_best_model(run_dir, best)
    except OSError as exc:  # disk full, read-only: the newest complete checkpoint is what the run keeps
        return bk.note_save_failure(_SELF, run_dir, exc, model.num_timesteps, start_steps, t0)
    bk.note_completion(run_dir, start_steps, model.num_timesteps, t0)
    return 0


_SELF = cast(bk.Backend, sys.modules[__name__])  # this module, as the contract's type
