"""opNavPoint: point a body-fixed camera axis at a planet heading measured by optical navigation.

Specification: AVS Lab memo *Basilisk-opNavPoint* (T. Teil), sections 1.2.1 to 1.2.3.
All vectors are in body components B. With the commanded camera axis ``h_c``
(unit vector) and the measured heading ``h`` from the spacecraft to the target
(any length):

* Heading available (1.2.1): ``Phi = arccos(h . h_c / |h|)`` [rad],
  ``e_hat = (h x h_c)/|h x h_c|``, ``sigma_BR = tan(Phi/4) e_hat``,
  ``omega_RN_B = h_hat * opnav_axis_spin_rate``, ``omega_BR_B = omega_BN_B - omega_RN_B``,
  ``domega_RN_B = 0``.
* No heading (1.2.2): ``sigma_BR = 0``, ``omega_RN_B`` = the body-fixed search rate
  ``omega_RN_B`` parameter, ``omega_BR_B = omega_BN_B - omega_RN_B``, ``domega_RN_B = 0``.
* Collinear (1.2.3): ``Phi < small_angle`` gives ``sigma_BR = 0``; ``pi - Phi < small_angle``
  uses the fixed eigen-axis ``e_180 = (h_c x b_1)/|h_c x b_1|``, or ``h_c x b_2`` where
  ``|h_c x b_1| < 0.1`` (Basilisk's threshold), computed once at construction.

The reference R implied here satisfies ``[BR] h_c = h_hat``: in the reference
attitude the camera axis lies on the heading, reached by the smallest rotation.

Decisions where the memo is ambiguous or silent:

* Section 1.2.2 says "if Phi is less than minUnitMag"; the parameter is a minimum
  norm, so the test is ``|h| < min_unit_mag`` (the memo's typo).
* A zero-length heading carries no direction: it is treated as "no heading"
  even when ``min_unit_mag`` is 0, rather than producing NaN.
* Exact anti-alignment with ``small_angle = 0`` leaves ``h x h_c = 0``; Basilisk then
  reports a zero attitude error for a 180 deg pointing error. Here any heading
  whose cross product vanishes uses ``e_180`` if ``Phi > 90 deg`` (error 180 deg)
  and zero error otherwise, so the reported error angle is always ``Phi``.
* ``arccos`` is evaluated on the dot product clipped to [-1, 1].

Options beyond the memo, after Basilisk's current module, whose defaults
reproduce the memo exactly:

* ``sigma_CB``: the camera frame C relative to B. ``opnav_heading`` is then given in
  C components (Basilisk's ``alignAxis_C``) and :meth:`OpNavPoint.update_camera`
  takes the measurement in C components.
* ``valid``: a per-measurement validity flag; an invalid measurement is "no heading".
* ``time_out`` [s]: after a valid measurement, the heading is held in the inertial
  frame N; while no valid heading arrives and ``time - t_last < time_out``, the
  held heading rotated into the current body frame, ``[BN(sigma_BN)] h_N``, is used.
  ``update`` then needs ``sigma_BN`` and ``time``. A held heading is used while
  ``time - t_last < time_out`` (strict, as in Basilisk).

Differences from Basilisk 2.12.1's opNavPoint, established by the differential
tests (``tests/test_basilisk_guidance.py``), each a deliberate choice of the memo's
or the physically right reading:

* Basilisk spins the reference about the camera axis ``h_c``; the memo (eq. 4), and
  this module, spin about the measured heading ``h_hat``. Both agree once aligned.
* Basilisk ignores ``minUnitMag`` and returns NaN for a zero heading flagged valid;
  here both mean "no heading".
* Basilisk's ``timeOut`` also gates fresh measurements (with ``timeOut = 0`` a valid
  measurement is never used, and a measurement at t = 0 is never held); here a
  valid measurement is always used and ``time_out = 0`` is the memo's behaviour.
* With a non-zero ``sigma_CB`` Basilisk returns ``sigma_BR`` in camera components;
  here it is in body components, so that ``[BR] h_c = h_hat`` holds in B.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import (
    _cross,
    _dot,
    _matTvec,
    _matvec,
    _mrp_to_dcm,
    _norm,
    _put,
    _scale,
    _sub,
    _vec,
    mrp_shadow,
    mrp_to_dcm,
)
from attitude_gym.guidance.messages import AttGuidMsg
from attitude_gym.guidance.validation import as_finite_scalar, as_nonnegative_scalar, as_vector3

__all__ = ["OpNavPoint"]

Array = NDArray[np.float64]


# |h_c x b_1| below this selects b_2 for the 180 deg eigen-axis (Basilisk's value).
_E180_SWITCH = 0.1


def _eigen_axis_180(h_c: Array) -> Array:
    """Eigen-axis for a 180 deg pointing error, orthogonal to ``h_c`` (memo eqs. 8, 9)."""
    e = np.cross(h_c, np.array([1.0, 0.0, 0.0]))
    if np.linalg.norm(e) < _E180_SWITCH:
        e = np.cross(h_c, np.array([0.0, 1.0, 0.0]))
    return e / np.linalg.norm(e)


@jit_inline
def _heading_available(h_B, valid, min_unit_mag):
    """Whether a measured heading counts: flagged valid, non-zero and at least ``min_unit_mag`` long."""
    hn = _norm(h_B)
    return valid and hn > 0.0 and hn >= min_unit_mag


@jit_inline
def _hold(h_B, available, BN, time, held_N, held_time, time_out):
    """Store a valid heading in N; use the held one, rotated into B, while none is valid and it is recent.

    Returns ``(h_B, available, held_N, held_time)``.
    """
    if available:
        return h_B, True, _matTvec(BN, h_B), time
    if time - held_time < time_out:
        return _matvec(BN, held_N), True, held_N, held_time
    return h_B, False, held_N, held_time


@jit_inline
def _opnav_error(h_B, omega_BN_B, available, h_c, e_180, small_angle, search_rate_B, spin_rate):
    """Kernel: ``(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)`` of one spacecraft."""
    hn = _norm(h_B)
    h_hat = (h_B[0] / hn, h_B[1] / hn, h_B[2] / hn) if hn > 0.0 else _vec(h_B)
    phi = math.acos(min(max(_dot(h_hat, h_c), -1.0), 1.0))
    cross = _cross(h_hat, h_c)
    cn = _norm(cross)
    degenerate = cn == 0.0
    e_hat = cross if degenerate else (cross[0] / cn, cross[1] / cn, cross[2] / cn)
    use_180 = (math.pi - phi < small_angle) or (degenerate and phi > 0.5 * math.pi)
    if use_180:
        e_hat = _vec(e_180)
    zero_error = (not available) or (((phi < small_angle) or (degenerate and phi <= 0.5 * math.pi)) and not use_180)
    sigma_BR = (0.0, 0.0, 0.0) if zero_error else _scale(math.tan(phi / 4.0), e_hat)
    omega_RN_B = _scale(spin_rate, h_hat) if available else _vec(search_rate_B)
    return sigma_BR, _sub(omega_BN_B, omega_RN_B), omega_RN_B, (0.0, 0.0, 0.0)


@jit
def _batch_available(h, valid, min_unit_mag, out):
    for n in range(h.shape[0]):
        out[n] = _heading_available(_vec(h[n]), valid[n], min_unit_mag)


@jit
def _batch_hold(h, available, sigma_BN, time, held_N, held_time, time_out):
    for n in range(h.shape[0]):
        out = _hold(_vec(h[n]), available[n], _mrp_to_dcm(_vec(sigma_BN[n])), time[n], _vec(held_N[n]), held_time[n], time_out)
        _put(h[n], out[0])
        available[n] = out[1]
        _put(held_N[n], out[2])
        held_time[n] = out[3]


@jit
def _batch_opnav_error(h, omega, available, h_c, e_180, small_angle, search_rate_B, spin_rate, out):
    for n in range(h.shape[0]):
        g = _opnav_error(_vec(h[n]), _vec(omega[n]), available[n], _vec(h_c), _vec(e_180), small_angle, _vec(search_rate_B), spin_rate)
        for k in range(4):
            _put(out[k, n], g[k])


class OpNavPoint:
    """Attitude guidance that points the camera axis ``opnav_heading`` at a measured heading.

    Args:
        opnav_heading: commanded camera axis ``h_c`` (B components, or C components
            when ``sigma_CB`` is given); normalised here, must not be zero.
        min_unit_mag: minimum norm of the measured heading for it to count [same
            unit as the heading]; below it the search mode is used.
        small_angle: angle within which ``h`` and ``h_c`` count as collinear [rad].
        omega_RN_B: body-fixed search rate used when no heading is available [rad/s].
        opnav_axis_spin_rate: spin rate about the unit heading when one is available [rad/s].
        sigma_CB: MRP of the camera frame C relative to B; ``None`` for C = B.
        time_out: how long a valid heading is held in the inertial frame when
            measurements stop [s]; 0 (default) holds nothing, as in the memo.
    """

    def __init__(
        self,
        opnav_heading: ArrayLike,
        min_unit_mag: float = 0.0,
        small_angle: float = 0.0,
        omega_RN_B: ArrayLike = (0.0, 0.0, 0.0),
        opnav_axis_spin_rate: float = 0.0,
        sigma_CB: ArrayLike | None = None,
        time_out: float = 0.0,
    ) -> None:
        h_c = as_vector3(opnav_heading, "opnav_heading", batch=False)
        if not np.any(h_c):
            raise ValueError("opnav_heading must be a non-zero vector (the camera axis to point at the target).")
        if not 1e-150 < np.max(np.abs(h_c)) < 1e150:  # scaled first: any finite length normalises without overflow or underflow
            h_c = h_c / np.max(np.abs(h_c))
        norm = np.linalg.norm(h_c)
        self.CB: Array = np.eye(3) if sigma_CB is None else mrp_to_dcm(mrp_shadow(as_vector3(sigma_CB, "sigma_CB", batch=False)))
        self.h_c_B: Array = self.CB.T @ (h_c / norm)
        self.e_180_B: Array = _eigen_axis_180(self.h_c_B)
        self.min_unit_mag = as_nonnegative_scalar(min_unit_mag, "min_unit_mag")
        self.small_angle = as_nonnegative_scalar(small_angle, "small_angle")
        self.omega_RN_B = as_vector3(omega_RN_B, "omega_RN_B", batch=False).copy()
        self.opnav_axis_spin_rate = as_finite_scalar(opnav_axis_spin_rate, "opnav_axis_spin_rate")
        self.time_out = as_nonnegative_scalar(time_out, "time_out")
        self._held_time = None
        self.reset()
        #: where the last update had a heading (measured, or held): bool, () or (N,).
        self.heading_available: NDArray[np.bool_] = np.asarray(False)

    def reset(self, mask: ArrayLike | None = None) -> None:
        """Forget held headings (call at the start of an episode).

        Args:
            mask: for a batch, ``(N,)`` bools selecting the spacecraft to reset;
                ``None`` resets all.
        """
        if mask is None or self._held_time is None:
            self._held_N: Array | None = None
            self._held_time: Array | None = None
            return
        m = np.asarray(mask)
        if m.dtype != np.bool_ or m.shape != self._held_time.shape:
            raise ValueError(f"mask must be a bool array of shape {self._held_time.shape}, got {mask!r}.")
        self._held_time = np.where(m, -np.inf, self._held_time)

    def update(
        self,
        r_B: ArrayLike,
        omega_BN_B: ArrayLike,
        *,
        valid: bool | ArrayLike = True,
        sigma_BN: ArrayLike | None = None,
        time: float | ArrayLike | None = None,
    ) -> AttGuidMsg:
        """Guidance from one heading measurement.

        Args:
            r_B: measured heading from the spacecraft to the target, B components,
                any length; ``(3,)`` or ``(N, 3)``.
            omega_BN_B: body angular velocity, B components [rad/s], same shape.
            valid: whether each measurement is valid (bool or ``(N,)`` bools).
            sigma_BN: body attitude MRP; needed only when ``time_out > 0``.
            time: simulation time [s], scalar or one per spacecraft; needed only when ``time_out > 0``.

        Returns:
            ``AttGuidMsg(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)``.
        """
        h = as_vector3(r_B, "r_B")
        omega = as_vector3(omega_BN_B, "omega_BN_B")
        if h.shape != omega.shape:
            raise ValueError(f"r_B has shape {h.shape} but omega_BN_B has shape {omega.shape}; they must match.")
        ok = np.asarray(valid)
        if ok.dtype != np.bool_ or ok.shape not in ((), h.shape[:-1]):
            raise ValueError(f"valid must be a bool or a bool array of shape {h.shape[:-1]}, got {valid!r}.")
        lead = h.shape[:-1]
        h_flat = np.array(h.reshape(-1, 3))  # a copy: the hold writes into it
        available = np.empty(h_flat.shape[0], dtype=np.bool_)
        _batch_available(h_flat, np.ascontiguousarray(np.broadcast_to(ok, lead).reshape(-1)), self.min_unit_mag, available)
        if self.time_out > 0.0:
            self._hold_batch(h_flat, available, sigma_BN, time, lead)
        self.heading_available = available.reshape(lead)
        out = np.empty((4, h_flat.shape[0], 3))
        _batch_opnav_error(
            h_flat,
            np.ascontiguousarray(omega.reshape(-1, 3)),
            available,
            self.h_c_B,
            self.e_180_B,
            self.small_angle,
            self.omega_RN_B,
            self.opnav_axis_spin_rate,
            out,
        )
        return AttGuidMsg._trusted(*(o.reshape((*lead, 3)) for o in out))

    def update_camera(self, r_C: ArrayLike, omega_BN_B: ArrayLike, **kwargs: object) -> AttGuidMsg:
        """As :meth:`update`, with the measured heading ``r_C`` in camera components."""
        return self.update(np.einsum("ji,...j->...i", self.CB, as_vector3(r_C, "r_C")), omega_BN_B, **kwargs)  # type: ignore[arg-type]

    def _hold_batch(
        self, h: Array, available: NDArray[np.bool_], sigma_BN: ArrayLike | None, time: float | ArrayLike | None, lead: tuple[int, ...]
    ) -> None:
        """Store valid headings in N; substitute the held heading (in ``h``, ``available``) where one is missing but recent."""
        if sigma_BN is None or time is None:
            raise ValueError("with time_out > 0, update() needs sigma_BN and time to hold the heading in the inertial frame.")
        sigma = as_vector3(sigma_BN, "sigma_BN")
        if sigma.shape[:-1] != lead:
            raise ValueError(f"sigma_BN has shape {sigma.shape} but r_B has shape {(*lead, 3)}; they must match.")
        t = np.asarray(time, dtype=np.float64)
        if t.shape not in ((), lead) or not np.all(np.isfinite(t)):
            raise ValueError(f"time must be a finite scalar or an array of shape {lead} [s], got {time!r}.")
        if self._held_N is None or self._held_N.shape != h.shape:
            self._held_N = np.zeros_like(h)
            self._held_time = np.full(h.shape[0], -np.inf)
        assert self._held_time is not None
        t_flat = np.ascontiguousarray(np.broadcast_to(t, lead).reshape(-1))
        if np.any(t_flat < self._held_time):
            raise ValueError("time went backwards (before the last held measurement); call reset() between episodes.")
        _batch_hold(h, available, np.ascontiguousarray(sigma.reshape(-1, 3)), t_flat, self._held_N, self._held_time, self.time_out)
