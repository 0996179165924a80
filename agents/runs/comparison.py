"""Agent against the classical baselines on the same seeds: the rollouts, per-seed metrics, verdicts and quality targets.

Every controller runs from the same initial conditions (one episode per held-out seed,
:func:`agents.evaluation.evaluate`). The verdict of each metric compares the means with the paired
per-seed differences: a difference within two standard errors of the mean paired difference is
reported as a tie, never as a win. The table and the sentences of ``report.md`` are written here too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.agents.evaluation import GNC_METRICS, METRICS, WHEEL_GNC_METRICS, Rollout, chatter_per_axis, evaluate, summarize
from attitude_gym.agents.runs.significance import mcnemar, paired_difference

__all__ = [
    "EQUIVALENCE",
    "METRIC_LABELS",
    "NAMES",
    "TARGETS",
    "Comparison",
    "best_law",
    "compare",
    "comparison_from_document",
    "comparison_pairs",
    "comparison_table",
    "metrics_document",
    "target_lines",
    "targets",
    "verdict",
    "verdict_lines",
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
#: relative difference of two means below which they count as equal: too small to matter, not a win
EQUIVALENCE = 1e-3

#: The quality targets of a learned controller, relative to a classical law where they say so (``targets``): PD in
#: ``targets``, each other law in ``targets_vs_<law>``, and the best law of the comparison (``best_law``) in
#: ``targets_vs_best_law``, the one that decides whether a learned controller is worth flying.
TARGETS = {
    "steady_state_rms_error_deg": 0.005,  # [deg], at most
    "effort_ratio": 1.5,  # control effort / PD's, at most
    "chatter": 0.01,  # fraction of the torque limit per step, at most
}
#: controller -> its name in the tables; ``"base"``: a residual's own base law alone, where it is neither PD nor steering
NAMES = {"agent": "agent", "pd": "PD", "steering": "steering", "pd_fdi": "PD+FDI", "steering_fdi": "steering+FDI", "base": "base"}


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
    policies: dict[str, Any],
    env_id: str,
    seeds: Sequence[int],
    env_kwargs: dict[str, Any] | None = None,
    tolerance_deg: float = 1.0,
    progress: bool = False,
    rollout_fn: Callable[..., Rollout] | None = None,
    reset_options: dict[str, Any] | None = None,
) -> Comparison:
    """Evaluate every policy (SB3 ``predict`` signature) on one episode per seed, deterministically; ``progress``: a bar per policy.

    ``rollout_fn``: the episodes' runner (``agents.evaluation.evaluate``'s; default the env's ``rollout``).
    ``reset_options``: the same reset options for every policy (``agents.evaluation.rollout``'s).
    """
    cmp = Comparison(env_id, dict(env_kwargs or {}), tuple(int(s) for s in seeds), tolerance_deg)
    for name, policy in policies.items():
        label = f"held-out {NAMES.get(name, name)}" if progress else None
        cmp.rollouts[name], cmp.metrics[name] = evaluate(
            policy,
            env_id,
            cmp.seeds,
            cmp.env_kwargs,
            tolerance_deg,
            progress=label,
            rollout_fn=rollout_fn,
            reset_options=reset_options,
        )
    return cmp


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
        best = best_law(cmp)
        doc["best_law"] = {"name": best, "chosen_by": "highest mean return", "mean_return": float(np.mean(cmp.metrics[best]["return"]))}
        doc["targets_vs_best_law"] = targets(cmp, "agent", best)
    return {**doc, **(extra or {})}


def comparison_from_document(doc: dict[str, Any]) -> Comparison:
    """The per-seed metrics of a ``metrics.json`` document as a :class:`Comparison` (no rollouts), controllers in its order.

    Verdicts and targets of a committed run can be judged again from it without re-running an episode.
    """
    cmp = Comparison(doc["env_id"], dict(doc["env_kwargs"]), tuple(doc["seeds"]), float(doc["tolerance_deg"]))
    for name, entry in doc.items():
        if isinstance(entry, dict) and "per_seed" in entry:
            cmp.metrics[name] = {k: np.asarray(v, dtype=float) for k, v in entry["per_seed"].items()}
    return cmp


def best_law(cmp: Comparison, a: str = "agent") -> str:
    """The best classical law of a comparison: of the controllers other than ``a``, the one with the highest mean return.

    One law for all four targets, chosen by return, not a best per metric: the return is the objective the agent
    is trained on and the classical laws are tuned for (the grid protocol maximises it), so the law of the best
    return is the one a GNC engineer would fly instead, and the effort budget is then that law's effort. A best per
    metric would judge against a composite (the effort of one law, the return of another) that no controller
    achieves. The law is chosen on the same seeds it is judged on; the maximum of the laws' means is biased
    upwards (the winner's curse), which raises the bar for ``a``, never lowers it. Equal means: the first in
    ``cmp``'s order (PD, steering, then the FDI laws and the residual's base).
    """
    laws = [n for n in cmp.metrics if n != a]
    if not laws:
        raise ValueError(f"best_law needs a classical law beside {a!r} in the comparison, which has only {list(cmp.metrics)}.")
    return max(laws, key=lambda n: float(np.mean(cmp.metrics[n]["return"])))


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

    Success, binary per seed, also gets McNemar's exact test (``agents.runs.significance.mcnemar``) beside its paired
    difference and standard error: ``out["success"]["mcnemar"]`` holds the seeds only ``a`` succeeds on
    (``a_only``), only ``b`` (``b_only``) and the two-sided ``p_value``. It does not change ``better``.
    """
    names = list(cmp.metrics)
    a, b = a or names[0], b or names[1]
    out = {}
    for key in METRICS:
        mean, se = paired_difference(cmp.metrics[a][key], cmp.metrics[b][key])
        n = np.size(cmp.metrics[a][key])
        higher = METRIC_LABELS[key][1]
        scale = max(abs(float(np.mean(cmp.metrics[a][key]))), abs(float(np.mean(cmp.metrics[b][key]))))
        # within two standard errors, or too close to matter (identical closed loops near the reference)
        tie = mean == 0.0 or (n > 1 and abs(mean) <= 2.0 * se) or abs(mean) <= EQUIVALENCE * scale
        better = "tie" if tie else a if (mean > 0) == higher else b
        out[key] = {"better": better, "mean_difference": mean, "standard_error": se, "higher_is_better": higher}
    out["success"]["mcnemar"] = mcnemar(cmp.metrics[a]["success"], cmp.metrics[b]["success"])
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


#: the GNC acceptance metrics in the report's table (``agents.evaluation``'s module docstring), with their units
GNC_LABELS = {
    "settling_time_band_s": "settling time to 2 % [s]",
    "overshoot_deg": "overshoot [deg]",
    "peak_rate_deg_s": "peak body rate [deg/s]",
    "chatter_episode": "chatter, whole episode",
    "ape_deg": "APE, second half [deg]",
    "rpe_deg": "RPE, 10 s windows [deg]",
    "wheel_speed_margin": "wheel speed margin",
    "wheel_speed_excess": "speed excess over L-infinity",
    "wheel_speed_excess_steps": "steps with an excess > 1 %",
    "peak_motor_power_w": "peak motor power [W]",
}


def gnc_table(cmp: Comparison) -> str:
    """Markdown table of the GNC acceptance metrics: mean / 99th percentile of the bad tail / worst seed, per controller."""
    names = list(cmp.metrics)
    keys = [k for k in (*GNC_METRICS, *WHEEL_GNC_METRICS) if all(k in cmp.metrics[n] for n in names)]
    rows = ["| metric | " + " | ".join(f"{NAMES.get(n, n)} (mean / p99 / worst)" for n in names) + " |", "|" + "---|" * (len(names) + 1)]
    for key in keys:
        cells = []
        for n in names:
            s = summarize({key: cmp.metrics[n][key]})[key]
            cells.append(f"{_fmt(s['mean'])} / {_fmt(s['p99'])} / {_fmt(s['worst'])}")
        rows.append(f"| {GNC_LABELS.get(key, key)} | " + " | ".join(cells) + " |")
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
    best = best_law(cmp)
    vs = targets(cmp, "agent", best)
    met = [k for k, v in vs.items() if v["met"]]
    lines.append(
        f"- against the best law, {NAMES.get(best, best)} (the highest mean return of the {len(baselines)} classical laws): "
        f"{len(met)} of {len(vs)} targets met (return {_fmt(vs['return']['value'])}, s.e. {_fmt(vs['return']['standard_error'])}: "
        f"{mark[vs['return']['met']]}; effort {_fmt(vs['effort_ratio']['value'])}x: {mark[vs['effort_ratio']['met']]}; "
        "the error and chatter targets are absolute)"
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
            exact = ""
            if "mcnemar" in r:
                mc = r["mcnemar"]
                exact = f"; McNemar's exact test: {mc['a_only']} seeds {na} only, {mc['b_only']} {nb} only, p = {_fmt(mc['p_value'])}"
            lines.append(
                f"- {METRIC_LABELS[key][0]}: {what}; mean paired difference {na} - {nb} = {_fmt(r['mean_difference'])}"
                f" (standard error {_fmt(r['standard_error'])}, {'higher' if r['higher_is_better'] else 'lower'} is better){exact}."
            )
        lines.append(f"- Overall: {na} better on {wins[a]}, {nb} better on {wins[b]}, tie on {wins['tie']} of {len(v)} metrics.")
        lines.append("")
    return lines[:-1]
