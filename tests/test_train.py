"""train.py: command line, run folder, seeds, eval-only reproduction, interruption and resume."""

from __future__ import annotations

import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from attitude_gym import train
from attitude_gym.agents.evaluation import GNC_METRICS
from attitude_gym.agents.runs import backend as bk
from attitude_gym.agents.runs import cli, config, files, lock, sb3_callbacks
from attitude_gym.agents.runs import sb3_backend as sb3
from attitude_gym.agents.runs.comparison import METRIC_LABELS
from attitude_gym.agents.runs.sb3_backend import make_training_env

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
    "steering_tuning.json",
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
    assert cli.env_kwarg(text) == expected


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
    with pytest.raises(SystemExit) as exc:
        train.parse_args(["--env-kwargs", "no_such_argument:1"])
    assert exc.value.code == 2 and "unexpected keyword argument 'no_such_argument'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--eval-episodes", "0"], "--eval-episodes: expected a positive integer"),
        (["--algo", "dqn"], "--algo: invalid choice: 'dqn'"),
        (["--kind", "hybrid"], "--kind: invalid choice: 'hybrid'"),
        (["--seed", "-1"], "--seed: seed must be in [0, 9900000)"),
        (["--seed", "10000000"], "seeds >= 10000000 are held out"),
        (["--env", "AttitudeGym/Nope-v0"], "unknown env id 'AttitudeGym/Nope-v0'"),
        (["-n", "x"], "-n/--n-timesteps: expected a positive integer"),
        (["-n", "1e999"], "-n/--n-timesteps: expected a positive integer up to 1e+12, got '1e999'"),
        (["--num-threads", "1e999"], "--num-threads: expected a positive integer up to 1e+12"),
        (["--hyperparams", "/no/such/file.yml"], "--hyperparams /no/such/file.yml: no such file"),
    ],
)
def test_bad_flags_are_argparse_errors(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        train.parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_resume_and_eval_only_take_settings_from_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv, message in (
        (["--resume", str(tmp_path), "--algo", "sac"], "--algo: with --eval-only/--resume these come from the run folder's config"),
        (["--eval-only", str(tmp_path), "--env-kwargs", "max_torque:0.1"], "--env-kwargs: with --eval-only/--resume"),
        (["--eval-only", str(tmp_path / "missing")], "missing does not exist"),
    ):
        with pytest.raises(SystemExit) as exc:
            train.parse_args(argv)
        assert exc.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        ("n_steps: -5\n", "n_steps must be a positive integer"),
        ("batch_size: 0\n", "batch_size must be a positive integer"),
        ("clip_range: lin_nan\n", "clip_range: the initial value of 'lin_nan' must be a positive finite number"),
        ("learning_rate: .nan\n", "learning_rate must be a positive finite number"),
        ("gamma: x\n", "gamma must be a finite non-negative number"),
        ("ent_coef: auto\n", "only SAC learns its entropy coefficient"),
        ("no_such_argument: 1\n", "unexpected keyword argument 'no_such_argument'"),
        ("normalize: maybe\n", "normalize must be a bool or a mapping"),
        (": : :\n", "while parsing a block mapping"),
    ],
)
def test_bad_hyperparameters_are_clear_errors_and_leave_no_run_folder(tmp_path: Path, yaml_text: str, message: str) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml_text)
    with pytest.raises(SystemExit) as exc:
        train.main(["-n", "512", "--n-envs", "2", "--hyperparams", str(bad), "-f", str(tmp_path / "logs")])
    assert message in str(exc.value)
    assert not (tmp_path / "logs").exists()


def test_eval_only_of_a_corrupt_model_is_a_clear_error_and_leaves_no_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "run"
    src.mkdir()
    shutil.copy(ROOT / "pretrained" / "residual_ppo_OrbitAxisSpin-v0" / "config.yml", src / "config.yml")
    (src / "model.zip").write_bytes(b"not a zip file")
    assert train.main(["--eval-only", str(src), "-f", str(tmp_path / "logs")]) == 2
    assert "error: cannot load the run" in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_eval_only_with_corrupt_statistics_is_a_clear_error_and_leaves_no_folder(tmp_path: Path, capsys) -> None:
    src = tmp_path / "run"
    src.mkdir()
    for name in ("config.yml", "model.zip"):
        shutil.copy(ROOT / "pretrained" / "residual_ppo_OrbitAxisSpin-v0" / name, src / name)
    (src / "vecnormalize.pkl").write_bytes(b"\x80\x04truncated")
    assert train.main(["--eval-only", str(src), "-f", str(tmp_path / "logs")]) == 2
    assert "error: cannot load the run" in capsys.readouterr().err
    assert not (tmp_path / "logs").exists()


def test_a_flat_tuning_record_of_an_older_folder_reads_as_the_nested_one() -> None:
    from attitude_gym.agents.control.families import PD, STEERING, read_record
    from attitude_gym.agents.runs.baselines import classical_baseline

    for family in (PD, STEERING):
        law, nested = classical_baseline(family, ENV, {}, "rule", ())
        flat = {"mode": "rule", **nested["gains"], **nested["point"]}  # the layout before the nesting
        assert read_record(family, flat) == nested
        again, reread = classical_baseline(family, ENV, {}, "grid", (), record=flat)
        assert reread == nested and repr(again) == repr(law)


def test_rule_gains_are_recorded_with_the_settling_time_they_come_from() -> None:
    from attitude_gym.agents.control.mrp_feedback import gains_from_settling_time
    from attitude_gym.agents.runs.baselines import pd_baseline

    pd, record = pd_baseline(ENV, {}, "rule", ())
    K, P = gains_from_settling_time(pd.inertia, record["point"]["settling_time"], record["point"]["damping_ratio"])
    assert (pd.K, pd.P) == (record["gains"]["K"], record["gains"]["P"]) == (K, P)


# ------------------------------------------------------------------ seeds and run folder
def test_seed_sets_are_disjoint_and_recorded() -> None:
    seeds = config.RunSeeds.make(3, n_envs=16, n_callback=8, n_tuning=16, n_held_out=20)
    assert seeds.train == tuple(range(3, 19)) and seeds.held_out == tuple(range(10_000_000, 10_000_020))
    sets = [set(v) for v in seeds.as_dict().values()]
    assert sum(len(s) for s in sets) == len(set().union(*sets))
    assert config.RunSeeds.from_config(seeds.as_dict()) == seeds
    assert config.RunSeeds.from_config(seeds.as_dict(), 5).held_out == tuple(range(10_000_000, 10_000_005))
    with pytest.raises(AssertionError, match="overlap"):
        config.RunSeeds((0, 1), (1,), (2,), (10_000_000,)).check()
    with pytest.raises(AssertionError):
        config.RunSeeds((0,), (1,), (2,), (5,)).check()


def test_run_folders_are_numbered(tmp_path: Path) -> None:
    assert files.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_1"
    assert files.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_2"
    (tmp_path / "ppo" / "OrbitAxisSpin-v0_7").mkdir()
    (tmp_path / "ppo" / "OrbitAxisSpin-v0_x").mkdir()
    assert files.new_run_folder(tmp_path, "ppo", ENV).name == "OrbitAxisSpin-v0_8"
    assert files.env_short("AttitudeGym/OpNavPoint-v0") == "OpNavPoint-v0"


def test_atomic_save_keeps_the_old_file_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "report.md"
    files.atomic_write_text(target, "old")

    def broken(tmp: Path) -> None:
        tmp.write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        files.atomic_save(target, broken)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["report.md"]


def test_statistics_file_names() -> None:
    assert sb3_callbacks.vecnormalize_path_for("a/model.zip") == Path("a/vecnormalize.pkl")
    assert sb3_callbacks.vecnormalize_path_for("a/best_model.zip") == Path("a/best_vecnormalize.pkl")
    assert sb3_callbacks.vecnormalize_path_for("a/rl_model_4096_steps.zip") == Path("a/rl_model_vecnormalize_4096_steps.pkl")


# -------------------------------------------------------------------------- end to end
def _load_checkpoint(path: Path) -> PPO:
    model = PPO.load(path, device="cpu")
    venv = make_training_env(ENV, 2, seed=0)
    VecNormalize.load(str(sb3_callbacks.vecnormalize_path_for(path)), venv)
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
    assert Path(cfg["tensorboard_log"]).is_absolute() and Path(cfg["run_folder"]).is_absolute()  # resumable from anywhere
    seeds = config.RunSeeds.from_config(cfg["seeds"])  # asserts disjointness
    assert seeds.train == (0, 1) and seeds.held_out == (10_000_000, 10_000_001)
    assert set(json.loads((tiny_run / "versions.json").read_text())) >= {"python", "numpy", "gymnasium", "stable-baselines3", "torch"}
    metrics = json.loads((tiny_run / "metrics.json").read_text())
    for who in ("agent", "pd", "steering"):
        assert set(metrics[who]["per_seed"]) == set(METRIC_LABELS) | set(GNC_METRICS)  # a torque env: no wheel metrics
        assert all(len(v) == 2 for v in metrics[who]["per_seed"].values())
    assert metrics["seeds"] == [10_000_000, 10_000_001]
    report = (tiny_run / "report.md").read_text()
    assert "| final attitude error [deg] |" in report and "## Verdict" in report and "10000000" in report
    # the default agent kind: a residual on the PD law, with the settings and the PD gains it was trained on recorded
    residual = {
        **{"scale": 1.0, "gate_angle_deg": 1.0, "gate_rate": 0.002, "gate_floor": 0.0, "integral_gain": 0.0},
        **{"base": "steering", "zero_init": False, "init_log_std": None, "keep_best": False},
    }
    assert cfg["kind"] == "residual" and cfg["residual"] == residual
    assert report.startswith("# residual PPO vs MRP PD and MRP steering") and "## Quality targets" in report
    # three columns, and the agent's verdicts and relative targets against each classical baseline
    assert "| agent (mean ± std) | PD (mean ± std) | steering (mean ± std) | better: agent or PD | better: agent or steering |" in report
    assert "return better than steering's" in report and "x steering's <= 1.5x" in report
    for key in ("targets", "targets_vs_steering"):
        assert set(metrics[key]) == {"return", "steady_state_rms_error_deg", "effort_ratio", "chatter"}
    assert {"verdict", "verdict_agent_vs_steering", "verdict_pd_vs_steering"} <= set(metrics)
    steering = json.loads((tiny_run / "steering_tuning.json").read_text())
    assert steering["mode"] == "rule" and metrics["steering_gains"]["K1"] == steering["gains"]["K1"]
    assert metrics["steering_point"] == steering["point"]
    assert len(metrics["agent"]["chatter_per_axis"]) == 2 and len(metrics["agent"]["chatter_per_axis"][0]) == 3
    with np.load(tiny_run / "evaluations.npz") as ev:
        assert list(ev["timesteps"]) == [256, 512] and ev["results"].shape == (2, 2)
    assert PPO.load(tiny_run / "model.zip", device="cpu").num_timesteps == 512
    ckpt = sb3_callbacks.latest_checkpoint(tiny_run)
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


@pytest.mark.slow
def test_an_unreadable_newest_checkpoint_falls_back_to_the_previous_one(tiny_run: Path, tmp_path: Path, capsys) -> None:
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    good = sb3_callbacks.latest_checkpoint(run)
    assert good is not None
    bad = run / "checkpoints" / "rl_model_99999_steps.zip"
    bad.write_bytes(b"truncated")
    sb3_callbacks.vecnormalize_path_for(bad).write_bytes(b"truncated")
    assert sb3_callbacks.latest_checkpoint(run)[0] == bad  # complete by its files ...
    assert bk.readable_checkpoint(sb3, run, config.read_config(run)) == good  # ... but unreadable: the previous one is used
    assert "rl_model_99999_steps.zip cannot be loaded" in capsys.readouterr().out


def test_resume_of_a_folder_with_an_unreadable_config_is_a_clear_error(tmp_path: Path, capsys) -> None:
    (tmp_path / "config.yml").write_text("algo: [ppo\n")
    assert train.main(["--resume", str(tmp_path)]) == 2
    assert "config.yml is unreadable" in capsys.readouterr().err


def test_an_unreadable_training_record_is_kept_aside_and_a_new_one_started(tmp_path: Path, capsys) -> None:
    (tmp_path / "training.json").write_text('{"segments": [{"start_steps": 0, "end_')
    assert files.logged_steps(tmp_path) == 0
    files.log_training_segment(tmp_path, 0, 512, 1.0, "completed")
    assert (tmp_path / "training.json.corrupt").read_text().startswith('{"segments"')  # nothing the user had is lost
    assert [s["end_steps"] for s in files.training_segments(tmp_path)] == [512]
    assert "unreadable" in capsys.readouterr().out


def _same_numbers(a: Path, b: Path) -> None:
    ma, mb = json.loads(a.read_text()), json.loads(b.read_text())
    for key in ("agent", "pd", "steering", "verdict", "verdict_agent_vs_steering", "seeds", "pd_eval_callback_return"):
        assert ma[key] == mb[key], key
    assert ma["steering_gains"] == mb["steering_gains"] and ma["steering_eval_callback_return"] == mb["steering_eval_callback_return"]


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


@pytest.mark.slow
def test_eval_only_reuses_the_steering_tuning_and_tunes_it_for_folders_from_before_it(tiny_run, tmp_path, capsys) -> None:
    # a folder evaluated before the steering baseline existed: no steering_tuning.json, and metrics.json without "steering"
    old = tmp_path / "old"
    shutil.copytree(tiny_run, old)
    (old / "steering_tuning.json").unlink()
    assert train.main(["--eval-only", str(old), "-f", str(tmp_path / "a")]) == 0
    assert "has no steering_tuning.json (evaluated before this baseline existed), so it is tuned now" in capsys.readouterr().out
    out = tmp_path / "a" / "eval" / "ppo" / "OrbitAxisSpin-v0_1"
    assert json.loads((out / "steering_tuning.json").read_text()) == json.loads((tiny_run / "steering_tuning.json").read_text())
    _same_numbers(tiny_run / "metrics.json", out / "metrics.json")  # the same rule gains, so the same numbers
    assert not (old / "steering_tuning.json").exists()  # nothing is written into the evaluated folder
    # a recorded steering tuning is reused as it is, whatever the config's mode would give
    changed = {"omega_max": 0.02, "Ki": 0.1, "integral_limit": 0.05}
    record = json.loads((tiny_run / "steering_tuning.json").read_text())
    record["gains"].update(changed)
    (old / "steering_tuning.json").write_text(json.dumps(record))
    assert train.main(["--eval-only", str(old), "-f", str(tmp_path / "b")]) == 0
    assert f"steering baseline: gains from {old / 'steering_tuning.json'}" in capsys.readouterr().out
    metrics = json.loads((tmp_path / "b" / "eval" / "ppo" / "OrbitAxisSpin-v0_1" / "metrics.json").read_text())
    assert {k: metrics["steering_gains"][k] for k in changed} == changed
    assert metrics["steering"]["per_seed"] != json.loads((tiny_run / "metrics.json").read_text())["steering"]["per_seed"]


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
    ckpt = sb3_callbacks.latest_checkpoint(run_dir)
    assert ckpt is not None and 1024 <= ckpt[1] < 4096
    assert _load_checkpoint(ckpt[0]).num_timesteps == ckpt[1]
    # what the run folder keeps is a state training reached: the checkpoint's weights and statistics, bit for bit
    model, saved = PPO.load(run_dir / "model.zip", device="cpu"), PPO.load(ckpt[0], device="cpu")
    assert model.num_timesteps == ckpt[1]
    for (name, a), (_, b) in zip(model.policy.state_dict().items(), saved.policy.state_dict().items(), strict=True):
        assert torch.equal(a, b), name
    stats = [pickle.loads(p.read_bytes()).obs_rms for p in (run_dir / "vecnormalize.pkl", sb3_callbacks.vecnormalize_path_for(ckpt[0]))]
    np.testing.assert_array_equal(stats[0].mean, stats[1].mean)
    np.testing.assert_array_equal(stats[0].var, stats[1].var)
    assert f"kept: step {ckpt[1]}" in note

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
def test_resume_refuses_a_run_folder_that_is_still_training(tmp_path: Path) -> None:
    proc, run_dir = _start(tmp_path, 1_000_000)
    try:
        _wait_for_checkpoint(proc, run_dir, 1024)
        resume = [sys.executable, "train.py", "--resume", str(run_dir), "--no-progress"]
        second = subprocess.run(resume, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=120)
        assert second.returncode == 2, second.stdout + second.stderr
        assert f"is in use by another train.py (pid {proc.pid} on" in second.stderr
        segments_before = (run_dir / "training.json").exists()
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    assert not segments_before  # the refused process wrote nothing
    with lock.RunLock(run_dir):  # the killed holder's lock went with it
        pass


@pytest.mark.slow
def test_a_killed_run_leaves_a_loadable_checkpoint(tmp_path: Path) -> None:
    proc, run_dir = _start(tmp_path, 1_000_000)
    _wait_for_checkpoint(proc, run_dir, 2048)
    proc.kill()  # SIGKILL: no handler runs
    proc.communicate(timeout=60)
    ckpt = sb3_callbacks.latest_checkpoint(run_dir)
    assert ckpt is not None and ckpt[1] >= 2048
    visible = sorted((run_dir / "checkpoints").glob("rl_model_*_steps.zip"))
    assert visible
    for path in visible:  # every visible checkpoint is complete: it loads, with its statistics, at the step its name says
        assert _load_checkpoint(path).num_timesteps == int(path.name.split("_")[2])
    # resuming reaches the total, and the report accounts for the killed segment's steps
    total = ckpt[1] + 1024
    cfg_file = run_dir / "config.yml"
    cfg_file.write_text(cfg_file.read_text().replace("n_timesteps: 1000000", f"n_timesteps: {total}"))
    resume = [sys.executable, "train.py", "--resume", str(run_dir), "--no-progress"]
    done = subprocess.run(resume, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    segments = json.loads((run_dir / "training.json").read_text())["segments"]
    assert [(s["start_steps"], s["end_steps"]) for s in segments] == [(0, ckpt[1]), (ckpt[1], total)]
    assert "killed" in segments[0]["status"] and segments[0]["wall_time_s"] is None
    assert f"steps 0 -> {ckpt[1]} (wall time unknown)" in (run_dir / "report.md").read_text()


def test_an_integral_residual_turns_on_the_error_integral_and_refuses_it_off(tmp_path: Path) -> None:
    opnav = "AttitudeGym/OpNavPoint-v0"
    with pytest.raises(SystemExit, match=r"integral_gain 0.01 > 0, which needs observe_error_integral=True"):
        train.main([*TINY, "--env", opnav, "--env-kwargs", "observe_error_integral:False", "-f", str(tmp_path)])
    assert not (tmp_path / "ppo").exists()
    assert train.main([*TINY, "--env", opnav, "-f", str(tmp_path)]) == 0
    (run,) = (tmp_path / "ppo").iterdir()
    cfg = yaml.safe_load((run / "config.yml").read_text())
    assert cfg["env_kwargs"] == {"observe_error_integral": True} and cfg["residual"]["integral_gain"] == 0.01
    assert json.loads((run / "metrics.json").read_text())["agent"]["summary"]["return"]["n"] == 2
