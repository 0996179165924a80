"""Wheel fault detection and reallocation: the latency bound on real failures, no false alarm on nominal episodes."""

import gymnasium as gym
import numpy as np
import pytest

import attitude_gym.envs  # noqa: F401  (registers the ids)
from attitude_gym.agents.control.fault_detection import FaultDetectionState, WheelFaultDetection
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.rw_motor_torque import WheelArray
from attitude_gym.agents.evaluation import evaluate
from attitude_gym.envs import uncertainty_levels
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES

WHEEL_ID = "AttitudeGym/OrbitAxisSpinWheels-v0"


def _law(env, name, allocation="minimax"):
    if name == "pd":
        return MRPFeedback.from_env(env, allocation=allocation)
    return MRPSteering.from_env(env, omega_max=np.radians(64.0), settling_time=25.0, allocation=allocation)


def _fly(fdi, env, seeds):
    """One episode per seed; per call the isolated mask (T, N, n), the actions and the true wheel speeds after each step."""
    obs, _ = env.reset(seed=list(seeds))
    state, start = None, np.ones(len(seeds), dtype=bool)
    isolated, actions, speeds = [], [], []
    for _ in range(env.unwrapped.max_episode_steps):
        action, state = fdi.predict(obs, state, start)
        start[:] = False
        isolated.append(state.isolated.copy())
        actions.append(action)
        obs, _, _, _, info = env.step(action)
        speeds.append(info["wheel_speeds"])
    return np.array(isolated), np.array(actions), np.array(speeds)


@pytest.mark.parametrize("law", ["pd", "steering"])
def test_a_failed_wheel_is_isolated_after_exactly_persistence_periods(law):
    """Moderate failures (one wheel lost at U(0, 150 s)): the right wheel, never earlier than the bound, and exactly
    ``persistence`` periods after the failure when its command exceeds the threshold over them (module docstring)."""
    n_env = 48
    env = gym.make_vec(WHEEL_ID, num_envs=n_env, vectorization_mode="vector_entry_point", wheel_failure_probability=1.0)
    fdi = WheelFaultDetection.from_env(env, _law(env, law))
    isolated, actions, speeds = _fly(fdi, env, range(700, 700 + n_env))
    truth = env.unwrapped.core.episode_uncertainty
    failed, fail_step = truth["failed_wheel"], np.ceil(truth["failure_time"] / fdi.dt).astype(int)  # first step without torque
    assert np.all(failed >= 0)
    P, u_max, w_max = fdi.persistence, fdi.wheels.max_torque, fdi.max_speed
    exact = detected = 0
    for i in range(n_env):
        calls = np.flatnonzero(isolated[:, i].any(axis=1))
        if calls.size:
            detected += 1
            k = int(calls[0])
            assert np.flatnonzero(isolated[k, i]).tolist() == [failed[i]], "a wrong or a second wheel was isolated"
            assert k - fail_step[i] >= P  # the innovation of step f is read at call f + 1
        f, j = fail_step[i], failed[i]
        window = slice(f, f + P)
        loud = np.all(np.abs(actions[window, i, j]) * u_max[j] > fdi.threshold * u_max[j])
        free = np.all(np.abs(speeds[f - 1 : f + P, i, j]) < 0.9 * w_max[j]) if f >= 1 else False
        if loud and free:
            exact += 1
            assert calls.size and calls[0] - f == P, f"env {i}: isolated at call {calls[:1]}, failure at step {f}"
    assert exact >= n_env // 2 and detected >= 0.75 * n_env


@pytest.mark.slow
def test_no_false_alarm_over_a_thousand_nominal_episodes_with_sensor_noise():
    """1,000 episodes with the severe sensor noise on top of the robust distribution's errors, no failure: nothing isolated."""
    kwargs = {**uncertainty_levels.robust_env_kwargs(WHEEL_ID), "wheel_failure_probability": 0.0}
    kwargs.update(uncertainty_levels.FAMILY_BY_NAME["sensor noise"].levels["severe"])
    n_env = 1000
    env = gym.make_vec(WHEEL_ID, num_envs=n_env, vectorization_mode="vector_entry_point", **kwargs)
    for law in ("pd", "steering"):
        isolated, _, _ = _fly(WheelFaultDetection.from_env(env, _law(env, law)), env, range(10_000, 10_000 + n_env))
        assert not isolated.any(), f"{law}: {int(isolated[-1].any(axis=1).sum())} of {n_env} episodes isolated a healthy wheel"


def test_the_command_delay_is_the_env_one_and_keeps_the_innovation_zero():
    """With a 1 s delay the applied torque is the command of one call before; a detector that ignored it would flag."""
    kwargs = {"control_delay": 1, **uncertainty_levels.FAMILY_BY_NAME["sensor noise"].levels["severe"]}
    env = gym.make_vec(WHEEL_ID, num_envs=32, vectorization_mode="vector_entry_point", **kwargs)
    fdi = WheelFaultDetection.from_env(env, _law(env, "pd"))
    assert fdi.command_delay == 1
    assert not _fly(fdi, env, range(32))[0].any()
    blind = WheelFaultDetection.from_env(env, _law(env, "pd"), command_delay=0)
    assert _fly(blind, env, range(32))[0].any()


def test_fdi_flies_as_a_policy_and_is_nominal_without_failures():
    """Through agents.evaluation (state threaded): without a failure the FDI law flies exactly as its inner law."""
    env = gym.make(WHEEL_ID)
    seeds = range(40, 46)
    law = _law(env, "pd")
    _, plain = evaluate(law, WHEEL_ID, seeds)
    _, wrapped = evaluate(WheelFaultDetection.from_env(env, law), WHEEL_ID, seeds)
    for key in plain:
        np.testing.assert_array_equal(wrapped[key], plain[key], err_msg=key)


def test_errors_name_the_argument():
    env = gym.make(WHEEL_ID)
    law = _law(env, "pd")
    with pytest.raises(ValueError, match="wheel law"):
        WheelFaultDetection(object(), 1.0, 600.0)
    with pytest.raises(ValueError, match="persistence"):
        WheelFaultDetection.from_env(env, law, persistence=0)
    with pytest.raises(ValueError, match="threshold"):
        WheelFaultDetection.from_env(env, law, threshold=-1.0)
    with pytest.raises(ValueError, match="wheel env"):
        WheelFaultDetection.from_env(gym.make("AttitudeGym/OrbitAxisSpin-v0"), law)
    fdi = WheelFaultDetection.from_env(env, law)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="state"):
        fdi.predict(np.stack([obs, obs]), state=fdi.initial_state(3))
    action, state = fdi.predict(obs)
    assert action.shape == (4,) and isinstance(state, FaultDetectionState)


# ------------------------------------------------------------------ against Basilisk's rwAvailability
@pytest.mark.basilisk
@pytest.mark.parametrize("dead", [0, 3])
def test_reallocation_matches_basilisk_mrp_feedback_and_rw_motor_torque_with_rw_availability(dead):
    """Speeds that follow the commands except wheel ``dead``'s: isolated after ``persistence`` calls, and every action
    (before: all wheels; after: ``dead`` unavailable) is Basilisk's mrpFeedback (every wheel's momentum: no
    rwAvailInMsg) -> rwMotorTorque with that rwAvailability."""
    pytest.importorskip("Basilisk")
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import mrpFeedback

    from attitude_gym.envs.observation import ObservationScaling
    from attitude_gym.guidance.messages import AttGuidMsg
    from tests.test_basilisk_wheel_control import _BasiliskWheels, _guid_payload, _random_inertia

    rng = np.random.default_rng(dead)
    scaling, dt, n = ObservationScaling(), 0.5, 4
    js, u_max, w_max = rng.uniform(0.05, 0.1, n), rng.uniform(0.5, 1.0, n), rng.uniform(400.0, 600.0, n)
    index = scaling.size
    wheels = WheelArray(DEFAULT_WHEEL_AXES, js, u_max, speed_observation=(index, w_max))
    K, P, inertia = 0.2, 3.0, _random_inertia(rng)
    fdi = WheelFaultDetection(MRPFeedback(K, P, inertia, wheels=wheels), dt, w_max, threshold=1e-4, persistence=3)

    def basilisk(available):
        module = mrpFeedback.mrpFeedback()
        module.K, module.P, module.Ki, module.integralLimit = K, P, -1.0, 1e9
        config = messaging.VehicleConfigMsgPayload()
        config.ISCPntB_B = list(inertia.ravel())
        config_msg, guid_msg = messaging.VehicleConfigMsg().write(config), messaging.AttGuidMsg()
        module.guidInMsg.subscribeTo(guid_msg)
        module.vehConfigInMsg.subscribeTo(config_msg)
        bsk = _BasiliskWheels(WheelArray(wheels.axes, js, u_max, available), np.eye(3), module.cmdTorqueOutMsg)
        module.rwParamsInMsg.subscribeTo(bsk.config_msg)  # the law: every wheel's momentum (a failed wheel spins on)
        module.rwSpeedsInMsg.subscribeTo(bsk.speed_msg)
        return module, bsk, (config_msg, guid_msg)

    omega_BR_B, omega_RN_B = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.005  # constant: g . d omega = 0
    speeds = rng.uniform(-100.0, 100.0, n)
    state, isolated_at = None, None
    for k in range(10):
        guid = AttGuidMsg(rng.normal(size=3) * 0.2, omega_BR_B, omega_RN_B, rng.normal(size=3) * 1e-4)
        obs = np.concatenate([scaling.encode(guid), speeds / w_max])
        action, state = fdi.predict(obs[None], state, np.array([k == 0]))
        if isolated_at is None and state.isolated.any():
            isolated_at = k
        available = ~state.isolated[0]
        module, bsk, (_, guid_msg) = basilisk(available)
        decoded = scaling.decode(obs)
        guid_msg.write(_guid_payload(decoded), 0)
        bsk.write_speeds(obs[index:] * w_max, 0)
        module.SelfInit(), module.Reset(0), bsk.motor.Reset(0)
        module.UpdateState(0)
        u_bsk = bsk.motor_torque(0)
        np.testing.assert_allclose(action[0], np.clip(u_bsk / u_max, -1.0, 1.0), rtol=1e-6, atol=1e-7)
        assert u_bsk[~available].tolist() == [0.0] * int((~available).sum())
        if not available.all():  # Basilisk's law with its own rwAvailInMsg drops the wheel's momentum: another torque
            module2, bsk2, (_, guid_msg2) = basilisk(available)
            module2.rwAvailInMsg.subscribeTo(bsk2.avail_msg)
            guid_msg2.write(_guid_payload(decoded), 0)
            bsk2.write_speeds(obs[index:] * w_max, 0)
            module2.SelfInit(), module2.Reset(0), bsk2.motor.Reset(0)
            module2.UpdateState(0)
            assert np.abs(bsk2.motor_torque(0) - u_bsk).max() > 1e-6
        applied = np.clip(action[0].astype(np.float64), -1.0, 1.0) * u_max
        applied[dead] = 0.0  # the dead wheel's motor gives nothing; its speed stays
        speeds = speeds + applied * dt / js
    assert isolated_at == 3 and np.flatnonzero(state.isolated[0]).tolist() == [dead]


# ------------------------------------------------------------------ the families and the report's columns
def test_fdi_families_reuse_their_base_gains_and_show_as_report_columns():
    from attitude_gym.agents.control.families import ALL_FAMILIES, FAMILIES, FDI_FAMILIES, PD, STEERING
    from attitude_gym.agents.runs.baselines import NAMES, fdi_baselines, gains_line
    from attitude_gym.agents.runs.comparison import compare, comparison_table, gnc_table

    assert set(FAMILIES) == {"pd", "steering"} and set(ALL_FAMILIES) == {"pd", "steering", "pd_fdi", "steering_fdi"}
    env = gym.make(WHEEL_ID)
    records = {}
    for family in (PD, STEERING):
        gains = family.gains(env.unwrapped, dict(family.rule))
        records[family.name] = {"mode": "rule", "gains": gains, "point": dict(family.rule)}
    laws = fdi_baselines(WHEEL_ID, {}, records)
    assert set(laws) == set(FDI_FAMILIES)
    for name, law in laws.items():
        assert isinstance(law, WheelFaultDetection) and law.law.motor_map.allocation == "minimax"
        base = FDI_FAMILIES[name].gains_of
        assert FDI_FAMILIES[name].axes_for(env) == ALL_FAMILIES[base].axes_for(env)
        assert NAMES[base] in gains_line(name, {})
    assert laws["pd_fdi"].law.K == PD.build(env, records["pd"]["gains"]).K
    assert fdi_baselines("AttitudeGym/OrbitAxisSpin-v0", {}, records) == {}
    cmp = compare({"pd": PD.build(env, records["pd"]["gains"]), **laws}, WHEEL_ID, range(2), {"wheel_failure_probability": 1.0})
    table = comparison_table(cmp)
    assert "PD+FDI" in table and "steering+FDI" in table
    gnc = gnc_table(cmp)
    assert "APE, second half [deg]" in gnc and "speed excess over L-infinity" in gnc and gnc.count("\n") == 11
