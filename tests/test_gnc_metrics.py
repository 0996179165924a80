"""The GNC acceptance metrics of agents.evaluation on constructed trajectories with known answers."""

import numpy as np
import pytest

from attitude_gym.agents.evaluation import (
    GNC_METRICS,
    METRICS,
    WHEEL_GNC_METRICS,
    Rollout,
    episode_metrics,
    evaluate,
    gnc_metrics,
    summarize,
)
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES

T, DT = 40, 1.0


def _rollout(angle_deg, axis=(1.0, 0.0, 0.0), omega=None, torque=None, wheels=None):
    """One seed: the error a rotation of ``angle_deg`` (T,) about ``axis`` (signed: negative is past the target)."""
    a = np.radians(np.asarray(angle_deg, dtype=np.float64))
    sigma = (np.tan(a / 4.0)[:, None] * np.asarray(axis))[:, None, :]  # (T, 1, 3)
    speeds, u, js, w_max = wheels if wheels is not None else (None, None, None, None)
    return Rollout(
        seeds=(0,),
        time=np.arange(1, T + 1) * DT,
        reward=np.zeros((T, 1)),
        attitude_error_deg=np.abs(np.asarray(angle_deg, dtype=np.float64))[:, None],
        rate_error=np.zeros((T, 1)),
        torque_B=np.zeros((T, 1, 3)) if torque is None else torque,
        control_period=DT,
        max_torque=np.full((1, 3), 0.05),
        wheel_torques=u,
        wheel_speeds=speeds,
        wheel_max_torque=None if u is None else np.full(4, 0.01),
        wheel_max_speed=w_max,
        sigma_BR=sigma,
        omega_BN_B=np.zeros((T, 1, 3)) if omega is None else omega,
        wheel_axes=None if u is None else DEFAULT_WHEEL_AXES,
        wheel_inertia=js,
    )


def test_settling_overshoot_and_peak_rate():
    angle = np.concatenate([np.linspace(30.0, 0.0, 10), [-2.0, -3.0, -1.0, -0.7, 0.5], np.full(T - 15, 0.1)])
    omega = np.zeros((T, 1, 3))
    omega[4, 0] = np.radians([1.0, -2.0, 2.0])  # |omega| = 3 deg/s
    m = gnc_metrics(_rollout(angle, omega=omega))
    # band 2 % of 30 deg = 0.6 deg: the last step outside is index 13 (0.7 deg), settled from t = 14 s
    assert m["settling_time_band_s"][0] == 14.0
    assert m["overshoot_deg"][0] == pytest.approx(3.0, rel=1e-12)
    assert m["peak_rate_deg_s"][0] == pytest.approx(3.0, rel=1e-12)
    never = gnc_metrics(_rollout(np.full(T, 5.0)))
    assert never["settling_time_band_s"][0] == T * DT and never["overshoot_deg"][0] == 0.0
    # an error through 180 deg flips to the shadow set: not an overshoot
    flip = gnc_metrics(_rollout(np.concatenate([[170.0, 179.0], [-179.0, -175.0], np.linspace(-170.0, 0.0, T - 4)])))
    assert flip["overshoot_deg"][0] == 0.0


def test_ape_is_the_worst_instant_and_rpe_the_jitter_about_each_10_s_mean():
    """Second half: an offset of 0.05 deg with a +-0.01 deg square wave of period 10 s about it (5 s up, 5 s down)."""
    second = 0.05 + 0.01 * np.tile([1.0] * 5 + [-1.0] * 5, 2)
    angle = np.concatenate([np.linspace(20.0, 0.06, T // 2), second])
    m = gnc_metrics(_rollout(angle))
    assert m["ape_deg"][0] == pytest.approx(0.06, rel=1e-12)
    assert m["rpe_deg"][0] == pytest.approx(0.01, rel=1e-9)  # the offset is APE, not RPE
    drift = gnc_metrics(_rollout(np.concatenate([np.full(T // 2, 1.0), np.full(T // 2, 0.3)])))
    assert drift["rpe_deg"][0] == pytest.approx(0.0, abs=1e-12) and drift["ape_deg"][0] == pytest.approx(0.3)


def test_whole_episode_chatter_counts_every_step_but_the_first():
    torque = np.zeros((T, 1, 3))
    torque[:, 0, 0] = 0.05  # a constant command: the first step's jump from rest is no chatter
    torque[: T // 2 : 2, 0, 1] = 0.025  # first half: 0.025 on even steps, a 50 % jump of the 0.05 limit each step
    m = gnc_metrics(_rollout(np.ones(T), torque=torque))
    # axis y: a change of 0.5 of the limit at each of the steps 1 .. 19 (the last back to 0), none after
    du = np.abs(np.diff(torque[:, 0, 1])) / 0.05
    assert du.sum() == pytest.approx(19 * 0.5)
    assert m["chatter_episode"][0] == pytest.approx(du.mean(), rel=1e-12)
    assert m["chatter_episode"][0] > 0.2
    assert episode_metrics(_rollout(np.ones(T), torque=torque))["chatter"][0] == 0.0  # the second half is quiet


def test_a_full_torque_rest_to_rest_slew_sits_at_the_bang_bang_floor():
    """+limit, then -limit, then 0: 3 limits of change after the first step, 3 / (T - 1) (experiments/chatter_bound.py);
    braking at 0.8 of the limit brings it to 2.6 / (T - 1), under the floor."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("chatter_bound", Path(__file__).resolve().parents[1] / "experiments" / "chatter_bound.py")
    assert spec is not None and spec.loader is not None
    cb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cb)
    for brake in (1.0, 0.8):
        torque = np.zeros((T, 1, 3))
        torque[:10, 0, 2] = 0.05
        torque[10 : 10 + round(10 / brake), 0, 2] = -0.05 * brake
        m = gnc_metrics(_rollout(np.ones(T), torque=torque))
        assert m["chatter_episode"][0] == pytest.approx((1.0 + 2.0 * brake) / (T - 1), rel=1e-12)
    assert cb.bang_bang_floor(T) == pytest.approx(3.0 / (T - 1)) and cb.bang_bang_floor(300) == pytest.approx(0.010033, rel=1e-4)
    with pytest.raises(ValueError, match="at least 3 steps"):
        cb.bang_bang_floor(2)


def test_wheel_margin_excess_and_power():
    """Pure null-space speeds hold no momentum, so the L-infinity distribution is all wheels at rest."""
    js, w_max = np.full(4, 3e-4), np.full(4, 600.0)
    null = np.array([1.0, -1.0, 1.0, -1.0])
    level = np.concatenate([np.linspace(0.0, 0.9, T // 2), np.full(T // 2, 0.4)])  # fraction of the limit
    speeds = (level[:, None] * null * 600.0)[:, None, :]  # (T, 1, 4)
    u = np.zeros((T, 1, 4))
    u[T // 2 - 1, 0] = [0.01, -0.01, 0.005, 0.0]  # at 0.9 of the limit: 600 * 0.9 * 0.025 W
    m = gnc_metrics(_rollout(np.ones(T), wheels=(speeds, u, js, w_max)))
    assert m["wheel_speed_margin"][0] == pytest.approx(0.1, rel=1e-12)
    above = level > 0.5
    assert m["wheel_speed_excess"][0] == pytest.approx(level[above].mean(), rel=1e-9)
    assert m["wheel_speed_excess_steps"][0] == 1.0
    assert m["peak_motor_power_w"][0] == pytest.approx(540.0 * 0.025, rel=1e-12)
    # one wheel at 0.8 alone: x = (0.8, 0, 0, 0) + t (1, -1, 1, -1) / 2 is least at t = -0.8, every wheel at 0.4
    one = np.zeros((T, 1, 4))
    one[:, 0, 0] = 0.8 * 600.0
    lone = gnc_metrics(_rollout(np.ones(T), wheels=(one, np.zeros((T, 1, 4)), js, w_max)))
    assert lone["wheel_speed_excess"][0] == pytest.approx(0.4, rel=1e-12)


def test_summary_gives_the_bad_tail_of_each_metric():
    s = summarize({"chatter": np.arange(1.0, 101.0), "success": np.r_[np.zeros(3), np.ones(97)], "wheel_speed_margin": np.arange(100.0)})
    assert s["chatter"]["p99"] == pytest.approx(99.01) and s["chatter"]["worst"] == 100.0
    assert s["success"]["worst"] == 0.0 and s["success"]["p99"] == 0.0 and s["success"]["mean"] == 0.97
    assert s["wheel_speed_margin"]["p99"] == pytest.approx(0.99) and s["wheel_speed_margin"]["worst"] == 0.0
    assert set(s["chatter"]) == {"mean", "std", "n", "p99", "worst"}


@pytest.mark.parametrize("env_id", ["AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OrbitAxisSpinWheels-v0"])
def test_a_real_rollout_has_every_metric_and_the_old_ones_unchanged(env_id):
    import gymnasium as gym

    from attitude_gym.agents.control.mrp_feedback import MRPFeedback

    env = gym.make(env_id)
    ro, m = evaluate(MRPFeedback.from_env(env), env_id, range(3))
    wheels = env_id.endswith("Wheels-v0")
    assert set(GNC_METRICS) <= set(m) and set(WHEEL_GNC_METRICS) <= set(m) if wheels else not set(WHEEL_GNC_METRICS) & set(m)
    stripped = Rollout(**{**ro.__dict__, "sigma_BR": None, "omega_BN_B": None})
    old = episode_metrics(stripped)
    for key in METRICS:
        np.testing.assert_array_equal(old[key], m[key])
    assert all(np.all(np.isfinite(v)) for v in m.values())
    assert np.all(m["ape_deg"] >= m["final_attitude_error_deg"]) and np.all(m["chatter_episode"] >= 0.0)
