"""Old module paths, for loading old pickles (models, statistics, checkpoints).

A ``model.zip`` pickles its schedules by module path: ``attitude_gym.agents.runs.sb3.LinearSchedule``
before the SB3 backend was renamed ``sb3_backend`` (issue 24), ``agents.runs.sb3.LinearSchedule``
before the ``attitude_gym`` package, ``agents.sb3_agents.LinearSchedule`` before the split of
agents/ into ``agents.control`` and ``agents.runs``; a ``vecnormalize.pkl`` or an RLlib checkpoint
may name ``envs.*``, ``agents.*`` or ``guidance.*`` the same way: the top-level names the
distribution installed before they moved under ``attitude_gym`` (issue 20).
:func:`old_module_names` makes every such path import as its ``attitude_gym`` module for the
duration of one load, and only then.

Decisions:

* For the load's duration, not for the process: ``envs``, ``agents`` and ``guidance`` are also PyPI
  packages. Whatever ``sys.modules`` held under those names (an installed ``envs`` already imported)
  is set aside at entry and put back at exit, and every alias made meanwhile is removed, so after
  the load ``import envs`` gives what it gave before (or that package, first imported).
* sys.modules and a meta-path finder, not a custom ``Unpickler.find_class``: SB3 unpickles inside
  ``load_from_zip_file`` with ``cloudpickle.loads`` (no unpickler to pass), and RLlib restores
  through its own files; both end in ``pickle``'s ``__import__`` + ``sys.modules`` lookup. The
  modules already imported are aliased at entry; the finder maps the others on demand and keeps
  their ``__spec__``, so no module is executed twice or renamed.
* Not thread-safe against another thread importing ``envs``/``agents``/``guidance`` during the load.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import ModuleType

__all__ = ["OLD_TOP_LEVEL", "RENAMED", "new_module_name", "old_module_names"]

PACKAGE = "attitude_gym"
#: the top-level names the distribution installed before attitude_gym (now its subpackages)
OLD_TOP_LEVEL = ("envs", "agents", "guidance")
#: modules renamed inside the package: old path -> new path, both without attitude_gym (the split of agents/, then issue 24)
RENAMED = {"agents.sb3_agents": "agents.runs.sb3_backend", "agents.runs.sb3": "agents.runs.sb3_backend"}


def new_module_name(old: str) -> str | None:
    """The ``attitude_gym`` module an old path names (``"agents.sb3_agents"`` -> ``"attitude_gym.agents.runs.sb3_backend"``), or None.

    A renamed path under ``attitude_gym`` (``"attitude_gym.agents.runs.sb3"``) maps too.
    """
    old = old.removeprefix(PACKAGE + ".") if _renamed(old.removeprefix(PACKAGE + ".")) else old
    if old.partition(".")[0] not in OLD_TOP_LEVEL:
        return None
    for before, after in RENAMED.items():
        if old == before or old.startswith(before + "."):
            old = after + old[len(before) :]
    return f"{PACKAGE}.{old}"


class _OldNames(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old path as the attitude_gym module (the same object), leaving that module's ``__spec__`` as it was."""

    def __init__(self) -> None:
        self._specs: dict[str, importlib.machinery.ModuleSpec | None] = {}

    def find_spec(
        self, fullname: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = new_module_name(fullname)
        if new is None:
            return None
        try:
            module = importlib.import_module(new)
        except ModuleNotFoundError as exc:
            if exc.name is not None and new.startswith(exc.name):  # no such module of attitude_gym: not ours to give
                return None
            raise
        self._specs[new] = module.__spec__
        return importlib.util.spec_from_loader(fullname, self, is_package=hasattr(module, "__path__"))

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        return sys.modules[str(new_module_name(spec.name))]

    def exec_module(self, module: ModuleType) -> None:
        # the import system set module.__spec__ to the alias spec: the module keeps its own
        module.__spec__ = self._specs.pop(module.__name__)


def _renamed(name: str) -> bool:
    """``name`` (without attitude_gym) is, or is inside, a module of :data:`RENAMED`."""
    return any(name == before or name.startswith(before + ".") for before in RENAMED)


def _is_old(name: str) -> bool:
    """An old path: a top-level name of :data:`OLD_TOP_LEVEL`, or a renamed module under attitude_gym."""
    return name.partition(".")[0] in OLD_TOP_LEVEL or (name.startswith(PACKAGE + ".") and _renamed(name[len(PACKAGE) + 1 :]))


@contextmanager
def old_module_names() -> Iterator[None]:
    """Within the block, ``envs.*``, ``agents.*``, ``guidance.*`` (and :data:`RENAMED` paths) import as attitude_gym's modules."""
    for target in RENAMED.values():
        importlib.import_module(f"{PACKAGE}.{target}")
    saved = {name: module for name, module in sys.modules.items() if _is_old(name)}
    for name in saved:
        del sys.modules[name]
    prefix = PACKAGE + "."
    for name, module in list(sys.modules.items()):  # the modules already imported, aliased at once
        if name.startswith(prefix) and _is_old(old := name[len(prefix) :]):
            sys.modules[old] = module
    for before, after in RENAMED.items():
        sys.modules[before] = sys.modules[prefix + before] = sys.modules[prefix + after]
    finder = _OldNames()
    sys.meta_path.insert(0, finder)
    try:
        yield
    finally:
        sys.meta_path.remove(finder)
        for name in [n for n in sys.modules if _is_old(n)]:
            del sys.modules[name]
        sys.modules.update(saved)
