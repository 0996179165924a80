"""The env guidance that Basilisk does not ship, as Basilisk Python modules.

* :class:`OrbitAxisSpinModule`: ``orbitAxisSpin`` (AVS memo *AVS-SIM-orbitAxisSpin*), dropped from Basilisk's
  ``fswAlgorithms``. It wraps the project's :class:`attitude_gym.guidance.orbit_axis_spin.OrbitAxisSpin` (the one
  implementation, validated against the memo): it reads the orbit-frame reference R0 (``attRefInMsg``, from
  ``hillPoint`` or ``velocityPoint``) and, at its first update, the navigated attitude (``attNavInMsg``) to start the
  spin angle the short way; it writes the spinning reference ``attRefOutMsg`` (``AttRefMsg``) for
  ``attTrackingError``. The spin angle advances by ``omega_spin (t - t_prev)``, the memo's eq. (4).
* :class:`OpNavCamera`: the opNav tasks' camera, the env's heading model (``envs.opnav_point_env``): from the true
  state (``scStateInMsg``) the heading to the planet centre ``h_C = [CB][BN](-r_BN_N)`` [m], its direction turned by
  the env's angular noise (1-sigma ``heading_noise`` per axis, from the episode's noise key, the step and the env's
  heading stream of ``envs.noise``, so the draws are the env's), valid while the noisy direction is inside half the field of view
  of the boresight. It writes ``OpNavMsg`` with ``r_BN_C = -[BC] h_C`` (Basilisk's convention: target to craft),
  in body components (the scenario gives ``opNavPoint`` the boresight in body components too, see
  ``attitude_gym.basilisk.scenario``).
"""

from __future__ import annotations

import numpy as np
from Basilisk.architecture import messaging, sysModel

from attitude_gym.basilisk.env_state import CameraModel
from attitude_gym.envs import noise
from attitude_gym.guidance.kinematics import mrp_to_dcm
from attitude_gym.guidance.messages import AttRefMsg
from attitude_gym.guidance.orbit_axis_spin import OrbitAxisSpin

__all__ = ["OpNavCamera", "OrbitAxisSpinModule"]


class OrbitAxisSpinModule(sysModel.SysModel):
    """orbitAxisSpin as a Basilisk Python module.

    Args:
        o_spin: orbit axis to spin about (0, 1, 2); b_spin: body axis to put on it (0, 1, 2); omega_spin [rad/s].
    """

    def __init__(self, o_spin: int, b_spin: int, omega_spin: float) -> None:
        super().__init__()
        self.ModelTag = "orbitAxisSpin"
        self.attRefInMsg = messaging.AttRefMsgReader()
        self.attNavInMsg = messaging.NavAttMsgReader()
        self.attRefOutMsg = messaging.AttRefMsg()
        self.spin = OrbitAxisSpin(o_spin, b_spin, omega_spin)
        self._last_ns: int | None = None

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the inputs; the spin angle is set at the first update, from the attitude then."""
        for name in ("attRefInMsg", "attNavInMsg"):
            if not getattr(self, name).isLinked():
                raise RuntimeError(f"OrbitAxisSpinModule.{name} is not linked.")
        self._last_ns = None
        self.attRefOutMsg.write(messaging.AttRefMsgPayload(), CurrentSimNanos, self.moduleID)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """The spinning reference at this time."""
        r = self.attRefInMsg()
        ref0 = AttRefMsg(r.sigma_RN, r.omega_RN_N, r.domega_RN_N)
        if self._last_ns is None:
            self.spin.reset(self.attNavInMsg().sigma_BN, ref0)
            dt = 0.0
        else:
            dt = (CurrentSimNanos - self._last_ns) / 1e9
        self._last_ns = CurrentSimNanos
        ref = self.spin.update(ref0, dt)
        payload = messaging.AttRefMsgPayload()
        payload.sigma_RN, payload.omega_RN_N, payload.domega_RN_N = (v.tolist() for v in (ref.sigma_RN, ref.omega_RN_N, ref.domega_RN_N))
        self.attRefOutMsg.write(payload, CurrentSimNanos, self.moduleID)


class OpNavCamera(sysModel.SysModel):
    """The env's opNav camera as a Basilisk Python module.

    Args:
        camera: the camera of the episode (:class:`attitude_gym.basilisk.env_state.CameraModel`).
        control_period: the env step [s]; the noise of the measurement at time ``t`` is that of env step
            ``round(t / control_period)`` (0 at reset).
        noise_key: the episode's noise key (``envs.noise``).
    """

    def __init__(self, camera: CameraModel, control_period: float, noise_key: int) -> None:
        super().__init__()
        self.ModelTag = "opNavCamera"
        self.scStateInMsg = messaging.SCStatesMsgReader()
        self.opnavOutMsg = messaging.OpNavMsg()
        self.camera = camera
        self.control_period = control_period
        self._key = np.array([noise_key], dtype=np.uint64)

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input; write an invalid measurement until the first update."""
        if not self.scStateInMsg.isLinked():
            raise RuntimeError("OpNavCamera.scStateInMsg is not linked.")
        self.opnavOutMsg.write(messaging.OpNavMsgPayload(), CurrentSimNanos, self.moduleID)

    def measure(self, sigma_BN: np.ndarray, r_BN_N: np.ndarray, step: int) -> tuple[np.ndarray, bool]:
        """The noisy heading to the planet centre in C components [m] and whether it is in the field of view."""
        cam = self.camera
        h_C = cam.CB @ (mrp_to_dcm(sigma_BN) @ -np.asarray(r_BN_N, dtype=np.float64))
        dist = float(np.sqrt(h_C @ h_C))
        u = h_C / dist
        if cam.heading_noise > 0.0:
            z = noise.standard_normal(self._key, np.array([step], dtype=np.int64), cam.noise_stream, 3)[0]
            z = z - (z @ u) * u
            u = u + cam.heading_noise * z
            u = u / np.sqrt(u @ u)
        return dist * u, bool(u @ cam.axis_C >= cam.cos_half_fov)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """Measure with the true state now and write the OpNavMsg."""
        s = self.scStateInMsg()
        step = round(CurrentSimNanos * 1e-9 / self.control_period)
        h_C, in_view = self.measure(np.array(s.sigma_BN), np.array(s.r_BN_N), step)
        payload = messaging.OpNavMsgPayload()
        payload.r_BN_C = (-(self.camera.CB.T @ h_C)).tolist()  # in B components
        payload.valid = int(in_view)
        payload.timeTag = CurrentSimNanos * 1e-9
        self.opnavOutMsg.write(payload, CurrentSimNanos, self.moduleID)
