"""RecurrentPPO (sb3-contrib's, ``--algo ppo_lstm``): built from its zoo-schema file, trained a few hundred steps, and
evaluated with its LSTM state carried from step to step and restarted at episode starts, exactly as sb3-contrib's own
evaluation loop carries it: in ``agents.evaluation.rollout``, under the residual, and in the Basilisk flight module."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents import MRPSteering
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy
from attitude_gym.agents.evaluation import NormalizedPolicy, rollout
from attitude_gym.agents.runs.hyperparams import load_hyperparams
from attitude_gym.agents.runs.sb3_backend import ALGOS, build_model, make_training_env, start_at_base

sb3_contrib = pytest.importorskip("sb3_contrib")

WHEELS = "AttitudeGym/OrbitAxisSpinWheels-v0"
ROOT = Path(__file__).resolve().parents[1]
TINY = {"n_envs": 2, "n_steps": 32, "batch_size": 64, "n_epochs": 1}
SEEDS = (7, 8)


def _steering() -> MRPSteering:
    env = gym.make(WHEELS)
    law = MRPSteering.from_env(env)
    env.close()
    return law


def _model(residual=None, learn: int = 128):
    hp = {**load_hyperparams("ppo_lstm", WHEELS), **TINY}
    hp["policy_kwargs"] = {**hp["policy_kwargs"], "net_arch": [16], "lstm_hidden_size": 8}
    env = make_training_env(WHEELS, 2, seed=0, residual=residual)
    model = build_model("ppo_lstm", env, hp, seed=0)
    model.learn(learn)
    env.close()
    return model


def _sb3_contrib_loop(model, residual=None, n_steps: int = 300) -> np.ndarray:
    """sb3-contrib's evaluation pattern: the state each predict returns goes into the next, episode_start = the dones."""
    venv = make_training_env(WHEELS, len(SEEDS), seed=SEEDS[0], residual=residual)  # sub-env i: seed SEEDS[0] + i
    obs, lstm_states, starts, rewards = venv.reset(), None, np.ones(len(SEEDS), dtype=bool), []
    for _ in range(n_steps):
        actions, lstm_states = model.predict(obs, state=lstm_states, episode_start=starts, deterministic=True)
        obs, reward, starts, _ = venv.step(actions)
        rewards.append(reward)
    venv.close()
    return np.array(rewards)


class Forgetful:
    """The recurrent policy with its state dropped at every step: what evaluating it without the state would score."""

    def __init__(self, policy) -> None:
        self.policy = policy

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.policy.predict(observation, state=None, episode_start=np.ones(len(observation), bool), deterministic=deterministic)


def test_ppo_lstm_is_an_algorithm_with_a_zoo_file_for_every_id() -> None:
    assert ALGOS["ppo_lstm"] is sb3_contrib.RecurrentPPO
    hp = load_hyperparams("ppo_lstm", WHEELS)
    assert hp["policy"] == "MlpLstmPolicy" and hp["policy_kwargs"]["lstm_hidden_size"] == 64
    env = make_training_env(WHEELS, 2, seed=0)
    with pytest.raises(ValueError, match="lstm_hidden_size must be an integer"):
        build_model("ppo_lstm", env, {**hp, "policy_kwargs": {"lstm_hidden_size": 0}}, seed=0)
    env.close()


def test_the_rollout_carries_the_lstm_state_as_sb3_contrib_does() -> None:
    model = _model()
    ro = rollout(NormalizedPolicy(model), WHEELS, SEEDS)
    reference = _sb3_contrib_loop(model)
    np.testing.assert_array_equal(ro.reward.astype(np.float32), reference)  # SB3's VecEnv keeps float32 rewards
    forgetful = rollout(Forgetful(NormalizedPolicy(model)), WHEELS, SEEDS)
    assert np.abs(forgetful.reward - reference).max() > 1e-6  # the state matters: the comparison above can fail


def test_the_residual_carries_the_lstm_state_and_an_episode_start_resets_it() -> None:
    base, cfg = _steering(), ResidualConfig(base="steering")
    model = _model(residual=(base, cfg))
    policy = ResidualPolicy(base, NormalizedPolicy(model), cfg)
    ro = rollout(policy, WHEELS, SEEDS)
    np.testing.assert_array_equal(ro.reward.astype(np.float32), _sb3_contrib_loop(model, residual=(base, cfg)))
    # a carried state, then a new episode: episode_start True acts as a fresh state would
    env = gym.make_vec(WHEELS, num_envs=2, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=list(SEEDS))
    action, state = policy.predict(obs, state=None, episode_start=np.ones(2, bool))
    for _ in range(5):
        obs, *_ = env.step(action)
        action, state = policy.predict(obs, state=state, episode_start=np.zeros(2, bool))
    carried, _ = policy.predict(obs, state=state, episode_start=np.zeros(2, bool))
    restarted, _ = policy.predict(obs, state=state, episode_start=np.ones(2, bool))
    fresh, _ = policy.predict(obs, state=None, episode_start=np.ones(2, bool))
    np.testing.assert_array_equal(restarted, fresh)
    assert np.abs(carried - fresh).max() > 1e-7  # the carried state is not the fresh one: the reset did something
    env.close()


def test_the_do_no_harm_start_of_recurrent_ppo_is_its_base_law() -> None:
    base, cfg = _steering(), ResidualConfig(base="steering", zero_init=True, init_log_std=-2.0)
    hp = {**load_hyperparams("ppo_lstm", WHEELS), **TINY}
    env = make_training_env(WHEELS, 2, seed=0, residual=(base, cfg))
    model = build_model("ppo_lstm", env, hp, seed=0)
    start_at_base(model, cfg.init_log_std)
    ro_agent = rollout(ResidualPolicy(base, NormalizedPolicy(model), cfg), WHEELS, SEEDS)
    ro_base = rollout(base, WHEELS, SEEDS)
    np.testing.assert_array_equal(ro_agent.wheel_torques, ro_base.wheel_torques)
    np.testing.assert_allclose(model.policy.log_std.detach().numpy(), -2.0)
    env.close()


@pytest.mark.basilisk
def test_the_flight_module_carries_the_state_and_its_reset_drops_it() -> None:
    pytest.importorskip("Basilisk")
    from attitude_gym.basilisk import build_scenario

    seen: list[bool] = []

    class Spy:
        """Records whether each call got a state; returns the call count as the state."""

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            seen.append(state is None)
            return np.zeros((len(observation), 4), np.float32), (0 if state is None else state + 1)

    scenario = build_scenario(Spy(), WHEELS, 3)
    scenario.run(5)
    assert seen[0] and not any(seen[1:])  # carried from call to call
    module = scenario.policy
    module.Reset(0)
    module.act(module.log.observations[-1], True)
    assert seen[-1]  # the module's Reset started the policy without the old state


@pytest.mark.slow
@pytest.mark.basilisk
def test_a_recurrent_residual_flown_in_basilisk_acts_as_sb3_contrib_evaluates_it() -> None:
    pytest.importorskip("Basilisk")
    from attitude_gym.basilisk import fly

    base, cfg = _steering(), ResidualConfig(base="steering")
    model = _model(residual=(base, cfg))
    policy = ResidualPolicy(base, NormalizedPolicy(model), cfg)
    flown = fly(policy, WHEELS, SEEDS[0], 40)
    # the env with sb3-contrib's loop on a batch of one (as the module calls it)
    env = gym.make_vec(WHEELS, num_envs=1, vectorization_mode="vector_entry_point")
    obs, _ = env.reset(seed=[SEEDS[0]])
    state, start, actions = None, np.ones(1, bool), []
    for _ in range(40):
        action, state = policy.predict(obs, state=state, episode_start=start)
        obs, *_ = env.step(action)
        actions.append(action[0])
        start = np.zeros(1, bool)
    env.close()
    np.testing.assert_allclose(flown.actions, np.array(actions), atol=1e-6)
