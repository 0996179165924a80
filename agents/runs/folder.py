"""The run folder of ``train.py``: layout, atomic files, seed sets, checkpoints and evaluation callbacks.

A run lives in ``{log_folder}/{algo}/{env_short}_{run}/`` (``env_short`` is the env id
without its namespace, ``run`` the next free integer). Every file in it is written
atomically (a temporary file in the same folder, then ``os.replace``), so an
interruption never leaves a half-written model, checkpoint or report: a reader sees
the previous version or the new one.

Seeds (:class:`RunSeeds`): the training envs, the ``EvalCallback`` env and the classical
baselines' gain search use one contiguous training-side block starting at ``seed``; the final
comparison uses the held-out seeds ``10_000_000 + k``. :meth:`RunSeeds.check`
asserts that the sets are disjoint.

Checkpoints are taken at rollout boundaries (:class:`RolloutCheckpoint`), where the
model has been trained on exactly ``num_timesteps`` steps, so a resumed run collects
the same number of steps as an uninterrupted one. A resume that finds the newest checkpoint
unreadable falls back to the previous one (:func:`complete_checkpoints`).

While ``train.py`` trains and reports in a folder it holds ``train.lock`` (:class:`RunLock`), so
a second ``--resume`` of the same folder is refused instead of training a second copy into it.
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.metadata
import json
import os
import platform
import re
import shutil
import stat
import subprocess
import tempfile
import tomllib
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

__all__ = [
    "CHECKPOINTS",
    "CONFIG_KEYS",
    "HELD_OUT_BASE",
    "EvalOnSeeds",
    "RolloutCheckpoint",
    "RunFolderError",
    "RunSeeds",
    "atomic_save",
    "atomic_write_text",
    "baseline_tuning_mode",
    "check_config",
    "env_short",
    "latest_checkpoint",
    "load_yaml",
    "log_training_segment",
    "move_files",
    "new_run_folder",
    "read_config",
    "save_final",
    "save_model",
    "save_vecnormalize",
    "staged_folder",
    "vecnormalize_path_for",
    "versions",
    "yaml_safe",
]

#: first held-out evaluation seed; every training-side seed is below it.
HELD_OUT_BASE = 10_000_000
_ROOT = Path(__file__).resolve().parents[2]
CHECKPOINTS = "checkpoints"
_CKPT_RE = re.compile(r"^rl_model_(\d+)_steps\.zip$")
_UMASK = os.umask(0)
os.umask(_UMASK)


def env_short(env_id: str) -> str:
    """The env id without its namespace: ``"AttitudeGym/OrbitAxisSpin-v0"`` -> ``"OrbitAxisSpin-v0"``."""
    return env_id.rsplit("/", 1)[-1]


def new_run_folder(log_folder: str | Path, algo: str, env_id: str) -> Path:
    """Create and return ``{log_folder}/{algo}/{env_short}_{run}`` with ``run`` the next free integer (from 1)."""
    parent = Path(log_folder) / algo
    parent.mkdir(parents=True, exist_ok=True)
    prefix = f"{env_short(env_id)}_"
    taken = [int(p.name[len(prefix) :]) for p in parent.glob(prefix + "*") if p.name[len(prefix) :].isdigit()]
    run = max(taken, default=0) + 1
    while True:  # mkdir is atomic: two concurrent runs never share a folder
        try:
            (parent / f"{prefix}{run}").mkdir()
            return parent / f"{prefix}{run}"
        except FileExistsError:
            run += 1


def atomic_save(path: str | Path, write: Callable[[Path], None], suffix: str = "") -> Path:
    """Call ``write(tmp)`` on a temporary path beside ``path`` (ending in ``suffix``), then move it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    return atomic_save(path, lambda tmp: tmp.write_text(text))


def _host_stage_prefix() -> str:
    """The name prefix of this host's staging folders, ``.partial-<host>-`` (then ``<pid>-`` and a random part)."""
    return ".partial-" + re.sub(r"[^A-Za-z0-9_.]", "_", platform.node() or "host") + "-"


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def sweep_stale_stages(parent: Path) -> list[Path]:
    """Remove the staging folders in ``parent`` that a process of this host left when it was killed (SIGKILL, power loss).

    A stage is stale when its process (the pid in its name) no longer runs; stages of live processes and of
    other hosts (a shared file system) are kept. Returns the folders removed.
    """
    removed = []
    head = _host_stage_prefix()
    for stage in parent.glob(head + "*"):
        pid = stage.name[len(head) :].split("-", 1)[0]
        if stage.is_dir() and not stage.is_symlink() and pid.isdigit() and not _process_alive(int(pid)):
            shutil.rmtree(stage, ignore_errors=True)
            removed.append(stage)
    return removed


@contextlib.contextmanager
def staged_folder(parent: str | Path) -> Iterator[Path]:
    """A new hidden temporary folder in ``parent`` to write outputs into; removed, with what it holds, when the block raises.

    On success the caller moves it (or its files) into place, so an interrupted or failed
    evaluation leaves nothing half-written; a folder still there after the block is removed. A killed process
    cannot remove its stage: the next staged folder in ``parent`` sweeps it (``sweep_stale_stages``).
    """
    parent = Path(parent)
    parent.mkdir(parents=True, exist_ok=True)
    sweep_stale_stages(parent)
    stage = Path(tempfile.mkdtemp(prefix=f"{_host_stage_prefix()}{os.getpid()}-", dir=parent))
    os.chmod(stage, 0o777 & ~_UMASK)  # mkdtemp makes 0700 folders; give the usual permissions
    try:
        yield stage
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def move_files(stage: Path, out: Path) -> None:
    """Move every file of ``stage`` into ``out`` (each by ``os.replace``, so each file is whole)."""
    out.mkdir(parents=True, exist_ok=True)
    for file in sorted(stage.iterdir()):
        os.replace(file, out / file.name)


def save_model(model: BaseAlgorithm, path: str | Path) -> Path:
    """``model.save`` atomically (SB3 wants a ``.zip`` suffix on the temporary file)."""
    return atomic_save(path, lambda tmp: model.save(tmp), suffix=".zip")


def save_vecnormalize(env: VecEnv | None, path: str | Path) -> Path | None:
    """Save the ``VecNormalize`` statistics of ``env`` atomically; ``None`` when ``env`` is not normalised."""
    if env is None:
        return None
    return atomic_save(path, lambda tmp: env.save(str(tmp)))  # type: ignore[attr-defined]


def vecnormalize_path_for(model_path: str | Path) -> Path:
    """The statistics file saved with a model.

    ``model.zip`` -> ``vecnormalize.pkl``, ``best_model.zip`` -> ``best_vecnormalize.pkl``,
    ``rl_model_N_steps.zip`` -> ``rl_model_vecnormalize_N_steps.pkl``, ``x.zip`` -> ``x_vecnormalize.pkl``.
    """
    p = Path(model_path)
    if m := _CKPT_RE.match(p.name):
        return p.with_name(f"rl_model_vecnormalize_{m.group(1)}_steps.pkl")
    stem = p.name.removesuffix(".zip")
    if stem == "model":
        return p.with_name("vecnormalize.pkl")
    return p.with_name(f"{stem.removesuffix('model')}vecnormalize.pkl" if stem.endswith("_model") else f"{stem}_vecnormalize.pkl")


def versions() -> dict[str, str]:
    """Versions of Python, the main libraries and the project (with the git commit, if any)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("numpy", "gymnasium", "stable-baselines3", "torch", "matplotlib"):
        out[dist] = importlib.metadata.version(dist)
    with contextlib.suppress(OSError, KeyError, tomllib.TOMLDecodeError):
        out["attitude-gym"] = tomllib.loads((_ROOT / "pyproject.toml").read_text())["project"]["version"]
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        git = subprocess.run(["git", "-C", str(_ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=10)
        if git.returncode == 0:
            out["git"] = git.stdout.strip()
    return out


class RunFolderError(ValueError):
    """A file of a run folder is missing, unreadable or inconsistent; the message names the file, what is wrong and what to do."""


#: the most values (scalars, lists and mappings, each alias counted as what it expands to) a run's YAML file may hold
MAX_YAML_VALUES = 100_000


def _expanded_size(value: Any, budget: int, ancestors: set[int]) -> int:
    """The values in ``value`` with aliases expanded, counting down from ``budget``; ValueError if recursive or over budget."""
    budget -= 1
    if budget < 0:
        raise ValueError(f"its aliases expand to more than {MAX_YAML_VALUES} values (an alias bomb?); write the values out")
    if isinstance(value, dict | list):
        if id(value) in ancestors:
            raise ValueError("an alias refers to a value that contains it (a recursive value); write the values out")
        ancestors.add(id(value))
        for item in value.values() if isinstance(value, dict) else value:
            budget = _expanded_size(item, budget, ancestors)
        ancestors.discard(id(value))
    return budget


def load_yaml(text: str, where: str = "YAML") -> Any:
    """``yaml.safe_load`` whose aliases expand to at most :data:`MAX_YAML_VALUES` values and never recursively.

    ``yaml.safe_load`` shares an alias's value; expanding it later (:func:`yaml_safe`, a dump)
    recurses forever on ``foo: &x [*x]`` and takes gigabytes on an alias bomb of a few hundred
    bytes. Checked here, before anything is built, at a cost bounded by the limit; a
    ``yaml.YAMLError`` (a ``ConstructorError`` naming ``where``) refuses such a file.
    """
    try:
        value = yaml.safe_load(text)
        _expanded_size(value, MAX_YAML_VALUES, set())
    except (ValueError, RecursionError) as exc:
        reason = str(exc) if isinstance(exc, ValueError) else "its aliases nest too deep; write the values out"
        raise yaml.constructor.ConstructorError(None, None, f"{where}: {reason}") from None
    return value


#: the keys every run config has (``kind`` and ``residual`` are checked when present)
CONFIG_KEYS = ("algo", "env_id", "env_kwargs", "seeds", "n_timesteps", "n_envs", "hyperparams")


def check_config(cfg: Any, file: str | Path) -> dict[str, Any]:
    """``cfg`` if it is a run config train.py can use; else :class:`RunFolderError` naming ``file``, what is wrong and what to do."""
    fix = "restore it from a copy, or start a new run"
    if not isinstance(cfg, dict):
        raise RunFolderError(f"{file}: not a run config (a YAML mapping), got {type(cfg).__name__} {str(cfg)[:40]!r}; {fix}.")
    if missing := [k for k in CONFIG_KEYS if k not in cfg]:
        raise RunFolderError(f"{file}: lacks {', '.join(missing)}; {fix}.")
    from attitude_gym import envs  # noqa: F401  (registers the AttitudeGym ids)

    if not isinstance(cfg["env_id"], str) or cfg["env_id"] not in gym.registry:
        raise RunFolderError(f"{file}: env_id {cfg['env_id']!r} is not a registered env id; {fix}.")
    if not isinstance(cfg["env_kwargs"], dict | None) or not isinstance(cfg["hyperparams"], dict):
        raise RunFolderError(f"{file}: env_kwargs and hyperparams must be mappings; {fix}.")
    for key in ("n_timesteps", "n_envs"):
        if isinstance(cfg[key], bool) or not isinstance(cfg[key], int) or cfg[key] < 1:
            raise RunFolderError(f"{file}: {key} must be a positive integer, got {cfg[key]!r}; {fix}.")
    try:
        RunSeeds.from_config(cfg["seeds"])
    except (AssertionError, KeyError, TypeError, ValueError) as exc:
        raise RunFolderError(f"{file}: bad seeds ({type(exc).__name__}: {exc}); {fix}.") from None
    kind = cfg.get("kind", "pure")
    if kind not in ("residual", "pure"):
        raise RunFolderError(f"{file}: kind must be 'residual' or 'pure', got {kind!r}; {fix}.")
    if kind == "residual":
        from attitude_gym.agents.control.residual import ResidualConfig

        if not isinstance(cfg.get("residual"), dict):
            got = cfg.get("residual")
            raise RunFolderError(f"{file}: kind is residual but residual is {got!r}, not the mapping of its settings; {fix}.")
        try:
            ResidualConfig.from_dict(cfg["residual"])
        except (TypeError, ValueError) as exc:
            raise RunFolderError(f"{file}: bad residual settings: {exc}; {fix}.") from None
    return cfg


def read_config(run_dir: str | Path) -> dict[str, Any]:
    """``config.yml`` of a run folder (or of a pretrained-model folder), checked (:func:`check_config`); :class:`RunFolderError` if bad."""
    file = Path(run_dir) / "config.yml"
    if not file.is_file():
        raise RunFolderError(f"{run_dir} has no config.yml; give a run folder written by train.py (or a model inside one).")
    try:
        cfg = load_yaml(file.read_text(), str(file))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        reason = str(exc).replace("\n", " ")
        raise RunFolderError(f"{file} is unreadable ({type(exc).__name__}: {reason}); restore it from a copy or start a new run.") from None
    return check_config(cfg, file)


#: the tuning mode of the classical baselines in a run's config, and its name in older folders
BASELINE_TUNING, BASELINE_TUNING_ALIASES = "baseline_tuning", ("pd_tuning",)


def baseline_tuning_mode(cfg: dict[str, Any]) -> str:
    """``"grid"`` or ``"rule"``: the config's ``baseline_tuning`` (older folders: ``pd_tuning``), default grid."""
    for key in (BASELINE_TUNING, *BASELINE_TUNING_ALIASES):
        if key in cfg:
            return str(cfg[key])
    return "grid"


def yaml_safe(value: Any) -> Any:
    """``value`` with tuples as lists and numpy scalars as Python numbers (for ``yaml.safe_dump``)."""
    if isinstance(value, dict):
        return {str(k): yaml_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [yaml_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True)
class RunSeeds:
    """The seed sets of a run; the first three are training-side, ``held_out`` is for the final comparison only.

    ``tuning`` are the seeds of the classical baselines' gain search (PD and steering); run
    folders from before the steering baseline call them ``pd_tuning``, which still reads.
    """

    train: tuple[int, ...]
    eval_callback: tuple[int, ...]
    tuning: tuple[int, ...]
    held_out: tuple[int, ...]

    @classmethod
    def make(cls, seed: int, n_envs: int, n_callback: int, n_tuning: int, n_held_out: int) -> RunSeeds:
        """Training block ``seed, seed + 1, ...`` (train envs, EvalCallback env, baseline tuning); held out ``10_000_000 + k``."""
        a, b, c = seed + n_envs, seed + n_envs + n_callback, seed + n_envs + n_callback + n_tuning
        seeds = cls(tuple(range(seed, a)), tuple(range(a, b)), tuple(range(b, c)), tuple(range(HELD_OUT_BASE, HELD_OUT_BASE + n_held_out)))
        seeds.check()
        return seeds

    @classmethod
    def from_config(cls, seeds: dict[str, Any], n_held_out: int | None = None) -> RunSeeds:
        """The recorded seeds (``tuning`` or its old name ``pd_tuning``); ``n_held_out`` replaces the held-out set by ``10_000_000 + k``."""
        held = seeds["held_out"] if n_held_out is None else range(HELD_OUT_BASE, HELD_OUT_BASE + n_held_out)
        tuning = seeds["tuning"] if "tuning" in seeds else seeds["pd_tuning"]
        train, callback = (tuple(int(s) for s in seeds[k]) for k in ("train", "eval_callback"))
        out = cls(train, callback, tuple(int(s) for s in tuning), tuple(int(s) for s in held))
        out.check()
        return out

    @property
    def pd_tuning(self) -> tuple[int, ...]:
        """The old name of :attr:`tuning` (kept for older scripts)."""
        return self.tuning

    def check(self) -> None:
        """Assert the four sets are pairwise disjoint and the training side lies below the held-out base."""
        sets = {k: set(v) for k, v in asdict(self).items()}
        for i, (ka, a) in enumerate(sets.items()):
            for kb, b in list(sets.items())[i + 1 :]:
                assert not a & b, f"seed sets {ka} and {kb} overlap: {sorted(a & b)[:5]}"
        training = sets["train"] | sets["eval_callback"] | sets["tuning"]
        assert all(0 <= s < HELD_OUT_BASE for s in training), f"training-side seeds must lie in [0, {HELD_OUT_BASE})"
        assert all(s >= HELD_OUT_BASE for s in sets["held_out"]), f"held-out seeds must be >= {HELD_OUT_BASE}"

    def as_dict(self) -> dict[str, list[int]]:
        """JSON/YAML form."""
        return {k: list(v) for k, v in asdict(self).items()}


class RunFolderBusy(RuntimeError):
    """Another process is training in this run folder."""


class RunLockError(RunFolderError):
    """``train.lock`` is a symlink, a directory or another non-regular file: refused, never followed."""


class RunLock:
    """An exclusive lock on a run folder while one ``train.py`` trains and reports in it (``train.lock``, ``flock``).

    The operating system releases it when the process ends, however it ends, so a killed run
    leaves no stale lock. Entering raises :class:`RunFolderBusy`, naming the holder's pid, if
    another process holds it, and :class:`RunLockError` if ``train.lock`` is a symlink (never
    followed: its target is never written), a directory or any other non-regular file.
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.path = Path(run_dir) / "train.lock"
        self._fd: int | None = None

    def __enter__(self) -> RunLock:
        # never follow a symlink (O_NOFOLLOW) nor open a FIFO or device in a blocking way; only a regular file is a lock
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            if not (self.path.is_symlink() or self.path.is_dir()):
                raise  # e.g. a read-only folder: the caller reports it
            what = "a symlink" if self.path.is_symlink() else "a directory"
            raise RunLockError(
                f"{self.path} is {what} ({exc.strerror}); train.py's lock must be a regular file it owns: "
                "remove or rename it, then run again."
            ) from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise RunLockError(f"{self.path} is not a regular file; remove or rename it, then run again.")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise RunFolderBusy(
                f"{self.path.parent} is in use by another train.py ({holder}); wait for it to end, or stop it "
                "(Ctrl-C or SIGTERM keeps a consistent checkpoint) before --resume."
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()} on {platform.node()}".encode())
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the lock
            self._fd = None


def complete_checkpoints(run_dir: str | Path) -> list[tuple[Path, int]]:
    """Every complete checkpoint (model and, if the run normalises, its statistics), newest first, with its step count."""
    ckpt = Path(run_dir) / CHECKPOINTS
    normalised = (Path(run_dir) / "config.yml").is_file() and bool(read_config(run_dir).get("hyperparams", {}).get("normalize"))
    found = sorted(((int(m.group(1)), p) for p in ckpt.glob("rl_model_*_steps.zip") if (m := _CKPT_RE.match(p.name))), reverse=True)
    return [(path, steps) for steps, path in found if not normalised or vecnormalize_path_for(path).is_file()]


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, int] | None:
    """The newest complete checkpoint and its step count, or None."""
    found = complete_checkpoints(run_dir)
    return found[0] if found else None


class RolloutCheckpoint(BaseCallback):
    """Checkpoint every ``save_every`` env steps, at the start of a rollout (the model is then trained on all steps so far).

    Writes ``checkpoints/rl_model_{steps}_steps.zip``, its ``VecNormalize`` statistics, for
    off-policy models the replay buffer (latest only), and ``checkpoints/last.json``.
    ``trained_steps`` is the step count at the latest rollout start.
    """

    def __init__(self, run_dir: str | Path, save_every: int, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.dir = Path(run_dir) / CHECKPOINTS
        self.save_every = int(save_every)
        self.trained_steps = 0
        self.next_save = self.save_every

    def _init_callback(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        self.trained_steps = self.model.num_timesteps
        self.next_save = (self.model.num_timesteps // self.save_every + 1) * self.save_every

    def _on_rollout_start(self) -> None:
        self.trained_steps = self.model.num_timesteps
        if self.trained_steps >= self.next_save:
            self.save()
            self.next_save = (self.trained_steps // self.save_every + 1) * self.save_every

    def _on_step(self) -> bool:
        return True

    def save(self) -> Path:
        """Write a checkpoint at the model's current ``num_timesteps``."""
        steps = self.model.num_timesteps
        path = save_model(self.model, self.dir / f"rl_model_{steps}_steps.zip")
        save_vecnormalize(self.model.get_vec_normalize_env(), vecnormalize_path_for(path))
        replay = None
        if getattr(self.model, "replay_buffer", None) is not None:
            replay = atomic_save(self.dir / "replay_buffer.pkl", lambda tmp: self.model.save_replay_buffer(tmp), suffix=".pkl")  # type: ignore[attr-defined]
        last = {"steps": steps, "model": path.name, "replay_buffer_steps": steps if replay else None}
        atomic_write_text(self.dir / "last.json", json.dumps(last, indent=2) + "\n")
        if self.verbose:
            print(f"checkpoint: {path}")
        return path


def save_final(model: BaseAlgorithm, run_dir: str | Path, checkpoint: RolloutCheckpoint) -> None:
    """Save ``model.zip``, ``vecnormalize.pkl`` and, unless one exists at this step, a checkpoint."""
    save_model(model, Path(run_dir) / "model.zip")
    save_vecnormalize(model.get_vec_normalize_env(), Path(run_dir) / "vecnormalize.pkl")
    latest = latest_checkpoint(run_dir)
    if latest is None or latest[1] != model.num_timesteps:
        checkpoint.save()


def restore_last_checkpoint(run_dir: str | Path) -> int | None:
    """After an interruption: make ``model.zip`` and ``vecnormalize.pkl`` the newest complete checkpoint; its steps.

    The model in memory may be half-way through a gradient phase (weights partly updated) and its
    normalisation statistics part-way through a rollout, so neither is saved: the run folder only
    ever holds a state that training actually reached. ``None`` (and nothing written) when no
    checkpoint exists yet.
    """
    latest = latest_checkpoint(run_dir)
    if latest is None:
        return None
    path, steps = latest
    run_dir = Path(run_dir)
    atomic_save(run_dir / "model.zip", lambda tmp: tmp.write_bytes(path.read_bytes()), suffix=".zip")
    stats = vecnormalize_path_for(path)
    if stats.is_file():
        atomic_save(run_dir / "vecnormalize.pkl", lambda tmp: tmp.write_bytes(stats.read_bytes()), suffix=".pkl")
    return steps


def training_segments(run_dir: str | Path) -> list[dict[str, Any]]:
    """The segments of ``training.json`` ([] if none); an unreadable file is kept as ``training.json.corrupt`` and reported."""
    file = Path(run_dir) / "training.json"
    if not file.is_file():
        return []
    try:
        segments = json.loads(file.read_text())["segments"]
        if not isinstance(segments, list) or not all(isinstance(s, dict) and "end_steps" in s for s in segments):
            raise ValueError("not a list of segments")
        return segments
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as exc:
        keep = file.with_name("training.json.corrupt")
        os.replace(file, keep)
        print(f"warning: {file} is unreadable ({type(exc).__name__}: {exc}); kept as {keep.name}, starting a new record.")
        return []


def logged_steps(run_dir: str | Path) -> int:
    """The step count at the end of the last segment in ``training.json`` (0 if none)."""
    segments = training_segments(run_dir)
    return int(segments[-1]["end_steps"]) if segments else 0


def log_training_segment(run_dir: str | Path, start: int, end: int, seconds: float | None, status: str) -> None:
    """Append one training segment (steps, wall time, steps/s, status) to ``training.json``; ``seconds=None``: unknown."""
    file = Path(run_dir) / "training.json"
    segments = training_segments(run_dir)
    fps = None if seconds is None else round((end - start) / max(seconds, 1e-9), 1)
    wall = None if seconds is None else round(seconds, 2)
    segments.append({"start_steps": start, "end_steps": end, "wall_time_s": wall, "fps": fps, "status": status})
    atomic_write_text(file, json.dumps({"segments": segments}, indent=2) + "\n")


class EvalOnSeeds(EvalCallback):
    """``EvalCallback`` every ``eval_every`` env steps (counted in total steps, not calls) on the fixed ``seeds``.

    The eval env is reseeded before each evaluation, so every point of the learning curve
    scores the same episodes. ``evaluations.npz``, ``best_model.zip`` and
    ``best_vecnormalize.pkl`` are written atomically; an existing ``evaluations.npz`` (a
    resumed run) is continued from the evaluations up to the resumed step.
    """

    def __init__(self, eval_env: VecEnv, run_dir: str | Path, eval_every: int, seeds: tuple[int, ...], verbose: int = 0) -> None:
        if list(seeds) != list(range(seeds[0], seeds[0] + len(seeds))) or eval_env.num_envs != len(seeds):
            raise ValueError("EvalOnSeeds needs consecutive seeds, one per eval sub-env.")
        super().__init__(eval_env, n_eval_episodes=len(seeds), eval_freq=1, deterministic=True, verbose=verbose, warn=False)
        self.run_dir, self.eval_every, self.seeds = Path(run_dir), int(eval_every), seeds
        self.final = self.run_dir / "evaluations.npz"
        self.log_path = str(self.run_dir / ".evaluations.tmp")  # EvalCallback appends .npz, then we move it
        self.next_eval = self.eval_every

    def _init_callback(self) -> None:
        super()._init_callback()
        done = self.model.num_timesteps
        self.next_eval = (done // self.eval_every + 1) * self.eval_every
        if done > 0 and self.final.is_file():  # a resumed run: keep the evaluations up to its checkpoint
            try:
                with np.load(self.final) as data:
                    keep = [i for i, t in enumerate(data["timesteps"]) if t <= done]
                    timesteps = [int(data["timesteps"][i]) for i in keep]
                    results = [list(data["results"][i]) for i in keep]
                    lengths = [list(data["ep_lengths"][i]) for i in keep]
            except Exception as exc:  # a truncated or foreign file: zipfile, pickle, key or value errors
                keep_as = self.final.with_name("evaluations.npz.corrupt")
                os.replace(self.final, keep_as)
                print(f"warning: {self.final} is unreadable ({type(exc).__name__}: {exc}); kept as {keep_as.name}, starting a new record.")
                return
            self.evaluations_timesteps, self.evaluations_results, self.evaluations_length = timesteps, results, lengths
            self.best_mean_reward = max((float(np.mean(r)) for r in self.evaluations_results), default=-np.inf)

    def evaluate_final(self) -> None:
        """Evaluate at the model's step unless the last evaluation was there (a run shorter than ``eval_every`` gets a point)."""
        if self.evaluations_timesteps and self.evaluations_timesteps[-1] == self.model.num_timesteps:
            return
        self.next_eval = 0
        self.on_step()

    def _on_step(self) -> bool:
        if self.num_timesteps < self.next_eval:
            return True
        self.next_eval = (self.num_timesteps // self.eval_every + 1) * self.eval_every
        self.eval_env.seed(self.seeds[0])  # sub-env i gets seeds[0] + i
        best = self.best_mean_reward
        keep_going = super()._on_step()
        os.replace(self.log_path + ".npz", self.final)
        if self.verbose == 0:
            r = self.evaluations_results[-1]
            print(f"step {self.num_timesteps}: EvalCallback mean return {np.mean(r):.4g} ± {np.std(r):.3g} ({len(r)} episodes)")
        if self.best_mean_reward > best:
            save_model(self.model, self.run_dir / "best_model.zip")
            save_vecnormalize(self.model.get_vec_normalize_env(), self.run_dir / "best_vecnormalize.pkl")
        return keep_going
