"""Counter-based random numbers: one independent stream per spacecraft, drawn for a whole batch at once.

A batch of N spacecraft needs per-step noise (sensor noise, random disturbance
torques) in which spacecraft i gets exactly the numbers it would get alone, so
that a native vector env reproduces N single envs bit for bit. One
``numpy.random.Generator`` per spacecraft would need a Python loop over N every
step; instead each spacecraft holds a 64-bit key, drawn from its own seeded
generator at reset, and the noise of step k is a pure function of
``(key, k, stream)``: the SplitMix64 finaliser (Steele, Lea and Flood, 2014)
hashes the counter into uniform 53-bit floats, and the Box-Muller transform turns
pairs of them into standard normal numbers. The generators passed in remain the
only source of entropy.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from attitude_gym.guidance.compiler import jit, jit_inline

__all__ = ["new_keys", "standard_normal", "uniform"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
# All integer constants are uint64: numba turns uint64-with-int64 arithmetic into float64.
_S11, _S27, _S30, _S31 = np.uint64(11), np.uint64(27), np.uint64(30), np.uint64(31)
_STREAMS = np.uint64(1024)

# The streams, one owner: every use of the per-spacecraft numbers has its own id (never two uses per stream).
STREAM_HEADING = 0  #: per step: the OpNav camera's heading noise (attitude_gym.envs.opnav_point_env)
STREAM_DISTURBANCE = 1  #: per step: the random disturbance torque (attitude_gym.envs.step)
STREAM_ATTITUDE, STREAM_GYRO = 2, 3  #: per step: star-tracker and gyro noise (attitude_gym.envs.uncertainty)
# per episode, counter 0 (attitude_gym.envs.uncertainty): disturbance direction and radius, gyro bias, misalignment, failure
STREAM_EPISODE_DISTURBANCE, STREAM_EPISODE_BIAS, STREAM_EPISODE_MISALIGN, STREAM_EPISODE_FAILURE, STREAM_EPISODE_RADIUS = 16, 17, 18, 19, 20
STREAM_EPISODE_DELAY = 21  #: per episode, counter 0: the control delay of control_delay_max (attitude_gym.envs.uncertainty)


@jit
def _splitmix64(x):
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@jit
def _uniform(base, j):
    """Uniform number in (0, 1) number ``j`` of a draw."""
    bits = _splitmix64(base + np.uint64(j) * _GOLDEN)
    return (float(bits >> _S11) + 0.5) * (1.0 / 2.0**53)


@jit
def _draw_base(key, counter, stream):
    return _splitmix64(key ^ _splitmix64(np.uint64(counter) * _STREAMS + np.uint64(stream)))


@jit
def _box_muller(base, k, p):
    """Pair ``k`` of a draw of ``2 p`` uniforms: ``sqrt(-2 ln u_k) (cos, sin)(2 pi u_{p+k})``."""
    radius = math.sqrt(-2.0 * math.log(_uniform(base, k)))
    angle = 2.0 * math.pi * _uniform(base, p + k)
    return radius * math.cos(angle), radius * math.sin(angle)


@jit
def _normal(key, counter, stream, j, dim):
    """Standard normal number ``j`` of ``dim``, a pure function of ``(key, counter, stream)``.

    Box-Muller on uniform pairs ``(u_k, u_{p + k})``, ``p = ceil(dim / 2)``: number ``k < p``
    is the cosine of pair ``k``, number ``p + k`` its sine.
    """
    p = (dim + 1) // 2
    c, s = _box_muller(_draw_base(key, counter, stream), j if j < p else j - p, p)
    return c if j < p else s


@jit_inline
def _normal3(key, counter, stream):
    """The three standard normal numbers of ``_normal(..., j, 3)``, j = 0, 1, 2, from two pairs."""
    base = _draw_base(key, counter, stream)
    c0, s0 = _box_muller(base, 0, 2)
    c1, _ = _box_muller(base, 1, 2)
    return (c0, c1, s0)


@jit
def _batch_normal(keys, counters, stream, out):
    for n in range(out.shape[0]):
        for j in range(out.shape[1]):
            out[n, j] = _normal(keys[n], counters[n], stream, j, out.shape[1])


@jit
def _batch_uniform(keys, counters, stream, out):
    for n in range(out.shape[0]):
        base = _draw_base(keys[n], counters[n], stream)
        for j in range(out.shape[1]):
            out[n, j] = _uniform(base, j)


def new_keys(rng: np.random.Generator, size: int | None = None) -> NDArray[np.uint64]:
    """Draw stream keys from a seeded generator (one per spacecraft)."""
    return rng.integers(0, 2**63, size=size, dtype=np.uint64, endpoint=False)


def standard_normal(keys: NDArray[np.uint64], counters: NDArray[np.int64], stream: int, dim: int) -> NDArray[np.float64]:
    """Standard normal numbers of shape ``(N, dim)``, a pure function of ``(key, counter, stream)``.

    Args:
        keys: stream keys, shape ``(N,)``, from :func:`new_keys`.
        counters: per-spacecraft counters (e.g. the step index), shape ``(N,)``, >= 0.
        stream: which use this is (0, 1, ...): distinct uses never share numbers.
        dim: how many numbers per spacecraft.
    """
    out = np.empty((len(keys), dim))
    _batch_normal(np.ascontiguousarray(keys, dtype=np.uint64), np.ascontiguousarray(counters, dtype=np.int64), stream, out)
    return out


def uniform(keys: NDArray[np.uint64], counters: NDArray[np.int64], stream: int, dim: int) -> NDArray[np.float64]:
    """Uniform numbers in (0, 1) of shape ``(N, dim)``, a pure function of ``(key, counter, stream)`` (as :func:`standard_normal`)."""
    out = np.empty((len(keys), dim))
    _batch_uniform(np.ascontiguousarray(keys, dtype=np.uint64), np.ascontiguousarray(counters, dtype=np.int64), stream, out)
    return out
