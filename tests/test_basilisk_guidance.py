"""Differential tests of guidance/ against the Basilisk wheel (bsk): hillPoint, velocityPoint,
attTrackingError and opNavPoint.

Each Basilisk module is driven by hand, without a simulation: its input messages are written
with ``messaging.<Type>Msg().write(payload)`` and subscribed to, then ``SelfInit`` (which creates
the output message; ``UpdateState`` segfaults without it), ``Reset`` and ``UpdateState(t_ns)``
are called and the output message is read. Inputs are random with fixed seeds.

Tolerance 1e-12: absolute for O(1) quantities, relative above 1 (``_close``). Orbit-frame rates are
~1e-3 rad/s, so they are compared relative to |omega_RN| and accelerations relative to |omega_RN|^2.

Basilisk 2.12.1 opNavPoint behaviour that is not asserted equal here (see the individual tests):
it ignores ``minUnitMag``; a zero heading gives NaN; exact anti-alignment at ``smallAngle = 0``
reports zero error; the spin reference ``omega_RN_B`` is along the camera axis, not the heading;
and ``timeOut`` also gates fresh measurements (``timeOut = 0`` never uses one).
"""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import attTrackingError, hillPoint, opNavPoint, velocityPoint

from attitude_gym.guidance.kinematics import mrp_to_dcm
from attitude_gym.guidance.messages import AttRefMsg
from attitude_gym.guidance.opnav_point import OpNavPoint
from attitude_gym.guidance.orbit_frames import hill_point, velocity_point
from attitude_gym.guidance.tracking_error import attitude_tracking_error

pytestmark = pytest.mark.basilisk

TOL = 1e-12
MU_EARTH = 3.986004418e14  # [m^3/s^2]
MU_SUN = 1.32712440018e20  # [m^3/s^2]


def _close(actual, desired, floor=1.0, err_msg=""):
    """``|actual - desired| <= TOL * max(floor, max|desired|)``; floor=0 makes it purely relative."""
    desired = np.asarray(desired, dtype=float)
    np.testing.assert_allclose(actual, desired, rtol=0, atol=TOL * max(floor, np.max(np.abs(desired))), err_msg=err_msg)


def _assert_guid(ours, bsk, *, at_180=False):
    """Compare an AttGuidMsg with Basilisk's four output arrays. ``at_180``: compare sigma_BR as a
    DCM, since at a 180 deg error sigma and -sigma (|sigma| = 1) are the same rotation and
    Basilisk's MRPswitch picks one by round-off."""
    for name, b in zip(("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B"), bsk, strict=True):
        a = getattr(ours, name)
        if at_180 and name == "sigma_BR":
            a, b = mrp_to_dcm(a), mrp_to_dcm(b)
        _close(a, b, err_msg=name)


def _random_mrp(rng, max_norm=1.0):
    d = rng.normal(size=3)
    return d / np.linalg.norm(d) * max_norm * rng.uniform() ** (1 / 3)


def _unit(rng):
    d = rng.normal(size=3)
    return d / np.linalg.norm(d)


# --------------------------------------------------------------------------- Basilisk drivers
def _run(module, **inputs):
    """Subscribe ``module.<name>`` to a message holding each payload, initialise, update once at t=0."""
    keep = []
    for name, payload in inputs.items():
        msg = getattr(messaging, type(payload).__name__.replace("Payload", ""))().write(payload)
        getattr(module, name).subscribeTo(msg)
        keep.append(msg)  # the module reads the message in UpdateState: keep it alive until then
    module.SelfInit()
    module.Reset(0)
    module.UpdateState(0)


def _payload(kind, **fields):
    p = getattr(messaging, kind + "MsgPayload")()
    for k, v in fields.items():
        setattr(p, k, [float(x) for x in v] if np.ndim(v) else v)
    return p


def _bsk_orbit_frame(kind, r_BN_N, v_BN_N, r_PN_N=None, v_PN_N=None, mu=None):
    """Basilisk hillPoint (kind="hill") or velocityPoint (kind="velocity"): (sigma_RN, omega_RN_N, domega_RN_N)."""
    m = hillPoint.hillPoint() if kind == "hill" else velocityPoint.velocityPoint()
    if mu is not None:
        m.mu = mu
    inputs = {"transNavInMsg": _payload("NavTrans", r_BN_N=r_BN_N, v_BN_N=v_BN_N)}
    if r_PN_N is not None:
        inputs["celBodyInMsg"] = _payload("Ephemeris", r_BdyZero_N=r_PN_N, v_BdyZero_N=v_PN_N)
    _run(m, **inputs)
    out = m.attRefOutMsg.read()
    return np.array(out.sigma_RN), np.array(out.omega_RN_N), np.array(out.domega_RN_N)


def _bsk_tracking_error(sigma_BN, omega_BN_B, ref):
    m = attTrackingError.attTrackingError()
    _run(
        m,
        attNavInMsg=_payload("NavAtt", sigma_BN=sigma_BN, omega_BN_B=omega_BN_B),
        attRefInMsg=_payload("AttRef", sigma_RN=ref.sigma_RN, omega_RN_N=ref.omega_RN_N, domega_RN_N=ref.domega_RN_N),
    )
    out = m.attGuidOutMsg.read()
    return [np.array(x) for x in (out.sigma_BR, out.omega_BR_B, out.omega_RN_B, out.domega_RN_B)]


class _BskOpNavPoint:
    """Basilisk's opNavPoint, camera frame = body frame, stepped by hand.

    ``h_B`` is our heading (craft to target); Basilisk's OpNav ``r_BN_C`` is target to craft, so
    ``-h_B`` is written. Basilisk uses a measurement only while ``time since the last valid one <
    timeOut``, so a stateless comparison needs ``time_out > 0``: the default 1 s with every step at
    t = 0 (``lastTime = 0`` is Basilisk's "no measurement yet" sentinel, so nothing is held).
    """

    def __init__(self, align_C, *, min_unit_mag=0.0, small_angle=0.0, omega_RN_B=(0, 0, 0), opnav_axis_spin_rate=0.0, time_out=1.0):
        m = self.module = opNavPoint.opNavPoint()
        m.alignAxis_C = [float(x) for x in align_C]
        m.minUnitMag, m.smallAngle, m.opNavAxisSpinRate, m.timeOut = min_unit_mag, small_angle, opnav_axis_spin_rate, time_out
        m.omega_RN_B = [float(x) for x in omega_RN_B]
        self.opnav, self.nav = messaging.OpNavMsg(), messaging.NavAttMsg()
        self.camera = messaging.CameraConfigMsg().write(_payload("CameraConfig", sigma_CB=(0, 0, 0)))
        m.opnavDataInMsg.subscribeTo(self.opnav)
        m.imuInMsg.subscribeTo(self.nav)
        m.cameraConfigInMsg.subscribeTo(self.camera)
        m.SelfInit()
        m.Reset(0)

    def step(self, h_B, omega_BN_B, *, valid=True, sigma_BN=(0, 0, 0), time=0.0):
        self.opnav.write(_payload("OpNav", r_BN_C=-np.asarray(h_B, float), valid=int(valid)))
        self.nav.write(_payload("NavAtt", sigma_BN=sigma_BN, omega_BN_B=omega_BN_B))
        self.module.UpdateState(round(time * 1e9))
        out = self.module.attGuidanceOutMsg.read()
        return [np.array(x) for x in (out.sigma_BR, out.omega_BR_B, out.omega_RN_B, out.domega_RN_B)]


def _both_opnav(h_c, h, omega, *, valid=True, **params):
    """(ours, Basilisk's) guidance for one stateless measurement."""
    return OpNavPoint(h_c, **params).update(h, omega, valid=valid), _BskOpNavPoint(h_c, **params).step(h, omega, valid=valid)


# ------------------------------------------------------------------------------ orbit frames
def _orbit_state(rng, e, mu):
    """Random inertial (r, v) [m, m/s] on a conic of eccentricity e about mu, randomly oriented."""
    p = rng.uniform(6.6e6, 4.2e7) * np.cbrt(mu / MU_EARTH)
    f_max = np.pi if e < 1.0 else 0.9 * np.arccos(-1.0 / e)
    f = rng.uniform(-f_max, f_max)
    r_pf = p / (1.0 + e * np.cos(f)) * np.array([np.cos(f), np.sin(f), 0.0])
    v_pf = np.sqrt(mu / p) * np.array([-np.sin(f), e + np.cos(f), 0.0])
    NP = mrp_to_dcm(_random_mrp(rng)).T
    return NP @ r_pf, NP @ v_pf


ECCENTRICITIES = [0.0, 0.01, 0.3, 0.9, 1.0, 1.5, 4.0]  # circular to hyperbolic


def _orbit_cases(seed, e, with_planet, mu=MU_EARTH, n=5):
    """(state, planet) with ``(n, 3)`` arrays: state = (r_BN_N, v_BN_N), planet = (r_PN_N, v_PN_N) or ()."""
    rng = np.random.default_rng(seed)
    r, v = (np.array(x) for x in zip(*(_orbit_state(rng, e, mu) for _ in range(n)), strict=True))
    if not with_planet:
        return (r, v), ()
    r_P, v_P = rng.normal(size=(n, 3)) * 1.5e11, rng.normal(size=(n, 3)) * 3e4  # heliocentric planet
    return (r + r_P, v + v_P), (r_P, v_P)


def _assert_ref(ours, bsk):
    """Rates relative to |omega|, accelerations to |omega|^2 (a circular orbit's is round-off)."""
    w = np.linalg.norm(bsk[1])
    _close(ours.sigma_RN, bsk[0], err_msg="sigma_RN")
    _close(ours.omega_RN_N, bsk[1], floor=w, err_msg="omega_RN_N")
    _close(ours.domega_RN_N, bsk[2], floor=w * w, err_msg="domega_RN_N")


def _check_orbit_frame(kind, ours_fn, state, planet, **mu):
    """Ours, batched and one spacecraft at a time, against Basilisk row by row."""
    batch = ours_fn(*state, *planet)
    for i in range(len(state[0])):
        row = [x[i] for x in (*state, *planet)]
        bsk = _bsk_orbit_frame(kind, *row, **mu)
        _assert_ref(batch[i], bsk)
        _assert_ref(ours_fn(*row), bsk)


@pytest.mark.parametrize("with_planet", [False, True], ids=["no-planet", "planet"])
@pytest.mark.parametrize("e", ECCENTRICITIES)
def test_hill_point(e, with_planet):
    state, planet = _orbit_cases(100 + ECCENTRICITIES.index(e), e, with_planet)
    _check_orbit_frame("hill", hill_point, state, planet)


@pytest.mark.parametrize("with_planet", [False, True], ids=["no-planet", "planet"])
@pytest.mark.parametrize("e", ECCENTRICITIES)
@pytest.mark.parametrize("mu", [MU_EARTH, MU_SUN], ids=["earth", "sun"])
def test_velocity_point(e, with_planet, mu):
    # states are conics of the mu under test: Basilisk's rv2elem loses digits on a state that is
    # near-rectilinear for that mu (e -> 1 with p -> 0), which is not a useful comparison
    state, planet = _orbit_cases(200 + ECCENTRICITIES.index(e), e, with_planet, mu)

    def ours(r, v, *planet):
        return velocity_point(r, v, mu, *planet)

    _check_orbit_frame("velocity", ours, state, planet, mu=mu)


# ----------------------------------------------------------------------------- tracking error
@pytest.mark.parametrize("max_norm", [1.0, 3.0], ids=["short-set", "any-set"])
def test_attitude_tracking_error(max_norm):
    """Random body states and references; max_norm 3 also feeds MRPs outside the short set."""
    rng = np.random.default_rng(300 + int(max_norm))
    n = 50
    sigma_BN = np.array([_random_mrp(rng, max_norm) for _ in range(n)])
    omega = rng.normal(size=(n, 3)) * 0.1
    sigma_RN = np.array([_random_mrp(rng, max_norm) for _ in range(n)])
    ref = AttRefMsg(sigma_RN, rng.normal(size=(n, 3)) * 0.01, rng.normal(size=(n, 3)) * 1e-4)
    batch = attitude_tracking_error(sigma_BN, omega, ref)
    for i in range(n):
        bsk = _bsk_tracking_error(sigma_BN[i], omega[i], ref[i])
        _assert_guid(batch[i], bsk)
        _assert_guid(attitude_tracking_error(sigma_BN[i], omega[i], ref[i]), bsk)


# -------------------------------------------------------------------------------- opNavPoint
def test_opnav_random_headings():
    rng = np.random.default_rng(400)
    for _ in range(50):
        h_c, h, omega = _unit(rng), _unit(rng) * rng.uniform(0.1, 1e4), rng.normal(size=3) * 0.1
        search = rng.normal(size=3) * 0.01  # unused while a heading is available
        _assert_guid(*_both_opnav(h_c, h, omega, small_angle=rng.uniform(0.0, 0.1), omega_RN_B=search))
    # a batch, with some measurements invalid
    h_c, n = _unit(rng), 20
    h, omega, valid = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.uniform(size=n) < 0.7
    batch = OpNavPoint(h_c, small_angle=0.05, omega_RN_B=[0.01, 0.0, -0.02]).update(h, omega, valid=valid)
    for i in range(n):
        _assert_guid(batch[i], _BskOpNavPoint(h_c, small_angle=0.05, omega_RN_B=[0.01, 0.0, -0.02]).step(h[i], omega[i], valid=valid[i]))


def test_opnav_aligned():
    # exactly representable alignment: zero error even at small_angle = 0
    _assert_guid(*_both_opnav([0, 0, 1], [0, 0, 5], [0.1, -0.2, 0.3]))
    rng = np.random.default_rng(401)
    for _ in range(10):  # within small_angle of h_c
        h_c = _unit(rng)
        h = 3.0 * (h_c + 1e-3 * _unit(rng))
        _assert_guid(*_both_opnav(h_c, h, rng.normal(size=3), small_angle=0.01))


def test_opnav_near_and_exactly_anti_aligned():
    """Within small_angle of 180 deg both use the fixed eigen-axis e_180 with tan(Phi/4)."""
    rng = np.random.default_rng(402)
    for h_c in ([1, 0, 0], [0, 0, 1], *(_unit(rng) for _ in range(8))):
        h_c = np.asarray(h_c, float)
        _assert_guid(*_both_opnav(h_c, -2.0 * h_c, rng.normal(size=3), small_angle=0.01), at_180=True)
        _assert_guid(*_both_opnav(h_c, -2.0 * (h_c + 1e-3 * _unit(rng)), rng.normal(size=3), small_angle=0.01))


def test_opnav_exact_anti_alignment_at_zero_small_angle():
    """Basilisk reports zero error for this 180 deg error (h x h_c = 0, not asserted equal);
    ours uses e_180, which is Basilisk's answer for any small_angle > 0."""
    for h_c in ([1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0]):
        ours, bsk = _both_opnav(h_c, -3.0 * np.asarray(h_c, float), [0.1, 0.2, 0.3])
        np.testing.assert_array_equal(bsk[0], 0.0)  # Basilisk: zero attitude error
        bsk_180 = _BskOpNavPoint(h_c, small_angle=1e-9).step(-3.0 * np.asarray(h_c, float), [0.1, 0.2, 0.3])
        _assert_guid(ours, bsk_180, at_180=True)
        _close(np.linalg.norm(ours.sigma_BR), 1.0)  # tan(180 deg / 4)


def test_opnav_invalid_measurement_searches():
    rng = np.random.default_rng(403)
    for _ in range(10):
        h_c, h, omega, search = _unit(rng), rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 0.01
        ours, bsk = _both_opnav(h_c, h, omega, valid=False, omega_RN_B=search, opnav_axis_spin_rate=0.3)
        _assert_guid(ours, bsk)
        _close(ours.omega_RN_B, search)


@pytest.mark.parametrize("h", [[0.0, 0.0, 0.0], [1e-3, -2e-3, 5e-4]], ids=["zero", "short"])
def test_opnav_unusable_heading_is_basilisk_search(h):
    """Below min_unit_mag (and for a zero heading, always) ours searches. Basilisk ignores
    minUnitMag and returns NaN for a zero heading, so compare with its valid=0 output."""
    h_c, omega, search = [0.0, 0.6, 0.8], [0.1, -0.2, 0.3], [0.01, 0.02, -0.03]
    ours = OpNavPoint(h_c, min_unit_mag=0.01 if any(h) else 0.0, omega_RN_B=search).update(h, omega)
    _assert_guid(ours, _BskOpNavPoint(h_c, omega_RN_B=search).step(h, omega, valid=False))
    bsk = _BskOpNavPoint(h_c, min_unit_mag=0.01, omega_RN_B=search).step(h, omega)
    if any(h):  # Basilisk points at the short heading anyway
        assert np.linalg.norm(bsk[0]) > 0.1
    else:
        assert np.all(np.isnan(bsk[0]))


def test_opnav_spin_rate():
    """Aligned, both spin about h_c = h_hat. Misaligned, Basilisk 2.12.1 spins about the camera
    axis h_c while ours (the memo) spins about the heading h_hat; sigma_BR still agrees."""
    rng = np.random.default_rng(404)
    for _ in range(10):
        h_c, omega, spin = _unit(rng), rng.normal(size=3), rng.uniform(-0.5, 0.5)
        _assert_guid(*_both_opnav(h_c, 7.0 * h_c, omega, opnav_axis_spin_rate=spin, small_angle=1e-6))
        h = rng.normal(size=3)
        ours, bsk = _both_opnav(h_c, h, omega, opnav_axis_spin_rate=spin)
        _close(ours.sigma_BR, bsk[0])
        _close(ours.omega_RN_B, spin * h / np.linalg.norm(h))
        _close(bsk[2], spin * h_c)


def test_opnav_time_out_holds_heading_in_inertial_frame():
    """A valid heading is stored in N with the NavAtt sigma_BN; while invalid and
    t - t_valid < timeOut [s] it is re-expressed with the current sigma_BN, then search.

    Times avoid two Basilisk quirks: t = 0 is its 'no measurement' sentinel (a heading measured
    at t = 0 is never held), and a valid measurement arriving exactly when a hold expires
    (t - t_valid >= timeOut with no search step in between) is rejected for one step.
    """
    rng = np.random.default_rng(405)
    h_c, search, time_out = _unit(rng), rng.normal(size=3) * 0.01, 3.5
    ours = OpNavPoint(h_c, omega_RN_B=search, time_out=time_out)
    bsk = _BskOpNavPoint(h_c, omega_RN_B=search, time_out=time_out)
    # t [s]: valid 1, 2.25; held 3..5.5 (< 2.25 + 3.5); search 5.75, 6, 8; valid 9; held 10, 12
    schedule = [(1, 1), (2.25, 1), (3, 0), (4.5, 0), (5.5, 0), (5.75, 0), (6, 0), (8, 0), (9, 1), (10, 0), (12, 0)]
    for t, valid in schedule:
        h, omega, sigma_BN = rng.normal(size=3) * 10, rng.normal(size=3) * 0.1, _random_mrp(rng)
        out = ours.update(h, omega, valid=bool(valid), sigma_BN=sigma_BN, time=float(t))
        _assert_guid(out, bsk.step(h, omega, valid=valid, sigma_BN=sigma_BN, time=t))
        searching = t in (5.75, 6, 8)
        assert np.all(out.sigma_BR == 0.0) == searching, t
