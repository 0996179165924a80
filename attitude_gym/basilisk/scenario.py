"""An env episode as a Basilisk scenario: :func:`build_scenario`, :func:`fly`, and the env's own :func:`env_rollout`.

For a registered id, its kwargs and a seed, the env is made and reset with that seed, and the episode is read
from it (:func:`attitude_gym.basilisk.env_state.read_env`); the Basilisk simulation is then built as the env runs:

* process ``"process"`` with the dynamics task (period ``dt``, priority 200) and the flight-software task (period
  ``control_period``, priority 100: at a shared tick it runs after the dynamics, so it sees the state at the end of
  the integration);
* dynamics task, in this order: ``ExtForceTorque`` (torque mode: the policy's ``CmdTorqueBodyMsg``; both modes: the
  episode's constant disturbance as ``extTorquePntB_B``) or ``ReactionWheelStateEffector`` (``BalancedWheels`` at the
  centre of mass, the episode's true ``gsHat_B``, ``Js``, ``u_max``, ``Omega_max`` and initial ``Omega``), then the
  ``Spacecraft`` hub (``r_BcB_B = 0``, ``IHubPntBc_B`` the episode's true inertia, wheels included, the default RK4,
  point-mass gravity of the central body with the env's ``mu``, the env's initial attitude, rate and orbit), then
  ``SimpleNav`` (no noise). The actuator runs before the hub: at tick ``t_k + dt`` it reads the command the flight
  software wrote at ``t_k`` before the hub integrates ``[t_k, t_k + dt]``, so the command is held over
  ``[t_k, t_k+1]`` exactly as the env's zero-order hold (``tests/test_basilisk_dynamics.py``);
* flight-software task: with the env's sensor errors on, first ``NavErrors`` (the env's star tracker and gyro);
  OrbitAxisSpin ids: ``hillPoint`` or ``velocityPoint`` -> our ``orbitAxisSpin``
  (:class:`~attitude_gym.basilisk.guidance_modules.OrbitAxisSpinModule`) -> ``attTrackingError``; opNav ids: the env's
  camera (:class:`~attitude_gym.basilisk.guidance_modules.OpNavCamera`) ->
  :class:`~attitude_gym.basilisk.guidance_modules.OpNavSearchSetup` (``opNavPoint``'s ``timeOut`` each period, so
  that it takes every heading and holds none, the env's ``time_out = 0``; with the spiral scan its search rate) ->
  ``opNavPoint`` (-> :class:`~attitude_gym.basilisk.guidance_modules.SearchAccelerationPatch` with the scan: its
  acceleration); then the :class:`~attitude_gym.basilisk.policy_module.PolicyModule`, fed the nominal wheel set as
  ``RWArrayConfigMsg`` (and the scan's phase, which the env observes).

Message timing. ``RWSpeedMsg`` (``rwSpeedOutMsg``) is written by the hub after it integrates (Basilisk 2.12), so the
flight software at ``t_k`` reads the speeds at ``t_k``, as the env's observation holds them. The per-wheel
``rwOutMsgs`` are written by the effector in its own update, before the hub integrates: they lag one dynamics tick
(``tests/test_basilisk_flight.py`` shows it), so neither the policy module nor the log reads a speed from them; the
log reads the wheel speeds from the hub's state (``getStateObject``). The same lag makes their ``u_current``, recorded
at tick ``t``, the motor torque applied over ``[t - dt, t]``: its mean over a period's ticks is the log's
``wheel_torques``, the env's ``info["wheel_torques"]``.

What is mirrored, and what is not (an env with an option that is not is refused by ``read_env`` with a
``ValueError`` naming it):

==========================================  ==============================================================================
env option                                  in Basilisk
==========================================  ==============================================================================
``inertia``, ``inertia_randomization``      the hub's ``IHubPntBc_B``: the episode's true inertia
``max_torque``,                             the policy module's torque scale: the episode's true limits (ExtForceTorque
``max_torque_randomization``                has no limit of its own)
``disturbance_torque``,                     ``ExtForceTorque.extTorquePntB_B``: the constant plus the episode's draw
``disturbance_torque_randomization``
``actuator="wheels"``, ``wheel_*``          ``ReactionWheelStateEffector`` (``BalancedWheels``)
``actuator_misalignment_deg`` (wheels)      each wheel's ``gsHat_B``: the episode's true axes (the flight software's
                                            ``RWArrayConfigMsg`` keeps the nominal ones)
``heading_noise_deg``, ``camera_axis_C``,   ``OpNavCamera`` (the env's draws); the heading and ``opNavPoint.alignAxis_C``
``sigma_CB``                                in body components (Basilisk 2.12's ``opNavPoint`` left the heading as read
                                            whatever ``cameraConfigInMsg.sigma_CB`` said)
``search_rate_B``, ``small_angle``          ``opNavPoint.omega_RN_B``, ``smallAngle``
``orbit_frame``, ``o_spin``, ``b_spin``,    ``hillPoint`` / ``velocityPoint``, ``OrbitAxisSpinModule``; the seed's orbit
``omega_spin``, the orbit ranges
observation and reward options              ``ObservationBuilder`` in the policy module
``attitude_noise_deg``, ``gyro_noise_std``, ``NavErrors`` (``attitude_gym.basilisk.errors``) on the noise-free ``SimpleNav``,
``gyro_bias_std``                           with the env's draws (``SimpleNav``'s own ``PMatrix`` noise is a Gauss-Markov
                                            walk of its own numbers: no episode could equal the env's); the reward
                                            prices a second guidance chain on the true state, as the env's does
``disturbance_torque_std``                  ``RandomTorque`` (the env's draws) into a second ``ExtForceTorque`` (which has
                                            no random torque of its own)
``wheel_failure_probability``               the failed wheel's ``u_max`` (``ReactionWheelData``) set to ``FAILED_U_MAX``
                                            from the episode's failure period (the effector has no availability flag;
                                            the flight software's ``RWArrayConfigMsg`` is not told, as in the env)
``actuator_misalignment_deg`` (torque)      ``TorqueMisalignment``: the episode's ``[R]`` on the commanded torque, into
                                            ``ExtForceTorque`` (which has no misalignment of its own)
``control_delay``                           ``CommandDelay``: the command reaches the actuator ``k`` periods late, zero
                                            before (Basilisk's messages have no delay of their own)
``gravity_gradient``                        NOT MIRRORED: the env holds the position over a control period
                                            (``envs.dynamics``), Basilisk's ``GravityGradientEffector`` takes it at
                                            every RK4 stage: ~1e-3 of the torque in LEO, far above 1e-9
``fov_deg``                                 ``OpNavCamera``'s valid flag; ``OpNavSearchSetup`` sets ``opNavPoint``'s
                                            ``timeOut`` huge with a heading and tiny without (no fixed value gives the
                                            env's ``time_out = 0``: Basilisk 2.12 holds a lost heading while younger
                                            than it, and refuses a fresh one after a heading at least as old)
``search_pattern="spiral"``                 ``OpNavSearch-v0``'s scan: ``OpNavSearchSetup`` sets ``opNavPoint.omega_RN_B``
                                            to the env's ``SpiralScan`` rate each period; ``SearchAccelerationPatch``
                                            writes its acceleration into the guidance message (``opNavPoint`` writes 0)
``time_out > 0``,                           NOT MIRRORED: Basilisk 2.12's ``opNavPoint`` differs there
``opnav_axis_spin_rate != 0``               (``tests/test_basilisk_guidance.py``)
termination (rate beyond the RK4's range)   NOT MIRRORED: Basilisk integrates on (``env_rollout`` raises if it happens)
==========================================  ==============================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import attTrackingError, hillPoint, opNavPoint, velocityPoint
from Basilisk.simulation import extForceTorque, reactionWheelStateEffector, simpleNav, spacecraft
from Basilisk.utilities import SimulationBaseClass, macros, simIncludeGravBody, simIncludeRW
from numpy.typing import NDArray

import attitude_gym.envs  # noqa: F401  (registers the ids)
from attitude_gym.basilisk.env_state import EnvState, read_env
from attitude_gym.basilisk.errors import CommandDelay, NavErrors, RandomTorque, TorqueMisalignment
from attitude_gym.basilisk.guidance_modules import (
    TIME_OUT_TAKE,
    OpNavCamera,
    OpNavSearchSetup,
    OrbitAxisSpinModule,
    SearchAccelerationPatch,
)
from attitude_gym.basilisk.policy_module import MAX_EFF_CNT, PolicyModule, as_policy_function
from attitude_gym.guidance.kinematics import mrp_principal_angle, mrp_to_dcm

__all__ = ["FlightLog", "Scenario", "build_scenario", "env_rollout", "fly"]

Array = NDArray[np.float64]

HUB_MASS = 50.0  # [kg]; with r_BcB_B = 0 and point-mass gravity it affects neither the attitude nor the orbit
#: the motor torque limit [N m] a failed wheel is given: the smallest positive normal float (Basilisk's effector has no
#: availability flag, and a u_max of 0 or less means no limit to it), so its motor torque is 2e-308 N m, not 0
FAILED_U_MAX = float(np.finfo(np.float64).tiny)


@dataclass(frozen=True)
class FlightLog:
    """One episode at every control period: ``T + 1`` states (index 0 the reset), ``T`` actions and rewards.

    The per-step records (``T`` rows, row ``k`` at the end of step ``k``) are what ``agents.evaluation.rollout``
    records from the env's ``info``, so that :mod:`attitude_gym.basilisk.evaluation` can score a flight as it scores
    an env rollout.

    Attributes:
        times: (T + 1,) [s].
        sigma_BN: (T + 1, 3), the true attitude.
        omega_BN_B: (T + 1, 3) [rad/s], the true body rate.
        wheel_speeds: (T + 1, n_wheels) [rad/s]; (T + 1, 0) in torque mode.
        observations: (T + 1, obs_dim) float32.
        actions: (T, k), clipped.
        rewards: (T,).
        sigma_BR: (T, 3), the attitude error of the true state (``info["true_sigma_BR"]``, or ``"sigma_BR"``).
        omega_BR_B: (T, 3) [rad/s], its rate error.
        error_deg: (T,) [deg], the true error the metrics judge: the camera axis against the true planet direction
            on the opNav tasks (``info["pointing_error_deg"]``), else the principal angle of ``sigma_BR``.
        reference_valid: (T,), whether the guidance had a reference.
        torque_B: (T, 3) [N m], the body torque applied, mean over the step (after delay and misalignment).
        wheel_torques: (T, n_wheels) [N m], each motor's torque applied, mean over the step; (T, 0) in torque mode.
    """

    times: Array
    sigma_BN: Array
    omega_BN_B: Array
    wheel_speeds: Array
    observations: NDArray[np.float32]
    actions: Array
    rewards: Array
    sigma_BR: Array
    omega_BR_B: Array
    error_deg: Array
    reference_valid: NDArray[np.bool_]
    torque_B: Array
    wheel_torques: Array

    def max_differences(self, other: FlightLog) -> dict[str, float]:
        """``max |self - other|`` of each logged quantity (same length)."""
        keys = (
            "sigma_BN",
            "omega_BN_B",
            "wheel_speeds",
            "observations",
            "actions",
            "rewards",
            "sigma_BR",
            "omega_BR_B",
            "error_deg",
            "reference_valid",
            "torque_B",
            "wheel_torques",
        )
        out = {}
        for key in keys:
            a, b = np.asarray(getattr(self, key), dtype=np.float64), np.asarray(getattr(other, key), dtype=np.float64)
            if a.shape != b.shape:
                raise ValueError(f"{key}: shapes {a.shape} and {b.shape} differ; compare logs of the same episode length.")
            out[key] = float(np.max(np.abs(a - b))) if a.size else 0.0
        return out


def _col(v: Any) -> list[list[float]]:
    return [[float(x)] for x in np.ravel(v)]


def _padded(values: Any, length: int) -> list[float]:
    flat = np.ravel(np.asarray(values, dtype=np.float64)).tolist()
    return flat + [0.0] * (length - len(flat))


def _make_env(env_id: str, env_kwargs: dict[str, Any]) -> gym.Env[Any, Any]:
    if env_id not in gym.registry:
        raise ValueError(f"env_id {env_id!r} is not registered; the ids are attitude_gym.envs.ENV_IDS and WHEEL_ENV_IDS.")
    return gym.make(env_id, **env_kwargs)


class Scenario:
    """The Basilisk simulation of one env episode, flown by ``policy`` (see the module docstring).

    Every Basilisk object is kept as an attribute: the C++ side holds raw pointers to them.

    Args:
        state: the episode (:func:`attitude_gym.basilisk.env_state.read_env`).
        policy: the policy (``predict`` or a callable), see :class:`~attitude_gym.basilisk.policy_module.PolicyModule`.
        deterministic: passed to the policy's ``predict``.
    """

    def __init__(self, state: EnvState, policy: Any, deterministic: bool = True) -> None:
        self.state = s = state
        sim = self.sim = SimulationBaseClass.SimBaseClass()
        self.dt_ns, self.period_ns = macros.sec2nano(s.dt), macros.sec2nano(s.control_period)
        if self.period_ns % self.dt_ns:
            raise ValueError(f"control_period ({s.control_period} s) must be a whole number of dt ({s.dt} s) in nanoseconds.")
        proc = self.proc = sim.CreateNewProcess("process")
        proc.addTask(sim.CreateNewTask("dynTask", self.dt_ns), 200)
        proc.addTask(sim.CreateNewTask("fswTask", self.period_ns), 100)

        sc = self.sc = spacecraft.Spacecraft()
        sc.ModelTag = "spacecraft"
        sc.hub.mHub = HUB_MASS
        sc.hub.r_BcB_B = _col((0.0, 0.0, 0.0))
        sc.hub.IHubPntBc_B = s.inertia.tolist()
        sc.hub.sigma_BNInit = _col(s.sigma_BN)
        sc.hub.omega_BN_BInit = _col(s.omega_BN_B)
        sc.hub.r_CN_NInit = _col(s.r_BN_N)
        sc.hub.v_CN_NInit = _col(s.v_BN_N)
        self.grav = simIncludeGravBody.gravBodyFactory()
        self.planet = self.grav.createCustomGravObject("planet", s.mu)
        self.planet.isCentralBody = True
        self.grav.addBodiesTo(sc)

        self.policy = PolicyModule(policy, s, deterministic)
        self.ext = extForceTorque.ExtForceTorque()
        self.ext.ModelTag = "extForceTorque"
        self.ext.extTorquePntB_B = _col(s.disturbance_B)
        sc.addDynamicEffector(self.ext)
        sim.AddModelToTask("dynTask", self.ext, None, 300)
        after_policy: list[Any] = []  # the actuator errors, in the order the env applies them: delay, then misalignment
        command = self.policy.rwMotorTorqueOutMsg if s.wheels else self.policy.cmdTorqueOutMsg
        if s.control_delay:
            self.delay = CommandDelay(s.control_delay, s.wheels)
            self.delay.cmdInMsg.subscribeTo(command)
            command = self.delay.cmdOutMsg
            after_policy.append(self.delay)
        if s.misaligned and not s.wheels:
            self.misalignment = TorqueMisalignment(s.torque_misalignment)
            self.misalignment.cmdTorqueInMsg.subscribeTo(command)
            command = self.misalignment.cmdTorqueOutMsg
            after_policy.append(self.misalignment)
        self.command_msg = command  # the command the actuator reads (after delay and misalignment)
        if s.wheels:
            self._add_wheels(command)
        else:
            self.ext.cmdTorqueInMsg.subscribeTo(command)
        sim.AddModelToTask("dynTask", sc, None, 200)
        self.nav = simpleNav.SimpleNav()
        self.nav.ModelTag = "simpleNav"
        self.nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
        sim.AddModelToTask("dynTask", self.nav, None, 100)

        sensors: list[Any] = []
        if s.random_torque[0] > 0.0:  # the env's per-period random torque, through an effector of its own
            self.random_torque = RandomTorque(s.random_torque[0], s.noise_key, s.random_torque[1], s.control_period)
            self.random_ext = extForceTorque.ExtForceTorque()
            self.random_ext.ModelTag = "randomTorque"
            self.random_ext.cmdTorqueInMsg.subscribeTo(self.random_torque.cmdTorqueOutMsg)
            sc.addDynamicEffector(self.random_ext)
            sim.AddModelToTask("dynTask", self.random_ext, None, 300)
            sensors.append(self.random_torque)
        self.att_msg = self.nav.attOutMsg  # the attitude and rate the flight software sees
        if s.navigation:
            self.nav_errors = NavErrors(s.attitude_noise, s.gyro_noise, s.gyro_bias, s.noise_key, s.nav_noise_streams, s.control_period)
            self.nav_errors.attInMsg.subscribeTo(self.nav.attOutMsg)
            self.att_msg = self.nav_errors.attOutMsg
            sensors.append(self.nav_errors)
        self.policy.attNavInMsg.subscribeTo(self.att_msg)
        fsw = self._orbit_axis_spin() if s.task == "orbit_axis_spin" else self._opnav_point()
        chain = [*sensors, *fsw, self.policy, *after_policy]  # sensors, guidance, policy, actuator errors, in this order
        for i, model in enumerate(chain):
            sim.AddModelToTask("fswTask", model, None, 100 * (len(chain) - i))
        sim.InitializeSimulation()
        self.wheel_state = self.sc.dynManager.getStateObject(self.rw.nameOfReactionWheelOmegasState) if s.wheels else None
        self.steps = 0
        self._period_start = 0.0  # [s], summed as the env sums its time

    def _add_wheels(self, command: Any) -> None:
        s = self.state
        self.rw_factory = simIncludeRW.rwFactory()
        per_wheel = (s.wheel_axes, s.wheel_inertia, s.wheel_max_torque, s.wheel_max_speed, s.wheel_speeds)
        for g, js, u_max, w_max, w0 in zip(*per_wheel, strict=True):
            rw = self.rw_factory.create("custom", list(g), Js=float(js), u_max=float(u_max), RWModel=messaging.BalancedWheels)
            rw.gsHat_B = _col(g)  # exactly the env's unit axes (the factory renormalises)
            rw.Omega, rw.Omega_max = float(w0), float(w_max)  # [rad/s] exactly (the factory takes rpm)
        self.rw = reactionWheelStateEffector.ReactionWheelStateEffector()
        self.rw.ModelTag = "reactionWheels"
        self.rw_factory.addToSpacecraft("wheels", self.rw, self.sc)
        self.rw.rwMotorCmdInMsg.subscribeTo(command)
        self.sim.AddModelToTask("dynTask", self.rw, None, 300)
        # each wheel's motor torque at every tick: written by the effector before the hub integrates, so the record of
        # tick t is the torque applied over [t - dt, t] (the one-tick lag of rwOutMsgs, module docstring)
        self.wheel_torque_recorders = [self.rw.rwOutMsgs[i].recorder() for i in range(len(s.wheel_inertia))]
        for recorder in self.wheel_torque_recorders:
            self.sim.AddModelToTask("dynTask", recorder, None, 0)
        config = messaging.RWArrayConfigMsgPayload()  # what the flight software knows: the nominal wheel set
        config.GsMatrix_B = _padded(s.wheel_axes_nominal, 3 * MAX_EFF_CNT)
        config.JsList = _padded(s.wheel_inertia, MAX_EFF_CNT)
        config.uMax = _padded(s.wheel_max_torque, MAX_EFF_CNT)
        config.numRW = len(s.wheel_inertia)
        self.rw_config_msg = messaging.RWArrayConfigMsg().write(config)
        self.policy.rwParamsInMsg.subscribeTo(self.rw_config_msg)
        self.policy.rwSpeedsInMsg.subscribeTo(self.rw.rwSpeedOutMsg)

    def _orbit_axis_spin(self) -> list[Any]:
        s = self.state
        if s.orbit_frame == "hill":
            self.orbit_ref = hillPoint.hillPoint()
        else:
            self.orbit_ref = velocityPoint.velocityPoint()
            self.orbit_ref.mu = s.mu
        self.orbit_ref.ModelTag = f"{s.orbit_frame}Point"
        self.orbit_ref.transNavInMsg.subscribeTo(self.nav.transOutMsg)
        self.spin = OrbitAxisSpinModule(s.o_spin, s.b_spin, s.omega_spin)
        self.spin.attRefInMsg.subscribeTo(self.orbit_ref.attRefOutMsg)
        self.spin.attNavInMsg.subscribeTo(self.att_msg)
        self.tracking = attTrackingError.attTrackingError()
        self.tracking.ModelTag = "attTrackingError"
        self.tracking.attNavInMsg.subscribeTo(self.att_msg)
        self.tracking.attRefInMsg.subscribeTo(self.spin.attRefOutMsg)
        self.policy.attGuidInMsg.subscribeTo(self.tracking.attGuidOutMsg)
        models = [self.orbit_ref, self.spin, self.tracking]
        if s.navigation:  # the same reference against the true state, for the reward
            self.true_tracking = attTrackingError.attTrackingError()
            self.true_tracking.ModelTag = "trueAttTrackingError"
            self.true_tracking.attNavInMsg.subscribeTo(self.nav.attOutMsg)
            self.true_tracking.attRefInMsg.subscribeTo(self.spin.attRefOutMsg)
            self.policy.trueGuidInMsg.subscribeTo(self.true_tracking.attGuidOutMsg)
            models.append(self.true_tracking)
        return models

    def _opnav_point(self) -> list[Any]:
        s = self.state
        cam = s.camera
        assert cam is not None
        self.camera = OpNavCamera(cam, s.control_period, s.noise_key)
        self.camera.scStateInMsg.subscribeTo(self.sc.scStateOutMsg)
        # Basilisk 2.12's opNavPoint leaves the heading as it reads it whatever cameraConfigInMsg's sigma_CB says (a
        # non-zero sigma_CB changed nothing in our runs), so the camera writes the heading in body components, the
        # boresight is given in body components, and the camera message says C = B
        config = messaging.CameraConfigMsgPayload()
        config.sigma_CB = [0.0, 0.0, 0.0]
        self.camera_config_msg = messaging.CameraConfigMsg().write(config)
        self.guidance = self._opnav_guidance(self.att_msg)
        guidances = [self.guidance]
        if s.navigation:  # the same measurement with the true rate, for the reward
            self.true_guidance = self._opnav_guidance(self.nav.attOutMsg)
            guidances.append(self.true_guidance)
        self.search = OpNavSearchSetup(guidances, cam.scan)  # timeOut (and the scan's rate) per period, before them
        self.search.opnavInMsg.subscribeTo(self.camera.opnavOutMsg)
        outputs = [g.attGuidanceOutMsg for g in guidances]
        patches: list[Any] = []
        if cam.scan is not None:  # the scan's acceleration in the guidance messages while searching
            patches = self.acceleration_patches = [SearchAccelerationPatch(self.search) for _ in guidances]
            for patch, msg in zip(patches, outputs, strict=True):
                patch.attGuidInMsg.subscribeTo(msg)
            outputs = [p.attGuidOutMsg for p in patches]
        self.policy.attGuidInMsg.subscribeTo(outputs[0])
        if s.navigation:
            self.policy.trueGuidInMsg.subscribeTo(outputs[1])
        self.policy.opnavInMsg.subscribeTo(self.camera.opnavOutMsg)
        if cam.scan is not None:
            search = self.search
            self.policy.scan_phase = lambda: search.phase
        return [self.camera, self.search, *guidances, *patches]

    def _opnav_guidance(self, att_msg: Any) -> Any:
        """An ``opNavPoint`` on the camera's measurement and the rates of ``att_msg``."""
        s = self.state
        cam = s.camera
        assert cam is not None
        g = opNavPoint.opNavPoint()
        g.ModelTag = "opNavPoint"
        g.alignAxis_C = cam.h_c_B.tolist()
        g.smallAngle = cam.small_angle
        g.omega_RN_B = cam.search_rate_B.tolist()
        g.opNavAxisSpinRate = 0.0
        g.timeOut = TIME_OUT_TAKE  # set every period by OpNavSearchSetup
        g.opnavDataInMsg.subscribeTo(self.camera.opnavOutMsg)
        g.imuInMsg.subscribeTo(att_msg)
        g.cameraConfigInMsg.subscribeTo(self.camera_config_msg)
        return g

    def _true_state(self) -> tuple[Array, Array, Array, Array]:
        state = self.sc.scStateOutMsg.read()
        speeds = np.ravel(self.wheel_state.getState()).copy() if self.wheel_state is not None else np.zeros(0)
        return np.array(state.sigma_BN), np.array(state.omega_BN_B), speeds, np.array(state.r_BN_N)

    def _error_deg(self, sigma_BN: Array, r_BN_N: Array, sigma_BR: Array) -> float:
        """The true error [deg] the metrics judge (``FlightLog.error_deg``), as the env computes it."""
        cam = self.state.camera
        if cam is None:
            return float(mrp_principal_angle(sigma_BR)) * (180.0 / math.pi)
        planet_B = mrp_to_dcm(sigma_BN) @ -r_BN_N
        h_c = cam.h_c_B
        return math.degrees(math.atan2(float(np.linalg.norm(np.cross(h_c, planet_B))), float(h_c @ planet_B)))

    def _command_torque(self) -> Array:
        """The body torque the actuator holds over the period that starts now [N m] (torque mode)."""
        return np.array(self.command_msg.read().torqueRequestBody, dtype=np.float64)

    def _fail_wheel(self) -> None:
        """From the period that starts at or after the episode's failure time, the failed wheel's motor gives no torque."""
        f = self.state.failed_wheel
        if f >= 0 and self._period_start >= self.state.failure_time and self.rw.ReactionWheelData[f].u_max != FAILED_U_MAX:
            self.rw.ReactionWheelData[f].u_max = FAILED_U_MAX  # read by the effector from the next tick on, [t_k, t_k+1]

    def _execute_until(self, t_ns: int) -> None:
        """Run the simulation to ``t_ns``; an error of the policy module is raised as itself, not as SWIG's wrapper."""
        self.sim.ConfigureStopTime(t_ns)
        try:
            self.sim.ExecuteSimulation()
        except RuntimeError:
            if self.policy.error is not None:
                raise self.policy.error from None
            raise

    def run(self, n_steps: int) -> FlightLog:
        """Fly ``n_steps`` control periods from the reset state; the log of the whole episode so far."""
        if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 1:
            raise ValueError(f"n_steps must be a positive integer (control periods), got {n_steps!r}.")
        s = self.state
        if self.steps == 0:
            self._states = [self._true_state()]  # the reset state, before the t = 0 tick
            self._execute_until(0)  # the t = 0 tick: guidance and the first command
            self._torques = [] if s.wheels else [self._command_torque()]
        for _ in range(int(n_steps)):
            self._fail_wheel()
            self.steps += 1
            self._period_start += s.control_period
            self._execute_until(self.steps * self.period_ns)
            self._states.append(self._true_state())
            if not s.wheels:
                self._torques.append(self._command_torque())
        log, T = self.policy.log, self.steps
        sigma, omega, speeds, r_BN_N = (np.array(x) for x in zip(*self._states, strict=True))
        sigma_BR = np.array(log.sigma_BR_true[1 : T + 1])
        if s.wheels:
            ticks = self.period_ns // self.dt_ns
            applied = np.stack([np.array(r.u_current)[1 : T * ticks + 1] for r in self.wheel_torque_recorders], axis=1)
            wheel_torques = applied.reshape(T, ticks, -1).mean(axis=1)  # the mean over each period's ticks
            torque_B = -wheel_torques @ s.wheel_axes  # -sum_i g_i u_i, the true axes
        else:
            wheel_torques, torque_B = np.zeros((T, 0)), np.array(self._torques[:T])
        return FlightLog(
            times=np.arange(T + 1, dtype=np.float64) * s.control_period,
            sigma_BN=sigma,
            omega_BN_B=omega,
            wheel_speeds=speeds.reshape(T + 1, -1),
            observations=np.array(log.observations, dtype=np.float32),
            actions=np.array(log.actions[:T]),
            rewards=np.array(log.rewards),
            sigma_BR=sigma_BR,
            omega_BR_B=np.array(log.omega_BR_B_true[1 : T + 1]),
            error_deg=np.array([self._error_deg(sigma[k], r_BN_N[k], sigma_BR[k - 1]) for k in range(1, T + 1)]),
            reference_valid=np.array(log.reference_valid[1 : T + 1], dtype=bool),
            torque_B=torque_B,
            wheel_torques=wheel_torques,
        )


def build_scenario(policy: Any, env_id: str, seed: int, *, deterministic: bool = True, **env_kwargs: Any) -> Scenario:
    """The Basilisk scenario of ``env_id`` (``env_kwargs``) reset with ``seed``, flown by ``policy`` (``deterministic``: its ``predict``).

    Raises:
        ValueError: an unregistered id, or an env option that is not mirrored (``read_env``, named in the message).
    """
    env = _make_env(env_id, env_kwargs)
    try:
        _, info = env.reset(seed=seed)
        return Scenario(read_env(env, info), policy, deterministic)
    finally:
        env.close()


def fly(policy: Any, env_id: str, seed: int, n_steps: int, **env_kwargs: Any) -> FlightLog:
    """``n_steps`` control periods of the episode ``(env_id, env_kwargs, seed)`` flown by ``policy`` in Basilisk."""
    return build_scenario(policy, env_id, seed, **env_kwargs).run(n_steps)


def env_rollout(policy: Any, env_id: str, seed: int, n_steps: int, **env_kwargs: Any) -> FlightLog:
    """The same episode in the env, logged as :func:`fly` logs it (the policy called the same way, a batch of one)."""
    env = _make_env(env_id, {**env_kwargs, "max_episode_steps": max(n_steps, 1)})
    try:
        obs, info = env.reset(seed=seed)
        act = as_policy_function(policy)
        wheels = "wheel_speeds" in info
        states = [(info["sigma_BN"], info["omega_BN_B"], info["wheel_speeds"] if wheels else np.zeros(0))]
        observations, actions, rewards = [obs], [], []
        steps: dict[str, list[Any]] = {
            k: [] for k in ("sigma_BR", "omega_BR_B", "error_deg", "reference_valid", "torque_B", "wheel_torques")
        }
        for k in range(n_steps):
            action = np.clip(act(obs, k == 0), -1.0, 1.0)
            obs, reward, terminated, _, info = env.step(action)
            if terminated:
                raise RuntimeError(
                    f"the env episode terminated at step {k + 1} (rate beyond the RK4's range); Basilisk does not mirror it."
                )
            states.append((info["sigma_BN"], info["omega_BN_B"], info["wheel_speeds"] if wheels else np.zeros(0)))
            observations.append(obs)
            actions.append(action)
            rewards.append(reward)
            steps["sigma_BR"].append(info.get("true_sigma_BR", info["sigma_BR"]))
            steps["omega_BR_B"].append(info.get("true_omega_BR_B", info["omega_BR_B"]))
            steps["error_deg"].append(info.get("pointing_error_deg", info["attitude_error_deg"]))
            steps["reference_valid"].append(info["reference_valid"])
            steps["torque_B"].append(info["torque_B"])
            steps["wheel_torques"].append(info["wheel_torques"] if wheels else np.zeros(0))
        sigma, omega, speeds = (np.array(x, dtype=np.float64) for x in zip(*states, strict=True))
        return FlightLog(
            times=np.arange(n_steps + 1, dtype=np.float64) * float(env.unwrapped.control_period),  # type: ignore[attr-defined]
            sigma_BN=sigma,
            omega_BN_B=omega,
            wheel_speeds=speeds.reshape(n_steps + 1, -1),
            observations=np.array(observations, dtype=np.float32),
            actions=np.array(actions),
            rewards=np.array(rewards),
            sigma_BR=np.array(steps["sigma_BR"], dtype=np.float64),
            omega_BR_B=np.array(steps["omega_BR_B"], dtype=np.float64),
            error_deg=np.array(steps["error_deg"], dtype=np.float64),
            reference_valid=np.array(steps["reference_valid"], dtype=bool),
            torque_B=np.array(steps["torque_B"], dtype=np.float64),
            wheel_torques=np.array(steps["wheel_torques"], dtype=np.float64).reshape(n_steps, -1),
        )
    finally:
        env.close()
