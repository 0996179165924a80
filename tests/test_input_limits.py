"""Bad input at the limits of a float (issue 20): NaN through a range check, ints too large for a float, which limit binds.

Every constructor argument is taken from the env classes' signatures, so an argument added later is covered without editing
this file: a scalar argument gets ``10**400`` (and ``-10**400``), an array argument gets it in one entry.
"""

from __future__ import annotations

import inspect
import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.envs.core import LIMITS
from attitude_gym.guidance import validation
from attitude_gym.guidance.search_scan import SpiralScan

SPIN, POINT, SEARCH = envs.ENV_IDS
HUGE = 10**400  # a Python int beyond float64's range: float(HUGE) raises OverflowError
CLASSES = {SPIN: envs.OrbitAxisSpinEnv, POINT: envs.OpNavPointEnv, SEARCH: envs.OpNavPointEnv}
NOT_NUMERIC = ("render_mode",)


def _make_vec(env_id, num_envs, **kwargs):
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


def _numeric_arguments(cls) -> list[tuple[str, object]]:
    """(name, default) of every argument whose default is a number, None (a number or None), or an array of numbers."""
    out = []
    for name, p in inspect.signature(cls).parameters.items():
        if p.kind is not p.KEYWORD_ONLY or name in NOT_NUMERIC:
            continue
        d = p.default
        if isinstance(d, bool | str):
            continue
        if d is None or isinstance(d, int | float) or np.asarray(d).dtype.kind in "iuf":
            out.append((name, d))
    return out


def _huge_values(default) -> list[object]:
    """The default with a too-large integer in it: the scalar itself (both signs), or one entry of an array."""
    if default is None or np.ndim(default) == 0:
        return [HUGE, -HUGE]
    arr = np.asarray(default, dtype=float)
    flat = arr.ravel().tolist()
    first = [HUGE, *flat[1:]]
    return [np.array(first, dtype=object).reshape(arr.shape).tolist()]


CASES = [
    pytest.param(env_id, name, value, id=f"{env_id.split('/')[1]}-{name}-{k}")
    for env_id in envs.ENV_IDS
    for name, default in _numeric_arguments(CLASSES[env_id])
    for k, value in enumerate(_huge_values(default))
]


def test_the_argument_list_comes_from_the_signatures():
    names = {name for name, _ in _numeric_arguments(envs.OpNavPointEnv)}
    assert {"scan_speed", "scan_spacing_deg", "fov_deg", "dt", "inertia", "altitude_range", "search_rate_B"} <= names
    assert {"observe_action", "search_pattern", "render_mode"}.isdisjoint(names)
    assert len(CASES) >= 80


@pytest.mark.parametrize(("env_id", "name", "value"), CASES)
def test_a_too_large_integer_argument_is_a_value_error_naming_it(env_id, name, value):
    """Issue 20 finding 5: 10**400 gave OverflowError ("int too large to convert to float") instead of a ValueError."""
    with pytest.raises(ValueError, match=re.escape(name) if name != "scan_spacing_deg" else "scan.spacing") as info:
        gym.make(env_id, **{name: value})
    assert not isinstance(info.value, OverflowError)
    with pytest.raises(ValueError, match=re.escape(name) if name != "scan_spacing_deg" else "scan.spacing"):
        _make_vec(env_id, 2, **{name: value})


@pytest.mark.parametrize("name", ["num_envs", "max_episode_steps"])
def test_a_too_large_vector_env_size_is_a_value_error_naming_it(name):
    kwargs = {"num_envs": 2, name: HUGE}
    with pytest.raises(ValueError, match=name):
        envs.OrbitAxisSpinVectorEnv(**kwargs)


@pytest.mark.parametrize("key", ["sigma_BN", "omega_BN_B"])
@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_a_too_large_integer_in_reset_options_is_a_value_error_naming_it(env_id, key):
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=re.escape(f"options['{key}']")):
        env.reset(seed=0, options={key: [HUGE, 0, 0]})
    vec = _make_vec(env_id, 2)
    with pytest.raises(ValueError, match=re.escape(f"options['{key}']")):
        vec.reset(seed=0, options={key: [[0, 0, 0], [0, HUGE, 0]]})


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
def test_a_too_large_integer_in_an_action_is_a_value_error_naming_it(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step([HUGE, 0, 0])
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step([0, -HUGE, 0])  # the core, without gymnasium's wrappers
    vec = _make_vec(env_id, 2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        vec.step([[0, 0, 0], [0, 0, HUGE]])


def test_the_conversion_helpers_turn_overflow_into_value_errors():
    for call in (
        lambda: validation.as_finite_scalar(HUGE, "x"),
        lambda: validation.as_positive_scalar(-HUGE, "x"),
        lambda: validation.as_bounded_scalar(HUGE, "x", 0.0, 1.0),
        lambda: validation.as_vector3([HUGE, 0, 0], "x"),
        lambda: validation.as_matrix33([[HUGE, 0, 0], [0, 1, 0], [0, 0, 1]], "x"),
    ):
        with pytest.raises(ValueError, match=r"^x "):
            call()


# ---------------------------------------------------------------- NaN never passes a range check (finding 2)
@pytest.mark.parametrize("speed", [1e-307, 1e-308, 5e-324])
def test_a_scan_speed_whose_scan_period_overflows_is_refused(speed):
    """Issue 20 finding 2: scan_speed 1e-307 made the scan period inf, the largest rate NaN, and every observation NaN."""
    with pytest.raises(ValueError, match="scan_speed"):
        gym.make(SEARCH, scan_speed=speed)
    with pytest.raises(ValueError, match="scan speed"):
        SpiralScan((0.0, 0.0, 1.0), speed, 32.0)


def test_the_smallest_accepted_scan_speed_gives_finite_observations():
    scan = None
    for speed in (1e-300, 1e-200, 1e-20):
        try:
            scan = SpiralScan((0.0, 0.0, 1.0), speed, 32.0)
        except ValueError as exc:
            assert "scan speed" in str(exc)
            continue
        assert math.isfinite(scan.coverage_time) and math.isfinite(scan.max_rate)
        assert np.all(np.isfinite(scan.kappa)) and np.all(np.isfinite(scan.dkappa))
    assert scan is not None
    env = gym.make(SEARCH, scan_speed=1e-300)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, reward, *_ = env.step(np.zeros(3, dtype=np.float32))
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)


def test_range_checks_refuse_nan():
    """The range checks that take derived quantities (no finiteness check before them) compare so that a NaN fails."""
    nan = float("nan")
    core = envs.OrbitAxisSpinEnv().unwrapped.core
    with pytest.raises(ValueError, match="the rate must be at most"):
        core._check_rate("the rate", nan)
    with pytest.raises(ValueError, match="x must have entries of at most"):
        validation.check_magnitude(np.array([nan, 0.0]), "x", 1.0)


# ---------------------------------------------------------------- errors that say which limit binds (finding 14)
def test_a_refused_scan_spacing_says_which_rate_exceeds_which_limit_and_what_to_change():
    with pytest.raises(ValueError) as info:
        gym.make(SEARCH, scan_spacing_deg=0.1)
    msg = str(info.value)
    bound = LIMITS["commanded_rate_dt"] / 0.1
    assert "scan_spacing_deg=0.1" in msg and "scan_speed=0.05" in msg
    assert "largest rate" in msg and f"{bound:g} rad/s" in msg and "dt=0.1" in msg
    hint = re.search(
        r"scan_spacing_deg of about ([0-9.]+) deg or more, a scan_speed of at most ([0-9.e-]+) rad/s, or a dt of at most ([0-9.e-]+) s", msg
    )
    assert hint, msg
    spacing, speed, dt = (float(x) for x in hint.groups())
    gym.make(SEARCH, scan_spacing_deg=spacing * 1.05).close()  # each hint, followed alone, is accepted
    gym.make(SEARCH, scan_spacing_deg=0.1, scan_speed=speed * 0.99).close()
    gym.make(SEARCH, scan_spacing_deg=0.1, dt=dt * 0.99, control_period=dt * 0.99).close()


def test_render_before_reset_raises_the_same_error_single_and_vector():
    """Issue 20 finding 14: the vector env drew a zero state with divide warnings where the single env raises."""
    env = gym.make(SPIN, render_mode="rgb_array").unwrapped  # the env's own check (gym.make adds no OrderEnforcing)
    with pytest.raises(RuntimeError, match=r"reset\(\) must be called before render\(\)"):
        env.render()
    vec = _make_vec(SPIN, 2, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RuntimeError, match=r"reset\(\) must be called before render\(\)"):
            vec.render()
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and frames[0].ndim == 3
    vec.close()
