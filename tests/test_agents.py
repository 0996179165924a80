"""Agents: the PD baseline closes the loop and acts from the observation alone; SB3 agents train, save and load."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.evaluation import NormalizedPolicy, Rollout, chatter_per_axis, episode_metrics, evaluate
from attitude_gym.agents.runs.hyperparams import load_hyperparams
from attitude_gym.agents.runs.sb3_backend import ALGOS, build_model, make_training_env
from attitude_gym.guidance.messages import AttGuidMsg

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"
OPNAV = "AttitudeGym/OpNavPoint-v0"


@pytest.fixture(autouse=True)
def one_torch_thread() -> Iterator[None]:
    """Small networks on shared cores: more torch threads only contend (train.py uses 1 too)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


# --------------------------------------------------------------------------- PD baseline
@pytest.mark.parametrize("env_id", [ORBIT, OPNAV])
def test_pd_closes_the_loop_from_random_attitudes(env_id: str) -> None:
    env = gym.make(env_id)
    pd = MRPFeedback.from_env(env)
    env.close()
    ro, m = evaluate(pd, env_id, range(20))
    # the initial attitudes are spread over SO(3): large errors must be removed
    assert ro.attitude_error_deg[0].max() > 90.0
    assert np.all(m["final_attitude_error_deg"] < 0.1), m["final_attitude_error_deg"]
    assert np.all(m["success"] == 1.0)


@pytest.mark.parametrize("env_id", [ORBIT, OPNAV])
def test_pd_predict_equals_torque_from_the_guidance_message(env_id: str) -> None:
    env = gym.make(env_id)
    pd = MRPFeedback.from_env(env, settling_time=30.0)
    max_torque = env.unwrapped.max_torque
    rng = np.random.default_rng(0)
    obs, info = env.reset(seed=5)
    for _ in range(25):
        action, state = pd.predict(obs, deterministic=True)
        expected = pd.torque(AttGuidMsg.from_info(info)) / max_torque
        assert state is None and action.dtype == np.float32 and action.shape == (3,)
        np.testing.assert_allclose(action, expected, atol=2e-5)
        # follow a mix of PD and random actions so the states are not all alike
        step = action if rng.uniform() < 0.5 else rng.uniform(-1, 1, 3).astype(np.float32)
        obs, _, _, _, info = env.step(step)
    env.close()


def test_pd_predict_is_batched() -> None:
    venv = gym.make_vec(ORBIT, num_envs=4, vectorization_mode="vector_entry_point")
    pd = MRPFeedback.from_env(venv)
    obs, info = venv.reset(seed=11)
    actions, _ = pd.predict(obs)
    assert actions.shape == (4, 3)
    np.testing.assert_allclose(actions, pd.torque(AttGuidMsg.from_info(info)) / venv.unwrapped.max_torque, atol=2e-5)
    for i in range(4):
        np.testing.assert_array_equal(pd.predict(obs[i])[0], actions[i])
    venv.close()


def test_rollout_threads_the_policy_state_and_episode_starts_like_sb3() -> None:
    """A policy with memory gets back the state it returned, and episode_start True on the first step only."""
    env = gym.make(ORBIT)
    pd = MRPFeedback.from_env(env)
    env.close()
    calls: list[tuple[object, np.ndarray]] = []

    class Counting:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            calls.append((None if state is None else state.copy(), np.array(episode_start, dtype=bool)))
            steps = np.zeros(len(obs), dtype=int) if state is None else state
            return pd.predict(obs)[0], np.where(episode_start, 1, steps + 1)

    ro = evaluate(Counting(), ORBIT, [3, 4, 5])[0]
    assert len(calls) == ro.reward.shape[0] == 300
    assert calls[0][0] is None and calls[0][1].tolist() == [True, True, True]
    for k, (state, start) in enumerate(calls[1:], start=1):
        assert start.tolist() == [False, False, False]
        np.testing.assert_array_equal(state, k)


# ----------------------------------------------------------------------- hyperparameters
def test_load_hyperparams_defaults() -> None:
    for algo in ALGOS:
        hp = load_hyperparams(algo, ORBIT)
        policy = "MlpLstmPolicy" if algo == "ppo_lstm" else "MlpPolicy"  # sb3-contrib's RecurrentPPO
        assert isinstance(hp["n_envs"], int) and isinstance(hp["n_timesteps"], int) and hp["policy"] == policy


def test_load_hyperparams_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="algo must be one of"):
        load_hyperparams("dqn", ORBIT)
    with pytest.raises(ValueError, match="no entry for 'AttitudeGym/Nope-v0'"):
        load_hyperparams("ppo", "AttitudeGym/Nope-v0")
    with pytest.raises(ValueError, match="does not exist"):
        load_hyperparams("ppo", ORBIT, tmp_path / "missing.yml")
    bad = tmp_path / "bad.yml"
    bad.write_text(f"{ORBIT}:\n  n_envs: 2\n  policy: MlpPolicy\n")
    with pytest.raises(ValueError, match="n_timesteps"):
        load_hyperparams("ppo", ORBIT, bad)


# ------------------------------------------------------------------ training smoke tests
SMOKE = {
    "ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 1},
    "a2c": {"n_steps": 8},
    "sac": {"learning_starts": 64, "buffer_size": 2000, "batch_size": 32},
    "td3": {"learning_starts": 64, "buffer_size": 2000, "batch_size": 32},
}


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(SMOKE))
def test_training_smoke_and_save_load_round_trip(algo: str, tmp_path: Path) -> None:
    hp = {**load_hyperparams(algo, ORBIT), **SMOKE[algo]}
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = {**hp["policy_kwargs"], "net_arch": [32, 32]}
    env = make_training_env(ORBIT, 2, seed=0, normalize=hp.get("normalize", False))
    model = build_model(algo, env, hp, seed=0)
    model.learn(256)
    assert model.num_timesteps >= 256
    if algo in ("sac", "td3"):
        assert model.replay_buffer.size() > 0  # trained past learning_starts
    model.save(tmp_path / "model.zip")
    env.save(str(tmp_path / "vecnormalize.pkl"))
    loaded = ALGOS[algo].load(tmp_path / "model.zip", device="cpu")
    obs = np.random.default_rng(1).uniform(-1, 1, (16, env.observation_space.shape[0])).astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    # the normalised policy from the saved statistics acts like the model behind the training VecNormalize
    norm = NormalizedPolicy(loaded, env.obs_rms, clip_obs=env.clip_obs, epsilon=env.epsilon)
    np.testing.assert_allclose(norm.predict(obs)[0], model.predict(env.normalize_obs(obs), deterministic=True)[0], atol=1e-6)
    env.close()


# ------------------------------------------------------------------------- metrics
def _synthetic_rollout(torque: np.ndarray, error_deg: np.ndarray, max_torque: float = 0.05) -> Rollout:
    T, S = error_deg.shape
    return Rollout(
        seeds=tuple(range(S)),
        time=np.arange(1, T + 1, dtype=float),
        reward=np.zeros((T, S)),
        attitude_error_deg=error_deg,
        rate_error=np.zeros((T, S)),
        torque_B=torque,
        control_period=1.0,
        max_torque=np.full((S, 3), max_torque),
    )


def test_chatter_is_the_mean_torque_change_over_the_second_half_per_axis_worst_axis_reported() -> None:
    T = 300
    torque = np.zeros((T, 2, 3))
    torque[:, 0, 0] = 0.05 * np.where(np.arange(T) % 2 == 0, 1.0, -1.0)  # bang-bang limit cycle on x: |du| = 2 limits
    torque[:, 0, 1] = 0.01  # constant on y: no change after the first step
    torque[:150, 1, :] = 0.05 * np.where(np.arange(150) % 2 == 0, 1.0, -1.0)[:, None]  # chatters only in the first half ...
    torque[149, 1, :] = 0.0  # ... and comes to rest before the second
    torque[150:, 1, 2] = np.linspace(0.0, 0.0149, 150)  # a slow ramp: 1e-4 N m per step = 0.2 % of the limit
    ro = _synthetic_rollout(torque, np.ones((T, 2)))
    per_axis = chatter_per_axis(ro)
    np.testing.assert_allclose(per_axis[0], [2.0, 0.0, 0.0])
    np.testing.assert_allclose(per_axis[1], [0.0, 0.0, 0.002 * 149 / 150], rtol=1e-9)  # the ramp's first step is from 0 to 0
    m = episode_metrics(ro)
    np.testing.assert_allclose(m["chatter"], [2.0, 0.002 * 149 / 150], rtol=1e-9)


def test_steady_state_rms_error_uses_the_last_100_seconds() -> None:
    T = 300
    err = np.full((T, 1), 50.0)  # a slew that has not settled before t = 200 s ...
    err[200:, 0] = np.where(np.arange(100) % 2 == 0, 0.003, 0.004)  # ... then a residual of 3 and 4 mdeg
    m = episode_metrics(_synthetic_rollout(np.zeros((T, 1, 3)), err))
    np.testing.assert_allclose(m["steady_state_rms_error_deg"], [np.sqrt((0.003**2 + 0.004**2) / 2)], rtol=1e-12)
    short = episode_metrics(_synthetic_rollout(np.zeros((40, 1, 3)), np.full((40, 1), 2.0)))  # shorter than 100 s: all of it
    np.testing.assert_allclose(short["steady_state_rms_error_deg"], [2.0])


def test_pd_is_smooth_and_precise_by_the_new_metrics() -> None:
    env = gym.make(ORBIT)
    pd = MRPFeedback.from_env(env, settling_time=30.0)
    env.close()
    ro, m = evaluate(pd, ORBIT, range(10))
    assert np.all(m["chatter"] < 1e-4)
    assert np.all(m["steady_state_rms_error_deg"] < 1e-3)
    assert ro.torque_changes.shape == ro.torque_B.shape and np.all(ro.torque_changes >= 0.0)


def _comparison(agent: dict[str, np.ndarray], pd: dict[str, np.ndarray]):
    from attitude_gym.agents.evaluation import METRICS
    from attitude_gym.agents.runs.comparison import Comparison

    base = {k: np.ones(len(next(iter(agent.values())))) for k in METRICS}
    cmp = Comparison("x", {}, tuple(range(len(base["return"]))), 1.0)
    cmp.metrics = {"agent": {**base, **agent}, "pd": {**base, **pd}}
    return cmp


def test_verdict_counts_round_off_and_noise_as_ties_and_real_differences_as_wins() -> None:
    from attitude_gym.agents.runs.comparison import targets, verdict

    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 1.0, 20)
    pd_err = 7e-5 + 1e-6 * rng.normal(size=20)
    v = verdict(
        _comparison(
            {"return": -17.0 + noise, "final_attitude_error_deg": pd_err * (1 + 1e-4), "control_effort": 2.0 + 0.01 * noise},
            {
                "return": -18.8 + noise + 0.1 * rng.normal(size=20),
                "final_attitude_error_deg": pd_err,
                "control_effort": 2.0 + 0.01 * noise[::-1],
            },
        )
    )
    assert v["return"]["better"] == "agent"  # +1.8 with a paired standard error of 0.02
    assert v["final_attitude_error_deg"]["better"] == "tie"  # 1e-4 relative: too small to matter, although far beyond two standard errors
    assert v["control_effort"]["better"] == "tie"  # within noise
    t = targets(
        _comparison(
            {"return": np.full(20, -17.0) + noise, "control_effort": np.full(20, 3.1), "steady_state_rms_error_deg": np.full(20, 0.004),
             "chatter": np.full(20, 0.02)},
            {"return": np.full(20, -18.0) + noise, "control_effort": np.full(20, 2.0)},
        )
    )  # fmt: skip
    assert [t[k]["met"] for k in ("return", "steady_state_rms_error_deg", "effort_ratio", "chatter")] == [True, True, False, False]
    assert t["effort_ratio"]["value"] == pytest.approx(1.55)


def test_pd_without_a_torque_limit_says_what_predict_and_action_need() -> None:
    env = gym.make(ORBIT)
    obs, info = env.reset(seed=0)
    pd = MRPFeedback(1.0, 3.0, env.unwrapped.inertia)  # no max_torque: torques only
    env.close()
    with pytest.raises(ValueError, match=r"predict\(\) needs max_torque .* MRPFeedback.from_env"):
        pd.predict(obs)
    with pytest.raises(ValueError, match=r"action\(\) needs max_torque"):
        pd.action(AttGuidMsg.from_info(info))
    np.testing.assert_array_equal(pd.torque(AttGuidMsg.from_info(info)), pd.unsaturated_torque(AttGuidMsg.from_info(info)))


# ------------------------------------------------------------------------- tuning
def test_grid_search_scores_every_point_on_the_training_seeds_and_returns_the_best() -> None:
    from dataclasses import replace

    from attitude_gym.agents.control.mrp_steering import MRPSteering
    from attitude_gym.agents.control.tuning import PD, STEERING, grid_search, tune_pd_gains
    from attitude_gym.agents.evaluation import rollout

    small = replace(
        STEERING, axes={"settling_time": (10.0, 60.0), "damping_ratio": (0.9,), "omega_max_deg": (1.0, 6.0), "integral_time": (None, 10.0)}
    )
    tuning = grid_search(small, ORBIT, [24, 25, 26])
    assert len(tuning.table) == 8 and tuning.mean_return == max(row["mean_return"] for row in tuning.table)
    env = gym.make(ORBIT)
    ctrl = tuning.controller(env)
    assert isinstance(ctrl, MRPSteering) and ctrl.omega_max == pytest.approx(np.radians(tuning.point["omega_max_deg"]))
    # the recorded return is that of the rebuilt controller on the same seeds: the table is reproducible
    assert rollout(ctrl, ORBIT, [24, 25, 26]).reward.sum(axis=0).mean() == tuning.mean_return
    with_integral = next(row for row in tuning.table if row["integral_time"] == 10.0)
    assert with_integral["Ki"] == pytest.approx(with_integral["P"] / 10.0)
    assert with_integral["Ki"] * with_integral["integral_limit"] == pytest.approx(0.2 * 0.05)  # 20 % of the torque limit
    # the rule design points are the controllers' documented defaults
    rule, default = STEERING.controller(env, STEERING.rule), MRPSteering.from_env(env)
    assert (rule.K1, rule.P, rule.omega_max, rule.Ki, rule.integral_limit) == (default.K1, default.P, default.omega_max, 0.0, np.inf)
    assert (PD.controller(env, PD.rule).K, PD.controller(env, PD.rule).P) == (MRPFeedback.from_env(env).K, MRPFeedback.from_env(env).P)
    env.close()
    # the PD search is the same routine on the PD family, and keeps its record format
    pd = tune_pd_gains(ORBIT, [24, 25], settling_times=(20.0, 30.0), damping_ratios=(0.9,))
    assert pd.family.build is PD.build and len(pd.table) == 2
    assert list(pd.as_dict()) == ["gains", "point", "mean_return", "table"]
    assert list(pd.as_dict()["gains"]) == ["K", "P"] and list(pd.as_dict()["point"]) == ["settling_time", "damping_ratio"]
    assert list(pd.as_dict()["table"][0]) == ["settling_time", "damping_ratio", "K", "P", "mean_return"]
    assert len(STEERING.points()) == 144 and len(PD.points()) == 35
    with pytest.raises(ValueError, match="at least one training seed"):
        grid_search(PD, ORBIT, [])


def test_three_controller_report_compares_the_agent_with_each_baseline() -> None:
    from attitude_gym.agents.runs.comparison import Comparison, best_law, comparison_table, metrics_document, target_lines

    rng = np.random.default_rng(1)
    cmp = _comparison({"return": -17.0 + rng.normal(0, 0.1, 20)}, {"return": -18.0 + rng.normal(0, 0.1, 20)})
    base = cmp.metrics["pd"]
    cmp.metrics["steering"] = {**base, "return": -16.0 + rng.normal(0, 0.1, 20), "control_effort": np.full(20, 0.5)}
    table = comparison_table(cmp).splitlines()
    assert table[0].endswith("| steering (mean ± std) | better: agent or PD | better: agent or steering |")
    assert table[2].startswith("| return |") and table[2].endswith("| agent | steering |")
    doc = metrics_document(cmp)
    assert doc["verdict"]["return"]["better"] == "agent" and doc["verdict_agent_vs_steering"]["return"]["better"] == "steering"
    assert doc["verdict_pd_vs_steering"]["return"]["better"] == "steering"
    assert doc["targets"]["effort_ratio"]["met"] and not doc["targets_vs_steering"]["effort_ratio"]["met"]  # 1 / 0.5 = 2x steering's
    # the best law is steering (the highest mean return, -16 against PD's -18), judged on all four targets, in new keys
    assert doc["best_law"]["name"] == "steering" and doc["best_law"]["mean_return"] == pytest.approx(-16.0, abs=0.1)
    assert doc["targets_vs_best_law"] == doc["targets_vs_steering"] and not doc["targets_vs_best_law"]["return"]["met"]
    cmp.metrics["pd"] = {**base, "return": -15.0 + rng.normal(0, 0.1, 20)}  # now PD's return is the best: PD is the best law
    assert metrics_document(cmp)["best_law"]["name"] == "pd"
    assert target_lines(cmp)[-1].startswith("- against the best law, PD (the highest mean return of the 2 classical laws): 1 of 4")
    with pytest.raises(ValueError, match="best_law needs a classical law"):
        best_law(Comparison("x", {}, (0,), 1.0, metrics={"agent": cmp.metrics["agent"]}))


# ------------------------------------------------------------------ PD with the integral term
def test_pid_predict_reads_the_env_error_integral() -> None:
    """With Ki > 0, predict uses K * scale * (the observed integral) as Basilisk's int_sigma."""
    env = gym.make(OPNAV, observe_error_integral=True, integral_gate_deg=180.0)
    pid = MRPFeedback.from_env(env, Ki=0.05)
    scale, index = env.unwrapped.core.integral_scale, env.unwrapped.core.obs_dim - 3
    assert pid.integral_observation == (index, scale)
    obs, info = env.reset(seed=3)
    saw_integral = False
    for _ in range(40):
        action, _ = pid.predict(obs)
        int_sigma = pid.K * scale * obs[index : index + 3].astype(np.float64)
        saw_integral |= bool(np.abs(int_sigma).max() > 1e-6)
        np.testing.assert_allclose(
            action, np.clip(pid.torque(AttGuidMsg.from_info(info), int_sigma) / env.unwrapped.max_torque, -1, 1), atol=2e-5
        )
        obs, _, _, _, info = env.step(action)
    assert saw_integral
    env.close()


def test_pid_needs_the_integral_in_the_observation_and_a_sane_gain() -> None:
    env = gym.make(OPNAV)
    with pytest.raises(ValueError, match="observe_error_integral=True"):
        MRPFeedback.from_env(env, Ki=0.01)
    with pytest.raises(ValueError, match="observe_error_integral=True"):
        MRPFeedback.from_env(env).with_integral_gain(0.01)
    for bad in (-0.1, float("nan"), "0.1", True):
        with pytest.raises(ValueError, match="Ki must be a finite number >= 0"):
            MRPFeedback(1.0, 1.0, np.eye(3), Ki=bad)
    guid = AttGuidMsg.from_info(env.unwrapped.core.info(0))
    with pytest.raises(ValueError, match="pass int_sigma"):
        MRPFeedback(1.0, 1.0, np.eye(3), Ki=0.1).torque(guid)
    env.close()


def test_integral_term_removes_the_opnav_lag_that_pd_leaves() -> None:
    """The memo's zero reference rate makes PD lag the turning heading; mrpFeedback's Ki removes the lag.

    Judged on the true pointing error (the camera's noise is not the controller's error).
    """
    kw = {"observe_error_integral": True}
    env = gym.make(OPNAV, **kw)
    pd = MRPFeedback.from_env(env)
    pid = pd.with_integral_gain(0.01)
    env.close()
    seeds = range(500, 506)
    _, m_pd = evaluate(pd, OPNAV, seeds, kw)
    _, m_pid = evaluate(pid, OPNAV, seeds, kw)
    assert np.all(m_pd["steady_state_rms_error_deg"] > 0.02), m_pd["steady_state_rms_error_deg"]
    assert np.all(m_pid["steady_state_rms_error_deg"] < 0.3 * m_pd["steady_state_rms_error_deg"]), m_pid["steady_state_rms_error_deg"]
    assert np.all(m_pid["success"] == 1.0)
