"""Rigid spacecraft attitude dynamics under a commanded body torque.

Equations (Schaub and Junkins, *Analytical Mechanics of Space Systems*, 3rd ed.):

* Euler's equations about the centre of mass, in body components,
  ``[I] d(omega_BN_B)/dt = -[omega_BN_B~] [I] omega_BN_B + L_B``, with the
  full (non-diagonal) inertia tensor ``[I]`` [kg m^2], body rate ``omega_BN_B``
  [rad/s] and the total external torque ``L_B`` [N m] (ch. 4).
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
from guidance.kinematics import _add, _cross, _dot, _mat, _matvec, _mrp_rate, _mrp_shadow, _mrp_to_dcm, _put, _scale, _sub, _vec

__all__ = ["check_inertia", "propagate"]

Array = NDArray[np.float64]

# Relative tolerances of the inertia checks, as fractions of the largest entry /
# principal moment: round-off of a computed tensor passes, a modelling error does not.
# A flat plate has I3 = I1 + I2 exactly, so the triangle inequality needs slack too.
_SYMMETRY_TOL = 1e-9
_TRIANGLE_TOL = 1e-9
# |duration/dt - round(duration/dt)| allowed, relative to the number of steps
# (1.0/0.1 = 9.999999999999998 must count as 10 steps).
_STEP_COUNT_TOL = 1e-9


# --------------------------------------------------------------------------- kernels
@jit
def _attitude_rhs(sigma, omega, torque, J, J_inv, r_BN_N, mu, gravity_gradient):
    """Time derivatives ``(d sigma/dt [1/s], d omega/dt [rad/s^2])`` of one spacecraft's state."""
    total = torque
    if gravity_gradient:
        r_B = _matvec(_mrp_to_dcm(sigma), r_BN_N)
        r2 = _dot(r_B, r_B)
        total = _add(total, _scale(3.0 * mu / (r2 * r2 * math.sqrt(r2)), _cross(r_B, _matvec(J, r_B))))
    return _mrp_rate(sigma, omega), _matvec(J_inv, _sub(total, _cross(omega, _matvec(J, omega))))


@jit
def _rk4_combine(x, h, k1, k2, k3, k4):
    """``x + h (k1 + 2 k2 + 2 k3 + k4)``."""
    return (
        x[0] + h * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        x[2] + h * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
    )


@jit
def _rk4_attitude(sigma, omega, torque, J, J_inv, n_steps, dt, r_BN_N, mu, gravity_gradient):
    """Kernel: ``n_steps`` RK4 steps of ``dt`` [s] with an MRP switch after each, for one spacecraft.

    Args:
        sigma: MRP ``sigma_BN``; omega: body rate ``omega_BN_B`` [rad/s]; 3-tuples.
        torque: total constant body torque ``L_B`` [N m].
        J, J_inv: inertia tensor [kg m^2] and its inverse, matrix tuples.
        n_steps: number of RK4 steps, >= 1; dt: RK4 step [s], > 0.
        r_BN_N: position [m] for the gravity-gradient torque, used when ``gravity_gradient``.
        mu: gravitational parameter [m^3/s^2] of the gravity-gradient torque.

    Returns:
        ``(sigma_BN, omega_BN_B)`` after ``n_steps * dt`` seconds, ``|sigma| <= 1``.
    """
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for _ in range(n_steps):
        k1s, k1w = _attitude_rhs(sigma, omega, torque, J, J_inv, r_BN_N, mu, gravity_gradient)
        k2s, k2w = _attitude_rhs(_add(sigma, _scale(h2, k1s)), _add(omega, _scale(h2, k1w)), torque, J, J_inv, r_BN_N, mu, gravity_gradient)
        k3s, k3w = _attitude_rhs(_add(sigma, _scale(h2, k2s)), _add(omega, _scale(h2, k2w)), torque, J, J_inv, r_BN_N, mu, gravity_gradient)
        k4s, k4w = _attitude_rhs(_add(sigma, _scale(dt, k3s)), _add(omega, _scale(dt, k3w)), torque, J, J_inv, r_BN_N, mu, gravity_gradient)
        sigma = _mrp_shadow(_rk4_combine(sigma, h6, k1s, k2s, k3s, k4s))
        omega = _rk4_combine(omega, h6, k1w, k2w, k3w, k4w)
    return sigma, omega


@jit
def _batch_rk4_attitude(sigma, omega, torque, J, J_inv, n_steps, dt, r_BN_N, mu, gravity_gradient):
    """``_rk4_attitude`` over (N, 3) / (N, 3, 3) arrays, in place on ``sigma`` and ``omega``."""
    for n in range(sigma.shape[0]):
        s, w = _rk4_attitude(
            _vec(sigma[n]), _vec(omega[n]), _vec(torque[n]), _mat(J[n]), _mat(J_inv[n]), n_steps, dt, _vec(r_BN_N[n]), mu, gravity_gradient
        )
        _put(sigma[n], s)
        _put(omega[n], w)


def _whole_steps(duration: float, dt: float) -> int:
    """Number of ``dt`` steps in ``duration`` (both checked > 0); ``ValueError`` if not whole."""
    ratio = duration / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > _STEP_COUNT_TOL * max(1.0, ratio):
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
    bad = np.flatnonzero(asym > _SYMMETRY_TOL * scale)
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{where(k)} must be symmetric, but |I - I^T| reaches {asym[k]:.3g} kg m^2 (largest entry {scale[k]:.3g}).")
    moments = np.linalg.eigvalsh(batch)  # ascending principal moments
    bad = np.flatnonzero(moments[:, 0] <= 0.0)
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"{where(k)} must be positive definite, but its principal moments are {moments[k]} kg m^2.")
    excess = moments[:, 2] - moments[:, 0] - moments[:, 1]
    bad = np.flatnonzero(excess > _TRIANGLE_TOL * moments[:, 2])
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
        ValueError: naming the offending argument.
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

    def per_spacecraft(x: Array, shape: tuple[int, ...]) -> Array:
        return np.ascontiguousarray(np.broadcast_to(x, (m, *shape)))

    _batch_rk4_attitude(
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
    return sigma_out.reshape(sigma.shape), omega_out.reshape(omega.shape)
