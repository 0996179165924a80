"""The observation: the guidance message, scaled into [-1, 1], and its exact inverse.

The 12 guidance entries are four 3-vectors, ``sigma_BR`` [-], ``omega_BR_B`` [rad/s],
``omega_RN_B`` [rad/s] and ``domega_RN_B`` [rad/s^2], each divided by its scale
(1, ``rate_scale``, ``rate_scale``, ``accel_scale``) and then mapped by one of:

* ``"sqrt"``: ``x -> x_hat sqrt(min(|x|, 1))``, a signed square root of the
  vector's norm. Small errors are magnified (0.01 deg of attitude error is
  ``|sigma| = 4.4e-5`` but an observation of norm 6.6e-3), so a learned policy sees
  the residual errors that decide precision; the map is invertible for ``|x| <= 1``
  (``x = y |y|``) and float32 keeps ~7 significant digits of every entry.
* ``"linear"``: ``x -> clip(x, -1, 1)`` per component.
* ``"hybrid"`` (default): the 12 linear entries, then the square-root map of ``sigma_BR`` and
  ``omega_BR_B`` (6 more): a learned policy gets both a smooth feedback signal and
  the magnified residuals. (A policy that is smooth in the square-root entries alone
  has an unbounded gain at zero error, which shows as chattering torques.)

A vector beyond the scale is saturated (its direction kept in ``"sqrt"``), which is
what keeps the observation inside its bounds for tumbling spacecraft.
:meth:`ObservationScaling.decode` inverts the map, so a controller such as the PD
baseline acts from the observation alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _rows, _vec
from attitude_gym.guidance.messages import AttGuidMsg
from attitude_gym.guidance.validation import as_positive_scalar

__all__ = ["GUIDANCE_OBS_SIZE", "SCALING_MODES", "ObservationScaling"]

GUIDANCE_OBS_SIZE = 12
SCALING_MODES = ("sqrt", "linear", "hybrid")

Array = NDArray[np.float64]


@jit
def _sqrt_map_into(out, n, k, x, scale):
    """``out[n, k:k+3]`` = the signed square-root map of ``x / scale``, ``x_hat sqrt(min(|x|, 1))``, clipped to [-1, 1]."""
    y = (x[0] / scale, x[1] / scale, x[2] / scale)
    norm = math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
    for i in range(3):
        out[n, k + i] = min(max(y[i] / norm * math.sqrt(min(norm, 1.0)), -1.0), 1.0) if norm > 0.0 else 0.0


@jit_inline
def _encode_into(out, n, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, rate_scale, accel_scale, mode):
    """Write the observation entries of one guidance message into row ``n`` of ``out``, in [-1, 1].

    ``mode`` is the index of the scaling in ``SCALING_MODES`` (0 sqrt, 1 linear, 2 hybrid).
    """
    parts = (sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)
    scales = (1.0, rate_scale, rate_scale, accel_scale)
    for k in range(4):
        if mode == 0:
            _sqrt_map_into(out, n, 3 * k, parts[k], scales[k])
        else:
            for i in range(3):
                out[n, 3 * k + i] = min(max(parts[k][i] / scales[k], -1.0), 1.0)
    if mode == 2:
        _sqrt_map_into(out, n, 12, sigma_BR, 1.0)
        _sqrt_map_into(out, n, 15, omega_BR_B, rate_scale)


@jit
def _batch_encode(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, rate_scale, accel_scale, mode, out):
    for n in range(out.shape[0]):
        _encode_into(
            out, n, _vec(sigma_BR[n]), _vec(omega_BR_B[n]), _vec(omega_RN_B[n]), _vec(domega_RN_B[n]), rate_scale, accel_scale, mode
        )


@dataclass(frozen=True)
class ObservationScaling:
    """Scaling of the guidance message into the observation.

    Args:
        rate_scale: rate scale [rad/s], > 0.
        accel_scale: angular acceleration scale [rad/s^2], > 0.
        mode: ``"hybrid"``, ``"linear"`` or ``"sqrt"``.
    """

    rate_scale: float = 0.5
    accel_scale: float = 0.01
    mode: str = "hybrid"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate_scale", as_positive_scalar(self.rate_scale, "rate_scale"))
        object.__setattr__(self, "accel_scale", as_positive_scalar(self.accel_scale, "accel_scale"))
        if self.mode not in SCALING_MODES:
            raise ValueError(f"observation_scaling must be one of {SCALING_MODES}, got {self.mode!r}.")

    def _scales(self) -> tuple[float, float, float, float]:
        return 1.0, self.rate_scale, self.rate_scale, self.accel_scale

    @property
    def size(self) -> int:
        """Number of observation entries this scaling produces."""
        return GUIDANCE_OBS_SIZE + (6 if self.mode == "hybrid" else 0)

    @property
    def mode_index(self) -> int:
        """Index of the mode in ``SCALING_MODES``, as the compiled encoder takes it."""
        return SCALING_MODES.index(self.mode)

    def encode(self, guid: AttGuidMsg) -> Array:
        """Observation entries ``(N, size)`` (or ``(size,)``) in [-1, 1] of a guidance message."""
        lead, flat = _rows(guid.sigma_BR, guid.omega_BR_B, guid.omega_RN_B, guid.domega_RN_B)
        out = np.empty((flat[0].shape[0], self.size))
        _batch_encode(flat[0], flat[1], flat[2], flat[3], self.rate_scale, self.accel_scale, self.mode_index, out)
        return out.reshape((*lead, self.size))

    def decode(self, obs: NDArray[np.floating]) -> AttGuidMsg:
        """The guidance message in the first 12 entries of observations ``(..., >= 12)``.

        The exact inverse of :meth:`encode` for vectors below saturation.
        """
        o = np.asarray(obs, dtype=np.float64)
        if o.shape[-1] < GUIDANCE_OBS_SIZE:
            raise ValueError(f"observation must have at least {GUIDANCE_OBS_SIZE} entries in its last axis, got shape {o.shape}.")
        vectors = []
        for k, scale in enumerate(self._scales()):
            y = o[..., 3 * k : 3 * k + 3]
            x = y * np.linalg.norm(y, axis=-1, keepdims=True) if self.mode == "sqrt" else y
            vectors.append(x * scale)
        return AttGuidMsg._trusted(*vectors)
