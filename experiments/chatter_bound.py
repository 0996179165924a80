"""What issue 27's whole-episode chatter cell (<= 1 % of the limit) asks of a slew, and what a classical law pays for it.

The metric (``agents.evaluation``'s ``chatter_episode``) is the mean ``|u_k - u_(k-1)|`` over the steps ``k >= 2`` of an
episode of ``T`` steps, as a fraction of the limit, on the worst axis. A rest-to-rest slew at the full torque each
way (``+limit``, then ``-limit``, then 0) changes the torque by 2 and then by 1 limit: ``3 / (T - 1)``, 1.003 % at
``T = 300``. So the cell asks for a slew that does not reverse at the full limit; any law that brakes at full torque
on one axis misses it by construction.

The price of meeting it classically: MRP steering and PD tuned by the project's grid protocol (the 16 tuning seeds of
a default run) on the reward with an action-rate term ``w_du`` (``action_rate_weight``), then flown on the task's
reward (``w_du = 0``) on held-out seeds. Each row gives the law's mean return, its whole-episode chatter [% of the
limit] and the paired return difference against the same family tuned at ``w_du = 0`` (mean, standard error); the
committed nominal residual agent of each id is evaluated on the same seeds for the scale of the learned margin.

    python experiments/chatter_bound.py [--env ID ...] [--weights 0 1 5] [--seeds 200] [--out DIR]
    python experiments/chatter_bound.py --quick --out /tmp/cb     (OrbitAxisSpin, 2 seeds, 1 tuning seed, weights 0 and 5)

Seeds: held-out 70,000,000 on (a block no run, tuning or benchmark uses). Writes ``results.json`` and ``summary.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from attitude_gym.agents.control.families import PD, STEERING  # noqa: E402
from attitude_gym.agents.evaluation import gnc_metrics, rollout  # noqa: E402
from attitude_gym.agents.runs import config, files, report  # noqa: E402
from attitude_gym.agents.runs.baselines import classical_baseline  # noqa: E402
from attitude_gym.agents.runs.significance import paired_difference  # noqa: E402

IDS = ("AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0")
TUNING_SEEDS = list(range(24, 40))  # a default run's tuning seeds (RunSeeds.make(0, 16, ...).tuning)
SEED_BASE = 70_000_000
OUT = ROOT / "experiments" / "chatter_bound"


def bang_bang_floor(steps: int) -> float:
    """The whole-episode chatter [fraction of the limit] of a rest-to-rest slew at the full limit each way, ``3 / (T - 1)``."""
    if steps < 3:
        raise ValueError(f"an episode needs at least 3 steps for a reversal, got {steps}.")
    return 3.0 / (steps - 1)


def fly(policy: Any, env_id: str, seeds: list[int], env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """Per-seed return and whole-episode chatter [% of the limit] on the task's own reward (``env_kwargs``: the agent run's)."""
    ro = rollout(policy, env_id, seeds, env_kwargs)
    return {"return": ro.reward.sum(axis=0), "chatter_episode": 100.0 * gnc_metrics(ro)["chatter_episode"], "steps": len(ro.time)}


def main(argv: list[str] | None = None) -> None:
    """Tune each family at each weight, fly them and the committed agent on the held-out seeds; write the tables."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env", nargs="+", default=list(IDS))
    p.add_argument("--weights", nargs="+", type=float, default=[0.0, 1.0, 5.0], help="w_du of the tuning reward (0 first)")
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--quick", action="store_true", help="OrbitAxisSpin only, 2 held-out seeds, 1 tuning seed, weights 0 and 5")
    a = p.parse_args(argv)
    weights = [0.0, 5.0] if a.quick else a.weights
    if not weights or weights[0] != 0.0 or any(w < 0 for w in weights):
        raise SystemExit(f"--weights must start with 0 (the task's own tuning) and be >= 0, got {weights}.")
    seeds = list(range(SEED_BASE, SEED_BASE + (2 if a.quick else a.seeds)))
    tuning = TUNING_SEEDS[:1] if a.quick else TUNING_SEEDS
    ids = list(IDS[:1]) if a.quick else a.env
    t0 = time.perf_counter()
    doc: dict[str, Any] = {"seeds": f"{seeds[0]} .. {seeds[-1]} ({len(seeds)} seeds)", "tuning_seeds": tuning, "ids": {}}
    lines = ["# The whole-episode chatter cell and a full-torque slew", ""]
    for env_id in ids:
        run = ROOT / "pretrained" / f"residual_ppo_{env_id.split('/')[-1]}"
        cfg = config.read_config(run)
        _, agent = report.agent_policy(run, cfg, run / "model.zip", cfg.seeds)
        kw = dict(cfg.env_kwargs)  # the run's task (OpNavPoint: its observed error integral), w_du 0
        ref = fly(agent, env_id, seeds, kw)
        floor = 100.0 * bang_bang_floor(int(ref["steps"]))
        agent_record = {k: ref[k].tolist() for k in ("return", "chatter_episode")}
        entry: dict[str, Any] = {"bang_bang_floor_pct": floor, "agent": agent_record, "laws": {}}
        lines += [
            f"## {env_id}",
            "",
            f"Bang-bang floor 3 / (T - 1) = {floor:.3f} % (T = {ref['steps']}). Agent `{run.name}`: return {ref['return'].mean():.3f}, "
            f"chatter {ref['chatter_episode'].mean():.2f} %.",
            "",
            "| law | w_du | return | chatter [%] | return - same law at w_du 0 | return - agent |",
            "|---|---|---|---|---|---|",
        ]
        for family in (PD, STEERING):
            base = None
            for w in weights:
                law, record = classical_baseline(family, env_id, {**kw, "action_rate_weight": w}, "grid", tuning)
                got = fly(law, env_id, seeds, kw)
                base = got if w == 0.0 else base
                assert base is not None
                d0, s0 = paired_difference(got["return"], base["return"])
                da, sa = paired_difference(got["return"], ref["return"])
                entry["laws"][f"{family.name}@{w:g}"] = {
                    "point": record.get("point"),
                    "return": got["return"].tolist(),
                    "chatter_episode": got["chatter_episode"].tolist(),
                }
                lines.append(
                    f"| {family.name} | {w:g} | {got['return'].mean():.3f} | {got['chatter_episode'].mean():.2f} | "
                    f"{d0:+.3f} ({s0:.3f}) | {da:+.3f} ({sa:.3f}) |"
                )
        lines.append("")
        doc["ids"][env_id] = entry
    doc["wall_time_s"] = round(time.perf_counter() - t0, 1)
    a.out.mkdir(parents=True, exist_ok=True)
    files.atomic_write_text(a.out / "results.json", json.dumps(doc, indent=1) + "\n")
    files.atomic_write_text(a.out / "summary.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {a.out} in {doc['wall_time_s']} s")


if __name__ == "__main__":
    main()
