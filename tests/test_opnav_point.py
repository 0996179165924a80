"""OpNavPoint: the memo's four checks, pointing properties, the Basilisk-style options, bad input."""

import numpy as np
import pytest

from attitude_gym.guidance import OpNavPoint
from attitude_gym.guidance.kinematics import mrp_principal_angle, mrp_to_dcm

TOL = 1e-12  # memo, table 2
H_C = np.array([0.0, 0.0, 1.0])
H = np.array([1.0, 0.0, 0.0])
OMEGA_BN_B = np.array([0.01, 0.50, -0.20])
SEARCH = np.array([0.0, 0.0, 0.1])
SMALL_ANGLE = np.deg2rad(0.01)


def _nav(**kw):
    return OpNavPoint(H_C, small_angle=SMALL_ANGLE, omega_RN_B=SEARCH, **kw)


def _close(a, b, tol=TOL):
    np.testing.assert_allclose(a, b, atol=tol, rtol=0)


# ------------------------------------------------------------------ memo, section 4
def test_memo_check_1_heading_not_aligned():
    g = _nav().update(H, OMEGA_BN_B)
    _close(g.sigma_BR, np.tan(np.pi / 8) * np.array([0.0, -1.0, 0.0]))  # e = h x h_c, Phi = 90 deg
    _close(g.omega_BR_B, OMEGA_BN_B)
    _close(g.omega_RN_B, np.zeros(3))
    _close(g.domega_RN_B, np.zeros(3))


def test_memo_check_2_heading_below_min_unit_mag():
    g = _nav(min_unit_mag=0.1).update(0.05 * H, OMEGA_BN_B)
    _close(g.sigma_BR, np.zeros(3))
    _close(g.omega_BR_B, OMEGA_BN_B - SEARCH)
    _close(g.omega_RN_B, SEARCH)
    _close(g.domega_RN_B, np.zeros(3))


def test_memo_check_3_heading_aligned():
    g = _nav().update(H_C, OMEGA_BN_B)
    _close(g.sigma_BR, np.zeros(3))
    _close(g.omega_BR_B, OMEGA_BN_B)
    _close(g.omega_RN_B, np.zeros(3))
    _close(g.domega_RN_B, np.zeros(3))


@pytest.mark.parametrize("missing", ["invalid", "zero"])
def test_memo_check_4_no_heading_search_rate(missing):
    nav = _nav()
    g = nav.update(H, OMEGA_BN_B, valid=False) if missing == "invalid" else nav.update(np.zeros(3), OMEGA_BN_B)
    _close(g.sigma_BR, np.zeros(3))
    _close(g.omega_BR_B, OMEGA_BN_B - SEARCH)
    _close(g.omega_RN_B, SEARCH)
    _close(g.domega_RN_B, np.zeros(3))


# --------------------------------------------------------------------- properties
def test_reference_puts_camera_on_heading_by_the_smallest_rotation():
    rng = np.random.default_rng(11)
    for _ in range(200):
        h_c = rng.normal(size=3)
        h = rng.normal(size=3) * rng.uniform(0.1, 100.0)
        nav = OpNavPoint(h_c)
        g = nav.update(h, rng.normal(size=3))
        h_hat, hc_hat = h / np.linalg.norm(h), h_c / np.linalg.norm(h_c)
        _close(mrp_to_dcm(g.sigma_BR) @ hc_hat, h_hat, 1e-10)  # [BR] h_c = h_hat
        # the error angle is the angle between the axes: the smallest rotation
        assert mrp_principal_angle(g.sigma_BR) == pytest.approx(np.arccos(np.clip(h_hat @ hc_hat, -1, 1)), abs=1e-10)


@pytest.mark.parametrize("h_c", [[0, 0, 1], [1, 0, 0], [0.999, 0.05, 0.0], [1, 1, 1]])
def test_eigen_axis_180_is_orthogonal_and_used_near_anti_alignment(h_c):
    nav = OpNavPoint(h_c, small_angle=SMALL_ANGLE)
    hc = nav.h_c_B
    assert abs(nav.e_180_B @ hc) < 1e-15
    assert np.linalg.norm(nav.e_180_B) == pytest.approx(1.0)
    perp = np.cross(hc, nav.e_180_B)
    near = -hc + 0.5 * SMALL_ANGLE * perp  # within small_angle of anti-aligned
    for h in (-hc, near):
        g = nav.update(h, np.zeros(3))
        phi = np.arccos(np.clip(h @ hc / np.linalg.norm(h), -1, 1))
        _close(g.sigma_BR, np.tan(phi / 4) * nav.e_180_B)  # memo eq. 3 with e_180
    assert np.linalg.norm(nav.update(-hc + 3 * SMALL_ANGLE * perp, np.zeros(3)).sigma_BR) < 1.0


def test_exact_anti_alignment_without_small_angle_reports_180_deg():
    nav = OpNavPoint(H_C)  # small_angle = 0
    g = nav.update(-H_C, np.zeros(3))
    assert mrp_principal_angle(g.sigma_BR) == pytest.approx(np.pi)


def test_small_angle_zeroes_nearly_aligned_error():
    nav = _nav()
    assert np.all(nav.update([0.5 * SMALL_ANGLE, 0, 1], OMEGA_BN_B).sigma_BR == 0.0)
    assert np.linalg.norm(nav.update([2 * SMALL_ANGLE, 0, 1], OMEGA_BN_B).sigma_BR) > 0.0


def test_spin_rate_about_the_heading():
    g = OpNavPoint(H_C, opnav_axis_spin_rate=0.3, omega_RN_B=SEARCH).update(2 * H, OMEGA_BN_B)
    _close(g.omega_RN_B, 0.3 * H)
    _close(g.omega_BR_B, OMEGA_BN_B - 0.3 * H)
    g = OpNavPoint(H_C, opnav_axis_spin_rate=0.3, omega_RN_B=SEARCH).update(2 * H, OMEGA_BN_B, valid=False)
    _close(g.omega_RN_B, SEARCH)


def test_batch_equals_single_calls():
    rng = np.random.default_rng(5)
    h = rng.normal(size=(30, 3))
    h[0] = H_C
    h[1] = -H_C
    h[2] = 0.0
    w = rng.normal(size=(30, 3))
    valid = rng.uniform(size=30) > 0.2
    nav = _nav(min_unit_mag=0.2)
    batch = nav.update(h, w, valid=valid)
    for k in range(30):
        assert batch[k].allclose(nav.update(h[k], w[k], valid=bool(valid[k])), atol=0)


def test_camera_frame_option():
    sigma_CB = np.array([0.1, -0.3, 0.2])
    CB = mrp_to_dcm(sigma_CB)
    align_C = np.array([0.0, 0.0, 1.0])
    cam = OpNavPoint(align_C, sigma_CB=sigma_CB)
    body = OpNavPoint(CB.T @ align_C)
    r_C = np.array([0.3, -0.2, 0.9])
    assert cam.update_camera(r_C, OMEGA_BN_B).allclose(body.update(CB.T @ r_C, OMEGA_BN_B), atol=1e-15)
    # in the reference the camera boresight, in B components, lies on the heading
    g = cam.update_camera(r_C, OMEGA_BN_B)
    _close(mrp_to_dcm(g.sigma_BR) @ (CB.T @ align_C), CB.T @ r_C / np.linalg.norm(r_C), 1e-12)


def test_time_out_holds_the_heading_in_the_inertial_frame():
    nav = _nav(time_out=5.0)
    sigma0, sigma1 = np.array([0.1, 0.2, -0.1]), np.array([0.3, -0.1, 0.05])
    h_B0 = np.array([0.4, 0.1, 0.8])
    nav.update(h_B0, OMEGA_BN_B, sigma_BN=sigma0, time=0.0)
    held = nav.update(np.zeros(3), OMEGA_BN_B, valid=False, sigma_BN=sigma1, time=4.0)
    h_B1 = mrp_to_dcm(sigma1) @ mrp_to_dcm(sigma0).T @ h_B0
    assert held.allclose(_nav().update(h_B1, OMEGA_BN_B), atol=1e-15)
    expired = nav.update(np.zeros(3), OMEGA_BN_B, valid=False, sigma_BN=sigma1, time=5.5)
    _close(expired.sigma_BR, np.zeros(3))
    _close(expired.omega_RN_B, SEARCH)
    nav.reset()
    fresh = nav.update(np.zeros(3), OMEGA_BN_B, valid=False, sigma_BN=sigma1, time=6.0)
    _close(fresh.omega_RN_B, SEARCH)


def test_defaults_reproduce_the_memo_without_hold():
    nav = _nav()
    nav.update(H, OMEGA_BN_B)
    g = nav.update(H, OMEGA_BN_B, valid=False)  # no hold at time_out = 0
    _close(g.omega_RN_B, SEARCH)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: OpNavPoint([0, 0, 0]), "opnav_heading"),
        (lambda: OpNavPoint([0, 1]), "opnav_heading"),
        (lambda: OpNavPoint(H_C, min_unit_mag=-1), "min_unit_mag"),
        (lambda: OpNavPoint(H_C, small_angle=np.nan), "small_angle"),
        (lambda: OpNavPoint(H_C, omega_RN_B=[0, 0]), "omega_RN_B"),
        (lambda: OpNavPoint(H_C, time_out=-1.0), "time_out"),
        (lambda: OpNavPoint(H_C).update([1, 0, np.nan], OMEGA_BN_B), "r_B"),
        (lambda: OpNavPoint(H_C).update(np.ones((2, 3)), OMEGA_BN_B), "shape"),
        (lambda: OpNavPoint(H_C).update(H, OMEGA_BN_B, valid=1), "valid"),
        (lambda: OpNavPoint(H_C, time_out=1.0).update(H, OMEGA_BN_B), "sigma_BN and time"),
    ],
)
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()
