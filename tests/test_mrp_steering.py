"""MRP steering + rate servo (agents.MRPSteering): properties of its equations, its state as a policy, bad input, closed loop."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents.control.mrp_feedback import MRPFeedback, gains_from_settling_time
from attitude_gym.agents.control.mrp_steering import MRPSteering, steering_gains_from_settling_time, steering_rate_command
from attitude_gym.agents.evaluation import evaluate
from attitude_gym.guidance.kinematics import mrp_rate
from attitude_gym.guidance.messages import AttGuidMsg

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
INERTIA = np.array([[10.0, 0.2, -0.1], [0.2, 9.0, 0.15], [-0.1, 0.15, 7.0]])


def _controller(**kw) -> MRPSteering:
    args = {"K1": 0.3, "omega_max": 0.05, "P": 5.0, "inertia": INERTIA, "K3": 0.5, "Ki": 0.2, "integral_limit": 0.01, "dt": 1.0}
    return MRPSteering(**{**args, **kw})


def _random_guid(rng: np.random.Generator, n: int) -> AttGuidMsg:
    sigma = rng.normal(size=(n, 3))
    sigma *= rng.uniform(0.0, 1.0, (n, 1)) / np.linalg.norm(sigma, axis=1, keepdims=True)
    return AttGuidMsg(sigma, rng.normal(size=(n, 3)) * 0.05, rng.normal(size=(n, 3)) * 0.02, rng.normal(size=(n, 3)) * 1e-3)


# ------------------------------------------------------------------------- the outer loop
def test_rate_command_never_exceeds_omega_max_and_approaches_it() -> None:
    rng = np.random.default_rng(0)
    sigma = rng.uniform(-1.0, 1.0, (2000, 3))
    for K1, K3, w in ((0.1, 0.0, 0.02), (5.0, 3.0, 0.01), (100.0, 50.0, 0.1)):
        omega, _ = steering_rate_command(sigma, K1, K3, w)
        assert np.all(np.abs(omega) < w)
        assert np.all(np.sign(omega) == -np.sign(sigma))  # toward the reference on every axis
    big, _ = steering_rate_command([1.0, -1.0, 0.5], 1e4, 0.0, 0.03)
    np.testing.assert_allclose(np.abs(big), 0.03, rtol=1e-4)  # a stiff law saturates at omega_max


def test_rate_command_is_linear_with_slope_K1_at_small_errors() -> None:
    sigma = np.array([1e-7, -2e-7, 3e-7])
    omega, _ = steering_rate_command(sigma, 0.4, 2.0, 0.05)
    np.testing.assert_allclose(omega, -0.4 * sigma, rtol=1e-9)


def test_feedforward_is_the_derivative_of_the_command_along_the_commanded_motion() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        sigma = rng.uniform(-0.6, 0.6, 3)
        K1, K3, w = rng.uniform(0.05, 1.0), rng.uniform(0.0, 2.0), rng.uniform(0.01, 0.1)
        omega, omega_p = steering_rate_command(sigma, K1, K3, w)
        sigma_dot, h = mrp_rate(sigma, omega), 1e-4  # the MRP moving with the commanded rate
        plus, _ = steering_rate_command(sigma + h * sigma_dot, K1, K3, w)
        minus, _ = steering_rate_command(sigma - h * sigma_dot, K1, K3, w)
        np.testing.assert_allclose(omega_p, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-12)
        _, none = steering_rate_command(sigma, K1, K3, w, feedforward=False)
        np.testing.assert_array_equal(none, 0.0)


def test_zero_error_on_a_resting_reference_commands_zero_torque() -> None:
    zero = AttGuidMsg(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    for ff in (False, True):
        ctrl = _controller(ignore_outer_loop_feedforward=not ff)
        for _ in range(5):  # the integral stays at zero too
            np.testing.assert_array_equal(ctrl.torque(zero), 0.0)
        np.testing.assert_array_equal(ctrl.integral, 0.0)
    # a rotating reference needs exactly its own feed-forward torque, the rigid-body equation at the reference rate
    rng = np.random.default_rng(2)
    w, dw = rng.normal(size=3) * 0.02, rng.normal(size=3) * 1e-3
    u = _controller(ignore_outer_loop_feedforward=True).torque(AttGuidMsg(np.zeros(3), np.zeros(3), w, dw))
    np.testing.assert_allclose(u, INERTIA @ dw + np.cross(w, INERTIA @ w), rtol=1e-12)


def test_linear_regime_is_the_pd_law_with_K_equal_to_P_K1() -> None:
    K1, P = steering_gains_from_settling_time(INERTIA, 30.0, 0.8)
    K, P_pd = gains_from_settling_time(INERTIA, 30.0, 0.8)
    assert (P_pd, pytest.approx(K, rel=1e-15)) == (P, K1 * P)
    steer = MRPSteering(K1, 0.05, P, INERTIA, ignore_outer_loop_feedforward=True)
    pd = MRPFeedback(K, P, INERTIA)
    guid = AttGuidMsg([1e-6, -2e-6, 5e-7], [3e-7, 1e-7, -2e-7], np.zeros(3), np.zeros(3))  # resting reference
    u_pd, u_steer = pd.torque(guid), steer.torque(guid)
    np.testing.assert_allclose(u_steer, u_pd, rtol=0, atol=1e-5 * np.abs(u_pd).max())
    # what is left is second order: the servo's gyroscopic term on the commanded rate, omega_BastN_B x [I] omega_BN_B
    # (3e-12 N m here), and the arctan's cubic term (P (pi K1 sigma / (2 omega_max))^3 / 3 ... = 5e-16 N m)
    omega_ast, _ = steer.rate_command(guid)
    np.testing.assert_allclose(u_steer - u_pd, np.cross(omega_ast, INERTIA @ guid.omega_BR_B), rtol=0, atol=1e-15)


# ------------------------------------------------------------------------- the integral
def test_integral_accumulates_dt_times_the_rate_error_from_the_second_call_and_is_bounded() -> None:
    ctrl = _controller(Ki=0.5, integral_limit=0.03, dt=0.5, omega_max=0.05)
    guid = AttGuidMsg(np.zeros(3), [0.004, -0.02, 0.0], np.zeros(3), np.zeros(3))  # sigma = 0: command 0, error = omega_BR_B
    ctrl.torque(guid)
    np.testing.assert_array_equal(ctrl.integral, 0.0)  # the first call of an episode does not integrate (Basilisk: dt = 0)
    ctrl.torque(guid)
    np.testing.assert_allclose(ctrl.integral, 0.5 * np.array([0.004, -0.02, 0.0]), rtol=1e-15)
    for _ in range(20):  # x reaches the limit after 15 integrating calls, y after 3
        u = ctrl.torque(guid)
    np.testing.assert_allclose(ctrl.integral, [0.03, -0.03, 0.0], rtol=1e-15)  # the y axis is held at the limit, x reached it
    np.testing.assert_allclose(u, -(5.0 * np.array([0.004, -0.02, 0.0]) + 0.5 * ctrl.integral), rtol=1e-12)
    ctrl.reset()
    ctrl.torque(guid)
    np.testing.assert_array_equal(ctrl.integral, 0.0)
    off = _controller(Ki=0.0)
    for _ in range(3):
        off.torque(guid)
    np.testing.assert_array_equal(off.integral, 0.0)


def test_torque_keeps_one_integral_per_batch_and_refuses_another_batch_without_reset() -> None:
    ctrl = _controller()
    rng = np.random.default_rng(3)
    ctrl.torque(_random_guid(rng, 4))
    with pytest.raises(ValueError, match=r"call reset\(\) before switching"):
        ctrl.torque(_random_guid(rng, 5))
    ctrl.reset()
    assert ctrl.torque(_random_guid(rng, 5)).shape == (5, 3)


# ------------------------------------------------------------------------- the policy form
@pytest.fixture
def env_controller():
    venv = gym.make_vec(ORBIT, num_envs=5, vectorization_mode="vector_entry_point")
    ctrl = MRPSteering.from_env(venv, Ki=0.3, integral_limit=0.05)
    yield venv, ctrl
    venv.close()


def test_predict_carries_the_integral_as_state_and_equals_the_stateful_form(env_controller) -> None:
    venv, ctrl = env_controller
    obs, _ = venv.reset(seed=4)
    state, start = None, np.ones(5, dtype=bool)
    for _ in range(20):
        guid = ctrl.observation_scaling.decode(obs)
        expected = np.clip(ctrl.torque(guid) / ctrl.max_torque, -1.0, 1.0).astype(np.float32)
        action, state = ctrl.predict(obs, state, start)
        np.testing.assert_array_equal(action, expected)
        np.testing.assert_array_equal(state, ctrl.integral)
        start[:] = False
        obs, *_ = venv.step(action)
    assert np.abs(state).max() > 0.0


def test_predict_resets_the_rows_where_an_episode_starts(env_controller) -> None:
    venv, ctrl = env_controller
    obs, _ = venv.reset(seed=5)
    _, state = ctrl.predict(obs)
    for _ in range(5):
        obs, *_ = venv.step(ctrl.predict(obs, state)[0])
        action, state = ctrl.predict(obs, state)
    assert np.all(np.abs(state).max(axis=1) > 0)
    start = np.array([False, True, False, False, True])
    action, new = ctrl.predict(obs, state, start)
    fresh_action, fresh = ctrl.predict(obs[start])  # no state: every row starts
    np.testing.assert_array_equal(new[start], 0.0)
    np.testing.assert_array_equal(fresh, 0.0)
    np.testing.assert_array_equal(action[start], fresh_action)
    kept_action, kept = ctrl.predict(obs[~start], state[~start], np.zeros(3, dtype=bool))
    np.testing.assert_array_equal(new[~start], kept)
    np.testing.assert_array_equal(action[~start], kept_action)


def test_batch_rows_equal_per_row_calls(env_controller) -> None:
    venv, ctrl = env_controller
    obs, _ = venv.reset(seed=6)
    state = None
    for _ in range(8):
        action, new = ctrl.predict(obs, state)
        for i in range(5):
            a_i, s_i = ctrl.predict(obs[i], None if state is None else state[i])
            assert a_i.shape == (3,) and s_i.shape == (3,)
            np.testing.assert_array_equal(a_i, action[i])
            np.testing.assert_array_equal(s_i, new[i])
        state = new
        obs, *_ = venv.step(action)


def test_closed_loop_slews_at_the_rate_limit_and_settles() -> None:
    env = gym.make(ORBIT)
    ctrl = MRPSteering.from_env(env, omega_max=math.radians(3.0))
    env.close()
    ro, m = evaluate(ctrl, ORBIT, range(8))
    assert ro.attitude_error_deg[0].max() > 90.0
    assert np.all(m["success"] == 1.0) and np.all(m["final_attitude_error_deg"] < 0.01), m["final_attitude_error_deg"]
    # the slew proceeds at about the commanded limit: the error falls by at most ~omega_max per second on the worst axis
    drop = -np.diff(ro.attitude_error_deg, axis=0)
    assert drop[20:].max() < math.sqrt(3) * 3.0 * 1.1


# ------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"K1": 0.0}, "K1 must be positive"),
        ({"K1": "0.3"}, "K1 must be a real number"),
        ({"omega_max": -0.1}, "omega_max must be positive"),
        ({"omega_max": math.inf}, "omega_max must be finite"),
        ({"P": 0.0}, "P must be positive"),
        ({"K3": -1.0}, "K3 must be non-negative"),
        ({"Ki": -0.1}, "Ki must be non-negative"),
        ({"integral_limit": 0.0}, r"integral_limit \(math.inf: no limit\) must be positive"),
        ({"integral_limit": math.nan}, "integral_limit"),
        ({"dt": 0.0}, "dt must be positive"),
        ({"inertia": np.eye(2)}, r"inertia must have shape \(3, 3\)"),
        ({"known_torque_B": [0.0, 1.0]}, r"known_torque_B must have shape \(3,\)"),
        ({"max_torque": -0.05}, "max_torque must be positive on every axis"),
        ({"ignore_outer_loop_feedforward": 1}, "ignore_outer_loop_feedforward must be True or False"),
        ({"observation_scaling": "hybrid"}, "observation_scaling must be an envs.observation.ObservationScaling"),
    ],
)
def test_bad_parameters_are_clear_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _controller(**kwargs)


def test_bad_calls_are_clear_errors(env_controller) -> None:
    venv, ctrl = env_controller
    obs, info = venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"state must be the integral returned by the previous predict call, shape \(5, 3\)"):
        ctrl.predict(obs, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"state \(the rate-error integral \[rad\]\) must be finite"):
        ctrl.predict(obs, np.full((5, 3), np.nan))
    with pytest.raises(ValueError, match=r"episode_start must hold one flag per observation row"):
        ctrl.predict(obs, None, np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match=r"observation must have shape"):
        ctrl.predict(obs[:, :5])
    with pytest.raises(ValueError, match="guid must be an AttGuidMsg"):
        ctrl.torque(obs)
    bare = MRPSteering(0.3, 0.05, 5.0, INERTIA)  # no max_torque: torques only
    with pytest.raises(ValueError, match=r"predict\(\) needs max_torque .* MRPSteering.from_env"):
        bare.predict(obs)
    with pytest.raises(ValueError, match=r"action\(\) needs max_torque"):
        bare.action(AttGuidMsg.from_info(info))
    assert MRPSteering(0.3, 0.05, 5.0, INERTIA, integral_limit=math.inf).integral_limit == math.inf
