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

import numpy as np
from numpy.typing import NDArray

__all__ = ["new_keys", "standard_normal"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def _splitmix64(x: NDArray[np.uint64]) -> NDArray[np.uint64]:
    z = x + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def new_keys(rng: np.random.Generator, size: int | None = None) -> NDArray[np.uint64]:
    """Draw stream keys from a seeded generator (one per spacecraft)."""
    return rng.integers(0, 2**63, size=size, dtype=np.uint64, endpoint=False)  # type: ignore[return-value]


def standard_normal(keys: NDArray[np.uint64], counters: NDArray[np.int64], stream: int, dim: int) -> NDArray[np.float64]:
    """Standard normal numbers of shape ``(N, dim)``, a pure function of ``(key, counter, stream)``.

    Args:
        keys: stream keys, shape ``(N,)``, from :func:`new_keys`.
        counters: per-spacecraft counters (e.g. the step index), shape ``(N,)``, >= 0.
        stream: which use this is (0, 1, ...): distinct uses never share numbers.
        dim: how many numbers per spacecraft.
    """
    n_pairs = (dim + 1) // 2
    with np.errstate(over="ignore"):
        base = _splitmix64(keys ^ _splitmix64(counters.astype(np.uint64) * np.uint64(1024) + np.uint64(stream)))
        j = np.arange(2 * n_pairs, dtype=np.uint64)
        bits = _splitmix64(base[:, None] + j[None, :] * _GOLDEN)
    u = ((bits >> np.uint64(11)).astype(np.float64) + 0.5) * (1.0 / 2**53)  # in (0, 1)
    u1, u2 = u[:, :n_pairs], u[:, n_pairs:]
    radius = np.sqrt(-2.0 * np.log(u1))
    z = np.concatenate([radius * np.cos(2.0 * np.pi * u2), radius * np.sin(2.0 * np.pi * u2)], axis=1)
    return z[:, :dim]
