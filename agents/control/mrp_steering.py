"""MRP steering with a rate servo: Basilisk's mrpSteering outer loop and rateServoFullNonlinear inner loop, as a policy.

A cascade made for saturated slews: the outer loop turns the attitude error into a body-rate
command whose magnitude is smoothly limited to ``omega_max`` per axis, the inner loop tracks
that rate with a nonlinear servo. A large slew therefore proceeds at a chosen rate instead of
at whatever rate a linear PD law builds up under torque saturation.

Outer loop (Basilisk ``mrpSteering``; Schaub, "Speed-constrained three-axes attitude control
using kinematic steering", Acta Astronautica 2018), per axis ``i`` of ``sigma_BR``::

    f(s)            = (2 omega_max / pi) atan( (pi / (2 omega_max)) (K1 s + K3 s^3) )
    omega_BastR_B_i = -f(sigma_BR_i)                      commanded rate of B* relative to R [rad/s]

``f`` is odd, has slope ``K1`` at zero and tends to ``+-omega_max``: the rate command never
exceeds ``omega_max`` on any axis; ``K3`` sets how quickly the command approaches the limit. The
feed-forward of the servo needs the body-frame derivative of the command, obtained by the chain
rule along the commanded motion (Basilisk evaluates the MRP rate with the commanded rate, not
the measured one)::

    sigma_dot          = 1/4 [B(sigma_BR)] omega_BastR_B
    df/ds              = (K1 + 3 K3 s^2) / (1 + ((pi / (2 omega_max)) (K1 s + K3 s^3))^2)
    omegap_BastR_B_i   = -(df/ds)(sigma_BR_i) sigma_dot_i          [rad/s^2]

With ``ignore_outer_loop_feedforward=True`` (Basilisk's ``ignoreOuterLoopFeedforward``)
``omegap_BastR_B = 0``.

Inner loop (Basilisk ``rateServoFullNonlinear``), with
``omega_BN_B = omega_BR_B + omega_RN_B`` and ``omega_BastN_B = omega_BastR_B + omega_RN_B``::

    delta_omega = omega_BN_B - omega_BastN_B                       rate tracking error [rad/s]
    z          <- z + dt delta_omega, then each |z_i| <= integral_limit    (z = 0 when Ki = 0)
    L_r = P delta_omega + Ki z - omega_BastN_B x ([I] omega_BN_B + [Gs] h_s)
          - [I](omegap_BastR_B + domega_RN_B - omega_BN_B x omega_RN_B) + L_known
    torque_B = -L_r,  saturated per axis at the env's torque limit

``[Gs] h_s = sum Js (g . omega_BN_B + Omega) g`` is the available reaction wheels' momentum
(Basilisk's ``rwParamsInMsg`` and ``rwSpeedsInMsg``; zero without wheels). With wheels the
torque is mapped onto them by :class:`agents.control.rw_motor_torque.RWMotorTorque` (Basilisk's
``rwMotorTorque``) and the action is each wheel's motor torque as a fraction of its limit; on a
wheel env ``from_env`` assumes ``[I] = [I_env] - sum Js g g^T``, for the reason recorded in
:mod:`agents.control.mrp_feedback` (the law's momentum is then the env's true one).

with ``P`` [N m s], ``Ki`` [N m] (the integral ``z`` is in rad), the inertia ``[I]`` [kg m^2] the
controller assumes (the env's nominal one) and a known external torque ``L_known`` [N m].
Basilisk documents its ``integralLimit`` in N m, but it bounds ``z`` itself, per component (a
component beyond it is scaled back to it); so does this port. Saturation does not stop the
integral (Basilisk's servo does not know the actuator limit); ``integral_limit`` is what bounds
windup.

Integration step. Basilisk integrates ``z`` with ``dt`` = the time since the servo's previous
call (its task period) and ``dt = 0`` on the first call after a reset, so the first rate error
after a reset is not integrated. Here ``dt`` is the env's control period (``from_env``): one call
per env step, the torque held over it, exactly a Basilisk flight-software task with that period.
The first call of an episode (``episode_start``, or no state yet) does not integrate either.
(One Basilisk detail is not reproduced: its first-call test is ``priorTime == 0``, so a module
whose first call is at simulation time 0 also skips the second call's integration.)

Linear regime: for small errors ``omega_BastR_B = -K1 sigma_BR`` and, without the integral,
``L_r = P K1 sigma_BR + P omega_BR_B + ...``, i.e. the PD law of :mod:`agents.control.mrp_feedback` with
``K = P K1`` (the gyroscopic term then uses ``omega_BastN_B`` instead of ``omega_RN_B``);
:func:`steering_gains_from_settling_time` uses that to carry the PD settling-time rule over.

As a policy: :meth:`MRPSteering.predict` has Stable-Baselines3's recurrent signature; the
integral ``z`` is the state (one row per env), reset where ``episode_start`` is True, so
``agents.evaluation.rollout`` and SB3's ``evaluate_policy`` carry it across steps.
:meth:`MRPSteering.torque` and :meth:`MRPSteering.action` are the stateful form of one
Basilisk module pair: each call is one control step on the controller's own integral
(:meth:`MRPSteering.reset` starts a new episode).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.agents.control.mrp_feedback import gains_from_settling_time, wheel_setup
from attitude_gym.agents.control.rw_motor_torque import ALLOCATIONS, RWMotorTorque, WheelArray, system_momentum
from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.guidance.kinematics import mrp_rate
from attitude_gym.guidance.messages import AttGuidMsg
from attitude_gym.guidance.validation import as_matrix33, as_nonnegative_scalar, as_positive_scalar, as_vector3

__all__ = ["MRPSteering", "steering_gains_from_settling_time", "steering_rate_command"]

Array = NDArray[np.float64]


def steering_rate_command(sigma_BR: ArrayLike, K1: float, K3: float, omega_max: float, feedforward: bool = True) -> tuple[Array, Array]:
    """The mrpSteering rate command ``omega_BastR_B`` [rad/s] and its body-frame derivative ``omegap_BastR_B`` [rad/s^2].

    ``sigma_BR`` is (3,) or (N, 3); ``feedforward=False`` returns a zero derivative
    (Basilisk's ``ignoreOuterLoopFeedforward``). Gains as in :class:`MRPSteering`.
    """
    s = as_vector3(sigma_BR, "sigma_BR")
    c = 0.5 * math.pi / omega_max
    x = K1 * s + K3 * s**3
    omega_ast = -np.arctan(c * x) / c
    if not feedforward:
        return omega_ast, np.zeros_like(omega_ast)
    sigma_dot = mrp_rate(s, omega_ast)
    slope = (K1 + 3.0 * K3 * s * s) / (1.0 + (c * x) ** 2)
    return omega_ast, -slope * sigma_dot


def steering_gains_from_settling_time(inertia: ArrayLike, settling_time: float, damping_ratio: float = 0.9) -> tuple[float, float]:
    """``(K1 [rad/s], P [N m s])`` whose small-error loop is the PD of :func:`gains_from_settling_time`.

    In the linear regime steering plus servo is PD with ``K = P K1`` (module docstring), so
    ``K1 = K / P`` and the servo's ``P`` is PD's: the same 2 % settling time and damping ratio
    of the linearised loop. ``omega_max`` (the slew rate) is not set by this rule.
    """
    K, P = gains_from_settling_time(inertia, settling_time, damping_ratio)
    return K / P, P


def _cross(a: Array, b: Array) -> Array:
    """``a x b`` along the last axis (``np.cross`` costs twice as much on small batches)."""
    a0, a1, a2, b0, b1, b2 = a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _torque_limit(max_torque: float | ArrayLike | None) -> Array | None:
    if max_torque is None:
        return None
    mt = np.broadcast_to(np.asarray(max_torque, dtype=np.float64), (3,)).copy()
    if not np.all(np.isfinite(mt)) or np.any(mt <= 0.0):
        raise ValueError(f"max_torque must be positive on every axis [N m] or None, got {max_torque!r}.")
    return mt


class MRPSteering:
    """MRP steering law (Basilisk mrpSteering) on a nonlinear rate servo (Basilisk rateServoFullNonlinear).

    Args:
        K1: linear steering gain [rad/s], > 0: the rate command's slope in ``sigma_BR``.
        omega_max: rate command limit per axis [rad/s], > 0.
        P: rate servo gain [N m s], > 0.
        inertia: inertia tensor the controller assumes [kg m^2], (3, 3).
        K3: cubic steering gain [rad/s], >= 0.
        Ki: integral gain of the rate servo [N m], >= 0 (0: no integral, Basilisk's ``Ki <= 0``).
        integral_limit: bound on each component of the rate-error integral ``z`` [rad], > 0
            (``math.inf``: none).
        known_torque_B: known external torque to compensate [N m], (3,).
        dt: integration step of ``z`` [s], > 0: the period between calls (the env's control period).
        ignore_outer_loop_feedforward: drop the ``omegap_BastR_B`` feed-forward (Basilisk's flag).
        max_torque: per-axis saturation [N m], scalar or (3,); ``None`` for none. Also the
            torque that action 1 maps to, for :meth:`predict` and :meth:`action`.
        observation_scaling: how the env scales the guidance message into the observation
            (for :meth:`predict`); ``None`` for the default one.
        wheels: the reaction wheels (Basilisk's ``rwParamsInMsg``; their speeds then enter every
            call); ``None``: torque mode.
        control_axes: the body axes the wheels control, (k, 3) (rwMotorTorque's ``controlAxes_B``);
            ``None``: all three. Only with ``wheels``.
        allocation: the wheel map, ``"min_norm"`` (rwMotorTorque) or ``"minimax"`` (L-infinity,
            :mod:`agents.control.allocation`). Only with ``wheels``.
    """

    def __init__(
        self,
        K1: float,
        omega_max: float,
        P: float,
        inertia: ArrayLike,
        *,
        K3: float = 0.0,
        Ki: float = 0.0,
        integral_limit: float = math.inf,
        known_torque_B: ArrayLike = (0.0, 0.0, 0.0),
        dt: float = 1.0,
        ignore_outer_loop_feedforward: bool = False,
        max_torque: float | ArrayLike | None = None,
        observation_scaling: ObservationScaling | None = None,
        wheels: WheelArray | None = None,
        control_axes: ArrayLike | None = None,
        allocation: str = "min_norm",
    ) -> None:
        self.K1 = as_positive_scalar(K1, "K1")
        self.omega_max = as_positive_scalar(omega_max, "omega_max")
        self.P = as_positive_scalar(P, "P")
        self.K3 = as_nonnegative_scalar(K3, "K3")
        self.Ki = as_nonnegative_scalar(Ki, "Ki")
        no_limit = not isinstance(integral_limit, bool | str) and integral_limit == math.inf
        self.integral_limit = math.inf if no_limit else as_positive_scalar(integral_limit, "integral_limit (math.inf: no limit)")
        self.inertia = as_matrix33(inertia, "inertia", batch=False).copy()
        self.known_torque_B = as_vector3(known_torque_B, "known_torque_B", batch=False).copy()
        self.dt = as_positive_scalar(dt, "dt")
        if not isinstance(ignore_outer_loop_feedforward, bool | np.bool_):
            raise ValueError(f"ignore_outer_loop_feedforward must be True or False, got {ignore_outer_loop_feedforward!r}.")
        self.ignore_outer_loop_feedforward = bool(ignore_outer_loop_feedforward)
        self.max_torque = _torque_limit(max_torque)
        if observation_scaling is not None and not isinstance(observation_scaling, ObservationScaling):
            raise ValueError(f"observation_scaling must be an envs.observation.ObservationScaling, got {observation_scaling!r}.")
        self.observation_scaling = observation_scaling or ObservationScaling()
        if wheels is not None and not isinstance(wheels, WheelArray):
            raise ValueError(f"wheels must be an agents.control.rw_motor_torque.WheelArray or None, got {type(wheels).__name__}.")
        if wheels is None and control_axes is not None:
            raise ValueError("control_axes needs wheels (they are the axes the wheels control); pass wheels=WheelArray(...).")
        self.wheels = wheels
        if allocation not in ALLOCATIONS or (wheels is None and allocation != "min_norm"):
            raise ValueError(f"allocation must be one of {ALLOCATIONS} ('minimax' needs wheels), got {allocation!r}.")
        self.allocation = allocation
        self.motor_map = None if wheels is None else RWMotorTorque(wheels, control_axes, allocation)
        self._z: Array | None = None  # the integral of torque()/action(); None: the next call starts an episode

    @classmethod
    def from_env(
        cls,
        env: Any,
        K1: float | None = None,
        omega_max: float = math.radians(4.0),
        P: float | None = None,
        settling_time: float = 20.0,
        **kwargs: Any,
    ) -> MRPSteering:
        """The controller for an env (single, vector or wrapped): its nominal inertia, torque limit, scaling and control period.

        ``K1`` and ``P`` default to :func:`steering_gains_from_settling_time` with ``settling_time`` [s]
        (damping 0.9); ``omega_max`` [rad/s] defaults to 4 deg/s. Other keyword arguments
        (``K3``, ``Ki``, ``integral_limit``, ...) go to the constructor. On a wheel env
        (``actuator == "wheels"``): its wheels, no body-axis torque limit and the inertia
        ``[I_env] - sum Js g g^T``; the actions are then the wheels' motor torques over their limits.
        """
        sc = getattr(env, "unwrapped", env)  # the nominal-spacecraft contract of envs.base
        wheels, inertia = wheel_setup(env)
        if K1 is None or P is None:
            K1_rule, P_rule = steering_gains_from_settling_time(inertia, settling_time)
            K1 = K1_rule if K1 is None else K1
            P = P_rule if P is None else P
        return cls(
            K1,
            omega_max,
            P,
            inertia,
            dt=sc.control_period,
            max_torque=sc.max_torque if wheels is None else None,
            observation_scaling=sc.observation_scaling,
            wheels=wheels,
            **kwargs,
        )

    # ------------------------------------------------------------------ the two loops
    def rate_command(self, guid: AttGuidMsg) -> tuple[Array, Array]:
        """The outer loop: ``(omega_BastR_B [rad/s], omegap_BastR_B [rad/s^2])``, (3,) or (N, 3)."""
        return steering_rate_command(guid.sigma_BR, self.K1, self.K3, self.omega_max, not self.ignore_outer_loop_feedforward)

    def integrate(self, z: Array, delta_omega: Array, episode_start: NDArray[np.bool_]) -> Array:
        """The servo's integral after one call: ``z + dt delta_omega`` bounded per component; 0 where an episode starts."""
        if self.Ki == 0.0:
            return np.zeros_like(delta_omega)
        z_new = np.where(episode_start[..., None], 0.0, z + self.dt * delta_omega)
        return np.clip(z_new, -self.integral_limit, self.integral_limit)

    def momentum(self, omega_BN_B: ArrayLike, wheel_speeds: ArrayLike | None = None) -> Array:
        """The momentum [N m s] the servo's gyroscopic term acts on: ``[I] omega_BN_B`` (+ the wheels'), (3,) or (N, 3)."""
        return system_momentum(self.inertia, self.wheels, omega_BN_B, wheel_speeds)

    def step(
        self, guid: AttGuidMsg, z: Array, episode_start: NDArray[np.bool_], wheel_speeds: ArrayLike | None = None
    ) -> tuple[Array, Array]:
        """One control step from the previous integral ``z`` [rad]: ``(-L_r [N m] before saturation, the new integral)``.

        ``wheel_speeds``: ``Omega`` [rad/s], (n_wheels,) or (N, n_wheels) (needed iff the law has wheels).
        """
        I = self.inertia  # noqa: E741 (the inertia tensor [I], as in the equations)
        omega_BastR_B, omegap_BastR_B = self.rate_command(guid)
        omega_BN_B = guid.omega_BR_B + guid.omega_RN_B
        omega_BastN_B = omega_BastR_B + guid.omega_RN_B
        delta_omega = omega_BN_B - omega_BastN_B
        H = self.momentum(omega_BN_B, wheel_speeds)
        z_new = self.integrate(z, delta_omega, episode_start)
        L_r = (
            self.P * delta_omega
            + self.Ki * z_new
            - _cross(omega_BastN_B, H)
            - (omegap_BastR_B + guid.domega_RN_B - _cross(omega_BN_B, guid.omega_RN_B)) @ I.T
            + self.known_torque_B
        )
        return -L_r, z_new

    # ------------------------------------------------------------------ stateful form
    def reset(self) -> None:
        """Start a new episode for :meth:`torque` / :meth:`action`: the next call zeroes the integral and does not integrate."""
        self._z = None

    def _stateful_step(self, guid: AttGuidMsg, wheel_speeds: ArrayLike | None = None) -> Array:
        if not isinstance(guid, AttGuidMsg):
            raise ValueError(f"guid must be an AttGuidMsg, got {type(guid).__name__}.")
        shape = np.shape(guid.sigma_BR)
        previous = self._z
        if previous is not None and previous.shape != shape:
            raise ValueError(
                f"guid has shape {shape} but the controller's integral has shape {previous.shape}; "
                "call reset() before switching to another batch."
            )
        start = previous is None
        z = np.zeros(shape) if previous is None else previous
        if self.wheels is not None:  # checked before the integral advances
            if wheel_speeds is None:
                raise ValueError("this law has wheels: pass wheel_speeds (Omega relative to the body [rad/s], one per wheel).")
            wheel_speeds = self.wheels.per_wheel(wheel_speeds, shape[:-1])
        u, self._z = self.step(guid, z, np.full(shape[:-1], start), wheel_speeds)
        return u

    def _saturate(self, u: Array) -> Array:
        return u if self.max_torque is None else np.clip(u, -self.max_torque, self.max_torque)

    def torque(self, guid: AttGuidMsg, wheel_speeds: ArrayLike | None = None) -> Array:
        """Commanded torque [N m] of one control step, saturated per axis at ``max_torque`` (if set); advances the integral.

        ``wheel_speeds``: ``Omega`` [rad/s], (n_wheels,) or (N, n_wheels) (needed iff the law has wheels).
        """
        return self._saturate(self._stateful_step(guid, wheel_speeds))

    def motor_torque(self, guid: AttGuidMsg, wheel_speeds: ArrayLike) -> Array:
        """The wheels' motor torques [N m] of one control step (rwMotorTorque of :meth:`torque`), unclipped; advances the integral."""
        if self.motor_map is None:
            raise ValueError("motor_torque() needs wheels; build the law with wheels=WheelArray(...) or from a wheel env.")
        return self.motor_map.motor_torque(self.torque(guid, wheel_speeds))

    def action(self, guid: AttGuidMsg, wheel_speeds: ArrayLike | None = None) -> NDArray[np.float32]:
        """The normalised action in [-1, 1] (float32) of one control step, clipped; advances the integral.

        Torque mode: ``-L_r / max_torque``. With wheels: each wheel's motor torque over its limit.
        """
        if self.max_torque is None and self.motor_map is None:
            raise ValueError("action() needs max_torque (the torque that action 1 maps to); build with MRPSteering.from_env(env).")
        return self._normalise(self._stateful_step(guid, wheel_speeds))

    @property
    def integral(self) -> Array | None:
        """The integral ``z`` [rad] of the stateful form after its last call (None right after :meth:`reset`)."""
        return None if self._z is None else self._z.copy()

    def _normalise(self, u: Array) -> NDArray[np.float32]:
        if self.motor_map is not None:
            return self.motor_map.action(self._saturate(u))
        if self.max_torque is None:
            raise ValueError("action() needs max_torque (the torque that action 1 maps to); build with MRPSteering.from_env(env).")
        return np.clip(u / self.max_torque, -1.0, 1.0).astype(np.float32)

    # ------------------------------------------------------------------ policy form
    def predict(
        self,
        observation: ArrayLike,
        state: ArrayLike | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Array]:
        """Actions in [-1, 1] and the new integral from env observations, (obs_dim,) or (N, obs_dim); SB3's signature.

        One action per body axis, or with wheels one per wheel (the speeds decoded from the observation).

        ``state`` is the integral ``z`` [rad] returned by the previous call ((3,) or (N, 3), one row
        per env); ``None`` starts every row. Rows where ``episode_start`` ((N,) bools) is True start
        an episode: their integral restarts at zero and is not integrated on this call. The
        controller's own integral (:meth:`torque`) is not touched.
        """
        if self.max_torque is None and self.motor_map is None:
            raise ValueError("predict() needs max_torque (the torque that action 1 maps to); build with MRPSteering.from_env(env).")
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] < 12:
            raise ValueError(f"observation must have shape (obs_dim,) or (N, obs_dim) with obs_dim >= 12, got {obs.shape}.")
        shape = (*obs.shape[:-1], 3)
        if state is None:
            z, start = np.zeros(shape), np.ones(shape[:-1], dtype=bool)
        else:
            z = np.asarray(state, dtype=np.float64)
            if z.shape != shape:
                raise ValueError(
                    f"state must be the integral returned by the previous predict call, shape {shape} for observations of "
                    f"shape {obs.shape}, got shape {z.shape}; pass state=None to start."
                )
            if not np.all(np.isfinite(z)):
                raise ValueError(f"state (the rate-error integral [rad]) must be finite, got {z.tolist()}.")
            start = np.zeros(shape[:-1], dtype=bool)
        if episode_start is not None:
            flags = np.asarray(episode_start)
            if flags.size != int(np.prod(shape[:-1])):
                rows = shape[:-1] or "a scalar"
                raise ValueError(f"episode_start must hold one flag per observation row ({rows}), got shape {flags.shape}.")
            start = start | flags.reshape(shape[:-1]).astype(bool)
        speeds = None if self.wheels is None else self.wheels.speeds_from_observation(obs)
        u, z_new = self.step(self.observation_scaling.decode(obs), z, start, speeds)
        return self._normalise(u), z_new

    def __repr__(self) -> str:
        return (
            f"MRPSteering(K1={self.K1:.6g}, K3={self.K3:.6g}, omega_max={self.omega_max:.6g}, P={self.P:.6g}, "
            f"Ki={self.Ki:.6g}, integral_limit={self.integral_limit:.6g}"
            + (f", wheels={self.wheels.n})" if self.wheels is not None else ")")
        )
