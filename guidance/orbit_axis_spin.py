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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guidance._validation import as_axis_index, as_finite_scalar, as_nonnegative_scalar, as_vector3
from guidance.kinematics import _dcm_to_mrp, _Mi, _mrp_to_dcm, _prv_to_dcm
from guidance.messages import AttRefMsg

__all__ = ["OrbitAxisSpin"]

Array = NDArray[np.float64]


def _row_map(o_spin: int, b_spin: int) -> Array:
    """Index array ``idx`` with ``[RN] = [SN][idx]``: ``idx[(b + k) % 3] = (o + k) % 3``."""
    idx = np.empty(3, dtype=np.intp)
    for k in range(3):
        idx[(b_spin + k) % 3] = (o_spin + k) % 3
    return idx


def _spun_reference(
    sigma_R0N: Array, omega_R0N_N: Array, domega_R0N_N: Array, phi: Array, o_spin: int, b_spin: int, omega_spin: float
) -> tuple[Array, Array, Array]:
    """Kernel: ``(sigma_RN, omega_RN_N, domega_RN_N)`` at spin angle ``phi`` [rad]."""
    R0N = _mrp_to_dcm(sigma_R0N)
    SN = _Mi(phi, o_spin) @ R0N
    RN = SN[..., _row_map(o_spin, b_spin), :]
    spin_N = omega_spin * R0N[..., o_spin, :]
    return _dcm_to_mrp(RN), omega_R0N_N + spin_N, domega_R0N_N + np.cross(omega_R0N_N, spin_N)


def _initial_spin_angle(sigma_BN: Array, sigma_R0N: Array, o_spin: int, b_spin: int) -> Array:
    """Kernel: spin angle [rad] in (-pi, pi] that makes R the body turned the short way onto o_spin."""
    BN = _mrp_to_dcm(sigma_BN)
    R0N = _mrp_to_dcm(sigma_R0N)
    b_hat, o_hat = BN[..., b_spin, :], R0N[..., o_spin, :]
    axis_N = np.cross(b_hat, o_hat)
    sin_a = np.linalg.norm(axis_N, axis=-1)
    cos_a = np.einsum("...i,...i->...", b_hat, o_hat)
    phi_align = np.arctan2(sin_a, cos_a)
    axis_B = np.einsum("...ij,...j->...i", BN, axis_N) / np.where(sin_a > 0.0, sin_a, 1.0)[..., None]
    opposite = (sin_a == 0.0) & (cos_a < 0.0)
    axis_B = np.where(opposite[..., None], np.eye(3)[(b_spin + 1) % 3], axis_B)
    FN = _prv_to_dcm(phi_align[..., None] * axis_B) @ BN
    # [M_o(phi0)] = P^T [FN] [R0N]^T; P^T takes row (o + k) % 3 from row (b + k) % 3.
    inverse = np.argsort(_row_map(o_spin, b_spin))
    M = FN[..., inverse, :] @ np.swapaxes(R0N, -1, -2)
    i, j = (o_spin + 1) % 3, (o_spin + 2) % 3
    return np.arctan2(M[..., i, j] - M[..., j, i], M[..., i, i] + M[..., j, j])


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
        phi0 = _initial_spin_angle(sigma, ref0.sigma_RN, self.o_spin, self.b_spin)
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
        out = _spun_reference(ref0.sigma_RN, ref0.omega_RN_N, ref0.domega_RN_N, self._phi, self.o_spin, self.b_spin, self.omega_spin)
        return AttRefMsg._trusted(*out)

    @staticmethod
    def _check_ref(ref0: AttRefMsg, shape: tuple[int, ...]) -> None:
        if not isinstance(ref0, AttRefMsg):
            raise ValueError(f"ref0 must be an AttRefMsg (from hill_point or velocity_point), got {type(ref0).__name__}.")
        if ref0.sigma_RN.shape != shape:
            raise ValueError(f"ref0 fields have shape {ref0.sigma_RN.shape} but the spacecraft state has shape {shape}.")
