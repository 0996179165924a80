"""The run machinery under hostile inputs (issue 20): locks, YAML, corrupt run-folder files, disk full, interruption, completed runs."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from attitude_gym import train
from attitude_gym.agents.evaluation import rollout
from attitude_gym.agents.runs import config, files, hyperparams, lock, report, run, sb3_callbacks
from attitude_gym.agents.runs import sb3_backend as sb3

ROOT = Path(__file__).resolve().parents[1]
ENV = "AttitudeGym/OrbitAxisSpin-v0"
PRETRAINED = ROOT / "pretrained" / "residual_ppo_OrbitAxisSpin-v0"
TINY = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
HUGE = "1" + "0" * 400  # 10**400: no float holds it


def _no_training(*args: Any, **kwargs: Any) -> int:
    raise AssertionError("the backend was asked to train")


def _no_evaluation(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("the run was evaluated")


@pytest.fixture
def pretrained(tmp_path: Path) -> Path:
    """A copy of a pretrained folder: a completed run (no checkpoints, training.json 'completed')."""
    return Path(shutil.copytree(PRETRAINED, tmp_path / "run"))


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and p.name != "train.lock"}


def _left_in(log: Path) -> list[str]:
    """Everything under ``log`` (hidden entries too), as relative paths; [] if it does not exist."""
    return sorted(str(p.relative_to(log)) for p in log.rglob("*") if p.is_file()) if log.exists() else []


# -------------------------------------------------------------------------- 1: the lock
def test_a_symlinked_lock_is_refused_and_its_target_never_written(pretrained: Path, tmp_path: Path, capsys) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("the user's data\n")
    (pretrained / "train.lock").symlink_to(victim)
    with pytest.raises(lock.RunLockError, match=r"train\.lock is a symlink"):
        lock.RunLock(pretrained).__enter__()
    assert train.main(["--resume", str(pretrained)]) == 2
    err = capsys.readouterr().err
    assert "train.lock is a symlink" in err and "remove or rename it" in err and "Traceback" not in err
    assert victim.read_text() == "the user's data\n"


def test_a_directory_named_train_lock_is_a_clear_error(pretrained: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    (pretrained / "train.lock").mkdir()
    assert train.main(["--resume", str(pretrained)]) == 2
    assert "train.lock is a directory" in capsys.readouterr().err


def test_a_fifo_named_train_lock_is_refused_without_blocking(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "train.lock")
    with pytest.raises(lock.RunLockError, match="not a regular file"):
        lock.RunLock(tmp_path).__enter__()


# ---------------------------------------------------------------- 3: rollout after a termination
class _FullTorque:
    """Full torque on every axis (the small body spins up and the episode terminates); records what predict is given."""

    def __init__(self) -> None:
        self.calls: list[tuple[np.ndarray, np.ndarray]] = []

    def predict(self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        self.calls.append((np.array(obs), np.array(episode_start)))
        return np.ones((len(obs), 3), dtype=np.float32), state


def test_rollout_restarts_the_policy_state_on_the_first_step_of_the_new_episode() -> None:
    import gymnasium as gym

    kw = {"inertia": [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]], "max_initial_rate": 0.001}
    policy = _FullTorque()
    ro = rollout(policy, ENV, [3], kw)
    env = gym.make(ENV, **kw)
    scaling = env.unwrapped.observation_scaling
    env.close()
    starts = [i for i, (_, start) in enumerate(policy.calls) if start[0]]
    assert len(starts) >= 2, "the episode must terminate (and restart) within the rollout"
    assert np.all(ro.reward[1:].sum(axis=0) < 0)
    for i in starts:  # every restart sees the new episode's first observation: a body at rest, not the spun-up one
        rate = np.linalg.norm(scaling.decode(policy.calls[i][0]).omega_BR_B, axis=-1)
        assert rate[0] < 0.05, (i, rate)
    # and the call before each restart (the reset step, whose action the env ignores) still saw the terminated episode
    for i in starts[1:]:
        assert np.linalg.norm(scaling.decode(policy.calls[i - 1][0]).omega_BR_B, axis=-1)[0] > 0.5  # (saturated in the observation)


# ------------------------------------------------------------------ 4, 12: residual settings
@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        ("residual: null\n", "residual must be a mapping of residual settings, got None; drop the key"),
        ("residual: [1, 2]\n", "residual must be a mapping of residual settings, got [1, 2]"),
    ],
)
def test_residual_settings_that_are_not_a_mapping_are_refused(tmp_path: Path, yaml_text: str, message: str, monkeypatch) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml_text)
    with pytest.raises(SystemExit, match="bad residual settings in .*bad.yml: " + message.replace("[", r"\[").replace("]", r"\]")):
        train.main([*TINY, "--hyperparams", str(bad), "-f", str(tmp_path / "logs")])
    assert not (tmp_path / "logs").exists()


def test_residual_config_from_a_list_names_the_settings() -> None:
    from attitude_gym.agents.control.residual import ResidualConfig

    with pytest.raises(ValueError, match="residual settings must be a mapping of scale, gate_angle_deg"):
        ResidualConfig.from_dict([1, 2])  # type: ignore[arg-type]


# -------------------------------------------------------------- 5: integers beyond a float
def test_an_env_kwarg_beyond_a_float_is_an_argparse_error_naming_it(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        train.parse_args(["--env-kwargs", f"max_torque:{HUGE}"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "max_torque" in err and "beyond a float's range" in err


@pytest.mark.parametrize(
    ("yaml_text", "message"),
    [
        (f"gamma: {HUGE}\n", "gamma must be a finite non-negative number"),
        (f"n_steps: {HUGE}\n", "n_steps must be a positive integer up to"),
        (f"learning_rate: {HUGE}\n", "learning_rate must be a positive finite number"),
        ("n_timesteps: 1.0e400\n", "n_timesteps must be a positive integer up to"),
        (f"n_envs: {HUGE}\n", "n_envs must be a positive integer up to"),
        (f"residual: {{scale: {HUGE}}}\n", "residual scale must be a positive finite number"),
        ('policy_kwargs: "dict(log_std_init=1e999)"\n', "policy_kwargs.log_std_init must be a number in"),
    ],
)
def test_yaml_numbers_beyond_a_float_are_value_errors_naming_the_key(tmp_path: Path, yaml_text: str, message: str, monkeypatch) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml_text)
    argv = [a for a in TINY if a not in ("-n", "512")] if "n_timesteps" in yaml_text else TINY
    argv = (
        [a for i, a in enumerate(argv) if not (a == "--n-envs" or (i > 0 and argv[i - 1] == "--n-envs"))] if "n_envs" in yaml_text else argv
    )
    with pytest.raises(SystemExit, match=message):
        train.main([*argv, "--hyperparams", str(bad), "-f", str(tmp_path / "logs")])
    assert not (tmp_path / "logs").exists()


# ------------------------------------------------------------------------- 6: YAML aliases
ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join([f'*{p}'] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)
)


@pytest.mark.parametrize(("yaml_text", "message"), [("foo: &x [*x]\n", "recursive value"), (ALIAS_BOMB, "alias bomb")])
def test_recursive_and_exploding_yaml_aliases_are_refused_before_anything_is_built(
    tmp_path: Path, yaml_text: str, message: str, monkeypatch
) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml_text)
    t0 = time.perf_counter()
    with pytest.raises(SystemExit, match=message):
        train.main([*TINY, "--hyperparams", str(bad), "-f", str(tmp_path / "logs")])
    assert time.perf_counter() - t0 < 30.0  # refused, not expanded (the bomb expands to 387 million values)
    assert not (tmp_path / "logs").exists()
    (tmp_path / "config.yml").write_text(yaml_text)
    with pytest.raises(files.RunFolderError, match=message):
        config.read_config(tmp_path)


def test_the_projects_own_aliases_still_load() -> None:
    assert hyperparams.load_hyperparams("ppo", "AttitudeGym/OpNavPoint-v0")["n_envs"] >= 1


# ----------------------------------------------------------------- 7: torch-level failures
@pytest.mark.parametrize(
    ("policy_kwargs", "message"),
    [
        ("dict(log_std_init=100.0)", "policy_kwargs.log_std_init must be a number in"),
        ("dict(net_arch=[-5])", "policy_kwargs.net_arch must be a list of layer widths"),
        ("dict(net_arch=dict(pi=[64], vf=[0]))", "policy_kwargs.net_arch\\['vf'\\] must be a list of layer widths"),
    ],
)
def test_policy_kwargs_that_fail_in_torch_are_refused_before_the_folder(
    tmp_path: Path, policy_kwargs: str, message: str, monkeypatch
) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    bad = tmp_path / "bad.yml"
    bad.write_text(f'policy_kwargs: "{policy_kwargs}"\n')
    with pytest.raises(SystemExit, match=message):
        train.main([*TINY, "--hyperparams", str(bad), "-f", str(tmp_path / "logs")])
    assert not (tmp_path / "logs").exists()


# ------------------------------------------------------------ 8: corrupt run-folder files
def _edit_config(folder: Path, edit: Any) -> None:
    cfg = yaml.safe_load((folder / "config.yml").read_text())
    new = edit(cfg)
    (folder / "config.yml").write_text(new if isinstance(new, str) else yaml.safe_dump(cfg if new is None else new, sort_keys=False))


def _drop(cfg: dict, key: str) -> None:
    cfg.pop(key)


def _overlap(cfg: dict) -> None:
    cfg["seeds"]["eval_callback"] = cfg["seeds"]["train"][:2]


def _set(path: tuple[str, ...], value: Any):
    def edit(cfg: dict) -> None:
        d = cfg
        for key in path[:-1]:
            d = d[key]
        d[path[-1]] = value

    return edit


BAD_CONFIGS = {
    "kind weird": (_set(("kind",), "weird"), "kind must be 'residual' or 'pure', got 'weird'"),
    "residual null": (_set(("residual",), None), "kind is residual but residual is None"),
    "no seeds": (lambda cfg: _drop(cfg, "seeds"), "lacks seeds"),
    "overlapping seeds": (_overlap, "seed sets train and eval_callback overlap"),
    "bad residual base": (_set(("residual", "base"), "weird"), "residual base must be one of"),
    "another env id": (_set(("env_id",), "AttitudeGym/OpNavPoint-v0"), "does not act on AttitudeGym/OpNavPoint-v0"),
    "empty": (lambda cfg: "", "not a run config (a YAML mapping), got NoneType"),
    "scalar": (lambda cfg: "5\n", "not a run config (a YAML mapping), got int"),
}


@pytest.mark.parametrize("case", list(BAD_CONFIGS))
@pytest.mark.parametrize("mode", ["--eval-only", "--resume"])
def test_a_bad_config_is_one_line_naming_it_and_nothing_is_written(
    pretrained: Path, tmp_path: Path, case: str, mode: str, capsys, monkeypatch
) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    monkeypatch.setattr(run, "evaluate_run", _no_evaluation)
    edit, message = BAD_CONFIGS[case]
    _edit_config(pretrained, edit)
    before = _files(pretrained)
    log = tmp_path / "logs"
    assert train.main([mode, str(pretrained), "-f", str(log)]) == 2
    err = capsys.readouterr().err
    assert "config.yml" in err and message in err and err.count("\n") == 1, err
    assert _left_in(log) == [] and _files(pretrained) == before


TUNING_CORRUPTIONS = {
    "truncated": ('{"mode": "grid", "gains": {"K"', "is unreadable (JSONDecodeError"),
    "key-less": ("{}\n", "its gains lack"),
    "string": ('"grid"\n', "not a tuning record (a JSON object), got str"),
    "list": ("[1, 2]\n", "not a tuning record (a JSON object), got list"),
    "NaN": ('{"mode": "grid", "gains": {"K": NaN, "K1": NaN, "omega_max": 0.1, "P": 1.0}}', "must be a finite number, got nan"),
}


@pytest.mark.parametrize("name", ["pd_tuning.json", "steering_tuning.json"])
@pytest.mark.parametrize("case", list(TUNING_CORRUPTIONS))
def test_a_corrupt_tuning_record_is_one_line_and_leaves_no_eval_folder(
    pretrained: Path, tmp_path: Path, name: str, case: str, capsys
) -> None:
    text, message = TUNING_CORRUPTIONS[case]
    (pretrained / name).write_text(text)
    log = tmp_path / "logs"
    assert train.main(["--eval-only", str(pretrained), "-f", str(log), "--eval-episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert name in err and message in err and "delete it to tune" in err and err.count("\n") == 1, err
    assert _left_in(log) == []


def test_a_truncated_evaluations_file_gives_no_learning_curve_and_a_warning(tmp_path: Path, capsys) -> None:
    from attitude_gym.agents.runs.plots import plot_learning_curve

    bad = tmp_path / "evaluations.npz"
    bad.write_bytes((PRETRAINED / "evaluations.npz").read_bytes()[:200])
    assert plot_learning_curve(tmp_path / "learning_curve.png", bad) is False
    assert "evaluations.npz is unreadable" in capsys.readouterr().out
    assert not (tmp_path / "learning_curve.png").exists()


# -------------------------------------------------- 10: read-only output, 11: interruption
def _read_only(*args: Any, **kwargs: Any) -> Any:
    raise PermissionError(errno.EACCES, "Permission denied", "logs")


def test_a_read_only_log_folder_is_a_clear_error(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(files, "new_run_folder", _read_only)
    with pytest.raises(SystemExit, match=r"cannot create a run folder in .* \(Permission denied\); give a writable -f folder"):
        train.main([*TINY, "-f", str(tmp_path / "logs")])


def test_a_read_only_resume_folder_is_a_clear_error(pretrained: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(lock.RunLock, "__enter__", lambda self: _read_only())
    assert train.main(["--resume", str(pretrained)]) == 2
    err = capsys.readouterr().err
    assert "Permission denied" in err and "writable" in err and "Traceback" not in err


def test_a_read_only_eval_folder_is_a_clear_error(pretrained: Path, tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(files, "new_run_folder", _read_only)
    monkeypatch.setattr(files.tempfile, "mkdtemp", _read_only)
    assert train.main(["--eval-only", str(pretrained), "-f", str(tmp_path / "logs")]) == 2
    assert "cannot write the evaluation in" in capsys.readouterr().err


def _interrupt_with(sig: int | None):
    def compare(*args: Any, **kwargs: Any) -> Any:  # after the tuning records are written into the output
        if sig is None:
            raise KeyboardInterrupt
        os.kill(os.getpid(), sig)
        time.sleep(5.0)
        raise AssertionError("the signal did not interrupt")

    return compare


@pytest.mark.parametrize(("sig", "code"), [(None, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_eval_only_ends_cleanly_and_leaves_nothing(
    pretrained: Path, tmp_path: Path, sig, code: int, capsys, monkeypatch
) -> None:
    monkeypatch.setattr(report, "compare", _interrupt_with(sig))
    log = tmp_path / "logs"
    assert train.main(["--eval-only", str(pretrained), "-f", str(log)]) == code
    err = capsys.readouterr().err
    assert "evaluation interrupted by" in err and "nothing written" in err
    assert _left_in(log) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored


# ------------------------------------------------------------------ 13: a completed run
def test_resume_of_a_completed_run_says_so_and_keeps_its_model(pretrained: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    monkeypatch.setattr(run, "evaluate_run", _no_evaluation)
    before = _files(pretrained)
    assert train.main(["--resume", str(pretrained)]) == 0
    out = capsys.readouterr().out
    assert "is complete: trained 1003520 of 1000000 steps" in out and "--eval-only" in out and "larger -n" in out
    assert _files(pretrained) == before


def test_resume_of_a_completed_run_not_yet_evaluated_evaluates_only(pretrained: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(sb3, "train", _no_training)
    seen: list[Path] = []
    monkeypatch.setattr(run, "evaluate_run", lambda src, out, *a, **k: seen.append(out) or (out / "report.md").write_text("new\n"))
    (pretrained / "report.md").unlink()
    model = (pretrained / "model.zip").read_bytes()
    assert train.main(["--resume", str(pretrained)]) == 0
    assert "training completed at step 1003520; evaluating it" in capsys.readouterr().out
    assert (pretrained / "report.md").read_text() == "new\n" and (pretrained / "model.zip").read_bytes() == model
    assert seen[0].parent == pretrained and not seen[0].exists()  # written in a hidden folder, then moved in


# ------------------------------------------------------------------------- client gaps
def test_the_module_prefixed_env_id_is_accepted_and_the_folder_uses_the_bare_id() -> None:
    args = train.parse_args(["--env", f"attitude_gym.envs:{ENV}"])
    assert args.env == ENV and files.env_short(args.env) == "OrbitAxisSpin-v0"


def test_the_chatter_legend_gives_the_reports_worst_axis_number() -> None:
    import gymnasium as gym

    from attitude_gym.agents.control.families import PD
    from attitude_gym.agents.runs.comparison import compare, comparison_table
    from attitude_gym.agents.runs.plots import chatter_labels

    env = gym.make(ENV)
    law = PD.controller(env, PD.rule)
    env.close()
    cmp = compare({"pd": law}, ENV, [10_000_000, 10_000_001])
    label = chatter_labels(cmp)["pd"]
    worst = 100 * float(np.mean(cmp.metrics["pd"]["chatter"]))
    row = next(line for line in comparison_table(cmp).splitlines() if line.startswith("| chatter"))
    assert f"{worst:.4g} %" in label and "worst axis" in label and f"{worst:.4g} ±" in row


# --------------------------------------------------------------- 10: disk full (slow)
@pytest.mark.slow
def test_disk_full_at_the_final_save_keeps_the_checkpoint_and_resume_continues(tmp_path: Path, capsys, monkeypatch) -> None:
    def disk_full(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(run, "evaluate_run", lambda *a, **k: None)
    monkeypatch.setattr(sb3_callbacks, "save_final", disk_full)
    log = tmp_path / "logs"
    argv = ["-n", "1024", *TINY[2:], "--save-freq", "512", "--eval-freq", "100000", "-f", str(log)]  # rollouts of 512 steps
    assert train.main(argv) == 2
    err = capsys.readouterr().err
    run_dir = log / "ppo" / "OrbitAxisSpin-v0_1"
    assert "No space left on device" in err and f"--resume {run_dir}" in err and "checkpoint (step 512) is kept" in err, err
    segments = files.training_segments(run_dir)
    assert segments[-1]["end_steps"] == 512 and segments[-1]["status"].startswith("final save failed (OSError: No space left")
    with np.load(run_dir / "evaluations.npz") as data:  # a run shorter than --eval-freq still gets its learning curve point
        assert list(data["timesteps"]) == [1024]
    from attitude_gym.agents.runs.plots import plot_learning_curve

    assert plot_learning_curve(tmp_path / "curve.png", run_dir / "evaluations.npz") and (tmp_path / "curve.png").is_file()
    monkeypatch.undo()
    monkeypatch.setattr(run, "evaluate_run", lambda *a, **k: None)
    assert train.main(["--resume", str(run_dir), "--no-progress"]) == 0
    statuses = [s["status"] for s in files.training_segments(run_dir)]
    assert statuses[-1] == "completed" and not any("killed" in s for s in statuses), statuses
    assert (run_dir / "model.zip").is_file()


# ------------------------------------------------------------------- 9: RLlib checkpoints
def _fake_rllib_checkpoint(ckpt: Path, steps: int, progress: str | None = None, broken: str | None = None) -> None:
    import pickle

    d = ckpt / f"rllib_{steps}_steps"
    (d / "learner_group" / "learner").mkdir(parents=True)
    for name in ("algorithm_state.pkl", "learner_group/learner/state.pkl"):
        data = pickle.dumps({"weights": np.arange(100.0)})
        (d / name).write_bytes(data[: len(data) // 2] if name == broken else data)
    (d / "attitude_gym_progress.json").write_text(progress or json.dumps({"steps": steps, "iteration": steps // 256}))


def test_rllib_resume_falls_back_from_truncated_state_and_incomplete_progress(tmp_path: Path, capsys, monkeypatch) -> None:
    from attitude_gym.agents.runs import rllib as rb

    monkeypatch.setattr(rb, "load_rllib_policy", lambda path: (None, None))  # the policy module is not what is damaged here
    ckpt = tmp_path / "checkpoints"
    _fake_rllib_checkpoint(ckpt, 256)
    _fake_rllib_checkpoint(ckpt, 512, broken="learner_group/learner/state.pkl")
    _fake_rllib_checkpoint(ckpt, 768, broken="algorithm_state.pkl")
    _fake_rllib_checkpoint(ckpt, 1024, progress='{"steps": 1024}')  # no iteration: incomplete, never a KeyError
    assert [s for _, s in rb.complete_checkpoints(tmp_path)] == [768, 512, 256]
    assert rb.restorable_checkpoint(tmp_path) == (ckpt / "rllib_256_steps", 256)
    out = capsys.readouterr().out
    assert "rllib_768_steps cannot be restored (algorithm_state.pkl" in out
    assert "rllib_512_steps cannot be restored (learner_group/learner/state.pkl" in out


# ------------------------------------------------------------------------- progress bars
def test_progress_bars_in_the_grid_search_and_the_held_out_evaluation(capsys) -> None:
    from dataclasses import replace

    from attitude_gym.agents.control.families import PD
    from attitude_gym.agents.control.tuning import grid_search
    from attitude_gym.agents.runs.comparison import compare

    small = replace(PD, axes={"settling_time": (20.0, 30.0), "damping_ratio": (0.9,)})
    tuning = grid_search(small, ENV, [0], progress=True)
    assert "pd grid search" in capsys.readouterr().err
    import gymnasium as gym

    env = gym.make(ENV)
    law = tuning.controller(env)
    env.close()
    compare({"pd": law}, ENV, [10_000_000], progress=True)
    assert "held-out PD" in capsys.readouterr().err
    compare({"pd": law}, ENV, [10_000_000])
    assert capsys.readouterr().err == ""  # off unless asked (train.py: a terminal, no --no-progress)


def test_resume_sets_a_truncated_evaluations_file_aside_and_starts_a_new_record(tmp_path: Path, capsys) -> None:
    env = sb3.make_training_env(ENV, 1, seed=0)
    model = sb3.build_model("ppo", env, {"policy": "MlpPolicy", "n_steps": 64, "batch_size": 64}, seed=0)
    model.num_timesteps = 512  # as a model resumed from a checkpoint
    (tmp_path / "evaluations.npz").write_bytes((PRETRAINED / "evaluations.npz").read_bytes()[:300])
    callback = sb3_callbacks.EvalOnSeeds(sb3.make_training_env(ENV, 1, seed=16), tmp_path, 256, (16,))
    callback.init_callback(model)
    assert callback.evaluations_timesteps == [] and (tmp_path / "evaluations.npz.corrupt").is_file()
    assert "evaluations.npz is unreadable" in capsys.readouterr().out


def test_a_stage_left_by_a_killed_evaluation_is_swept_by_the_next(tmp_path):
    """SIGKILL cannot run the stage's cleanup; the next staged folder in the same parent removes it, and only it."""
    code = (
        "import os, signal, sys; from attitude_gym.agents.runs import files\n"
        "with files.staged_folder(sys.argv[1]) as stage:\n"
        "    (stage / 'metrics.json').write_text('{}')\n"
        "    os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], check=False)
    assert proc.returncode == -signal.SIGKILL
    (left,) = tmp_path.glob(".partial-*")
    assert (left / "metrics.json").is_file()
    other_host = tmp_path / ".partial-elsewhere-1-abc"  # another host's (a shared file system): not ours to judge
    other_host.mkdir()
    with files.staged_folder(tmp_path) as stage:
        alive = set(tmp_path.glob(".partial-*"))
        assert not left.exists() and stage in alive and other_host in alive
    assert set(tmp_path.glob(".partial-*")) == {other_host}


class _FakeKernel32:
    """Windows' process API as ``files._windows_process_alive`` calls it: one process table of pid -> exit code."""

    def __init__(self, table: dict[int, int], denied: tuple[int, ...] = ()) -> None:
        self.table, self.denied, self.error, self.closed = table, denied, 0, 0

    def OpenProcess(self, access: int, inherit: bool, pid: int) -> int:
        if pid in self.denied:
            self.error = 5
            return 0
        if pid not in self.table:
            self.error = 87
            return 0
        return pid + 1000

    def GetLastError(self) -> int:
        return self.error

    def GetExitCodeProcess(self, handle: int, out: object) -> int:
        out.value = self.table[handle - 1000]  # type: ignore[attr-defined]
        return 1

    def CloseHandle(self, handle: int) -> int:
        self.closed += 1
        return 1


def test_windows_probe_tells_running_ended_absent_and_foreign_processes():
    from attitude_gym.agents.runs import files

    kernel = _FakeKernel32({10: 259, 11: 0}, denied=(12,))
    assert files._windows_process_alive(10, kernel) is True  # STILL_ACTIVE
    assert files._windows_process_alive(11, kernel) is False  # exited with code 0
    assert files._windows_process_alive(13, kernel) is False  # no such process
    assert files._windows_process_alive(12, kernel) is True  # another user's: access denied
    assert kernel.closed == 2  # every opened handle closed
