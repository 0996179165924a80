"""Train an RL agent on an AttitudeGym env and compare it with the classical baselines on held-out seeds.

``python train.py`` is the main job: PPO on ``AttitudeGym/OrbitAxisSpin-v0`` with the
hyperparameters of ``agents/hyperparams/ppo.yml``, as a residual on a (grid-tuned) classical law
(``--kind residual``, ``attitude_gym.agents.control.residual``; the law per env id in
``agents/hyperparams/residual.yml``; ``--kind pure`` makes the network the whole controller), trained
by Stable-Baselines3 or, with ``--backend rllib``, by RLlib's PPO on Ray env runners. Then the
trained agent and the two classical baselines, MRP PD and MRP steering, are evaluated on the same
held-out seeds and compared (columns agent | PD | steering); both baselines are tuned on the
training-side seeds (``--baseline-tuning``, old name ``--pd-tuning``: grid or rule gains).
``--robust`` trains with domain randomisation (``attitude_gym.envs.uncertainty_levels.robust_env_kwargs``)
and tunes and compares the baselines on that same distribution. Flags follow rl-baselines3-zoo; see
``python train.py --help``. Everything goes to the run folder ``{log folder}/{algo}/{env short}_{run}/``.

This file is the command line only: the flags, then one call of ``attitude_gym.agents.runs.cli``
(the value parsers, the checks and ``agents.runs.run``'s ``start``, ``resume`` or ``eval_only``);
no module of the project imports it.

Ctrl-C or SIGTERM during training keeps the newest complete checkpoint as the run's model
(never the model in memory), notes the interruption in the run folder and exits with 130 or 143;
continue with ``python train.py --resume <run folder>``. ``--eval-only <run folder or model>``
re-evaluates a saved model (also a committed ``pretrained/`` folder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from attitude_gym.agents.runs import cli
from attitude_gym.agents.runs.backend import BACKENDS, DEFAULT_BACKEND
from attitude_gym.agents.runs.config import KINDS
from attitude_gym.agents.runs.hyperparams import ALGO_NAMES

FLAGS: list[tuple[tuple[str, ...], dict[str, Any]]] = [
    (("--algo",), {"choices": ALGO_NAMES, "help": "RL algorithm (default ppo)"}),
    (
        ("--kind",),
        {
            "choices": KINDS,
            "help": f"agent kind (default {KINDS[0]}): 'residual' learns a correction on a tuned classical law "
            "(PD or steering, per env; settings: agents/hyperparams/residual.yml), 'pure' makes the network the whole controller",
        },
    ),
    (("--env",), {"help": f"env id, also module-prefixed as 'attitude_gym.envs:{cli.DEFAULT_ENV}' (default {cli.DEFAULT_ENV})"}),
    (("-n", "--n-timesteps"), {"type": cli.positive_int, "help": "total env steps (default: YAML n_timesteps)"}),
    (("--seed",), {"type": cli.seed, "default": 0, "help": "first training seed (default 0)"}),
    (("--n-envs",), {"type": cli.positive_int, "help": "training sub-envs (default: YAML n_envs)"}),
    (("--eval-freq",), {"type": cli.positive_int, "default": 50_000, "help": "env steps (all sub-envs) between EvalCallback runs (50000)"}),
    (("--eval-episodes",), {"type": cli.positive_int, "help": "held-out episodes of the final comparison (default 20)"}),
    (("--save-freq",), {"type": cli.positive_int, "default": 100_000, "help": "env steps between checkpoints (default 100000)"}),
    (("-f", "--log-folder"), {"default": "logs", "help": "log folder (default logs)"}),
    (("--env-kwargs",), {"type": cli.env_kwarg, "nargs": "+", "metavar": "KEY:VALUE", "help": "env arguments, values as Python literals"}),
    (
        ("--robust",),
        {
            "action": "store_true",
            "help": "train with domain randomisation: the moderate level of every unknown (inertia, disturbance, sensor noise, "
            "misalignment, on wheels a failure in half the episodes; envs.uncertainty_levels.robust_env_kwargs) under --env-kwargs; "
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
        {
            "choices": tuple(BACKENDS),
            "help": f"training engine (default {DEFAULT_BACKEND}); rllib: RLlib PPO on Ray env runners (needs the rllib extra)",
        },
    ),
    (("--env-runners",), {"type": cli.positive_int, "help": "rllib: remote env runners, each stepping n_envs / K sub-envs (default 1)"}),
    (("--ray-address",), {"metavar": "ADDR", "help": "rllib: join this Ray cluster ('auto': this node's); default: a local Ray"}),
    (("--num-threads",), {"type": cli.positive_int, "default": 1, "help": "torch threads (default 1; more contend on shared cores)"}),
]


def build_parser() -> argparse.ArgumentParser:
    """The command-line interface (rl-baselines3-zoo's flags where they exist)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    for names, kwargs in FLAGS:
        p.add_argument(*names, **kwargs)
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--eval-only", type=Path, metavar="PATH", help="evaluate a run folder or model against the classical baselines")
    mode.add_argument("--resume", type=Path, metavar="RUN", help="continue an interrupted run folder to its planned total")
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Parse and check the command line; errors exit through argparse with status 2."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    return cli.check_args(parser, parser.parse_args(argv), argv)


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    return cli.run_command(parse_args(argv))


if __name__ == "__main__":
    # progress lines reach logs at once
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]
    sys.exit(main())
