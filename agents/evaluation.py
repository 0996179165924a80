"""Evaluation of any policy (trained agent or PD baseline) on held-out seeds, with the same code for both.

A policy is any object with SB3's ``predict(observation, state=None,
episode_start=None, deterministic=True) -> (actions, state)`` that accepts a batch
of observations. :func:`rollout` runs one full episode per seed at once on the
native vector env (sub-env i reset with ``seeds[i]``, exactly like a single env
reset with that seed) and records the per-step diagnostics. It threads the policy's
state through the calls as SB3's ``evaluate_policy`` does: the state a call returns goes
into the next call, with ``episode_start`` True on each env's first step (so a controller
with memory, such as ``agents.MRPSteering``'s rate-error integral or sb3-contrib's
``RecurrentPPO``, is scored like a stateless one); :func:`episode_metrics`
reduces them to the metrics reported by ``train.py``:

* ``return``: sum of rewards.
* ``final_attitude_error_deg``: mean attitude error over the last 10 % of the episode [deg].
* ``settling_time_s``: time after which the error stays below ``tolerance_deg`` to the
  end [s]; an episode that never settles counts as the episode duration.
* ``final_rate_error``: mean ``|omega_BR_B|`` over the last 10 % [rad/s].
* ``control_effort``: ``sum |torque_B| * control_period`` [N m s]; with reaction wheels the motor
  torques' ``sum_k sum_i |u_i| * control_period`` [N m s] (below).
* ``success``: the attitude error stays below ``tolerance_deg`` over the last ``SUCCESS_HOLD_S``
  (30 s) of the episode (with a reference throughout: a lost target counts as 180 deg).
* ``steady_state_rms_error_deg``: RMS attitude error over the last ``STEADY_STATE_S`` (100 s)
  of the episode [deg] (the whole episode if it is shorter).
* ``chatter``: torque chatter, the mean per-step torque change ``|u_k - u_(k-1)|`` over the
  second half of the episode, per axis, as a fraction of that axis' torque limit; the metric
  is the largest of the three axes (``chatter_per_axis`` keeps all three, (S, 3)). A smooth
  controller at steady state scores ~0; a bang-bang limit cycle between the limits scores up to 2.

Reaction wheels (an env with ``actuator="wheels"``; decisions). The action is each wheel's motor
torque, so the effort and the chatter are those of the motor torques ``u_i`` the wheels applied
(``info["wheel_torques"]``, after the torque clip and the speed limit), not of the body torque:

* ``control_effort`` = ``sum over steps of sum_i |u_i| * control_period`` [N m s], the L1 norm over
  wheels (each motor draws its own current; a body-torque norm would hide wheels fighting in the
  null space of the pyramid);
* ``chatter`` is per wheel, ``|u_k - u_(k-1)|`` over the second half as a fraction of that wheel's
  ``wheel_max_torque``, and the metric is the worst wheel (``chatter_per_axis`` is then (S, n_wheels)).

Wheel rollouts also give two diagnostics besides :data:`METRICS`: ``wheel_speed_saturation``, the
fraction of steps with at least one wheel at its speed limit (``|Omega_i| >= (1 - 1e-3) wheel_max_speed``:
the wheel then produces no torque that would spin it further, so momentum is saturated), and
``wheel_torque_saturation``, the fraction of steps with at least one motor at its torque limit
(``|u_i| >= (1 - 1e-3) wheel_max_torque``).

GNC acceptance metrics (:data:`GNC_METRICS`, per seed beside :data:`METRICS`; wheel ones in
:data:`WHEEL_GNC_METRICS`). With ``e(t)`` the attitude error [deg] above (the true one), ``theta(t) =
4 atan(|sigma_BR|) sigma_BR / |sigma_BR|`` the true error's principal rotation vector [rad] and ``T_2`` the
second half of the episode:

* ``settling_time_band_s``: the time after which ``e`` stays within ``SETTLING_BAND_FRACTION`` (2 %) of
  its first recorded value ``e(dt)`` [s] (the classical 2 % settling time; never settled: the duration).
* ``overshoot_deg``: ``max(0, max_t -theta(t) . theta_hat(t_90))`` [deg] over the steps from ``t_90`` on with
  ``|theta| < 90 deg``, ``t_90`` the first step with ``|theta| < 90 deg``: how far the attitude passes through
  the target along the axis it approached it on (a second-order loop of damping ratio ``zeta`` overshoots by
  ``exp(-pi zeta / sqrt(1 - zeta^2))`` of the initial angle). Near 180 deg the MRP's shadow set flips the error
  vector, which is no overshoot, hence the 90 deg.
* ``peak_rate_deg_s``: ``max_t |omega_BN_B|`` [deg/s], the true body rate.
* ``chatter_episode``: ``chatter`` over the whole episode: the mean ``|u_k - u_(k-1)|`` over the steps
  ``k >= 2`` (the first command's step from rest is not chatter), worst axis or wheel.
* ``ape_deg``: the absolute pointing error in the sense of ECSS-E-ST-60-10C (the difference between the
  target and the actual attitude at an instant), ``max over T_2 of e(t)`` [deg]: the worst instant of the
  settled phase (across seeds, :func:`summarize`'s ``p99`` and ``worst`` give the ensemble statistics).
* ``rpe_deg``: the relative pointing error in the ECSS sense (the error at an instant against the error's
  mean over a window ``Delta t`` containing it), ``Delta t = RPE_WINDOW_S`` (10 s): ``T_2`` is tiled from
  its first step into consecutive windows of ``Delta t`` (a partial last window dropped) and
  ``rpe = max over windows W, t in W of |theta(t) - mean_W theta|`` [deg], the vector error, so a slow
  drift or offset is APE, not RPE; jitter and limit cycles within 10 s are RPE.

Wheel rollouts add:

* ``wheel_speed_margin``: ``min over steps and wheels of 1 - |Omega_i| / Omega_max,i`` (0: a wheel at its
  limit; negative: past it, as the limiter allows by one step).
* ``wheel_speed_excess``: with ``x_i = |Omega_i| / Omega_max,i`` and ``x*`` the L-infinity distribution of the
  same wheel momentum ``sum_i Js_i Omega_i g_i`` (:func:`agents.control.allocation.momentum_distribution`, on
  the nominal axes, over every wheel), ``max_i x_i - max_i x*_i`` (>= 0, a fraction of the limit), the mean
  over the steps with a wheel above half its limit (0 if none: no margin is at stake below it);
  ``wheel_speed_excess_steps``: the fraction of those steps in which it exceeds ``WHEEL_EXCESS_TOLERANCE``
  (1 % of the limit): the null-space momentum a law leaves unused.
* ``peak_motor_power_w``: ``max over steps of sum_i |u_i Omega_i|`` [W], the motors' mechanical power with
  the step's mean torque ``u`` and the speed at the step's end (no regeneration credited).

Wheel rollouts with failures on (``wheel_failure_probability > 0``) add :data:`FAILURE_METRICS`:

* ``required_speed_fraction``: ``x*`` of the momentum-feasibility bound (``agents.wheel_failure``: the least largest
  normalised speed of the healthy wheels that holds the momentum of the final reference state; no failure: every
  wheel), and ``momentum_feasible``: 1.0 where the bound allows success (the momentum held over the success hold,
  less the tolerance's credit, within the speed limiter's overshoot of the healthy wheels' limits). An episode the
  bound calls infeasible cannot succeed, so success among feasible episodes (:func:`success_given_feasible`) is what
  a law can be asked for.
* ``stranded_speed_fraction``: ``|Omega_f| / Omega_max,f`` of the dead wheel when it failed (at the start of the
  first control period it was dead in); 0 without a failure.

The attitude error is the true one: where the env reports ``pointing_error_deg`` (the opNav
envs: the angle between the camera axis and the real planet direction) that is the error, so
the metrics judge the control and not the camera's noise (the guidance's own error, from the
noisy heading, never falls below ``~sqrt(2) heading_noise_deg`` however good the control is).
Elsewhere it is the guidance's attitude error, and where the guidance has no reference it
counts as 180 deg: a lost target is never a small error.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from attitude_gym.agents.wheel_failure import FinalState, momentum_feasible, required_speed_fraction

__all__ = [
    "FAILURE_METRICS",
    "GNC_METRICS",
    "HIGHER_IS_BETTER",
    "METRICS",
    "RPE_WINDOW_S",
    "SETTLING_BAND_FRACTION",
    "STEADY_STATE_S",
    "SUCCESS_HOLD_S",
    "WHEEL_GNC_METRICS",
    "WHEEL_METRICS",
    "NormalizedPolicy",
    "Rollout",
    "chatter_per_axis",
    "episode_metrics",
    "evaluate",
    "failure_metrics",
    "gnc_metrics",
    "relative_pointing_error",
    "rollout",
    "success_given_feasible",
    "summarize",
    "wheel_saturation",
]

METRICS = (
    "return",
    "final_attitude_error_deg",
    "steady_state_rms_error_deg",
    "settling_time_s",
    "final_rate_error",
    "control_effort",
    "chatter",
    "success",
)
#: the extra per-seed diagnostics of a wheel rollout (fractions of steps; module docstring)
WHEEL_METRICS = ("wheel_speed_saturation", "wheel_torque_saturation")
#: a wheel within this fraction of its limit counts as at the limit
WHEEL_LIMIT_MARGIN = 1e-3
#: length of the steady-state window of ``steady_state_rms_error_deg`` [s]
STEADY_STATE_S = 100.0
SUCCESS_HOLD_S = 30.0  # [s] success: the error stays below tolerance over the last 30 s
#: the GNC acceptance metrics of every rollout (module docstring), per seed beside :data:`METRICS`
GNC_METRICS = ("settling_time_band_s", "overshoot_deg", "peak_rate_deg_s", "chatter_episode", "ape_deg", "rpe_deg")
#: the GNC acceptance metrics of a wheel rollout
WHEEL_GNC_METRICS = ("wheel_speed_margin", "wheel_speed_excess", "wheel_speed_excess_steps", "peak_motor_power_w")
#: the band of ``settling_time_band_s``, a fraction of the episode's first recorded error
SETTLING_BAND_FRACTION = 0.02
#: the window of the relative pointing error ``rpe_deg`` [s]
RPE_WINDOW_S = 10.0
#: an excess over the L-infinity distribution above this fraction of the speed limit counts in ``wheel_speed_excess_steps``
WHEEL_EXCESS_TOLERANCE = 0.01
#: the per-seed metrics of a wheel rollout with failures on (module docstring)
FAILURE_METRICS = ("momentum_feasible", "required_speed_fraction", "stranded_speed_fraction")
#: the metrics for which a larger value is better (the worst case of :func:`summarize` is then the smallest)
HIGHER_IS_BETTER = frozenset({"return", "success", "wheel_speed_margin", "momentum_feasible"})


@dataclass(frozen=True)
class Rollout:
    """Per-step records of one episode per seed: arrays of shape (T, S) or (T, S, 3)."""

    seeds: tuple[int, ...]
    time: NDArray[np.float64]  # (T,) [s], time at the end of each step
    reward: NDArray[np.float64]
    attitude_error_deg: NDArray[np.float64]
    rate_error: NDArray[np.float64]  # [rad/s]
    torque_B: NDArray[np.float64]  # [N m]
    control_period: float  # [s]
    max_torque: NDArray[np.float64]  # (S, 3) [N m], each spacecraft's per-axis torque limit
    wheel_torques: NDArray[np.float64] | None = None  # (T, S, n_wheels) [N m], motor torques applied; None: torque mode
    wheel_speeds: NDArray[np.float64] | None = None  # (T, S, n_wheels) [rad/s], relative to the body
    wheel_max_torque: NDArray[np.float64] | None = None  # (n_wheels,) [N m]
    wheel_max_speed: NDArray[np.float64] | None = None  # (n_wheels,) [rad/s]
    sigma_BR: NDArray[np.float64] | None = None  # (T, S, 3), the TRUE attitude error MRP after each step
    omega_BN_B: NDArray[np.float64] | None = None  # (T, S, 3) [rad/s], the TRUE body rate after each step
    wheel_axes: NDArray[np.float64] | None = None  # (n_wheels, 3), the nominal spin axes
    wheel_inertia: NDArray[np.float64] | None = None  # (n_wheels,) [kg m^2], the spin inertias Js
    final_state: FinalState | None = None  # the TRUE state at each episode's end (agents.wheel_failure); None: failures off

    @property
    def actuator_torques(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """What the controller commands and its limit: body torque and ``max_torque``, or the wheels' motor torques and limits."""
        if self.wheel_torques is not None and self.wheel_max_torque is not None:
            return self.wheel_torques, self.wheel_max_torque
        return self.torque_B, self.max_torque

    @property
    def torque_changes(self) -> NDArray[np.float64]:
        """``|u_k - u_(k-1)|`` per axis (per wheel) as a fraction of the limit, (T, S, 3 or n_wheels); the first step counts from zero."""
        u, limit = self.actuator_torques
        du = np.abs(np.diff(u, axis=0, prepend=np.zeros_like(u[:1])))
        return du / limit


class NormalizedPolicy:
    """A trained SB3 model behind the observation normalisation it was trained with (``VecNormalize`` statistics)."""

    def __init__(self, model: Any, obs_rms: Any | None = None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        self.model, self.obs_rms, self.clip_obs, self.epsilon = model, obs_rms, clip_obs, epsilon

    def predict(
        self, observation: NDArray[Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[Any], Any]:
        """Normalise the observation as in training, then ask the model."""
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs)
        return self.model.predict(obs.astype(np.float32), state=state, episode_start=episode_start, deterministic=deterministic)


def rollout(
    policy: Any,
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    deterministic: bool = True,
    progress: str | None = None,
    reset_options: dict[str, Any] | None = None,
) -> Rollout:
    """Run one episode per seed, all at once, with the registered time limit; ``progress``: a progress bar with that label (stderr).

    ``reset_options``: the vector env's reset options, arrays over the seeds (e.g. the loaded level's ``failed_wheel``
    and ``failure_time``, ``agents.wheel_failure.loaded_failures``).
    """
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must contain at least one seed.")
    env = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    base: Any = env.unwrapped  # the native vector env: its core and the nominal-spacecraft contract (envs.base)
    try:
        core = base.core
        steps = base.max_episode_steps
        if steps is None:
            raise ValueError(f"{env_id} has no time limit; give max_episode_steps in env_kwargs.")
        obs, _ = env.reset(seed=list(seeds), options=reset_options)  # type: ignore[arg-type]  # a vector env takes one seed per sub-env
        max_torque = core.max_torque.copy()
        wheels = getattr(base, "actuator", "torque") == "wheels"
        final = FinalState(core) if wheels and core.uncertainty.failures else None
        ended = np.zeros(len(seeds), dtype=bool)
        keys = ("time", "reward", "att", "rate", "torque", "wheel_u", "wheel_w", "sigma", "omega", "sigma_BN", "omega_RN_B")
        rec: dict[str, list[NDArray[np.float64]]] = {k: [] for k in keys}
        state, episode_start = None, np.ones(len(seeds), dtype=bool)
        next_step = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP) is AutoresetMode.NEXT_STEP
        done = np.zeros(len(seeds), dtype=bool)
        ticks: Any = range(steps)
        if progress is not None:
            from tqdm import tqdm

            ticks = tqdm(ticks, desc=progress, unit="step", leave=False)
        for _ in ticks:
            action, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(action)
            # SAME_STEP autoreset: obs already starts the next episode; NEXT_STEP: the step after the reset step
            # (whose action the env ignores) is the new episode's first, as in agents.control.residual's wrapper
            episode_start, done = (done if next_step else np.logical_or(terminated, truncated)), np.logical_or(terminated, truncated)
            rec["time"].append(info["time"][0:1])
            rec["reward"].append(reward)
            # the true pointing error where the env has one (OpNav: against the real planet, not the noisy measurement)
            error = info.get("pointing_error_deg", info["attitude_error_deg"])
            rec["att"].append(np.where(info["reference_valid"], error, 180.0))
            rec["rate"].append(info["rate_error"])
            rec["torque"].append(info["torque_B"])
            rec["sigma"].append(info.get("true_sigma_BR", info["sigma_BR"]))  # the true error (navigation options: not the seen one)
            rec["omega"].append(info["omega_BN_B"])
            if wheels:
                rec["wheel_u"].append(info["wheel_torques"])
                rec["wheel_w"].append(info["wheel_speeds"])
            if final is not None:
                rec["sigma_BN"].append(info["sigma_BN"])
                rec["omega_RN_B"].append(info["omega_RN_B"])
            if final is not None and (now := done & ~ended).any():  # the episode's last state, before the next step resets it
                final.record(core, info, now)
                ended |= now
        if final is not None:
            final.set_path(np.concatenate(rec["time"]), np.array(rec["sigma_BN"]), np.array(rec["sigma"]), np.array(rec["omega_RN_B"]))
        return Rollout(
            seeds=seeds,
            time=np.concatenate(rec["time"]),
            reward=np.array(rec["reward"]),
            attitude_error_deg=np.array(rec["att"]),
            rate_error=np.array(rec["rate"]),
            torque_B=np.array(rec["torque"]),
            control_period=core.control_period,
            max_torque=max_torque,
            wheel_torques=np.array(rec["wheel_u"]) if wheels else None,
            wheel_speeds=np.array(rec["wheel_w"]) if wheels else None,
            wheel_max_torque=np.array(base.wheel_max_torque, dtype=np.float64) if wheels else None,
            wheel_max_speed=np.array(base.wheel_max_speed, dtype=np.float64) if wheels else None,
            sigma_BR=np.array(rec["sigma"]),
            omega_BN_B=np.array(rec["omega"]),
            wheel_axes=np.array(base.wheel_axes, dtype=np.float64) if wheels else None,
            wheel_inertia=np.array(base.wheel_inertia, dtype=np.float64) if wheels else None,
            final_state=final,
        )
    finally:
        env.close()


def episode_metrics(ro: Rollout, tolerance_deg: float = 1.0) -> dict[str, NDArray[np.float64]]:
    """Per-seed metrics (arrays of shape (S,)) of a rollout; see the module docstring."""
    T = ro.reward.shape[0]
    tail = slice(T - max(1, T // 10), T)
    err = ro.attitude_error_deg
    settling = _settling_time(err, tolerance_deg, ro.control_period)
    final_err = err[tail].mean(axis=0)
    steady = slice(max(0, T - max(1, round(STEADY_STATE_S / ro.control_period))), T)
    hold = slice(max(0, T - max(1, round(SUCCESS_HOLD_S / ro.control_period))), T)
    if ro.wheel_torques is not None:  # the motor torques, L1 over wheels (module docstring)
        effort = np.abs(ro.wheel_torques).sum(axis=2).sum(axis=0) * ro.control_period
    else:
        effort = np.linalg.norm(ro.torque_B, axis=2).sum(axis=0) * ro.control_period
    out = {
        "return": ro.reward.sum(axis=0),
        "final_attitude_error_deg": final_err,
        "steady_state_rms_error_deg": np.sqrt(np.mean(err[steady] ** 2, axis=0)),
        "settling_time_s": settling,
        "final_rate_error": ro.rate_error[tail].mean(axis=0),
        "control_effort": effort,
        "chatter": chatter_per_axis(ro).max(axis=1),
        "success": (err[hold] < tolerance_deg).all(axis=0).astype(np.float64),
    }
    return {**out, **wheel_saturation(ro), **gnc_metrics(ro), **failure_metrics(ro, tolerance_deg)}


def failure_metrics(ro: Rollout, tolerance_deg: float = 1.0) -> dict[str, NDArray[np.float64]]:
    """Per seed (S,) each, :data:`FAILURE_METRICS` (module docstring) for success within ``tolerance_deg``; ``{}`` without failures."""
    s = ro.final_state
    if s is None or ro.wheel_speeds is None or ro.wheel_max_speed is None:
        return {}
    f, t = s.failed_wheel.astype(np.int64), s.failure_time
    x = required_speed_fraction(s)
    feasible = momentum_feasible(s, tolerance_deg, SUCCESS_HOLD_S)
    T, S = ro.wheel_speeds.shape[:2]
    # the first control period that starts at or after the failure time; the speed at its start (the record before it)
    first = np.clip(np.ceil(t / ro.control_period - 1e-9).astype(np.int64), 0, T)
    speed = ro.wheel_speeds[np.clip(first - 1, 0, T - 1), np.arange(S), np.maximum(f, 0)]
    stranded = np.where((f >= 0) & (first < T), np.abs(speed) / ro.wheel_max_speed[np.maximum(f, 0)], 0.0)
    return {"momentum_feasible": feasible.astype(np.float64), "required_speed_fraction": x, "stranded_speed_fraction": stranded}


def success_given_feasible(metrics: dict[str, NDArray[np.float64]]) -> float:
    """The success rate among the seeds the momentum-feasibility bound calls feasible (NaN if none is, or no bound)."""
    feasible = metrics.get("momentum_feasible")
    if feasible is None or not feasible.any():
        return float("nan")
    return float(metrics["success"][feasible > 0.0].mean())


def wheel_saturation(ro: Rollout) -> dict[str, NDArray[np.float64]]:
    """Per seed, the fraction of steps with a wheel at its speed limit and with a motor at its torque limit, (S,) each; {} if no wheels."""
    if ro.wheel_speeds is None or ro.wheel_torques is None or ro.wheel_max_speed is None or ro.wheel_max_torque is None:
        return {}
    at_speed = np.abs(ro.wheel_speeds) >= (1.0 - WHEEL_LIMIT_MARGIN) * ro.wheel_max_speed
    at_torque = np.abs(ro.wheel_torques) >= (1.0 - WHEEL_LIMIT_MARGIN) * ro.wheel_max_torque
    return {
        "wheel_speed_saturation": at_speed.any(axis=2).mean(axis=0).astype(np.float64),
        "wheel_torque_saturation": at_torque.any(axis=2).mean(axis=0).astype(np.float64),
    }


def _error_vector(sigma_BR: NDArray[np.float64]) -> NDArray[np.float64]:
    """The principal rotation vector ``Phi e_hat`` [rad] of MRPs ``sigma_BR`` (..., 3)."""
    norm = np.linalg.norm(sigma_BR, axis=-1, keepdims=True)
    scale = np.divide(4.0 * np.arctan(norm), norm, out=np.full_like(norm, 4.0), where=norm > 0.0)
    out: NDArray[np.float64] = scale * sigma_BR
    return out


def _settling_time(err: NDArray[np.float64], band: float | NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """Per seed, the time [s] after which ``err`` (T, S) stays below ``band`` (scalar or (S,)); the duration if it never does."""
    T = err.shape[0]
    outside = err >= band
    last = np.where(outside.any(axis=0), T - 1 - np.argmax(outside[::-1], axis=0), -1)
    out: NDArray[np.float64] = np.where(last == T - 1, T * dt, (last + 1) * dt)
    return out


def relative_pointing_error(theta: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """``max over windows W, t in W of |theta(t) - mean_W theta|`` per seed, (S,), in theta's unit.

    ``theta`` is (T, S, 3), tiled from its first step into windows of ``window`` steps (a partial last one dropped).
    """
    n = theta.shape[0] // window
    if n == 0:
        return np.zeros(theta.shape[1])
    blocks = theta[: n * window].reshape(n, window, *theta.shape[1:])  # (n, w, S, 3)
    out: NDArray[np.float64] = np.linalg.norm(blocks - blocks.mean(axis=1, keepdims=True), axis=-1).max(axis=(0, 1))
    return out


def gnc_metrics(ro: Rollout) -> dict[str, NDArray[np.float64]]:
    """Per seed (S,) each, the GNC acceptance metrics of the module docstring.

    :data:`GNC_METRICS`, with wheels also :data:`WHEEL_GNC_METRICS`; ``{}`` for a rollout without the true
    error and rate (one built by hand without them).
    """
    if ro.sigma_BR is None or ro.omega_BN_B is None:
        return {}
    T, dt, err = ro.reward.shape[0], ro.control_period, ro.attitude_error_deg
    theta = _error_vector(ro.sigma_BR)
    half = slice(T // 2, T)
    near = np.linalg.norm(theta, axis=-1) < 0.5 * np.pi  # (T, S): away from the shadow-set switch
    t_90 = np.argmax(near, axis=0)  # (S,), 0 where never near (then no step counts)
    approach = theta[t_90, np.arange(theta.shape[1])]
    e0 = approach / np.maximum(np.linalg.norm(approach, axis=-1, keepdims=True), 1e-300)
    near &= np.arange(T)[:, None] >= t_90
    du = ro.torque_changes
    out = {
        "settling_time_band_s": _settling_time(err, SETTLING_BAND_FRACTION * err[0], dt),
        "overshoot_deg": np.degrees(np.maximum(0.0, -np.where(near, np.einsum("tsi,si->ts", theta, e0), 0.0).min(axis=0))),
        "peak_rate_deg_s": np.degrees(np.linalg.norm(ro.omega_BN_B, axis=-1).max(axis=0)),
        "chatter_episode": (du[1:].mean(axis=0) if T > 1 else np.zeros_like(du[0])).max(axis=1),
        "ape_deg": err[half].max(axis=0),
        "rpe_deg": np.degrees(relative_pointing_error(theta[half], max(1, round(RPE_WINDOW_S / dt)))),
    }
    return {**out, **_wheel_gnc_metrics(ro)}


def _wheel_gnc_metrics(ro: Rollout) -> dict[str, NDArray[np.float64]]:
    w, u, w_max, axes, js = ro.wheel_speeds, ro.wheel_torques, ro.wheel_max_speed, ro.wheel_axes, ro.wheel_inertia
    if w is None or u is None or w_max is None or axes is None or js is None:
        return {}
    from attitude_gym.agents.control.allocation import momentum_distribution

    x = np.abs(w) / w_max  # (T, S, N)
    best = momentum_distribution(axes, js, (w * js) @ axes, w_max)  # the same momentum, L-infinity
    excess = np.maximum(0.0, x.max(axis=2) - (np.abs(best) / w_max).max(axis=2))  # (T, S); >= 0 up to round-off
    loaded = x.max(axis=2) > 0.5
    count = loaded.sum(axis=0)
    per_step = np.where(loaded, excess, 0.0).sum(axis=0)
    over = (loaded & (excess > WHEEL_EXCESS_TOLERANCE)).sum(axis=0)
    return {
        "wheel_speed_margin": (1.0 - x).min(axis=(0, 2)),
        "wheel_speed_excess": np.divide(per_step, count, out=np.zeros(count.shape), where=count > 0),
        "wheel_speed_excess_steps": np.divide(over, count, out=np.zeros(count.shape), where=count > 0),
        "peak_motor_power_w": np.abs(u * w).sum(axis=2).max(axis=0),
    }


def chatter_per_axis(ro: Rollout) -> NDArray[np.float64]:
    """Mean ``|u_k - u_(k-1)|`` over the second half of the episode, per axis (per wheel), as a fraction of the limit, (S, 3 or N)."""
    du = ro.torque_changes
    return du[du.shape[0] // 2 :].mean(axis=0)


def summarize(metrics: dict[str, NDArray[np.float64]]) -> dict[str, dict[str, float]]:
    """Per metric over seeds: mean, standard deviation, n, and the tail: ``p99`` and ``worst``.

    ``p99`` is the 99th percentile of the bad side (numpy's linear interpolation): the 99th percentile of a
    metric where lower is better, the 1st where higher is (:data:`HIGHER_IS_BETTER`); ``worst`` is the
    largest or the smallest value. With fewer than 100 seeds ``p99`` interpolates towards the worst seed.
    """
    out = {}
    for k, v in metrics.items():
        high = k in HIGHER_IS_BETTER
        tail = float(np.percentile(v, 1.0 if high else 99.0))
        worst = float(np.min(v) if high else np.max(v))
        out[k] = {"mean": float(np.mean(v)), "std": float(np.std(v)), "n": int(np.size(v)), "p99": tail, "worst": worst}
    return out


def evaluate(
    policy: Any,
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    tolerance_deg: float = 1.0,
    progress: str | None = None,
    rollout_fn: Callable[..., Rollout] | None = None,
    reset_options: dict[str, Any] | None = None,
) -> tuple[Rollout, dict[str, NDArray[np.float64]]]:
    """:func:`rollout` (``progress``: its progress bar's label; ``reset_options``: its reset options) then :func:`episode_metrics`.

    ``rollout_fn``: another function with :func:`rollout`'s signature (``attitude_gym.basilisk.evaluation``'s
    flight in Basilisk); default :func:`rollout`.
    """
    ro = (rollout_fn or rollout)(policy, env_id, seeds, env_kwargs, progress=progress, reset_options=reset_options)
    return ro, episode_metrics(ro, tolerance_deg)
