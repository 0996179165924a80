"""The Gymnasium envs: validity (envs.validation) over ids and configurations, and direct API tests."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from attitude_gym import envs
from attitude_gym.envs import validation
from attitude_gym.envs.opnav_point_env import OpNavPointCore, OpNavPointEnv, OpNavPointVectorEnv
from attitude_gym.envs.orbit_axis_spin_env import OrbitAxisSpinCore, OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv
from attitude_gym.envs.validation import EnvValidationError
from attitude_gym.guidance.kinematics import dcm_to_mrp, mrp_to_dcm
from attitude_gym.guidance.messages import AttGuidMsg

SPIN, POINT, SEARCH = envs.ENV_IDS
OPNAV_IDS = (POINT, SEARCH)

# Registered ids with their defaults, and non-default configurations of each task.
CONFIGS = [
    pytest.param(SPIN, {}, id="spin-default"),
    pytest.param(POINT, {}, id="opnav-default"),
    pytest.param(SEARCH, {}, id="search-default"),
    pytest.param(SPIN, {"orbit_frame": "velocity"}, id="spin-velocity-frame"),
    pytest.param(SPIN, {"o_spin": 2, "b_spin": 0}, id="spin-o2-b0"),
    pytest.param(SPIN, {"o_spin": 1, "b_spin": 1, "omega_spin": -0.02, "orbit_frame": "velocity"}, id="spin-o1-b1-velocity"),
    pytest.param(SPIN, {"inertia_randomization": 0.1, "max_torque_randomization": 0.2}, id="spin-randomized"),
    pytest.param(SPIN, {"disturbance_torque": (1e-3, -2e-3, 5e-4), "disturbance_torque_std": 5e-3}, id="spin-disturbed"),
    pytest.param(SPIN, {"gravity_gradient": True, "max_eccentricity": 0.03}, id="spin-gravity-gradient"),
    pytest.param(SPIN, {"control_period": 2.0, "dt": 0.5}, id="spin-control-period-2s"),
    pytest.param(
        SPIN,
        {"attitude_weight": 2.0, "attitude_exponent": 1.0, "rate_weight": 0.0, "control_weight": 1.0, "rate_scale": 0.1},
        id="spin-reward-weights",
    ),
    pytest.param(POINT, {"fov_deg": 40.0, "time_out": 5.0}, id="opnav-fov40-timeout5"),
    pytest.param(POINT, {"sigma_CB": (0.1, -0.2, 0.3), "camera_axis_C": (1.0, 0.0, 0.0)}, id="opnav-camera-frame"),
    pytest.param(
        POINT,
        {
            "heading_noise_deg": 0.0,
            "opnav_axis_spin_rate": 0.01,
            "gravity_gradient": True,
            "inertia_randomization": 0.1,
            "max_torque_randomization": 0.2,
        },
        id="opnav-spin-gg-randomized",
    ),
    pytest.param(POINT, {"control_period": 2.0, "dt": 0.5, "disturbance_torque_std": 5e-3}, id="opnav-control-period-2s-disturbed"),
    pytest.param(SEARCH, {"time_out": 5.0, "sigma_CB": (0.0, 0.2, 0.0), "search_rate_B": (0.0, 0.03, 0.01)}, id="search-timeout-camera"),
    pytest.param(
        SPIN, {"action_rate_weight": 0.2, "observe_action": True, "observation_scaling": "linear"}, id="spin-action-rate-observed"
    ),
    pytest.param(POINT, {"action_rate_weight": 0.1, "observe_action": True, "fov_deg": 60.0}, id="opnav-action-rate-observed"),
    pytest.param(POINT, {"observe_error_integral": True, "integral_gate_deg": 30.0, "fov_deg": 60.0}, id="opnav-integral-observed"),
    pytest.param(SPIN, {"observe_error_integral": True, "observe_action": True, "integral_time": 5.0}, id="spin-integral-and-action"),
]


def test_identical_steps_give_equal_infos():
    """gymnasium's data_equivalence (used by check_env) must find two identical infos equal."""
    infos = []
    for _ in range(2):
        env = gym.make(SPIN)
        env.reset(seed=0)
        infos.append(env.step(np.zeros(3, dtype=np.float32))[4])
    assert data_equivalence(infos[0], infos[1])


def _make_vec(env_id, num_envs, **kwargs):
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


# =============================================================== validity, per check
@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_api(env_id, kwargs):
    validation.check_api(env_id, **kwargs)


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_determinism(env_id, kwargs):
    validation.check_determinism(env_id, **kwargs)


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_action_handling(env_id, kwargs):
    validation.check_action_handling(env_id, **kwargs)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=["next-step", "same-step"])
@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_vector_matches_single(env_id, kwargs, mode):
    validation.check_vector_matches_single(env_id, autoreset_mode=mode, **kwargs)


@pytest.mark.parametrize(("env_id", "kwargs"), CONFIGS)
def test_bounds(env_id, kwargs):
    validation.check_bounds(env_id, **kwargs)  # 10,000 steps, on the vector env


def test_check_env_suite_small():
    validation.check_env_suite(SPIN, num_envs=2, n_steps=6 * 16)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_check_env_suite_defaults(env_id):
    validation.check_env_suite(env_id)


# =================================================================== registration
def test_registered_ids():
    assert set(envs.ENV_IDS) <= set(gym.registry)
    assert gym.spec(SPIN).max_episode_steps == 300
    assert gym.spec(POINT).max_episode_steps == 300
    assert gym.spec(SEARCH).max_episode_steps == 600
    assert gym.spec(SEARCH).kwargs == {"fov_deg": 40.0, "search_pattern": "spiral"}
    assert gym.make(SEARCH).unwrapped.core.half_fov == pytest.approx(np.deg2rad(20.0))


@pytest.mark.parametrize(("env_id", "cls", "vec_cls", "obs_dim"), [
    (SPIN, OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv, 18),
    (POINT, OpNavPointEnv, OpNavPointVectorEnv, 19),
    (SEARCH, OpNavPointEnv, OpNavPointVectorEnv, 20),  # + the spiral scan's phase
])  # fmt: skip
def test_spaces_and_classes(env_id, cls, vec_cls, obs_dim):
    env = gym.make(env_id)
    assert type(env.unwrapped) is cls
    assert env.observation_space == gym.spaces.Box(-1.0, 1.0, (obs_dim,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    vec = _make_vec(env_id, 3)
    assert type(vec) is vec_cls
    assert vec.num_envs == 3
    assert vec.single_observation_space == env.observation_space
    assert vec.single_action_space == env.action_space
    assert vec.max_episode_steps == gym.spec(env_id).max_episode_steps
    assert _make_vec(env_id, 3, max_episode_steps=7).max_episode_steps == 7


# ======================================================================= bad kwargs
NON_SYMMETRIC = [[10.0, 1.0, 0.0], [0.0, 9.0, 0.0], [0.0, 0.0, 7.0]]
BAD_KWARGS = [
    # (env ids, kwargs, argument named in the message)
    (envs.ENV_IDS, {"inertia": NON_SYMMETRIC}, r"inertia must be symmetric"),
    (envs.ENV_IDS, {"inertia": np.diag([10.0, 9.0, -1.0])}, r"inertia must be positive definite"),
    (envs.ENV_IDS, {"inertia": np.diag([0.0, 9.0, 9.0])}, r"inertia must be positive definite"),
    (envs.ENV_IDS, {"inertia": np.diag([1.0, 1.0, 3.0])}, r"inertia is not a physical inertia.*triangle"),
    (envs.ENV_IDS, {"inertia": [1.0, 2.0, 3.0]}, r"inertia must have shape"),
    (envs.ENV_IDS, {"inertia": np.full((3, 3), np.nan)}, r"inertia must be finite"),
    (envs.ENV_IDS, {"max_torque": 0.0}, r"max_torque"),
    (envs.ENV_IDS, {"max_torque": -0.05}, r"max_torque"),
    (envs.ENV_IDS, {"max_torque": (0.05, 0.0, 0.05)}, r"max_torque"),
    (envs.ENV_IDS, {"max_torque": np.inf}, r"max_torque"),
    (envs.ENV_IDS, {"dt": 0.0}, r"dt must be in \[0.0001, 10\] s"),
    (envs.ENV_IDS, {"dt": -0.1}, r"dt must be in \[0.0001, 10\] s"),
    (envs.ENV_IDS, {"dt": np.nan}, r"dt must be finite"),
    (envs.ENV_IDS, {"control_period": 1.0, "dt": 0.3}, r"control_period .* whole number"),
    (envs.ENV_IDS, {"control_period": 0.05}, r"control_period .* whole number"),
    (envs.ENV_IDS, {"control_period": 0.0}, r"control_period must be in \(0, 3600\] s"),
    (envs.ENV_IDS, {"max_initial_rate": -0.1}, r"max_initial_rate"),
    (envs.ENV_IDS, {"inertia_randomization": 1.0}, r"inertia_randomization"),
    (envs.ENV_IDS, {"inertia_randomization": 0.5}, r"inertia_randomization"),  # can break I1 + I2 >= I3
    (envs.ENV_IDS, {"max_torque_randomization": -0.1}, r"max_torque_randomization"),
    (envs.ENV_IDS, {"disturbance_torque_std": -1.0}, r"disturbance_torque_std"),
    (envs.ENV_IDS, {"disturbance_torque": (0.0, 0.0)}, r"disturbance_torque"),
    (envs.ENV_IDS, {"gravity_gradient": "yes"}, r"gravity_gradient"),
    (envs.ENV_IDS, {"rate_scale": 0.0}, r"rate_scale"),
    (envs.ENV_IDS, {"control_weight": -1.0}, r"control_weight"),
    (envs.ENV_IDS, {"attitude_exponent": 0.0}, r"attitude_exponent"),
    (envs.ENV_IDS, {"attitude_exponent": 2.5}, r"attitude_exponent"),
    (envs.ENV_IDS, {"render_mode": "ascii"}, r"render_mode"),
    (envs.ENV_IDS, {"action_rate_weight": -0.1}, r"action_rate_weight"),
    (envs.ENV_IDS, {"action_rate_weight": np.inf}, r"action_rate_weight"),
    (envs.ENV_IDS, {"observe_action": "yes"}, r"observe_action must be True or False"),
    (envs.ENV_IDS, {"observe_error_integral": 1}, r"observe_error_integral must be True or False"),
    # huge but finite values (each gave NaN, garbage or minute-long steps before it had a range)
    (envs.ENV_IDS, {"max_torque": 1e300}, r"max_torque must be in \(0, 100\] N m"),
    (envs.ENV_IDS, {"max_torque": "0.05"}, r"max_torque must be a real number, got '0.05'"),
    (envs.ENV_IDS, {"max_torque": ["0.05", 0.05, 0.05]}, r"max_torque must be an array of numbers, not text"),
    (envs.ENV_IDS, {"disturbance_torque": ["0", "0", "1e-3"]}, r"disturbance_torque must be an array of numbers, not text"),
    (envs.ENV_IDS, {"inertia": [["10", 0, 0], [0, 9, 0], [0, 0, 7]]}, r"inertia must be a 3x3 array of numbers, not text"),
    (envs.ENV_IDS, {"max_initial_rate": 1e6}, r"max_initial_rate must be in \[0, 2.5\] rad/s"),
    (envs.ENV_IDS, {"dt": 1e-9}, r"dt must be in \[0.0001, 10\] s"),
    (envs.ENV_IDS, {"dt": 1e-4, "control_period": 10.0}, r"at most 10000 are allowed"),
    (envs.ENV_IDS, {"inertia": np.diag([1e-6, 1e-6, 1e-6])}, r"principal moments must be in \[0.0001, 100000\]"),
    (envs.ENV_IDS, {"disturbance_torque": (1e200, 0.0, 0.0)}, r"disturbance_torque must have entries of at most 100"),
    (envs.ENV_IDS, {"disturbance_torque_std": 1e200}, r"disturbance_torque_std must be in \[0, 100\]"),
    (envs.ENV_IDS, {"attitude_weight": 1e200}, r"attitude_weight must be in \[0, 1000\]"),
    (envs.ENV_IDS, {"control_period": 1e6, "dt": 10.0}, r"control_period must be in \(0, 3600\]"),
    ((SPIN,), {"altitude_range": (1e300, 1e300)}, r"altitude_range must satisfy 0 < low <= high <= 1e\+09 m"),
    ((SPIN,), {"omega_spin": 100.0}, r"omega_spin must be at most 2.5 rad/s.*half the RK4.s accurate range"),
    (OPNAV_IDS, {"altitude_range": (1e300, 1e300)}, r"altitude_range must satisfy"),
    (OPNAV_IDS, {"heading_noise_deg": 1e9}, r"heading_noise_deg must be in \[0, 180\] deg"),
    (OPNAV_IDS, {"search_rate_B": (1e3, 0.0, 0.0)}, r"search_rate_B must be at most 2.5 rad/s"),
    (envs.ENV_IDS, {"integral_gate_deg": 0.0}, r"integral_gate_deg"),
    (envs.ENV_IDS, {"integral_gate_deg": 200.0}, r"integral_gate_deg must be in \(0, 180\]"),
    (envs.ENV_IDS, {"integral_time": -1.0}, r"integral_time"),
    ((SPIN,), {"o_spin": 3}, r"o_spin"),
    ((SPIN,), {"o_spin": -1}, r"o_spin"),
    ((SPIN,), {"o_spin": 1.5}, r"o_spin"),
    ((SPIN,), {"o_spin": True}, r"o_spin"),
    ((SPIN,), {"b_spin": 3}, r"b_spin"),
    ((SPIN,), {"b_spin": 1.0}, r"b_spin"),
    ((SPIN,), {"orbit_frame": "lvlh"}, r"orbit_frame"),
    ((SPIN,), {"omega_spin": np.nan}, r"omega_spin"),
    ((SPIN,), {"max_eccentricity": 0.9}, r"max_eccentricity"),
    ((SPIN,), {"altitude_range": (50e3, 100e3)}, r"altitude_range"),
    (OPNAV_IDS, {"fov_deg": 0.0}, r"fov_deg"),
    (OPNAV_IDS, {"fov_deg": 360.0}, r"fov_deg"),
    (OPNAV_IDS, {"fov_deg": -40.0}, r"fov_deg"),
    (OPNAV_IDS, {"fov_deg": 400.0}, r"fov_deg"),
    (OPNAV_IDS, {"fov_deg": np.nan}, r"fov_deg"),
    (OPNAV_IDS, {"time_out": -1.0}, r"time_out"),
    (OPNAV_IDS, {"sigma_CB": (np.nan, 0.0, 0.0)}, r"sigma_CB"),
    (OPNAV_IDS, {"heading_noise_deg": -0.1}, r"heading_noise_deg"),
    (OPNAV_IDS, {"search_rate_B": (0.0, 0.1)}, r"search_rate_B"),
    (OPNAV_IDS, {"max_eccentricity": 0.8}, r"max_eccentricity"),
]
BAD_KWARG_CASES = [
    pytest.param(env_id, kwargs, match, id=f"{env_id.split('/')[1]}-{'-'.join(kwargs)}-{i}")
    for i, (ids, kwargs, match) in enumerate(BAD_KWARGS)
    for env_id in ids
]


@pytest.mark.parametrize(("env_id", "kwargs", "match"), BAD_KWARG_CASES)
@pytest.mark.filterwarnings("ignore:.*render_mode=.ascii.:UserWarning")
def test_bad_kwargs_raise_value_error_naming_the_argument(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)
    with pytest.raises(ValueError, match=match):
        _make_vec(env_id, 2, **kwargs)


@pytest.mark.parametrize("env_id", OPNAV_IDS)
def test_zero_camera_axis_names_the_argument(env_id):
    with pytest.raises(ValueError, match="camera_axis_C"):
        gym.make(env_id, camera_axis_C=(0.0, 0.0, 0.0))


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"num_envs": 0}, "num_envs"),
    ({"num_envs": 2, "autoreset_mode": "Disabled"}, "autoreset_mode"),
    ({"num_envs": 2, "autoreset_mode": "EveryStep"}, "autoreset_mode"),
])  # fmt: skip
def test_bad_vector_kwargs(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make_vec(SPIN, vectorization_mode="vector_entry_point", **kwargs)


@pytest.mark.parametrize(
    "value",
    [
        0,
        -1,
        2.5,
        True,
        "10",
        5.0,
        np.inf,
        np.nan,
        "ten",
    ],
)
def test_invalid_max_episode_steps_on_make_vec(value):
    with pytest.raises(ValueError, match="max_episode_steps"):
        _make_vec(SPIN, 2, max_episode_steps=value)


# ========================================================================= actions
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_nonfinite_action_raises(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(np.array([0.0, bad, 0.0], dtype=np.float32))
    vec = _make_vec(env_id, 3)
    vec.reset(seed=0)
    actions = np.zeros((3, 3), dtype=np.float32)
    actions[2, 0] = bad
    with pytest.raises(ValueError, match="NaN or infinite"):
        vec.step(actions)


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_wrong_action_shape_raises(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, dtype=np.float32))
    vec = _make_vec(env_id, 3)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 3), dtype=np.float32))


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_out_of_range_actions_equal_clipped_ones(env_id):
    raw = np.array([[5.0, -5.0, 0.5], [1.0 + 1e-6, -1.5, 100.0], [-3.0, 0.0, 1.0]], dtype=np.float32)
    clipped = np.clip(raw, -1.0, 1.0)
    vec_raw, vec_clip = _make_vec(env_id, 3), _make_vec(env_id, 3)
    vec_raw.reset(seed=5)
    vec_clip.reset(seed=5)
    for _ in range(4):
        out_raw, out_clip = vec_raw.step(raw), vec_clip.step(clipped)
        for a, b in zip(out_raw[:4], out_clip[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(out_raw[4]["torque_B"], out_clip[4]["torque_B"])
        np.testing.assert_array_equal(out_raw[4]["torque_B"], clipped.astype(np.float64) * 0.05)


# ================================================================== reset options
SIGMA = np.array([0.1, -0.25, 0.3])
OMEGA = np.array([0.01, -0.5, 0.2])


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_reset_options_set_state_exactly(env_id):
    env = gym.make(env_id)
    core = env.unwrapped.core
    env.reset(seed=1, options={"sigma_BN": SIGMA, "omega_BN_B": OMEGA})
    np.testing.assert_array_equal(core.sigma_BN[0], SIGMA)
    np.testing.assert_array_equal(core.omega_BN_B[0], OMEGA)
    env.reset(seed=1)
    sampled_sigma, sampled_omega = core.sigma_BN[0].copy(), core.omega_BN_B[0].copy()
    env.reset(seed=1, options={"omega_BN_B": OMEGA})  # only the rate: the attitude is sampled as usual
    np.testing.assert_array_equal(core.sigma_BN[0], sampled_sigma)
    np.testing.assert_array_equal(core.omega_BN_B[0], OMEGA)
    env.reset(seed=1, options={"sigma_BN": SIGMA})
    np.testing.assert_array_equal(core.sigma_BN[0], SIGMA)
    np.testing.assert_array_equal(core.omega_BN_B[0], sampled_omega)
    # the guidance follows the set state: omega_BN_B = omega_BR_B + omega_RN_B
    _, info = env.reset(seed=1, options={"sigma_BN": SIGMA, "omega_BN_B": OMEGA})
    np.testing.assert_allclose(info["omega_BR_B"] + info["omega_RN_B"], OMEGA, atol=1e-15)


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_vector_reset_options_per_sub_env_or_shared(env_id):
    vec = _make_vec(env_id, 3)
    sigmas = np.array([SIGMA, -SIGMA, 0.5 * SIGMA])
    vec.reset(seed=1, options={"sigma_BN": sigmas, "omega_BN_B": OMEGA})
    np.testing.assert_array_equal(vec.core.sigma_BN, sigmas)
    np.testing.assert_array_equal(vec.core.omega_BN_B, np.tile(OMEGA, (3, 1)))
    with pytest.raises(ValueError, match=r"options\['sigma_BN'\]"):
        vec.reset(seed=1, options={"sigma_BN": np.zeros((2, 3))})


@pytest.mark.parametrize(("options", "match"), [
    ({"sigma_BN": (0.1, 0.2)}, r"options\['sigma_BN'\]"),
    ({"omega_BN_B": (0.0, np.nan, 0.0)}, r"options\['omega_BN_B'\]"),
])  # fmt: skip
def test_bad_reset_options_raise(options, match):
    env = gym.make(SPIN)
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_reset_option_outside_unit_ball_is_stored_as_its_shadow_set():
    env = gym.make(SPIN)
    sigma = np.array([0.9, -0.8, 0.5])  # |sigma| > 1: the same attitude as its shadow set
    env.reset(seed=0, options={"sigma_BN": sigma})
    stored = env.unwrapped.core.sigma_BN[0]
    assert np.linalg.norm(stored) <= 1.0
    np.testing.assert_allclose(mrp_to_dcm(stored), mrp_to_dcm(sigma), atol=1e-14)


_PROPERTY_ENV = {}


@settings(max_examples=40, deadline=None)
@given(
    env_id=st.sampled_from(envs.ENV_IDS),
    sigma=arrays(np.float64, 3, elements=st.floats(-0.57, 0.57)),  # |sigma| <= 0.99
    omega=arrays(np.float64, 3, elements=st.floats(-2.0, 2.0)),
)
def test_reset_options_are_exact_for_any_state(env_id, sigma, omega):
    env = _PROPERTY_ENV.setdefault(env_id, gym.make(env_id))
    obs, _ = env.reset(seed=0, options={"sigma_BN": sigma, "omega_BN_B": omega})
    np.testing.assert_array_equal(env.unwrapped.core.sigma_BN[0], sigma)
    np.testing.assert_array_equal(env.unwrapped.core.omega_BN_B[0], omega)
    assert env.observation_space.contains(obs)


# ============================================================ reward and info units
def _expected_keys(env_id):
    keys = {
        "attitude_error_deg",
        "rate_error",
        "torque_B",
        "time",
        "reference_valid",
        "sigma_BR",
        "omega_BR_B",
        "omega_RN_B",
        "domega_RN_B",
        "reward_attitude",
        "reward_rate",
        "reward_control",
        "reward_action_rate",
    }
    return keys | {"heading_valid"} if env_id in OPNAV_IDS else keys


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        (SPIN, {}),
        (POINT, {}),
        (SEARCH, {}),
        (SPIN, {"max_torque": (0.1, 0.02, 0.3), "control_period": 2.0, "dt": 0.5}),
        (POINT, {"max_torque_randomization": 0.2, "attitude_weight": 3.0, "rate_weight": 0.5, "control_weight": 0.2}),
        (SPIN, {"attitude_exponent": 1.0}),
        (POINT, {"attitude_exponent": 2.0}),
        (SEARCH, {"rate_scale": 0.05, "accel_scale": 1e-4}),
        (SPIN, {"action_rate_weight": 0.3, "observe_action": True}),
        (POINT, {"action_rate_weight": 0.05, "observe_action": True, "observation_scaling": "linear"}),
        (SEARCH, {"observe_action": True}),
    ],
)
def test_info_keys_units_and_reward(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    core = env.unwrapped.core
    obs, info = env.reset(seed=3)
    assert _expected_keys(env_id) <= info.keys()
    assert info["time"] == 0.0
    np.testing.assert_array_equal(info["torque_B"], np.zeros(3))
    lo, hi = core.reward_range
    assert (lo, hi) == (-(core.attitude_weight + core.rate_weight + core.control_weight + 2.0 * core.action_rate_weight), 0.0)
    task_entries = {SPIN: 0, POINT: 1, SEARCH: 2}[env_id]  # heading flag, and the spiral scan's phase
    assert obs.shape == (core.obs_scaling.size + task_entries + (3 if kwargs.get("observe_action") else 0),)
    assert core.obs_dim == obs.shape[0]
    rng = np.random.default_rng(0)
    u_prev = np.zeros(3)
    for k in range(1, 6):
        action = rng.uniform(-2.0, 2.0, 3).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        assert isinstance(reward, float)
        assert terminated is False
        assert truncated is False
        assert _expected_keys(env_id) <= info.keys()
        g = AttGuidMsg.from_info(info)
        assert isinstance(g, AttGuidMsg) and g.allclose(env.unwrapped.core.guid[0], atol=0.0)
        assert g.sigma_BR.shape == g.omega_BR_B.shape == g.omega_RN_B.shape == g.domega_RN_B.shape == (3,)
        # units: degrees, rad/s, N m, s
        assert info["attitude_error_deg"] == pytest.approx(np.degrees(4.0 * np.arctan(np.linalg.norm(g.sigma_BR))), rel=1e-14)
        assert 0.0 <= info["attitude_error_deg"] <= 180.0
        assert info["rate_error"] == pytest.approx(np.linalg.norm(g.omega_BR_B), rel=1e-14)
        torque_limit = core.max_torque[0]
        if not kwargs.get("max_torque_randomization"):
            np.testing.assert_array_equal(torque_limit, env.unwrapped.max_torque)
            np.testing.assert_array_equal(torque_limit, np.broadcast_to(kwargs.get("max_torque", 0.05), 3))
        np.testing.assert_array_equal(info["torque_B"], np.clip(action, -1.0, 1.0).astype(np.float64) * torque_limit)
        assert info["time"] == pytest.approx(k * core.control_period, rel=1e-15)
        assert isinstance(info["reference_valid"], np.bool_ | bool)
        u = np.clip(action.astype(np.float64), -1.0, 1.0)
        if kwargs.get("observe_action"):  # the last three entries: the action just applied, as float32
            np.testing.assert_array_equal(obs[-3:], u.astype(np.float32))
        if env_id in OPNAV_IDS:
            assert isinstance(info["heading_valid"], np.bool_ | bool)
            assert obs[core.obs_scaling.size] == float(info["reference_valid"])
        # observation = the scaled guidance message, and it decodes back to the message
        n_guid = core.obs_scaling.size
        np.testing.assert_array_equal(obs[:n_guid], np.clip(core.obs_scaling.encode(g), -1.0, 1.0).astype(np.float32))
        decoded = core.obs_scaling.decode(obs)
        for name in ("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"):
            exact = getattr(g, name)
            scale = np.linalg.norm(exact) if name == "sigma_BR" else max(np.linalg.norm(exact), 1e-9)
            if np.linalg.norm(exact) / {"sigma_BR": 1.0, "domega_RN_B": core.obs_scaling.accel_scale}.get(name, core.rate_scale) < 1.0:
                np.testing.assert_allclose(getattr(decoded, name), exact, atol=1e-6 * scale + 1e-30)
        # reward = the documented formula, inside its range
        phi = np.radians(info["attitude_error_deg"]) if info["reference_valid"] else np.pi
        expected = -(
            core.attitude_weight * (phi / np.pi) ** core.attitude_exponent
            + core.rate_weight * min(info["rate_error"] / core.rate_scale, 1.0)
            + core.control_weight * float(u @ u) / 3.0
            + core.action_rate_weight * float(np.abs(u - u_prev).sum()) / 3.0
        )
        assert reward == pytest.approx(expected, abs=1e-14)
        terms = info["reward_attitude"] + info["reward_rate"] + info["reward_control"] + info["reward_action_rate"]
        assert reward == pytest.approx(-terms, abs=1e-15)
        assert lo <= reward <= hi
        u_prev = u


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_vector_info_has_batched_keys_and_masks(env_id):
    vec = _make_vec(env_id, 3)
    vec.reset(seed=0)
    _, reward, terminated, truncated, info = vec.step(np.zeros((3, 3), dtype=np.float32))
    assert reward.shape == terminated.shape == truncated.shape == (3,)
    assert terminated.dtype == truncated.dtype == np.bool_
    for key in _expected_keys(env_id):
        np.testing.assert_array_equal(info[f"_{key}"], np.ones(3, dtype=bool))
        value = info[key]
        assert isinstance(value, np.ndarray) and len(value) == 3  # every value an array (TorchRL batches them)
    assert info["torque_B"].shape == (3, 3)


def test_opnav_search_loses_the_planet_and_says_so():
    # camera boresight +z pointed away from the planet: with a 40 deg field of view there is no heading
    env = gym.make(SEARCH, time_out=0.0)
    env.reset(seed=0)
    core = env.unwrapped.core
    # the planet is along -r_BN_N; body z (the boresight) along +r puts it behind the camera
    z_N = core.r_BN_N[0] / np.linalg.norm(core.r_BN_N[0])
    x_N = np.cross([0.0, 0.0, 1.0], z_N)
    x_N /= np.linalg.norm(x_N)
    BN = np.array([x_N, np.cross(z_N, x_N), z_N])
    obs, info = env.reset(seed=0, options={"sigma_BN": dcm_to_mrp(BN)})
    assert not info["heading_valid"]
    assert not info["reference_valid"]
    assert obs[-1] == 0.0
    np.testing.assert_array_equal(info["sigma_BR"], np.zeros(3))
    assert info["reward_attitude"] == core.attitude_weight  # no heading counts as pi (the worst): never rewarded


# ======================================================================== autoreset
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_same_step_autoreset_provides_final_obs_and_info(env_id):
    vec = _make_vec(env_id, 3, max_episode_steps=3, autoreset_mode=AutoresetMode.SAME_STEP)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    cp = vec.core.control_period
    vec.reset(seed=0)
    actions = np.full((3, 3), 0.5, dtype=np.float32)
    for _ in range(2):
        _, _, terminated, truncated, info = vec.step(actions)
        assert not terminated.any() and not truncated.any()
        assert "final_obs" not in info and "final_info" not in info
    obs, reward, terminated, truncated, info = vec.step(actions)
    assert truncated.all() and not terminated.any()
    np.testing.assert_array_equal(info["_final_obs"], np.ones(3, dtype=bool))
    np.testing.assert_array_equal(info["_final_info"], np.ones(3, dtype=bool))
    assert info["final_obs"].shape == (3, vec.single_observation_space.shape[0])
    assert vec.observation_space.contains(info["final_obs"])
    assert not np.array_equal(info["final_obs"], obs)  # obs is already the next episode's first
    final_info = info["final_info"]
    assert _expected_keys(env_id) <= final_info.keys()
    np.testing.assert_allclose(final_info["time"], 3 * cp)
    np.testing.assert_array_equal(final_info["torque_B"], np.full((3, 3), 0.5 * 0.05))
    np.testing.assert_array_equal(info["time"], np.zeros(3))  # the reset state
    np.testing.assert_array_equal(obs, vec.core.observation())
    assert np.all(reward < 0.0)  # the last step's reward, not an autoreset 0
    _, reward, _, truncated, info = vec.step(actions)
    assert not truncated.any() and "final_obs" not in info
    np.testing.assert_allclose(info["time"], np.full(3, cp))


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_next_step_autoreset_resets_on_the_following_step(env_id):
    vec = _make_vec(env_id, 2, max_episode_steps=3)
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    cp = vec.core.control_period
    vec.reset(seed=0)
    actions = np.full((2, 3), -0.5, dtype=np.float32)
    for _ in range(2):
        vec.step(actions)
    _, reward, terminated, truncated, info = vec.step(actions)
    assert truncated.all() and not terminated.any() and np.all(reward < 0.0)
    np.testing.assert_allclose(info["time"], np.full(2, 3 * cp))
    _, reward, terminated, truncated, info = vec.step(actions)  # the autoreset step: action ignored
    np.testing.assert_array_equal(reward, np.zeros(2))
    assert not terminated.any() and not truncated.any()
    np.testing.assert_array_equal(info["time"], np.zeros(2))
    np.testing.assert_array_equal(info["torque_B"], np.zeros((2, 3)))
    assert "final_obs" not in info
    _, _, _, _, info = vec.step(actions)
    np.testing.assert_allclose(info["time"], np.full(2, cp))


# ===================================================== the validation helper itself
def _variant(base_core, base_env, base_vec, name, **methods):
    core = type(f"{name}Core", (base_core,), methods)
    env = type(f"{name}Env", (base_env,), {"core_class": core})
    vec = type(f"{name}VectorEnv", (base_vec,), {"core_class": core})
    return env, vec


def _spin_variant(name, **methods):
    return _variant(OrbitAxisSpinCore, OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv, name, **methods)


def test_validation_error_is_an_assertion_error_naming_property_id_step_and_sub_env():
    err = EnvValidationError("reward finite", "My/Env-v0", step=7, sub_env=2, detail="nan")
    assert isinstance(err, AssertionError)
    assert str(err) == "[My/Env-v0] reward finite violated at step 7, sub-env 2: nan"
    assert (err.property, err.env_id, err.step, err.sub_env) == ("reward finite", "My/Env-v0", 7, 2)


def test_check_api_turns_warnings_into_failures_unless_allowed(register_env):
    def step(self, action):
        warnings.warn("this env has an opinion", UserWarning, stacklevel=2)
        return OrbitAxisSpinCore.step(self, action)

    env, vec = _spin_variant("Warning", step=step)
    env_id = register_env("AttitudeGymTest/Warning-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"AttitudeGymTest/Warning-v0.*without warnings.*this env has an opinion"):
        validation.check_api(env_id)
    validation.check_api(env_id, allowed_warnings=[r"UserWarning: this env has an opinion"])


def test_check_bounds_catches_a_reward_outside_its_range(register_env):
    def step(self, action):
        reward, terminated = OrbitAxisSpinCore.step(self, action)
        return 1.5 * reward, terminated

    env, vec = _spin_variant("BigReward", step=step)
    env_id = register_env("AttitudeGymTest/BigReward-v0", env, vec, max_episode_steps=50)
    with pytest.raises(
        EnvValidationError,
        match=r"^\[AttitudeGymTest/BigReward-v0\] reward (in core.reward_range|core.terminal_reward) .* violated at step \d+, sub-env \d+",
    ):
        validation.check_bounds(env_id, n_steps=6 * 16)


def test_check_bounds_catches_an_observation_outside_its_space(register_env):
    env, vec = _spin_variant("BigObs", observation=lambda self: 2.0 * OrbitAxisSpinCore.observation(self))
    env_id = register_env("AttitudeGymTest/BigObs-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"observation in observation_space violated at step 0, sub-env \d+"):
        validation.check_bounds(env_id, n_steps=6 * 16)


def test_check_reproducible_catches_hidden_global_randomness(register_env):
    def step(self, action):
        self.omega_BN_B = self.omega_BN_B + 1e-6 * np.random.standard_normal(self.omega_BN_B.shape)  # noqa: NPY002
        return OrbitAxisSpinCore.step(self, action)

    env, vec = _spin_variant("Unseeded", step=step)
    env_id = register_env("AttitudeGymTest/Unseeded-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"determinism .* violated at step 1, sub-env 0"):
        validation.check_reproducible(env_id)


def test_check_action_clipping_catches_unclipped_actions(register_env):
    env, vec = _spin_variant("Unclipped", step=lambda self, a: OrbitAxisSpinCore.step(self, np.asarray(a) / 5.0))
    env_id = register_env("AttitudeGymTest/Unclipped-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"action clipping .* violated at step 1, sub-env 0"):
        validation.check_action_clipping(env_id)


def test_check_nonfinite_actions_catches_a_silent_nan_to_num(register_env):
    env, vec = _spin_variant(
        "NanToNum",
        step=lambda self, a: OrbitAxisSpinCore.step(self, np.nan_to_num(np.asarray(a, dtype=np.float64), posinf=1.0, neginf=-1.0)),
    )
    env_id = register_env("AttitudeGymTest/NanToNum-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"non-finite actions raise ValueError \[single env\] violated at step 1, sub-env 0"):
        validation.check_nonfinite_actions_rejected(env_id)


def test_check_vector_matches_single_catches_mis_seeded_sub_envs(register_env):
    class MisSeeded(OrbitAxisSpinVectorEnv):
        def reset(self, *, seed=None, options=None):
            return super().reset(seed=None if seed is None else seed + 1, options=options)

    env_id = register_env("AttitudeGymTest/MisSeeded-v0", OrbitAxisSpinEnv, MisSeeded, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"matches single envs: reset obs violated at step 0, sub-env 0"):
        validation.check_vector_matches_single(env_id)


def test_check_vector_matches_single_needs_an_autoreset():
    with pytest.raises(ValueError, match="no episode ended"):
        validation.check_vector_matches_single(SPIN, n_steps=5, max_episode_steps=8)


# ------------------------------------- staggered terminations (a user adds a terminal state)
def _terminating_step(base):
    def step(self, action):
        reward, _ = base.step(self, action)
        # episodes of 3 to 6 steps, a per-sub-env length drawn from its own seeded stream
        return reward, self.step_count >= 3 + (self.noise_keys % np.uint64(4)).astype(np.int64)

    return step


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=["next-step", "same-step"])
@pytest.mark.parametrize("task", ["spin", "opnav"])
def test_vector_matches_single_with_staggered_terminations(register_env, task, mode):
    if task == "spin":
        env, vec = _variant(
            OrbitAxisSpinCore, OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv, "TermSpin", step=_terminating_step(OrbitAxisSpinCore)
        )
        kwargs = {"disturbance_torque_std": 1e-3}
    else:
        env, vec = _variant(OpNavPointCore, OpNavPointEnv, OpNavPointVectorEnv, "TermOpNav", step=_terminating_step(OpNavPointCore))
        kwargs = {"fov_deg": 90.0, "time_out": 3.0}
    env_id = register_env(f"AttitudeGymTest/Terminating-{task}-v0", env, vec, max_episode_steps=50, **kwargs)
    validation.check_vector_matches_single(env_id, num_envs=4, n_steps=20, autoreset_mode=mode)


# ========================================================================== render
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_render_rgb_array(env_id):
    import attitude_gym.envs.rendering  # noqa: F401  (render() imports it: a failure here is a failure, not a skip)

    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


# ------------------------------------------- compiled step: parallel blocks, SIMD lanes, same bits
@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_parallel_vector_env_gives_single_env_bits(env_id):
    # 300 sub-envs: the parallel kernel (>= PARALLEL_MIN_ENVS), four full SIMD blocks of 64 and a partial one
    from attitude_gym.envs.step import BLOCK, PARALLEL_MIN_ENVS

    n = 300
    assert n >= PARALLEL_MIN_ENVS and n % BLOCK
    vec = _make_vec(env_id, n)
    obs_v, _ = vec.reset(seed=7)
    picks = (0, 63, 64, 299)
    singles = [gym.make(env_id) for _ in picks]
    for env, i in zip(singles, picks, strict=True):
        np.testing.assert_array_equal(env.reset(seed=7 + i)[0], obs_v[i])
    rng = np.random.default_rng(3)
    for step in range(25):
        actions = rng.uniform(-1.0, 1.0, (n, 3)).astype(np.float32)
        obs_v, rew_v, _, _, info_v = vec.step(actions)
        for env, i in zip(singles, picks, strict=True):
            obs, rew, _, _, info = env.step(actions[i])
            np.testing.assert_array_equal(obs, obs_v[i], err_msg=f"step {step}, sub-env {i}")
            assert rew == rew_v[i]
            np.testing.assert_array_equal(info["sigma_BR"], info_v["sigma_BR"][i])
    np.testing.assert_array_equal(singles[-1].unwrapped.core.sigma_BN[0], vec.unwrapped.core.sigma_BN[299])


def test_kernel_cache_is_keyed_by_the_kernel_sources():
    import numba

    from attitude_gym.guidance import compiler as _jit

    assert str(_jit.CACHE_DIR) == numba.config.CACHE_DIR
    assert _jit._source_hash() in _jit.CACHE_DIR.name


def test_the_cache_hash_changes_with_any_kernel_source(tmp_path, monkeypatch):
    """An edit anywhere in the compiled packages (a callee numba would not see) gives a new cache directory."""
    import shutil

    from attitude_gym.guidance import compiler as _jit

    copies = []
    for package in _jit._PACKAGES:
        copy = tmp_path / package.name
        shutil.copytree(package, copy, ignore=shutil.ignore_patterns("__pycache__"))
        copies.append(copy)
    monkeypatch.setattr(_jit, "_PACKAGES", copies)
    before = _jit._source_hash()
    assert before == _jit._source_hash()
    callee = copies[0] / "kinematics.py"
    callee.write_text(callee.read_text() + "\n# an edit\n")
    assert _jit._source_hash() != before
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert _jit._cache_dir() == tmp_path / "cache" / f"attitude-gym-{_jit._source_hash()}"


@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_returned_observations_never_change_afterwards(env_id):
    env = gym.make(env_id, max_episode_steps=3)
    vec = _make_vec(env_id, 4, max_episode_steps=3)
    kept, kept_v = [env.reset(seed=0)[0]], [vec.reset(seed=0)[0]]
    copies, copies_v = [kept[0].copy()], [kept_v[0].copy()]
    for _ in range(8):  # across truncations and (auto)resets, which rewrite some rows
        obs, _, terminated, truncated, _ = env.step(np.full(3, 0.5, dtype=np.float32))
        kept.append(obs)
        copies.append(obs.copy())
        if terminated or truncated:
            kept.append(env.reset()[0])
            copies.append(kept[-1].copy())
        kept_v.append(vec.step(np.full((4, 3), 0.5, dtype=np.float32))[0])
        copies_v.append(kept_v[-1].copy())
    for a, b in zip(kept + kept_v, copies + copies_v, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_error_integral_runs_inside_its_gate_and_restarts_outside(env_id):
    """z += sigma_BR dt while Phi < gate (none at reset), z = 0 outside it; observed as clip(z / scale, -1, 1), last entries."""
    gate_deg, T = 5.0, 50.0
    env = gym.make(env_id, observe_error_integral=True, integral_gate_deg=gate_deg, integral_time=T)
    core = env.unwrapped.core
    scale = T * np.tan(np.radians(gate_deg) / 4.0)
    from attitude_gym.agents.control.mrp_feedback import MRPFeedback

    pd = MRPFeedback.from_env(env)
    obs, info = env.reset(seed=1)
    np.testing.assert_array_equal(obs[-3:], np.zeros(3))
    z, seen = np.zeros(3), set()
    for k in range(140):
        # PD into the gate and along the reference, then a push that leaves the gate
        action = pd.predict(obs)[0] if k < 120 else np.full(3, -1.0, dtype=np.float32)
        obs, _, _, _, info = env.step(action)
        inside = info["reference_valid"] and info["attitude_error_deg"] < gate_deg
        z = z + info["sigma_BR"] * core.control_period if inside else np.zeros(3)
        seen.add("accumulating" if inside and np.any(z) else "restarted" if not inside and "accumulating" in seen else "other")
        np.testing.assert_allclose(obs[-3:], np.clip(z / scale, -1, 1).astype(np.float32), rtol=1e-6, atol=1e-9)
    assert {"accumulating", "restarted"} <= seen


@pytest.mark.parametrize("env_id", OPNAV_IDS)
def test_huge_but_finite_camera_frame_and_axis_are_the_attitudes_they_mean(env_id):
    """An MRP of any finite size is a valid attitude (|sigma| -> inf is the identity), a camera axis of any length a direction."""
    env = gym.make(env_id, sigma_CB=(1e200, 0.0, 0.0), camera_axis_C=(1e200, 1e200, 0.0))
    core = env.unwrapped.core
    np.testing.assert_allclose(core.nav.CB, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(core.camera_axis_C, [2**-0.5, 2**-0.5, 0.0], rtol=1e-15)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, reward, *_ = env.step(np.ones(3, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    shadow = gym.make(env_id, sigma_CB=(3.0, -2.0, 1.0)).unwrapped.core.nav.CB  # the shadow set of a large MRP: the same frame
    np.testing.assert_allclose(shadow, mrp_to_dcm(np.array([3.0, -2.0, 1.0])), atol=1e-15)


# ------------------------------------------------------------------ true pointing error (opNav)
@pytest.mark.parametrize("env_id", OPNAV_IDS)
def test_pointing_error_is_the_true_camera_to_planet_angle(env_id: str) -> None:
    """Without noise it equals the guidance's attitude error; with noise it is the error the noise hides."""
    clean = gym.make(env_id, heading_noise_deg=0.0)
    clean.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(60):
        _, _, _, _, info = clean.step(rng.uniform(-1, 1, 3).astype(np.float32))
        core = clean.unwrapped.core
        h_B = mrp_to_dcm(core.sigma_BN[0]) @ -core.r_BN_N[0]
        h_c = core.nav.h_c_B
        expected = np.degrees(np.arccos(np.clip(h_B @ h_c / np.linalg.norm(h_B) / np.linalg.norm(h_c), -1, 1)))
        assert 0.0 <= info["pointing_error_deg"] <= 180.0
        np.testing.assert_allclose(info["pointing_error_deg"], expected, atol=1e-6)
        if info["reference_valid"]:
            np.testing.assert_allclose(info["pointing_error_deg"], info["attitude_error_deg"], atol=1e-9)
    clean.close()
    noisy = gym.make(env_id, heading_noise_deg=1.0, fov_deg=None)
    noisy.reset(seed=11)
    diffs = [abs(i["pointing_error_deg"] - i["attitude_error_deg"]) for i in (noisy.step(np.zeros(3, np.float32))[4] for _ in range(20))]
    assert max(diffs) > 0.05
    noisy.close()
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    _, vinfo = venv.reset(seed=[1, 2, 3])
    assert vinfo["pointing_error_deg"].shape == (3,)
    venv.close()


@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_made_env_checks_the_order_itself_and_keeps_the_env_checker(env_id):
    """Registered with order_enforce=False: gym.make adds TimeLimit and PassiveEnvChecker, and the env raises ResetNeeded."""
    env = gym.make(env_id, render_mode="rgb_array")
    wrappers = []
    inner = env
    while isinstance(inner, gym.Wrapper):
        wrappers.append(type(inner).__name__)
        inner = inner.env
    assert wrappers == ["TimeLimit", "PassiveEnvChecker"]
    for call, name in ((lambda: env.step(np.zeros(3, dtype=np.float32)), "step"), (env.render, "render")):
        with pytest.raises(gym.error.ResetNeeded, match=rf"reset\(\) must be called before {name}\(\)") as caught:
            call()
        assert isinstance(caught.value, RuntimeError)
    env.reset(seed=0)
    assert env.step(np.zeros(3, dtype=np.float32))[0].shape == env.observation_space.shape
    assert env.render().ndim == 3
    env.close()


def test_every_form_of_the_same_action_steps_the_same():
    """The single step's fast copy (a float ndarray of the right shape) and the checked conversion give the same bits."""
    values = [0.25, -0.5, 0.75]  # exact in float16, float32 and float64
    strided = np.zeros(6)
    strided[::2] = values
    readonly = np.array(values)
    readonly.flags.writeable = False
    forms = [
        np.array(values, dtype=np.float32),
        np.array(values, dtype=np.float16),
        np.array(values),
        strided[::2],  # not contiguous
        readonly,
        np.array([values]).T[:, 0],  # a view with another base
        values,
        tuple(values),
        np.array(values, dtype=object),
    ]
    outcomes = []
    for action in forms:
        env = gym.make(SPIN)
        env.reset(seed=3)
        steps = [env.step(action) for _ in range(3)]
        outcomes.append([(obs.tobytes(), reward, info["torque_B"].tobytes()) for obs, reward, _, _, info in steps])
    assert all(o == outcomes[0] for o in outcomes[1:])
    assert np.array_equal(readonly, values) and np.array_equal(strided[::2], values)  # the inputs are left as they were
