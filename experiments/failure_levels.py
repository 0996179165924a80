"""The wheel-failure levels by mechanism, measured: success, the momentum-feasibility bound and the stranded momentum.

    python experiments/failure_levels.py [--seeds 200] [--out experiments/failure_levels]

For both wheel ids and every level of ``envs.uncertainty_levels``' wheel failure (moderate, early, loaded, settled),
PD, MRP steering and PD with FDI and L-infinity (``agents.control.families``: each at its family's rule point, the
gains from the nominal spacecraft, no tuning; the robustness benchmark retunes them per row) fly one deterministic
episode per seed on the robustness benchmark's seeds (60,000,000 + k). Per cell: the success rate, the bound (the
share of seeds ``agents.wheel_failure.momentum_feasible`` calls feasible), the success among those, the successes
the bound calls infeasible (0 if the bound holds) and the mean ``|Omega_f| / Omega_max`` stranded in the dead wheel
when it failed. Writes ``table.md`` and ``results.json`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from attitude_gym import envs
from attitude_gym.agents import wheel_failure
from attitude_gym.agents.control.families import PD, PD_FDI, STEERING
from attitude_gym.agents.evaluation import evaluate, rollout, success_given_feasible
from attitude_gym.agents.runs import files
from attitude_gym.envs import uncertainty_levels

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "experiments" / "failure_levels"
#: the robustness benchmark's first evaluation seed
EVAL_BASE = 60_000_000
FAMILIES = {"PD": PD, "steering": STEERING, "PD+FDI": PD_FDI}


def cell(m: dict[str, np.ndarray]) -> dict[str, float]:
    """A cell's figures from per-seed metrics."""
    feasible, success = m["momentum_feasible"] > 0.0, m["success"] > 0.0
    return {
        "success": float(success.mean()),
        "bound": float(feasible.mean()),
        "success_given_feasible": success_given_feasible(m),
        "infeasible_successes": int((success & ~feasible).sum()),
        "stranded": float(m["stranded_speed_fraction"].mean()),
    }


def main(argv: list[str] | None = None) -> None:
    """Measure every level on both wheel ids; write table.md and results.json."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args(argv)
    seeds = list(range(EVAL_BASE, EVAL_BASE + a.seeds))
    family = uncertainty_levels.FAMILY_BY_NAME["wheel failure"]
    t0 = time.perf_counter()
    doc: dict[str, Any] = {}
    lines = [
        f"`python experiments/failure_levels.py --seeds {a.seeds}`: seeds {seeds[0]:,} .. {seeds[-1]:,}. A cell: success [%], "
        "the bound (feasible seeds [%]), success among the feasible [%], successes on infeasible seeds, mean stranded "
        "|Omega_f| / Omega_max.",
        "",
        "| env id | level | " + " | ".join(FAMILIES) + " |",
        "|---|---|" + "---|" * len(FAMILIES),
    ]
    for env_id in envs.WHEEL_ENV_IDS:
        env = gym.make(env_id)
        laws = {name: f.controller(env, f.rule) for name, f in FAMILIES.items()}
        reference = wheel_failure.reference_law(env)
        env.close()
        for level, kwargs in family.levels.items():
            options = None
            if level in family.scheduled:
                options = wheel_failure.loaded_failures(rollout(reference, env_id, seeds, wheel_failure.nominal_kwargs(kwargs)))
            res = {name: cell(evaluate(law, env_id, seeds, kwargs, reset_options=options)[1]) for name, law in laws.items()}
            doc.setdefault(env_id, {})[level] = res
            cells = [
                f"{100 * c['success']:.0f} (bound {100 * c['bound']:.0f}; {100 * c['success_given_feasible']:.0f}; "
                f"{c['infeasible_successes']}; {c['stranded']:.2f})"
                for c in res.values()
            ]
            lines.append(f"| {env_id.split('/')[-1]} | {level} | " + " | ".join(cells) + " |")
            print(lines[-1], flush=True)
    elapsed = time.perf_counter() - t0
    a.out.mkdir(parents=True, exist_ok=True)
    files.atomic_write_text(a.out / "table.md", "\n".join([*lines, "", f"({elapsed:.0f} s)", ""]))
    files.atomic_write_text(a.out / "results.json", json.dumps({"seeds": [seeds[0], seeds[-1]], "cells": doc}, indent=1) + "\n")
    print(f"wrote {a.out / 'table.md'} and results.json in {elapsed:.0f} s")


if __name__ == "__main__":
    main()
