"""The committed pretrained policies: small enough, and `train.py --eval-only` reproduces their published numbers."""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from attitude_gym import train
from attitude_gym.agents.evaluation import METRICS
from attitude_gym.envs import uncertainty_levels

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = sorted(p for p in (ROOT / "pretrained").glob("*") if p.is_dir())
REQUIRED = ("model.zip", "config.yml", "metrics.json", "report.md", "COMMAND.txt")
#: the env ids the quality targets of the learned-controller issue are set for (against PD); the
#: search env is judged by its success rate instead (a search's return is mostly the time to find)
TARGET_ENVS = ("AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0")
SEARCH_SUCCESS = 0.9
ALL_FOUR = {"return", "steady_state_rms_error_deg", "effort_ratio", "chatter"}
#: the wheel ids' folders and the targets against PD their README section says they meet (the others it reports missed)
WHEEL_TARGETS_MET = {"AttitudeGym/OrbitAxisSpinWheels-v0": ALL_FOUR, "AttitudeGym/OpNavPointWheels-v0": ALL_FOUR}
#: the robust wheel folders on their randomised distribution (a wheel lost in half the episodes): the README reports
#: the return and the steady-state error missed (a tie with PD; the failed episodes' error dominates the mean)
ROBUST_WHEEL_TARGETS_MET = {
    "AttitudeGym/OrbitAxisSpinWheels-v0": {"return", "effort_ratio", "chatter"},  # the do-no-harm residual: steering
    "AttitudeGym/OpNavPointWheels-v0": {"effort_ratio", "chatter"},
}


#: the domain-randomised policies (issue 19 part 3): ``python train.py --env <id> --robust`` (and, for a known
#: latency, ``--env-kwargs control_delay:1 observe_action:True``)
ROBUST = [p for p in PRETRAINED if p.name.startswith("robust_")]
#: the robust folders trained for a latency (1 s, or 0-2 s drawn per episode) and the targets against PD they meet on it
LATENCY_TARGETS_MET = {
    "robust_delay1_residual_ppo_OrbitAxisSpin-v0": ALL_FOUR,  # the do-no-harm residual: its model is its base, steering
    "robust_delay1_residual_ppo_OpNavPoint-v0": {"return", "effort_ratio", "chatter"},
    "robust_delay1_residual_ppo_OrbitAxisSpinWheels-v0": {"return", "effort_ratio", "chatter"},  # do-no-harm: steering
    # one policy for a delay of 0, 1 or 2 periods drawn per episode (control_delay_max), on its own random-delay distribution
    "robust_delay0to2_residual_ppo_OrbitAxisSpin-v0": {"effort_ratio", "chatter"},
    "robust_delay1_residual_ppo_OpNavPointWheels-v0": {"effort_ratio", "chatter"},
}


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


def _config(folder: Path) -> dict:
    return yaml.safe_load((folder / "config.yml").read_text())


def test_a_robust_policy_per_pointing_id():
    plain = {_config(p)["env_id"] for p in ROBUST if not _config(p)["env_kwargs"].get("control_delay")}
    assert plain == {*TARGET_ENVS, *WHEEL_TARGETS_MET}


@pytest.mark.parametrize("folder", ROBUST, ids=lambda p: p.name)
def test_robust_folders_are_the_robust_default_job(folder):
    config, metrics = _config(folder), _metrics(folder)
    expected = uncertainty_levels.robust_env_kwargs(config["env_id"], config["env_kwargs"])
    assert {k: config["env_kwargs"].get(k) for k in expected} == expected
    assert metrics["env_kwargs"] == config["env_kwargs"]  # the held-out comparison ran on the randomised distribution
    command = (folder / "COMMAND.txt").read_text().split()
    assert command[:4] == ["python", "train.py", "--env", config["env_id"]] and "--robust" in command
    assert config["n_timesteps"] == 1_000_000 and config["kind"] == "residual"
    assert not (folder / "checkpoints").exists()


def test_a_pretrained_policy_per_env():
    envs_covered = {_metrics(p)["env_id"] for p in PRETRAINED}
    assert {*TARGET_ENVS, "AttitudeGym/OpNavSearch-v0", *WHEEL_TARGETS_MET} <= envs_covered


@pytest.mark.parametrize("folder", PRETRAINED, ids=lambda p: p.name)
def test_pretrained_folder_is_complete_and_small(folder):
    for name in REQUIRED:
        assert (folder / name).is_file(), f"{folder.name} lacks {name}"
    assert (folder / "model.zip").stat().st_size <= 2 * 1024 * 1024


@pytest.mark.parametrize("folder", PRETRAINED, ids=lambda p: p.name)
def test_committed_policies_meet_the_quality_targets(folder):
    """What the README claims for each committed policy, from the numbers it was published with (the test below re-runs them)."""
    metrics = _metrics(folder)
    assert metrics["seeds"] == list(range(10_000_000, 10_000_020))
    if folder.name in LATENCY_TARGETS_MET:  # trained for a 1 s latency: the targets the README claims
        met = {k for k, v in metrics["targets"].items() if v["met"]}
        assert met == LATENCY_TARGETS_MET[folder.name], f"{folder.name} meets {met}"
    elif metrics["env_id"] in TARGET_ENVS:
        missed = {k for k, v in metrics["targets"].items() if not v["met"]}
        assert not missed, f"{folder.name} misses {missed}"
    elif metrics["env_id"] in WHEEL_TARGETS_MET:  # the default job of a wheel id: on wheels, and the targets the README claims
        config = yaml.safe_load((folder / "config.yml").read_text())
        assert config["env_kwargs"]["actuator"] == "wheels" and metrics["env_kwargs"]["actuator"] == "wheels"
        assert config["n_timesteps"] == 1_000_000 and config["kind"] == "residual"
        met = {k for k, v in metrics["targets"].items() if v["met"]}
        claims = ROBUST_WHEEL_TARGETS_MET if folder in ROBUST else WHEEL_TARGETS_MET
        assert met == claims[metrics["env_id"]], f"{folder.name} meets {met}"
        assert not (folder / "checkpoints").exists()
    else:  # the search: it finds and holds the planet
        assert metrics["agent"]["summary"]["success"]["mean"] >= SEARCH_SUCCESS


@pytest.mark.parametrize("folder", PRETRAINED, ids=lambda p: p.name)
def test_targets_judged_again_from_the_committed_metrics_are_the_published_ones(folder):
    """The rebuilt comparison (per-seed metrics only) gives the stored targets against every law, so the best-law table
    of ``docs/results/policies.md``, judged the same way, is what the run itself would have written."""
    from attitude_gym.agents.runs.comparison import best_law, comparison_from_document, targets

    metrics = _metrics(folder)
    cmp = comparison_from_document(metrics)
    laws = [n for n in cmp.metrics if n != "agent"]
    assert laws[:2] == ["pd", "steering"]
    for law in laws:
        assert targets(cmp, "agent", law) == metrics["targets" if law == "pd" else f"targets_vs_{law}"], law
    best = best_law(cmp)
    assert all(np.mean(metrics[best]["per_seed"]["return"]) >= np.mean(metrics[law]["per_seed"]["return"]) for law in laws)


@pytest.mark.slow
@pytest.mark.parametrize("folder", PRETRAINED, ids=lambda p: p.name)
def test_eval_only_reproduces_the_published_metrics(folder, tmp_path):
    assert train.main(["--eval-only", str(folder), "-f", str(tmp_path), "--no-progress"]) == 0
    new = json.loads(next((tmp_path / "eval").rglob("metrics.json")).read_text())
    ref = json.loads((folder / "metrics.json").read_text())
    assert new["seeds"] == ref["seeds"]
    # The metrics were written by these kernels on this project's machine; another CPU or BLAS may
    # round differently in the float32 network, which 300 closed-loop steps amplify (measured up to
    # 4e-7 relative when the kernels changed from numpy to numba): hence the tolerance.
    for who in ("agent", "pd"):
        for metric in METRICS:
            np.testing.assert_allclose(
                new[who]["per_seed"][metric], ref[who]["per_seed"][metric], rtol=1e-6, atol=1e-8, err_msg=f"{who} {metric}"
            )
    # the published targets hold, and the new keys judge against the best law the docs' table names for the folder
    for key in (k for k in ref if k.startswith("targets")):
        assert {t: v["met"] for t, v in new[key].items()} == {t: v["met"] for t, v in ref[key].items()}, key
    assert "best_law" in new and set(new["targets_vs_best_law"]) == ALL_FOUR
