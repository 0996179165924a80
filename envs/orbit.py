"""Two-body (Keplerian) orbit propagation, decoupled from the attitude dynamics.

The spacecraft position ``r_BN_N`` [m] and velocity ``v_BN_N`` [m/s] relative to
the attracting body (gravitational parameter ``mu`` [m^3/s^2]) obey
``d^2 r/dt^2 = -mu r / |r|^3``. The attitude has no effect on the orbit, so the
env propagates the orbit on its own and hands the position to the
gravity-gradient torque of ``envs.dynamics``.

Method (Vallado, *Fundamentals of Astrodynamics and Applications*, alg. 8;
Curtis, *Orbital Mechanics for Engineering Students*, sec. 3.7): the universal
Kepler equation in the universal anomaly ``chi`` [m^1/2], with ``alpha = 2/|r0| -
|v0|^2/mu`` [1/m] and ``z = alpha chi^2``,

    sqrt(mu) t = (r0 . v0)/sqrt(mu) chi^2 C(z) + (1 - alpha |r0|) chi^3 S(z) + |r0| chi,

is solved by Newton's method safeguarded by bisection (its derivative is
``|r| > 0``, so the root is unique and bracketed by ``[0, 2 pi / sqrt(alpha)]``),
then the Lagrange coefficients give ``r = f r0 + g v0``, ``v = fdot r0 + gdot v0``.
The formulation has no singularity at ``e = 0`` or ``i = 0``. Only elliptic orbits
are supported (``alpha > 0``): the duration is first reduced modulo the period,
so any duration is as accurate as one under a period (~1e-12 relative). A
hyperbolic or parabolic state is refused with a ``ValueError``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _add, _dot, _matmul, _matTvec, _Mi, _norm, _put, _scale, _vec
from attitude_gym.guidance.validation import as_finite_scalar, as_positive_scalar, as_vector3

__all__ = ["OrbitSampler", "elements_to_rv", "kepler_propagate"]

Array = NDArray[np.float64]

_MAX_ITER = 100
# 2 pi (1 - 1e-4): ``duration sqrt(mu) alpha^1.5`` below it is a duration under one period whatever the round-off,
# for which ``duration % period`` is ``duration`` exactly.
_ONE_PERIOD_SAFE = 2.0 * math.pi * (1.0 - 1e-4)
# |z| below this uses the Stumpff series (the closed forms lose digits near z = 0).
_SERIES_Z = 0.1


# Series coefficients of C(z) = sum_k (-z)^k / (2k+2)! and S(z) = sum_k (-z)^k / (2k+3)!, k = 0..7
# (truncation error < 1e-23 at z = 0.1), evaluated by Horner's rule with no division.
_C_SERIES = tuple(float((-1) ** k / math.factorial(2 * k + 2)) for k in range(8))
_S_SERIES = tuple(float((-1) ** k / math.factorial(2 * k + 3)) for k in range(8))


@jit
def _stumpff(z):
    """Stumpff functions ``C(z) = (1 - cos sqrt z)/z`` and ``S(z) = (sqrt z - sin sqrt z)/sqrt(z)^3``, z >= 0."""
    if z >= _SERIES_Z:
        sq = math.sqrt(z)
        return (1.0 - math.cos(sq)) / z, (sq - math.sin(sq)) / (z * sq)
    c, s = _C_SERIES[7], _S_SERIES[7]
    for k in range(6, -1, -1):
        c = c * z + _C_SERIES[k]
        s = s * z + _S_SERIES[k]
    return c, s


@jit_inline
def _kepler_propagate(r0, v0, mu, duration):
    """Kernel: elliptic two-body propagation of one state (3-tuples) by ``duration`` [s]; returns ``(r, v)``."""
    sqmu = math.sqrt(mu)
    r0n = _norm(r0)
    rv = _dot(r0, v0) / sqmu
    alpha = 2.0 / r0n - _dot(v0, v0) / mu
    if duration > 0.0 and duration * sqmu * (alpha * math.sqrt(alpha)) < _ONE_PERIOD_SAFE:
        t = duration  # duration % period itself, without the power and the modulo (an env step is far under a period)
    else:
        t = duration % (2.0 * math.pi / (sqmu * alpha**1.5))  # in [0, period), as numpy's mod
    target = sqmu * t
    lo = 0.0
    hi = 2.0 * math.pi / math.sqrt(alpha)
    tol = 1e-14 * hi  # round-off of F is ~1e-16 of the full-orbit anomaly
    rdot = rv * sqmu / r0n  # d|r|/dt [m/s]
    chi = min(max(sqmu * t / r0n * (1.0 - 0.5 * rdot * t / r0n), lo), hi)  # second order in t, exact for a circular orbit
    last_step = hi
    for _ in range(_MAX_ITER):
        z = alpha * chi * chi
        c, s = _stumpff(z)
        F = rv * chi * chi * c + (1.0 - alpha * r0n) * chi**3 * s + r0n * chi - target
        dF = rv * chi * (1.0 - z * s) + (1.0 - alpha * r0n) * chi * chi * c + r0n  # = |r(chi)| > 0
        if F < 0.0:
            lo = chi
        if F > 0.0:
            hi = chi
        if F == 0.0:
            break
        # Newton, or bisection where Newton leaves the bracket or converges slower than it (rtsafe).
        newton = chi - F / dF
        bisect = newton < lo or newton > hi or abs(2.0 * F) > abs(last_step * dF)
        new = 0.5 * (lo + hi) if bisect else newton
        last_step = abs(new - chi)
        chi = new
        if last_step <= tol or hi - lo <= tol:
            break
    z = alpha * chi * chi
    c, s = _stumpff(z)
    f = 1.0 - chi * chi / r0n * c
    g = t - chi**3 / sqmu * s
    r = _add(_scale(f, r0), _scale(g, v0))
    rn = _norm(r)
    fdot = sqmu / (rn * r0n) * chi * (z * s - 1.0)
    gdot = 1.0 - chi * chi / rn * c
    return r, _add(_scale(fdot, r0), _scale(gdot, v0))


@jit
def _batch_kepler_propagate(r, v, mu, duration):
    """``_kepler_propagate`` over (N, 3) arrays, in place."""
    for n in range(r.shape[0]):
        rn, vn = _kepler_propagate(_vec(r[n]), _vec(v[n]), mu, duration)
        _put(r[n], rn)
        _put(v[n], vn)


@jit
def _elements_to_rv(mu, a, e, i, raan, argp, f):
    """Kernel: ``(r_BN_N, v_BN_N)`` of one elliptic orbit, ``[PN] = M3(argp) M1(i) M3(raan)``."""
    p = a * (1.0 - e * e)
    cf, sf = math.cos(f), math.sin(f)
    rn = p / (1.0 + e * cf)
    k = math.sqrt(mu / p)
    PN = _matmul(_matmul(_Mi(argp, 2), _Mi(i, 0)), _Mi(raan, 2))
    return _matTvec(PN, (rn * cf, rn * sf, 0.0)), _matTvec(PN, (k * -sf, k * (e + cf), 0.0))


@jit
def _batch_elements_to_rv(mu, a, e, i, raan, argp, f, r, v):
    for n in range(a.shape[0]):
        rn, vn = _elements_to_rv(mu, a[n], e[n], i[n], raan[n], argp[n], f[n])
        _put(r[n], rn)
        _put(v[n], vn)


@jit
def _orbit_from_uniforms(u, k, mu, body_radius, altitude_low, altitude_high, max_eccentricity):
    """Kernel: the orbit of ``OrbitSampler`` from the six uniform numbers ``u[k:k+6]`` in [0, 1).

    The arithmetic is that of ``Generator.uniform(low, high)``, ``low + (high - low) u``.
    """
    a = body_radius + (altitude_low + (altitude_high - altitude_low) * u[k])
    e = 0.0 + max_eccentricity * u[k + 1]
    incl = math.acos(-1.0 + 2.0 * u[k + 2])  # orbit normal uniform on the sphere
    two_pi = 2.0 * math.pi
    return _elements_to_rv(mu, a, e, incl, 0.0 + two_pi * u[k + 3], 0.0 + two_pi * u[k + 4], 0.0 + two_pi * u[k + 5])


def kepler_propagate(r_BN_N: ArrayLike, v_BN_N: ArrayLike, mu: float, duration: float) -> tuple[Array, Array]:
    """Propagate elliptic two-body orbits by ``duration``.

    Args:
        r_BN_N: position [m] relative to the attracting body, inertial components, (3,) or (N, 3).
        v_BN_N: velocity [m/s], same shape.
        mu: gravitational parameter [m^3/s^2] > 0.
        duration: time [s]; negative propagates backwards.

    Returns:
        ``(r_BN_N, v_BN_N)`` after ``duration``, shapes as the input.

    Raises:
        ValueError: on bad shapes, non-finite values, ``mu <= 0``, ``r = 0``, or a
            hyperbolic / parabolic (non-elliptic) state.
    """
    r = as_vector3(r_BN_N, "r_BN_N")
    v = as_vector3(v_BN_N, "v_BN_N")
    if r.shape != v.shape:
        raise ValueError(f"r_BN_N has shape {r.shape} but v_BN_N has shape {v.shape}; they must match.")
    mu = as_positive_scalar(mu, "mu")
    duration = as_finite_scalar(duration, "duration")
    r2, v2 = r.reshape(-1, 3), v.reshape(-1, 3)
    rn = np.linalg.norm(r2, axis=-1)
    if np.any(rn == 0.0):
        raise ValueError("r_BN_N must be non-zero: a spacecraft at the body's centre has no orbit.")
    energy = 0.5 * np.einsum("ij,ij->i", v2, v2) - mu / rn
    if not np.all(energy < 0.0):  # a NaN energy (overflowed r, v) fails too
        k = int(np.flatnonzero(~(energy < 0.0))[0])
        raise ValueError(
            f"r_BN_N, v_BN_N (index {k}) is a hyperbolic or parabolic orbit (specific energy {energy[k]:.6g} J/kg >= 0); "
            "only elliptic orbits are supported."
        )
    r_out, v_out = np.array(r2), np.array(v2)
    _batch_kepler_propagate(r_out, v_out, mu, duration)
    return r_out.reshape(r.shape), v_out.reshape(v.shape)


def elements_to_rv(
    mu: float, a: ArrayLike, e: ArrayLike, i: ArrayLike, raan: ArrayLike, argp: ArrayLike, f: ArrayLike
) -> tuple[Array, Array]:
    """Position and velocity of elliptic orbits from classical orbital elements.

    ``r_BN_N = [PN]^T r_P`` with the perifocal frame P rotated from N by the 3-1-3
    angles ``(raan, i, argp)``: ``[PN] = M3(argp) M1(i) M3(raan)``. Each element
    may be a scalar or an array of shape (N,); they broadcast together.

    Args:
        mu: gravitational parameter [m^3/s^2] > 0.
        a: semi-major axis [m] > 0.
        e: eccentricity, 0 <= e < 1.
        i: inclination [rad].
        raan: right ascension of the ascending node [rad].
        argp: argument of periapsis [rad].
        f: true anomaly [rad].

    Returns:
        ``(r_BN_N [m], v_BN_N [m/s])``, shape (3,) if every element is a scalar, else (N, 3).

    Raises:
        ValueError: naming the element that is non-finite, of the wrong shape or out of range.
    """
    mu = as_positive_scalar(mu, "mu")
    named = {"a": a, "e": e, "i": i, "raan": raan, "argp": argp, "f": f}
    arrs = {}
    for name, value in named.items():
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond float64's range
            raise ValueError(f"{name} must be a number or a 1-D array of numbers, got {value!r}.") from exc
        if arr.ndim > 1 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite scalar or 1-D array, got {value!r}.")
        arrs[name] = arr
    try:
        b = np.broadcast_arrays(*arrs.values())
    except ValueError as exc:
        shapes = {k: v.shape for k, v in arrs.items()}
        raise ValueError(f"the orbital elements must be scalars or arrays of one length N, got shapes {shapes}.") from exc
    a_, e_, i_, raan_, argp_, f_ = b
    if not np.all(a_ > 0.0):
        raise ValueError(f"a must be positive [m] (elliptic orbits only), got {arrs['a']!r}.")
    if not np.all((e_ >= 0.0) & (e_ < 1.0)):
        raise ValueError(f"e must satisfy 0 <= e < 1 (elliptic orbits only), got {arrs['e']!r}.")
    flat = [np.ascontiguousarray(x.reshape(-1)) for x in (a_, e_, i_, raan_, argp_, f_)]
    r, v = np.empty((flat[0].shape[0], 3)), np.empty((flat[0].shape[0], 3))
    _batch_elements_to_rv(mu, flat[0], flat[1], flat[2], flat[3], flat[4], flat[5], r, v)
    return r.reshape((*a_.shape, 3)), v.reshape((*a_.shape, 3))


#: highest accepted orbit altitude [m] (a million km: beyond it a body's gravity no longer dominates)
MAX_ALTITUDE = 1e9


class OrbitSampler:
    """Random elliptic orbits about a spherical body, for env resets.

    Semi-major axis ``R + U(low, high)``, eccentricity ``U(0, max_eccentricity)``,
    orbit normal uniform on the sphere, node, periapsis argument and true anomaly
    ``U(0, 2 pi)``. Every orbit's periapsis stays at least 100 km above the surface.

    Args:
        mu: gravitational parameter [m^3/s^2] > 0.
        body_radius: radius of the body [m] > 0.
        altitude_range: ``(low, high)`` altitude of the semi-major axis above the surface [m], ``0 < low <= high <= 1e9``.
        max_eccentricity: largest eccentricity, in [0, 1).
    """

    MIN_PERIAPSIS_ALTITUDE = 100e3  # [m]

    def __init__(self, mu: float, body_radius: float, altitude_range: tuple[float, float], max_eccentricity: float) -> None:
        self.mu = as_positive_scalar(mu, "mu")
        self.body_radius = as_positive_scalar(body_radius, "body_radius")
        try:
            lo, hi = (float(x) for x in altitude_range)
        except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float64's range
            raise ValueError(f"altitude_range must be a pair (low, high) of altitudes [m], got {altitude_range!r}.") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo <= hi <= MAX_ALTITUDE):
            raise ValueError(f"altitude_range must satisfy 0 < low <= high <= {MAX_ALTITUDE:g} m, got {altitude_range!r}.")
        e_max = as_finite_scalar(max_eccentricity, "max_eccentricity")
        if not 0.0 <= e_max < 1.0:
            raise ValueError(f"max_eccentricity must be in [0, 1), got {e_max}.")
        periapsis_altitude = (self.body_radius + lo) * (1.0 - e_max) - self.body_radius
        if not periapsis_altitude >= self.MIN_PERIAPSIS_ALTITUDE:
            raise ValueError(
                f"altitude_range low = {lo:.0f} m with max_eccentricity = {e_max} puts the periapsis at "
                f"{periapsis_altitude / 1e3:.0f} km altitude (below 100 km); raise the altitude or lower the eccentricity."
            )
        self.altitude_range, self.max_eccentricity = (lo, hi), e_max

    #: how many uniform numbers one orbit takes
    N_UNIFORMS = 6

    @property
    def constants(self) -> tuple[float, float, float, float, float]:
        """``(mu, body_radius, altitude_low, altitude_high, max_eccentricity)`` as ``_orbit_from_uniforms`` takes them."""
        return (self.mu, self.body_radius, *self.altitude_range, self.max_eccentricity)

    def sample(self, rng: np.random.Generator) -> tuple[Array, Array]:
        """``(r_BN_N [m], v_BN_N [m/s])`` of one random orbit, drawn from ``rng`` (six uniform numbers)."""
        r, v = _orbit_from_uniforms(rng.random(self.N_UNIFORMS), 0, *self.constants)
        return np.array(r), np.array(v)
