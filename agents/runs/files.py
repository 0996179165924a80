"""The files of a run folder: its name, atomic writes, staging folders, safe YAML and the training record.

A run lives in ``{log_folder}/{algo}/{env_short}_{run}/`` (``env_short`` is the env id
without its namespace, ``run`` the next free integer). Every model, checkpoint, report and
record in it is written atomically (a temporary file in the same folder, then ``os.replace``), so
an interruption never leaves one half-written: a reader sees the previous version or the new one.
Two files are appended in place instead: ``interruptions.log`` (one line per interruption) and
TensorBoard's event files (SB3 writes them). An evaluation is written into a hidden staging folder
(:func:`staged_folder`) and moved into place only when complete.

``training.json`` records the training segments (steps, wall time, status) of a run, one per
process that trained it.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml

__all__ = [
    "CHECKPOINTS",
    "MAX_YAML_VALUES",
    "RunFolderError",
    "atomic_save",
    "atomic_write_text",
    "env_short",
    "load_yaml",
    "log_training_segment",
    "logged_steps",
    "move_files",
    "new_run_folder",
    "staged_folder",
    "sweep_stale_stages",
    "training_segments",
    "yaml_safe",
]

#: the run folder's checkpoint directory
CHECKPOINTS = "checkpoints"
_UMASK = os.umask(0)
os.umask(_UMASK)


class RunFolderError(ValueError):
    """A file of a run folder is missing, unreadable or inconsistent; the message names the file, what is wrong and what to do."""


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


def atomic_save(path: str | Path, write: Callable[[Path], object], suffix: str = "") -> Path:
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
    """Whether process ``pid`` of this host runs (a process of another user counts as running)."""
    if os.name == "nt":
        return _windows_process_alive(pid)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _windows_process_alive(pid: int, kernel32: Any = None) -> bool:
    """Windows' probe: ``OpenProcess`` then ``GetExitCodeProcess`` (``os.kill`` there would end the process).

    ``kernel32`` is ``ctypes.windll.kernel32`` unless given (tests pass a fake). Access denied
    means the process exists; any other failure to open it means it does not.
    """
    code: Any
    if kernel32 is None:  # pragma: no cover - Windows only
        import ctypes

        kernel32 = ctypes.windll.kernel32  # type: ignore[attr-defined]
        code = ctypes.c_ulong()
        out: Any = ctypes.byref(code)
    else:
        code = out = _DWord()
    query_limited_information, still_active, access_denied = 0x1000, 259, 5
    handle = kernel32.OpenProcess(query_limited_information, False, pid)
    if not handle:
        return bool(kernel32.GetLastError() == access_denied)
    try:
        if not kernel32.GetExitCodeProcess(handle, out):
            return True  # cannot tell: keep the stage
        return bool(code.value == still_active)
    finally:
        kernel32.CloseHandle(handle)


class _DWord:
    """A stand-in for ``ctypes.byref(c_ulong())`` given to a fake ``kernel32``: ``GetExitCodeProcess`` sets ``value``."""

    def __init__(self) -> None:
        self.value = 0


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


def yaml_safe(value: Any) -> Any:
    """``value`` with tuples as lists and numpy scalars as Python numbers (for ``yaml.safe_dump``)."""
    if isinstance(value, dict):
        return {str(k): yaml_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [yaml_safe(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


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
