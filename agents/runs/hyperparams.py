"""rl-baselines3-zoo's hyperparameter schema: the files ``agents/hyperparams/{algo}.yml`` keyed by env id, read and checked.

The same file trains with ``python train.py`` (either backend) and with
``python -m rl_zoo3.train --gym-packages attitude_gym.envs -conf agents/hyperparams/ppo.yml``: ``n_envs``,
``n_timesteps``, ``policy``, ``normalize`` (bool, a mapping of ``VecNormalize`` arguments or the
zoo's ``"dict(norm_obs=True, ...)"`` string), ``noise_type``/``noise_std`` for off-policy
exploration, ``frame_stack`` (the last n observations side by side: ``agents.runs.frame_stack``),
``privileged_critic`` and ``caps`` (PPO on the SB3 backend: the asymmetric actor-critic of
``agents.runs.privileged_critic`` and the CAPS smoothness terms of ``agents.runs.caps``, :data:`METHOD_KEYS`),
``policy_kwargs`` as the zoo's Python string (``"dict(net_arch=[128, 128], activation_fn=nn.Tanh)"``), and the
algorithm's own constructor arguments. ``learning_rate`` and
``clip_range`` accept the zoo's ``lin_<value>`` linear schedules (:func:`parse_schedule`).

The zoo evaluates those strings; here they are parsed without ``eval`` (:func:`parse_kwargs`): a
``dict(...)`` call or ``{...}`` literal of numbers, strings, booleans, None, lists, tuples and nested
dicts, where the only names are those of :data:`POLICY_NAMES` (``activation_fn=nn.Tanh``,
``optimizer_class=th.optim.Adam``); anything else is a ``ValueError`` naming it. The loaded
hyperparameters keep those names as text (``"nn.Tanh"``), so they stay plain YAML in a run
folder's ``config.yml``; :func:`resolve_policy_names` turns them into the classes (imported then, so
this module imports neither SB3 nor torch). The mapping form of older run folders
(``policy_kwargs: {activation_fn: tanh}``, names of :data:`ACTIVATIONS`) still loads.

The settings of a residual agent (``agents.control.residual.ResidualConfig``) are no algorithm's
hyperparameters: they live in ``agents/hyperparams/residual.yml``, keyed by env id
(:func:`load_residual_settings`); an override file may carry them as a ``residual`` mapping,
which is never passed to the algorithm (:data:`ZOO_KEYS`).
"""

from __future__ import annotations

import ast
import copy
import importlib
from pathlib import Path
from typing import Any

from attitude_gym.agents.numbers import is_finite_number as _finite
from attitude_gym.agents.runs.files import load_yaml
from attitude_gym.agents.runs.frame_stack import check_frame_stack

__all__ = [
    "ACTIVATIONS",
    "ALGO_NAMES",
    "HYPERPARAMS_DIR",
    "LOG_STD_INIT_RANGE",
    "MAX_COUNT",
    "METHOD_KEYS",
    "POLICY_NAMES",
    "ZOO_KEYS",
    "check_algo",
    "check_hyperparams",
    "count_setting",
    "load_hyperparams",
    "load_residual_settings",
    "normalize_kwargs",
    "parse_kwargs",
    "parse_schedule",
    "resolve_policy_names",
]

#: the algorithms with a hyperparameter file (``agents/hyperparams/{algo}.yml``); the SB3 backend trains them all
#: (``ppo_lstm``: sb3-contrib's RecurrentPPO, rl-zoo3's name for it)
ALGO_NAMES = ("a2c", "ppo", "ppo_lstm", "sac", "td3")
HYPERPARAMS_DIR = Path(__file__).resolve().parents[1] / "hyperparams"
#: the largest count (``n_envs``, ``n_timesteps``, ``n_steps``, ...) a hyperparameter file or a flag may give: far above any run
MAX_COUNT = 10**12
#: keys of the zoo schema that are not constructor arguments of the algorithm
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "noise_type", "noise_std", "frame_stack", "residual")
#: the learned-controller options (issue 27 part 5), no constructor arguments either: ``privileged_critic`` (true, or a
#: list of feature names: the critic's privileged features, ``agents.runs.privileged_critic``) and ``caps``
#: (``{temporal, spatial, sigma}``: the CAPS smoothness terms of PPO's policy loss, ``agents.runs.caps``); PPO only
METHOD_KEYS = ("privileged_critic", "caps")
#: the short activation names of the mapping form of ``policy_kwargs`` (older run folders) -> the class's import path
ACTIVATIONS: dict[str, str] = {"tanh": "torch.nn:Tanh", "relu": "torch.nn:ReLU", "elu": "torch.nn:ELU", "leaky_relu": "torch.nn:LeakyReLU"}
#: the names a ``policy_kwargs`` string may use, by the argument they may be given to, spelt as in the zoo's files -> import path
POLICY_NAMES: dict[str, dict[str, str]] = {
    "activation_fn": {f"nn.{c}": f"torch.nn:{c}" for c in ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU")},
    "optimizer_class": {
        **{f"th.optim.{c}": f"torch.optim:{c}" for c in ("Adam", "AdamW", "RMSprop", "SGD")},
        "RMSpropTFLike": "stable_baselines3.common.sb2_compat.rmsprop_tf_like:RMSpropTFLike",
    },
}


def check_algo(algo: str) -> str:
    """``algo`` if it has a hyperparameter file here (:data:`ALGO_NAMES`); else ValueError naming the choices."""
    if algo not in ALGO_NAMES:
        raise ValueError(f"algo must be one of {sorted(ALGO_NAMES)}, got {algo!r}.")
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


def _import(path: str) -> type:
    """The class at ``"module:attr"``."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def resolve_policy_names(policy_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``policy_kwargs`` with the names of :data:`POLICY_NAMES` (or the short ones of :data:`ACTIVATIONS`) as classes."""
    out = dict(policy_kwargs)
    for key, allowed in POLICY_NAMES.items():
        name = out.get(key)
        if not isinstance(name, str):
            continue
        if key == "activation_fn" and name in ACTIVATIONS:
            out[key] = _import(ACTIVATIONS[name])
        elif name in allowed:
            out[key] = _import(allowed[name])
        else:
            raise ValueError(f"policy_kwargs.{key} must be one of {sorted(allowed)}, got {name!r}.")
    return out


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` for ``env_id`` from ``path`` (default ``agents/hyperparams/{algo}.yml``).

    ``policy_kwargs`` is parsed into a mapping (:func:`parse_kwargs`).
    """
    check_algo(algo)
    file = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not file.is_file():
        raise ValueError(f"hyperparameter file {file} does not exist.")
    table = load_yaml(file.read_text(), str(file)) or {}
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
    table = load_yaml(file.read_text(), str(file)) or {}
    if env_id not in table:
        raise ValueError(f"{file} has no residual settings for {env_id!r}; it has {sorted(table)}.")
    return dict(table[env_id] or {})


def normalize_kwargs(normalize: Any) -> dict[str, Any] | None:
    """The ``VecNormalize`` arguments of the ``normalize`` setting ({} for True), None when not normalised; ValueError if bad."""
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


def parse_schedule(key: str, value: Any) -> tuple[float, bool]:
    """``(initial value, linear)`` of a ``learning_rate`` or ``clip_range`` setting: a positive number or the zoo's ``lin_<number>``."""
    if isinstance(value, str):
        if not value.startswith("lin_"):
            raise ValueError(f"{key} must be a number or 'lin_<number>', got {value!r}.")
        try:
            initial = float(value[4:])
        except ValueError:
            raise ValueError(f"{key} must be a number or 'lin_<number>', got {value!r}.") from None
        if not _finite(initial) or initial <= 0.0:
            raise ValueError(f"{key}: the initial value of {value!r} must be a positive finite number.")
        return initial, True
    if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value) or value <= 0.0:
        raise ValueError(f"{key} must be a positive finite number or 'lin_<number>', got {value!r}.")
    return value, False


# Constructor arguments of the algorithms that are counts (positive integers) or real numbers, checked by type and range.
_COUNTS = ("n_steps", "batch_size", "n_epochs", "buffer_size", "learning_starts", "gradient_steps", "policy_delay")
#: RecurrentPPO's (``ppo_lstm``) counts in ``policy_kwargs``: the LSTM's units and layers
_LSTM_COUNTS = ("lstm_hidden_size", "n_lstm_layers")
_REALS = ("gamma", "gae_lambda", "vf_coef", "max_grad_norm", "tau", "target_policy_noise", "target_noise_clip")


def _check_numbers(algo: str, hp: dict[str, Any]) -> None:
    """Refuse counts and reals of the wrong type or range (``ent_coef`` may be SAC's ``auto``)."""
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
    for key in _LSTM_COUNTS:
        v = policy_kwargs.get(key, 1)
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 65536:
            raise ValueError(f"policy_kwargs.{key} must be an integer in [1, 65536] (ppo_lstm's LSTM), got {str(v)[:40]!r}.")
    if "log_std_init" in policy_kwargs:
        v, (lo, hi) = policy_kwargs["log_std_init"], LOG_STD_INIT_RANGE
        if isinstance(v, bool) or not isinstance(v, int | float) or not _finite(v) or not lo <= v <= hi:
            raise ValueError(
                f"policy_kwargs.log_std_init must be a number in [{lo:g}, {hi:g}] (log of the action std), got {str(v)[:40]!r}."
            )


def check_hyperparams(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    """The checked ``policy_kwargs`` of ``hp`` (names as classes); ValueError naming the first bad setting of ``algo``'s entry."""
    _check_numbers(algo, hp)
    check_frame_stack(hp.get("frame_stack"))
    for key in ("learning_rate", "clip_range"):
        if key in hp:
            parse_schedule(key, hp[key])
    policy_kwargs = resolve_policy_names(parse_kwargs(hp.get("policy_kwargs")))
    _check_policy_kwargs(policy_kwargs)
    _check_learned_methods(algo, hp)
    return policy_kwargs


def _check_learned_methods(algo: str, hp: dict[str, Any]) -> None:
    """Refuse a bad ``privileged_critic`` or ``caps`` setting (their modules are imported only when one is set: torch)."""
    if hp.get("privileged_critic") not in (None, False):
        from attitude_gym.agents.runs.privileged_critic import check_privileged_critic

        check_privileged_critic(hp["privileged_critic"], algo, hp.get("frame_stack"))
    if hp.get("caps") is not None:
        from attitude_gym.agents.runs.caps import check_caps

        check_caps(hp["caps"], algo)
