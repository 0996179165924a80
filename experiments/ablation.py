"""The learned-controller ablation of the README: one row per change, the same seeds, the same step budget.

Every row is ``python train.py`` with the row's flags, once per training seed block
(``--seed`` 0, 100, 200: disjoint training, EvalCallback and PD-tuning seeds), and the same
20 held-out seeds (10,000,000 ..) for the comparison with the PD baseline, which is tuned
and evaluated under each row's own env settings (a reward term applies to PD too).

    python experiments/ablation.py [--env ID] [--rows a,b] [--seeds 0,100,200] [-n 1000000] [-j 2] [--out DIR] [--train-flags ...]

Runs that finished (their ``metrics.json`` exists) are skipped, so an interrupted sweep
continues where it stopped. The table (``table.md``) gives per row the mean over training
seeds of the paired return difference agent - PD (and the worst seed's), and the means of
the steady-state RMS error, effort ratio and chatter, with the worst seed in brackets.
Run folders go to ``experiments/ablation/{env short}/{row}/seed{k}/``; the models, checkpoints
and plots are deleted afterwards unless ``--keep-models`` (the repository keeps only what the
table is made of: config, metrics, report, PD tuning, training and evaluation records).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "experiments" / "ablation"
DU = ["action_rate_weight:0.1", "observe_action:True"]

#: row -> (train.py flags, what it changes)
ROWS: dict[str, tuple[list[str], str]] = {
    "pure_hybrid": (["--kind", "pure"], "pure PPO, hybrid observation (the former default)"),
    "pure_linear": (["--kind", "pure", "--env-kwargs", "observation_scaling:'linear'"], "pure PPO, linear observation (no square root)"),
    "pure_hybrid_du": (["--kind", "pure", "--env-kwargs", *DU], "pure PPO, hybrid + action-rate reward 0.1 + previous action observed"),
    "pure_linear_du": (
        ["--kind", "pure", "--env-kwargs", "observation_scaling:'linear'", *DU],
        "pure PPO, linear + action-rate reward 0.1 + previous action observed",
    ),
    "pure_hybrid_gsde": (["--kind", "pure", "--hyperparams", "experiments/gsde.yml"], "pure PPO, hybrid, gSDE exploration"),
    "residual_ungated": (["--kind", "residual", "--hyperparams", "experiments/ungated.yml"], "residual PPO on PD, no gain schedule"),
    "residual_ungated_du": (
        ["--kind", "residual", "--hyperparams", "experiments/ungated.yml", "--env-kwargs", *DU],
        "residual PPO on PD, no gain schedule, action-rate reward 0.1 + previous action observed",
    ),
    "residual": (["--kind", "residual", "--hyperparams", "experiments/pd_base.yml"], "residual PPO on PD with the gain schedule"),
    "residual_steering": (
        ["--kind", "residual", "--hyperparams", "experiments/steering_base.yml"],
        "residual PPO on MRP steering with the gain schedule (the default on OrbitAxisSpin)",
    ),
    "residual_floor": (
        ["--kind", "residual", "--hyperparams", "experiments/floor.yml"],
        "residual PPO on PD, gain schedule with a floor of 0.1 at the reference",
    ),
    "residual_floor_du": (
        ["--kind", "residual", "--hyperparams", "experiments/floor.yml", "--env-kwargs", *DU],
        "residual PPO on PD, schedule floor 0.1, action-rate reward 0.1 + previous action observed",
    ),
}


def run_one(env: str, row: str, seed: int, n: int, keep: bool, out: Path = OUT, flags: tuple[str, ...] = ()) -> Path:
    """Train and evaluate one (row, seed) into ``out`` (``flags``: more train.py flags); return its run folder."""
    folder = out / env.split("/")[-1] / row / f"seed{seed}"
    done = list(folder.rglob("metrics.json"))
    if done:
        return done[0].parent
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished run: start it again
    cmd = [sys.executable, "train.py", "--env", env, "-n", str(n), "--seed", str(seed), "--no-progress", "-f", str(folder)]
    cmd += ["--tensorboard-log", "", *ROWS[row][0], *flags]
    log = folder.with_suffix(".log")
    folder.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as f:
        subprocess.run(cmd, cwd=ROOT, stdout=f, stderr=subprocess.STDOUT, check=True)
    run = next(folder.rglob("metrics.json")).parent
    if not keep:  # what the table needs stays: config, metrics, report, PD tuning, training and evaluation records
        for name in ("model.zip", "best_model.zip", "vecnormalize.pkl", "best_vecnormalize.pkl", "checkpoints"):
            p = run / name
            shutil.rmtree(p) if p.is_dir() else p.unlink(missing_ok=True)
        for png in run.glob("*.png"):
            png.unlink()
    return run


def summarize(runs: list[Path]) -> dict[str, float]:
    """Across training seeds: mean and worst of the return difference and of each target metric."""
    diffs, ss, effort, chatter = [], [], [], []
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        diffs.append(m["verdict"]["return"]["mean_difference"])
        se = m["verdict"]["return"]["standard_error"]
        diffs[-1] = (diffs[-1], se)
        ss.append(m["agent"]["summary"]["steady_state_rms_error_deg"]["mean"])
        effort.append(m["targets"]["effort_ratio"]["value"])
        chatter.append(m["agent"]["summary"]["chatter"]["mean"])
    d = np.array([x[0] for x in diffs])
    return {
        "return_diff": float(d.mean()),
        "return_diff_worst": float(d.min()),
        "return_se_max": float(max(x[1] for x in diffs)),
        "seeds_better": int(sum(x[0] > 2 * x[1] for x in diffs)),
        "ss": float(np.mean(ss)),
        "ss_worst": float(np.max(ss)),
        "effort": float(np.mean(effort)),
        "effort_worst": float(np.max(effort)),
        "chatter": float(np.mean(chatter)),
        "chatter_worst": float(np.max(chatter)),
        "n": len(runs),
    }


def table(env: str, rows: list[str], results: dict[str, dict[str, float]], n: int) -> str:
    """The Markdown ablation table."""
    lines = [
        f"Ablation on {env}, PPO, {n:,} env steps per run; per row the mean over {results[rows[0]]['n']} training seeds "
        "[worst seed]; return difference agent - PD paired over the 20 held-out seeds (largest standard error of a seed); "
        "'better' counts the training seeds whose difference exceeds two standard errors.",
        "",
        "| row | change | return, agent - PD [worst] (s.e.) | better | steady-state RMS error [deg] | effort / PD | chatter [% of limit] |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        r = results[row]
        lines.append(
            f"| `{row}` | {ROWS[row][1]} | {r['return_diff']:+.2f} [{r['return_diff_worst']:+.2f}] ({r['return_se_max']:.2f}) "
            f"| {r['seeds_better']}/{r['n']} | {r['ss']:.2g} [{r['ss_worst']:.2g}] | {r['effort']:.2f} [{r['effort_worst']:.2f}] "
            f"| {100 * r['chatter']:.3g} [{100 * r['chatter_worst']:.3g}] |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    """Run the sweep and write the table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", default="AttitudeGym/OrbitAxisSpin-v0")
    p.add_argument("--rows", default=",".join(ROWS), help=f"comma-separated rows (default all: {','.join(ROWS)})")
    p.add_argument("--seeds", default="0,100,200", help="training seed blocks (default 0,100,200)")
    p.add_argument("-n", type=int, default=1_000_000, help="env steps per run (default 1000000)")
    p.add_argument("-j", type=int, default=2, help="runs at once (default 2; each uses one core)")
    p.add_argument("--keep-models", action="store_true", help="keep model.zip and checkpoints")
    p.add_argument("--out", type=Path, default=OUT, help="folder of the runs and the table (default experiments/ablation)")
    p.add_argument("--train-flags", nargs=argparse.REMAINDER, default=[], help="more train.py flags for every run (last)")
    a = p.parse_args(argv)
    rows = a.rows.split(",")
    if unknown := set(rows) - set(ROWS):
        p.error(f"unknown rows {sorted(unknown)}; rows are {list(ROWS)}")
    seeds = [int(s) for s in a.seeds.split(",")]
    jobs = [(row, s) for row in rows for s in seeds]
    with ThreadPoolExecutor(a.j) as pool:
        runs = list(pool.map(lambda job: run_one(a.env, job[0], job[1], a.n, a.keep_models, a.out, tuple(a.train_flags)), jobs))
    by_row: dict[str, list[Path]] = {}
    for (row, _), run in zip(jobs, runs, strict=True):
        by_row.setdefault(row, []).append(run)
    results = {row: summarize(r) for row, r in by_row.items()}
    text = table(a.env, rows, results, a.n)
    out = a.out / a.env.split("/")[-1] / "table.md"
    out.write_text(text)
    (out.with_suffix(".json")).write_text(json.dumps(results, indent=2) + "\n")
    print(text)


if __name__ == "__main__":
    main()
