"""The reaction-wheel actuator (``actuator="wheels"``): one motor torque per wheel, Basilisk's ``BalancedWheels``.

The action is ``Box(-1, 1, (n_wheels,))``, each wheel's motor torque over ``wheel_max_torque``; the body feels
``-sum_i g_i u_i`` (``attitude_gym.envs.dynamics`` holds the equations, ``attitude_gym.envs.wheels`` the checked
wheel set). The observation ends with the wheel speeds over their nominal limits; its effort in the reward is the
mean square of the motor torque fractions, and ``info`` adds ``wheel_speeds`` [rad/s] and ``wheel_torques`` [N m].
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.actuators.base import Actuator, Array
from attitude_gym.envs.dynamics import (
    L_GYRO,
    L_MINV,
    L_OMEGA,
    L_SIGMA,
    L_WHEEL,
    W_APPLIED_SUM,
    W_AXIS,
    W_CMD,
    W_INV_JS,
    W_MAX_SPEED,
    W_OMEGA,
    W_STRIDE,
    _fill_row,
    _in_range,
    _lane3,
    _load_lane_gravity,
    _load_lane_rates,
    _load_lane_state,
    _load_wheel,
    _load_wheel_command,
    _load_wheel_lane,
    _load_wheel_momentum,
    _new_wheel_lanes,
    _rk4_lanes_wheels,
    _wheel_value,
    wheel_mass_property_rows,
)
from attitude_gym.envs.layout import (
    C_DELAY,
    C_DT,
    C_FAIL,
    C_GG,
    C_MU,
    C_SHARED_ACTUATOR,
    C_SHARED_INERTIA,
    C_W_CTRL,
    C_W_DU,
    I_ACTION_DIM,
    I_ACTUATOR_X,
    I_ACTUATOR_Y,
    I_DELAY_X,
    I_SUBSTEPS,
    I_UNCERTAINTY_P,
    OMEGA,
    OUT_OF_RANGE,
    P_ACTUATOR,
    P_INERTIA,
    R_CTRL,
    R_DU,
    SIGMA,
    TIME,
    TORQUE,
    UN_FAIL_TIME,
    UN_FAIL_WHEEL,
    VECTOR,
    Block,
    Layout,
    R,
)
from attitude_gym.envs.step import (
    _add_disturbances,
    _advance_orbit_and_time,
    _disturbance_options,
    _get3,
    _get33,
    _push_delay,
    _set3,
    _set3_rows,
)
from attitude_gym.envs.stiffness import check_wheel_configuration
from attitude_gym.envs.wheels import WheelArguments, WheelConfig
from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.validation import as_real_array

if TYPE_CHECKING:
    from attitude_gym.envs.core import AttitudeCore

__all__ = ["WheelActuator"]

# Parameter columns from P_ACTUATOR: [M]^-1 = ([I] - sum Js g g^T)^-1 row-major, the gyroscopic coefficients of [M],
# then PER_WHEEL.size columns per wheel. Set per spacecraft at reset (the TRUE axes and availability).
_FIXED = Layout(
    "p",
    [Block("wheel_minv", 9, "1/(kg m^2)", "[M]^-1, row-major"), Block("wheel_gyro", 18, "1/rad", "gyroscopic coefficients of [M]")],
    start=P_ACTUATOR,
)
PER_WHEEL = Layout(
    "p",
    [
        Block("axis", 3, "-", "TRUE unit spin axis g_i in B"),
        Block("js", 1, "kg m^2", "spin inertia Js"),
        Block("max_torque", 1, "N m", "motor torque limit"),
        Block("max_speed", 1, "rad/s", "speed limit"),
        Block("available", 1, "-", "1.0 / 0.0: an unavailable wheel applies no torque"),
    ],
)
P_WHEEL_MINV, P_WHEEL_GYRO, P_WHEEL = _FIXED["wheel_minv"], _FIXED["wheel_gyro"], _FIXED.end
PW_AXIS, PW_JS, PW_MAX_TORQUE, PW_MAX_SPEED, PW_AVAILABLE = (PER_WHEEL[b.name] for b in PER_WHEEL.blocks)
P_WHEEL_STRIDE = PER_WHEEL.size
# Output rows from ix[I_ACTUATOR_Y], n_wheels rows each, in this order (checked against the declaration):
Y_ACTION, Y_SPEEDS, Y_TORQUES = 0, 1, 2


@jit_inline
def _fail_wheels(p, y, ix, n):
    """Turn the episode's failed wheel off (its availability, for good) once the step starts at or after its failure time."""
    r = ix[I_UNCERTAINTY_P]
    f = int(p[n, r + UN_FAIL_WHEEL])
    if f >= 0 and y[TIME, n] >= p[n, r + UN_FAIL_TIME]:
        p[n, P_WHEEL + P_WHEEL_STRIDE * f + PW_AVAILABLE] = 0.0


@jit_inline
def _fill_shared_wheel_rows(w, p, nw):
    """Every lane's rows of what all spacecraft share (row 0 of ``p``), one sweep a row.

    The gyroscopic coefficients of ``[M]``, ``[M]^-1``, and each wheel's axis, speed limit and 1/Js.
    """
    for k in range(18):
        _fill_row(w, L_GYRO + k, p[0, P_WHEEL_GYRO + k])
    for k in range(9):
        _fill_row(w, L_MINV + k, p[0, P_WHEEL_MINV + k])
    for i in range(nw):
        row, k = L_WHEEL + W_STRIDE * i, P_WHEEL + P_WHEEL_STRIDE * i
        for j in range(3):
            _fill_row(w, row + W_AXIS + j, p[0, k + PW_AXIS + j])
        _fill_row(w, row + W_MAX_SPEED, p[0, k + PW_MAX_SPEED])
        _fill_row(w, row + W_INV_JS, 1.0 / p[0, k + PW_JS])


@jit
def _advance_block_wheels(x, p, y, keys, steps, cfg, ix, actions, start, stop):
    """The dynamics of spacecraft ``start..stop-1`` on reaction wheels: the actions are motor torques over their limits.

    Output rows: the body torque the wheels exert (``TORQUE``, ``-sum_i g_i u_i``) and each wheel's motor torque,
    both averaged over the control period (after clipping and the speed limit), and the wheel speeds. The wheel set
    and ``[M]`` are read from row 0 of ``p`` when every spacecraft has the same (``C_SHARED_ACTUATOR``): that row
    stays in cache, where each spacecraft's own row is 27 + 7 per wheel numbers to fetch from memory every step.
    """
    nw = ix[I_ACTION_DIM]
    wx, wy = ix[I_ACTUATOR_X], ix[I_ACTUATOR_Y]
    w = _new_wheel_lanes(stop - start, nw)
    gg = cfg[C_GG] > 0.0
    shared = cfg[C_SHARED_INERTIA] > 0.0
    shared_wheels = cfg[C_SHARED_ACTUATOR] > 0.0
    delay, drawn_delay = cfg[C_DELAY] > 0.0, cfg[C_DELAY] > 1.0
    failures = cfg[C_FAIL] > 0.0
    disturbances = _disturbance_options(cfg)
    w_du, w_ctrl = cfg[C_W_DU], cfg[C_W_CTRL]
    for lane in range(stop - start):
        n = start + lane
        q = 0 if shared else n
        c = 0 if shared_wheels else n  # the row of p holding this spacecraft's wheel set and [M]
        du = 0.0
        for i in range(nw):
            u = min(max(actions[n, i], -1.0), 1.0)
            du += abs(u - y[wy + i, n])
            y[wy + i, n] = u
        y[R_DU, n] = w_du * du / nw
        effort = 0.0
        for i in range(nw):
            effort += y[wy + i, n] * y[wy + i, n]
        y[R_CTRL, n] = w_ctrl * effort / nw  # the mean square of the motor torque fractions
        if delay:
            _push_delay(x, p, y, n, ix, wy, nw, drawn_delay)
        if failures:
            _fail_wheels(p, y, ix, n)
        G = (
            *(p[c, P_WHEEL_GYRO], p[c, P_WHEEL_GYRO + 1], p[c, P_WHEEL_GYRO + 2], p[c, P_WHEEL_GYRO + 3], p[c, P_WHEEL_GYRO + 4]),
            *(p[c, P_WHEEL_GYRO + 5], p[c, P_WHEEL_GYRO + 6], p[c, P_WHEEL_GYRO + 7], p[c, P_WHEEL_GYRO + 8], p[c, P_WHEEL_GYRO + 9]),
            *(p[c, P_WHEEL_GYRO + 10], p[c, P_WHEEL_GYRO + 11], p[c, P_WHEEL_GYRO + 12], p[c, P_WHEEL_GYRO + 13]),
            *(p[c, P_WHEEL_GYRO + 14], p[c, P_WHEEL_GYRO + 15], p[c, P_WHEEL_GYRO + 16], p[c, P_WHEEL_GYRO + 17]),
        )
        M_inv = _get33(p, c, P_WHEEL_MINV)
        omega = _get3(x, n, OMEGA)
        # the acceleration row is set at every RK4 step (dynamics._wheel_step_torques)
        if shared_wheels:
            _load_lane_rates(w, lane, _get3(x, n, SIGMA), omega, (0.0, 0.0, 0.0))
        else:
            _load_lane_state(w, lane, _get3(x, n, SIGMA), omega, (0.0, 0.0, 0.0), G)
        if gg:
            _load_lane_gravity(w, lane, _get33(p, q, P_INERTIA), M_inv, _get3(x, n, R))
        momentum = (0.0, 0.0, 0.0)
        for i in range(nw):
            k = P_WHEEL + P_WHEEL_STRIDE * i
            g = _get3(p, c, k + PW_AXIS)
            js = p[c, k + PW_JS]
            h = js * (x[n, wx + i] + (g[0] * omega[0] + g[1] * omega[1] + g[2] * omega[2]))
            momentum = (momentum[0] + h * g[0], momentum[1] + h * g[1], momentum[2] + h * g[2])
            u = x[n, ix[I_DELAY_X] + i] if delay else y[wy + i, n]
            command = u * p[c, k + PW_MAX_TORQUE] * p[c, k + PW_AVAILABLE]
            if shared_wheels:
                _load_wheel_command(w, lane, i, x[n, wx + i], command)
            else:
                _load_wheel(w, lane, i, x[n, wx + i], g, command, p[c, k + PW_MAX_SPEED], 1.0 / js)
        external = _add_disturbances(p, keys, steps, ix, n, (0.0, 0.0, 0.0), disturbances)
        if shared_wheels:
            _load_wheel_momentum(w, lane, external, momentum)
        else:
            _load_wheel_lane(w, lane, external, M_inv, momentum)
    if shared_wheels:
        _fill_shared_wheel_rows(w, p, nw)
    n_sub = ix[I_SUBSTEPS]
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
            g = _get3(p, 0 if shared_wheels else n, P_WHEEL + P_WHEEL_STRIDE * i + PW_AXIS)
            torque = (torque[0] - u * g[0], torque[1] - u * g[1], torque[2] - u * g[2])
            y[wy + Y_TORQUES * nw + i, n] = u
            y[wy + Y_SPEEDS * nw + i, n] = x[n, wx + i]
        _set3_rows(y, TORQUE, n, torque)
        _advance_orbit_and_time(x, y, cfg, n)
    return out


def _wheel_uniform(u: Array, w0: float) -> Array:
    """U(-w0, w0) from uniform numbers ``u`` in [0, 1) (``Generator.uniform``'s arithmetic)."""
    return -w0 + (w0 - -w0) * u


class WheelActuator(Actuator):
    """Reaction wheels; the arguments are ``attitude_gym.envs.wheels.WheelArguments`` (``None``: the default).

    ``reset(options={"wheel_speeds": ...})`` sets the wheel speeds exactly [rad/s], (n_wheels,) or (N, n_wheels);
    ``options={"failed_wheel": ..., "failure_time": ...}`` (with ``wheel_failure_probability > 0``) sets the episode's
    failure instead of drawing it: the wheel's index (-1: none) and the time [s], scalars or (N,).
    """

    name = "wheels"
    advance_block = _advance_block_wheels
    obs_block = "wheel_speeds"
    RESET_OPTIONS = frozenset({"wheel_speeds", "failed_wheel", "failure_time"})
    CORE_ATTRIBUTES: ClassVar[Mapping[str, Any]] = {
        "wheels": lambda m, core: m.wheels,
        "wheel_speeds": lambda m, core: core._x[:, core._actuator_x : core._actuator_x + m.n_wheels],
        "wheel_axes": lambda m, core: m.true_axes(core),
        "wheel_available": lambda m, core: m.available(core),
    }
    CORE_DEFAULTS: ClassVar[Mapping[str, Any]] = {"wheel_speeds": lambda core: core._x[:, core._actuator_x : core._actuator_x]}
    NOMINAL: ClassVar[Mapping[str, str]] = {
        "wheel_axes": "Nominal wheel spin axes, unit vectors in body components, (n_wheels, 3) float64; None without wheels.",
        "wheel_inertia": "Nominal wheel spin inertias Js [kg m^2], (n_wheels,); None without wheels.",
        "wheel_max_torque": "Nominal motor torque limits [N m] that action 1 maps to, (n_wheels,); None without wheels.",
        "wheel_max_speed": "Nominal wheel speed limits [rad/s], (n_wheels,); None without wheels.",
        "wheel_speed_observation": (
            "Where the wheel speeds are in the observation: ``(index, scale)``, or None without wheels.\n\n"
            "``obs[..., index:index + n_wheels] * scale`` are the wheel speeds [rad/s], ``scale = wheel_max_speed`` "
            "(float32, and clipped at the limits as every entry is to [-1, 1])."
        ),
    }

    Arguments = WheelArguments

    def __init__(self, arguments: WheelArguments) -> None:
        a = arguments
        self.wheels = WheelConfig(a.wheel_axes, a.wheel_inertia, a.wheel_max_torque, a.wheel_max_speed, a.max_initial_wheel_speed)
        nw = self.n_wheels = self.action_dim = self.wheels.count
        self._layouts(
            [Block("wheel_speeds", nw, "rad/s", "wheel speeds relative to the body")],
            [
                Block("action", nw, "-", "clipped action, the motor torques over their limits"),
                Block("wheel_speeds", nw, "rad/s", "wheel speeds relative to the body", VECTOR),
                Block("wheel_torques", nw, "N m", "each wheel's motor torque, mean over the last step (clipped, speed limit)", VECTOR),
            ],
            [*_FIXED.blocks, Block("wheels", P_WHEEL_STRIDE * nw, "-", "per wheel: " + ", ".join(b.name for b in PER_WHEEL.blocks))],
        )
        assert [self.outputs[k] for k in ("action", "wheel_speeds", "wheel_torques")] == [Y_ACTION * nw, Y_SPEEDS * nw, Y_TORQUES * nw]
        assert self.parameters["wheels"] == P_WHEEL

    @property
    def obs_scales(self) -> Array:
        """1 / nominal speed limit per wheel [s/rad]."""
        return 1.0 / self.wheels.max_speed

    def constants(self, core: AttitudeCore) -> dict[str, Any]:
        """The failures flag (``C_FAIL``), the speed observation's scales and whether the wheel columns are shared."""
        u = core.uncertainty
        # without these three options every row of the wheel columns is a copy of row 0 (init_parameters)
        shared = core.inertia_randomization == 0.0 and u.misalignment == 0.0 and not u.failures
        return {**super().constants(core), "failures": 1.0 if u.failures else 0.0, "shared_actuator": 1.0 if shared else 0.0}

    # ------------------------------------------------------------------------------ hooks
    def check_spacecraft(self, core: AttitudeCore) -> None:
        """Refuse a torque-limit spread (the wheels have their own limits)."""
        if core.max_torque_randomization > 0.0:
            raise ValueError("max_torque_randomization applies to actuator='torque' only; with wheels it must be 0.")

    def check_uncertainty(self, core: AttitudeCore) -> None:
        """``[M]`` positive definite in every episode and the stored momentum's nutation inside the RK4's range (``envs.stiffness``)."""
        check_wheel_configuration(self.wheels, core.inertia_nominal, core.dt, core.inertia_randomization, core.uncertainty)

    def init_parameters(self, core: AttitudeCore) -> None:
        """The nominal axes, all wheels available, on every spacecraft."""
        self.set_parameters(core, np.zeros(1, dtype=np.intp), self.wheels.axes[None], np.ones((1, self.n_wheels), dtype=bool))
        cols = slice(P_ACTUATOR, self.parameters.end)
        core._p[1:, cols] = core._p[0, cols]

    def inertia_changed(self, core: AttitudeCore, idx: NDArray[np.intp]) -> None:
        """``[M]`` follows the new inertias, on the spacecraft's true axes and availability (only their rows read)."""
        nw = self.n_wheels
        cols = core._p[idx, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * nw].reshape(len(idx), nw, P_WHEEL_STRIDE)
        self.set_parameters(core, idx, cols[:, :, PW_AXIS : PW_AXIS + 3].copy(), cols[:, :, PW_AVAILABLE] > 0.0)

    def set_parameters(self, core: AttitudeCore, idx: NDArray[np.intp], axes: Array, available: NDArray[np.bool_]) -> None:
        """Give spacecraft ``idx`` (k,) the TRUE wheel axes ``axes`` (k, nw, 3), unit vectors, and availability masks (k, nw).

        The hook for per-episode misalignment and wheel failures: ``[M]`` and its gyroscopic coefficients follow
        the axes; the nominal ones (``wheels.axes``) stay what a controller is told. Batched: a reset of N spacecraft
        costs O(N), never a copy of the whole parameter array per spacecraft.
        """
        cfg, k, nw = self.wheels, len(idx), self.n_wheels
        J = core._p[idx, P_INERTIA : P_INERTIA + 9].reshape(k, 3, 3)
        _, M_inv, G = wheel_mass_property_rows(J, axes, cfg.inertia)
        core._p[idx, P_WHEEL_MINV : P_WHEEL_MINV + 27] = np.concatenate([M_inv.reshape(k, 9), G], axis=1)
        limits = np.broadcast_to(np.column_stack([cfg.inertia, cfg.max_torque, cfg.max_speed]), (k, nw, 3))
        per_wheel = np.concatenate([axes, limits, np.asarray(available, dtype=np.float64)[:, :, None]], axis=2)
        core._p[idx, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * nw] = per_wheel.reshape(k, P_WHEEL_STRIDE * nw)

    def draw_reset(self, core: AttitudeCore, i: int, rng: np.random.Generator) -> None:
        """Wheel speeds U(-w0, w0), after the torque mode's draws (which stay the same)."""
        wx = core._actuator_x
        core._x[i, wx : wx + self.n_wheels] = _wheel_uniform(rng.random(self.n_wheels), self.wheels.max_initial_speed)

    def start_episode(self, core: AttitudeCore, idx: NDArray[np.intp], values: Mapping[str, Array]) -> None:
        """Every wheel available again, on this episode's true (misaligned) axes."""
        if "misalignment" not in values and not core.uncertainty.failures:
            return
        ones = np.ones((idx.size, self.n_wheels), dtype=bool)
        if "misalignment" in values:
            axes = np.einsum("kwij,wj->kwi", values["misalignment"], self.wheels.axes)
        else:
            axes = np.broadcast_to(self.wheels.axes, (idx.size, self.n_wheels, 3))
        self.set_parameters(core, idx, axes, ones)

    def check_options(self, core: AttitudeCore, options: Mapping[str, Any]) -> dict[str, Any]:
        """The reset options, checked.

        ``wheel_speeds`` [rad/s], (n_wheels,) or (N, n_wheels), finite and within the speed limits; ``failed_wheel``
        (-1: none) and ``failure_time`` [s], both or neither, scalars or (N,), with failures on.
        """
        out = self._check_failure_options(core, options)
        value = options.get("wheel_speeds")
        if value is None:
            return out
        nw, n = self.n_wheels, core.num_envs
        arr = as_real_array(value, "options['wheel_speeds']", f"numbers [rad/s], shape ({nw},) or ({n}, {nw})")
        if arr.shape not in ((nw,), (n, nw)):
            raise ValueError(f"options['wheel_speeds'] has shape {arr.shape}; give ({nw},) or ({n}, {nw}) [rad/s].")
        if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > self.wheels.max_speed * (1.0 + 1e-12)):
            raise ValueError(
                f"options['wheel_speeds'] must be finite and within wheel_max_speed {self.wheels.max_speed.tolist()} rad/s, "
                f"got {arr.tolist()}."
            )
        return {**out, "wheel_speeds": arr}

    def _check_failure_options(self, core: AttitudeCore, options: Mapping[str, Any]) -> dict[str, Any]:
        """``failed_wheel`` and ``failure_time`` as (N,) arrays (float64, as the parameter columns hold them), or {}."""
        given = [k for k in ("failed_wheel", "failure_time") if options.get(k) is not None]
        if not given:
            return {}
        if len(given) == 1:
            raise ValueError(f"reset options failed_wheel and failure_time go together (the wheel and when it fails); got only {given[0]}.")
        if not core.uncertainty.failures:
            raise ValueError(
                "reset options failed_wheel and failure_time need wheel failures on: give wheel_failure_probability > 0 "
                "(the given failure replaces the episode's draw)."
            )
        n, nw = core.num_envs, self.n_wheels
        wheel = as_real_array(options["failed_wheel"], "options['failed_wheel']", f"wheel indices in [-1, {nw - 1}], scalar or ({n},)")
        time = as_real_array(options["failure_time"], "options['failure_time']", f"times [s] >= 0, scalar or ({n},)")
        for name, arr in (("failed_wheel", wheel), ("failure_time", time)):
            if arr.shape not in ((), (n,)):
                raise ValueError(f"options[{name!r}] has shape {arr.shape}; give a scalar or ({n},).")
        if not np.all((wheel == np.round(wheel)) & (wheel >= -1) & (wheel < nw)):  # NaN fails
            raise ValueError(f"options['failed_wheel'] must be wheel indices in [-1, {nw - 1}] (-1: no failure), got {wheel.tolist()}.")
        if not np.all(np.isfinite(time) & (time >= 0.0)):
            raise ValueError(f"options['failure_time'] must be finite times >= 0 [s], got {time.tolist()}.")
        as_rows = {"failed_wheel": wheel, "failure_time": time}
        return {k: np.broadcast_to(v, (n,)).astype(np.float64) for k, v in as_rows.items()}

    def reset_state(self, core: AttitudeCore, idx: NDArray[np.intp], options: Mapping[str, Any]) -> None:
        """The given wheel speeds, and the speed rows of the outputs (the core zeroed the actions and torques)."""
        wx, wy, nw = core._actuator_x, core._actuator_y, self.n_wheels
        speeds = options.get("wheel_speeds")
        if speeds is not None:
            core._x[idx, wx : wx + nw] = speeds if speeds.ndim == 1 else speeds[idx]
        if "failed_wheel" in options:  # replaces the episode's drawn failure (start_episode made every wheel available)
            r = core._uncertainty_p
            core._p[idx, r + UN_FAIL_WHEEL] = options["failed_wheel"][idx]
            core._p[idx, r + UN_FAIL_TIME] = options["failure_time"][idx]
        s = wy + Y_SPEEDS * nw
        core._y[s : s + nw, idx] = core._x[idx, wx : wx + nw].T

    # ------------------------------------------------------------------------ what it offers
    def nominal(self, core: AttitudeCore) -> dict[str, Any]:
        """The nominal wheel set and where the speeds are observed."""
        w = self.wheels
        index = core._obs_actuator
        return {
            "wheel_axes": w.axes,
            "wheel_inertia": w.inertia,
            "wheel_max_torque": w.max_torque,
            "wheel_max_speed": w.max_speed,
            "wheel_speed_observation": (index, w.max_speed),
        }

    def true_axes(self, core: AttitudeCore) -> Array:
        """The TRUE wheel spin axes of every spacecraft, unit vectors in B, (N, n_wheels, 3) (a copy)."""
        cols = core._p[:, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * self.n_wheels].reshape(core.num_envs, self.n_wheels, P_WHEEL_STRIDE)
        return cols[:, :, PW_AXIS : PW_AXIS + 3].copy()

    def available(self, core: AttitudeCore) -> NDArray[np.bool_]:
        """Which wheels can apply torque, (N, n_wheels) bool (a copy)."""
        cols = core._p[:, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * self.n_wheels].reshape(core.num_envs, self.n_wheels, P_WHEEL_STRIDE)
        return cols[:, :, PW_AVAILABLE] > 0.0

    def effort(self, info: Mapping[str, Array], control_period: float) -> Array:
        """``sum over steps of sum_i |u_i| * control_period`` [N m s], the motor torques' L1 norm."""
        return np.abs(info["wheel_torques"]).sum(axis=2).sum(axis=0) * control_period
