"""The SB3 backend (``agents.runs.backend``): Stable-Baselines3 agents (PPO, SAC, TD3, A2C) on the native vector envs.

The training loop (:func:`train`), checkpoints at rollout boundaries (``agents.runs.folder``), loading
(:func:`load_policy`) and the model-building below.

Hyperparameters live in ``agents/hyperparams/{algo}.yml`` keyed by env id, in
rl-baselines3-zoo's schema, so that the same file trains with ``python train.py`` and with
``python -m rl_zoo3.train --gym-packages attitude_gym.envs -conf agents/hyperparams/ppo.yml``: ``n_envs``,
``n_timesteps``, ``policy``, ``normalize`` (bool, a mapping of ``VecNormalize`` arguments or the
zoo's ``"dict(norm_obs=True, ...)"`` string), ``noise_type``/``noise_std`` for off-policy
exploration, ``policy_kwargs`` as the zoo's Python string (``"dict(net_arch=[128, 128],
activation_fn=nn.Tanh)"``), and the algorithm's own constructor arguments. ``learning_rate`` and
``clip_range`` accept the zoo's ``lin_<value>`` linear schedules.

The zoo evaluates those strings; here they are parsed without ``eval`` (:func:`parse_kwargs`): a
``dict(...)`` call or ``{...}`` literal of numbers, strings, booleans, None, lists, tuples and nested
dicts, where the only names are the classes in :data:`POLICY_NAMES` (``activation_fn=nn.Tanh``,
``optimizer_class=th.optim.Adam``); anything else is a ``ValueError`` naming it. The loaded
hyperparameters keep those names as text (``"nn.Tanh"``), so they stay plain YAML in a run
folder's ``config.yml``; :func:`build_model` turns them into the classes. The mapping form of
older run folders (``policy_kwargs: {activation_fn: tanh}``, names of :data:`ACTIVATIONS`) still loads.

The settings of a residual agent (``agents.control.residual.ResidualConfig``) are no algorithm's
hyperparameters: they live in ``agents/hyperparams/residual.yml``, keyed by env id
(:func:`load_residual_settings`); an override file may carry them as a ``residual`` mapping,
which is never passed to the algorithm.

Training envs are ``envs.sb3.SB3VecEnv`` (the batched core, no per-env Python
loop) wrapped in ``VecMonitor`` and, if ``normalize``, ``VecNormalize``, whose
statistics are saved beside the model.
"""

from __future__ import annotations

import ast
import copy
import json
import math
import pickle
import sys
import time
from pathlib import Path
from typing import Any, cast

import numpy as np
from stable_baselines3 import A2C, PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike
from stable_baselines3.common.vec_env import VecEnv, VecMonitor, VecNormalize
from torch import nn, optim

from attitude_gym.agents.control.residual import ResidualConfig, ResidualVectorWrapper
from attitude_gym.agents.evaluation import NormalizedPolicy
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs import folder as rf
from attitude_gym.agents.runs.baselines import load_or_tune
from attitude_gym.agents.runs.legacy import old_module_names
from attitude_gym.envs.sb3 import SB3VecEnv, make_sb3_vec_env

__all__ = [
    "ACTIVATIONS",
    "ALGOS",
    "HYPERPARAMS_DIR",
    "MODEL",
    "NAME",
    "POLICY_NAMES",
    "LinearSchedule",
    "build_model",
    "check_settings",
    "complete_checkpoints",
    "count_setting",
    "keep_checkpoint",
    "load_hyperparams",
    "load_policy",
    "load_residual_settings",
    "make_training_env",
    "parse_kwargs",
    "train",
]

NAME = "sb3"
#: the run folder's model (its statistics: ``vecnormalize.pkl``)
MODEL = "model.zip"
ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC, "td3": TD3, "a2c": A2C}
#: The short activation names of the mapping form of ``policy_kwargs`` (older run folders).
ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
#: The names a ``policy_kwargs`` string may use, by the argument they may be given to, spelt as in the zoo's files.
POLICY_NAMES: dict[str, dict[str, type]] = {
    "activation_fn": {f"nn.{c.__name__}": c for c in (nn.Tanh, nn.ReLU, nn.ELU, nn.LeakyReLU, nn.GELU, nn.SiLU)},
    "optimizer_class": {
        **{f"th.optim.{c.__name__}": c for c in (optim.Adam, optim.AdamW, optim.RMSprop, optim.SGD)},
        "RMSpropTFLike": RMSpropTFLike,
    },
}
HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"

# Keys of the zoo schema that are not constructor arguments of the algorithm.
_ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "residual")


def _check_algo(algo: str) -> str:
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {sorted(ALGOS)}, got {algo!r}.")
    return algo


def _dotted(node: ast.expr) -> str | None:
    """``nn.Tanh`` for the expression ``nn.Tanh``; None if it is not a (dotted) name."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _literal(node: ast.expr, key: str, where: str) -> Any:
    """The value of ``node`` given to argument ``key``: literals, lists, tuples, dicts and allow-listed names."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float | str | bool | type(None)):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd) and isinstance(node.operand, ast.Constant):
        value = node.operand.value
        if isinstance(value, int | float) and not isinstance(value, bool):
            return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.List | ast.Tuple):
        items = [_literal(e, key, where) for e in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict | ast.Call):
        return _mapping(node, where)
    name = _dotted(node)
    if name is not None:
        allowed = POLICY_NAMES.get(key, {})
        if name in allowed:
            return name
        hint = f"one of {sorted(allowed)}" if allowed else f"names only for {sorted(POLICY_NAMES)}"
        raise ValueError(f"{where}: the name {name!r} (given to {key!r}) is not allowed here; this loader accepts {hint}.")
    raise ValueError(
        f"{where}: {ast.unparse(node)!r} (given to {key!r}) is not a literal; only literals, lists, dicts and names are accepted."
    )


def _mapping(node: ast.expr, where: str) -> dict[str, Any]:
    """A ``dict(k=v, ...)`` call or ``{"k": v}`` literal as a dict."""
    if isinstance(node, ast.Call):
        if _dotted(node.func) != "dict" or node.args:
            raise ValueError(f"{where}: {ast.unparse(node)!r} is refused; only dict(key=value, ...) calls are accepted.")
        if any(k.arg is None for k in node.keywords):
            raise ValueError(f"{where}: ** unpacking is not accepted in {ast.unparse(node)!r}.")
        return {str(k.arg): _literal(k.value, str(k.arg), where) for k in node.keywords}
    if isinstance(node, ast.Dict):
        out: dict[str, Any] = {}
        for k, v in zip(node.keys, node.values, strict=True):
            if not (isinstance(k, ast.Constant) and isinstance(k.value, str)):
                raise ValueError(f"{where}: dict keys must be strings, got {ast.unparse(k) if k is not None else '**'!r}.")
            out[k.value] = _literal(v, k.value, where)
        return out
    raise ValueError(f"{where}: {ast.unparse(node)!r} is refused; give dict(key=value, ...) or a mapping.")


def parse_kwargs(value: Any, where: str = "policy_kwargs") -> dict[str, Any]:
    """A zoo keyword-argument string (``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``) or mapping, as a dict.

    Parsed with ``ast``, never evaluated; names allowed by :data:`POLICY_NAMES` stay as their text
    (``"nn.Tanh"``). A mapping is returned as a copy; anything else is a ``ValueError`` naming ``where``.
    """
    if value is None:
        return {}
    if isinstance(value, dict):
        return copy.deepcopy(value)
    if not isinstance(value, str):
        raise ValueError(f"{where} must be a mapping or a string such as 'dict(net_arch=[64, 64])', got {value!r}.")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{where}: {value!r} is not valid Python ({exc.msg}).") from None
    return _mapping(tree.body, where)


def resolve_policy_names(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``policy_kwargs`` with the names of :data:`POLICY_NAMES` (or the short ones of :data:`ACTIVATIONS`) as classes."""
    out = dict(policy_kwargs)
    for key, allowed in POLICY_NAMES.items():
        name = out.get(key)
        if not isinstance(name, str):
            continue
        if key == "activation_fn" and name in ACTIVATIONS:
            out[key] = ACTIVATIONS[name]
        elif name in allowed:
            out[key] = allowed[name]
        else:
            raise ValueError(f"policy_kwargs.{key} must be one of {sorted(allowed)}, got {name!r}.")
    return out


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` for ``env_id`` from ``path`` (default ``agents/hyperparams/{algo}.yml``).

    ``policy_kwargs`` is parsed into a mapping (:func:`parse_kwargs`).
    """
    _check_algo(algo)
    file = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not file.is_file():
        raise ValueError(f"hyperparameter file {file} does not exist.")
    table = rf.load_yaml(file.read_text(), str(file)) or {}
    if not isinstance(table, dict):
        raise ValueError(f"{file} must be a YAML mapping keyed by env id, got {type(table).__name__}.")
    if env_id not in table:
        raise ValueError(f"{file} has no entry for {env_id!r}; it has {sorted(map(str, table))}. Add one in the zoo schema.")
    hp = copy.deepcopy(table[env_id])
    if not isinstance(hp, dict):
        raise ValueError(f"{file}: entry {env_id!r} must be a mapping of hyperparameters, got {hp!r}.")
    for key in ("n_envs", "n_timesteps", "policy"):
        if key not in hp:
            raise ValueError(f"{file}: entry {env_id!r} lacks the required key {key!r}.")
    hp["n_envs"], hp["n_timesteps"] = count_setting(hp["n_envs"], "n_envs"), count_setting(hp["n_timesteps"], "n_timesteps")
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = parse_kwargs(hp["policy_kwargs"], f"{file}: {env_id}: policy_kwargs")
    return hp


#: the largest count (``n_envs``, ``n_timesteps``, ``n_steps``, ...) a hyperparameter file may give: far above any run
MAX_COUNT = 10**12


def _finite(value: Any) -> bool:
    """``value`` is a finite real number (an int too large for a float is not: no OverflowError)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def count_setting(value: Any, key: str) -> int:
    """``value`` as a count in [1, 10**12] (an integral float such as YAML's ``1.0e6`` too); ValueError naming ``key``."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not _finite(value)
        or value != int(value)
        or not 1 <= value <= MAX_COUNT
    ):
        raise ValueError(f"{key} must be a positive integer up to {MAX_COUNT:.0e}, got {str(value)[:40]!r}.")
    return int(value)


def load_residual_settings(env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The residual settings for ``env_id`` from ``path`` (default ``agents/hyperparams/residual.yml``)."""
    file = Path(path) if path is not None else HYPERPARAMS_DIR / "residual.yml"
    table = rf.load_yaml(file.read_text(), str(file)) or {}
    if env_id not in table:
        raise ValueError(f"{file} has no residual settings for {env_id!r}; it has {sorted(table)}.")
    return dict(table[env_id] or {})


def _normalize_kwargs(normalize: Any) -> dict[str, Any] | None:
    if normalize in (None, False):
        return None
    if normalize is True:
        return {}
    message = "normalize must be a bool or a mapping of VecNormalize arguments (or the zoo's 'dict(norm_obs=True, ...)' string)"
    if isinstance(normalize, dict | str):
        try:
            return parse_kwargs(normalize, "normalize")
        except ValueError as exc:
            raise ValueError(f"{message}, got {normalize!r}: {exc}") from None
    raise ValueError(f"{message}, got {normalize!r}.")


def make_training_env(
    env_id: str,
    n_envs: int,
    seed: int,
    normalize: Any = False,
    env_kwargs: dict[str, Any] | None = None,
    training: bool = True,
    stats_path: str | Path | None = None,
    residual: tuple[Any, ResidualConfig] | None = None,
) -> VecEnv:
    """SB3 VecEnv of ``n_envs`` sub-envs (sub-env i seeded ``seed + i``), monitored and optionally normalised.

    With ``stats_path`` the ``VecNormalize`` statistics are loaded from that file. With
    ``residual = (baseline, settings)`` the agent's actions are residuals on that tuned classical
    law (``agents.control.residual.ResidualVectorWrapper`` on the native vector env, below SB3's
    adapter and the normalisation).
    """
    sb3 = cast(SB3VecEnv, make_sb3_vec_env(env_id, n_envs, seed=seed, monitor=False, **(env_kwargs or {})))  # monitored below
    if residual is not None:
        sb3 = SB3VecEnv(ResidualVectorWrapper(sb3.vector_env, *residual))
        sb3.seed(seed)
    venv: VecEnv = VecMonitor(sb3)
    if stats_path is not None:
        with old_module_names():
            venv = VecNormalize.load(str(stats_path), venv)
        venv.training = training
        return venv
    norm = _normalize_kwargs(normalize)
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


def _schedule(key: str, value: Any) -> Any:
    """Parse zoo schedule strings (``lin_3e-4``) of ``learning_rate`` and ``clip_range``."""
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"{key} must be a number or 'lin_<number>', got {value!r}.")
        try:
            initial = float(value[4:])
        except ValueError:
            raise ValueError(f"{key} must be a number or 'lin_<number>', got {value!r}.") from None
        if not _finite(initial) or initial <= 0.0:
            raise ValueError(f"{key}: the initial value of {value!r} must be a positive finite number.")
        return LinearSchedule(initial)
    if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value) or value <= 0.0:
        raise ValueError(f"{key} must be a positive finite number or 'lin_<number>', got {value!r}.")
    return value


# Constructor arguments of the algorithms that are counts (positive integers) or real numbers, checked by type and range.
_COUNTS = ("n_steps", "batch_size", "n_epochs", "buffer_size", "learning_starts", "gradient_steps", "policy_delay")
_REALS = ("gamma", "gae_lambda", "vf_coef", "max_grad_norm", "tau", "target_policy_noise", "target_noise_clip")


def _check_numbers(algo: str, hp: dict[str, Any]) -> None:
    ent = hp.get("ent_coef", 0.0)
    if isinstance(ent, str):
        if algo != "sac" or not ent.startswith("auto"):
            raise ValueError(f"ent_coef {ent!r}: only SAC learns its entropy coefficient ('auto'); give a number >= 0 for {algo}.")
    elif isinstance(ent, bool) or not isinstance(ent, int | float) or not _finite(ent) or ent < 0:
        raise ValueError(f"ent_coef must be a finite number >= 0, got {ent!r}.")
    for key in _COUNTS:
        if key in hp:
            v = hp[key]
            if isinstance(v, bool) or not isinstance(v, int) or not (0 if key == "learning_starts" else 1) <= v <= MAX_COUNT:
                raise ValueError(f"{key} must be a positive integer up to {MAX_COUNT:.0e}, got {str(v)[:40]!r}.")
    for key in _REALS:
        if key in hp:
            v = hp[key]
            if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v) or v < 0:
                raise ValueError(f"{key} must be a finite non-negative number, got {v!r}.")
    for key in ("gamma", "gae_lambda", "tau"):
        if key in hp and not 0.0 <= hp[key] <= 1.0:
            raise ValueError(f"{key} must be in [0, 1], got {hp[key]!r}.")


#: the range of ``policy_kwargs.log_std_init``: a std of e^-10 .. e^2 of the action range [-1, 1]
LOG_STD_INIT_RANGE = (-10.0, 2.0)


def _layers(value: Any, where: str) -> None:
    if not isinstance(value, list | tuple) or not all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 65536 for n in value):
        raise ValueError(f"{where} must be a list of layer widths (integers in [1, 65536]), got {str(value)[:60]!r}.")


def _check_policy_kwargs(policy_kwargs: dict[str, Any]) -> None:
    """Refuse the ``policy_kwargs`` that pass SB3's constructor and then fail in torch (or train on NaN)."""
    if "net_arch" in policy_kwargs:
        arch = policy_kwargs["net_arch"]
        if isinstance(arch, dict):
            for key, layers in arch.items():
                _layers(layers, f"policy_kwargs.net_arch[{key!r}]")
        else:
            _layers(arch, "policy_kwargs.net_arch")
    if "log_std_init" in policy_kwargs:
        v, (lo, hi) = policy_kwargs["log_std_init"], LOG_STD_INIT_RANGE
        if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v) or not lo <= v <= hi:
            raise ValueError(
                f"policy_kwargs.log_std_init must be a number in [{lo:g}, {hi:g}] (log of the action std), got {str(v)[:40]!r}."
            )


def _algo_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    _check_numbers(algo, hp)
    kwargs = {k: v for k, v in hp.items() if k not in _ZOO_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            kwargs[key] = _schedule(key, kwargs[key])
    policy_kwargs = resolve_policy_names(parse_kwargs(kwargs.pop("policy_kwargs", None)))
    _check_policy_kwargs(policy_kwargs)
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
    cls = ALGOS[_check_algo(algo)]
    kwargs = _algo_kwargs(algo, hyperparams, int(np.prod(env.action_space.shape or (1,))))
    try:
        return cls(hyperparams["policy"], env, seed=seed, tensorboard_log=tensorboard_log, verbose=verbose, device="cpu", **kwargs)
    except (TypeError, AssertionError, RuntimeError, OverflowError) as exc:  # SB3 asserts some constraints (n_steps * n_envs > 1, ...)
        raise ValueError(f"bad hyperparameter for {algo}: {exc}") from exc


# ------------------------------------------------------------------------------ the backend contract
def check_settings(algo: str, hyperparams: dict[str, Any], env_runners: int | None) -> None:
    """Every SB3 algorithm of :data:`ALGOS` trains here; the hyperparameters are checked by building the model (``run.new_run``)."""
    _check_algo(algo)


def load_algorithm(algo: str, path: str | Path, **kwargs: Any) -> BaseAlgorithm:
    """``ALGOS[algo].load(path, **kwargs)``, also for a model saved under the old module paths (``agents.runs.sb3``, ...)."""
    with old_module_names():
        return ALGOS[algo].load(str(path), **kwargs)


def load_policy(model_path: str | Path, cfg: dict[str, Any]) -> tuple[BaseAlgorithm, NormalizedPolicy]:
    """Load a model of the run ``cfg`` (CPU) and wrap it with the observation normalisation saved beside it, if any."""
    model = load_algorithm(cfg["algo"], model_path, device="cpu")
    stats = rf.vecnormalize_path_for(model_path)
    if not stats.is_file():
        return model, NormalizedPolicy(model)
    with stats.open("rb") as f, old_module_names():
        vn = pickle.load(f)  # the pickled VecNormalize without its venv
    obs_rms = vn.obs_rms if vn.norm_obs else None
    return model, NormalizedPolicy(model, obs_rms, clip_obs=vn.clip_obs, epsilon=vn.epsilon)


#: every complete checkpoint of an SB3 run, newest first (``agents.runs.folder``)
complete_checkpoints = rf.complete_checkpoints
#: after an interruption: ``model.zip`` and its statistics become the newest complete checkpoint
keep_checkpoint = rf.restore_last_checkpoint


def residual_base(run_dir: Path, cfg: dict[str, Any], seeds: rf.RunSeeds, progress: bool = False) -> tuple[Any, ResidualConfig] | None:
    """``(tuned baseline, settings)`` of a residual run (tuned now on the training-side seeds, or its record reused); None if pure."""
    if cfg.get("kind", "pure") != "residual":
        return None
    settings = ResidualConfig.from_dict(cfg["residual"])
    return load_or_tune(settings.family, run_dir, run_dir, cfg, seeds, progress=progress)[0], settings


def train(run_dir: Path, cfg: dict[str, Any], signals: bk.Signals, resume: bool, options: bk.TrainOptions) -> int:
    """Train (or continue training) to ``cfg["n_timesteps"]``; 0 when done, 130/143 when interrupted."""
    algo, env_id, hp, kw = cfg["algo"], cfg["env_id"], cfg["hyperparams"], cfg["env_kwargs"]
    seeds = rf.RunSeeds.from_config(cfg["seeds"])
    ckpt = bk.readable_checkpoint(_SELF, run_dir, cfg) if resume else None
    if resume and ckpt is None:
        print(f"{run_dir}: no complete checkpoint; starting the run from step 0.")
    stats = rf.vecnormalize_path_for(ckpt[0]) if ckpt and hp.get("normalize") else None
    residual = residual_base(run_dir, cfg, seeds, options.progress)
    norm = hp.get("normalize", False)
    env = make_training_env(env_id, cfg["n_envs"], seeds.train[0], norm, kw, training=True, stats_path=stats, residual=residual)
    eval_env = make_training_env(env_id, len(seeds.eval_callback), seeds.eval_callback[0], norm, kw, training=False, residual=residual)
    if ckpt:
        model = load_algorithm(algo, ckpt[0], env=env, device="cpu", tensorboard_log=cfg["tensorboard_log"], verbose=options.verbose)
        last = run_dir / rf.CHECKPOINTS / "last.json"
        buffer = run_dir / rf.CHECKPOINTS / "replay_buffer.pkl"
        if buffer.is_file() and last.is_file() and json.loads(last.read_text()).get("replay_buffer_steps") == ckpt[1]:
            model.load_replay_buffer(str(buffer))  # type: ignore[attr-defined]
        print(f"resuming {run_dir} from step {model.num_timesteps} of {cfg['n_timesteps']} ({ckpt[0].name})")
        bk.note_killed_segment(run_dir, ckpt[1])
    else:
        model = build_model(algo, env, hp, cfg["seed"], cfg["tensorboard_log"], options.verbose)
    checkpoint = rf.RolloutCheckpoint(run_dir, cfg["save_freq"], verbose=options.verbose)
    evaluator = rf.EvalOnSeeds(eval_env, run_dir, cfg["eval_freq"], seeds.eval_callback, verbose=options.verbose)
    start_steps, t0 = model.num_timesteps, time.perf_counter()
    remaining = cfg["n_timesteps"] - model.num_timesteps
    try:
        if remaining > 0:
            model.learn(remaining, callback=[checkpoint, evaluator], progress_bar=options.progress, reset_num_timesteps=ckpt is None)
            evaluator.evaluate_final()  # the learning curve ends at the final step, and a short run has one
    except KeyboardInterrupt:
        return bk.note_interruption(_SELF, run_dir, signals, model.num_timesteps, cfg["n_timesteps"], start_steps, t0)
    except OSError as exc:  # a checkpoint or evaluation could not be written (disk full, read-only)
        return bk.note_save_failure(_SELF, run_dir, exc, model.num_timesteps, start_steps, t0)
    finally:
        env.close()
        eval_env.close()
    try:
        rf.save_final(model, run_dir, checkpoint)
    except OSError as exc:  # disk full, read-only: the newest complete checkpoint is what the run keeps
        return bk.note_save_failure(_SELF, run_dir, exc, model.num_timesteps, start_steps, t0)
    bk.note_completion(run_dir, start_steps, model.num_timesteps, t0)
    return 0


_SELF = cast(bk.Backend, sys.modules[__name__])  # this module, as the contract's type
