"""Tests of envs.dynamics (rigid-body attitude) and envs.orbit (two-body orbits)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from attitude_gym.envs.dynamics import _gyroscopic_coefficients, check_inertia, propagate
from attitude_gym.envs.orbit import elements_to_rv, kepler_propagate
from attitude_gym.guidance.kinematics import mrp_to_dcm, prv_to_dcm

# A full (non-diagonal) physical inertia [kg m^2], principal moments ~ (6.5, 9.2, 12.3).
INERTIA = np.array([[12.0, 1.1, -0.6], [1.1, 9.0, 0.4], [-0.6, 0.4, 7.0]])
MU_EARTH = 3.986004418e14


def _random_states(n, rate, seed=0):
    rng = np.random.default_rng(seed)
    sigma = rng.uniform(-0.6, 0.6, (n, 3))
    omega = rng.normal(size=(n, 3))
    omega *= rate / np.linalg.norm(omega, axis=1, keepdims=True)
    return sigma, omega


def _random_inertias(n, seed=1):
    rng = np.random.default_rng(seed)
    moments = rng.uniform(5.0, 10.0, (n, 3))  # any three in [5, 10] obey the triangle inequality
    R = Rotation.random(n, random_state=seed).as_matrix()
    J = R @ (moments[:, :, None] * np.eye(3)) @ np.swapaxes(R, 1, 2)
    return 0.5 * (J + np.swapaxes(J, 1, 2))


def _momentum_energy(sigma, omega, inertia):
    """Angular momentum in N components, [BN]^T I omega [N m s], and kinetic energy [J]."""
    h_B = np.einsum("...ij,...j->...i", inertia, omega)
    h_N = np.einsum("...ji,...j->...i", mrp_to_dcm(sigma), h_B)
    return h_N, 0.5 * np.einsum("...i,...i->...", omega, h_B)


# ------------------------------------------------------------------ conservation
def test_torque_free_conservation_over_1000s():
    # Tumbling at 0.1 rad/s (5.7 deg/s) about no principal axis; the RK4 error grows as
    # (|omega| dt)^4, and at this rate it stays ~1e-10 in momentum over 1000 s.
    sigma0, omega0 = _random_states(16, 0.1)
    h0, e0 = _momentum_energy(sigma0, omega0, INERTIA)
    sigma, omega = sigma0, omega0
    for _ in range(1000):  # 1000 control periods of 1 s, as the env calls it
        sigma, omega = propagate(sigma, omega, np.zeros(3), INERTIA, 1.0, 0.1)
        assert np.all(np.linalg.norm(sigma, axis=1) <= 1.0)
    h, e = _momentum_energy(sigma, omega, INERTIA)
    h_err = np.linalg.norm(h - h0, axis=1) / np.linalg.norm(h0, axis=1)
    e_err = np.abs(e / e0 - 1.0)
    assert h_err.max() < 1e-9, h_err.max()
    assert e_err.max() < 1e-9, e_err.max()


def test_chained_calls_equal_one_long_call():
    sigma0, omega0 = _random_states(4, 0.3)
    torque = np.array([0.02, -0.01, 0.0])
    sigma, omega = sigma0, omega0
    for _ in range(50):
        sigma, omega = propagate(sigma, omega, torque, INERTIA, 1.0, 0.1)
    one_call = propagate(sigma0, omega0, torque, INERTIA, 50.0, 0.1)
    np.testing.assert_array_equal(one_call[0], sigma)
    np.testing.assert_array_equal(one_call[1], omega)


def test_rk4_is_fourth_order():
    sigma0, omega0 = _random_states(4, 0.3)
    torque = np.array([0.01, -0.02, 0.015])
    ref = propagate(sigma0, omega0, torque, INERTIA, 20.0, 0.00625)
    errs = [np.abs(propagate(sigma0, omega0, torque, INERTIA, 20.0, dt)[1] - ref[1]).max() for dt in (0.2, 0.1)]
    assert 12.0 < errs[0] / errs[1] < 20.0  # 2^4 = 16


# ------------------------------------------------------------------ batching
def test_batch_equals_single_bit_for_bit():
    sigma, omega = _random_states(32, 0.2, seed=3)
    rng = np.random.default_rng(4)
    torque = rng.uniform(-0.05, 0.05, (32, 3))
    r = rng.normal(size=(32, 3)) * 7.0e6
    inertias = _random_inertias(32)
    for J in (INERTIA, inertias):
        kw = {"r_BN_N": r, "mu": MU_EARTH, "extra_torque_B": torque[::-1]}
        s_b, w_b = propagate(sigma, omega, torque, J, 3.0, 0.1, **kw)
        for k in range(32):
            Jk = J if J.ndim == 2 else J[k]
            kwk = {"r_BN_N": r[k], "mu": MU_EARTH, "extra_torque_B": torque[::-1][k]}
            s_k, w_k = propagate(sigma[k], omega[k], torque[k], Jk, 3.0, 0.1, **kwk)
            assert s_k.shape == (3,)
            np.testing.assert_array_equal(s_b[k], s_k)
            np.testing.assert_array_equal(w_b[k], w_k)


def test_per_spacecraft_inertia():
    sigma, omega = _random_states(8, 0.2, seed=5)
    torque = np.array([0.01, 0.0, -0.01])
    shared = propagate(sigma, omega, torque, INERTIA, 2.0, 0.1)
    copies = propagate(sigma, omega, torque, np.broadcast_to(INERTIA, (8, 3, 3)), 2.0, 0.1)
    np.testing.assert_array_equal(shared[1], copies[1])
    J = _random_inertias(8)
    mixed = propagate(sigma, omega, torque, J, 2.0, 0.1)
    for k in range(8):
        np.testing.assert_array_equal(mixed[1][k], propagate(sigma[k], omega[k], torque, J[k], 2.0, 0.1)[1])
    assert not np.allclose(mixed[1], shared[1])


def test_a_lane_batch_gives_each_spacecraft_the_bits_it_gets_alone():
    # propagate runs LANES spacecraft per SIMD batch; 70 spacecraft make a full batch and a partial one
    sigma, omega = _random_states(70, 0.1)
    J = _random_inertias(70)
    torque = np.linspace(-0.02, 0.02, 210).reshape(70, 3)
    s_p, w_p = propagate(sigma, omega, torque, J, 1.0, 0.1)
    for k in (0, 1, 63, 64, 69):
        s_k, w_k = propagate(sigma[k], omega[k], torque[k], J[k], 1.0, 0.1)
        np.testing.assert_array_equal(s_k, s_p[k])
        np.testing.assert_array_equal(w_k, w_p[k])


# ------------------------------------------------------------------ analytic cases
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_constant_torque_about_principal_axis_from_rest(axis):
    moments, vectors = np.linalg.eigh(INERTIA)
    e_hat = vectors[:, axis]
    L = 0.02  # [N m]
    sigma0 = np.array([0.1, -0.2, 0.05])
    sigma, omega = sigma0, np.zeros(3)
    for t in range(1, 61):  # the spin angle reaches ~5 rad: through the shadow switch at pi
        sigma, omega = propagate(sigma, omega, L * e_hat, INERTIA, 1.0, 0.1)
        angle = 0.5 * L / moments[axis] * t**2
        np.testing.assert_allclose(omega, L / moments[axis] * t * e_hat, rtol=0, atol=1e-14)
        # [BN](t) = R(angle about e_hat) [BN](0); prv_to_dcm gives that passive rotation.
        expected = prv_to_dcm(angle * e_hat) @ mrp_to_dcm(sigma0)
        # omega is linear in t, which RK4 integrates exactly; the MRP kinematics carry the
        # RK4 truncation error, ~1e-11 at 0.18 rad/s after 60 s.
        np.testing.assert_allclose(mrp_to_dcm(sigma), expected, rtol=0, atol=1e-10)
        assert np.linalg.norm(sigma) <= 1.0


def test_extra_torque_adds_to_commanded_torque():
    sigma, omega = _random_states(4, 0.1)
    a, b = np.array([0.01, 0.02, -0.01]), np.array([[0.003, 0.0, 0.001]] * 4)
    np.testing.assert_array_equal(
        propagate(sigma, omega, a, INERTIA, 1.0, 0.1, extra_torque_B=b)[1], propagate(sigma, omega, a + b, INERTIA, 1.0, 0.1)[1]
    )


def test_gravity_gradient_matches_independent_integration():
    """Euler + MRP with L_gg = 3 mu/|r|^5 r_B x I r_B, r frozen, against scipy (DOP853, Rotation)."""
    r_N = np.array([4.0e6, -3.0e6, 4.5e6])
    sigma0, omega0 = np.array([0.2, 0.4, -0.1]), np.array([0.001, -0.002, 0.0015])
    J, Jinv = INERTIA, np.linalg.inv(INERTIA)

    def rhs(t, y):
        # scipy's Rotation.from_mrp(sigma) is the active rotation whose matrix is [NB] = [BN]^T.
        BN = Rotation.from_mrp(y[:3]).as_matrix().T
        r_B = BN @ r_N
        L = 3.0 * MU_EARTH / np.linalg.norm(r_B) ** 5 * np.cross(r_B, J @ r_B)
        s, w = y[:3], y[3:]
        B = (1 - s @ s) * np.eye(3) + 2 * np.array([[0, -s[2], s[1]], [s[2], 0, -s[0]], [-s[1], s[0], 0]]) + 2 * np.outer(s, s)
        return np.r_[0.25 * B @ w, Jinv @ (L - np.cross(w, J @ w))]

    sol = solve_ivp(rhs, (0.0, 100.0), np.r_[sigma0, omega0], method="DOP853", rtol=1e-12, atol=1e-14)
    sigma, omega = propagate(sigma0, omega0, np.zeros(3), J, 100.0, 0.1, r_BN_N=r_N, mu=MU_EARTH)
    np.testing.assert_allclose(sigma, sol.y[:3, -1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(omega, sol.y[3:, -1], rtol=0, atol=1e-12)
    no_gg = propagate(sigma0, omega0, np.zeros(3), J, 100.0, 0.1)[1]
    assert np.abs(no_gg - omega).max() > 1e-6  # the torque is really there (~1e-5 N m)


def test_gravity_gradient_equilibrium():
    # Body axes aligned with N, diagonal inertia, r along x: r_B x I r_B = 0, the body stays at rest.
    sigma, omega = propagate(np.zeros(3), np.zeros(3), np.zeros(3), np.diag([5.0, 6.0, 7.0]), 10.0, 0.1, r_BN_N=[7e6, 0, 0], mu=MU_EARTH)
    np.testing.assert_array_equal(omega, np.zeros(3))
    np.testing.assert_array_equal(sigma, np.zeros(3))


@settings(max_examples=50, deadline=None)
@given(
    arrays(np.float64, 3, elements=st.floats(-5.0, 5.0)),
    arrays(np.float64, 3, elements=st.floats(-2.0, 2.0)),
    arrays(np.float64, 3, elements=st.floats(-1.0, 1.0)),
)
def test_sigma_stays_in_unit_ball(sigma0, omega0, torque):
    sigma = sigma0  # any finite MRP, also |sigma| > 1, is accepted as input
    for _ in range(5):
        sigma, omega0 = propagate(sigma, omega0, torque, INERTIA, 1.0, 0.1)
        assert np.linalg.norm(sigma) <= 1.0


def test_step_count_tolerates_round_off():
    sigma, omega = _random_states(3, 0.1)
    torque = np.array([0.01, 0.0, 0.0])
    chained = (sigma, omega)
    for _ in range(3):
        chained = propagate(*chained, torque, INERTIA, 0.1, 0.1)
    once = propagate(sigma, omega, torque, INERTIA, 0.3, 0.1)  # 0.3/0.1 = 2.9999999999999996
    np.testing.assert_array_equal(once[0], chained[0])
    propagate(sigma, omega, torque, INERTIA, 1.0, 0.1)  # 9.999999999999998 steps
    propagate(sigma, omega, torque, INERTIA, 0.7, 0.07)


# ------------------------------------------------------------------ inertia checks
def test_check_inertia_accepts_physical_tensors():
    np.testing.assert_array_equal(check_inertia(INERTIA), INERTIA)
    check_inertia(np.diag([1.0, 2.0, 3.0]))  # flat plate: on the triangle boundary
    R = Rotation.from_euler("xyz", [0.3, -1.2, 2.0]).as_matrix()
    check_inertia(R @ np.diag([1.0, 2.0, 3.0]) @ R.T)  # round-off asymmetry, boundary moments
    assert check_inertia(_random_inertias(4)).shape == (4, 3, 3)


@pytest.mark.parametrize(
    ("inertia", "match"),
    [
        ([[10.0, 1.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]], "symmetric"),
        (np.diag([10.0, -1.0, 10.0]), "positive definite"),
        (np.diag([10.0, 0.0, 10.0]), "positive definite"),
        (np.diag([1.0, 1.0, 3.0]), "triangle"),
        (np.eye(2), "shape"),
        ([[np.nan, 0, 0], [0, 1, 0], [0, 0, 1]], "finite"),
        ("abc", "3x3"),
    ],
)
def test_check_inertia_refuses_unphysical(inertia, match):
    with pytest.raises(ValueError, match=match) as info:
        check_inertia(inertia, name="J_hub")
    assert "J_hub" in str(info.value)
    with pytest.raises(ValueError, match="inertia"):
        propagate(np.zeros(3), np.zeros(3), np.zeros(3), inertia, 1.0, 0.1)


def test_check_inertia_names_the_batch_index():
    J = _random_inertias(5)
    J[3] = np.diag([1.0, 1.0, 3.0])
    with pytest.raises(ValueError, match=r"inertia\[3\].*triangle"):
        check_inertia(J)


GOOD = {
    "sigma_BN": np.zeros((2, 3)),
    "omega_BN_B": np.zeros((2, 3)),
    "torque_B": np.zeros(3),
    "inertia": INERTIA,
    "duration": 1.0,
    "dt": 0.1,
}


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.1}, "dt"),
        ({"dt": np.nan}, "dt"),
        ({"duration": 0.0}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 1.05}, "duration"),
        ({"duration": 0.05}, "duration"),
        ({"duration": None}, "duration"),
        ({"torque_B": [0.0, np.nan, 0.0]}, "torque_B"),
        ({"torque_B": [0.0, 0.0]}, "torque_B"),
        ({"torque_B": np.zeros((3, 3))}, "torque_B"),
        ({"sigma_BN": np.zeros(4)}, "sigma_BN"),
        ({"sigma_BN": [[0.0, np.inf, 0.0]] * 2}, "sigma_BN"),
        ({"omega_BN_B": np.zeros(3)}, "omega_BN_B"),
        ({"omega_BN_B": np.zeros((2, 3, 1))}, "omega_BN_B"),
        ({"inertia": np.broadcast_to(INERTIA, (3, 3, 3))}, "inertia"),
        ({"inertia": np.zeros((3, 3, 1))}, "inertia"),
        ({"extra_torque_B": [np.nan, 0.0, 0.0]}, "extra_torque_B"),
        ({"extra_torque_B": np.zeros((5, 3))}, "extra_torque_B"),
        ({"r_BN_N": [7e6, 0.0, 0.0]}, "mu"),
        ({"mu": MU_EARTH}, "r_BN_N"),
        ({"r_BN_N": [7e6, 0.0, 0.0], "mu": -1.0}, "mu"),
        ({"r_BN_N": np.zeros(3), "mu": MU_EARTH}, "r_BN_N"),
        ({"r_BN_N": np.zeros((4, 3)), "mu": MU_EARTH}, "r_BN_N"),
    ],
)
def test_bad_input_names_the_argument(changes, name):
    with pytest.raises(ValueError, match=name):
        propagate(**{**GOOD, **changes})


def test_single_state_refuses_batched_arguments():
    with pytest.raises(ValueError, match="torque_B"):
        propagate(np.zeros(3), np.zeros(3), np.zeros((2, 3)), INERTIA, 1.0, 0.1)
    with pytest.raises(ValueError, match="inertia"):
        propagate(np.zeros(3), np.zeros(3), np.zeros(3), INERTIA[None], 1.0, 0.1)


# ====================================================================== orbits
def _orbits():
    # LEO circular, LEO, Molniya-like, GEO (equatorial: no node), and e = 0.95 from periapsis.
    a = np.array([7.0e6, 8.0e6, 2.6e7, 4.2164e7, 1.36e8])
    e = np.array([0.0, 0.1, 0.7, 0.01, 0.95])
    r, v = elements_to_rv(
        MU_EARTH, a, e, [0.5, 1.0, 1.1, 0.0, 2.0], [0.1, 2.0, 3.0, 0.0, -1.0], [0.3, -1.0, 4.7, 0.0, 0.5], [0.0, 1.0, 3.0, -2.0, 0.0]
    )
    return r, v, 2.0 * np.pi * np.sqrt(a**3 / MU_EARTH)


def _two_body(t, y):
    return np.r_[y[3:], -MU_EARTH * y[:3] / np.linalg.norm(y[:3]) ** 3]


def test_orbit_conserves_energy_and_momentum():
    r0, v0, _ = _orbits()
    for duration in (1.0, 1234.5, 86400.0, -5000.0):
        r, v = kepler_propagate(r0, v0, MU_EARTH, duration)
        energy0 = 0.5 * np.sum(v0 * v0, 1) - MU_EARTH / np.linalg.norm(r0, axis=1)
        energy = 0.5 * np.sum(v * v, 1) - MU_EARTH / np.linalg.norm(r, axis=1)
        np.testing.assert_allclose(energy, energy0, rtol=1e-11)
        np.testing.assert_allclose(np.cross(r, v), np.cross(r0, v0), rtol=1e-11)


def test_orbit_full_period_returns_to_start():
    r0, v0, period = _orbits()
    for k in range(len(period)):
        r, v = kepler_propagate(r0[k], v0[k], MU_EARTH, period[k])
        np.testing.assert_allclose(r, r0[k], rtol=0, atol=1e-9 * np.linalg.norm(r0[k]))
        np.testing.assert_allclose(v, v0[k], rtol=0, atol=1e-9 * np.linalg.norm(v0[k]))


@pytest.mark.parametrize("fraction", [0.013, 0.37, 0.999, 1.3])
def test_orbit_matches_numerical_integration(fraction):
    r0, v0, period = _orbits()
    r, v = kepler_propagate(r0, v0, MU_EARTH, fraction * period[0])  # batch, one duration
    for k in range(len(period)):
        t = fraction * period[k]
        rk, vk = kepler_propagate(r0[k], v0[k], MU_EARTH, t)
        if k == 0:
            np.testing.assert_allclose(r[0], rk, rtol=1e-13)
            np.testing.assert_allclose(v[0], vk, rtol=1e-13)
        t_ref = t
        if k == 4:  # DOP853 itself errs by ~3e-9 over a whole e = 0.95 orbit: integrate the shorter way round
            t_ref = np.remainder(t + 0.5 * period[k], period[k]) - 0.5 * period[k]
        sol = solve_ivp(_two_body, (0.0, t_ref), np.r_[r0[k], v0[k]], method="DOP853", rtol=1e-13, atol=1e-6)
        np.testing.assert_allclose(rk, sol.y[:3, -1], rtol=0, atol=1e-9 * np.linalg.norm(rk))
        np.testing.assert_allclose(vk, sol.y[3:, -1], rtol=0, atol=1e-9 * np.linalg.norm(vk))


def test_orbit_zero_duration_is_identity_and_backwards_inverts():
    r0, v0, _ = _orbits()
    np.testing.assert_array_equal(kepler_propagate(r0, v0, MU_EARTH, 0.0)[0], r0)
    r, v = kepler_propagate(*kepler_propagate(r0, v0, MU_EARTH, 3000.0), MU_EARTH, -3000.0)
    np.testing.assert_allclose(r, r0, rtol=0, atol=1e-6)  # [m]
    np.testing.assert_allclose(v, v0, rtol=0, atol=1e-9)  # [m/s]


def test_elements_to_rv_geometry():
    a, e, i, raan, argp, f = 8.0e6, 0.2, 0.7, 1.1, -0.4, 2.3
    r, v = elements_to_rv(MU_EARTH, a, e, i, raan, argp, f)
    assert r.shape == v.shape == (3,)
    p = a * (1 - e * e)
    h = np.cross(r, v)
    assert np.linalg.norm(r) == pytest.approx(p / (1 + e * np.cos(f)), rel=1e-14)
    assert np.linalg.norm(h) == pytest.approx(np.sqrt(MU_EARTH * p), rel=1e-14)
    assert 0.5 * v @ v - MU_EARTH / np.linalg.norm(r) == pytest.approx(-MU_EARTH / (2 * a), rel=1e-13)
    assert np.arccos(h[2] / np.linalg.norm(h)) == pytest.approx(i, rel=1e-13)
    node = np.cross([0, 0, 1.0], h)
    assert np.arctan2(node[1], node[0]) == pytest.approx(raan, rel=1e-13)
    np.testing.assert_allclose(elements_to_rv(MU_EARTH, 7e6, 0.0, 0.0, 0.0, 0.0, 0.0)[0], [7e6, 0, 0])
    rb, _ = elements_to_rv(MU_EARTH, [a, 2 * a], e, i, raan, argp, f)
    assert rb.shape == (2, 3)
    np.testing.assert_array_equal(rb[0], r)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: kepler_propagate([7e6, 0, 0], [0, 7.5e3, 0], 0.0, 10.0), "mu"),
        (lambda: kepler_propagate([7e6, 0, 0], [0, 7.5e3, 0], -MU_EARTH, 10.0), "mu"),
        (lambda: kepler_propagate([7e6, 0, 0], [0, 1.2e4, 0], MU_EARTH, 10.0), "hyperbolic"),
        (lambda: kepler_propagate([0, 0, 0], [0, 7.5e3, 0], MU_EARTH, 10.0), "r_BN_N"),
        (lambda: kepler_propagate([7e6, 0, 0], [[0, 7.5e3, 0]], MU_EARTH, 10.0), "v_BN_N"),
        (lambda: kepler_propagate([7e6, 0, np.nan], [0, 7.5e3, 0], MU_EARTH, 10.0), "r_BN_N"),
        (lambda: kepler_propagate([7e6, 0, 0], [0, 7.5e3, 0], MU_EARTH, np.inf), "duration"),
        (lambda: elements_to_rv(MU_EARTH, 7e6, -0.1, 0, 0, 0, 0), "e"),
        (lambda: elements_to_rv(MU_EARTH, 7e6, 1.0, 0, 0, 0, 0), "e"),
        (lambda: elements_to_rv(MU_EARTH, -7e6, 0.1, 0, 0, 0, 0), "a"),
        (lambda: elements_to_rv(0.0, 7e6, 0.1, 0, 0, 0, 0), "mu"),
        (lambda: elements_to_rv(MU_EARTH, 7e6, 0.1, 0, 0, 0, np.nan), "f"),
        (lambda: elements_to_rv(MU_EARTH, [7e6, 8e6], 0.1, [0, 0, 0], 0, 0, 0), "shapes"),
        (lambda: elements_to_rv(MU_EARTH, 7e6, 0.1, [[0.0]], 0, 0, 0), "i"),
    ],
)
def test_orbit_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_gyroscopic_quadratic_form_equals_the_cross_product_form():
    rng = np.random.default_rng(5)
    for J in _random_inertias(5):
        J_inv = np.linalg.inv(J)
        G = np.array(_gyroscopic_coefficients(tuple(map(tuple, J)), tuple(map(tuple, J_inv)))).reshape(3, 6)
        for w in rng.normal(0.0, 0.3, (20, 3)):
            q = np.array([w[0] ** 2, w[1] ** 2, w[2] ** 2, w[0] * w[1], w[0] * w[2], w[1] * w[2]])
            np.testing.assert_allclose(G @ q, J_inv @ np.cross(w, J @ w), rtol=1e-12, atol=1e-16)
