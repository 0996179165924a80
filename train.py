"""Train a Stable-Baselines3 agent on an AttitudeGym env and compare it with the classical baselines on held-out seeds.

``python train.py`` is the main job: PPO on ``AttitudeGym/OrbitAxisSpin-v0`` with the
hyperparameters of ``agents/hyperparams/ppo.yml``, as a residual on a (grid-tuned) classical law
(``--kind residual``, ``agents.residual``; the law per env id in ``agents/hyperparams/residual.yml``:
MRP steering on OrbitAxisSpin, PD with its integral term on the opNav envs; ``--kind pure`` makes
the network the whole controller), then the trained agent and the two classical baselines, MRP PD
and MRP steering (``agents.MRPSteering``), are evaluated on the same held-out seeds and compared
(columns agent | PD | steering). A residual agent's base law is tuned before training, the other
baseline at evaluation, both on the training-side seeds; ``--pd-tuning`` chooses grid or rule gains
for both baselines.
Flags follow rl-baselines3-zoo; see ``python train.py --help``. Everything goes to
the run folder ``{log folder}/{algo}/{env short}_{run}/`` (see ``agents.run_folder``).

Ctrl-C or SIGTERM during training keeps the newest complete checkpoint as the run's model and
statistics (never the model in memory, which may be half-way through a gradient step),
notes the interruption in the run folder and exits with 130 or 143; continue with
``python train.py --resume <run folder>``. ``--eval-only <run folder or model.zip>``
re-evaluates a saved model (also a committed ``pretrained/{algo}_{env short}/`` folder).
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import json
import math
import shlex
import signal
import sys
import time
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch
import yaml

import envs  # registers the AttitudeGym ids
from agents.control.residual import ResidualConfig
from agents.runs import folder as rf
from agents.runs import report as reporting
from agents.runs import rllib as rllib_backend
from agents.runs.sb3 import ALGOS, HYPERPARAMS_DIR, build_model, load_hyperparams, load_residual_settings, make_training_env

DEFAULT_ENV = "AttitudeGym/OrbitAxisSpin-v0"
KINDS = ("residual", "pure")  # residual RL on the PD law (agents.residual) or pure RL (the network is the controller)
DEFAULT_KIND = "residual"
N_TUNING_SEEDS = 16  # training-side seeds of the PD gain search
MAX_CALLBACK_EPISODES = 8  # EvalCallback episodes: min(eval_episodes, this)
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
ROOT = Path(__file__).resolve().parent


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
    return key, rf.yaml_safe(value)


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
    (("--env",), {"help": f"env id (default {DEFAULT_ENV})"}),
    (("-n", "--n-timesteps"), {"type": _positive_int, "help": "total env steps (default: YAML n_timesteps)"}),
    (("--seed",), {"type": _seed, "default": 0, "help": "first training seed (default 0)"}),
    (("--n-envs",), {"type": _positive_int, "help": "training sub-envs (default: YAML n_envs)"}),
    (("--eval-freq",), {"type": _positive_int, "default": 50_000, "help": "env steps (all sub-envs) between EvalCallback runs (50000)"}),
    (("--eval-episodes",), {"type": _positive_int, "help": "held-out episodes of the final comparison (default 20)"}),
    (("--save-freq",), {"type": _positive_int, "default": 100_000, "help": "env steps between checkpoints (default 100000)"}),
    (("-f", "--log-folder"), {"default": "logs", "help": "log folder (default logs)"}),
    (("--env-kwargs",), {"type": env_kwarg, "nargs": "+", "metavar": "KEY:VALUE", "help": "env arguments, values as Python literals"}),
    (("--tensorboard-log",), {"help": "TensorBoard folder (default: run folder/tb; '' disables)"}),
    (("--hyperparams",), {"type": Path, "help": "YAML override: zoo schema keyed by env id, or a flat mapping over the defaults"}),
    (("--no-progress",), {"action": "store_true", "help": "no progress bar (default: shown when stdout is a terminal)"}),
    (
        ("--pd-tuning",),
        {"choices": ("grid", "rule"), "help": "PD gains: grid search on training seeds (default) or the settling-time rule"},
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
        if clash := [f"--{k.replace('_', '-')}" for k in FROM_CONFIG if getattr(args, k) is not None]:
            parser.error(f"{', '.join(clash)}: with --eval-only/--resume these come from the run folder's config; drop them.")
        if not source.exists():
            parser.error(f"{source} does not exist.")
        return args
    args.algo, args.env, args.kind = args.algo or "ppo", args.env or DEFAULT_ENV, args.kind or DEFAULT_KIND
    args.backend = args.backend or "sb3"
    if args.backend == "rllib":
        rllib_backend.require_ray()
        args.env_runners = args.env_runners or 1
    elif args.env_runners is not None or args.ray_address is not None:
        parser.error("--env-runners and --ray-address are for --backend rllib.")
    if args.env not in gym.registry:
        parser.error(f"unknown env id {args.env!r}; registered AttitudeGym ids: {list(envs.ENV_IDS)}")
    try:
        gym.make(args.env, **args.env_kwargs_dict).close()
    except (TypeError, ValueError) as exc:
        parser.error(f"bad --env-kwargs for {args.env}: {exc}")
    return args


def resolve_hyperparams(args: argparse.Namespace) -> tuple[dict[str, Any], str]:
    """Hyperparameters from the YAML (``--hyperparams`` entry or flat override) with -n and --n-envs applied."""
    source = str((HYPERPARAMS_DIR / f"{args.algo}.yml").relative_to(ROOT))
    hp = load_hyperparams(args.algo, args.env)
    if args.hyperparams is not None:
        table = yaml.safe_load(args.hyperparams.read_text()) or {}
        hp = load_hyperparams(args.algo, args.env, args.hyperparams) if args.env in table else {**hp, **table}
        source = str(args.hyperparams)
    hp["n_timesteps"] = args.n_timesteps or int(hp["n_timesteps"])
    hp["n_envs"] = args.n_envs or int(hp["n_envs"])
    return rf.yaml_safe(hp), source


def new_run(args: argparse.Namespace) -> tuple[Path, dict[str, Any]]:
    """Check the settings, then create the run folder and write ``config.yml`` and ``versions.json``.

    Everything that can be wrong with the hyperparameters is found before the folder exists (the
    model is built once on a copy of the training env), so a bad file leaves no orphan folder.
    """
    try:
        hp, source = resolve_hyperparams(args)
        if args.backend == "rllib":
            rllib_backend.check_settings(args.algo, hp["n_envs"], args.env_runners)
    except (ValueError, TypeError, KeyError, yaml.YAMLError) as exc:
        raise SystemExit(f"error: bad hyperparameters for {args.algo} on {args.env}: {exc}") from None
    if args.kind == "residual":
        try:
            residual = ResidualConfig.from_dict(hp.get("residual", load_residual_settings(args.env)))
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"error: bad residual settings in {source}: {exc}") from None
        if residual.integral_gain > 0.0:  # the integral term reads the env's error integral
            if args.env_kwargs_dict.get("observe_error_integral", True) is not True:
                raise SystemExit(
                    f"error: the residual settings of {args.env} have integral_gain {residual.integral_gain} > 0, which needs "
                    "observe_error_integral=True; drop --env-kwargs observe_error_integral:False or set integral_gain: 0."
                )
            args.env_kwargs_dict["observe_error_integral"] = True
    try:
        probe = make_training_env(args.env, hp["n_envs"], 0, hp.get("normalize", False), args.env_kwargs_dict)
        try:
            build_model(args.algo, probe, hp, args.seed)
        finally:
            probe.close()
    except (ValueError, TypeError, KeyError, yaml.YAMLError) as exc:
        raise SystemExit(f"error: bad hyperparameters for {args.algo} on {args.env}: {exc}") from None
    n_held_out = args.eval_episodes or 20
    seeds = rf.RunSeeds.make(args.seed, hp["n_envs"], min(n_held_out, MAX_CALLBACK_EPISODES), N_TUNING_SEEDS, n_held_out)
    run_dir = rf.new_run_folder(args.log_folder, args.algo, args.env)
    # absolute, so that resuming from another working directory writes the events to the same place
    tb = (
        str(run_dir.resolve() / "tb")
        if args.tensorboard_log is None
        else (str(Path(args.tensorboard_log).resolve()) if args.tensorboard_log else None)
    )
    cfg = {
        "algo": args.algo,
        "kind": args.kind,
        **({"residual": residual.as_dict()} if args.kind == "residual" else {}),
        "env_id": args.env,
        "env_kwargs": args.env_kwargs_dict,
        "seed": args.seed,
        "n_timesteps": hp["n_timesteps"],
        "n_envs": hp["n_envs"],
        "hyperparams": hp,
        "hyperparams_source": source,
        **({"backend": "rllib", "env_runners": args.env_runners} if args.backend == "rllib" else {}),
        "eval_freq": args.eval_freq,
        "eval_episodes": n_held_out,
        "eval_callback_episodes": len(seeds.eval_callback),
        "save_freq": args.save_freq,
        "pd_tuning": args.pd_tuning or "grid",
        "tensorboard_log": tb,
        "seeds": seeds.as_dict(),
        "command": _command(args.argv),
        "run_folder": str(run_dir.resolve()),
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    rf.atomic_write_text(run_dir / "config.yml", yaml.safe_dump(cfg, sort_keys=False))
    rf.atomic_write_text(run_dir / "versions.json", json.dumps(rf.versions(), indent=2) + "\n")
    return run_dir, rf.read_config(run_dir)


class Signals:
    """SIGINT and SIGTERM raise ``KeyboardInterrupt`` and remember which signal came; restored on exit."""

    def __init__(self) -> None:
        self.received: int = signal.SIGINT
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:
        self.received = signum
        raise KeyboardInterrupt(signal.Signals(signum).name)

    def __enter__(self) -> Signals:
        with contextlib.suppress(ValueError):  # not the main thread: leave signals alone
            for sig in EXIT_CODES:
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)

    @contextlib.contextmanager
    def ignored(self) -> Iterator[None]:
        """Ignore further signals while saving after an interruption."""
        if not self._old:
            yield
            return
        for sig in EXIT_CODES:
            signal.signal(sig, signal.SIG_IGN)
        try:
            yield
        finally:
            for sig in EXIT_CODES:
                signal.signal(sig, self._handler)

    @property
    def exit_code(self) -> int:
        """130 for SIGINT, 143 for SIGTERM."""
        return EXIT_CODES.get(self.received, 130)


def _readable_checkpoint(run_dir: Path, algo: str) -> tuple[Path, int] | None:
    """The newest checkpoint whose model and statistics load; an unreadable one is reported and skipped."""
    for path, steps in rf.complete_checkpoints(run_dir):
        try:
            rf.load_policy(algo, path)
            return path, steps
        except Exception as exc:  # a corrupt file can fail in zipfile, pickle or torch
            print(f"warning: checkpoint {path.name} cannot be loaded ({type(exc).__name__}: {exc}); trying the previous one.")
    return None


def train(run_dir: Path, cfg: dict[str, Any], args: argparse.Namespace, signals: Signals, resume: bool) -> int:
    """Train (or continue training) to ``cfg["n_timesteps"]``; 0 when done, 130/143 when interrupted."""
    algo, env_id, hp, kw = cfg["algo"], cfg["env_id"], cfg["hyperparams"], cfg["env_kwargs"]
    seeds = rf.RunSeeds.from_config(cfg["seeds"])
    ckpt = _readable_checkpoint(run_dir, algo) if resume else None
    if resume and ckpt is None:
        print(f"{run_dir}: no complete checkpoint; starting the run from step 0.")
    stats = rf.vecnormalize_path_for(ckpt[0]) if ckpt and hp.get("normalize") else None
    residual = None
    if cfg.get("kind", "pure") == "residual":
        # the classical law under the residual: tuned now on the training-side seeds, then reused by the evaluation
        base, _ = reporting.load_or_tune(reporting.residual_family(cfg), run_dir, run_dir, cfg, seeds)
        residual = (base, ResidualConfig.from_dict(cfg["residual"]))
    norm = hp.get("normalize", False)
    env = make_training_env(env_id, cfg["n_envs"], seeds.train[0], norm, kw, training=True, stats_path=stats, residual=residual)
    eval_env = make_training_env(env_id, len(seeds.eval_callback), seeds.eval_callback[0], norm, kw, training=False, residual=residual)
    if ckpt:
        model = ALGOS[algo].load(str(ckpt[0]), env=env, device="cpu", tensorboard_log=cfg["tensorboard_log"], verbose=args.verbose)
        last = run_dir / rf.CHECKPOINTS / "last.json"
        buffer = run_dir / rf.CHECKPOINTS / "replay_buffer.pkl"
        if buffer.is_file() and last.is_file() and json.loads(last.read_text()).get("replay_buffer_steps") == ckpt[1]:
            model.load_replay_buffer(str(buffer))  # type: ignore[attr-defined]
        print(f"resuming {run_dir} from step {model.num_timesteps} of {cfg['n_timesteps']} ({ckpt[0].name})")
        if (logged := rf.logged_steps(run_dir)) < ckpt[1]:  # a process that was killed: no handler logged its segment
            rf.log_training_segment(run_dir, logged, ckpt[1], None, "ended without a handler (killed); kept to its last checkpoint")
    else:
        model = build_model(algo, env, hp, cfg["seed"], cfg["tensorboard_log"], args.verbose)
    checkpoint = rf.RolloutCheckpoint(run_dir, cfg["save_freq"], verbose=args.verbose)
    evaluator = rf.EvalOnSeeds(eval_env, run_dir, cfg["eval_freq"], seeds.eval_callback, verbose=args.verbose)
    start_steps, t0 = model.num_timesteps, time.perf_counter()
    remaining = cfg["n_timesteps"] - model.num_timesteps
    status = "completed"
    try:
        if remaining > 0:
            progress = not args.no_progress and sys.stdout.isatty()
            model.learn(remaining, callback=[checkpoint, evaluator], progress_bar=progress, reset_num_timesteps=ckpt is None)
    except KeyboardInterrupt:
        status = f"interrupted by {signal.Signals(signals.received).name}"
        with signals.ignored():
            # only a state training reached is kept: the newest complete checkpoint, not the model in memory
            saved = rf.restore_last_checkpoint(run_dir)
            kept = f"step {saved}" if saved is not None else "no checkpoint yet (resuming starts from step 0)"
            note = (
                f"Run interrupted by {signal.Signals(signals.received).name} at step {model.num_timesteps} of {cfg['n_timesteps']} "
                f"({datetime.now(UTC).isoformat(timespec='seconds')}); kept: {kept}.\nResume with: python train.py --resume {run_dir}\n"
            )
            rf.atomic_write_text(run_dir / "INTERRUPTED.txt", note)
            rf.log_training_segment(run_dir, start_steps, saved if saved is not None else start_steps, time.perf_counter() - t0, status)
        print(f"\n{note}", end="")
        return signals.exit_code
    finally:
        env.close()
        eval_env.close()
    rf.save_final(model, run_dir, checkpoint)
    rf.log_training_segment(run_dir, start_steps, model.num_timesteps, time.perf_counter() - t0, status)
    if (run_dir / "INTERRUPTED.txt").exists():
        with (run_dir / "interruptions.log").open("a") as log:
            log.write((run_dir / "INTERRUPTED.txt").read_text())
        (run_dir / "INTERRUPTED.txt").unlink()
    return 0


def eval_only(args: argparse.Namespace) -> int:
    """``--eval-only PATH``: PATH is a run folder (its ``model.zip``) or a model ``.zip`` inside one."""
    path = args.eval_only.resolve()
    model_path = path / "model.zip" if path.is_dir() else path
    src = next((d for d in (model_path.parent, model_path.parent.parent) if (d / "config.yml").is_file()), None)
    if src is None or not model_path.is_file():
        print(f"error: {args.eval_only} is not a run folder with model.zip and config.yml, nor a model inside one.", file=sys.stderr)
        return 2
    try:  # everything is loaded once before the output folder exists, so a bad source leaves none behind
        cfg = rf.read_config(src)
        rf.load_policy(cfg["algo"], model_path)
    except Exception as exc:  # a corrupt file can fail in zipfile, pickle, torch or yaml
        print(f"error: cannot load the run in {src} ({model_path.name}): {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    out = rf.new_run_folder(Path(args.log_folder) / "eval", cfg["algo"], cfg["env_id"])
    print(f"evaluating {model_path} -> {out}")
    rf.atomic_write_text(
        out / "config.yml",
        yaml.safe_dump({**cfg, "evaluated_model": str(model_path), "eval_command": _command(args.argv)}, sort_keys=False),
    )
    rf.atomic_write_text(out / "versions.json", json.dumps(rf.versions(), indent=2) + "\n")
    reporting.evaluate_run(src, out, cfg, model_path, args.eval_episodes, args.pd_tuning, _command(args.argv))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = parse_args(argv)
    torch.set_num_threads(args.num_threads)
    if args.eval_only is not None:
        return rllib_backend.eval_only(args, _command(args.argv)) if rllib_backend.is_rllib_run(args.eval_only) else eval_only(args)
    with Signals() as signals, contextlib.ExitStack() as held:
        run_dir: Path | None = None
        try:
            if args.resume is not None:
                run_dir = args.resume.resolve()
                try:
                    held.enter_context(rf.RunLock(run_dir))  # one process per run folder
                except rf.RunFolderBusy as exc:
                    print(f"error: {exc}", file=sys.stderr)
                    return 2
                try:
                    cfg = rf.read_config(run_dir)
                except Exception as exc:  # a missing or corrupt config.yml: yaml, OS or key errors
                    print(f"error: cannot resume {run_dir}: its config.yml is unreadable ({type(exc).__name__}: {exc}).", file=sys.stderr)
                    return 2
            else:
                run_dir, cfg = new_run(args)
                held.enter_context(rf.RunLock(run_dir))
            print(f"run folder: {run_dir}\ntraining {cfg['algo']} on {cfg['env_id']} for {cfg['n_timesteps']} steps ({cfg['n_envs']} envs)")
            rllib = cfg.get("backend") == "rllib"
            code = (rllib_backend.train if rllib else train)(run_dir, cfg, args, signals, resume=args.resume is not None)
            if code:
                return code
            model = run_dir / (rllib_backend.MODEL if rllib else "model.zip")
            reporting.evaluate_run(run_dir, run_dir, cfg, model, args.eval_episodes, args.pd_tuning)
            return 0
        except KeyboardInterrupt:
            if run_dir is not None:
                rf.atomic_write_text(
                    run_dir / "INTERRUPTED.txt",
                    f"Run interrupted by {signal.Signals(signals.received).name} outside training "
                    f"(training is saved if it finished).\nResume with: python train.py --resume {run_dir}\n",
                )
                print(f"\ninterrupted; resume with: python train.py --resume {run_dir}")
            return signals.exit_code


if __name__ == "__main__":
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]  (progress lines reach logs at once)
    sys.exit(main())
