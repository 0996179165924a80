"""Rigid spacecraft attitude dynamics under a commanded body torque.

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

Decisions:

* Integration is the classical fixed-step RK4 on the six states ``(sigma, omega)``.
  After every RK4 step (never inside one) the MRP is mapped to its shadow set when
  ``|sigma| > 1`` -- exactly what Basilisk's ``HubEffector::modifyStates`` does
  after each integrator step, so results returned here always have ``|sigma| <= 1``.
  The MRP ODE is regular at ``|sigma| > 1``, so the RK4 stages need no switch.
* The commanded torque, the disturbance and ``r_BN_N`` are held constant over one
  call (zero-order hold over the control period). The gravity-gradient torque is
  re-evaluated at every RK4 stage with the stage attitude, but with the position
  frozen: in LEO the radius direction turns by ``n dt ~ 1e-3`` rad per 1 s period,
  which changes ``L_gg`` by the same relative amount. Propagate the orbit
  (``envs.orbit``) between calls to refresh ``r_BN_N``.
* Accurate range: every RK4 step must keep ``|omega_BN_B| dt <= MAX_RATE_DT`` (0.5 rad, measured
  below). The kernel flags a spacecraft whose rate ends any step beyond it (or is NaN) with a select,
  not a branch, so the SIMD lanes are kept; ``propagate`` then raises ``ValueError`` (so does a start
  beyond it), and the envs end the episode (``envs.core``). Subdividing the step instead would make the
  cost of a step unbounded (a body under constant torque spins up without limit).
* ``propagate`` checks everything and then runs the compiled kernel ``_rk4_attitude``
  (one spacecraft, tuples, no checks; ``guidance._jit``) over the batch. The envs
  call the same kernel from their fused step. ``propagate`` inverts the inertia once
  per call; the envs invert it once per reset and pass it.
* Validation: ``tests/test_basilisk_dynamics.py`` matches Basilisk's ``Spacecraft``
  hub (RK4, 0.1 s) driven by ``ExtForceTorque`` with the same zero-order hold to
  round-off (~5e-16) over 60 s of random torques, including MRP switches.
* Bit-for-bit batching: the kernel handles one spacecraft at a time, so every
  spacecraft of a batch goes through the same floating-point operations as a
  single one: a batch result equals the per-spacecraft results bit for bit, and
  ``k`` calls of ``duration`` equal one call of ``k * duration``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guidance._jit import jit
from guidance._validation import as_matrix33, as_positive_scalar, as_vector3
from guidance.kinematics import _add, _cross, _dot, _mat, _matvec, _mrp_rate, _mrp_shadow, _mrp_to_dcm, _put, _scale, _sub, _unit, _vec

__all__ = ["MAX_RATE_DT", "MOMENT_ROUNDOFF", "check_inertia", "propagate"]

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


@jit
def _new_lanes(m):
    """Scratch for ``m`` spacecraft (m <= LANES): uninitialised, but the padding lanes of the sweep are zero."""
    w = np.empty(LANE_ROWS * LANES)
    width = 1 if m == 1 else (8 if m <= 8 else LANES)
    if m < width:
        for row in range(LANE_ROWS):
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
    _set_lane3(w, L_SIGMA, lane, sigma)
    _set_lane3(w, L_OMEGA, lane, omega)
    _set_lane3(w, L_ACCEL, lane, _matvec(J_inv, torque))
    for k in range(18):
        w[(L_GYRO + k) * LANES + lane] = G[k]
    if r_BN_N is not None:
        for i in range(3):
            _set_lane3(w, L_J + 3 * i, lane, J[i])
            _set_lane3(w, L_J_INV + 3 * i, lane, J_inv[i])
        _set_lane3(w, L_R, lane, r_BN_N)
    w[L_IN_RANGE * LANES + lane] = 1.0


# Lane counts as tuple types: ``range(len(lanes))`` is then a loop bound known at compile time,
# which is what lets the compiler vectorise the sweeps (a run-time bound does not, and neither
# does a loop body moved into a function of its own, so each sweep holds its body).
LANES_1, LANES_8, LANES_ALL = (0,), (0,) * 8, (0,) * LANES


@jit
def _rk4_stage(w, stage, h, mu, gravity_gradient, lanes):
    """Stage ``stage`` (0-3) of every lane: the derivatives at ``x + h k_{stage-1}``.

    ``gravity_gradient`` is None (no gravity gradient, pruned at compile time) or True.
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
        _set_lane3(w, L_K + 6 * stage, lane, k_sigma)
        _set_lane3(w, L_K + 6 * stage + 3, lane, k_omega)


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
def _rk4_steps(w, n_steps, dt, mu, gravity_gradient, lanes):
    h2 = 0.5 * dt
    h6 = dt / 6.0
    max_rate = MAX_RATE_DT / dt
    max_rate2 = max_rate * max_rate
    for _ in range(n_steps):
        _rk4_stage(w, 0, 0.0, mu, gravity_gradient, lanes)
        _rk4_stage(w, 1, h2, mu, gravity_gradient, lanes)
        _rk4_stage(w, 2, h2, mu, gravity_gradient, lanes)
        _rk4_stage(w, 3, dt, mu, gravity_gradient, lanes)
        _rk4_update(w, h6, max_rate2, lanes)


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
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, LANES_1)
    elif m <= 8:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, LANES_8)
    else:
        _rk4_steps(w, n_steps, dt, mu, gravity_gradient, LANES_ALL)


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
        per_spacecraft(np.linalg.inv(J), (3, 3)),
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
