"""The documentation: the tutorials run as written, the generated pages are fresh, the README's links and figures hold.

The site itself is built strictly by ``make docs`` (``.ci/run``): a broken link between pages, a page missing from
the navigation or a docstring mkdocstrings cannot read fails that build. These tests check what the build cannot:
that the code on the pages runs and prints what the pages say, and that the README (outside the site) is true.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TUTORIALS = sorted(p for p in (DOCS / "tutorials").glob("*.md") if p.name != "index.md")
#: a fenced block: its language and its code
FENCE = re.compile(r"^```(\w+)\n(.*?)^```$", re.M | re.S)


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _blocks(text: str) -> list[tuple[str, str, str]]:
    """``(language, code, the prose before the block)`` of every fenced block, in order."""
    out, last = [], 0
    for match in FENCE.finditer(text):
        out.append((match.group(1), match.group(2), text[last : match.start()]))
        last = match.end()
    return out


def _run(language: str, code: str, cwd: Path) -> str:
    """Run one block as a reader would (python: a script; bash: ``bash -euo pipefail``) in ``cwd``; its stdout."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]),
    }
    if language == "python":
        (cwd / "block.py").write_text(code)
        command = [sys.executable, "block.py"]
    else:
        command = ["bash", "-euo", "pipefail", "-c", code]
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, f"{language} block failed:\n{code}\n--- stderr ---\n{done.stderr[-4000:]}"
    return done.stdout


def _run_page(page: Path, cwd: Path) -> int:
    """Every python and bash block of ``page`` in order; a ``text`` block after one whose prose says "It prints" must
    equal the previous block's output. Returns the number of blocks run."""
    ran, output = 0, None
    for language, code, prose in _blocks(page.read_text()):
        if language in ("python", "bash"):
            output = _run(language, code, cwd)
            ran += 1
        elif language == "text" and "It prints" in prose:
            assert output is not None, f"{page.name}: a printed output with no block before it"
            assert output.strip() == code.strip(), f"{page.name} says it prints\n{code}\nbut it printed\n{output}"
    return ran


@pytest.mark.slow
@pytest.mark.parametrize("page", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_runs_as_written(page: Path, tmp_path: Path) -> None:
    assert _run_page(page, tmp_path) >= 1


def test_guidance_guide_prints_what_it_says(tmp_path: Path) -> None:
    assert _run_page(DOCS / "guide" / "guidance.md", tmp_path) == 1


@pytest.mark.parametrize("page", [ROOT / "README.md", DOCS / "index.md"], ids=["README", "index"])
def test_front_page_example_prints_its_comment(page: Path, tmp_path: Path) -> None:
    ((code,),) = [[c for lang, c, _ in _blocks(page.read_text()) if lang == "python"]]
    claimed = re.search(r"# the last step's info: (.+)$", code, re.M)
    assert claimed, "the example states what it prints"
    assert _run("python", code, tmp_path).strip() == claimed.group(1).strip()


def test_env_cards_are_fresh() -> None:
    """``docs/envs/`` is what ``docs/gen_env_cards.py`` writes from the registry and the env classes today."""
    cards = _script("gen_env_cards")
    stale = [path.name for path, text in cards.pages().items() if not path.exists() or path.read_text() != text]
    assert not stale, f"stale env cards {stale}: run `python docs/gen_env_cards.py`"
    from attitude_gym import envs

    assert {p.stem for p in (DOCS / "envs").glob("*.md")} == {
        "index",
        "arguments",
        *(i.split("/")[1] for i in (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS)),
    }


def test_readme_results_table_is_the_committed_metrics() -> None:
    table = _script("gen_results_table").table()
    assert table in (ROOT / "README.md").read_text()
    assert table.count("\n| `AttitudeGym/") == len(_script("gen_results_table").FOLDERS) >= 5


def test_policies_page_targets_table_is_the_committed_metrics() -> None:
    """``docs/results/policies.md`` holds the four targets of every committed folder against its best law, as generated."""
    gen = _script("gen_results_table")
    table = gen.targets_table()
    assert table in (DOCS / "results" / "policies.md").read_text()
    assert table.count("\n| `") == len(gen.ALL_FOLDERS) >= 13


def test_readme_is_a_front_door() -> None:
    """Short, with the two commands, and every relative link to a file that exists."""
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert "make run" in text and "make test" in text
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    local = [link for link in links if "://" not in link]
    assert local, "the README links its documentation"
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, f"README links to missing files: {missing}"


def test_api_reference_names_importable_modules() -> None:
    """The API pages document modules as they import (``attitude_gym.envs.core``), found in the room directories."""
    hooks = _script("hooks")
    modules = [m for _, packages, _ in hooks.API_PAGES.values() for p in packages for m in hooks._modules(p)]
    assert "attitude_gym.envs.core" in modules and "attitude_gym.guidance.orbit_axis_spin" in modules
    for module in modules:
        importlib.import_module(module)
    page = hooks.api_page(*hooks.API_PAGES["api/guidance.md"])
    assert "::: attitude_gym.guidance.kinematics" in page


def test_every_kwarg_of_every_id_is_on_its_card() -> None:
    """Each registered id's card names every constructor argument of its env class (the signature is the source)."""
    import inspect

    import gymnasium as gym

    from attitude_gym import envs

    for env_id in (*envs.ENV_IDS, *envs.WHEEL_ENV_IDS):
        card = (DOCS / "envs" / f"{env_id.split('/')[1]}.md").read_text()
        cls = gym.spec(env_id).entry_point
        assert isinstance(cls, str)
        module, name = cls.split(":")
        signature = inspect.signature(getattr(importlib.import_module(module), name))
        missing = [p for p in signature.parameters if f"| `{p}` |" not in card]
        assert not missing, f"{env_id}'s card lacks {missing}"
