"""The physics floor of a vector-env step: a bare, allocation-free RK4 of N rigid bodies on all cores.

One "env step" here is what the env's dynamics phase must do at the least: 10 RK4 steps of 0.1 s of Euler's
equations and the MRP kinematics under a held torque, for every body -- with the same per-spacecraft kernels
and SIMD lanes of ``envs.dynamics`` (``_rk4_lanes``), but no guidance, orbit, observation, reward, noise,
range bookkeeping beyond the kernel's own flag, or Gymnasium API, and with the lane scratch allocated once.
``bench/run.py`` quotes the vector envs as a fraction of it: what the rest of a step costs.
"""

from __future__ import annotations

import statistics
import time

import numba
import numpy as np

from envs.core import DEFAULT_INERTIA
from envs.dynamics import L_ACCEL, L_GYRO, L_IN_RANGE, L_OMEGA, L_SIGMA, LANE_ROWS, LANES, _gyroscopic_coefficients, _rk4_lanes
from guidance._jit import jit_parallel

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


def physics_floor(n: int, repeats: int = 3, steps: int = 300) -> float:
    """Body-steps/s of ``_floor_step`` at ``n`` bodies (median over ``repeats`` windows of ``steps`` steps)."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-0.5, 0.5, (n, 3)), rng.uniform(-0.02, 0.02, (n, 3))], axis=1)
    J = DEFAULT_INERTIA
    J_inv = np.linalg.inv(J)
    G = np.array(_gyroscopic_coefficients(tuple(map(tuple, J)), tuple(map(tuple, J_inv))))
    accel = J_inv @ np.array([0.015, -0.015, 0.015])  # 0.3 of the default torque limit, as bench/run.py's actions
    scratch = np.zeros(((n + LANES - 1) // LANES, LANE_ROWS * LANES))  # padding lanes stay zero (finite)
    _floor_step(x, accel, G, scratch, SUBSTEPS, DT)  # compiled / loaded
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            _floor_step(x, accel, G, scratch, SUBSTEPS, DT)
        samples.append(n * steps / (time.perf_counter() - t0))
    return statistics.median(samples)
