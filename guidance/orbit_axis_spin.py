"""orbitAxisSpin: line a body axis up with an orbit-frame axis and spin about it at a constant rate.

Specification: AVS Lab memo *AVS-SIM-orbitAxisSpin* (M. Cols). The input is an
orbit-pointing reference R0 (Hill or velocity frame, an ``AttRefMsg``); ``o_spin``
is the orbit axis to spin about, ``b_spin`` the body axis to put on it, and
``omega_spin`` [rad/s] the spin rate. ``o_hat`` is row ``o_spin`` of ``[R0N]``, in N
components.

* Rates, eqs. (1b), (2b), general form (not only for an unperturbed Hill frame):
  ``omega_RN_N = omega_R0N_N + omega_spin o_hat`` and
  ``domega_RN_N = domega_R0N_N + omega_R0N_N x (omega_spin o_hat)`` (``o_hat`` is fixed
  in R0 and ``omega_spin`` constant).
* Attitude, eq. (3): the spun orbit frame S is ``[SN] = [M_o(phi)][R0N]``, R0 turned by
  the spin angle ``phi`` [rad] about ``o_hat``. Eqs. (5) to (7) map body axes to orbit
  axes cyclically: row ``(b_spin + k) % 3`` of ``[RN]`` is row ``(o_spin + k) % 3`` of
  ``[SN]``, k = 0, 1, 2. Zero tracking error thus means body axis ``b_spin`` lies on
  orbit axis ``o_spin``. A cyclic permutation keeps R right-handed.
* Spin angle, eq. (4): ``phi_{n+1} = phi_n + omega_spin dt`` (exact for a constant rate).
  ``phi`` is not wrapped, so it records the total spin.
* Initialisation, section 4. The memo's formulas mix frame components: ``e_align``
  and ``RN(b_spin)`` are inertial-frame vectors used as principal-rotation-vector
  components in the body and reference frames. This implementation keeps frames
  consistent and is defined by the property the memo aims at: right after
  initialisation the reference coincides with the intermediate frame F, the body
  frame turned the short way (the smallest rotation) until ``b_spin`` lies on
  ``o_spin``. With ``b_hat`` = row ``b_spin`` of ``[BN]``,
  ``[FB] = PRV2C(phi_align e_B)``, ``phi_align = atan2(|b_hat x o_hat|, b_hat . o_hat)``
  and ``e_B = [BN] (b_hat x o_hat)/|b_hat x o_hat|``; then ``[FN] = [FB][BN]`` and
  ``phi_0`` is the angle of ``[M_o(phi_0)] = P^T [FN][R0N]^T`` (P the row mapping above),
  taken in (-pi, pi], so the remaining spin alignment also goes the short way.
  When ``b_hat`` is exactly opposite ``o_hat`` no rotation is smallest; F is then the
  body turned by 180 deg about body axis ``(b_spin + 1) % 3``.
* The reference attitude is composed as a DCM product, never by adding MRP vectors
  (an old Basilisk test built ``sigma_RN = sigma_RR0 + sigma_R0N``, which is not a
  composition of rotations).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import (
    _add,
    _cross,
    _dcm_to_mrp,
    _dot,
    _matmul,
    _matvec,
    _Mi,
    _mrp_to_dcm,
    _norm,
    _prv_to_dcm,
    _put,
    _rows,
    _scale,
    _unit,
    _vec,
)
from attitude_gym.guidance.messages import AttRefMsg
from attitude_gym.guidance.validation import as_axis_index, as_finite_scalar, as_nonnegative_scalar, as_vector3

__all__ = ["OrbitAxisSpin"]

Array = NDArray[np.float64]


@jit_inline
def _spun_reference(sigma_R0N, omega_R0N_N, domega_R0N_N, phi, o_spin, b_spin, omega_spin):
    """Kernel: ``(sigma_RN, omega_RN_N, domega_RN_N)`` at spin angle ``phi`` [rad]."""
    R0N = _mrp_to_dcm(sigma_R0N)
    SN = _matmul(_Mi(phi, o_spin), R0N)
    # row (b + k) % 3 of [RN] is row (o + k) % 3 of [SN]
    RN = (SN[(o_spin - b_spin + 3) % 3], SN[(o_spin - b_spin + 4) % 3], SN[(o_spin - b_spin + 5) % 3])
    spin_N = _scale(omega_spin, R0N[o_spin])
    return _dcm_to_mrp(RN), _add(omega_R0N_N, spin_N), _add(domega_R0N_N, _cross(omega_R0N_N, spin_N))


@jit
def _initial_spin_angle(sigma_BN, sigma_R0N, o_spin, b_spin):
    """Kernel: spin angle [rad] in (-pi, pi] that makes R the body turned the short way onto o_spin."""
    BN = _mrp_to_dcm(sigma_BN)
    R0N = _mrp_to_dcm(sigma_R0N)
    b_hat, o_hat = BN[b_spin], R0N[o_spin]
    axis_N = _cross(b_hat, o_hat)
    sin_a = _norm(axis_N)
    cos_a = _dot(b_hat, o_hat)
    phi_align = math.atan2(sin_a, cos_a)
    axis_B = _matvec(BN, axis_N)
    if sin_a > 0.0:
        axis_B = (axis_B[0] / sin_a, axis_B[1] / sin_a, axis_B[2] / sin_a)
    elif cos_a < 0.0:  # opposite: 180 deg about body axis (b_spin + 1) % 3
        axis_B = _unit((b_spin + 1) % 3)
    FN = _matmul(_prv_to_dcm(_scale(phi_align, axis_B)), BN)
    # [M_o(phi0)] = P^T [FN] [R0N]^T: row (o + k) % 3 of M is row (b + k) % 3 of [FN]; only rows i, j are needed.
    i, j = (o_spin + 1) % 3, (o_spin + 2) % 3
    Fi, Fj = FN[(b_spin + 1) % 3], FN[(b_spin + 2) % 3]
    return math.atan2(_dot(Fi, R0N[j]) - _dot(Fj, R0N[i]), _dot(Fi, R0N[i]) + _dot(Fj, R0N[j]))


@jit
def _batch_spun_reference(sigma_R0N, omega_R0N_N, domega_R0N_N, phi, o_spin, b_spin, omega_spin, out):
    for n in range(phi.shape[0]):
        ref = _spun_reference(_vec(sigma_R0N[n]), _vec(omega_R0N_N[n]), _vec(domega_R0N_N[n]), phi[n], o_spin, b_spin, omega_spin)
        for k in range(3):
            _put(out[k, n], ref[k])


@jit
def _batch_initial_spin_angle(sigma_BN, sigma_R0N, o_spin, b_spin, out):
    for n in range(out.shape[0]):
        out[n] = _initial_spin_angle(_vec(sigma_BN[n]), _vec(sigma_R0N[n]), o_spin, b_spin)


class OrbitAxisSpin:
    """Spinning reference about an orbit-frame axis.

    Args:
        o_spin: index of the orbit-frame axis to spin about, 0, 1 or 2.
        b_spin: index of the body axis to line up with ``o_spin``, 0, 1 or 2.
        omega_spin: spin rate about ``o_spin`` [rad/s].

    Call :meth:`reset` with the current body attitude and the orbit reference
    to initialise the spin angle, then :meth:`update` once per guidance step.
    """

    def __init__(self, o_spin: int, b_spin: int, omega_spin: float) -> None:
        self.o_spin = as_axis_index(o_spin, "o_spin")
        self.b_spin = as_axis_index(b_spin, "b_spin")
        self.omega_spin = as_finite_scalar(omega_spin, "omega_spin")
        self._phi: Array | None = None

    @property
    def spin_angle(self) -> float | Array:
        """Current spin angle ``phi`` [rad]: a float, or ``(N,)`` for a batch."""
        if self._phi is None:
            raise RuntimeError("OrbitAxisSpin.reset(sigma_BN, ref0) must be called before the spin angle exists.")
        return float(self._phi) if self._phi.ndim == 0 else self._phi.copy()

    def reset(self, sigma_BN: ArrayLike, ref0: AttRefMsg, mask: ArrayLike | None = None) -> float | Array:
        """Initialise the spin angle the short way from the body attitude.

        Args:
            sigma_BN: body attitude MRP, ``(3,)`` or ``(N, 3)``.
            ref0: orbit-frame reference R0 of the same batch shape.
            mask: for a batch, ``(N,)`` bools selecting the spacecraft to reset
                (the others keep their spin angle); ``None`` resets all.

        Returns:
            The initial spin angle(s) ``phi_0`` [rad] in (-pi, pi].
        """
        sigma = as_vector3(sigma_BN, "sigma_BN")
        self._check_ref(ref0, sigma.shape)
        lead, (s_BN, s_R0N) = _rows(sigma, ref0.sigma_RN)
        phi0 = np.empty(s_BN.shape[0])
        _batch_initial_spin_angle(s_BN, s_R0N, self.o_spin, self.b_spin, phi0)
        phi0 = phi0.reshape(lead)
        if mask is not None:
            m = np.asarray(mask)
            if m.dtype != np.bool_ or m.shape != phi0.shape or phi0.ndim == 0:
                raise ValueError(f"mask must be a bool array of shape {phi0.shape} for a batch of that size, got {mask!r}.")
            if self._phi is None or self._phi.shape != phi0.shape:
                raise ValueError("reset with a mask needs a previous full reset of the same batch size.")
            phi0 = np.where(m, phi0, self._phi)
        self._phi = phi0
        return self.spin_angle

    def update(self, ref0: AttRefMsg, dt: float) -> AttRefMsg:
        """Advance the spin angle by ``omega_spin * dt`` and return the spinning reference.

        Args:
            ref0: current orbit-frame reference R0 (``hill_point`` or ``velocity_point``).
            dt: time since the previous update [s], >= 0; ``update(ref0, 0.0)`` right
                after :meth:`reset` returns the reference at ``phi_0``.

        Returns:
            ``AttRefMsg(sigma_RN, omega_RN_N, domega_RN_N)``.
        """
        if self._phi is None:
            raise RuntimeError("OrbitAxisSpin.reset(sigma_BN, ref0) must be called before update().")
        dt = as_nonnegative_scalar(dt, "dt")
        self._check_ref(ref0, (*self._phi.shape, 3))
        self._phi = self._phi + self.omega_spin * dt
        lead, flat = _rows(ref0.sigma_RN, ref0.omega_RN_N, ref0.domega_RN_N)
        out = np.empty((3, flat[0].shape[0], 3))
        _batch_spun_reference(*flat, np.ascontiguousarray(self._phi.reshape(-1)), self.o_spin, self.b_spin, self.omega_spin, out)
        return AttRefMsg._trusted(*(o.reshape((*lead, 3)) for o in out))

    @staticmethod
    def _check_ref(ref0: AttRefMsg, shape: tuple[int, ...]) -> None:
        if not isinstance(ref0, AttRefMsg):
            raise ValueError(f"ref0 must be an AttRefMsg (from hill_point or velocity_point), got {type(ref0).__name__}.")
        if ref0.sigma_RN.shape != shape:
            raise ValueError(f"ref0 fields have shape {ref0.sigma_RN.shape} but the spacecraft state has shape {shape}.")
