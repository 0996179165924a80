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

The attitude error is the true one: where the env reports ``pointing_error_deg`` (the opNav
envs: the angle between the camera axis and the real planet direction) that is the error, so
the metrics judge the control and not the camera's noise (the guidance's own error, from the
noisy heading, never falls below ``~sqrt(2) heading_noise_deg`` however good the control is).
Elsewhere it is the guidance's attitude error, and where the guidance has no reference it
counts as 180 deg: a lost target is never a small error.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

__all__ = [
    "METRICS",
    "STEADY_STATE_S",
    "SUCCESS_HOLD_S",
    "WHEEL_METRICS",
    "NormalizedPolicy",
    "Rollout",
    "chatter_per_axis",
    "episode_metrics",
    "evaluate",
    "rollout",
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
) -> Rollout:
    """Run one episode per seed, all at once, with the registered time limit; ``progress``: a progress bar with that label (stderr)."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must contain at least one seed.")
    env = gym.make_vec(env_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", **(env_kwargs or {}))
    try:
        core = env.unwrapped.core
        steps = env.unwrapped.max_episode_steps
        if steps is None:
            raise ValueError(f"{env_id} has no time limit; give max_episode_steps in env_kwargs.")
        obs, _ = env.reset(seed=list(seeds))
        max_torque = core.max_torque.copy()
        wheels = getattr(env.unwrapped, "actuator", "torque") == "wheels"
        rec: dict[str, list[NDArray[np.float64]]] = {k: [] for k in ("time", "reward", "att", "rate", "torque", "wheel_u", "wheel_w")}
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
            if wheels:
                rec["wheel_u"].append(info["wheel_torques"])
                rec["wheel_w"].append(info["wheel_speeds"])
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
            wheel_max_torque=np.array(env.unwrapped.wheel_max_torque, dtype=np.float64) if wheels else None,
            wheel_max_speed=np.array(env.unwrapped.wheel_max_speed, dtype=np.float64) if wheels else None,
        )
    finally:
        env.close()


def episode_metrics(ro: Rollout, tolerance_deg: float = 1.0) -> dict[str, NDArray[np.float64]]:
    """Per-seed metrics (arrays of shape (S,)) of a rollout; see the module docstring."""
    T = ro.reward.shape[0]
    tail = slice(T - max(1, T // 10), T)
    err = ro.attitude_error_deg
    above = err >= tolerance_deg  # (T, S)
    # last step at which the error was at or above tolerance; settled after it
    last_above = np.where(above.any(axis=0), T - 1 - np.argmax(above[::-1], axis=0), -1)
    duration = T * ro.control_period
    settling = np.where(last_above == T - 1, duration, (last_above + 1) * ro.control_period)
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
    return {**out, **wheel_saturation(ro)}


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


def chatter_per_axis(ro: Rollout) -> NDArray[np.float64]:
    """Mean ``|u_k - u_(k-1)|`` over the second half of the episode, per axis (per wheel), as a fraction of the limit, (S, 3 or N)."""
    du = ro.torque_changes
    return du[du.shape[0] // 2 :].mean(axis=0)


def summarize(metrics: dict[str, NDArray[np.float64]]) -> dict[str, dict[str, float]]:
    """Mean and standard deviation of each metric over seeds."""
    return {k: {"mean": float(np.mean(v)), "std": float(np.std(v)), "n": int(np.size(v))} for k, v in metrics.items()}


def evaluate(
    policy: Any,
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    tolerance_deg: float = 1.0,
    progress: str | None = None,
) -> tuple[Rollout, dict[str, NDArray[np.float64]]]:
    """:func:`rollout` (``progress``: its progress bar's label) then :func:`episode_metrics`."""
    ro = rollout(policy, env_id, seeds, env_kwargs, progress=progress)
    return ro, episode_metrics(ro, tolerance_deg)
