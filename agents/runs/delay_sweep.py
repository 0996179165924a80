"""A run folder's agent against the classical laws at each fixed control delay: the latency sweep of a delay-robust policy.

``python -m attitude_gym.agents.runs.delay_sweep RUN_FOLDER [--delays 0 1 2]`` evaluates, on the run's held-out
seeds and its own env (``config.yml``'s ``env_kwargs``) with ``control_delay`` set to each value (and no
``control_delay_max``), the agent (on its base law, for a residual) and MRP PD and MRP steering with the run's own
tuned gains (``pd_tuning.json``, ``steering_tuning.json``: tuned on its training distribution, as for the agent, so
a run trained with a random delay has laws tuned on that same random delay). Each row is the comparison of
``agents.runs.comparison``: means with standard deviations over the seeds, and the agent's paired difference with
its standard error against PD, steering and the best of them by mean return. It writes ``delay_sweep.json`` and
``delay_sweep.md`` into the folder (or ``--out``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from attitude_gym.agents.runs.baselines import BASELINES, load_or_tune
from attitude_gym.agents.runs.comparison import NAMES, best_law, compare, verdict
from attitude_gym.agents.runs.config import read_config
from attitude_gym.agents.runs.files import atomic_write_text
from attitude_gym.agents.runs.report import agent_policy, write_json

__all__ = ["SWEEP_METRICS", "main", "sweep", "sweep_lines"]

#: the metrics of a sweep row (``agents.evaluation``'s; the verdicts: those of ``comparison.verdict``, all but the whole-episode chatter)
SWEEP_METRICS = ("return", "success", "steady_state_rms_error_deg", "chatter", "chatter_episode")


def sweep(folder: str | Path, delays: tuple[int, ...] = (0, 1, 2), n_held_out: int | None = None) -> dict[str, Any]:
    """The sweep document: per delay, each controller's mean and std of :data:`SWEEP_METRICS` and the agent's verdicts."""
    src = Path(folder)
    cfg = read_config(src)
    seeds = cfg.seeds.with_held_out(n_held_out)
    laws = {family.name: load_or_tune(family, src, None, cfg, seeds)[0] for family in BASELINES}
    _, agent = agent_policy(src, cfg, src / "model.zip", seeds, laws)
    rows: dict[str, Any] = {}
    for k in delays:
        kw = {key: v for key, v in cfg.env_kwargs.items() if key != "control_delay_max"}
        kw["control_delay"] = int(k)
        cmp = compare({"agent": agent, **laws}, cfg.env_id, seeds.held_out, kw)
        best = best_law(cmp)
        row: dict[str, Any] = {"env_kwargs": kw, "best_law": best}
        for name, m in cmp.metrics.items():
            row[name] = {key: {"mean": float(np.mean(m[key])), "std": float(np.std(m[key]))} for key in SWEEP_METRICS}
        for law in (*laws, "best_law"):
            v = verdict(cmp, "agent", best if law == "best_law" else law)
            row[f"agent_vs_{law}"] = {
                key: {x: v[key][x] for x in ("better", "mean_difference", "standard_error")} for key in SWEEP_METRICS if key in v
            }
        rows[str(k)] = row
    return {"run": src.name, "env_id": cfg.env_id, "trained_env_kwargs": cfg.env_kwargs, "seeds": list(seeds.held_out), "delays": rows}


def sweep_lines(doc: dict[str, Any]) -> list[str]:
    """``delay_sweep.md``: one table row per delay and controller, then the agent's paired differences."""
    n = len(doc["seeds"])
    lines = [
        f"# Delay sweep of {doc['run']}",
        "",
        f"{doc['env_id']}, trained on env kwargs {doc['trained_env_kwargs']}; evaluated on {n} held-out seeds "
        f"({doc['seeds'][0]} .. {doc['seeds'][-1]}) at each fixed control delay. PD and steering have the run's own tuned "
        "gains (tuned on its training distribution). Means ± standard deviations over the seeds; chatter is the mean torque "
        "change per step over the limit, second half and whole episode [%].",
        "",
        "| delay [periods] | controller | return | success | steady-state RMS error [deg] | chatter, 2nd half [%] | chatter, episode [%] |",
        "|---|---|---|---|---|---|---|",
    ]
    for k, row in doc["delays"].items():
        for name in ("agent", "pd", "steering"):
            s = row[name]
            lines.append(
                f"| {k} | {NAMES.get(name, name)} | {s['return']['mean']:.3f} ± {s['return']['std']:.3f} | "
                f"{100 * s['success']['mean']:.0f} % | {s['steady_state_rms_error_deg']['mean']:.4g} ± "
                f"{s['steady_state_rms_error_deg']['std']:.2g} | {100 * s['chatter']['mean']:.3g} ± {100 * s['chatter']['std']:.2g} | "
                f"{100 * s['chatter_episode']['mean']:.3g} ± {100 * s['chatter_episode']['std']:.2g} |"
            )
    lines += ["", "Agent minus law, return: mean paired difference (standard error) and the verdict (a tie within 2 s.e.).", ""]
    lines += ["| delay [periods] | vs PD | vs steering | vs the best law |", "|---|---|---|---|"]
    for k, row in doc["delays"].items():
        cells = []
        for law in ("pd", "steering", "best_law"):
            r = row[f"agent_vs_{law}"]["return"]
            who = NAMES.get(r["better"], r["better"])
            label = f" ({NAMES[row['best_law']]})" if law == "best_law" else ""
            cells.append(f"{r['mean_difference']:+.3f} ({r['standard_error']:.3f}), {who}{label}")
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    """The command line (see the module docstring); 0 when written."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", type=Path, help="a run folder (config.yml, model.zip, the tuning records)")
    p.add_argument("--delays", type=int, nargs="+", default=[0, 1, 2], help="control delays [periods] (default 0 1 2)")
    p.add_argument("--out", type=Path, help="where to write delay_sweep.json and delay_sweep.md (default: the folder)")
    p.add_argument("--eval-episodes", type=int, help="held-out seeds (default: the run's)")
    args = p.parse_args(argv)
    doc = sweep(args.folder, tuple(args.delays), args.eval_episodes)
    out = args.out or args.folder
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "delay_sweep.json", doc)
    text = "\n".join(sweep_lines(doc)) + "\n"
    atomic_write_text(out / "delay_sweep.md", text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
