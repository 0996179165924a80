"""Uncertainty options of the envs: their checked arguments and the per-episode draws (issue 19).

Every option defaults to 0 (off); off, an env computes exactly what it computed before the options existed
(the compiled step tests a flag in the constant vector before it touches any of them). What each models, and its
Basilisk counterpart:

* ``disturbance_torque_randomization`` [N m]: a constant body torque per episode, uniform in the ball of this
  radius (uniform in volume), added to ``disturbance_torque`` (Basilisk ``ExtForceTorque``'s ``extTorquePntB_B``).
* ``attitude_noise_deg`` [deg]: star-tracker noise. Each step the attitude the guidance sees is the true one
  turned by a random rotation whose rotation vector has independent N(0, s^2) components (s this 1-sigma angle per
  axis): ``sigma_B^N = sigma_B^B (+) sigma_BN`` (Basilisk ``simpleNav``'s attitude noise, ``PMatrix``).
* ``gyro_noise_std`` [rad/s] (per step, per axis) and ``gyro_bias_std`` [rad/s] (a bias per episode, per axis,
  N(0, b^2)): the body rate the guidance sees is ``omega_BN_B + bias + noise`` (``simpleNav``'s rate noise; its
  random walk bounds are not modelled, the bias is constant over an episode).
* ``actuator_misalignment_deg`` [deg]: per episode, a random rotation (rotation vector N(0, s^2 I)) of the torque
  axes (torque mode: the body torque applied is ``R`` times the commanded one, one ``R`` for the whole triad) or of
  each wheel's spin axis (wheel mode: wheel ``i``'s true axis is ``R_i g_i``, each wheel mounted on its own, so
  ``R_i``'s component about ``g_i`` does nothing and the tilt of an axis has ``E[tilt^2] = 2 s^2`` for small ``s``);
  the dynamics use the true axes, the controllers the nominal ones (Basilisk's ``gsHat_B`` of each wheel). A
  Gaussian axis can point anywhere, so with wheels ``(1 - inertia_randomization) I_min > sum Js`` is required
  (``envs.wheels``: else ``[I] - sum Js g g^T`` could be indefinite in some episode); no draw is ever redone.
* ``control_delay`` [control periods], 0 to 3: the action is applied ``k`` periods late. The core keeps the last
  ``k`` actions (clipped) in its state, zero at reset, so the first ``k`` steps of an episode apply zero torque
  (wheel mode: zero motor torque) and step ``t`` applies the action of step ``t - k``. ``control_delay_max``, 0 to 3
  and at least ``control_delay``: per episode, ``k`` is uniform in ``{control_delay, ..., control_delay_max}`` (one
  policy for a range of latencies); the buffer then holds the largest, and ``episode_uncertainty["control_delay"]``
  is the episode's.
* ``wheel_failure_probability`` (wheel mode only), in [0, 1]: per episode, with this probability one wheel (uniform
  among them) stops producing torque at a time uniform in ``[0, wheel_failure_window)`` [s] (default 150 control
  periods, the first half of a registered 300-step episode), or in ``[start, end)`` for a pair
  ``wheel_failure_window=(start, end)``, from the first control period that starts at or after it. The reset options
  ``failed_wheel`` and ``failure_time`` replace the draw with a given wheel and time per spacecraft (wheel mode with
  failures on: ``envs.actuators.wheels``; the benchmark's *loaded* level, ``envs.uncertainty_levels``). Its
  availability flag (``core.wheel_available``) turns off; the wheel keeps spinning freely (no motor torque, its
  absolute spin momentum stays). The controllers are not told (Basilisk ``RWArrayConfigMsg``'s availability /
  ``rwMotorTorque``'s ``rwAvailability``). A 4-wheel pyramid still spans 3D with any 3 of its wheels.

Decisions:

* The guidance runs on the navigated state (attitude and rate with the sensor errors above), the simpleNav
  picture; the observation is built from its message. The reward, ``info["attitude_error_deg"]``,
  ``info["rate_error"]`` and ``info["pointing_error_deg"]`` use the true state: the same guidance chain evaluated
  on the true attitude and rate (the same reference, in OrbitAxisSpin initialised at reset from the navigated
  attitude, as a flight reference is: ``envs.orbit_axis_spin_env``; in the OpNav tasks the same camera measurement, whose noise
  ``heading_noise_deg`` is the task's own sensor, as before). With a navigation option on, ``info`` adds
  ``sigma_BN_nav`` and ``omega_BN_B_nav`` (what the guidance saw) and ``true_sigma_BR``, ``true_omega_BR_B``
  (the true errors); ``info["sigma_BR"]`` etc. stay the guidance's (navigated) message, the observation's.
* In the OpNav tasks the camera measures the heading in the body frame, so star-tracker noise enters only
  through the heading hold (``time_out > 0``: the held heading is kept in N with the navigated attitude).
* The reward's control terms price the action the policy sent (clipped), not the delayed one applied;
  ``info["torque_B"]`` is the body torque applied (after delay and misalignment).
* Every per-episode value is a pure function of the spacecraft's noise key (drawn from its seeded generator at
  reset, ``envs.noise``) on a stream of its own, and every per-step one of ``(key, step, stream)``: no extra
  number is taken from the generator, so an env with the options off draws what it drew before, and a vector env
  equals single envs bit for bit.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs import noise
from attitude_gym.guidance.kinematics import prv_to_dcm
from attitude_gym.guidance.validation import as_bounded_scalar

__all__ = ["UNCERTAINTY_LIMITS", "Uncertainty", "randomized_inertias"]

Array = NDArray[np.float64]

#: Accepted ranges: disturbance ball radius [N m], attitude noise and misalignment [deg], gyro noise and bias [rad/s],
#: control delay [control periods], failure probability, failure window [s].
UNCERTAINTY_LIMITS: dict[str, Any] = {
    "disturbance_torque_randomization": 100.0,
    "attitude_noise_deg": 180.0,
    "gyro_noise_std": 1.0,
    "gyro_bias_std": 1.0,
    "actuator_misalignment_deg": 180.0,
    "control_delay": 3,
    "wheel_failure_probability": 1.0,
    "wheel_failure_window": 1e7,
}

# noise streams of the per-episode draws (counter 0), owned by attitude_gym.envs.noise
STREAM_DISTURBANCE, STREAM_BIAS, STREAM_RADIUS = noise.STREAM_EPISODE_DISTURBANCE, noise.STREAM_EPISODE_BIAS, noise.STREAM_EPISODE_RADIUS
STREAM_MISALIGN, STREAM_FAILURE, STREAM_DELAY = noise.STREAM_EPISODE_MISALIGN, noise.STREAM_EPISODE_FAILURE, noise.STREAM_EPISODE_DELAY

#: Default failure window, in control periods: the first half of a registered 300-step episode.
DEFAULT_FAILURE_WINDOW_PERIODS = 150


def randomized_inertias(inertia: Array, spread: float, u: Array) -> Array:
    """``inertia`` [kg m^2] with its principal moments scaled by U(1 - a, 1 + a) (``inertia_randomization`` a), (k, 3, 3).

    ``u`` (k, 3): uniform numbers in [0, 1) (``Generator.uniform``'s arithmetic); the principal axes stay the nominal ones.
    """
    f = (1.0 - spread) + ((1.0 + spread) - (1.0 - spread)) * u
    moments, axes = np.linalg.eigh(inertia)
    J = (axes[None] * (moments * f)[:, None, :]) @ axes.T
    return 0.5 * (J + np.swapaxes(J, 1, 2))


def _control_delay(value: object, name: str = "control_delay") -> int:
    high = UNCERTAINTY_LIMITS["control_delay"]
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be a whole number of control periods from 0 to {high}, got {value!r}.")
    if not 0 <= int(value) <= high:  # a huge integer fails here, never overflows
        raise ValueError(f"{name} must be in [0, {high}] control periods, got {int(value)}.")
    return int(value)


def _failure_window(value: object) -> tuple[float, float]:
    """``(start, end)`` [s] of ``wheel_failure_window``: a window ``w`` in (0, 1e7] is ``(0, w)``; a pair has 0 <= start < end <= 1e7."""
    high = UNCERTAINTY_LIMITS["wheel_failure_window"]
    if isinstance(value, tuple | list):
        if len(value) != 2:
            raise ValueError(f"wheel_failure_window must be a window [s] or a pair (start, end) [s], got {value!r}.")
        start = as_bounded_scalar(value[0], "wheel_failure_window's start", 0.0, high, "s")
        end = as_bounded_scalar(value[1], "wheel_failure_window's end", 0.0, high, "s", open_low=True)
        if not start < end:
            raise ValueError(f"wheel_failure_window=(start, end) needs start < end, got {tuple(value)!r} (the time is U(start, end)).")
        return start, end
    return 0.0, as_bounded_scalar(value, "wheel_failure_window", 0.0, high, "s", open_low=True)


class Uncertainty:
    """The checked uncertainty options of one core (see the module docstring); all 0 is the nominal env.

    Args:
        disturbance_torque_randomization: radius [N m] of the ball of the per-episode constant torque, in [0, 100].
        attitude_noise_deg: star-tracker noise, 1-sigma per axis [deg], in [0, 180].
        gyro_noise_std: gyro noise per step, 1-sigma per axis [rad/s], in [0, 1].
        gyro_bias_std: gyro bias per episode, 1-sigma per axis [rad/s], in [0, 1].
        actuator_misalignment_deg: 1-sigma per axis of the torque-axis / wheel-axis rotation [deg], in [0, 180].
        control_delay: whole control periods, 0 to 3 (with ``control_delay_max``: the smallest of the episode's delays).
        control_delay_max: None (the delay is ``control_delay``) or the largest delay of the per-episode draw,
            ``control_delay`` to 3.
        wheel_failure_probability: per-episode probability of one wheel failure, in [0, 1]; wheel mode only.
        wheel_failure_window: the failure time is U(0, window) [s], window in (0, 1e7], or U(start, end) for a pair with
            0 <= start < end <= 1e7; ``None``: 150 control periods.
        wheels: whether the actuator is reaction wheels.
        control_period: the env step [s] (for the default window).
    """

    def __init__(
        self,
        *,
        disturbance_torque_randomization: float,
        attitude_noise_deg: float,
        gyro_noise_std: float,
        gyro_bias_std: float,
        actuator_misalignment_deg: float,
        control_delay: int,
        wheel_failure_probability: float,
        control_delay_max: int | None = None,
        wheel_failure_window: float | tuple[float, float] | None,
        wheels: bool,
        control_period: float,
    ) -> None:
        lim = UNCERTAINTY_LIMITS
        self.disturbance_radius = as_bounded_scalar(
            disturbance_torque_randomization, "disturbance_torque_randomization", 0.0, lim["disturbance_torque_randomization"], "N m"
        )
        self.attitude_noise = np.deg2rad(as_bounded_scalar(attitude_noise_deg, "attitude_noise_deg", 0.0, lim["attitude_noise_deg"], "deg"))
        self.gyro_noise = as_bounded_scalar(gyro_noise_std, "gyro_noise_std", 0.0, lim["gyro_noise_std"], "rad/s")
        self.gyro_bias = as_bounded_scalar(gyro_bias_std, "gyro_bias_std", 0.0, lim["gyro_bias_std"], "rad/s")
        self.misalignment = np.deg2rad(
            as_bounded_scalar(actuator_misalignment_deg, "actuator_misalignment_deg", 0.0, lim["actuator_misalignment_deg"], "deg")
        )
        #: the smallest and largest control delay [control periods]; ``delay`` is the buffer's (every episode's if equal)
        self.delay_min = _control_delay(control_delay)
        self.delay = self.delay_min if control_delay_max is None else _control_delay(control_delay_max, "control_delay_max")
        if self.delay < self.delay_min:
            raise ValueError(
                f"control_delay_max must be at least control_delay ({self.delay_min}), got {self.delay}; "
                "raise it or drop it for a fixed delay."
            )
        self.failure_probability = as_bounded_scalar(
            wheel_failure_probability, "wheel_failure_probability", 0.0, lim["wheel_failure_probability"]
        )
        if not wheels and self.failure_probability > 0.0:
            raise ValueError(
                "wheel_failure_probability applies to actuator='wheels' only (a torque-mode spacecraft has no wheels to fail); "
                "drop it or pass actuator='wheels'."
            )
        #: the failure time is U(failure_start, failure_window) [s]
        self.failure_start = 0.0
        if wheel_failure_window is None:
            self.failure_window = DEFAULT_FAILURE_WINDOW_PERIODS * control_period
        else:
            if not wheels:
                raise ValueError("wheel_failure_window applies to actuator='wheels' only; drop it or pass actuator='wheels'.")
            self.failure_start, self.failure_window = _failure_window(wheel_failure_window)

    @property
    def navigation(self) -> bool:
        """Whether the guidance sees a navigated state that differs from the true one."""
        return self.attitude_noise > 0.0 or self.gyro_noise > 0.0 or self.gyro_bias > 0.0

    @property
    def random_delay(self) -> bool:
        """Whether each episode draws its control delay (``control_delay_max`` above ``control_delay``)."""
        return self.delay > self.delay_min

    @property
    def failures(self) -> bool:
        """Whether a wheel may fail."""
        return self.failure_probability > 0.0

    def draw_episode(self, keys: NDArray[np.uint64], n_wheels: int) -> dict[str, Array]:
        """The per-episode values of spacecraft with noise keys ``keys`` (M,): only those of the options that are on.

        ``"disturbance"`` (M, 3) [N m]; ``"bias"`` (M, 3) [rad/s]; ``"misalignment"`` (M, 3, 3) in torque mode or
        (M, n_wheels, 3, 3) with wheels; ``"failed_wheel"`` (M,) (-1: none) and ``"failure_time"`` (M,) [s];
        ``"control_delay"`` (M,) [control periods] with a random delay.
        """
        m = len(keys)
        counters = np.zeros(m, dtype=np.int64)
        out: dict[str, Array] = {}
        if self.disturbance_radius > 0.0:
            z = noise.standard_normal(keys, counters, STREAM_DISTURBANCE, 3)
            u = noise.uniform(keys, counters, STREAM_RADIUS, 1)[:, 0]
            out["disturbance"] = z / np.linalg.norm(z, axis=1, keepdims=True) * (self.disturbance_radius * np.cbrt(u))[:, None]
        if self.gyro_bias > 0.0:
            out["bias"] = self.gyro_bias * noise.standard_normal(keys, counters, STREAM_BIAS, 3)
        if self.misalignment > 0.0:
            k = 1 if n_wheels == 0 else n_wheels
            theta = self.misalignment * noise.standard_normal(keys, counters, STREAM_MISALIGN, 3 * k).reshape(m, k, 3)
            R = np.swapaxes(prv_to_dcm(theta.reshape(-1, 3)), -1, -2).reshape(m, k, 3, 3)  # active exp([theta x]): [BN]^T
            out["misalignment"] = R[:, 0] if n_wheels == 0 else R
        if self.failures:
            u = noise.uniform(keys, counters, STREAM_FAILURE, 3)
            fails = u[:, 0] < self.failure_probability
            wheel = np.minimum((u[:, 1] * n_wheels).astype(np.int64), n_wheels - 1)
            out["failed_wheel"] = np.where(fails, wheel, -1).astype(np.float64)
            out["failure_time"] = (  # a scalar window (start 0) gives u * window exactly, as before the pair existed
                u[:, 2] * self.failure_window
                if self.failure_start == 0.0
                else self.failure_start + u[:, 2] * (self.failure_window - self.failure_start)
            )
        if self.random_delay:
            u = noise.uniform(keys, counters, STREAM_DELAY, 1)[:, 0]
            n_delays = self.delay - self.delay_min + 1
            out["control_delay"] = (self.delay_min + np.minimum((u * n_delays).astype(np.int64), n_delays - 1)).astype(np.float64)
        return out
