"""The do-no-harm residual (``ResidualConfig.zero_init``): at step 0 the residual agent IS its base law."""

from __future__ import annotations

import json
from pathlib import Path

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


# ---------------------------------------------------------------- the committed folders: no residual worse than its base
ROOT = Path(__file__).resolve().parents[1]
RESIDUAL_FOLDERS = sorted(p for p in (ROOT / "pretrained").glob("*residual*") if (p / "metrics.json").is_file())


def _base_returns(folder: Path, metrics: dict) -> tuple[str, np.ndarray]:
    """The residual's base law alone and its per-seed returns on the folder's held-out seeds.

    ``metrics.json``'s own column where it has one (``base``: PD with the residual's Ki; else the PD or steering
    baseline it sits on); the two OpNav folders evaluated before the ``base`` column existed get it run here, from
    their tuning record, on the same seeds and env.
    """
    from attitude_gym.agents.runs.baselines import load_or_tune
    from attitude_gym.agents.runs.config import read_config

    cfg = read_config(folder)
    settings = cfg.residual_settings
    assert settings is not None, f"{folder.name} is no residual"
    name = "base" if settings.integral_gain > 0.0 else settings.family.name
    if name in metrics:
        return name, np.asarray(metrics[name]["per_seed"]["return"])
    law = settings.base_law(load_or_tune(settings.family, folder, None, cfg, cfg.seeds)[0])
    _, m = evaluate(law, cfg.env_id, metrics["seeds"], metrics["env_kwargs"])
    return f"{law!r}", np.asarray(m["return"])


def test_every_pointing_id_has_committed_residual_folders() -> None:
    assert len(RESIDUAL_FOLDERS) >= 13


@pytest.mark.parametrize("folder", RESIDUAL_FOLDERS, ids=lambda p: p.name)
def test_no_committed_residual_is_worse_than_its_base_on_its_own_row(folder: Path) -> None:
    """On the held-out seeds of its own training distribution (the figures ``--eval-only`` reproduces), the agent's mean
    return is not below its base law's by more than two standard errors of the paired per-seed differences."""
    metrics = json.loads((folder / "metrics.json").read_text())
    base, base_return = _base_returns(folder, metrics)
    d = np.asarray(metrics["agent"]["per_seed"]["return"]) - base_return
    mean, se = float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))
    assert d.size >= 20
    assert mean >= -2.0 * se, f"{folder.name}: agent - {base} return {mean:+.3f} (s.e. {se:.3f})"


@pytest.mark.slow
def test_keep_best_evaluates_the_base_law_at_step_0_and_keeps_the_best_evaluation(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from attitude_gym import train

    override = ROOT / "agents" / "hyperparams" / "residual_do_no_harm.yml"
    tiny = ["-n", "512", "--n-envs", "2", "--eval-episodes", "2", "--eval-freq", "256", "--pd-tuning", "rule", "--no-progress"]
    assert train.main([*tiny, "--hyperparams", str(override), "-f", str(tmp_path)]) == 0
    run = tmp_path / "ppo" / "OrbitAxisSpin-v0_1"
    with np.load(run / "evaluations.npz") as ev:
        steps, means = list(ev["timesteps"]), ev["results"].mean(axis=1)
    assert steps == [0, 256, 512]
    metrics = json.loads((run / "metrics.json").read_text())
    # step 0 is the base law itself: its EvalCallback return is steering's on the same episodes
    assert means[0] == pytest.approx(metrics["steering_eval_callback_return"], rel=1e-5)
    best = steps[int(np.argmax(means))]
    assert PPO.load(run / "model.zip", device="cpu").num_timesteps == best == metrics["num_timesteps"]
    assert (run / "model.zip").read_bytes() == (run / "best_model.zip").read_bytes()
    assert (run / "vecnormalize.pkl").read_bytes() == (run / "best_vecnormalize.pkl").read_bytes()
