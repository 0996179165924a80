"""The env's observation and reward, rebuilt from Basilisk's messages.

:class:`ObservationBuilder` turns what the flight software receives each control period (the guidance message
``AttGuidMsg``, whether the guidance has a reference, the wheel speeds of ``RWSpeedMsg``, and the action it sent
last) into the observation the env would have given, and prices the period as the env's reward does. The layout
(which entries hold what) and the scaling come from the env (:class:`attitude_gym.basilisk.env_state.EnvState`,
``envs.observation.ObservationScaling``); the definitions are the env's (``envs.core``'s module docstring and
``envs.step._finish``):

* entries ``0 .. scaling.size``: ``ObservationScaling.encode`` of the guidance message;
* the opNav tasks' heading flag (1.0 while the guidance has a heading), and with the spiral scan its phase
  ``(tau mod T) / T`` (``tau`` the time since the last heading, ``T`` the scan's coverage time);
* ``observe_action``: the previous clipped action;
* ``observe_error_integral``: ``z += sigma_BR control_period`` while the reference is valid and the attitude error
  is below the gate (no accumulation at reset), ``z = 0`` otherwise, observed as ``clip(z / scale, -1, 1)``;
* wheels: ``clip(Omega_i * (1 / Omega_max_i), -1, 1)``.

Reward of the period that ended (the action ``u`` sent at its start, the guidance at its end)::

    r = -(w_att (Phi / pi)^p + w_rate min(|omega_BR_B| / rate_scale, 1) + w_ctrl sum u_i^2 / k + w_du sum |u_i - u_prev_i| / k)

with ``Phi = 4 atan |sigma_BR|`` (``pi`` without a reference) and ``k`` the action length (3 or the number of wheels).
Observations are float32, as the env's, so a policy sees the same bits when the messages agree to round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from attitude_gym.basilisk.env_state import EnvState
from attitude_gym.guidance.messages import AttGuidMsg

__all__ = ["ObservationBuilder"]

Array = NDArray[np.float64]


class ObservationBuilder:
    """The env's observation and reward from flight-software messages, one control period at a time.

    Args:
        state: the episode (:func:`attitude_gym.basilisk.env_state.read_env`).
    """

    def __init__(self, state: EnvState) -> None:
        self.state = state
        self.integral = np.zeros(3)
        self.previous_action = np.zeros(state.action_dim)
        self._wheel_scale = 1.0 / state.wheel_max_speed if state.wheels else np.zeros(0)

    def reset(self) -> None:
        """Start an episode: zero integral and previous action."""
        self.integral = np.zeros(3)
        self.previous_action = np.zeros(self.state.action_dim)

    def observation(
        self, guid: AttGuidMsg, reference_valid: bool, wheel_speeds: Array, first: bool, scan_phase: float = 0.0
    ) -> NDArray[np.float32]:
        """The observation (obs_dim,) float32 at the end of a period (``first``: at reset), advancing the integral."""
        s = self.state
        obs = np.zeros(s.obs_dim, dtype=np.float32)
        obs[: s.scaling.size] = s.scaling.encode(guid)
        if s.heading_flag_index >= 0:
            obs[s.heading_flag_index] = 1.0 if reference_valid else 0.0
        if s.scan_phase_index >= 0:
            obs[s.scan_phase_index] = scan_phase
        if s.action_index >= 0:
            obs[s.action_index : s.action_index + s.action_dim] = self.previous_action
        if s.wheel_speed_index >= 0:
            obs[s.wheel_speed_index : s.wheel_speed_index + s.action_dim] = np.clip(wheel_speeds * self._wheel_scale, -1.0, 1.0)
        if s.integral is not None:
            index, scale, gate = s.integral
            sigma_BR = np.asarray(guid.sigma_BR, dtype=np.float64)
            inside = reference_valid and 4.0 * math.atan(math.sqrt(float(sigma_BR @ sigma_BR))) < gate
            if not inside:
                self.integral = np.zeros(3)
            elif not first:
                self.integral = self.integral + sigma_BR * s.control_period
            obs[index : index + 3] = np.clip(self.integral / scale, -1.0, 1.0)
        return obs

    def reward(self, guid: AttGuidMsg, reference_valid: bool, action: Array) -> float:
        """The reward of the period that ended with ``guid``, for its clipped ``action``; remembers ``action`` as the previous one."""
        w_att, p, w_rate, w_ctrl, w_du = self.state.weights
        sigma_BR, omega_BR_B = (np.asarray(v, dtype=np.float64) for v in (guid.sigma_BR, guid.omega_BR_B))
        s2 = sigma_BR[0] * sigma_BR[0] + sigma_BR[1] * sigma_BR[1] + sigma_BR[2] * sigma_BR[2]
        phi = 4.0 * math.atan(math.sqrt(s2)) if reference_valid else math.pi
        rate = math.sqrt(omega_BR_B[0] * omega_BR_B[0] + omega_BR_B[1] * omega_BR_B[1] + omega_BR_B[2] * omega_BR_B[2])
        k = len(action)
        r_att = w_att * (phi / math.pi) ** p
        r_rate = w_rate * min(rate / self.state.scaling.rate_scale, 1.0)
        r_ctrl = w_ctrl * sum(float(a) * float(a) for a in action) / k
        r_du = w_du * sum(abs(float(a) - float(b)) for a, b in zip(action, self.previous_action, strict=True)) / k
        self.previous_action = np.array(action, dtype=np.float64)
        return -(r_att + r_rate + r_ctrl + r_du)
