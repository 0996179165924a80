"""Train a Stable-Baselines3 agent on an AttitudeGym env and compare it with the classical baselines on held-out seeds.

``python train.py`` is the main job: PPO on ``AttitudeGym/OrbitAxisSpin-v0`` with the
hyperparameters of ``agents/hyperparams/ppo.yml``, as a residual on a (grid-tuned) classical law
(``--kind residual``, ``agents.control.residual``; the law per env id in ``agents/hyperparams/residual.yml``:
MRP steering on OrbitAxisSpin, PD with its integral term on the opNav envs; ``--kind pure`` makes
the network the whole controller), then the trained agent and the two classical baselines, MRP PD
and MRP steering (``agents.MRPSteering``), are evaluated on the same held-out seeds and compared
(columns agent | PD | steering). A residual agent's base law is tuned before training, the other
baseline at evaluation, both on the training-side seeds; ``--baseline-tuning`` (old name
``--pd-tuning``) chooses grid or rule gains for both baselines. ``--robust`` trains with domain
randomisation (``envs.perturbations.robust_env_kwargs``: the moderate level of every unknown at once), and the
baselines are tuned and compared on that same distribution; the run records the kwargs in its config.
Flags follow rl-baselines3-zoo; see ``python train.py --help``. Everything goes to
the run folder ``{log folder}/{algo}/{env short}_{run}/`` (see ``agents.runs.folder``).

This file is the command line only: the flags, parsed into an ``agents.runs.run.RunSpec``, and one
call of ``agents.runs.run`` (``start``, ``resume`` or ``eval_only``), where everything else lives;
no module of the project imports it.

Ctrl-C or SIGTERM during training keeps the newest complete checkpoint as the run's model and
statistics (never the model in memory, which may be half-way through a gradient step),
notes the interruption in the run folder and exits with 130 or 143; continue with
``python train.py --resume <run folder>``. ``--eval-only <run folder or model.zip>``
re-evaluates a saved model (also a committed ``pretrained/{algo}_{env short}/`` folder).
"""

from __future__ import annotations

import argparse
import ast
import importlib
import math
import shlex
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from attitude_gym import envs  # registers the AttitudeGym ids
from attitude_gym.agents.runs import folder as rf
from attitude_gym.agents.runs import run
from attitude_gym.agents.runs.backend import TrainOptions
from attitude_gym.agents.runs.rllib import require_ray
from attitude_gym.agents.runs.sb3 import ALGOS
from attitude_gym.envs import perturbations

DEFAULT_ENV = "AttitudeGym/OrbitAxisSpin-v0"
KINDS = ("residual", "pure")  # residual RL on a tuned classical law (agents.control.residual) or pure RL (the network is the controller)
DEFAULT_KIND = "residual"


#: the largest count a flag accepts (env steps, envs, episodes, threads): far above any run, far below overflow
MAX_COUNT = 10**12


def _positive_int(text: str) -> int:
    try:
        value = float(text) if "e" in text.lower() else int(text)  # 1e6 as in the zoo's YAML
    except ValueError:
        value = 0
    if not math.isfinite(value) or value < 1 or value != int(value) or value > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"expected a positive integer up to {MAX_COUNT:.0e}, got {text!r}")
    return int(value)


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if not 0 <= value < rf.HELD_OUT_BASE - 100_000:
        raise argparse.ArgumentTypeError(f"seed must be in [0, {rf.HELD_OUT_BASE - 100_000}); seeds >= {rf.HELD_OUT_BASE} are held out")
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
    return key, rf.yaml_safe(value)


def _too_large(value: Any) -> bool:
    """An int that no float can hold (``10**400``): the env would convert it with an OverflowError."""
    if isinstance(value, list | tuple):
        return any(_too_large(v) for v in value)
    if isinstance(value, dict):
        return any(_too_large(v) for v in value.values())
    return isinstance(value, int) and not isinstance(value, bool) and abs(value) > sys.float_info.max


def _plain(value: Any) -> bool:
    if isinstance(value, list | tuple):
        return all(_plain(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return value is None or isinstance(value, bool | int | float | str)


def _command(argv: list[str]) -> str:
    return " ".join(["python train.py", *map(shlex.quote, argv)])


FLAGS: list[tuple[tuple[str, ...], dict[str, Any]]] = [
    (("--algo",), {"choices": sorted(ALGOS), "help": "RL algorithm (default ppo)"}),
    (
        ("--kind",),
        {
            "choices": KINDS,
            "help": f"agent kind (default {DEFAULT_KIND}): 'residual' learns a correction on a tuned classical law "
            "(PD or steering, per env; settings: agents/hyperparams/residual.yml), 'pure' makes the network the whole controller",
        },
    ),
    (("--env",), {"help": f"env id, also module-prefixed as 'attitude_gym.envs:{DEFAULT_ENV}' (default {DEFAULT_ENV})"}),
    (("-n", "--n-timesteps"), {"type": _positive_int, "help": "total env steps (default: YAML n_timesteps)"}),
    (("--seed",), {"type": _seed, "default": 0, "help": "first training seed (default 0)"}),
    (("--n-envs",), {"type": _positive_int, "help": "training sub-envs (default: YAML n_envs)"}),
    (("--eval-freq",), {"type": _positive_int, "default": 50_000, "help": "env steps (all sub-envs) between EvalCallback runs (50000)"}),
    (("--eval-episodes",), {"type": _positive_int, "help": "held-out episodes of the final comparison (default 20)"}),
    (("--save-freq",), {"type": _positive_int, "default": 100_000, "help": "env steps between checkpoints (default 100000)"}),
    (("-f", "--log-folder"), {"default": "logs", "help": "log folder (default logs)"}),
    (("--env-kwargs",), {"type": env_kwarg, "nargs": "+", "metavar": "KEY:VALUE", "help": "env arguments, values as Python literals"}),
    (
        ("--robust",),
        {
            "action": "store_true",
            "help": "train with domain randomisation: the moderate level of every unknown (inertia, disturbance, sensor noise, "
            "misalignment, on wheels a failure in half the episodes; envs.perturbations.robust_env_kwargs) under --env-kwargs; "
            "the classical baselines are tuned on the same distribution",
        },
    ),
    (("--tensorboard-log",), {"help": "TensorBoard folder (default: run folder/tb; '' disables)"}),
    (("--hyperparams",), {"type": Path, "help": "YAML override: zoo schema keyed by env id, or a flat mapping over the defaults"}),
    (
        ("--no-progress",),
        {
            "action": "store_true",
            "help": "no progress bars (default: shown when stdout is a terminal, in training, the grid search and the evaluation)",
        },
    ),
    (
        ("--baseline-tuning", "--pd-tuning"),
        {
            "dest": "baseline_tuning",
            "choices": ("grid", "rule"),
            "help": "gains of both classical baselines (PD, steering): grid search on training seeds (default) or the rule design point",
        },
    ),
    (("--verbose",), {"type": int, "nargs": "?", "const": 1, "default": 0, "help": "SB3 verbosity (default 0; bare flag 1)"}),
    (
        ("--backend",),
        {"choices": ("sb3", "rllib"), "help": "training engine (default sb3); rllib: RLlib PPO on Ray env runners (needs the rllib extra)"},
    ),
    (("--env-runners",), {"type": _positive_int, "help": "rllib: remote env runners, each stepping n_envs / K sub-envs (default 1)"}),
    (("--ray-address",), {"metavar": "ADDR", "help": "rllib: join this Ray cluster ('auto': this node's); default: a local Ray"}),
    (("--num-threads",), {"type": _positive_int, "default": 1, "help": "torch threads (default 1; more contend on shared cores)"}),
]
#: flags whose values come from the run folder's config with --resume and --eval-only
FROM_CONFIG = ("algo", "kind", "env", "env_kwargs", "n_timesteps", "n_envs", "hyperparams", "backend", "env_runners")


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface (rl-baselines3-zoo's flags where they exist)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for names, kwargs in FLAGS:
        p.add_argument(*names, **kwargs)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--eval-only", type=Path, metavar="PATH", help="evaluate a run folder or model .zip against PD, no training")
    mode.add_argument("--resume", type=Path, metavar="RUN", help="continue an interrupted run folder to its planned total")
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse and check the command line; errors exit through argparse with status 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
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
    args.algo, args.env, args.kind = args.algo or "ppo", args.env or DEFAULT_ENV, args.kind or DEFAULT_KIND
    args.backend = args.backend or "sb3"
    if args.backend == "rllib":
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
        args.env_kwargs_dict = {**perturbations.robust_env_kwargs(args.env, args.env_kwargs_dict), **args.env_kwargs_dict}
    try:
        gym.make(args.env, **args.env_kwargs_dict).close()
    except (TypeError, ValueError, OverflowError) as exc:
        parser.error(f"bad --env-kwargs for {args.env}: {exc}")
    return args


def spec_from_args(args: argparse.Namespace) -> run.RunSpec:
    """The new run the parsed flags describe."""
    return run.RunSpec(
        env=args.env,
        algo=args.algo,
        kind=args.kind,
        env_kwargs=dict(args.env_kwargs_dict),
        seed=args.seed,
        n_timesteps=args.n_timesteps,
        n_envs=args.n_envs,
        eval_freq=args.eval_freq,
        eval_episodes=args.eval_episodes,
        save_freq=args.save_freq,
        log_folder=args.log_folder,
        tensorboard_log=args.tensorboard_log,
        hyperparams=args.hyperparams,
        baseline_tuning=args.baseline_tuning,
        backend=args.backend,
        env_runners=args.env_runners,
        command=_command(args.argv),
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = parse_args(argv)
    torch.set_num_threads(args.num_threads)
    progress = not args.no_progress and sys.stdout.isatty()  # bars during training, the grid search and the held-out evaluation
    if args.eval_only is not None:
        return run.eval_only(args.eval_only, args.log_folder, args.eval_episodes, args.baseline_tuning, _command(args.argv), progress)
    options = TrainOptions(verbose=args.verbose, progress=progress, ray_address=args.ray_address)
    if args.resume is not None:
        return run.resume(args.resume, options, args.eval_episodes, args.baseline_tuning)
    return run.start(spec_from_args(args), options)


if __name__ == "__main__":
    # progress lines reach logs at once
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    sys.exit(main())
