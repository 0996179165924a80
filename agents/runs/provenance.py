"""Provenance of a run: the versions of Python, the libraries and the project (with its git commit) that made it."""

from __future__ import annotations

import contextlib
import importlib.metadata
import platform
import subprocess
from pathlib import Path

from attitude_gym import __version__

__all__ = ["PROJECT_ROOT", "versions"]

#: the repository root (``pyproject.toml``, ``agents/``, ``pretrained/``), also for an editable install
PROJECT_ROOT = Path(__file__).resolve().parents[2]
#: the distributions whose versions a run records
DISTRIBUTIONS = ("numpy", "gymnasium", "stable-baselines3", "torch", "matplotlib")


def versions() -> dict[str, str]:
    """Versions of Python, the main libraries and the project (with the git commit, if any)."""
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in DISTRIBUTIONS:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:  # e.g. SB3 in an RLlib-only environment
            out[dist] = "not installed"
    out["attitude-gym"] = __version__  # the one version source: the installed distribution's metadata (a wheel install too)
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        command = ["git", "-C", str(PROJECT_ROOT), "describe", "--always", "--dirty"]
        git = subprocess.run(command, capture_output=True, text=True, timeout=10)
        if git.returncode == 0:
            out["git"] = git.stdout.strip()
    return out
