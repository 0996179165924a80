"""``attitude-gym-train --help`` answers without the training stack: argparse runs before torch or SB3 is imported.

The console script is ``attitude_gym.train:main``; torch and SB3 take seconds to import, so a ``--help`` (or a bad
flag) that imported them first would keep the user waiting for a usage line.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "stable_baselines3", "ray")


@pytest.mark.parametrize("argv", [["--help"], ["--algo", "nope"]], ids=["help", "bad-flag"])
def test_the_cli_answers_without_importing_torch_or_sb3(argv: list[str]) -> None:
    code = (
        "import sys\n"
        "from attitude_gym.train import main\n"
        "try:\n"
        f"    main({argv!r})\n"
        "except SystemExit as stop:\n"
        "    print('exit', stop.code)\n"
        f"print('heavy', sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "heavy []" in done.stdout, f"{argv} imported the training stack: {done.stdout.splitlines()[-1]}"
    if argv == ["--help"]:
        assert "exit 0" in done.stdout and "--eval-only" in done.stdout
    else:
        assert "exit 2" in done.stdout and "--algo" in done.stderr
