"""Orbit frames and attitude tracking error: geometry, rates against finite differences, bad input."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from attitude_gym.guidance import AttRefMsg, attitude_tracking_error, hill_point, velocity_point
from attitude_gym.guidance.kinematics import mrp_to_dcm

MU_EARTH = 3.986004418e14  # [m^3/s^2]


def _two_body(r0, v0, times, mu=MU_EARTH):
    def f(_, y):
        r = y[:3]
        return np.concatenate([y[3:], -mu * r / np.linalg.norm(r) ** 3])

    sol = solve_ivp(f, (times[0], times[-1]), np.concatenate([r0, v0]), t_eval=times, rtol=1e-13, atol=1e-6, method="DOP853")
    return sol.y[:3].T, sol.y[3:].T


@pytest.fixture(params=["circular", "elliptic", "hyperbolic"])
def orbit(request):
    r0 = np.array([7.0e6, 0.5e6, 1.0e6])
    vc = np.sqrt(MU_EARTH / np.linalg.norm(r0))
    i_h = np.array([0.1, -0.3, 1.0])
    i_h /= np.linalg.norm(i_h)
    t_hat = np.cross(i_h, r0 / np.linalg.norm(r0))
    t_hat /= np.linalg.norm(t_hat)
    speed = {"circular": 1.0, "elliptic": 1.2, "hyperbolic": 1.6}[request.param]
    radial = 0.0 if request.param == "circular" else 0.15
    r_hat = r0 / np.linalg.norm(r0)
    # keep the circular case exactly circular: velocity orthogonal to the plane normal and the radius
    r0 = r0 - np.dot(r0, i_h) * i_h
    v0 = vc * (speed * t_hat + radial * r_hat)
    return r0, v0


def _frame_rate_by_finite_difference(make_ref, r0, v0, h=0.1):
    times = np.array([-h, 0.0, h]) + 100.0
    rs, vs = _two_body(r0, v0, np.concatenate([[0.0], times]))
    refs = [make_ref(r, v) for r, v in zip(rs[1:], vs[1:], strict=True)]
    RN = [mrp_to_dcm(ref.sigma_RN) for ref in refs]
    dRN = (RN[2] - RN[0]) / (2 * h)
    w_tilde = -RN[1].T @ dRN  # d[RN]/dt = -[RN][omega_N~]
    omega_fd = np.array([w_tilde[2, 1], w_tilde[0, 2], w_tilde[1, 0]])
    domega_fd = (refs[2].omega_RN_N - refs[0].omega_RN_N) / (2 * h)
    return refs[1], omega_fd, domega_fd


@pytest.mark.parametrize("frame", ["hill", "velocity"])
def test_frame_rates_match_finite_differences(orbit, frame):
    r0, v0 = orbit
    make = (lambda r, v: hill_point(r, v)) if frame == "hill" else (lambda r, v: velocity_point(r, v, MU_EARTH))
    ref, omega_fd, domega_fd = _frame_rate_by_finite_difference(make, r0, v0)
    scale = np.linalg.norm(ref.omega_RN_N)
    np.testing.assert_allclose(ref.omega_RN_N, omega_fd, atol=1e-7 * scale)
    np.testing.assert_allclose(ref.domega_RN_N, domega_fd, atol=1e-6 * np.linalg.norm(ref.domega_RN_N) + 1e-15)


def test_hill_and_velocity_frame_geometry(orbit):
    r, v = orbit
    HN = mrp_to_dcm(hill_point(r, v).sigma_RN)
    VN = mrp_to_dcm(velocity_point(r, v, MU_EARTH).sigma_RN)
    for C in (HN, VN):
        np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(C) == pytest.approx(1.0)
    np.testing.assert_allclose(HN[0], r / np.linalg.norm(r), atol=1e-12)
    np.testing.assert_allclose(VN[1], v / np.linalg.norm(v), atol=1e-12)
    h = np.cross(r, v)
    np.testing.assert_allclose(HN[2], h / np.linalg.norm(h), atol=1e-12)
    np.testing.assert_allclose(VN[2], HN[2], atol=1e-12)


def test_velocity_frame_equals_hill_frame_on_a_circular_orbit():
    r = np.array([7.0e6, 0.0, 0.0])
    v = np.array([0.0, np.sqrt(MU_EARTH / 7.0e6), 0.0])
    H, V = hill_point(r, v), velocity_point(r, v, MU_EARTH)
    assert H.allclose(V, atol=1e-12)


def test_celestial_body_state_is_subtracted():
    r, v = np.array([7.0e6, 1.0e5, 2.0e5]), np.array([100.0, 7500.0, 1000.0])
    r_P, v_P = np.array([1.5e11, -2e10, 3e9]), np.array([-3e4, 1e3, 5.0])
    assert hill_point(r + r_P, v + v_P, r_P, v_P).allclose(hill_point(r, v), atol=1e-9)
    assert velocity_point(r + r_P, v + v_P, MU_EARTH, r_P, v_P).allclose(velocity_point(r, v, MU_EARTH), atol=1e-9)


def test_batch_equals_single_calls():
    rng = np.random.default_rng(3)
    r = rng.normal(size=(20, 3)) * 7e6
    v = rng.normal(size=(20, 3)) * 7e3
    for make in (lambda r, v: hill_point(r, v), lambda r, v: velocity_point(r, v, MU_EARTH)):
        batch = make(r, v)
        assert batch.batch_size == 20
        for k in range(20):
            single = make(r[k], v[k])
            for name in ("sigma_RN", "omega_RN_N", "domega_RN_N"):
                np.testing.assert_array_equal(getattr(batch, name)[k], getattr(single, name))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: hill_point([0, 0, 0], [1, 0, 0]), "centre"),
        (lambda: hill_point([7e6, 0, 0], [1e3, 0, 0]), "parallel"),
        (lambda: velocity_point([7e6, 0, 0], [0, 0, 0], MU_EARTH), "parallel"),
        (lambda: velocity_point([7e6, 0, 0], [0, 7e3, 0], 0.0), "mu"),
        (lambda: hill_point([7e6, 0], [0, 7e3, 0]), "r_BN_N"),
        (lambda: hill_point([7e6, 0, 0], [0, np.nan, 0]), "v_BN_N"),
        (lambda: hill_point(np.ones((2, 3)), np.ones((3, 3))), "shape"),
        (lambda: hill_point([7e6, 0, 0], [0, 7e3, 0], r_PN_N=[1, 2]), "r_PN_N"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


# ------------------------------------------------------------------- tracking error
def test_tracking_error_definitions():
    rng = np.random.default_rng(7)
    for _ in range(50):
        sigma_BN, omega = rng.normal(size=3) * 0.6, rng.normal(size=3) * 0.1
        ref = AttRefMsg(rng.normal(size=3) * 0.6, rng.normal(size=3) * 0.01, rng.normal(size=3) * 1e-4)
        g = attitude_tracking_error(sigma_BN, omega, ref)
        BN, RN = mrp_to_dcm(sigma_BN), mrp_to_dcm(ref.sigma_RN)
        np.testing.assert_allclose(mrp_to_dcm(g.sigma_BR), BN @ RN.T, atol=1e-10)
        assert np.linalg.norm(g.sigma_BR) <= 1.0 + 1e-15
        np.testing.assert_allclose(g.omega_RN_B, BN @ ref.omega_RN_N, atol=1e-15)
        np.testing.assert_allclose(g.domega_RN_B, BN @ ref.domega_RN_N, atol=1e-15)
        np.testing.assert_allclose(g.omega_BR_B, omega - BN @ ref.omega_RN_N, atol=1e-15)


def test_tracking_error_zero_on_the_reference():
    sigma = np.array([0.1, -0.4, 0.2])
    w_N = np.array([1e-3, 2e-3, -5e-4])
    g = attitude_tracking_error(sigma, mrp_to_dcm(sigma) @ w_N, AttRefMsg(sigma, w_N, np.zeros(3)))
    np.testing.assert_allclose(g.sigma_BR, 0.0, atol=1e-15)
    np.testing.assert_allclose(g.omega_BR_B, 0.0, atol=1e-15)


def test_tracking_error_broadcasts_one_reference_over_a_batch():
    rng = np.random.default_rng(1)
    S, W = rng.normal(size=(5, 3)) * 0.5, rng.normal(size=(5, 3))
    ref = AttRefMsg([0.1, 0.2, 0.3], [0, 0, 1e-3], [0, 0, 0])
    batch = attitude_tracking_error(S, W, ref)
    for k in range(5):
        assert batch[k].allclose(attitude_tracking_error(S[k], W[k], ref), atol=0)


def test_tracking_error_bad_input():
    ref = AttRefMsg(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="ref holds 2"):
        attitude_tracking_error(np.zeros((3, 3)), np.zeros((3, 3)), ref)
    with pytest.raises(ValueError, match="AttRefMsg"):
        attitude_tracking_error(np.zeros(3), np.zeros(3), (0, 0, 0))
    with pytest.raises(ValueError, match="omega_BN_B"):
        attitude_tracking_error(np.zeros(3), [0, 0, np.inf], AttRefMsg(np.zeros(3), np.zeros(3), np.zeros(3)))
    with pytest.raises(ValueError, match=r"AttRefMsg\.omega_RN_N"):
        AttRefMsg(np.zeros(3), np.zeros((2, 3)), np.zeros(3))
