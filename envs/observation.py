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

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from guidance._validation import as_positive_scalar
from guidance.messages import AttGuidMsg

__all__ = ["GUIDANCE_OBS_SIZE", "SCALING_MODES", "ObservationScaling"]

GUIDANCE_OBS_SIZE = 12
SCALING_MODES = ("sqrt", "linear", "hybrid")

Array = NDArray[np.float64]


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

    @staticmethod
    def _sqrt_map(x: Array) -> Array:
        n = np.linalg.norm(x, axis=-1, keepdims=True)
        return np.where(n > 0.0, x / np.where(n > 0.0, n, 1.0) * np.sqrt(np.minimum(n, 1.0)), 0.0)

    def encode(self, guid: AttGuidMsg) -> Array:
        """Observation entries ``(N, size)`` (or ``(size,)``) in [-1, 1] of a guidance message."""
        parts = [guid.sigma_BR, guid.omega_BR_B, guid.omega_RN_B, guid.domega_RN_B]
        scaled = [v / scale for v, scale in zip(parts, self._scales(), strict=True)]
        if self.mode == "sqrt":
            return np.concatenate([self._sqrt_map(x) for x in scaled], axis=-1)
        linear = [np.clip(x, -1.0, 1.0) for x in scaled]
        if self.mode == "linear":
            return np.concatenate(linear, axis=-1)
        return np.concatenate([*linear, self._sqrt_map(scaled[0]), self._sqrt_map(scaled[1])], axis=-1)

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
