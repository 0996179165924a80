"""Gymnasium API over ``AttitudeCore``: the single env (N = 1) and the native vector env (N sub-envs).

Both classes are thin: all physics, guidance and reward live in the core, so a
vector env's sub-env i and a single env given the same seed and actions follow
the same code and agree to round-off.

Seeding follows ``SyncVectorEnv``: ``reset(seed=s)`` seeds sub-env i with ``s + i``,
so it starts where a single env started with ``reset(seed=s + i)`` starts.
Arguments: each task's core class defines its own keyword arguments (``OrbitAxisSpinCore.__init__``), and
``attitude_gym.envs.config`` (with each actuator's ``Arguments``) the shared ones. An env class with a
``core_class`` gets an ``__init__`` whose signature lists them (``inspect.signature``, ``help``, IDE
completion) and that refuses an unknown name with a ``TypeError`` naming it and the closest known one,
so adding an argument to a core is a one-place change.

Pickling and ``copy.deepcopy`` drop the renderer (a matplotlib figure); the copy draws a new one on
its first ``render()``.

Autoreset follows gymnasium 1.x: ``AutoresetMode.NEXT_STEP`` by default (the step
after an episode ends resets that sub-env and ignores its action), or
``SAME_STEP`` (reset at once; the last observation and info go to
``info["final_obs"]``, a dense ``(N, obs_dim)`` array valid where ``info["_final_obs"]``
is set, and ``info["final_info"]``, whose ``_key`` masks are the ended sub-envs).
"""

from __future__ import annotations

import difflib
import inspect
from collections.abc import Callable
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from attitude_gym.envs.actuators import ACTUATORS, actuator_arguments
from attitude_gym.envs.core import AttitudeCore
from attitude_gym.envs.layout import REWARD
from attitude_gym.envs.observation import ObservationScaling

__all__ = ["AttitudeEnv", "AttitudeVectorEnv", "ResetNeeded"]

RENDER_MODES = ["human", "rgb_array"]


class ResetNeeded(gym.error.ResetNeeded, RuntimeError):
    """``step()`` or ``render()`` before ``reset()``: gymnasium's ``ResetNeeded`` (what its ``OrderEnforcing`` raises), a ``RuntimeError``.

    The envs enforce the order themselves, so the ids are registered with ``order_enforce=False``: ``gym.make`` adds
    no ``OrderEnforcing`` wrapper, whose check this one is (a call less per step).
    """


def _check_render_mode(render_mode: str | None) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode must be one of {RENDER_MODES} or None, got {render_mode!r}.")
    return render_mode


def _as_actions(x: Any, name: str, copy: bool = False) -> NDArray[np.float64]:
    """The action(s) as float64, a fresh array with ``copy``; an entry no float holds (10**400) or text is a ValueError naming ``name``."""
    try:
        return np.array(x, dtype=np.float64) if copy else np.asarray(x, dtype=np.float64)
    except OverflowError as exc:
        raise ValueError(
            f"{name} must hold numbers within float64's range (normalised torques in [-1, 1]), got an integer too large for a float."
        ) from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers (normalised torques or wheel motor torques in [-1, 1]), got {x!r}.") from exc


def _spaces(core: AttitudeCore) -> tuple[Any, Any]:
    obs = spaces.Box(-1.0, 1.0, shape=(core.obs_dim,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(core.action_dim,), dtype=np.float32)
    return obs, act


def _core_keywords(core_class: type[AttitudeCore]) -> list[inspect.Parameter]:
    """The arguments of ``core_class.__init__`` and of its bases' (the task's first) but ``num_envs``, as keyword-only."""
    keywords: dict[str, inspect.Parameter] = {}
    for klass in core_class.__mro__:
        init = vars(klass).get("__init__")
        if init is None or klass is object:
            continue
        for p in inspect.signature(init).parameters.values():
            if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name not in ("self", "num_envs"):
                keywords.setdefault(p.name, p.replace(kind=p.KEYWORD_ONLY))
    for _, p in actuator_arguments().values():  # every registered actuator's own arguments (``envs.actuators``)
        keywords.setdefault(p.name, p)
    return list(keywords.values())


def _with_core_arguments(cls: Any, init: Callable[..., None]) -> Callable[..., None]:
    """``init`` (whose ``**kwargs`` go to ``cls.core_class``) with the core's arguments in its signature, refusing unknown ones."""
    own = [p for p in inspect.signature(init).parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    signature = inspect.Signature([*own, *_core_keywords(cls.core_class)], return_annotation="None")
    names = [p for p in signature.parameters if p != "self"]

    def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
        for name in kwargs:
            if name not in signature.parameters:
                close = difflib.get_close_matches(name, names, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else "."
                raise TypeError(
                    f"{cls.__name__}() got an unexpected keyword argument {name!r}{hint} "
                    f"Its arguments are listed by help({cls.__name__}) and inspect.signature({cls.__name__})."
                )
        init(self, *args, **kwargs)

    __init__.__signature__ = signature  # type: ignore[attr-defined]
    __init__._unsigned = init  # type: ignore[attr-defined]  # what a subclass with another core wraps again
    __init__.__name__, __init__.__qualname__ = "__init__", f"{cls.__qualname__}.__init__"
    __init__.__module__, __init__.__doc__ = cls.__module__, init.__doc__
    return __init__


class _EnvArguments:
    """Env classes that set ``core_class`` get an ``__init__`` that shows and checks the core's arguments."""

    core_class: ClassVar[type[AttitudeCore]]
    _renderer: Any

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "core_class" in vars(cls) and "__init__" not in vars(cls):
            cls.__init__ = _with_core_arguments(cls, getattr(cls.__init__, "_unsigned", cls.__init__))  # type: ignore[method-assign]

    def __getstate__(self) -> dict[str, Any]:
        """The env without its renderer (a matplotlib figure), which ``render()`` rebuilds when needed."""
        state = dict(self.__dict__)
        state["_renderer"] = None
        return state


class _NominalSpacecraft:
    """What a controller may assume about the spacecraft, shared by the single and the vector env."""

    core: AttitudeCore

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Nominal inertia tensor [kg m^2]."""
        return self.core.inertia_nominal

    @property
    def max_torque(self) -> NDArray[np.float64]:
        """Nominal per-axis torque limit [N m] that action 1 maps to (torque mode; with wheels see ``wheel_max_torque``)."""
        return self.core.max_torque_nominal

    @property
    def control_period(self) -> float:
        """Zero-order-hold period of one step [s]."""
        return float(self.core.control_period)

    @property
    def observation_scaling(self) -> ObservationScaling:
        """How the guidance message is scaled into the first observation entries (``envs.observation``)."""
        return self.core.obs_scaling

    @property
    def error_integral_observation(self) -> tuple[int, float] | None:
        """``(index, scale [s])``: entries ``index .. index + 2`` hold ``int(sigma_BR dt) / scale``; None when not observed."""
        return self.core.error_integral_observation

    @property
    def actuator(self) -> str:
        """The actuator's name, a key of ``attitude_gym.envs.actuators.ACTUATORS`` (``"torque"``, ``"wheels"``)."""
        return self.core.actuator


def _nominal_property(name: str, doc: str) -> property:
    """``env.<name>``: the actuator's nominal value ``name``, None when the env's actuator has none."""

    def get(self: _NominalSpacecraft) -> Any:
        return self.core.actuator_model.nominal(self.core).get(name)

    return property(get, doc=doc)


for _cls in ACTUATORS.values():  # every actuator's nominal contract (e.g. the wheels' wheel_axes), one property each
    for _name, _doc in _cls.NOMINAL.items():
        setattr(_NominalSpacecraft, _name, _nominal_property(_name, _doc))


class AttitudeEnv(_EnvArguments, _NominalSpacecraft, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """One spacecraft; subclasses set ``core_class`` and document the task."""

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 10}  # noqa: RUF012 (gymnasium reads it per class)
    core_class: ClassVar[type[AttitudeCore]]

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        """One spacecraft; ``kwargs`` are the task's arguments (see the class docstring)."""
        self.render_mode = _check_render_mode(render_mode)
        self.core = self.core_class(1, **kwargs)
        self.observation_space, self.action_space = _spaces(self.core)
        self._action_shape, self._batch_shape = (self.core.action_dim,), (1, self.core.action_dim)
        self._base_core_step = type(self.core).step is AttitudeCore.step
        self._renderer: Any = None
        self._has_reset = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Start an episode; ``options`` may set ``"sigma_BN"``, ``"omega_BN_B"`` (and ``"wheel_speeds"``) exactly."""
        super().reset(seed=seed)
        self.core.reset(np.ones(1, dtype=bool), [self.np_random], options)
        self._has_reset = True
        if self.render_mode == "human":
            self.render()
        return self.core.observation()[0], self._info()

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Apply the normalised torque ``action`` (3,), or wheel motor torques (n_wheels,), clipped to [-1, 1], for one control period."""
        if not self._has_reset:
            raise ResetNeeded("reset() must be called before step().")
        core = self.core
        # a fresh float64 copy of shape (1, action_dim): C-contiguous and aligned, as the bound kernel takes it
        if type(action) is np.ndarray and action.dtype.kind == "f" and action.shape == self._action_shape:  # a policy's
            a = action.reshape(self._batch_shape).astype(np.float64, order="C")  # the same values as np.array, faster
        else:
            converted = _as_actions(action, "action", copy=True)
            if converted.shape != self._action_shape:
                raise ValueError(f"action must have shape ({core.action_dim},), got {converted.shape}.")
            a = converted.reshape(self._batch_shape)
        if self._base_core_step:  # the core's own step: the reward and the flag read from its outputs
            out_of_range = core._step_owned(a)
            reward, terminated = core._y.item(REWARD, 0), out_of_range > 0
        else:  # a core subclass with a step of its own (e.g. a test's injected fault)
            rewards, flags = core.step(a)
            reward, terminated = float(rewards[0]), bool(flags[0])
        if self.render_mode == "human":
            self.render()
        return core._obs[0], reward, terminated, False, core._info_of_one()

    def _info(self) -> dict[str, Any]:
        return self.core.info(0)

    def render(self) -> NDArray[np.uint8] | None:
        """An RGB frame (``rgb_array``) or a window update (``human``) of the body axes and the target."""
        if not self._has_reset:  # first, with or without a render mode, as gymnasium's OrderEnforcing did
            raise ResetNeeded("reset() must be called before render().")
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; pass render_mode='rgb_array' or 'human' to gym.make.")
            return None
        from attitude_gym.envs.rendering import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.render_mode, title=type(self).__name__, fps=self.metadata["render_fps"])
        return self._renderer.draw(self.core.render_state(0))

    def close(self) -> None:
        """Close the render window, if any (also for an env whose construction failed: gymnasium closes it on deletion)."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None


class AttitudeVectorEnv(_EnvArguments, _NominalSpacecraft, VectorEnv):
    """N spacecraft stepped together on one batched core; subclasses set ``core_class``."""

    metadata: dict[str, Any] = {  # noqa: RUF012 (gymnasium reads it per class)
        "render_modes": RENDER_MODES,
        "render_fps": 10,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    core_class: ClassVar[type[AttitudeCore]]

    def __init__(
        self,
        num_envs: int,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        """``num_envs`` spacecraft; ``kwargs`` are the task's arguments (see the single env's docstring)."""
        self.render_mode = _check_render_mode(render_mode)
        self.core = self.core_class(num_envs, **kwargs)
        self.num_envs = self.core.num_envs
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}.") from None
        if self.autoreset_mode is AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode DISABLED is not supported; use NEXT_STEP or SAME_STEP.")
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int | np.integer)
            or not 1 <= max_episode_steps <= np.iinfo(np.int64).max  # the step counters are int64
        ):
            raise ValueError(f"max_episode_steps must be a positive integer (at most 2**63 - 1) or None, got {max_episode_steps!r}.")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.single_observation_space, self.single_action_space = _spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = []
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._renderer: Any = None

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every sub-env; sub-env i is seeded with ``seed + i`` (or ``seed[i]``)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int, None or a list of {self.num_envs} seeds, got {len(seeds)} seeds.")
        if not self._rngs or seed is not None:
            self._rngs = [self._rngs[i] if (s is None and self._rngs) else seeding.np_random(s)[0] for i, s in enumerate(seeds)]
        self.core.reset(np.ones(self.num_envs, dtype=bool), self._rngs, options)
        self._elapsed[:] = 0
        self._autoreset[:] = False
        return self.core.observation(), self._info()

    def step(self, actions: Any) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Step all sub-envs with actions of shape (N, 3), or (N, n_wheels) with wheels, autoresetting as configured."""
        if not self._rngs:
            raise ResetNeeded("reset() must be called before step().")
        a = _as_actions(actions, "actions")
        k = self.core.action_dim
        if a.shape != (self.num_envs, k):
            raise ValueError(f"actions must have shape ({self.num_envs}, {k}), got {a.shape}.")
        reward, terminated = self.core.step(a)
        reward = np.array(reward)  # the core's row is overwritten by the next step
        self._elapsed += 1
        truncated = np.zeros(self.num_envs, dtype=bool) if self.max_episode_steps is None else self._elapsed >= self.max_episode_steps
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            done_before = self._autoreset
            if np.any(done_before):
                self.core.reset(done_before, self._rngs)
                reward = np.where(done_before, 0.0, reward)
                terminated = terminated & ~done_before
                self._elapsed[done_before] = 0
                truncated = truncated & ~done_before
            self._autoreset = terminated | truncated
            return self.core.observation(), reward, terminated, truncated, self._info()
        done = terminated | truncated
        if not done.any():
            return self.core.observation(), reward, terminated, truncated, self._info()
        final_obs, final_info = self.core.observation(), self._info()
        self.core.reset(done, self._rngs)
        self._elapsed[done] = 0
        info = self._info()
        info["final_obs"], info["_final_obs"] = final_obs, done.copy()
        final_info.update({f"_{k}": done.copy() for k in list(final_info) if not k.startswith("_")})
        info["final_info"], info["_final_info"] = final_info, done.copy()
        return self.core.observation(), reward, terminated, truncated, info

    def _info(self) -> dict[str, Any]:
        return self.core.info(mask=np.ones(self.num_envs, dtype=bool))  # every entry, then its "_" mask

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """RGB frames of every sub-env (``rgb_array``), or a window of sub-env 0 (``human``)."""
        if self.render_mode is None:
            gym.logger.warn("render() was called without a render_mode; pass render_mode='rgb_array' to gym.make_vec.")
            return None
        if not self._rngs:  # set by the first reset(); before it the state is all zeros (as the single env)
            raise ResetNeeded("reset() must be called before render().")
        from attitude_gym.envs.rendering import Renderer

        if self._renderer is None:
            self._renderer = Renderer(self.render_mode, title=type(self).__name__, fps=self.metadata["render_fps"])
        if self.render_mode == "human":
            self._renderer.draw(self.core.render_state(0))
            return None
        return tuple(self._renderer.draw(self.core.render_state(i)) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Close the render window, if any (also for an env whose construction failed: gymnasium closes it on deletion)."""
        if getattr(self, "_renderer", None) is not None:
            self._renderer.close()
            self._renderer = None
