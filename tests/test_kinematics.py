"""Property tests of guidance.kinematics: round trips, shadow sets, composition, and scipy."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from attitude_gym.guidance import kinematics as kin

finite = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)
angle = st.floats(-10.0, 10.0, allow_nan=False)
axis = st.integers(0, 2)

TOL = 1e-12


def _dcm_close(a, b, tol=TOL):
    np.testing.assert_allclose(a, b, atol=tol, rtol=0)


def _is_rotation(C):
    _dcm_close(C @ C.T, np.eye(3))
    assert np.linalg.det(C) == pytest.approx(1.0, abs=TOL)


@given(vec3)
def test_mrp_dcm_round_trip_and_shadow(sigma):
    C = kin.mrp_to_dcm(sigma)
    _is_rotation(C)
    back = kin.dcm_to_mrp(C)
    assert np.linalg.norm(back) <= 1.0 + 1e-15
    # the shadow set describes the same rotation; dcm_to_mrp returns the one with |s| <= 1
    _dcm_close(kin.mrp_to_dcm(back), C, 1e-10)
    s = kin.mrp_shadow(sigma)
    assert np.linalg.norm(s) <= 1.0 + 1e-15
    _dcm_close(kin.mrp_to_dcm(s), C, 1e-10)


@given(vec3)
def test_prv_dcm_round_trip(prv):
    C = kin.prv_to_dcm(prv)
    _is_rotation(C)
    back = kin.dcm_to_prv(C)
    phi = np.linalg.norm(back)
    assert 0.0 <= phi <= np.pi + 1e-12
    _dcm_close(kin.prv_to_dcm(back), C, 1e-10)
    # the principal angle matches the one of the MRP of the same DCM
    assert phi == pytest.approx(kin.mrp_principal_angle(kin.dcm_to_mrp(C)), abs=1e-9)


@given(angle, axis)
def test_Mi_is_prv_about_axis(theta, i):
    e = np.eye(3)[i]
    _dcm_close(kin.Mi(theta, i), kin.prv_to_dcm(theta * e))


def test_Mi_textbook_form():
    c, s = np.cos(0.3), np.sin(0.3)
    _dcm_close(kin.Mi(0.3, 2), [[c, s, 0], [-s, c, 0], [0, 0, 1]])
    _dcm_close(kin.Mi(0.3, 0), [[1, 0, 0], [0, c, s], [0, -s, c]])
    _dcm_close(kin.Mi(0.3, 1), [[c, 0, -s], [0, 1, 0], [s, 0, c]])


@given(vec3, vec3)
def test_compose_matches_dcm_product(s1, s2):
    sigma_FN = kin.compose_mrp(s2, s1)  # [FN] = [FB(s2)][BN(s1)]
    assert np.linalg.norm(sigma_FN) <= 1.0 + 1e-15
    _dcm_close(kin.mrp_to_dcm(sigma_FN), kin.mrp_to_dcm(s2) @ kin.mrp_to_dcm(s1), 1e-9)


@given(vec3, vec3)
def test_relative_mrp_matches_dcm_product(sigma_BN, sigma_RN):
    sigma_BR = kin.relative_mrp(sigma_BN, sigma_RN)
    assert np.linalg.norm(sigma_BR) <= 1.0 + 1e-15
    _dcm_close(kin.mrp_to_dcm(sigma_BR), kin.mrp_to_dcm(sigma_BN) @ kin.mrp_to_dcm(sigma_RN).T, 1e-9)


def test_compose_near_360_deg_is_finite():
    # two 179.9 deg rotations about the same axis: the composite formula is near its singular branch
    s = np.tan(np.deg2rad(179.9) / 4) * np.array([0.0, 0.0, 1.0])
    out = kin.compose_mrp(s, s)
    assert np.all(np.isfinite(out))
    _dcm_close(kin.mrp_to_dcm(out), kin.mrp_to_dcm(s) @ kin.mrp_to_dcm(s))


@given(vec3, vec3)
def test_mrp_rate_matches_b_matrix_and_dcm_derivative(sigma, omega):
    sigma = kin.mrp_shadow(sigma)
    omega = omega / 10.0
    np.testing.assert_allclose(kin.mrp_rate(sigma, omega), 0.25 * kin.mrp_b_matrix(sigma) @ omega, atol=1e-12)
    # d[BN]/dt = -[omega~][BN]
    h = 1e-6
    C = kin.mrp_to_dcm(sigma)
    dC = (kin.mrp_to_dcm(sigma + h * kin.mrp_rate(sigma, omega)) - kin.mrp_to_dcm(sigma - h * kin.mrp_rate(sigma, omega))) / (2 * h)
    np.testing.assert_allclose(dC, -kin.tilde(omega) @ C, atol=1e-6 * (1 + np.abs(omega).max()))


@settings(max_examples=50)
@given(arrays(np.float64, (4,), elements=st.floats(-1, 1, allow_nan=False)))
def test_against_scipy(q):
    if np.linalg.norm(q) < 1e-3:
        return
    rot = Rotation.from_quat(q)  # scalar last, active rotation
    C_active = rot.as_matrix()
    # passive DCM [BN] of a frame B turned by the active rotation is its transpose
    BN = C_active.T
    sigma = kin.dcm_to_mrp(BN)
    prv = rot.as_rotvec()
    if np.linalg.norm(prv) < np.pi - 1e-6:
        np.testing.assert_allclose(kin.dcm_to_prv(BN), prv, atol=1e-9)
    np.testing.assert_allclose(kin.mrp_to_dcm(sigma), BN, atol=1e-12)
    mrp_scipy = rot.as_mrp()
    np.testing.assert_allclose(kin.mrp_to_dcm(mrp_scipy), BN, atol=1e-12)


def test_batches_equal_single_calls():
    rng = np.random.default_rng(0)
    S = rng.normal(size=(50, 3))
    W = rng.normal(size=(50, 3))
    for fn, args in [
        (kin.mrp_to_dcm, (S,)),
        (kin.mrp_shadow, (S,)),
        (kin.mrp_b_matrix, (S,)),
        (kin.prv_to_dcm, (S,)),
        (kin.mrp_rate, (S, W)),
        (kin.compose_mrp, (S, W)),
        (kin.relative_mrp, (S, W)),
    ]:
        batch = fn(*args)
        for k in range(len(S)):
            np.testing.assert_array_equal(batch[k], fn(*(a[k] for a in args)))
    C = kin.mrp_to_dcm(S)
    for fn in (kin.dcm_to_mrp, kin.dcm_to_prv, kin.dcm_to_ep):
        batch = fn(C)
        for k in range(len(S)):
            np.testing.assert_array_equal(batch[k], fn(C[k]))


def test_sheppard_handles_180_deg_rotations():
    for i in range(3):
        C = kin.Mi(np.pi, i)
        beta = kin.dcm_to_ep(C)
        assert beta[0] >= 0.0
        np.testing.assert_allclose(np.abs(beta[1:]), np.eye(3)[i], atol=1e-12)
        assert np.linalg.norm(kin.dcm_to_mrp(C)) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: kin.mrp_to_dcm([1.0, 2.0]), "sigma"),
        (lambda: kin.mrp_to_dcm([np.nan, 0.0, 0.0]), "sigma"),
        (lambda: kin.dcm_to_mrp(np.eye(2)), "C"),
        (lambda: kin.compose_mrp([0, 0, 0], [np.inf, 0, 0]), "sigma_BN"),
        (lambda: kin.Mi(0.1, 3), "axis"),
        (lambda: kin.Mi(0.1, 1.0), "axis"),
        (lambda: kin.mrp_rate([0, 0, 0], "abc"), "omega"),
    ],
)
def test_bad_input_names_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
