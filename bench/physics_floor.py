"""The physics floor of a vector-env step: a bare, allocation-free RK4 of N rigid bodies on all cores.

One "env step" here is what the env's dynamics phase must do at the least: 10 RK4 steps of 0.1 s of Euler's
equations and the MRP kinematics under a held torque, for every body, with no guidance, orbit, observation,
reward, noise or Gymnasium API. Two versions (``bench/run.py`` quotes the vector envs as a fraction of both):

* ``"plain"``: one body at a time in a ``prange`` loop, the per-spacecraft formulas of ``envs.dynamics``
  (``_attitude_rhs``, ``_rk4_combine``, ``_mrp_shadow``) on tuples -- the straightforward numba RK4;
* ``"lanes"``: the envs' own SIMD-lane integrator (``_rk4_lanes``, 64 bodies per block), with the lane scratch
  allocated once -- the floor of the integrator the envs run, several times faster than the plain one.
"""

from __future__ import annotations

import statistics
import time

import numba
import numpy as np

from attitude_gym.envs.core import DEFAULT_INERTIA
from attitude_gym.envs.dynamics import (
    L_ACCEL,
    L_GYRO,
    L_IN_RANGE,
    L_OMEGA,
    L_SIGMA,
    LANE_ROWS,
    LANES,
    _attitude_rhs,
    _gyroscopic_coefficients,
    _rk4_combine,
    _rk4_lanes,
)
from attitude_gym.guidance.compiler import jit_parallel
from attitude_gym.guidance.kinematics import _add, _mrp_shadow, _scale

__all__ = ["physics_floor"]

SUBSTEPS, DT = 10, 0.1  # the envs' defaults: a 1 s control period of 0.1 s RK4 steps


@jit_parallel
def _floor_step(x, accel, G, scratch, n_steps, dt):
    """``n_steps`` RK4 steps of every body ``x[n] = (sigma, omega)`` (in place); ``scratch`` (blocks, rows * LANES)."""
    n = x.shape[0]
    n_blocks = (n + LANES - 1) // LANES
    for b in numba.prange(n_blocks):
        start = b * LANES
        m = min(LANES, n - start)
        w = scratch[b]
        for lane in range(m):
            k = start + lane
            for c in range(3):
                w[(L_SIGMA + c) * LANES + lane] = x[k, c]
                w[(L_OMEGA + c) * LANES + lane] = x[k, 3 + c]
                w[(L_ACCEL + c) * LANES + lane] = accel[c]
            for c in range(18):
                w[(L_GYRO + c) * LANES + lane] = G[c]
            w[L_IN_RANGE * LANES + lane] = 1.0
        _rk4_lanes(w, m, n_steps, dt, 0.0, None)
        for lane in range(m):
            k = start + lane
            for c in range(3):
                x[k, c] = w[(L_SIGMA + c) * LANES + lane]
                x[k, 3 + c] = w[(L_OMEGA + c) * LANES + lane]


@jit_parallel
def _floor_plain(x, accel, G, n_steps, dt):
    """``n_steps`` RK4 steps of every body ``x[n] = (sigma, omega)`` (in place), one body at a time."""
    h2, h6 = 0.5 * dt, dt / 6.0
    a = (accel[0], accel[1], accel[2])
    g = (G[0], G[1], G[2], G[3], G[4], G[5], G[6], G[7], G[8], G[9], G[10], G[11], G[12], G[13], G[14], G[15], G[16], G[17])
    for k in numba.prange(x.shape[0]):
        sigma, omega = (x[k, 0], x[k, 1], x[k, 2]), (x[k, 3], x[k, 4], x[k, 5])
        for _ in range(n_steps):
            s1, w1 = _attitude_rhs(sigma, omega, a, None, None, g, None, 0.0)
            s2, w2 = _attitude_rhs(_add(sigma, _scale(h2, s1)), _add(omega, _scale(h2, w1)), a, None, None, g, None, 0.0)
            s3, w3 = _attitude_rhs(_add(sigma, _scale(h2, s2)), _add(omega, _scale(h2, w2)), a, None, None, g, None, 0.0)
            s4, w4 = _attitude_rhs(_add(sigma, _scale(dt, s3)), _add(omega, _scale(dt, w3)), a, None, None, g, None, 0.0)
            sigma = _mrp_shadow(_rk4_combine(sigma, h6, s1, s2, s3, s4))
            omega = _rk4_combine(omega, h6, w1, w2, w3, w4)
        x[k, 0], x[k, 1], x[k, 2] = sigma
        x[k, 3], x[k, 4], x[k, 5] = omega


def physics_floor(n: int, repeats: int = 3, steps: int = 300, kind: str = "lanes") -> float:
    """Body-steps/s of the floor ``kind`` ("lanes" or "plain") at ``n`` bodies (median over ``repeats`` windows of ``steps``)."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-0.02, 0.02, (n, 3))], axis=1)
    J = DEFAULT_INERTIA
    J_inv = np.linalg.inv(J)
    G = np.array(_gyroscopic_coefficients(tuple(map(tuple, J)), tuple(map(tuple, J_inv))))
    accel = J_inv @ np.array([0.015, -0.015, 0.015])  # 0.3 of the default torque limit, as bench/run.py's actions
    scratch = np.zeros(((n + LANES - 1) // LANES, LANE_ROWS * LANES))  # padding lanes stay zero (finite)
    if kind not in ("lanes", "plain"):
        raise ValueError(f"kind must be 'lanes' or 'plain', got {kind!r}.")

    def step() -> None:
        if kind == "lanes":
            _floor_step(x, accel, G, scratch, SUBSTEPS, DT)
        else:
            _floor_plain(x, accel, G, SUBSTEPS, DT)

    step()  # compiled / loaded
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        samples.append(n * steps / (time.perf_counter() - t0))
    return statistics.median(samples)
