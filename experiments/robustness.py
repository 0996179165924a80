"""The robustness benchmark (issue 19 part 2): every committed pointing agent and the classical laws under uncertainty.

    python experiments/robustness.py [--env ID ...] [--seeds 200] [--rows KEY ...] [--baseline-tuning row|nominal]
                                     [--out experiments/robustness] [--fair] [--quick]
    python experiments/robustness.py --summarize experiments/robustness/results.json   # summary.md alone

Writes ``table.md`` (the tables), ``summary.md`` (the README's compact tables: return differences, success and
chatter per row and env id, nominal and robust agents apart), ``robustness.png`` (the figure) and ``results.json``
(summaries, paired differences and the gains of every row) to ``--out``.

Agents: every folder of ``pretrained/`` whose ``config.yml`` is a pointing task (``POINTING_IDS``: OrbitAxisSpin,
OpNavPoint and their wheel ids; the search task is left to ``experiments/search.py``), discovered when the script
runs. Each is loaded as ``train.py --eval-only`` loads it (``agents.runs.report.agent_policy``: the backend's
``load_policy``, and a residual on its base law rebuilt from the folder's own tuning record). Agents trained on the
nominal env and ``--robust`` ones (domain randomisation, ``envs.uncertainty_levels.robust_env_kwargs``) have a section
each; the section says which.

Columns: the agent; PD (mrpFeedback) and MRP steering, each tuned by the grid protocol of
``agents.control.tuning`` on the run's training-side tuning seeds; with ``--baseline-tuning row`` (the default)
that search runs on each row's own randomised env (the row's env kwargs), so the classical laws get their best
chance on every row; ``nominal`` keeps the run's own gains (``pd_tuning.json``, ``steering_tuning.json``) on every
row. ``base``: the residual's base law alone, exactly as the agent uses it (the run's own gains, with its integral
gain ``Ki`` where it has one: PD + Ki on the opNav envs), so agent - base is what the learned residual adds; it is
left out where it is the PD or steering column itself (no integral gain and ``--baseline-tuning nominal``).
On the wheel ids, ``PD+FDI`` and ``steering+FDI``: the same tuned gains on the L-infinity wheel map inside wheel
fault detection and reallocation (``agents.control.families.FDI_FAMILIES``).

Rows (``ROWS``; ``--rows`` takes row keys or family names): nominal (the env as trained), then every family of
``envs.uncertainty_levels`` at its levels: moderate and severe, and for the wheel failure one level per mechanism,
moderate (U(0, 150 s)), early (the first second), loaded (the most-loaded wheel at its peak speed, set per seed at
reset from the reference PD's nominal episode, ``agents.wheel_failure.loaded_failures``, the same failure for every
controller; its classical laws are tuned on the row's env kwargs, the moderate draw) and settled (U(150 s, 300 s))
(the levels and why they were chosen: that module's docstring). An agent flies each row on its
run's task kwargs (``envs.uncertainty_levels.task_kwargs``: without the uncertainty options a ``--robust`` run was
trained under) plus the row's own. A failure row adds a table of every controller's success among the seeds the
momentum-feasibility bound calls feasible, with the bound (``agents.wheel_failure``; per controller, as the dead
wheel's stranded momentum depends on the law until the failure).

Metrics (``agents.evaluation``): return; steady-state RMS true error over the last 100 s [deg] (the opNav envs:
``info["pointing_error_deg"]``, the camera axis against the real planet); success (true error < 1 deg over the
last 30 s); chatter (mean torque change per step over the second half / limit, worst axis). One deterministic
episode per seed on seeds ``EVAL_BASE + k`` = 60,000,000 + k: disjoint from training and tuning (below
9,900,000), the held-out seeds (10,000,000 + k) and the fresh seeds of ``generalization.py`` and ``search.py``
(50,000,000 + k). Paired differences agent - each classical law, with the standard error of the mean paired
difference; "better" needs a difference beyond two standard errors and beyond 0.1 % of the values
(``agents.runs.comparison.verdict``, as in the README).

``--fair`` (issue 27's fair benchmark; with ``--baseline-tuning row``) adds columns: each classical law tuned three
ways, per row (the PD and steering columns, the oracle), on the nominal env (``PD@nominal``, ``steering@nominal``:
the task without any uncertainty option; for an agent trained on it, the run's own gains) and on the agent's
training distribution (``PD@training``, ``steering@training``: the run's own gains, tuned where it trained; for a
``--robust`` run only, as for a nominal run they are the ``@nominal`` ones); and the agent on its base law retuned
per row (``agent@row base``: the same network, no retraining, on the row-tuned law of its base family, with its
``Ki``), so agent - agent@row base is what the base's gains cost it. Only PD and steering get the extra tunings
(not their FDI variants).

``--quick`` (the test's setting): 2 seeds, the rows nominal and delay-moderate, the first agent, the classical
laws tuned on 2 of the tuning seeds; explicit flags override it.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from attitude_gym import envs
from attitude_gym.agents import wheel_failure
from attitude_gym.agents.control.families import FDI_FAMILIES, PD, STEERING, ControllerFamily
from attitude_gym.agents.control.residual import ResidualPolicy
from attitude_gym.agents.evaluation import (
    FAILURE_METRICS,
    GNC_METRICS,
    METRICS,
    WHEEL_GNC_METRICS,
    rollout,
    success_given_feasible,
    summarize,
)
from attitude_gym.agents.runs import baselines, comparison, config, files, report
from attitude_gym.agents.runs.significance import TWO_SE_FALSE_POSITIVE_RATE, binomial_two_sided_p, discordant_counts, false_positive_rate
from attitude_gym.envs import uncertainty_levels

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "experiments" / "robustness"
#: the pointing tasks (the search task, OpNavSearch, has its own benchmark, ``experiments/search.py``)
POINTING_IDS = ("AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0", *envs.WHEEL_ENV_IDS)
#: first evaluation seed (see the module docstring)
EVAL_BASE = 60_000_000
#: the metrics of the table: key -> (heading, format of a value)
TABLE_METRICS = {
    "return": "return (higher is better)",
    "steady_state_rms_error_deg": "steady-state RMS true error, last 100 s [deg] (lower is better)",
    "success": "success rate [%] (true error < 1 deg over the last 30 s)",
    "chatter": "chatter, mean torque change per step / limit, worst axis [%] (lower is better)",
}
PERCENT = ("success", "chatter")
TUNING_MODES = ("row", "nominal")
#: the columns ``--fair`` adds: name -> label (no parentheses: the difference columns keep a label's text before " (")
FAIR_LABELS = {
    "pd_nominal": "PD@nominal",
    "steering_nominal": "steering@nominal",
    "pd_training": "PD@training",
    "steering_training": "steering@training",
    "agent_row_base": "agent@row base",
}
CLASSICAL: tuple[ControllerFamily, ...] = (PD, STEERING)


@dataclass(frozen=True)
class Row:
    """One perturbation row: its key, family, level, the env kwargs it adds and what the level stands for."""

    key: str
    family: str
    level: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    meaning: str = ""
    wheels_only: bool = False
    #: the failure is set per seed at reset from the seed's nominal episode (``agents.wheel_failure.loaded_failures``)
    scheduled: bool = False

    @property
    def failures(self) -> bool:
        """Whether the row loses a wheel (its per-seed momentum-feasibility bound is reported)."""
        return float(self.env_kwargs.get("wheel_failure_probability", 0.0)) > 0.0


ROWS: tuple[Row, ...] = (
    Row("nominal", "nominal", "", {}, "the env as trained"),
    *(
        Row(f"{f.key}-{level}", f.name, level, dict(f.levels[level]), f.meaning[level], f.wheels_only, level in f.scheduled)
        for f in uncertainty_levels.FAMILIES
        for level in f.levels
    ),
)
ROW_BY_KEY = {r.key: r for r in ROWS}
#: row keys of results written before the wheel failure's levels by mechanism -> today's row of the same env kwargs
RENAMED_ROWS = {"wheel-failure-severe": "wheel-failure-early"}
QUICK_ROWS = ("nominal", "delay-moderate")


def select_rows(names: list[str] | None) -> list[Row]:
    """The rows of ``--rows`` (row keys or family names, e.g. ``inertia`` for both levels), in table order."""
    if not names:
        return list(ROWS)
    families = {r.family.replace(" ", "-") for r in ROWS}
    unknown = [n for n in names if n not in ROW_BY_KEY and n not in families]
    if unknown:
        raise SystemExit(f"--rows: unknown {unknown}; give row keys {list(ROW_BY_KEY)} or families {sorted(families)}.")
    return [r for r in ROWS if r.key in names or r.family.replace(" ", "-") in names]


def applies(row: Row, cfg: config.RunConfig) -> bool:
    """Whether a run flies ``row``: wheel rows need wheels; a run trained for a latency flies only its own delay row."""
    kwargs = cfg.env_kwargs
    if row.wheels_only and not uncertainty_levels.is_wheel_env(cfg.env_id, kwargs):
        return False
    delay = int(kwargs.get("control_delay", 0))
    return not delay or row.env_kwargs.get("control_delay") == delay


def discover(pretrained: Path, env_ids: list[str] | None) -> list[tuple[Path, config.RunConfig]]:
    """The pretrained folders of a pointing task (their ``config.yml``), sorted by env id then name; ``env_ids`` filters.

    A folder trained on a random delay (``control_delay_max``) is left out: the tables hold one agent per id and
    training distribution, and its delay rows are its own sweep (``agents.runs.delay_sweep``, ``delay_sweep.md``).
    """
    found = []
    for cfg_file in sorted(pretrained.glob("*/config.yml")):
        cfg = config.read_config(cfg_file.parent)
        if cfg.env_kwargs.get("control_delay_max") is not None:
            continue
        if cfg.env_id in POINTING_IDS and (not env_ids or cfg.env_id in env_ids):
            found.append((cfg_file.parent, cfg))
    return sorted(found, key=lambda fc: (POINTING_IDS.index(fc[1].env_id), fc[0].name))


class Agent:
    """A pretrained folder's agent, its residual base (if any), its seeds and the run's own classical gains."""

    def __init__(self, run: Path, cfg: config.RunConfig) -> None:
        self.run, self.cfg, self.env_id = run, cfg, cfg.env_id
        #: the task the run flies, without the uncertainty options it was trained under (each row adds its own)
        self.env_kwargs = uncertainty_levels.task_kwargs(dict(cfg.env_kwargs))
        self.robust = self.env_kwargs != dict(cfg.env_kwargs)
        #: the latency the run was trained for [control periods] (it flies only that delay row)
        self.delay = int(cfg.env_kwargs.get("control_delay", 0))
        self.seeds = cfg.seeds
        _, self.policy = report.agent_policy(run, cfg, run / "model.zip", self.seeds)
        self.residual = cfg.residual_settings
        self._own: dict[str, Any] = {}

    @property
    def kind(self) -> str:
        """``residual PPO on PD + Ki`` and the like."""
        algo = self.cfg.algo.upper()
        return f"residual {algo} on {self.base_label}" if self.residual else f"pure {algo}"

    @property
    def base_label(self) -> str:
        """The base law's name: ``PD``, ``PD + Ki`` or ``steering`` (the run's own gains)."""
        assert self.residual is not None
        name = baselines.NAMES[self.residual.base]
        return f"{name} + Ki" if self.residual.integral_gain > 0.0 else name

    @property
    def base_family(self) -> str:
        """The name of the classical column of the base's family: ``pd``, ``steering``, or ``pd_fdi``/``steering_fdi``."""
        assert self.residual is not None
        return self.residual.base if self.residual.fault_tolerant else self.residual.family.name

    def base(self, tuning: str) -> Any | None:
        """The residual's base law alone, or None (a pure agent, or a base that is a classical column itself)."""
        if not isinstance(self.policy, ResidualPolicy) or self.residual is None:
            return None
        if self.residual.integral_gain == 0.0 and not self.residual.fault_tolerant and tuning == "nominal":
            return None  # the base is the nominal-tuned column itself (the FDI columns have the per-row gains)
        return self.policy.base

    def on_base(self, law: Any) -> ResidualPolicy | None:
        """The agent's network on another tuning ``law`` of its base family (its ``Ki`` added), no retraining; None if pure."""
        if not isinstance(self.policy, ResidualPolicy) or self.residual is None:
            return None
        return ResidualPolicy(law, self.policy.residual, self.residual)

    def own(self, family: ControllerFamily) -> tuple[Any, dict[str, Any]]:
        """The run's own tuned law of ``family`` (its record in the folder), loaded once."""
        if family.name not in self._own:
            self._own[family.name] = baselines.load_or_tune(family, self.run, None, self.cfg, self.seeds)
        return self._own[family.name]


def tuned(family: ControllerFamily, env_id: str, env_kwargs: dict[str, Any], tuning_seeds: list[int], cache: dict[str, Any]) -> Any:
    """``family`` tuned by the grid protocol on ``env_kwargs`` (its law and record), searched once per env and seeds."""
    key = json.dumps([family.name, env_id, env_kwargs, tuning_seeds], sort_keys=True)
    if key not in cache:  # two folders of one env id share the search
        cache[key] = baselines.classical_baseline(family, env_id, env_kwargs, "grid", tuning_seeds)
    return cache[key]


def fair_laws(agent: Agent, tuning_seeds: list[int], cache: dict[str, Any]) -> dict[str, Any]:
    """``--fair``'s PD and steering tuned on the nominal env and on the agent's training distribution, with their records."""
    out = {}
    for family in CLASSICAL:
        if agent.robust:
            out[f"{family.name}_nominal"] = tuned(family, agent.env_id, agent.env_kwargs, tuning_seeds, cache)
            out[f"{family.name}_training"] = agent.own(family)
        else:  # trained on the nominal env: the run's own gains are tuned on it
            out[f"{family.name}_nominal"] = agent.own(family)
    return out


def classical(agent: Agent, row_kwargs: dict[str, Any], tuning: str, tuning_seeds: list[int], cache: dict[str, Any]) -> dict[str, Any]:
    """The PD and steering laws of a row with their records: retuned on the row's env (``row``) or the run's own (``nominal``).

    On a wheel id also PD and steering with FDI and L-infinity (``agents.control.families.FDI_FAMILIES``) on the same
    gains and records as their bases.
    """
    out = {}
    for family in CLASSICAL:
        if tuning == "nominal":
            out[family.name] = agent.own(family)
            continue
        out[family.name] = tuned(family, agent.env_id, row_kwargs, tuning_seeds, cache)
    if uncertainty_levels.is_wheel_env(agent.env_id, row_kwargs):
        for name, law in baselines.fdi_baselines(agent.env_id, row_kwargs, {k: rec for k, (_, rec) in out.items()}).items():
            out[name] = (law, out[FDI_FAMILIES[name].gains_of or name][1])
    return out


def failure_reset_options(agent: Agent, row: Row, seeds: list[int], cache: dict[str, Any]) -> dict[str, Any] | None:
    """The reset options of a scheduled row (the loaded failure of every seed, ``agents.wheel_failure``), else None; once per env."""
    if not row.scheduled:
        return None
    kw = wheel_failure.nominal_kwargs({**agent.env_kwargs, **row.env_kwargs})
    key = json.dumps(["loaded", agent.env_id, kw, seeds], sort_keys=True)
    if key not in cache:
        env = gym.make(agent.env_id, **kw)
        try:
            law = wheel_failure.reference_law(env)
        finally:
            env.close()
        cache[key] = wheel_failure.loaded_failures(rollout(law, agent.env_id, seeds, kw))
    return dict(cache[key])


def summary_of(cmp: comparison.Comparison, pairs: list[str]) -> dict[str, Any]:
    """Means, standard deviations and the paired verdicts agent - each of ``pairs``, JSON-friendly.

    Per metric (:data:`agents.evaluation.METRICS`, the GNC acceptance metrics ``GNC_METRICS`` and, on wheels,
    ``WHEEL_GNC_METRICS``): ``agents.evaluation.summarize``'s mean, std, n and the tail (``p99``, ``worst``).
    A row with failures adds every controller's :data:`agents.evaluation.FAILURE_METRICS` and ``success_given_feasible``
    (the success rate among its seeds the momentum-feasibility bound calls feasible).
    """
    doc: dict[str, Any] = {"summary": {}, "paired": {}}
    for name, m in cmp.metrics.items():
        keys = [*METRICS, *(k for k in (*GNC_METRICS, *WHEEL_GNC_METRICS, *FAILURE_METRICS) if k in m)]
        doc["summary"][name] = summarize({k: np.asarray(m[k], dtype=float) for k in keys})
        if "momentum_feasible" in m:
            doc["summary"][name]["success_given_feasible"] = {"mean": success_given_feasible(m), "std": 0.0}
    for b in pairs:
        doc["paired"][b] = comparison.verdict(cmp, "agent", b)
    return doc


def _num(x: float, metric: str) -> str:
    if metric in PERCENT:
        x *= 100.0
    return f"{x:.4g}"


def _cell(s: dict[str, float], metric: str) -> str:
    if metric == "success":
        return f"{_num(s['mean'], metric)}"
    return f"{_num(s['mean'], metric)} ± {_num(s['std'], metric)}"


def _diff(v: dict[str, Any], metric: str, b: str, label: str) -> str:
    mean, se = v["mean_difference"], v["standard_error"]
    sign = "+" if mean >= 0 else "-"
    text = f"{sign}{_num(abs(mean), metric)} ({_num(se, metric)})"
    who = "agent" if v["better"] == "agent" else "tie" if v["better"] == "tie" else label
    return f"**{text} agent**" if who == "agent" else f"{text} {who}"


def column_labels(agent: Agent, names: list[str]) -> dict[str, str]:
    """Column label of every controller of a section."""
    labels = {name: comparison.NAMES[name] for name in ("agent", "pd", "steering", *FDI_FAMILIES)}
    if "base" in names:
        labels["base"] = f"base ({agent.base_label}, run's gains)"
    return {**labels, **FAIR_LABELS}


def section(agent: Agent, results: dict[str, Any], rows: list[Row], tuning: str) -> list[str]:
    """The markdown section of one agent: a table per metric, rows x controllers and paired differences."""
    first = results[rows[0].key]
    names = list(first["summary"])
    labels = column_labels(agent, names)
    pairs = [n for n in names if n != "agent"]
    how = "retuned by the grid protocol on each row's env" if tuning == "row" else "the run's own gains on every row"
    lines = [
        f"## {agent.env_id}",
        "",
        f"`{agent.run.relative_to(ROOT) if agent.run.is_relative_to(ROOT) else agent.run}`: {agent.kind}"
        f"{', trained with --robust' if agent.robust else ', trained on the nominal env'}"
        f"{f' for a latency of {agent.delay} control period(s)' if agent.delay else ''}. "
        f"PD and steering: {how} (tuning seeds {baselines.seed_span(results['_tuning_seeds'])}).",
        "",
    ]
    lines += summary_lines(results, rows, pairs, labels)
    for metric, heading in TABLE_METRICS.items():
        head = "| row | " + " | ".join(labels[n] for n in names) + " | " + " | ".join(f"agent - {labels[b].split(' (')[0]}" for b in pairs)
        lines += [f"### {heading}", "", head + " |", "|---|" + "---|" * (len(names) + len(pairs))]
        for row in rows:
            r = results[row.key]
            cells = [_cell(r["summary"][n][metric], metric) for n in names]
            cells += [_diff(r["paired"][b][metric], metric, b, labels[b].split(" (")[0]) for b in pairs]
            lines.append(f"| {row.key} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += feasibility_lines(results, [r for r in rows if r.failures], names, labels)
    return lines


def feasibility_lines(results: dict[str, Any], rows: list[Row], names: list[str], labels: dict[str, str]) -> list[str]:
    """The failure rows' table: per controller, success among the feasible seeds and the bound (the feasible seeds' share)."""
    if not rows:
        return []
    lines = [
        "### success among the seeds the momentum-feasibility bound calls feasible [%] (the bound: feasible seeds [%]; "
        "`agents.wheel_failure`)",
        "",
        "| row | " + " | ".join(labels[n] for n in names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for row in rows:
        s = results[row.key]["summary"]
        cells = [f"{100 * s[n]['success_given_feasible']['mean']:.4g} (bound {100 * s[n]['momentum_feasible']['mean']:.4g})" for n in names]
        lines.append(f"| {row.key} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def summary_lines(results: dict[str, Any], rows: list[Row], pairs: list[str], labels: dict[str, str]) -> list[str]:
    """Where the agent's return is better, where a classical law's is, per compared law."""
    out = []
    for b in pairs:
        wins: dict[str, list[str]] = {"agent": [], "tie": [], b: []}
        for row in rows:
            wins[results[row.key]["paired"][b]["return"]["better"]].append(row.key)
        name = labels[b].split(" (")[0]
        out.append(
            f"- return against {name}: agent better on {len(wins['agent'])} of {len(rows)} rows"
            + (f"; {name} better on {', '.join(wins[b])}" if wins[b] else "")
            + (f"; tie on {', '.join(wins['tie'])}" if wins["tie"] else "")
            + "."
        )
    return [*out, ""]


def levels_table(rows: list[Row]) -> list[str]:
    """The perturbation levels: family, row, env kwargs and what they stand for."""
    lines = ["| row | env kwargs added | stands for |", "|---|---|---|"]
    for r in rows:
        kw = ", ".join(f"`{k}={v:.6g}`" if isinstance(v, float) else f"`{k}={v}`" for k, v in r.env_kwargs.items()) or "none"
        sched = " + the failure per seed at reset (`failed_wheel`, `failure_time`)" if r.scheduled else ""
        lines.append(f"| {r.key} | {kw}{sched}{' (wheel ids only)' if r.wheels_only else ''} | {r.meaning} |")
    return lines


def feasibility_summary_lines(doc: dict[str, Any]) -> list[str]:
    """Per agent and failure row, every controller's success against the momentum-feasibility bound, one line each.

    ``doc``: results.json's ``agents``. A controller: ``success % (bound: feasible seeds %; success among them %)``.
    """
    out = []
    for name, a in doc.items():
        for key, res in a["rows"].items():
            if key.startswith("_") or "momentum_feasible" not in res["summary"].get("agent", {}):
                continue
            cells = [
                f"{comparison.NAMES.get(n, FAIR_LABELS.get(n, n))} {100 * s['success']['mean']:.0f} % "
                f"({100 * s['momentum_feasible']['mean']:.0f} %; {100 * s['success_given_feasible']['mean']:.0f} %)"
                for n, s in res["summary"].items()
            ]
            out.append(f"- `{name}` {key}: " + ", ".join(cells) + ".")
    return out


#: the moderate-level goal of a robust policy (issue 19 part 3): success and chatter bounds (chatter: the quality target's)
GOAL_SUCCESS, GOAL_CHATTER = 0.99, comparison.TARGETS["chatter"]


def _signed(v: dict[str, Any]) -> str:
    text = f"{v['mean_difference']:+.2f}"
    return f"**{text}**" if v["better"] == "agent" else text if v["better"] == "tie" else f"*{text}*"


def goal_met(res: dict[str, Any]) -> bool:
    """A row meets the robust goal: return better than PD and steering, success >= 99 %, chatter <= 1 %."""
    agent = res["summary"]["agent"]
    wins = all(res["paired"][b]["return"]["better"] == "agent" for b in ("pd", "steering"))
    return wins and agent["success"]["mean"] >= GOAL_SUCCESS and agent["chatter"]["mean"] <= GOAL_CHATTER


def nominal_targets(res: dict[str, Any], law: str = "pd") -> dict[str, tuple[float, bool]]:
    """The four quality targets on a row against ``law``, from its summary (``agents.runs.comparison.targets``' definitions)."""
    agent, other = res["summary"]["agent"], res["summary"][law]
    ret = res["paired"][law]["return"]
    effort = agent["control_effort"]["mean"] / other["control_effort"]["mean"]
    error, chatter = agent["steady_state_rms_error_deg"]["mean"], agent["chatter"]["mean"]
    at_most = comparison.TARGETS
    name = comparison.NAMES.get(law, FAIR_LABELS.get(law, law))
    return {
        f"return - {name}": (ret["mean_difference"], ret["better"] == "agent"),
        "steady-state error [deg]": (error, error <= at_most["steady_state_rms_error_deg"]),
        f"effort / {name}'s": (effort, effort <= at_most["effort_ratio"]),
        "chatter": (chatter, chatter <= at_most["chatter"]),
    }


def row_best_law(res: dict[str, Any], among: list[str] | None = None) -> str:
    """The best classical law of a row by ``agents.runs.comparison.best_law``'s rule (the highest mean return), from its means.

    The classical laws: ``among``, or every compared controller but the agent and ``agent@row base`` (the agent's own
    network).
    """
    names = among if among is not None else [n for n in res["summary"] if n in res["paired"] and not n.startswith("agent")]
    laws = {n: res["summary"][n] for n in names}
    means = comparison.Comparison("", {}, (0,), 1.0, metrics={n: {"return": np.array([s["return"]["mean"]])} for n, s in laws.items()})
    return comparison.best_law(means, a="")


def own_row(agent: dict[str, Any]) -> str | None:
    """The row an agent is judged on against the best law: ``nominal``, or a latency run's own delay row."""
    return "nominal" if "nominal" in agent["rows"] else next((k for k in agent["rows"] if k.startswith("delay-")), None)


def best_law_lines(doc: dict[str, Any]) -> list[str]:
    """Every agent's four quality targets against its row's best law (``row_best_law``) on ``own_row``, one line each."""
    out = []
    for name, a in doc.items():
        if (key := own_row(a)) is None:
            continue
        res = a["rows"][key]
        best = row_best_law(res)
        t = nominal_targets(res, best)
        cells = ", ".join(f"{k} {v:.3g} ({'met' if ok else 'MISSED'})" for k, (v, ok) in t.items())
        out.append(f"- `{name}` on {key}, best law {comparison.NAMES.get(best, best)}: {cells}; {sum(ok for _, ok in t.values())} of 4.")
    return out


def targets_lines(doc: dict[str, Any]) -> list[str]:
    """The robust agents' four quality targets on the nominal row, one line each."""
    out = []
    for name, a in doc.items():
        if not a.get("robust") or "nominal" not in a["rows"]:
            continue
        t = nominal_targets(a["rows"]["nominal"])
        cells = ", ".join(f"{k} {v:.3g} ({'met' if ok else 'MISSED'})" for k, (v, ok) in t.items())
        out.append(f"- `{name}` on the nominal env: {cells}.")
    return out


#: issue 27 part 6's goal: success within this of the momentum-feasibility bound where a wheel fails [fraction]
GOAL_BOUND_MARGIN = 0.01
#: the goal's steady-state bound [deg] where the navigation noise does not set a higher floor
GOAL_STEADY_STATE_DEG = comparison.TARGETS["steady_state_rms_error_deg"]


def goal_rows(agent: dict[str, Any]) -> list[str]:
    """The rows of issue 27's goal an agent is judged on: nominal and every moderate row it flew (a latency run: its delay row)."""
    return [k for k in agent["rows"] if k == "nominal" or k.endswith("-moderate")]


def goal_laws(res: dict[str, Any], robust: bool) -> list[str]:
    """The classical laws a row's goal is judged against: PD and steering tuned on the agent's training distribution, and FDI.

    ``--fair``'s ``pd_training``/``steering_training`` for a ``--robust`` agent, ``pd_nominal``/``steering_nominal`` for
    one trained on the nominal env (its training distribution); without ``--fair``'s columns, the per-row PD and
    steering (the oracle tuning: a stronger bar). On wheels ``pd_fdi`` and ``steering_fdi`` (the L-infinity map inside
    fault detection and reallocation, on the per-row gains: a stronger bar than the training tuning the goal asks for).
    """
    s = res["summary"]
    tuned = ("pd_training", "steering_training") if robust else ("pd_nominal", "steering_nominal")
    laws = [n for n in tuned if n in s] or [n for n in ("pd", "steering") if n in s]
    return [*laws, *(n for n in FDI_FAMILIES if n in s)]


def goal_cells(key: str, res: dict[str, Any], robust: bool) -> dict[str, tuple[str, bool | None]]:
    """Issue 27 part 6's five goal cells of one row against its best law of ``goal_laws``: (text, met; None: not measured).

    - return: the agent better than the best law (the highest mean return) beyond two standard errors;
    - success: within ``GOAL_BOUND_MARGIN`` of the agent's own momentum-feasibility bound on a failure row, >= 99 % elsewhere;
    - whole-episode chatter (``chatter_episode``, mean) <= 1 % of the limit;
    - steady-state RMS true error <= 0.005 deg, or, where the physics sets a floor, the lowest of the laws' means,
      whichever is larger: on a sensor row (the navigation noise) and on a failure row (an infeasible seed's stranded
      momentum leaves degrees of error to every controller);
    - tail: the agent's 1st-percentile return (``p99``, the bad side) at least the best law's.
    """
    s, laws = res["summary"], goal_laws(res, robust)
    best = row_best_law(res, laws)
    name = comparison.NAMES.get(best, FAIR_LABELS.get(best, best))
    agent, law = s["agent"], s[best]
    ret = res["paired"][best]["return"]
    cells: dict[str, tuple[str, bool | None]] = {
        "best law": (name, None),
        "return": (f"{ret['mean_difference']:+.3g} ({ret['standard_error']:.2g})", ret["better"] == "agent"),
    }
    success = agent["success"]["mean"]
    if "momentum_feasible" in agent:
        bound = agent["momentum_feasible"]["mean"]
        cells["success"] = (f"{100 * success:.1f} % (bound {100 * bound:.1f} %)", success >= bound - GOAL_BOUND_MARGIN)
    else:
        cells["success"] = (f"{100 * success:.1f} %", success >= GOAL_SUCCESS)
    if "chatter_episode" in agent:
        c = agent["chatter_episode"]["mean"]
        cells["chatter"] = (f"{100 * c:.2f} % (law {100 * law['chatter_episode']['mean']:.2f} %)", c <= GOAL_CHATTER)
    else:
        cells["chatter"] = ("n/a", None)
    floor = GOAL_STEADY_STATE_DEG
    if key.startswith("sensor-") or "momentum_feasible" in agent:
        floor = max(floor, min(s[n]["steady_state_rms_error_deg"]["mean"] for n in laws))
    ss = agent["steady_state_rms_error_deg"]["mean"]
    cells["steady state"] = (f"{ss:.3g} deg (<= {floor:.3g})", ss <= floor)
    if "p99" in agent["return"]:
        a99, l99 = agent["return"]["p99"], law["return"]["p99"]
        cells["tail"] = (f"{a99:.4g} vs {l99:.4g}", a99 >= l99)
    else:
        cells["tail"] = ("n/a", None)
    return cells


def goal_lines(doc: dict[str, Any]) -> list[str]:
    """Issue 27 part 6's goal, every cell of every agent's goal rows (``goal_rows``), and the count met per agent."""
    lines: list[str] = []
    best: dict[str, tuple[str, int, int]] = {}  # env id -> the agent meeting the goal on the largest share of its rows
    for name, a in doc.items():
        keys = goal_rows(a)
        if not keys:
            continue
        rows = [(k, goal_cells(k, a["rows"][k], bool(a.get("robust")))) for k in keys]
        heads = [h for h in rows[0][1] if h != "best law"]
        met = sum(all(ok for _, ok in (c[h] for h in heads)) for _, c in rows)
        lines += [
            f"`{name}` ({a['env_id'].split('/')[-1]}, {'--robust' if a.get('robust') else 'nominal'}"
            f"{', delay ' + str(a['delay']) if a.get('delay') else ''}): the goal met on {met} of {len(rows)} rows.",
            "",
            "| row | best law | " + " | ".join(heads) + " |",
            "|---|---|" + "---|" * len(heads),
        ]
        mark = {True: "", False: " MISSED", None: ""}
        for key, c in rows:
            lines.append(f"| {key} | {c['best law'][0]} | " + " | ".join(f"{c[h][0]}{mark[c[h][1]]}" for h in heads) + " |")
        lines.append("")
        best[a["env_id"]] = max(best.get(a["env_id"], ("", -1, 1)), (name, met, len(rows)), key=lambda b: b[1] / b[2])
    for env_id, (name, met, n) in best.items():
        verdict = "meets the goal on every row" if met == n else f"meets it on the most rows, {met} of {n}"
        lines.append(f"- {env_id.split('/')[-1]}: `{name}` {verdict}.")
    return lines


#: the multiplicity's scopes: (metrics, laws; None: every law): the summary tables' return against PD and steering,
#: the return against every law, the four metrics of ``table.md``, every metric of results.json
MULTIPLICITY_SCOPES: dict[str, tuple[tuple[str, ...], tuple[str, ...] | None]] = {
    "summary": (("return",), ("pd", "steering")),
    "return": (("return",), None),
    "table": (tuple(TABLE_METRICS), None),
    "all": (tuple(METRICS), None),
}
#: a stricter bar for a cell to trust one at a time: beyond this many standard errors (0.27 % by chance)
STRICT_SE = 3.0


def multiplicity(doc: dict[str, Any]) -> dict[str, dict[str, float]]:
    """How many two-s.e. tests the benchmark made and how many "better" verdicts chance alone would give, per scope.

    ``doc``: results.json's ``agents``. A test: one paired verdict agent - law (row, law, metric) whose paired
    differences have a spread (standard error > 0; equal outcomes on every seed, as 100 % against 100 % success,
    test nothing). Per scope (``MULTIPLICITY_SCOPES``): ``tests``; ``expected_false_positives``, ``tests`` x
    ``TWO_SE_FALSE_POSITIVE_RATE`` (4.55 %): the count the two-s.e. rule would call better, in either direction, if
    no difference were real (an upper bound on the spurious ones, as most differences are real); ``better``: the
    verdicts that are not a tie; and the same beyond ``STRICT_SE`` standard errors (``expected_beyond_3_se``,
    ``beyond_3_se``). The tests share seeds and controllers, so they are correlated: the expected counts hold,
    their spread is wider than a binomial's.
    """
    out = {}
    for scope, (metrics, laws) in MULTIPLICITY_SCOPES.items():
        tests = better = strict = 0
        for agent in doc.values():
            for key, res in agent["rows"].items():
                if key.startswith("_"):
                    continue
                for law, verdicts in res["paired"].items():
                    if laws is not None and law not in laws:
                        continue
                    for metric in metrics:
                        v = verdicts[metric]
                        if v["standard_error"] > 0.0:
                            tests += 1
                            better += v["better"] != "tie"
                            strict += v["better"] != "tie" and abs(v["mean_difference"]) > STRICT_SE * v["standard_error"]
        out[scope] = {
            "tests": tests,
            "expected_false_positives": tests * TWO_SE_FALSE_POSITIVE_RATE,
            "better": better,
            "expected_beyond_3_se": tests * false_positive_rate(STRICT_SE),
            "beyond_3_se": strict,
        }
    return out


def success_tests(doc: dict[str, Any], n_seeds: int) -> list[dict[str, Any]]:
    """McNemar's exact test of every success verdict with a spread, from its mean and standard error (``discordant_counts``).

    One entry per (agent folder, row, law): ``agent``, ``row``, ``law``, ``a_only``, ``b_only``, ``p_value`` and the
    two-s.e. verdict's ``better``. Where the verdict holds its own ``mcnemar`` (runs since it exists), that is used.
    """
    out = []
    for name, agent in doc.items():
        for key, res in agent["rows"].items():
            if key.startswith("_"):
                continue
            for law, verdicts in res["paired"].items():
                v = verdicts["success"]
                if v["standard_error"] <= 0.0:
                    continue
                if "mcnemar" in v:
                    n_a, n_b, p = v["mcnemar"]["a_only"], v["mcnemar"]["b_only"], v["mcnemar"]["p_value"]
                else:
                    n_a, n_b = discordant_counts(v["mean_difference"], v["standard_error"], n_seeds)
                    p = binomial_two_sided_p(n_a, n_a + n_b)
                out.append({"agent": name, "row": key, "law": law, "a_only": n_a, "b_only": n_b, "p_value": p, "better": v["better"]})
    return out


def multiplicity_lines(doc: dict[str, Any], n_seeds: int) -> list[str]:
    """The multiplicity of ``multiplicity`` in a sentence per scope, and McNemar's test on success (``success_tests``)."""
    words = {
        "summary": "return against PD and steering (the summary tables)",
        "return": "return against every law",
        "table": f"the {len(TABLE_METRICS)} metrics of table.md",
        "all": "every metric of results.json",
    }
    lines = [
        f'- {words[scope]}: {m["tests"]} tests; by chance alone {m["expected_false_positives"]:.1f} "better" expected '
        f"({100 * TWO_SE_FALSE_POSITIVE_RATE:.2f} %), {m['better']} found; beyond {STRICT_SE:g} s.e. "
        f"{m['expected_beyond_3_se']:.1f} expected ({100 * false_positive_rate(STRICT_SE):.2f} %), {m['beyond_3_se']} found "
        f"({m['better'] - m['beyond_3_se']} between 2 and {STRICT_SE:g} s.e.)"
        for scope, m in multiplicity(doc).items()
    ]
    tests = success_tests(doc, n_seeds)
    exact = [t for t in tests if t["p_value"] < 0.05]
    agree = sum((t["p_value"] < 0.05) == (t["better"] != "tie") for t in tests)
    lines.append(
        f"- success, McNemar's exact test on the discordant seeds: {len(tests)} tests with a spread, {len(exact)} with p < 0.05 "
        f"({0.05 * len(tests):.1f} expected by chance); it agrees with the two-s.e. verdict on {agree} of {len(tests)}"
    )
    return lines


def summary_table(doc: dict[str, Any], robust: bool, delay: bool = False) -> list[str]:
    """The README's compact table of the nominal (``robust`` False) or the robust agents (``delay``: those trained for a latency).

    A cell: return difference agent - PD / agent - steering (**bold** agent better, *italic* the law better, plain a
    tie), then the agent's success and chatter; a moderate row that meets the goal of ``goal_met`` is marked "goal".
    """
    agents = [a for a in doc.values() if a.get("robust", False) == robust and bool(a.get("delay", 0)) == delay]
    if not agents:
        return []
    keys = [r.key for r in ROWS if any(r.key in a["rows"] for a in agents)]
    lines = [
        "| row | " + " | ".join(a["env_id"].split("/")[-1] for a in agents) + " |",
        "|---|" + "---|" * len(agents),
    ]
    for key in keys:
        cells = []
        for a in agents:
            res = a["rows"].get(key)
            if res is None:
                cells.append("n/a")
                continue
            agent = res["summary"]["agent"]
            cell = (
                f"{_signed(res['paired']['pd']['return'])} / {_signed(res['paired']['steering']['return'])} "
                f"({100 * agent['success']['mean']:.0f} %, {100 * agent['chatter']['mean']:.2f} %)"
            )
            cells.append(cell + (" goal" if key.endswith("-moderate") and goal_met(res) else ""))
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return lines


def summary_document(doc: dict[str, Any], n_seeds: int) -> list[str]:
    """``summary.md``'s lines from results.json's ``agents`` (``--summarize`` rebuilds it from a committed results.json)."""
    summary = ["# The robustness benchmark in brief (the README's tables)", ""]
    for robust, delay, title in (
        (False, False, "agents trained on the nominal env"),
        (True, False, "agents trained with --robust"),
        (True, True, "agents trained with --robust for a known latency (--env-kwargs control_delay:1 observe_action:True)"),
    ):
        if table := summary_table(doc, robust, delay):
            summary += [f"## {title}", "", *table, ""]
    if lines := targets_lines(doc):
        summary += ["## The robust agents' four quality targets on the nominal env (200 seeds; effort: ratio of means)", "", *lines, ""]
    summary += ["## Every agent's four quality targets against the best law of its row (200 seeds; effort: ratio of means)", ""]
    summary += [*best_law_lines(doc), ""]
    if lines := feasibility_summary_lines(doc):
        summary += ["## Success against the momentum-feasibility bound (success (feasible seeds; success among them))", "", *lines, ""]
    summary += ["## Multiplicity (two-s.e. tests made, and the false positives expected of them by chance)", ""]
    summary += [*multiplicity_lines(doc, n_seeds), ""]
    summary += ["## Issue 27's goal: each agent against the best classical law of its training distribution", ""]
    summary += [
        "Per row (nominal and the moderate rows): the best law of `goal_laws` (PD and steering tuned on the agent's "
        "training distribution, and on wheels PD+FDI and steering+FDI), then the five cells of `goal_cells`; MISSED marks "
        "a cell that misses.",
        "",
        *goal_lines(doc),
    ]
    return summary


def plot(path: Path, sections: list[tuple[Agent, dict[str, Any], list[Row]]]) -> None:
    """Per agent: the paired return difference agent - each law (2 s.e. bars), and every controller's steady-state error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"pd": "C1", "steering": "C2", "base": "C3", "agent": "C0", "pd_fdi": "C4", "steering_fdi": "C5"}
    fig, axes = plt.subplots(len(sections), 2, figsize=(13, 3.6 * len(sections)), squeeze=False)
    for (agent, res, rows), (ax_d, ax_e) in zip(sections, axes, strict=True):
        x = np.arange(len(rows))
        names = list(res[rows[0].key]["summary"])
        labels = column_labels(agent, names)
        pairs = [n for n in names if n != "agent"]
        for j, b in enumerate(pairs):
            off = (j - (len(pairs) - 1) / 2) * 0.2
            d = np.array([res[r.key]["paired"][b]["return"]["mean_difference"] for r in rows])
            se = np.array([res[r.key]["paired"][b]["return"]["standard_error"] for r in rows])
            color = colors.get(b, f"C{6 + j % 4}")
            ax_d.errorbar(x + off, d, yerr=2 * se, fmt="o", color=color, capsize=3, label=f"agent - {labels[b]}")
        ax_d.axhline(0.0, color="grey", lw=0.8)
        ax_d.set(ylabel="return difference", title=f"{agent.env_id}: agent - law (±2 s.e.; > 0: agent better)")
        for j, n in enumerate(names):
            off = (j - (len(names) - 1) / 2) * 0.15
            e = np.array([res[r.key]["summary"][n]["steady_state_rms_error_deg"]["mean"] for r in rows])
            ax_e.plot(x + off, np.maximum(e, 1e-7), "o", color=colors.get(n, f"C{6 + j % 4}"), label=labels[n])
        ax_e.set(yscale="log", ylabel="steady-state true error [deg]", title=f"{agent.env_id}: steady-state RMS true error (mean)")
        for ax in (ax_d, ax_e):
            ax.set_xticks(x, [r.key for r in rows], rotation=35, ha="right", fontsize=8)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    files.atomic_save(path, lambda tmp: tmp.write_bytes(buf.getvalue()))


def main(argv: list[str] | None = None) -> None:
    """Evaluate every agent and law on every row; write table.md, robustness.png and results.json."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", nargs="+", default=None, help="env ids (default: every pointing id with a pretrained folder)")
    p.add_argument("--seeds", type=int, default=None, help="evaluation seeds per row, from 60,000,000 (default 200)")
    p.add_argument("--rows", nargs="+", default=None, help=f"row keys or families (default: all): {', '.join(ROW_BY_KEY)}")
    p.add_argument(
        "--baseline-tuning", choices=TUNING_MODES, default="row", help="row: retuned per row (default); nominal: the run's gains"
    )
    p.add_argument(
        "--fair",
        action="store_true",
        help="add the laws tuned on the nominal env and on the training distribution, and the agent on its base retuned per row",
    )
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--pretrained", type=Path, default=ROOT / "pretrained", help="where the agents' folders are")
    p.add_argument("--quick", action="store_true", help="2 seeds, rows nominal and delay-moderate, one agent, tuning on 2 seeds")
    p.add_argument(
        "--summarize", type=Path, default=None, metavar="RESULTS_JSON", help="only rebuild summary.md in --out from a results.json"
    )
    a = p.parse_args(argv)
    if a.summarize is not None:
        try:
            committed = json.loads(a.summarize.read_text())
            n = int(committed["seeds"].split("(")[1].split()[0])  # "60000000 .. 60000199 (200 seeds)"
            agents = committed["agents"]
        except (OSError, ValueError, KeyError, IndexError, TypeError, AttributeError) as e:
            raise SystemExit(f"--summarize {a.summarize}: not a results.json this script wrote (its 'seeds' and 'agents'): {e!r}") from None
        a.out.mkdir(parents=True, exist_ok=True)
        files.atomic_write_text(a.out / "summary.md", "\n".join(summary_document(agents, n)))
        print(f"wrote {a.out / 'summary.md'} from {a.summarize}")
        return
    n_seeds = a.seeds if a.seeds is not None else 2 if a.quick else 200
    if not 1 <= n_seeds <= 10_000_000:
        raise SystemExit(f"--seeds must be in [1, 10,000,000] (the block from {EVAL_BASE:,} stays its own), got {n_seeds}.")
    if a.fair and a.baseline_tuning != "row":
        raise SystemExit("--fair adds columns beside the per-row tuning: use it with --baseline-tuning row (the default).")
    rows = select_rows(a.rows if a.rows is not None else list(QUICK_ROWS) if a.quick else None)
    found = discover(a.pretrained, a.env)
    if a.quick and a.env is None:
        found = found[:1]
    if not found:
        raise SystemExit(f"no pretrained folder of a pointing task {a.env or POINTING_IDS} in {a.pretrained}.")
    seeds = list(range(EVAL_BASE, EVAL_BASE + n_seeds))
    t0 = time.perf_counter()
    sections, doc, cache = [], {}, {}  # type: ignore[var-annotated]
    plan = [(run, cfg, env_rows) for run, cfg in found if (env_rows := [r for r in rows if applies(r, cfg)])]  # a run may fly none
    if not plan:
        keys = [r.key for r in rows]
        raise SystemExit(f"--rows {keys}: no pretrained folder flies any of them (a latency run flies its delay row alone).")
    bar = tqdm(total=sum(len(r) for _, _, r in plan), desc="robustness", unit="row", file=sys.stderr)
    for run, cfg, env_rows in plan:
        agent = Agent(run, cfg)
        tuning_seeds = list(agent.seeds.tuning[:2] if a.quick else agent.seeds.tuning)
        res: dict[str, Any] = {"_tuning_seeds": tuning_seeds}
        for row in env_rows:
            bar.set_postfix_str(f"{agent.env_id.split('/')[-1]}: {row.key}")
            kw = {**agent.env_kwargs, **row.env_kwargs}
            laws = classical(agent, kw, a.baseline_tuning, tuning_seeds, cache)
            row_base = laws[agent.base_family][0] if agent.residual is not None else None
            if a.fair:
                laws.update(fair_laws(agent, tuning_seeds, cache))
            policies = {"agent": agent.policy, **{k: law for k, (law, _) in laws.items()}}
            if (base := agent.base(a.baseline_tuning)) is not None:
                policies["base"] = base
            if a.fair and (on_row_base := agent.on_base(row_base)) is not None:
                policies["agent_row_base"] = on_row_base
            options = failure_reset_options(agent, row, seeds, cache)
            cmp = comparison.compare(policies, agent.env_id, seeds, kw, reset_options=options)
            res[row.key] = {
                "env_kwargs": kw,
                **({"reset_options": {k: v.tolist() for k, v in options.items()}} if options else {}),
                "gains": {k: rec["gains"] for k, (_, rec) in laws.items()},
                "points": {k: rec.get("point", {}) for k, (_, rec) in laws.items()},
                **summary_of(cmp, [n for n in policies if n != "agent"]),
            }
            bar.update()
        sections.append((agent, res, env_rows))
        doc[str(run.name)] = {"env_id": agent.env_id, "kind": agent.kind, "robust": agent.robust, "delay": agent.delay, "rows": res}
    bar.close()
    elapsed = time.perf_counter() - t0
    cmd = "python experiments/robustness.py " + " ".join(sys.argv[1:] if argv is None else argv)
    text = [
        "# Robustness benchmark: the committed agents and the classical laws under uncertainty",
        "",
        f"`{cmd.strip()}` ({elapsed:.0f} s). {n_seeds} seeds per row, {baselines.seed_span(seeds)}: fresh (disjoint from "
        "training, tuning, the held-out seeds and the 50,000,000 block), one deterministic episode each, the same initial "
        "conditions and the same perturbation draws for every controller. Each agent flies the row's env alone (a robust "
        "agent's training randomisation is replaced by the row's). PD and steering are tuned by the grid "
        "protocol of `agents.control.tuning` "
        + (
            "on each row's own randomised env (`--baseline-tuning row`)."
            if a.baseline_tuning == "row"
            else "once, on the nominal env (`--baseline-tuning nominal`)."
        )
        + " Mean ± std over the seeds; the difference columns give the mean paired difference agent - law and its "
        "standard error in parentheses; **bold**: the agent better (beyond two standard errors and 0.1 % of the values), "
        "else the better law or a tie. Errors are true (the opNav envs: the camera axis against the real planet).",
        "",
        "## Perturbation levels (why: `envs/uncertainty_levels.py`'s docstring)",
        "",
        *levels_table(rows),
        "",
        "![robustness](robustness.png)",
        "",
    ]
    for agent, res, env_rows in sections:
        text += section(agent, res, env_rows, a.baseline_tuning)
    a.out.mkdir(parents=True, exist_ok=True)
    files.atomic_write_text(a.out / "table.md", "\n".join(text))
    files.atomic_write_text(
        a.out / "results.json",
        json.dumps(
            {"command": cmd.strip(), "seeds": baselines.seed_span(seeds), "baseline_tuning": a.baseline_tuning, "agents": doc}, indent=1
        )
        + "\n",
    )
    files.atomic_write_text(a.out / "summary.md", "\n".join(summary_document(doc, n_seeds)))
    plot(a.out / "robustness.png", sections)
    print("\n".join(text))
    print(f"\nwrote {a.out / 'table.md'}, summary.md, robustness.png and results.json to {a.out} in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
