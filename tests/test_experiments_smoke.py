"""Every script under experiments/ and tests/data/ runs end to end at tiny sizes, so none can rot unnoticed.

Each runs as its command line does (a subprocess from the repository root), with the size flags turned down
and its outputs sent to ``tmp_path``; a script that needs a minute even at its smallest is marked slow.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = sorted(p.relative_to(ROOT).as_posix() for d in ("experiments", "tests/data") for p in (ROOT / d).glob("*.py"))
ORBIT_RUN = "pretrained/residual_ppo_OrbitAxisSpin-v0"


def _run(*args: str, timeout: float = 600) -> str:
    """Run ``python args`` from the repository root; its stdout (the test fails with the stderr on a non-zero status)."""
    proc = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False)
    assert proc.returncode == 0, f"{args}: exit {proc.returncode}\n{proc.stderr[-3000:]}"
    return proc.stdout


#: script -> its smoke test below (a new script without one fails test_every_script_has_a_smoke_test)
COVERED = {
    "experiments/ablation.py": "test_ablation",
    "experiments/chatter_bound.py": "test_chatter_bound",
    "experiments/classical.py": "test_classical",
    "experiments/failure_levels.py": "test_failure_levels",
    "experiments/generalization.py": "test_generalization",
    "experiments/learned_methods.py": "test_learned_methods",
    "experiments/robustness.py": "test_robustness",
    "experiments/search.py": "test_search",
    "experiments/wheel_baselines.py": "test_wheel_baselines",
    "experiments/wheel_sizing.py": "test_wheel_sizing",
    "tests/data/record_reference_trajectories.py": "test_record_reference_trajectories",
}


def test_every_script_has_a_smoke_test() -> None:
    assert sorted(COVERED) == SCRIPTS, "add a smoke test for the new script (and a COVERED entry)"
    assert all(name in globals() for name in COVERED.values())


@pytest.mark.slow
def test_chatter_bound(tmp_path: Path) -> None:
    """The quick run: both families at w_du 0 and 5 on OrbitAxisSpin, the floor line, per-seed records for 2 seeds."""
    out = _run("experiments/chatter_bound.py", "--quick", "--out", str(tmp_path))
    assert "Bang-bang floor 3 / (T - 1) = 1.003 % (T = 300)" in out
    doc = json.loads((tmp_path / "results.json").read_text())
    laws = doc["ids"]["AttitudeGym/OrbitAxisSpin-v0"]["laws"]
    assert sorted(laws) == ["pd@0", "pd@5", "steering@0", "steering@5"]
    assert all(len(v["return"]) == 2 and len(v["chatter_episode"]) == 2 for v in laws.values())
    assert (tmp_path / "summary.md").read_text().count("| steering |") == 2


def test_wheel_sizing() -> None:
    out = _run("experiments/wheel_sizing.py", "--seeds", "1", "--steps", "5")
    lines = out.strip().splitlines()
    assert len(lines) == 4 and "wheels:" in lines[1] and "steps_at_speed_limit" in lines[1] and "torque:" in lines[0]


def test_record_reference_trajectories(tmp_path: Path) -> None:
    """The recorder's first steps are the committed reference's (same seeds and actions, the state to 1e-12)."""
    out = tmp_path / "ref.npz"
    _run("tests/data/record_reference_trajectories.py", "--out", str(out), "--steps", "20")
    with np.load(out) as got, np.load(ROOT / "tests" / "data" / "reference_trajectories.npz") as ref:
        assert set(got.files) == set(ref.files)
        for case in ("spin_default", "opnav_default"):
            n = len(got[f"{case}/reward"])
            assert n == 20
            for key in ("sigma_BN", "omega_BN_B", "reward", "guidance"):
                np.testing.assert_allclose(got[f"{case}/{key}"], ref[f"{case}/{key}"][:n], rtol=0, atol=1e-12, err_msg=f"{case}/{key}")


def test_learned_methods(tmp_path: Path) -> None:
    """A folder against itself: every difference 0, every verdict a tie; --copy keeps its records."""
    run = "pretrained/robust_delay1_residual_ppo_OrbitAxisSpin-v0"
    out = _run("experiments/learned_methods.py", run, run, "--copy", str(tmp_path / "kept"))
    lines = out.strip().splitlines()
    assert len(lines) == 2 + 7 and all(line.endswith("| tie |") and "+0 (0)" in line for line in lines[2:]), out
    assert json.loads((tmp_path / "kept" / "metrics.json").read_text())["seeds"] == list(range(10_000_000, 10_000_020))


@pytest.mark.slow
def test_failure_levels(tmp_path: Path) -> None:
    """Every level of the wheel-failure family on both wheel ids, 2 seeds: a cell per level and law, and the bound."""
    out = _run("experiments/failure_levels.py", "--seeds", "2", "--out", str(tmp_path))
    assert "wrote" in out
    doc = json.loads((tmp_path / "results.json").read_text())
    table = (tmp_path / "table.md").read_text()
    assert doc["cells"] and all(level in table for level in ("moderate", "early", "loaded", "settled")), table


@pytest.mark.slow
def test_classical() -> None:
    out = _run(
        "experiments/classical.py", "--env", "AttitudeGym/OrbitAxisSpin-v0", "--n-envs", "1", "--eval-episodes", "2", "--tuning-seeds", "1"
    )
    assert "| metric |" in out and "- PD, grid gains: K = " in out and "- steering, grid gains: K1 = " in out


@pytest.mark.slow
def test_generalization() -> None:
    out = _run("experiments/generalization.py", ORBIT_RUN, "--seeds", "2")
    targets = json.loads(out.strip().splitlines()[-1])["as trained"]
    assert set(targets) == {"return", "steady_state_rms_error_deg", "effort_ratio", "chatter"}
    assert all(np.isfinite(v["value"]) for v in targets.values())


@pytest.mark.slow
def test_search(tmp_path: Path) -> None:
    committed = (ROOT / "experiments" / "search" / "table.md").read_text()
    _run("experiments/search.py", "--fresh", "1", "--held-out", "1", "--out", str(tmp_path))
    table = (tmp_path / "table.md").read_text().splitlines()
    assert len(table) == 4 + 4 and table[2].startswith("| controller | success, 1 held-out seeds")
    assert (ROOT / "experiments" / "search" / "table.md").read_text() == committed  # --out, not the committed table


@pytest.mark.slow
def test_robustness(tmp_path: Path) -> None:
    only = tmp_path / "pretrained"
    only.mkdir()
    (only / "residual_ppo_OrbitAxisSpin-v0").symlink_to(ROOT / ORBIT_RUN)
    out_dir = tmp_path / "out"
    _run(
        "experiments/robustness.py",
        *("--quick", "--fair", "--env", "AttitudeGym/OrbitAxisSpin-v0", "--out", str(out_dir), "--pretrained", str(only)),
    )
    summary = (out_dir / "summary.md").read_text()
    assert summary.count("|") > 10
    assert "## Multiplicity" in summary and "- return against every law: " in summary and "McNemar's exact test" in summary
    paired = json.loads((out_dir / "results.json").read_text())["agents"]["residual_ppo_OrbitAxisSpin-v0"]["rows"]["nominal"]["paired"]
    assert set(paired["pd"]["success"]["mcnemar"]) == {"a_only", "b_only", "p_value"}  # success verdicts carry McNemar's test
    # --fair: the laws tuned on the nominal env (for a nominal run: its own gains) and the agent on its row-retuned base
    assert list(paired) == ["pd", "steering", "pd_nominal", "steering_nominal", "base", "agent_row_base"]
    assert "agent - agent@row base" in (out_dir / "table.md").read_text()
    assert "- `residual_ppo_OrbitAxisSpin-v0` on nominal, best law " in summary  # the targets against the row's best law


@pytest.mark.slow
def test_wheel_baselines() -> None:
    out = _run("experiments/wheel_baselines.py", "AttitudeGym/OrbitAxisSpinWheels-v0", "--seeds", "1")
    start = out.index("\n{") + 1
    doc = json.loads(out[start:])["AttitudeGym/OrbitAxisSpinWheels-v0"]
    assert set(doc) >= {"pd", "steering", "bases"} and "pd Ki=0.01" in doc["bases"] and isinstance(doc["pd"]["edges"], list)


@pytest.mark.slow
def test_ablation(tmp_path: Path) -> None:
    """One row, one seed block, a 256-step run with rule gains, one held-out episode."""
    flags = ["--n-envs", "1", "--eval-episodes", "1", "--baseline-tuning", "rule", "--eval-freq", "256", "--save-freq", "256"]
    out = _run(
        "experiments/ablation.py",
        "--rows",
        "residual",
        "--seeds",
        "0",
        "-n",
        "256",
        "-j",
        "1",
        "--out",
        str(tmp_path),
        "--train-flags",
        *flags,
    )
    assert "| `residual` |" in out
    table = tmp_path / "OrbitAxisSpin-v0" / "table.md"
    assert table.is_file() and json.loads(table.with_suffix(".json").read_text())["residual"]["n"] == 1
    assert not list(tmp_path.rglob("model.zip"))  # models are deleted unless --keep-models
