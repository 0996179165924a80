"""Reaction wheels: the dynamics' invariants, the env options and their checks, the two wheel ids.

The match with Basilisk's wheel is ``tests/test_basilisk_wheels.py``; here the properties that hold without it.
"""

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.envs.core import DEFAULT_INERTIA
from attitude_gym.envs.dynamics import propagate_wheels
from attitude_gym.envs.validation import check_env_suite, check_vector_matches_single
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES, DEFAULT_WHEEL_INERTIA, DEFAULT_WHEEL_MAX_SPEED, DEFAULT_WHEEL_MAX_TORQUE
from attitude_gym.guidance.kinematics import mrp_to_dcm

SPIN_WHEELS, POINT_WHEELS = envs.WHEEL_ENV_IDS
JS = np.full(4, DEFAULT_WHEEL_INERTIA)


def _momentum_N(sigma, omega, speeds, axes=DEFAULT_WHEEL_AXES, js=JS, inertia=DEFAULT_INERTIA):
    """Total angular momentum in N components [N m s]: [NB] ([I] omega + sum Js Omega g)."""
    return mrp_to_dcm(sigma).T @ (inertia @ omega + axes.T @ (js * speeds))


# ------------------------------------------------------------------------------ dynamics
def test_momentum_is_conserved_to_round_off_without_external_torque():
    rng = np.random.default_rng(3)
    sigma, omega, speeds = np.array([0.2, -0.4, 0.1]), np.array([0.02, -0.01, 0.015]), rng.uniform(-300, 300, 4)
    H0 = _momentum_N(sigma, omega, speeds)
    for k in range(200):  # random motor torques are internal: H_N stays; with none it stays too
        command = np.zeros(4) if k < 100 else rng.uniform(-0.01, 0.01, 4)
        sigma, omega, speeds, _ = propagate_wheels(sigma, omega, speeds, command, DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 1.0, 0.1)
        H = _momentum_N(sigma, omega, speeds)
        assert np.abs(H - H0).max() < 1e-13 * np.linalg.norm(H0) * (k + 1), (k, H - H0)


def test_momentum_changes_by_the_external_torque():
    L_B = np.array([1e-3, -2e-3, 5e-4])  # constant in B
    sigma, omega, speeds = np.array([0.1, 0.2, -0.3]), np.array([0.01, 0.0, -0.02]), np.array([100.0, -50.0, 20.0, 0.0])
    for _ in range(10):
        H0, BN0 = _momentum_N(sigma, omega, speeds), mrp_to_dcm(sigma)
        sigma1, omega1, speeds1, _ = propagate_wheels(
            sigma, omega, speeds, np.full(4, 0.005), DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 0.1, 0.1, extra_torque_B=L_B
        )
        expected = 0.1 * 0.5 * (BN0.T + mrp_to_dcm(sigma1).T) @ L_B  # trapezoid of [NB] L_B over one 0.1 s step
        dH = _momentum_N(sigma1, omega1, speeds1) - H0
        assert np.abs(dH - expected).max() < 1e-3 * np.linalg.norm(expected), (dH, expected)
        sigma, omega, speeds = sigma1, omega1, speeds1


def test_motor_torque_is_clipped_at_its_limit():
    args = (np.zeros(3), np.zeros(3), np.zeros(4))
    _, _, speeds, applied = propagate_wheels(
        *args, [0.5, -0.5, 0.001, 0.0], DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 1.0, 0.1, wheel_max_torque=0.01
    )
    np.testing.assert_array_equal(applied, [0.01, -0.01, 0.001, 0.0])
    _, _, ref_speeds, _ = propagate_wheels(*args, [0.01, -0.01, 0.001, 0.0], DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 1.0, 0.1)
    np.testing.assert_array_equal(speeds, ref_speeds)


def test_a_wheel_at_its_speed_limit_gets_no_torque_that_spins_it_further():
    w_max = 600.0
    speeds0 = np.array([w_max, -w_max, w_max, 0.5 * w_max])
    command = np.array([0.01, -0.01, -0.01, 0.01])  # wheels 0, 1 pushed beyond; wheel 2 braked; wheel 3 free
    sigma, omega, speeds, applied = propagate_wheels(
        np.zeros(3), np.zeros(3), speeds0, command, DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 0.1, 0.1, wheel_max_speed=w_max
    )
    np.testing.assert_array_equal(applied, [0.0, 0.0, -0.01, 0.01])
    # over a long push every wheel stays within one RK4 step's worth of speed change of its limit
    speeds, omega, sigma = speeds0, np.zeros(3), np.zeros(3)
    for _ in range(60):  # wheel 1 needs about 40 s from -w_max to +w_max
        sigma, omega, speeds, applied = propagate_wheels(
            sigma, omega, speeds, np.full(4, 0.01), DEFAULT_INERTIA, DEFAULT_WHEEL_AXES, JS, 1.0, 0.1, wheel_max_speed=w_max
        )
        assert np.all(speeds <= w_max + 0.1 * 0.01 / JS + 1e-6)
    assert np.all(speeds >= w_max * 0.99)  # all four ended at the limit


# ------------------------------------------------------------------------------ the envs
@pytest.mark.parametrize("env_id", envs.WHEEL_ENV_IDS)
def test_wheel_ids_pass_check_env_suite(env_id):
    check_env_suite(env_id, n_steps=2000)


def test_opnav_search_on_wheels_passes_check_env_suite():
    check_env_suite("AttitudeGym/OpNavSearch-v0", actuator="wheels", n_steps=1000, max_initial_wheel_speed=300.0)


@pytest.mark.parametrize("env_id", envs.WHEEL_ENV_IDS)
def test_vector_env_equals_single_envs_bit_for_bit(env_id):
    kwargs = {"max_initial_wheel_speed": 400.0, "disturbance_torque_std": 1e-3, "observe_action": True, "observe_error_integral": True}
    check_vector_matches_single(env_id, atol=0.0, **kwargs)


def test_parallel_wheel_step_equals_the_serial_one():
    n = 300  # above attitude_gym.envs.step.PARALLEL_MIN_ENVS
    vec = gym.make_vec(SPIN_WHEELS, num_envs=n, vectorization_mode="vector_entry_point", max_initial_wheel_speed=500.0)
    core = vec.unwrapped.core
    serial, _ = type(core).kernels.step(core.actuator, core.actuator_model.advance_block)
    vec.reset(seed=1)
    x, y, obs = core._x.copy(), core._y.copy(), core._obs.copy()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.5, 1.5, (n, 4))
    vec.step(actions)
    x_par, y_par = core._x.copy(), core._y.copy()
    core._x[:], core._y[:] = x, y
    steps = np.zeros(n, dtype=np.int64)  # the step counts before the step
    assert serial(core._x, core._p, core._y, core._keys, steps, core._cfg, core._ix, actions, obs) == 0
    np.testing.assert_array_equal(core._x, x_par)
    np.testing.assert_array_equal(core._y, y_par)
    vec.close()


def test_wheel_env_spaces_info_and_nominal_contract():
    env = gym.make(SPIN_WHEELS)
    vec = gym.make_vec(POINT_WHEELS, num_envs=3, vectorization_mode="vector_entry_point")
    for e, obs_dim in ((env.unwrapped, 22), (vec.unwrapped, 23)):
        assert e.actuator == "wheels"
        np.testing.assert_array_equal(e.wheel_axes, DEFAULT_WHEEL_AXES)
        assert e.wheel_axes.dtype == np.float64 and e.wheel_axes.shape == (4, 3)
        np.testing.assert_array_equal(e.wheel_inertia, JS)
        np.testing.assert_array_equal(e.wheel_max_torque, np.full(4, DEFAULT_WHEEL_MAX_TORQUE))
        np.testing.assert_array_equal(e.wheel_max_speed, np.full(4, DEFAULT_WHEEL_MAX_SPEED))
        index, scale = e.wheel_speed_observation
        assert index == obs_dim - 4 and scale.shape == (4,)
    assert env.action_space.shape == (4,) and env.observation_space.shape == (22,)
    speeds = np.array([100.0, -200.0, 300.0, -50.0])
    obs, info = env.reset(seed=0, options={"wheel_speeds": speeds})
    index, scale = env.unwrapped.wheel_speed_observation
    np.testing.assert_allclose(obs[index:] * scale, speeds, rtol=1e-6)
    np.testing.assert_array_equal(info["wheel_speeds"], speeds)
    action = np.array([1.0, -0.5, 0.25, 3.0], dtype=np.float32)
    obs, _, _, _, info = env.step(action)
    np.testing.assert_array_equal(info["wheel_torques"], np.clip(action.astype(np.float64), -1, 1) * DEFAULT_WHEEL_MAX_TORQUE)
    np.testing.assert_allclose(info["torque_B"], -DEFAULT_WHEEL_AXES.T @ info["wheel_torques"], rtol=1e-14, atol=1e-18)
    np.testing.assert_allclose(obs[index:] * scale, info["wheel_speeds"], rtol=1e-6)
    np.testing.assert_array_equal(info["sigma_BN"], env.unwrapped.core.sigma_BN[0])
    np.testing.assert_array_equal(info["omega_BN_B"], env.unwrapped.core.omega_BN_B[0])
    for key in ("wheel_speeds", "wheel_torques", "torque_B", "sigma_BN", "omega_BN_B"):
        assert type(info[key]) is np.ndarray and info[key].dtype == np.float64
    _, vinfo = vec.reset(seed=0)
    assert vinfo["wheel_speeds"].shape == (3, 4) and vinfo["sigma_BN"].shape == (3, 3)
    env.close()
    vec.close()


def test_torque_mode_contract_and_info():
    env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    e = env.unwrapped
    assert e.actuator == "torque"
    assert e.wheel_axes is e.wheel_inertia is e.wheel_max_torque is e.wheel_max_speed is e.wheel_speed_observation is None
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(info["sigma_BN"], e.core.sigma_BN[0])
    assert "wheel_speeds" not in info
    env.close()


def test_initial_wheel_speeds_are_seeded_and_bounded():
    def speeds(seed):
        env = gym.make(SPIN_WHEELS, max_initial_wheel_speed=300.0)
        out = env.reset(seed=seed)[1]["wheel_speeds"]
        env.close()
        return out

    a, b = speeds(5), speeds(5)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 300.0) and not np.array_equal(a, speeds(6))
    # the torque mode's draws are the same with or without wheels (the wheels draw after them)
    s_wheels = gym.make(SPIN_WHEELS, max_initial_wheel_speed=300.0).reset(seed=5)[1]["sigma_BN"]
    s_torque = gym.make("AttitudeGym/OrbitAxisSpin-v0").reset(seed=5)[1]["sigma_BN"]
    np.testing.assert_array_equal(s_wheels, s_torque)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"actuator": "rw"}, r"actuator must be one of \('torque', 'wheels'\)"),
        ({"wheel_inertia": 1e-4}, r"wheel_inertia only apply with actuator='wheels'"),
        ({"actuator": "wheels", "wheel_axes": [[1, 0, 0], [0, 1, 0], [1, 1, 0]]}, r"wheel_axes must span 3D"),
        ({"actuator": "wheels", "wheel_axes": [[1, 0, 0], [0, 1, 0], [0, 0, 0]]}, r"wheel_axes\[2\] must be a non-zero vector"),
        ({"actuator": "wheels", "wheel_axes": [[1, 0, 0], [0, 1, 0], [0, 0, np.nan]]}, r"wheel_axes must be finite"),
        ({"actuator": "wheels", "wheel_axes": [[1, 0, 0], [0, 1, 0]]}, r"wheel_axes must have shape \(N, 3\) with 3 <= N <= 8"),
        ({"actuator": "wheels", "wheel_inertia": 0.0}, r"wheel_inertia must be in \[1e-07, 10\]"),
        ({"actuator": "wheels", "wheel_inertia": [1e-4] * 3}, r"wheel_inertia must be a scalar or have shape \(4,\)"),
        ({"actuator": "wheels", "wheel_max_torque": -1.0}, r"wheel_max_torque must be in \(0, 100\]"),
        ({"actuator": "wheels", "wheel_max_speed": np.inf}, r"wheel_max_speed"),
        ({"actuator": "wheels", "max_initial_wheel_speed": 1e3}, r"max_initial_wheel_speed must be in \[0, 628.3"),
        ({"actuator": "wheels", "wheel_inertia": 6.0}, r"inertia is the whole spacecraft's inertia, wheels included"),
        ({"actuator": "wheels", "max_torque_randomization": 0.1}, r"max_torque_randomization applies to actuator='torque' only"),
    ],
)
def test_wheel_arguments_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("AttitudeGym/OrbitAxisSpin-v0", **kwargs)


def test_wheel_speed_reset_option_is_checked():
    env = gym.make(SPIN_WHEELS)
    with pytest.raises(ValueError, match=r"options\['wheel_speeds'\] has shape \(3,\); give \(4,\)"):
        env.reset(options={"wheel_speeds": [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"options\['wheel_speeds'\] must be finite and within wheel_max_speed"):
        env.reset(options={"wheel_speeds": [0.0, 0.0, 1e4, 0.0]})
    with pytest.raises(ValueError, match=r"action must have shape \(4,\)"):
        env.reset(seed=0)
        env.step(np.zeros(3, dtype=np.float32))
    torque = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    with pytest.raises(ValueError, match=r"'wheel_speeds' needs actuator='wheels'"):
        torque.reset(options={"wheel_speeds": [0.0] * 4})
    env.close()
    torque.close()


def test_three_orthogonal_wheels_and_randomised_inertia():
    env = gym.make(SPIN_WHEELS, wheel_axes=np.eye(3) * 2.0, wheel_inertia=[1e-4, 2e-4, 3e-4], inertia_randomization=0.2)
    np.testing.assert_array_equal(env.unwrapped.wheel_axes, np.eye(3))  # normalised
    env.reset(seed=0)
    for _ in range(5):
        _, _, _, _, info = env.step(np.array([1.0, -1.0, 0.5], dtype=np.float32))
    assert np.all(np.isfinite(info["wheel_speeds"]))
    np.testing.assert_allclose(info["wheel_speeds"][0], 5 * 0.01 / 1e-4, rtol=0.05)  # ~ u t / Js plus the body's share
    env.close()
