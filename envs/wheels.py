"""Reaction-wheel configuration: the checked wheel arguments of the envs and the mass properties they imply.

The model is Basilisk's ``ReactionWheelStateEffector`` with ``BalancedWheels`` (wheels at the centre of mass,
no imbalance, no friction): see ``envs.dynamics`` for the equations. This module only turns the user's wheel
arguments into checked arrays and computes, per spacecraft, what the integrator needs of them:

* ``[I]`` stays the whole spacecraft's inertia about its centre of mass, wheels included (Basilisk's
  ``IHubPntBc_B`` for balanced wheels, whose own ``IEffPntB_B`` is zero);
* ``[M] = [I] - sum_i Js_i g_i g_i^T``, the inertia of everything but the wheels' spin about their axes, which
  multiplies ``d omega_BN_B / dt`` (Basilisk's back-substitution ``matrixD``); it must be positive definite.

Decisions:

* The default wheel set (``DEFAULT_WHEEL_*``) is a 4-wheel pyramid of 0.2 N m s (at 6000 rpm), 10 mN m wheels,
  the class of wheel a 50-100 kg microsatellite flies, sized against the envs' default spacecraft
  (``DEFAULT_INERTIA``, about 10 kg m^2, initial rates up to 0.02 rad/s, so up to 0.2 N m s of body momentum):
  the set stores the initial momentum, and a PD slew reaches the speed limit in a fifth of its first 150 s
  (``experiments/wheel_sizing.py``, README "Reaction wheels"). Half that momentum (0.1 N m s) leaves a wheel at its
  limit in a third of the settled phase and some episodes unfinished; CubeSat wheels (10-30 mN m s) could not even
  absorb the default initial rates.
* Wheel axes are normalised; an axis set that does not span 3D (the body torque would be confined to a plane or
  a line) is refused, since no task can be done with it. "Spans 3D" is one threshold, ``MAX_AXIS_CONDITION``
  (``cond(G^T G) <= 1e10``, singular values of the axes no more than 1e5 apart), shared with the baselines'
  allocation (``agents.control.rw_motor_torque.RWMotorTorque``): a set the env accepts, they accept.
* ``[M]`` must be positive definite in every episode, not only the nominal one: with ``inertia_randomization`` a
  the principal moments may shrink to ``(1 - a)`` of themselves, so ``(1 - a) [I] - sum Js g g^T`` must be; with
  ``actuator_misalignment_deg`` > 0 each wheel's true axis is a Gaussian rotation of its nominal one, which can
  point anywhere, and the worst case (every wheel along the body's least-inertia axis) needs
  ``(1 - a) lambda_min([I]) > sum_i Js_i`` (``WheelConfig.smallest_moment_bound``). Both are refused with the bound
  in the message; a real wheel set (spin inertia 1e-4 of the body's) is far from either.
* ``MAX_WHEELS`` (8) bounds the wheel count: the compiled step keeps the wheels in fixed-size scratch rows.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.envs.arguments import arg
from attitude_gym.guidance.validation import as_bounded_scalar, as_real_array

__all__ = [
    "DEFAULT_WHEEL_AXES",
    "DEFAULT_WHEEL_INERTIA",
    "DEFAULT_WHEEL_MAX_SPEED",
    "DEFAULT_WHEEL_MAX_TORQUE",
    "MAX_AXIS_CONDITION",
    "MAX_WHEELS",
    "WHEEL_LIMITS",
    "WheelArguments",
    "WheelConfig",
    "check_wheel_axes",
]

Array = NDArray[np.float64]

#: Most wheels a spacecraft may have.
MAX_WHEELS = 8
#: The largest condition number of ``G^T G = sum_i g_i g_i^T`` (unit axes ``g_i``) of a wheel set that spans 3D, the
#: one threshold of the env's axis check and of ``RWMotorTorque``'s: the smallest singular value of the axes at
#: least 1e-5 of the largest.
MAX_AXIS_CONDITION = 1e10

#: Spin axes of the default 4-wheel pyramid in body components: (+-1, +-1, 1) / sqrt(3), each 54.7 deg from the
#: body z axis, so that the torque and momentum capacities are equal along the body x, y and z axes (2.31 wheels).
DEFAULT_WHEEL_AXES = np.array([[1.0, 1.0, 1.0], [-1.0, 1.0, 1.0], [-1.0, -1.0, 1.0], [1.0, -1.0, 1.0]]) / np.sqrt(3.0)
#: Default wheel speed limit [rad/s]: 6000 rpm.
DEFAULT_WHEEL_MAX_SPEED = 6000.0 * 2.0 * np.pi / 60.0
#: Default wheel spin inertia [kg m^2]: 0.2 N m s at 6000 rpm.
DEFAULT_WHEEL_INERTIA = 0.2 / DEFAULT_WHEEL_MAX_SPEED
#: Default motor torque limit [N m].
DEFAULT_WHEEL_MAX_TORQUE = 0.01


@dataclass(frozen=True)
class WheelArguments:
    """The wheel arguments of the envs (``actuator="wheels"``); ``None`` takes the default of ``WheelConfig``."""

    wheel_axes: Any = arg(
        None, "-", "(N, 3), 3 <= N <= 8, finite, non-zero (normalised), spanning 3D", "body-frame spin axes; None: the 4-wheel pyramid"
    )
    wheel_inertia: Any = arg(
        None,
        "kg m^2",
        "[1e-7, 10] per wheel (scalar or (N,)); inertia - sum Js g g^T positive definite",
        "spin inertia Js; None: 0.2 N m s at 6000 rpm",
        limit=("wheel_inertia", (1e-7, 10.0)),
    )
    wheel_max_torque: Any = arg(
        None, "N m", "(0, 100] per wheel", "motor torque limit that action 1 maps to; None: 0.01", limit=("wheel_max_torque", 100.0)
    )
    wheel_max_speed: Any = arg(
        None, "rad/s", "(0, 1e4] per wheel (95,000 rpm)", "speed limit relative to the body; None: 6000 rpm", limit=("wheel_max_speed", 1e4)
    )
    max_initial_wheel_speed: Any = arg(None, "rad/s", "[0, min wheel_max_speed]", "wheel speeds at reset are U(-w, w); None: 0")


#: Accepted ranges (from ``WheelArguments``): wheel spin inertia Js [kg m^2], motor torque limit [N m], speed limit [rad/s].
WHEEL_LIMITS: dict[str, Any] = {f.metadata["limit"][0]: f.metadata["limit"][1] for f in fields(WheelArguments) if f.metadata["limit"]}


def _per_wheel(value: Any, name: str, n: int, low: float, high: float, unit: str, *, open_low: bool) -> Array:
    """A scalar or (n,) argument as an (n,) array, every entry checked in its range."""
    if np.ndim(value) == 0:
        return np.full(n, as_bounded_scalar(value, name, low, high, unit, open_low=open_low))
    arr = as_real_array(value, name, f"a number or a sequence of {n} numbers [{unit}]")
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},) (one per wheel), got shape {arr.shape}.")
    for i, v in enumerate(arr):
        as_bounded_scalar(float(v), f"{name}[{i}]", low, high, unit, open_low=open_low)
    return arr


def check_wheel_axes(wheel_axes: ArrayLike, name: str = "wheel_axes") -> Array:
    """(N, 3) spin axes as unit vectors; ``ValueError`` unless 3 <= N <= MAX_WHEELS, all finite, non-zero, spanning 3D."""
    axes = as_real_array(wheel_axes, name, "an (N, 3) array of numbers (one body-frame spin axis per wheel)")
    if axes.ndim != 2 or axes.shape[1] != 3 or not 3 <= axes.shape[0] <= MAX_WHEELS:
        raise ValueError(f"{name} must have shape (N, 3) with 3 <= N <= {MAX_WHEELS} wheels, got shape {axes.shape}.")
    if not np.all(np.isfinite(axes)):
        raise ValueError(f"{name} must be finite, got {axes.tolist()}.")
    norms = np.linalg.norm(axes, axis=1)
    if np.any(norms == 0.0) or not np.all(np.isfinite(norms)):
        k = int(np.flatnonzero((norms == 0.0) | ~np.isfinite(norms))[0])
        raise ValueError(f"{name}[{k}] must be a non-zero vector (a spin axis), got {axes[k].tolist()}.")
    axes = axes / norms[:, None]
    if not np.linalg.cond(axes.T @ axes) <= MAX_AXIS_CONDITION:  # the same test as RWMotorTorque's; NaN (singular) fails
        singular = np.linalg.svd(axes, compute_uv=False)
        raise ValueError(
            f"{name} must span 3D (the wheels must be able to torque the body about every axis), but its singular values "
            f"are {singular.tolist()} (at least 1e-5 of the largest needed, cond(G^T G) <= {MAX_AXIS_CONDITION:g}): tilt an "
            "axis out of the plane or line the others lie in."
        )
    return axes


class WheelConfig:
    """A checked wheel set: nominal axes (N, 3), and per-wheel Js [kg m^2], torque [N m] and speed [rad/s] limits (N,).

    Args:
        wheel_axes: body-frame spin axes (N, 3), 3 <= N <= 8, normalised here; ``None``: ``DEFAULT_WHEEL_AXES``.
        wheel_inertia: spin inertia Js [kg m^2], scalar or (N,), in [1e-7, 10]; ``None``: the default.
        wheel_max_torque: motor torque limit [N m], scalar or (N,), in (0, 100]; ``None``: the default.
        wheel_max_speed: speed limit relative to the body [rad/s], scalar or (N,), in (0, 1e4]; ``None``: the default.
        max_initial_wheel_speed: wheel speeds at reset are U(-w, w) per wheel [rad/s], w in [0, min(wheel_max_speed)].
    """

    def __init__(
        self,
        wheel_axes: ArrayLike | None,
        wheel_inertia: float | ArrayLike | None,
        wheel_max_torque: float | ArrayLike | None,
        wheel_max_speed: float | ArrayLike | None,
        max_initial_wheel_speed: float | None,
    ) -> None:
        self.axes = check_wheel_axes(DEFAULT_WHEEL_AXES if wheel_axes is None else wheel_axes)
        n = self.axes.shape[0]
        self.count = n
        js = DEFAULT_WHEEL_INERTIA if wheel_inertia is None else wheel_inertia
        js_low, js_high = WHEEL_LIMITS["wheel_inertia"]
        self.inertia = _per_wheel(js, "wheel_inertia", n, js_low, js_high, "kg m^2", open_low=False)
        u = DEFAULT_WHEEL_MAX_TORQUE if wheel_max_torque is None else wheel_max_torque
        self.max_torque = _per_wheel(u, "wheel_max_torque", n, 0.0, WHEEL_LIMITS["wheel_max_torque"], "N m", open_low=True)
        w = DEFAULT_WHEEL_MAX_SPEED if wheel_max_speed is None else wheel_max_speed
        self.max_speed = _per_wheel(w, "wheel_max_speed", n, 0.0, WHEEL_LIMITS["wheel_max_speed"], "rad/s", open_low=True)
        w0 = 0.0 if max_initial_wheel_speed is None else max_initial_wheel_speed
        self.max_initial_speed = as_bounded_scalar(w0, "max_initial_wheel_speed", 0.0, float(self.max_speed.min()), "rad/s")

    def spin_inertia(self, axes: Array | None = None) -> Array:
        """``sum_i Js_i g_i g_i^T`` [kg m^2] for the axes ``axes`` (default: the nominal ones)."""
        g = self.axes if axes is None else axes
        return (g.T * self.inertia) @ g

    def smallest_moment_bound(self, inertia: Array, inertia_randomization: float = 0.0, *, any_axes: bool = False) -> float:
        """A lower bound [kg m^2] of the smallest eigenvalue of ``[M] = [I] - sum Js g g^T`` over every episode.

        ``inertia_randomization`` a: the moments are scaled by at least ``1 - a`` (so ``[I] >= (1 - a) [I]_nominal``);
        ``any_axes`` (misalignment on): the true axes may point anywhere, and ``sum Js g g^T <= sum Js`` is reached
        with every wheel along the least-inertia axis: ``(1 - a) lambda_min([I]) - sum Js``.
        """
        low_inertia = (1.0 - inertia_randomization) * inertia
        if any_axes:
            return float(np.linalg.eigvalsh(low_inertia)[0] - np.sum(self.inertia))
        rest = low_inertia - self.spin_inertia()
        return float(np.linalg.eigvalsh(0.5 * (rest + rest.T))[0])

    def check_inertia(self, inertia: Array, name: str = "inertia", *, inertia_randomization: float = 0.0, misaligned: bool = False) -> None:
        """Refuse a spacecraft inertia that does not contain the wheels' spin inertia in every episode (module docstring).

        ``inertia`` is the nominal tensor [kg m^2]; ``inertia_randomization`` and ``misaligned`` (actuator misalignment
        on) the options that change ``[M]`` per episode.
        """
        a = inertia_randomization
        low = self.smallest_moment_bound(inertia, a, any_axes=misaligned)
        if low > 1e-9 * float(np.linalg.eigvalsh(inertia)[-1]):  # positive definite beyond round-off; NaN fails
            return
        fix = "give a smaller wheel_inertia or a larger inertia"
        if misaligned:
            scaled = f"(1 - inertia_randomization) lambda_min([I]) = {(1.0 - a) * float(np.linalg.eigvalsh(inertia)[0]):.4g}"
            raise ValueError(
                "actuator_misalignment_deg > 0 turns each wheel's true axis by a Gaussian rotation, which can point it "
                "anywhere, so [I] - sum Js g g^T stays positive definite in every episode only if the smallest principal "
                f"moment exceeds the wheels' total spin inertia: {scaled} kg m^2 against sum Js = {float(np.sum(self.inertia)):.4g} "
                f"kg m^2 (margin {low:.3g} kg m^2): {fix}, or actuator_misalignment_deg=0."
            )
        if a > 0.0:
            S = self.spin_inertia()
            a_max = 1.0 - float(np.max(np.linalg.eigvals(np.linalg.solve(inertia, S)).real))  # (1 - a) [I] > S
            raise ValueError(
                f"inertia_randomization={a:g} may scale the principal moments of {name} down to (1 - {a:g}) of themselves, and "
                "the scaled inertia must still exceed the wheels' spin inertia: (1 - inertia_randomization) [I] - sum Js g g^T "
                f"has smallest eigenvalue {low:.3g} kg m^2: use inertia_randomization < {a_max:.4g}, or {fix}."
            )
        raise ValueError(
            f"{name} is the whole spacecraft's inertia, wheels included, so it must exceed the wheels' spin inertia "
            f"sum Js g g^T; [I] - sum Js g g^T has smallest eigenvalue {low:.3g} kg m^2: {fix}."
        )
