"""The values of ``train.py``'s flags and what follows the parsing: the value parsers, the checks, the run spec and the one call.

``train.py`` declares the flags; their ``type=`` parsers (:func:`positive_int`, :func:`seed`,
:func:`env_kwarg`) and everything done with the parsed namespace (:func:`check_args`,
:func:`spec_from_args`, :func:`run_command`) live here, so the command line is testable without
running it. Values are parsed without ``eval``: an env kwarg is ``key:value`` with a Python
literal (``ast.literal_eval``) of plain types, and an integer no float can hold is refused before
the env converts it.
"""

from __future__ import annotations

import argparse
import ast
import importlib
import math
import shlex
import sys
from dataclasses import fields
from typing import Any

import gymnasium as gym

from attitude_gym import envs  # registers the AttitudeGym ids
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs import run
from attitude_gym.agents.runs.config import HELD_OUT_BASE, KINDS
from attitude_gym.agents.runs.files import yaml_safe
from attitude_gym.agents.runs.hyperparams import MAX_COUNT
from attitude_gym.envs import uncertainty_levels

__all__ = [
    "DEFAULT_ENV",
    "FROM_CONFIG",
    "check_args",
    "command_line",
    "env_kwarg",
    "positive_int",
    "run_command",
    "seed",
    "spec_from_args",
]

DEFAULT_ENV = "AttitudeGym/OrbitAxisSpin-v0"
#: flags whose values come from the run folder's config with --resume and --eval-only
FROM_CONFIG = ("algo", "kind", "env", "env_kwargs", "n_timesteps", "n_envs", "hyperparams", "backend", "env_runners")
#: the first seeds a run may start at: its training block must stay below the held-out seeds
MAX_SEED = HELD_OUT_BASE - 100_000


def positive_int(text: str) -> int:
    """A count flag: a positive integer up to :data:`agents.runs.hyperparams.MAX_COUNT` (``1e6`` as in the zoo's YAML too)."""
    try:
        value = float(text) if "e" in text.lower() else int(text)
    except ValueError:
        value = 0
    if not math.isfinite(value) or value < 1 or value != int(value) or value > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"expected a positive integer up to {MAX_COUNT:.0e}, got {text!r}")
    return int(value)


def seed(text: str) -> int:
    """``--seed``: an integer in ``[0, MAX_SEED)``, below the held-out seeds."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if not 0 <= value < MAX_SEED:
        raise argparse.ArgumentTypeError(f"seed must be in [0, {MAX_SEED}); seeds >= {HELD_OUT_BASE} are held out")
    return value


def env_kwarg(text: str) -> tuple[str, Any]:
    """Parse one zoo-style ``key:value`` pair; the value is a Python literal (``ast.literal_eval``, never ``eval``)."""
    key, sep, raw = text.partition(":")
    if not sep or not key.isidentifier():
        raise argparse.ArgumentTypeError(f"expected key:value with an identifier key, got {text!r}")
    try:
        value = ast.literal_eval(raw)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        raise argparse.ArgumentTypeError(
            f"{key}: {raw!r} is not a Python literal (number, bool, None, quoted string, list, tuple, dict); "
            f"quote strings twice, e.g. {key}:\"'velocity'\""
        ) from None
    if not _plain(value):
        raise argparse.ArgumentTypeError(f"{key}: only numbers, bools, None, strings, lists, tuples and dicts are allowed, got {raw!r}")
    if _too_large(value):
        raise argparse.ArgumentTypeError(
            f"{key}: {raw[:30]!r}... holds an integer beyond a float's range (about 1.8e308); give a finite number"
        )
    return key, yaml_safe(value)


def _too_large(value: Any) -> bool:
    """An int that no float can hold (``10**400``): the env would convert it with an OverflowError."""
    if isinstance(value, list | tuple):
        return any(_too_large(v) for v in value)
    if isinstance(value, dict):
        return any(_too_large(v) for v in value.values())
    return isinstance(value, int) and not isinstance(value, bool) and abs(value) > sys.float_info.max


def _plain(value: Any) -> bool:
    """Only numbers, bools, None, strings and (nested) lists, tuples and string-keyed dicts of them."""
    if isinstance(value, list | tuple):
        return all(_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return value is None or isinstance(value, bool | int | float | str)


def command_line(argv: list[str]) -> str:
    """The command as the run records it: ``python train.py`` and the arguments, shell-quoted."""
    return " ".join(["python train.py", *map(shlex.quote, argv)])


def check_args(parser: argparse.ArgumentParser, args: argparse.Namespace, argv: list[str]) -> argparse.Namespace:
    """The parsed ``args`` checked and completed (defaults, the env id, ``--robust``); errors exit through ``parser.error``."""
    args.argv = list(argv)
    args.env_kwargs_dict = dict(args.env_kwargs or [])
    if args.hyperparams is not None and not args.hyperparams.is_file():
        parser.error(f"--hyperparams {args.hyperparams}: no such file; give a YAML file (zoo schema or a flat mapping).")
    source = args.eval_only or args.resume
    if source is not None:
        clash = [f"--{k.replace('_', '-')}" for k in FROM_CONFIG if getattr(args, k) is not None] + ["--robust"] * args.robust
        if clash:
            parser.error(f"{', '.join(clash)}: with --eval-only/--resume these come from the run folder's config; drop them.")
        if not source.exists():
            parser.error(f"{source} does not exist.")
        return args
    args.algo, args.env, args.kind = args.algo or "ppo", args.env or DEFAULT_ENV, args.kind or KINDS[0]
    args.backend = args.backend or bk.DEFAULT_BACKEND
    if args.backend == "rllib":
        from attitude_gym.agents.runs.rllib import require_ray

        require_ray()
        args.env_runners = args.env_runners or 1
    elif args.env_runners is not None or args.ray_address is not None:
        parser.error("--env-runners and --ray-address are for --backend rllib.")
    if ":" in args.env:  # Gymnasium's module-prefixed id ("attitude_gym.envs:AttitudeGym/OrbitAxisSpin-v0"): import, then the bare id
        module, _, bare = args.env.partition(":")
        try:
            importlib.import_module(module)
        except ImportError as exc:
            parser.error(f"--env {args.env}: cannot import {module!r} ({exc}).")
        args.env = bare
    if args.env not in gym.registry:
        parser.error(f"unknown env id {args.env!r}; registered AttitudeGym ids: {list(envs.ENV_IDS)}")
    if args.robust:  # the robust distribution under the user's own kwargs (an explicit value wins)
        args.env_kwargs_dict = {**uncertainty_levels.robust_env_kwargs(args.env, args.env_kwargs_dict), **args.env_kwargs_dict}
    try:
        gym.make(args.env, **args.env_kwargs_dict).close()
    except (TypeError, ValueError, OverflowError) as exc:
        parser.error(f"bad --env-kwargs for {args.env}: {exc}")
    return args


def spec_from_args(args: argparse.Namespace) -> run.RunSpec:
    """The new run the parsed flags describe (each field of ``RunSpec`` is the flag of that name)."""
    given = {f.name: getattr(args, f.name) for f in fields(run.RunSpec) if f.name not in ("env_kwargs", "command")}
    return run.RunSpec(**given, env_kwargs=dict(args.env_kwargs_dict), command=command_line(args.argv))


def run_command(args: argparse.Namespace) -> int:
    """Run what the checked ``args`` say: ``run.eval_only``, ``run.resume`` or ``run.start``; the exit status."""
    import torch

    torch.set_num_threads(args.num_threads)
    progress = not args.no_progress and sys.stdout.isatty()  # bars during training, the grid search and the held-out evaluation
    if args.eval_only is not None:
        return run.eval_only(args.eval_only, args.log_folder, args.eval_episodes, args.baseline_tuning, command_line(args.argv), progress)
    options = bk.TrainOptions(verbose=args.verbose, progress=progress, ray_address=args.ray_address)
    if args.resume is not None:
        return run.resume(args.resume, options, args.eval_episodes, args.baseline_tuning)
    return run.start(spec_from_args(args), options)
