"""The benchmark scripts run (their figures are printed by ``python bench/run.py``, not asserted here)."""

import math
import os

import pytest

from attitude_gym import envs
from bench import run


def test_single_env_and_vector_env_measurements_return_positive_figures():
    step_us, reset_us = run.single_env(envs.ENV_IDS[0], repeats=1, inner=20)
    assert 0.0 < step_us < 1e5 and 0.0 < reset_us < 1e6
    assert run.vector_env(envs.ENV_IDS[1], 4, repeats=1) > 0.0
    core_bytes, peak = run.vector_env_memory(envs.ENV_IDS[0], 8)
    assert 100.0 < core_bytes < peak
    assert run.single_env(envs.ENV_IDS[0], repeats=1, inner=20, env_kwargs={"actuator": "wheels"})[0] > 0.0
    assert run.vector_env(envs.ENV_IDS[1], 4, repeats=1, env_kwargs={"actuator": "wheels"}) > 0.0


def test_physics_floor_runs():
    from bench.physics_floor import physics_floor

    assert physics_floor(70, repeats=1, steps=2) > 0.0
    assert physics_floor(70, repeats=1, steps=2, kind="plain") > 0.0


@pytest.mark.slow
def test_phase_table_times_every_phase_of_a_step():
    """Every phase of a torque and a wheel step is timed (finite, the kernel positive), a row per id."""
    from bench.phases import PHASES, phases

    for env_id in (envs.ENV_IDS[0], envs.WHEEL_ENV_IDS[1]):
        r = phases(env_id, 8, repeats=1, budget_s=1e-3, env_kwargs=run.options_on(env_id))
        assert set(r) == set(PHASES)
        assert all(math.isfinite(v) for v in r.values()) and r["kernel"] > 0.0 and r["step()"] > 0.0


def test_every_option_on_is_every_family_at_its_moderate_level():
    from attitude_gym.envs.uncertainty_levels import FAMILIES

    for env_id in (envs.ENV_IDS[0], envs.WHEEL_ENV_IDS[0]):
        on = run.options_on(env_id)
        wheels = env_id in envs.WHEEL_ENV_IDS
        assert all(set(f.levels["moderate"]) <= set(on) for f in FAMILIES if wheels or not f.wheels_only)
        assert ("wheel_failure_probability" in on) == wheels
    assert run.reset_us(envs.ENV_IDS[0], 4, repeats=1, env_kwargs=run.options_on(envs.ENV_IDS[0])) > 0.0


def affinity() -> list[int]:
    """The CPUs this process may run on (called in the child of ``run_isolated``)."""
    return sorted(os.sched_getaffinity(0))


def test_isolated_runs_return_the_childs_result_and_honour_pinning():
    from bench.basilisk_step import run_isolated

    assert run_isolated("math:hypot", [3.0, 4.0], cpu=None) == 5.0
    cpu = min(os.sched_getaffinity(0))
    assert run_isolated("tests.test_bench:affinity", [], cpu=cpu) == [cpu]
    with pytest.raises(ValueError, match="module:function"):
        run_isolated("math.hypot", [3.0, 4.0])


@pytest.mark.basilisk
@pytest.mark.slow
@pytest.mark.parametrize("task", ["orbit_axis_spin", "opnav_point"])
def test_basilisk_step_harness_runs(task):
    pytest.importorskip("Basilisk")
    from bench.basilisk_step import basilisk_step_us

    us = basilisk_step_us(task, steps=5, repeats=1)
    assert math.isfinite(us) and us > 0.0
