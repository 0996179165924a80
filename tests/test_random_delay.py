"""``control_delay_max``: a control delay drawn per episode, uniform in {control_delay, ..., control_delay_max} (envs.uncertainty)."""

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym import envs
from attitude_gym.envs.validation import check_determinism, check_vector_matches_single

SPIN = envs.ENV_IDS[0]
SPIN_WHEELS = envs.WHEEL_ENV_IDS[0]


def _vec(env_id, n, **kwargs):
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def test_each_episode_draws_its_delay_and_the_torque_is_the_action_that_many_steps_late():
    n = 600
    env = _vec(SPIN, n, control_delay=0, control_delay_max=2)
    env.reset(seed=list(range(n)))
    d = env.unwrapped.core.episode_uncertainty["control_delay"]
    counts = np.bincount(d, minlength=3)
    assert counts.sum() == n and counts.size == 3
    np.testing.assert_allclose(counts / n, 1 / 3, atol=4 * np.sqrt(2 / 9 / n))  # uniform on {0, 1, 2}, 4 s.e.
    actions = np.random.default_rng(3).uniform(-1.5, 1.5, (8, n, 3)).astype(np.float32)
    for t in range(8):
        torque = env.step(actions[t])[4]["torque_B"]
        late = np.clip(actions[np.maximum(t - d, 0), np.arange(n)].astype(np.float64), -1, 1) * 0.05
        np.testing.assert_array_equal(torque, np.where((t >= d)[:, None], late, 0.0))
    env.close()


def test_the_delay_is_redrawn_at_every_reset_and_is_a_function_of_the_seed():
    env = gym.make(SPIN, control_delay=1, control_delay_max=3)
    draws = []
    for seed in range(40):
        env.reset(seed=seed)
        draws.append(int(env.unwrapped.core.episode_uncertainty["control_delay"][0]))
    assert set(draws) == {1, 2, 3}
    env.reset(seed=7)
    assert env.unwrapped.core.episode_uncertainty["control_delay"][0] == draws[7]
    env.close()


def test_a_random_delay_on_wheels_delays_the_motor_torques():
    env = _vec(SPIN_WHEELS, 40, control_delay=0, control_delay_max=2)
    env.reset(seed=list(range(100, 140)))
    d = env.unwrapped.core.episode_uncertainty["control_delay"]
    assert set(d.tolist()) == {0, 1, 2}
    actions = np.random.default_rng(4).uniform(-1, 1, (6, 40, 4)).astype(np.float32)
    for t in range(6):
        info = env.step(actions[t])[4]
        expected = np.where(
            (t >= d)[:, None], actions[np.maximum(t - d, 0), np.arange(40)].astype(np.float64) * 0.01, 0.0
        )  # far from the speed limit
        np.testing.assert_allclose(info["wheel_torques"], expected, rtol=1e-12, atol=1e-18)
    env.close()


def test_vector_equals_single_and_runs_repeat_with_a_random_delay():
    kwargs = {"control_delay": 0, "control_delay_max": 2, "observe_action": True}
    check_vector_matches_single(SPIN, num_envs=3, n_steps=20, seed=5, **kwargs)
    check_determinism(SPIN, n_steps=20, seed=5, **kwargs)


def test_a_max_equal_to_the_delay_is_the_fixed_delay_bit_for_bit():
    a, b = _vec(SPIN, 4, control_delay=2), _vec(SPIN, 4, control_delay=2, control_delay_max=2)
    oa, ob = a.reset(seed=[1, 2, 3, 4])[0], b.reset(seed=[1, 2, 3, 4])[0]
    rng = np.random.default_rng(5)
    for _ in range(10):
        np.testing.assert_array_equal(oa, ob)
        act = rng.uniform(-1, 1, (4, 3)).astype(np.float32)
        oa, ob = a.step(act)[0], b.step(act)[0]
    np.testing.assert_array_equal(b.unwrapped.core.episode_uncertainty["control_delay"], 2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"control_delay_max": 4}, r"control_delay_max must be in \[0, 3\] control periods"),
        ({"control_delay_max": 1.0}, "control_delay_max must be a whole number"),
        ({"control_delay": 2, "control_delay_max": 1}, r"control_delay_max must be at least control_delay \(2\)"),
    ],
)
def test_bad_random_delays_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(SPIN, **kwargs)
