"""A spiral search scan for opNavPoint's search mode: a reference rate whose boresight path covers the sphere.

The memo's search mode (opNavPoint, no heading) commands a constant body-fixed rate. Rotating
at a constant rate about a body axis is rotating about a fixed inertial axis, so the boresight
sweeps one circle of the sky, and a camera with a finite field of view finds the planet only if it
lies near that circle. This module gives the search mode a time-varying reference rate instead,
under which the boresight ``b`` (a unit vector in B) traces a spherical spiral that covers every
direction.

The scan is a spherical spiral about an axis ``a``, ``beta(psi)`` in polar angle against the
azimuth ``psi``, traversed by the boresight ``b`` (a unit vector in B) at the constant speed ``v``
[rad/s]. Its pitch ``beta' = c m(psi)``, ``c = s / (2 pi)``, puts successive turns ``s`` [rad]
apart; ``m`` ramps from 0 to 1 over the first turn and back to 0 over the last (a smoothstep),
so that the path begins with a closed turn around ``a`` at ``beta_0 = s / 2`` and ends with one
around ``-a``: the caps are covered too (a spiral of constant pitch leaves a gap of ``~0.75 s``
beside each of its ends). A curve on the sphere is fixed, up to a rotation, by its geodesic
curvature along its length, so the body needs neither ``a`` nor its attitude: it moves the
boresight at speed ``v`` along ``e_1 x b`` (``e_1`` a body unit vector normal to ``b``) and spins
about ``b`` at ``v kappa_g``, which turns the path at the spiral's geodesic curvature::

    kappa_g     = (cos(beta) (2 beta'^2 + sin^2(beta)) - beta'' sin(beta)) / (beta'^2 + sin^2(beta))^(3/2)
    omega_RN_B  = v (e_1 + kappa_g(tau) b),       domega_RN_B = v (d kappa_g / d tau) b
    tau(psi)    = (1 / v) int_0^psi sqrt(beta'^2 + sin^2(beta)) dpsi

at time ``tau`` [s] since the search began (``kappa_g = cot(beta)`` on a circle, ``beta' = 0``).
``kappa_g(tau)`` and its rate are tabulated at construction and interpolated. The path reaches
``pi - beta_0`` after the coverage time ``T`` (about ``4 pi cos(beta_0) / (v s)`` plus the two end
turns), after which it starts again (``tau`` modulo ``T``). A camera of full field of view ``fov``
sees every direction within ``fov / 2`` of the path, so the scan covers the sphere when
``s < fov``, with ``fov - s`` of overlap between turns to absorb the tracking error and the
planet's own motion.

The scan is kinematic: it says how the reference turns, and a controller tracks it (with
``sigma_BR = 0`` in search mode, tracking the rate is all there is). Near ``beta_0`` the spin
about the boresight is ``v cot(beta_0)`` (0.17 rad/s for ``v`` = 0.05 rad/s and ``s`` = 32 deg),
so the first turn is distorted while a torque-limited spacecraft spins up; the overlap covers it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.compiler import jit
from attitude_gym.guidance.validation import as_positive_scalar, as_vector3

__all__ = ["TABLE_SIZE", "SpiralScan"]


TABLE_SIZE = 512  # intervals of the tabulated curvature
#: The finest turn spacing [deg]: 1800 turns, still 100 of _spiral_tables' samples per turn (finer ones divide by zero).
MIN_SPACING_DEG = 0.1


@jit
def _spiral_rate(tau, speed, period, e1, b, kappa, dkappa):
    """Kernel: ``(omega_RN_B, domega_RN_B)`` at ``tau`` [s] since the search began, from the tables at ``T k / TABLE_SIZE``."""
    u = (tau % period) / period * (kappa.shape[0] - 1)
    i = min(int(u), kappa.shape[0] - 2)
    f = u - i
    k = kappa[i] + f * (kappa[i + 1] - kappa[i])
    dk = dkappa[i] + f * (dkappa[i + 1] - dkappa[i])
    w = (speed * (e1[0] + k * b[0]), speed * (e1[1] + k * b[1]), speed * (e1[2] + k * b[2]))
    dw = (speed * dk * b[0], speed * dk * b[1], speed * dk * b[2])
    return w, dw


def _smoothstep(x: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _spiral_tables(speed: float, spacing: float, n: int = 200_001) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """``(T [s], kappa_g, d kappa_g / d tau [1/s])``, the tables at ``TABLE_SIZE + 1`` equal steps of ``tau``."""
    beta_0, c = spacing / 2.0, spacing / (2.0 * math.pi)
    turn = 2.0 * math.pi
    total = (math.pi - 2.0 * beta_0) / c + turn  # the end ramps each lose half a turn of pitch
    psi = np.linspace(0.0, total, n)
    m = np.minimum(_smoothstep(psi / turn), _smoothstep((total - psi) / turn))
    dm = np.gradient(m, psi)
    d_beta = c * m
    beta = beta_0 + np.concatenate([[0.0], np.cumsum(0.5 * (d_beta[1:] + d_beta[:-1]) * np.diff(psi))])
    sb, cb = np.sin(beta), np.cos(beta)
    root = np.sqrt(d_beta**2 + sb**2)
    kappa = (cb * (2.0 * d_beta**2 + sb**2) - c * dm * sb) / root**3
    path = np.concatenate([[0.0], np.cumsum(0.5 * (root[1:] + root[:-1]) * np.diff(psi))])  # the boresight's path [rad]
    coverage_time = float(path[-1]) / speed  # a Python float: inf on overflow, no warning
    if not math.isfinite(coverage_time):
        raise ValueError(
            f"scan speed {speed:g} rad/s is too small: the scan's coverage time (path {path[-1]:.4g} rad / speed) overflows "
            f"a float; give a speed of at least {path[-1] / 1e300:.3g} rad/s."
        )
    tau = path * (coverage_time / path[-1])  # time along the path [s]
    dkappa = np.gradient(kappa, psi) * (speed / root)  # d kappa / d tau, with d tau / d psi = root / speed
    grid = np.linspace(0.0, coverage_time, TABLE_SIZE + 1)
    return coverage_time, np.interp(grid, tau, kappa), np.interp(grid, tau, dkappa)


class SpiralScan:
    """The spiral search scan (module docstring): reference rate and acceleration at a time since the search began.

    Args:
        boresight_B: the camera boresight ``b`` in body components (normalised here).
        speed: the boresight's speed over the sky ``v`` [rad/s], > 0.
        spacing_deg: the angle ``s`` between successive turns [deg], in [0.1, 180).
        sweep_axis_B: a body direction; ``e_1`` is its part normal to ``b`` (normalised). ``None``,
            or a direction along ``b``: the body axis least aligned with ``b``, made normal to it.
    """

    def __init__(self, boresight_B: ArrayLike, speed: float, spacing_deg: float, sweep_axis_B: ArrayLike | None = None) -> None:
        b = as_vector3(boresight_B, "boresight_B", batch=False)
        if not np.any(b):
            raise ValueError("boresight_B must be a non-zero vector.")
        self.b = b / np.linalg.norm(b)
        self.speed = as_positive_scalar(speed, "scan speed")
        spacing = as_positive_scalar(spacing_deg, "scan spacing_deg")
        if not MIN_SPACING_DEG <= spacing < 180.0:
            raise ValueError(f"scan spacing_deg must be in [{MIN_SPACING_DEG:g}, 180) degrees, got {spacing_deg!r}.")
        self.spacing = math.radians(spacing)
        e = np.zeros(3) if sweep_axis_B is None else as_vector3(sweep_axis_B, "sweep_axis_B", batch=False)
        norm = float(np.linalg.norm(e))
        e = e - (e @ self.b) * self.b
        if not np.linalg.norm(e) > 1e-9 * norm:  # none, or along the boresight
            e = np.eye(3)[int(np.argmin(np.abs(self.b)))]
            e = e - (e @ self.b) * self.b
        self.e1 = e / np.linalg.norm(e)
        self.start_angle = self.spacing / 2.0  # beta_0 [rad]
        self.coverage_time, self.kappa, self.dkappa = _spiral_tables(self.speed, self.spacing)  # T [s], tables

    @property
    def max_rate(self) -> float:
        """The largest reference rate ``v sqrt(1 + kappa_g^2)`` [rad/s] (at the start and end of each pass)."""
        return self.speed * math.hypot(1.0, float(np.abs(self.kappa).max()))

    def rate(self, tau: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(omega_RN_B [rad/s], domega_RN_B [rad/s^2])`` at ``tau`` [s] >= 0 since the search began."""
        tau = float(tau)
        if not math.isfinite(tau) or tau < 0.0:
            raise ValueError(f"tau must be a finite time >= 0 [s] since the search began, got {tau!r}.")
        w, dw = _spiral_rate(tau, self.speed, self.coverage_time, tuple(self.e1), tuple(self.b), self.kappa, self.dkappa)
        return np.array(w), np.array(dw)

    def constants(self) -> list[float]:
        """The kernel's constants, in order: speed, T, e_1 (3), b (3), the kappa_g and d kappa_g / d tau tables (TABLE_SIZE + 1 each)."""
        return [self.speed, self.coverage_time, *self.e1.tolist(), *self.b.tolist(), *self.kappa.tolist(), *self.dkappa.tolist()]

    def __repr__(self) -> str:
        return (
            f"SpiralScan(speed={self.speed:g} rad/s, spacing={math.degrees(self.spacing):g} deg, coverage_time={self.coverage_time:.1f} s)"
        )
