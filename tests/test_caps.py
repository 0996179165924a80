"""CAPS (agents.runs.caps): the temporal and spatial terms on a hand-made batch, and PPO's update plus their gradient."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO

from attitude_gym.agents.runs import sb3_backend as sb
from attitude_gym.agents.runs.caps import CAPSPPO, CAPSRolloutBuffer, caps_losses, check_caps
from attitude_gym.agents.runs.hyperparams import check_hyperparams

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
TINY = {"policy": "MlpPolicy", "n_steps": 32, "batch_size": 32, "n_epochs": 2, "normalize": {"norm_obs": True, "norm_reward": True}}


def test_the_terms_of_a_hand_made_batch() -> None:
    W = th.tensor([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])  # mu(s) = W s, 2 observation entries -> 3 actions
    obs = th.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    nxt = th.tensor([[1.0, 0.0], [1.0, 1.0], [5.0, 5.0]])
    same = th.tensor([1.0, 1.0, 0.0])  # the last pair crosses an episode's end
    noise = th.tensor([[0.0, 1.0], [0.0, 0.0], [3.0, 0.0]])
    temporal, spatial = caps_losses(lambda s: s @ W.T, obs, nxt, same, noise)
    # ||W (1, 0)|| = sqrt(1 + 0 + 1); ||W (0, 1)|| = sqrt(0 + 4 + 1); the third pair is left out
    assert temporal.item() == pytest.approx((np.sqrt(2.0) + np.sqrt(5.0)) / 2, rel=1e-6)
    # ||W (0, 1)||, 0, ||W (3, 0)|| = 3 sqrt(2), averaged over all three
    assert spatial.item() == pytest.approx((np.sqrt(5.0) + 0.0 + 3 * np.sqrt(2.0)) / 3, rel=1e-6)
    zero_t, zero_s = caps_losses(lambda s: s @ W.T, obs, nxt, th.zeros(3), None)
    assert zero_t.item() == 0.0 and zero_s.item() == 0.0


def test_the_gradient_of_equal_actions_is_zero_not_nan() -> None:
    x = th.ones(2, 3, requires_grad=True)
    temporal, _ = caps_losses(lambda s: s, x, x.detach().clone(), th.ones(2), None)
    temporal.backward()
    assert x.grad is not None and th.equal(x.grad, th.zeros(2, 3))


def test_every_sample_knows_its_next_observation_and_whether_it_is_the_same_episode() -> None:
    space = spaces.Box(-10, 10, (2,), np.float32)
    buffer = CAPSRolloutBuffer(3, space, spaces.Box(-1, 1, (1,), np.float32), device="cpu", n_envs=2)
    obs = np.arange(12, dtype=np.float32).reshape(3, 2, 2)  # (step, env, entry)
    starts = np.array([[1, 1], [0, 1], [0, 0]], dtype=np.float32)  # env 1 starts a new episode at step 1
    for t in range(3):
        buffer.add(obs[t], np.zeros((2, 1)), np.zeros(2), starts[t], th.zeros(2), th.zeros(2))
    last = np.array([[100, 101], [102, 103]], dtype=np.float32)
    buffer.set_next(last, np.array([1.0, 0.0]))  # env 0's episode ended in the last step
    batch = next(buffer.get(6))
    got_obs = batch.observations.numpy()
    nxt, same = (t.numpy() for t in buffer.batch_next)  # type: ignore[union-attr]
    successor = {(t, e): (obs[t + 1, e] if t < 2 else last[e]) for t in range(3) for e in range(2)}
    flag = {(t, e): (1.0 - starts[t + 1, e] if t < 2 else [0.0, 1.0][e]) for t in range(3) for e in range(2)}
    where = {tuple(obs[t, e]): (t, e) for t in range(3) for e in range(2)}
    for i in range(6):
        key = where[tuple(got_obs[i])]
        np.testing.assert_array_equal(nxt[i], successor[key])
        assert same[i] == flag[key]
    assert sorted(same.tolist()) == [0.0, 0.0, 1.0, 1.0, 1.0, 1.0]


def _pair(caps: dict | None, seed: int = 0) -> tuple:
    env = sb.make_training_env(ORBIT, 2, 5, TINY["normalize"])
    hp = {**TINY, **({"caps": caps} if caps is not None else {})}
    return sb.build_model("ppo", env, hp, seed=seed), env


def test_zero_weights_are_exactly_the_plain_ppo_update() -> None:
    plain, env_p = _pair(None)
    caps, env_c = _pair({"temporal": 0.0, "spatial": 0.0})
    assert type(plain) is PPO and type(caps) is CAPSPPO
    plain.set_random_seed(0)  # the global generators as at the start of each run
    plain.learn(128)
    caps.set_random_seed(0)
    caps.learn(128)
    for (name, p), (_, q) in zip(plain.policy.state_dict().items(), caps.policy.state_dict().items(), strict=True):
        assert th.equal(p, q), name
    env_p.close()
    env_c.close()


class _Stop(Exception):
    pass


def _first_gradient(model, monkeypatch: pytest.MonkeyPatch) -> tuple[list[th.Tensor], list[np.ndarray]]:
    """The gradient PPO clips in its first minibatch (the update stops there), and the minibatch's indices."""
    grads: list[th.Tensor] = []
    indices: list[np.ndarray] = []
    get_samples = model.rollout_buffer._get_samples

    def recording(batch_inds, env=None):
        indices.append(np.array(batch_inds))
        return get_samples(batch_inds, env)

    def clip(parameters, max_norm):
        grads.extend(p.grad.clone() if p.grad is not None else None for p in parameters)
        raise _Stop

    model.set_random_seed(0)  # the same rollout and minibatches for every model
    monkeypatch.setattr(model.rollout_buffer, "_get_samples", recording)
    monkeypatch.setattr(th.nn.utils, "clip_grad_norm_", clip)
    with pytest.raises(_Stop):
        model.learn(64)  # one rollout of 32 steps x 2 envs, then the first minibatch
    monkeypatch.undo()
    return grads, indices


def test_the_update_follows_ppos_gradient_plus_the_caps_gradient(monkeypatch: pytest.MonkeyPatch) -> None:
    plain, env_p = _pair(None)
    caps, env_c = _pair({"temporal": 0.7, "spatial": 0.0})
    initial = CAPSPPO("MlpPolicy", env_c, seed=0, **{k: v for k, v in TINY.items() if k not in ("policy", "normalize")}, device="cpu")
    initial.policy.load_state_dict(caps.policy.state_dict())  # the policy before any update
    g_plain, idx_plain = _first_gradient(plain, monkeypatch)
    g_caps, idx_caps = _first_gradient(caps, monkeypatch)
    np.testing.assert_array_equal(idx_plain[0], idx_caps[0])  # the same rollout and the same minibatch
    buffer = caps.rollout_buffer
    obs = buffer.to_torch(buffer.observations[idx_caps[0]])
    nxt, same = buffer.batch_next  # type: ignore[misc]
    initial.policy.zero_grad()
    temporal, _ = caps_losses(lambda s: initial.policy.get_distribution(s).mode(), obs, nxt, same, None)
    (0.7 * temporal).backward()
    assert temporal.item() > 0.0
    n_checked = 0
    for gp, gc, p in zip(g_plain, g_caps, initial.policy.parameters(), strict=True):
        expected = p.grad if p.grad is not None else th.zeros_like(gc)
        th.testing.assert_close(gc - gp, expected, rtol=1e-4, atol=1e-6)
        n_checked += int(p.grad is not None and bool(th.any(p.grad != 0)))
    assert n_checked >= 4  # the actor's layers and log-std path got the CAPS gradient; the critic's none
    env_p.close()
    env_c.close()


def test_a_caps_model_saves_and_loads_for_training_and_for_evaluation(tmp_path: Path) -> None:
    model, env = _pair({"temporal": 0.5, "spatial": 0.5, "sigma": 0.1})
    model.learn(64)
    model.save(tmp_path / "model.zip")
    again = sb.load_algorithm("ppo", tmp_path / "model.zip", {"caps": {"temporal": 0.5}}, device="cpu")
    assert type(again) is CAPSPPO and (again.caps_temporal, again.caps_spatial, again.caps_sigma) == (0.5, 0.5, 0.1)
    plain = sb.load_algorithm("ppo", tmp_path / "model.zip", device="cpu")  # evaluation: any PPO acts the same
    obs = env.reset()
    np.testing.assert_array_equal(plain.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    env.close()


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ({"temporal": -1.0}, "caps.temporal must be a finite number >= 0"),
        ({"sigma": 0.0}, "caps.sigma must be a finite number > 0"),
        ({"temporal": 1.0, "lambda": 2.0}, "unknown keys"),
        (0.5, "caps must be a mapping"),
    ],
)
def test_bad_caps_settings_are_named(value, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        check_hyperparams("ppo", {"caps": value})


def test_caps_is_ppos_option() -> None:
    with pytest.raises(ValueError, match="regularises PPO's policy loss"):
        check_caps({"temporal": 1.0}, "sac")
    assert check_caps({"spatial": 0.2}) == {"temporal": 0.0, "spatial": 0.2, "sigma": 0.05}


@pytest.mark.parametrize("option", [{"caps": {"temporal": 1.0}}, {"privileged_critic": True}], ids=["caps", "privileged_critic"])
def test_the_rllib_backend_refuses_the_sb3_options_by_name(option: dict) -> None:
    from attitude_gym.agents.runs import rllib

    with pytest.raises(ValueError, match=f"{next(iter(option))} is an option of the sb3 backend's PPO"):
        rllib.check_settings("ppo", {"n_envs": 2, **option}, 1)


@pytest.mark.parametrize("name", ["ppo_caps.yml", "residual_caps.yml"])
def test_the_caps_configs_are_checked_overrides(name: str) -> None:
    import yaml

    from attitude_gym.agents.runs.hyperparams import HYPERPARAMS_DIR

    table = yaml.safe_load((HYPERPARAMS_DIR / name).read_text())
    assert check_caps(table["caps"]) == {"temporal": 0.5, "spatial": 0.5, "sigma": 0.05}
    check_hyperparams("ppo", table)
    assert ("residual" in table) == name.startswith("residual")
