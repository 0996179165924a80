"""Residual RL on the PD law: the composition formula, its gain schedule, and the training and evaluation paths that share it."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy, ResidualVectorWrapper, gain_schedule, residual_action
from attitude_gym.agents.evaluation import evaluate
from attitude_gym.agents.runs.sb3_backend import make_training_env

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
OPNAV = "AttitudeGym/OpNavPoint-v0"


class ConstantPolicy:
    """A stand-in for a trained residual: the same action for every observation."""

    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, dtype=np.float32)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        return (np.broadcast_to(self.action, (*obs.shape[:-1], 3)).copy(), state)


def _pd(env_id: str = ORBIT) -> MRPFeedback:
    env = gym.make(env_id)
    pd = MRPFeedback.from_env(env, settling_time=30.0)
    env.close()
    return pd


def _obs_for(sigma_BR, omega_BR_B, omega_RN_B=(0.0, 0.0, 0.0)) -> np.ndarray:
    """A raw observation (18 entries, hybrid scaling) of the given guidance errors."""
    from attitude_gym.guidance.messages import AttGuidMsg

    g = AttGuidMsg(np.atleast_2d(sigma_BR), np.atleast_2d(omega_BR_B), np.atleast_2d(omega_RN_B), np.zeros((1, 3)))
    return _pd().observation_scaling.encode(g).astype(np.float32)


def test_gain_schedule_is_zero_at_the_reference_quadratic_near_it_and_one_far_from_it() -> None:
    pd, cfg = _pd(), ResidualConfig(gate_angle_deg=1.0, gate_rate=0.002)
    assert gain_schedule(_obs_for((0, 0, 0), (0, 0, 0)), pd, cfg)[0] == 0.0
    small = math.tan(math.radians(0.1) / 4)  # 0.1 deg about x: g = (0.1 / 1)^2
    assert gain_schedule(_obs_for((small, 0, 0), (0, 0, 0)), pd, cfg)[0] == pytest.approx(0.01, rel=1e-5)
    assert gain_schedule(_obs_for((0, 0, 0), (0, 0.001, 0)), pd, cfg)[0] == pytest.approx(0.25, rel=1e-5)
    assert gain_schedule(_obs_for((0.3, 0, 0), (0, 0, 0)), pd, cfg)[0] == 1.0
    assert gain_schedule(_obs_for((0, 0, 0), (0.1, 0, 0)), pd, cfg)[0] == 1.0
    floor = ResidualConfig(gate_floor=0.1)
    assert gain_schedule(_obs_for((0, 0, 0), (0, 0, 0)), pd, floor)[0] == pytest.approx(0.1)
    assert gain_schedule(_obs_for((0.3, 0, 0), (0, 0, 0)), pd, floor)[0] == pytest.approx(1.0)
    np.testing.assert_array_equal(gain_schedule(_obs_for((0, 0, 0), (0, 0, 0)), pd, ResidualConfig(gate_angle_deg=None)), [1.0])


def test_residual_action_is_pd_plus_the_scaled_scheduled_residual_clipped() -> None:
    pd = _pd()
    rng = np.random.default_rng(0)
    venv = gym.make_vec(ORBIT, num_envs=8, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=3)
    venv.close()
    res = rng.uniform(-1.5, 1.5, (8, 3))
    for cfg in (ResidualConfig(), ResidualConfig(scale=0.3, gate_angle_deg=None), ResidualConfig(gate_floor=0.2)):
        expected = np.clip(pd.predict(obs)[0] + cfg.scale * gain_schedule(obs, pd, cfg)[:, None] * np.clip(res, -1, 1), -1, 1)
        np.testing.assert_allclose(residual_action(obs, res, pd, cfg), expected, atol=1e-7)
    # zero residual: exactly the PD action; at the reference any residual is ignored
    np.testing.assert_array_equal(residual_action(obs, np.zeros((8, 3)), pd, ResidualConfig()), pd.predict(obs)[0])
    at_ref = _obs_for((0, 0, 0), (0, 0, 0), (0.001, 0.002, 0.0))
    np.testing.assert_array_equal(residual_action(at_ref, np.ones((1, 3)), pd, ResidualConfig()), pd.predict(at_ref)[0])


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"scale": 0}, "scale must be a positive"),
        ({"gate_angle_deg": -1.0}, "gate_angle_deg must be a positive"),
        ({"gate_rate": float("nan")}, "gate_rate must be a positive"),
        ({"gate_floor": 1.0}, r"gate_floor must be a number in \[0, 1\)"),
        ({"scale": "1"}, "scale must be a positive"),
        ({"gain": 1.0}, r"unknown residual settings \['gain'\]"),
    ],
)
def test_bad_residual_settings_are_named(settings: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ResidualConfig.from_dict(settings)


@pytest.mark.parametrize("env_id", [ORBIT, OPNAV])
def test_a_zero_residual_policy_is_exactly_the_pd_baseline_in_closed_loop(env_id: str) -> None:
    pd = _pd(env_id)
    policy = ResidualPolicy(pd, ConstantPolicy(np.zeros(3)), ResidualConfig())
    ro_pd, m_pd = evaluate(pd, env_id, range(4))
    ro_res, m_res = evaluate(policy, env_id, range(4))
    np.testing.assert_array_equal(ro_res.torque_B, ro_pd.torque_B)
    for key in m_pd:
        np.testing.assert_array_equal(m_res[key], m_pd[key])


def test_the_schedule_keeps_pd_precision_and_smoothness_under_a_biased_residual() -> None:
    """A residual with a constant bias would offset the equilibrium; the schedule removes it at the reference.

    The bias (0.03 of the limit per axis) is below PD's restoring torque at the schedule's edge
    (K tan(1 deg / 4) = 0.077 of the limit), so the reference is the only equilibrium near it.
    """
    pd = _pd()
    biased = ConstantPolicy(np.array([0.03, -0.03, 0.03]))
    _, m_pd = evaluate(pd, ORBIT, range(6))
    _, m_gated = evaluate(ResidualPolicy(pd, biased, ResidualConfig()), ORBIT, range(6))
    _, m_plain = evaluate(ResidualPolicy(pd, biased, ResidualConfig(gate_angle_deg=None)), ORBIT, range(6))
    assert np.all(m_gated["steady_state_rms_error_deg"] < 2.0 * m_pd["steady_state_rms_error_deg"])
    assert np.all(m_gated["chatter"] < 1e-3)
    assert np.all(m_plain["steady_state_rms_error_deg"] > 0.3)  # 0.3 of the limit against K: a degree-level offset


def test_training_wrapper_sends_the_composed_action_to_the_env() -> None:
    pd, cfg = _pd(), ResidualConfig(scale=0.5)
    plain = make_training_env(ORBIT, 3, seed=7)
    wrapped = make_training_env(ORBIT, 3, seed=7, residual=(pd, cfg))
    assert isinstance(wrapped.venv.vector_env, ResidualVectorWrapper)  # on the native env, under SB3's adapter and VecMonitor
    obs_plain, obs = plain.reset(), wrapped.reset()
    np.testing.assert_array_equal(obs, obs_plain)
    rng = np.random.default_rng(2)
    for _ in range(5):
        res = rng.uniform(-1, 1, (3, 3)).astype(np.float32)
        composed = residual_action(obs, res, pd, cfg)
        obs_plain, r_plain, _, _ = plain.step(composed)
        obs, r, _, _ = wrapped.step(res)
        np.testing.assert_array_equal(obs, obs_plain)
        np.testing.assert_array_equal(r, r_plain)
    plain.close()
    wrapped.close()


def test_training_wrapper_needs_a_reset() -> None:
    wrapped = ResidualVectorWrapper(gym.make_vec(ORBIT, num_envs=2, vectorization_mode="vector_entry_point"), _pd(), ResidualConfig())
    with pytest.raises(RuntimeError, match="reset"):
        wrapped.step(np.zeros((2, 3)))
    wrapped.close()


def test_the_integral_gain_makes_the_base_law_a_pid_on_the_env_integral() -> None:
    env = gym.make(OPNAV, observe_error_integral=True)
    pd = MRPFeedback.from_env(env)
    cfg = ResidualConfig(integral_gain=0.02)
    base = cfg.base_law(pd)
    assert base.Ki == 0.02 and ResidualConfig().base_law(pd) is pd
    obs, _ = env.reset(seed=0)
    for _ in range(30):  # with a zero residual the composed action is the PID's, in closed loop
        action = residual_action(obs, np.zeros(3), base, cfg)[0]
        np.testing.assert_array_equal(action, base.predict(obs)[0])
        obs, *_ = env.step(action)
    assert ResidualPolicy(pd, ConstantPolicy(np.zeros(3)), cfg).base.Ki == 0.02
    with pytest.raises(ValueError, match="integral_gain must be a finite number >= 0"):
        ResidualConfig(integral_gain=-1.0)
    env.close()


def _steering(env_id: str = ORBIT, Ki: float = 0.05):
    from attitude_gym.agents.control.mrp_steering import MRPSteering

    env = gym.make(env_id)
    law = MRPSteering.from_env(env, Ki=Ki, integral_limit=0.5)
    env.close()
    return law


def test_a_zero_residual_on_the_steering_base_is_exactly_steering_with_its_integral_in_closed_loop() -> None:
    steering = _steering()
    cfg = ResidualConfig(base="steering")
    seeds = range(40, 44)
    ro_res, _ = evaluate(ResidualPolicy(steering, ConstantPolicy(np.zeros(3)), cfg), ORBIT, seeds)
    ro_steer, _ = evaluate(steering, ORBIT, seeds)
    np.testing.assert_array_equal(ro_res.torque_B, ro_steer.torque_B)
    # the integral matters on these seeds: dropping the state each step changes the torques
    policy = ResidualPolicy(steering, ConstantPolicy(np.zeros(3)), cfg)

    class Forgetful:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return policy.predict(observation, state=None, episode_start=episode_start, deterministic=deterministic)

    ro_forgetful, _ = evaluate(Forgetful(), ORBIT, seeds)
    assert not np.allclose(ro_forgetful.torque_B, ro_res.torque_B, atol=1e-6)


def test_training_wrapper_carries_a_stateful_base_and_restarts_it_after_an_autoreset() -> None:
    steering = _steering()
    cfg = ResidualConfig(base="steering")
    venv = make_training_env(ORBIT, 2, seed=5, residual=(steering, cfg))
    plain = make_training_env(ORBIT, 2, seed=5)
    obs_w, obs_p = venv.reset(), plain.reset()
    state, starts, resets = None, np.ones(2, dtype=bool), 0
    for _ in range(305):  # across the 300-step time limit: an autoreset mid-run
        np.testing.assert_array_equal(obs_w, obs_p)
        action, state = steering.predict(obs_p, state=state, episode_start=starts)
        obs_w, _, done_w, _ = venv.step(np.zeros((2, 3), np.float32))
        obs_p, _, starts, _ = plain.step(action)
        np.testing.assert_array_equal(done_w, starts)
        resets += int(starts.any())
    assert resets == 1
    venv.close()
    plain.close()


@pytest.mark.parametrize(
    ("settings", "match"),
    [({"base": "lqr"}, "residual base must be one of"), ({"base": "steering", "integral_gain": 0.01}, "steering base tunes its own")],
)
def test_bad_residual_base_settings_are_named(settings: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ResidualConfig.from_dict(settings)
