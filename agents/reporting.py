"""Agent-versus-PD comparison on held-out seeds: the PD baseline, ``metrics.json``, ``report.md`` and plots.

Both controllers run from the same initial conditions (one episode per held-out seed,
:func:`agents.evaluation.evaluate`). The verdict of each metric compares the means
with the paired per-seed differences: a difference within two standard errors of
the mean paired difference is reported as a tie, never as a win.

Plots are PNG files drawn with matplotlib's Agg backend: the attitude error against
time (log scale) for a few seeds, the torque histories of one seed, and the
learning curve (``EvalCallback`` mean return against env steps) with the PD
baseline's mean return on the same episodes as a horizontal line.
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

from agents.evaluation import METRICS, Rollout, chatter_per_axis, evaluate, rollout, summarize
from agents.mrp_feedback import MRPFeedback
from agents.residual import ResidualConfig, ResidualPolicy
from agents.run_folder import RunSeeds, atomic_save, atomic_write_text, load_policy, training_segments
from agents.tuning import tune_pd_gains

matplotlib.use("Agg")
import matplotlib.pyplot as plt

__all__ = [
    "METRIC_LABELS",
    "Comparison",
    "agent_policy",
    "compare",
    "comparison_table",
    "evaluate_run",
    "load_or_tune_pd",
    "metrics_document",
    "pd_baseline",
    "plot_attitude_error",
    "plot_chatter",
    "plot_learning_curve",
    "plot_torques",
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
RULE_SETTLING_TIME = 20.0
#: relative difference of two means below which they count as equal: too small to matter, not a win
EQUIVALENCE = 1e-3

#: The quality targets of a learned controller, relative to PD where they say so (``targets``).
TARGETS = {
    "steady_state_rms_error_deg": 0.005,  # [deg], at most
    "effort_ratio": 1.5,  # control effort / PD's, at most
    "chatter": 0.01,  # fraction of the torque limit per step, at most
}
NAMES = {"agent": "agent", "pd": "PD"}


@dataclass
class Comparison:
    """Rollouts and per-seed metrics of each controller (``"agent"``, ``"pd"``) on the same seeds."""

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


def pd_baseline(
    env_id: str, env_kwargs: dict[str, Any], mode: str, tuning_seeds: Sequence[int], record: dict[str, Any] | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The PD baseline and its ``pd_tuning.json`` record.

    Args:
        env_id: registered env id.
        env_kwargs: env arguments.
        mode: ``"grid"`` (:func:`agents.tuning.tune_pd_gains` on ``tuning_seeds``, training
            seeds only) or ``"rule"`` (``MRPFeedback.from_env`` default gains).
        tuning_seeds: training-side seeds for the grid search.
        record: a previous record (``K``, ``P``); its gains are reused without searching.
    """
    env = gym.make(env_id, **env_kwargs)
    try:
        if record is not None:
            return MRPFeedback.from_env(env, K=float(record["K"]), P=float(record["P"])), dict(record)
        if mode == "grid":
            tuning = tune_pd_gains(env_id, list(tuning_seeds), env_kwargs)
            return tuning.controller(env), {"mode": "grid", "seeds": list(tuning_seeds), **tuning.as_dict()}
        if mode == "rule":
            pd = MRPFeedback.from_env(env, settling_time=RULE_SETTLING_TIME)
            return pd, {"mode": "rule", "K": pd.K, "P": pd.P, "settling_time": RULE_SETTLING_TIME, "damping_ratio": 0.9}
        raise ValueError(f"pd tuning mode must be 'grid' or 'rule', got {mode!r}.")
    finally:
        env.close()


def metrics_document(cmp: Comparison, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """JSON-friendly per-seed and summary metrics of every controller (plus ``extra`` entries)."""
    doc: dict[str, Any] = {"env_id": cmp.env_id, "env_kwargs": cmp.env_kwargs, "seeds": list(cmp.seeds), "tolerance_deg": cmp.tolerance_deg}
    for name, m in cmp.metrics.items():
        doc[name] = {"per_seed": {k: [float(x) for x in v] for k, v in m.items()}, "summary": summarize(m)}
        doc[name]["chatter_per_axis"] = chatter_per_axis(cmp.rollouts[name]).tolist() if name in cmp.rollouts else None
    doc["verdict"] = verdict(cmp)
    if {"agent", "pd"} <= set(cmp.metrics):
        doc["targets"] = targets(cmp)
    return {**doc, **(extra or {})}


def verdict(cmp: Comparison, a: str = "agent", b: str = "pd") -> dict[str, dict[str, Any]]:
    """Which controller is better on each metric, from the paired per-seed differences ``a - b``.

    ``better`` is ``a``, ``b`` or ``"tie"`` (equal means, a mean difference within two
    standard errors of the paired differences, or one below ``EQUIVALENCE`` (0.1 %) of the
    metric's magnitude: a residual agent that acts as PD near the reference differs from it
    there by a few parts in 1e5, which is no win; one seed gives no error estimate).
    """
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
    """Markdown table: metric, mean ± std of each controller over the seeds, and the better one."""
    names = list(cmp.metrics)
    head = "| metric | " + " | ".join(f"{NAMES.get(n, n)} (mean ± std)" for n in names) + " | better |"
    rows = [head, "|" + "---|" * (len(names) + 2)]
    v = verdict(cmp) if {"agent", "pd"} <= set(names) else {}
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
        better = NAMES.get(v[key]["better"], v[key]["better"]) if v else ""
        rows.append(f"| {METRIC_LABELS[key][0]} | " + " | ".join(cells) + f" | {better} |")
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
    """One line per quality target: the measured value, the threshold, met or missed."""
    t = targets(cmp)
    mark = {True: "met", False: "**missed**"}
    r = t["return"]
    return [
        f"- return better than PD's: paired difference {_fmt(r['value'])} (standard error {_fmt(r['standard_error'])}): {mark[r['met']]}",
        f"- steady-state RMS attitude error {_fmt(t['steady_state_rms_error_deg']['value'])} deg "
        f"<= {_fmt(TARGETS['steady_state_rms_error_deg'])} deg: {mark[t['steady_state_rms_error_deg']['met']]}",
        f"- control effort {_fmt(t['effort_ratio']['value'])}x PD's <= {_fmt(TARGETS['effort_ratio'])}x: {mark[t['effort_ratio']['met']]}",
        f"- chatter {_fmt(100 * t['chatter']['value'])} % of the torque limit per step <= {_fmt(100 * TARGETS['chatter'])} %: "
        f"{mark[t['chatter']['met']]}",
    ]


def verdict_lines(cmp: Comparison) -> list[str]:
    """One honest sentence per metric, and an overall count."""
    v = verdict(cmp)
    lines, wins = [], {"agent": 0, "pd": 0, "tie": 0}
    for key, r in v.items():
        wins[r["better"]] += 1
        what = "tie (within two standard errors, or below 0.1 % of the values)" if r["better"] == "tie" else f"{NAMES[r['better']]} better"
        lines.append(
            f"- {METRIC_LABELS[key][0]}: {what}; mean paired difference agent - PD = {_fmt(r['mean_difference'])}"
            f" (standard error {_fmt(r['standard_error'])}, {'higher' if r['higher_is_better'] else 'lower'} is better)."
        )
    lines.append(f"- Overall: agent better on {wins['agent']}, PD better on {wins['pd']}, tie on {wins['tie']} of {len(v)} metrics.")
    return lines


def write_report(path: str | Path, cmp: Comparison, title: str, sections: dict[str, list[str]], plots: Sequence[str] = ()) -> str:
    """Write ``report.md`` (table, verdict, the given sections, plots) atomically; return its text."""
    n = len(cmp.seeds)
    intro = (
        f"Held-out comparison on {cmp.env_id} with env kwargs {cmp.env_kwargs or '{}'}: one deterministic episode per seed, "
        f"{n} seeds ({cmp.seeds[0]} .. {cmp.seeds[-1]}), the same initial conditions for both controllers. "
        f"Success: final attitude error < {cmp.tolerance_deg:g} deg. Chatter: the mean per-step torque change over the "
        "second half of the episode as a fraction of the torque limit, on the worst axis (`chatter.png` shows them all)."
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
    """Attitude error [deg] against time, agent (solid) and PD (dashed) from the same initial conditions, log scale."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i in range(min(n_seeds, len(cmp.seeds))):
        color = f"C{i}"
        for name, style in (("agent", "-"), ("pd", "--")):
            ro = cmp.rollouts[name]
            ax.plot(ro.time, np.maximum(ro.attitude_error_deg[:, i], 1e-6), style, color=color, label=f"{NAMES[name]}, seed {cmp.seeds[i]}")
    ax.axhline(cmp.tolerance_deg, color="grey", lw=0.8, ls=":", label=f"tolerance {cmp.tolerance_deg:g} deg")
    ax.set(yscale="log", xlabel="time [s]", ylabel="attitude error [deg]", title=f"Attitude error, {cmp.env_id}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save_figure(fig, path)


def plot_torques(path: str | Path, cmp: Comparison, index: int = 0) -> None:
    """Commanded body torque [N m] per axis of agent and PD for seed ``cmp.seeds[index]``."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    for axis, ax in enumerate(axes):
        for name, style in (("agent", "-"), ("pd", "--")):
            ro = cmp.rollouts[name]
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
    for name, color, style, width in (("agent", "C0", "-", 2.5), ("pd", "C1", "--", 1.5)):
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


def plot_learning_curve(path: str | Path, evaluations: str | Path, pd_return: float | None, label: str = "PD baseline") -> bool:
    """EvalCallback mean return (± std) against env steps, with the PD mean return as a line; False if no data."""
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
    if pd_return is not None:
        ax.axhline(pd_return, color="k", ls="--", label=f"{label}: {pd_return:.3g}")
    ax.set(xlabel="env steps", ylabel="episode return", title="Learning curve")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save_figure(fig, path)
    return True


def _span(seeds: Sequence[int]) -> str:
    s = list(seeds)
    return f"{s[0]} .. {s[-1]} ({len(s)} seeds)" if s else "none"


def load_or_tune_pd(
    src: Path, out: Path | None, cfg: dict[str, Any], seeds: RunSeeds, pd_mode: str | None = None
) -> tuple[MRPFeedback, dict[str, Any]]:
    """The run's PD baseline: the gains in ``src/pd_tuning.json`` if present (and ``pd_mode`` is None), else tuned.

    Tuning uses ``pd_mode`` (default: the config's ``pd_tuning``) on the training-side seeds
    ``seeds.pd_tuning``; the record is written to ``out/pd_tuning.json`` unless ``out`` is None.
    """
    rec_file = src / "pd_tuning.json"
    record = json.loads(rec_file.read_text()) if rec_file.is_file() and pd_mode is None else None
    mode = pd_mode or cfg.get("pd_tuning", "grid")
    how = f"gains from {rec_file}" if record else f"{mode} (search on training seeds {_span(seeds.pd_tuning)})" if mode == "grid" else mode
    print(f"PD baseline: {how}")
    pd, record = pd_baseline(cfg["env_id"], cfg["env_kwargs"] or {}, mode, seeds.pd_tuning, record)
    if out is not None:
        write_json(out / "pd_tuning.json", record)
    return pd, record


def agent_policy(
    src: Path, cfg: dict[str, Any], model_path: Path, seeds: RunSeeds, trained_pd: MRPFeedback | None = None
) -> tuple[Any, Any]:
    """The saved model and the policy it makes: normalised, and on the PD law it was trained with if it is a residual.

    A residual always acts on the run's own PD gains (``src/pd_tuning.json``, or ``trained_pd``
    when the caller has them), whatever baseline it is compared with.
    """
    model, agent = load_policy(cfg["algo"], model_path)
    if cfg.get("kind", "pure") == "residual":
        base = trained_pd if trained_pd is not None else load_or_tune_pd(src, None, cfg, seeds)[0]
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
    """Compare a saved model with PD on held-out seeds; write pd_tuning.json, metrics.json, plots and report.md.

    Args:
        src: the run folder (``config.yml``, ``evaluations.npz``, ``pd_tuning.json``, ``training.json``).
        out: where to write (``src`` itself after training; a new folder for ``--eval-only``).
        cfg: the run's config.
        model_path: the model ``.zip`` (its ``VecNormalize`` statistics are found beside it).
        n_held_out: number of held-out seeds ``10_000_000 + k``; default: the recorded set.
        pd_mode: ``"grid"`` or ``"rule"``; default: reuse ``src/pd_tuning.json`` if present, else the config's mode.
        command: the evaluation command line, when it is not the training command.
    """
    env_id, kw = cfg["env_id"], cfg["env_kwargs"] or {}
    seeds = RunSeeds.from_config(cfg["seeds"], n_held_out)
    pd, record = load_or_tune_pd(src, out, cfg, seeds, pd_mode)
    model, agent = agent_policy(src, cfg, model_path, seeds, pd if pd_mode is None else None)
    print(f"evaluating agent and PD on held-out seeds {_span(seeds.held_out)}")
    cmp = compare({"agent": agent, "pd": pd}, env_id, seeds.held_out, kw)
    pd_cb = float(rollout(pd, env_id, seeds.eval_callback, kw).reward.sum(axis=0).mean())
    extra = {
        "model": str(model_path),
        "num_timesteps": int(model.num_timesteps),
        "pd_gains": {"K": pd.K, "P": pd.P},
        "pd_eval_callback_return": pd_cb,
        "run_seeds": seeds.as_dict(),
    }
    write_json(out / "metrics.json", metrics_document(cmp, extra))
    plot_attitude_error(out / "attitude_error.png", cmp)
    plot_torques(out / "torques.png", cmp)
    plot_chatter(out / "chatter.png", cmp)
    plots = ["attitude_error.png", "torques.png", "chatter.png"]
    if plot_learning_curve(
        out / "learning_curve.png", src / "evaluations.npz", pd_cb, f"PD on the same {len(seeds.eval_callback)} episodes"
    ):
        plots.append("learning_curve.png")
    segments = training_segments(src)
    gains = f"- {record.get('mode', 'given')} gains: K = {pd.K:.6g} N m, P = {pd.P:.6g} N m s"
    if "settling_time" in record:
        gains += f" (settling time {record['settling_time']:g} s, damping ratio {record['damping_ratio']:g})"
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
            f"- PD gain search: {_span(seeds.pd_tuning)}",
            f"- held out (this comparison only): {_span(seeds.held_out)}; disjoint from all of the above (asserted).",
        ],
        "PD baseline": [gains, f"- mean return on the EvalCallback episodes: {pd_cb:.4g} (the line in the learning curve)"],
    }
    kind = cfg.get("kind", "pure")
    title = f"{'residual ' if kind == 'residual' else ''}{cfg['algo'].upper()} vs MRP PD on {env_id}"
    write_report(out / "report.md", cmp, title, sections, plots)
    print(f"\n{title} ({len(cmp.seeds)} held-out seeds)\n\n{comparison_table(cmp)}\n")
    print("\n".join(verdict_lines(cmp)))
    print(f"\nreport: {out / 'report.md'}")
    return cmp
