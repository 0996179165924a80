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


def _gen_benchmarks():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("gen_benchmarks", Path(__file__).resolve().parents[1] / "docs" / "gen_benchmarks.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmarks_page_is_the_committed_records():
    """docs/benchmarks.md is exactly what docs/gen_benchmarks.py writes from bench/results/latest.json."""
    import json

    from bench.record import SCHEMA, SECTIONS

    gen = _gen_benchmarks()
    doc = json.loads(gen.RECORD.read_text())
    assert doc["schema"] == SCHEMA and doc["machine"]["cores"] >= 1 and len(doc["load_average"]["start"]) == 3
    for section, rows in doc["sections"].items():
        assert rows and all(set(SECTIONS[section]) <= set(row) for row in rows), section
    assert gen.PAGE.read_text() == gen.page(doc), "run python docs/gen_benchmarks.py"


def test_benchmark_plots_are_drawn_from_the_record():
    import json

    gen = _gen_benchmarks()
    plots = gen.plots(json.loads(gen.RECORD.read_text()))
    assert set(plots) == set(gen.PLOTS)
    assert all(png.startswith(b"\x89PNG") and len(png) > 5000 for png in plots.values())


def test_target_rows_go_to_the_record_and_the_page(tmp_path):
    """Section 7's rows land in the run's record, which saves as JSON the generator turns into a targets table."""
    import json

    from bench.record import Record

    run.RECORD = record = Record("test", quick=True)
    try:
        run.target_rows(1, 8, None, {}, {})
    finally:
        run.RECORD = None
    rows = record.doc["sections"]["targets"]
    assert len(rows) == 8 and all(r["value"] > 0.0 and isinstance(r["met"], bool) for r in rows)
    record.save(tmp_path / "r.json")
    doc = json.loads((tmp_path / "r.json").read_text())
    assert "targets" in doc["load_average"] and len(doc["load_average"]["end"]) == 3
    text = _gen_benchmarks().page(doc)
    assert all(r["target"] in text for r in rows) and "## Targets" in text
    with pytest.raises(ValueError, match="needs"):
        record.add("targets", target="x")


def test_autoreset_share_finds_the_reset_steps():
    """Two episodes of 64 envs: both autoresets found (a reset of 64 envs is about 14 steps' time here; a preempted
    step may add one more), a share in (0, 1), and the mean without them below the mean with them."""
    from bench.autoreset import autoreset_share

    r = autoreset_share("AttitudeGym/OrbitAxisSpin-v0", 64, 0.3, episodes=2)
    assert r["autoresets"] >= 2 and 0.0 < r["share"] < 1.0
    assert r["mean_without_ms"] < r["mean_ms"] and r["autoreset_ms"] > 5.0 * r["median_ms"]
