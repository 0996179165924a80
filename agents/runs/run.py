"""A run from start to report, without argparse: the run spec, the new run folder, training through a backend, evaluation.

``train.py`` parses its flags into a :class:`RunSpec` (a new run) or a folder (``--resume``,
``--eval-only``) and calls :func:`start`, :func:`resume` or :func:`eval_only`; everything it does is
here, importable and testable. The backends (``agents.runs.backend``) train; :func:`agents.runs.report.evaluate_run`
compares the trained agent with the classical baselines on held-out seeds.

Decisions: everything that can be wrong with the hyperparameters is found before the run folder
exists (the model is built once on a copy of the training env), so a bad file leaves no orphan
folder; a residual's required env options (``ResidualConfig.env_kwargs``) are added to the run's
``env_kwargs`` before the config is written, so the folder records the env it trained on; so are
the keyword arguments the id is registered with (``actuator: wheels`` on the wheel ids), under the
user's ``--env-kwargs``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import sys
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import gymnasium as gym
import yaml

from attitude_gym.agents.control.residual import ResidualConfig, agent_action_dim
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs import files
from attitude_gym.agents.runs.config import RunConfig, RunSeeds, read_config
from attitude_gym.agents.runs.files import RunFolderError
from attitude_gym.agents.runs.hyperparams import HYPERPARAMS_DIR, count_setting, load_hyperparams, load_residual_settings
from attitude_gym.agents.runs.lock import RunFolderBusy, RunLock
from attitude_gym.agents.runs.provenance import PROJECT_ROOT, versions
from attitude_gym.agents.runs.report import evaluate_run

__all__ = ["MAX_CALLBACK_EPISODES", "N_TUNING_SEEDS", "RunSpec", "eval_only", "new_run", "resolve_hyperparams", "resume", "start"]

N_TUNING_SEEDS = 16  # training-side seeds of the classical baselines' gain search
MAX_CALLBACK_EPISODES = 8  # EvalCallback episodes: min(eval_episodes, this)


@dataclass
class RunSpec:
    """A new run: what ``train.py``'s flags say (defaults as there)."""

    env: str
    algo: str = "ppo"
    kind: str = "residual"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    n_timesteps: int | None = None
    n_envs: int | None = None
    eval_freq: int = 50_000
    eval_episodes: int | None = None
    save_freq: int = 100_000
    log_folder: str | Path = "logs"
    tensorboard_log: str | None = None
    hyperparams: Path | None = None
    baseline_tuning: str | None = None
    backend: str = bk.DEFAULT_BACKEND
    env_runners: int | None = None
    command: str = "python train.py"


def _unwritable(what: str, exc: OSError, fix: str) -> str:
    """The one-line error of a run folder that cannot be written: what failed, the system's reason, the fix."""
    return f"error: cannot {what} ({exc.strerror or exc}); {fix}"


def resolve_hyperparams(spec: RunSpec) -> tuple[dict[str, Any], str]:
    """Hyperparameters from the YAML (``--hyperparams`` entry or flat override) with -n and --n-envs applied, and their source."""
    source = str((HYPERPARAMS_DIR / f"{spec.algo}.yml").relative_to(PROJECT_ROOT))
    hp = load_hyperparams(spec.algo, spec.env)
    if spec.hyperparams is not None:
        table = files.load_yaml(Path(spec.hyperparams).read_text(), str(spec.hyperparams)) or {}
        if not isinstance(table, dict):
            raise ValueError(
                f"{spec.hyperparams} must be a YAML mapping (zoo schema keyed by env id, or flat), got {type(table).__name__}."
            )
        hp = load_hyperparams(spec.algo, spec.env, spec.hyperparams) if spec.env in table else {**hp, **table}
        source = str(spec.hyperparams)
    hp["n_timesteps"] = spec.n_timesteps or count_setting(hp["n_timesteps"], "n_timesteps")
    hp["n_envs"] = spec.n_envs or count_setting(hp["n_envs"], "n_envs")
    return files.yaml_safe(hp), source


def registered_env_kwargs(env_id: str) -> dict[str, Any]:
    """The keyword arguments ``env_id`` is registered with (e.g. ``actuator: wheels`` of the wheel ids); {} if unknown."""
    try:
        return dict(gym.spec(env_id).kwargs)
    except gym.error.Error:
        return {}


def new_run(spec: RunSpec) -> tuple[Path, RunConfig]:
    """Check the settings, then create the run folder and write ``config.yml`` and ``versions.json``; ``SystemExit`` on a bad setting."""
    env_kwargs = {**registered_env_kwargs(spec.env), **spec.env_kwargs}  # the folder records the env it ran on
    try:
        hp, source = resolve_hyperparams(spec)
        bk.get(spec.backend).check_settings(spec.algo, hp, spec.env_runners)
    except (ValueError, TypeError, KeyError, OverflowError, yaml.YAMLError) as exc:
        raise SystemExit(f"error: bad hyperparameters for {spec.algo} on {spec.env}: {exc}") from None
    if spec.kind == "residual":
        try:
            if "residual" in hp and not isinstance(hp["residual"], dict):  # null too: never the generic defaults in silence
                raise ValueError(
                    f"residual must be a mapping of residual settings, got {hp['residual']!r}; "
                    f"drop the key to use the settings of {spec.env} in agents/hyperparams/residual.yml"
                )
            residual = ResidualConfig.from_dict(hp["residual"] if "residual" in hp else load_residual_settings(spec.env))
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"error: bad residual settings in {source}: {exc}") from None
        if residual.zero_init and spec.backend != "sb3":
            raise SystemExit(f"error: the residual settings' zero_init (the do-no-harm start) is the sb3 backend's; {source} sets it.")
        try:
            env_kwargs = residual.env_kwargs(env_kwargs)  # e.g. the integral term reads the env's error integral
        except ValueError as exc:
            raise SystemExit(f"error: {spec.env}: {exc}") from None
    try:
        bk.get(spec.backend).check_model(spec.algo, hp, spec.env, env_kwargs, spec.seed)
    except (ValueError, TypeError, KeyError, OverflowError, yaml.YAMLError) as exc:
        raise SystemExit(f"error: bad hyperparameters for {spec.algo} on {spec.env}: {exc}") from None
    n_held_out = spec.eval_episodes or 20
    seeds = RunSeeds.make(spec.seed, hp["n_envs"], min(n_held_out, MAX_CALLBACK_EPISODES), N_TUNING_SEEDS, n_held_out)
    try:
        run_dir = files.new_run_folder(spec.log_folder, spec.algo, spec.env)
    except OSError as exc:
        raise SystemExit(_unwritable(f"create a run folder in {spec.log_folder}", exc, "give a writable -f folder.")) from None
    # absolute, so that resuming from another working directory writes the events to the same place
    tb = (
        str(run_dir.resolve() / "tb")
        if spec.tensorboard_log is None
        else (str(Path(spec.tensorboard_log).resolve()) if spec.tensorboard_log else None)
    )
    cfg = RunConfig(
        algo=spec.algo,
        kind=spec.kind,
        residual=residual.as_dict() if spec.kind == "residual" else None,
        env_id=spec.env,
        env_kwargs=env_kwargs,
        seed=spec.seed,
        n_timesteps=hp["n_timesteps"],
        n_envs=hp["n_envs"],
        hyperparams=hp,
        hyperparams_source=source,
        backend=None if spec.backend == bk.DEFAULT_BACKEND else spec.backend,
        env_runners=None if spec.backend == bk.DEFAULT_BACKEND else spec.env_runners,
        eval_freq=spec.eval_freq,
        eval_episodes=n_held_out,
        eval_callback_episodes=len(seeds.eval_callback),
        save_freq=spec.save_freq,
        baseline_tuning=spec.baseline_tuning or "grid",
        tensorboard_log=tb,
        seeds=seeds,
        command=spec.command,
        run_folder=str(run_dir.resolve()),
        created=datetime.now(UTC).isoformat(timespec="seconds"),
    )
    try:
        files.atomic_write_text(run_dir / "config.yml", cfg.to_yaml())
        files.atomic_write_text(run_dir / "versions.json", json.dumps(versions(), indent=2) + "\n")
    except OSError as exc:
        shutil.rmtree(run_dir, ignore_errors=True)  # nothing of the user's in it yet
        raise SystemExit(_unwritable(f"write in {run_dir}", exc, "free space or give a writable -f folder.")) from None
    return run_dir, read_config(run_dir)


def completed_steps(run_dir: Path, cfg: RunConfig) -> int | None:
    """The steps of a run whose training completed (``training.json``'s last segment, the model present), else None."""
    segments = files.training_segments(run_dir)
    if not segments or segments[-1].get("status") != "completed" or not (run_dir / bk.get(cfg).MODEL).exists():
        return None
    steps = int(segments[-1]["end_steps"])
    return steps if steps >= cfg.n_timesteps else None


def fits_env(backend: bk.Backend, model_path: Path, cfg: RunConfig, file: Path) -> Any:
    """The saved model's policy, after checking that it acts on the config's env; :class:`RunFolderError` naming ``file`` if not."""
    _, policy = backend.load_policy(model_path, cfg)
    try:
        env = gym.make(cfg.env_id, **cfg.env_kwargs)
    except (TypeError, ValueError, OverflowError) as exc:
        raise RunFolderError(f"{file}: bad env_kwargs for {cfg.env_id}: {exc}; restore it from a copy.") from None
    try:
        obs, _ = env.reset(seed=0)
        action, _ = policy.predict(obs[None], deterministic=True)
        expected = (agent_action_dim(env, cfg.residual_settings),)  # the env's, plus a residual's null-space entries
        if tuple(action.shape[1:]) != expected:
            raise ValueError(f"actions of shape {action.shape[1:]} where the agent acts with {expected} on {env.action_space.shape}")
    except Exception as exc:  # shapes that do not broadcast, in numpy, torch or the module
        raise RunFolderError(
            f"{file}: the model {model_path.name} does not act on {cfg.env_id} with env_kwargs {cfg.env_kwargs} "
            f"({type(exc).__name__}: {exc}); the config must name the env the model was trained on."
        ) from None
    finally:
        env.close()
    return policy


def _evaluate_into(run_dir: Path, cfg: RunConfig, model: Path, n_held_out: int | None, tuning: str | None, progress: bool = False) -> None:
    """Evaluate into a hidden folder of ``run_dir``, then move the finished files in: a failure leaves the old ones."""
    with files.staged_folder(run_dir) as stage:
        evaluate_run(run_dir, stage, cfg, model, n_held_out, tuning, progress=progress)
        files.move_files(stage, run_dir)
    print(f"report: {run_dir / 'report.md'}")


def _train_and_report(
    run_dir: Path | None,
    make: Any,
    options: bk.TrainOptions,
    n_held_out: int | None,
    tuning: str | None,
) -> int:
    """Hold the run folder's lock, train through the config's backend, then evaluate; handles SIGINT/SIGTERM.

    A bad file of the run folder (:class:`agents.runs.files.RunFolderError`) and a folder that
    cannot be written (``OSError``: read-only, disk full) end with a one-line error and exit status 2.
    """
    with bk.Signals() as signals, contextlib.ExitStack() as held:
        resuming = run_dir is not None
        try:
            if run_dir is not None:
                try:
                    held.enter_context(RunLock(run_dir))  # one process per run folder
                    cfg = read_config(run_dir)
                except (RunFolderBusy, RunFolderError) as exc:
                    print(f"error: cannot resume {run_dir}: {exc}", file=sys.stderr)
                    return 2
                backend = bk.get(cfg)
                if (run_dir / backend.MODEL).exists():
                    try:
                        fits_env(backend, run_dir / backend.MODEL, cfg, run_dir / "config.yml")
                    except RunFolderError:
                        raise
                    except Exception:  # an unreadable model: training resumes from the newest readable checkpoint
                        pass
                if (steps := completed_steps(run_dir, cfg)) is not None:
                    if not (run_dir / "report.md").is_file():  # trained, not yet evaluated: evaluate only
                        print(f"{run_dir}: training completed at step {steps}; evaluating it.")
                        _evaluate_into(run_dir, cfg, run_dir / backend.MODEL, n_held_out, tuning, options.progress)
                        return 0
                    print(
                        f"{run_dir} is complete: trained {steps} of {cfg.n_timesteps} steps and evaluated; nothing to resume, "
                        f"and its {backend.MODEL} is left as it is. Re-evaluate it with: python train.py --eval-only {run_dir}; "
                        "to train longer, start a new run with a larger -n."
                    )
                    return 0
            else:
                run_dir, cfg = make()
                held.enter_context(RunLock(run_dir))
                backend = bk.get(cfg)
            print(f"run folder: {run_dir}\ntraining {cfg.algo} on {cfg.env_id} for {cfg.n_timesteps} steps ({cfg.n_envs} envs)")
            code = backend.train(run_dir, cfg, signals, resuming, options)
            if code:
                return code
            _evaluate_into(run_dir, cfg, run_dir / backend.MODEL, n_held_out, tuning, options.progress)
            return 0
        except RunFolderError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            print(_unwritable(f"write in {run_dir}", exc, "free space or make the folder writable, then --resume."), file=sys.stderr)
            return 2
        except KeyboardInterrupt:
            if run_dir is not None:
                with contextlib.suppress(OSError):
                    files.atomic_write_text(
                        run_dir / "INTERRUPTED.txt",
                        f"Run interrupted by {signals.name} outside training "
                        f"(training is saved if it finished).\nResume with: python train.py --resume {run_dir}\n",
                    )
                print(f"\ninterrupted; resume with: python train.py --resume {run_dir}")
            return signals.exit_code


def start(spec: RunSpec, options: bk.TrainOptions | None = None) -> int:
    """A new run: folder, training, evaluation; the exit status (0, 2, or 130/143 when interrupted)."""
    return _train_and_report(None, lambda: new_run(spec), options or bk.TrainOptions(), spec.eval_episodes, spec.baseline_tuning)


def resume(run_dir: str | Path, options: bk.TrainOptions | None = None, n_held_out: int | None = None, tuning: str | None = None) -> int:
    """Continue an interrupted run folder to its planned total, then evaluate it; the exit status."""
    return _train_and_report(Path(run_dir).resolve(), None, options or bk.TrainOptions(), n_held_out, tuning)


def _run_folder_of(path: Path) -> Path | None:
    """The run folder of ``path`` (the folder itself, its model, or a checkpoint in it), or None."""
    return next((d for d in (path, path.parent, path.parent.parent) if (d / "config.yml").is_file()), None)


def eval_only(
    path: str | Path,
    log_folder: str | Path = "logs",
    n_held_out: int | None = None,
    tuning: str | None = None,
    command: str | None = None,
    progress: bool = False,
) -> int:
    """``--eval-only PATH``: a run folder, its model or a checkpoint in it, of either backend, evaluated into ``{log_folder}/eval/``.

    Everything is loaded and checked once before anything is written, and the evaluation is
    written into a hidden folder that gets its numbered name only when complete, so a bad source,
    a failure or an interruption (Ctrl-C, SIGTERM: exit status 130/143) leaves no folder behind;
    the exit status is 2 for a path that is not a loadable run or an output that cannot be written.
    """
    given = Path(path)
    src = _run_folder_of(given.absolute())
    if src is None:
        print(f"error: {path} is not a run folder with a model and config.yml, nor a model inside one.", file=sys.stderr)
        return 2
    try:
        cfg = read_config(src)
    except RunFolderError as exc:
        print(f"error: cannot load the run in {src}: {exc}", file=sys.stderr)
        return 2
    backend = bk.get(cfg)
    p = given.absolute() if backend.MODEL_IS_DIR else given.resolve()  # an RLlib model is a symlink: keep its name
    model_path = p / backend.MODEL if (p / "config.yml").is_file() else p
    if not (model_path.is_dir() if backend.MODEL_IS_DIR else model_path.is_file()):
        print(
            f"error: {path} is not a {bk.backend_name(cfg)} run folder with {backend.MODEL} and config.yml, nor a model inside one.",
            file=sys.stderr,
        )
        return 2
    try:
        fits_env(backend, model_path, cfg, src / "config.yml")
    except RunFolderError as exc:
        print(f"error: cannot evaluate the run in {src}: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a damaged model can fail in zipfile, pickle, torch, json or yaml
        print(f"error: cannot load the run in {src} ({model_path.name}): {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    parent = Path(log_folder) / "eval" / cfg.algo
    print(f"evaluating {model_path} (into {parent})")
    with bk.Signals() as signals:
        try:
            with files.staged_folder(parent) as stage:
                doc = {**cfg.as_dict(), "evaluated_model": str(model_path), "eval_command": command}
                files.atomic_write_text(stage / "config.yml", yaml.safe_dump(doc, sort_keys=False))
                files.atomic_write_text(stage / "versions.json", json.dumps(versions(), indent=2) + "\n")
                evaluate_run(src, stage, cfg, model_path, n_held_out, tuning, command, progress)
                out = files.new_run_folder(Path(log_folder) / "eval", cfg.algo, cfg.env_id)
                os.replace(stage, out)  # onto the empty folder that claimed the number
        except KeyboardInterrupt:
            print(f"\nevaluation interrupted by {signals.name}; nothing written (the partial evaluation is removed).", file=sys.stderr)
            return signals.exit_code
        except RunFolderError as exc:
            print(f"error: cannot evaluate the run in {src}: {exc}", file=sys.stderr)
            return 2
        except OSError as exc:
            print(_unwritable(f"write the evaluation in {parent}", exc, "free space or give a writable -f folder."), file=sys.stderr)
            return 2
    print(f"evaluation: {out}\nreport: {out / 'report.md'}")
    return 0
