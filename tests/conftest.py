"""Shared fixtures."""

from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import pytest
from hypothesis import settings

from attitude_gym import envs  # noqa: F401  (registers the AttitudeGym ids)

# No per-example deadline: the first example of a test may include compiling (or loading
# from the cache) the numba kernels it calls, which says nothing about the property.
settings.register_profile("attitude_gym", deadline=None)
settings.load_profile("attitude_gym")


@pytest.fixture
def register_env() -> Iterator[Callable[..., str]]:
    """Register temporary env ids for one test; they are removed afterwards.

    Call it as ``register_env(id, entry_point, vector_entry_point, max_episode_steps=..., **kwargs)``;
    it returns the id.
    """
    added: list[str] = []

    def register(env_id: str, entry_point: Any, vector_entry_point: Any = None, max_episode_steps: int | None = None, **kwargs: Any) -> str:
        if env_id in gym.registry:
            del gym.registry[env_id]
        gym.register(
            id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point, max_episode_steps=max_episode_steps, kwargs=kwargs
        )
        added.append(env_id)
        return env_id

    yield register
    for env_id in added:
        gym.registry.pop(env_id, None)
