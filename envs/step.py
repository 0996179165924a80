"""The compiled env step: the layout of the spacecraft arrays and the step phases both tasks share.

``AttitudeCore`` (``envs.core``) keeps N spacecraft in three float64 arrays with the named
columns or rows below and one vector of constants; each task (``envs.orbit_axis_spin_env``,
``envs.opnav_point_env``) compiles its step from these phases and its own guidance phase:

1. ``_advance_block``: clip the actions, hold the torques over the control period, the attitude
   by RK4 (``envs.dynamics``, in SIMD lanes), the orbit by Kepler (``envs.orbit``), the time;
2. the task's guidance, which stores the guidance message with ``_set_guidance``;
3. ``_finish``: observation (``envs.observation``), reward and diagnostics.

A step runs them block by block (``BLOCK`` spacecraft), phase by phase; from
``PARALLEL_MIN_ENVS`` spacecraft on, blocks run on all cores. ``_initial_states`` turns the raw
random numbers of a reset into initial states. Kernels read and write spacecraft n of a 2-D
array by index, never through a row or column view: a view costs a reference count, an atomic
operation that threads contend for.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from attitude_gym.envs import noise
from attitude_gym.envs.dynamics import (
    L_OMEGA,
    L_SIGMA,
    LANES,
    W_APPLIED_SUM,
    W_CMD,
    W_OMEGA,
    _in_range,
    _lane3,
    _load_lane,
    _load_wheel,
    _load_wheel_lane,
    _new_lanes,
    _new_wheel_lanes,
    _rk4_lanes,
    _rk4_lanes_wheels,
    _wheel_value,
)
from attitude_gym.envs.observation import _encode_into
from attitude_gym.envs.orbit import _kepler_propagate, _orbit_from_uniforms
from attitude_gym.guidance._jit import jit, jit_parallel
from attitude_gym.guidance.kinematics import _compose_mrp, _dot, _mrp_principal_angle, _norm

__all__ = ["BLOCK", "PARALLEL_MIN_ENVS"]

#: From this many spacecraft on, a step runs on all cores.
PARALLEL_MIN_ENVS = 256
#: Spacecraft per block: a step runs each phase (dynamics, guidance, observation and reward) over a block.
BLOCK = LANES

_NOISE_DISTURBANCE = 1  # noise stream ids; tasks use 0 and 8 to 15, envs.uncertainty's per-episode draws 16 and on
_NOISE_ATTITUDE, _NOISE_GYRO = 2, 3  # star-tracker and gyro noise (envs.uncertainty)

# Columns of the state array x (N, .): what carries over from one step to the next.
SIGMA, OMEGA, R, V = 0, 3, 6, 9  # sigma_BN, omega_BN_B [rad/s], r_BN_N [m], v_BN_N [m/s]: 3 columns each
TASK = 12  # first column of the task's own state

# Rows of the output array y (., N), one row per quantity so that a batch's info entries are
# contiguous copies: what the last step (or reset) produced, and the time.
TORQUE = 0  # torque_B [N m]: 3 rows
GUID = 3  # sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B: 12 rows, right after the torque (one info array)
ACTION = 15  # clipped action [-]: 3 rows
REWARD, R_ATT, R_RATE, R_CTRL = 18, 19, 20, 21  # reward and its three terms (positive costs)
ATT_ERR_DEG, RATE_ERR, REF_VALID = 22, 23, 24  # principal angle of sigma_BR [deg], |omega_BR_B| [rad/s], 1.0 / 0.0
TIME = 25  # time since reset [s]
R_DU = 26  # action-rate cost of the last step (positive), w_du * sum_i |u_i - u_prev_i| / 3
INTEGRAL = 27  # conditional integral of sigma_BR [s], 3 rows (see _finish); kept from step to step
OUT_OF_RANGE = 30  # 1.0: the last step's rate left the RK4's accurate range and the episode ends (terminated)
OUT_TASK = 31  # first row of the task's own outputs

# Columns of the parameter array: inertia [kg m^2] row-major, its inverse, torque limits [N m],
# gyroscopic coefficients (envs.dynamics._gyroscopic_coefficients).
P_INERTIA, P_INERTIA_INV, P_MAX_TORQUE, P_GYRO = 0, 9, 18, 21
# With reaction wheels (envs.wheels), then: [M]^-1 = ([I] - sum Js g g^T)^-1 row-major, the gyroscopic coefficients
# of [M], and P_WHEEL_STRIDE columns per wheel: the TRUE unit axis g_i (3), Js [kg m^2], torque limit [N m], speed
# limit [rad/s], availability (1.0 / 0.0: an unavailable wheel applies no torque). Set per spacecraft at reset.
P_WHEEL_MINV, P_WHEEL_GYRO, P_WHEEL = 39, 48, 66
PW_AXIS, PW_JS, PW_MAX_TORQUE, PW_MAX_SPEED, PW_AVAILABLE = 0, 3, 4, 5, 6
P_WHEEL_STRIDE = 7

# Entries of the constant vector shared by both tasks; the tasks append theirs from CFG_TASK on.
C_DT, C_SUBSTEPS, C_PERIOD, C_MU, C_GG = 0, 1, 2, 3, 4
C_DIST, C_DIST_STD = 5, 8  # constant disturbance [N m] (3), std of the random one [N m]
C_W_ATT, C_W_RATE, C_W_CTRL, C_EXPONENT = 9, 10, 11, 12
C_RATE_SCALE, C_ACCEL_SCALE, C_OBS_MODE = 13, 14, 15
C_SHARED_INERTIA = 16  # 1.0: every spacecraft has the nominal inertia, read from row 0 of p (cache-resident)
C_W_DU = 17  # action-rate weight w_du
C_OBS_ACTION = 18  # first observation entry of the last action, or -1.0 when it is not observed
C_OBS_INTEGRAL, C_INTEGRAL_GATE, C_INTEGRAL_SCALE = 19, 20, 21  # first entry or -1.0; gate [rad]; scale [s]
C_TERMINAL_REWARD = 22  # reward of a step that left the accurate range (see envs.core)
# Reaction wheels: their number (0: torque mode), the first state column of their speeds [rad/s], the first output
# row of their block (clipped actions, applied motor torques averaged over the step [N m], speeds [rad/s]: one row
# per wheel each), the first observation entry of the speeds or -1, then 1 / nominal speed limit per wheel.
C_WHEELS, C_WHEEL_X, C_WHEEL_Y, C_OBS_WHEELS, C_WHEEL_SCALE = 23, 24, 25, 26, 27
# Uncertainty options (envs.uncertainty): navigation on (1.0: the guidance sees the navigated state), attitude noise
# [rad], gyro noise [rad/s]; torque-axis misalignment on, per-episode disturbance on, wheel failures on; control delay
# [periods] and the first state column of its action buffer; the first output row of the navigation block (NY_*) and
# the first parameter column of the per-episode values (PR_*).
C_NAV, C_ATT_NOISE, C_GYRO_NOISE = 35, 36, 37  # C_WHEEL_SCALE holds envs.wheels.MAX_WHEELS entries
C_MISALIGN, C_DIST_EPISODE, C_FAIL = 38, 39, 40
C_DELAY, C_DELAY_X = 41, 42
C_NAV_Y, C_ROBUST_P = 43, 44
CFG_TASK = 45
# Output rows from cfg[C_NAV_Y]: navigated sigma_BN and omega_BN_B [rad/s], then the TRUE sigma_BR and omega_BR_B.
NY_SIGMA, NY_OMEGA, NY_TRUE_SIGMA_BR, NY_TRUE_OMEGA_BR, NY_SIZE = 0, 3, 6, 9, 12
# Parameter columns from cfg[C_ROBUST_P], set at reset: disturbance torque [N m] (3), gyro bias [rad/s] (3), torque
# misalignment R row-major (9), the failed wheel (-1.0: none) and its failure time [s].
PR_DIST, PR_BIAS, PR_MISALIGN, PR_FAIL_WHEEL, PR_FAIL_TIME, PR_SIZE = 0, 3, 6, 15, 16, 17


def pack_constants(start: int, *entries: tuple[int, Any], end: int | None = None) -> list[float]:
    """The constant vector's entries from ``start`` on, from ``(index, value or values)`` pairs in their order.

    The one check that the packing order and the ``C_*``/``K_*`` indices agree: each pair's
    index must be where its first value lands (else ``AssertionError`` naming it), and with
    ``end`` the block must end there (the next block's first index).
    """
    out: list[float] = []
    for index, value in entries:
        assert index == start + len(out), f"constant vector: entry at index {index} would land at {start + len(out)}"
        out.extend(float(v) for v in np.ravel(value))
    assert end is None or start + len(out) == end, f"constant vector: the block from {start} ends at {start + len(out)}, not {end}"
    return out


# ------------------------------------------------------------- per-spacecraft kernels
@jit
def _get3(a, n, k):
    """Columns ``k, k+1, k+2`` of row ``n`` as a tuple."""
    return (a[n, k], a[n, k + 1], a[n, k + 2])


@jit
def _set3(a, n, k, v):
    a[n, k], a[n, k + 1], a[n, k + 2] = v[0], v[1], v[2]


@jit
def _get33(a, n, k):
    """Nine columns from ``k`` of row ``n`` as a matrix tuple, row-major."""
    return (_get3(a, n, k), _get3(a, n, k + 3), _get3(a, n, k + 6))


@jit
def _get3_rows(y, k, n):
    """Rows ``k, k+1, k+2`` of column ``n`` as a tuple."""
    return (y[k, n], y[k + 1, n], y[k + 2, n])


@jit
def _set3_rows(y, k, n, v):
    y[k, n], y[k + 1, n], y[k + 2, n] = v[0], v[1], v[2]


@jit
def _const3(cfg, k):
    return (cfg[k], cfg[k + 1], cfg[k + 2])


@jit
def _actions_finite(actions):
    for n in range(actions.shape[0]):
        for i in range(actions.shape[1]):
            if not math.isfinite(actions[n, i]):
                return False
    return True


@jit
def _advance_block(x, p, y, keys, steps, cfg, actions, start, stop):
    """One control period of spacecraft ``start..stop-1`` (at most ``LANES``); returns how many left the accurate range.

    Clips the actions and holds the torques: attitudes by RK4 (in lanes), orbits by Kepler, then the time.
    A spacecraft whose rate left the RK4's accurate range in any RK4 step keeps the attitude and rate
    it started the step from and is flagged in ``y[OUT_OF_RANGE]`` (its episode ends).
    """
    if cfg[C_WHEELS] > 0.0:  # wheel mode: _advance_wheels_* advanced the spacecraft before the task's step kernel
        return 0
    w = _new_lanes(stop - start)
    gg = cfg[C_GG] > 0.0
    shared = cfg[C_SHARED_INERTIA] > 0.0
    for lane in range(stop - start):
        n = start + lane
        q = 0 if shared else n  # the row of p holding this spacecraft's inertia
        du = 0.0
        for i in range(3):
            u = min(max(actions[n, i], -1.0), 1.0)
            du += abs(u - y[ACTION + i, n])
            y[ACTION + i, n] = u
            y[TORQUE + i, n] = u * p[n, P_MAX_TORQUE + i]
        y[R_DU, n] = cfg[C_W_DU] * du / 3.0
        if cfg[C_DELAY] > 0.0 or cfg[C_MISALIGN] > 0.0:
            _delayed_misaligned_torque(x, p, y, cfg, n)
        total = _add_disturbances(p, keys, steps, cfg, n, _get3_rows(y, TORQUE, n))
        G = (
            *(p[q, P_GYRO], p[q, P_GYRO + 1], p[q, P_GYRO + 2], p[q, P_GYRO + 3], p[q, P_GYRO + 4], p[q, P_GYRO + 5]),
            *(p[q, P_GYRO + 6], p[q, P_GYRO + 7], p[q, P_GYRO + 8], p[q, P_GYRO + 9], p[q, P_GYRO + 10], p[q, P_GYRO + 11]),
            *(p[q, P_GYRO + 12], p[q, P_GYRO + 13], p[q, P_GYRO + 14], p[q, P_GYRO + 15], p[q, P_GYRO + 16], p[q, P_GYRO + 17]),
        )
        state = (_get3(x, n, SIGMA), _get3(x, n, OMEGA), total, _get33(p, q, P_INERTIA), _get33(p, q, P_INERTIA_INV), G)
        if gg:
            _load_lane(w, lane, *state, _get3(x, n, R))
        else:
            _load_lane(w, lane, *state, None)
    if gg:
        _rk4_lanes(w, stop - start, int(cfg[C_SUBSTEPS]), cfg[C_DT], cfg[C_MU], True)
    else:
        _rk4_lanes(w, stop - start, int(cfg[C_SUBSTEPS]), cfg[C_DT], cfg[C_MU], None)
    out = 0
    for lane in range(stop - start):
        n = start + lane
        if _in_range(w, lane):
            _set3(x, n, SIGMA, _lane3(w, L_SIGMA, lane))
            _set3(x, n, OMEGA, _lane3(w, L_OMEGA, lane))
            y[OUT_OF_RANGE, n] = 0.0
        else:  # keep the attitude and rate the step started from, the last ones inside the accurate range
            y[OUT_OF_RANGE, n] = 1.0
            out += 1
        _advance_orbit_and_time(x, y, cfg, n)
    return out


@jit
def _add_disturbances(p, keys, steps, cfg, n, torque):
    """``torque`` [N m] plus spacecraft ``n``'s disturbances: the constant one, the step's random one, the episode's.

    Torque mode passes the commanded body torque, wheel mode zero (its wheels' torque is integrated in the RK4).
    """
    total = (torque[0] + cfg[C_DIST], torque[1] + cfg[C_DIST + 1], torque[2] + cfg[C_DIST + 2])
    if cfg[C_DIST_STD] > 0.0:
        z = noise._normal3(keys[n], steps[n], _NOISE_DISTURBANCE)
        std = cfg[C_DIST_STD]
        total = (total[0] + std * z[0], total[1] + std * z[1], total[2] + std * z[2])
    if cfg[C_DIST_EPISODE] > 0.0:
        total = _add_episode_disturbance(p, cfg, n, total)
    return total


# ----------------------------------------------------------- uncertainty options (envs.uncertainty)
@jit
def _add_episode_disturbance(p, cfg, n, total):
    """``total`` plus the episode's constant disturbance torque [N m]."""
    r = int(cfg[C_ROBUST_P]) + PR_DIST
    return (total[0] + p[n, r], total[1] + p[n, r + 1], total[2] + p[n, r + 2])


@jit
def _push_delay(x, y, n, cfg, row, dim):
    """Push the clipped actions ``y[row:row + dim, n]`` into the delay buffer; its slot 0 then holds the action to apply.

    The buffer holds ``k + 1`` slots of ``dim`` columns from ``cfg[C_DELAY_X]`` (zero at reset): the action pushed
    at step t reaches slot 0 at step t + k.
    """
    k = int(cfg[C_DELAY])
    b = int(cfg[C_DELAY_X])
    for i in range(dim):
        for j in range(k):
            x[n, b + j * dim + i] = x[n, b + (j + 1) * dim + i]
        x[n, b + k * dim + i] = y[row + i, n]


@jit
def _delayed_misaligned_torque(x, p, y, cfg, n):
    """Torque mode: the body torque applied, ``R`` times the (delayed) action times the torque limits, into ``y[TORQUE]``."""
    t = _get3_rows(y, TORQUE, n)
    if cfg[C_DELAY] > 0.0:
        _push_delay(x, y, n, cfg, ACTION, 3)
        b = int(cfg[C_DELAY_X])
        t = (x[n, b] * p[n, P_MAX_TORQUE], x[n, b + 1] * p[n, P_MAX_TORQUE + 1], x[n, b + 2] * p[n, P_MAX_TORQUE + 2])
    if cfg[C_MISALIGN] > 0.0:
        r = int(cfg[C_ROBUST_P]) + PR_MISALIGN
        t = (
            p[n, r] * t[0] + p[n, r + 1] * t[1] + p[n, r + 2] * t[2],
            p[n, r + 3] * t[0] + p[n, r + 4] * t[1] + p[n, r + 5] * t[2],
            p[n, r + 6] * t[0] + p[n, r + 7] * t[1] + p[n, r + 8] * t[2],
        )
    _set3_rows(y, TORQUE, n, t)


@jit
def _fail_wheels(p, y, cfg, n):
    """Turn the episode's failed wheel off (its availability, for good) once the step starts at or after its failure time."""
    r = int(cfg[C_ROBUST_P])
    f = int(p[n, r + PR_FAIL_WHEEL])
    if f >= 0 and y[TIME, n] >= p[n, r + PR_FAIL_TIME]:
        p[n, P_WHEEL + P_WHEEL_STRIDE * f + PW_AVAILABLE] = 0.0


@jit
def _prv_to_mrp(theta):
    """MRP (``|sigma| <= 1``) of the rotation vector ``theta`` [rad]."""
    phi = _norm(theta)
    if phi == 0.0:
        return (0.0, 0.0, 0.0)
    c, s = math.cos(0.5 * phi), math.sin(0.5 * phi) / phi
    if c < 0.0:
        c, s = -c, -s
    return (s * theta[0] / (1.0 + c), s * theta[1] / (1.0 + c), s * theta[2] / (1.0 + c))


@jit
def _navigate(x, p, y, keys, counter, cfg, n):
    """With a navigation option: store the attitude and rate the guidance sees (sensor errors of step ``counter``)."""
    if cfg[C_NAV] <= 0.0:
        return
    k = int(cfg[C_NAV_Y])
    sigma = _get3(x, n, SIGMA)
    sd = cfg[C_ATT_NOISE]
    if sd > 0.0:
        z = noise._normal3(keys[n], counter, _NOISE_ATTITUDE)
        sigma = _compose_mrp(_prv_to_mrp((sd * z[0], sd * z[1], sd * z[2])), sigma)
    r = int(cfg[C_ROBUST_P]) + PR_BIAS
    omega = (x[n, OMEGA] + p[n, r], x[n, OMEGA + 1] + p[n, r + 1], x[n, OMEGA + 2] + p[n, r + 2])
    gs = cfg[C_GYRO_NOISE]
    if gs > 0.0:
        z = noise._normal3(keys[n], counter, _NOISE_GYRO)
        omega = (omega[0] + gs * z[0], omega[1] + gs * z[1], omega[2] + gs * z[2])
    _set3_rows(y, k + NY_SIGMA, n, sigma)
    _set3_rows(y, k + NY_OMEGA, n, omega)


@jit
def _nav_state(x, y, n, cfg):
    """The attitude and rate the guidance sees: the navigated ones with a navigation option, else the true ones."""
    if cfg[C_NAV] > 0.0:
        k = int(cfg[C_NAV_Y])
        return _get3_rows(y, k + NY_SIGMA, n), _get3_rows(y, k + NY_OMEGA, n)
    return _get3(x, n, SIGMA), _get3(x, n, OMEGA)


@jit
def _set_true_error(y, n, cfg, g):
    """Store the true ``sigma_BR`` and ``omega_BR_B`` of the guidance message ``g`` evaluated on the true state."""
    k = int(cfg[C_NAV_Y])
    _set3_rows(y, k + NY_TRUE_SIGMA_BR, n, g[0])
    _set3_rows(y, k + NY_TRUE_OMEGA_BR, n, g[1])


@jit
def _advance_block_wheels(x, p, y, keys, steps, cfg, actions, start, stop):
    """``_advance_block`` with reaction wheels: the actions are the wheels' motor torques as fractions of their limits.

    Output rows: the body torque the wheels exert (``TORQUE``, ``-sum_i g_i u_i``) and each wheel's motor torque,
    both averaged over the control period (after clipping and the speed limit), and the wheel speeds.
    """
    nw = int(cfg[C_WHEELS])
    wx, wy = int(cfg[C_WHEEL_X]), int(cfg[C_WHEEL_Y])
    w = _new_wheel_lanes(stop - start, nw)
    gg = cfg[C_GG] > 0.0
    shared = cfg[C_SHARED_INERTIA] > 0.0
    for lane in range(stop - start):
        n = start + lane
        q = 0 if shared else n
        du = 0.0
        for i in range(nw):
            u = min(max(actions[n, i], -1.0), 1.0)
            du += abs(u - y[wy + i, n])
            y[wy + i, n] = u
        y[R_DU, n] = cfg[C_W_DU] * du / nw
        delay = cfg[C_DELAY] > 0.0
        if delay:
            _push_delay(x, y, n, cfg, wy, nw)
        if cfg[C_FAIL] > 0.0:
            _fail_wheels(p, y, cfg, n)
        G = (
            *(p[n, P_WHEEL_GYRO], p[n, P_WHEEL_GYRO + 1], p[n, P_WHEEL_GYRO + 2], p[n, P_WHEEL_GYRO + 3], p[n, P_WHEEL_GYRO + 4]),
            *(p[n, P_WHEEL_GYRO + 5], p[n, P_WHEEL_GYRO + 6], p[n, P_WHEEL_GYRO + 7], p[n, P_WHEEL_GYRO + 8], p[n, P_WHEEL_GYRO + 9]),
            *(p[n, P_WHEEL_GYRO + 10], p[n, P_WHEEL_GYRO + 11], p[n, P_WHEEL_GYRO + 12], p[n, P_WHEEL_GYRO + 13]),
            *(p[n, P_WHEEL_GYRO + 14], p[n, P_WHEEL_GYRO + 15], p[n, P_WHEEL_GYRO + 16], p[n, P_WHEEL_GYRO + 17]),
        )
        M_inv = _get33(p, n, P_WHEEL_MINV)
        omega = _get3(x, n, OMEGA)
        state = (_get3(x, n, SIGMA), omega, (0.0, 0.0, 0.0), _get33(p, q, P_INERTIA), M_inv, G)
        if gg:
            _load_lane(w, lane, *state, _get3(x, n, R))
        else:
            _load_lane(w, lane, *state, None)
        momentum = (0.0, 0.0, 0.0)
        for i in range(nw):
            k = P_WHEEL + P_WHEEL_STRIDE * i
            g = _get3(p, n, k + PW_AXIS)
            js = p[n, k + PW_JS]
            h = js * (x[n, wx + i] + (g[0] * omega[0] + g[1] * omega[1] + g[2] * omega[2]))
            momentum = (momentum[0] + h * g[0], momentum[1] + h * g[1], momentum[2] + h * g[2])
            u = x[n, int(cfg[C_DELAY_X]) + i] if delay else y[wy + i, n]
            command = u * p[n, k + PW_MAX_TORQUE] * p[n, k + PW_AVAILABLE]
            _load_wheel(w, lane, i, x[n, wx + i], g, command, p[n, k + PW_MAX_SPEED], 1.0 / js)
        _load_wheel_lane(w, lane, _add_disturbances(p, keys, steps, cfg, n, (0.0, 0.0, 0.0)), M_inv, momentum)
    n_sub = int(cfg[C_SUBSTEPS])
    if gg:
        _rk4_lanes_wheels(w, stop - start, n_sub, cfg[C_DT], cfg[C_MU], True, nw)
    else:
        _rk4_lanes_wheels(w, stop - start, n_sub, cfg[C_DT], cfg[C_MU], None, nw)
    out = 0
    for lane in range(stop - start):
        n = start + lane
        if _in_range(w, lane):
            _set3(x, n, SIGMA, _lane3(w, L_SIGMA, lane))
            _set3(x, n, OMEGA, _lane3(w, L_OMEGA, lane))
            for i in range(nw):
                x[n, wx + i] = _wheel_value(w, i, W_OMEGA, lane)
            y[OUT_OF_RANGE, n] = 0.0
        else:  # keep the state the step started from, the last one inside the accurate range
            y[OUT_OF_RANGE, n] = 1.0
            out += 1
        torque = (0.0, 0.0, 0.0)
        for i in range(nw):
            u = _wheel_value(w, i, W_CMD, lane) * (_wheel_value(w, i, W_APPLIED_SUM, lane) / n_sub)
            g = _get3(p, n, P_WHEEL + P_WHEEL_STRIDE * i + PW_AXIS)
            torque = (torque[0] - u * g[0], torque[1] - u * g[1], torque[2] - u * g[2])
            y[wy + nw + i, n] = u
            y[wy + 2 * nw + i, n] = x[n, wx + i]
        _set3_rows(y, TORQUE, n, torque)
        _advance_orbit_and_time(x, y, cfg, n)
    return out


@jit
def _advance_orbit_and_time(x, y, cfg, n):
    """The end of spacecraft ``n``'s control period, both modes: its orbit by Kepler, then its time [s]."""
    r, v = _kepler_propagate(_get3(x, n, R), _get3(x, n, V), cfg[C_MU], cfg[C_PERIOD])
    _set3(x, n, R, r)
    _set3(x, n, V, v)
    y[TIME, n] = y[TIME, n] + cfg[C_PERIOD]


@jit
def _advance_wheels_serial(x, p, y, keys, steps, cfg, actions):
    """The dynamics phase of a wheel-mode step, every spacecraft; how many left the accurate range, -1 if an action is not finite.

    A separate kernel (the task's step kernel then skips its dynamics phase), so that the torque mode's kernels
    never compile the wheel code: a cold start of the torque envs stays as fast as without wheels.
    """
    if not _actions_finite(actions):
        return -1
    out = 0
    for start in range(0, x.shape[0], BLOCK):
        out += _advance_block_wheels(x, p, y, keys, steps, cfg, actions, start, min(start + BLOCK, x.shape[0]))
    return out


@jit_parallel
def _advance_wheels_parallel(x, p, y, keys, steps, cfg, actions):
    """``_advance_wheels_serial`` on all cores, a block of spacecraft at a time."""
    if not _actions_finite(actions):
        return -1
    n_blocks = (x.shape[0] + BLOCK - 1) // BLOCK
    out = 0
    for b in numba.prange(n_blocks):
        out += _advance_block_wheels(x, p, y, keys, steps, cfg, actions, b * BLOCK, min((b + 1) * BLOCK, x.shape[0]))
    return out


@jit
def _set_guidance(y, n, g):
    """Store the guidance message ``g`` (four 3-tuples) of spacecraft ``n``."""
    for k in range(4):
        _set3_rows(y, GUID + 3 * k, n, g[k])


@jit
def _finish(y, n, cfg, obs):
    """Observation entries of the guidance (and the last action), reward and diagnostics from ``y``.

    The action-rate cost ``y[R_DU]`` and the out-of-range flag were set by ``_advance_block`` (0 at reset);
    a step that left the accurate range is rewarded ``cfg[C_TERMINAL_REWARD]``.
    """
    sigma_BR, omega_BR_B = _get3_rows(y, GUID, n), _get3_rows(y, GUID + 3, n)
    omega_RN_B, domega_RN_B = _get3_rows(y, GUID + 6, n), _get3_rows(y, GUID + 9, n)
    _encode_into(obs, n, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, cfg[C_RATE_SCALE], cfg[C_ACCEL_SCALE], int(cfg[C_OBS_MODE]))
    angle = _mrp_principal_angle(sigma_BR)
    rate = _norm(omega_BR_B)
    true_angle, true_rate = angle, rate  # the reward and the diagnostics use the true errors (envs.uncertainty)
    if cfg[C_NAV] > 0.0:
        k = int(cfg[C_NAV_Y])
        true_angle = _mrp_principal_angle(_get3_rows(y, k + NY_TRUE_SIGMA_BR, n))
        true_rate = _norm(_get3_rows(y, k + NY_TRUE_OMEGA_BR, n))
    phi = true_angle if y[REF_VALID, n] > 0.0 else math.pi
    u = _get3_rows(y, ACTION, n)
    nw = int(cfg[C_WHEELS])
    wy = int(cfg[C_WHEEL_Y])
    y[R_ATT, n] = cfg[C_W_ATT] * (phi / math.pi) ** cfg[C_EXPONENT]
    y[R_RATE, n] = cfg[C_W_RATE] * min(true_rate / cfg[C_RATE_SCALE], 1.0)
    if nw == 0:
        y[R_CTRL, n] = cfg[C_W_CTRL] * _dot(u, u) / 3.0
    else:  # wheels: the mean square of the motor torque fractions
        c = 0.0
        for i in range(nw):
            c += y[wy + i, n] * y[wy + i, n]
        y[R_CTRL, n] = cfg[C_W_CTRL] * c / nw
    y[REWARD, n] = cfg[C_TERMINAL_REWARD] if y[OUT_OF_RANGE, n] > 0.0 else -(y[R_ATT, n] + y[R_RATE, n] + y[R_CTRL, n] + y[R_DU, n])
    k = int(cfg[C_OBS_ACTION])
    if k >= 0:
        if nw == 0:
            for i in range(3):
                obs[n, k + i] = u[i]
        else:
            for i in range(nw):
                obs[n, k + i] = y[wy + i, n]
    k = int(cfg[C_OBS_WHEELS])
    if k >= 0:  # the wheel speeds over their nominal limits, clipped to [-1, 1]
        for i in range(nw):
            obs[n, k + i] = min(max(y[wy + 2 * nw + i, n] * cfg[C_WHEEL_SCALE + i], -1.0), 1.0)
    k = int(cfg[C_OBS_INTEGRAL])
    if k >= 0:
        # conditional integration: sigma_BR accumulates while the error is inside the gate (and the
        # reference valid), and the integral restarts from zero outside it, so a slew never winds it up
        inside = y[REF_VALID, n] > 0.0 and angle < cfg[C_INTEGRAL_GATE]
        for i in range(3):
            if not inside:
                y[INTEGRAL + i, n] = 0.0
            elif y[TIME, n] > 0.0:  # at reset the integral is zero
                y[INTEGRAL + i, n] += sigma_BR[i] * cfg[C_PERIOD]
            obs[n, k + i] = min(max(y[INTEGRAL + i, n] / cfg[C_INTEGRAL_SCALE], -1.0), 1.0)
    y[ATT_ERR_DEG, n] = true_angle * (180.0 / math.pi)
    y[RATE_ERR, n] = true_rate


# Random numbers of one reset, per spacecraft, in the order drawn from its generator:
N_NORMALS = 7  # standard normal: 4 for the attitude quaternion, 3 for the direction of the rate
N_UNIFORMS = 13  # uniform in [0, 1): rate magnitude, orbit (6), inertia factors (3), torque limit factors (3)
U_RATE, U_ORBIT, U_INERTIA, U_TORQUE = 0, 1, 7, 10


@jit
def _uniform(low, high, u):
    """``Generator.uniform(low, high)``'s arithmetic on a uniform number ``u`` in [0, 1)."""
    return low + (high - low) * u


@jit
def _initial_states(mask, normals, uniforms, x, p, max_rate, orbit, max_torque, torque_spread):
    """Initial attitude (uniform over SO(3)), rate (uniform in a ball), orbit and torque limits from the raw draws."""
    for n in range(x.shape[0]):
        if not mask[n]:
            continue
        q = (normals[n, 0], normals[n, 1], normals[n, 2], normals[n, 3])  # a uniform unit quaternion ...
        qn = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        sign = -1.0 if q[0] < 0.0 else 1.0  # ... with b0 >= 0, as an MRP with |sigma| <= 1
        b0 = sign * q[0] / qn
        _set3(x, n, SIGMA, (sign * q[1] / qn / (1.0 + b0), sign * q[2] / qn / (1.0 + b0), sign * q[3] / qn / (1.0 + b0)))
        d = _get3(normals, n, 4)
        dn = _norm(d)
        scale = max_rate * uniforms[n, U_RATE] ** (1.0 / 3.0)
        _set3(x, n, OMEGA, (d[0] / dn * scale, d[1] / dn * scale, d[2] / dn * scale))
        r, v = _orbit_from_uniforms(uniforms[n], U_ORBIT, orbit[0], orbit[1], orbit[2], orbit[3], orbit[4])
        _set3(x, n, R, r)
        _set3(x, n, V, v)
        for i in range(3):
            f = _uniform(1.0 - torque_spread, 1.0 + torque_spread, uniforms[n, U_TORQUE + i])
            p[n, P_MAX_TORQUE + i] = max_torque[i] * f


# ---------------------------------------------------------- batch loops of the tasks
@jit
def _reset_common(x, y, steps, n):
    """Zero time, step count, torque and action of spacecraft ``n`` at reset."""
    y[TIME, n] = 0.0
    y[R_DU, n] = 0.0
    y[OUT_OF_RANGE, n] = 0.0
    for i in range(3):
        y[INTEGRAL + i, n] = 0.0
    steps[n] = 0
    for i in range(3):
        y[TORQUE + i, n] = 0.0
        y[ACTION + i, n] = 0.0
