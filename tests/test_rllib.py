"""The RLlib backend of train.py: a run on one remote env runner, its run folder and report, eval-only, SIGTERM and resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

from attitude_gym import train
from attitude_gym.agents.runs import rllib as rb

ROOT = Path(__file__).resolve().parents[1]
ENV = "AttitudeGym/OrbitAxisSpin-v0"
# 4 sub-envs x 64 steps = 256 env steps per iteration; -n 512 is two iterations
FAST = "n_steps: 64\nbatch_size: 128\nn_epochs: 2\n"
TINY = ["--n-envs", "4", "--eval-episodes", "3", "--eval-freq", "256", "--save-freq", "256", "--pd-tuning", "rule", "--no-progress"]


def _fast(tmp_path: Path) -> Path:
    file = tmp_path / "fast.yml"
    file.write_text(FAST)
    return file


# ------------------------------------------------------------------------- without Ray
def test_rllib_backend_without_ray_says_how_to_install(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(SystemExit, match=r"pip install -e '\.\[rllib\]'"):
        train.main(["--backend", "rllib", "-n", "512", "-f", str(tmp_path)])
    assert not (tmp_path / "ppo").exists()


def test_the_sb3_path_does_not_import_ray() -> None:
    code = "import sys; from attitude_gym import train; train.parse_args(['-n', '512']); print('ray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr


def test_rllib_flags_are_refused_on_the_sb3_backend(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        train.parse_args(["--env-runners", "2", "-f", str(tmp_path)])
    assert exc.value.code == 2 and "--backend rllib" in capsys.readouterr().err


def test_rllib_needs_envs_divisible_by_runners_and_ppo(tmp_path: Path) -> None:
    pytest.importorskip("ray.rllib")
    with pytest.raises(SystemExit, match="multiple of --env-runners"):
        train.main(["--backend", "rllib", "--env-runners", "3", "--n-envs", "4", "-n", "512", "-f", str(tmp_path)])
    with pytest.raises(SystemExit, match="PPO only"):
        train.main(["--backend", "rllib", "--algo", "sac", "-n", "512", "-f", str(tmp_path)])
    assert not (tmp_path / "ppo").exists() and not (tmp_path / "sac").exists()  # refused before the run folder exists


# ------------------------------------------------------------------------- the runner env (no Ray needed)
def test_runner_env_gives_each_runner_its_block_of_training_seeds() -> None:
    ctx = {"env_id": ENV, "env_kwargs": {}, "train_seeds": list(range(10, 18)), "residual": None, "pd_gains": None, "num_envs": 4}
    reference = gym.make_vec(ENV, num_envs=8, vectorization_mode="vector_entry_point")
    want, _ = reference.reset(seed=list(range(10, 18)))
    for worker, rows in ((1, slice(0, 4)), (2, slice(4, 8))):
        env = rb.make_runner_env(_Ctx(ctx, worker))
        obs, info = env.reset(seed=12345)  # RLlib's seed is replaced by the run's
        np.testing.assert_array_equal(obs, want[rows])
        assert info == {}
        _, _, _, _, info = env.step(np.zeros((4, 3), np.float32))
        assert info == {}
        env.close()
    reference.close()


def test_runner_env_residual_applies_pd_in_the_runner() -> None:
    from attitude_gym.agents.control.mrp_feedback import MRPFeedback

    ctx = {"env_id": ENV, "env_kwargs": {}, "train_seeds": [0, 1], "residual": {"gate_angle_deg": None}, "pd_gains": None, "num_envs": 2}
    probe = gym.make(ENV)
    pd = MRPFeedback.from_env(probe)
    probe.close()
    ctx["pd_gains"] = {"K": pd.K, "P": pd.P}
    env = rb.make_runner_env(_Ctx(ctx, 1))
    plain = gym.make_vec(ENV, num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = env.reset()
    plain_obs, _ = plain.reset(seed=[0, 1])
    for _ in range(5):  # a zero residual is the PD law
        obs, reward, *_ = env.step(np.zeros((2, 3), np.float32))
        plain_obs, plain_reward, *_ = plain.step(pd.predict(plain_obs)[0])
        np.testing.assert_array_equal(obs, plain_obs)
        np.testing.assert_array_equal(reward, plain_reward)
    env.close()
    plain.close()


class _Ctx(dict):
    """RLlib's EnvContext: a dict with a worker index."""

    def __init__(self, d: dict, worker_index: int) -> None:
        super().__init__(d)
        self.worker_index = worker_index


def test_checkpoint_listing_ignores_unfinished_saves(tmp_path: Path) -> None:
    ckpt = tmp_path / "checkpoints"
    dirs = (("rllib_256_steps", True), ("rllib_512_steps", True), (".rllib_768_steps.99.tmp", True), ("rllib_1024_steps", False))
    for name, complete in dirs:
        (ckpt / name).mkdir(parents=True)
        if complete:
            (ckpt / name / "attitude_gym_progress.json").write_text('{"steps": 0, "iteration": 0}')
    assert [p.name for p, _ in rb.complete_checkpoints(tmp_path)] == ["rllib_512_steps", "rllib_256_steps"]


# ------------------------------------------------------------------------- training with one remote env runner
@pytest.mark.slow
def test_rllib_run_writes_the_run_folder_and_eval_only_reproduces_it(tmp_path: Path) -> None:
    pytest.importorskip("ray.rllib")
    argv = ["--backend", "rllib", "--env-runners", "1", "-n", "512", "--hyperparams", str(_fast(tmp_path)), "-f", str(tmp_path), *TINY]
    assert train.main(argv) == 0
    run = tmp_path / "ppo" / "OrbitAxisSpin-v0_1"
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["backend"] == "rllib" and cfg["env_runners"] == 1 and cfg["kind"] == "residual"
    assert cfg["seeds"]["train"] == [0, 1, 2, 3] and cfg["seeds"]["held_out"] == [10_000_000, 10_000_001, 10_000_002]
    assert (run / "model").is_symlink() and os.readlink(run / "model") == "checkpoints/rllib_512_steps"
    assert [s for _, s in rb.complete_checkpoints(run)] == [512, 256]
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["seeds"] == cfg["seeds"]["held_out"] and metrics["num_timesteps"] == 512
    for name in ("agent", "pd"):
        assert len(metrics[name]["per_seed"]["return"]) == 3 and np.isfinite(metrics[name]["summary"]["return"]["mean"])
    report = (run / "report.md").read_text()
    assert "residual PPO vs MRP PD" in report and "| return |" in report and "agent (mean ± std)" in report and "PD (mean ± std)" in report
    with np.load(run / "evaluations.npz") as ev:
        assert list(ev["timesteps"]) == [256, 512] and ev["results"].shape == (2, cfg["eval_callback_episodes"])
        assert (ev["ep_lengths"] == 300).all()  # OrbitAxisSpin's time limit
    segments = json.loads((run / "training.json").read_text())["segments"]
    assert [(s["start_steps"], s["end_steps"], s["status"]) for s in segments] == [(0, 512, "completed")]
    for name in ("pd_tuning.json", "attitude_error.png", "torques.png", "chatter.png", "learning_curve.png"):
        assert (run / name).is_file(), name

    # eval-only on the run folder and on a checkpoint in it: the same agent numbers on the same seeds, bit for bit
    assert train.main(["--eval-only", str(run), "-f", str(tmp_path)]) == 0
    again = json.loads((tmp_path / "eval" / "ppo" / "OrbitAxisSpin-v0_1" / "metrics.json").read_text())
    assert again["agent"]["per_seed"] == metrics["agent"]["per_seed"] and again["pd"]["per_seed"] == metrics["pd"]["per_seed"]
    assert train.main(["--eval-only", str(run / "checkpoints" / "rllib_256_steps"), "-f", str(tmp_path), "--eval-episodes", "2"]) == 0
    early = json.loads((tmp_path / "eval" / "ppo" / "OrbitAxisSpin-v0_2" / "metrics.json").read_text())
    assert early["num_timesteps"] == 256 and len(early["agent"]["per_seed"]["return"]) == 2


@pytest.mark.slow
def test_rllib_sigterm_keeps_a_complete_checkpoint_and_resume_finishes(tmp_path: Path) -> None:
    pytest.importorskip("ray.rllib")
    cmd = [sys.executable, "train.py", "--backend", "rllib", "--kind", "pure", "-n", "4096", "--hyperparams", str(_fast(tmp_path)),
           "-f", str(tmp_path), *TINY]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    run = tmp_path / "ppo" / "OrbitAxisSpin-v0_1"
    t0 = time.monotonic()
    while proc.poll() is None and not rb.complete_checkpoints(run) and time.monotonic() - t0 < 240:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()[0]
    proc.send_signal(signal.SIGTERM)
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 143, out
    kept = rb.complete_checkpoints(run)
    assert kept and 256 <= kept[0][1] < 4096
    assert os.readlink(run / "model") == f"checkpoints/{kept[0][0].name}"
    note = (run / "INTERRUPTED.txt").read_text()
    assert "SIGTERM" in note and f"kept: step {kept[0][1]}" in note and f"--resume {run}" in note
    assert not list((run / "checkpoints").glob(".*.tmp"))  # no half-written checkpoint was left behind, or it was not listed

    resume = [sys.executable, "train.py", "--resume", str(run), "--verbose"]
    done = subprocess.run(resume, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"from step {kept[0][1]} of 4096" in done.stdout
    # RLlib's own step count (its learning-rate schedule) continues from the checkpoint too
    assert f"{kept[0][1] + 256} env steps (RLlib lifetime count {kept[0][1] + 256})" in done.stdout
    assert os.readlink(run / "model") == "checkpoints/rllib_4096_steps"
    segments = json.loads((run / "training.json").read_text())["segments"]
    assert [s["status"] for s in segments] == ["interrupted by SIGTERM", "completed"]
    assert segments[1]["start_steps"] == kept[0][1] and segments[1]["end_steps"] == 4096
    assert json.loads((run / "metrics.json").read_text())["num_timesteps"] == 4096
    assert not (run / "INTERRUPTED.txt").exists()
