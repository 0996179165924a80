"""``agents.evaluation``'s rollout flown in Basilisk: :func:`basilisk_rollout`, and :class:`PairedRollouts`.

:func:`basilisk_rollout` has :func:`attitude_gym.agents.evaluation.rollout`'s signature and returns its
:class:`~attitude_gym.agents.evaluation.Rollout`, with every episode (one per seed, the registered time limit or
``max_episode_steps``) flown in Basilisk (:func:`attitude_gym.basilisk.fly`) instead of the env. Passed as
``rollout_fn`` to ``agents.runs.report.evaluate_run`` it makes the ``--eval-only`` report (metrics, verdicts,
plots) of Basilisk's flights: ``python -m attitude_gym.basilisk fly`` (:mod:`attitude_gym.basilisk.__main__`).

The nominal values a rollout records (the wheels' limits, axes and inertias, the control period, the episode
length) are read from the env exactly as ``rollout`` reads them (a vector env of the same id and kwargs). An
episode the env would end early (a rate beyond the RK4's accurate range) is not mirrored: Basilisk flies on, and
the comparison with the env's rollout (:func:`rollout_differences`) shows it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from attitude_gym.agents.evaluation import Rollout, rollout
from attitude_gym.basilisk.scenario import FlightLog, build_scenario

__all__ = ["ROLLOUT_FIELDS", "PairedRollouts", "basilisk_rollout", "env_rollouts", "flight_rollout", "rollout_differences"]

#: the per-step arrays of a :class:`~attitude_gym.agents.evaluation.Rollout` that two rollouts of the same episodes share
ROLLOUT_FIELDS = ("reward", "attitude_error_deg", "rate_error", "torque_B", "sigma_BR", "omega_BN_B", "wheel_speeds", "wheel_torques")


def _nominal(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The episode length and the nominal values ``agents.evaluation.rollout`` reads from the env."""
    env = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **env_kwargs)
    base: Any = env.unwrapped
    try:
        if base.max_episode_steps is None:
            raise ValueError(f"{env_id} has no time limit; give max_episode_steps in env_kwargs.")
        wheels = getattr(base, "actuator", "torque") == "wheels"
        wheel = {
            k: np.array(getattr(base, k), dtype=np.float64) if wheels else None
            for k in ("wheel_max_torque", "wheel_max_speed", "wheel_axes", "wheel_inertia")
        }
        return {"steps": int(base.max_episode_steps), "control_period": float(base.core.control_period), "wheels": wheels, **wheel}
    finally:
        env.close()


def basilisk_rollout(
    policy: Any,
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    deterministic: bool = True,
    progress: str | None = None,
    reset_options: dict[str, Any] | None = None,
) -> Rollout:
    """One episode per seed flown in Basilisk, recorded as ``agents.evaluation.rollout`` records the env's (same arguments).

    ``reset_options`` (the loaded failure level's per-seed ``failed_wheel`` and ``failure_time``) are not mirrored:
    any is refused.
    """
    if reset_options:
        raise ValueError(
            f"reset options {sorted(reset_options)} are not mirrored in Basilisk (the scenario draws its wheel failure "
            "from the env kwargs); fly without them."
        )
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ValueError("seeds must contain at least one seed.")
    kw = dict(env_kwargs or {})
    nominal = _nominal(env_id, kw)
    ticks: Any = seeds
    if progress is not None:
        from tqdm import tqdm

        ticks = tqdm(seeds, desc=f"{progress} (Basilisk)", unit="episode", leave=False)
    flights: list[FlightLog] = []
    max_torque = []
    for seed in ticks:
        scenario = build_scenario(policy, env_id, seed, deterministic=deterministic, **kw)
        flights.append(scenario.run(nominal["steps"]))
        max_torque.append(scenario.state.torque_scale)
    return flight_rollout(seeds, flights, np.array(max_torque), nominal)


def flight_rollout(seeds: tuple[int, ...], flights: list[FlightLog], max_torque: Any, nominal: dict[str, Any]) -> Rollout:
    """The :class:`Rollout` of ``flights`` (one per seed, the same length): arrays (T, S, ...) as the env's rollout has them."""

    def stack(key: str) -> Any:
        return np.stack([getattr(f, key) for f in flights], axis=1)

    wheels = nominal["wheels"]
    T = flights[0].rewards.shape[0]
    return Rollout(
        seeds=seeds,
        time=np.cumsum(np.full(T, nominal["control_period"])),  # summed as the env sums its time
        reward=stack("rewards"),
        attitude_error_deg=np.where(stack("reference_valid"), stack("error_deg"), 180.0),
        rate_error=np.linalg.norm(stack("omega_BR_B"), axis=-1),
        torque_B=stack("torque_B"),
        control_period=nominal["control_period"],
        max_torque=np.asarray(max_torque, dtype=np.float64),
        wheel_torques=stack("wheel_torques") if wheels else None,
        wheel_speeds=stack("wheel_speeds")[1:] if wheels else None,
        wheel_max_torque=nominal["wheel_max_torque"],
        wheel_max_speed=nominal["wheel_max_speed"],
        sigma_BR=stack("sigma_BR"),
        omega_BN_B=stack("omega_BN_B")[1:],
        wheel_axes=nominal["wheel_axes"],
        wheel_inertia=nominal["wheel_inertia"],
    )


def rollout_differences(a: Rollout, b: Rollout) -> dict[str, list[float]]:
    """Per field of :data:`ROLLOUT_FIELDS`, per seed, ``max over steps |a - b|`` (the fields both rollouts have)."""
    out = {}
    for key in ROLLOUT_FIELDS:
        x, y = getattr(a, key), getattr(b, key)
        if x is None or y is None:
            continue
        if x.shape != y.shape:
            raise ValueError(f"{key}: shapes {x.shape} and {y.shape} differ; compare rollouts of the same seeds and length.")
        d = np.abs(np.asarray(x, dtype=np.float64) - np.asarray(y, dtype=np.float64))
        out[key] = [float(v) for v in d.reshape(d.shape[0], d.shape[1], -1).max(axis=(0, 2))]
    return out


def env_rollouts(
    policy: Any, env_id: str, seeds: Sequence[int], env_kwargs: dict[str, Any] | None = None, deterministic: bool = True
) -> Rollout:
    """The env's rollout of ``seeds`` with the policy called as Basilisk calls it: one episode at a time, a batch of one.

    A float32 network's output can depend on the batch size in its last bit (the rounding of the matrix products
    differs), which a closed loop carries into the trajectory (measured: 2e-9 rad/s between a batch of two and
    of one, in the env alone); a batch of one leaves only what Basilisk and the env compute differently.
    """
    parts = [rollout(policy, env_id, (int(seed),), env_kwargs, deterministic) for seed in seeds]
    if len(parts) == 1:
        return parts[0]
    joined: dict[str, Any] = {f.name: getattr(parts[0], f.name) for f in dataclasses.fields(Rollout)}  # the shared values
    joined["seeds"] = tuple(int(s) for s in seeds)
    joined["max_torque"] = np.concatenate([p.max_torque for p in parts], axis=0)
    for key in ROLLOUT_FIELDS:  # (T, S, ...)
        if joined[key] is not None:
            joined[key] = np.concatenate([getattr(p, key) for p in parts], axis=1)
    return Rollout(**joined)


@dataclass
class PairedRollouts:
    """A ``rollout_fn`` that flies every call in Basilisk and also runs it in the env (:func:`env_rollouts`), keeping both.

    ``calls`` holds, in call order, ``(basilisk, env)`` rollouts of the same policy and seeds, so that a report made
    from the Basilisk ones (``agents.runs.report.evaluate_run(..., rollout_fn=paired)``) can be set against the env's.
    """

    calls: list[tuple[Rollout, Rollout]] = field(default_factory=list)

    def __call__(
        self,
        policy: Any,
        env_id: str,
        seeds: Sequence[int],
        env_kwargs: dict[str, Any] | None = None,
        deterministic: bool = True,
        progress: str | None = None,
        reset_options: dict[str, Any] | None = None,
    ) -> Rollout:
        """:func:`basilisk_rollout`; the env's :func:`~attitude_gym.agents.evaluation.rollout` kept beside it."""
        flown = basilisk_rollout(policy, env_id, seeds, env_kwargs, deterministic, progress, reset_options)
        self.calls.append((flown, env_rollouts(policy, env_id, seeds, env_kwargs, deterministic)))
        return flown

    def env_rollout_of(self, flown: Rollout) -> Rollout:
        """The env's rollout of the call that returned ``flown``."""
        for b, e in self.calls:
            if b is flown:
                return e
        raise KeyError("this rollout was not flown by this PairedRollouts.")
