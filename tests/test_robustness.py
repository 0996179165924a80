"""experiments/robustness.py on a tiny setting: the table's structure, finite numbers, and one cell against a direct evaluation."""

from __future__ import annotations

import importlib.util
import json
import math
import re
import sys
from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents.control.families import PD
from attitude_gym.agents.evaluation import METRICS, evaluate
from attitude_gym.agents.runs import config, report

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "pretrained" / "residual_ppo_OrbitAxisSpin-v0"
ENV_ID = "AttitudeGym/OrbitAxisSpin-v0"


def _script():
    spec = importlib.util.spec_from_file_location("robustness", ROOT / "experiments" / "robustness.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["robustness"] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _tables(text: str) -> dict[str, list[list[str]]]:
    """Every ``### heading`` table of the markdown: its data rows as lists of cells."""
    out, heading = {}, None
    for line in text.splitlines():
        if line.startswith("### "):
            heading = line[4:]
            out[heading] = []
        elif heading and line.startswith("|") and not line.startswith("|---") and not line.startswith("| row |"):
            out[heading].append([c.strip() for c in line.strip("|").split("|")])
    return out


def test_levels_are_valid_env_options():
    """Every row's env kwargs make a valid env of its kind (a wheel row on a wheel id), and --rows takes keys and families."""
    rb = _script()
    for row in rb.ROWS:
        env_id = "AttitudeGym/OrbitAxisSpinWheels-v0" if row.wheels_only else ENV_ID
        gym.make(env_id, **row.env_kwargs).close()
    assert [r.key for r in rb.select_rows(["inertia", "nominal"])] == ["nominal", "inertia-moderate", "inertia-severe"]
    failure = [r.key for r in rb.select_rows(["wheel-failure"])]
    assert failure == ["wheel-failure-moderate", "wheel-failure-early", "wheel-failure-loaded", "wheel-failure-settled"]
    assert [r.key for r in rb.ROWS if r.scheduled] == ["wheel-failure-loaded"] and all(rb.ROW_BY_KEY[k].failures for k in failure)
    with pytest.raises(SystemExit, match="unknown"):
        rb.select_rows(["gravity"])


@pytest.mark.slow
def test_quick_table_matches_a_direct_evaluation(tmp_path):
    """--quick (2 seeds, nominal and delay-moderate, OrbitAxisSpin): structure, finite numbers, the agent's and PD's cells."""
    if not (RUN / "config.yml").is_file():
        pytest.skip("no pretrained OrbitAxisSpin folder")
    rb = _script()
    only = tmp_path / "pretrained"  # this one folder (the id has robust and latency folders too)
    only.mkdir()
    (only / RUN.name).symlink_to(RUN, target_is_directory=True)
    rb.main(["--quick", "--env", ENV_ID, "--out", str(tmp_path), "--pretrained", str(only)])
    text = (tmp_path / "table.md").read_text()
    assert (tmp_path / "robustness.png").stat().st_size > 1000
    summary = (tmp_path / "summary.md").read_text()
    assert "## agents trained on the nominal env" in summary and "| nominal | " in summary and "| delay-moderate | " in summary
    assert f"## {ENV_ID}" in text and "| delay-moderate | `control_delay=1` |" in text
    tables = _tables(text)
    assert len(tables) == len(rb.TABLE_METRICS)
    for heading, rows in tables.items():
        assert [r[0] for r in rows] == list(rb.QUICK_ROWS), heading
        # agent, PD, steering, base (steering with the run's gains: retuned laws differ from it), three differences
        assert all(len(r) == 1 + 4 + 3 for r in rows), heading
        for cell in (c for r in rows for c in r[1:]):
            numbers = [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", cell.replace("**", ""))]
            assert numbers and all(math.isfinite(x) for x in numbers), (heading, cell)

    doc = json.loads((tmp_path / "results.json").read_text())
    res = doc["agents"][RUN.name]["rows"]["delay-moderate"]
    for ctrl in res["summary"].values():
        assert all(math.isfinite(s["mean"]) and math.isfinite(s["std"]) for s in ctrl.values())
    # the agent's and PD's cells, evaluated directly on the same seeds and env
    seeds = list(range(rb.EVAL_BASE, rb.EVAL_BASE + 2))
    cfg = config.read_config(RUN)
    _, agent = report.agent_policy(RUN, cfg, RUN / "model.zip", cfg.seeds)
    kw = res["env_kwargs"]
    assert kw == {**cfg.env_kwargs, "control_delay": 1}
    _, m_agent = evaluate(agent, ENV_ID, seeds, kw)
    env = gym.make(ENV_ID, **kw)
    _, m_pd = evaluate(PD.build(env, res["gains"]["pd"]), ENV_ID, seeds, kw)
    env.close()
    for name, m in (("agent", m_agent), ("pd", m_pd)):
        for key in rb.TABLE_METRICS:
            assert res["summary"][name][key]["mean"] == pytest.approx(float(np.mean(m[key])), rel=1e-9, abs=1e-12), (name, key)
    diff = res["paired"]["pd"]["return"]["mean_difference"]
    assert diff == pytest.approx(float(np.mean(m_agent["return"] - m_pd["return"])), rel=1e-9)
    returns = next(v for k, v in tables.items() if k.startswith("return"))
    delay = next(r for r in returns if r[0] == "delay-moderate")
    assert delay[1].startswith(f"{np.mean(m_agent['return']):.4g} ± ")
    assert delay[2].startswith(f"{np.mean(m_pd['return']):.4g} ± ")


def _pretrained(tmp_path, *names):
    """A pretrained directory holding only the committed folders ``names`` (symlinks)."""
    only = tmp_path / "pretrained"
    only.mkdir()
    for name in names:
        (only / name).symlink_to(ROOT / "pretrained" / name, target_is_directory=True)
    return only


def test_rows_no_folder_flies_are_refused_by_name(tmp_path):
    """``--rows nominal`` with only a latency folder (it flies its delay row alone): a clear exit, not an IndexError."""
    delay = "robust_delay1_residual_ppo_OrbitAxisSpin-v0"
    if not (ROOT / "pretrained" / delay / "config.yml").is_file():
        pytest.skip("no committed latency folder")
    rb = _script()
    with pytest.raises(SystemExit, match=r"no pretrained folder flies any of them"):
        rb.main(["--rows", "nominal", "--quick", "--out", str(tmp_path), "--pretrained", str(_pretrained(tmp_path, delay))])


@pytest.mark.slow
def test_rows_without_a_delay_row_skip_a_latency_folder(tmp_path):
    """The known bug: ``--rows nominal`` with a latency folder present raised IndexError (its section had no rows)."""
    delay = "robust_delay1_residual_ppo_OrbitAxisSpin-v0"
    if not (ROOT / "pretrained" / delay / "config.yml").is_file() or not (RUN / "config.yml").is_file():
        pytest.skip("no committed folders")
    rb = _script()
    only = _pretrained(tmp_path, RUN.name, delay)
    rb.main(["--rows", "nominal", "--quick", "--seeds", "1", "--env", ENV_ID, "--out", str(tmp_path), "--pretrained", str(only)])
    doc = json.loads((tmp_path / "results.json").read_text())
    assert list(doc["agents"]) == [RUN.name] and list(doc["agents"][RUN.name]["rows"]) == ["_tuning_seeds", "nominal"]


def test_a_run_for_a_latency_flies_only_its_delay_row_and_wheel_rows_need_wheels():
    rb = _script()
    run = config.read_config(RUN)
    torque = replace(run, env_id=ENV_ID, env_kwargs={})
    latency = replace(run, env_id=ENV_ID, env_kwargs={"control_delay": 1, "observe_action": True})
    wheels = replace(run, env_id="AttitudeGym/OpNavPointWheels-v0", env_kwargs={"actuator": "wheels"})
    assert [r.key for r in rb.ROWS if rb.applies(r, latency)] == ["delay-moderate"]
    assert not any(r.wheels_only for r in rb.ROWS if rb.applies(r, torque))
    assert [r for r in rb.ROWS if rb.applies(r, wheels)] == list(rb.ROWS)


def test_summary_table_cells_follow_the_verdicts_and_the_goal():
    """The README's compact cells from a results document: bold, italic or plain by the verdict; "goal" by all three bounds."""
    rb = _script()

    def row(pd: str, steering: str, success: float, chatter: float) -> dict:
        paired = {
            b: {"return": {"better": who, "mean_difference": 1.0 if who == "agent" else -1.0 if who != "tie" else 0.0}}
            for b, who in (("pd", pd), ("steering", steering))
        }
        summary = {"agent": {"success": {"mean": success}, "chatter": {"mean": chatter}}}
        return {"paired": paired, "summary": summary}

    doc = {
        "robust_a": {
            "env_id": ENV_ID,
            "robust": True,
            "delay": 0,
            "rows": {
                "inertia-moderate": row("agent", "agent", 1.0, 0.005),
                "sensor-moderate": row("agent", "agent", 1.0, 0.02),  # chatter past 1 %
                "disturbance-moderate": row("agent", "steering", 1.0, 0.0),
                "misalignment-moderate": row("agent", "tie", 0.98, 0.0),
            },
        }
    }
    lines = rb.summary_table(doc, robust=True)
    cells = {line.split("|")[1].strip(): line.split("|")[2].strip() for line in lines[2:]}
    assert cells["inertia-moderate"] == "**+1.00** / **+1.00** (100 %, 0.50 %) goal"
    assert cells["sensor-moderate"] == "**+1.00** / **+1.00** (100 %, 2.00 %)"
    assert cells["disturbance-moderate"] == "**+1.00** / *-1.00* (100 %, 0.00 %)"
    assert cells["misalignment-moderate"] == "**+1.00** / +0.00 (98 %, 0.00 %)"
    assert rb.summary_table(doc, robust=False) == []


def test_the_docs_tables_are_the_committed_summary():
    """Every compact table and target line of experiments/robustness/summary.md appears in the docs' results page as written."""
    summary = (ROOT / "experiments" / "robustness" / "summary.md").read_text()
    readme = (ROOT / "docs" / "results" / "robustness.md").read_text()
    tables = [block for block in summary.split("\n\n") if block.startswith("| row |")]
    targets = [line for line in summary.splitlines() if line.startswith("- `")]
    assert tables and targets
    for text in (*tables, *targets):
        assert text.strip() in readme


def test_nominal_targets_use_the_quality_targets_bounds():
    rb = _script()

    def res(ret_better: str, error: float, effort: float, chatter: float) -> dict:
        summary = {
            "agent": {"steady_state_rms_error_deg": {"mean": error}, "control_effort": {"mean": effort}, "chatter": {"mean": chatter}},
            "pd": {"control_effort": {"mean": 1.0}},
        }
        return {"summary": summary, "paired": {"pd": {"return": {"better": ret_better, "mean_difference": 0.5}}}}

    met = rb.nominal_targets(res("agent", 0.005, 1.5, 0.01))  # every bound is inclusive
    assert all(ok for _, ok in met.values())
    missed = rb.nominal_targets(res("pd", 0.0051, 1.51, 0.0101))
    assert not any(ok for _, ok in missed.values())
    doc = {"robust_x": {"robust": True, "rows": {"nominal": res("agent", 0.001, 1.2, 0.002)}}, "plain": {"robust": False, "rows": {}}}
    (line,) = rb.targets_lines(doc)
    assert line.startswith("- `robust_x` on the nominal env: return - PD 0.5 (met)") and "MISSED" not in line


def test_the_docs_multiplicity_is_the_committed_results():
    """docs/results/robustness.md states the number of tests and the false positives expected, as results.json gives them."""
    rb = _script()
    results = json.loads((ROOT / "experiments" / "robustness" / "results.json").read_text())
    n_seeds = int(re.search(r"\((\d+) seeds\)", results["seeds"]).group(1))
    m = rb.multiplicity(results["agents"])
    cells = [res for a in results["agents"].values() for key, res in a["rows"].items() if not key.startswith("_")]
    verdicts = sum(len(res["paired"]) for res in cells)  # every (agent, row) cell x its laws
    # a test is a return verdict with a spread: an agent equal to a law on every seed (a do-no-harm residual that kept
    # its base law) tests nothing
    spread = [v["return"]["standard_error"] > 0.0 for res in cells for v in res["paired"].values()]
    assert m["return"]["tests"] == sum(spread) and verdicts / 2 < sum(spread) <= verdicts  # committed: 754 of 884
    summary = [res["paired"][b]["return"]["standard_error"] > 0.0 for res in cells for b in ("pd", "steering")]
    assert m["summary"]["tests"] == sum(summary)
    assert m["return"]["expected_false_positives"] == pytest.approx(m["return"]["tests"] * 0.0455, rel=1e-3)
    assert m["return"]["tests"] <= m["table"]["tests"] <= m["all"]["tests"] <= verdicts * len(METRICS)
    text = (ROOT / "docs" / "results" / "robustness.md").read_text()
    for line in rb.multiplicity_lines(results["agents"], n_seeds):
        assert line in text, f"docs/results/robustness.md lacks (or has a stale) {line!r}"
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert f"makes {m['return']['tests']} two-s.e. return tests ({m['all']['tests']} over all metrics)" in readme
    assert f'about {round(m["return"]["expected_false_positives"])} "better" return cells would come from chance' in readme


def test_mcnemar_from_a_summary_is_the_per_seed_test():
    """The discordant counts recovered from a success verdict's mean and s.e. are those of the per-seed outcomes."""
    from attitude_gym.agents.runs.comparison import Comparison, verdict
    from attitude_gym.agents.runs.significance import discordant_counts

    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = (rng.random(200) < rng.uniform(0.5, 1.0)).astype(float), (rng.random(200) < rng.uniform(0.5, 1.0)).astype(float)
        base = {k: np.ones(200) for k in METRICS}
        v = verdict(Comparison("x", {}, tuple(range(200)), 1.0, metrics={"agent": {**base, "success": a}, "pd": {**base, "success": b}}))
        s = v["success"]
        assert discordant_counts(s["mean_difference"], s["standard_error"], 200) == (s["mcnemar"]["a_only"], s["mcnemar"]["b_only"])
    with pytest.raises(ValueError, match="not those of a paired 0/1 difference"):
        discordant_counts(0.013, 0.02, 200)


def test_the_best_law_of_a_row_and_the_docs_targets_against_it():
    """The best law of a row is the classical law of the highest mean return (never the agent's own network); the docs
    state every agent's targets against it as results.json gives them."""
    rb = _script()

    def law(ret: float) -> dict:
        return {"return": {"mean": ret}, "control_effort": {"mean": 1.0}}

    summary = {"agent": law(-1.0), "pd": law(-3.0), "steering": law(-2.0), "base": law(-2.5), "agent_row_base": law(0.0)}
    res = {"summary": summary, "paired": {n: {} for n in summary if n != "agent"}}
    assert rb.row_best_law(res) == "steering"
    summary["base"] = law(-1.5)
    assert rb.row_best_law(res) == "base"
    results = json.loads((ROOT / "experiments" / "robustness" / "results.json").read_text())
    lines = rb.best_law_lines(results["agents"])
    assert len(lines) == len(results["agents"])  # every agent has a nominal or its own delay row
    text = (ROOT / "docs" / "results" / "robustness.md").read_text()
    for line in lines:
        assert line in text, f"docs/results/robustness.md lacks (or has a stale) {line!r}"


def test_the_docs_feasibility_lines_are_the_committed_results():
    """docs/results/robustness.md states every failure row's success against the bound as results.json gives it."""
    rb = _script()
    results = json.loads((ROOT / "experiments" / "robustness" / "results.json").read_text())
    lines = rb.feasibility_summary_lines(results["agents"])
    rows = [r for a in results["agents"].values() for k, r in a["rows"].items() if not k.startswith("_")]
    measured = [r for r in rows if "momentum_feasible" in r["summary"].get("agent", {})]
    assert len(lines) == len(measured)
    text = (ROOT / "docs" / "results" / "robustness.md").read_text()
    for line in lines:
        assert line in text, f"docs/results/robustness.md lacks (or has a stale) {line!r}"


def _goal_row(agent: dict, law: dict, better: str = "agent", feasible: float | None = None) -> dict:
    """A hand-made results.json row: the agent and one law (``steering_training``), with the summary keys the goal reads."""

    def summary(ret, p99, success, chatter, ss):
        s = {
            "return": {"mean": ret, "p99": p99},
            "success": {"mean": success},
            "chatter_episode": {"mean": chatter},
            "steady_state_rms_error_deg": {"mean": ss},
        }
        if feasible is not None:
            s["momentum_feasible"] = {"mean": feasible}
        return s

    return {
        "summary": {"agent": summary(**agent), "steering_training": summary(**law), "pd_training": summary(-50, -90, 1, 0, 0.05)},
        "paired": {"steering_training": {"return": {"better": better, "mean_difference": agent["ret"] - law["ret"], "standard_error": 1}}},
    }


def test_goal_cells_judge_each_cell_against_the_best_training_law():
    """Issue 27's goal: a row that meets every cell, then one cell missed at a time; the floor and the bound where they apply."""
    rb = _script()
    good = {"ret": -10.0, "p99": -20.0, "success": 1.0, "chatter": 0.005, "ss": 0.001}
    law = {"ret": -11.0, "p99": -21.0, "success": 1.0, "chatter": 0.001, "ss": 0.002}
    cells = rb.goal_cells("nominal", _goal_row(good, law), robust=True)
    assert cells["best law"][0] == "steering@training"  # the higher mean return of the two training-tuned laws
    assert all(ok for k, (_, ok) in cells.items() if k != "best law")
    missed = {
        "return": ({}, "tie"),
        "success": ({"success": 0.985}, "agent"),
        "chatter": ({"chatter": 0.0101}, "agent"),
        "steady state": ({"ss": 0.0051}, "agent"),
        "tail": ({"p99": -21.5}, "agent"),
    }
    for cell, (change, better) in missed.items():
        c = rb.goal_cells("nominal", _goal_row({**good, **change}, law, better), robust=True)
        assert [k for k, (_, ok) in c.items() if ok is False] == [cell], cell
    # a sensor row: the navigation floor is the law's error; a failure row: success within 1 point of the agent's bound
    noisy = rb.goal_cells("sensor-moderate", _goal_row({**good, "ss": 0.015}, {**law, "ss": 0.02}), robust=True)
    assert noisy["steady state"][1] is True
    assert rb.goal_cells("sensor-moderate", _goal_row({**good, "ss": 0.03}, {**law, "ss": 0.02}), robust=True)["steady state"][1] is False
    row = _goal_row({**good, "success": 0.72}, law, feasible=0.725)
    assert rb.goal_cells("wheel-failure-moderate", row, robust=True)["success"][1] is True
    row = _goal_row({**good, "success": 0.70}, law, feasible=0.725)
    assert rb.goal_cells("wheel-failure-moderate", row, robust=True)["success"][1] is False
    # an agent trained on the nominal env is judged against the laws tuned there
    nominal = _goal_row(good, law)
    nominal["summary"]["steering_nominal"] = nominal["summary"].pop("steering_training")
    nominal["paired"]["steering_nominal"] = nominal["paired"].pop("steering_training")
    nominal["summary"]["pd_nominal"] = nominal["summary"].pop("pd_training")
    assert rb.goal_cells("nominal", nominal, robust=False)["best law"][0] == "steering@nominal"
    lines = rb.goal_lines({"x": {"env_id": ENV_ID, "robust": True, "rows": {"nominal": _goal_row(good, law)}}})
    assert lines[0].endswith("the goal met on 1 of 1 rows.") and lines[-1].endswith("`x` meets the goal on every row.")


def test_summarize_rebuilds_the_committed_summary_and_refuses_other_files(tmp_path):
    """``--summarize`` writes exactly the committed summary.md from the committed results.json; a file it did not write
    is refused by name."""
    rb = _script()
    rb.main(["--summarize", str(ROOT / "experiments" / "robustness" / "results.json"), "--out", str(tmp_path)])
    assert (tmp_path / "summary.md").read_text() == (ROOT / "experiments" / "robustness" / "summary.md").read_text()
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"seeds": 3}))
    for path in (bad, tmp_path / "missing.json"):
        with pytest.raises(SystemExit, match=r"not a results\.json this script wrote"):
            rb.main(["--summarize", str(path), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()
