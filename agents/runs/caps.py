"""CAPS, the smoothness regulariser of PPO's policy (Mysore et al. 2021, "Regularizing action policies for smooth control").

The hyperparameter option ``caps: {temporal: lambda_T, spatial: lambda_S, sigma: s}`` (``agents.runs.hyperparams``)
trains :class:`CAPSPPO`, whose policy loss is PPO's plus

* ``lambda_T * L_T``, ``L_T = mean ||mu(s_t) - mu(s_{t+1})||_2`` over the rollout's transitions within an episode
  (the pair across an episode's end is left out), and
* ``lambda_S * L_S``, ``L_S = mean ||mu(s) - mu(s + n)||_2``, ``n ~ N(0, s^2 I)``,

where ``mu`` is the policy's deterministic action (its distribution's mode, before the env's clipping) and ``s`` the
observation as the policy sees it (after ``VecNormalize``: ``sigma`` is in units of the running standard deviation).
``L_T`` penalises the step-to-step change of the command (the limit cycle a 1 s zero-order hold or a control delay
makes of a steep policy near zero error); ``L_S`` bounds the policy's local gain.

How, without copying SB3's ``PPO.train``: :class:`CAPSRolloutBuffer` gives every sample its next observation and a
flag (same episode or not), kept for the minibatch it last returned; :meth:`CAPSPPO.train` runs SB3's ``train`` with
two instance-level hooks: the policy's ``evaluate_actions`` (called once per minibatch) also computes the CAPS loss
of that minibatch, and the optimizer's ``zero_grad`` (called next, before PPO's ``loss.backward()``) back-propagates
it after zeroing. The step then follows the gradient of PPO's loss plus the CAPS terms, clipped together by
``max_grad_norm``, as one loss would be. With both weights 0 nothing is hooked: the update is PPO's, bit for bit
(``tests/test_caps.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from numpy.typing import NDArray
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.type_aliases import RolloutBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

__all__ = ["CAPSPPO", "CAPS_KEYS", "CAPSRolloutBuffer", "caps_losses", "check_caps"]

#: the keys of the ``caps`` setting: the weights lambda_T and lambda_S, the spatial noise's std [normalised obs units]
CAPS_KEYS = ("temporal", "spatial", "sigma")
#: the default ``sigma`` [normalised observation units]
DEFAULT_SIGMA = 0.05


def check_caps(value: Any, algo: str = "ppo") -> dict[str, float] | None:
    """The ``caps`` setting as ``{temporal, spatial, sigma}`` (weights >= 0, sigma > 0), None when absent; ValueError if bad."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise ValueError(f"caps must be a mapping {{temporal: lambda_T, spatial: lambda_S, sigma: s}}, got {str(value)[:60]!r}.")
    unknown = sorted(set(value) - set(CAPS_KEYS))
    if unknown:
        raise ValueError(f"caps: unknown keys {unknown}; the keys are {list(CAPS_KEYS)}.")
    out = {"temporal": 0.0, "spatial": 0.0, "sigma": DEFAULT_SIGMA}
    for key, v in value.items():
        if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v < 0 or (key == "sigma" and v == 0):
            bound = "> 0" if key == "sigma" else ">= 0"
            raise ValueError(f"caps.{key} must be a finite number {bound}, got {str(v)[:40]!r}.")
        out[key] = float(v)
    if algo != "ppo":
        raise ValueError(f"caps regularises PPO's policy loss here; {algo} has no such option: drop caps.")
    return out


def _distance(a: th.Tensor, b: th.Tensor) -> th.Tensor:
    """Euclidean distance of the rows (torch's norm has a zero, not NaN, gradient where they are equal)."""
    return th.linalg.vector_norm(a - b, dim=-1)


def caps_losses(
    mean_action: Callable[[th.Tensor], th.Tensor],
    obs: th.Tensor,
    next_obs: th.Tensor,
    same_episode: th.Tensor,
    noise: th.Tensor | None,
) -> tuple[th.Tensor, th.Tensor]:
    """``(L_T, L_S)`` of a minibatch: the mean distance to the next step's action (where ``same_episode``), and to a perturbed one.

    Args:
        mean_action: the policy's deterministic action of a batch of observations.
        obs: (B, obs_dim) observations.
        next_obs: (B, obs_dim) their successors.
        same_episode: (B,) 1.0 where ``next_obs`` follows ``obs`` in the same episode, else 0.0 (left out of ``L_T``).
        noise: (B, obs_dim) perturbation of ``obs`` for ``L_S``; None: ``L_S`` is 0 (not computed).
    """
    mu = mean_action(obs)
    n_pairs = same_episode.sum()
    temporal = (_distance(mu, mean_action(next_obs)) * same_episode).sum() / th.clamp(n_pairs, min=1.0)
    spatial = _distance(mu, mean_action(obs + noise)).mean() if noise is not None else th.zeros((), device=obs.device)
    return temporal, spatial


class CAPSRolloutBuffer(RolloutBuffer):
    """``RolloutBuffer`` whose samples know their next observation: :meth:`set_next` before ``get``, then ``batch_next``."""

    next_observations: NDArray[np.float32]
    same_episode: NDArray[np.float32]
    #: the next observations and flags of the minibatch the buffer returned last
    batch_next: tuple[th.Tensor, th.Tensor] | None = None

    def set_next(self, last_obs: NDArray[Any], last_episode_starts: NDArray[Any]) -> None:
        """The successors of the full buffer's observations (``last_obs``: the env's observation after the last step)."""
        assert self.full and not self.generator_ready, "set_next needs the filled buffer before get() flattens it"
        obs = self.observations.reshape(self.buffer_size, self.n_envs, -1)
        nxt = np.concatenate([obs[1:], np.asarray(last_obs, dtype=obs.dtype).reshape(1, self.n_envs, -1)])
        starts = np.concatenate([self.episode_starts[1:], np.asarray(last_episode_starts, dtype=np.float32).reshape(1, -1)])
        self.next_observations = self.swap_and_flatten(nxt.reshape(self.observations.shape))
        self.same_episode = self.swap_and_flatten(1.0 - starts).reshape(-1)

    def _get_samples(self, batch_inds: NDArray[Any], env: VecNormalize | None = None) -> RolloutBufferSamples:
        if getattr(self, "next_observations", None) is not None and len(self.next_observations) == self.buffer_size * self.n_envs:
            self.batch_next = (self.to_torch(self.next_observations[batch_inds]), self.to_torch(self.same_episode[batch_inds]))
        return super()._get_samples(batch_inds, env)

    def reset(self) -> None:
        """Empty the buffer, and forget the successors of the last rollout."""
        super().reset()
        self.next_observations, self.same_episode, self.batch_next = None, None, None  # type: ignore[assignment]


class CAPSPPO(PPO):
    """PPO with the CAPS terms in its policy loss (see the module docstring).

    Args:
        caps_temporal: lambda_T, >= 0.
        caps_spatial: lambda_S, >= 0.
        caps_sigma: the spatial perturbation's standard deviation [normalised observation units], > 0.
        *args, **kwargs: ``PPO``'s (``rollout_buffer_class`` is :class:`CAPSRolloutBuffer`).
    """

    def __init__(
        self, *args: Any, caps_temporal: float = 0.0, caps_spatial: float = 0.0, caps_sigma: float = DEFAULT_SIGMA, **kwargs: Any
    ) -> None:
        check_caps({"temporal": caps_temporal, "spatial": caps_spatial, "sigma": caps_sigma})
        self.caps_temporal, self.caps_spatial, self.caps_sigma = float(caps_temporal), float(caps_spatial), float(caps_sigma)
        kwargs.setdefault("rollout_buffer_class", CAPSRolloutBuffer)
        super().__init__(*args, **kwargs)

    def _mean_action(self, obs: th.Tensor) -> th.Tensor:
        return self.policy.get_distribution(obs).mode()

    def caps_loss(self, obs: th.Tensor) -> th.Tensor:
        """``lambda_T L_T + lambda_S L_S`` of the minibatch ``obs`` (the buffer's ``batch_next`` are its successors)."""
        buffer = self.rollout_buffer
        assert isinstance(buffer, CAPSRolloutBuffer) and buffer.batch_next is not None, "the minibatch came from CAPSRolloutBuffer"
        next_obs, same = buffer.batch_next
        noise = self.caps_sigma * th.randn_like(obs) if self.caps_spatial > 0.0 else None
        temporal, spatial = caps_losses(self._mean_action, obs, next_obs, same, noise)
        self._caps_log[0].append(temporal.item())
        self._caps_log[1].append(spatial.item())
        return self.caps_temporal * temporal + self.caps_spatial * spatial

    def train(self) -> None:
        """SB3's ``PPO.train`` with the CAPS loss added to every minibatch's gradient (hooks removed afterwards)."""
        if self.caps_temporal == 0.0 and self.caps_spatial == 0.0:
            super().train()
            return
        buffer = self.rollout_buffer
        assert isinstance(buffer, CAPSRolloutBuffer), "CAPSPPO needs CAPSRolloutBuffer (rollout_buffer_class)"
        buffer.set_next(self._last_obs, self._last_episode_starts)  # type: ignore[arg-type]
        policy, optimizer = self.policy, self.policy.optimizer
        evaluate, zero_grad = policy.evaluate_actions, optimizer.zero_grad
        pending: list[th.Tensor] = []
        self._caps_log: tuple[list[float], list[float]] = ([], [])

        def evaluate_with_caps(obs: th.Tensor, actions: th.Tensor) -> Any:
            out = evaluate(obs, actions)
            pending[:] = [self.caps_loss(obs)]
            return out

        def zero_grad_then_caps(set_to_none: bool = True) -> None:
            zero_grad(set_to_none=set_to_none)
            if pending:
                pending.pop().backward()

        policy.evaluate_actions = evaluate_with_caps  # type: ignore[method-assign, assignment]
        optimizer.zero_grad = zero_grad_then_caps  # type: ignore[method-assign]
        try:
            super().train()
        finally:
            del policy.evaluate_actions, optimizer.zero_grad
        self.logger.record("train/caps_temporal", float(np.mean(self._caps_log[0])) if self._caps_log[0] else 0.0)
        self.logger.record("train/caps_spatial", float(np.mean(self._caps_log[1])) if self._caps_log[1] else 0.0)
