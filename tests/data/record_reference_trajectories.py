"""Record the reference trajectories of ``tests/test_reference_trajectories.py`` (committed: the pre-numba code, bec034f).

    python tests/data/record_reference_trajectories.py [--out tests/data/reference_trajectories.npz] [--steps 400]

Run at HEAD it records the current implementation (``--out`` elsewhere to compare, not to overwrite the reference).
"""

import argparse

import gymnasium as gym
import numpy as np

from attitude_gym import envs  # noqa: F401  (registers the ids)
from attitude_gym.guidance.messages import AttGuidMsg

p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
p.add_argument("--out", default="tests/data/reference_trajectories.npz")
p.add_argument("--steps", type=int, default=400, help="steps per case (default 400)")
args = p.parse_args()
out = {}
cases = {
    "spin_default": ("AttitudeGym/OrbitAxisSpin-v0", {}),
    "spin_velocity_gg": (
        "AttitudeGym/OrbitAxisSpin-v0",
        {
            "orbit_frame": "velocity",
            "o_spin": 1,
            "b_spin": 0,
            "gravity_gradient": True,
            "disturbance_torque_std": 1e-3,
            "inertia_randomization": 0.1,
            "max_torque_randomization": 0.2,
            "max_eccentricity": 0.05,
            "altitude_range": (2000e3, 4000e3),
        },
    ),
    "opnav_default": ("AttitudeGym/OpNavPoint-v0", {}),
    "opnav_search_hold": (
        "AttitudeGym/OpNavSearch-v0",
        {"time_out": 5.0, "opnav_axis_spin_rate": 0.01, "sigma_CB": (0.1, -0.2, 0.3), "search_pattern": "body_fixed"},
    ),
}
for name, (env_id, kw) in cases.items():
    env = gym.make(env_id, **kw)
    rng = np.random.default_rng(123)
    obs, info = env.reset(seed=42)
    OBS, R, S, W, RV, G = [obs], [], [], [], [], []
    for t in range(args.steps):
        a = rng.uniform(-1.2, 1.2, 3) if t % 50 < 25 else np.zeros(3)
        obs, r, term, trunc, info = env.step(a)
        core = env.unwrapped.core
        OBS.append(obs)
        R.append(r)
        S.append(core.sigma_BN[0].copy())
        W.append(core.omega_BN_B[0].copy())
        g = AttGuidMsg.from_info(info)  # the guidance message, from its flat info fields
        G.append(np.concatenate([g.sigma_BR, g.omega_BR_B, g.omega_RN_B, g.domega_RN_B]))
        RV.append(np.concatenate([core.r_BN_N[0], core.v_BN_N[0]]))
        if term or trunc:
            obs, info = env.reset()
            OBS.append(obs)
    for k, v in (("obs", OBS), ("reward", R), ("sigma_BN", S), ("omega_BN_B", W), ("rv", RV), ("guidance", G)):
        out[f"{name}/{k}"] = np.array(v)
    out[f"{name}/kwargs"] = np.array(repr(kw))
    out[f"{name}/env_id"] = np.array(env_id)
np.savez_compressed(args.out, **out)
print({k: v.shape for k, v in out.items()})
