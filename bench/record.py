"""The benchmark's figures as a machine-readable record: ``bench/results/latest.json``.

``bench/run.py`` adds every row it prints to a ``Record`` (``add(section, **row)``), notes the load average at the
start of each section, and saves the record at the end; ``docs/gen_benchmarks.py`` turns it into
``docs/benchmarks.md`` (and the docs build into its plots), so the page holds no figure the run did not write.

The document (``SCHEMA`` 1): ``date`` (UTC, ISO 8601), ``command``, ``quick``, ``machine`` (architecture, CPU model,
cores, OS, the versions of Python and of the packages that set the speed), ``load_average`` (``start``, ``end``
and one per section: the 1, 5 and 15 minute load averages, ``os.getloadavg``) and ``sections``: section name ->
list of rows (dicts of numbers and strings; the keys of each section are listed in ``SECTIONS``).
"""

from __future__ import annotations

import datetime
import importlib.metadata
import json
import os
import platform
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_PATH", "SCHEMA", "SECTIONS", "Record", "machine"]

SCHEMA = 1
#: where ``python bench/run.py`` writes the record by default
DEFAULT_PATH = Path(__file__).resolve().parent / "results" / "latest.json"
#: section -> the keys of its rows (what ``docs/gen_benchmarks.py`` reads)
SECTIONS: dict[str, tuple[str, ...]] = {
    "single": ("env", "pinning", "step_us", "reset_us", "basilisk_us"),
    "vector": ("env", "rates", "core_bytes", "peak_bytes"),
    "ppo": ("env", "fps", "env_share"),
    "startup": ("cache", "import_s", "total_s"),
    "wheels_single": ("env", "torque_us", "wheels_us"),
    "floor": ("what", "rate"),
    "targets": ("target", "value", "text", "bound", "met"),
    "basilisk_episodes": ("env", "basilisk", "env_one", "env_vector"),
}
_PACKAGES = ("numpy", "numba", "llvmlite", "gymnasium", "stable-baselines3", "torch", "bsk")


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def machine() -> dict[str, Any]:
    """The machine and the versions that set the figures."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return {"arch": platform.machine(), "cpu": _cpu_model(), "cores": os.cpu_count(), "os": platform.platform(), "versions": versions}


def _load() -> list[float]:
    return [round(v, 2) for v in os.getloadavg()]


class Record:
    """The rows of one benchmark run, saved as JSON."""

    def __init__(self, command: str, quick: bool) -> None:
        now = datetime.datetime.now(datetime.UTC).replace(microsecond=0)
        self.doc: dict[str, Any] = {
            "schema": SCHEMA,
            "date": now.isoformat(),
            "command": command,
            "quick": quick,
            "machine": machine(),
            "load_average": {"start": _load()},
            "sections": {},
        }

    def section(self, name: str) -> None:
        """Note the load average at the start of section ``name``."""
        self.doc["load_average"][name] = _load()

    def add(self, section: str, **row: Any) -> None:
        """Append a row to ``section`` (its keys: ``SECTIONS[section]``)."""
        missing = set(SECTIONS[section]) - set(row)
        if missing:
            raise ValueError(f"a {section!r} row needs {sorted(missing)}")
        self.doc["sections"].setdefault(section, []).append(row)

    def save(self, path: Path) -> None:
        """Write the record (the load average at the end included) to ``path``."""
        self.doc["load_average"]["end"] = _load()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.doc, indent=1) + "\n")
