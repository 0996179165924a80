"""Validity checks for the AttitudeGym environments, to call from your own tests.

Changed a kwarg, a reward weight, or registered a variant of an env under your own
id? Check that it is still a valid Gymnasium env with one line of pytest::

    from attitude_gym import envs
    from attitude_gym.envs.validation import check_env_suite

    def test_my_variant():
        check_env_suite("AttitudeGym/OpNavPoint-v0", fov_deg=60.0, rate_weight=0.5)

:func:`check_env_suite` runs every check below; each is public and usable on its own:

* :func:`check_api`: Gymnasium's and Stable-Baselines3's env checkers, warnings as failures.
* :func:`check_determinism`: :func:`check_reproducible` (same seed and actions give
  the same trajectory bit for bit) and :func:`check_seeds_differ` (different seeds
  give different starts).
* :func:`check_action_handling`: :func:`check_action_clipping` (an out-of-range action
  acts as the clipped one) and :func:`check_nonfinite_actions_rejected` (NaN or
  infinite actions raise ``ValueError`` and leave the env untouched).
* :func:`check_bounds`: long rollouts with random, saturated and out-of-range
  actions from tumbling starts up to the edges of the accepted rates; observations,
  attitude, rates, rewards, torques and info stay finite and inside their bounds, and an
  episode whose rate leaves the RK4's accurate range ends with ``core.terminal_reward``.
* :func:`check_vector_matches_single`: the native vector env equals N single envs
  across autoresets, in either autoreset mode.

Every check raises :class:`EnvValidationError` (an ``AssertionError``, so pytest shows
it as a failed assertion) whose message names the broken property, the env id, the
step (0 is the observation returned by ``reset``) and the sub-env index.

Keyword arguments ``**env_kwargs`` go to both ``gymnasium.make`` and
``gymnasium.make_vec`` (so they must be env constructor arguments, or
``max_episode_steps``, which is honoured wherever a check does not need its own
episode length). Wrappers: the native vector env cannot be wrapped
(``vectorization_mode="vector_entry_point"`` refuses wrappers), so to check a
wrapped or otherwise modified env, register it under its own id with its own
``entry_point`` and ``vector_entry_point`` and pass that id.
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from attitude_gym.envs.core import LIMITS

__all__ = [
    "DEFAULT_ALLOWED_WARNINGS",
    "EnvValidationError",
    "check_action_clipping",
    "check_action_handling",
    "check_api",
    "check_bounds",
    "check_determinism",
    "check_env_suite",
    "check_nonfinite_actions_rejected",
    "check_reproducible",
    "check_seeds_differ",
    "check_vector_matches_single",
]

#: Regular expressions (``re.search`` on ``"Category: message"``) of warnings that
#: :func:`check_api` tolerates. Empty: today neither checker warns about these envs,
#: so any warning is a regression. Extend it per call with ``allowed_warnings``.
DEFAULT_ALLOWED_WARNINGS: tuple[str, ...] = ()

#: Initial body rate of the typical tumbling starts [rad/s] (25x the default ``max_initial_rate``); the
#: bounds check also starts tumbles at the edges of the accepted rates.
TUMBLE_RATE = 0.5

# Slack of the bound checks, relative to the bound: the MRP shadow switch keeps
# sigma.sigma <= 1 exactly, but a norm computed another way may exceed 1 by an ulp,
# and the reward's attitude term (a function of Phi = 4 atan|sigma_BR|) with it.
_REL_TOL = 1e-12


class EnvValidationError(AssertionError):
    """A validity check failed.

    Attributes:
        property: the broken property, e.g. ``"observation in observation_space"``.
        env_id: the checked environment id.
        step: env steps taken when it broke (0: the observation from ``reset``), or ``None``.
        sub_env: index of the sub-env (0 for a single env), or ``None`` if not specific to one.
        detail: what was observed.
    """

    def __init__(self, property: str, env_id: str, *, step: int | None = None, sub_env: int | None = None, detail: str = "") -> None:
        self.property = property
        self.env_id = env_id
        self.step = step
        self.sub_env = sub_env
        self.detail = detail
        where = []
        if step is not None:
            where.append(f"step {step}")
        if sub_env is not None:
            where.append(f"sub-env {sub_env}")
        location = f" at {', '.join(where)}" if where else ""
        super().__init__(f"[{env_id}] {property} violated{location}: {detail}" if detail else f"[{env_id}] {property} violated{location}")


# ----------------------------------------------------------------------- helpers
def _split_episode_steps(env_kwargs: Mapping[str, Any]) -> tuple[int | None, dict[str, Any]]:
    """Separate a user ``max_episode_steps`` from the env constructor kwargs."""
    kwargs = dict(env_kwargs)
    return kwargs.pop("max_episode_steps", None), kwargs


def _make_single(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int | None = None) -> Any:
    """``gym.make`` with registered wrappers; ``max_episode_steps`` overrides the user's and the spec's."""
    user_steps, kwargs = _split_episode_steps(env_kwargs)
    steps = user_steps if max_episode_steps is None else max_episode_steps
    return gym.make(env_id, max_episode_steps=steps, **kwargs)


def _make_vector(
    env_id: str,
    num_envs: int,
    env_kwargs: Mapping[str, Any],
    max_episode_steps: int | None = None,
    autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP,
) -> Any:
    """The native vector env; ``max_episode_steps`` overrides the user's and the spec's."""
    user_steps, kwargs = _split_episode_steps(env_kwargs)
    steps = user_steps if max_episode_steps is None else max_episode_steps
    if steps is not None:
        kwargs["max_episode_steps"] = steps
    if autoreset_mode is not AutoresetMode.NEXT_STEP:  # the default; a custom vector env need not take the argument
        kwargs["autoreset_mode"] = autoreset_mode
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


def _core(env: Any) -> Any:
    """The batched simulation core behind a (wrapped) single or vector env."""
    return env.unwrapped.core


def _numeric_leaves(info: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, NDArray[Any]]]:
    """``(dotted key, array)`` of every numeric or boolean entry of ``info``, nested dicts and dataclasses included.

    Vector-env masks (keys starting with ``_``) and non-numeric objects are skipped.
    """
    for key, value in info.items():
        if key.startswith("_"):
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from _numeric_leaves(value, f"{name}.")
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            yield from _numeric_leaves({f.name: getattr(value, f.name) for f in dataclasses.fields(value)}, f"{name}.")
        else:
            arr = np.asarray(value)
            if arr.dtype.kind in "biufc":
                yield name, arr


def _first_bad(bad: NDArray[np.bool_]) -> int:
    """Index of the first sub-env flagged in ``bad`` (shape ``(N, ...)``)."""
    return int(np.flatnonzero(bad.reshape(bad.shape[0], -1).any(axis=1))[0])


def _as_batch(info: Mapping[str, Any]) -> dict[str, NDArray[Any]]:
    """A single env's info as a batch of one: its numeric leaves with a leading axis of 1."""
    return {key: value[None] for key, value in _numeric_leaves(info)}


def _actions(rng: np.random.Generator, n_steps: int, num_envs: int, scale: float = 2.0, dim: int = 3) -> NDArray[np.float32]:
    """Random actions ``(n_steps, num_envs, dim)`` in ``[-scale, scale]``: with the default, about half are out of range."""
    return rng.uniform(-scale, scale, (n_steps, num_envs, dim)).astype(np.float32)


def _action_dim(env_id: str, env_kwargs: Mapping[str, Any]) -> int:
    """Length of one action of the configuration: 3 (body torque) or the number of reaction wheels."""
    env = _make_vector(env_id, 1, env_kwargs)
    try:
        return int(env.single_action_space.shape[0])
    finally:
        env.close()


#: Action patterns of :func:`check_bounds`, assigned to sub-envs cyclically.
_PATTERNS = ("uniform [-1, 1]", "uniform [-5, 5]", "random signs +-1", "random signs +-5", "constant +1", "constant -5")


def _stress_actions(rng: np.random.Generator, num_envs: int, dim: int = 3) -> NDArray[np.float32]:
    """One step of actions ``(num_envs, dim)``, sub-env i following ``_PATTERNS[i % 6]``."""
    u = rng.uniform(-1.0, 1.0, (num_envs, dim))
    s = np.where(rng.uniform(size=(num_envs, dim)) < 0.5, -1.0, 1.0)
    candidates = np.stack([u, 5.0 * u, s, 5.0 * s, np.ones_like(u), -5.0 * np.ones_like(u)])
    return candidates[np.arange(num_envs) % len(_PATTERNS), np.arange(num_envs)].astype(np.float32)


def _tumbling_rates(rng: np.random.Generator, num_envs: int, rate: float) -> NDArray[np.float64]:
    """Body rates ``(num_envs, 3)`` of magnitude ``rate`` [rad/s] about random axes."""
    w = rng.standard_normal((num_envs, 3))
    return rate * w / np.linalg.norm(w, axis=1, keepdims=True)


# --------------------------------------------------------------------------- API
def check_api(
    env_id: str,
    *,
    allowed_warnings: Iterable[str] = DEFAULT_ALLOWED_WARNINGS,
    skip_render_check: bool = True,
    **env_kwargs: Any,
) -> None:
    """Run Gymnasium's and Stable-Baselines3's env checkers, with warnings as failures.

    Gymnasium's ``check_env`` runs on ``env.unwrapped`` (as it asks), SB3's
    ``check_env`` on the env as ``gymnasium.make`` returns it (with its wrappers, as
    SB3 trains on it). Any warning emitted meanwhile (Gymnasium's logger warnings,
    SB3's ``UserWarning``, numpy ``RuntimeWarning``) fails the check unless it
    matches a pattern of ``allowed_warnings``.

    Args:
        env_id: registered environment id.
        allowed_warnings: regular expressions searched in ``"Category: message"``
            of each warning; a match tolerates it.
        skip_render_check: skip the checkers' render checks. On by default: Gymnasium's
            render check makes the env in every declared render mode, ``"human"``
            included, which opens a window.
        **env_kwargs: env constructor arguments (and ``max_episode_steps``).

    Raises:
        EnvValidationError: a checker failed or warned.
    """
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    patterns = [re.compile(p) for p in allowed_warnings]
    checkers: list[tuple[str, Callable[[], None]]] = []
    gym_env = _make_single(env_id, env_kwargs)
    sb3_env = _make_single(env_id, env_kwargs)
    checkers.append(("gymnasium check_env", lambda: gym_check_env(gym_env.unwrapped, skip_render_check=skip_render_check)))
    checkers.append(("stable_baselines3 check_env", lambda: sb3_check_env(sb3_env, warn=True, skip_render_check=skip_render_check)))
    try:
        for name, run in checkers:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    run()
                except Exception as exc:
                    raise EnvValidationError(f"API ({name} passes)", env_id, detail=f"{type(exc).__name__}: {exc}") from exc
            for w in caught:
                text = f"{w.category.__name__}: {w.message}"
                if not any(p.search(text) for p in patterns):
                    raise EnvValidationError(f"API ({name} passes without warnings)", env_id, detail=f"{text} ({w.filename}:{w.lineno})")
    finally:
        gym_env.close()
        sb3_env.close()


# ------------------------------------------------------------------- determinism
def _differing_sub_env(x: NDArray[Any], y: NDArray[Any], num_envs: int | None) -> int | None:
    """The first sub-env where batched ``x`` and ``y`` differ (0 for a single env, ``None`` if unknown)."""
    if num_envs is None:
        return 0
    if x.shape != y.shape or x.shape[:1] != (num_envs,):
        return None
    return _first_bad(~((x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind in "fc" else x == y))


def _assert_same(prop: str, env_id: str, step: int, a: tuple[Any, ...], b: tuple[Any, ...], num_envs: int | None) -> None:
    """Bit-for-bit equality of two ``(obs, reward, terminated, truncated, info)`` or ``(obs, info)`` tuples.

    ``num_envs`` is the number of sub-envs of a vector env's batched output, ``None`` for a single env.
    """
    names = ("obs", "reward", "terminated", "truncated") if len(a) == 5 else ("obs",)
    pairs = [(name, np.asarray(x), np.asarray(y)) for name, x, y in zip(names, a[:-1], b[:-1], strict=True)]
    leaves_a, leaves_b = dict(_numeric_leaves(a[-1])), dict(_numeric_leaves(b[-1]))
    if leaves_a.keys() != leaves_b.keys():
        raise EnvValidationError(f"{prop}: identical info keys", env_id, step=step, detail=f"{sorted(leaves_a)} != {sorted(leaves_b)}")
    pairs += [(f"info[{key!r}]", x, leaves_b[key]) for key, x in leaves_a.items()]
    for name, x, y in pairs:
        if x.shape != y.shape or x.dtype != y.dtype or not np.array_equal(x, y, equal_nan=x.dtype.kind in "fc"):
            raise EnvValidationError(
                f"{prop}: identical {name}", env_id, step=step, sub_env=_differing_sub_env(x, y, num_envs), detail=f"{x!r} != {y!r}"
            )


def check_reproducible(env_id: str, *, n_steps: int = 40, seed: int = 0, **env_kwargs: Any) -> None:
    """Same seed and same actions give the same trajectory, bit for bit, single and vector env.

    Compares observations, rewards, ``terminated``, ``truncated`` and every numeric
    info entry with exact equality, for:

    * two single envs reset with ``seed`` and fed the same actions (half of them out
      of range), over two episodes of ``n_steps // 2`` steps, the second begun by an
      unseeded ``reset()`` (which must continue the seeded generator);
    * the first env reset with ``seed`` again after that, which must replay the first
      episode (no state leaks from an earlier episode);
    * two vector envs of 2 sub-envs over the same ``n_steps``, crossing an autoreset.

    Args:
        env_id: registered environment id.
        n_steps: steps per rollout, >= 4.
        seed: reset seed.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: two trajectories differ.
        ValueError: ``n_steps`` < 4.
    """
    if n_steps < 4:
        raise ValueError(f"n_steps must be >= 4 to cover two episodes, got {n_steps}.")
    episode = n_steps // 2
    actions = _actions(np.random.default_rng(seed), n_steps, 2, dim=_action_dim(env_id, env_kwargs))
    prop = "determinism (same seed and actions, same trajectory)"

    def rollout(env: gym.Env[Any, Any]) -> list[tuple[int, tuple[Any, ...]]]:
        """``(steps taken so far, output)`` of the seeded reset, every step and the mid-rollout reset."""
        out: list[tuple[int, tuple[Any, ...]]] = [(0, env.reset(seed=seed))]
        for t in range(n_steps):
            if t == episode:
                out.append((t, env.reset()))
            out.append((t + 1, env.step(actions[t, 0])))
        return out

    env_a, env_b = _make_single(env_id, env_kwargs, episode), _make_single(env_id, env_kwargs, episode)
    try:
        first, second = rollout(env_a), rollout(env_b)
        for (step, x), (_, y) in zip(first, second, strict=True):
            _assert_same(prop, env_id, step, x, y, None)
        replay = rollout(env_a)
        for (step, x), (_, y) in zip(first, replay, strict=True):
            _assert_same("determinism (a seeded reset replays the first episode)", env_id, step, x, y, None)
    finally:
        env_a.close()
        env_b.close()

    vec_a, vec_b = _make_vector(env_id, 2, env_kwargs, episode), _make_vector(env_id, 2, env_kwargs, episode)
    try:
        _assert_same(prop + " [vector env]", env_id, 0, vec_a.reset(seed=seed), vec_b.reset(seed=seed), 2)
        for t in range(n_steps):
            _assert_same(prop + " [vector env]", env_id, t + 1, vec_a.step(actions[t]), vec_b.step(actions[t]), 2)
    finally:
        vec_a.close()
        vec_b.close()


def check_seeds_differ(env_id: str, *, seed: int = 0, num_envs: int = 4, **env_kwargs: Any) -> None:
    """Different seeds give different starts: single envs seeded ``seed`` and ``seed + 1``, and the sub-envs of a vector env.

    A start differs when the observation or the attitude ``core.sigma_BN`` differs.

    Args:
        env_id: registered environment id.
        seed: the first seed.
        num_envs: sub-envs of the vector env, >= 2; all pairs must differ.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: two different seeds gave the same start.
    """
    env = _make_single(env_id, env_kwargs)
    try:
        starts = []
        for s in (seed, seed + 1):
            obs, _ = env.reset(seed=s)
            starts.append((np.array(obs), _core(env).sigma_BN[0].copy()))
    finally:
        env.close()
    if np.array_equal(starts[0][0], starts[1][0]) or np.array_equal(starts[0][1], starts[1][1]):
        raise EnvValidationError(
            "seeding (different seeds, different starts)",
            env_id,
            step=0,
            sub_env=0,
            detail=f"seeds {seed} and {seed + 1} gave obs {starts[0][0]}",
        )
    vec = _make_vector(env_id, num_envs, env_kwargs)
    try:
        obs, _ = vec.reset(seed=seed)
        sigma = _core(vec).sigma_BN.copy()
    finally:
        vec.close()
    for i in range(num_envs):
        for j in range(i + 1, num_envs):
            if np.array_equal(obs[i], obs[j]) or np.array_equal(sigma[i], sigma[j]):
                raise EnvValidationError(
                    "seeding (sub-envs seeded seed + i start differently)",
                    env_id,
                    step=0,
                    sub_env=j,
                    detail=f"sub-envs {i} and {j} start alike",
                )


def check_determinism(env_id: str, *, n_steps: int = 40, seed: int = 0, **env_kwargs: Any) -> None:
    """:func:`check_reproducible` and :func:`check_seeds_differ`.

    Args:
        env_id: registered environment id.
        n_steps: steps per rollout of :func:`check_reproducible`.
        seed: reset seed.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: same seeds diverged or different seeds coincided.
    """
    check_reproducible(env_id, n_steps=n_steps, seed=seed, **env_kwargs)
    check_seeds_differ(env_id, seed=seed, **env_kwargs)


# ----------------------------------------------------------------------- actions
def check_action_clipping(env_id: str, *, n_steps: int = 20, seed: int = 0, **env_kwargs: Any) -> None:
    """An out-of-range action acts exactly as the same action clipped to ``[-1, 1]``.

    Two single envs with the same seed, one fed actions in ``[-5, 5]``, the other
    the same actions clipped, must give identical trajectories; and every reported
    ``info["torque_B"]`` must equal the clipped action times the spacecraft's torque
    limit ``core.max_torque`` [N m]. With reaction wheels, ``info["wheel_torques"]`` must equal
    the clipped action times ``wheel_max_torque`` while the wheel stays below its speed limit,
    and otherwise be that or less in magnitude with the same sign (the speed limit zeroes it).

    Args:
        env_id: registered environment id.
        n_steps: steps of the rollout.
        seed: reset seed.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: the out-of-range action was not clipped.
    """
    raw = _actions(np.random.default_rng(seed), n_steps, 1, scale=5.0, dim=_action_dim(env_id, env_kwargs))[:, 0]
    clipped = np.clip(raw, -1.0, 1.0)
    env_raw, env_clip = _make_single(env_id, env_kwargs, n_steps + 1), _make_single(env_id, env_kwargs, n_steps + 1)
    try:
        _assert_same("action clipping", env_id, 0, env_raw.reset(seed=seed), env_clip.reset(seed=seed), None)
        core = _core(env_raw)
        delay = int(core.episode_uncertainty["control_delay"][0])  # step t applies the action of step t - delay (zero before)
        applied = np.concatenate([np.zeros((delay, clipped.shape[1]), dtype=clipped.dtype), clipped])
        for t in range(n_steps):
            speeds_before = np.array(core.wheel_speeds[0])
            out_raw = env_raw.step(raw[t])
            _assert_same("action clipping (out-of-range action = clipped action)", env_id, t + 1, out_raw, env_clip.step(clipped[t]), None)
            if core.wheels is not None:
                _check_wheel_clipping(env_id, t + 1, core, applied[t] * core.wheel_available[0], speeds_before, out_raw[4])
                continue
            expected = applied[t].astype(np.float64) * core.max_torque[0]
            misaligned = core.uncertainty.misalignment > 0.0
            if misaligned:  # the body torque is R times the commanded one
                expected = core.episode_uncertainty["torque_misalignment"][0] @ expected
            same = np.allclose(out_raw[4]["torque_B"], expected, rtol=0.0, atol=_REL_TOL * float(np.max(core.max_torque[0])))
            if not (same if misaligned else np.array_equal(out_raw[4]["torque_B"], expected)):
                raise EnvValidationError(
                    "action clipping (info['torque_B'] = clip(action) * max_torque)",
                    env_id,
                    step=t + 1,
                    sub_env=0,
                    detail=f"action {raw[t]}, torque_B {out_raw[4]['torque_B']} != {expected}",
                )
    finally:
        env_raw.close()
        env_clip.close()


def _check_wheel_clipping(env_id: str, step: int, core: Any, clipped: NDArray[Any], before: NDArray[Any], info: Mapping[str, Any]) -> None:
    """``info["wheel_torques"]`` is ``clip(action) * wheel_max_torque``, or less (same sign) near the speed limit."""
    expected = clipped.astype(np.float64) * core.wheels.max_torque
    applied = np.asarray(info["wheel_torques"])
    below = np.maximum(np.abs(before), np.abs(np.asarray(info["wheel_speeds"]))) < core.wheels.max_speed * (1.0 - 1e-3)
    tol = _REL_TOL * core.wheels.max_torque
    exact = np.abs(applied - expected) <= tol
    limited = (np.abs(applied) <= np.abs(expected) + tol) & (applied * expected >= 0.0)
    if not np.all(np.where(below, exact, limited)):
        raise EnvValidationError(
            "action clipping (info['wheel_torques'] = clip(action) * wheel_max_torque below the speed limit)",
            env_id,
            step=step,
            sub_env=0,
            detail=f"action {clipped}, wheel_torques {applied} vs {expected}, speeds {before} -> {info['wheel_speeds']}",
        )


def check_nonfinite_actions_rejected(env_id: str, *, seed: int = 0, **env_kwargs: Any) -> None:
    """NaN and infinite actions raise ``ValueError`` in the single and the vector env, and leave the state unchanged.

    Args:
        env_id: registered environment id.
        seed: reset seed.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: a non-finite action was accepted or changed the state.
    """
    bad_values = (np.nan, np.inf, -np.inf)
    env = _make_single(env_id, env_kwargs)
    vec = _make_vector(env_id, 2, env_kwargs)
    try:
        env.reset(seed=seed)
        vec.reset(seed=seed)
        for target, shape, label, sub_env in (
            (env, env.action_space.shape, "single env", 0),
            (vec, vec.action_space.shape, "vector env", 1),
        ):
            core = _core(target)
            for value in bad_values:
                action = np.zeros(shape, dtype=np.float32)
                action.flat[-1] = value
                before = (core.sigma_BN.copy(), core.omega_BN_B.copy(), core.time.copy())
                try:
                    target.step(action)
                except ValueError:
                    pass
                else:
                    raise EnvValidationError(
                        f"non-finite actions raise ValueError [{label}]",
                        env_id,
                        step=1,
                        sub_env=sub_env,
                        detail=f"action {action} accepted",
                    )
                after = (core.sigma_BN, core.omega_BN_B, core.time)
                if not all(np.array_equal(x, y) for x, y in zip(before, after, strict=True)):
                    raise EnvValidationError(
                        f"a rejected action leaves the state unchanged [{label}]",
                        env_id,
                        step=1,
                        sub_env=sub_env,
                        detail=f"action {action}",
                    )
    finally:
        env.close()
        vec.close()


def check_action_handling(env_id: str, *, seed: int = 0, **env_kwargs: Any) -> None:
    """:func:`check_action_clipping` and :func:`check_nonfinite_actions_rejected`.

    Args:
        env_id: registered environment id.
        seed: reset seed.
        **env_kwargs: env constructor arguments.

    Raises:
        EnvValidationError: an action was mishandled.
    """
    check_action_clipping(env_id, seed=seed, **env_kwargs)
    check_nonfinite_actions_rejected(env_id, seed=seed, **env_kwargs)


# ------------------------------------------------------------------------ bounds
def _rate_edges(core: Any) -> tuple[float, float]:
    """(edge of the reset rates, edge of ``max_initial_rate``) [rad/s] of ``core``'s ``dt`` (``envs.core.LIMITS``)."""
    return LIMITS["rate_dt"] / core.dt, LIMITS["commanded_rate_dt"] / core.dt


def _check_step_bounds(
    env_id: str,
    step: int,
    obs: NDArray[Any],
    reward: NDArray[Any] | None,
    terminated: NDArray[Any] | None,
    info: Mapping[str, Any],
    observation_space: gym.spaces.Box,
    core: Any,
    reward_range: tuple[float, float],
) -> None:
    """Bounds of one batched step: obs ``(N, d)``, reward and terminated ``(N,)`` (``None`` at reset), info of ``(N, ...)`` arrays."""
    n = obs.shape[0]

    def fail(prop: str, bad: NDArray[np.bool_], what: NDArray[Any]) -> None:
        i = _first_bad(bad)
        raise EnvValidationError(prop, env_id, step=step, sub_env=i, detail=f"{what[i]!r}")

    if obs.dtype != observation_space.dtype or obs.shape[1:] != observation_space.shape:
        raise EnvValidationError(
            "observation dtype and shape",
            env_id,
            step=step,
            detail=f"{obs.dtype}{obs.shape[1:]}, expected {observation_space.dtype}{observation_space.shape}",
        )
    finite = np.isfinite(obs)
    if not finite.all():
        fail("observation finite", ~finite, obs)
    outside = (obs < observation_space.low) | (obs > observation_space.high)
    if outside.any():
        fail("observation in observation_space", outside, obs)
    sigma_norm = np.linalg.norm(core.sigma_BN, axis=1)
    if not np.all(sigma_norm <= 1.0 + _REL_TOL):  # also catches NaN
        fail("attitude |core.sigma_BN| <= 1 (shadow set switch)", ~(sigma_norm <= 1.0 + _REL_TOL), core.sigma_BN)
    inside = np.linalg.norm(core.omega_BN_B, axis=1) * core.dt <= LIMITS["rate_dt"] * (1.0 + _REL_TOL)  # False for NaN
    if not np.all(inside):
        fail(f"rate in the RK4's accurate range |core.omega_BN_B| dt <= {LIMITS['rate_dt']}", ~inside, core.omega_BN_B)
    if reward is not None:
        lo, hi = reward_range
        tol = _REL_TOL * max(1.0, abs(lo), abs(hi))
        r = np.asarray(reward, dtype=np.float64)
        ended = np.asarray(terminated, dtype=bool).reshape(n)
        if not np.all(np.isfinite(r)):
            fail("reward finite", ~np.isfinite(r), r)
        out_of_range = np.asarray(core.out_of_range).reshape(n)
        if np.any(out_of_range & ~ended):
            fail("terminated where the rate left the accurate range (core.out_of_range)", out_of_range & ~ended, r)
        terminal = ended & (r == core.terminal_reward)
        if np.any(out_of_range & ~terminal):
            prop = f"reward core.terminal_reward ({core.terminal_reward:g}) where the rate left the accurate range"
            fail(prop, out_of_range & ~terminal, r)
        outside = ((r < lo - tol) | (r > hi + tol)) & ~terminal
        if np.any(outside):
            fail(f"reward in core.reward_range {reward_range}", outside, r)
    for key, value in _numeric_leaves(info):
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            if value.shape[:1] != (n,):
                raise EnvValidationError(f"info[{key!r}] finite", env_id, step=step, detail=f"{value!r}")
            fail(f"info[{key!r}] finite", ~np.isfinite(value), value)
    torque = np.asarray(info["torque_B"]).reshape(n, 3)
    if core.wheels is not None:  # the wheels' body torque, at most sum_i |g_i| u_max_i per axis, and each motor's limit
        wheel_torques = np.asarray(info["wheel_torques"]).reshape(n, core.n_wheels)
        over = np.abs(wheel_torques) > core.wheels.max_torque * (1.0 + _REL_TOL)
        if over.any():
            fail("|info['wheel_torques']| <= wheel_max_torque (actions clipped)", over, wheel_torques)
        limit = np.einsum("nwk,w->nk", np.abs(core.wheel_axes), core.wheels.max_torque)
        over = np.abs(torque) > limit * (1.0 + _REL_TOL)
        if over.any():
            fail("|info['torque_B']| <= sum_i |g_i| wheel_max_torque_i", over, torque)
        return
    limit = np.einsum("nij,nj->ni", np.abs(core.episode_uncertainty["torque_misalignment"]), core.max_torque)  # |R| u_max
    over = np.abs(torque) > limit * (1.0 + _REL_TOL)
    if over.any():
        fail("|info['torque_B']| <= |R| core.max_torque (actions clipped; R the misalignment, I without)", over, torque)


def _vector_bounds_rollout(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    num_envs: int,
    n_steps: int,
    seed: int,
    reward_range: tuple[float, float] | None,
    max_episode_steps: int | None = None,
    reset_rates: Callable[[Any], NDArray[np.float64]] | None = None,
) -> None:
    """``n_steps`` steps of ``num_envs`` sub-envs under :func:`_stress_actions`, each checked by :func:`_check_step_bounds`.

    ``reset_rates(core)``, if given, gives the initial rates ``(num_envs, 3)`` of the first reset.
    """
    rng = np.random.default_rng(seed)
    vec = _make_vector(env_id, num_envs, env_kwargs, max_episode_steps)
    try:
        core = _core(vec)
        bounds = core.reward_range if reward_range is None else reward_range
        obs, info = vec.reset(seed=seed, options=None if reset_rates is None else {"omega_BN_B": reset_rates(core)})
        _check_step_bounds(env_id, 0, obs, None, None, info, vec.single_observation_space, core, bounds)
        for t in range(1, n_steps + 1):
            obs, reward, terminated, truncated, info = vec.step(_stress_actions(rng, num_envs, vec.single_action_space.shape[0]))
            if np.asarray(terminated).dtype != np.bool_ or np.asarray(truncated).dtype != np.bool_:
                raise EnvValidationError(
                    "terminated and truncated are bool arrays", env_id, step=t, detail=f"{terminated!r}, {truncated!r}"
                )
            _check_step_bounds(env_id, t, obs, reward, terminated, info, vec.single_observation_space, core, bounds)
    finally:
        vec.close()


def _single_bounds_rollout(
    env_id: str, env_kwargs: Mapping[str, Any], n_steps: int, seed: int, reward_range: tuple[float, float] | None, tumble_rate: float
) -> None:
    """180 deg off starts (``|sigma_BN| = 1``) under bang-bang +-5 actions, through ``gymnasium.make``'s wrappers.

    The episodes start tumbling in turn at the edge of the accurate range and at ``tumble_rate`` (at most that edge).
    """
    rng = np.random.default_rng(seed)
    env = _make_single(env_id, env_kwargs)
    try:
        core = _core(env)
        bounds = core.reward_range if reward_range is None else reward_range
        edge = _rate_edges(core)[0]
        episode = 0

        def reset(t: int, **kwargs: Any) -> None:
            rate = edge if episode % 2 == 0 else min(tumble_rate, edge)
            options = {"sigma_BN": np.array([0.0, 1.0, 0.0]), "omega_BN_B": _tumbling_rates(rng, 1, rate)[0]}
            obs, info = env.reset(options=options, **kwargs)
            _check_step_bounds(env_id, t, np.asarray(obs)[None], None, None, _as_batch(info), env.observation_space, core, bounds)

        reset(0, seed=seed)
        for t in range(1, n_steps + 1):
            sign = np.where(rng.uniform(size=env.action_space.shape) < 0.5, -5.0, 5.0)
            obs, reward, terminated, truncated, info = env.step(sign.astype(np.float32))
            if not isinstance(reward, float) or not isinstance(terminated, bool) or not isinstance(truncated, bool):
                raise EnvValidationError(
                    "single-env step returns (obs, float, bool, bool, dict)",
                    env_id,
                    step=t,
                    sub_env=0,
                    detail=f"{type(reward).__name__}, {type(terminated).__name__}, {type(truncated).__name__}",
                )
            batch = (np.asarray(obs)[None], np.array([reward]), np.array([terminated]), _as_batch(info))
            _check_step_bounds(env_id, t, *batch, env.observation_space, core, bounds)
            if terminated or truncated:
                episode += 1
                reset(t)
    finally:
        env.close()


def check_bounds(
    env_id: str,
    *,
    n_steps: int = 10_000,
    num_envs: int = 16,
    single_env_steps: int = 100,
    tumble_rate: float = TUMBLE_RATE,
    seed: int = 0,
    reward_range: tuple[float, float] | None = None,
    **env_kwargs: Any,
) -> None:
    """Long rollouts under random, saturated and out-of-range actions from tumbles up to the edges of the accepted rates.

    The edges (``envs.core.LIMITS``, for the env's ``dt``): a reset rate may reach the RK4's accurate
    range ``0.5 / dt``, beyond which an episode ends; ``max_initial_rate`` may reach ``0.25 / dt``.
    To stay fast, the ``n_steps`` env steps are taken on the native vector env
    (one step of ``num_envs`` sub-envs costs about what one single-env step costs):
    two rollouts of ``num_envs`` sub-envs x ``ceil(n_steps / (2 num_envs))`` steps
    (16 x 313 for the defaults), plus a short single-env rollout through
    ``gymnasium.make``'s wrappers:

    1. the env as configured, its sub-envs starting to tumble about random axes
       (``reset(options={"omega_BN_B": ...})``): the even ones at ``tumble_rate`` [rad/s] (at most
       the edge), the odd ones at rates spread evenly up to the edge ``0.5 / dt``, the last odd one
       on it; registered episode length (later episodes start from the env's own sampling);
    2. the env with ``max_initial_rate`` at its edge ``0.25 / dt`` (every start, autoresets
       included, tumbles) and episodes a third of the rollout long, so that it crosses at
       least two autoresets;
    3. ``single_env_steps`` steps of a single env started 180 deg off
       (``sigma_BN = (0, 1, 0)``, on the shadow-set boundary), tumbling at the edge ``0.5 / dt``
       and at ``tumble_rate`` in turn, under random-sign actions of magnitude 5.

    Sub-env i of the vector rollouts follows action pattern ``i % 6``: uniform in
    [-1, 1], uniform in [-5, 5], random signs +-1, random signs +-5, constant +1,
    constant -5 (the constant ones spin the spacecraft up for the whole episode, until
    its rate leaves the accurate range and the episode ends).

    After every reset and step: the observation has the space's dtype and shape, is
    finite and inside ``observation_space``; ``|core.sigma_BN| <= 1``; the rate is inside the
    accurate range, ``|core.omega_BN_B| dt <= 0.5``; the reward is finite and inside
    ``core.reward_range``, except on a terminating step, whose reward may be (and where the rate
    left the accurate range, ``core.out_of_range``, must be, with ``terminated``)
    ``core.terminal_reward``; every numeric info entry is finite; ``|info["torque_B"]| <=
    core.max_torque``; ``terminated``/``truncated`` are bools. The bounds allow a relative
    round-off of 1e-12.

    Args:
        env_id: registered environment id.
        n_steps: total env steps of the two vector rollouts.
        num_envs: sub-envs of the vector rollouts, >= 2.
        single_env_steps: steps of the single-env rollout (0 to skip it).
        tumble_rate: initial body rate of the typical tumbling starts [rad/s]; above the edge
            ``0.5 / dt`` it is taken at the edge.
        seed: seed of the resets and of the actions.
        reward_range: expected reward bounds; ``None`` reads ``core.reward_range``.
        **env_kwargs: env constructor arguments (and ``max_episode_steps``, which rollout 1 uses).

    Raises:
        EnvValidationError: a bound was violated.
        ValueError: ``n_steps`` too small for two rollouts of 3 steps, or ``num_envs`` < 2.
    """
    steps = -(-n_steps // (2 * num_envs))
    if num_envs < 2:
        raise ValueError(f"num_envs must be at least 2 (typical and edge tumbles), got {num_envs}.")
    if steps < 3:
        raise ValueError(f"n_steps ({n_steps}) must be at least 6 * num_envs ({6 * num_envs}).")
    directions = _tumbling_rates(np.random.default_rng([seed, 1]), num_envs, 1.0)

    def reset_rates(core: Any) -> NDArray[np.float64]:
        edge = _rate_edges(core)[0]
        n_odd = num_envs // 2
        rates = np.array([min(tumble_rate, edge) if i % 2 == 0 else edge * (i // 2 + 1) / n_odd for i in range(num_envs)])
        return directions * rates[:, None]

    _vector_bounds_rollout(env_id, env_kwargs, num_envs, steps, seed, reward_range, reset_rates=reset_rates)
    _, kwargs = _split_episode_steps(env_kwargs)
    probe = _make_vector(env_id, 1, kwargs)
    try:
        kwargs["max_initial_rate"] = _rate_edges(_core(probe))[1]
    finally:
        probe.close()
    _vector_bounds_rollout(env_id, kwargs, num_envs, steps, seed + 1, reward_range, max_episode_steps=max(1, steps // 3))
    if single_env_steps > 0:
        _single_bounds_rollout(env_id, env_kwargs, single_env_steps, seed, reward_range, tumble_rate)


# --------------------------------------------------------------- vector vs single
def _assert_close(prop: str, env_id: str, step: int, sub_env: int, x: Any, y: Any, atol: float) -> None:
    """``x`` (vector env) and ``y`` (single env) agree: booleans exactly, numbers to ``atol``."""
    xa, ya = np.asarray(x), np.asarray(y)
    if xa.shape != ya.shape:
        raise EnvValidationError(prop, env_id, step=step, sub_env=sub_env, detail=f"shape {xa.shape} (vector) != {ya.shape} (single)")
    if xa.dtype.kind == "b" or ya.dtype.kind == "b":
        if not np.array_equal(xa, ya):
            raise EnvValidationError(prop, env_id, step=step, sub_env=sub_env, detail=f"vector {xa} != single {ya}")
        return
    diff = np.abs(xa.astype(np.float64) - ya.astype(np.float64))
    if not np.all(diff <= atol):  # also catches NaN
        raise EnvValidationError(
            prop,
            env_id,
            step=step,
            sub_env=sub_env,
            detail=f"vector {np.array2string(xa, precision=17)} != single {np.array2string(ya, precision=17)} "
            f"(max |diff| {np.max(diff):.3g}, atol {atol:g})",
        )


def _assert_info_close(
    prop: str, env_id: str, step: int, sub_env: int, vinfo: Mapping[str, Any], sinfo: Mapping[str, Any], atol: float
) -> None:
    """Every numeric entry ``vinfo[key][sub_env]`` of the vector info equals the single env's ``sinfo[key]`` to ``atol``."""
    skip = {"final_obs", "final_info"}
    vleaves = {k: v for k, v in _numeric_leaves(vinfo) if k.split(".")[0] not in skip}
    sleaves = dict(_numeric_leaves(sinfo))
    if vleaves.keys() != sleaves.keys():
        raise EnvValidationError(
            f"{prop}: same info keys", env_id, step=step, sub_env=sub_env, detail=f"{sorted(vleaves)} != {sorted(sleaves)}"
        )
    for key, value in vleaves.items():
        _assert_close(f"{prop}: info[{key!r}]", env_id, step, sub_env, value[sub_env], sleaves[key], atol)


def check_vector_matches_single(
    env_id: str,
    *,
    num_envs: int = 4,
    n_steps: int = 25,
    max_episode_steps: int = 8,
    seed: int = 0,
    autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    atol: float = 1e-12,
    **env_kwargs: Any,
) -> None:
    """The native vector env equals ``num_envs`` single envs, sub-env i seeded ``seed + i``, across autoresets.

    Both get the same actions (half of them out of range) and episodes of
    ``max_episode_steps`` (passed to ``gymnasium.make`` and ``gymnasium.make_vec``),
    so the rollout crosses ``n_steps // (max_episode_steps + 1)`` autoresets. The
    single envs replay the vector env's autoreset:

    * ``NEXT_STEP``: the step after an episode ends is, for that sub-env, a
      ``reset()`` (unseeded, continuing its generator): the reset observation and
      info, reward 0, not terminated, not truncated; the action is ignored.
    * ``SAME_STEP``: the ending step's observation and info must appear in
      ``info["final_obs"][i]`` and ``info["final_info"]`` (flagged by
      ``info["_final_obs"][i]``), and the returned observation and info are the
      single env's ``reset()``.

    Observations, rewards and numeric info entries (``info[key][i]``) must agree to
    ``atol``; ``terminated`` and ``truncated`` exactly.

    Args:
        env_id: registered environment id.
        num_envs: number of sub-envs N.
        n_steps: vector steps; the rollout must cross an autoreset, so with no
            termination ``n_steps > max_episode_steps + 1``.
        max_episode_steps: episode length of both envs.
        seed: vector reset seed; single env i is reset with ``seed + i``.
        autoreset_mode: ``"NextStep"`` or ``"SameStep"`` (or the enum).
        atol: absolute tolerance of the float comparisons.
        **env_kwargs: env constructor arguments (a ``max_episode_steps`` here is ignored).

    Raises:
        EnvValidationError: vector and single envs disagree.
        ValueError: no autoreset happened in the rollout (too short), or the mode is not supported.
    """
    mode = AutoresetMode(autoreset_mode)
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}.")
    prop = f"vector env ({mode.value}) matches single envs"
    vec = _make_vector(env_id, num_envs, env_kwargs, max_episode_steps, mode)
    actions = _actions(np.random.default_rng(seed), n_steps, num_envs, dim=vec.single_action_space.shape[0])
    singles = [_make_single(env_id, env_kwargs, max_episode_steps) for _ in range(num_envs)]
    try:
        vobs, vinfo = vec.reset(seed=seed)
        for i, env in enumerate(singles):
            sobs, sinfo = env.reset(seed=seed + i)
            _assert_close(f"{prop}: reset obs", env_id, 0, i, vobs[i], sobs, atol)
            _assert_info_close(prop, env_id, 0, i, vinfo, sinfo, atol)
        done = np.zeros(num_envs, dtype=bool)
        n_autoresets = 0
        for t in range(n_steps):
            step = t + 1
            vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions[t])
            for i, env in enumerate(singles):
                if mode is AutoresetMode.NEXT_STEP and done[i]:
                    sobs, sinfo = env.reset()
                    srew, sterm, strunc = 0.0, False, False
                    n_autoresets += 1
                else:
                    sobs, srew, sterm, strunc, sinfo = env.step(actions[t, i])
                    if mode is AutoresetMode.SAME_STEP and (sterm or strunc):
                        if "_final_obs" not in vinfo or not vinfo["_final_obs"][i] or not vinfo["_final_info"][i]:
                            raise EnvValidationError(
                                f"{prop}: info['_final_obs'] and info['_final_info'] flag the ended sub-env", env_id, step=step, sub_env=i
                            )
                        _assert_close(f"{prop}: info['final_obs']", env_id, step, i, vinfo["final_obs"][i], sobs, atol)
                        _assert_info_close(f"{prop}: info['final_info']", env_id, step, i, vinfo["final_info"], sinfo, atol)
                        sobs, sinfo = env.reset()
                        n_autoresets += 1
                    elif mode is AutoresetMode.SAME_STEP and "_final_obs" in vinfo and vinfo["_final_obs"][i]:
                        raise EnvValidationError(f"{prop}: info['_final_obs'] only flags ended sub-envs", env_id, step=step, sub_env=i)
                done[i] = sterm or strunc
                _assert_close(f"{prop}: obs", env_id, step, i, vobs[i], sobs, atol)
                _assert_close(f"{prop}: reward", env_id, step, i, vrew[i], srew, atol)
                _assert_close(f"{prop}: terminated", env_id, step, i, bool(vterm[i]), bool(sterm), 0.0)
                _assert_close(f"{prop}: truncated", env_id, step, i, bool(vtrunc[i]), bool(strunc), 0.0)
                _assert_info_close(prop, env_id, step, i, vinfo, sinfo, atol)
        if n_autoresets == 0:
            raise ValueError(
                f"no episode ended (and so no autoreset happened) in {n_steps} steps of {env_id}; "
                f"use n_steps > max_episode_steps + 1 ({max_episode_steps + 1})."
            )
    finally:
        vec.close()
        for env in singles:
            env.close()


# ------------------------------------------------------------------------- suite
def check_env_suite(env_id: str, *, num_envs: int = 4, n_steps: int = 10_000, seed: int = 0, **env_kwargs: Any) -> None:
    """Run every check of this module on one env configuration.

    In order: :func:`check_api`, :func:`check_determinism`,
    :func:`check_action_handling`, :func:`check_vector_matches_single` with
    ``num_envs`` sub-envs in both autoreset modes (``NEXT_STEP`` and ``SAME_STEP``,
    25 steps of 8-step episodes), and :func:`check_bounds` with ``n_steps`` steps,
    which it takes on the native vector env (2 rollouts of 16 sub-envs x 313 steps
    for the default 10,000) plus a 100-step single-env rollout, rather than 10,000
    single-env steps (about 4 ms each). A few seconds per configuration.

    Args:
        env_id: registered environment id (``envs.ENV_IDS``, or your own registration).
        num_envs: sub-envs of the vector-versus-single comparison.
        n_steps: total env steps of the bounds rollouts.
        seed: base seed of every check.
        **env_kwargs: env constructor arguments, passed to ``gymnasium.make`` and
            ``gymnasium.make_vec`` (and ``max_episode_steps``, honoured where a check
            does not set its own).

    Raises:
        EnvValidationError: the first check that failed, naming property, env id, step and sub-env.
    """
    check_api(env_id, **env_kwargs)
    check_determinism(env_id, seed=seed, **env_kwargs)
    check_action_handling(env_id, seed=seed, **env_kwargs)
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        check_vector_matches_single(env_id, num_envs=num_envs, seed=seed, autoreset_mode=mode, **env_kwargs)
    check_bounds(env_id, n_steps=n_steps, seed=seed, **env_kwargs)
