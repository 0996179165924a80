"""The compiled envs reproduce trajectories recorded with the original numpy implementation.

``tests/data/reference_trajectories.npz`` was written by ``tests/data/record_reference_trajectories.py``
at commit bec034f (pure numpy kernels), before the kernels were compiled with numba: 400
steps of each case with seeded random actions (clipping included) and autoresets. The
float64 state, guidance message and reward must agree to 1e-12 (positions and
velocities relative to their norms), the float32 observations to 1e-6 (a few float32 ulps).
"""

import ast
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs  # noqa: F401
from attitude_gym.guidance.messages import AttGuidMsg

DATA = np.load(Path(__file__).parent / "data" / "reference_trajectories.npz")
CASES = sorted({key.split("/")[0] for key in DATA.files})


def _replay(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(123)
    obs, info = env.reset(seed=42)
    rec = {"obs": [obs], "reward": [], "sigma_BN": [], "omega_BN_B": [], "rv": [], "guidance": []}
    for t in range(400):
        a = rng.uniform(-1.2, 1.2, 3) if t % 50 < 25 else np.zeros(3)
        obs, r, term, trunc, info = env.step(a)
        core = env.unwrapped.core
        g = AttGuidMsg.from_info(info)
        rec["obs"].append(obs)
        rec["reward"].append(r)
        rec["sigma_BN"].append(core.sigma_BN[0].copy())
        rec["omega_BN_B"].append(core.omega_BN_B[0].copy())
        rec["rv"].append(np.concatenate([core.r_BN_N[0], core.v_BN_N[0]]))
        rec["guidance"].append(np.concatenate([g.sigma_BR, g.omega_BR_B, g.omega_RN_B, g.domega_RN_B]))
        if term or trunc:
            obs, info = env.reset()
            rec["obs"].append(obs)
    return {k: np.array(v) for k, v in rec.items()}


def test_the_reference_data_covers_both_tasks_and_their_options():
    assert set(CASES) == {"opnav_default", "opnav_search_hold", "spin_default", "spin_velocity_gg"}
    assert DATA["spin_default/reward"].shape == (400,)


@pytest.mark.parametrize("case", CASES)
def test_trajectory_matches_the_numpy_implementation(case):
    env_id = str(DATA[f"{case}/env_id"])
    kwargs = ast.literal_eval(str(DATA[f"{case}/kwargs"]))
    if env_id == "AttitudeGym/OpNavSearch-v0":  # recorded with the memo's search, the default before the spiral scan
        kwargs.setdefault("search_pattern", "body_fixed")
    got = _replay(env_id, kwargs)
    for key in ("sigma_BN", "omega_BN_B", "reward", "guidance"):
        np.testing.assert_allclose(got[key], DATA[f"{case}/{key}"], rtol=0, atol=1e-12, err_msg=f"{case}: {key}")
    for k, name in ((slice(0, 3), "r_BN_N"), (slice(3, 6), "v_BN_N")):  # relative to |r|, |v|: components cross zero
        ref = DATA[f"{case}/rv"][:, k]
        error = np.linalg.norm(got["rv"][:, k] - ref, axis=1) / np.linalg.norm(ref, axis=1)
        assert error.max() <= 1e-12, f"{case}: {name} differs by {error.max():.3g} relative"
    np.testing.assert_allclose(got["obs"], DATA[f"{case}/obs"], rtol=0, atol=1e-6, err_msg=f"{case}: observations")
