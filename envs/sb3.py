"""Stable-Baselines3 ``VecEnv`` adapter over the native vector env: SB3 trains on the batched core directly.

SB3 expects same-step autoreset, ``dones = terminated | truncated``, one info dict
per sub-env with ``"terminal_observation"`` and ``"TimeLimit.truncated"`` where an
episode ended, and seeds set through ``seed()`` for the next ``reset()``. This
adapter runs the vector env in ``AutoresetMode.SAME_STEP`` and translates; it
adds no physics. ``make_sb3_vec_env`` wraps it in ``VecMonitor`` (``monitor=False`` to leave it out), so SB3
logs ``rollout/ep_rew_mean`` and ``evaluate_policy`` finds the episode statistics it expects.

``from attitude_gym import envs`` gives this module as ``envs.sb3`` without importing SB3 (or torch) until an attribute of
it is first used (``envs.__getattr__``); ``import attitude_gym.envs.sb3`` imports SB3 at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from attitude_gym.envs.base import AttitudeVectorEnv

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]

# Scalar diagnostics copied into each sub-env's info dict (cheap; the full arrays stay on the vector env).
_INFO_KEYS = ("attitude_error_deg", "rate_error", "heading_valid")


class SB3VecEnv(VecEnv):
    """A Stable-Baselines3 VecEnv backed by an :class:`envs.base.AttitudeVectorEnv` in SAME_STEP mode.

    Args:
        vector_env: the native vector env, or a Gymnasium vector wrapper on it (such as
            ``agents.control.residual.ResidualVectorWrapper``); it must use ``AutoresetMode.SAME_STEP``
            (``make_sb3_vec_env`` builds one).
    """

    def __init__(self, vector_env: AttitudeVectorEnv | gym.vector.VectorWrapper) -> None:
        if not isinstance(getattr(vector_env, "unwrapped", vector_env), AttitudeVectorEnv):
            raise ValueError(
                "vector_env must be an AttitudeVectorEnv (from gym.make_vec(..., vectorization_mode='vector_entry_point')), "
                f"got {type(vector_env).__name__}."
            )
        if vector_env.metadata.get("autoreset_mode") is not AutoresetMode.SAME_STEP:
            raise ValueError("vector_env must use autoreset_mode=AutoresetMode.SAME_STEP; build it with make_sb3_vec_env().")
        self.vector_env = vector_env
        super().__init__(vector_env.num_envs, vector_env.single_observation_space, vector_env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        """Reset all sub-envs, using the seeds given to ``seed()`` if any (sub-env i gets ``seed + i``)."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        vec: Any = self.vector_env
        obs, info = vec.reset(seed=seeds, options=options)
        self.reset_infos = self._split_info(info, np.zeros(self.num_envs, dtype=bool))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the actions, shape (N, 3)."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every sub-env; ended episodes are reset at once."""
        if self._actions is None:
            raise RuntimeError("step_async() must be called before step_wait().")
        obs, reward, terminated, truncated, info = self.vector_env.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos = self._split_info(info, dones)
        if np.any(dones):
            final_obs = info["final_obs"]
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = final_obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def _split_info(self, info: dict[str, Any], dones: np.ndarray) -> list[dict[str, Any]]:
        """Per-sub-env scalar diagnostics; ended sub-envs report their last step, not the reset."""
        final = info["final_info"] if np.any(dones) else None
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for key in _INFO_KEYS:
            if key in info:
                values = info[key] if final is None else np.where(dones, final[key], info[key])
                for i in range(self.num_envs):
                    out[i][key] = values[i].item()
        return out

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: sub-env i gets ``seed + i``."""
        if seed is None:
            entropy: Any = np.random.SeedSequence().entropy  # an int without a given entropy
            seed = int(entropy % 2**31)  # fresh entropy, as SB3's DummyVecEnv
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def close(self) -> None:
        """Close the vector env."""
        self.vector_env.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        """RGB frames of the sub-envs (needs ``render_mode="rgb_array"``)."""
        frames: Any = self.vector_env.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    # The sub-envs share one core, so attributes are those of the vector env.
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The vector env's attribute, once per selected sub-env."""
        return [getattr(self.vector_env, attr_name)] * len(list(self._get_indices(indices)))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Attributes are shared by all sub-envs; only setting them for all is allowed."""
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("the sub-envs share one batched core: set attributes for all of them (indices=None).")
        setattr(self.vector_env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        """Call a method of the vector env once (it acts on all sub-envs)."""
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError("the sub-envs share one batched core: call methods for all of them (indices=None).")
        return [getattr(self.vector_env, method_name)(*method_args, **method_kwargs)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """No gymnasium wrappers sit between SB3 and the core."""
        return [False] * len(list(self._get_indices(indices)))


def make_sb3_vec_env(
    env_id: str, n_envs: int, seed: int | None = None, max_episode_steps: int | None = None, *, monitor: bool = True, **env_kwargs: Any
) -> VecEnv:
    """Build an SB3 VecEnv of ``n_envs`` sub-envs of a registered ``AttitudeGym`` id, in ``VecMonitor``.

    Args:
        env_id: a registered id, e.g. ``"AttitudeGym/OrbitAxisSpin-v0"``.
        n_envs: number of sub-envs.
        seed: seed of the first reset (sub-env i gets ``seed + i``); ``None`` for fresh entropy.
        max_episode_steps: override of the registered time limit.
        monitor: wrap the ``SB3VecEnv`` in ``VecMonitor`` (episode returns and lengths in ``info["episode"]``,
            as SB3's loggers and ``evaluate_policy`` expect); ``False`` returns the bare ``SB3VecEnv``.
        **env_kwargs: env arguments.
    """
    kwargs = dict(env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    vector_env = gym.make_vec(
        env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", autoreset_mode=AutoresetMode.SAME_STEP, **kwargs
    )
    sb3 = SB3VecEnv(vector_env.unwrapped if not isinstance(vector_env, AttitudeVectorEnv) else vector_env)  # type: ignore[arg-type]
    if seed is not None:
        sb3.seed(seed)
    return VecMonitor(sb3) if monitor else sb3
