"""MRP PD feedback baseline: Basilisk's mrpFeedback control law, usable as a policy.

Control law (Basilisk mrpFeedback, control law type 0; Schaub and Junkins, sec. 8.4),
in body components::

    z   = K int(sigma_BR dt) + [I] omega_BR_B                 (only with Ki > 0; else z = 0)
    L_r = K sigma_BR + P omega_BR_B + P Ki z - [(omega_RN_B + Ki z)~]([I] omega_BN_B)
          + [I](omega_BN_B x omega_RN_B - domega_RN_B) + L_known
    torque_B = -L_r,  saturated per axis at the env's torque limit

with ``omega_BN_B = omega_BR_B + omega_RN_B``, gains ``K`` [N m], ``P`` [N m s] and
``Ki`` [1/s], the inertia ``[I]`` [kg m^2] the controller assumes (the env's nominal one)
and a known external torque ``L_known`` [N m]. ``Ki = 0`` (the default) is the PD law.
``control_law_type=1`` (Basilisk's ``controlLawType`` 1) uses ``omega_BN_B`` instead of
``omega_RN_B + Ki z`` in the gyroscopic term.

Reaction wheels (Basilisk's ``rwParamsInMsg`` and ``rwSpeedsInMsg`` connected): with a
:class:`agents.control.rw_motor_torque.WheelArray` the gyroscopic term acts on the whole momentum,
``[I] omega_BN_B`` plus the available wheels' ``sum Js (g . omega_BN_B + Omega) g`` (``Omega``
the wheel speeds relative to the body [rad/s]), and the torque ``-L_r`` is then mapped onto the
wheels by :class:`agents.control.rw_motor_torque.RWMotorTorque` (Basilisk's ``rwMotorTorque``); the
action is each wheel's motor torque as a fraction of its limit.

The inertia on a wheel env (decision). The env's ``inertia`` is the whole spacecraft's, wheels
included (Basilisk's ``IHubPntBc_B`` with ``BalancedWheels``), and its true momentum is
``H = [I_env] omega_BN_B + sum Js Omega g``. Basilisk's law adds ``Js (g . omega_BN_B) g`` for
each wheel again, so :meth:`MRPFeedback.from_env` passes ``[I] = [I_env] - sum Js g g^T``
(Schaub and Junkins' ``[I_RW]``): then the law's momentum is exactly the env's ``H``, and ``[I]``
is the inertia of the wheel equations of motion, ``[I_RW] omega_dot = -omega x H - sum u g + L``
(Basilisk's back-substitution ``matrixD``), so the feed-forward terms are right too; this is
also the ``ISCPntB_B`` Basilisk's module must be fed to reproduce the law. The default gains
(:func:`gains_from_settling_time`) use that ``[I]``.

The integral: Basilisk keeps ``int(sigma_BR dt)`` as controller state (clipped at an
integral limit). Here it is read from the env's observation instead (envs with
``observe_error_integral=True``: the conditional integral of ``sigma_BR`` that runs only
within ``integral_gate_deg`` of the reference and restarts from zero outside it), so the
controller stays a function of the observation, the closed loop stays Markov for a learned
residual on top of it, and the gate is the anti-windup (a slew never charges the integral).
Why an integral at all: on OpNavPoint the memo's reference rate is zero while the heading
turns with the orbit, so the PD law lags by ``~4 P |omega| / K``; with ``Ki > 0`` the steady
state needs ``sigma_BR = 0`` (the integral supplies the torque), and the linearised loop
``I s^3 + P (1 + Ki I) s^2 + (K/4) s + P Ki K / 4`` is stable for every ``Ki > 0``
(Routh: ``P (1 + Ki I) K / 4 > I P Ki K / 4``), its slowest pole near ``s = -P Ki``.

As a policy, :meth:`MRPFeedback.predict` has Stable-Baselines3's signature and acts
from the env observation alone (it decodes the guidance message from the
observation with the env's documented scaling), so SB3's ``evaluate_policy`` and
``agents.evaluation`` score it exactly like a trained agent.

Gains: :func:`gains_from_settling_time` is a documented rule (linearised closed
loop, ``sigma ~ Phi/4``); :func:`agents.control.tuning.tune_pd_gains` searches gains on the
env reward over training seeds, the objective the agents optimise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.agents.control.rw_motor_torque import ALLOCATIONS, RWMotorTorque, WheelArray, system_momentum
from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.guidance.messages import AttGuidMsg
from attitude_gym.guidance.validation import as_matrix33, as_positive_scalar, as_vector3

__all__ = ["MRPFeedback", "gains_from_settling_time", "wheel_setup"]

Array = NDArray[np.float64]


def gains_from_settling_time(inertia: ArrayLike, settling_time: float, damping_ratio: float = 0.9) -> tuple[float, float]:
    """PD gains ``(K [N m], P [N m s])`` for a 2 % settling time of the linearised loop.

    With ``sigma ~ Phi/4`` the linearised error dynamics per axis are
    ``I Phi'' = -K Phi / 4 - P Phi'``, so ``omega_n = sqrt(K / (4 I))`` and
    ``zeta = P / (2 I omega_n)``; ``t_s = 4 / (zeta omega_n)``. ``I`` is the largest
    principal moment, so every axis settles at least this fast (torque limits aside).
    """
    J = as_matrix33(inertia, "inertia", batch=False)
    t_s = as_positive_scalar(settling_time, "settling_time")
    zeta = as_positive_scalar(damping_ratio, "damping_ratio")
    moment = float(np.linalg.eigvalsh(J)[-1])
    omega_n = 4.0 / (zeta * t_s)
    return 4.0 * moment * omega_n**2, 2.0 * zeta * moment * omega_n


def wheel_setup(env: Any) -> tuple[WheelArray | None, Any]:
    """``(wheels, inertia [kg m^2])`` a law assumes on ``env``: ``(None, nominal inertia)`` in torque mode.

    On a wheel env (``actuator == "wheels"``) the env's documented wheel properties and the
    whole-spacecraft inertia less the wheels' spin inertia, ``[I_env] - sum Js g g^T`` (module docstring).
    """
    base = getattr(env, "unwrapped", env)
    if getattr(base, "actuator", "torque") != "wheels":
        return None, base.inertia
    wheels = WheelArray.from_env(env)
    return wheels, wheels.body_inertia(base.inertia)


class MRPFeedback:
    """MRP PD feedback (Basilisk mrpFeedback), with its integral term optional.

    Args:
        K: attitude gain [N m], > 0.
        P: rate gain [N m s], > 0.
        Ki: integral gain [1/s], >= 0 (0: PD). With ``Ki > 0`` :meth:`predict` needs an env
            with ``observe_error_integral=True`` (``integral_observation``).
        inertia: inertia tensor the controller assumes [kg m^2], (3, 3).
        known_torque_B: known external torque to compensate [N m], (3,).
        max_torque: per-axis saturation [N m], scalar or (3,); ``None`` for none.
            Also the torque that action 1 maps to, for :meth:`predict`.
        observation_scaling: how the env scales the guidance message into the
            observation (for :meth:`predict`); ``None`` for the default one.
        integral_observation: ``(index, scale [s])``: the observation's entries ``index``
            to ``index + 2`` are ``int(sigma_BR dt) / scale`` (the env's error integral);
            ``None`` when the env does not observe it.
        control_law_type: Basilisk's ``controlLawType``, 0 (default) or 1 (module docstring).
        wheels: the reaction wheels (Basilisk's ``rwParamsInMsg``; their speeds then enter every
            call); ``None``: torque mode.
        control_axes: the body axes the wheels control, (k, 3) (Basilisk rwMotorTorque's
            ``controlAxes_B``); ``None``: all three. Only with ``wheels``.
        allocation: the wheel map, ``"min_norm"`` (rwMotorTorque) or ``"minimax"`` (L-infinity,
            :mod:`agents.control.allocation`). Only with ``wheels``.
    """

    def __init__(
        self,
        K: float,
        P: float,
        inertia: ArrayLike,
        known_torque_B: ArrayLike = (0.0, 0.0, 0.0),
        max_torque: float | ArrayLike | None = None,
        observation_scaling: ObservationScaling | None = None,
        Ki: float = 0.0,
        integral_observation: tuple[int, float] | None = None,
        control_law_type: int = 0,
        wheels: WheelArray | None = None,
        control_axes: ArrayLike | None = None,
        allocation: str = "min_norm",
    ) -> None:
        self.K = as_positive_scalar(K, "K")
        self.P = as_positive_scalar(P, "P")
        if isinstance(Ki, bool) or not isinstance(Ki, int | float | np.floating) or not np.isfinite(Ki) or Ki < 0.0:
            raise ValueError(f"Ki must be a finite number >= 0 [1/s] (0: no integral term), got {Ki!r}.")
        self.Ki = float(Ki)
        if integral_observation is not None:
            index, scale = integral_observation
            if int(index) != index or index < 0 or not np.isfinite(scale) or scale <= 0.0:
                raise ValueError(f"integral_observation must be (index >= 0, scale > 0 [s]), got {integral_observation!r}.")
            integral_observation = (int(index), float(scale))
        self.integral_observation = integral_observation
        self.inertia = as_matrix33(inertia, "inertia", batch=False).copy()
        self.known_torque_B = as_vector3(known_torque_B, "known_torque_B", batch=False).copy()
        if max_torque is None:
            self.max_torque = None
        else:
            mt = np.broadcast_to(np.asarray(max_torque, dtype=np.float64), (3,)).copy()
            if not np.all(np.isfinite(mt)) or np.any(mt <= 0.0):
                raise ValueError(f"max_torque must be positive on every axis [N m] or None, got {max_torque!r}.")
            self.max_torque = mt
        if observation_scaling is not None and not isinstance(observation_scaling, ObservationScaling):
            raise ValueError(f"observation_scaling must be an envs.observation.ObservationScaling, got {observation_scaling!r}.")
        self.observation_scaling = observation_scaling or ObservationScaling()
        if isinstance(control_law_type, bool) or control_law_type not in (0, 1):
            raise ValueError(f"control_law_type must be 0 or 1 (Basilisk's mrpFeedback controlLawType), got {control_law_type!r}.")
        self.control_law_type = int(control_law_type)
        if wheels is not None and not isinstance(wheels, WheelArray):
            raise ValueError(f"wheels must be an agents.control.rw_motor_torque.WheelArray or None, got {type(wheels).__name__}.")
        if wheels is None and control_axes is not None:
            raise ValueError("control_axes needs wheels (they are the axes the wheels control); pass wheels=WheelArray(...).")
        self.wheels = wheels
        self.control_axes = control_axes
        if allocation not in ALLOCATIONS or (wheels is None and allocation != "min_norm"):
            raise ValueError(f"allocation must be one of {ALLOCATIONS} ('minimax' needs wheels), got {allocation!r}.")
        self.allocation = allocation
        self.motor_map = None if wheels is None else RWMotorTorque(wheels, control_axes, allocation)

    @classmethod
    def from_env(
        cls,
        env: Any,
        K: float | None = None,
        P: float | None = None,
        settling_time: float = 20.0,
        Ki: float = 0.0,
        allocation: str = "min_norm",
    ) -> MRPFeedback:
        """The baseline for an env (single, vector or wrapped): its nominal inertia, torque limit and scaling.

        On a wheel env (``actuator == "wheels"``): its wheels, no body-axis torque limit, and the
        inertia ``[I_env] - sum Js g g^T`` (module docstring); :meth:`predict` then returns each
        wheel's motor torque as a fraction of its limit.

        Gains default to :func:`gains_from_settling_time` with ``settling_time`` [s]
        (20 s: on OpNavPoint the heading turns with the orbit while the memo's reference
        rate is zero, so softer gains leave a steady lag of ``~4 P |omega_orbit| / K`` rad).
        Also ``Ki`` [1/s] (default 0); an env with ``observe_error_integral=True`` supplies the
        integral the term needs. ``allocation``: the wheel map (``"min_norm"`` or ``"minimax"``), wheel envs only.
        """
        sc = getattr(env, "unwrapped", env)  # the nominal-spacecraft contract of envs.base
        wheels, inertia = wheel_setup(env)
        if K is None or P is None:
            K_rule, P_rule = gains_from_settling_time(inertia, settling_time)
            K = K_rule if K is None else K
            P = P_rule if P is None else P
        integral = sc.error_integral_observation
        max_torque = sc.max_torque if wheels is None else None
        scaling = sc.observation_scaling
        pd = cls(
            K,
            P,
            inertia,
            max_torque=max_torque,
            observation_scaling=scaling,
            integral_observation=integral,
            wheels=wheels,
            allocation=allocation,
        )
        return pd.with_integral_gain(Ki) if Ki > 0.0 else pd

    def with_integral_gain(self, Ki: float, integral_observation: tuple[int, float] | None = None) -> MRPFeedback:
        """This law with the integral gain ``Ki`` [1/s] (and where the observation holds the integral)."""
        integral_observation = integral_observation or self.integral_observation
        if Ki > 0.0 and integral_observation is None:
            raise ValueError("Ki > 0 needs the env's error integral in the observation: make the env with observe_error_integral=True.")
        return MRPFeedback(
            self.K,
            self.P,
            self.inertia,
            self.known_torque_B,
            self.max_torque,
            self.observation_scaling,
            Ki,
            integral_observation,
            self.control_law_type,
            self.wheels,
            self.control_axes,
            self.allocation,
        )

    def integral_from_observation(self, observation: ArrayLike) -> Array | None:
        """``K int(sigma_BR dt)`` [N m s] from raw observations, (N, 3); ``None`` when ``Ki = 0``."""
        if self.Ki == 0.0:
            return None
        if self.integral_observation is None:
            raise ValueError("Ki > 0 needs integral_observation (the env's observe_error_integral=True); build with from_env.")
        index, scale = self.integral_observation
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float64))
        if obs.shape[-1] < index + 3:
            raise ValueError(f"observation has {obs.shape[-1]} entries; the error integral is at {index}..{index + 2}.")
        return self.K * scale * obs[:, index : index + 3]

    def momentum(self, omega_BN_B: ArrayLike, wheel_speeds: ArrayLike | None = None) -> Array:
        """The momentum [N m s] the law's gyroscopic term acts on: ``[I] omega_BN_B`` (+ the wheels'), (3,) or (N, 3)."""
        return system_momentum(self.inertia, self.wheels, omega_BN_B, wheel_speeds)

    def unsaturated_torque(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None, wheel_speeds: ArrayLike | None = None) -> Array:
        """``-L_r`` [N m] before saturation, (3,) or (N, 3).

        ``int_sigma``: ``K int(sigma_BR dt)`` [N m s], the integral term's state (needed iff ``Ki > 0``).
        ``wheel_speeds``: ``Omega`` [rad/s], (n_wheels,) or (N, n_wheels) (needed iff the law has wheels).
        """
        I = self.inertia  # noqa: E741 (the inertia tensor [I], as in the equations)
        omega_BN_B = guid.omega_BR_B + guid.omega_RN_B
        I_omega = self.momentum(omega_BN_B, wheel_speeds)
        omega_gyro = guid.omega_RN_B
        L_r = self.K * guid.sigma_BR + self.P * guid.omega_BR_B
        if self.Ki > 0.0:
            if int_sigma is None:
                raise ValueError("Ki > 0: pass int_sigma (K int(sigma_BR dt) [N m s]), e.g. from integral_from_observation(obs).")
            z = np.asarray(int_sigma, dtype=np.float64).reshape(np.shape(guid.sigma_BR)) + guid.omega_BR_B @ I.T
            L_r = L_r + self.P * self.Ki * z
            omega_gyro = omega_gyro + self.Ki * z
        if self.control_law_type == 1:
            omega_gyro = omega_BN_B
        L_r = L_r - np.cross(omega_gyro, I_omega) + (np.cross(omega_BN_B, guid.omega_RN_B) - guid.domega_RN_B) @ I.T + self.known_torque_B
        return -L_r

    def torque(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None, wheel_speeds: ArrayLike | None = None) -> Array:
        """Commanded torque [N m], saturated per axis at ``max_torque`` (if set)."""
        if not isinstance(guid, AttGuidMsg):
            raise ValueError(f"guid must be an AttGuidMsg, got {type(guid).__name__}.")
        u = self.unsaturated_torque(guid, int_sigma, wheel_speeds)
        return u if self.max_torque is None else np.clip(u, -self.max_torque, self.max_torque)

    def motor_torque(self, guid: AttGuidMsg, wheel_speeds: ArrayLike, int_sigma: ArrayLike | None = None) -> Array:
        """The wheels' motor torques [N m] (rwMotorTorque of :meth:`torque`), (n_wheels,) or (N, n_wheels), unclipped."""
        if self.motor_map is None:
            raise ValueError("motor_torque() needs wheels; build the law with wheels=WheelArray(...) or from a wheel env.")
        return self.motor_map.motor_torque(self.torque(guid, int_sigma, wheel_speeds))

    def predict(
        self,
        observation: ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions in [-1, 1] from env observations, (obs_dim,) or (N, obs_dim); SB3's signature.

        One action per body axis, or with wheels one per wheel (the speeds decoded from the observation).
        """
        if self.max_torque is None and self.motor_map is None:
            raise ValueError("predict() needs max_torque (the torque that action 1 maps to); build with MRPFeedback.from_env(env).")
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] < 12 or obs.ndim > 2:
            raise ValueError(f"observation must have shape (obs_dim,) or (N, obs_dim) with obs_dim >= 12, got {obs.shape}.")
        int_sigma = self.integral_from_observation(obs)
        speeds = None if self.wheels is None else self.wheels.speeds_from_observation(obs)
        int_sigma = None if int_sigma is None else int_sigma.reshape((*obs.shape[:-1], 3))
        return self.action(self.observation_scaling.decode(obs), int_sigma, speeds), None

    def action(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None, wheel_speeds: ArrayLike | None = None) -> NDArray[np.float32]:
        """The normalised action in [-1, 1] (float32) for a guidance message, clipped.

        Torque mode: ``-L_r / max_torque``. With wheels: each wheel's motor torque (rwMotorTorque
        of :meth:`torque`) over its limit, (n_wheels,) or (N, n_wheels).
        """
        if self.motor_map is not None:
            return self.motor_map.action(self.torque(guid, int_sigma, wheel_speeds))
        if self.max_torque is None:
            raise ValueError("action() needs max_torque (the torque that action 1 maps to); build with MRPFeedback.from_env(env).")
        return np.clip(self.unsaturated_torque(guid, int_sigma) / self.max_torque, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        extra = (f", Ki={self.Ki:.6g}" if self.Ki > 0.0 else "") + (f", wheels={self.wheels.n}" if self.wheels is not None else "")
        return f"MRPFeedback(K={self.K:.6g}, P={self.P:.6g}{extra})"
