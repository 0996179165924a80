"""Reliability (issue 11): no non-finite or silently inaccurate output for any accepted input.

The RK4's accurate range ``|omega_BN_B| dt <= 0.5`` (``envs.dynamics.MAX_RATE_DT``): its measured
accuracy, the termination when a step leaves it (state kept, ``terminal_reward``, never a loophole),
the refused reset rates, a saturated-tumble fuzz over extreme inertia/torque ratios, and a fuzz over
every construction argument and reset option of every env id, single and vector.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from attitude_gym import envs
from attitude_gym.envs import validation
from attitude_gym.envs.core import LIMITS, TERMINATION_HORIZON
from attitude_gym.envs.dynamics import MAX_RATE_DT, _batch_rk4_attitude, propagate
from attitude_gym.envs.orbit_axis_spin_env import OrbitAxisSpinCore, OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv
from attitude_gym.envs.validation import EnvValidationError
from attitude_gym.guidance.kinematics import mrp_to_dcm

SPIN, POINT, SEARCH = envs.ENV_IDS
CUBESAT = np.diag([0.01, 0.009, 0.008])  # [kg m^2]: with the default 0.05 N m it spins up by ~6 rad/s per second


def _make_vec(env_id, num_envs, **kwargs):
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


def _angle_deg(sigma_a, sigma_b):
    """Principal angle [deg] between the attitudes of two MRP batches (N, 3)."""
    C = np.einsum("nij,nkj->nik", mrp_to_dcm(sigma_a), mrp_to_dcm(sigma_b))
    return np.degrees(np.arccos(np.clip((np.trace(C, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)))


def _rotated(moments, rng):
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    a, b, c, d = q
    R = np.array(
        [
            [a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
            [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
            [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d],
        ]
    )
    J = R @ np.diag(moments) @ R.T
    return 0.5 * (J + J.T)


def _rk4(sigma, omega, torque, J, n_steps, dt):
    """The env's RK4 kernel on (N, 3) states with one inertia, no checks; also whether each stayed in range."""
    sigma, omega = sigma.copy(), omega.copy()
    n = sigma.shape[0]
    Jb = np.ascontiguousarray(np.broadcast_to(J, (n, 3, 3)))
    _batch_rk4_attitude(sigma, omega, np.ascontiguousarray(torque), Jb, np.linalg.inv(Jb), n_steps, dt, np.zeros((n, 3)), 0.0, False)
    return sigma, omega


# ============================================================ the accurate range, measured
# 10:9:7, a flat plate, a thin rod at the edges of the accepted moments, and a near-rod
EXTREME_MOMENTS = [(10.0, 9.0, 7.0), (1.0, 1.0, 2.0), (1e-4, 1e5, 1e5), (1.0, 1000.0, 999.5), (2.0, 1.5, 1.0)]


@pytest.mark.parametrize("moments", EXTREME_MOMENTS, ids=lambda m: ":".join(f"{x:g}" for x in m))
def test_rk4_accuracy_at_the_bound_is_as_documented(moments):
    """At |omega| dt = MAX_RATE_DT, one step and ten steps against 128-times finer steps (MAX_RATE_DT's docstring)."""
    rng = np.random.default_rng(0)
    n, dt = 500, 0.1
    J = _rotated(moments, rng)
    omega = rng.standard_normal((n, 3))
    omega *= MAX_RATE_DT / dt / np.linalg.norm(omega, axis=1, keepdims=True)
    sigma = rng.standard_normal((n, 3))
    sigma *= rng.random((n, 1)) / np.linalg.norm(sigma, axis=1, keepdims=True)
    zero = np.zeros((n, 3))
    for steps, max_deg, max_rel in ((1, 0.014, 8e-5), (10, 0.17, 7.5e-4)):
        s1, w1 = _rk4(sigma, omega, zero, J, steps, dt)
        s2, w2 = _rk4(sigma, omega, zero, J, 128 * steps, dt / 128)
        assert _angle_deg(s1, s2).max() <= max_deg
        assert (np.linalg.norm(w1 - w2, axis=1) / np.linalg.norm(w2, axis=1)).max() <= max_rel


def test_rk4_is_inaccurate_beyond_the_bound():
    """Why the bound: at 3 rad per step (30 rad/s at dt = 0.1 s, the issue's case) a control period is tens of degrees off."""
    rng = np.random.default_rng(1)
    J = _rotated((10.0, 9.0, 7.0), rng)
    omega = rng.standard_normal((200, 3))
    omega *= 30.0 / np.linalg.norm(omega, axis=1, keepdims=True)
    sigma = np.zeros((200, 3))
    s1, _ = _rk4(sigma, omega, np.zeros((200, 3)), J, 10, 0.1)
    s2, _ = _rk4(sigma, omega, np.zeros((200, 3)), J, 1280, 0.1 / 128)
    assert np.nanmax(_angle_deg(s1, s2)) > 20.0


def test_propagate_refuses_rates_beyond_the_accurate_range():
    with pytest.raises(ValueError, match=r"omega_BN_B has magnitude 30 rad/s, beyond the RK4's accurate range .* use a smaller dt"):
        propagate(np.zeros(3), [30.0, 0.0, 0.0], np.zeros(3), CUBESAT, 1.0, 0.1)
    with pytest.raises(ValueError, match=r"omega_BN_B\[1\] has magnitude"):
        propagate(np.zeros((2, 3)), [[0.0, 0.0, 0.0], [0.0, 6.0, 0.0]], np.zeros((2, 3)), CUBESAT, 1.0, 0.1)
    with pytest.raises(ValueError, match=r"rate grew beyond 5 rad/s during the propagation"):
        propagate(np.zeros(3), np.zeros(3), [0.05, 0.05, 0.05], CUBESAT, 2.0, 0.1)  # spun up by the torque
    with pytest.raises(ValueError, match=r"rate of spacecraft 1 grew beyond"):
        propagate(np.zeros((2, 3)), np.zeros((2, 3)), [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]], CUBESAT, 2.0, 0.1)
    s, w = propagate(np.zeros(3), [0.0, 0.0, 4.9], np.zeros(3), np.diag([1.0, 1.0, 1.5]), 1.0, 0.1)  # inside: fine
    assert np.all(np.isfinite(s)) and abs(np.linalg.norm(w) - 4.9) < 1e-12


# =========================================================== the reproductions
def _assert_step_ok(core, obs, space, reward, terminated):
    assert np.all(np.isfinite(obs)) and space.contains(np.asarray(obs, dtype=np.float32))
    assert math.isfinite(reward)
    assert np.all(np.linalg.norm(core.omega_BN_B, axis=1) * core.dt <= MAX_RATE_DT)
    assert _in_reward_range(core, np.array([reward]), np.array([terminated]))


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_cubesat_inertia_under_full_torque_ends_the_episode_without_nan(env_id):
    """Issue 11: a CubeSat inertia with the default torque gave NaN at step 38 under full torque."""
    env = gym.make(env_id, inertia=CUBESAT)
    obs, _ = env.reset(seed=0)
    core = env.unwrapped.core
    for _ in range(300):
        before = core.sigma_BN.copy(), core.omega_BN_B.copy()
        obs, reward, terminated, _, _ = env.step(np.ones(3, dtype=np.float32))
        _assert_step_ok(core, obs, env.observation_space, reward, terminated)
        if terminated:
            assert reward == core.terminal_reward == core.reward_range[0] * TERMINATION_HORIZON
            assert core.out_of_range[0]
            # the step was not applied: the state is the one it started from, inside the accurate range
            np.testing.assert_array_equal(core.sigma_BN, before[0])
            np.testing.assert_array_equal(core.omega_BN_B, before[1])
            break
    else:
        pytest.fail("a CubeSat at 0.05 N m of full torque must leave the accurate range (5 rad/s) within 300 s")
    # stepping on without a reset stays finite (and terminates again while the torque holds)
    for _ in range(5):
        obs, reward, terminated, _, _ = env.step(np.ones(3, dtype=np.float32))
        _assert_step_ok(core, obs, env.observation_space, reward, terminated)
        assert terminated


def test_raw_env_without_time_limit_under_constant_torque_ends_before_nan():
    """Issue 11: the raw env class (no TimeLimit) under constant full torque gave NaN at step 16,031."""
    env = OrbitAxisSpinEnv()
    env.reset(seed=0)
    for t in range(1, 20_001):  # noqa: B007 (t is read after the loop)
        obs, reward, terminated, truncated, _ = env.step(np.ones(3, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(reward) and not truncated
        if terminated:
            break
    assert terminated and reward == env.core.terminal_reward
    assert t < 1000  # the default body (I_min 7 kg m^2) reaches 5 rad/s after about 700 s of 0.05 N m
    assert np.linalg.norm(env.core.omega_BN_B[0]) <= 5.0


@pytest.mark.parametrize("rate", [30.0, 100.0, 5.1, np.inf])
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_reset_refuses_rates_beyond_the_accurate_range(env_id, rate):
    """Issue 11: a reset at 100 rad/s gave NaN at the first step; at 30 rad/s one step was 24 deg off."""
    env = gym.make(env_id)
    env.reset(seed=0)
    core = env.unwrapped.core
    state = core.sigma_BN.copy(), core.omega_BN_B.copy()
    match = r"options\['omega_BN_B'\] (has magnitude .* beyond the RK4's accurate range 5 rad/s|must be finite)"
    with pytest.raises(ValueError, match=match):
        env.reset(seed=1, options={"omega_BN_B": [0.0, rate, 0.0]})
    np.testing.assert_array_equal(core.sigma_BN, state[0])  # nothing changed
    np.testing.assert_array_equal(core.omega_BN_B, state[1])
    vec = _make_vec(env_id, 3)
    with pytest.raises(ValueError, match=match):
        vec.reset(seed=0, options={"omega_BN_B": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [rate, 0.0, 0.0]]})


@pytest.mark.parametrize("moments", EXTREME_MOMENTS, ids=lambda m: ":".join(f"{x:g}" for x in m))
def test_an_env_step_at_the_edge_of_the_reset_rates_is_accurate(moments):
    """A reset at the largest accepted rate (0.5 / dt), torque-free: the env's step against a 128-times finer RK4."""
    rng = np.random.default_rng(2)
    J = _rotated(moments, rng)
    env = gym.make(SPIN, inertia=J, max_torque=1e-6)
    core = env.unwrapped.core
    for k in range(20):
        w = rng.standard_normal(3)
        env.reset(seed=k, options={"omega_BN_B": 5.0 * w / np.linalg.norm(w)})  # exactly at the edge
        sigma0, omega0 = core.sigma_BN.copy(), core.omega_BN_B.copy()
        _, _, terminated, _, _ = env.step(np.zeros(3, dtype=np.float32))
        if terminated:  # the torque-free motion itself may leave the range (polhode); then nothing was applied
            np.testing.assert_array_equal(core.omega_BN_B, omega0)
            continue
        s_ref, w_ref = _rk4(sigma0, omega0, np.zeros((1, 3)), J, 1280, 0.1 / 128)
        assert _angle_deg(core.sigma_BN, s_ref)[0] <= 0.17
        assert np.linalg.norm(core.omega_BN_B - w_ref) <= 7.5e-4 * np.linalg.norm(w_ref)


EPS = np.finfo(float).eps
# principal moments at the edges of LIMITS["inertia"] (the smallest or largest moment exactly on an edge)
EDGE_MOMENTS = [(1e-4, 1e5, 1e5), (1e-4, 1e-4, 1e-4), (5e4, 5e4, 1e5), (1e5, 1e5, 1e5)]


@pytest.mark.parametrize("moments", EDGE_MOMENTS, ids=lambda m: ":".join(f"{x:g}" for x in m))
def test_inertia_on_the_edge_of_the_moment_range_passes_round_off_of_any_blas(moments):
    """Issue 20 A: eigvalsh's round-off is a few eps x the largest moment; a tensor on an edge must pass whatever the BLAS.

    Not one lucky rotation: the moments shifted past their edge by up to 16 eps x the largest moment (more than any
    LAPACK's eigvalsh loses on a 3x3), and many rotations with a symmetric perturbation of 4 eps x the largest moment.
    """
    lo, hi = LIMITS["inertia"]
    m = np.array(moments)
    scale = m.max()
    for k in (1.0, 4.0, 16.0):
        for sign in (-1.0, 1.0):
            shifted = m + sign * k * EPS * scale * ((m == lo) * -1.0 + (m == hi) * 1.0)  # past the edge it sits on
            envs.OrbitAxisSpinEnv(inertia=np.diag(shifted)).close()
    rng = np.random.default_rng(0)
    for _ in range(100):
        E = rng.uniform(-1.0, 1.0, (3, 3)) * 4.0 * EPS * scale
        envs.OrbitAxisSpinEnv(inertia=_rotated(m, rng) + 0.5 * (E + E.T)).close()
    # a real excess is still refused, relative to the edge it passes
    beyond = np.where(m == lo, m * (1.0 - 1e-3), np.where(m == hi, m * (1.0 + 1e-6), m))
    refused = r"inertia: principal moments must be in \[0.0001, 100000\] kg m\^2|inertia is not a physical inertia"  # flat plate
    with pytest.raises(ValueError, match=refused):
        envs.OrbitAxisSpinEnv(inertia=np.diag(beyond))


def test_inertia_checks_refuse_nan_moments():
    with pytest.raises(ValueError, match="inertia"):
        envs.OrbitAxisSpinEnv(inertia=np.diag([np.nan, 1.0, 1.0]))


def test_commanded_and_initial_rates_have_room_below_the_bound():
    with pytest.raises(ValueError, match=r"omega_spin must be at most 2.5 rad/s in magnitude \(0.25 / dt"):
        gym.make(SPIN, omega_spin=3.0)
    with pytest.raises(ValueError, match=r"max_initial_rate must be in \[0, 0.25\] rad/s"):
        gym.make(SPIN, dt=1.0, max_initial_rate=0.3)
    with pytest.raises(ValueError, match=r"search_rate_B must be at most 0.025 rad/s"):
        gym.make(POINT, dt=10.0, control_period=10.0, search_rate_B=(0.03, 0.0, 0.0))
    assert LIMITS["commanded_rate_dt"] == MAX_RATE_DT / 2
    # a body spinning torque-free at the largest commanded rate (about its major axis) stays inside for a whole episode
    env = gym.make(SPIN, omega_spin=2.5, max_torque=1e-6)
    env.reset(seed=0, options={"omega_BN_B": [0.0, 0.0, 2.5]})
    for _ in range(300):
        assert not env.step(np.zeros(3, dtype=np.float32))[2]


# ================================================== the termination: reward and autoreset
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_ending_early_is_never_a_loophole(env_id):
    """A terminated episode's return is at most the worst return of any episode of the registered length."""
    kwargs = {"inertia": CUBESAT, "action_rate_weight": 0.3, "rate_weight": 2.0}
    env = gym.make(env_id, **kwargs)
    core = env.unwrapped.core
    horizon = gym.spec(env_id).max_episode_steps
    assert core.terminal_reward <= core.reward_range[0] * horizon
    env.reset(seed=0)
    total = 0.0
    for _ in range(horizon):
        _, reward, terminated, truncated, _ = env.step(np.ones(3, dtype=np.float32))
        total += reward
        if terminated or truncated:
            break
    assert terminated
    assert total <= core.reward_range[0] * horizon


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP], ids=["next-step", "same-step"])
@pytest.mark.parametrize("env_id", [SPIN, POINT])
def test_vector_env_matches_single_envs_across_range_terminations(env_id, mode):
    """Sub-envs leave the accurate range at different steps; each matches its single env, autoresets included."""
    kwargs = {"inertia": CUBESAT, "max_torque": 4e-3, "dt": 0.5, "control_period": 1.0}  # 1 rad/s bound, 0.5 rad/s^2
    validation.check_vector_matches_single(env_id, num_envs=4, n_steps=25, autoreset_mode=mode, **kwargs)
    vec = _make_vec(env_id, 4, **kwargs)
    vec.reset(seed=0)
    ends = np.zeros(4, dtype=int)
    rng = np.random.default_rng(0)
    for _ in range(25):
        _, _, terminated, _, _ = vec.step(rng.uniform(-2, 2, (4, 3)).astype(np.float32))
        ends += terminated
    assert ends.sum() >= 2  # the comparison above crossed range terminations, not only truncations


def test_parallel_kernel_flags_the_same_terminations_as_the_serial_one():
    """From PARALLEL_MIN_ENVS sub-envs on, the step runs on all cores and counts terminations by a reduction."""
    kwargs = {"inertia": CUBESAT, "max_torque": 4e-3, "dt": 0.5, "control_period": 1.0}
    big = _make_vec(SPIN, 300, **kwargs)  # parallel kernel
    small = [_make_vec(SPIN, 100, **kwargs) for _ in range(3)]  # serial kernels
    big.reset(seed=0)
    for k, vec in enumerate(small):
        vec.reset(seed=100 * k)
    rng = np.random.default_rng(0)
    n_terminated = 0
    for _ in range(12):
        actions = rng.uniform(-2, 2, (300, 3)).astype(np.float32)
        obs, reward, terminated, _, _ = big.step(actions)
        parts = [vec.step(actions[100 * k : 100 * (k + 1)]) for k, vec in enumerate(small)]
        np.testing.assert_array_equal(obs, np.concatenate([p[0] for p in parts]))
        np.testing.assert_array_equal(reward, np.concatenate([p[1] for p in parts]))
        np.testing.assert_array_equal(terminated, np.concatenate([p[2] for p in parts]))
        n_terminated += terminated.sum()
    assert n_terminated > 0


# ============================================== saturated-tumble fuzz over the accepted ranges
@st.composite
def _inertia(draw):
    """A physical inertia with principal moments anywhere in the accepted [1e-4, 1e5] kg m^2, randomly rotated."""
    lo, hi = LIMITS["inertia"]
    a = 10.0 ** draw(st.floats(math.log10(lo), math.log10(hi)))
    b = 10.0 ** draw(st.floats(math.log10(lo), math.log10(hi)))
    c_lo, c_hi = max(abs(a - b), lo), min(a + b, hi)  # triangle inequality
    c = c_lo + (c_hi - c_lo) * draw(st.floats(0.0, 1.0))
    seed = draw(st.integers(0, 2**32 - 1))
    return _rotated((a, b, c), np.random.default_rng(seed))


@st.composite
def _dt_and_period(draw):
    dt = 10.0 ** draw(st.floats(math.log10(LIMITS["dt"][0]), math.log10(LIMITS["dt"][1])))
    steps = draw(st.integers(1, min(20, int(LIMITS["control_period"] / dt))))
    return dt, steps * dt


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    env_id=st.sampled_from(envs.ENV_IDS),
    inertia=_inertia(),
    log_torque=st.floats(-6.0, math.log10(LIMITS["max_torque"])),
    timing=_dt_and_period(),
    gravity_gradient=st.booleans(),
    rate_fraction=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**16),
    wheels=st.booleans(),
    uncertain=st.booleans(),
)
def test_saturated_tumble_fuzz_over_extreme_inertia_and_torque(
    env_id, inertia, log_torque, timing, gravity_gradient, rate_fraction, seed, wheels, uncertain
):
    """Any accepted inertia/torque ratio and step, tumbling up to the edge under saturated torque: finite, in bounds, accurate range.

    With ``wheels``: the default pyramid, wheels of 1e-3 of the smallest principal moment each, the torque as their
    motor limit, spinning at up to their speed limit at reset. With ``uncertain``: every uncertainty option on
    (``envs.uncertainty``), sensor errors large enough to matter at the drawn torque and step.
    """
    dt, period = timing
    kwargs = {
        "inertia": inertia,
        "max_torque": 10.0**log_torque,
        "dt": dt,
        "control_period": period,
        "gravity_gradient": gravity_gradient,
        "max_initial_rate": LIMITS["commanded_rate_dt"] / dt,
    }
    if wheels:
        moments = np.linalg.eigvalsh(inertia)
        # the wheel check refuses [I] - sum Js g g^T below 1e-6 of the largest moment: a rod at that ratio holds no wheel
        assume(moments[0] >= 2e-6 * moments[-1])
        # wheel speeds inside the stored momentum's nutation bound (envs.stiffness): 4 Js / I_min x speed x dt <= 0.25
        speed = min(600.0, 50.0 / dt)
        kwargs |= {"actuator": "wheels", "wheel_inertia": float(np.clip(1e-3 * moments[0], 1e-7, 10.0)), "wheel_max_speed": speed}
        kwargs |= {"wheel_max_torque": kwargs.pop("max_torque"), "max_initial_wheel_speed": speed}
    if env_id == SEARCH:  # the spiral's default speed (0.05 rad/s) scaled to the step, inside the commanded rates
        kwargs["scan_speed"] = 0.05 * min(1.0, 0.1 / dt)
    if uncertain:
        kwargs |= {
            "disturbance_torque_randomization": min(10.0**log_torque, 100.0),
            "attitude_noise_deg": 10.0,
            "gyro_noise_std": 0.1,
            "gyro_bias_std": 0.1,
            "actuator_misalignment_deg": 20.0,
            "control_delay": seed % 4,
        }
        if wheels:
            kwargs |= {"wheel_failure_probability": 0.8, "wheel_failure_window": 10.0 * period}
    n = 6
    vec = _make_vec(env_id, n, max_episode_steps=15, **kwargs)
    core = vec.unwrapped.core
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((n, 3))
    rates = rate_fraction * LIMITS["rate_dt"] / dt * w / np.linalg.norm(w, axis=1, keepdims=True)
    obs, _ = vec.reset(seed=seed, options={"omega_BN_B": rates})
    k = core.action_dim
    signs = np.where(rng.random((n, k)) < 0.5, -1.0, 1.0)
    for t in range(30):
        actions = signs * (5.0 if t % 2 else 1.0) if t < 20 else np.where(rng.random((n, k)) < 0.5, -1.0, 1.0)
        obs, reward, terminated, _, info = vec.step(actions.astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 1.0)
        assert np.all(np.isfinite(reward))
        assert _in_reward_range(core, reward, terminated)
        assert np.all(terminated >= core.out_of_range)
        assert np.all(np.linalg.norm(core.omega_BN_B, axis=1) * dt <= MAX_RATE_DT * (1.0 + 1e-12))
        assert np.all(np.linalg.norm(core.sigma_BN, axis=1) <= 1.0 + 1e-12)
        for key in ("attitude_error_deg", "rate_error", "torque_B", "time", *(("wheel_speeds", "wheel_torques") if wheels else ())):
            assert np.all(np.isfinite(info[key])), key
        if terminated.any():
            event("a sub-env left the accurate range")


# =================================================== the validation suite at the edges
EDGE_CONFIGS = [
    pytest.param(SPIN, {"inertia": CUBESAT}, id="spin-cubesat-default-torque"),
    pytest.param(POINT, {"inertia": np.diag([1e-4, 1e5, 1e5]), "max_torque": 100.0}, id="opnav-rod-max-torque"),
    pytest.param(SPIN, {"dt": 10.0, "control_period": 20.0, "max_torque": 1.0}, id="spin-dt-10"),
    pytest.param(SEARCH, {"dt": 1e-4, "control_period": 1e-3, "inertia": CUBESAT}, id="search-dt-1e-4"),
]


@pytest.mark.parametrize(("env_id", "kwargs"), EDGE_CONFIGS)
def test_check_bounds_at_the_edges_of_the_accepted_ranges(env_id, kwargs):
    validation.check_bounds(env_id, n_steps=3_000, **kwargs)


def test_check_bounds_reaches_the_edge_of_the_reset_rates(register_env):
    """A core that breaks only near the edge (|omega| dt > 0.4) is caught; the former 0.5 rad/s tumbles never got there."""

    def observation(self):
        obs = OrbitAxisSpinCore.observation(self).copy()
        fast = np.linalg.norm(self.omega_BN_B, axis=1) * self.dt > 0.4
        obs[fast] = np.nan
        return obs

    env = type("EdgeNanEnv", (OrbitAxisSpinEnv,), {"core_class": type("EdgeNanCore", (OrbitAxisSpinCore,), {"observation": observation})})
    vec = type("EdgeNanVectorEnv", (OrbitAxisSpinVectorEnv,), {"core_class": env.core_class})
    env_id = register_env("AttitudeGymTest/EdgeNan-v0", env, vec, max_episode_steps=50)
    with pytest.raises(EnvValidationError, match=r"observation finite violated at step 0"):
        validation.check_bounds(env_id, n_steps=6 * 16)


def test_check_bounds_catches_a_range_exit_that_does_not_terminate(register_env):
    def step(self, action):
        reward, _ = OrbitAxisSpinCore.step(self, action)
        return reward, np.zeros(self.num_envs, dtype=bool)

    env = type("NoEndEnv", (OrbitAxisSpinEnv,), {"core_class": type("NoEndCore", (OrbitAxisSpinCore,), {"step": step})})
    vec = type("NoEndVectorEnv", (OrbitAxisSpinVectorEnv,), {"core_class": env.core_class})
    env_id = register_env("AttitudeGymTest/NoEnd-v0", env, vec, max_episode_steps=50, inertia=CUBESAT)
    with pytest.raises(EnvValidationError, match=r"terminated where the rate left the accurate range"):
        validation.check_bounds(env_id, n_steps=6 * 16)


# ======================================= construction kwargs and reset options fuzz (all ids)
def _log_uniform(lo, hi):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


def _vec3(bound):
    return st.lists(st.floats(-bound, bound), min_size=3, max_size=3)


#: values no argument accepts, or accepts only by accident: non-finite, huge, text, None, wrong shapes and types
_JUNK = st.sampled_from(
    [
        *(np.nan, np.inf, -np.inf, -1.0, 0.0, 1e300, -1e300, "0.1", "", None, True, [1.0, 2.0], [], {}, 1j, b"1"),
        *((np.nan, 0.0, 0.0), ((1.0, 2.0), (3.0, 4.0)), [[1.0] * 3] * 3),
    ]
)


#: plausible values of each argument, inside and outside its range (junk is drawn separately)
_SPACECRAFT_KWARGS = {
    "inertia": _inertia(),
    "max_torque": st.one_of(_log_uniform(1e-7, 120.0), st.lists(_log_uniform(1e-7, 120.0), min_size=3, max_size=3)),
    "max_initial_rate": st.one_of(st.just(0.0), _log_uniform(1e-6, 100.0)),
    "inertia_randomization": st.floats(0.0, 0.5),
    "max_torque_randomization": st.floats(0.0, 1.0),
    "disturbance_torque": _vec3(110.0),
    "disturbance_torque_std": st.floats(0.0, 110.0),
    "gravity_gradient": st.booleans(),
    "attitude_weight": st.floats(0.0, 1100.0),
    "rate_weight": st.floats(0.0, 1100.0),
    "control_weight": st.floats(0.0, 1100.0),
    "action_rate_weight": st.floats(0.0, 1100.0),
    "attitude_exponent": st.floats(0.0, 2.2),
    "rate_scale": _log_uniform(1e-8, 1e8),
    "accel_scale": _log_uniform(1e-8, 1e8),
    "observation_scaling": st.sampled_from(["hybrid", "linear", "sqrt", "log"]),
    "observe_action": st.booleans(),
    "observe_error_integral": st.booleans(),
    "integral_gate_deg": st.floats(0.0, 360.0),
    "integral_time": _log_uniform(1e-6, 1e7),
    "actuator": st.sampled_from(["torque", "wheels", "wheels", "rw"]),
    "wheel_axes": st.one_of(
        st.lists(_vec3(2.0), min_size=2, max_size=9),
        st.just([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]]),  # coplanar
        st.just([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]),  # a zero axis
    ),
    "wheel_inertia": st.one_of(_log_uniform(1e-8, 20.0), st.lists(_log_uniform(1e-8, 20.0), min_size=3, max_size=5)),
    "wheel_max_torque": st.one_of(_log_uniform(1e-7, 120.0), st.lists(_log_uniform(1e-7, 120.0), min_size=4, max_size=4)),
    "wheel_max_speed": _log_uniform(1e-3, 2e4),
    "max_initial_wheel_speed": st.one_of(st.just(0.0), _log_uniform(1e-3, 2e4)),
    # the uncertainty options (envs.uncertainty), inside and outside their ranges
    "disturbance_torque_randomization": st.floats(0.0, 110.0),
    "attitude_noise_deg": st.floats(0.0, 190.0),
    "gyro_noise_std": st.floats(0.0, 1.2),
    "gyro_bias_std": st.floats(0.0, 1.2),
    "actuator_misalignment_deg": st.floats(0.0, 190.0),
    "control_delay": st.one_of(st.integers(-1, 4), st.just(10**400), st.just(2.0)),
    "wheel_failure_probability": st.floats(0.0, 1.1),
    "wheel_failure_window": st.one_of(st.none(), _log_uniform(1e-3, 2e7)),
}
#: dt and control_period: the default, a consistent pair in range, or either alone (any value, in range or not)
_TIMING = st.one_of(
    st.just({}),
    _dt_and_period().map(lambda t: {"dt": t[0], "control_period": t[1]}),
    st.sampled_from([1e-4, 0.01, 0.1, 0.25, 0.5, 1.0, 10.0, 20.0, 1e-5]).map(lambda dt: {"dt": dt}),
    _log_uniform(1e-5, 5000.0).map(lambda period: {"control_period": period}),
)
_ORBIT_KWARGS = {
    "altitude_range": st.one_of(
        st.tuples(_log_uniform(1e5, 1.1e9), _log_uniform(1e5, 1.1e9)).map(sorted).map(tuple),
        st.tuples(_log_uniform(1e3, 2e9), _log_uniform(1e3, 2e9)),
    ),
    "max_eccentricity": st.floats(0.0, 0.3),
}
_TASK_KWARGS = {
    SPIN: {
        "orbit_frame": st.sampled_from(["hill", "velocity", "hill", "velocity", "lvlh"]),
        "o_spin": st.integers(-1, 3),
        "b_spin": st.integers(-1, 3),
        "omega_spin": st.floats(-3.0, 3.0),
        **_ORBIT_KWARGS,
    },
    POINT: {
        "camera_axis_C": _vec3(1e200),
        "sigma_CB": _vec3(1e200),
        "heading_noise_deg": st.floats(0.0, 190.0),
        "fov_deg": st.one_of(st.none(), st.floats(0.0, 370.0)),
        "search_rate_B": _vec3(3.0),
        "opnav_axis_spin_rate": st.floats(-3.0, 3.0),
        "search_pattern": st.sampled_from(["body_fixed", "spiral", "spiral", "raster"]),
        "scan_speed": _log_uniform(1e-4, 10.0),
        "scan_spacing_deg": st.one_of(st.none(), st.floats(0.0, 200.0)),
        "small_angle": st.floats(0.0, 4.0),
        "time_out": st.floats(0.0, 1e4),
        **_ORBIT_KWARGS,
    },
}
_TASK_KWARGS[SEARCH] = _TASK_KWARGS[POINT]


def _options(num_envs):
    rates = st.floats(0.0, 60.0).flatmap(lambda r: _vec3(1.0).map(lambda v: (r * np.asarray(v) / max(np.linalg.norm(v), 1e-300)).tolist()))
    per_env = st.lists(_vec3(1e3), min_size=num_envs, max_size=num_envs)
    return st.fixed_dictionaries(
        {},
        optional={
            "sigma_BN": st.one_of(_vec3(1e200), _vec3(2.0), per_env, _JUNK),
            "omega_BN_B": st.one_of(rates, st.lists(rates, min_size=num_envs, max_size=num_envs), _JUNK),
            "omega_BN_N": st.just([0.0, 0.0, 0.0]),  # not an option
            "wheel_speeds": st.one_of(st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=5), _JUNK),
        },
    )


def _assert_clear(exc, names):
    """A refusal names what was wrong: one of the arguments (or options) given."""
    assert isinstance(exc, ValueError | TypeError), f"{type(exc).__name__}: {exc}"
    assert any(name in str(exc) for name in names), f"the message names none of {sorted(names)}: {exc}"


def _in_reward_range(core, reward, terminated):
    """Reward inside ``core.reward_range`` (to a relative round-off of 1e-12, as ``envs.validation``), or the terminal reward."""
    lo, hi = core.reward_range
    tol = 1e-12 * max(1.0, abs(lo))
    return np.all(((reward >= lo - tol) & (reward <= hi)) | (terminated & (reward == core.terminal_reward)))


def _assert_batch_ok(core, obs, reward, terminated):
    assert obs.dtype == np.float32 and np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 1.0)
    assert np.all(np.linalg.norm(core.sigma_BN, axis=1) <= 1.0 + 1e-12)
    assert np.all(np.linalg.norm(core.omega_BN_B, axis=1) * core.dt <= MAX_RATE_DT * (1.0 + 1e-12))
    if reward is not None:
        assert np.all(np.isfinite(reward))
        assert _in_reward_range(core, reward, terminated)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_construction_and_reset_fuzz(data):
    """Any construction kwargs and reset options: a clear ValueError/TypeError, or finite in-space results for 20 steps."""
    env_id = data.draw(st.sampled_from(envs.ENV_IDS), label="env_id")
    names = {**_SPACECRAFT_KWARGS, **_TASK_KWARGS[env_id]}
    chosen = data.draw(st.lists(st.sampled_from(sorted(names)), max_size=8, unique=True), label="kwargs")
    kwargs = {name: data.draw(names[name], label=name) for name in chosen}
    kwargs.update(data.draw(_TIMING, label="dt, control_period"))
    junk = data.draw(st.lists(st.sampled_from(sorted(names)), max_size=2, unique=True), label="junk kwargs")
    kwargs.update({name: data.draw(_JUNK, label=name) for name in junk})
    vector = data.draw(st.booleans(), label="vector")
    if vector:
        kwargs.update(data.draw(st.fixed_dictionaries({}, optional={"autoreset_mode": st.sampled_from(["NextStep", "SameStep"])})))
        num_envs = data.draw(st.integers(1, 4), label="num_envs")
    else:
        num_envs = 1
    try:
        env = _make_vec(env_id, num_envs, max_episode_steps=8, **kwargs) if vector else gym.make(env_id, max_episode_steps=8, **kwargs)
    except Exception as exc:  # the assertion names any other exception
        _assert_clear(exc, set(kwargs))
        event("refused at construction")
        return
    core = env.unwrapped.core
    options = data.draw(_options(num_envs), label="options")
    try:
        obs, _ = env.reset(seed=0, options=options or None)
    except Exception as exc:
        _assert_clear(exc, {f"options['{k}']" for k in options} | {"reset options"})
        event("refused at reset")
        return
    event("stepped")
    _assert_batch_ok(core, np.asarray(obs).reshape(num_envs, -1), None, None)
    saturated = data.draw(st.booleans(), label="saturated")
    rng = np.random.default_rng(data.draw(st.integers(0, 2**16), label="seed"))
    for _ in range(20):
        shape = env.action_space.shape
        action = np.where(rng.random(shape) < 0.5, -5.0, 5.0) if saturated else rng.uniform(-2.0, 2.0, shape)
        obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
        batch = np.asarray(obs).reshape(num_envs, -1), np.atleast_1d(reward), np.atleast_1d(terminated)
        _assert_batch_ok(core, *batch)
        if not vector and (terminated or truncated):
            env.reset()
