"""The privileged (asymmetric) critic: the critic sees the episode's truth, the actor only what flies, bit for bit."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from attitude_gym.agents.runs import sb3_backend as sb
from attitude_gym.agents.runs.config import read_config
from attitude_gym.agents.runs.hyperparams import check_hyperparams, load_hyperparams
from attitude_gym.agents.runs.privileged_critic import (
    FEATURES,
    ActorOnly,
    PrivilegedCriticPolicy,
    PrivilegedObservation,
    check_privileged_critic,
    privileged_features,
)
from attitude_gym.agents.runs.run import fits_env

ROOT = Path(__file__).resolve().parents[1]
ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
#: the uncertainties whose truth the critic is given (torque mode: no wheel to fail)
UNCERTAIN = {"inertia_randomization": 0.1, "disturbance_torque_randomization": 1e-5, "control_delay": 1, "observe_action": True}


def _model(n_envs: int = 2, seed: int = 3):
    hp = {**load_hyperparams("ppo", ORBIT), "n_envs": n_envs, "n_steps": 32, "batch_size": 64, "n_epochs": 1, "privileged_critic": True}
    env = sb.make_training_env(ORBIT, n_envs, seed, hp["normalize"], UNCERTAIN, privileged=sb.privileged_features_of("ppo", hp))
    return sb.build_model("ppo", env, hp, seed=0), env


def test_the_features_are_the_episodes_truth() -> None:
    env = sb.make_training_env(ORBIT, 3, 5, env_kwargs=UNCERTAIN, privileged=FEATURES)
    obs = env.reset()
    wrapper = env
    assert isinstance(wrapper, PrivilegedObservation) and wrapper.n_flyable + wrapper.n_privileged == obs.shape[1]
    core = wrapper.core
    delay, inertia, disturbance = obs[:, wrapper.n_flyable], obs[:, wrapper.n_flyable + 1 : -3], obs[:, -3:]
    np.testing.assert_array_equal(delay, 1.0)
    moments, axes = np.linalg.eigh(core.inertia_nominal)  # the true inertia is the nominal axes with scaled moments
    for i in range(3):
        np.testing.assert_allclose(axes @ np.diag(moments * (1.0 + inertia[i])) @ axes.T, core.inertia[i], rtol=1e-6, atol=1e-9)
    assert np.all(np.abs(inertia) <= 0.1 + 1e-6) and np.ptp(inertia) > 0.0
    truth = core.episode_uncertainty["disturbance_torque"] / core.max_torque_nominal
    np.testing.assert_allclose(disturbance, truth, rtol=1e-6)
    assert np.all(np.linalg.norm(disturbance * core.max_torque_nominal, axis=1) <= 1e-5 * (1 + 1e-6))
    env.close()


def test_the_terminal_observation_carries_the_ended_episodes_features() -> None:
    env = sb.make_training_env(ORBIT, 2, 7, env_kwargs=UNCERTAIN, privileged=FEATURES)
    obs, n = env.reset(), env.n_flyable
    for _ in range(300):
        before = obs[:, n:].copy()
        obs, _, dones, infos = env.step(np.zeros((2, 3), dtype=np.float32))
        if dones.any():
            break
    assert dones.all()
    for i in range(2):
        np.testing.assert_array_equal(infos[i]["terminal_observation"][n:], before[i])  # the ended episode's truth
        assert not np.array_equal(obs[i, n:], before[i])  # the new episode's own draw
    env.close()


def test_the_failed_wheel_mask_turns_on_when_the_wheel_fails() -> None:
    env = gym.make_vec(
        "AttitudeGym/OrbitAxisSpinWheels-v0", num_envs=2, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0
    )
    core = env.unwrapped.core
    env.reset(seed=[0, 1], options={"failed_wheel": np.array([2, -1]), "failure_time": np.array([3.0, 0.0])})
    masks = []
    for _ in range(6):
        masks.append(privileged_features(core, ("failed_wheels",)))
        env.step(np.zeros((2, core.action_dim), dtype=np.float32))
    np.testing.assert_array_equal(masks[0], np.zeros((2, 4)))
    np.testing.assert_array_equal(masks[-1], [[0, 0, 1, 0], [0, 0, 0, 0]])
    env.close()


def test_the_action_is_independent_of_the_privileged_features_bit_for_bit() -> None:
    model, env = _model()
    policy = model.policy
    assert isinstance(policy, PrivilegedCriticPolicy)
    n = policy.n_flyable
    obs = np.concatenate([env.reset()] * 4)
    changed = obs.copy()
    changed[:, n:] = np.random.default_rng(1).normal(0.0, 5.0, changed[:, n:].shape)
    a0, _ = model.predict(obs, deterministic=True)
    a1, _ = model.predict(changed, deterministic=True)
    np.testing.assert_array_equal(a0, a1)
    th.manual_seed(4)
    s0, _ = model.predict(obs, deterministic=False)
    th.manual_seed(4)
    s1, _ = model.predict(changed, deterministic=False)
    np.testing.assert_array_equal(s0, s1)
    # no path from the privileged entries to the action: their gradient is exactly zero; the critic reads them
    x = th.tensor(changed, requires_grad=True)
    policy.get_distribution(x).mode().sum().backward()
    assert x.grad is not None and th.all(x.grad[:, n:] == 0.0) and th.any(x.grad[:, :n] != 0.0)
    with th.no_grad():
        v0, v1 = policy.predict_values(th.as_tensor(obs)), policy.predict_values(th.as_tensor(changed))
    assert not th.equal(v0, v1)
    env.close()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 512-step privileged-critic run through ``train.py`` (pure, on a randomised inertia and disturbance)."""
    from attitude_gym import train

    folder = tmp_path_factory.mktemp("privileged")
    override = ROOT / "agents" / "hyperparams" / "residual_privileged.yml"
    kwargs = ["--env-kwargs", "inertia_randomization:0.1", "disturbance_torque_randomization:1e-5"]
    tiny = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
    assert train.main([*tiny, *kwargs, "--kind", "pure", "--hyperparams", str(override), "-f", str(folder)]) == 0
    return folder / "ppo" / "OrbitAxisSpin-v0_1"


def test_a_tiny_run_trains_and_evaluates_the_actor_alone_on_the_flyable_observation(tiny_run: Path) -> None:
    run = tiny_run
    cfg = read_config(run)
    model, agent = sb.load_policy(run / "model.zip", cfg)
    assert isinstance(model.policy, PrivilegedCriticPolicy) and isinstance(agent.model, ActorOnly)
    with (run / "vecnormalize.pkl").open("rb") as f:
        vn = pickle.load(f)
    width = model.policy.observation_space.shape[0]
    # the privileged part is normalised too (its delay entry is 0 in this env)
    assert vn.obs_rms.mean.shape == (width,) and np.all(vn.obs_rms.var[model.policy.n_flyable + 1 :] > 0.0)
    env = gym.make(ORBIT, **cfg.env_kwargs)
    obs, _ = env.reset(seed=10)
    action, _ = agent.predict(obs[None])  # the plain observation: what flies
    full = np.concatenate([obs, np.random.default_rng(2).normal(size=width - obs.size)])
    normalised = np.clip((full - vn.obs_rms.mean) / np.sqrt(vn.obs_rms.var + vn.epsilon), -10, 10).astype(np.float32)
    expected, _ = model.predict(normalised, deterministic=True)
    np.testing.assert_array_equal(action[0], expected)
    assert fits_env(sb, run / "model.zip", cfg, run / "config.yml") is not None  # --eval-only's check
    with pytest.raises(ValueError, match="flyable observation"):
        agent.model.predict(full[None])  # the actor alone refuses the training env's wider observation
    env.close()
    assert json.loads((run / "metrics.json").read_text())["num_timesteps"] in (0, 256, 512)


@pytest.mark.basilisk
def test_the_actor_alone_flies_in_basilisk_as_in_the_env(tiny_run: Path) -> None:
    from attitude_gym.agents.runs.report import agent_policy
    from attitude_gym.basilisk import env_rollout, fly

    cfg = read_config(tiny_run)
    _, policy = agent_policy(tiny_run, cfg, tiny_run / "model.zip", cfg.seeds)
    seed = cfg.seeds.held_out[0]
    flown = fly(policy, ORBIT, seed, 20, **cfg.env_kwargs)
    diff = flown.max_differences(env_rollout(policy, ORBIT, seed, 20, **cfg.env_kwargs))
    assert diff["sigma_BN"] <= 1e-9 and diff["omega_BN_B"] <= 1e-9 and diff["actions"] <= 1e-9, diff
    assert np.abs(flown.actions).max() > 0.0  # the network acted


@pytest.mark.parametrize(
    ("hp", "match"),
    [
        ({"privileged_critic": "yes"}, "privileged_critic must be true, false or a list"),
        ({"privileged_critic": ["inertia", "mass"]}, "features must be distinct names"),
        ({"privileged_critic": True, "frame_stack": 3}, "does not combine with frame_stack"),
    ],
)
def test_bad_privileged_critic_settings_are_named(hp: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_hyperparams("ppo", hp)


def test_the_option_is_ppos_and_refuses_the_settings_it_makes() -> None:
    with pytest.raises(ValueError, match="option of ppo"):
        check_privileged_critic(True, "sac")
    assert check_privileged_critic(["inertia", "control_delay"]) == ("control_delay", "inertia")  # FEATURES' order
    assert check_privileged_critic(False) is None
    _, env = _model()
    with pytest.raises(ValueError, match="share_features_extractor is set by privileged_critic"):
        PrivilegedCriticPolicy(env.observation_space, env.action_space, lambda _: 3e-4, n_flyable=4, share_features_extractor=True)
    env.close()
    plain = sb.make_training_env(ORBIT, 2, 0)
    with pytest.raises(ValueError, match="needs the training env with the privileged features"):
        sb.build_model("ppo", plain, {"policy": "MlpPolicy", "n_steps": 32, "batch_size": 64, "privileged_critic": True}, seed=0)
    with pytest.raises(ValueError, match="empty on this env"):
        sb.make_training_env(ORBIT, 2, 0, privileged=("failed_wheels",))
    plain.close()
