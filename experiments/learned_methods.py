"""A learned method's run against a reference run (the committed folder, or the run without the method), paired on the seeds.

    python experiments/learned_methods.py RUN_FOLDER REFERENCE_FOLDER [--copy experiments/learned_methods/NAME]

The Markdown tables of docs/results/learned_methods.md. Both folders' ``metrics.json`` must hold the same held-out
seeds (asserted). Per metric: each agent's mean ± s.d. over
the seeds, and the paired difference run - reference with its standard error (s.d. of the differences / sqrt(n));
"better" when it is beyond two standard errors. ``--copy`` keeps the run's ``metrics.json``, ``report.md`` and
``config.yml`` in a folder of the repository (a run that does not go into ``pretrained/``).
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from attitude_gym.agents.runs.significance import paired_difference

#: (key of the per-seed metrics, label, higher is better)
ROWS = (
    ("return", "return", True),
    ("steady_state_rms_error_deg", "steady-state RMS error [deg]", False),
    ("settling_time_s", "settling time [s]", False),
    ("control_effort", "control effort", False),
    ("chatter", "chatter, 2nd half [fraction of the limit]", False),
    ("chatter_episode", "chatter, whole episode [fraction of the limit]", False),
    ("success", "success rate", True),
)


def rows(run: Path, reference: Path) -> list[str]:
    """The Markdown table of ``run`` against ``reference`` (their ``metrics.json``)."""
    a, b = (json.loads((p / "metrics.json").read_text()) for p in (run, reference))
    if a["seeds"] != b["seeds"]:
        raise SystemExit(f"error: {run} and {reference} were evaluated on different seeds; compare the same held-out seeds.")
    out = [
        "| metric | run (mean ± s.d.) | reference (mean ± s.d.) | difference run - reference (s.e.) | verdict |",
        "|---|---|---|---|---|",
    ]
    for key, label, higher in ROWS:
        x, y = (np.asarray(m["agent"]["per_seed"][key], dtype=float) for m in (a, b))
        mean, se = paired_difference(x, y)
        beyond = abs(mean) > 2.0 * se and mean != 0.0
        verdict = ("run" if (mean > 0) == higher else "reference") if beyond else "tie"
        run_cell, reference_cell = (f"{v.mean():.4g} ± {v.std(ddof=1):.3g}" for v in (x, y))
        out.append(f"| {label} | {run_cell} | {reference_cell} | {mean:+.3g} ({se:.2g}) | {verdict} |")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the table; with ``--copy`` keep the run's records."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path)
    parser.add_argument("reference", type=Path)
    parser.add_argument("--copy", type=Path, help="keep the run's metrics.json, report.md and config.yml here")
    args = parser.parse_args(argv)
    print("\n".join(rows(args.run, args.reference)))
    if args.copy is not None:
        args.copy.mkdir(parents=True, exist_ok=True)
        for name in ("metrics.json", "report.md", "config.yml", "training.json"):
            if (args.run / name).is_file():
                shutil.copy2(args.run / name, args.copy / name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
