"""A run's evaluation: its agent against the classical baselines on held-out seeds, written as ``metrics.json``, ``report.md`` and plots.

:func:`evaluate_run` loads the agent through its backend (``agents.runs.backend``), the baselines
through :mod:`agents.runs.baselines`, compares them (:mod:`agents.runs.comparison`) and writes the
files (:mod:`agents.runs.plots` draws the figures).

A residual whose base law is neither baseline (PD with the residual's integral gain ``Ki > 0``) gets
its base law alone as a column too (``"base"``), so the table shows what the learned part adds to
it. On a wheel env the report has a "Reaction wheels" section: per controller the fraction of
steps with a wheel at its speed limit (momentum saturated) and with a motor at its torque limit
(``agents.evaluation.wheel_saturation``), over the episode and over its second half, and the peak
wheel speed; ``wheels.png`` shows the wheel speeds of one seed against their limit.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from attitude_gym.agents.control.residual import ResidualPolicy
from attitude_gym.agents.evaluation import SUCCESS_HOLD_S, WHEEL_LIMIT_MARGIN, Rollout, rollout
from attitude_gym.agents.runs import backend
from attitude_gym.agents.runs.baselines import BASELINES, fdi_baselines, gains_line, load_or_tune, residual_law, seed_span
from attitude_gym.agents.runs.comparison import (
    NAMES,
    Comparison,
    compare,
    comparison_table,
    gnc_table,
    metrics_document,
    target_lines,
    verdict_lines,
)
from attitude_gym.agents.runs.config import RunConfig, RunSeeds
from attitude_gym.agents.runs.files import atomic_write_text, training_segments
from attitude_gym.agents.runs.plots import plot_attitude_error, plot_chatter, plot_learning_curve, plot_torques, plot_wheels

__all__ = ["agent_policy", "evaluate_run", "residual_base", "wheel_lines", "wheel_summary", "write_json", "write_report"]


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
    if next(iter(cmp.rollouts.values())).wheel_torques is not None:
        intro += (
            " Reaction wheels: the effort is the motor torques' sum over wheels of |u_i| dt, the chatter that of each "
            "wheel's motor torque as a fraction of `wheel_max_torque`, on the worst wheel."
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


def agent_policy(src: Path, cfg: RunConfig, model_path: Path, seeds: RunSeeds, trained: dict[str, Any] | None = None) -> tuple[Any, Any]:
    """The saved model and the policy it makes: normalised, and on the classical law it was trained with if it is a residual.

    A residual always acts on the run's own tuned gains of its base (``src/pd_tuning.json`` or
    ``src/steering_tuning.json``, or ``trained[name]`` when the caller has them), whatever
    baseline it is compared with.
    """
    model, agent = backend.get(cfg).load_policy(model_path, cfg)  # ray is imported only for an RLlib run
    if (settings := cfg.residual_settings) is not None:
        base = residual_law(src, None, cfg, seeds, trained)
        agent = ResidualPolicy(base, agent, settings)
    return model, agent


def residual_base(cfg: RunConfig, baselines: dict[str, Any]) -> Any | None:
    """A residual run's base law alone, when it is neither of ``baselines`` (PD with the residual's ``Ki > 0``); else None."""
    settings = cfg.residual_settings
    if settings is None:
        return None
    if settings.integral_gain == 0.0:
        return None  # the tuned PD or steering baseline itself
    return settings.base_law(baselines[settings.family.name])


def wheel_summary(ro: Rollout) -> dict[str, float] | None:
    """Wheel saturation figures of a rollout (means over seeds), None in torque mode.

    ``speed_saturation``: fraction of steps with a wheel at its speed limit; ``..._second_half``: over the
    episode's second half; ``torque_saturation``: with a motor at its torque limit; ``episodes_at_speed_limit``:
    fraction of seeds that ever reach it; ``peak_speed_fraction``: the largest ``|Omega_i| / wheel_max_speed``, mean over seeds.
    """
    if ro.wheel_speeds is None or ro.wheel_torques is None or ro.wheel_max_speed is None or ro.wheel_max_torque is None:
        return None
    frac = np.abs(ro.wheel_speeds) / ro.wheel_max_speed  # (T, S, N)
    at_speed = np.asarray((frac >= 1.0 - WHEEL_LIMIT_MARGIN).any(axis=2))  # (T, S)
    at_torque = (np.abs(ro.wheel_torques) >= (1.0 - WHEEL_LIMIT_MARGIN) * ro.wheel_max_torque).any(axis=2)
    half = at_speed.shape[0] // 2
    return {
        "speed_saturation": float(at_speed.mean()),
        "speed_saturation_second_half": float(at_speed[half:].mean()),
        "torque_saturation": float(at_torque.mean()),
        "episodes_at_speed_limit": float(at_speed.any(axis=0).mean()),
        "peak_speed_fraction": float(frac.max(axis=(0, 2)).mean()),
    }


def wheel_lines(cmp: Comparison) -> list[str]:
    """The report's wheel-saturation lines, one per controller; [] in torque mode."""
    lines = []
    for name, ro in cmp.rollouts.items():
        w = wheel_summary(ro)
        if w is None:
            return []
        lines.append(
            f"- {NAMES.get(name, name)}: a wheel at its speed limit in {100 * w['speed_saturation']:.3g} % of the steps "
            f"({100 * w['speed_saturation_second_half']:.3g} % in the second half; {100 * w['episodes_at_speed_limit']:.3g} % of the "
            f"episodes reach it), a motor at its torque limit in {100 * w['torque_saturation']:.3g} %, "
            f"peak wheel speed {100 * w['peak_speed_fraction']:.3g} % of the limit (mean over seeds)"
        )
    return lines


def evaluate_run(
    src: Path,
    out: Path,
    cfg: RunConfig,
    model_path: Path,
    n_held_out: int | None = None,
    tuning: str | None = None,
    command: str | None = None,
    progress: bool = False,
    rollout_fn: Callable[..., Rollout] | None = None,
) -> Comparison:
    """Compare a saved model with PD and steering on held-out seeds; write the tunings, metrics.json, plots and report.md.

    Args:
        src: the run folder (``config.yml``, ``evaluations.npz``, ``pd_tuning.json``, ``steering_tuning.json``, ``training.json``).
        out: where to write (``src`` itself after training; a new folder for ``--eval-only``).
        cfg: the run's config.
        model_path: the run's model (SB3: the ``.zip``, its ``VecNormalize`` statistics beside it; RLlib: a checkpoint directory).
        n_held_out: number of held-out seeds ``10_000_000 + k``; default: the recorded set.
        tuning: ``"grid"`` or ``"rule"`` for both baselines; default: reuse ``src/{pd,steering}_tuning.json``
            where present, else the config's mode.
        command: the evaluation command line, when it is not the training command.
        progress: progress bars during the baselines' grid search and the held-out rollouts.
        rollout_fn: what runs every episode of the comparison and of the EvalCallback lines, with
            ``agents.evaluation.rollout``'s signature (default: that, the env); ``attitude_gym.basilisk`` flies them in Basilisk.
    """
    env_id, kw = cfg.env_id, cfg.env_kwargs
    seeds = cfg.seeds.with_held_out(n_held_out)
    baselines, records = {}, {}
    for family in BASELINES:
        baselines[family.name], records[family.name] = load_or_tune(family, src, out, cfg, seeds, tuning, progress)
    model, agent = agent_policy(src, cfg, model_path, seeds, baselines if tuning is None else None)
    base = residual_base(cfg, baselines)
    fdi = fdi_baselines(env_id, kw, records)  # wheel envs: the same gains with FDI and L-infinity
    others = {**baselines, **fdi, **({"base": base} if base is not None else {})}
    print(f"evaluating agent, {', '.join(NAMES[n] for n in others)} on held-out seeds {seed_span(seeds.held_out)}")
    cmp = compare({"agent": agent, **others}, env_id, seeds.held_out, kw, progress=progress, rollout_fn=rollout_fn)
    run = rollout_fn or rollout
    callback = {name: float(run(c, env_id, seeds.eval_callback, kw).reward.sum(axis=0).mean()) for name, c in baselines.items()}
    pd = baselines["pd"]
    extra = {
        "model": str(model_path),
        "num_timesteps": int(model.num_timesteps),
        "pd_gains": {"K": pd.K, "P": pd.P},
        "pd_eval_callback_return": callback["pd"],
        "steering_gains": records["steering"]["gains"],
        "steering_point": records["steering"].get("point", {}),
        "steering_eval_callback_return": callback["steering"],
        "run_seeds": seeds.as_dict(),
        **({"base_law": repr(base)} if base is not None else {}),
        **({"wheels": {n: wheel_summary(ro) for n, ro in cmp.rollouts.items()}} if wheel_lines(cmp) else {}),
    }
    write_json(out / "metrics.json", metrics_document(cmp, extra))
    plot_attitude_error(out / "attitude_error.png", cmp)
    plot_torques(out / "torques.png", cmp)
    plot_chatter(out / "chatter.png", cmp)
    plots = ["attitude_error.png", "torques.png", "chatter.png"]
    if plot_wheels(out / "wheels.png", cmp):
        plots.insert(2, "wheels.png")
    n_cb = len(seeds.eval_callback)
    lines = {f"{NAMES[name]} on the same {n_cb} episodes": ret for name, ret in callback.items()}
    if plot_learning_curve(out / "learning_curve.png", src / "evaluations.npz", lines):
        plots.append("learning_curve.png")
    segments = training_segments(src)
    sections = {
        "Run": [
            f"- training command: `{'?' if cfg.command is None else cfg.command}`",
            *([f"- evaluation command: `{command}`"] if command else []),
            f"- model: `{model_path}` ({cfg.algo}, {model.num_timesteps} env steps of {cfg.n_timesteps} planned)",
            *(
                f"- training: steps {s['start_steps']} -> {s['end_steps']} in {s['wall_time_s']} s ({s['fps']} steps/s), {s['status']}"
                if s["wall_time_s"] is not None
                else f"- training: steps {s['start_steps']} -> {s['end_steps']} (wall time unknown), {s['status']}"
                for s in segments
            ),
        ],
        "Seeds": [
            f"- training envs: {seed_span(seeds.train)}",
            f"- EvalCallback: {seed_span(seeds.eval_callback)}",
            f"- PD and steering gain search: {seed_span(seeds.tuning)}",
            f"- held out (this comparison only): {seed_span(seeds.held_out)}; disjoint from all of the above (asserted).",
        ],
        "Classical baselines": [
            *(gains_line(name, records[name]) for name in baselines),
            *(gains_line(name, {}) for name in fdi),
            *(
                f"- {NAMES[name]}: mean return on the EvalCallback episodes {ret:.4g} (a line in the learning curve)"
                for name, ret in callback.items()
            ),
            *(
                [f"- base: the residual's own base law alone, {base!r} (the tuned PD with the residual's integral gain)"]
                if base is not None
                else []
            ),
        ],
    }
    if wheel_lines(cmp):
        sections["Reaction wheels"] = wheel_lines(cmp)
    sections["GNC acceptance metrics"] = [
        "Per seed as `agents.evaluation` defines them; across the seeds the mean, the 99th percentile of the bad side and the worst seed.",
        "",
        gnc_table(cmp),
    ]
    title = f"{'residual ' if cfg.kind == 'residual' else ''}{cfg.algo.upper()} vs MRP PD and MRP steering on {env_id}"
    write_report(out / "report.md", cmp, title, sections, plots)
    print(f"\n{title} ({len(cmp.seeds)} held-out seeds)\n\n{comparison_table(cmp)}\n")
    print("\n".join(verdict_lines(cmp)))
    return cmp
