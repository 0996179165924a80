"""The backend contract: what a training engine (SB3, RLlib) provides to a run, and the run management they share.

A backend is a module (``attitude_gym.agents.runs.sb3_backend``, ``attitude_gym.agents.runs.rllib``) with the members of
:class:`Backend`: its ``MODEL`` (the run folder's model: ``model.zip`` or ``model/``) and ``MODEL_IS_DIR``,
``check_settings`` and ``check_model`` (refuse a bad setting before a folder exists), ``train`` (to the config's
``n_timesteps``, from the newest readable checkpoint on resume), ``load_policy`` (a saved model as a
policy with SB3's ``predict``), ``complete_checkpoints`` (newest first) and ``keep_checkpoint`` (after
an interruption: make the newest complete checkpoint the run's model). :data:`BACKENDS` registers
them by name (the one list of backend names: ``train.py --backend`` offers its keys, a run config's
``backend`` names one); :func:`get` imports one lazily, so the RLlib backend (and ray) loads only
for an RLlib run, and SB3 only for an SB3 run.

Shared here, once for both: :class:`Signals` (SIGINT/SIGTERM raise ``KeyboardInterrupt`` and set
the exit code 130/143), :func:`readable_checkpoint` (an unreadable newest checkpoint falls back to
the previous one), :func:`note_killed_segment`, :func:`note_interruption` (``INTERRUPTED.txt`` and
the training segment), :func:`note_save_failure` (the final save failed: disk full, read-only) and
:func:`note_completion`.
"""

from __future__ import annotations

import contextlib
import importlib
import signal
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol, cast

from attitude_gym.agents.runs import files
from attitude_gym.agents.runs.config import RunConfig

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "EXIT_CODES",
    "Backend",
    "Signals",
    "TrainOptions",
    "backend_name",
    "get",
    "note_completion",
    "note_interruption",
    "note_killed_segment",
    "note_save_failure",
    "readable_checkpoint",
]

#: backend name -> module implementing the contract, the default first
BACKENDS = {"sb3": "attitude_gym.agents.runs.sb3_backend", "rllib": "attitude_gym.agents.runs.rllib"}
#: the backend of a run that names none (every run folder from before the RLlib backend)
DEFAULT_BACKEND = next(iter(BACKENDS))
EXIT_CODES: dict[int, int] = {signal.SIGINT: 130, signal.SIGTERM: 143}


@dataclass(frozen=True)
class TrainOptions:
    """How to train, beside the run's config: SB3 verbosity, the progress bar, the Ray cluster to join (RLlib)."""

    verbose: int = 0
    progress: bool = False
    ray_address: str | None = None


class Backend(Protocol):
    """The members every backend module has (see the module docstring)."""

    MODEL: str
    MODEL_IS_DIR: bool

    def check_settings(self, algo: str, hyperparams: dict[str, Any], env_runners: int | None) -> None:
        """Raise ValueError for a setting this backend cannot train."""

    def check_model(self, algo: str, hyperparams: dict[str, Any], env_id: str, env_kwargs: dict[str, Any], seed: int) -> None:
        """Raise ValueError (or TypeError, KeyError) for hyperparameters that build no model on the env (before a folder exists)."""

    def train(self, run_dir: Path, cfg: RunConfig, signals: Signals, resume: bool, options: TrainOptions) -> int:
        """Train to ``cfg.n_timesteps``: 0 when done, 130/143 when interrupted (the newest checkpoint kept)."""

    def load_policy(self, model_path: Path, cfg: RunConfig) -> tuple[Any, Any]:
        """``(model, policy)``: the saved model (with ``num_timesteps``) and the policy it makes (raw observations in)."""

    def complete_checkpoints(self, run_dir: str | Path) -> list[tuple[Path, int]]:
        """Every complete checkpoint, newest first, with its step count."""

    def keep_checkpoint(self, run_dir: Path) -> int | None:
        """Make the newest complete checkpoint the run's model; its steps, or None when there is none."""


def backend_name(cfg: RunConfig) -> str:
    """The backend of a run config (:data:`DEFAULT_BACKEND` unless it names another)."""
    return cfg.backend or DEFAULT_BACKEND


def get(name_or_cfg: str | RunConfig) -> Backend:
    """The backend module of a name or a run config, imported on first use."""
    name = name_or_cfg if isinstance(name_or_cfg, str) else backend_name(name_or_cfg)
    if name not in BACKENDS:
        raise ValueError(f"backend must be one of {sorted(BACKENDS)}, got {name!r}.")
    return cast(Backend, importlib.import_module(BACKENDS[name]))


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
    def name(self) -> str:
        """The received signal's name (``SIGINT``, ``SIGTERM``)."""
        return signal.Signals(self.received).name

    @property
    def exit_code(self) -> int:
        """130 for SIGINT, 143 for SIGTERM."""
        return EXIT_CODES.get(self.received, 130)


def readable_checkpoint(backend: Backend, run_dir: Path, cfg: RunConfig) -> tuple[Path, int] | None:
    """The newest checkpoint whose model loads; an unreadable one is reported and skipped."""
    for path, steps in backend.complete_checkpoints(run_dir):
        try:
            backend.load_policy(path, cfg)
            return path, steps
        except Exception as exc:  # a damaged file can fail in zipfile, pickle, torch or json
            print(f"warning: checkpoint {path.name} cannot be loaded ({type(exc).__name__}: {exc}); trying the previous one.")
    return None


def note_killed_segment(run_dir: Path, steps: int) -> None:
    """On resume from ``steps``: log the segment of a process that was killed (no handler logged it)."""
    if (logged := files.logged_steps(run_dir)) < steps:
        files.log_training_segment(run_dir, logged, steps, None, "ended without a handler (killed); kept to its last checkpoint")


def note_interruption(backend: Backend, run_dir: Path, signals: Signals, at_step: int, total: int, start_steps: int, t0: float) -> int:
    """After ``KeyboardInterrupt`` in training: keep the newest checkpoint, write ``INTERRUPTED.txt``, log; the exit code.

    Only a state training reached is kept (never the model in memory, which may be half-way
    through a gradient step).
    """
    with signals.ignored():
        saved = backend.keep_checkpoint(run_dir)
        kept = f"step {saved}" if saved is not None else "no checkpoint yet (resuming starts from step 0)"
        note = (
            f"Run interrupted by {signals.name} at step {at_step} of {total} ({datetime.now(UTC).isoformat(timespec='seconds')}); "
            f"kept: {kept}.\nResume with: python train.py --resume {run_dir}\n"
        )
        files.atomic_write_text(run_dir / "INTERRUPTED.txt", note)
        end = saved if saved is not None else start_steps
        files.log_training_segment(run_dir, start_steps, end, time.perf_counter() - t0, f"interrupted by {signals.name}")
    print(f"\n{note}", end="")
    return signals.exit_code


def note_save_failure(backend: Backend, run_dir: Path, exc: OSError, at_step: int, start_steps: int, t0: float) -> int:
    """A save failed (``exc``: disk full, read-only): log the segment to the newest complete checkpoint, say what to do; exit 2.

    The segment ends at that checkpoint, so ``--resume`` continues from it and does not call the
    segment killed; a record that cannot be written either is reported, not raised.
    """
    kept = backend.complete_checkpoints(run_dir)
    end = kept[0][1] if kept else start_steps
    reason = f"{type(exc).__name__}: {exc.strerror or exc}"
    with contextlib.suppress(OSError):
        files.log_training_segment(run_dir, start_steps, end, time.perf_counter() - t0, f"final save failed ({reason}); kept to step {end}")
    what = f"the newest complete checkpoint (step {end}) is kept" if kept else "no checkpoint was kept"
    print(
        f"error: training reached step {at_step}, but saving the model in {run_dir} failed ({reason}); {what}. "
        f"Free space (or make the folder writable), then: python train.py --resume {run_dir}",
        file=sys.stderr,
    )
    return 2


def note_completion(run_dir: Path, start_steps: int, end_steps: int, t0: float) -> None:
    """Log the completed segment; an earlier ``INTERRUPTED.txt`` moves into ``interruptions.log``."""
    files.log_training_segment(run_dir, start_steps, end_steps, time.perf_counter() - t0, "completed")
    if (run_dir / "INTERRUPTED.txt").exists():
        with (run_dir / "interruptions.log").open("a") as log:
            log.write((run_dir / "INTERRUPTED.txt").read_text())
        (run_dir / "INTERRUPTED.txt").unlink()
