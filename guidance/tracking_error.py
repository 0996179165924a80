"""Attitude tracking error of the body frame B relative to a reference frame R.

Given the body attitude ``sigma_BN`` and rate ``omega_BN_B`` and a reference
``AttRefMsg(sigma_RN, omega_RN_N, domega_RN_N)`` (Basilisk's attTrackingError):

* ``sigma_BR`` is the MRP of ``[BR] = [BN][RN]^T``, on the set ``|sigma_BR| <= 1``
  (so the error is always the short way, principal angle in [0, 180] deg);
* ``omega_RN_B = [BN] omega_RN_N`` and ``domega_RN_B = [BN] domega_RN_N``;
* ``omega_BR_B = omega_BN_B - omega_RN_B``.

Units: MRPs [-], rates [rad/s], accelerations [rad/s^2].
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _matvec, _mrp_to_dcm, _put, _relative_mrp, _rows, _sub, _vec
from attitude_gym.guidance.messages import AttGuidMsg, AttRefMsg
from attitude_gym.guidance.validation import as_vector3

__all__ = ["attitude_tracking_error"]

Array = NDArray[np.float64]


@jit_inline
def _tracking_error(sigma_BN, omega_BN_B, sigma_RN, omega_RN_N, domega_RN_N):
    """Kernel: ``(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)`` of one spacecraft."""
    BN = _mrp_to_dcm(sigma_BN)
    omega_RN_B = _matvec(BN, omega_RN_N)
    return _relative_mrp(sigma_BN, sigma_RN), _sub(omega_BN_B, omega_RN_B), omega_RN_B, _matvec(BN, domega_RN_N)


@jit
def _batch_tracking_error(sigma_BN, omega_BN_B, sigma_RN, omega_RN_N, domega_RN_N, out):
    for n in range(sigma_BN.shape[0]):
        g = _tracking_error(_vec(sigma_BN[n]), _vec(omega_BN_B[n]), _vec(sigma_RN[n]), _vec(omega_RN_N[n]), _vec(domega_RN_N[n]))
        for k in range(4):
            _put(out[k, n], g[k])


def attitude_tracking_error(sigma_BN: ArrayLike, omega_BN_B: ArrayLike, ref: AttRefMsg) -> AttGuidMsg:
    """Tracking error of the body relative to the reference ``ref``.

    Args:
        sigma_BN: body attitude MRP [-], ``(3,)`` or ``(N, 3)``.
        omega_BN_B: body angular velocity, B components [rad/s], same shape.
        ref: the reference, with fields of the same shape (or ``(3,)``, broadcast).

    Returns:
        ``AttGuidMsg(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)``.
    """
    if not isinstance(ref, AttRefMsg):
        raise ValueError(f"ref must be an AttRefMsg, got {type(ref).__name__}.")
    sigma = as_vector3(sigma_BN, "sigma_BN")
    omega = as_vector3(omega_BN_B, "omega_BN_B")
    if sigma.shape != omega.shape:
        raise ValueError(f"sigma_BN has shape {sigma.shape} but omega_BN_B has shape {omega.shape}; they must match.")
    ref_n, n = ref.batch_size, (None if sigma.ndim == 1 else sigma.shape[0])
    if ref_n is not None and ref_n != n:
        raise ValueError(f"ref holds {ref_n} spacecraft but sigma_BN has shape {sigma.shape}; give one reference per spacecraft.")
    lead, flat = _rows(sigma, omega, ref.sigma_RN, ref.omega_RN_N, ref.domega_RN_N)
    out = np.empty((4, flat[0].shape[0], 3))
    _batch_tracking_error(*flat, out)
    return AttGuidMsg._trusted(*(o.reshape((*lead, 3)) for o in out))
