"""Policies flown in Basilisk (``attitude_gym.basilisk``) reproduce the env's rollout: the true sigma_BN, omega_BN_B and
wheel speeds at every control period to 1e-9, the observations the policy saw, its actions, and the reward
recomputed from Basilisk's messages. PD and MRP steering on every mirrored id, a committed learned policy per id
(slow: it loads torch; the nominal, robust and delay-trained folders), the mirrored uncertainty options (sensor
noise and bias, misalignment, delay, a wheel failure), the refused ones, and the wheel messages' timing."""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("Basilisk")

from attitude_gym.agents import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.basilisk import build_scenario, env_rollout, fly

pytestmark = pytest.mark.basilisk

IDS = (
    "AttitudeGym/OrbitAxisSpin-v0",
    "AttitudeGym/OpNavPoint-v0",
    "AttitudeGym/OrbitAxisSpinWheels-v0",
    "AttitudeGym/OpNavPointWheels-v0",
    "AttitudeGym/OpNavSearch-v0",
)
N_STEPS = 40  # control periods per episode [1 s each]
TOL = 1e-9
LAWS = {"pd": MRPFeedback, "steering": MRPSteering}
PRETRAINED = Path(__file__).resolve().parents[1] / "pretrained"


def _assert_equal_episode(flown, ref):
    diff = flown.max_differences(ref)
    for key in ("sigma_BN", "omega_BN_B", "wheel_speeds", "actions", "rewards", "sigma_BR", "omega_BR_B", "torque_B", "wheel_torques"):
        assert diff[key] <= TOL, (key, diff)
    assert diff["error_deg"] <= 4.0 * np.degrees(TOL) and diff["reference_valid"] == 0.0, diff  # the metrics' records
    assert diff["observations"] <= 1e-6, diff  # float32 entries: equal unless a message sits on a rounding boundary
    assert np.abs(ref.sigma_BN[-1] - ref.sigma_BN[0]).max() > 1e-3  # the episode moved: the comparison can fail
    return diff


@pytest.mark.parametrize("law", list(LAWS))
@pytest.mark.parametrize("env_id", IDS)
def test_classical_law_flown_in_basilisk_equals_the_env(env_id, law):
    policy = LAWS[law].from_env(gym.make(env_id))
    seed = 11 + IDS.index(env_id)
    flown = fly(policy, env_id, seed, N_STEPS)
    ref = env_rollout(policy, env_id, seed, N_STEPS)
    assert flown.actions.shape == (N_STEPS, ref.actions.shape[1]) and flown.rewards.shape == (N_STEPS,)
    _assert_equal_episode(flown, ref)
    if "Wheels" in env_id:
        assert np.abs(ref.wheel_speeds[-1] - ref.wheel_speeds[0]).max() > 1.0  # the wheels worked [rad/s]


MIRRORED = [
    (
        "AttitudeGym/OrbitAxisSpin-v0",
        {
            "inertia_randomization": 0.1,
            "max_torque_randomization": 0.2,
            "disturbance_torque": (1e-4, 0.0, -2e-4),
            "disturbance_torque_randomization": 1e-3,
            "orbit_frame": "velocity",
            "o_spin": 1,
            "b_spin": 0,
        },
    ),
    (
        "AttitudeGym/OrbitAxisSpinWheels-v0",
        {
            "inertia_randomization": 0.1,
            "disturbance_torque_randomization": 1e-3,
            "actuator_misalignment_deg": 2.0,
            "max_initial_wheel_speed": 200.0,
        },
    ),
    (
        "AttitudeGym/OpNavPointWheels-v0",
        {"sigma_CB": (0.1, -0.2, 0.05), "camera_axis_C": (0.0, 1.0, 0.0), "heading_noise_deg": 0.1, "observe_action": True},
    ),
    ("AttitudeGym/OpNavPoint-v0", {"observation_scaling": "sqrt", "observe_error_integral": True, "action_rate_weight": 0.5}),
    ("AttitudeGym/OrbitAxisSpin-v0", {"control_delay": 2, "actuator_misalignment_deg": 1.0, "disturbance_torque_std": 1e-3}),
    ("AttitudeGym/OpNavPointWheels-v0", {"disturbance_torque_std": 1e-3}),
    ("AttitudeGym/OpNavPoint-v0", {"control_delay": 3, "attitude_noise_deg": 0.01, "gyro_noise_std": 1e-4, "gyro_bias_std": 1e-4}),
    ("AttitudeGym/OrbitAxisSpinWheels-v0", {"attitude_noise_deg": 0.01, "gyro_bias_std": 1e-4, "control_delay": 1}),
    ("AttitudeGym/OpNavPointWheels-v0", {"dt": 0.2, "control_period": 2.0}),  # other task periods
    ("AttitudeGym/OrbitAxisSpin-v0", {"dt": 0.1, "control_period": 0.3}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), MIRRORED, ids=[f"{i}-{'-'.join(k)[:40]}" for i, k in MIRRORED])
def test_mirrored_options_flown_in_basilisk_equal_the_env(env_id, kwargs):
    policy = MRPFeedback.from_env(gym.make(env_id, **kwargs))
    flown = fly(policy, env_id, 7, N_STEPS, **kwargs)
    _assert_equal_episode(flown, env_rollout(policy, env_id, 7, N_STEPS, **kwargs))


@pytest.mark.parametrize("env_id", IDS[2:4])
def test_a_wheel_failure_flown_in_basilisk_equals_the_env(env_id):
    kwargs = {"wheel_failure_probability": 1.0, "wheel_failure_window": 20.0}  # a failure in the first 20 s
    policy = MRPFeedback.from_env(gym.make(env_id, **kwargs))
    scenario = build_scenario(policy, env_id, 5, **kwargs)
    assert scenario.state.failed_wheel >= 0 and 0.0 < scenario.state.failure_time < 20.0
    ref = env_rollout(policy, env_id, 5, N_STEPS, **kwargs)
    _assert_equal_episode(scenario.run(N_STEPS), ref)
    intact = env_rollout(policy, env_id, 5, N_STEPS)  # the same episode without the failure
    assert np.abs(intact.omega_BN_B - ref.omega_BN_B).max() > 1e-4  # the failure acted


SEARCH = [  # (id, kwargs, seed): the planet leaves or enters the field of view within the episode
    ("AttitudeGym/OpNavPoint-v0", {"fov_deg": 150.0, "attitude_noise_deg": 0.01}, 6),
    ("AttitudeGym/OpNavPointWheels-v0", {"fov_deg": 150.0, "search_pattern": "spiral", "gyro_bias_std": 1e-4}, 5),
    ("AttitudeGym/OpNavSearch-v0", {"fov_deg": 150.0}, 6),
]


@pytest.mark.parametrize(("env_id", "kwargs", "seed"), SEARCH, ids=[f"{i}-{'-'.join(k)}" for i, k, _ in SEARCH])
def test_a_field_of_view_and_the_spiral_search_flown_in_basilisk_equal_the_env(env_id, kwargs, seed):
    """OpNavSearchSetup gives opNavPoint the env's time_out = 0 (search from the first period without a heading, take
    the first one back) and the spiral scan's rate; SearchAccelerationPatch its acceleration; the observation its phase."""
    policy = MRPFeedback.from_env(gym.make(env_id, **kwargs))
    ref = env_rollout(policy, env_id, seed, N_STEPS, **kwargs)
    assert ref.reference_valid.any() and not ref.reference_valid.all()  # the heading is lost or found: both paths run
    _assert_equal_episode(fly(policy, env_id, seed, N_STEPS, **kwargs), ref)


@pytest.mark.slow
def test_the_committed_search_policy_finds_the_planet_in_basilisk_as_in_the_env():
    """The learned spiral search (OpNavSearch-v0, a 40 deg field of view) on a held-out seed: it scans for 103 s, then
    points; 250 periods flown in Basilisk equal the env's."""
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.report import agent_policy

    src = PRETRAINED / "residual_ppo_OpNavSearch-v0"
    cfg = read_config(src)
    _, policy = agent_policy(src, cfg, src / "model.zip", cfg.seeds)
    seed, kwargs = cfg.seeds.held_out[0], cfg.env_kwargs or {}
    ref = env_rollout(policy, cfg.env_id, seed, 250, **kwargs)
    assert not ref.reference_valid[:100].any() and ref.reference_valid[-100:].all()
    _assert_equal_episode(fly(policy, cfg.env_id, seed, 250, **kwargs), ref)


def test_a_plain_callable_flies_too():
    env_id = "AttitudeGym/OrbitAxisSpin-v0"

    def policy(obs):
        return -2.0 * obs[0:3] - 4.0 * obs[3:6]  # a crude PD on the scaled guidance entries

    flown = fly(policy, env_id, 2, N_STEPS)
    _assert_equal_episode(flown, env_rollout(policy, env_id, 2, N_STEPS))


#: every committed policy folder (OpNavSearch's within 40 periods only scans: its find is the test above)
FOLDERS = sorted(p.name for p in PRETRAINED.iterdir() if (p / "model.zip").is_file())


@pytest.mark.slow
@pytest.mark.parametrize("name", FOLDERS)
def test_committed_learned_policy_flown_in_basilisk_equals_the_env(name):
    """The nominal, robust (sensor noise, bias, misalignment, failures, randomised inertia) and delay-trained policies."""
    from attitude_gym.agents.runs.config import read_config
    from attitude_gym.agents.runs.report import agent_policy

    src = PRETRAINED / name
    cfg = read_config(src)
    model, policy = agent_policy(src, cfg, src / "model.zip", cfg.seeds)
    env_id, kwargs, seed = cfg.env_id, cfg.env_kwargs or {}, cfg.seeds.held_out[0]
    flown = fly(policy, env_id, seed, N_STEPS, **kwargs)
    _assert_equal_episode(flown, env_rollout(policy, env_id, seed, N_STEPS, **kwargs))
    if name == "residual_ppo_OrbitAxisSpin-v0":  # the bare SB3 model (on raw observations): the same path through predict
        flown = fly(model, env_id, seed, 10, **kwargs)
        diff = flown.max_differences(env_rollout(model, env_id, seed, 10, **kwargs))
        assert diff["sigma_BN"] <= TOL and diff["omega_BN_B"] <= TOL and diff["actions"] <= TOL, diff


def test_every_pointing_id_has_a_committed_policy_to_fly():
    assert {f"residual_ppo_{i.split('/')[1]}" for i in IDS} <= set(FOLDERS)
    assert len(FOLDERS) == 14  # nominal, robust and robust with a 1 s delay on the four pointing ids; the search; the random delay


REFUSED = [
    ("AttitudeGym/OpNavPoint-v0", {"time_out": 5.0}, "time_out"),
    ("AttitudeGym/OrbitAxisSpin-v0", {"gravity_gradient": True}, "gravity_gradient"),
    ("AttitudeGym/OpNavPoint-v0", {"opnav_axis_spin_rate": 0.01}, "opnav_axis_spin_rate"),
]


@pytest.mark.parametrize(("env_id", "kwargs", "option"), REFUSED, ids=[r[2] for r in REFUSED])
def test_options_not_mirrored_are_refused_by_name(env_id, kwargs, option):
    with pytest.raises(ValueError, match=f"{option}.*not mirrored in Basilisk"):
        build_scenario(lambda obs: np.zeros(3), env_id, 0, **kwargs)


def test_unregistered_id_and_bad_actions_are_clear_errors():
    with pytest.raises(ValueError, match="not registered"):
        fly(lambda obs: np.zeros(3), "AttitudeGym/Nope-v0", 0, 3)
    with pytest.raises(ValueError, match=r"action of shape \(2,\)"):
        fly(lambda obs: np.zeros(2), "AttitudeGym/OrbitAxisSpin-v0", 0, 3)
    with pytest.raises(ValueError, match="n_steps"):
        build_scenario(lambda obs: np.zeros(3), "AttitudeGym/OrbitAxisSpin-v0", 0).run(0)


def test_wheel_messages_timing():
    """rwSpeedOutMsg read by the flight software at t_k holds the speeds at t_k (the hub writes it after integrating);
    the per-wheel rwOutMsgs are written by the effector before the hub integrates, so they hold those of t_k - dt."""
    env_id = IDS[2]
    scenario = build_scenario(MRPFeedback.from_env(gym.make(env_id)), env_id, 4)
    scenario.run(2)
    period, dt, sim = scenario.period_ns, scenario.dt_ns, scenario.sim
    sim.ConfigureStopTime(3 * period - dt)
    sim.ExecuteSimulation()
    before = np.ravel(scenario.wheel_state.getState()).copy()
    sim.ConfigureStopTime(3 * period)
    sim.ExecuteSimulation()
    now = np.ravel(scenario.wheel_state.getState()).copy()
    n = len(now)
    speed_msg = np.array(scenario.rw.rwSpeedOutMsg.read().wheelSpeeds[:n])
    out_msgs = np.array([scenario.rw.rwOutMsgs[i].read().Omega for i in range(n)])
    assert np.abs(now - before).max() > 1e-3  # the wheels turned within the tick
    np.testing.assert_array_equal(speed_msg, now)
    np.testing.assert_array_equal(out_msgs, before)
    np.testing.assert_array_equal(scenario.policy.log.wheel_speeds[-1], now)  # what the policy module read at t_3
