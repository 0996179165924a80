"""``python -m attitude_gym.basilisk fly RUN_FOLDER --seeds S [S ...]``: a run's policy flown in Basilisk against the env.

For each seed, the run's evaluation policy (``agents.runs.report.agent_policy``: the model with its observation
normalisation, on its tuned base law if it is a residual) flies the episode of the run's id and env kwargs in
Basilisk (:func:`attitude_gym.basilisk.fly`) and in the env (:func:`attitude_gym.basilisk.env_rollout`). Written to
``OUT`` (default ``RUN_FOLDER/basilisk``): ``flight.json`` (per seed: the return in each, and the largest difference
of sigma_BN, omega_BN_B, wheel speeds, observations, actions and rewards) and ``trajectories.png`` (sigma_BN and
omega_BN_B of both, over each other). The exit status is 1 if a state differs by more than ``--tolerance``.

Not yet the ``--eval-only`` report (metrics tables, baselines) flown in Basilisk: that is the next step of issue 28.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from attitude_gym.basilisk.scenario import FlightLog, env_rollout, fly

STATES = ("sigma_BN", "omega_BN_B", "wheel_speeds")


def _plot(path: Path, env_id: str, flights: dict[int, tuple[FlightLog, FlightLog]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, (seed, (flown, ref)) in enumerate(flights.items()):
        for ax, key in zip(axes, ("sigma_BN", "omega_BN_B"), strict=True):
            for j in range(3):
                label = f"seed {seed}" if j == 0 else None
                ax.plot(ref.times, getattr(ref, key)[:, j], "-", color=f"C{i}", lw=2.5, alpha=0.5, label=f"env, {label}" if label else None)
                ax.plot(flown.times, getattr(flown, key)[:, j], "--", color="k", lw=0.8, label=f"Basilisk, {label}" if label else None)
    axes[0].set(ylabel="sigma_BN [-]", title=f"{env_id}: the env (colour) and Basilisk (dashed)")
    axes[1].set(ylabel="omega_BN_B [rad/s]", xlabel="time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fly_run(run_folder: Path, seeds: list[int], n_steps: int, out: Path, tolerance: float) -> int:
    """Fly the run's policy on ``seeds`` in Basilisk and in the env; write ``flight.json`` and ``trajectories.png``."""
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.files import RunFolderError
    from attitude_gym.agents.runs.report import agent_policy

    cfg = read_config(run_folder)
    model_path = run_folder / "model.zip"
    if not model_path.is_file():
        raise RunFolderError(f"{run_folder} has no model.zip (an SB3 run folder is needed).")
    _, policy = agent_policy(run_folder, cfg, model_path, cfg.seeds)
    kwargs = cfg.env_kwargs or {}
    env_id = cfg.env_id
    report: dict[str, Any] = {"run_folder": str(run_folder), "env_id": env_id, "n_steps": n_steps, "seeds": {}}
    flights = {}
    worst = 0.0
    for seed in seeds:
        flown = fly(policy, env_id, seed, n_steps, **kwargs)
        ref = env_rollout(policy, env_id, seed, n_steps, **kwargs)
        diff = flown.max_differences(ref)
        worst = max([worst, *(diff[k] for k in STATES)])
        report["seeds"][str(seed)] = {
            "return_basilisk": float(flown.rewards.sum()),
            "return_env": float(ref.rewards.sum()),
            "max_abs_diff": diff,
        }
        flights[seed] = (flown, ref)
        print(
            f"seed {seed}: return {flown.rewards.sum():.6f} (Basilisk) {ref.rewards.sum():.6f} (env); "
            + ", ".join(f"{k} {v:.2g}" for k, v in diff.items())
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / "flight.json").write_text(json.dumps(report, indent=2) + "\n")
    _plot(out / "trajectories.png", env_id, flights)
    print(f"wrote {out / 'flight.json'} and {out / 'trajectories.png'}")
    if worst > tolerance:
        print(f"error: the largest state difference {worst:.3g} exceeds --tolerance {tolerance:g}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line; the exit status."""
    parser = argparse.ArgumentParser(prog="python -m attitude_gym.basilisk", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("fly", help="fly a run folder's policy in Basilisk and in the env")
    p.add_argument("run_folder", type=Path)
    p.add_argument("--seeds", type=int, nargs="+", required=True, help="reset seeds of the episodes")
    p.add_argument("--steps", type=int, default=300, help="control periods per episode (default 300)")
    p.add_argument("-o", "--out", type=Path, default=None, help="output folder (default RUN_FOLDER/basilisk)")
    p.add_argument("--tolerance", type=float, default=1e-6, help="largest state difference accepted [state units]")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be a positive integer, got {args.steps}")
    from attitude_gym.agents.runs.files import RunFolderError

    try:
        return fly_run(args.run_folder, args.seeds, args.steps, args.out or args.run_folder / "basilisk", args.tolerance)
    except (RunFolderError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
