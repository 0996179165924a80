"""A residual on a fault-tolerant base (``steering_fdi``, ``pd_fdi``): the FDI + L-infinity law under the learned action.

What must hold: with a zero residual the agent IS the fault-tolerant law, bit for bit, through a wheel failure; the
detector judges the command the env applied (base plus residual), so a residual on healthy wheels raises no alarm,
and a real failure under a residual is still isolated; an isolated wheel gets no residual; the settings refuse what
makes no sense (null space, integral gain, a torque env) with a clear error; and a run folder trains and evaluates.
"""

import gymnasium as gym
import numpy as np
import pytest

import attitude_gym.envs  # noqa: F401  (registers the ids)
from attitude_gym.agents.control.families import FDI_FAMILIES, STEERING_FDI
from attitude_gym.agents.control.fault_detection import WheelFaultDetection
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.residual import BASES, ResidualConfig, ResidualPolicy, ResidualVectorWrapper

WHEEL_ID = "AttitudeGym/OrbitAxisSpinWheels-v0"
GAINS = {"K1": 0.05, "omega_max": np.radians(64.0), "P": 0.8, "K3": 0.0, "Ki": 0.0, "integral_limit": None}
CFG = ResidualConfig(base="steering_fdi", scale=0.5)


class Constant:
    """A learned policy stand-in: the same residual for every row (SB3's predict signature)."""

    def __init__(self, value):
        self.value = np.asarray(value, dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(obs)
        return np.broadcast_to(self.value, (obs.shape[0], self.value.size)).copy(), None


def _fly(policy, env, seeds):
    """One episode per seed: the actions (T, N, n), the isolated masks (T, N, n) and the true wheel speeds."""
    obs, _ = env.reset(seed=list(seeds))
    state, start = None, np.ones(len(seeds), dtype=bool)
    actions, isolated = [], []
    for _ in range(env.unwrapped.max_episode_steps):
        action, state = policy.predict(obs, state, start)
        start[:] = False
        actions.append(action)
        fdi_state = state[1] if isinstance(state, tuple) else state
        isolated.append(fdi_state.isolated.copy())
        obs, *_ = env.step(action)
    return np.array(actions), np.array(isolated)


def test_the_fault_tolerant_bases_are_settings():
    assert {"steering_fdi", "pd_fdi"} <= set(BASES)
    assert CFG.fault_tolerant and CFG.family.name == "steering"
    assert ResidualConfig(base="pd_fdi").family.name == "pd"
    assert not ResidualConfig(base="steering").fault_tolerant


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"base": "steering_fdi", "null_space": True}, "null_space"),
        ({"base": "pd_fdi", "integral_gain": 0.01}, "integral_gain"),
        ({"base": "steering_fdy"}, "base must be one of"),
    ],
)
def test_bad_fault_tolerant_settings_are_refused(settings, match):
    with pytest.raises(ValueError, match=match):
        ResidualConfig(**settings)


def test_a_fault_tolerant_base_needs_a_wheel_env():
    env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    with pytest.raises(ValueError, match="wheel env"):
        CFG.controller(env, GAINS)


def test_zero_residual_is_the_fdi_law_bit_for_bit_through_a_failure():
    n = 12
    env = gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0)
    law = STEERING_FDI.build(env, GAINS)
    assert isinstance(law, WheelFaultDetection) and CFG.controller(env, GAINS).law.motor_map.allocation == "minimax"
    agent = ResidualPolicy(CFG.controller(env, GAINS), Constant(np.zeros(4)), CFG)
    a_law, iso_law = _fly(law, env, range(900, 900 + n))
    a_agent, iso_agent = _fly(agent, env, range(900, 900 + n))
    np.testing.assert_array_equal(a_agent, a_law)
    np.testing.assert_array_equal(iso_agent, iso_law)
    assert iso_law[-1].any(axis=1).sum() >= n // 2, "the check needs episodes with an isolated wheel"


def test_a_residual_on_healthy_wheels_raises_no_alarm():
    """The residual is large (0.5 of the limit on every wheel away from the reference): judged against the law's own
    command the innovation would be 0.5 u_max dt, 100 times the threshold, on every wheel."""
    n = 16
    env = gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point")
    agent = ResidualPolicy(CFG.controller(env, GAINS), Constant([1.0, -1.0, 1.0, 1.0]), CFG)
    actions, isolated = _fly(agent, env, range(300, 300 + n))
    base, _ = _fly(CFG.controller(env, GAINS), env, range(300, 300 + n))
    assert np.abs(actions - base).max() > 0.2, "the residual must act for the check to mean anything"
    assert not isolated.any()


def test_a_failure_under_a_residual_is_isolated_and_the_wheel_gets_nothing():
    n = 16
    env = gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0)
    agent = ResidualPolicy(CFG.controller(env, GAINS), Constant([0.3, 0.3, -0.3, 0.3]), CFG)
    actions, isolated = _fly(agent, env, range(500, 500 + n))
    failed = env.unwrapped.core.episode_uncertainty["failed_wheel"]
    found = isolated[-1].any(axis=1)
    assert found.sum() >= n // 2
    for i in np.flatnonzero(found):
        assert np.flatnonzero(isolated[-1, i]).tolist() == [failed[i]]
        assert np.all(actions[isolated[:, i, failed[i]], i, failed[i]] == 0.0)


def test_the_training_wrapper_flies_the_same_actions_as_the_policy():
    """ResidualVectorWrapper (training) and ResidualPolicy (evaluation) apply one formula with the detector's state."""
    n = 4
    seeds = list(range(40, 40 + n))
    env = gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0)
    res = Constant([0.2, -0.1, 0.0, 0.4])
    actions_policy, _ = _fly(ResidualPolicy(CFG.controller(env, GAINS), res, CFG), env, seeds)
    wrapped = ResidualVectorWrapper(
        gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0),
        CFG.controller(env, GAINS),
        CFG,
    )
    obs, _ = wrapped.reset(seed=seeds)
    applied = []
    for _ in range(actions_policy.shape[0]):
        obs, _, _, _, info = wrapped.step(res.predict(obs)[0])
        applied.append(info["wheel_torques"])
    ref = gym.make_vec(WHEEL_ID, num_envs=n, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0)
    ref.reset(seed=seeds)
    for k, a in enumerate(actions_policy):
        _, _, _, _, info = ref.step(a)
        np.testing.assert_array_equal(info["wheel_torques"], applied[k])


def test_fdi_families_build_on_their_base_gains():
    env = gym.make(WHEEL_ID)
    for family in FDI_FAMILIES.values():
        assert family.gains_of in ("pd", "steering")
    law = CFG.controller(env, GAINS)
    assert isinstance(law.law, MRPSteering) and GAINS["K1"] == law.law.K1


@pytest.mark.slow
def test_an_fdi_residual_run_trains_reports_and_reloads_as_the_fdi_law(tmp_path):
    """train.py with the committed residual_fdi.yml: config.yml keeps the base, the report's loader rebuilds the FDI law
    under the residual from the folder's steering record, the report has the agent beside steering+FDI, and
    --eval-only reproduces the metrics."""
    import json
    from pathlib import Path

    from attitude_gym import train
    from attitude_gym.agents.evaluation import evaluate
    from attitude_gym.agents.runs import backend as bk
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.report import agent_policy

    override = Path(__file__).resolve().parents[1] / "agents" / "hyperparams" / "residual_fdi.yml"
    tiny = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
    assert train.main([*tiny, "--env", WHEEL_ID, "--hyperparams", str(override), "-f", str(tmp_path)]) == 0
    run = tmp_path / "ppo" / "OrbitAxisSpinWheels-v0_1"
    cfg = read_config(run)
    assert cfg.residual is not None and cfg.residual["base"] == "steering_fdi"
    metrics = json.loads((run / "metrics.json").read_text())
    assert "steering_fdi" in metrics
    _, policy = agent_policy(run, cfg, run / bk.get("sb3").MODEL, cfg.seeds)
    assert isinstance(policy, ResidualPolicy) and isinstance(policy.base, WheelFaultDetection)
    _, m = evaluate(policy, WHEEL_ID, cfg.seeds.held_out, cfg.env_kwargs)
    np.testing.assert_allclose(m["return"], metrics["agent"]["per_seed"]["return"], rtol=1e-6)
    assert train.main(["--eval-only", str(run), "-f", str(tmp_path / "eval"), "--no-progress"]) == 0
    (again,) = (tmp_path / "eval").glob("**/metrics.json")
    np.testing.assert_array_equal(json.loads(again.read_text())["agent"]["per_seed"]["return"], metrics["agent"]["per_seed"]["return"])


@pytest.mark.slow
@pytest.mark.basilisk
def test_an_fdi_residual_flown_in_basilisk_equals_the_env():
    """Through a wheel failure (the detector's state crosses the flight module's calls) and with a residual acting."""
    pytest.importorskip("Basilisk")
    from attitude_gym.basilisk import env_rollout, fly

    env = gym.make(WHEEL_ID)
    policy = ResidualPolicy(CFG.controller(env, GAINS), Constant([0.3, -0.2, 0.1, 0.2]), CFG)
    kw = {"wheel_failure_probability": 1.0}
    probe = gym.make_vec(WHEEL_ID, num_envs=1, vectorization_mode="vector_entry_point", **kw)
    probe.reset(seed=[4])
    assert probe.unwrapped.core.episode_uncertainty["failure_time"][0] < 20.0, "seed 4 must lose its wheel early in the 60 s"
    flown, ref = fly(policy, WHEEL_ID, 4, 60, **kw), env_rollout(policy, WHEEL_ID, 4, 60, **kw)
    diff = flown.max_differences(ref)
    for key in ("sigma_BN", "omega_BN_B", "wheel_speeds", "actions"):
        assert diff[key] <= 1e-9, (key, diff)
