"""Rigid spacecraft attitude dynamics under a commanded body torque, or with reaction wheels.

Equations (Schaub and Junkins, *Analytical Mechanics of Space Systems*, 3rd ed.):

* Euler's equations about the centre of mass, in body components,
  ``[I] d(omega_BN_B)/dt = -[omega_BN_B~] [I] omega_BN_B + L_B``, with the
  full (non-diagonal) inertia tensor ``[I]`` [kg m^2], body rate ``omega_BN_B``
  [rad/s] and the total external torque ``L_B`` [N m] (ch. 4). They are evaluated as
  ``d(omega)/dt = [I]^-1 L_B - G(omega, omega)``: the gyroscopic term is a quadratic
  form in ``omega`` whose 18 coefficients depend on ``[I]`` only (computed once per
  call, or once per reset in the envs), which shortens the chain of dependent
  floating-point operations in every RK4 stage by a third.
* MRP kinematics ``d(sigma_BN)/dt = 1/4 [B(sigma_BN)] omega_BN_B`` (ch. 3),
  evaluated by ``guidance.kinematics._mrp_rate``; ``sigma_BN`` maps to ``[BN]``,
  which takes N-frame components into B-frame components.
* Total torque ``L_B = torque_B + extra_torque_B + L_gg``: the commanded torque, an
  optional constant disturbance, and the optional gravity-gradient torque
  ``L_gg = 3 mu / |r|^5 (r_B x [I] r_B)`` with ``r_B = [BN] r_BN_N`` (ch. 4),
  ``mu`` [m^3/s^2] and ``r_BN_N`` [m] the position relative to the attracting body.

Reaction wheels (``propagate_wheels``, the envs' ``actuator="wheels"``): Basilisk's ``ReactionWheelStateEffector``
with ``BalancedWheels`` at the centre of mass (no imbalance, friction or power limit). ``[I]`` is the whole
spacecraft's inertia about its centre of mass, wheels included: it is Basilisk's ``hub.IHubPntBc_B``, because a
balanced wheel contributes no mass properties of its own (``IEffPntB_B = 0``) and enters only through its spin
inertia ``Js_i`` (the wheel config's ``Js``) about its unit axis ``g_i`` (``gsHat_B``). With ``Omega_i`` the
wheel speed relative to the body (Basilisk's ``Omega`` state) and ``u_i`` its motor torque:

* ``H = [I] omega_BN_B + sum_i Js_i Omega_i g_i``, and ``dH/dt`` (in N) is the external torque alone;
* ``[M] d(omega)/dt = L_B - sum_i u_i g_i - omega x ([I] omega + sum_i Js_i Omega_i g_i)`` with
  ``[M] = [I] - sum_i Js_i g_i g_i^T`` (Basilisk's back-substitution ``matrixD``);
* ``dOmega_i/dt = u_i / Js_i - g_i . d(omega)/dt``.

The RK4 integrates ``(sigma, omega)`` with the wheels' absolute momentum ``p = sum_i Js_i (Omega_i + g_i . omega)
g_i``, for which ``omega x ([I] omega + h_w) = omega x [M] omega + omega x p`` and ``dp/dt = sum_i u_i g_i`` is
constant over an RK4 step, so ``p`` at a stage is exact and the gyroscopic term stays a quadratic form (of
``[M]``). The wheel speeds follow from the step's rate increment: RK4 is linear in their equations, so
``Omega_i + dt u_i / Js_i - g_i . delta_omega`` is exactly RK4's result. RK4 commutes with these linear changes
of variables, so only round-off separates this from Basilisk's own states (``tests/test_basilisk_wheels.py``:
6e-16 over 60 s). Commands are clipped at ``u_max``; the speed limit is Basilisk's ``ConfigureRWRequests``, run
once per integration step (task tick) with the speeds at the step's start: ``u_i = 0`` for the whole step if
``|Omega_i| >= Omega_max`` and ``Omega_i u_i >= 0``. A wheel can therefore overshoot its limit by one step's
worth of speed change.

Integration is the classical fixed-step RK4 on ``(sigma, omega)`` (the wheels' momentum and speeds follow exactly,
see ARCHITECTURE.md, "The dynamics"), the MRP mapped to its shadow set after every RK4 step as Basilisk's
``HubEffector::modifyStates`` does; the torques and ``r_BN_N`` are held over a call (zero-order hold), the
gravity-gradient torque re-evaluated at every stage. Every RK4 step must keep ``|omega_BN_B| dt <= MAX_RATE_DT`` (with wheels
``(|omega_BN_B| + nu) dt <= MAX_RATE_DT``, ``nu`` the nutation of the wheels' stored momentum, ``envs.stiffness``):
``propagate`` raises beyond it, the envs end the episode. ``propagate`` checks its arguments, then runs the
compiled batch kernel ``_batch_rk4_attitude`` (``_rk4_lanes``: LANES spacecraft at a time in SIMD lanes), the
same kernels the envs' step calls; a batch result equals the per-spacecraft results bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import (
    _add,
    _cross,
    _dot,
    _mat,
    _matvec,
    _mrp_rate,
    _mrp_shadow,
    _mrp_to_dcm,
    _put,
    _scale,
    _sub,
    _unit,
    _vec,
)
from attitude_gym.guidance.validation import as_matrix33, as_positive_scalar, as_vector3

__all__ = ["MAX_RATE_DT", "MOMENT_ROUNDOFF", "check_inertia", "propagate", "propagate_wheels", "wheel_mass_properties"]

Array = NDArray[np.float64]

# Relative tolerances of the inertia checks, as fractions of the largest entry /
# principal moment: round-off of a computed tensor passes, a modelling error does not.
# A flat plate has I3 = I1 + I2 exactly, so the triangle inequality needs slack too.
_SYMMETRY_TOL = 1e-9
_TRIANGLE_TOL = 1e-9
#: Absolute round-off of ``np.linalg.eigvalsh`` on a 3x3 tensor, as a fraction of its largest principal moment: the
#: error scales with the norm, not with each moment (a rotated 1e-4 : 1e5 : 1e5 body's smallest moment comes out
#: about 6e-12 kg m^2 off on some BLAS, 6e-8 of itself), so every check of a single moment allows this much.
MOMENT_ROUNDOFF = 64 * np.finfo(np.float64).eps
# |duration/dt - round(duration/dt)| allowed, relative to the number of steps
# (1.0/0.1 = 9.999999999999998 must count as 10 steps).
_STEP_COUNT_TOL = 1e-9

#: The RK4's accurate range [rad]: the rotation per step, ``|omega_BN_B| dt``, at most this. Measured at the
#: bound against 128 times finer steps, over 2000 random states for each of the inertias 10:9:7, 2:1.5:1,
#: 1:1:2 (a flat plate), 1:1000:999.5 and 1e-4:1e5:1e5 (the thinnest rod the accepted moments allow), torque-free
#: and braking: one RK4 step is off by at most 0.014 deg in attitude and 8e-5 in relative rate; ten steps (one
#: default control period, 286 deg turned) by at most 0.17 deg and 7e-4. The errors shrink as (|omega| dt)^4 (at
#: 0.25 rad: 0.005 deg per ten steps) and grow as fast beyond: at 1 rad ten steps are off by up to 7.6 deg, at
#: 3 rad by up to 180 deg, or NaN (``tests/test_reliability.py`` checks the figures at the bound).
MAX_RATE_DT = 0.5


# --------------------------------------------------------------------------- kernels
@jit
def _gyroscopic_coefficients(J, J_inv):
    """Coefficients of the gyroscopic acceleration ``[I]^-1 (omega x [I] omega)`` as a quadratic form.

    Returns 18 floats: for each component i, the coefficients of ``w0^2, w1^2, w2^2, w0 w1,
    w0 w2, w1 w2`` -- ``[I]^-1 (e_j x [I] e_j)`` and ``[I]^-1 (e_j x [I] e_k + e_k x [I] e_j)``.
    """
    e = (_unit(0), _unit(1), _unit(2))
    c00 = _matvec(J_inv, _cross(e[0], J[0]))  # [I] e_j is column j of [I] = row j (symmetric)
    c11 = _matvec(J_inv, _cross(e[1], J[1]))
    c22 = _matvec(J_inv, _cross(e[2], J[2]))
    c01 = _matvec(J_inv, _add(_cross(e[0], J[1]), _cross(e[1], J[0])))
    c02 = _matvec(J_inv, _add(_cross(e[0], J[2]), _cross(e[2], J[0])))
    c12 = _matvec(J_inv, _add(_cross(e[1], J[2]), _cross(e[2], J[1])))
    return (
        *(c00[0], c11[0], c22[0], c01[0], c02[0], c12[0]),
        *(c00[1], c11[1], c22[1], c01[1], c02[1], c12[1]),
        *(c00[2], c11[2], c22[2], c01[2], c02[2], c12[2]),
    )


@jit
def _gyroscopic(G, w):
    """``[I]^-1 (omega x [I] omega)`` from its coefficients, each sum as a tree (shorter dependency chains)."""
    q = (w[0] * w[0], w[1] * w[1], w[2] * w[2], w[0] * w[1], w[0] * w[2], w[1] * w[2])
    return (
        ((G[0] * q[0] + G[1] * q[1]) + (G[2] * q[2] + G[3] * q[3])) + (G[4] * q[4] + G[5] * q[5]),
        ((G[6] * q[0] + G[7] * q[1]) + (G[8] * q[2] + G[9] * q[3])) + (G[10] * q[4] + G[11] * q[5]),
        ((G[12] * q[0] + G[13] * q[1]) + (G[14] * q[2] + G[15] * q[3])) + (G[16] * q[4] + G[17] * q[5]),
    )


@jit
def _attitude_rhs(sigma, omega, accel, J, J_inv, G, r_BN_N, mu):
    """Time derivatives ``(d sigma/dt [1/s], d omega/dt [rad/s^2])`` of one spacecraft's state.

    ``accel = [I]^-1 L_B`` [rad/s^2] of the constant torque; the gravity-gradient torque is added per
    stage unless ``r_BN_N`` is None (a compile-time branch: numba compiles each case separately).
    """
    if r_BN_N is not None:
        r_B = _matvec(_mrp_to_dcm(sigma), r_BN_N)
        r2 = _dot(r_B, r_B)
        accel = _add(accel, _matvec(J_inv, _scale(3.0 * mu / (r2 * r2 * math.sqrt(r2)), _cross(r_B, _matvec(J, r_B)))))
    return _mrp_rate(sigma, omega), _sub(accel, _gyroscopic(G, omega))


@jit
def _rk4_combine(x, h, k1, k2, k3, k4):
    """``x + h (k1 + 2 k2 + 2 k3 + k4)``."""
    return (
        x[0] + h * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        x[2] + h * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
    )


# ----------------------------------------------------------- RK4 over lanes of spacecraft
# The integrator runs on up to LANES spacecraft at once, held component-major in a flat
# scratch array: component c of lane l is w[c * LANES + l]. Every loop over lanes then
# reads and writes memory at constant, disjoint offsets, which lets the compiler
# evaluate the scalar per-spacecraft formulas (_attitude_rhs, _rk4_combine, _mrp_shadow)
# for several spacecraft per SIMD instruction: 2.6 times faster than one at a time,
# with the same bits (the same IEEE operations in every lane).
LANES = 64
L_SIGMA, L_OMEGA, L_ACCEL, L_GYRO, L_K = 0, 3, 6, 9, 27  # rows; L_K: the four stages' (k_sigma, k_omega)
L_J, L_J_INV, L_R = 51, 60, 69  # inertia, its inverse and position: gravity gradient only
L_IN_RANGE = 72  # 1.0 while every RK4 step of the call ended with |omega| dt <= MAX_RATE_DT, else 0.0
LANE_ROWS = 73
# Reaction wheels only (rows after LANE_ROWS): the wheels' absolute momentum p = sum_i Js_i (Omega_i + g_i . omega) g_i
# at the start of the RK4 step [N m s], s = sum_i u_i g_i of the step [N m], the external torque [N m], [M]^-1
# [1/(kg m^2)], then W_STRIDE rows per wheel: speed Omega_i [rad/s], axis g_i (3), commanded torque [N m], speed
# limit [rad/s], 1/Js_i [1/(kg m^2)], the torque applied in this RK4 step [N m], and how many RK4 steps of the call
# applied the command (the others, stopped by the speed limit, applied zero): the mean is command * count / steps,
# exactly the command when no step was stopped.
L_P, L_S, L_LEXT, L_MINV, L_WHEEL = 73, 76, 79, 82, 91
W_OMEGA, W_AXIS, W_CMD, W_MAX_SPEED, W_INV_JS, W_APPLIED, W_APPLIED_SUM = 0, 1, 4, 5, 6, 7, 8
W_STRIDE = 9


# The wheel loops run over a number of wheel slots known at compile time (4, or 8 for 5 to 8 wheels; the slots
# beyond the wheels hold zeros and apply nothing): their rows are then constants, which lets the compiler prove
# the loops' loads and stores disjoint and evaluate them in SIMD (with a run-time wheel count it does not: 3.4x slower).
WHEEL_SLOTS_4, WHEEL_SLOTS_8 = (0,) * 4, (0,) * 8


@jit
def _wheel_slots(n_wheels):
    """Wheel slots of the lanes for ``n_wheels`` wheels: 4 or 8."""
    return 4 if n_wheels <= 4 else 8


@jit_inline
def _new_wheel_lanes(m, n_wheels):
    """``_new_lanes`` with the wheel rows of ``n_wheels`` wheels; the unused wheel slots are zero in every lane."""
    slots = _wheel_slots(n_wheels)
    w = _new_lanes_rows(m, L_WHEEL + W_STRIDE * slots)
    w[(L_WHEEL + W_STRIDE * n_wheels) * LANES :] = 0.0
    return w


@jit_inline
def _new_lanes(m):
    """Scratch for ``m`` spacecraft (m <= LANES): uninitialised, but the padding lanes of the sweep are zero."""
    return _new_lanes_rows(m, LANE_ROWS)


@jit
def _new_lanes_rows(m, rows):
    """``_new_lanes`` with ``rows`` rows (``wheel_lane_rows``)."""
    w = np.empty(rows * LANES)
    width = 1 if m == 1 else (8 if m <= 8 else LANES)
    if m < width:
        for row in range(rows):
            w[row * LANES + m : row * LANES + width] = 0.0
    return w


@jit
def _lane3(w, row, lane):
    return (w[row * LANES + lane], w[(row + 1) * LANES + lane], w[(row + 2) * LANES + lane])


@jit
def _set_lane3(w, row, lane, v):
    w[row * LANES + lane] = v[0]
    w[(row + 1) * LANES + lane] = v[1]
    w[(row + 2) * LANES + lane] = v[2]


@jit
def _lane_matrix(w, row, lane):
    return (_lane3(w, row, lane), _lane3(w, row + 3, lane), _lane3(w, row + 6, lane))


@jit
def _lane_gyro(w, lane):
    g = L_GYRO * LANES + lane
    return (
        *(w[g], w[g + LANES], w[g + 2 * LANES], w[g + 3 * LANES], w[g + 4 * LANES], w[g + 5 * LANES]),
        *(w[g + 6 * LANES], w[g + 7 * LANES], w[g + 8 * LANES], w[g + 9 * LANES], w[g + 10 * LANES], w[g + 11 * LANES]),
        *(w[g + 12 * LANES], w[g + 13 * LANES], w[g + 14 * LANES], w[g + 15 * LANES], w[g + 16 * LANES], w[g + 17 * LANES]),
    )


@jit
def _load_lane(w, lane, sigma, omega, torque, J, J_inv, G, r_BN_N):
    """Put one spacecraft in a lane: state, ``[I]^-1 L_B``, gyroscopic coefficients (and J, J^-1, r for gravity gradient)."""
    _load_lane_state(w, lane, sigma, omega, _matvec(J_inv, torque), G)
    if r_BN_N is not None:
        _load_lane_gravity(w, lane, J, J_inv, r_BN_N)


@jit_inline
def _load_lane_state(w, lane, sigma, omega, accel, G):
    """``_load_lane`` without gravity gradient, given ``accel = [I]^-1 L_B`` [rad/s^2]; inlined into the envs' step."""
    _load_lane_rates(w, lane, sigma, omega, accel)
    for k in range(18):
        w[(L_GYRO + k) * LANES + lane] = G[k]


@jit_inline
def _load_lane_rates(w, lane, sigma, omega, accel):
    """``_load_lane_state`` but the gyroscopic coefficients (set for every lane at once when all spacecraft share them)."""
    _set_lane3(w, L_SIGMA, lane, sigma)
    _set_lane3(w, L_OMEGA, lane, omega)
    _set_lane3(w, L_ACCEL, lane, accel)
    w[L_IN_RANGE * LANES + lane] = 1.0


@jit_inline
def _fill_row(w, row, value):
    """Row ``row`` of every lane set to ``value``: what every spacecraft of the block shares, in one sweep."""
    w[row * LANES : (row + 1) * LANES] = value


@jit_inline
def _load_lane_gravity(w, lane, J, J_inv, r_BN_N):
    """The gravity-gradient rows of a lane: ``[I]`` [kg m^2], ``[I]^-1`` and ``r_BN_N`` [m]."""
    for i in range(3):
        _set_lane3(w, L_J + 3 * i, lane, J[i])
        _set_lane3(w, L_J_INV + 3 * i, lane, J_inv[i])
    _set_lane3(w, L_R, lane, r_BN_N)


@jit_inline
def _load_wheel_lane(w, lane, external_torque, M_inv, momentum):
    """The wheel rows shared by all wheels of a lane: external torque [N m], ``[M]^-1``, wheel momentum ``p`` [N m s].

    Call after ``_load_lane`` (given ``[M]^-1`` as its inverse inertia and the gyroscopic coefficients of ``[M]``).
    """
    _load_wheel_momentum(w, lane, external_torque, momentum)
    for i in range(3):
        _set_lane3(w, L_MINV + 3 * i, lane, M_inv[i])


@jit_inline
def _load_wheel_momentum(w, lane, external_torque, momentum):
    """``_load_wheel_lane`` but ``[M]^-1`` (set for every lane at once when all spacecraft share it)."""
    _set_lane3(w, L_LEXT, lane, external_torque)
    _set_lane3(w, L_P, lane, momentum)


@jit_inline
def _load_wheel(w, lane, i, speed, axis, command, max_speed, inv_js):
    """Wheel ``i`` of a lane: speed [rad/s], unit axis, commanded motor torque [N m] (clipped), speed limit [rad/s], 1/Js."""
    _load_wheel_command(w, lane, i, speed, command)
    base = (L_WHEEL + W_STRIDE * i) * LANES + lane
    w[base + W_AXIS * LANES] = axis[0]
    w[base + (W_AXIS + 1) * LANES] = axis[1]
    w[base + (W_AXIS + 2) * LANES] = axis[2]
    w[base + W_MAX_SPEED * LANES] = max_speed
    w[base + W_INV_JS * LANES] = inv_js


@jit_inline
def _load_wheel_command(w, lane, i, speed, command):
    """``_load_wheel`` but the axis, speed limit and 1/Js (set for every lane at once when all spacecraft share them)."""
    base = (L_WHEEL + W_STRIDE * i) * LANES + lane
    w[base + W_OMEGA * LANES] = speed
    w[base + W_CMD * LANES] = command
    w[base + W_APPLIED * LANES] = 0.0
    w[base + W_APPLIED_SUM * LANES] = 0.0


@jit
def _wheel_value(w, i, k, lane):
    """Row ``k`` (``W_*``) of wheel ``i`` of a lane."""
    return w[(L_WHEEL + W_STRIDE * i + k) * LANES + lane]


# Lane counts as tuple types: ``range(len(lanes))`` is then a loop bound known at compile time,
# which is what lets the compiler vectorise the sweeps (a run-time bound does not, and neither
# does a loop body moved into a function of its own, so each sweep holds its body).
LANES_1, LANES_8, LANES_ALL = (0,), (0,) * 8, (0,) * LANES


@jit
def _rk4_stage(w, stage, h, mu, gravity_gradient, wheels, lanes):
    """Stage ``stage`` (0-3) of every lane: the derivatives at ``x + h k_{stage-1}``.

    ``gravity_gradient`` is None (no gravity gradient, pruned at compile time) or True. ``wheels`` is None
    (torque mode, pruned) or True: then the lanes hold ``[M]^-1`` and the gyroscopic coefficients of ``[M]``, and
    the wheels' momentum ``p + h s`` at the stage time adds ``-[M]^-1 (omega x p)``.
    """
    for lane in range(len(lanes)):
        sigma, omega = _lane3(w, L_SIGMA, lane), _lane3(w, L_OMEGA, lane)
        if stage > 0:
            prev = L_K + 6 * (stage - 1)
            sigma = _add(sigma, _scale(h, _lane3(w, prev, lane)))
            omega = _add(omega, _scale(h, _lane3(w, prev + 3, lane)))
        accel, G = _lane3(w, L_ACCEL, lane), _lane_gyro(w, lane)
        if gravity_gradient is None:
            k_sigma, k_omega = _attitude_rhs(sigma, omega, accel, None, None, G, None, mu)
        else:
            J, J_inv, r = _lane_matrix(w, L_J, lane), _lane_matrix(w, L_J_INV, lane), _lane3(w, L_R, lane)
            k_sigma, k_omega = _attitude_rhs(sigma, omega, accel, J, J_inv, G, r, mu)
        if wheels is not None:
            p = _add(_lane3(w, L_P, lane), _scale(h, _lane3(w, L_S, lane)))
            k_omega = _sub(k_omega, _matvec(_lane_matrix(w, L_MINV, lane), _cross(omega, p)))
        _set_lane3(w, L_K + 6 * stage, lane, k_sigma)
        _set_lane3(w, L_K + 6 * stage + 3, lane, k_omega)


@jit
def _wheel_step_torques(w, slots, lanes):
    """Start of an RK4 step: each wheel's applied torque, ``s = sum_i u_i g_i`` and ``[M]^-1 (L_ext - s)``.

    Basilisk's speed limit (``ConfigureRWRequests``, run at every integration step with the speeds at its start):
    a command that would spin a wheel at or beyond its limit further (``|Omega| >= Omega_max`` and
    ``Omega u >= 0``) is replaced by zero for the whole step.
    """
    for lane in range(len(lanes)):
        _set_lane3(w, L_S, lane, (0.0, 0.0, 0.0))
    for i in range(len(slots)):
        base = (L_WHEEL + W_STRIDE * i) * LANES
        for lane in range(len(lanes)):
            speed = w[base + W_OMEGA * LANES + lane]
            u = w[base + W_CMD * LANES + lane]
            stopped = (abs(speed) >= w[base + W_MAX_SPEED * LANES + lane]) & (speed * u >= 0.0)  # no short circuit: SIMD
            u = 0.0 if stopped else u
            w[base + W_APPLIED * LANES + lane] = u
            w[base + W_APPLIED_SUM * LANES + lane] += 0.0 if stopped else 1.0
            for c in range(3):
                w[(L_S + c) * LANES + lane] += u * w[base + (W_AXIS + c) * LANES + lane]
    for lane in range(len(lanes)):
        torque = _sub(_lane3(w, L_LEXT, lane), _lane3(w, L_S, lane))
        _set_lane3(w, L_ACCEL, lane, _matvec(_lane_matrix(w, L_MINV, lane), torque))


@jit
def _nutation_rate2(M_inv, p):
    """``nu^2 = p^T adj([M]^-1) p = p^T [M] p / det[M]`` [rad^2/s^2]: the nutation of wheel momentum ``p`` (``envs.stiffness``)."""
    a = M_inv
    c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1]
    c11 = a[0][0] * a[2][2] - a[0][2] * a[2][0]
    c22 = a[0][0] * a[1][1] - a[0][1] * a[1][0]
    c01 = a[0][2] * a[2][1] - a[0][1] * a[2][2]
    c02 = a[0][1] * a[1][2] - a[0][2] * a[1][1]
    c12 = a[0][2] * a[1][0] - a[0][0] * a[1][2]
    return c00 * p[0] * p[0] + c11 * p[1] * p[1] + c22 * p[2] * p[2] + 2.0 * (c01 * p[0] * p[1] + c02 * p[0] * p[2] + c12 * p[1] * p[2])


@jit
def _wheel_step_update(w, slots, dt, lanes):
    """End of an RK4 step: the wheel speeds and momentum from the step's rate increment (left in the k1 rate rows).

    RK4 is linear in the wheel-speed equations ``dOmega_i/dt = u_i / Js_i - g_i . d omega/dt``, so the RK4 result
    is exactly ``Omega_i + dt u_i / Js_i - g_i . delta_omega`` and ``p + dt s``. Then the accurate range with the
    wheels' nutation ``nu`` (``envs.stiffness``): a lane whose ``(|omega| + nu) dt`` exceeds ``MAX_RATE_DT`` is marked out.
    """
    for i in range(len(slots)):
        base = (L_WHEEL + W_STRIDE * i) * LANES
        for lane in range(len(lanes)):
            d = _lane3(w, L_K + 3, lane)
            g = (w[base + W_AXIS * LANES + lane], w[base + (W_AXIS + 1) * LANES + lane], w[base + (W_AXIS + 2) * LANES + lane])
            spin = dt * w[base + W_APPLIED * LANES + lane] * w[base + W_INV_JS * LANES + lane]
            w[base + W_OMEGA * LANES + lane] = w[base + W_OMEGA * LANES + lane] + (spin - _dot(g, d))
    max_rate = MAX_RATE_DT / dt
    for lane in range(len(lanes)):
        p = _add(_lane3(w, L_P, lane), _scale(dt, _lane3(w, L_S, lane)))
        _set_lane3(w, L_P, lane, p)
        omega = _lane3(w, L_OMEGA, lane)
        room = max_rate - math.sqrt(max(_nutation_rate2(_lane_matrix(w, L_MINV, lane), p), 0.0))
        f = L_IN_RANGE * LANES + lane
        w[f] = w[f] if (room >= 0.0) & (_dot(omega, omega) <= room * room) else 0.0  # no short circuit: SIMD; NaN fails


@jit
def _rk4_update_wheels(w, h6, max_rate2, lanes):
    """``_rk4_update`` that also leaves the rate increment ``h/6 (k1 + 2 k2 + 2 k3 + k4)`` in the k1 rate rows."""
    k = L_K
    for lane in range(len(lanes)):
        sigma = _rk4_combine(
            _lane3(w, L_SIGMA, lane), h6, _lane3(w, k, lane), _lane3(w, k + 6, lane), _lane3(w, k + 12, lane), _lane3(w, k + 18, lane)
        )
        d = _rk4_combine(
            (0.0, 0.0, 0.0), h6, _lane3(w, k + 3, lane), _lane3(w, k + 9, lane), _lane3(w, k + 15, lane), _lane3(w, k + 21, lane)
        )
        omega = _add(_lane3(w, L_OMEGA, lane), d)
        _set_lane3(w, L_SIGMA, lane, _mrp_shadow(sigma))
        _set_lane3(w, L_OMEGA, lane, omega)
        _set_lane3(w, k + 3, lane, d)
        f = L_IN_RANGE * LANES + lane
        w[f] = w[f] if _dot(omega, omega) <= max_rate2 else 0.0


@jit
def _rk4_update(w, h6, max_rate2, lanes):
    """``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` of every lane, then the MRP switch.

    A lane whose new rate has ``|omega|^2 > max_rate2`` (or is NaN) is marked out of the accurate
    range for the rest of the call (``L_IN_RANGE`` = 0); it goes on integrating, but its result is
    not to be used (only a flag, no branch: the lanes stay in SIMD).
    """
    k = L_K
    for lane in range(len(lanes)):
        sigma = _rk4_combine(
            _lane3(w, L_SIGMA, lane), h6, _lane3(w, k, lane), _lane3(w, k + 6, lane), _lane3(w, k + 12, lane), _lane3(w, k + 18, lane)
        )
        omega = _rk4_combine(
            _lane3(w, L_OMEGA, lane), h6, _lane3(w, k + 3, lane), _lane3(w, k + 9, lane), _lane3(w, k + 15, lane), _lane3(w, k + 21, lane)
        )
        _set_lane3(w, L_SIGMA, lane, _mrp_shadow(sigma))
        _set_lane3(w, L_OMEGA, lane, omega)
        f = L_IN_RANGE * LANES + lane
        w[f] = w[f] if _dot(omega, omega) <= max_rate2 else 0.0


@jit
def _rk4_steps(w, n_steps, dt, mu, gravity_gradient, wheels, lanes):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    max_rate = MAX_RATE_DT / dt
    max_rate2 = max_rate * max_rate
    for _ in range(n_steps):
        if wheels is not None:
            _wheel_step_torques(w, wheels, lanes)
        _rk4_stage(w, 0, 0.0, mu, gravity_gradient, wheels, lanes)
        _rk4_stage(w, 1, h2, mu, gravity_gradient, wheels, lanes)
        _rk4_stage(w, 2, h2, mu, gravity_gradient, wheels, lanes)
        _rk4_stage(w, 3, dt, mu, gravity_gradient, wheels, lanes)
        if wheels is None:
            _rk4_update(w, h6, max_rate2, lanes)
        else:
            _rk4_update_wheels(w, h6, max_rate2, lanes)
            _wheel_step_update(w, wheels, dt, lanes)


@jit
def _rk4_lanes_wheels(w, m, n_steps, dt, mu, gravity_gradient, n_wheels):
    """``_rk4_lanes`` with ``n_wheels`` reaction wheels per lane (scratch from ``_new_wheel_lanes``)."""
    if n_wheels <= 4:
        _rk4_wheel_lanes(w, m, n_steps, dt, mu, gravity_gradient, WHEEL_SLOTS_4)
    else:
        _rk4_wheel_lanes(w, m, n_steps, dt, mu, gravity_gradient, WHEEL_SLOTS_8)


@jit
def _rk4_wheel_lanes(w, m, n_steps, dt, mu, gravity_gradient, slots):
    if m == 1:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, slots, LANES_1)
    elif m <= 8:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, slots, LANES_8)
    else:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, slots, LANES_ALL)


@jit
def _rk4_lanes(w, m, n_steps, dt, mu, gravity_gradient):
    """Kernel: ``n_steps`` RK4 steps of ``dt`` [s], an MRP switch after each, on lanes ``0..m-1`` (m <= LANES).

    The torque is held constant (zero-order hold); ``gravity_gradient`` is None or True
    (then the lanes hold J, J^-1 and the position, and ``mu`` [m^3/s^2] is used). The
    sweep covers 1, 8 or all LANES lanes, so lanes ``m`` and above must hold finite
    values (zeros do); their results are ignored. A lane whose rate left the accurate range
    ``|omega| dt <= MAX_RATE_DT`` after any step has ``L_IN_RANGE`` 0 (``_in_range``): discard its state.
    """
    if m == 1:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, None, LANES_1)
    elif m <= 8:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, None, LANES_8)
    else:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, None, LANES_ALL)


@jit
def _in_range(w, lane):
    """Whether lane ``lane`` stayed in the RK4's accurate range through the last ``_rk4_lanes`` call."""
    return w[L_IN_RANGE * LANES + lane] > 0.0


@jit
def _batch_rk4_attitude(sigma, omega, torque, J, J_inv, n_steps, dt, r_BN_N, mu, gravity_gradient):
    """RK4 over (N, 3) / (N, 3, 3) arrays, LANES spacecraft at a time, in place on ``sigma`` and ``omega``.

    Returns the index of the first spacecraft that left the accurate range, or -1.
    """
    first_out = -1
    for start in range(0, sigma.shape[0], LANES):
        m = min(LANES, sigma.shape[0] - start)
        w = _new_lanes(m)
        for lane in range(m):
            n = start + lane
            Jn, J_inv_n = _mat(J[n]), _mat(J_inv[n])
            G = _gyroscopic_coefficients(Jn, J_inv_n)
            state = (_vec(sigma[n]), _vec(omega[n]), _vec(torque[n]), Jn, J_inv_n, G)
            if gravity_gradient:
                _load_lane(w, lane, *state, _vec(r_BN_N[n]))
            else:
                _load_lane(w, lane, *state, None)
        if gravity_gradient:
            _rk4_lanes(w, m, n_steps, dt, mu, True)
        else:
            _rk4_lanes(w, m, n_steps, dt, mu, None)
        for lane in range(m):
            _put(sigma[start + lane], _lane3(w, L_SIGMA, lane))
            _put(omega[start + lane], _lane3(w, L_OMEGA, lane))
            if first_out < 0 and not _in_range(w, lane):
                first_out = start + lane
    return first_out


@jit
def _wheel_momentum(omega, speeds, axes, js, n_wheels):
    """The wheels' absolute spin momentum ``sum_i Js_i (Omega_i + g_i . omega) g_i`` [N m s] (``axes`` (nw, 3) rows)."""
    p = (0.0, 0.0, 0.0)
    for i in range(n_wheels):
        g = (axes[i, 0], axes[i, 1], axes[i, 2])
        p = _add(p, _scale(js[i] * (speeds[i] + _dot(g, omega)), g))
    return p


@jit
def _batch_rk4_wheels(sigma, omega, speeds, commands, J, M_inv, G, axes, js, max_speed, external, n_steps, dt, applied):
    """RK4 of N spacecraft with reaction wheels, in place on ``sigma``, ``omega``, ``speeds``; mean applied torques to ``applied``.

    Returns the index of the first spacecraft that left the accurate range, or -1.
    """
    n_wheels = speeds.shape[1]
    first_out = -1
    for start in range(0, sigma.shape[0], LANES):
        m = min(LANES, sigma.shape[0] - start)
        w = _new_wheel_lanes(m, n_wheels)
        for lane in range(m):
            n = start + lane
            Gn = (
                *(G[n, 0], G[n, 1], G[n, 2], G[n, 3], G[n, 4], G[n, 5], G[n, 6], G[n, 7], G[n, 8]),
                *(G[n, 9], G[n, 10], G[n, 11], G[n, 12], G[n, 13], G[n, 14], G[n, 15], G[n, 16], G[n, 17]),
            )
            Mi = _mat(M_inv[n])
            _load_lane(w, lane, _vec(sigma[n]), _vec(omega[n]), (0.0, 0.0, 0.0), _mat(J[n]), Mi, Gn, None)
            momentum = _wheel_momentum(_vec(omega[n]), speeds[n], axes[n], js[n], n_wheels)
            _load_wheel_lane(w, lane, _vec(external[n]), Mi, momentum)
            for i in range(n_wheels):
                g = (axes[n, i, 0], axes[n, i, 1], axes[n, i, 2])
                _load_wheel(w, lane, i, speeds[n, i], g, commands[n, i], max_speed[n, i], 1.0 / js[n, i])
        _rk4_lanes_wheels(w, m, n_steps, dt, 0.0, None, n_wheels)
        for lane in range(m):
            n = start + lane
            _put(sigma[n], _lane3(w, L_SIGMA, lane))
            _put(omega[n], _lane3(w, L_OMEGA, lane))
            for i in range(n_wheels):
                speeds[n, i] = _wheel_value(w, i, W_OMEGA, lane)
                applied[n, i] = commands[n, i] * (_wheel_value(w, i, W_APPLIED_SUM, lane) / n_steps)
            if first_out < 0 and not _in_range(w, lane):
                first_out = n
    return first_out


@jit
def _gyroscopic_coefficient_rows(J, J_inv, out):
    """``_gyroscopic_coefficients`` of every (3, 3) row of ``J`` and ``J_inv`` (k, 3, 3) into ``out`` (k, 18)."""
    for n in range(J.shape[0]):
        G = _gyroscopic_coefficients(_mat(J[n]), _mat(J_inv[n]))
        for k in range(18):
            out[n, k] = G[k]


def gyroscopic_coefficient_rows(J: Array, J_inv: Array) -> Array:
    """The 18 gyroscopic coefficients (``_gyroscopic_coefficients``) of each of k inertias ``J`` [kg m^2] and inverses, (k, 18)."""
    out = np.empty((J.shape[0], 18))
    _gyroscopic_coefficient_rows(np.ascontiguousarray(J), np.ascontiguousarray(J_inv), out)
    return out


def wheel_mass_property_rows(inertia: Array, axes: Array, wheel_inertia: Array) -> tuple[Array, Array, Array]:
    """``wheel_mass_properties`` of k spacecraft at once: inertias (k, 3, 3), axes (k, nw, 3); ``[M]``, ``[M]^-1``, coefficients (k, 18)."""
    M = inertia - (np.swapaxes(axes, 1, 2) * wheel_inertia) @ axes
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    M_inv: Array = np.linalg.inv(M)  # type: ignore[assignment]  # numpy types inv as floating[Any]
    return M, M_inv, gyroscopic_coefficient_rows(M, M_inv)


def wheel_mass_properties(inertia: Array, axes: Array, wheel_inertia: Array) -> tuple[Array, Array, tuple[float, ...]]:
    """``[M] = [I] - sum Js g g^T`` [kg m^2], its inverse, and the gyroscopic coefficients of ``[M]^-1 (omega x [M] omega)``."""
    M, M_inv, G = wheel_mass_property_rows(np.asarray(inertia)[None], np.asarray(axes)[None], wheel_inertia)
    return M[0], M_inv[0], tuple(G[0].tolist())


def propagate_wheels(
    sigma_BN: ArrayLike,
    omega_BN_B: ArrayLike,
    wheel_speeds: ArrayLike,
    motor_torques: ArrayLike,
    inertia: ArrayLike,
    wheel_axes: ArrayLike,
    wheel_inertia: ArrayLike,
    duration: float,
    dt: float,
    *,
    wheel_max_torque: ArrayLike | None = None,
    wheel_max_speed: ArrayLike | None = None,
    extra_torque_B: ArrayLike | None = None,
) -> tuple[Array, Array, Array, Array]:
    """Propagate one spacecraft with reaction wheels over one control period, the motor torque commands held.

    The model (Basilisk's ``ReactionWheelStateEffector``, ``BalancedWheels``, see the module docstring): commands are
    clipped at ``wheel_max_torque``; at the start of every RK4 step a command that would spin a wheel at or beyond
    ``wheel_max_speed`` further is zeroed for that step.

    Args:
        sigma_BN: attitude MRPs of [BN], (3,).
        omega_BN_B: body rate [rad/s], (3,).
        wheel_speeds: wheel speeds Omega_i relative to the body [rad/s], (nw,).
        motor_torques: commanded motor torques u_i [N m], (nw,), held over ``duration``.
        inertia: the whole spacecraft's inertia [kg m^2] about its centre of mass, wheels included (3, 3).
        wheel_axes: unit spin axes in B (nw, 3) (normalised here).
        wheel_inertia: spin inertias Js [kg m^2], scalar or (nw,).
        duration: propagation time [s], a whole number of ``dt``.
        dt: RK4 step [s].
        wheel_max_torque: motor torque limit [N m], scalar or (nw,); None: no limit.
        wheel_max_speed: speed limit [rad/s], scalar or (nw,); None: no limit.
        extra_torque_B: constant external torque [N m], (3,).

    Returns:
        ``(sigma_BN, omega_BN_B, wheel_speeds, applied)``: the state after ``duration`` and each wheel's motor torque
        [N m] averaged over it (after clipping and the speed limit).
    """
    from attitude_gym.envs.wheels import check_wheel_axes

    sigma = as_vector3(sigma_BN, "sigma_BN", batch=False)
    omega = as_vector3(omega_BN_B, "omega_BN_B", batch=False)
    axes = check_wheel_axes(wheel_axes)
    nw = axes.shape[0]

    def per_wheel(x: ArrayLike | None, name: str, default: float) -> Array:
        arr = np.broadcast_to(np.asarray(default if x is None else x, dtype=np.float64), (nw,)).copy()
        if not np.all(np.isfinite(arr)) and x is not None and np.isfinite(default):
            raise ValueError(f"{name} must be finite, got {arr}.")
        return arr

    speeds = per_wheel(wheel_speeds, "wheel_speeds", 0.0)
    js = per_wheel(wheel_inertia, "wheel_inertia", 0.0)
    if np.any(js <= 0.0):
        raise ValueError(f"wheel_inertia must be positive, got {js}.")
    u_max = per_wheel(wheel_max_torque, "wheel_max_torque", np.inf)
    commands = np.clip(per_wheel(motor_torques, "motor_torques", 0.0), -u_max, u_max)
    max_speed = per_wheel(wheel_max_speed, "wheel_max_speed", np.inf)
    J = check_inertia(inertia, "inertia")
    _, M_inv, G = wheel_mass_properties(J, axes, js)
    n_steps = _whole_steps(as_positive_scalar(duration, "duration"), as_positive_scalar(dt, "dt"))
    extra = np.zeros(3) if extra_torque_B is None else as_vector3(extra_torque_B, "extra_torque_B", batch=False)
    s, o, w, applied = sigma[None].copy(), omega[None].copy(), speeds[None].copy(), np.zeros((1, nw))
    per_one = (commands[None], J[None], M_inv[None], np.array(G)[None], axes[None], js[None], max_speed[None], extra[None])
    first_out = _batch_rk4_wheels(s, o, w, *per_one, n_steps, dt, applied)
    if first_out >= 0:
        raise ValueError(
            f"the rate left the RK4's accurate range (|omega| + nu) dt <= {MAX_RATE_DT}, nu the nutation of the wheels' stored "
            "momentum (envs.stiffness): use a smaller dt, or slower or lighter wheels."
        )
    return s[0], o[0], w[0], applied[0]


def _whole_steps(duration: float, dt: float) -> int:
    """Number of ``dt`` steps in ``duration`` (both checked > 0); ``ValueError`` if not whole."""
    ratio = duration / dt
    n = round(ratio)
    if n < 1 or not abs(ratio - n) <= _STEP_COUNT_TOL * max(1.0, ratio):
        raise ValueError(f"duration ({duration} s) must be a whole number (>= 1) of steps dt ({dt} s), got duration/dt = {ratio!r}.")
    return int(n)


# ---------------------------------------------------------------------- public API
def check_inertia(inertia: ArrayLike, name: str = "inertia") -> Array:
    """Check that an inertia tensor is physical and return it as float64.

    A physical tensor is symmetric (to ``1e-9`` of its largest entry), positive
    definite, and its principal moments obey the triangle inequalities
    ``I1 + I2 >= I3`` (and permutations, to ``1e-9`` of the largest moment).

    Args:
        inertia: inertia tensor [kg m^2] about the centre of mass in body
            components, shape (3, 3), or a batch (N, 3, 3).
        name: argument name used in error messages.

    Returns:
        The tensor as a float64 array of the input shape.

    Raises:
        ValueError: naming ``name`` (and the batch index) and what is wrong.
    """
    J = as_matrix33(inertia, name)
    batch = J.reshape(-1, 3, 3)

    def where(k: int) -> str:
        return f"{name}[{k}]" if J.ndim == 3 else name

    scale = np.max(np.abs(batch), axis=(1, 2))
    asym = np.max(np.abs(batch - batch.transpose(0, 2, 1)), axis=(1, 2))
    bad = np.flatnonzero(~(asym <= _SYMMETRY_TOL * scale))  # written so that a NaN fails
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{where(k)} must be symmetric, but |I - I^T| reaches {asym[k]:.3g} kg m^2 (largest entry {scale[k]:.3g}).")
    moments = np.linalg.eigvalsh(batch)  # ascending principal moments
    bad = np.flatnonzero(~(moments[:, 0] > 0.0))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{where(k)} must be positive definite, but its principal moments are {moments[k]} kg m^2.")
    excess = moments[:, 2] - moments[:, 0] - moments[:, 1]
    bad = np.flatnonzero(~(excess <= _TRIANGLE_TOL * moments[:, 2]))  # relative to the largest moment, as eigvalsh's round-off
    if bad.size:
        k = int(bad[0])
        raise ValueError(
            f"{where(k)} is not a physical inertia: its principal moments {moments[k]} kg m^2 violate the "
            "triangle inequality I1 + I2 >= I3 (no mass distribution has them)."
        )
    return J


def _per_spacecraft(arr: Array, name: str, n: int | None, ndim_single: int) -> None:
    """Refuse a batched argument whose batch size differs from the state's (``n``)."""
    if arr.ndim > ndim_single and (n is None or arr.shape[0] != n):
        state = "a single (3,) state" if n is None else f"a batch of {n} states"
        raise ValueError(f"{name} has shape {arr.shape}, which does not fit {state}; give one value or one per spacecraft.")


def propagate(
    sigma_BN: ArrayLike,
    omega_BN_B: ArrayLike,
    torque_B: ArrayLike,
    inertia: ArrayLike,
    duration: float,
    dt: float,
    *,
    extra_torque_B: ArrayLike | None = None,
    r_BN_N: ArrayLike | None = None,
    mu: float | None = None,
) -> tuple[Array, Array]:
    """Propagate rigid-body attitude over one control period with the torque held constant.

    Args:
        sigma_BN: MRPs of [BN], shape (3,) or (N, 3); any finite set (|sigma| > 1 allowed).
        omega_BN_B: body rates [rad/s] of B relative to N in B components, same shape.
        torque_B: commanded body torque [N m], (3,) or (N, 3), held over ``duration``.
        inertia: inertia tensor [kg m^2] about the centre of mass in B, (3, 3) shared
            or (N, 3, 3) one per spacecraft; must pass ``check_inertia``.
        duration: propagation time [s] > 0, a whole number of ``dt``.
        dt: RK4 step [s] > 0.
        extra_torque_B: optional constant disturbance torque [N m], (3,) or (N, 3),
            added to ``torque_B``.
        r_BN_N: optional position [m] relative to the attracting body, (3,) or (N, 3),
            held constant over ``duration``; with ``mu`` it switches on the
            gravity-gradient torque. Off by default.
        mu: gravitational parameter [m^3/s^2] > 0 of the attracting body; give it
            together with ``r_BN_N``.

    Returns:
        ``(sigma_BN, omega_BN_B)`` after ``duration``, shapes as the input state,
        with ``|sigma_BN| <= 1``.

    Raises:
        ValueError: naming the offending argument; also when a rate is, or becomes during the
            propagation, larger than ``MAX_RATE_DT / dt`` (the RK4's accurate range): use a smaller ``dt``.
    """
    sigma = as_vector3(sigma_BN, "sigma_BN")
    omega = as_vector3(omega_BN_B, "omega_BN_B")
    if omega.shape != sigma.shape:
        raise ValueError(f"omega_BN_B has shape {omega.shape} but sigma_BN has shape {sigma.shape}; they must match.")
    n = None if sigma.ndim == 1 else sigma.shape[0]
    torque = as_vector3(torque_B, "torque_B")
    _per_spacecraft(torque, "torque_B", n, 1)
    J = check_inertia(inertia, "inertia")
    _per_spacecraft(J, "inertia", n, 2)
    duration = as_positive_scalar(duration, "duration")
    dt = as_positive_scalar(dt, "dt")
    n_steps = _whole_steps(duration, dt)
    if extra_torque_B is not None:
        extra = as_vector3(extra_torque_B, "extra_torque_B")
        _per_spacecraft(extra, "extra_torque_B", n, 1)
        torque = torque + extra
    r = None
    mu_value = 0.0
    if (r_BN_N is None) != (mu is None):
        missing = "mu" if mu is None else "r_BN_N"
        raise ValueError(f"the gravity-gradient torque needs both r_BN_N and mu; {missing} is missing.")
    if r_BN_N is not None:
        r = as_vector3(r_BN_N, "r_BN_N")
        _per_spacecraft(r, "r_BN_N", n, 1)
        if np.any(np.linalg.norm(r, axis=-1) == 0.0):
            raise ValueError("r_BN_N must be non-zero: the gravity-gradient torque is undefined at the body's centre.")
        mu_value = as_positive_scalar(mu, "mu")
    m = 1 if n is None else n
    sigma_out, omega_out = np.array(sigma.reshape(-1, 3)), np.array(omega.reshape(-1, 3))
    rates = np.linalg.norm(omega_out, axis=1)
    if not np.all(rates * dt <= MAX_RATE_DT):  # NaN fails
        k = int(np.argmax(~(rates * dt <= MAX_RATE_DT)))
        raise ValueError(
            f"omega_BN_B{'' if n is None else f'[{k}]'} has magnitude {rates[k]:.6g} rad/s, beyond the RK4's accurate range "
            f"|omega| dt <= {MAX_RATE_DT} ({MAX_RATE_DT / dt:.6g} rad/s for dt = {dt} s): use a smaller dt."
        )

    def per_spacecraft(x: Array, shape: tuple[int, ...]) -> Array:
        return np.ascontiguousarray(np.broadcast_to(x, (m, *shape)))

    first_out = _batch_rk4_attitude(
        sigma_out,
        omega_out,
        per_spacecraft(torque, (3,)),
        per_spacecraft(J, (3, 3)),
        per_spacecraft(np.linalg.inv(J).astype(np.float64, copy=False), (3, 3)),
        n_steps,
        dt,
        per_spacecraft(np.zeros(3) if r is None else r, (3,)),
        mu_value,
        r is not None,
    )
    if first_out >= 0:
        raise ValueError(
            f"the rate{'' if n is None else f' of spacecraft {first_out}'} grew beyond {MAX_RATE_DT / dt:.6g} rad/s during the "
            f"propagation, out of the RK4's accurate range |omega| dt <= {MAX_RATE_DT} for dt = {dt} s: use a smaller dt "
            "(or a shorter duration, or a smaller torque)."
        )
    return sigma_out.reshape(sigma.shape), omega_out.reshape(omega.shape)
