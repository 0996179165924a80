"""The env's sensor and actuator errors (``envs.uncertainty``) as Basilisk Python modules, with the env's draws.

Basilisk's ``SimpleNav`` has attitude and rate noise (``PMatrix``, a bounded Gauss-Markov walk of its own random
numbers) but cannot be given the env's numbers, and ``ExtForceTorque`` has no axis misalignment; so the scenario
keeps ``SimpleNav`` noise-free (the true state) and puts these modules after it:

* :class:`NavErrors` (flight-software task, first): the star tracker and gyro the env models. At env step ``k``
  (time ``k control_period``; 0 at reset) ``sigma_BN_nav = sigma(theta) (+) sigma_BN`` with the rotation vector
  ``theta = s z_att``, and ``omega_BN_B_nav = (omega_BN_B + bias) + g z_gyro``: ``z`` the env's standard normal
  numbers of step ``k`` (``envs.noise``, the episode's key, the env's streams), ``bias`` the episode's gyro bias.
  Its ``NavAttMsg`` feeds the guidance and the policy module, as the env's navigated state feeds its guidance.
* :class:`CommandDelay` (flight-software task, after the policy module): the env's ``control_delay`` of ``k``
  control periods: the command written at period ``t`` reaches the actuator at period ``t + k``, zero before
  (Basilisk's messages have no delay of their own).
* :class:`TorqueMisalignment` (flight-software task, after the policy module; torque mode): the body torque the
  misaligned torque axes apply, ``[R] torque_B``, with the episode's rotation ``[R]``, into ``ExtForceTorque``.
* :class:`RandomTorque` (flight-software task): the env's ``disturbance_torque_std``, a body torque ``std z`` held
  over each control period, ``z`` the env's standard normal numbers of that period (its step count, from 0), into
  a second ``ExtForceTorque`` (Basilisk's has no random torque of its own).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from Basilisk.architecture import messaging, sysModel
from numpy.typing import NDArray

from attitude_gym.envs import noise
from attitude_gym.guidance.kinematics import compose_mrp, dcm_to_mrp, prv_to_dcm

__all__ = ["CommandDelay", "NavErrors", "RandomTorque", "TorqueMisalignment"]

Array = NDArray[np.float64]


class NavErrors(sysModel.SysModel):
    """The env's attitude and rate sensor errors on a true ``NavAttMsg``.

    Args:
        attitude_noise: 1-sigma rotation per axis [rad]; gyro_noise: 1-sigma rate noise per axis [rad/s];
        gyro_bias: the episode's rate bias [rad/s] (3,); noise_key: the episode's key; streams: the env's
        ``(attitude, gyro)`` noise stream ids; control_period: the env step [s].
    """

    def __init__(
        self, attitude_noise: float, gyro_noise: float, gyro_bias: Array, noise_key: int, streams: tuple[int, int], control_period: float
    ) -> None:
        super().__init__()
        self.ModelTag = "navErrors"
        self.attInMsg = messaging.NavAttMsgReader()
        self.attOutMsg = messaging.NavAttMsg()
        self.attitude_noise, self.gyro_noise = attitude_noise, gyro_noise
        self.gyro_bias = np.asarray(gyro_bias, dtype=np.float64)
        self.streams, self.control_period = streams, control_period
        self._key = np.array([noise_key], dtype=np.uint64)

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input."""
        if not self.attInMsg.isLinked():
            raise RuntimeError("NavErrors.attInMsg is not linked.")
        self.attOutMsg.write(messaging.NavAttMsgPayload(), CurrentSimNanos, self.moduleID)

    def _normal3(self, step: int, stream: int) -> Array:
        return noise.standard_normal(self._key, np.array([step], dtype=np.int64), stream, 3)[0]

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """The navigated attitude and rate of this env step."""
        true = self.attInMsg()
        step = round(CurrentSimNanos * 1e-9 / self.control_period)
        sigma = np.array(true.sigma_BN, dtype=np.float64)
        if self.attitude_noise > 0.0:
            theta = self.attitude_noise * self._normal3(step, self.streams[0])
            sigma = compose_mrp(dcm_to_mrp(prv_to_dcm(theta)), sigma)
        omega = np.array(true.omega_BN_B, dtype=np.float64) + self.gyro_bias
        if self.gyro_noise > 0.0:
            omega = omega + self.gyro_noise * self._normal3(step, self.streams[1])
        payload = messaging.NavAttMsgPayload()
        payload.timeTag = true.timeTag
        payload.sigma_BN, payload.omega_BN_B = sigma.tolist(), omega.tolist()
        payload.vehSunPntBdy = list(true.vehSunPntBdy)
        self.attOutMsg.write(payload, CurrentSimNanos, self.moduleID)


class TorqueMisalignment(sysModel.SysModel):
    """The torque the misaligned actuator axes apply: ``[R]`` times the commanded ``CmdTorqueBodyMsg``.

    Args:
        R: the episode's rotation of the torque axes (3, 3).
    """

    def __init__(self, R: Array) -> None:
        super().__init__()
        self.ModelTag = "torqueMisalignment"
        self.cmdTorqueInMsg = messaging.CmdTorqueBodyMsgReader()
        self.cmdTorqueOutMsg = messaging.CmdTorqueBodyMsg()
        self.R = np.asarray(R, dtype=np.float64)

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input."""
        if not self.cmdTorqueInMsg.isLinked():
            raise RuntimeError("TorqueMisalignment.cmdTorqueInMsg is not linked.")
        self.cmdTorqueOutMsg.write(messaging.CmdTorqueBodyMsgPayload(), CurrentSimNanos, self.moduleID)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """The applied body torque [N m] of this period."""
        t = np.array(self.cmdTorqueInMsg().torqueRequestBody, dtype=np.float64)
        payload = messaging.CmdTorqueBodyMsgPayload()
        payload.torqueRequestBody = (self.R @ t).tolist()
        self.cmdTorqueOutMsg.write(payload, CurrentSimNanos, self.moduleID)


class CommandDelay(sysModel.SysModel):
    """A command held back ``periods`` control periods (one update per period), zero until the first one arrives.

    Args:
        periods: the delay ``k`` >= 1 [control periods].
        wheels: delay an ``ArrayMotorTorqueMsg`` (``motorTorque``) instead of a ``CmdTorqueBodyMsg`` (``torqueRequestBody``).
    """

    def __init__(self, periods: int, wheels: bool) -> None:
        super().__init__()
        self.ModelTag = "commandDelay"
        self.wheels = wheels
        if wheels:
            self.cmdInMsg: Any = messaging.ArrayMotorTorqueMsgReader()
            self.cmdOutMsg: Any = messaging.ArrayMotorTorqueMsg()
        else:
            self.cmdInMsg = messaging.CmdTorqueBodyMsgReader()
            self.cmdOutMsg = messaging.CmdTorqueBodyMsg()
        self.periods = int(periods)
        self._queue: deque[list[float]] = deque()

    def _payload(self, values: list[float] | None) -> Any:
        payload = messaging.ArrayMotorTorqueMsgPayload() if self.wheels else messaging.CmdTorqueBodyMsgPayload()
        if values is not None:
            if self.wheels:
                payload.motorTorque = values
            else:
                payload.torqueRequestBody = values
        return payload

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input; empty the queue (zero command)."""
        if not self.cmdInMsg.isLinked():
            raise RuntimeError("CommandDelay.cmdInMsg is not linked.")
        self._queue.clear()
        self.cmdOutMsg.write(self._payload(None), CurrentSimNanos, self.moduleID)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """Queue this period's command; write the one of ``periods`` periods ago (zero before there is one)."""
        cmd = self.cmdInMsg()
        self._queue.append(list(cmd.motorTorque) if self.wheels else list(cmd.torqueRequestBody))
        out = self._queue.popleft() if len(self._queue) > self.periods else None
        self.cmdOutMsg.write(self._payload(out), CurrentSimNanos, self.moduleID)


class RandomTorque(sysModel.SysModel):
    """The env's per-period random body torque [N m] as a ``CmdTorqueBodyMsg``.

    Args:
        std: its standard deviation per axis [N m]; noise_key: the episode's key; stream: the env's stream id;
        control_period: the env step [s] (the torque written at ``t`` is that of period ``round(t / control_period)``).
    """

    def __init__(self, std: float, noise_key: int, stream: int, control_period: float) -> None:
        super().__init__()
        self.ModelTag = "randomTorque"
        self.cmdTorqueOutMsg = messaging.CmdTorqueBodyMsg()
        self.std, self.stream, self.control_period = std, stream, control_period
        self._key = np.array([noise_key], dtype=np.uint64)

    def Reset(self, CurrentSimNanos: int) -> None:
        """Zero torque until the first update."""
        self.cmdTorqueOutMsg.write(messaging.CmdTorqueBodyMsgPayload(), CurrentSimNanos, self.moduleID)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """The random torque of the period that starts now."""
        period = round(CurrentSimNanos * 1e-9 / self.control_period)
        z = noise.standard_normal(self._key, np.array([period], dtype=np.int64), self.stream, 3)[0]
        payload = messaging.CmdTorqueBodyMsgPayload()
        payload.torqueRequestBody = (self.std * z).tolist()
        self.cmdTorqueOutMsg.write(payload, CurrentSimNanos, self.moduleID)
