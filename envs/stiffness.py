"""The RK4's accurate range with reaction wheels: the nutation that stored wheel momentum adds, and its bound.

The fixed-step RK4 of ``envs.dynamics`` is accurate while every step turns the body by at most
``|omega_BN_B| dt <= MAX_RATE_DT`` (0.5 rad). With wheels that is not enough: momentum stored in the wheels
makes the body nutate, whatever the body rate. Linearising the wheel-mode Euler equation
``[M] d(omega)/dt = -omega x ([M] omega + p)`` (``envs.dynamics``; ``p`` [N m s] the wheels' absolute spin
momentum, held by the motor torques; ``[M] = [I] - sum Js g g^T`` [kg m^2]) about a slow body gives
``d(delta omega)/dt = [M]^-1 [p~] delta omega``, whose eigenvalues are ``0`` and ``+-i nu`` with

    nu^2 = p^T [M] p / det[M] = p^T adj([M]^-1) p,     nu <= |p| / lambda_min([M])   [rad/s]

(for ``[M] = diag(m1, m2, m3)`` and ``p`` along axis 3, ``nu = |p| / sqrt(m1 m2)``, the classical nutation of a
momentum-biased body). RK4 on a mode ``+-i nu`` is off per step by ``(nu dt)^6 / 72`` in amplitude (it damps the
wobble) and ``(nu dt)^5 / 120`` in phase: at ``nu dt = 0.5`` that is 1.1e-4 and 2.6e-4 rad, the size of the
body-rate errors measured at ``|omega| dt = 0.5`` (``envs.dynamics.MAX_RATE_DT``), and it grows as fast beyond
(at ``nu dt = 0.93``, a 6U CubeSat with default wheels at 0.1 s, the wobble is damped away in a few hundred
steps: ``tests/test_hardening.py``). The body rate and the nutation add, so the accurate range becomes

    (|omega_BN_B| + nu) dt <= MAX_RATE_DT.

Where it is applied:

* At run time, exactly: every RK4 step checks ``(|omega| + nu(p, [M]^-1)) dt`` with the step's end state
  (``envs.dynamics._wheel_step_update``); a step beyond it ends the episode (``out_of_range``, as a fast body
  does) and ``propagate_wheels`` raises.
* At construction, with the reachable momentum: ``|p|`` is at most ``h_max``, the largest
  ``|sum_i s_i Js_i Omega_max_i g_i|`` over the sign choices ``s_i = +-1`` (the momentum of every wheel at its
  speed limit, summed along the worst body axis: a convex function of the speeds peaks at a corner of their
  box), or ``sum_i Js_i Omega_max_i`` when misalignment may turn the axes anywhere; and ``lambda_min([M])`` at
  least ``lambda_low`` (``WheelConfig.smallest_moment_bound``: the inertia randomisation and misalignment
  included). A configuration whose ``h_max / lambda_low * dt`` exceeds ``LIMITS_NUTATION_DT`` (half the
  accurate range, the half the commanded and initial body rates leave free) is refused with the ``dt`` and the
  ``wheel_max_speed`` that would pass. The wheels' share ``Js_i g_i . omega`` of ``p`` (the body rate seen by the
  wheels) and the overshoot of a speed limit by one RK4 step are left out: they are the run-time check's.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.dynamics import MAX_RATE_DT
from attitude_gym.envs.uncertainty import Uncertainty
from attitude_gym.envs.wheels import WheelConfig

__all__ = ["LIMITS_NUTATION_DT", "check_wheel_configuration", "check_wheel_stiffness", "nutation_rate", "reachable_wheel_momentum"]

Array = NDArray[np.float64]

#: The share of the accurate range the wheels' reachable nutation may take at construction, ``nu_max dt`` [rad]:
#: half of ``MAX_RATE_DT``, the other half left to the body rates (whose commands and initial draws take at most
#: half as well, ``envs.core.LIMITS["commanded_rate_dt"]``).
LIMITS_NUTATION_DT = MAX_RATE_DT / 2.0


def nutation_rate(M: Array, momentum: Array) -> float:
    """The nutation frequency ``nu = sqrt(p^T [M] p / det[M])`` [rad/s] of wheel momentum ``p`` [N m s] in a body ``[M]`` [kg m^2]."""
    M = np.asarray(M, dtype=np.float64)
    p = np.asarray(momentum, dtype=np.float64)
    return float(np.sqrt(p @ M @ p / np.linalg.det(M)))


def reachable_wheel_momentum(axes: Array, wheel_inertia: Array, max_speed: Array, *, any_axes: bool = False) -> float:
    """``h_max`` [N m s]: the largest wheel momentum ``|sum_i Js_i Omega_i g_i|`` with ``|Omega_i| <= Omega_max_i``.

    ``any_axes``: the axes may point anywhere (per-episode misalignment): ``sum_i Js_i Omega_max_i``.
    """
    h = np.asarray(wheel_inertia, dtype=np.float64) * np.asarray(max_speed, dtype=np.float64)
    if any_axes:
        return float(np.sum(h))
    a = np.asarray(axes, dtype=np.float64) * h[:, None]
    signs = np.array(list(itertools.product((1.0, -1.0), repeat=len(h) - 1)))  # s_0 = +1: -s gives the same norm
    corners = a[0] + signs @ a[1:]
    return float(np.max(np.linalg.norm(corners, axis=1)))


def check_wheel_stiffness(wheels: WheelConfig, smallest_moment: float, dt: float, *, any_axes: bool = False) -> None:
    """Refuse wheels whose reachable momentum would nutate the body beyond ``LIMITS_NUTATION_DT / dt``.

    ``smallest_moment`` [kg m^2]: a lower bound of ``lambda_min([M])`` over the episodes; ``dt`` [s] the RK4 step.
    """
    h_max = reachable_wheel_momentum(wheels.axes, wheels.inertia, wheels.max_speed, any_axes=any_axes)
    nu_max = h_max / smallest_moment
    if nu_max * dt > LIMITS_NUTATION_DT:
        dt_max = LIMITS_NUTATION_DT / nu_max
        speed_max = float(np.max(wheels.max_speed)) * dt_max / dt
        raise ValueError(
            f"the wheels can store {h_max:.4g} N m s (wheel_max_speed x wheel_inertia, summed along the worst body axis), "
            f"which makes the body nutate at up to {nu_max:.4g} rad/s ({h_max:.4g} / {smallest_moment:.4g} kg m^2, the smallest "
            f"moment of [I] - sum Js g g^T): the RK4 step dt = {dt:g} s would turn that mode by {nu_max * dt:.3g} rad, beyond "
            f"{LIMITS_NUTATION_DT} (half the accurate range (|omega_BN_B| + nu) dt <= {MAX_RATE_DT}; the other half is the body "
            f"rate's): use dt <= {dt_max:.4g} s, or wheel_max_speed <= {speed_max:.4g} rad/s (or a smaller wheel_inertia)."
        )


def check_wheel_configuration(
    wheels: WheelConfig, inertia: Array, dt: float, inertia_randomization: float, uncertainty: Uncertainty
) -> None:
    """An env's wheel checks that need the whole configuration: ``[M]`` positive definite in every episode, then the stiffness.

    ``inertia`` [kg m^2] the nominal tensor, ``dt`` [s] the RK4 step; ``ValueError`` naming the option and the fix.
    """
    misaligned = uncertainty.misalignment > 0.0
    wheels.check_inertia(inertia, inertia_randomization=inertia_randomization, misaligned=misaligned)
    smallest = wheels.smallest_moment_bound(inertia, inertia_randomization, any_axes=misaligned)
    check_wheel_stiffness(wheels, smallest, dt, any_axes=misaligned)
