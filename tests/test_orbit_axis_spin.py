"""OrbitAxisSpin: memo equations (1b), (2b), (3)-(7), the short-way initialisation, bad input."""

import itertools

import numpy as np
import pytest

from attitude_gym.guidance import AttRefMsg, OrbitAxisSpin, attitude_tracking_error, hill_point
from attitude_gym.guidance.kinematics import dcm_to_mrp, mrp_principal_angle, mrp_to_dcm, prv_to_dcm, tilde

PAIRS = list(itertools.product(range(3), range(3)))
MU = 3.986004418e14


def _random_mrp(rng, n=None):
    q = rng.normal(size=(4,) if n is None else (n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    return q[..., 1:] / (1 + q[..., :1])  # uniform over SO(3)


def _short_way_frame(BN, b_spin, o_hat_N):
    """Body axes turned by the minimal rotation taking body axis b_spin onto o_hat (Rodrigues, in N)."""
    b_hat = BN[b_spin]
    v, c = np.cross(b_hat, o_hat_N), b_hat @ o_hat_N
    R = np.eye(3) + tilde(v) + tilde(v) @ tilde(v) / (1 + c)  # active rotation, N components
    return (R @ BN.T).T


def _orbit_ref(t):
    a = 7.2e6
    n = np.sqrt(MU / a**3)
    r = a * np.array([np.cos(n * t), np.sin(n * t) * np.cos(0.5), np.sin(n * t) * np.sin(0.5)])
    v = a * n * np.array([-np.sin(n * t), np.cos(n * t) * np.cos(0.5), np.cos(n * t) * np.sin(0.5)])
    return hill_point(r, v)


@pytest.mark.parametrize(("o_spin", "b_spin"), PAIRS)
def test_initialisation_is_the_body_turned_the_short_way(o_spin, b_spin):
    rng = np.random.default_rng(10 * o_spin + b_spin)
    ref0 = _orbit_ref(123.0)
    R0N = mrp_to_dcm(ref0.sigma_RN)
    for sigma_BN in _random_mrp(rng, 40):
        spin = OrbitAxisSpin(o_spin, b_spin, 0.05)
        phi0 = spin.reset(sigma_BN, ref0)
        assert -np.pi < phi0 <= np.pi
        ref = spin.update(ref0, 0.0)
        BN, RN = mrp_to_dcm(sigma_BN), mrp_to_dcm(ref.sigma_RN)
        np.testing.assert_allclose(RN, _short_way_frame(BN, b_spin, R0N[o_spin]), atol=1e-10)
        # the tracking error is the smallest rotation that puts b_spin on o_spin
        err = mrp_principal_angle(attitude_tracking_error(sigma_BN, np.zeros(3), ref).sigma_BR)
        assert err == pytest.approx(np.arccos(np.clip(BN[b_spin] @ R0N[o_spin], -1, 1)), abs=1e-9)


@pytest.mark.parametrize(("o_spin", "b_spin"), PAIRS)
def test_body_axis_on_orbit_axis_and_spin_angle_advance(o_spin, b_spin):
    rng = np.random.default_rng(1)
    omega_spin, dt, k = 0.07, 0.5, 40
    spin = OrbitAxisSpin(o_spin, b_spin, omega_spin)
    phi0 = spin.reset(_random_mrp(rng), _orbit_ref(0.0))
    for step in range(1, k + 1):
        ref0 = _orbit_ref(step * dt)
        ref = spin.update(ref0, dt)
        RN, R0N = mrp_to_dcm(ref.sigma_RN), mrp_to_dcm(ref0.sigma_RN)
        np.testing.assert_allclose(RN[b_spin], R0N[o_spin], atol=1e-12)
        np.testing.assert_allclose(RN @ RN.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(RN) == pytest.approx(1.0)
    assert spin.spin_angle == pytest.approx(phi0 + k * omega_spin * dt, abs=1e-12)


def test_spun_frame_is_eq3_with_cyclic_row_mapping():
    # [RN] rows (b+k)%3 are rows (o+k)%3 of [M_o(phi)][R0N]
    ref0 = _orbit_ref(50.0)
    R0N = mrp_to_dcm(ref0.sigma_RN)
    for o_spin, b_spin in PAIRS:
        spin = OrbitAxisSpin(o_spin, b_spin, 0.1)
        spin.reset(np.zeros(3), ref0)
        phi = spin.spin_angle + 0.1 * 2.0
        RN = mrp_to_dcm(spin.update(ref0, 2.0).sigma_RN)
        SN = prv_to_dcm(phi * np.eye(3)[o_spin]) @ R0N
        for k in range(3):
            np.testing.assert_allclose(RN[(b_spin + k) % 3], SN[(o_spin + k) % 3], atol=1e-12)


def _synthetic_R0(t, R0N_0, w_N, dw_N):
    """R0 turning with the inertial rate w_N + dw_N t (small dw): a frame that is not an unperturbed Hill frame."""
    angle_vec = w_N * t + 0.5 * dw_N * t**2  # exact when w_N and dw_N are parallel
    return AttRefMsg(dcm_to_mrp(R0N_0 @ prv_to_dcm(angle_vec)), w_N + dw_N * t, dw_N)


@pytest.mark.parametrize(("o_spin", "b_spin"), [(0, 2), (1, 1), (2, 0)])
def test_rates_match_finite_differences_general_form(o_spin, b_spin):
    rng = np.random.default_rng(4)
    R0N_0 = mrp_to_dcm(_random_mrp(rng))
    w_dir = rng.normal(size=3)
    w_dir /= np.linalg.norm(w_dir)  # not along any orbit axis
    w_N, dw_N = 0.02 * w_dir, 1e-3 * w_dir
    spin = OrbitAxisSpin(o_spin, b_spin, 0.3)
    spin.reset(_random_mrp(rng), _synthetic_R0(0.0, R0N_0, w_N, dw_N))
    h, t = 1e-3, 10.0
    spin.update(_synthetic_R0(0.0, R0N_0, w_N, dw_N), t - h)
    refs = [spin.update(_synthetic_R0(t - h + j * h, R0N_0, w_N, dw_N), 0.0 if j == 0 else h) for j in range(3)]
    RN = [mrp_to_dcm(r.sigma_RN) for r in refs]
    w_tilde = -RN[1].T @ (RN[2] - RN[0]) / (2 * h)
    omega_fd = np.array([w_tilde[2, 1], w_tilde[0, 2], w_tilde[1, 0]])
    np.testing.assert_allclose(refs[1].omega_RN_N, omega_fd, atol=1e-7)
    domega_fd = (refs[2].omega_RN_N - refs[0].omega_RN_N) / (2 * h)
    np.testing.assert_allclose(refs[1].domega_RN_N, domega_fd, atol=1e-7)
    # eq. (2b): the transport term omega_R0N x (omega_spin o_hat) is present
    o_hat = mrp_to_dcm(_synthetic_R0(t, R0N_0, w_N, dw_N).sigma_RN)[o_spin]
    np.testing.assert_allclose(refs[1].domega_RN_N, dw_N + np.cross(w_N + dw_N * t, 0.3 * o_hat), atol=1e-12)


def test_anti_aligned_start_is_finite_and_180_deg():
    ref0 = _orbit_ref(0.0)
    R0N = mrp_to_dcm(ref0.sigma_RN)
    BN = prv_to_dcm(np.pi * R0N[1]) @ R0N  # body axis 0 opposite orbit axis 0
    sigma_BN = dcm_to_mrp(BN)
    spin = OrbitAxisSpin(0, 0, 0.01)
    spin.reset(sigma_BN, ref0)
    ref = spin.update(ref0, 0.0)
    err = attitude_tracking_error(sigma_BN, np.zeros(3), ref).sigma_BR
    assert np.all(np.isfinite(err))
    assert mrp_principal_angle(err) == pytest.approx(np.pi, abs=1e-7)


def test_batch_and_masked_reset():
    rng = np.random.default_rng(8)
    n = 12
    sig = _random_mrp(rng, n)
    ref0_single = _orbit_ref(10.0)
    ref0 = AttRefMsg(*(np.tile(getattr(ref0_single, f), (n, 1)) for f in ("sigma_RN", "omega_RN_N", "domega_RN_N")))
    batch = OrbitAxisSpin(2, 1, 0.05)
    phi = batch.reset(sig, ref0)
    out = batch.update(ref0, 1.0)
    for k in range(n):
        single = OrbitAxisSpin(2, 1, 0.05)
        assert single.reset(sig[k], ref0_single) == phi[k]
        assert single.update(ref0_single, 1.0).allclose(out[k], atol=0)
    mask = np.zeros(n, dtype=bool)
    mask[3] = True
    before = batch.spin_angle
    new = batch.reset(_random_mrp(rng, n), ref0, mask=mask)
    np.testing.assert_array_equal(new[~mask], before[~mask])
    assert new[3] != before[3]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: OrbitAxisSpin(3, 0, 0.1), "o_spin"),
        (lambda: OrbitAxisSpin(0, -1, 0.1), "b_spin"),
        (lambda: OrbitAxisSpin(0, 1.0, 0.1), "b_spin"),
        (lambda: OrbitAxisSpin(0, True, 0.1), "b_spin"),
        (lambda: OrbitAxisSpin(0, 0, np.inf), "omega_spin"),
        (lambda: OrbitAxisSpin(0, 0, "0.1"), "omega_spin"),
        (lambda: OrbitAxisSpin(0, 0, 0.1).reset([0, 0], _orbit_ref(0.0)), "sigma_BN"),
        (lambda: OrbitAxisSpin(0, 0, 0.1).reset(np.zeros(3), (0, 0, 0)), "ref0"),
        (lambda: OrbitAxisSpin(0, 0, 0.1).reset(np.zeros((2, 3)), _orbit_ref(0.0)), "shape"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_update_before_reset_and_negative_dt():
    spin = OrbitAxisSpin(0, 0, 0.1)
    with pytest.raises(RuntimeError, match="reset"):
        spin.update(_orbit_ref(0.0), 1.0)
    spin.reset(np.zeros(3), _orbit_ref(0.0))
    with pytest.raises(ValueError, match="dt"):
        spin.update(_orbit_ref(0.0), -1.0)
