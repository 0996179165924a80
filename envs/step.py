"""The compiled step phases every task and actuator shares, on the arrays of ``attitude_gym.envs.layout``.

A step (``attitude_gym.envs.dispatch``) runs, block by block (``BLOCK`` spacecraft):

1. the actuator's dynamics kernel (``attitude_gym.envs.actuators``): clip the actions, the attitude by RK4
   (``attitude_gym.envs.dynamics``, in SIMD lanes), then ``_advance_orbit_and_time``;
2. ``_navigate`` (the sensors' errors) and the task's guidance, which stores its message with ``_set_guidance``;
3. the task's finish around ``_finish``: observation (``attitude_gym.envs.observation``), reward and diagnostics.

``_initial_states`` turns the raw random numbers of a reset into initial states. Kernels read and write
spacecraft n of a 2-D array by index, never through a row or column view: a view costs a reference count, an
atomic operation that threads contend for. The per-spacecraft kernels that take arrays are ``jit_inline``
(``attitude_gym.guidance.compiler``): inlined into the step, not called with every array's fields.
"""

from __future__ import annotations

import math

from attitude_gym.envs import noise
from attitude_gym.envs.dynamics import LANES
from attitude_gym.envs.layout import (
    ATT_ERR_DEG,
    C_ACCEL_SCALE,
    C_ACT_OBS_SCALE,
    C_ATT_NOISE,
    C_DIST,
    C_DIST_EPISODE,
    C_DIST_STD,
    C_EXPONENT,
    C_GYRO_NOISE,
    C_INTEGRAL_GATE,
    C_INTEGRAL_SCALE,
    C_MU,
    C_NAV,
    C_PERIOD,
    C_RATE_SCALE,
    C_TERMINAL_REWARD,
    C_W_ATT,
    C_W_RATE,
    G_DOMEGA_RN_B,
    G_OMEGA_BR_B,
    G_OMEGA_RN_B,
    G_SIGMA_BR,
    GUID,
    I_ACT_OBS_SIZE,
    I_ACT_OBS_Y,
    I_ACTION_DIM,
    I_ACTION_Y,
    I_DELAY,
    I_DELAY_X,
    I_NAV_Y,
    I_OBS_ACTION,
    I_OBS_ACTUATOR,
    I_OBS_INTEGRAL,
    I_OBS_MODE,
    I_UNCERTAINTY_P,
    INTEGRAL,
    NY_OMEGA,
    NY_SIGMA,
    NY_TRUE_OMEGA_BR,
    NY_TRUE_SIGMA_BR,
    OMEGA,
    OUT_OF_RANGE,
    P_MAX_TORQUE,
    R_ATT,
    R_CTRL,
    R_DU,
    R_RATE,
    RATE_ERR,
    REF_VALID,
    REWARD,
    SIGMA,
    TIME,
    TORQUE,
    UN_BIAS,
    UN_DELAY,
    UN_DIST,
    R,
    V,
)
from attitude_gym.envs.observation import _encode_into
from attitude_gym.envs.orbit import _kepler_propagate, _orbit_from_uniforms
from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _compose_mrp, _mrp_principal_angle, _norm

__all__ = ["BLOCK", "PARALLEL_MIN_ENVS"]

#: From this many spacecraft on, a step runs on all cores.
PARALLEL_MIN_ENVS = 256
#: Spacecraft per block: a step runs each phase (dynamics, guidance, observation and reward) over a block.
BLOCK = LANES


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


@jit_inline
def _disturbance_options(cfg):
    """``(constant torque (3,) [N m], std of the random one [N m], episode's on)``: read once per block, not per spacecraft.

    Read inside a loop that stores into arrays, each value would be loaded again for every spacecraft (a store might
    have changed ``cfg``, as far as the compiler knows), and its branches taken there.
    """
    return (cfg[C_DIST], cfg[C_DIST + 1], cfg[C_DIST + 2]), cfg[C_DIST_STD], cfg[C_DIST_EPISODE] > 0.0


@jit_inline
def _add_disturbances(p, keys, steps, ix, n, torque, options):
    """``torque`` [N m] plus spacecraft ``n``'s disturbances: the constant one, the step's random one, the episode's.

    Torque mode passes the commanded body torque, wheel mode zero (its wheels' torque is integrated in the RK4);
    ``options`` is ``_disturbance_options(cfg)``.
    """
    constant, std, episode = options
    total = (torque[0] + constant[0], torque[1] + constant[1], torque[2] + constant[2])
    if std > 0.0:
        z = noise._normal3(keys[n], steps[n], noise.STREAM_DISTURBANCE)
        total = (total[0] + std * z[0], total[1] + std * z[1], total[2] + std * z[2])
    if episode:
        total = _add_episode_disturbance(p, ix, n, total)
    return total


# ----------------------------------------------------------- uncertainty options (envs.uncertainty)
@jit_inline
def _add_episode_disturbance(p, ix, n, total):
    """``total`` plus the episode's constant disturbance torque [N m]."""
    r = ix[I_UNCERTAINTY_P] + UN_DIST
    return (total[0] + p[n, r], total[1] + p[n, r + 1], total[2] + p[n, r + 2])


@jit_inline
def _push_delay(x, p, y, n, ix, row, dim, drawn):
    """Push the clipped actions ``y[row:row + dim, n]`` into the delay buffer; its slot 0 then holds the action to apply.

    The buffer holds ``k + 1`` slots of ``dim`` columns from ``ix[I_DELAY_X]`` (zero at reset), ``k`` the largest
    delay: each step shifts it one slot down and writes the action into slot ``d``, the episode's delay, so the
    action of step t reaches slot 0 at step t + d (the slots above ``d`` stay zero). ``d`` is ``p``'s ``UN_DELAY``
    when ``drawn`` (``control_delay_max`` draws it per episode: ``cfg[C_DELAY]`` 2), else ``k``, which every row of
    ``UN_DELAY`` holds (``p`` is then not read).
    """
    k = ix[I_DELAY]
    b = ix[I_DELAY_X]
    d = int(p[n, ix[I_UNCERTAINTY_P] + UN_DELAY]) if drawn else k
    for i in range(dim):
        for j in range(k):
            x[n, b + j * dim + i] = x[n, b + (j + 1) * dim + i]
        x[n, b + d * dim + i] = y[row + i, n]


@jit_inline
def _prv_to_mrp(theta):
    """MRP (``|sigma| <= 1``) of the rotation vector ``theta`` [rad]."""
    phi = _norm(theta)
    if phi == 0.0:
        return (0.0, 0.0, 0.0)
    c, s = math.cos(0.5 * phi), math.sin(0.5 * phi) / phi
    if c < 0.0:
        c, s = -c, -s
    return (s * theta[0] / (1.0 + c), s * theta[1] / (1.0 + c), s * theta[2] / (1.0 + c))


@jit_inline
def _navigate(x, p, y, keys, counter, cfg, ix, n):
    """With a navigation option: store the attitude and rate the guidance sees (sensor errors of step ``counter``)."""
    if cfg[C_NAV] <= 0.0:
        return
    k = ix[I_NAV_Y]
    sigma = _get3(x, n, SIGMA)
    sd = cfg[C_ATT_NOISE]
    if sd > 0.0:
        z = noise._normal3(keys[n], counter, noise.STREAM_ATTITUDE)
        sigma = _compose_mrp(_prv_to_mrp((sd * z[0], sd * z[1], sd * z[2])), sigma)
    r = ix[I_UNCERTAINTY_P] + UN_BIAS
    omega = (x[n, OMEGA] + p[n, r], x[n, OMEGA + 1] + p[n, r + 1], x[n, OMEGA + 2] + p[n, r + 2])
    gs = cfg[C_GYRO_NOISE]
    if gs > 0.0:
        z = noise._normal3(keys[n], counter, noise.STREAM_GYRO)
        omega = (omega[0] + gs * z[0], omega[1] + gs * z[1], omega[2] + gs * z[2])
    _set3_rows(y, k + NY_SIGMA, n, sigma)
    _set3_rows(y, k + NY_OMEGA, n, omega)


@jit_inline
def _nav_state(x, y, n, cfg, ix):
    """The attitude and rate the guidance sees: the navigated ones with a navigation option, else the true ones."""
    if cfg[C_NAV] > 0.0:
        k = ix[I_NAV_Y]
        return _get3_rows(y, k + NY_SIGMA, n), _get3_rows(y, k + NY_OMEGA, n)
    return _get3(x, n, SIGMA), _get3(x, n, OMEGA)


@jit_inline
def _set_true_error(y, n, ix, g):
    """Store the true ``sigma_BR`` and ``omega_BR_B`` of the guidance message ``g`` evaluated on the true state."""
    k = ix[I_NAV_Y]
    _set3_rows(y, k + NY_TRUE_SIGMA_BR, n, g[0])
    _set3_rows(y, k + NY_TRUE_OMEGA_BR, n, g[1])


@jit_inline
def _advance_orbit_and_time(x, y, cfg, n):
    """The end of spacecraft ``n``'s control period, both modes: its orbit by Kepler, then its time [s]."""
    r, v = _kepler_propagate(_get3(x, n, R), _get3(x, n, V), cfg[C_MU], cfg[C_PERIOD])
    _set3(x, n, R, r)
    _set3(x, n, V, v)
    y[TIME, n] = y[TIME, n] + cfg[C_PERIOD]


@jit_inline
def _set_guidance(y, n, g):
    """Store the guidance message ``g`` (four 3-tuples) of spacecraft ``n``."""
    for k in range(4):
        _set3_rows(y, GUID + 3 * k, n, g[k])


@jit_inline
def _finish(y, n, cfg, ix, obs):
    """Observation entries of the guidance, the previous action, the actuator's and the integral; reward and diagnostics.

    The actuator's kernel set the control and action-rate costs and the out-of-range flag (0 at reset); a step that
    left the accurate range is rewarded ``cfg[C_TERMINAL_REWARD]``.
    """
    sigma_BR, omega_BR_B = _get3_rows(y, G_SIGMA_BR, n), _get3_rows(y, G_OMEGA_BR_B, n)
    omega_RN_B, domega_RN_B = _get3_rows(y, G_OMEGA_RN_B, n), _get3_rows(y, G_DOMEGA_RN_B, n)
    _encode_into(obs, n, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B, cfg[C_RATE_SCALE], cfg[C_ACCEL_SCALE], ix[I_OBS_MODE])
    nav = cfg[C_NAV] > 0.0
    if nav:  # the reward and the diagnostics use the true errors (envs.uncertainty)
        k = ix[I_NAV_Y]
        true_angle = _mrp_principal_angle(_get3_rows(y, k + NY_TRUE_SIGMA_BR, n))
        true_rate = _norm(_get3_rows(y, k + NY_TRUE_OMEGA_BR, n))
    else:  # the message's errors are the true ones
        true_angle = _mrp_principal_angle(sigma_BR)
        true_rate = _norm(omega_BR_B)
    phi = true_angle if y[REF_VALID, n] > 0.0 else math.pi
    y[R_ATT, n] = cfg[C_W_ATT] * (phi / math.pi) ** cfg[C_EXPONENT]
    y[R_RATE, n] = cfg[C_W_RATE] * min(true_rate / cfg[C_RATE_SCALE], 1.0)
    y[REWARD, n] = cfg[C_TERMINAL_REWARD] if y[OUT_OF_RANGE, n] > 0.0 else -(y[R_ATT, n] + y[R_RATE, n] + y[R_CTRL, n] + y[R_DU, n])
    k = ix[I_OBS_ACTION]
    if k >= 0:
        a = ix[I_ACTION_Y]
        for i in range(ix[I_ACTION_DIM]):
            obs[n, k + i] = y[a + i, n]
    k = ix[I_OBS_ACTUATOR]
    if k >= 0:  # the actuator's entries (wheels: speeds over their nominal limits), clipped to [-1, 1]
        a = ix[I_ACT_OBS_Y]
        for i in range(ix[I_ACT_OBS_SIZE]):
            obs[n, k + i] = min(max(y[a + i, n] * cfg[C_ACT_OBS_SCALE + i], -1.0), 1.0)
    k = ix[I_OBS_INTEGRAL]
    if k >= 0:
        # conditional integration: sigma_BR accumulates while the error is inside the gate (and the
        # reference valid), and the integral restarts from zero outside it, so a slew never winds it up
        angle = _mrp_principal_angle(sigma_BR) if nav else true_angle  # the navigated error's, as the observation's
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
    """Zero time, step count, torque, costs and integral of spacecraft ``n`` at reset (the core zeroes the actuator's rows)."""
    y[TIME, n] = 0.0
    y[R_DU, n] = 0.0
    y[R_CTRL, n] = 0.0
    y[OUT_OF_RANGE, n] = 0.0
    for i in range(3):
        y[INTEGRAL + i, n] = 0.0
    steps[n] = 0
    for i in range(3):
        y[TORQUE + i, n] = 0.0
