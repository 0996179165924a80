"""Memory by stacking: the policy sees its last ``n_stack`` observations side by side (rl-baselines3-zoo's ``frame_stack``).

Training stacks with SB3's ``VecFrameStack`` on top of the observation normalisation (the zoo's order), so each
entry is a normalised observation, the newest last, and an episode starts from zeros with its first observation
last. :class:`FrameStackPolicy` is the same stacking at evaluation, for a policy that acts on the normalised
observations (``agents.evaluation.NormalizedPolicy`` wraps it): the stack is the policy state (SB3's recurrent
convention, restarted where ``episode_start`` is True), so every evaluation path that carries a state carries it.

With ``observe_action=True`` (the previous action at the end of each observation) a stack of ``n`` holds the last
``n`` actions sent: the commands still in flight under a control delay of up to ``n`` periods, and enough of the
recent response to tell the delay apart when it is drawn per episode (``control_delay_max``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_FRAME_STACK", "FrameStackPolicy", "check_frame_stack"]

#: the largest stack accepted (a 300-step episode; far above what a delay of 3 periods needs)
MAX_FRAME_STACK = 64


def check_frame_stack(value: Any) -> int | None:
    """``value`` as a stack length (None or 1: no stacking -> None); ValueError naming ``frame_stack`` otherwise."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_FRAME_STACK:
        raise ValueError(f"frame_stack must be an integer from 1 to {MAX_FRAME_STACK} (observations stacked), got {str(value)[:40]!r}.")
    return None if value == 1 else value


class FrameStackPolicy:
    """``policy`` acting on the last ``n_stack`` observations, concatenated oldest first (``VecFrameStack``'s layout).

    Args:
        policy: anything with SB3's ``predict`` that was trained on the stacked observations (the SB3 model).
        n_stack: the stack length, >= 2.
    """

    def __init__(self, policy: Any, n_stack: int) -> None:
        self.policy, self.n_stack = policy, int(n_stack)

    def predict(
        self, observation: NDArray[Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[Any], Any]:
        """The action of the stack ending with ``observation`` ((obs_dim,) or (N, obs_dim)); the state is ``(stack, inner state)``."""
        obs = np.asarray(observation)
        rows = np.atleast_2d(obs)
        stack, inner = state if state is not None else (None, None)
        width = rows.shape[1]
        if stack is None or stack.shape != (rows.shape[0], width * self.n_stack):
            stack = np.zeros((rows.shape[0], width * self.n_stack), dtype=rows.dtype)
        else:
            stack = np.roll(stack, -width, axis=1)  # a copy: the caller's state is never changed
        if episode_start is not None:
            stack[np.atleast_1d(np.asarray(episode_start, dtype=bool))] = 0.0
        stack[:, -width:] = rows
        action, inner = self.policy.predict(
            stack if obs.ndim > 1 else stack[0], state=inner, episode_start=episode_start, deterministic=deterministic
        )
        return action, (stack, inner)
