"""``python -m attitude_gym.basilisk fly RUN_FOLDER [--seeds S ...]``: a run's ``--eval-only`` report, flown in Basilisk.

Every episode of ``train.py --eval-only RUN_FOLDER``'s comparison (the run's agent, PD and steering on the
folder's tuned gains, on wheels also their FDI variants and a residual's own base law, on the held-out seeds; the
baselines' EvalCallback lines) is flown in Basilisk (:func:`attitude_gym.basilisk.evaluation.basilisk_rollout`
through ``agents.runs.report.evaluate_run``'s ``rollout_fn``), and the same report is written from them:
``metrics.json`` (the same keys and per-law blocks), ``report.md``, ``attitude_error.png``, ``torques.png``,
``chatter.png`` (on wheels ``wheels.png``), ``learning_curve.png``, the tunings, ``config.yml`` and
``versions.json``. Each episode is also run in the env, and beside the report go:

* ``trajectories.png``: the agent's true attitude error, body rate (and wheel speeds) in the env and in
  Basilisk, over each other;
* ``basilisk.json``: per controller and seed the largest difference of each per-step record between the two
  (``rollout_differences``), and per metric the largest absolute and relative difference of Basilisk's per-seed
  values from the env's and from the run folder's own ``metrics.json`` (on the seeds it holds); ``report.md``
  gets a "Flown in Basilisk" section with them.

``--seeds`` defaults to the folder's held-out seeds, so the command reproduces the folder's ``metrics.json``.
The output goes to a new folder (``-o``, default ``logs/basilisk/<run folder name>``), written into a hidden
stage and moved into place when complete; an existing one is refused unless ``--force``, and a folder that is,
holds or lies inside the run folder always is: nothing in the run folder is ever written. Exit status 0, 1 if a
state (sigma_BR, omega_BN_B [rad/s], the wheel speeds as a fraction of their limit) differs from the env's by more
than ``--tolerance``, 2 on bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from attitude_gym.agents.evaluation import Rollout, episode_metrics
from attitude_gym.basilisk.evaluation import PairedRollouts, rollout_differences

STATES = ("sigma_BR", "omega_BN_B", "wheel_speeds")
DEFAULT_OUT = Path("logs") / "basilisk"


def _plot(path: Path, env_id: str, flown: Rollout, env: Rollout, n_seeds: int = 3) -> None:
    """The agent's true states in the env (thick, coloured) and in Basilisk (thin, dashed black), over each other."""
    from attitude_gym.agents.runs.plots import _save_figure, plt  # the report's own figure writer (atomic)

    rows = [("sigma_BR", "true sigma_BR [-]"), ("omega_BN_B", "omega_BN_B [rad/s]")]
    if flown.wheel_speeds is not None:
        rows.append(("wheel_speeds", "wheel speeds [rad/s]"))
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.6 * len(rows)), sharex=True)
    for i in range(min(n_seeds, len(flown.seeds))):
        for ax, (key, _) in zip(axes, rows, strict=True):
            a, b = getattr(env, key)[:, i], getattr(flown, key)[:, i]
            for j in range(a.shape[1]):
                first = j == 0
                ax.plot(env.time, a[:, j], "-", color=f"C{i}", lw=2.5, alpha=0.45, label=f"env, seed {flown.seeds[i]}" if first else None)
                ax.plot(flown.time, b[:, j], "--", color="k", lw=0.7, label="Basilisk" if first and i == 0 else None)
    for ax, (_, label) in zip(axes, rows, strict=True):
        ax.set(ylabel=label)
        ax.grid(True, alpha=0.3)
    axes[0].set_title(f"{env_id}: the agent in the env (colour) and in Basilisk (dashed)", fontsize=10)
    axes[-1].set(xlabel="time [s]")
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    _save_figure(fig, path)


def _metric_differences(new: dict[str, Any], ref: dict[str, Any], seeds: list[int]) -> dict[str, dict[str, dict[str, float]]]:
    """Per controller and metric, the largest absolute and relative difference of ``new``'s per-seed values from ``ref``'s on ``seeds``."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    ref_seeds = [int(s) for s in ref.get("seeds", [])]
    idx = [ref_seeds.index(s) for s in seeds if s in ref_seeds]
    mine = [seeds.index(s) for s in seeds if s in ref_seeds]
    if not idx:
        return out
    for name, entry in new.items():
        if not (isinstance(entry, dict) and "per_seed" in entry and isinstance(ref.get(name), dict) and "per_seed" in ref[name]):
            continue
        out[name] = {}
        for metric, values in entry["per_seed"].items():
            if metric not in ref[name]["per_seed"]:
                continue
            a, b = np.asarray(values, dtype=np.float64)[mine], np.asarray(ref[name]["per_seed"][metric], dtype=np.float64)[idx]
            d = np.abs(a - b)
            rel = np.divide(d, np.abs(b), out=np.where(d > 0, np.inf, 0.0), where=np.abs(b) > 0)
            out[name][metric] = {"max_abs": float(d.max()), "max_rel": float(rel.max())}
    return out


def _worst(diffs: dict[str, dict[str, dict[str, float]]], key: str) -> str:
    """The largest ``key`` difference over every controller and metric, and where it is."""
    value, where = max(((v[key], f"{law} {metric}") for law, per in diffs.items() for metric, v in per.items()), default=(0.0, "-"))
    return f"{value:.3g} ({where})"


def _env_metrics_document(cmp: Any, paired: PairedRollouts) -> dict[str, Any]:
    """The per-seed metrics of the env's rollouts of the same controllers, as ``metrics.json`` keeps them."""
    return {
        "seeds": list(cmp.seeds),
        **{
            name: {"per_seed": {k: v.tolist() for k, v in episode_metrics(paired.env_rollout_of(ro), cmp.tolerance_deg).items()}}
            for name, ro in cmp.rollouts.items()
        },
    }


def _basilisk_section(doc: dict[str, Any], tolerance: float) -> list[str]:
    states = doc["largest_state_difference"]
    lines = [
        f"Every episode above was flown in Basilisk (`python -m attitude_gym.basilisk fly`) and also run in the env. "
        f"Largest difference over every controller, seed and step: sigma_BR {states['sigma_BR']:.3g}, omega_BN_B "
        f"{states['omega_BN_B']:.3g} rad/s, wheel speeds {states['wheel_speeds']:.3g} rad/s ({states['wheel_speeds_over_limit']:.3g} "
        f"of the speed limit; tolerance {tolerance:g} on sigma_BR, omega_BN_B and that fraction); "
        f"reward {doc['largest_reward_difference']:.3g} per step.",
        "",
        f"- per-seed metrics against the env's: largest absolute difference {_worst(doc['metrics_vs_env'], 'max_abs')}, "
        f"relative {_worst(doc['metrics_vs_env'], 'max_rel')}",
    ]
    if doc["metrics_vs_run_folder"]:
        lines.append(
            f"- per-seed metrics against the run folder's `metrics.json` ({doc['seeds_in_run_folder']} of the seeds): largest "
            f"absolute difference {_worst(doc['metrics_vs_run_folder'], 'max_abs')}, relative "
            f"{_worst(doc['metrics_vs_run_folder'], 'max_rel')}"
        )
    lines += [
        "- per controller, seed and record: `basilisk.json`; the agent's trajectories over each other: `trajectories.png`",
        "",
        "![trajectories.png](trajectories.png)",
    ]
    return lines


def _out_folder(run_folder: Path, out: Path, force: bool) -> str | None:
    """Why ``out`` cannot be written, or None."""
    src, dst = run_folder.resolve(), out.resolve()
    if dst == src or src in dst.parents or dst in src.parents:
        return f"--out {out} is, holds or lies inside the run folder {run_folder}; nothing in the run folder is written: give another -o."
    if dst.exists() and not force:
        return f"--out {out} exists; give another -o, or --force to replace it."
    if dst.exists() and not dst.is_dir():
        return f"--out {out} is a file, not a folder."
    return None


def fly_run(
    run_folder: Path,
    seeds: list[int] | None,
    out: Path,
    tolerance: float,
    force: bool = False,
    progress: bool = False,
    command: str | None = None,
) -> int:
    """Write the ``--eval-only`` report of ``run_folder`` flown in Basilisk into ``out`` (the module docstring); the exit status."""
    from attitude_gym.agents.runs import backend as bk
    from attitude_gym.agents.runs import files
    from attitude_gym.agents.runs.config import RunSeeds, read_config
    from attitude_gym.agents.runs.files import RunFolderError
    from attitude_gym.agents.runs.provenance import versions
    from attitude_gym.agents.runs.report import evaluate_run, write_json

    if not (run_folder / "config.yml").is_file():
        raise RunFolderError(f"{run_folder} is not a run folder (no config.yml); give a folder written by train.py.")
    cfg = read_config(run_folder)
    backend = bk.get(cfg)
    model_path = run_folder / backend.MODEL
    if not (model_path.is_dir() if backend.MODEL_IS_DIR else model_path.is_file()):
        raise RunFolderError(f"{run_folder} has no {backend.MODEL} (a {bk.backend_name(cfg)} run folder with its model is needed).")
    if seeds is not None:
        try:
            RunSeeds(cfg.seeds.train, cfg.seeds.eval_callback, cfg.seeds.tuning, tuple(seeds)).check()
        except AssertionError as exc:
            raise ValueError(f"--seeds: the report compares on held-out seeds ({exc}); the run's are {cfg.seeds.held_out[0]} ...") from None
        cfg = dataclasses.replace(cfg, seeds=dataclasses.replace(cfg.seeds, held_out=tuple(int(s) for s in seeds)))
    if (why := _out_folder(run_folder, out, force)) is not None:
        raise ValueError(why)
    paired = PairedRollouts()
    with files.staged_folder(out.absolute().parent) as stage:
        doc = {**cfg.as_dict(), "evaluated_model": str(model_path), "eval_command": command, "flown_in": "Basilisk"}
        import yaml

        files.atomic_write_text(stage / "config.yml", yaml.safe_dump(doc, sort_keys=False))
        files.atomic_write_text(stage / "versions.json", json.dumps(versions(), indent=2) + "\n")
        cmp = evaluate_run(run_folder, stage, cfg, model_path, None, None, command, progress, rollout_fn=paired)
        report = _compare_with_env(cmp, paired, run_folder, tolerance)
        write_json(stage / "basilisk.json", report)
        _plot(stage / "trajectories.png", cmp.env_id, cmp.rollouts["agent"], paired.env_rollout_of(cmp.rollouts["agent"]))
        text = (stage / "report.md").read_text()
        files.atomic_write_text(
            stage / "report.md", text.rstrip("\n") + "\n\n## Flown in Basilisk\n\n" + "\n".join(_basilisk_section(report, tolerance)) + "\n"
        )
        if out.exists():
            shutil.rmtree(out)  # --force (checked above)
        os.replace(stage, out)
    states = report["largest_state_difference"]
    worst = max(states["sigma_BR"], states["omega_BN_B"], states["wheel_speeds_over_limit"])
    print(f"flown in Basilisk: {out} (report {out / 'report.md'}); largest state difference from the env {worst:.3g}")
    if worst > tolerance:
        print(f"error: the largest state difference {worst:.3g} exceeds --tolerance {tolerance:g}", file=sys.stderr)
        return 1
    return 0


def _compare_with_env(cmp: Any, paired: PairedRollouts, run_folder: Path, tolerance: float) -> dict[str, Any]:
    """``basilisk.json``: the flights against the env's rollouts and against the run folder's metrics."""
    trajectories = {}
    for name, ro in cmp.rollouts.items():
        trajectories[name] = rollout_differences(ro, paired.env_rollout_of(ro))
    callback = [rollout_differences(b, e) for b, e in paired.calls if all(b is not ro for ro in cmp.rollouts.values())]
    every = [*trajectories.values(), *callback]
    largest = {k: max((max(d[k]) for d in every if k in d), default=0.0) for k in STATES}
    w_max = cmp.rollouts["agent"].wheel_max_speed
    largest["wheel_speeds_over_limit"] = largest["wheel_speeds"] / float(np.min(w_max)) if w_max is not None else 0.0
    metrics = json.loads((Path(run_folder) / "metrics.json").read_text()) if (Path(run_folder) / "metrics.json").is_file() else {}
    mine = {name: {"per_seed": {k: v.tolist() for k, v in m.items()}} for name, m in cmp.metrics.items()}
    seeds = list(cmp.seeds)
    return {
        "env_id": cmp.env_id,
        "seeds": seeds,
        "tolerance": tolerance,
        "largest_state_difference": largest,
        "largest_reward_difference": max((max(d["reward"]) for d in every), default=0.0),
        "trajectory_differences": trajectories,
        "eval_callback_trajectory_differences": callback,
        "metrics_vs_env": _metric_differences(mine, _env_metrics_document(cmp, paired), seeds),
        "metrics_vs_run_folder": _metric_differences(mine, metrics, seeds),
        "seeds_in_run_folder": sum(s in metrics.get("seeds", []) for s in seeds),
    }


def main(argv: list[str] | None = None) -> int:
    """The command line; the exit status."""
    parser = argparse.ArgumentParser(prog="python -m attitude_gym.basilisk", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("fly", help="the run folder's --eval-only report, every episode flown in Basilisk (and in the env)")
    p.add_argument("run_folder", type=Path, help="a train.py run folder (config.yml and the model), e.g. pretrained/<name>")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="held-out seeds (default: the run folder's own)")
    p.add_argument("-o", "--out", type=Path, default=None, help=f"output folder, new (default {DEFAULT_OUT}/<run folder name>)")
    p.add_argument("--force", action="store_true", help="replace --out if it exists (never the run folder)")
    p.add_argument(
        "--tolerance",
        type=float,
        default=1e-6,
        help="largest difference from the env accepted: sigma_BR, omega_BN_B [rad/s], wheel speeds / their limit (default 1e-6)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    if not args.tolerance > 0.0:
        parser.error(f"--tolerance must be positive, got {args.tolerance}")
    from attitude_gym.agents.runs.files import RunFolderError

    out = args.out or DEFAULT_OUT / args.run_folder.resolve().name
    command = "python -m attitude_gym.basilisk " + " ".join(sys.argv[1:] if argv is None else argv)
    try:
        return fly_run(args.run_folder, args.seeds, out, args.tolerance, args.force, not args.no_progress and sys.stderr.isatty(), command)
    except (RunFolderError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted; nothing written (the partial output is removed).", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
