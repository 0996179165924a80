"""Learned and classical controllers on the wheel ids: the residual's wheel actions, the wheel metrics, the tuning's wheel inputs."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents import MRPFeedback, MRPSteering
from attitude_gym.agents.control.families import INTEGRAL_TORQUE_FRACTION, PD, STEERING, torque_authority
from attitude_gym.agents.control.mrp_feedback import wheel_setup
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy, residual_step
from attitude_gym.agents.evaluation import episode_metrics, evaluate
from attitude_gym.agents.runs.comparison import compare
from attitude_gym.agents.runs.config import read_config
from attitude_gym.agents.runs.report import residual_base, wheel_lines, wheel_summary
from attitude_gym.agents.runs.run import registered_env_kwargs
from attitude_gym.agents.runs.sb3_backend import make_training_env

WHEELS = "AttitudeGym/OrbitAxisSpinWheels-v0"
OPNAV_WHEELS = "AttitudeGym/OpNavPointWheels-v0"


class ConstantPolicy:
    """A stand-in residual: the same action, one entry per wheel, for every observation."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        return np.broadcast_to(self.action, (*obs.shape[:-1], self.action.size)).copy(), state


def _law(cls, env_id: str = WHEELS, **kwargs):
    env = gym.make(env_id, **kwargs)
    try:
        return cls.from_env(env)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", [WHEELS, OPNAV_WHEELS])
def test_a_zero_residual_on_a_wheel_law_is_exactly_that_law_in_closed_loop(env_id: str) -> None:
    pd = _law(MRPFeedback, env_id)
    ro_pd, m_pd = evaluate(pd, env_id, range(3))
    ro_res, m_res = evaluate(ResidualPolicy(pd, ConstantPolicy(np.zeros(4)), ResidualConfig()), env_id, range(3))
    assert ro_pd.wheel_torques is not None and ro_pd.wheel_torques.shape == (300, 3, 4)
    np.testing.assert_array_equal(ro_res.wheel_torques, ro_pd.wheel_torques)
    for key in m_pd:
        np.testing.assert_array_equal(m_res[key], m_pd[key])


def test_the_residual_on_wheels_adds_one_scheduled_entry_per_wheel() -> None:
    env = gym.make(WHEELS)
    obs, _ = env.reset(seed=3)  # a large initial error: the schedule is 1
    pd, cfg = MRPFeedback.from_env(env), ResidualConfig(scale=0.5)
    base, _ = pd.predict(obs)
    res = np.array([0.2, -0.4, 0.1, 0.3], dtype=np.float32)
    action, _ = residual_step(obs, res, pd, cfg)
    assert action.shape == (1, 4)
    np.testing.assert_allclose(action[0], np.clip(base + 0.5 * res, -1, 1), atol=1e-6)
    with pytest.raises(ValueError, match="one per wheel"):
        residual_step(obs, np.zeros(3), pd, cfg)
    steering = MRPSteering.from_env(env, K1=0.5, omega_max=0.05, P=5.0)
    a_steer, state = residual_step(obs, res, steering, ResidualConfig(base="steering"))
    assert a_steer.shape == (1, 4) and state is not None
    env.close()


def test_the_training_wrapper_serves_wheel_envs() -> None:
    pd, cfg = _law(MRPFeedback), ResidualConfig()
    plain = make_training_env(WHEELS, 2, seed=4)
    wrapped = make_training_env(WHEELS, 2, seed=4, residual=(pd, cfg))
    assert wrapped.action_space.shape == (4,)
    obs_p, obs_w = plain.reset(), wrapped.reset()
    for _ in range(4):
        action, _ = pd.predict(obs_p)
        obs_p, r_p, _, _ = plain.step(action)
        obs_w, r_w, _, _ = wrapped.step(np.zeros((2, 4), np.float32))
        np.testing.assert_array_equal(obs_w, obs_p)
        np.testing.assert_array_equal(r_w, r_p)
    plain.close()
    wrapped.close()


def test_wheel_effort_chatter_and_saturation_are_the_motor_torques() -> None:
    pd = _law(MRPFeedback)
    ro, m = evaluate(pd, WHEELS, range(2))
    u, limit = ro.wheel_torques, ro.wheel_max_torque
    np.testing.assert_allclose(m["control_effort"], np.abs(u).sum(axis=(0, 2)) * ro.control_period, rtol=1e-12)
    du = np.abs(np.diff(u, axis=0, prepend=np.zeros_like(u[:1]))) / limit
    np.testing.assert_allclose(m["chatter"], du[150:].mean(axis=0).max(axis=1), rtol=1e-12)
    at_limit = (np.abs(ro.wheel_speeds) >= 0.999 * ro.wheel_max_speed).any(axis=2).mean(axis=0)
    np.testing.assert_array_equal(m["wheel_speed_saturation"], at_limit)
    assert np.all(m["wheel_speed_saturation"] > 0.0)  # the default wheels saturate under PD (README "Reaction wheels")
    w = wheel_summary(ro)
    assert w is not None and 0.0 < w["speed_saturation"] == pytest.approx(float(at_limit.mean()))
    assert w["peak_speed_fraction"] >= 0.999


def test_torque_mode_rollouts_have_no_wheel_metrics() -> None:
    env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    pd = MRPFeedback.from_env(env)
    env.close()
    ro, m = evaluate(pd, "AttitudeGym/OrbitAxisSpin-v0", range(1))
    assert ro.wheel_torques is None and "wheel_speed_saturation" not in m
    assert wheel_summary(ro) is None
    assert set(episode_metrics(ro)) == set(m)


def test_the_report_adds_the_residual_base_column_and_wheel_lines_only_where_they_differ() -> None:
    pd = _law(MRPFeedback, OPNAV_WHEELS, observe_error_integral=True)
    baselines = {"pd": pd, "steering": object()}
    run = read_config(Path(__file__).resolve().parents[1] / "pretrained" / "residual_ppo_OpNavPointWheels-v0")
    assert residual_base(replace(run, kind="residual", residual={"base": "pd"}), baselines) is None
    assert residual_base(replace(run, kind="pure", residual=None), baselines) is None
    base = residual_base(replace(run, kind="residual", residual={"base": "pd", "integral_gain": 0.01}), baselines)
    assert isinstance(base, MRPFeedback) and base.Ki == 0.01 and base.wheels is not None
    cmp = compare({"agent": pd, "pd": pd, "base": base}, OPNAV_WHEELS, range(2), {"observe_error_integral": True})
    lines = wheel_lines(cmp)
    assert len(lines) == 3 and lines[2].startswith("- base: a wheel at its speed limit")


def test_wheel_tuning_uses_the_laws_inertia_and_the_wheels_torque_authority() -> None:
    env = gym.make(WHEELS)
    sc = env.unwrapped
    _, inertia = wheel_setup(sc)
    assert not np.allclose(inertia, sc.inertia)  # [I_env] - sum Js g g^T
    authority = torque_authority(sc)
    np.testing.assert_allclose(authority, sc.wheel_max_torque @ np.abs(sc.wheel_axes), rtol=1e-12)
    assert np.all(authority < sc.max_torque)  # the unused torque-mode limit is not what bounds the integral
    point = {"settling_time": 25.0, "damping_ratio": 0.7, "omega_max_deg": 8.0, "integral_time": 10.0}
    g = STEERING.gains(sc, point)
    assert g["integral_limit"] * g["Ki"] == pytest.approx(INTEGRAL_TORQUE_FRACTION * authority.min(), rel=1e-12)
    from attitude_gym.agents.control.mrp_feedback import gains_from_settling_time

    assert PD.gains(sc, {"settling_time": 30.0, "damping_ratio": 0.9}) == dict(
        zip("KP", gains_from_settling_time(inertia, 30.0, 0.9), strict=True)
    )
    assert STEERING.axes_for(sc) is STEERING.wheel_axes and STEERING.axes_for(gym.make("AttitudeGym/OrbitAxisSpin-v0")) is STEERING.axes
    assert PD.axes_for(sc) is PD.axes
    env.close()


def test_a_run_records_the_registered_env_kwargs() -> None:
    assert registered_env_kwargs(WHEELS) == {"actuator": "wheels"}
    assert registered_env_kwargs("AttitudeGym/OrbitAxisSpin-v0") == {}
    assert registered_env_kwargs("no/such-v0") == {}
