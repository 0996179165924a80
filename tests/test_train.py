"""train.py: command line, run folder, seeds, eval-only reproduction, interruption and resume."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

import train
from agents import run_folder as rf
from agents.sb3_agents import make_training_env

ROOT = Path(__file__).resolve().parents[1]
ENV = "AttitudeGym/OrbitAxisSpin-v0"
TINY = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
RUN_FILES = (
    "config.yml",
    "versions.json",
    "model.zip",
    "vecnormalize.pkl",
    "evaluations.npz",
    "best_model.zip",
    "pd_tuning.json",
    "metrics.json",
    "report.md",
    "attitude_error.png",
    "torques.png",
    "chatter.png",
    "learning_curve.png",
)


# ------------------------------------------------------------------------- command line
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("max_torque:0.1", ("max_torque", 0.1)),
        ("orbit_frame:'velocity'", ("orbit_frame", "velocity")),
        ("altitude_range:(400e3, 500e3)", ("altitude_range", [400e3, 500e3])),
        ("disturbance_torque:[0, 0, 1e-4]", ("disturbance_torque", [0, 0, 1e-4])),
        ("gravity_gradient:True", ("gravity_gradient", True)),
        ("fov_deg:None", ("fov_deg", None)),
    ],
)
def test_env_kwarg_values_are_literals(text: str, expected: tuple) -> None:
    assert train.env_kwarg(text) == expected


def test_env_kwargs_flag_builds_a_dict() -> None:
    args = train.parse_args(["--env-kwargs", "max_torque:0.1", "orbit_frame:'velocity'"])
    assert args.env_kwargs_dict == {"max_torque": 0.1, "orbit_frame": "velocity"}
    assert (args.algo, args.env) == ("ppo", ENV)


def test_env_kwargs_never_run_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    marker = tmp_path / "pwned"
    bad = [
        f"x:__import__('os').system('touch {marker}')",
        "orbit_frame:velocity",  # a bare word is a name, not a literal
        "max_torque:1+1",
        "x:{1, 2}",
        "x:b'1'",
        "nokey",
        "1abc:2",
    ]
    for text in bad:
        with pytest.raises(SystemExit) as exc:
            train.parse_args(["--env-kwargs", text])
        assert exc.value.code == 2
        assert "argument --env-kwargs" in capsys.readouterr().err
    assert not marker.exists()


def test_env_kwargs_the_env_rejects_are_argparse_errors(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        train.parse_args(["--env-kwargs", "max_torque:-1.0"])
    assert exc.value.code == 2 and "bad --env-kwargs" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        train.parse_args(["--env-kwargs", "no_such_argument:1"])


@pytest.mark.parametrize(
    "argv",
    [["--eval-episodes", "0"], ["--algo", "dqn"], ["--seed", "-1"], ["--seed", "10000000"], ["--env", "AttitudeGym/Nope-v0"], ["-n", "x"]],
)
def test_bad_flags_are_argparse_errors(argv: list[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        train.parse_args(argv)
    assert exc.value.code == 2


def test_resume_and_eval_only_take_settings_from_the_run(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        train.parse_args(["--resume", str(tmp_path), "--algo", "sac"])
    with pytest.raises(SystemExit):
        train.parse_args(["--eval-only", str(tmp_path), "--env-kwargs", "max_torque:0.1"])
    with pytest.raises(SystemExit):
        train.parse_args(["--eval-only", str(tmp_path / "missing")])


# ------------------------------------------------------------------ seeds and run folder
def test_seed_sets_are_disjoint_and_recorded() -> None:
    seeds = rf.RunSeeds.make(3, n_envs=16, n_callback=8, n_tuning=16, n_held_out=20)
    assert seeds.train == tuple(range(3, 19)) and seeds.held_out == tuple(range(10_000_000, 10_000_020))
    sets = [set(v) for v in seeds.as_dict().values()]
    assert sum(len(s) for s in sets) == len(set().union(*sets))
    assert rf.RunSeeds.from_config(seeds.as_dict()) == seeds
    assert rf.RunSeeds.from_config(seeds.as_dict(), 5).held_out == tuple(range(10_000_000, 10_000_005))
    with pytest.raises(AssertionError, match="overlap"):
        rf.RunSeeds((0, 1), (1,), (2,), (10_000_000,)).check()
    with pytest.raises(AssertionError):
        rf.RunSeeds((0,), (1,), (2,), (5,)).check()


def test_run_folders_are_numbered(tmp_path: Path) -> None:
    assert rf.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_1"
    assert rf.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_2"
    (tmp_path / "ppo" / "OrbitAxisSpin-v0_7").mkdir()
    (tmp_path / "ppo" / "OrbitAxisSpin-v0_x").mkdir()
    assert rf.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_8"
    assert rf.env_short("AttitudeGym/OpNavPoint-v0") == "OpNavPoint-v0"


def test_atomic_save_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "report.md"
    rf.atomic_write_text(target, "old")

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        rf.atomic_save(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]


def test_statistics_file_names() -> None:
    assert rf.vecnormalize_path_for("a/model.zip") == Path("a/vecnormalize.pkl")
    assert rf.vecnormalize_path_for("a/best_model.zip") == Path("a/best_vecnormalize.pkl")
    assert rf.vecnormalize_path_for("a/rl_model_4096_steps.zip") == Path("a/rl_model_vecnormalize_4096_steps.pkl")


# -------------------------------------------------------------------------- end to end
def _load_checkpoint(path: Path) -> PPO:
    model = PPO.load(path, device="cpu")
    venv = make_training_env(ENV, 2, seed=0)
    VecNormalize.load(str(rf.vecnormalize_path_for(path)), venv)
    venv.close()
    return model


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    log = tmp_path_factory.mktemp("logs")
    assert train.main([*TINY, "-f", str(log)]) == 0
    return log / "ppo" / "OrbitAxisSpin-v0_1"


@pytest.mark.slow
def test_tiny_run_writes_the_whole_run_folder(tiny_run: Path) -> None:
    for name in RUN_FILES:
        assert (tiny_run / name).is_file(), name
    assert not [p for p in tiny_run.rglob(".*") if p.is_file()], "temporary files left behind"
    for png in tiny_run.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cfg = yaml.safe_load((tiny_run / "config.yml").read_text())
    assert cfg["n_timesteps"] == 512 and cfg["hyperparams"]["n_envs"] == 2 and cfg["command"].startswith("python train.py -n 512")
    seeds = rf.RunSeeds.from_config(cfg["seeds"])  # asserts disjointness
    assert seeds.train == (0, 1) and seeds.held_out == (10_000_000, 10_000_001)
    assert set(json.loads((tiny_run / "versions.json").read_text())) >= {"python", "numpy", "gymnasium", "stable-baselines3", "torch"}
    metrics = json.loads((tiny_run / "metrics.json").read_text())
    for who in ("agent", "pd"):
        assert set(metrics[who]["per_seed"]) == set(train.reporting.METRIC_LABELS)
        assert all(len(v) == 2 for v in metrics[who]["per_seed"].values())
    assert metrics["seeds"] == [10_000_000, 10_000_001]
    report = (tiny_run / "report.md").read_text()
    assert "| final attitude error [deg] |" in report and "## Verdict" in report and "10000000" in report
    # the default agent kind: a residual on the PD law, with the settings and the PD gains it was trained on recorded
    assert cfg["kind"] == "residual" and cfg["residual"] == {"scale": 1.0, "gate_angle_deg": 1.0, "gate_rate": 0.002, "gate_floor": 0.0}
    assert report.startswith("# residual PPO vs MRP PD") and "## Quality targets" in report
    assert set(metrics["targets"]) == {"return", "steady_state_rms_error_deg", "effort_ratio", "chatter"}
    assert len(metrics["agent"]["chatter_per_axis"]) == 2 and len(metrics["agent"]["chatter_per_axis"][0]) == 3
    with np.load(tiny_run / "evaluations.npz") as ev:
        assert list(ev["timesteps"]) == [256, 512] and ev["results"].shape == (2, 2)
    assert PPO.load(tiny_run / "model.zip", device="cpu").num_timesteps == 512
    ckpt = rf.latest_checkpoint(tiny_run)
    assert ckpt is not None and ckpt[1] == 512
    _load_checkpoint(ckpt[0])


@pytest.mark.slow
def test_pure_kind_trains_the_network_as_the_whole_controller(tmp_path: Path) -> None:
    assert train.main([*TINY, "--kind", "pure", "-f", str(tmp_path)]) == 0
    run = tmp_path / "ppo" / "OrbitAxisSpin-v0_1"
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["kind"] == "pure" and "residual" not in cfg
    assert (run / "report.md").read_text().startswith("# PPO vs MRP PD")


def test_bad_residual_settings_in_the_yaml_are_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text("residual: {scale: 1.0, gain: 3}\n")
    with pytest.raises(SystemExit, match=r"bad residual settings in .*bad.yml: unknown residual settings \['gain'\]"):
        train.main([*TINY, "--hyperparams", str(bad), "-f", str(tmp_path)])
    assert not (tmp_path / "ppo").exists()


def _same_numbers(a: Path, b: Path) -> None:
    ma, mb = json.loads(a.read_text()), json.loads(b.read_text())
    for key in ("agent", "pd", "verdict", "seeds", "pd_eval_callback_return"):
        assert ma[key] == mb[key], key


@pytest.mark.slow
def test_eval_only_reproduces_the_metrics(tiny_run: Path, tmp_path: Path) -> None:
    assert train.main(["--eval-only", str(tiny_run), "-f", str(tmp_path)]) == 0
    _same_numbers(tiny_run / "metrics.json", tmp_path / "eval" / "ppo" / "OrbitAxisSpin-v0_1" / "metrics.json")
    # a model .zip in the run folder, and a pretrained-style folder with model, statistics and config only
    pretrained = tmp_path / "pretrained" / "ppo_OrbitAxisSpin-v0"
    pretrained.mkdir(parents=True)
    for name in ("model.zip", "vecnormalize.pkl", "config.yml"):
        shutil.copy(tiny_run / name, pretrained / name)
    for i, target in enumerate((tiny_run / "model.zip", pretrained), start=2):
        assert train.main(["--eval-only", str(target), "-f", str(tmp_path)]) == 0
        _same_numbers(tiny_run / "metrics.json", tmp_path / "eval" / "ppo" / f"OrbitAxisSpin-v0_{i}" / "metrics.json")
    assert list(tiny_run.parent.iterdir()) == [tiny_run]  # nothing written beside the source run


def _start(tmp_path: Path, total: int) -> tuple[subprocess.Popen, Path]:
    fast = tmp_path / "fast.yml"
    fast.write_text("n_steps: 64\nbatch_size: 128\nn_epochs: 2\n")
    cmd = [sys.executable, "train.py", "-n", str(total), "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "1024",
           "--save-freq", "1024", "--pd-tuning", "rule", "--no-progress", "-f", str(tmp_path), "--hyperparams", str(fast)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    return proc, tmp_path / "ppo" / "OrbitAxisSpin-v0_1"


def _wait_for_checkpoint(proc: subprocess.Popen, run_dir: Path, steps: int, timeout: float = 240.0) -> None:
    last, t0 = run_dir / "checkpoints" / "last.json", time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < timeout:
        if last.is_file() and json.loads(last.read_text())["steps"] >= steps:
            return
        time.sleep(0.02)
    raise AssertionError(
        f"no checkpoint at {steps} steps (exit code {proc.poll()}):\n{proc.communicate()[0] if proc.poll() is not None else ''}"
    )


@pytest.mark.slow
def test_sigterm_saves_a_checkpoint_and_resume_reaches_the_total(tmp_path: Path) -> None:
    proc, run_dir = _start(tmp_path, 4096)
    _wait_for_checkpoint(proc, run_dir, 1024)
    proc.send_signal(signal.SIGTERM)
    out = proc.communicate(timeout=120)[0]
    assert proc.returncode == 143, out
    assert f"python train.py --resume {run_dir}" in out
    note = (run_dir / "INTERRUPTED.txt").read_text()
    assert "SIGTERM at step" in note and "--resume" in note
    ckpt = rf.latest_checkpoint(run_dir)
    assert ckpt is not None and 1024 <= ckpt[1] < 4096
    assert _load_checkpoint(ckpt[0]).num_timesteps == ckpt[1]
    assert PPO.load(run_dir / "model.zip", device="cpu").num_timesteps == ckpt[1]

    resume = [sys.executable, "train.py", "--resume", str(run_dir), "--no-progress"]
    done = subprocess.run(resume, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert PPO.load(run_dir / "model.zip", device="cpu").num_timesteps == 4096
    assert not (run_dir / "INTERRUPTED.txt").exists() and "SIGTERM" in (run_dir / "interruptions.log").read_text()
    with np.load(run_dir / "evaluations.npz") as ev:
        steps = list(ev["timesteps"])
    assert steps == sorted(set(steps)) and steps[-1] == 4096 and all(s % 1024 == 0 for s in steps)
    segments = json.loads((run_dir / "training.json").read_text())["segments"]
    assert [s["status"] for s in segments] == ["interrupted by SIGTERM", "completed"]
    assert segments[1]["start_steps"] == ckpt[1] and segments[1]["end_steps"] == 4096
    for name in RUN_FILES:
        assert (run_dir / name).is_file(), name


@pytest.mark.slow
def test_a_killed_run_leaves_a_loadable_checkpoint(tmp_path: Path) -> None:
    proc, run_dir = _start(tmp_path, 1_000_000)
    _wait_for_checkpoint(proc, run_dir, 2048)
    proc.kill()  # SIGKILL: no handler runs
    proc.communicate(timeout=60)
    ckpt = rf.latest_checkpoint(run_dir)
    assert ckpt is not None and ckpt[1] >= 2048
    for path in (run_dir / "checkpoints").glob("rl_model_*_steps.zip"):  # every visible checkpoint is complete
        _load_checkpoint(path)
