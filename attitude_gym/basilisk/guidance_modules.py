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
* :class:`OpNavSearchSetup` and :class:`SearchAccelerationPatch`, around ``opNavPoint``: the env's search without
  a heading (at once, ``time_out = 0``, whatever the field of view), and the env's spiral scan (``OpNavSearch-v0``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from Basilisk.architecture import messaging, sysModel

from attitude_gym.basilisk.env_state import CameraModel
from attitude_gym.envs import noise
from attitude_gym.guidance.kinematics import mrp_to_dcm
from attitude_gym.guidance.messages import AttRefMsg
from attitude_gym.guidance.orbit_axis_spin import OrbitAxisSpin

__all__ = ["TIME_OUT_SEARCH", "TIME_OUT_TAKE", "OpNavCamera", "OpNavSearchSetup", "OrbitAxisSpinModule", "SearchAccelerationPatch"]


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


#: ``opNavPoint.timeOut`` [s] while the measurement is valid (never reached: a valid heading is always taken) and while
#: it is not (reached at once: no heading is held, the env's ``time_out = 0``); ``timeOut = 0`` would refuse every one
TIME_OUT_TAKE, TIME_OUT_SEARCH = 1e30, 1e-9


class OpNavSearchSetup(sysModel.SysModel):
    """Before ``opNavPoint``: the env's search behaviour, set on Basilisk's module every control period.

    Basilisk 2.12's ``opNavPoint`` holds a lost heading while it is younger than ``timeOut`` and refuses a fresh one
    that follows a heading at least ``timeOut`` old, so no fixed ``timeOut`` gives the env's ``time_out = 0`` (search
    from the first period without a heading) once a field of view loses the planet. This module reads the camera's
    ``opnavInMsg`` and sets ``timeOut`` on every given ``opNavPoint``: :data:`TIME_OUT_TAKE` with a valid measurement,
    :data:`TIME_OUT_SEARCH` without. With the spiral scan (``guidance.search_scan.SpiralScan``, the env's) it also
    sets their search rate ``omega_RN_B`` to the scan's at ``tau``, the time since the last heading (the env's
    ``SEARCH_FROM``), and keeps the scan's acceleration for :class:`SearchAccelerationPatch`.

    Args:
        guidances: the ``opNavPoint`` modules (the navigated chain, and the true one with sensor errors).
        scan: the episode's ``SpiralScan``, or None (a constant search rate, ``opNavPoint``'s own).
    """

    def __init__(self, guidances: list[Any], scan: Any | None) -> None:
        super().__init__()
        self.ModelTag = "opNavSearchSetup"
        self.opnavInMsg = messaging.OpNavMsgReader()
        self.guidances, self.scan = guidances, scan
        self.searching = False
        self.domega_RN_B = np.zeros(3)
        self.phase = 0.0  # the scan's phase (tau mod T) / T, observed by the env
        self._search_from = 0.0

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input; no search yet."""
        if not self.opnavInMsg.isLinked():
            raise RuntimeError("OpNavSearchSetup.opnavInMsg is not linked.")
        self.searching, self.domega_RN_B, self.phase, self._search_from = False, np.zeros(3), 0.0, 0.0

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """Set ``timeOut`` (and the scan's rate) for this period's measurement."""
        valid = bool(self.opnavInMsg().valid)
        t = CurrentSimNanos * 1e-9
        self.searching = not valid
        for g in self.guidances:
            g.timeOut = TIME_OUT_TAKE if valid else TIME_OUT_SEARCH
        if self.scan is None:
            return
        if valid:
            self._search_from = t
        tau, period = t - self._search_from, self.scan.coverage_time
        omega_RN_B, self.domega_RN_B = self.scan.rate(tau)
        self.phase = (tau % period) / period
        for g in self.guidances:
            g.omega_RN_B = omega_RN_B.tolist()


class SearchAccelerationPatch(sysModel.SysModel):
    """After ``opNavPoint``: its guidance message with the spiral scan's ``domega_RN_B`` while it searches.

    ``opNavPoint`` searches at a constant rate, so it writes ``domega_RN_B = 0``; the env's scan turns its rate, and
    its guidance message (and so the observation) carries the rate's derivative. Reads ``attGuidInMsg``, writes
    ``attGuidOutMsg``: the same message, with :attr:`OpNavSearchSetup.domega_RN_B` while ``setup`` searches.
    """

    def __init__(self, setup: OpNavSearchSetup) -> None:
        super().__init__()
        self.ModelTag = "searchAccelerationPatch"
        self.attGuidInMsg = messaging.AttGuidMsgReader()
        self.attGuidOutMsg = messaging.AttGuidMsg()
        self.setup = setup

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the input; zero the output."""
        if not self.attGuidInMsg.isLinked():
            raise RuntimeError("SearchAccelerationPatch.attGuidInMsg is not linked.")
        self.attGuidOutMsg.write(messaging.AttGuidMsgPayload(), CurrentSimNanos, self.moduleID)

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """Copy the guidance message, with the scan's acceleration while searching."""
        g = self.attGuidInMsg()
        payload = messaging.AttGuidMsgPayload()
        payload.sigma_BR, payload.omega_BR_B, payload.omega_RN_B = g.sigma_BR, g.omega_BR_B, g.omega_RN_B
        payload.domega_RN_B = self.setup.domega_RN_B.tolist() if self.setup.searching else g.domega_RN_B
        self.attGuidOutMsg.write(payload, CurrentSimNanos, self.moduleID)
