"""Do the default wheels' limits matter? A PD law on the wheel ids, against the same law on ideal torque.

The law: ``L = -K sigma_BR - P omega_BR_B`` (gains of a 20 s settling time, damping 0.9, as ``agents.tuning``'s
PD rule), mapped to the wheels by the minimum-norm inverse ``u = -G^+ L`` (``G`` the 3 x N axis matrix) and
clipped at the motor limit. Prints, per task over 20 seeds of 300 steps: how often a wheel is at its speed limit,
the largest wheel speed over the limit, and the final and mean attitude errors in both modes.

    python experiments/wheel_sizing.py [--seeds 20] [--steps 300]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from attitude_gym import envs  # registers the ids
from attitude_gym.guidance.messages import AttGuidMsg


def pd_gains(inertia: np.ndarray, settling_time: float = 20.0, zeta: float = 0.9) -> tuple[float, float]:
    """PD gains ``(K [N m], P [N m s])`` of ``attitude_gym.agents.control.mrp_feedback.gains_from_settling_time``'s rule."""
    omega_n = 4.0 / (zeta * settling_time)
    moment = float(np.linalg.eigvalsh(inertia)[-1])
    return 4.0 * moment * omega_n**2, 2.0 * zeta * moment * omega_n


def rollout(env_id: str, seeds: range, steps: int = 300, **kwargs: object) -> dict[str, float]:
    """Figures of the PD law over one episode (at most ``steps`` steps) of each seed."""
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    K, P = pd_gains(u.inertia)
    wheels = u.actuator == "wheels"
    pinv = np.linalg.pinv(u.wheel_axes.T) if wheels else None
    at_limit, peak, final, mean_err, peak_rate, episodes_at_limit = [], [], [], [], [], []
    for seed in seeds:
        _, info = env.reset(seed=seed)
        reached = False
        errs = []
        for _ in range(steps):
            g = AttGuidMsg.from_info(info)  # the guidance message, from its flat info fields
            L = -K * np.asarray(g.sigma_BR) - P * np.asarray(g.omega_BR_B)
            action = np.clip(-(pinv @ L) / u.wheel_max_torque, -1, 1) if wheels else np.clip(L / u.max_torque, -1, 1)
            _, _, terminated, truncated, info = env.step(action.astype(np.float32))
            errs.append(info["attitude_error_deg"])
            peak_rate.append(np.linalg.norm(info["omega_BN_B"]))
            if wheels:
                ratio = np.abs(info["wheel_speeds"]) / u.wheel_max_speed
                at_limit.append(ratio.max() >= 1.0)
                reached |= bool(ratio.max() >= 1.0)
                peak.append(ratio.max())
            if terminated or truncated:
                break
        episodes_at_limit.append(reached)
        final.append(errs[-1])
        mean_err.append(np.mean(errs))
    env.close()
    out = {"final_deg_median": float(np.median(final)), "mean_err_deg": float(np.mean(mean_err)), "peak_rate": float(np.max(peak_rate))}
    if wheels:
        out |= {"steps_at_speed_limit": float(np.mean(at_limit)), "peak_speed_over_limit": float(np.max(peak))}
        out |= {"episodes_reaching_limit": float(np.mean(episodes_at_limit))}
    return out


def main(argv: list[str] | None = None) -> None:
    """Print the figures of each task in both modes."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=20, help="episodes per task and mode (default 20)")
    p.add_argument("--steps", type=int, default=300, help="steps per episode (default 300)")
    a = p.parse_args(argv)
    for env_id, wheel_id in zip(envs.ENV_IDS[:2], envs.WHEEL_ENV_IDS, strict=True):
        print(env_id, "torque:", rollout(env_id, range(a.seeds), a.steps))
        print(wheel_id, "wheels:", rollout(wheel_id, range(a.seeds), a.steps))


if __name__ == "__main__":
    main()
