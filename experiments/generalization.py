"""Does a run's claim hold beyond its 20 held-out seeds? Agent against PD on fresh seeds and on env variants.

    python experiments/generalization.py pretrained/ppo_OrbitAxisSpin-v0 [--seeds 200] [--base 50000000] [--variants]

Evaluates the run's policy (pure or residual, as trained) and its PD baseline (the run's own
gains) on ``--seeds`` seeds from ``--base`` (never used by ``train.py``: its held-out seeds
start at 10,000,000 and its training-side seeds stay below 9,900,000), and prints the quality
targets (``attitude_gym.agents.runs.comparison.targets``). With ``--variants`` it repeats this under env settings
the policy was not trained on (randomised inertia and torque limits, a disturbance torque,
the other orbit frame), where PD is re-tuned on the same training-side seeds so that both
controllers know as much.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from attitude_gym.agents.runs import baselines, comparison, config, report

VARIANTS: dict[str, dict[str, dict]] = {
    "AttitudeGym/OrbitAxisSpin-v0": {
        "inertia and torque limits randomised by 20 %": {"inertia_randomization": 0.2, "max_torque_randomization": 0.2},
        "disturbance torque 1e-3 N m": {"disturbance_torque": [1e-3, -1e-3, 5e-4]},
        "velocity frame": {"orbit_frame": "velocity"},
    },
    "AttitudeGym/OpNavPoint-v0": {
        "inertia and torque limits randomised by 20 %": {"inertia_randomization": 0.2, "max_torque_randomization": 0.2},
        "disturbance torque 1e-3 N m": {"disturbance_torque": [1e-3, -1e-3, 5e-4]},
        "heading noise 0.05 deg": {"heading_noise_deg": 0.05},
    },
}


def evaluate(run: Path, seeds: list[int], env_kwargs: dict | None = None) -> dict:
    """Targets of the run's policy against PD on ``seeds``; ``env_kwargs`` replace the run's (PD re-tuned then)."""
    cfg = config.read_config(run)
    run_seeds = cfg.seeds
    trained_pd, _ = baselines.load_or_tune_pd(run, None, cfg, run_seeds)
    _, agent = report.agent_policy(run, cfg, run / "model.zip", run_seeds)
    kw = dict(cfg.env_kwargs)
    pd = trained_pd
    if env_kwargs is not None:
        kw.update(env_kwargs)
        pd, _ = baselines.pd_baseline(cfg.env_id, kw, "grid", run_seeds.tuning)
    cmp = comparison.compare({"agent": agent, "pd": pd}, cfg.env_id, seeds, kw)
    return {"env_kwargs": kw, "targets": comparison.targets(cmp), "table": comparison.comparison_table(cmp)}


def main(argv: list[str] | None = None) -> None:
    """Print the targets on fresh seeds (and variants); write them as JSON beside nothing (stdout only)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("--seeds", type=int, default=200)
    p.add_argument("--base", type=int, default=50_000_000)
    p.add_argument("--variants", action="store_true")
    a = p.parse_args(argv)
    seeds = list(range(a.base, a.base + a.seeds))
    cfg = config.read_config(a.run)
    cases = {"as trained": None}
    if a.variants:
        cases.update(VARIANTS.get(cfg.env_id, {}))
    out = {}
    for name, kw in cases.items():
        res = evaluate(a.run, seeds, kw)
        out[name] = res["targets"]
        print(f"\n## {cfg.env_id}, {name}, {len(seeds)} seeds from {a.base}\n\n{res['table']}\n")
        print(json.dumps(res["targets"], indent=1))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
