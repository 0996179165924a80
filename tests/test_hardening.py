"""Issue 26: the wheel and uncertainty hardening findings, one group of tests per numbered finding.

Each test failed on the code before the fix (run with the main checkout first on the path) and passes after it.
"""

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray
from attitude_gym.envs import orbit_axis_spin_env, uncertainty_levels
from attitude_gym.envs.core import AttitudeCore
from attitude_gym.envs.dynamics import _gyroscopic_coefficients, propagate_wheels
from attitude_gym.envs.validation import EnvValidationError, check_env_suite
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES, DEFAULT_WHEEL_INERTIA
from attitude_gym.guidance.kinematics import dcm_to_mrp
from attitude_gym.guidance.orbit_axis_spin import _initial_spin_angle
from attitude_gym.guidance.orbit_frames import orbit_frame_arrays

SPIN, POINT, SEARCH = envs.ENV_IDS
SPIN_WHEELS, POINT_WHEELS = envs.WHEEL_ENV_IDS
#: a 6U CubeSat [kg m^2], with the default wheels (0.2 N m s each at 6000 rpm): fast wheels for its size
CUBESAT = np.diag([0.05, 0.06, 0.08])
JS = np.full(4, DEFAULT_WHEEL_INERTIA)


def _vec(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


# ------------------------------------------------------------------ 1. stiffness of stored wheel momentum
@pytest.fixture(scope="module")
def cubesat_coast():
    """The issue's coast: initial rate, wheel speeds, 300 s, and the converged final rate (DOP853, rtol 1e-11).

    The torque-free body with wheels, ``[M] w' = -w x ([M] w + p)``, ``p`` the wheels' absolute momentum (constant
    without motor torque): an independent integration of the model of ``envs.dynamics``.
    """
    scipy_integrate = pytest.importorskip("scipy.integrate")
    omega0, speeds, duration = np.array([0.02, 0.0, 0.0]), np.full(4, 628.0), 300.0
    M = CUBESAT - (DEFAULT_WHEEL_AXES.T * JS) @ DEFAULT_WHEEL_AXES
    M_inv = np.linalg.inv(M)
    p = (JS * (speeds + DEFAULT_WHEEL_AXES @ omega0)) @ DEFAULT_WHEEL_AXES

    def rhs(_t, w):
        h = M @ w + p
        return M_inv @ np.array([h[1] * w[2] - h[2] * w[1], h[2] * w[0] - h[0] * w[2], h[0] * w[1] - h[1] * w[0]])

    sol = scipy_integrate.solve_ivp(rhs, (0.0, duration), omega0, method="DOP853", rtol=1e-11, atol=1e-14)
    return omega0, speeds, sol.y[:, -1]


def _cubesat_env_rate(dt, omega0, speeds, steps):
    env = gym.make(SPIN_WHEELS, inertia=CUBESAT, dt=dt, max_episode_steps=steps + 1)
    env.reset(seed=0, options={"omega_BN_B": omega0, "wheel_speeds": speeds})
    for _ in range(steps):
        _, _, terminated, _, info = env.step(np.zeros(4, dtype=np.float32))
        assert not terminated
    return info["omega_BN_B"]


def test_cubesat_with_fast_wheels_matches_the_converged_reference_at_dt_0_001(cubesat_coast):
    """The issue's silent case: 300 s torque-free with 628 rad/s wheels; at dt = 0.001 the env is the converged answer."""
    omega0, speeds, ref = cubesat_coast
    np.testing.assert_allclose(ref[:2], [-0.0172, -0.0093], atol=1e-4)  # the issue's figures: the wobble is real
    omega = _cubesat_env_rate(0.001, omega0, speeds, 300)
    assert np.linalg.norm(omega - ref) < 1e-5 * np.linalg.norm(ref), (omega, ref)  # measured 1.1e-7


def test_cubesat_with_fast_wheels_is_refused_at_dt_0_1_with_the_dt_that_works():
    """At dt = 0.1 the same body nutates at 8.5 rad/s (0.85 rad per RK4 step): the env ended at omega ~ [0, 1e-5, 0]."""
    with pytest.raises(ValueError, match=r"nutate at up to 9\.317 rad/s.*use dt <= 0\.02683 s, or wheel_max_speed <= 168\.6 rad/s"):
        gym.make(SPIN_WHEELS, inertia=CUBESAT)
    # the run-time guard: the public propagator refuses the step instead of damping the wobble away
    with pytest.raises(ValueError, match=r"\(\|omega\| \+ nu\) dt <= 0\.5"):
        propagate_wheels(np.zeros(3), [0.02, 0.0, 0.0], np.full(4, 628.0), np.zeros(4), CUBESAT, DEFAULT_WHEEL_AXES, JS, 1.0, 0.1)


def test_cubesat_just_inside_the_construction_bound_stays_near_the_reference(cubesat_coast):
    """dt = 0.025 s (the bound says <= 0.0268): accepted, and within 5 % of the converged rate after 12,000 RK4 steps."""
    omega0, speeds, ref = cubesat_coast
    omega = _cubesat_env_rate(0.025, omega0, speeds, 300)
    assert np.linalg.norm(omega - ref) < 0.05 * np.linalg.norm(ref), (omega, ref)  # measured 4.1 %


def test_the_issue_repro_with_heavy_fast_wheels_is_refused_at_construction():
    kwargs = {"wheel_inertia": 0.5, "wheel_max_speed": 2000.0, "max_initial_wheel_speed": 2000.0}
    with pytest.raises(ValueError, match=r"wheels can store 2309 N m s.*use dt <= 0\.0006839 s, or wheel_max_speed <= 13\.68 rad/s"):
        gym.make(SPIN_WHEELS, **kwargs)
    # check_env_suite no longer reports it as "action clipping": the configuration is refused before any check runs
    with pytest.raises(ValueError, match="nutate") as caught:
        check_env_suite(SPIN_WHEELS, n_steps=64, **kwargs)
    assert not isinstance(caught.value, EnvValidationError)


def test_wheel_momentum_beyond_the_range_ends_the_episode_at_run_time():
    """Stored momentum that nutates the body faster than 0.5 / dt ends the episode (out_of_range), the state kept."""
    from attitude_gym.envs.stiffness import nutation_rate

    env = gym.make(SPIN_WHEELS)
    env.reset(seed=1, options={"omega_BN_B": np.zeros(3)})
    core = env.unwrapped.core
    M = core.inertia[0] - (DEFAULT_WHEEL_AXES.T * JS) @ DEFAULT_WHEEL_AXES
    speeds = np.full(4, 2.0e5)  # far beyond the speed limit (set directly: no argument reaches it)
    p = (JS * speeds) @ DEFAULT_WHEEL_AXES
    assert nutation_rate(M, p) * core.dt > 1.0  # 1.8 rad per RK4 step, with a body at rest (which stays at rest)
    core.wheel_speeds[0] = speeds
    sigma = core.sigma_BN[0].copy()
    _, reward, terminated, _, _ = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and core.out_of_range[0] and reward == core.terminal_reward
    np.testing.assert_array_equal(core.sigma_BN[0], sigma)


def test_nutation_rate_and_reachable_momentum():
    from attitude_gym.envs.stiffness import LIMITS_NUTATION_DT, nutation_rate, reachable_wheel_momentum

    M = np.diag([2.0, 3.0, 5.0])
    assert nutation_rate(M, [0.0, 0.0, 6.0]) == pytest.approx(6.0 / np.sqrt(6.0), rel=1e-14)  # h / sqrt(m1 m2)
    # the pyramid's worst axis holds 4 / sqrt(3) wheels' momentum; with axes free, all four
    h = JS * 600.0
    assert reachable_wheel_momentum(DEFAULT_WHEEL_AXES, JS, np.full(4, 600.0)) == pytest.approx(h[0] * 4 / np.sqrt(3), rel=1e-14)
    assert reachable_wheel_momentum(DEFAULT_WHEEL_AXES, JS, np.full(4, 600.0), any_axes=True) == pytest.approx(4 * h[0], rel=1e-14)
    # the default spacecraft keeps its wheels far inside the bound
    core = gym.make(SPIN_WHEELS).unwrapped.core
    assert reachable_wheel_momentum(DEFAULT_WHEEL_AXES, JS, core.wheels.max_speed) / 6.9 * core.dt < 0.05 * LIMITS_NUTATION_DT


# ------------------------------------------------------------------ 2. misalignment and an indefinite [M]
def test_misalignment_that_can_make_the_true_M_indefinite_is_refused_with_the_bound():
    """inertia = eye, wheel_axes = eye, Js = 0.9 at 2 deg: 32/200 episodes had [M] indefinite (a free body spun up)."""
    kwargs = {"inertia": np.eye(3), "wheel_axes": np.eye(3), "wheel_inertia": 0.9, "wheel_max_speed": 0.01}
    gym.make(SPIN_WHEELS, **kwargs)  # nominal axes: [M] = 0.1 I, fine
    with pytest.raises(ValueError, match=r"actuator_misalignment_deg > 0 .* = 1 kg m\^2 against sum Js = 2\.7 kg m\^2"):
        gym.make(SPIN_WHEELS, actuator_misalignment_deg=2.0, **kwargs)


def test_valid_misaligned_configs_keep_their_draws():
    """No redraw: the true axes are still R_i g_i of the episode's draw (the same bits as before the check existed)."""
    n = 64
    vec = _vec(SPIN_WHEELS, n, actuator_misalignment_deg=2.0, inertia_randomization=0.1)
    vec.reset(seed=6)
    core = vec.unwrapped.core
    R = core.uncertainty.draw_episode(core.noise_keys, 4)["misalignment"]
    np.testing.assert_array_equal(core.wheel_axes, np.einsum("kwij,wj->kwi", R, DEFAULT_WHEEL_AXES))
    M = core.inertia - np.einsum("kwi,w,kwj->kij", core.wheel_axes, JS, core.wheel_axes)
    assert np.all(np.linalg.eigvalsh(M)[:, 0] > 0.0)


# ------------------------------------------------------------------ 3. reset linear in num_envs, same bits
def _old_parameters(core, i, u):
    """The parameter row of spacecraft ``i`` as the per-spacecraft reset computed it (inertia and wheel columns)."""
    from attitude_gym.envs.actuators.wheels import P_WHEEL, P_WHEEL_STRIDE

    a = core.inertia_randomization
    f = (1.0 - a) + ((1.0 + a) - (1.0 - a)) * u
    moments, axes = np.linalg.eigh(core.inertia_nominal)
    J = (axes * (moments * f)) @ axes.T
    J = 0.5 * (J + J.T)
    J_inv = np.linalg.inv(J)
    G = _gyroscopic_coefficients(tuple(map(tuple, J)), tuple(map(tuple, J_inv)))
    row = list(J.ravel()) + list(J_inv.ravel()) + list(core.max_torque_nominal) + list(G)
    cols = core._p[i, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * 4].reshape(4, P_WHEEL_STRIDE)
    g = cols[:, 0:3]
    M = J - (g.T * JS) @ g
    M = 0.5 * (M + M.T)
    M_inv = np.linalg.inv(M)
    row += list(M_inv.ravel()) + list(_gyroscopic_coefficients(tuple(map(tuple, M)), tuple(map(tuple, M_inv))))
    return np.array(row)


def test_reset_with_wheels_and_inertia_randomization_reads_no_whole_wheel_array(monkeypatch):
    """The reset used core.wheel_axes[i] (a copy of all N spacecraft's axes) per spacecraft: quadratic in num_envs."""
    from attitude_gym.envs.actuators.wheels import P_WHEEL_MINV, WheelActuator

    calls = {"n": 0}

    def counting(original):
        def counted(self, core):
            calls["n"] += 1
            return original(self, core)

        return counted

    for name in ("true_axes", "available"):  # core.wheel_axes / core.wheel_available: a copy of all N spacecraft's rows
        monkeypatch.setattr(WheelActuator, name, counting(getattr(WheelActuator, name)))
    n = 40
    vec = _vec(SPIN_WHEELS, n, inertia_randomization=0.2, wheel_failure_probability=0.5)
    uniforms = {}
    real = AttitudeCore._randomize_inertia

    def spy(self, idx, u):
        uniforms["u"] = np.array(u)
        return real(self, idx, u)

    monkeypatch.setattr(AttitudeCore, "_randomize_inertia", spy)
    vec.reset(seed=2)
    assert calls["n"] == 0
    core = vec.unwrapped.core
    u = uniforms["u"]
    assert u.shape == (n, 3)
    for i in range(n):  # the same bits as the per-spacecraft computation
        np.testing.assert_array_equal(core._p[i, : P_WHEEL_MINV + 27], _old_parameters(core, i, u[i]))


# ------------------------------------------------------------------ 4. pickle keeps the constant vector read-only
@pytest.mark.parametrize("clone", [lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy], ids=["pickle", "deepcopy"])
def test_a_copied_env_keeps_its_constants_read_only_and_compiles_nothing_new(clone):
    env = gym.make(SPIN)
    env.reset(seed=0)
    env.step(np.zeros(3, dtype=np.float32))
    signatures = len(env.unwrapped.core._step_kernel.signatures)
    twin = clone(env)
    assert not twin.unwrapped.core._cfg.flags.writeable
    out = twin.step(np.zeros(3, dtype=np.float32))
    for kernel in (env.unwrapped.core._step_kernel, twin.unwrapped.core._step_kernel):
        assert len(kernel.signatures) == signatures  # no second specialisation for a writeable constant vector
    np.testing.assert_array_equal(out[0], env.step(np.zeros(3, dtype=np.float32))[0])


# ------------------------------------------------------------------ 5, 6. wheel arrays: huge ints, text, bools, complex
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"wheel_inertia": [10**400] * 4}, "wheel_inertia"),
        ({"wheel_axes": [[10**400, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]}, "wheel_axes"),
        ({"wheel_max_torque": [10**400] * 4}, "wheel_max_torque"),
        ({"wheel_max_speed": [1.0, 2.0, 10**400, 3.0]}, "wheel_max_speed"),
    ],
)
def test_huge_integers_in_wheel_arrays_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=rf"{name} .*within float64's range"):
        gym.make(SPIN_WHEELS, **kwargs)


def test_huge_integers_in_the_wheel_speeds_option_name_it():
    env = gym.make(SPIN_WHEELS)
    with pytest.raises(ValueError, match=r"options\['wheel_speeds'\] .*within float64's range"):
        env.reset(seed=0, options={"wheel_speeds": [10**400, 0, 0, 0]})


AXES = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"wheel_inertia": ["1e-3"] * 4}, "wheel_inertia"),
        ({"wheel_axes": [["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"], ["1", "1", "1"]]}, "wheel_axes"),
        ({"wheel_max_speed": np.array(["100"] * 4)}, "wheel_max_speed"),
        ({"wheel_inertia": [1e-3 + 0j] * 4}, "wheel_inertia"),
        ({"wheel_max_torque": np.full(4, 0.01 + 0.0j)}, "wheel_max_torque"),
        ({"wheel_axes": np.array(AXES, dtype=complex)}, "wheel_axes"),
        ({"wheel_max_torque": [True] * 4}, "wheel_max_torque"),
        ({"wheel_max_speed": [100.0, 100.0, True, 100.0]}, "wheel_max_speed"),
        ({"wheel_axes": np.eye(3, dtype=bool)}, "wheel_axes"),
    ],
)
def test_text_complex_and_bool_entries_in_wheel_arrays_are_refused_like_the_scalars(kwargs, name):
    with pytest.raises(ValueError, match=rf"{name} must be .*no text, bools or complex numbers"):
        gym.make(SPIN_WHEELS, **kwargs)


@pytest.mark.parametrize("speeds", [["0"] * 4, [0j] * 4, [True, False, False, False]])
def test_text_complex_and_bool_wheel_speeds_are_refused(speeds):
    env = gym.make(SPIN_WHEELS)
    with pytest.raises(ValueError, match=r"options\['wheel_speeds'\] must be .*no text"):
        env.reset(seed=0, options={"wheel_speeds": speeds})


def test_plain_numeric_wheel_arrays_still_work():
    env = gym.make(SPIN_WHEELS, wheel_inertia=np.full(4, 3e-4, dtype=np.float32), wheel_max_speed=[600, 600, 600, 600])
    env.reset(seed=0, options={"wheel_speeds": np.array([1, 2, 3, 4], dtype=np.int64)})
    np.testing.assert_array_equal(env.unwrapped.core.wheel_speeds[0], [1.0, 2.0, 3.0, 4.0])


# ------------------------------------------------------------------ 7. one conditioning threshold
def test_the_env_refuses_the_wheel_sets_the_baselines_refuse():
    from attitude_gym.envs.wheels import MAX_AXIS_CONDITION  # the one threshold, which the baselines read

    assert MAX_AXIS_CONDITION == 1e10
    axes = [[1, 0, 6.75e-6], [0.7071, 0.7071, 0], [0, 1, 0], [-0.7071, 0.7071, 0]]  # the issue's: env made, MRPFeedback raised
    with pytest.raises(ValueError, match=r"wheel_axes must span 3D"):
        gym.make(SPIN_WHEELS, wheel_axes=axes)
    with pytest.raises(ValueError, match="do not span"):
        RWMotorTorque(WheelArray(axes, JS))


@pytest.mark.parametrize("tilt", [5e-6, 1e-5, 1.5e-5, 1.9e-5, 2.1e-5, 3e-5, 1e-4])  # cond(G^T G) = 1e10 at 2e-5
def test_env_and_rw_motor_torque_agree_on_every_axis_set(tilt):
    axes = [[1, 0, tilt], [0.7071, 0.7071, 0], [0, 1, 0], [-0.7071, 0.7071, 0]]
    try:
        env = gym.make(SPIN_WHEELS, wheel_axes=axes, inertia=np.diag([10.0, 9.0, 7.0]))
    except ValueError as exc:
        assert "span 3D" in str(exc)
        env = None
    try:
        RWMotorTorque(WheelArray(axes, JS))
        baseline = True
    except ValueError:
        baseline = False
    assert (env is not None) == baseline, tilt
    if env is not None:
        MRPFeedback.from_env(env)


# ------------------------------------------------------------------ 8. inertia_randomization with wheels
def test_inertia_randomization_with_wheels_names_it_and_its_condition():
    kwargs = {"inertia": np.eye(3), "wheel_axes": np.eye(3), "wheel_inertia": 0.85, "wheel_max_speed": 0.01}
    gym.make(SPIN_WHEELS, **kwargs)  # the nominal [M] = 0.15 I is fine
    with pytest.raises(ValueError, match=r"inertia_randomization=0\.2 .*\(1 - inertia_randomization\) \[I\] - sum Js g g\^T .*< 0\.15"):
        gym.make(SPIN_WHEELS, inertia_randomization=0.2, **kwargs)


# ------------------------------------------------------------------ 9. module-prefixed ids
@pytest.mark.parametrize("env_id", [SPIN, SPIN_WHEELS, POINT_WHEELS])
def test_uncertainty_levels_accept_the_module_prefixed_id_gym_make_accepts(env_id):
    prefixed = f"attitude_gym.envs:{env_id}"
    gym.make(prefixed).close()
    assert uncertainty_levels.is_wheel_env(prefixed) == uncertainty_levels.is_wheel_env(env_id)
    assert uncertainty_levels.robust_env_kwargs(prefixed) == uncertainty_levels.robust_env_kwargs(env_id)
    with pytest.raises(ValueError, match="not a registered env id"):
        uncertainty_levels.is_wheel_env("attitude_gym.envs:AttitudeGym/NoSuch-v0")


# ------------------------------------------------------------------ 10. the spin reference starts from navigation
def test_the_spin_reference_starts_from_the_navigated_attitude():
    """A flight reference starts from what navigation says (Basilisk's orbitAxisSpin reads the navigated attitude)."""
    n = 16
    vec = _vec(SPIN, n, attitude_noise_deg=5.0)
    _, info = vec.reset(seed=4)
    core = vec.unwrapped.core
    R0N = orbit_frame_arrays(False, core.r_BN_N, core.v_BN_N, core.mu)[0]
    o, b = core.spin.o_spin, core.spin.b_spin
    nav = [_initial_spin_angle(tuple(info["sigma_BN_nav"][i]), tuple(dcm_to_mrp(R0N[i])), o, b) for i in range(n)]
    true = [_initial_spin_angle(tuple(core.sigma_BN[i]), tuple(dcm_to_mrp(R0N[i])), o, b) for i in range(n)]
    np.testing.assert_allclose(core.spin_angle, nav, rtol=0.0, atol=1e-12)
    assert np.max(np.abs(np.asarray(nav) - true)) > 1e-3  # the noise moves it: the choice matters
    doc = orbit_axis_spin_env.__doc__ + orbit_axis_spin_env.OrbitAxisSpinEnv.__doc__
    assert "initialised the short way from the navigated attitude" in doc
