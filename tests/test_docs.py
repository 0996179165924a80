"""The documentation: every code block runs, the generated pages are fresh, the README's links and figures hold.

The site itself is built strictly by ``make docs`` (``.ci/run``): a broken link between pages, a page missing from
the navigation or a docstring mkdocstrings cannot read fails that build. These tests check what the build cannot:
that the code on the pages runs and prints what the pages say, and that the README (outside the site) is true.

Every page's code runs (``test_page_code_runs``), by the convention every page follows:

* every ```` ```python ```` block of ``README.md`` and ``docs/**/*.md`` runs, the blocks of one page in order in one
  namespace (a later block uses the names of an earlier one), in a fresh interpreter in an empty folder, with
  ``__name__ == "__main__"``; a tutorial's ```` ```bash ```` blocks run too, in the same folder, in page order with
  its python blocks (elsewhere a bash block is a command to read, not run); the environment has
  ``TUTORIAL_SIZE=tiny``, which a tutorial reads to train at a size for CI (its page gives the real size);
* ``<!-- no-run: <reason> -->`` on the line before a block's opening fence skips it: every skipped block is a skipped
  test (``test_no_run_block``) naming its page, line and reason, so pytest's summary counts and lists them;
* a ```` ```text ```` block right after a python block (only prose between) is what that block prints: the printed
  text must equal it, line by line, trailing spaces aside. ``<!-- output: rtol=<r> -->`` on the line before the text
  block lets each number differ by the relative tolerance ``r`` (the figures of a training run differ across CPUs).
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: every Markdown page whose code runs: the README and every source page of the site
PAGES = [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]
#: a fenced block: its language (possibly empty) and its code
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
NO_RUN = re.compile(r"<!--\s*no-run:\s*(.*?)\s*-->\s*$")
OUTPUT_RTOL = re.compile(r"<!--\s*output:\s*rtol=([0-9.eE+-]+)\s*-->\s*$")
NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
#: pages whose code takes more than a few seconds (training, worker processes, Basilisk): marked slow
SLOW_PAGES = {
    "tutorials/train_and_compare.md",
    "tutorials/wheels_and_checks.md",
    "tutorials/wheel_agent.md",
    "guide/ecosystem.md",
    "guide/basilisk.md",
}
#: the environment every page's code runs in: a tutorial reads ``TUTORIAL_SIZE`` to train at its tiny size in CI
PAGE_ENV = {"MPLBACKEND": "Agg", "TUTORIAL_SIZE": "tiny"}
#: the program that runs a page's blocks in one namespace: reads the blocks as JSON on stdin, writes each block's
#: printed text as JSON on stdout; a failing block's traceback goes to stderr with the exit code 1
RUNNER = r"""
import contextlib, io, json, subprocess, sys, traceback

def main():
    blocks = json.load(sys.stdin)
    namespace = {"__name__": "__main__"}
    printed = []
    for block in blocks:
        if block["language"] == "bash":
            done = subprocess.run(["bash", "-euo", "pipefail", "-c", block["code"]], capture_output=True, text=True)
            sys.stderr.write(done.stderr)
            if done.returncode:
                sys.stderr.write(f"\n{block['where']}: the bash block exited with {done.returncode}\n")
                return 1
            printed.append(done.stdout)
            continue
        out = io.StringIO()
        try:
            with contextlib.redirect_stdout(out):
                exec(compile(block["code"], block["where"], "exec"), namespace)
        except BaseException:
            sys.stderr.write(out.getvalue() + "\n" + traceback.format_exc())
            sys.stderr.write(f"\n{block['where']}: the block above failed\n")
            return 1
        printed.append(out.getvalue())
    sys.__stdout__.write(json.dumps(printed))
    return 0

if __name__ == "__main__":
    sys.exit(main())
"""


@dataclass
class Block:
    """One fenced block of a page: its language, code, first line, and what the page says about it."""

    language: str
    code: str
    line: int  # the line of its opening fence (1-based)
    no_run: str | None = None  # the reason of a ``<!-- no-run: ... -->`` before it
    output: str | None = None  # the ``text`` block right after it: what it prints
    rtol: float = 0.0  # the relative tolerance of the printed numbers (``<!-- output: rtol=... -->``)


def _name(page: Path) -> str:
    """A page by its path in the repository (``README.md``, ``docs/guide/using.md``); any other page by its name."""
    return page.relative_to(ROOT).as_posix() if page.is_relative_to(ROOT) else page.name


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


def page_blocks(page: Path) -> list[Block]:
    """The fenced blocks of ``page`` with their no-run reasons; a text block right after a python block (nothing but
    prose between) is that block's ``output``, not a block of its own."""
    text = page.read_text()
    blocks: list[Block] = []
    last = 0
    for match in FENCE.finditer(text):
        language, code, prose = match.group(1), match.group(2), text[last : match.start()]
        last = match.end()
        before = prose.rstrip("\n").rsplit("\n", 1)[-1]
        if language == "text" and blocks and blocks[-1].language == "python" and blocks[-1].output is None:
            rtol = OUTPUT_RTOL.search(before)
            blocks[-1].output, blocks[-1].rtol = code, float(rtol.group(1)) if rtol else 0.0
            continue
        no_run = NO_RUN.search(before)
        blocks.append(Block(language, code, text.count("\n", 0, match.start()) + 1, no_run.group(1) if no_run else None))
    return blocks


def _runs(page: Path, block: Block) -> bool:
    """Whether the runner runs ``block``: python everywhere, bash in the tutorials, nothing marked no-run."""
    runnable = block.language == "python" or (block.language == "bash" and page.parent.name == "tutorials")
    return runnable and block.no_run is None


def prints_as_said(expected: str, printed: str, rtol: float = 0.0) -> bool:
    """Whether ``printed`` is the ``expected`` text: the same lines (trailing spaces aside); with ``rtol`` > 0, every
    number within that relative tolerance and the text between the numbers the same."""
    want, got = ([line.rstrip() for line in s.strip("\n").splitlines()] for s in (expected, printed))
    if rtol == 0.0:
        return want == got
    if len(want) != len(got):
        return False
    for a, b in zip(want, got, strict=True):
        if NUMBER.split(a) != NUMBER.split(b):
            return False
        x, y = (NUMBER.findall(s) for s in (a, b))
        if len(x) != len(y) or any(abs(float(u) - float(v)) > rtol * max(abs(float(u)), abs(float(v))) for u, v in zip(x, y, strict=True)):
            return False
    return True


def _execute(where: str, blocks: list[Block], cwd: Path) -> list[str]:
    """Run ``blocks`` in order in one fresh interpreter in ``cwd`` (``where``: the page, for the messages); what each printed."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "PATH": os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]),
        **PAGE_ENV,
    }
    payload = [{"language": b.language, "code": b.code, "where": f"{where}:{b.line}"} for b in blocks]
    (cwd / "_page_runner.py").write_text(RUNNER)
    done = subprocess.run(
        [sys.executable, "_page_runner.py"], input=json.dumps(payload), cwd=cwd, env=env, capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, f"{where}: a block failed\n--- stderr ---\n{done.stderr[-6000:]}"
    printed: list[str] = json.loads(done.stdout)
    return printed


def run_page(page: Path, cwd: Path) -> tuple[int, int]:
    """Run the runnable blocks of ``page`` in order in one interpreter in ``cwd``; check every stated output.

    Returns ``(blocks run, blocks skipped)``."""
    blocks = page_blocks(page)
    runnable = [b for b in blocks if _runs(page, b)]
    skipped = [b for b in blocks if b.no_run is not None]
    for block, printed in zip(runnable, _execute(_name(page), runnable, cwd) if runnable else [], strict=True):
        if block.output is not None:
            assert prints_as_said(block.output, printed, block.rtol), (
                f"{_name(page)}:{block.line} says it prints\n{block.output}\nbut it printed\n{printed}"
            )
    print(
        f"{_name(page)}: {len(runnable)} blocks run, {len(skipped)} skipped"
        + "".join(f"\n  line {b.line}: no-run: {b.no_run}" for b in skipped)
    )
    return len(runnable), len(skipped)


def _page_param(page: Path) -> object:
    slow = page.relative_to(DOCS).as_posix() in SLOW_PAGES if page.is_relative_to(DOCS) else False
    return pytest.param(page, id=_name(page), marks=[pytest.mark.slow] if slow else [])


CODE_PAGES = [p for p in PAGES if any(_runs(p, b) for b in page_blocks(p))]
NO_RUN_BLOCKS = [(p, b) for p in PAGES for b in page_blocks(p) if b.no_run is not None]


@pytest.mark.parametrize("page", [_page_param(p) for p in CODE_PAGES])
def test_page_code_runs(page: Path, tmp_path: Path) -> None:
    """Every python block of the page (and a tutorial's bash blocks) runs in order and prints what the page says."""
    ran, _ = run_page(page, tmp_path)
    assert ran >= 1


@pytest.mark.parametrize(("page", "block"), NO_RUN_BLOCKS, ids=[f"{_name(p)}:{b.line}" for p, b in NO_RUN_BLOCKS])
def test_no_run_block(page: Path, block: Block) -> None:
    """A block the runner skips: a skipped test with its page, line and reason (the reason may not be empty)."""
    assert block.no_run, f"{_name(page)}:{block.line}: `<!-- no-run: -->` needs a reason"
    pytest.skip(f"{_name(page)}:{block.line} not run: {block.no_run}")


def test_the_runner_reads_the_convention(tmp_path: Path) -> None:
    """The conventions on a page of its own: one namespace, a checked output, a skipped block, a float tolerance."""
    page = tmp_path / "page.md"
    page.write_text(
        "```python\nx = 2\n```\n\n```python\nprint(x * 1.5)\n```\n\nIt prints:\n\n```text\n3.0\n```\n\n"
        "<!-- no-run: raises on purpose -->\n```python\nraise SystemExit(1)\n```\n\n"
        "```python\nprint(f'mean {x / 3:.4f} s')\n```\n\n<!-- output: rtol=1e-3 -->\n```text\nmean 0.6667 s\n```\n"
    )
    blocks = page_blocks(page)
    assert [(b.language, b.output, b.no_run) for b in blocks] == [
        ("python", None, None),
        ("python", "3.0\n", None),
        ("python", None, "raises on purpose"),
        ("python", "mean 0.6667 s\n", None),
    ]
    assert blocks[3].rtol == 1e-3 and blocks[2].line == 16
    assert run_page(page, tmp_path) == (3, 1)
    assert prints_as_said("mean 0.6667 s", "mean 0.66671 s", 1e-3) and not prints_as_said("mean 0.6667 s", "mean 0.6767 s", 1e-3)
    assert not prints_as_said("3.0", "3.00") and not prints_as_said("mean 1 s", "mean 1 ms", 0.1)
    page.write_text("```python\nprint(1)\n```\n\n```text\n2\n```\n")
    with pytest.raises(AssertionError, match="says it prints"):
        run_page(page, tmp_path)
    page.write_text("```python\nundefined_name\n```\n")
    with pytest.raises(AssertionError, match="NameError"):
        run_page(page, tmp_path)


@pytest.mark.parametrize("page", [ROOT / "README.md", DOCS / "index.md"], ids=["README", "index"])
def test_front_page_example_prints_its_comment(page: Path, tmp_path: Path) -> None:
    ((block,),) = [[b for b in page_blocks(page) if b.language == "python"]]
    claimed = re.search(r"# the last step's info: (.+)$", block.code, re.M)
    assert claimed, "the example states what it prints"
    assert _execute(_name(page), [block], tmp_path)[0].strip() == claimed.group(1).strip()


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


def test_every_card_shows_a_frame_of_pd_flying_its_id() -> None:
    """Each card links ``<name>.png``, the build renders one per id (``docs/hooks.py``), and a frame strip is what
    ``env.render()`` draws: a PNG of ``len(FRAME_STEPS)`` frames side by side."""
    import io

    from matplotlib.image import imread

    cards, hooks = _script("gen_env_cards"), _script("hooks")
    pictures = hooks.card_pictures()
    for uri, env_id in pictures.items():
        name = env_id.split("/")[1]
        assert uri == f"envs/{name}.png"
        assert f"![MRP PD flying {name}]({name}.png)" in (DOCS / "envs" / f"{name}.md").read_text(), name
    assert len(pictures) == len(list((DOCS / "envs").glob("*-v0.md")))
    png = cards.frame_png("AttitudeGym/OrbitAxisSpin-v0")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    image = imread(io.BytesIO(png))
    assert image.shape[:2] == (cards.FRAME_PX, len(cards.FRAME_STEPS) * cards.FRAME_PX)
    strip = cards.pd_frames("AttitudeGym/OrbitAxisSpin-v0")
    first, last = np.split(strip, len(cards.FRAME_STEPS), axis=1)[:: len(cards.FRAME_STEPS) - 1]
    assert not np.array_equal(first, last), "the strip shows the episode moving"
