"""The residual's ungated null-space channel on wheels (``ResidualConfig.null_space``): the extra action entries move
the wheel speeds without a body torque, the gated entries act as before, and the channel survives training,
evaluation, the run folder's config.yml, the report's loading of an agent and the Basilisk flight."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from test_wheel_learning import ConstantPolicy  # a stand-in residual: the same action (any length) for every observation

from attitude_gym.agents import MRPFeedback, MRPSteering, WheelArray
from attitude_gym.agents.control.residual import (
    ResidualConfig,
    ResidualPolicy,
    residual_action_dim,
    residual_step,
    wheel_null_space,
)
from attitude_gym.agents.evaluation import evaluate
from attitude_gym.agents.runs.config import RunConfig
from attitude_gym.agents.runs.sb3_backend import make_training_env

WHEELS = "AttitudeGym/OrbitAxisSpinWheels-v0"
ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
ROOT = Path(__file__).resolve().parents[1]
NULL = ResidualConfig(base="steering", null_space=True, null_space_scale=0.25)


def _env_and_steering(**kwargs):
    env = gym.make(WHEELS, **kwargs)
    return env, MRPSteering.from_env(env)


def _body_torque_per_action(wheels: WheelArray) -> np.ndarray:
    """(3, N) [N m per unit action]: the body feels -sum_i a_i u_max,i g_i."""
    return -(wheels.axes.T * wheels.max_torque)


def _mid_slew(env, law, steps: int = 43) -> np.ndarray:
    """An observation of the slew of seed 3 under steering where the schedule is 1 and no wheel is near its limit."""
    obs, _ = env.reset(seed=3)
    state = None
    for k in range(steps):
        action, state = law.predict(obs[None], state=state, episode_start=np.array([k == 0]))
        obs, *_ = env.step(action[0])
    return obs


def test_the_pyramid_null_space_is_n_and_a_general_array_has_an_orthonormal_torque_free_basis() -> None:
    env, law = _env_and_steering()
    B = wheel_null_space(law.wheels)
    np.testing.assert_allclose(B[:, 0], [0.5, -0.5, 0.5, -0.5], atol=1e-15)  # the n = (1, -1, 1, -1) / 2
    assert np.abs(_body_torque_per_action(law.wheels) @ B).max() < 1e-17  # 0 to round-off [N m]
    # six skewed wheels with unequal torque limits: d = 3, orthonormal, no torque, and unique (the same basis again)
    axes = np.random.default_rng(0).normal(size=(6, 3))
    six = WheelArray(axes, 1e-3, [0.01, 0.02, 0.01, 0.03, 0.01, 0.02])
    B6 = wheel_null_space(six)
    assert B6.shape == (6, 3)
    np.testing.assert_allclose(B6.T @ B6, np.eye(3), atol=1e-14)
    assert np.abs(_body_torque_per_action(six) @ B6).max() < 1e-16
    np.testing.assert_array_equal(wheel_null_space(WheelArray(axes, 1e-3, six.max_torque)), B6)
    with pytest.raises(ValueError, match="no null space"):
        wheel_null_space(WheelArray(np.eye(3), 1e-3, 0.01))
    env.close()


def test_the_null_space_entries_add_no_body_torque_and_leave_the_gated_part_unchanged() -> None:
    env, law = _env_and_steering()
    obs = _mid_slew(env, law)
    res = np.array([0.2, -0.4, 0.1, 0.3], dtype=np.float32)
    plain, _ = residual_step(obs, res, law, ResidualConfig(base="steering", scale=0.1))
    cfg = ResidualConfig(base="steering", scale=0.1, null_space=True, null_space_scale=0.25)
    assert residual_action_dim(law, cfg) == 5
    with_null, _ = residual_step(obs, np.append(res, 0.8), law, cfg)
    without, _ = residual_step(obs, np.append(res, 0.0), law, cfg)
    np.testing.assert_array_equal(without, plain)  # a zero null-space entry: exactly the gated residual
    delta = (with_null - without).astype(np.float64)[0]
    assert np.abs(with_null).max() < 1.0  # not clipped, so the difference is the null-space part
    np.testing.assert_allclose(delta, 0.25 * 0.8 * np.array([0.5, -0.5, 0.5, -0.5]), atol=1e-7)  # float32 actions
    assert np.linalg.norm(_body_torque_per_action(law.wheels) @ delta) < 1e-9  # [N m]; one wheel's 0.1 would be 1e-3
    with pytest.raises(ValueError, match="plus the null-space entries"):
        residual_step(obs, res, law, cfg)
    env.close()


def test_the_env_feels_no_body_torque_from_the_null_space_and_the_wheels_turn_along_n() -> None:
    """The env's own physics: from rest, 20 s of the null-space motor torques change the wheel speeds along n, not the body."""
    env, law = _env_and_steering()
    n = wheel_null_space(law.wheels)[:, 0]
    start = {"omega_BN_B": np.zeros(3), "wheel_speeds": np.zeros(4)}
    runs = {}
    for name, action in (("null", 0.25 * n), ("zero", np.zeros(4)), ("one wheel", np.array([0.125, 0.0, 0.0, 0.0]))):
        env.reset(seed=0, options=start)
        for _ in range(20):
            _, _, _, _, info = env.step(action.astype(np.float32))
        runs[name] = info
    js, w_max = env.unwrapped.wheel_inertia, env.unwrapped.wheel_max_torque
    dspeeds = runs["null"]["wheel_speeds"] - runs["zero"]["wheel_speeds"]
    np.testing.assert_allclose(dspeeds, 0.25 * n * w_max * 20.0 / js, rtol=1e-6)  # [rad/s]: Js dOmega = u dt
    assert np.abs(runs["null"]["torque_B"]).max() < 1e-17  # [N m]
    d_omega = np.abs(runs["null"]["omega_BN_B"] - runs["zero"]["omega_BN_B"]).max()
    d_omega_one = np.abs(runs["one wheel"]["omega_BN_B"] - runs["zero"]["omega_BN_B"]).max()
    assert d_omega < 1e-12 * d_omega_one and d_omega_one > 1e-5  # [rad/s]: one wheel's part of the same torque turns it
    env.close()


def test_the_channel_needs_wheels_and_a_scale_in_range() -> None:
    env = gym.make(ORBIT)
    with pytest.raises(ValueError, match="needs a wheel env"):
        ResidualPolicy(MRPSteering.from_env(env), ConstantPolicy(np.zeros(3)), NULL)
    env.close()
    for bad in (0.0, 1.5, "0.1", True, float("nan")):
        with pytest.raises(ValueError, match="null_space_scale must be a number in"):
            ResidualConfig(null_space=True, null_space_scale=bad)
    with pytest.raises(ValueError, match="null_space must be true or false"):
        ResidualConfig(null_space=1)


def test_the_config_round_trips_and_old_settings_read_the_same() -> None:
    on = NULL.as_dict()
    assert on["null_space"] is True and on["null_space_scale"] == 0.25
    assert ResidualConfig.from_dict(yaml.safe_load(yaml.safe_dump(on))) == NULL
    off = ResidualConfig(base="steering").as_dict()
    assert "null_space" not in off and "null_space_scale" not in off  # the folders trained before it: the same config.yml
    committed = yaml.safe_load((ROOT / "pretrained" / "robust_residual_ppo_OrbitAxisSpinWheels-v0" / "config.yml").read_text())
    cfg = RunConfig.from_dict(committed)
    assert cfg.residual_settings is not None and cfg.residual_settings.null_space is False
    assert cfg.residual_settings.as_dict() == committed["residual"]
    assert RunConfig.from_dict({**committed, "residual": on}).residual_settings == NULL


def test_the_training_env_offers_the_extra_entries_and_applies_them() -> None:
    _, law = _env_and_steering()
    plain = make_training_env(WHEELS, 2, seed=4)
    wrapped = make_training_env(WHEELS, 2, seed=4, residual=(law, NULL))
    assert wrapped.action_space.shape == (5,) and plain.action_space.shape == (4,)
    obs_p, obs_w = plain.reset(), wrapped.reset()
    res = np.array([[0.1, -0.2, 0.3, 0.0, 0.6], [0.0, 0.0, 0.0, 0.0, -1.0]], dtype=np.float32)
    state = None
    for k in range(4):
        action, state = residual_step(obs_p, res, law, NULL, state, np.array([k == 0] * 2))
        obs_p, r_p, _, _ = plain.step(action)
        obs_w, r_w, _, _ = wrapped.step(res)
        np.testing.assert_array_equal(obs_w, obs_p)
        np.testing.assert_array_equal(r_w, r_p)
    plain.close()
    wrapped.close()


def test_evaluation_with_a_zero_null_space_entry_is_the_plain_residual() -> None:
    pd = MRPFeedback.from_env(gym.make(WHEELS))
    res = np.array([0.05, 0.0, -0.05, 0.0])
    cfg = ResidualConfig(scale=0.5)
    ro_plain, m_plain = evaluate(ResidualPolicy(pd, ConstantPolicy(res), cfg), WHEELS, range(2))
    ns = ResidualConfig(scale=0.5, null_space=True)
    ro_ns, m_ns = evaluate(ResidualPolicy(pd, ConstantPolicy(np.append(res, 0.0)), ns), WHEELS, range(2))
    np.testing.assert_array_equal(ro_ns.wheel_torques, ro_plain.wheel_torques)
    np.testing.assert_array_equal(m_ns["return"], m_plain["return"])


@pytest.mark.slow
def test_a_null_space_run_trains_saves_reports_and_reloads_with_five_actions(tmp_path: Path) -> None:
    """train.py with the committed null-space override: the model has N + 1 actions, config.yml keeps the channel, and
    the report's loader (agents.runs.report.agent_policy) rebuilds a ResidualPolicy that acts on the env's 4 wheels."""
    from stable_baselines3 import PPO

    from attitude_gym import train
    from attitude_gym.agents.runs import backend as bk
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.report import agent_policy

    override = ROOT / "agents" / "hyperparams" / "residual_null_space.yml"
    tiny = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
    assert train.main([*tiny, "--env", WHEELS, "--hyperparams", str(override), "-f", str(tmp_path)]) == 0
    run = tmp_path / "ppo" / "OrbitAxisSpinWheels-v0_1"
    assert PPO.load(run / "model.zip", device="cpu").action_space.shape == (5,)
    cfg = read_config(run)
    assert cfg.residual is not None and cfg.residual["null_space"] is True and cfg.residual["null_space_scale"] == 0.25
    metrics = json.loads((run / "metrics.json").read_text())
    _, policy = agent_policy(run, cfg, run / bk.get("sb3").MODEL, cfg.seeds)
    assert isinstance(policy, ResidualPolicy) and policy.null_basis is not None
    ro, m = evaluate(policy, WHEELS, cfg.seeds.held_out, cfg.env_kwargs)
    assert ro.wheel_torques is not None and ro.wheel_torques.shape[-1] == 4
    np.testing.assert_allclose(m["return"], metrics["agent"]["per_seed"]["return"], rtol=1e-6)
    # --eval-only accepts the folder (its model acts with 5 entries on the env's 4 wheels) and reproduces the metrics
    assert train.main(["--eval-only", str(run), "-f", str(tmp_path / "eval"), "--no-progress"]) == 0
    (again,) = (tmp_path / "eval").glob("**/metrics.json")
    np.testing.assert_array_equal(json.loads(again.read_text())["agent"]["per_seed"]["return"], metrics["agent"]["per_seed"]["return"])


@pytest.mark.slow
@pytest.mark.basilisk
def test_a_null_space_residual_flown_in_basilisk_equals_the_env() -> None:
    pytest.importorskip("Basilisk")
    from attitude_gym.basilisk import env_rollout, fly

    _, law = _env_and_steering()
    policy = ResidualPolicy(law, ConstantPolicy(np.array([0.3, -0.2, 0.1, 0.0, 0.7])), NULL)
    flown, ref = fly(policy, WHEELS, 5, 40), env_rollout(policy, WHEELS, 5, 40)
    diff = flown.max_differences(ref)
    for key in ("sigma_BN", "omega_BN_B", "wheel_speeds", "actions"):
        assert diff[key] <= 1e-9, (key, diff)
    assert flown.actions.shape == (40, 4)
