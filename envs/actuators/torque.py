"""The ideal body-torque actuator (``actuator="torque"``): the action times the per-axis limits is the body torque.

The action is ``Box(-1, 1, (3,))``; ``torque_B = action * max_torque`` [N m] is held over the control period, plus
the disturbances, with optional control delay and torque-axis misalignment (``attitude_gym.envs.uncertainty``:
``R`` times the commanded torque). Its effort in the reward is ``|u|^2 / 3``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.actuators.base import Actuator, Array
from attitude_gym.envs.dynamics import L_OMEGA, L_SIGMA, _in_range, _lane3, _load_lane_gravity, _load_lane_state, _new_lanes, _rk4_lanes
from attitude_gym.envs.layout import (
    C_DELAY,
    C_DT,
    C_GG,
    C_MISALIGN,
    C_MU,
    C_SHARED_ACTUATOR,
    C_SHARED_INERTIA,
    C_W_CTRL,
    C_W_DU,
    I_ACTUATOR_Y,
    I_DELAY_X,
    I_SUBSTEPS,
    I_UNCERTAINTY_P,
    OMEGA,
    OUT_OF_RANGE,
    P_GYRO,
    P_INERTIA,
    P_INERTIA_INV,
    P_MAX_TORQUE,
    R_CTRL,
    R_DU,
    SIGMA,
    TORQUE,
    UN_MISALIGN,
    Block,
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
from attitude_gym.guidance.compiler import jit
from attitude_gym.guidance.kinematics import _dot, _matvec

if TYPE_CHECKING:
    from attitude_gym.envs.core import AttitudeCore

__all__ = ["TorqueActuator"]


@jit
def _advance_block(x, p, y, keys, steps, cfg, ix, actions, start, stop):
    """One control period of spacecraft ``start..stop-1`` (at most ``LANES``); returns how many left the accurate range.

    Clips the actions and holds the torques: attitudes by RK4 (in lanes), orbits by Kepler, then the time.
    A spacecraft whose rate left the RK4's accurate range in any RK4 step keeps the attitude and rate
    it started the step from and is flagged in ``y[OUT_OF_RANGE]`` (its episode ends). The torque limits are
    read from row 0 of ``p`` when every spacecraft has the same (``C_SHARED_ACTUATOR``), the inertia when
    ``C_SHARED_INERTIA``: that row stays in cache. The options' flags are read once, before the loop.
    """
    w = _new_lanes(stop - start)
    gg = cfg[C_GG] > 0.0
    shared = cfg[C_SHARED_INERTIA] > 0.0
    shared_limits = cfg[C_SHARED_ACTUATOR] > 0.0
    delay, drawn_delay = cfg[C_DELAY] > 0.0, cfg[C_DELAY] > 1.0
    misalign = cfg[C_MISALIGN] > 0.0
    disturbances = _disturbance_options(cfg)
    w_du, w_ctrl = cfg[C_W_DU], cfg[C_W_CTRL]
    a = ix[I_ACTUATOR_Y]  # the action block
    for lane in range(stop - start):
        n = start + lane
        q = 0 if shared else n  # the row of p holding this spacecraft's inertia
        u = (min(max(actions[n, 0], -1.0), 1.0), min(max(actions[n, 1], -1.0), 1.0), min(max(actions[n, 2], -1.0), 1.0))
        du = 0.0  # three terms written out, as the tuple's entries
        du += abs(u[0] - y[a, n])
        du += abs(u[1] - y[a + 1, n])
        du += abs(u[2] - y[a + 2, n])
        _set3_rows(y, a, n, u)
        y[R_DU, n] = w_du * du / 3.0
        y[R_CTRL, n] = w_ctrl * _dot(u, u) / 3.0
        # the body torque applied: R times the (delayed) clipped action times the limits, in registers (a helper
        # taking the flags as a tuple ran the loop 8 % slower), stored once
        limit = _get3(p, 0 if shared_limits else n, P_MAX_TORQUE)
        if delay:
            _push_delay(x, p, y, n, ix, a, 3, drawn_delay)
            b = ix[I_DELAY_X]
            torque = (x[n, b] * limit[0], x[n, b + 1] * limit[1], x[n, b + 2] * limit[2])
        else:
            torque = (u[0] * limit[0], u[1] * limit[1], u[2] * limit[2])
        if misalign:
            r = ix[I_UNCERTAINTY_P] + UN_MISALIGN
            torque = (
                p[n, r] * torque[0] + p[n, r + 1] * torque[1] + p[n, r + 2] * torque[2],
                p[n, r + 3] * torque[0] + p[n, r + 4] * torque[1] + p[n, r + 5] * torque[2],
                p[n, r + 6] * torque[0] + p[n, r + 7] * torque[1] + p[n, r + 8] * torque[2],
            )
        _set3_rows(y, TORQUE, n, torque)
        total = _add_disturbances(p, keys, steps, ix, n, torque, disturbances)
        G = (
            *(p[q, P_GYRO], p[q, P_GYRO + 1], p[q, P_GYRO + 2], p[q, P_GYRO + 3], p[q, P_GYRO + 4], p[q, P_GYRO + 5]),
            *(p[q, P_GYRO + 6], p[q, P_GYRO + 7], p[q, P_GYRO + 8], p[q, P_GYRO + 9], p[q, P_GYRO + 10], p[q, P_GYRO + 11]),
            *(p[q, P_GYRO + 12], p[q, P_GYRO + 13], p[q, P_GYRO + 14], p[q, P_GYRO + 15], p[q, P_GYRO + 16], p[q, P_GYRO + 17]),
        )
        J_inv = _get33(p, q, P_INERTIA_INV)
        _load_lane_state(w, lane, _get3(x, n, SIGMA), _get3(x, n, OMEGA), _matvec(J_inv, total), G)
        if gg:
            _load_lane_gravity(w, lane, _get33(p, q, P_INERTIA), J_inv, _get3(x, n, R))
    if gg:
        _rk4_lanes(w, stop - start, ix[I_SUBSTEPS], cfg[C_DT], cfg[C_MU], True)
    else:
        _rk4_lanes(w, stop - start, ix[I_SUBSTEPS], cfg[C_DT], cfg[C_MU], None)
    out = 0
    for lane in range(stop - start):
        n = start + lane
        if _in_range(w, lane):
            _set3(x, n, SIGMA, _lane3(w, L_SIGMA, lane))
            _set3(x, n, OMEGA, _lane3(w, L_OMEGA, lane))
            y[OUT_OF_RANGE, n] = 0.0
        else:  # keep the attitude and rate the step started from, the last ones inside the accurate range
            y[OUT_OF_RANGE, n] = 1.0
            out += 1
        _advance_orbit_and_time(x, y, cfg, n)
    return out


@dataclass(frozen=True)
class TorqueArguments:
    """The torque actuator has no arguments of its own (its limit is the spacecraft's ``max_torque``)."""


class TorqueActuator(Actuator):
    """Commanded body torque: action 1 is ``max_torque`` [N m] on each axis (the core's spacecraft argument)."""

    name = "torque"
    advance_block = _advance_block
    NOMINAL: ClassVar[Mapping[str, str]] = {}
    Arguments = TorqueArguments

    def __init__(self, arguments: TorqueArguments) -> None:
        self.action_dim = 3
        self._layouts([], [Block("action", 3, "-", "clipped action, the body torque over its limits")], [])

    def constants(self, core: AttitudeCore) -> dict[str, Any]:
        """The torque-axis misalignment is applied in the kernel (``C_MISALIGN``); the limits are shared without their spread."""
        return {
            **super().constants(core),
            "misalignment": 1.0 if core.uncertainty.misalignment > 0.0 else 0.0,
            "shared_actuator": 1.0 if core.max_torque_randomization == 0.0 else 0.0,  # every row's limits are the nominal ones
        }

    def start_episode(self, core: AttitudeCore, idx: NDArray[np.intp], values: Mapping[str, Array]) -> None:
        """The episode's torque-axis misalignment ``R`` (one per spacecraft) into its uncertainty columns."""
        if "misalignment" in values:
            r = core._uncertainty_p + UN_MISALIGN
            core._p[idx, r : r + 9] = values["misalignment"].reshape(-1, 9)

    def effort(self, info: Mapping[str, Array], control_period: float) -> Array:
        """``sum over steps of |torque_B| * control_period`` [N m s]."""
        return np.linalg.norm(info["torque_B"], axis=2).sum(axis=0) * control_period
