"""The RLlib backend (``agents.runs.backend``): PPO on Ray's env runners, the same envs, seeds and comparison as the SB3 path.

``python train.py --backend rllib --env-runners K [--ray-address ADDR]`` trains RLlib's PPO on
its new API stack (RLModule, Learner, EnvRunner, ConnectorV2). Each remote env runner steps one
native vector env of the project (``gym.make_vec(id, vectorization_mode="vector_entry_point")``,
one batched numba core per runner) behind :class:`RunnerVectorEnv`, which gives each runner its
block of the run's training seeds; for ``--kind residual`` the native env is first wrapped in
``agents.control.residual.ResidualVectorWrapper`` (the run's tuned classical law plus the learned
correction, the same wrapper as the SB3 path's), so the classical law sees raw observations and the
network the filtered ones. The env is registered with ``tune.register_env``, so remote workers on any node build it.

Mapping of the zoo hyperparameters (``agents/hyperparams/ppo.yml``) onto RLlib's PPO:
``n_envs`` sub-envs in all (``n_envs / K`` per runner; ``--n-envs`` must be a multiple of
``--env-runners``), train batch ``n_steps * n_envs`` (the SB3 rollout), ``batch_size`` ->
``minibatch_size``, ``n_epochs`` -> ``num_epochs``, ``gamma``, ``gae_lambda`` -> ``lambda_``,
``learning_rate`` (``lin_x``: RLlib's piecewise-linear schedule from x at step 0 to 0 at
``n_timesteps``), ``clip_range`` -> ``clip_param`` (a ``lin_`` schedule keeps its initial value:
RLlib has no clip schedule), ``ent_coef``, ``vf_coef``, ``max_grad_norm`` (global norm),
``net_arch``/``activation_fn`` (separate policy and value networks, as SB3's ``MlpPolicy``),
``log_std_init`` (a state-independent log std, as SB3's), and SB3's orthogonal initialisation
(:func:`init_policy_head`). ``normalize.norm_obs`` is RLlib's
``MeanStdFilter`` connector (merged over runners each iteration, saved in the checkpoint).
Deviation: RLlib has no return normalisation (``norm_reward``); the raw reward is used and the
value loss is not clipped (``vf_clip_param = inf``, as SB3).

Seeds: the run's training seeds (``agents.runs.config.RunSeeds``) go to the sub-envs in order,
runner k (1-based) getting seeds ``train[(k-1) M : k M]`` with ``M = n_envs / K``; torch and the
runners' global generators are seeded from the run's seed (RLlib's ``debugging(seed=...)``).
The EvalCallback seeds, the PD gain search and the held-out comparison are those of the SB3 path.

Run folder: the same files as with SB3 (``config.yml`` with ``backend: rllib``, ``training.json``,
``evaluations.npz``, ``pd_tuning.json``, ``metrics.json``, ``report.md``, plots), the model being
an RLlib checkpoint directory: ``checkpoints/rllib_{steps}_steps/`` (written to a temporary
directory, then renamed: a directory with its final name is complete) and ``model``, a relative
symlink to the newest one, replaced atomically. Checkpoints are taken between training iterations,
where learner and runners agree on the weights. On SIGINT/SIGTERM ``model`` keeps pointing at the
newest complete checkpoint; ``--resume`` restores it (weights, optimiser, filter, counters).

Evaluation: :class:`RLlibPolicy` wraps the checkpoint's RLModule and observation filter with
SB3's ``predict`` signature, so ``agents.evaluation`` and ``agents.runs.report`` score it as any
policy. It needs torch and the ``ray`` package, not a running Ray. ``--eval-only`` is the shared
``agents.runs.run.eval_only``.

Ray is imported lazily: without the ``rllib`` extra the rest of the project works, and asking for
this backend says ``pip install -e '.[rllib]'``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import re
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from torch import nn

from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy, ResidualVectorWrapper
from attitude_gym.agents.evaluation import rollout
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs.baselines import load_or_tune, residual_law
from attitude_gym.agents.runs.config import RunConfig, RunSeeds
from attitude_gym.agents.runs.files import CHECKPOINTS, atomic_save, atomic_write_text
from attitude_gym.agents.runs.hyperparams import METHOD_KEYS, check_hyperparams, normalize_kwargs, parse_kwargs, resolve_policy_names
from attitude_gym.agents.runs.legacy import old_module_names

__all__ = [
    "ENV_NAME",
    "INSTALL_HINT",
    "MODEL",
    "MODEL_IS_DIR",
    "RLlibPolicy",
    "RunnerVectorEnv",
    "build_algorithm",
    "build_ppo_config",
    "check_model",
    "check_settings",
    "complete_checkpoints",
    "init_policy_head",
    "keep_checkpoint",
    "load_policy",
    "load_rllib_policy",
    "make_runner_env",
    "policy_from_algorithm",
    "read_progress",
    "require_ray",
    "restorable_checkpoint",
    "start_ray",
    "train",
]

INSTALL_HINT = "the RLlib backend needs Ray RLlib: pip install -e '.[rllib]'"
#: the name the runner env is registered under with ``tune.register_env``
ENV_NAME = "AttitudeGym-rllib-runner"
#: the run folder's model: a symlink to the newest complete checkpoint directory
MODEL, MODEL_IS_DIR = "model", True
_CKPT_RE = re.compile(r"^rllib_(\d+)_steps$")
_PROGRESS = "attitude_gym_progress.json"  # written into each checkpoint directory before it gets its final name
#: seconds an env runner may take for one sample() (the first one loads the numba kernels)
SAMPLE_TIMEOUT_S = 600.0


def require_ray() -> None:
    """Raise ``SystemExit`` with the install command if ``ray[rllib]`` is missing."""
    try:
        import ray.rllib  # noqa: F401
    except ImportError:
        raise SystemExit(f"error: {INSTALL_HINT}") from None


class RunnerVectorEnv(gym.vector.VectorWrapper):
    """The vector env an RLlib env runner steps: one batched core (optionally under the residual wrapper), the runner's seeds.

    Args:
        env: the native vector env (``vector_entry_point`` mode, NEXT_STEP autoreset), or
            ``agents.control.residual.ResidualVectorWrapper`` on it for a residual run.
        seeds: one seed per sub-env for the first reset; RLlib's own reset seed is replaced by
            them (it would give overlapping ``seed + worker + i`` blocks to different runners).

    Infos are dropped: RLlib's PPO does not use them, and its ``DictInfoToList`` accepts only
    flat arrays.
    """

    def __init__(self, env: gym.vector.VectorEnv, seeds: list[int]) -> None:
        super().__init__(env)
        if len(seeds) != env.num_envs:
            raise ValueError(f"need one seed per sub-env: {env.num_envs} sub-envs, {len(seeds)} seeds.")
        self._seeds: list[int] | None = list(seeds)

    def reset(self, *, seed: Any = None, options: dict[str, Any] | None = None) -> tuple[NDArray[Any], dict[str, Any]]:
        """The first reset uses the runner's seeds; later ones continue each sub-env's generator."""
        obs, _ = self.env.reset(seed=cast(Any, self._seeds), options=options)  # one seed per sub-env
        self._seeds = None
        return obs, {}

    def step(self, actions: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any], dict[str, Any]]:
        """Step with the actions (the residuals, for a residual run: the wrapper below composes them)."""
        obs, reward, terminated, truncated, _ = self.env.step(actions)
        return obs, reward, terminated, truncated, {}


def make_runner_env(ctx: dict[str, Any]) -> RunnerVectorEnv:
    """Env creator of ``tune.register_env``: ``ctx`` is RLlib's EnvContext (``env_config``, ``worker_index``, ``num_envs``)."""
    num_envs, worker = int(ctx["num_envs"]), max(1, int(getattr(ctx, "worker_index", 1) or 1))
    from attitude_gym import envs  # noqa: F401  (registers the ids in this worker)

    env = gym.make_vec(ctx["env_id"], num_envs=num_envs, vectorization_mode="vector_entry_point", **(ctx["env_kwargs"] or {}))
    train_seeds = list(ctx["train_seeds"])
    seeds = train_seeds[(worker - 1) * num_envs : worker * num_envs]
    if len(seeds) != num_envs:  # seeds past the block are the EvalCallback's: never train on them
        raise ValueError(f"env runner {worker} with {num_envs} sub-envs needs training seeds beyond the run's {len(train_seeds)}.")
    if ctx.get("residual") is not None:
        settings = ResidualConfig.from_dict(ctx["residual"])
        gains = ctx.get("base_gains", ctx.get("pd_gains"))  # pd_gains: the key's name before the steering base
        if gains is None:
            raise ValueError("a residual run's env runner needs its base law's tuned gains (env_config base_gains); none given.")
        env = ResidualVectorWrapper(env, settings.controller(env, gains), settings)  # the run's tuned PD or steering (FDI)
    return RunnerVectorEnv(env, seeds)


def check_settings(algo: str, hyperparams: dict[str, Any], env_runners: int | None) -> None:
    """ValueError unless PPO and ``n_envs`` a multiple of the runners (the contract's check, before a run folder exists)."""
    runner_envs(algo, int(hyperparams["n_envs"]), int(env_runners or 1))
    if hyperparams.get("frame_stack") not in (None, 1):
        raise ValueError("frame_stack (agents.runs.frame_stack) is the sb3 backend's; drop it or train with --backend sb3.")
    for key in METHOD_KEYS:  # the learned-controller options (agents.runs.privileged_critic, agents.runs.caps)
        if hyperparams.get(key) not in (None, False):
            raise ValueError(f"{key} is an option of the sb3 backend's PPO; drop it or train with --backend sb3.")


def check_model(algo: str, hyperparams: dict[str, Any], env_id: str, env_kwargs: dict[str, Any], seed: int) -> None:
    """The zoo schema's checks of the hyperparameters (``agents.runs.hyperparams``) and the env made once, before a folder exists.

    The PPO config itself is built when training starts (it needs Ray), before Ray starts.
    """
    check_hyperparams(algo, hyperparams)
    normalize_kwargs(hyperparams.get("normalize"))
    gym.make(env_id, **env_kwargs).close()


def runner_envs(algo: str, n_envs: int, env_runners: int) -> int:
    """The sub-envs per runner, ``n_envs / env_runners``; ValueError unless PPO and ``n_envs`` a multiple of the runners."""
    if algo != "ppo":
        raise ValueError(f"the RLlib backend trains PPO only, got --algo {algo!r}; use --backend sb3 for {algo}.")
    if env_runners < 1 or n_envs % env_runners:
        raise ValueError(f"--n-envs ({n_envs}) must be a multiple of --env-runners ({env_runners}): each runner steps n_envs / K sub-envs.")
    return n_envs // env_runners


def _policy_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The run's ``policy_kwargs`` (a zoo string or a mapping) with the activation as a ``torch.nn`` class."""
    return resolve_policy_names(parse_kwargs(hp.get("policy_kwargs")))


def build_ppo_config(cfg: RunConfig, base_gains: dict[str, Any] | None = None) -> Any:
    """RLlib ``PPOConfig`` of a run config (zoo hyperparameters mapped as in the module docstring)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.connectors.env_to_module import MeanStdFilter
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    hp = cfg.hyperparams
    k = int(cfg.env_runners or 1)
    per_runner = runner_envs(cfg.algo, cfg.n_envs, k)
    batch = int(hp["n_steps"]) * cfg.n_envs

    def initial(key: str, default: float) -> float:
        value = hp.get(key, default)
        return float(value[4:]) if isinstance(value, str) and value.startswith("lin_") else float(value)

    lr: Any = initial("learning_rate", 3e-4)
    if str(hp.get("learning_rate", "")).startswith("lin_"):
        lr = [[0, lr], [cfg.n_timesteps, 0.0]]
    pk = _policy_kwargs(hp)
    net = pk.get("net_arch", [64, 64])
    if isinstance(net, dict):
        net = net.get("pi", [64, 64])
    norm = hp.get("normalize") or {}
    norm_obs = bool(norm) if isinstance(norm, bool) else bool(norm.get("norm_obs", True))
    env_config = {
        "env_id": cfg.env_id,
        "env_kwargs": cfg.env_kwargs,
        "train_seeds": list(cfg.seeds.train),
        "residual": cfg.residual if cfg.kind == "residual" else None,
        "base_gains": base_gains,
    }
    config = (
        PPOConfig()
        .environment(ENV_NAME, env_config=env_config)
        .framework("torch")
        .env_runners(
            num_env_runners=k,
            num_envs_per_env_runner=per_runner,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length=int(hp["n_steps"]),
            num_cpus_per_env_runner=1,
            sample_timeout_s=SAMPLE_TIMEOUT_S,
            env_to_module_connector=(lambda env, spaces, device: MeanStdFilter()) if norm_obs else None,
        )
        .learners(num_learners=0)
        .training(
            train_batch_size_per_learner=batch,
            minibatch_size=int(hp.get("batch_size", 64)),
            num_epochs=int(hp.get("n_epochs", 10)),
            gamma=float(hp.get("gamma", 0.99)),
            lambda_=float(hp.get("gae_lambda", 0.95)),
            lr=lr,
            clip_param=initial("clip_range", 0.2),
            entropy_coeff=float(hp.get("ent_coef", 0.0)),
            vf_loss_coeff=float(hp.get("vf_coef", 0.5)),
            vf_clip_param=math.inf,
            grad_clip=float(hp.get("max_grad_norm", 0.5)),
            grad_clip_by="global_norm",
            use_kl_loss=False,
        )
        .rl_module(
            model_config=DefaultModelConfig(
                fcnet_hiddens=[int(h) for h in net],
                fcnet_activation=pk.get("activation_fn", nn.Tanh).__name__,  # RLlib takes torch.nn's class names
                vf_share_layers=False,
                free_log_std=True,
            )
        )
        .debugging(seed=int(cfg.seed), log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=8)
    )
    return config


def init_policy_head(algo: Any, log_std: float | None) -> None:
    """Initialise the networks as SB3's ``MlpPolicy`` does (``ortho_init``), on the learner, then broadcast to the runners.

    Orthogonal weights and zero biases: gain sqrt(2) in the hidden layers, 0.01 in the action
    layer, 1 in the value layer; the state-independent log std at ``log_std`` (SB3's ``log_std_init``).
    RLlib's default (PyTorch's uniform init) starts the action mean at order 0.5, which for a
    residual is a random torque bias on the classical law from the first step.
    """
    import torch

    def linears(net: Any) -> list[Any]:
        return [m for m in net.modules() if isinstance(m, torch.nn.Linear)]

    def init(learner: Any) -> None:
        module = learner.module["default_policy"]
        with torch.no_grad():
            for layer, gain in [(m, math.sqrt(2.0)) for m in linears(module.encoder)] + [
                (linears(module.pi)[-1], 0.01),
                (linears(module.vf)[-1], 1.0),
            ]:
                torch.nn.init.orthogonal_(layer.weight, gain=gain)
                layer.bias.zero_()
            if log_std is not None:
                module.pi.log_std.fill_(log_std)

    algo.learner_group.foreach_learner(init)
    algo.env_runner_group.sync_weights(from_worker_or_learner_group=algo.learner_group, inference_only=True)


def build_algorithm(cfg: RunConfig, base_gains: dict[str, Any] | None = None) -> Any:
    """A new RLlib PPO ``Algorithm`` of a run config on the running Ray, its policy head started as SB3's (:func:`init_policy_head`)."""
    from ray.tune.registry import register_env

    register_env(ENV_NAME, make_runner_env)  # the registry travels to the workers through Ray
    algo = build_ppo_config(cfg, base_gains).build_algo()
    log_std = _policy_kwargs(cfg.hyperparams).get("log_std_init")
    init_policy_head(algo, None if log_std is None else float(log_std))
    return algo


def start_ray(address: str | None, env_runners: int) -> str:
    """Join the cluster at ``address`` or start a local Ray with ``env_runners`` CPUs and no dashboard; says which."""
    import ray

    if address:
        ray.init(address=address, log_to_driver=False)
        return f"joined the Ray cluster at {address} ({ray.cluster_resources().get('CPU', 0):g} CPUs)"
    if env_runners > (os.cpu_count() or 1):
        print(f"note: {env_runners} env runners share {os.cpu_count()} cores.")
    # bounded: one logical CPU per runner (the driver runs the learner), a small object store, logs in Ray's temp folder
    ray.init(num_cpus=env_runners, include_dashboard=False, log_to_driver=False, object_store_memory=256 * 2**20)
    return f"local Ray with {env_runners} CPUs (logs: /tmp/ray/session_latest/logs)"


class RLlibPolicy:
    """An RLlib RLModule behind its observation filter, with SB3's ``predict`` signature.

    Args:
        module: the torch RLModule (PPO's default module; inference only is enough).
        obs_filter: RLlib's ``MeanStdFilter`` (``ray.rllib.utils.filter``) of training, or None.
        action_space: the env's single action space (actions are unsquashed into it, as the runners do).
        num_timesteps: env steps the module was trained on.
    """

    def __init__(self, module: Any, obs_filter: Any, action_space: gym.spaces.Box, num_timesteps: int) -> None:
        self.module, self.obs_filter, self.action_space, self.num_timesteps = module, obs_filter, action_space, int(num_timesteps)
        self.module.eval()

    def predict(
        self, observation: NDArray[Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[np.float32], Any]:
        """Actions for observations (obs_dim,) or (N, obs_dim): the distribution's mode if deterministic, else a sample."""
        import torch
        from ray.rllib.core.columns import Columns
        from ray.rllib.utils.spaces.space_utils import unsquash_action

        obs = np.atleast_2d(np.asarray(observation, dtype=np.float32))
        if self.obs_filter is not None:
            obs = self.obs_filter(obs, update=False)
        with torch.no_grad():
            out = self.module.forward_inference({Columns.OBS: torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))})
            dist = self.module.get_inference_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
            action = (dist.to_deterministic() if deterministic else dist).sample().numpy()
        action = np.asarray(unsquash_action(action, self.action_space), dtype=np.float32)
        return (action[0] if np.ndim(observation) == 1 else action), state


def _filter_from_state(state: dict[str, Any] | None) -> Any:
    """RLlib's MeanStdFilter rebuilt from the connector's saved state (None without one)."""
    if not state:
        return None
    import tree
    from ray.rllib.utils.filter import MeanStdFilter, RunningStat

    s = next(iter(state.values()))
    f = MeanStdFilter(s["shape"], demean=s["de_mean_to_zero"], destd=s["de_std_to_one"], clip=s["clip_by_value"])
    f.running_stats = tree.unflatten_as(f.shape, [RunningStat.from_state(r) for r in s["running_stats"]])
    return f


def _connector_filter_state(connector_dir: Path) -> dict[str, Any] | None:
    """The saved state of the MeanStdFilter connector in a checkpoint (RLlib pickles each component's state), or None."""
    file = connector_dir / "MeanStdFilter" / "state.pkl"
    if not file.is_file():
        return None
    with file.open("rb") as f, old_module_names():
        return pickle.load(f)


def load_rllib_policy(model_path: str | Path) -> tuple[RLlibPolicy, RLlibPolicy]:
    """``(model, policy)`` of an RLlib checkpoint directory (the run's ``model`` or ``checkpoints/rllib_N_steps``).

    The pair mirrors ``agents.runs.sb3_backend.load_policy``; here both are the same object, which has
    ``num_timesteps``. Needs the ``ray`` package, not a running Ray.
    """
    require_ray()
    from ray.rllib.core.rl_module.rl_module import RLModule

    ckpt = Path(model_path).resolve()
    module_dir = ckpt / "learner_group" / "learner" / "rl_module" / "default_policy"
    if not module_dir.is_dir():
        raise ValueError(f"{model_path} is not an RLlib checkpoint of this project (no {module_dir.relative_to(ckpt)}).")
    with old_module_names():  # a checkpoint saved before attitude_gym may name envs.* or agents.* classes
        module = RLModule.from_checkpoint(str(module_dir))
    obs_filter = _filter_from_state(_connector_filter_state(ckpt / "env_runner" / "env_to_module_connector"))
    progress = json.loads((ckpt / _PROGRESS).read_text()) if (ckpt / _PROGRESS).is_file() else {}
    policy = RLlibPolicy(module, obs_filter, module.action_space, progress.get("steps", 0))
    return policy, policy


def policy_from_algorithm(algo: Any, steps: int) -> RLlibPolicy:
    """The algorithm's current policy (the local runner's synced module and merged filter) as an :class:`RLlibPolicy`."""
    from ray.rllib.core import COMPONENT_ENV_TO_MODULE_CONNECTOR

    runner = algo.env_runner
    state = runner.get_state(components=COMPONENT_ENV_TO_MODULE_CONNECTOR).get(COMPONENT_ENV_TO_MODULE_CONNECTOR, {})
    module = algo.get_module()
    return RLlibPolicy(module, _filter_from_state(state.get("MeanStdFilter")), module.action_space, steps)


def read_progress(ckpt: Path) -> dict[str, int] | None:
    """A checkpoint's progress file (``steps`` and ``iteration``, integers), or None if missing, unreadable or incomplete."""
    try:
        progress = json.loads((ckpt / _PROGRESS).read_text())
        return {key: int(progress[key]) for key in ("steps", "iteration")}
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None


def complete_checkpoints(run_dir: str | Path) -> list[tuple[Path, int]]:
    """Every complete checkpoint directory of an RLlib run (its progress file whole), newest first, with its step count."""
    ckpt = Path(run_dir) / CHECKPOINTS
    found = [(int(m.group(1)), p) for p in ckpt.glob("rllib_*_steps") if (m := _CKPT_RE.match(p.name)) and read_progress(p) is not None]
    return [(p, s) for s, p in sorted(found, reverse=True)]


def restorable_checkpoint(run_dir: Path) -> tuple[Path, int] | None:
    """The newest checkpoint whose every pickled state (``algorithm_state.pkl``, the learner's ``state.pkl``, ...) loads.

    RLlib's restore reads them all; one truncated by a crash or a full disk is reported and the
    previous checkpoint tried (``agents.runs.backend.readable_checkpoint`` checks the policy module only).
    """
    for path, steps in complete_checkpoints(run_dir):
        where = "its policy module"
        try:
            for file in sorted(path.rglob("*.pkl")):
                where = str(file.relative_to(path))
                with file.open("rb") as f, old_module_names():
                    pickle.load(f)
            where = "its policy module"
            load_rllib_policy(path)
            return path, steps
        except Exception as exc:  # truncated pickles: EOFError, UnpicklingError, ValueError, ...
            print(f"warning: checkpoint {path.name} cannot be restored ({where}: {type(exc).__name__}: {exc}); trying the previous one.")
    return None


def _point_model(run_dir: Path, ckpt: Path) -> None:
    """Make ``run_dir/model`` a relative symlink to ``ckpt``, atomically (a new link moved over the old one)."""
    tmp = run_dir / f".{MODEL}.{os.getpid()}.tmp"
    tmp.unlink(missing_ok=True)
    os.symlink(os.path.relpath(ckpt, run_dir), tmp)
    os.replace(tmp, run_dir / MODEL)


def save_checkpoint(algo: Any, run_dir: Path, steps: int, iteration: int) -> Path:
    """Save the algorithm into ``checkpoints/rllib_{steps}_steps`` (temporary directory, then rename) and point ``model`` at it."""
    final = run_dir / CHECKPOINTS / f"rllib_{steps}_steps"
    if final.is_dir():
        _point_model(run_dir, final)
        return final
    for stale in final.parent.glob(f".{final.name}.*.tmp"):  # an earlier save of this step that was interrupted
        shutil.rmtree(stale, ignore_errors=True)
    tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
    algo.save_to_path(str(tmp.resolve()))
    (tmp / _PROGRESS).write_text(json.dumps({"steps": steps, "iteration": iteration}) + "\n")
    os.rename(tmp, final)
    atomic_write_text(run_dir / CHECKPOINTS / "last.json", json.dumps({"steps": steps, "model": final.name}, indent=2) + "\n")
    _point_model(run_dir, final)
    return final


def _append_evaluation(run_dir: Path, steps: int, returns: NDArray[np.float64], lengths: NDArray[np.int64]) -> None:
    """Add one row to ``evaluations.npz`` (the layout of SB3's EvalCallback: timesteps, results, ep_lengths)."""
    file = run_dir / "evaluations.npz"
    t, r, n = [], [], []
    if file.is_file():
        with np.load(file) as data:
            keep = data["timesteps"] < steps
            t, r, n = list(data["timesteps"][keep]), list(data["results"][keep]), list(data["ep_lengths"][keep])
    t.append(steps)
    r.append(returns)
    n.append(lengths)

    def write(tmp: Path) -> None:
        with tmp.open("wb") as f:
            np.savez(f, timesteps=np.array(t), results=np.array(r), ep_lengths=np.array(n))

    atomic_save(file, write)


def _evaluate_on_callback_seeds(policy: Any, cfg: RunConfig, seeds: RunSeeds) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Returns and lengths of one deterministic episode per EvalCallback seed (the SB3 path's learning-curve episodes)."""
    ro = rollout(policy, cfg.env_id, seeds.eval_callback, cfg.env_kwargs)
    return ro.reward.sum(axis=0), np.full(len(ro.seeds), ro.reward.shape[0], dtype=np.int64)


def load_policy(model_path: str | Path, cfg: RunConfig) -> tuple[RLlibPolicy, RLlibPolicy]:
    """The contract's loader: :func:`load_rllib_policy` (the run config is not needed)."""
    return load_rllib_policy(model_path)


def keep_checkpoint(run_dir: Path) -> int | None:
    """After an interruption: point ``model`` at the newest complete checkpoint; its steps (None: no checkpoint yet)."""
    latest = complete_checkpoints(run_dir)
    if not latest:
        return None
    _point_model(run_dir, latest[0][0])
    return latest[0][1]


def train(run_dir: Path, cfg: RunConfig, signals: bk.Signals, resume: bool, options: bk.TrainOptions) -> int:
    """Train (or continue) an RLlib run to ``cfg.n_timesteps``; 0 when done, 130/143 when interrupted.

    The contract of ``agents.runs.backend``: checkpoints at iteration boundaries, an interruption
    keeps the newest complete checkpoint as the model and notes itself in ``INTERRUPTED.txt``.
    """
    require_ray()
    import ray

    seeds = cfg.seeds
    ckpt = restorable_checkpoint(run_dir) if resume else None
    if resume and ckpt is None:
        print(f"{run_dir}: no complete checkpoint; starting the run from step 0.")
    residual = None
    base_gains = None
    if (settings := cfg.residual_settings) is not None:
        law, record = load_or_tune(settings.family, run_dir, run_dir, cfg, seeds, progress=options.progress)
        residual = (residual_law(run_dir, None, cfg, seeds, {settings.family.name: law}, record=record), settings)
        base_gains = record["gains"]  # the base's tuned gains, which each runner rebuilds its law from
    build_ppo_config(cfg, base_gains)  # a bad setting fails here, before Ray starts
    # ray.init installs a SIGTERM handler that exits at once; the run's (keep the newest checkpoint, note it) go back over it
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    where = start_ray(options.ray_address, int(cfg.env_runners or 1))
    if threading.current_thread() is threading.main_thread():
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
    print(f"Ray: {where}")
    steps, start_steps, iteration = (ckpt[1], ckpt[1], 0) if ckpt else (0, 0, 0)
    t0 = time.perf_counter()
    algo = None
    try:
        algo = build_algorithm(cfg, base_gains)
        if ckpt:
            with old_module_names():
                algo.restore_from_path(str(ckpt[0].resolve()))
            iteration = (read_progress(ckpt[0]) or {"iteration": 0})["iteration"]
            print(f"resuming {run_dir} from step {steps} of {cfg.n_timesteps} ({ckpt[0].name})")
            bk.note_killed_segment(run_dir, steps)
        save_every, eval_every = int(cfg.save_freq), int(cfg.eval_freq)
        next_save, next_eval = (steps // save_every + 1) * save_every, (steps // eval_every + 1) * eval_every
        bar = None
        if options.progress:
            from tqdm import tqdm

            bar = tqdm(total=cfg.n_timesteps, initial=steps, desc="RLlib training", unit="step", leave=False)
        while steps < cfg.n_timesteps:
            result = algo.train()
            iteration += 1
            sampled = int(result["env_runners"]["num_env_steps_sampled"])
            steps += sampled
            if bar is not None:
                bar.update(sampled)
            if options.verbose:
                lifetime = int(result["env_runners"].get("num_env_steps_sampled_lifetime", -1))  # RLlib's count: drives the lr schedule
                ret = result["env_runners"].get("episode_return_mean")
                print(f"iteration {iteration}: {steps} env steps (RLlib lifetime count {lifetime}), training return {ret}")
            if steps >= next_eval:
                next_eval = (steps // eval_every + 1) * eval_every
                agent = policy_from_algorithm(algo, steps)
                policy = ResidualPolicy(residual[0], agent, residual[1]) if residual else agent
                returns, lengths = _evaluate_on_callback_seeds(policy, cfg, seeds)
                _append_evaluation(run_dir, steps, returns, lengths)
                print(f"step {steps}: evaluation mean return {returns.mean():.4g} ± {returns.std():.3g} ({returns.size} episodes)")
            if steps >= next_save:
                next_save = (steps // save_every + 1) * save_every
                path = save_checkpoint(algo, run_dir, steps, iteration)
                if options.verbose:
                    print(f"checkpoint: {path}")
        if bar is not None:
            bar.close()
        save_checkpoint(algo, run_dir, steps, iteration)
    except KeyboardInterrupt:
        return bk.note_interruption(_SELF, run_dir, signals, steps, cfg.n_timesteps, start_steps, t0)
    except OSError as exc:  # a checkpoint could not be written (disk full, read-only): keep the newest complete one
        return bk.note_save_failure(_SELF, run_dir, exc, steps, start_steps, t0)
    finally:
        with contextlib.suppress(Exception):
            if algo is not None:
                algo.stop()
        ray.shutdown()
        if threading.current_thread() is threading.main_thread():
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
    bk.note_completion(run_dir, start_steps, steps, t0)
    return 0


_SELF = cast(bk.Backend, sys.modules[__name__])  # this module, as the contract's type
