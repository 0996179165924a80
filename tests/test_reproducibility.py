"""What ``docs/guide/reproducibility.md`` claims exactly: the same command on one machine trains the same bits.

The other exact claims of that page have their tests where their code lives (the page names each); the claims across
CPUs are measured, not exact, and the page gives the measurement.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

from attitude_gym import train

#: a run of a few hundred steps: the whole pipeline (tuning, training, evaluation) at a size for CI
TINY = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--baseline-tuning", "rule", "--no-progress"]


@pytest.mark.slow
def test_the_same_command_on_one_machine_trains_the_same_bits(tmp_path: Path) -> None:
    """Two runs of one command: every figure of ``metrics.json`` and every weight of the model are equal bit for bit."""
    runs = []
    for name in ("first", "second"):
        assert train.main([*TINY, "-f", str(tmp_path / name)]) == 0
        runs.append(tmp_path / name / "ppo" / "OrbitAxisSpin-v0_1")
    first, second = (json.loads((run / "metrics.json").read_text()) for run in runs)
    assert first.pop("model") != second.pop("model")  # the model's path, the one entry that names the folder
    assert first == second
    weights = []
    for run in runs:
        with zipfile.ZipFile(run / "model.zip") as archive:
            weights.append(archive.read("policy.pth"))
    assert weights[0] == weights[1]
