"""The uncertainty options of issue 19 (``envs.uncertainty``): distributions, hiding, delay, failures, checks.

Distribution tests draw thousands of episodes at once on one native vector env (one reset); the tolerances are
several standard errors of the estimate, so they hold for any seed with overwhelming probability, and the seeds
are fixed anyway.
"""

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.rw_motor_torque import WheelArray
from attitude_gym.envs.validation import check_determinism, check_env_suite, check_vector_matches_single
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES
from attitude_gym.guidance.kinematics import mrp_to_dcm

SPIN, POINT, SEARCH = envs.ENV_IDS
SPIN_WHEELS, POINT_WHEELS = envs.WHEEL_ENV_IDS

#: every option on, at moderate levels (torque mode; the wheel ids add a failure)
ALL_ON = {
    "inertia_randomization": 0.1,
    "disturbance_torque_randomization": 2e-3,
    "attitude_noise_deg": 0.5,
    "gyro_noise_std": 1e-3,
    "gyro_bias_std": 1e-3,
    "actuator_misalignment_deg": 2.0,
    "control_delay": 2,
}
WHEELS_ON = {**ALL_ON, "wheel_failure_probability": 0.7, "wheel_failure_window": 5.0}


def _vec(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def _rotation_vectors(R):
    """Rotation vectors [rad] of active rotation matrices R (..., 3, 3), small angles (< pi)."""
    angle = np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.where(angle > 0.0, angle / (2.0 * np.sin(np.maximum(angle, 1e-300))), 0.5)
    return axis * s[..., None]


# ------------------------------------------------------------------------- distributions
def test_disturbance_is_uniform_in_the_ball_per_episode():
    r, n = 2e-3, 4000
    vec = _vec(SPIN, n, disturbance_torque_randomization=r)
    vec.reset(seed=1)
    d = vec.unwrapped.core.episode_uncertainty["disturbance_torque"]
    radius = np.linalg.norm(d, axis=1)
    assert np.all(radius <= r)
    u = (radius / r) ** 3  # uniform in volume: (|d| / r)^3 ~ U(0, 1), mean 1/2, std 0.289
    assert abs(u.mean() - 0.5) < 4 * 0.289 / np.sqrt(n)
    assert np.all(np.abs(d.mean(axis=0)) < 4 * r / np.sqrt(5 * n))  # each component: variance r^2 / 5
    np.testing.assert_allclose(d.var(axis=0), r**2 / 5, rtol=0.1)
    vec.reset()  # a new episode, a new torque
    assert not np.any(vec.unwrapped.core.episode_uncertainty["disturbance_torque"] == d)


def test_disturbance_is_applied_as_a_constant_body_torque():
    """With zero action on a non-rotating body the rate grows as I^-1 d t (to first order), the same every step."""
    env = gym.make(SPIN, disturbance_torque_randomization=0.01, max_initial_rate=0.0)
    env.reset(seed=2, options={"omega_BN_B": [0.0, 0.0, 0.0]})
    core = env.unwrapped.core
    d = core.episode_uncertainty["disturbance_torque"][0]
    env.step(np.zeros(3))
    expected = np.linalg.solve(core.inertia[0], d) * core.control_period
    np.testing.assert_allclose(core.omega_BN_B[0], expected, rtol=1e-3, atol=1e-3 * np.abs(expected).max())


def test_gyro_bias_and_noise_have_their_std_and_attitude_noise_its_angle():
    b, g, s_deg, n = 2e-3, 5e-4, 0.3, 2000
    vec = _vec(SPIN, n, gyro_bias_std=b, gyro_noise_std=g, attitude_noise_deg=s_deg)
    vec.reset(seed=4)
    core = vec.unwrapped.core
    bias = core.episode_uncertainty["gyro_bias"]
    assert np.all(np.abs(bias.mean(axis=0)) < 4 * b / np.sqrt(n))
    np.testing.assert_allclose(bias.std(axis=0), b, rtol=0.07)  # std of a std estimate: 1/sqrt(2n) = 1.6 %
    noise, tilt = [], []
    for _ in range(3):  # per step: fresh noise, the same bias
        _, _, _, _, info = vec.step(np.zeros((n, 3), dtype=np.float32))
        np.testing.assert_array_equal(core.episode_uncertainty["gyro_bias"], bias)
        noise.append(info["omega_BN_B_nav"] - info["omega_BN_B"] - bias)
        # [B^N] [BN]^T: the star tracker's error rotation, in body components
        tilt.append(_rotation_vectors(np.einsum("nij,nkj->nik", mrp_to_dcm(info["sigma_BN_nav"]), mrp_to_dcm(info["sigma_BN"]))))
    noise, tilt = np.concatenate(noise), np.concatenate(tilt)
    np.testing.assert_allclose(noise.std(axis=0), g, rtol=0.05)
    assert np.all(np.abs(noise.mean(axis=0)) < 4 * g / np.sqrt(len(noise)))
    np.testing.assert_allclose(tilt.std(axis=0), np.deg2rad(s_deg), rtol=0.05)
    assert not np.allclose(noise[:n], noise[n : 2 * n])  # a new draw each step


def test_torque_misalignment_is_a_rotation_of_its_angle_per_episode():
    s, n = 3.0, 3000
    vec = _vec(SPIN, n, actuator_misalignment_deg=s)
    vec.reset(seed=5)
    R = vec.unwrapped.core.episode_uncertainty["torque_misalignment"]
    np.testing.assert_allclose(np.einsum("nji,njk->nik", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_allclose(_rotation_vectors(R).std(axis=0), np.deg2rad(s), rtol=0.07)
    # the body torque applied is R times the commanded one
    actions = np.tile([1.0, -0.5, 0.25], (n, 1)).astype(np.float32)
    _, _, _, _, info = vec.step(actions)
    np.testing.assert_allclose(info["torque_B"], R @ (actions[0] * 0.05), atol=1e-15)


def test_wheel_misalignment_tilts_each_axis_and_keeps_the_nominal_axes_for_controllers():
    s, n = 2.0, 2000
    vec = _vec(SPIN_WHEELS, n, actuator_misalignment_deg=s)
    vec.reset(seed=6)
    core = vec.unwrapped.core
    true_axes = core.wheel_axes
    np.testing.assert_allclose(np.linalg.norm(true_axes, axis=2), 1.0, atol=1e-14)
    tilt = np.arccos(np.clip(np.einsum("nwk,wk->nw", true_axes, DEFAULT_WHEEL_AXES), -1.0, 1.0))
    np.testing.assert_allclose(np.mean(tilt**2), 2.0 * np.deg2rad(s) ** 2, rtol=0.05)  # two of three axes tilt it
    corr = np.corrcoef(tilt[:, 0], tilt[:, 1])[0, 1]
    assert abs(corr) < 0.1  # each wheel on its own mount
    np.testing.assert_array_equal(vec.unwrapped.wheel_axes, DEFAULT_WHEEL_AXES)
    np.testing.assert_array_equal(WheelArray.from_env(vec).axes, DEFAULT_WHEEL_AXES)
    # the body torque the wheels exert follows the true axes: -sum_i g_i u_i
    actions = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)).astype(np.float32)
    _, _, _, _, info = vec.step(actions)
    np.testing.assert_allclose(info["torque_B"], -true_axes[:, 0] * info["wheel_torques"][:, :1], atol=1e-15)


def test_wheel_failures_have_their_probability_wheel_and_time():
    p, window, n = 0.3, 80.0, 4000
    vec = _vec(SPIN_WHEELS, n, wheel_failure_probability=p, wheel_failure_window=window)
    vec.reset(seed=7)
    u = vec.unwrapped.core.episode_uncertainty
    failed = u["failed_wheel"] >= 0
    assert abs(failed.mean() - p) < 4 * np.sqrt(p * (1 - p) / n)
    counts = np.bincount(u["failed_wheel"][failed], minlength=4)
    assert np.all(np.abs(counts / failed.sum() - 0.25) < 4 * np.sqrt(0.25 * 0.75 / failed.sum()))
    t = u["failure_time"][failed]
    assert np.all((t >= 0.0) & (t < window))
    assert abs(t.mean() - window / 2) < 4 * window / np.sqrt(12 * failed.sum())
    assert _vec(SPIN_WHEELS, 1, wheel_failure_probability=p).unwrapped.core.uncertainty.failure_window == 150.0


def test_inertia_randomization_is_per_episode_and_hidden_from_the_controllers():
    env = gym.make(SPIN, inertia_randomization=0.2, actuator_misalignment_deg=2.0)
    env.reset(seed=8)
    core = env.unwrapped.core
    first = core.inertia[0].copy()
    env.reset()
    assert not np.allclose(core.inertia[0], first)
    assert not np.allclose(core.inertia[0], core.inertia_nominal)
    np.testing.assert_array_equal(env.unwrapped.inertia, envs.core.DEFAULT_INERTIA)
    for law in (MRPFeedback.from_env(env), MRPSteering.from_env(env)):
        np.testing.assert_array_equal(law.inertia, envs.core.DEFAULT_INERTIA)
        np.testing.assert_array_equal(law.known_torque_B, np.zeros(3))


# ---------------------------------------------------------------------- true and navigated
@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_guidance_sees_the_navigated_state_and_the_reward_the_true_one(env_id):
    hold = {"time_out": 30.0} if env_id == POINT else {}
    env = gym.make(env_id, attitude_noise_deg=5.0, gyro_bias_std=0.01, gyro_noise_std=0.01, **hold)
    env.reset(seed=9)
    core = env.unwrapped.core
    scaling = env.unwrapped.observation_scaling
    for _ in range(5):
        obs, reward, _, _, info = env.step(np.zeros(3, dtype=np.float32))
        true_angle = 4.0 * np.arctan(np.linalg.norm(info["true_sigma_BR"]))
        np.testing.assert_allclose(info["attitude_error_deg"], np.rad2deg(true_angle), rtol=1e-12)
        np.testing.assert_allclose(info["rate_error"], np.linalg.norm(info["true_omega_BR_B"]), rtol=1e-12)
        expected = -((true_angle / np.pi) ** 0.5 + 0.1 * min(np.linalg.norm(info["true_omega_BR_B"]) / 0.5, 1.0) + info["reward_control"])
        np.testing.assert_allclose(reward, expected, rtol=1e-12)
        decoded = scaling.decode(obs[None])  # the observation is the navigated message
        np.testing.assert_allclose(decoded.omega_BR_B[0], info["omega_BR_B"], atol=1e-6 * 0.5)
        assert np.linalg.norm(info["omega_BR_B"] - info["true_omega_BR_B"]) > 1e-4  # bias and noise of 0.01 rad/s
        np.testing.assert_allclose(info["omega_BR_B"] + info["omega_RN_B"], info["omega_BN_B_nav"], rtol=0.0, atol=1e-15)
    assert core.uncertainty.navigation


def test_opnav_star_tracker_noise_alone_leaves_the_camera_chain_unchanged():
    """The camera measures in the body frame: without a heading hold, attitude noise changes nothing the guidance sees."""
    base, noisy = gym.make(POINT), gym.make(POINT, attitude_noise_deg=5.0)
    a, b = base.reset(seed=10), noisy.reset(seed=10)
    np.testing.assert_array_equal(a[0], b[0])
    rng = np.random.default_rng(0)
    for _ in range(10):
        action = rng.uniform(-1, 1, 3).astype(np.float32)
        a, b = base.step(action), noisy.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1] == b[1]


# ------------------------------------------------------------------------------- delay
@pytest.mark.parametrize("k", [1, 2, 3])
def test_control_delay_shifts_the_applied_torque_by_k_steps(k):
    env = gym.make(SPIN, control_delay=k)
    env.reset(seed=11)
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1.5, 1.5, (12, 3))
    torques = [env.step(a)[4]["torque_B"] for a in actions]
    for t, torque in enumerate(torques):
        expected = np.zeros(3) if t < k else np.clip(actions[t - k], -1, 1) * 0.05
        np.testing.assert_array_equal(torque, expected)
    env.reset()  # the buffer starts empty again
    np.testing.assert_array_equal(env.step(np.ones(3))[4]["torque_B"], np.zeros(3))


def test_control_delay_on_wheels_and_the_reward_prices_the_commanded_action():
    k = 2
    env = gym.make(SPIN_WHEELS, control_delay=k)
    env.reset(seed=12)
    rng = np.random.default_rng(2)
    actions = rng.uniform(-1, 1, (8, 4))
    for t, a in enumerate(actions):
        info = env.step(a)[4]
        expected = np.zeros(4) if t < k else actions[t - k] * 0.01  # far from the speed limit
        np.testing.assert_allclose(info["wheel_torques"], expected, rtol=1e-12, atol=1e-18)
        np.testing.assert_allclose(info["reward_control"], 0.01 * np.mean(a**2), rtol=1e-12)


# ------------------------------------------------------------------------------ failure
def test_a_failed_wheel_applies_no_torque_from_its_failure_time_and_spins_freely():
    env = gym.make(SPIN_WHEELS, wheel_failure_probability=1.0, wheel_failure_window=20.0)
    env.reset(seed=13)
    core = env.unwrapped.core
    u = core.episode_uncertainty
    f, t_fail = int(u["failed_wheel"][0]), float(u["failure_time"][0])
    assert f >= 0
    js = env.unwrapped.wheel_inertia[f]
    seen_before = seen_after = False
    for _ in range(30):
        start = float(core.time[0])
        h_before = js * (core.wheel_speeds[0, f] + DEFAULT_WHEEL_AXES[f] @ core.omega_BN_B[0])
        info = env.step(np.full(4, 0.5, dtype=np.float32))[4]
        if start >= t_fail:
            seen_after = True
            assert info["wheel_torques"][f] == 0.0
            assert not core.wheel_available[0, f]
            h_after = js * (core.wheel_speeds[0, f] + DEFAULT_WHEEL_AXES[f] @ core.omega_BN_B[0])
            np.testing.assert_allclose(h_after, h_before, rtol=1e-9)  # its absolute spin momentum stays
        else:
            seen_before = True
            assert info["wheel_torques"][f] == pytest.approx(0.005)
        assert np.all(info["wheel_torques"][np.arange(4) != f] == pytest.approx(0.005))
    assert seen_before and seen_after
    env.reset()  # every wheel back for the next episode
    assert core.wheel_available[0].all()


# ---------------------------------------------------------------------- off, determinism
def test_all_options_at_zero_are_the_default_env():
    zero = dict.fromkeys(
        ["disturbance_torque_randomization", "attitude_noise_deg", "gyro_noise_std", "gyro_bias_std", "actuator_misalignment_deg"], 0.0
    )
    for env_id, extra in ((SPIN, {}), (SPIN_WHEELS, {"wheel_failure_probability": 0.0})):
        a, b = gym.make(env_id), gym.make(env_id, control_delay=0, **zero, **extra)
        ra, rb = a.reset(seed=14), b.reset(seed=14)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert set(ra[1]) == set(rb[1])
        for action in np.random.default_rng(3).uniform(-1, 1, (20, a.action_space.shape[0])):
            sa, sb = a.step(action), b.step(action)
            np.testing.assert_array_equal(sa[0], sb[0])
            assert sa[1] == sb[1]


@pytest.mark.parametrize(("env_id", "kwargs"), [(SPIN, ALL_ON), (POINT, ALL_ON), (SPIN_WHEELS, WHEELS_ON), (POINT_WHEELS, WHEELS_ON)])
def test_every_option_on_is_deterministic_and_the_vector_env_equals_single_envs(env_id, kwargs):
    check_determinism(env_id, n_steps=30, **kwargs)
    check_vector_matches_single(env_id, num_envs=3, n_steps=25, seed=3, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [*((i, ALL_ON) for i in envs.ENV_IDS), *((i, WHEELS_ON) for i in envs.WHEEL_ENV_IDS)],
)
def test_check_env_suite_with_every_option_on(env_id, kwargs):
    check_env_suite(env_id, n_steps=1000, **kwargs)


# ----------------------------------------------------------------------------- checks
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"disturbance_torque_randomization": -1e-3}, r"disturbance_torque_randomization must be in \[0, 100\] N m"),
        ({"disturbance_torque_randomization": np.nan}, "disturbance_torque_randomization"),
        ({"disturbance_torque_randomization": 10**400}, "disturbance_torque_randomization must be a finite number"),
        ({"attitude_noise_deg": 181.0}, r"attitude_noise_deg must be in \[0, 180\] deg"),
        ({"attitude_noise_deg": np.inf}, "attitude_noise_deg"),
        ({"gyro_noise_std": 2.0}, r"gyro_noise_std must be in \[0, 1\] rad/s"),
        ({"gyro_bias_std": np.nan}, "gyro_bias_std"),
        ({"gyro_bias_std": "0.1"}, "gyro_bias_std"),
        ({"actuator_misalignment_deg": -0.1}, "actuator_misalignment_deg"),
        ({"control_delay": 4}, r"control_delay must be in \[0, 3\] control periods"),
        ({"control_delay": 10**400}, r"control_delay must be in \[0, 3\]"),
        ({"control_delay": 1.0}, "control_delay must be a whole number"),
        ({"control_delay": True}, "control_delay must be a whole number"),
        ({"wheel_failure_probability": 0.5}, "wheel_failure_probability applies to actuator='wheels' only"),
        ({"wheel_failure_window": 10.0}, "wheel_failure_window applies to actuator='wheels' only"),
        ({"actuator": "wheels", "wheel_failure_probability": 1.5}, r"wheel_failure_probability must be in \[0, 1\]"),
        ({"actuator": "wheels", "wheel_failure_probability": np.nan}, "wheel_failure_probability"),
        ({"actuator": "wheels", "wheel_failure_window": 0.0}, r"wheel_failure_window must be in \(0, 1e\+07\] s"),
    ],
)
def test_options_out_of_range_are_refused_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(SPIN, **kwargs)
