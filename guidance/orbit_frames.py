"""Orbit frames that feed orbitAxisSpin: Hill frame H and velocity frame V.

Both are computed from the spacecraft position and velocity relative to the
celestial body P, ``r = r_BN_N - r_PN_N`` [m] and ``v = v_BN_N - v_PN_N`` [m/s],
in inertial components:

* Hill frame H = {i_r, i_theta, i_h}: ``i_r = r/|r|``, ``i_h = (r x v)/|r x v|``,
  ``i_theta = i_h x i_r``.
* Velocity frame V = {i_n, i_v, i_h}: ``i_v = v/|v|``, ``i_h`` as above,
  ``i_n = i_v x i_h``.

Rows of ``[HN]`` (``[VN]``) are these base vectors in N components.

Rates (Schaub and Junkins, ch. 9), valid for two-body motion, in which the orbit
plane is inertially fixed and both frames turn about ``i_h`` only. With the true
anomaly rate ``f' = |h|/|r|^2`` [rad/s] and ``f'' = -2 (v . r)/|r|^2 f'`` [rad/s^2]:

* Hill: ``omega_HN = f' i_h``, ``domega_HN = f'' i_h``.
* Velocity: the flight-path angle ``gamma`` obeys ``tan(gamma) = e sin f / (1 + e cos f)``
  and ``omega_VN = (f' - gamma') i_h = f' g i_h`` with
  ``g = (1 + e cos f) / (1 + e^2 + 2 e cos f)``, so
  ``domega_VN = (f'' g + f'^2 dg/df) i_h``, ``dg/df = e sin f (1 - e^2) / (1 + e^2 + 2 e cos f)^2``.
  ``e cos f = p/|r| - 1`` and ``e sin f = (r . v) |h| / (mu |r|)`` (``p = |h|^2/mu``) are
  used directly, so that no orbital elements, and no singularity at ``e = 0``, appear;
  the denominator is evaluated as ``(1 + e cos f)^2 + (e sin f)^2``, which avoids the
  cancellation of ``1 + e^2 + 2 e cos f`` near ``e = 1``, ``f = pi`` (Basilisk's
  element-based evaluation loses about 5 digits there).

These are the formulas of Basilisk's hillPoint and velocityPoint, against which
the tests compare. A spacecraft at the body's centre (``r = 0``) or moving along
its radius (``r x v = 0``) has no orbit frame: that input is refused.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _cross, _dot, _norm, _put, _put_matrix, _scale, _vec, dcm_to_mrp
from attitude_gym.guidance.messages import AttRefMsg
from attitude_gym.guidance.validation import as_positive_scalar, as_vector3

__all__ = ["hill_point", "orbit_frame_arrays", "velocity_point"]

Array = NDArray[np.float64]

# |r x v| below this fraction of |r| |v| means position and velocity are parallel.
_PARALLEL_TOL = 1e-10


def _relative_state(r_BN_N: ArrayLike, v_BN_N: ArrayLike, r_PN_N: ArrayLike | None, v_PN_N: ArrayLike | None) -> tuple[Array, Array]:
    """Checked position and velocity of the spacecraft relative to the celestial body, of one common shape.

    ``r_BN_N`` and ``v_BN_N`` have the same shape; the body's state may be ``(3,)`` (one body for
    all) or ``(N, 3)`` (one per spacecraft), and a batch anywhere makes the result a batch of N.
    """
    r = as_vector3(r_BN_N, "r_BN_N")
    v = as_vector3(v_BN_N, "v_BN_N")
    if r.shape != v.shape:
        raise ValueError(f"r_BN_N has shape {r.shape} but v_BN_N has shape {v.shape}; they must match.")
    body = {name: as_vector3(x, name) for name, x in (("r_PN_N", r_PN_N), ("v_PN_N", v_PN_N)) if x is not None}
    batches = {name: a.shape[0] for name, a in (("r_BN_N", r), *body.items()) if a.ndim == 2}
    if len(set(batches.values())) > 1:
        raise ValueError(f"batch sizes differ: {batches}; give (3,) or the same (N, 3) for every state.")
    if "r_PN_N" in body:
        r = r - body["r_PN_N"]
    if "v_PN_N" in body:
        v = v - body["v_PN_N"]
    r, v = (np.ascontiguousarray(a) for a in np.broadcast_arrays(r, v))
    rn = np.linalg.norm(r, axis=-1)
    hn = np.linalg.norm(np.cross(r, v), axis=-1)
    vn = np.linalg.norm(v, axis=-1)
    if np.any(rn == 0.0):
        raise ValueError("r_BN_N - r_PN_N is zero: the spacecraft is at the centre of the celestial body, which has no orbit frame.")
    if not np.all(hn > _PARALLEL_TOL * rn * vn) or np.any(vn == 0.0):  # a NaN (overflowed r x v) fails too
        raise ValueError(
            "the relative position and velocity are parallel (or the velocity is zero): "
            "the orbit normal r x v is undefined. Give a state with a tangential velocity."
        )
    return r, v


@jit
def _orbit_rates(r, v):
    """Orbit normal ``i_h``, ``|h|`` [m^2/s], true anomaly rate ``f'`` [rad/s] and ``f''`` [rad/s^2]."""
    h = _cross(r, v)
    hn = _norm(h)
    r2 = _dot(r, r)
    df = hn / r2
    ddf = -2.0 * _dot(v, r) / r2 * df
    return (h[0] / hn, h[1] / hn, h[2] / hn), hn, df, ddf


@jit
def _hill_frame(r, v):
    """Kernel: ``[HN]``, ``omega_HN_N``, ``domega_HN_N`` from checked relative r, v."""
    i_h, _, df, ddf = _orbit_rates(r, v)
    rn = _norm(r)
    i_r = (r[0] / rn, r[1] / rn, r[2] / rn)
    HN = (i_r, _cross(i_h, i_r), i_h)
    return HN, _scale(df, i_h), _scale(ddf, i_h)


@jit
def _velocity_frame(r, v, mu):
    """Kernel: ``[VN]``, ``omega_VN_N``, ``domega_VN_N`` from checked relative r, v and mu [m^3/s^2]."""
    i_h, hn, df, ddf = _orbit_rates(r, v)
    rn = _norm(r)
    vn = _norm(v)
    i_v = (v[0] / vn, v[1] / vn, v[2] / vn)
    VN = (_cross(i_v, i_h), i_v, i_h)
    e_cos_f = hn * hn / (mu * rn) - 1.0
    e_sin_f = _dot(r, v) * hn / (mu * rn)
    e2 = e_cos_f * e_cos_f + e_sin_f * e_sin_f
    # 1 + e^2 + 2 e cos f, written without its cancellation near e = 1, f = pi
    denom = (1.0 + e_cos_f) * (1.0 + e_cos_f) + e_sin_f * e_sin_f
    g = (1.0 + e_cos_f) / denom
    dg_df = e_sin_f * (1.0 - e2) / (denom * denom)
    rate = df * g
    accel = ddf * g + df * df * dg_df
    return VN, _scale(rate, i_h), _scale(accel, i_h)


@jit_inline
def _orbit_frame(velocity, r, v, mu):
    """The Hill frame (``velocity`` False) or the velocity frame (True)."""
    if velocity:
        return _velocity_frame(r, v, mu)
    return _hill_frame(r, v)


@jit
def _batch_orbit_frame(velocity, r, v, mu, dcm, omega, domega):
    for n in range(r.shape[0]):
        F, w, dw = _orbit_frame(velocity, _vec(r[n]), _vec(v[n]), mu)
        _put_matrix(dcm[n], F)
        _put(omega[n], w)
        _put(domega[n], dw)


def orbit_frame_arrays(velocity: bool, r: Array, v: Array, mu: float = 0.0) -> tuple[Array, Array, Array]:
    """``([FN], omega_FN_N, domega_FN_N)`` of the Hill or velocity frame from checked relative r, v of one shape (..., 3)."""
    if r.shape != v.shape or r.shape[-1:] != (3,):
        raise ValueError(f"r and v must have the same shape (..., 3), got {r.shape} and {v.shape}.")
    lead = r.shape[:-1]
    rf, vf = np.ascontiguousarray(r.reshape(-1, 3)), np.ascontiguousarray(v.reshape(-1, 3))
    dcm, omega, domega = np.empty((rf.shape[0], 3, 3)), np.empty_like(rf), np.empty_like(rf)
    _batch_orbit_frame(velocity, rf, vf, float(mu), dcm, omega, domega)
    return dcm.reshape((*lead, 3, 3)), omega.reshape(r.shape), domega.reshape(r.shape)


def hill_point(
    r_BN_N: ArrayLike,
    v_BN_N: ArrayLike,
    r_PN_N: ArrayLike | None = None,
    v_PN_N: ArrayLike | None = None,
) -> AttRefMsg:
    """Attitude reference of the Hill frame H = {i_r, i_theta, i_h}.

    Args:
        r_BN_N: spacecraft inertial position [m], ``(3,)`` or ``(N, 3)``.
        v_BN_N: spacecraft inertial velocity [m/s], same shape.
        r_PN_N: celestial body inertial position [m], ``(3,)`` or ``(N, 3)``; ``None`` for the origin.
        v_PN_N: celestial body inertial velocity [m/s], ``(3,)`` or ``(N, 3)``; ``None`` for zero.

    Returns:
        ``AttRefMsg(sigma_RN, omega_RN_N, domega_RN_N)`` with R = H.
    """
    HN, omega, domega = orbit_frame_arrays(False, *_relative_state(r_BN_N, v_BN_N, r_PN_N, v_PN_N))
    return AttRefMsg._trusted(dcm_to_mrp(HN), omega, domega)


def velocity_point(
    r_BN_N: ArrayLike,
    v_BN_N: ArrayLike,
    mu: float,
    r_PN_N: ArrayLike | None = None,
    v_PN_N: ArrayLike | None = None,
) -> AttRefMsg:
    """Attitude reference of the velocity frame V = {i_n, i_v, i_h}.

    Args:
        r_BN_N: spacecraft inertial position [m], ``(3,)`` or ``(N, 3)``.
        v_BN_N: spacecraft inertial velocity [m/s], same shape.
        mu: gravitational parameter of the celestial body [m^3/s^2], > 0.
        r_PN_N: celestial body inertial position [m], ``(3,)`` or ``(N, 3)``; ``None`` for the origin.
        v_PN_N: celestial body inertial velocity [m/s], ``(3,)`` or ``(N, 3)``; ``None`` for zero.

    Returns:
        ``AttRefMsg(sigma_RN, omega_RN_N, domega_RN_N)`` with R = V.
    """
    mu = as_positive_scalar(mu, "mu")
    VN, omega, domega = orbit_frame_arrays(True, *_relative_state(r_BN_N, v_BN_N, r_PN_N, v_PN_N), mu)
    return AttRefMsg._trusted(dcm_to_mrp(VN), omega, domega)
