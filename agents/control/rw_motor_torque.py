"""Reaction wheels as flight software sees them: Basilisk's RW array message and its rwMotorTorque map.

:class:`WheelArray` is what a wheel-aware control law knows about the wheels (Basilisk's
``RWArrayConfigMsg`` with an ``RWAvailabilityMsg``): the body-frame spin axes ``g_i``, the spin
inertias ``Js_i`` [kg m^2], which wheels are available, the motor torque limits and where an env
observation holds the wheel speeds ``Omega_i`` [rad/s] (relative to the body). Its
:meth:`WheelArray.momentum` is the wheel momentum Basilisk's ``mrpFeedback`` and
``rateServoFullNonlinear`` add to ``[I] omega_BN_B`` in their gyroscopic term::

    [Gs] h_s = sum over available i of  Js_i (g_i . omega_BN_B + Omega_i) g_i       [N m s]

(a wheel marked unavailable drops out of the sum, as in Basilisk, although it still spins).

:class:`RWMotorTorque` is Basilisk's ``rwMotorTorque``: the requested body torque ``L_r`` [N m]
(the positive torque onto the body, a control law's output) is projected onto the ``k``
control axes (the rows of ``C``, ``controlAxes_B``) and mapped onto the available wheels by
the minimum-norm solution, with ``[CG] = C [g_1 ... g_n]`` over the available wheels::

    u_avail = [CG]^T ([CG][CG]^T)^-1 C (-L_r)             motor torques [N m]
    u_i     = 0 for an unavailable wheel

The motor torque ``u_i`` acts on wheel ``i`` and ``-u_i g_i`` on the body, so the wheels exert
``-sum u_i g_i``, which equals ``L_r`` on the control axes. Decisions where the source leaves a
choice: as in Basilisk, fewer available wheels than control axes give zero torques (the
module's own rule); available wheels that do not span the control axes (``[CG][CG]^T``
singular, where Basilisk's 3x3 inverse prints an error or returns round-off garbage) are
refused here with a ``ValueError`` when the map is built. Basilisk counts the leading nonzero
rows of its 3x3 ``controlAxes_B``; here ``control_axes`` is the ``(k, 3)`` array of those rows.
The map is fixed (availability is a constructor argument, Basilisk reads its availability
message at every call), so it is precomputed once as an ``(N, 3)`` matrix.

``allocation="minimax"`` replaces the minimum-norm solution by the L-infinity (minimax) one of the
same equations, ``u_avail = argmin max_i |u_i|`` subject to ``[CG] u_avail = C (-L_r)``
(:mod:`agents.control.allocation`: closed form for a one-dimensional null space such as the
4-wheel pyramid's, an exact vertex enumeration beyond); it is not linear in ``L_r``, so
:attr:`RWMotorTorque.matrix` stays the minimum-norm map.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.agents.control.allocation import MinimaxAllocation
from attitude_gym.envs.wheels import MAX_AXIS_CONDITION
from attitude_gym.guidance.validation import as_matrix33, as_vector3

__all__ = ["ALLOCATIONS", "RWMotorTorque", "WheelArray", "system_momentum"]

#: the wheel maps: Basilisk's minimum-norm solution, or the L-infinity (minimax) one
ALLOCATIONS = ("min_norm", "minimax")

Array = NDArray[np.float64]

#: a ``[CG][CG]^T`` whose condition number exceeds this does not span the control axes (the envs' threshold, owned by envs.wheels)
_MAX_CONDITION = MAX_AXIS_CONDITION


def _float_array(x: ArrayLike, name: str, shape_text: str) -> Array:
    if isinstance(x, str | bytes):
        raise ValueError(f"{name} must be an array of numbers {shape_text}, not text, got {x!r}.")
    try:
        arr = np.array(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers {shape_text}, got {x!r}.") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {x!r}.")
    return arr


def _per_wheel(x: ArrayLike, name: str, n: int, unit: str) -> Array:
    arr = _float_array(x, name, f"(scalar or ({n},)) [{unit}]")
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != n):
        raise ValueError(f"{name} must be a scalar or have shape ({n},) (one per wheel) [{unit}], got shape {arr.shape}.")
    arr = np.broadcast_to(arr, (n,)).copy()
    if np.any(arr <= 0.0):
        raise ValueError(f"{name} must be > 0 for every wheel [{unit}], got {arr.tolist()}.")
    return arr


class WheelArray:
    """The reaction wheel array a control law assumes (Basilisk ``RWArrayConfigMsg`` + ``RWAvailabilityMsg``).

    Args:
        axes: spin axes ``g_i`` in body components, (N, 3), one row per wheel; normalised here.
        inertia: spin-axis inertias ``Js`` [kg m^2], scalar or (N,), > 0.
        max_torque: motor torque limits [N m], scalar or (N,), > 0, or ``None``: the motor torque
            that action 1 maps to (:meth:`RWMotorTorque.action`).
        available: (N,) bools, ``None``: all available (Basilisk's default availability).
        speed_observation: ``(index, scale)``: the observation's entries ``index`` to
            ``index + N - 1`` times ``scale`` (scalar or (N,) [rad/s]) are the wheel speeds
            ``Omega`` [rad/s]; ``None`` when no observation holds them.
    """

    def __init__(
        self,
        axes: ArrayLike,
        inertia: float | ArrayLike,
        max_torque: float | ArrayLike | None = None,
        available: ArrayLike | None = None,
        speed_observation: tuple[int, float | ArrayLike] | None = None,
    ) -> None:
        g = _float_array(axes, "wheel_axes", "of shape (N, 3)")
        if g.ndim != 2 or g.shape[1] != 3 or g.shape[0] < 1:
            raise ValueError(f"wheel_axes must have shape (N, 3) with N >= 1 (one body-frame spin axis per row), got shape {g.shape}.")
        norms = np.linalg.norm(g, axis=1)
        if np.any(norms < 1e-9):
            raise ValueError(f"wheel_axes rows must be nonzero spin axes, got norms {norms.tolist()}.")
        self.axes = g / norms[:, None]
        n = self.n = g.shape[0]
        self.inertia = _per_wheel(inertia, "wheel_inertia", n, "kg m^2")
        self.max_torque = None if max_torque is None else _per_wheel(max_torque, "wheel_max_torque", n, "N m")
        if available is None:
            self.available = np.ones(n, dtype=bool)
        else:
            avail = np.asarray(available)
            if avail.shape != (n,) or avail.dtype.kind not in "bi" or not np.all((avail == 0) | (avail == 1)):
                raise ValueError(f"wheel_available must be ({n},) bools (True: available), got {available!r}.")
            self.available = avail.astype(bool)
        if speed_observation is not None:
            try:
                index, scale = speed_observation
            except (TypeError, ValueError) as exc:
                raise ValueError(f"wheel_speed_observation must be (index, scale [rad/s]), got {speed_observation!r}.") from exc
            if isinstance(index, bool) or int(index) != index or index < 0:
                raise ValueError(f"wheel_speed_observation index must be an integer >= 0, got {index!r}.")
            speed_observation = (int(index), _per_wheel(scale, "wheel_speed_observation scale", n, "rad/s"))
        self.speed_observation = speed_observation

    @classmethod
    def from_env(cls, env: Any) -> WheelArray:
        """The nominal wheels of a wheel env (single, vector or wrapped), from its documented properties."""
        base = getattr(env, "unwrapped", env)
        if getattr(base, "actuator", "torque") != "wheels":
            raise ValueError(f"the env has actuator={getattr(base, 'actuator', None)!r}; WheelArray.from_env needs a wheel env.")
        return cls(base.wheel_axes, base.wheel_inertia, base.wheel_max_torque, speed_observation=base.wheel_speed_observation)

    def spin_inertia_tensor(self) -> Array:
        """``sum_i Js_i g_i g_i^T`` [kg m^2], (3, 3): the part of a whole-spacecraft inertia that spins with the wheels."""
        return (self.axes * self.inertia[:, None]).T @ self.axes

    def body_inertia(self, inertia: ArrayLike) -> Array:
        """``[I] - sum Js g g^T`` [kg m^2], (3, 3): the inertia a wheel-aware law assumes on a whole-spacecraft ``inertia``.

        Basilisk's laws add each wheel's ``Js (g . omega) g`` to ``[I] omega``, so with this
        ``[I]`` their momentum is the true one (:mod:`agents.control.mrp_feedback`, the inertia decision).
        """
        whole = as_matrix33(inertia, "inertia", batch=False)
        I_rw = whole - self.spin_inertia_tensor()
        if np.any(np.linalg.eigvalsh(0.5 * (I_rw + I_rw.T)) <= 0.0):
            raise ValueError(
                "inertia - sum Js g g^T is not positive definite: the wheels' spin inertia wheel_inertia "
                f"{self.inertia.tolist()} [kg m^2] is too large for the spacecraft inertia {whole.tolist()} [kg m^2]."
            )
        return I_rw

    def per_wheel(self, x: ArrayLike, lead: tuple[int, ...], name: str = "wheel_speeds", unit: str = "rad/s") -> Array:
        """``x`` as float64 of shape ``(*lead, N)``, one entry per wheel (a ValueError naming ``name`` otherwise)."""
        arr = _float_array(x, name, f"of shape {(*lead, self.n)} [{unit}]")
        if arr.shape != (*lead, self.n):
            raise ValueError(f"{name} must have shape {(*lead, self.n)} (one entry per wheel [{unit}]), got shape {arr.shape}.")
        return arr

    def momentum(self, omega_BN_B: ArrayLike, wheel_speeds: ArrayLike) -> Array:
        """``[Gs] h_s`` [N m s]: the available wheels' momentum ``sum Js (g . omega_BN_B + Omega) g``, (3,) or (M, 3)."""
        omega = as_vector3(omega_BN_B, "omega_BN_B")
        Omega = self.per_wheel(wheel_speeds, omega.shape[:-1])
        h_s = np.where(self.available, self.inertia * (omega @ self.axes.T + Omega), 0.0)
        return h_s @ self.axes

    def speeds_from_observation(self, observation: ArrayLike) -> Array:
        """The wheel speeds ``Omega`` [rad/s] in raw observations, (N,) or (M, N)."""
        if self.speed_observation is None:
            raise ValueError("this WheelArray has no speed_observation (index, scale); build it with WheelArray.from_env(env).")
        index, scale = self.speed_observation
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] < index + self.n:
            raise ValueError(f"observation has {obs.shape[-1]} entries; the wheel speeds are at {index}..{index + self.n - 1}.")
        return obs[..., index : index + self.n] * scale

    def __repr__(self) -> str:
        return f"WheelArray(n={self.n}, available={self.available.tolist()})"


def system_momentum(inertia: Array, wheels: WheelArray | None, omega_BN_B: ArrayLike, wheel_speeds: ArrayLike | None) -> Array:
    """The momentum [N m s] a law's gyroscopic term acts on: ``[I] omega_BN_B``, plus the wheels' when it has wheels; (3,) or (N, 3)."""
    omega = np.asarray(omega_BN_B, dtype=np.float64)
    H: Array = omega @ inertia.T
    if wheels is None:
        return H
    if wheel_speeds is None:
        raise ValueError("this law has wheels: pass wheel_speeds (Omega relative to the body [rad/s], one per wheel).")
    return H + wheels.momentum(omega, wheel_speeds)


class RWMotorTorque:
    """Basilisk's rwMotorTorque: the minimum-norm motor torques [N m] of the wheels for a requested body torque.

    Args:
        wheels: the wheel array (its axes, availability and motor torque limits).
        control_axes: the body axes whose torque the wheels must produce, (k, 3) rows with
            ``1 <= k <= 3`` (Basilisk's ``controlAxes_B``); ``None``: the three body axes.
        allocation: ``"min_norm"`` (Basilisk's) or ``"minimax"`` (the L-infinity solution of the same equations).
    """

    def __init__(self, wheels: WheelArray, control_axes: ArrayLike | None = None, allocation: str = "min_norm") -> None:
        if allocation not in ALLOCATIONS:
            raise ValueError(f"allocation must be one of {ALLOCATIONS}, got {allocation!r}.")
        self.allocation = allocation
        if not isinstance(wheels, WheelArray):
            raise ValueError(f"wheels must be an agents.control.rw_motor_torque.WheelArray, got {type(wheels).__name__}.")
        self.wheels = wheels
        C = np.eye(3) if control_axes is None else _float_array(control_axes, "control_axes", "of shape (k, 3)")
        if C.ndim == 1 and C.shape == (3,):
            C = C[None, :]
        if C.ndim != 2 or C.shape[1] != 3 or not 1 <= C.shape[0] <= 3:
            raise ValueError(f"control_axes must have shape (k, 3) with 1 <= k <= 3 (one body axis per row), got shape {C.shape}.")
        if np.any(np.linalg.norm(C, axis=1) == 0.0):
            raise ValueError("control_axes rows must be nonzero (Basilisk stops at its first zero row: pass only the axes to control).")
        self.control_axes = C.copy()
        G = wheels.axes[wheels.available]  # (n_avail, 3)
        self.matrix = np.zeros((wheels.n, 3))  # u = matrix @ L_r
        if G.shape[0] >= C.shape[0]:  # Basilisk: fewer available wheels than control axes -> zero torques
            CG = C @ G.T  # (k, n_avail)
            M = CG @ CG.T
            if np.linalg.cond(M) > _MAX_CONDITION:
                raise ValueError(
                    f"the available wheels (axes {G.tolist()}) do not span the control axes {C.tolist()}: "
                    "[CG][CG]^T is singular; pass wheel_axes that span them or fewer control_axes."
                )
            self.matrix[wheels.available] = -CG.T @ np.linalg.solve(M, C)
        self._minimax = MinimaxAllocation(C @ G.T) if allocation == "minimax" and G.shape[0] >= C.shape[0] else None

    @classmethod
    def from_env(cls, env: Any, control_axes: ArrayLike | None = None, allocation: str = "min_norm") -> RWMotorTorque:
        """The map for a wheel env's nominal wheels (all available, three control axes by default)."""
        return cls(WheelArray.from_env(env), control_axes, allocation)

    def motor_torque(self, torque_B: ArrayLike) -> Array:
        """Motor torques ``u`` [N m] of every wheel for the requested body torque ``L_r`` [N m]: (N,) or (M, N), unclipped."""
        L_r = as_vector3(torque_B, "torque_B")
        if self._minimax is None:
            return L_r @ self.matrix.T
        u = np.zeros((*L_r.shape[:-1], self.wheels.n))
        u[..., self.wheels.available] = self._minimax(-(L_r @ self.control_axes.T))
        return u

    def body_torque(self, motor_torque: ArrayLike) -> Array:
        """The torque [N m] the wheels exert on the body for motor torques ``u``: ``-sum u_i g_i``, (3,) or (M, 3)."""
        u = self.wheels.per_wheel(motor_torque, np.shape(motor_torque)[:-1], "motor_torque", "N m")
        return -(u @ self.wheels.axes)

    def action(self, torque_B: ArrayLike) -> NDArray[np.float32]:
        """The env action in [-1, 1] (float32): ``u / wheel_max_torque``, clipped, (N,) or (M, N)."""
        if self.wheels.max_torque is None:
            raise ValueError("action() needs the wheels' max_torque (the motor torque that action 1 maps to); build with from_env(env).")
        return np.clip(self.motor_torque(torque_B) / self.wheels.max_torque, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        extra = "" if self.allocation == "min_norm" else f", allocation={self.allocation!r}"
        return f"RWMotorTorque(n={self.wheels.n}, control_axes={self.control_axes.shape[0]}{extra})"
