"""The do-no-harm residual (``ResidualConfig.zero_init``): at step 0 the residual agent IS its base law."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.residual import ResidualConfig, ResidualPolicy
from attitude_gym.agents.evaluation import NormalizedPolicy, evaluate
from attitude_gym.agents.runs.hyperparams import load_hyperparams
from attitude_gym.agents.runs.sb3_backend import build_model, make_training_env, start_at_base

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"


def _steering() -> MRPSteering:
    env = gym.make(ORBIT)
    law = MRPSteering.from_env(env)
    env.close()
    return law


def _model(algo: str, cfg: ResidualConfig, base: MRPSteering):
    hp = {**load_hyperparams("ppo", ORBIT), "n_envs": 2, "n_steps": 64, "batch_size": 64} if algo == "ppo" else {"policy": "MlpPolicy"}
    env = make_training_env(ORBIT, 2, seed=3, normalize=hp.get("normalize", False), residual=(base, cfg))
    if algo != "ppo":
        hp.update(n_envs=2, n_timesteps=1, learning_starts=0, buffer_size=1000)
    return build_model(algo, env, hp, seed=0), env


def test_the_do_no_harm_residual_is_its_base_law_at_step_0_and_its_spread_is_small() -> None:
    base, cfg = _steering(), ResidualConfig(base="steering", zero_init=True, init_log_std=-2.0)
    model, env = _model("ppo", cfg, base)
    start_at_base(model, cfg.init_log_std)
    seeds = range(50, 53)
    ro_agent, m_agent = evaluate(ResidualPolicy(base, NormalizedPolicy(model), cfg), ORBIT, seeds)
    ro_base, m_base = evaluate(base, ORBIT, seeds)
    np.testing.assert_array_equal(ro_agent.torque_B, ro_base.torque_B)  # exactly: the residual's mean is 0.0
    np.testing.assert_array_equal(m_agent["return"], m_base["return"])
    # the stochastic residual: N(0, e^-2) per entry, about 0.135 of the residual's range
    obs = env.reset()
    with th.no_grad():
        dist = model.policy.get_distribution(model.policy.obs_to_tensor(obs)[0])
    np.testing.assert_array_equal(dist.distribution.mean.numpy(), 0.0)
    np.testing.assert_allclose(dist.distribution.stddev.numpy(), np.exp(-2.0), rtol=1e-6)
    samples = np.stack([model.predict(obs, deterministic=False)[0] for _ in range(200)])
    assert 0.10 < samples.std() < 0.17
    env.close()


def test_without_the_start_the_policy_is_not_its_base() -> None:
    """The check above can fail: SB3's own initialisation gives a nonzero residual (and the default log-std of ppo.yml)."""
    base, cfg = _steering(), ResidualConfig(base="steering")
    model, env = _model("ppo", cfg, base)
    obs = env.reset()
    assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 1e-4
    assert model.policy.log_std.detach().numpy() == pytest.approx(-1.0)
    env.close()


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_the_do_no_harm_start_of_the_off_policy_actors_is_a_zero_action(algo: str) -> None:
    base, cfg = _steering(), ResidualConfig(base="steering", zero_init=True)
    model, env = _model(algo, cfg, base)
    start_at_base(model, -3.0 if algo == "sac" else None)
    obs = env.reset()
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], 0.0)
    if algo == "sac":
        _, log_std, _ = model.policy.actor.get_action_dist_params(model.policy.obs_to_tensor(obs)[0])
        np.testing.assert_allclose(log_std.detach().numpy(), -3.0)
    else:
        with pytest.raises(ValueError, match="td3 explores by its action noise"):
            start_at_base(model, -3.0)
    env.close()


@pytest.mark.parametrize(
    ("settings", "match"),
    [
        ({"zero_init": 1}, "zero_init must be true or false"),
        ({"init_log_std": -2.0}, "set zero_init: true"),
        ({"zero_init": True, "init_log_std": 3.0}, r"init_log_std must be a number in \[-10, 2\]"),
    ],
)
def test_bad_do_no_harm_settings_are_named(settings: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ResidualConfig.from_dict(settings)
