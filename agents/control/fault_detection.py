"""Wheel fault detection, isolation and reallocation (FDIR) around a wheel-aware law, as a policy.

A failed reaction wheel (``envs.uncertainty``'s ``wheel_failure_probability``: the motor stops
producing torque, the wheel spins on freely) is detected from each wheel's speed innovation, the
wheel is isolated, and the law is inverted over the healthy wheels with Basilisk's
``rwAvailability`` semantics in ``rwMotorTorque``: an unavailable wheel gets zero torque, the map
inverts over the available ones (:class:`agents.control.rw_motor_torque.RWMotorTorque`).

Innovation. A balanced wheel obeys ``Js_i (dOmega_i/dt + g_i . domega_BN_B/dt) = u_i`` (``envs.dynamics``),
so over one control period ``dt`` with the motor torque ``u_i`` held, for each wheel ``i``::

    r_i = Js_i (Omega_i,k - Omega_i,k-1 + g_i . (omega_k - omega_k-1)) - u_i dt        [N m s]

is zero for a healthy wheel (to float32 rounding of the observed speeds, ~1e-8 N m s, and the gyro
noise times ``Js``, ~1e-8 N m s at the severe sensor level) and ``-u_i dt`` for a wheel that
produces no torque. The ``g . d omega`` term (the issue's ``Js dOmega_i - u_i dt`` without it) is the
body's reaction on the wheel; with it the healthy residual is zero, not ``~Js |d omega|``. A wheel is
flagged in a period when ``|r_i| > threshold u_max,i dt``, and isolated (for the rest of the episode,
as the env's failure is) after ``persistence`` consecutive flagged periods. A wheel is not judged in a
period in which the speed limiter may have cut its torque (Basilisk's ``ConfigureRWRequests`` zeroes
it while ``|Omega_i| >= Omega_max,i`` and ``Omega_i u_i >= 0``): ``|Omega_i,k-1| + |u_i| dt / Js_i >=
(1 - SPEED_MARGIN) Omega_max,i`` unless ``u_i`` decelerates the wheel (``Omega_i,k-1 u_i < 0``), nor in a
period whose speeds were observed at the clip (``|Omega| >= Omega_max``, the observation's bound); its
count is then reset, as in an unflagged period. A wheel that fails at its limit is found once the law
asks it to decelerate.

Latency (what the tests bound). A failure in period ``k`` (the env turns the wheel off at the first
step that starts at or after the failure time) shows in the innovation read at the next call, so
a wheel whose command exceeds ``threshold u_max`` in ``persistence`` consecutive periods after the
failure is isolated at the call after the last of them, and the next command is reallocated: a
latency of exactly ``persistence`` control periods. A failed wheel commanded below the threshold is
not detectable (its missing torque is below it too); it is isolated once the loop's response asks
it for more. Measured (200 moderate-failure episodes per id and law, the default threshold and
persistence, seeds 40,000,000 on): isolated on OrbitAxisSpinWheels in 187 (PD) and 190 (steering) of 200,
OpNavPointWheels 188 and 133, never the wrong wheel, 52-91 % of them after exactly 3 periods (median 3); the
rest failed at their speed limit while commanded into it (then a healthy wheel would give nothing
either) or in the settled phase, where the command stays near the threshold (OpNavPointWheels with
steering: 58 of its 67, commands below 1.3 % of the limit, above 0.5 % in fewer than 3 consecutive
periods). No false alarm in 1,000 episodes per id with the robust distribution's
errors and the severe sensor noise.

Where the quantities come from (decisions):

* the wheel speeds ``Omega`` from the observation (the wheel envs observe ``Omega / Omega_max``;
  ``WheelArray.speeds_from_observation``) and ``omega_BN_B = omega_BR_B + omega_RN_B`` from the
  decoded guidance message: what the flight software has;
* the previous commands from the wrapper's own state (what it returned, clipped to ``[-1, 1]`` and
  times ``u_max``: what the env applies), not from the observation, so it needs no
  ``observe_action``; with a control delay of ``d`` periods (``command_delay``; ``from_env`` reads the
  env's) the torque applied over the last period is the command of ``d`` calls before the last;
* the state is a :class:`FaultDetectionState` (one row per env), threaded by SB3's ``predict``
  signature as ``agents.evaluation.rollout`` and ``evaluate_policy`` do; ``episode_start`` rows
  restart (nothing isolated, no innovation on the first call).

Reallocation: per availability pattern present in the batch the law gets a wheel map on a
:class:`WheelArray` with those wheels unavailable (the same control axes and allocation, cached), and
its integral state (steering's ``z``) carries over. Fewer available wheels than control axes give zero
torques (rwMotorTorque's rule). Decision: the availability goes to the map only, not to the law's
momentum ``[Gs] h_s``. Basilisk's ``mrpFeedback`` and ``rateServoFullNonlinear`` drop an unavailable
wheel from it when their own ``rwAvailInMsg`` is connected, which is right for a wheel that is stopped
or off. A wheel whose motor failed spins on freely: its momentum ``Js (Omega + g . omega)`` is still
on board and its speed still measured, so the gyroscopic term keeps it. On OrbitAxisSpinWheels under
moderate failures (200 held-out seeds, PD + L-infinity + FDI against PD), keeping it gave +3.9 (s.e.
0.93) in return, dropping it +1.3 (0.89). In Basilisk terms the law is ``mrpFeedback`` without
``rwAvailInMsg``, feeding ``rwMotorTorque`` with it (``tests/test_fault_detection.py``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray
from attitude_gym.guidance.validation import as_positive_scalar

__all__ = ["SPEED_MARGIN", "FaultDetectionState", "WheelFaultDetection"]

Array = NDArray[np.float64]

#: a wheel within this fraction of its speed limit is not judged (the limiter may have cut its torque)
SPEED_MARGIN = 1e-3


@dataclass
class FaultDetectionState:
    """Per env (M rows): what the detector carries from one call to the next.

    Attributes:
        speeds: the wheel speeds ``Omega`` [rad/s] observed at the last call, (M, n).
        omega_BN_B: the body rate [rad/s] observed at the last call, (M, 3).
        commands: the motor torques [N m] commanded at the last ``command_delay + 1`` calls, newest first, (M, d + 1, n).
        count: consecutive flagged periods per wheel, (M, n) int.
        isolated: the wheels isolated in this episode, (M, n) bool.
        law_state: the law's own ``predict`` state (steering's integral (M, 3)), or ``None``.
    """

    speeds: Array
    omega_BN_B: Array
    commands: Array
    count: NDArray[np.int64]
    isolated: NDArray[np.bool_]
    law_state: Any = None


class WheelFaultDetection:
    """A wheel law (``agents.MRPFeedback`` or ``agents.MRPSteering`` with wheels) with wheel FDI and reallocation.

    Args:
        law: the law on the nominal wheels (all available), with a ``WheelArray`` that knows where the
            observation holds the speeds (``from_env`` builds one).
        control_period: the period ``dt`` [s] between calls (the env's).
        max_speed: wheel speed limits ``Omega_max`` [rad/s], scalar or (n,).
        threshold: flag a period when ``|r_i| > threshold u_max,i dt``, > 0 (a fraction of the motor's
            full-torque impulse; default 0.005: 5e-5 N m s on the default wheels, 4000 times the largest healthy innovation measured).
        persistence: consecutive flagged periods that isolate a wheel, integer >= 1.
        command_delay: whole control periods by which the env applies a command late (its ``control_delay``).
    """

    def __init__(
        self,
        law: Any,
        control_period: float,
        max_speed: float | ArrayLike,
        threshold: float = 0.005,
        persistence: int = 3,
        command_delay: int = 0,
    ) -> None:
        wheels = getattr(law, "wheels", None)
        if not isinstance(wheels, WheelArray) or not isinstance(getattr(law, "motor_map", None), RWMotorTorque):
            raise ValueError(f"law must be a wheel law (MRPFeedback or MRPSteering built with wheels), got {law!r}.")
        if wheels.max_torque is None or wheels.speed_observation is None:
            raise ValueError("the law's WheelArray needs max_torque and speed_observation: build the law with from_env(env).")
        if not np.all(wheels.available):
            raise ValueError(f"law must be on the nominal wheels (all available), got available={wheels.available.tolist()}.")
        self.law, self.wheels = law, wheels
        self.dt = as_positive_scalar(control_period, "control_period")
        self.max_speed = wheels.per_wheel(np.broadcast_to(np.asarray(max_speed, dtype=np.float64), (wheels.n,)), (), "max_speed")
        if np.any(self.max_speed <= 0.0):
            raise ValueError(f"max_speed must be > 0 for every wheel [rad/s], got {self.max_speed.tolist()}.")
        self.threshold = as_positive_scalar(threshold, "threshold")
        if isinstance(persistence, bool) or int(persistence) != persistence or persistence < 1:
            raise ValueError(f"persistence must be a whole number of control periods >= 1, got {persistence!r}.")
        self.persistence = int(persistence)
        if isinstance(command_delay, bool) or int(command_delay) != command_delay or command_delay < 0:
            raise ValueError(f"command_delay must be a whole number of control periods >= 0, got {command_delay!r}.")
        self.command_delay = int(command_delay)
        self._laws: dict[tuple[bool, ...], Any] = {tuple(wheels.available.tolist()): law}

    @classmethod
    def from_env(
        cls, env: Any, law: Any, threshold: float = 0.005, persistence: int = 3, command_delay: int | None = None
    ) -> WheelFaultDetection:
        """FDI around ``law`` for a wheel env: its control period, speed limits and (``None``) its control delay."""
        base = getattr(env, "unwrapped", env)
        if getattr(base, "actuator", "torque") != "wheels":
            raise ValueError(f"the env has actuator={getattr(base, 'actuator', None)!r}; wheel fault detection needs a wheel env.")
        if command_delay is None:
            command_delay = int(getattr(getattr(getattr(base, "core", None), "uncertainty", None), "delay", 0))
        return cls(law, base.control_period, base.wheel_max_speed, threshold, persistence, command_delay)

    @property
    def observation_scaling(self) -> Any:
        """The law's observation scaling (what decodes the guidance message from an observation)."""
        return self.law.observation_scaling

    # ------------------------------------------------------------------ the detector
    def innovation(self, state: FaultDetectionState, speeds: Array, omega_BN_B: Array) -> Array:
        """``r_i`` [N m s] of the last period per env and wheel, (M, n) (module docstring)."""
        w = self.wheels
        applied = state.commands[:, self.command_delay]
        body = (omega_BN_B - state.omega_BN_B) @ w.axes.T
        r: Array = w.inertia * (speeds - state.speeds + body) - applied * self.dt
        return r

    def _judged(self, state: FaultDetectionState, speeds: Array) -> NDArray[np.bool_]:
        """Wheels the speed limiter cannot have cut in the last period and whose speeds were observed unclipped, (M, n)."""
        w = self.wheels
        applied = state.commands[:, self.command_delay]
        reach = np.abs(state.speeds) + np.abs(applied) * self.dt / w.inertia
        free = (reach < (1.0 - SPEED_MARGIN) * self.max_speed) | (state.speeds * applied < 0.0)
        observed = (np.abs(state.speeds) < self.max_speed) & (np.abs(speeds) < self.max_speed)
        return free & observed

    def detect(self, state: FaultDetectionState, speeds: Array, omega_BN_B: Array, first: NDArray[np.bool_]) -> FaultDetectionState:
        """The state after reading one observation: counts and isolation updated, ``first`` rows restarted (not judged)."""
        assert self.wheels.max_torque is not None
        flagged = np.abs(self.innovation(state, speeds, omega_BN_B)) > self.threshold * self.wheels.max_torque * self.dt
        flagged &= self._judged(state, speeds) & ~state.isolated & ~first[:, None]
        count = np.where(flagged, state.count + 1, 0)
        isolated = np.where(first[:, None], False, state.isolated | (count >= self.persistence))
        commands = np.where(first[:, None, None], 0.0, state.commands)
        return FaultDetectionState(speeds, omega_BN_B, commands, np.where(first[:, None], 0, count), isolated, state.law_state)

    # ------------------------------------------------------------------ reallocation
    def law_for(self, available: ArrayLike) -> Any:
        """The law on the wheels ``available`` ((n,) bools): same gains and allocation, ``rwAvailability`` semantics (cached)."""
        key = tuple(bool(a) for a in np.asarray(available).tolist())
        if key not in self._laws:
            w = self.wheels
            wheels = WheelArray(w.axes, w.inertia, w.max_torque, np.array(key), w.speed_observation)
            law = copy.copy(self.law)  # its WheelArray (the momentum term) keeps every wheel: module docstring
            law.motor_map = RWMotorTorque(wheels, self.law.motor_map.control_axes, self.law.motor_map.allocation)
            self._laws[key] = law
        return self._laws[key]

    def initial_state(self, rows: int) -> FaultDetectionState:
        """The state before an episode's first call, for ``rows`` envs."""
        n = self.wheels.n
        return FaultDetectionState(
            np.zeros((rows, n)),
            np.zeros((rows, 3)),
            np.zeros((rows, self.command_delay + 1, n)),
            np.zeros((rows, n), dtype=np.int64),
            np.zeros((rows, n), dtype=bool),
        )

    def predict(
        self,
        observation: ArrayLike,
        state: FaultDetectionState | None = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], FaultDetectionState]:
        """Actions in [-1, 1] (one per wheel) and the new state from env observations, (obs_dim,) or (M, obs_dim); SB3's signature.

        ``state``: the :class:`FaultDetectionState` returned by the previous call; ``None`` starts every row.
        Rows where ``episode_start`` ((M,) bools) is True start an episode.
        """
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape (obs_dim,) or (M, obs_dim), got {obs.shape}.")
        single = obs.ndim == 1
        obs2 = obs[None] if single else obs
        rows = obs2.shape[0]
        first = np.zeros(rows, dtype=bool)
        if state is None:
            state, first = self.initial_state(rows), np.ones(rows, dtype=bool)
        elif not isinstance(state, FaultDetectionState) or state.speeds.shape != (rows, self.wheels.n):
            raise ValueError(f"state must be the FaultDetectionState of the previous predict call for {rows} envs; pass None to start.")
        if episode_start is not None:
            flags = np.asarray(episode_start, dtype=bool).reshape(-1)
            if flags.size != rows:
                raise ValueError(f"episode_start must hold one flag per observation row ({rows}), got shape {np.shape(episode_start)}.")
            first = first | flags
        speeds = self.wheels.speeds_from_observation(obs2)
        guid = self.law.observation_scaling.decode(obs2)
        state = self.detect(state, speeds, guid.omega_BR_B + guid.omega_RN_B, first)
        actions = np.zeros((rows, self.wheels.n), dtype=np.float32)
        law_state = state.law_state
        new_law_state: Any = None
        patterns, which = np.unique(~state.isolated, axis=0, return_inverse=True)
        for p, available in enumerate(patterns):
            idx = np.flatnonzero(which.reshape(-1) == p)
            sub_state = None if law_state is None else law_state[idx]
            a, s = self.law_for(available).predict(obs2[idx], state=sub_state, episode_start=first[idx], deterministic=deterministic)
            actions[idx] = a
            if s is not None:
                if new_law_state is None:
                    new_law_state = np.zeros((rows, *np.shape(s)[1:]))
                new_law_state[idx] = s
        assert self.wheels.max_torque is not None
        command = np.clip(actions.astype(np.float64), -1.0, 1.0) * self.wheels.max_torque
        commands = np.concatenate([command[:, None], state.commands[:, :-1]], axis=1)
        out = FaultDetectionState(state.speeds, state.omega_BN_B, commands, state.count, state.isolated, new_law_state)
        return (actions[0] if single else actions), out

    def __repr__(self) -> str:
        return (
            f"WheelFaultDetection({self.law!r}, threshold={self.threshold:g}, persistence={self.persistence}, "
            f"command_delay={self.command_delay})"
        )
