"""Agent against the classical baselines on held-out seeds: the baselines, ``metrics.json``, ``report.md`` and plots.

Two classical baselines, each tuned by the same grid protocol on the training-side seeds
(:mod:`agents.tuning`): the MRP PD law (``"pd"``, Basilisk mrpFeedback) and MRP steering on a
rate servo (``"steering"``, Basilisk mrpSteering + rateServoFullNonlinear). Every controller
runs from the same initial conditions (one episode per held-out seed,
:func:`agents.evaluation.evaluate`). The verdict of each metric compares the means
with the paired per-seed differences: a difference within two standard errors of
the mean paired difference is reported as a tie, never as a win.

A run folder keeps each baseline's tuning (``pd_tuning.json``, ``steering_tuning.json``) and
reuses it on ``--eval-only`` and ``--resume``; a folder from before the steering baseline has
no ``steering_tuning.json``, and its steering baseline is tuned then (and said so).

Plots are PNG files drawn with matplotlib's Agg backend: the attitude error against
time (log scale) for a few seeds, the torque histories of one seed, the torque changes, and
the learning curve (``EvalCallback`` mean return against env steps) with the baselines'
mean returns on the same episodes as horizontal lines.
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib
import numpy as np
from numpy.typing import NDArray

from agents.evaluation import METRICS, SUCCESS_HOLD_S, Rollout, chatter_per_axis, evaluate, rollout, summarize
from agents.control.mrp_feedback import MRPFeedback
from agents.control.residual import ResidualConfig, ResidualPolicy
from agents.runs.folder import RunSeeds, atomic_save, atomic_write_text, load_policy, training_segments
from agents.control.tuning import PD, STEERING, ControllerFamily, grid_search

matplotlib.use("Agg")
import matplotlib.pyplot as plt

__all__ = [
    "METRIC_LABELS",
    "Comparison",
    "agent_policy",
    "classical_baseline",
    "compare",
    "comparison_table",
    "evaluate_run",
    "gains_line",
    "load_or_tune",
    "load_or_tune_pd",
    "metrics_document",
    "pd_baseline",
    "plot_attitude_error",
    "plot_chatter",
    "plot_learning_curve",
    "plot_torques",
    "residual_family",
    "targets",
    "verdict",
    "write_report",
]

#: metric -> (label with unit, higher is better)
METRIC_LABELS: dict[str, tuple[str, bool]] = {
    "return": ("return", True),
    "final_attitude_error_deg": ("final attitude error [deg]", False),
    "steady_state_rms_error_deg": ("steady-state RMS attitude error, last 100 s [deg]", False),
    "settling_time_s": ("settling time [s]", False),
    "final_rate_error": ("final rate error [rad/s]", False),
    "control_effort": ("control effort [N m s]", False),
    "chatter": ("chatter, mean torque change per step / limit [%]", False),
    "success": ("success rate", True),
}
PERCENT_METRICS = ("success", "chatter")
#: settling time [s] of the ``--pd-tuning rule`` gains (``agents.mrp_feedback.gains_from_settling_time``, damping 0.9)
RULE_SETTLING_TIME = PD.rule["settling_time"]
#: relative difference of two means below which they count as equal: too small to matter, not a win
EQUIVALENCE = 1e-3

#: The quality targets of a learned controller, relative to PD where they say so (``targets``).
TARGETS = {
    "steady_state_rms_error_deg": 0.005,  # [deg], at most
    "effort_ratio": 1.5,  # control effort / PD's, at most
    "chatter": 0.01,  # fraction of the torque limit per step, at most
}
NAMES = {"agent": "agent", "pd": "PD", "steering": "steering"}
#: the classical baselines every run is compared with, in report order
BASELINES: tuple[ControllerFamily, ...] = (PD, STEERING)
#: line styles of the controllers in the plots
STYLES = {"agent": ("-", "C0", 2.5), "pd": ("--", "C1", 1.5), "steering": (":", "C2", 1.5)}


@dataclass
class Comparison:
    """Rollouts and per-seed metrics of each controller (``"agent"``, ``"pd"``, ``"steering"``) on the same seeds."""

    env_id: str
    env_kwargs: dict[str, Any]
    seeds: tuple[int, ...]
    tolerance_deg: float
    rollouts: dict[str, Rollout] = field(default_factory=dict)
    metrics: dict[str, dict[str, NDArray[np.float64]]] = field(default_factory=dict)


def compare(
    policies: dict[str, Any], env_id: str, seeds: Sequence[int], env_kwargs: dict[str, Any] | None = None, tolerance_deg: float = 1.0
) -> Comparison:
    """Evaluate every policy (SB3 ``predict`` signature) on one episode per seed, deterministically."""
    cmp = Comparison(env_id, dict(env_kwargs or {}), tuple(int(s) for s in seeds), tolerance_deg)
    for name, policy in policies.items():
        cmp.rollouts[name], cmp.metrics[name] = evaluate(policy, env_id, cmp.seeds, cmp.env_kwargs, tolerance_deg)
    return cmp


def classical_baseline(
    family: ControllerFamily,
    env_id: str,
    env_kwargs: dict[str, Any],
    mode: str,
    tuning_seeds: Sequence[int],
    record: dict[str, Any] | None = None,
) -> tuple[Any, dict[str, Any]]:
    """A classical baseline and its ``{family}_tuning.json`` record.

    Args:
        family: the controller family (``agents.tuning.PD`` or ``agents.tuning.STEERING``).
        env_id: registered env id.
        env_kwargs: env arguments.
        mode: ``"grid"`` (:func:`agents.tuning.grid_search` on ``tuning_seeds``, training
            seeds only) or ``"rule"`` (the family's rule design point, no search).
        tuning_seeds: training-side seeds for the grid search.
        record: a previous record (its gains); reused without searching.
    """
    env = gym.make(env_id, **env_kwargs)
    try:
        if record is not None:
            return family.build(env, record), dict(record)
        if mode == "grid":
            tuning = grid_search(family, env_id, list(tuning_seeds), env_kwargs)
            return tuning.controller(env), {"mode": "grid", "seeds": list(tuning_seeds), **tuning.as_dict()}
        if mode == "rule":
            gains = family.gains(env.unwrapped.core, dict(family.rule))
            return family.build(env, gains), {"mode": "rule", **gains, **family.rule}
        raise ValueError(f"{family.name} tuning mode must be 'grid' or 'rule', got {mode!r}.")
    finally:
        env.close()


def pd_baseline(
    env_id: str, env_kwargs: dict[str, Any], mode: str, tuning_seeds: Sequence[int], record: dict[str, Any] | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The PD baseline and its ``pd_tuning.json`` record: :func:`classical_baseline` of ``agents.tuning.PD``."""
    return classical_baseline(PD, env_id, env_kwargs, mode, tuning_seeds, record)


def metrics_document(cmp: Comparison, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """JSON-friendly per-seed and summary metrics of every controller (plus ``extra`` entries)."""
    doc: dict[str, Any] = {"env_id": cmp.env_id, "env_kwargs": cmp.env_kwargs, "seeds": list(cmp.seeds), "tolerance_deg": cmp.tolerance_deg}
    for name, m in cmp.metrics.items():
        doc[name] = {"per_seed": {k: [float(x) for x in v] for k, v in m.items()}, "summary": summarize(m)}
        doc[name]["chatter_per_axis"] = chatter_per_axis(cmp.rollouts[name]).tolist() if name in cmp.rollouts else None
    doc["verdict"] = verdict(cmp)  # agent vs PD (the first pair), as before the steering baseline
    names = list(cmp.metrics)
    for i, a in enumerate(names):  # every other pair: agent vs steering, PD vs steering
        for b in names[i + 1 :]:
            if (a, b) != tuple(names[:2]):
                doc[f"verdict_{a}_vs_{b}"] = verdict(cmp, a, b)
    if "agent" in cmp.metrics:
        for b in (n for n in cmp.metrics if n != "agent"):
            doc["targets" if b == "pd" else f"targets_vs_{b}"] = targets(cmp, "agent", b)
    return {**doc, **(extra or {})}


def comparison_pairs(cmp: Comparison) -> list[tuple[str, str]]:
    """The pairs a report compares: the first controller (the agent) against each of the others."""
    names = list(cmp.metrics)
    return [(names[0], b) for b in names[1:]]


def verdict(cmp: Comparison, a: str | None = None, b: str | None = None) -> dict[str, dict[str, Any]]:
    """Which controller is better on each metric, from the paired per-seed differences ``a - b``.

    ``better`` is ``a``, ``b`` or ``"tie"`` (equal means, a mean difference within two
    standard errors of the paired differences, or one below ``EQUIVALENCE`` (0.1 %) of the
    metric's magnitude: a residual agent that acts as PD near the reference differs from it
    there by a few parts in 1e5, which is no win; one seed gives no error estimate).
    Default pair: the first two controllers of ``cmp`` (agent and PD).
    """
    names = list(cmp.metrics)
    a, b = a or names[0], b or names[1]
    out = {}
    for key in METRICS:
        d = np.asarray(cmp.metrics[a][key]) - np.asarray(cmp.metrics[b][key])
        mean = float(d.mean())
        se = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else 0.0
        higher = METRIC_LABELS[key][1]
        scale = max(abs(float(np.mean(cmp.metrics[a][key]))), abs(float(np.mean(cmp.metrics[b][key]))))
        # within two standard errors, or too close to matter (identical closed loops near the reference)
        tie = mean == 0.0 or (d.size > 1 and abs(mean) <= 2.0 * se) or abs(mean) <= EQUIVALENCE * scale
        better = "tie" if tie else a if (mean > 0) == higher else b
        out[key] = {"better": better, "mean_difference": mean, "standard_error": se, "higher_is_better": higher}
    return out


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def comparison_table(cmp: Comparison) -> str:
    """Markdown table: metric, mean ± std of each controller over the seeds, and the better one of each compared pair."""
    names = list(cmp.metrics)
    pairs = comparison_pairs(cmp)
    verdicts = {pair: verdict(cmp, *pair) for pair in pairs}
    head = "| metric | " + " | ".join(f"{NAMES.get(n, n)} (mean ± std)" for n in names)
    head += "".join(f" | better: {NAMES.get(a, a)} or {NAMES.get(b, b)}" for a, b in pairs) + " |"
    rows = [head, "|" + "---|" * (len(names) + len(pairs) + 1)]
    for key in METRICS:
        cells = []
        for n in names:
            s = summarize({key: cmp.metrics[n][key]})[key]
            if key == "success":
                cells.append(f"{_fmt(100 * s['mean'])} %")
            elif key in PERCENT_METRICS:
                cells.append(f"{_fmt(100 * s['mean'])} ± {_fmt(100 * s['std'])}")
            else:
                cells.append(f"{_fmt(s['mean'])} ± {_fmt(s['std'])}")
        cells += [NAMES.get(v[key]["better"], v[key]["better"]) for v in verdicts.values()]
        rows.append(f"| {METRIC_LABELS[key][0]} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def targets(cmp: Comparison, a: str = "agent", b: str = "pd") -> dict[str, dict[str, Any]]:
    """The four quality targets of controller ``a`` against ``b``, each with its value, threshold and whether it is met.

    * ``return``: better than ``b``'s, the mean paired difference beyond two standard errors;
    * ``steady_state_rms_error_deg``: mean over seeds <= 0.005 deg;
    * ``effort_ratio``: mean control effort / ``b``'s mean <= 1.5;
    * ``chatter``: mean over seeds <= 1 % of the torque limit per step.
    """
    ret = verdict(cmp, a, b)["return"]
    m_a, m_b = cmp.metrics[a], cmp.metrics[b]
    ratio = float(np.mean(m_a["control_effort"]) / np.mean(m_b["control_effort"]))
    ss, chat = float(np.mean(m_a["steady_state_rms_error_deg"])), float(np.mean(m_a["chatter"]))
    return {
        "return": {"value": ret["mean_difference"], "standard_error": ret["standard_error"], "met": ret["better"] == a},
        "steady_state_rms_error_deg": {
            "value": ss,
            "at_most": TARGETS["steady_state_rms_error_deg"],
            "met": ss <= TARGETS["steady_state_rms_error_deg"],
        },
        "effort_ratio": {"value": ratio, "at_most": TARGETS["effort_ratio"], "met": ratio <= TARGETS["effort_ratio"]},
        "chatter": {"value": chat, "at_most": TARGETS["chatter"], "met": chat <= TARGETS["chatter"]},
    }


def target_lines(cmp: Comparison) -> list[str]:
    """One line per quality target: the measured value, the threshold, met or missed; the relative ones per baseline."""
    mark = {True: "met", False: "**missed**"}
    baselines = [b for b in cmp.metrics if b != "agent"]
    per = {b: targets(cmp, "agent", b) for b in baselines}
    t = per[baselines[0]]
    lines = [
        f"- return better than {NAMES.get(b, b)}'s: paired difference {_fmt(per[b]['return']['value'])} "
        f"(standard error {_fmt(per[b]['return']['standard_error'])}): {mark[per[b]['return']['met']]}"
        for b in baselines
    ]
    lines.append(
        f"- steady-state RMS attitude error {_fmt(t['steady_state_rms_error_deg']['value'])} deg "
        f"<= {_fmt(TARGETS['steady_state_rms_error_deg'])} deg: {mark[t['steady_state_rms_error_deg']['met']]}"
    )
    lines += [
        f"- control effort {_fmt(per[b]['effort_ratio']['value'])}x {NAMES.get(b, b)}'s <= {_fmt(TARGETS['effort_ratio'])}x: "
        f"{mark[per[b]['effort_ratio']['met']]}"
        for b in baselines
    ]
    lines.append(
        f"- chatter {_fmt(100 * t['chatter']['value'])} % of the torque limit per step <= {_fmt(100 * TARGETS['chatter'])} %: "
        f"{mark[t['chatter']['met']]}"
    )
    return lines


def verdict_lines(cmp: Comparison) -> list[str]:
    """One honest sentence per metric and compared pair, and an overall count per pair."""
    lines = []
    for a, b in comparison_pairs(cmp):
        v = verdict(cmp, a, b)
        na, nb = NAMES.get(a, a), NAMES.get(b, b)
        wins = {a: 0, b: 0, "tie": 0}
        for key, r in v.items():
            wins[r["better"]] += 1
            tie = "tie (within two standard errors, or below 0.1 % of the values)"
            what = tie if r["better"] == "tie" else f"{NAMES.get(r['better'], r['better'])} better"
            lines.append(
                f"- {METRIC_LABELS[key][0]}: {what}; mean paired difference {na} - {nb} = {_fmt(r['mean_difference'])}"
                f" (standard error {_fmt(r['standard_error'])}, {'higher' if r['higher_is_better'] else 'lower'} is better)."
            )
        lines.append(f"- Overall: {na} better on {wins[a]}, {nb} better on {wins[b]}, tie on {wins['tie']} of {len(v)} metrics.")
        lines.append("")
    return lines[:-1]


def write_report(path: str | Path, cmp: Comparison, title: str, sections: dict[str, list[str]], plots: Sequence[str] = ()) -> str:
    """Write ``report.md`` (table, verdict, the given sections, plots) atomically; return its text."""
    n = len(cmp.seeds)
    intro = (
        f"Held-out comparison on {cmp.env_id} with env kwargs {cmp.env_kwargs or '{}'}: one deterministic episode per seed, "
        f"{n} seeds ({cmp.seeds[0]} .. {cmp.seeds[-1]}), the same initial conditions for every controller. "
        "Attitude error: the true pointing error where the env reports one (the camera axis against the real planet "
        "direction on the opNav envs), else the guidance's. "
        f"Success: attitude error < {cmp.tolerance_deg:g} deg over the last {SUCCESS_HOLD_S:g} s. Chatter: the mean per-step "
        "torque change over the second half of the episode as a fraction of the torque limit, on the worst axis "
        "(`chatter.png` shows them all)."
    )
    text = [f"# {title}", "", intro, "", comparison_table(cmp), "", "## Verdict", "", *verdict_lines(cmp), ""]
    text += ["## Quality targets", "", *target_lines(cmp), ""]
    for heading, lines in sections.items():
        text += [f"## {heading}", "", *lines, ""]
    if plots:
        text += ["## Plots", "", *(f"![{p}]({p})" for p in plots), ""]
    out = "\n".join(text)
    atomic_write_text(path, out)
    return out


def write_json(path: str | Path, doc: Any) -> None:
    """Write ``doc`` as indented JSON atomically."""
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")


def _save_figure(fig: Any, path: str | Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_save(path, lambda tmp: tmp.write_bytes(buf.getvalue()))


def plot_attitude_error(path: str | Path, cmp: Comparison, n_seeds: int = 3) -> None:
    """Attitude error [deg] against time, agent (solid), PD (dashed), steering (dotted) from the same initial conditions, log scale."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i in range(min(n_seeds, len(cmp.seeds))):
        color = f"C{i}"
        for name in cmp.rollouts:
            style, ro = STYLES[name][0], cmp.rollouts[name]
            ax.plot(ro.time, np.maximum(ro.attitude_error_deg[:, i], 1e-6), style, color=color, label=f"{NAMES[name]}, seed {cmp.seeds[i]}")
    ax.axhline(cmp.tolerance_deg, color="grey", lw=0.8, ls="-.", label=f"tolerance {cmp.tolerance_deg:g} deg")
    ax.set(yscale="log", xlabel="time [s]", ylabel="attitude error [deg]", title=f"Attitude error, {cmp.env_id}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save_figure(fig, path)


def plot_torques(path: str | Path, cmp: Comparison, index: int = 0) -> None:
    """Commanded body torque [N m] per axis of every controller for seed ``cmp.seeds[index]``."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for axis, ax in enumerate(axes):
        for name in cmp.rollouts:
            style, ro = STYLES[name][0], cmp.rollouts[name]
            ax.step(ro.time, ro.torque_B[:, index, axis], style, where="post", label=NAMES[name], lw=1.0)
        ax.set_ylabel(f"torque {'xyz'[axis]} [N m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_title(f"Body torque, seed {cmp.seeds[index]}, {cmp.env_id}")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    _save_figure(fig, path)


def plot_chatter(path: str | Path, cmp: Comparison) -> None:
    """Histogram of the per-step torque changes ``|u_k - u_(k-1)|`` / limit over the second half, every axis and seed."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    floor = 1e-7
    bins = np.logspace(np.log10(floor), np.log10(2.0), 61)
    for name in cmp.rollouts:
        style, color, width = STYLES[name]
        du = cmp.rollouts[name].torque_changes
        du = du[du.shape[0] // 2 :].ravel()
        label = f"{NAMES[name]}: mean {100 * float(du.mean()):.3g} %"
        ax.hist(np.clip(du, floor, 2.0), bins=bins, histtype="step", lw=width, ls=style, color=color, label=label)
    ax.axvline(TARGETS["chatter"], color="grey", ls=":", label=f"{100 * TARGETS['chatter']:g} % of the limit")
    ax.set(
        xscale="log",
        xlabel=f"|u_k - u_(k-1)| / torque limit (values below {floor:g} in the first bin)",
        ylabel="steps x axes x seeds",
        title=f"Torque changes per step, second half of the episode, {cmp.env_id}",
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save_figure(fig, path)


def plot_learning_curve(path: str | Path, evaluations: str | Path, baselines: dict[str, float] | None = None) -> bool:
    """EvalCallback mean return (± std) against env steps, each baseline's mean return (label -> return) as a line; False if no data."""
    if not Path(evaluations).is_file():
        return False
    with np.load(evaluations) as data:
        steps, results = data["timesteps"], data["results"]
    if steps.size == 0:
        return False
    mean, std = results.mean(axis=1), results.std(axis=1)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(steps, mean, "o-", ms=3, label=f"agent, EvalCallback mean over {results.shape[1]} episodes")
    ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
    for (label, ret), style in zip((baselines or {}).items(), ("--", ":", "-."), strict=False):
        ax.axhline(ret, color="k", ls=style, label=f"{label}: {ret:.3g}")
    ax.set(xlabel="env steps", ylabel="episode return", title="Learning curve")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save_figure(fig, path)
    return True


def _span(seeds: Sequence[int]) -> str:
    s = list(seeds)
    return f"{s[0]} .. {s[-1]} ({len(s)} seeds)" if s else "none"


def load_or_tune(
    family: ControllerFamily, src: Path, out: Path | None, cfg: dict[str, Any], seeds: RunSeeds, mode: str | None = None
) -> tuple[Any, dict[str, Any]]:
    """A run's classical baseline: the gains in ``src/{family}_tuning.json`` if present (and ``mode`` is None), else tuned.

    Tuning uses ``mode`` (default: the config's ``pd_tuning``, which the ``--pd-tuning`` flag sets for
    every classical baseline) on the training-side seeds ``seeds.pd_tuning``; the record is
    written to ``out/{family}_tuning.json`` unless ``out`` is None. A run folder made before a
    baseline existed has no record of it: the baseline is tuned then, and the printout says so.
    """
    rec_file = src / f"{family.name}_tuning.json"
    record = json.loads(rec_file.read_text()) if rec_file.is_file() and mode is None else None
    mode = mode or cfg.get("pd_tuning", "grid")
    how = f"gains from {rec_file}" if record else f"{mode} (search on training seeds {_span(seeds.pd_tuning)})" if mode == "grid" else mode
    if record is None and not rec_file.is_file() and (src / "metrics.json").is_file():  # evaluated before, without it
        how += f"; {src} has no {rec_file.name} (evaluated before this baseline existed), so it is tuned now"
    print(f"{NAMES[family.name]} baseline: {how}")
    controller, record = classical_baseline(family, cfg["env_id"], cfg["env_kwargs"] or {}, mode, seeds.pd_tuning, record)
    if out is not None:
        write_json(out / rec_file.name, record)
    return controller, record


def load_or_tune_pd(
    src: Path, out: Path | None, cfg: dict[str, Any], seeds: RunSeeds, pd_mode: str | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The run's PD baseline (``pd_tuning.json``): :func:`load_or_tune` of ``agents.tuning.PD``."""
    return load_or_tune(PD, src, out, cfg, seeds, pd_mode)


def gains_line(name: str, record: dict[str, Any]) -> str:
    """How a baseline's gains came about, for the report."""
    mode = record.get("mode", "given")
    if name == "pd":
        line = f"- PD, {mode} gains: K = {record['K']:.6g} N m, P = {record['P']:.6g} N m s"
    else:
        limit = record.get("integral_limit")
        line = (
            f"- steering, {mode} gains: K1 = {record['K1']:.6g} rad/s, K3 = {record.get('K3', 0.0):.6g} rad/s, "
            f"omega_max = {math.degrees(record['omega_max']):.6g} deg/s, P = {record['P']:.6g} N m s, "
            f"Ki = {record.get('Ki', 0.0):.6g} N m, integral limit {'none' if limit is None else f'{limit:.6g} rad'}"
        )
    point = [f"{_AXIS_LABELS[k][0]} {'none' if v is None else f'{v:g}{_AXIS_LABELS[k][1]}'}" for k, v in record.items() if k in _AXES[name]]
    return line + (f" ({', '.join(point)})" if point else "")


_AXES = {family.name: set(family.axes) for family in BASELINES}
#: design parameter -> (label, unit) in the report
_AXIS_LABELS = {
    "settling_time": ("settling time", " s"),
    "damping_ratio": ("damping ratio", ""),
    "omega_max_deg": ("rate limit", " deg/s"),
    "integral_time": ("integral time", " s"),
}


def residual_family(cfg: dict[str, Any]) -> ControllerFamily:
    """The classical family under a residual run's agent (``residual.base``: PD by default, or steering)."""
    return STEERING if (cfg.get("residual") or {}).get("base", "pd") == "steering" else PD


def agent_policy(
    src: Path, cfg: dict[str, Any], model_path: Path, seeds: RunSeeds, trained: dict[str, Any] | None = None
) -> tuple[Any, Any]:
    """The saved model and the policy it makes: normalised, and on the classical law it was trained with if it is a residual.

    A residual always acts on the run's own tuned gains of its base (``src/pd_tuning.json`` or
    ``src/steering_tuning.json``, or ``trained[name]`` when the caller has them), whatever
    baseline it is compared with.
    """
    if cfg.get("backend") == "rllib":  # an RLlib checkpoint; ray is imported only for such a run
        from agents.runs.rllib import load_rllib_policy

        model, agent = load_rllib_policy(model_path)
    else:
        model, agent = load_policy(cfg["algo"], model_path)
    if cfg.get("kind", "pure") == "residual":
        family = residual_family(cfg)
        base = (trained or {}).get(family.name) or load_or_tune(family, src, None, cfg, seeds)[0]
        agent = ResidualPolicy(base, agent, ResidualConfig.from_dict(cfg["residual"]))
    return model, agent


def evaluate_run(
    src: Path,
    out: Path,
    cfg: dict[str, Any],
    model_path: Path,
    n_held_out: int | None = None,
    pd_mode: str | None = None,
    command: str | None = None,
) -> Comparison:
    """Compare a saved model with PD and steering on held-out seeds; write the tunings, metrics.json, plots and report.md.

    Args:
        src: the run folder (``config.yml``, ``evaluations.npz``, ``pd_tuning.json``, ``steering_tuning.json``, ``training.json``).
        out: where to write (``src`` itself after training; a new folder for ``--eval-only``).
        cfg: the run's config.
        model_path: the model ``.zip`` (its ``VecNormalize`` statistics are found beside it).
        n_held_out: number of held-out seeds ``10_000_000 + k``; default: the recorded set.
        pd_mode: ``"grid"`` or ``"rule"`` for both baselines; default: reuse ``src/{pd,steering}_tuning.json``
            where present, else the config's mode.
        command: the evaluation command line, when it is not the training command.
    """
    env_id, kw = cfg["env_id"], cfg["env_kwargs"] or {}
    seeds = RunSeeds.from_config(cfg["seeds"], n_held_out)
    baselines, records = {}, {}
    for family in BASELINES:
        baselines[family.name], records[family.name] = load_or_tune(family, src, out, cfg, seeds, pd_mode)
    model, agent = agent_policy(src, cfg, model_path, seeds, baselines if pd_mode is None else None)
    print(f"evaluating agent, PD and steering on held-out seeds {_span(seeds.held_out)}")
    cmp = compare({"agent": agent, **baselines}, env_id, seeds.held_out, kw)
    callback = {name: float(rollout(c, env_id, seeds.eval_callback, kw).reward.sum(axis=0).mean()) for name, c in baselines.items()}
    pd = baselines["pd"]
    extra = {
        "model": str(model_path),
        "num_timesteps": int(model.num_timesteps),
        "pd_gains": {"K": pd.K, "P": pd.P},
        "pd_eval_callback_return": callback["pd"],
        "steering_gains": {k: v for k, v in records["steering"].items() if k not in ("mode", "seeds", "table", "mean_return")},
        "steering_eval_callback_return": callback["steering"],
        "run_seeds": seeds.as_dict(),
    }
    write_json(out / "metrics.json", metrics_document(cmp, extra))
    plot_attitude_error(out / "attitude_error.png", cmp)
    plot_torques(out / "torques.png", cmp)
    plot_chatter(out / "chatter.png", cmp)
    plots = ["attitude_error.png", "torques.png", "chatter.png"]
    n_cb = len(seeds.eval_callback)
    lines = {f"{NAMES[name]} on the same {n_cb} episodes": ret for name, ret in callback.items()}
    if plot_learning_curve(out / "learning_curve.png", src / "evaluations.npz", lines):
        plots.append("learning_curve.png")
    segments = training_segments(src)
    sections = {
        "Run": [
            f"- training command: `{cfg.get('command', '?')}`",
            *([f"- evaluation command: `{command}`"] if command else []),
            f"- model: `{model_path}` ({cfg['algo']}, {model.num_timesteps} env steps of {cfg.get('n_timesteps', '?')} planned)",
            *(
                f"- training: steps {s['start_steps']} -> {s['end_steps']} in {s['wall_time_s']} s ({s['fps']} steps/s), {s['status']}"
                if s["wall_time_s"] is not None
                else f"- training: steps {s['start_steps']} -> {s['end_steps']} (wall time unknown), {s['status']}"
                for s in segments
            ),
        ],
        "Seeds": [
            f"- training envs: {_span(seeds.train)}",
            f"- EvalCallback: {_span(seeds.eval_callback)}",
            f"- PD and steering gain search: {_span(seeds.pd_tuning)}",
            f"- held out (this comparison only): {_span(seeds.held_out)}; disjoint from all of the above (asserted).",
        ],
        "Classical baselines": [
            *(gains_line(name, records[name]) for name in baselines),
            *(
                f"- {NAMES[name]}: mean return on the EvalCallback episodes {ret:.4g} (a line in the learning curve)"
                for name, ret in callback.items()
            ),
        ],
    }
    kind = cfg.get("kind", "pure")
    title = f"{'residual ' if kind == 'residual' else ''}{cfg['algo'].upper()} vs MRP PD and MRP steering on {env_id}"
    write_report(out / "report.md", cmp, title, sections, plots)
    print(f"\n{title} ({len(cmp.seeds)} held-out seeds)\n\n{comparison_table(cmp)}\n")
    print("\n".join(verdict_lines(cmp)))
    print(f"\nreport: {out / 'report.md'}")
    return cmp
