"""The one step loop: an actuator's dynamics, then the task's guidance and finish, block by block.

A task module (``attitude_gym.envs.orbit_axis_spin_env``) supplies three per-spacecraft kernels:

* ``guidance(x, y, keys, cfg, ix, n, step, dt)``: the guidance chain of spacecraft ``n`` at step ``step``
  (0 at reset), the reference advanced by ``dt`` [s] (0 at reset); it stores the message (``step._set_guidance``);
* ``finish(y, n, cfg, ix, obs)``: ``step._finish`` and the task's own observation entries;
* ``start_episode(x, y, cfg, ix, n)``: the task's state at reset (after the navigated state is known).

An actuator (``attitude_gym.envs.actuators``) supplies ``advance_block(x, p, y, keys, steps, cfg, ix, actions,
start, stop)``, the dynamics of spacecraft ``start .. stop - 1`` over one control period, returning how many left
the RK4's accurate range. ``TaskKernels`` compiles the loops below once per task and actuator, with those kernels
bound in (``_specialize``): a copy of the loop's code whose globals name them, cached by numba under its own
name, so the loop is written once and a step stays one call of one fused kernel.
"""

from __future__ import annotations

import functools
import types
from collections.abc import Callable
from typing import Any

import numba
from numba.experimental import structref

from attitude_gym.envs.layout import C_PERIOD
from attitude_gym.envs.step import BLOCK, _actions_finite, _navigate, _reset_common
from attitude_gym.guidance.compiler import jit, jit_parallel

__all__ = ["STEP_ARRAYS", "StepArrays", "TaskKernels", "bind_arrays"]

# Bound per specialisation (``_specialize``): the task's and the actuator's kernels. Never called as these names.
advance: Any = None
guidance: Any = None
finish: Any = None
start_episode: Any = None
step_block: Any = None
bound_kernel: Any = None


def _step_block(x, p, y, keys, steps, cfg, ix, actions, obs, start, stop):
    """Spacecraft ``start`` to ``stop - 1``, one phase at a time (smaller compiled loops run faster); how many left the RK4's range."""
    out = advance(x, p, y, keys, steps, cfg, ix, actions, start, stop)
    for n in range(start, stop):
        steps[n] += 1
        _navigate(x, p, y, keys, steps[n], cfg, ix, n)
        guidance(x, y, keys, cfg, ix, n, steps[n], cfg[C_PERIOD])
    for n in range(start, stop):
        finish(y, n, cfg, ix, obs)
    return out


def _step_serial(x, p, y, keys, steps, cfg, ix, actions, obs):
    """One env step of every spacecraft; how many left the accurate range, or -1 (and nothing done) if an action is not finite."""
    if not _actions_finite(actions):
        return -1
    out = 0
    for start in range(0, x.shape[0], BLOCK):
        out += step_block(x, p, y, keys, steps, cfg, ix, actions, obs, start, min(start + BLOCK, x.shape[0]))
    return out


def _step_parallel(x, p, y, keys, steps, cfg, ix, actions, obs):
    """The serial step on all cores, a block of spacecraft at a time."""
    if not _actions_finite(actions):
        return -1
    n_blocks = (x.shape[0] + BLOCK - 1) // BLOCK
    out = 0
    for b in numba.prange(n_blocks):
        out += step_block(x, p, y, keys, steps, cfg, ix, actions, obs, b * BLOCK, min((b + 1) * BLOCK, x.shape[0]))
    return out


def _reset(mask, x, p, y, keys, steps, cfg, ix, obs):
    """Start the task's episode and evaluate the guidance of the masked spacecraft."""
    for n in range(x.shape[0]):
        if mask[n]:
            _reset_common(x, y, steps, n)
            _navigate(x, p, y, keys, 0, cfg, ix, n)
            start_episode(x, y, cfg, ix, n)
            guidance(x, y, keys, cfg, ix, n, 0, 0.0)
            finish(y, n, cfg, ix, obs)


@structref.register
class _StepArraysType(numba.types.StructRef):
    """numba's type of ``StepArrays``: its fields typed as the arrays given (dtype, dimensions, layout, read-only)."""

    def preprocess_fields(self, fields: Any) -> tuple[tuple[str, Any], ...]:
        return tuple((name, numba.types.unliteral(t)) for name, t in fields)


class StepArrays(structref.StructRefProxy):
    """The seven arrays a step kernel takes first (``x, p, y, keys, steps, cfg, ix``), held as one object.

    numba unboxes it as one argument, where it unboxes each array (some 60 ns each) of a call that passes them.
    It references the arrays themselves: a kernel writes into them, not into copies.
    """


STEP_ARRAYS = ("x", "p", "y", "keys", "steps", "cfg", "ix")
structref.define_proxy(StepArrays, _StepArraysType, list(STEP_ARRAYS))


@jit
def _pack(x, p, y, keys, steps, cfg, ix):
    return StepArrays(x, p, y, keys, steps, cfg, ix)


def _step_bound(arrays, actions, obs):
    """``bound_kernel`` (a step kernel) of the arrays held in ``arrays`` (``StepArrays``)."""
    return bound_kernel(arrays.x, arrays.p, arrays.y, arrays.keys, arrays.steps, arrays.cfg, arrays.ix, actions, obs)


_BOUND: dict[Any, Any] = {}  # step kernel -> its ``_step_bound`` specialisation


def bind_arrays(kernel: Any, arrays: tuple[Any, ...], examples: tuple[Any, ...]) -> Callable[[Any, Any], int]:
    """The step kernel ``kernel`` with its seven first ``arrays`` bound: a callable of ``(actions, obs)``.

    A call through numba's dispatcher types each of the nine arguments, then unboxes each: some 1 us of a single env
    step. The returned callable calls the compiled code of a wrapper (``_step_bound``) for exactly these types, with
    the arrays held in one ``StepArrays``: no dispatch, one object to unbox. ``actions`` and ``obs`` must have the
    types (dtype, dimensions, C-contiguous and aligned) of ``examples``; the wrapper is loaded from numba's cache, or
    compiled, as a first call would.
    """
    wrapper = _BOUND.get(kernel)
    if wrapper is None:
        name = kernel.py_func.__name__.replace("_step_", "_step_bound_", 1)  # e.g. _step_bound_serial__opnav_point__torque
        wrapper = _BOUND[kernel] = _specialize(_step_bound, name, jit, bound_kernel=kernel)
    packed = _pack(*arrays)
    signature = (numba.typeof(packed), *(numba.typeof(a) for a in examples))
    return functools.partial(wrapper.compile(signature), packed)


def _specialize(template: Callable[..., Any], name: str, decorator: Any, **kernels: Any) -> Any:
    """``template`` compiled with ``kernels`` as its globals, under the (cache) name ``name``."""
    fn = types.FunctionType(template.__code__, {**template.__globals__, **kernels}, name, template.__defaults__)
    fn.__qualname__, fn.__doc__ = name, template.__doc__
    return decorator(fn)


class TaskKernels:
    """A task's compiled reset and, per actuator (compiled on first use), its serial and parallel step.

    Args:
        task: the task's name, part of the kernels' cache names.
        guidance, finish, start_episode: the task's per-spacecraft kernels (see the module docstring).
    """

    def __init__(self, task: str, *, guidance: Any, finish: Any, start_episode: Any) -> None:
        self.task, self._kernels = task, {"guidance": guidance, "finish": finish}
        self.reset = _specialize(_reset, f"_reset__{task}", jit, start_episode=start_episode, **self._kernels)
        self._steps: dict[str, tuple[Any, Any]] = {}

    def step(self, actuator: str, advance_block: Any) -> tuple[Any, Any]:
        """``(serial, parallel)`` step kernels of this task on the actuator named ``actuator``."""
        if actuator not in self._steps:
            tag = f"{self.task}__{actuator}"
            block = _specialize(_step_block, f"_step_block__{tag}", jit, advance=advance_block, **self._kernels)
            serial = _specialize(_step_serial, f"_step_serial__{tag}", jit, step_block=block)
            parallel = _specialize(_step_parallel, f"_step_parallel__{tag}", jit_parallel, step_block=block)
            self._steps[actuator] = (serial, parallel)
        return self._steps[actuator]
