"""The search table of the README: a committed OpNavSearch run's agent against PD with the memo's search, PD and steering with the spiral.

    python experiments/search.py [pretrained/residual_ppo_OpNavSearch-v0] [--fresh 200] [--base 50000000] [--held-out N] [--out DIR]

Every controller is the run's own (the agent as trained, PD and steering with the run's tuned gains,
``pd_tuning.json`` and ``steering_tuning.json``); they differ only in the search mode: the memo's
body-fixed search rate (``search_pattern="body_fixed"``) or the spiral scan (the env's default).
For the run's 20 held-out seeds and ``--fresh`` seeds from ``--base`` (no part of the project uses
them), prints the success rate (error below 1 deg over the last 30 s) and the time to acquire and
hold (the settling time), and writes the table to ``experiments/search/table.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from attitude_gym.agents.control.tuning import PD, STEERING
from attitude_gym.agents.evaluation import evaluate
from attitude_gym.agents.runs import baselines, config, report

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "experiments" / "search"


def main(argv: list[str] | None = None) -> None:
    """Evaluate the four controllers on both seed sets; print and write the table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, nargs="?", default=ROOT / "pretrained" / "residual_ppo_OpNavSearch-v0")
    p.add_argument("--fresh", type=int, default=200)
    p.add_argument("--base", type=int, default=50_000_000)
    p.add_argument("--held-out", type=int, default=None, help="the first N of the run's held-out seeds (default all)")
    p.add_argument("--out", type=Path, default=OUT, help="folder of table.md (default experiments/search)")
    a = p.parse_args(argv)
    cfg = config.read_config(a.run)
    seeds = cfg.seeds
    env_id, kw = cfg.env_id, dict(cfg.env_kwargs)
    pd, _ = baselines.load_or_tune(PD, a.run, None, cfg, seeds)
    steering, _ = baselines.load_or_tune(STEERING, a.run, None, cfg, seeds)
    _, agent = report.agent_policy(a.run, cfg, a.run / "model.zip", seeds)
    cases = [
        ("PD, the memo's body-fixed search", pd, {"search_pattern": "body_fixed"}),
        ("PD, spiral scan", pd, {}),
        ("MRP steering, spiral scan", steering, {}),
        ("residual PPO (the run), spiral scan", agent, {}),
    ]
    fresh = list(range(a.base, a.base + a.fresh))
    held = list(seeds.held_out[: a.held_out])
    sets = {f"{len(held)} held-out seeds": held, f"{a.fresh} seeds from {a.base}": fresh}
    lines = [
        f"Search on {env_id}, run {a.run.name}: success = error < 1 deg over the last 30 s; time = time to acquire and hold [s].",
        "",
        "| controller | " + " | ".join(f"success, {k} | time, {k}" for k in sets) + " |",
        "|---|" + "---|---|" * len(sets),
    ]
    for name, policy, extra in cases:
        cells = []
        for seed_list in sets.values():
            _, m = evaluate(policy, env_id, seed_list, {**kw, **extra})
            t = m["settling_time_s"]
            cells += [f"{100 * np.mean(m['success']):.1f} %", f"{np.mean(t):.0f} ± {np.std(t):.0f}"]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
