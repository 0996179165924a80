"""attitude_gym.envs.uncertainty_levels: the documented levels, the robust training distribution, and train.py --robust."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs, train
from attitude_gym.agents.runs import cli
from attitude_gym.envs import uncertainty_levels
from attitude_gym.envs.uncertainty import UNCERTAINTY_LIMITS

ROOT = Path(__file__).resolve().parents[1]
TORQUE_ID, WHEEL_ID = "AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPointWheels-v0"


def test_every_level_is_accepted_by_every_env_it_applies_to():
    for family in uncertainty_levels.FAMILIES:
        for level in family.levels:
            for env_id in envs.WHEEL_ENV_IDS if family.wheels_only else (TORQUE_ID, WHEEL_ID):
                env = gym.make(env_id, **family.levels[level])
                obs, _ = env.reset(seed=3)
                obs, reward, *_ = env.step(env.action_space.sample())
                assert np.all(np.isfinite(obs)) and np.isfinite(reward)
                env.close()


def test_severe_is_at_least_moderate_in_every_option():
    """Every family but the wheel failure has the two levels, the severe one larger in every option it changes."""
    for family in uncertainty_levels.FAMILIES:
        if family.name == "wheel failure":  # one level per mechanism (tests/test_wheel_failure.py)
            assert next(iter(family.levels)) == "moderate" and set(family.scheduled) <= set(family.levels)
            continue
        assert tuple(family.levels) == uncertainty_levels.LEVELS, family.name
        moderate, severe = (family.levels[level] for level in uncertainty_levels.LEVELS)
        assert set(moderate) <= set(severe), family.name
        grows = [k for k in severe if severe[k] != moderate.get(k)]
        assert grows, f"{family.name}: the severe level changes nothing"
        assert all(severe[k] > moderate[k] for k in grows), family.name


def test_the_robust_distribution_is_every_moderate_unknown_and_no_delay():
    torque = uncertainty_levels.robust_env_kwargs(TORQUE_ID)
    wheels = uncertainty_levels.robust_env_kwargs(WHEEL_ID)
    assert "control_delay" not in torque and "control_delay" not in wheels
    assert "wheel_failure_probability" not in torque
    assert wheels["wheel_failure_probability"] == uncertainty_levels.ROBUST_WHEEL_FAILURE_PROBABILITY == 0.5
    for name in ("inertia", "disturbance", "sensor noise", "misalignment"):
        for k, v in uncertainty_levels.FAMILY_BY_NAME[name].levels["moderate"].items():
            assert torque[k] == v and wheels[k] == v
    # a torque id with actuator="wheels" is a wheel env too
    assert "wheel_failure_probability" in uncertainty_levels.robust_env_kwargs(TORQUE_ID, {"actuator": "wheels"})


def test_an_unknown_env_id_is_refused():
    with pytest.raises(ValueError, match="not a registered env id"):
        uncertainty_levels.robust_env_kwargs("AttitudeGym/OrbitAxisSpn-v0")


def test_task_kwargs_strips_exactly_the_uncertainty_options():
    task = {"actuator": "wheels", "max_torque": 0.04, "orbit_frame": "velocity"}
    full = {**task, **uncertainty_levels.robust_env_kwargs(WHEEL_ID), "control_delay": 2, "wheel_failure_window": 3.0}
    assert uncertainty_levels.task_kwargs(full) == task
    assert set(full) - set(task) <= set(UNCERTAINTY_LIMITS) | {"inertia_randomization"}


def test_train_robust_merges_under_explicit_env_kwargs():
    args = train.parse_args(["--env", WHEEL_ID, "--robust", "--env-kwargs", "gyro_noise_std:2e-5", "control_delay:1"])
    expected = {**uncertainty_levels.robust_env_kwargs(WHEEL_ID), "gyro_noise_std": 2e-5, "control_delay": 1}
    assert args.env_kwargs_dict == expected
    assert cli.spec_from_args(args).env_kwargs == expected
    assert train.parse_args(["--env", TORQUE_ID]).env_kwargs_dict == {}


def test_train_robust_is_refused_with_eval_only(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        train.parse_args(["--eval-only", str(tmp_path), "--robust"])
    assert exc.value.code == 2
    assert "--robust" in capsys.readouterr().err


def test_the_benchmark_rows_are_the_committed_tables_rows():
    """experiments/robustness.py builds its rows from envs.uncertainty_levels: the same keys and kwargs as its committed results."""
    import importlib.util
    import sys

    spec = importlib.util.spec_from_file_location("robustness_rows", ROOT / "experiments" / "robustness.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["robustness_rows"] = module
    spec.loader.exec_module(module)
    results = json.loads((ROOT / "experiments" / "robustness" / "results.json").read_text())
    for name, agent in results["agents"].items():
        rows = {k: r for k, r in agent["rows"].items() if not k.startswith("_")}
        assert rows, name
        tasks = {json.dumps(uncertainty_levels.task_kwargs(r["env_kwargs"]), sort_keys=True) for r in rows.values()}
        assert len(tasks) == 1, f"{name}: one task on every row"
        for key, row in rows.items():  # the row's options exactly, none of a robust run's training randomisation left
            code_row = module.ROW_BY_KEY[module.RENAMED_ROWS.get(key, key)]  # a row renamed since the run: the same kwargs
            expected = {**uncertainty_levels.task_kwargs(row["env_kwargs"]), **code_row.env_kwargs}
            # as JSON holds it: a window pair (150.0, 300.0) reads back as a list
            assert json.loads(json.dumps(expected)) == row["env_kwargs"], key
