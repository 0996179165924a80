"""The plots of a run's report: PNG files drawn with matplotlib's Agg backend, written atomically.

The attitude error against time (log scale) for a few seeds, the torque histories of one seed, the
torque changes (with reaction wheels: the motor torques'), the wheel speeds of one seed against their
limit (``wheels.png``, wheel envs only), and the learning curve (``EvalCallback`` mean return against
env steps) with the baselines' mean returns on the same episodes as horizontal lines.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, cast

import matplotlib
import numpy as np

from attitude_gym.agents.runs.comparison import NAMES, TARGETS, Comparison
from attitude_gym.agents.runs.files import atomic_save

matplotlib.use("Agg")
import matplotlib.pyplot as plt

__all__ = ["STYLES", "chatter_labels", "plot_attitude_error", "plot_chatter", "plot_learning_curve", "plot_torques", "plot_wheels"]

#: line styles of the controllers in the plots
STYLES = {
    "agent": ("-", "C0", 2.5),
    "pd": ("--", "C1", 1.5),
    "steering": (":", "C2", 1.5),
    "base": ("-.", "C3", 1.5),
    "pd_fdi": ("--", "C4", 1.0),
    "steering_fdi": (":", "C5", 1.0),
}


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


def chatter_labels(cmp: Comparison) -> dict[str, str]:
    """The legend of ``chatter.png``: each controller's chatter metric as report.md gives it (worst axis, mean over seeds)."""
    return {
        name: f"{NAMES[name]}: chatter {100 * float(np.mean(cmp.metrics[name]['chatter'])):.4g} % (worst axis)" for name in cmp.rollouts
    }


def plot_wheels(path: str | Path, cmp: Comparison, index: int = 0) -> bool:
    """Wheel speeds [rpm] of every controller for seed ``cmp.seeds[index]``, a panel per wheel, with the limit; False in torque mode."""
    first = next(iter(cmp.rollouts.values()))
    if first.wheel_speeds is None or first.wheel_max_speed is None:
        return False
    n = first.wheel_speeds.shape[2]
    rpm = 60.0 / (2.0 * np.pi)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n + 1.2), sharex=True)
    panels = np.atleast_1d(np.asarray(axes, dtype=object))
    for wheel, ax in enumerate(panels):
        for name, ro in cmp.rollouts.items():
            if ro.wheel_speeds is not None:
                style, color, _ = STYLES[name]
                ax.plot(ro.time, ro.wheel_speeds[:, index, wheel] * rpm, style, color=color, label=NAMES[name], lw=1.0)
        limit = float(first.wheel_max_speed[wheel]) * rpm
        for sign in (1.0, -1.0):
            ax.axhline(sign * limit, color="grey", lw=0.8, ls="-.", label="speed limit" if sign > 0 else None)
        ax.set_ylabel(f"wheel {wheel + 1} [rpm]")
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7, ncol=len(cmp.rollouts) + 1, loc="lower right")
    panels[0].set_title(f"Wheel speeds (relative to the body), seed {cmp.seeds[index]}, {cmp.env_id}", fontsize=10)
    panels[-1].set_xlabel("time [s]")
    fig.tight_layout()
    _save_figure(fig, path)
    return True


def plot_chatter(path: str | Path, cmp: Comparison) -> None:
    """Histogram of the per-step torque changes ``|u_k - u_(k-1)|`` / limit over the second half, every axis and seed.

    The legend gives the chatter metric of report.md (the worst axis' mean change, mean over seeds),
    so the figure and the table say the same number; the histogram shows every axis.
    """
    fig, ax = plt.subplots(figsize=(8, 4.5))
    floor = 1e-7
    bins = np.logspace(np.log10(floor), np.log10(2.0), 61)
    labels = chatter_labels(cmp)
    for name in cmp.rollouts:
        style, color, width = STYLES[name]
        du = cmp.rollouts[name].torque_changes
        du = du[du.shape[0] // 2 :].ravel()
        label = labels[name]
        ax.hist(np.clip(du, floor, 2.0), bins=cast(Any, bins), histtype="step", lw=width, ls=style, color=color, label=label)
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
    try:
        with np.load(evaluations) as data:
            steps, results = np.asarray(data["timesteps"]), np.asarray(data["results"], dtype=np.float64)
        if results.ndim != 2 or results.shape[0] != steps.size:
            raise ValueError(f"results of shape {results.shape} for {steps.size} evaluations")
    except Exception as exc:  # truncated or foreign: zipfile, pickle, key or value errors
        print(f"warning: {evaluations} is unreadable ({type(exc).__name__}: {exc}); the report has no learning curve.")
        return False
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
