"""``frame_stack``: the evaluation's stacking (agents.runs.frame_stack) is the training's VecFrameStack, across autoresets."""

from __future__ import annotations

import numpy as np
import pytest

from attitude_gym.agents.runs.frame_stack import FrameStackPolicy, check_frame_stack
from attitude_gym.agents.runs.hyperparams import check_hyperparams
from attitude_gym.agents.runs.sb3_backend import make_training_env

ORBIT = "AttitudeGym/OrbitAxisSpin-v0"


class Recorder:
    """A stand-in policy: records what it is given, returns fixed actions."""

    def __init__(self, actions: np.ndarray) -> None:
        self.actions, self.seen = actions, []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.array(observation))
        return self.actions[len(self.seen) - 1], state


def test_the_evaluation_stack_is_the_training_stack_across_an_autoreset() -> None:
    n, steps = 2, 310  # past the 300-step limit: an autoreset mid-run
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, n, 3)).astype(np.float32)
    stacked = make_training_env(ORBIT, n, seed=3, env_kwargs={"observe_action": True}, frame_stack=3)
    plain = make_training_env(ORBIT, n, seed=3, env_kwargs={"observe_action": True})
    recorder = Recorder(actions)
    policy = FrameStackPolicy(recorder, 3)
    obs_s, obs_p = stacked.reset(), plain.reset()
    state, starts, resets = None, np.ones(n, dtype=bool), 0
    for t in range(steps):
        action, state = policy.predict(obs_p, state=state, episode_start=starts)
        np.testing.assert_array_equal(recorder.seen[-1], obs_s)
        np.testing.assert_array_equal(action, actions[t])
        obs_s, _, done_s, _ = stacked.step(action)
        obs_p, _, starts, _ = plain.step(action)
        np.testing.assert_array_equal(done_s, starts)
        resets += int(starts.any())
    assert resets == 1
    assert obs_s.shape == (n, 3 * obs_p.shape[1])
    stacked.close()
    plain.close()


def test_a_single_observation_gets_a_single_action_and_the_callers_state_is_not_changed() -> None:
    recorder = Recorder(np.zeros((3, 3)))
    policy = FrameStackPolicy(recorder, 2)
    _, state = policy.predict(np.ones(4), episode_start=np.array([True]))
    np.testing.assert_array_equal(recorder.seen[-1], [0, 0, 0, 0, 1, 1, 1, 1])
    before = state[0].copy()
    policy.predict(np.full(4, 2.0), state=state, episode_start=np.array([False]))
    np.testing.assert_array_equal(recorder.seen[-1], [1, 1, 1, 1, 2, 2, 2, 2])
    np.testing.assert_array_equal(state[0], before)


@pytest.mark.parametrize("value", [0, 65, 2.0, True, "3"])
def test_bad_frame_stacks_are_named(value) -> None:
    with pytest.raises(ValueError, match="frame_stack must be an integer from 1 to 64"):
        check_hyperparams("ppo", {"frame_stack": value})


def test_a_stack_of_one_is_no_stack() -> None:
    assert check_frame_stack(1) is None and check_frame_stack(None) is None and check_frame_stack(3) == 3
