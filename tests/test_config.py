"""The grouped env config (``attitude_gym.envs.config``): one declaration gives the signature, docs, LIMITS and table."""

from __future__ import annotations

import inspect
import re

import gymnasium as gym
import numpy as np
import pytest

import attitude_gym.envs as envs
from attitude_gym.envs import config
from attitude_gym.envs.core import AttitudeCore
from attitude_gym.envs.wheels import WHEEL_LIMITS, WheelArguments

TASK_ARGS = {"orbit_frame", "o_spin", "b_spin", "omega_spin", "altitude_range", "max_eccentricity"}


def _numbers(bound: object) -> list[float]:
    return [float(b) for b in np.ravel(bound)]


def test_limits_are_the_declared_ranges() -> None:
    assert config.LIMITS == {
        "inertia": (1e-4, 1e5),
        "max_torque": 100.0,
        "dt": (1e-4, 10.0),
        "control_period": 3600.0,
        "substeps": 10_000,
        "rate_dt": 0.5,
        "commanded_rate_dt": 0.25,
        "weight": 1e3,
        "integral_time": 1e6,
    }
    assert WHEEL_LIMITS == {"wheel_inertia": (1e-7, 10.0), "wheel_max_torque": 100.0, "wheel_max_speed": 1e4}


def test_every_declared_limit_is_in_its_fields_accepted_text() -> None:
    checked = 0
    for name, f, _ in config.fields():
        limit = f.metadata["limit"]
        if limit is None or name == "max_initial_rate":  # its bound is per dt: 0.25 / dt
            continue
        text = f.metadata["accepted"]
        stated = {float(t.replace(",", "")) for t in re.findall(r"\d[\d,]*(?:\.\d+)?(?:e[-+]?\d+)?", text)}
        for bound in _numbers(limit[1]):
            assert bound in stated, f"{name}: the limit {bound:g} is not in its accepted text {text!r}"
            checked += 1
    assert checked >= 9
    assert "0.25 / dt" in {n: f for n, f, _ in config.fields()}["max_initial_rate"].metadata["accepted"]


def test_the_signature_is_the_declaration_and_keeps_every_flat_argument() -> None:
    declared = {name: default for name, _, default in config.fields()}
    core = inspect.signature(AttitudeCore.__init__).parameters
    assert list(core)[2:] == list(declared)
    for name, default in declared.items():
        np.testing.assert_array_equal(np.asarray(core[name].default, dtype=object), np.asarray(default, dtype=object), err_msg=name)
    env = inspect.signature(envs.OrbitAxisSpinEnv).parameters
    assert set(env) == {"render_mode"} | TASK_ARGS | set(declared)
    assert {"wheel_axes", "wheel_inertia", "max_initial_wheel_speed", "control_delay", "observe_action"} <= set(declared)


def test_docs_and_table_list_every_argument_with_its_range() -> None:
    doc, table = AttitudeCore.__doc__ or "", config.limits_table()
    for name, f, _ in config.fields():
        line = next(line for line in doc.splitlines() if line.strip().startswith(f"{name}:"))
        assert f.metadata["accepted"] in line and f.metadata["doc"] in line
        assert f"| `{name}` | {f.metadata['accepted']} |" in table
    assert table.count("\n") == len(list(config.fields())) + 1


def test_from_kwargs_groups_and_refuses_unknown_names() -> None:
    cfg = config.EnvConfig.from_kwargs({"dt": 0.05, "attitude_weight": 2.0, "actuator": "wheels", "wheel_inertia": 1e-4})
    assert cfg.spacecraft.dt == 0.05 and cfg.reward.attitude_weight == 2.0 and cfg.observation.rate_scale == 0.5
    assert cfg.actuator.actuator == "wheels" and cfg.actuator.arguments == {"wheel_inertia": 1e-4}
    assert isinstance(cfg.uncertainty, config.UncertaintyConfig) and cfg.uncertainty.control_delay == 0
    with pytest.raises(TypeError, match="unexpected keyword arguments \\['dtt'\\]"):
        config.EnvConfig.from_kwargs({"dtt": 0.1})
    with pytest.raises(AttributeError):
        cfg.spacecraft.dt = 1.0  # type: ignore[misc]  # frozen
    assert WheelArguments().wheel_axes is None


def test_gym_make_with_every_argument_at_its_default_is_the_default_env() -> None:
    defaults = {name: default for name, _, default in config.fields() if default is not None}
    a, b = gym.make("AttitudeGym/OrbitAxisSpin-v0"), gym.make("AttitudeGym/OrbitAxisSpin-v0", **defaults)
    (oa, _), (ob, _) = a.reset(seed=4), b.reset(seed=4)
    np.testing.assert_array_equal(oa, ob)
    for _ in range(5):
        np.testing.assert_array_equal(a.step(np.full(3, 0.4))[0], b.step(np.full(3, 0.4))[0])
    assert b.unwrapped.core.config.spacecraft.dt == 0.1
