"""MkDocs hooks: the pages the site generates at build time.

* The API reference, one page per room (``api/guidance.md``, ``api/envs.md``, ``api/agents_control.md``,
  ``api/agents_runs.md``): every public module of the room's directory, rendered by mkdocstrings from its
  docstrings. The list is read from the directories at build time, so a new or renamed module is never missing.
* The benchmark page's plots (``benchmarks/*.png``), drawn from ``bench/results/latest.json`` by
  ``docs/gen_benchmarks.py``, which also writes the page itself.
* The repository's committed figures (run folders, experiments): a page links them relative to the docs folder as
  if they lived in it, e.g. ``../pretrained/<run>/wheels.png`` from ``docs/results/``; the strict build checks every
  such link, and the files stay where the runs wrote them.

* The picture of every env card, ``envs/<name>.png``: MRP PD flying the id (``docs/gen_env_cards.py``'s
  ``frame_png``), rendered by the env's own renderer at every build, never committed. This is the one part of the
  build that runs the envs (numba loads the kernels ``make docs`` compiled when it regenerated the cards).

The cards' text (``docs/envs/*.md``) is committed and checked fresh by ``tests/test_docs.py``
(``python docs/gen_env_cards.py`` writes it).
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
#: the folders of the repository whose figures the pages show
FIGURE_DIRS = ("pretrained", "experiments")
#: API page -> (title, the import packages whose public modules it documents, what the room is)
API_PAGES = {
    "api/guidance.md": ("guidance", ("attitude_gym.guidance",), "Basilisk's attitude guidance, kinematics and messages."),
    "api/envs.md": ("envs", ("attitude_gym.envs",), "The Gymnasium environments, their batched core, dynamics and checks."),
    "api/agents_control.md": (
        "agents.control",
        ("attitude_gym.agents.control",),
        "The classical controllers, their tuning and residual RL.",
    ),
    "api/agents_runs.md": (
        "agents.runs and agents.evaluation",
        ("attitude_gym.agents.runs", "attitude_gym.agents.evaluation"),
        "The run machinery (run folder, backends, baselines, reports) and the shared evaluation.",
    ),
    "api/basilisk.md": ("basilisk", ("attitude_gym.basilisk",), "Policies flown in Basilisk (the bsk extra)."),
}


#: subpackages that have their own API page, so their parent's page leaves them out
SEPARATE_PACKAGES = {"attitude_gym.agents.control", "attitude_gym.agents.runs"}


def _modules(package: str) -> list[str]:
    """The modules an API page documents for ``package``.

    ``package`` itself if it is a module, else its public submodules (files not starting with ``_``), sorted, then
    each public subpackage (``envs.actuators``) followed by its own modules.
    """
    path = ROOT.joinpath(*package.split("."))
    if path.with_suffix(".py").is_file():
        return [package]
    modules = [f"{package}.{p.stem}" for p in sorted(path.glob("*.py")) if not p.stem.startswith("_")]
    for sub in sorted(path.iterdir()):
        if sub.is_dir() and not sub.name.startswith("_") and (sub / "__init__.py").is_file():
            if f"{package}.{sub.name}" in SEPARATE_PACKAGES:
                continue
            modules += [f"{package}.{sub.name}", *_modules(f"{package}.{sub.name}")]
    return modules


def api_page(title: str, packages: tuple[str, ...], about: str) -> str:
    """The Markdown of one API page: a heading and a mkdocstrings block per module."""
    lines = [f"# {title}", "", about, ""]
    for package in packages:
        for module in _modules(package):
            lines += [f"::: {module}", "    options:", "      heading_level: 2", "      show_root_full_path: true", ""]
    return "\n".join(lines)


def _script(name: str) -> ModuleType:
    """``docs/<name>.py``, one of the page generators, as a module."""
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def env_cards() -> ModuleType:
    """``docs/gen_env_cards.py``, the card writer, as a module."""
    return _script("gen_env_cards")


def card_pictures() -> dict[str, str]:
    """Each card picture's site path (``envs/<name>.png``) -> the env id it shows."""
    from attitude_gym import envs

    return {f"envs/{env_id.split('/', 1)[1]}.png": env_id for env_id in (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS)}


def _benchmark_plots() -> dict[str, bytes]:
    """The plots of ``benchmarks.md``, drawn from the benchmark's record (``docs/gen_benchmarks.py``)."""
    gen = _script("gen_benchmarks")
    plots: dict[str, bytes] = gen.plots(json.loads(gen.RECORD.read_text()))
    return plots


def on_files(files: Files, config: Any) -> Files:
    """Add the API pages, the env cards' pictures and every PNG under ``FIGURE_DIRS`` at its repository path."""
    for uri, (title, packages, about) in API_PAGES.items():
        files.append(File.generated(config, uri, content=api_page(title, packages, about)))
    cards = env_cards()
    for uri, env_id in card_pictures().items():
        files.append(File.generated(config, uri, content=cards.frame_png(env_id)))
    for uri, content in _benchmark_plots().items():
        files.append(File.generated(config, uri, content=content))
    for folder in FIGURE_DIRS:
        for path in sorted((ROOT / folder).rglob("*.png")):
            uri = path.relative_to(ROOT).as_posix()
            files.append(File(uri, src_dir=str(ROOT), dest_dir=config["site_dir"], use_directory_urls=config["use_directory_urls"]))
    return files
