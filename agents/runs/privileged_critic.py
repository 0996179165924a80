"""Asymmetric actor-critic: PPO's critic sees privileged features of the episode, its actor only what flies.

The hyperparameter option ``privileged_critic: true`` (``agents.runs.hyperparams``; or a list of the feature names
of :data:`FEATURES`) trains PPO on the flyable observation with these features appended, and the critic alone reads
them (Pinto et al. 2018, "Asymmetric actor critic for image-based robot learning"). A better value estimate lowers
the variance of the advantages the actor learns from; the actor cannot use what no flight computer has. The
features, per sub-env, from the env's true per-episode parameters (``AttitudeCore.episode_uncertainty``,
``core.inertia``, ``core.wheel_available``):

* ``failed_wheels`` (n_wheels,): 1 where a wheel has failed by now, else 0 (wheel mode only);
* ``control_delay`` (1,): the episode's control delay [control periods];
* ``inertia`` (3,): the true principal moments over the nominal ones, minus 1 (``inertia_randomization``);
* ``disturbance`` (3,): the true constant disturbance torque [fraction of the torque limit per axis].

Where the features enter: :class:`PrivilegedObservation`, a ``VecEnvWrapper`` below ``VecNormalize`` (so the running
normalisation covers the privileged part too), appends them to each observation; :class:`PrivilegedCriticPolicy`, an
``ActorCriticPolicy`` with separate feature extractors (SB3's ``share_features_extractor=False``), gives the actor
the first ``n_flyable`` entries (:class:`FlyableFeatures`) and the critic all of them (:class:`AsymmetricMlpExtractor`
builds the two networks on their own input widths). At evaluation :class:`ActorOnly` acts on the plain observation:
it normalises with the flyable part of the saved statistics and pads the privileged part with zeros, which the actor
never reads (``tests/test_privileged_critic.py`` changes them and gets the same action, bit for bit). So
``train.py --eval-only``, ``agents.runs.report.agent_policy``, the robustness benchmark and the Basilisk flight all
fly the actor alone on the flyable observation.

Decisions: the terminal observation of an episode that ended in a step gets the privileged features read before that
step (the episode's constants exactly; the failure mask one control period stale if the wheel failed in that very
step), since the core has already started the next episode when the step returns (SAME_STEP autoreset). Frame
stacking and the other algorithms are refused with this option (the actor's slice is the first ``n_flyable``
entries of one observation).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor, MlpExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from torch import nn

__all__ = [
    "FEATURES",
    "ActorOnly",
    "AsymmetricMlpExtractor",
    "FlyableFeatures",
    "PrivilegedCriticPolicy",
    "PrivilegedObservation",
    "check_privileged_critic",
    "privileged_features",
]

#: the privileged feature names, in the order they are appended
FEATURES = ("failed_wheels", "control_delay", "inertia", "disturbance")


def check_privileged_critic(value: Any, algo: str = "ppo", frame_stack: Any = None) -> tuple[str, ...] | None:
    """The feature names of the ``privileged_critic`` setting (True: all of :data:`FEATURES`), None when off; ValueError if bad."""
    if value is None or value is False:
        return None
    if value is True:
        names: tuple[str, ...] = FEATURES
    elif isinstance(value, list | tuple) and value and all(isinstance(v, str) for v in value):
        unknown = sorted(set(value) - set(FEATURES))
        if unknown or len(set(value)) != len(value):
            raise ValueError(f"privileged_critic: features must be distinct names of {list(FEATURES)}, got {list(value)!r}.")
        names = tuple(f for f in FEATURES if f in value)
    else:
        raise ValueError(f"privileged_critic must be true, false or a list of feature names of {list(FEATURES)}, got {str(value)[:60]!r}.")
    if algo != "ppo":
        raise ValueError(f"privileged_critic is an option of ppo (an actor-critic with a state-value critic), not {algo}; drop it.")
    if frame_stack not in (None, 1):
        raise ValueError("privileged_critic does not combine with frame_stack (the actor reads one observation's flyable part); drop one.")
    return names


def privileged_features(core: Any, names: Sequence[str]) -> NDArray[np.float32]:
    """The privileged features ``names`` of every spacecraft of ``core`` (an ``AttitudeCore``), (N, width) float32."""
    episode = core.episode_uncertainty
    n = core.num_envs
    cols: list[NDArray[np.float64]] = []
    for name in names:
        if name == "failed_wheels":
            if core.n_wheels:  # a torque-mode spacecraft has no wheel to fail: the feature is empty
                cols.append(1.0 - np.asarray(core.wheel_available, dtype=np.float64))
        elif name == "control_delay":
            u = core.uncertainty
            delay = episode["control_delay"] if u.random_delay else np.full(n, u.delay)
            cols.append(np.asarray(delay, dtype=np.float64).reshape(n, 1))
        elif name == "inertia":
            moments, axes = np.linalg.eigh(core.inertia_nominal)
            true = np.einsum("ji,njk,ki->ni", axes, core.inertia, axes)  # the principal moments in the nominal axes
            cols.append(true / moments - 1.0)
        elif name == "disturbance":
            cols.append((episode["disturbance_torque"] + core.disturbance_torque) / core.max_torque_nominal)
    return np.concatenate(cols, axis=1).astype(np.float32) if cols else np.zeros((n, 0), dtype=np.float32)


def _core(venv: VecEnv) -> Any:
    """The ``AttitudeCore`` under ``venv`` (``VecMonitor`` on ``SB3VecEnv`` on the native vector env or a wrapper of it)."""
    inner: Any = venv
    while not hasattr(inner, "vector_env"):
        if not hasattr(inner, "venv"):
            raise ValueError(f"privileged_critic needs an attitude_gym SB3VecEnv under the wrappers, got {type(venv).__name__}.")
        inner = inner.venv
    return inner.vector_env.unwrapped.core


class PrivilegedObservation(VecEnvWrapper):
    """``venv``'s observations with the privileged features ``names`` appended (put it below ``VecNormalize``)."""

    def __init__(self, venv: VecEnv, names: Sequence[str]) -> None:
        self.core, self.names = _core(venv), tuple(names)
        width = privileged_features(self.core, self.names).shape[1]
        if width == 0:
            raise ValueError(f"privileged_critic: the features {list(self.names)} are empty on this env (no wheels); add others.")
        space = venv.observation_space
        assert isinstance(space, spaces.Box) and len(space.shape) == 1, "the flyable observation is a vector"
        #: the widths of the flyable observation and of the privileged part
        self.n_flyable, self.n_privileged = int(space.shape[0]), int(width)
        low = np.concatenate([space.low, np.full(width, -np.inf, dtype=np.float32)])
        high = np.concatenate([space.high, np.full(width, np.inf, dtype=np.float32)])
        super().__init__(venv, observation_space=spaces.Box(low, high, dtype=np.float32))
        self._before_step = np.zeros((self.num_envs, width), dtype=np.float32)

    def _with(self, obs: NDArray[Any], features: NDArray[np.float32]) -> NDArray[np.float32]:
        return np.concatenate([np.asarray(obs, dtype=np.float32).reshape(-1, self.n_flyable), features], axis=1)

    def reset(self) -> NDArray[np.float32]:
        """Reset, then append the new episodes' features."""
        obs = self.venv.reset()
        return self._with(np.asarray(obs), privileged_features(self.core, self.names))

    def step_async(self, actions: NDArray[Any]) -> None:
        """Remember the features of the episodes now running (the terminal observations'), then step."""
        self._before_step = privileged_features(self.core, self.names)
        self.venv.step_async(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """The step with the features appended (a new episode's for a sub-env that was reset in it)."""
        obs, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            if "terminal_observation" in infos[i]:
                infos[i]["terminal_observation"] = self._with(infos[i]["terminal_observation"], self._before_step[i : i + 1])[0]
        return self._with(np.asarray(obs), privileged_features(self.core, self.names)), rewards, dones, infos


class FlyableFeatures(BaseFeaturesExtractor):
    """The actor's features: the first ``n_flyable`` entries of the observation, nothing of the privileged part."""

    def __init__(self, observation_space: spaces.Box, n_flyable: int) -> None:
        super().__init__(observation_space, n_flyable)
        self.n_flyable = n_flyable

    def forward(self, observations: th.Tensor) -> th.Tensor:
        """``observations[:, :n_flyable]`` (a slice: the privileged entries have no path to the output)."""
        return observations[:, : self.n_flyable]


class AsymmetricMlpExtractor(nn.Module):
    """SB3's ``MlpExtractor`` with the actor's and the critic's networks on inputs of different widths."""

    def __init__(self, n_flyable: int, n_observation: int, net_arch: Any, activation_fn: type[nn.Module], device: Any) -> None:
        super().__init__()
        self.policy_net = MlpExtractor(n_flyable, net_arch, activation_fn, device).policy_net
        critic = MlpExtractor(n_observation, net_arch, activation_fn, device)
        self.value_net = critic.value_net
        self.latent_dim_pi = MlpExtractor(n_flyable, net_arch, activation_fn, device).latent_dim_pi
        self.latent_dim_vf = critic.latent_dim_vf

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:  # pragma: no cover - SB3 calls the two halves
        """Not used: with separate feature extractors SB3 calls :meth:`forward_actor` and :meth:`forward_critic`."""
        raise RuntimeError("AsymmetricMlpExtractor takes the actor's and the critic's features separately.")

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        """The actor's latent of its (flyable) features."""
        return self.policy_net(features)

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        """The critic's latent of the whole observation."""
        return self.value_net(features)


class PrivilegedCriticPolicy(ActorCriticPolicy):
    """``MlpPolicy`` whose actor reads the first ``n_flyable`` observation entries and whose critic reads them all.

    Args:
        n_flyable: the width of the flyable observation (the rest is privileged); the other arguments are
            ``ActorCriticPolicy``'s (``share_features_extractor`` and ``features_extractor_class`` are set here).
    """

    def __init__(
        self, observation_space: spaces.Box, action_space: spaces.Space, lr_schedule: Any, *, n_flyable: int, **kwargs: Any
    ) -> None:
        for key in ("share_features_extractor", "features_extractor_class", "features_extractor_kwargs"):
            if key in kwargs:
                raise ValueError(f"policy_kwargs.{key} is set by privileged_critic (the actor's slice, the critic's whole view); drop it.")
        width = int(observation_space.shape[0]) if observation_space.shape else 0
        if not 0 < n_flyable < width:
            raise ValueError(f"n_flyable must be in [1, {width - 1}] (the observation has {width} entries), got {n_flyable}.")
        self.n_flyable = int(n_flyable)
        super().__init__(observation_space, action_space, lr_schedule, share_features_extractor=False, **kwargs)

    def make_features_extractor(self) -> BaseFeaturesExtractor:
        """The critic's extractor (the whole observation); the actor's is replaced in :meth:`_build_mlp_extractor`."""
        return FlattenExtractor(self.observation_space)

    def _build_mlp_extractor(self) -> None:
        assert isinstance(self.observation_space, spaces.Box)
        self.pi_features_extractor = FlyableFeatures(self.observation_space, self.n_flyable)
        self.features_extractor = self.pi_features_extractor  # SB3's name for the actor's extractor
        self.mlp_extractor = AsymmetricMlpExtractor(  # type: ignore[assignment]  # MlpExtractor's interface, two input widths
            self.n_flyable, int(self.observation_space.shape[0]), self.net_arch, self.activation_fn, self.device
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.pop("share_features_extractor", None)
        data.pop("features_extractor_class", None)
        data.pop("features_extractor_kwargs", None)
        data["n_flyable"] = self.n_flyable
        return data


class _FlyableStatistics:
    """The flyable part of ``VecNormalize``'s running statistics (``mean`` and ``var`` sliced)."""

    def __init__(self, obs_rms: Any, n_flyable: int) -> None:
        self.mean, self.var = np.asarray(obs_rms.mean)[:n_flyable], np.asarray(obs_rms.var)[:n_flyable]


class ActorOnly:
    """A privileged-critic model acting on the normalised flyable observation: the privileged part padded with zeros.

    ``flyable_statistics`` gives the flyable part of the training normalisation, for
    ``agents.evaluation.NormalizedPolicy``.
    """

    def __init__(self, model: Any) -> None:
        policy = model.policy
        if not isinstance(policy, PrivilegedCriticPolicy):
            raise ValueError(f"ActorOnly needs a model with PrivilegedCriticPolicy, got {type(policy).__name__}.")
        self.model, self.n_flyable = model, policy.n_flyable
        self.n_privileged = int(np.prod(policy.observation_space.shape or (0,))) - self.n_flyable

    def flyable_statistics(self, obs_rms: Any) -> _FlyableStatistics:
        """``obs_rms`` restricted to the flyable entries."""
        return _FlyableStatistics(obs_rms, self.n_flyable)

    def predict(
        self, observation: NDArray[Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[Any], Any]:
        """The actor's action of the flyable ``observation`` ((n_flyable,) or (N, n_flyable))."""
        obs = np.asarray(observation)
        if obs.shape[-1] != self.n_flyable:
            raise ValueError(f"observation must have {self.n_flyable} entries (the flyable observation), got shape {obs.shape}.")
        pad = np.zeros((*obs.shape[:-1], self.n_privileged), dtype=obs.dtype)
        return self.model.predict(
            np.concatenate([obs, pad], axis=-1), state=state, episode_start=episode_start, deterministic=deterministic
        )
