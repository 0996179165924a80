"""The declared layout of the spacecraft arrays: every block of ``x``, ``p``, ``y``, the constants and the indices, once.

``AttitudeCore`` (``attitude_gym.envs.core``) keeps N spacecraft in flat arrays so that one compiled call steps
them all: the state ``x`` (N, .) that carries over between steps, the parameters ``p`` (N, .) set at reset, the
outputs ``y`` (., N) of the last step (one row per quantity, so that a batch's info entries are contiguous), the
float constants ``cfg`` and the int64 indices ``ix`` of the configuration. Each array is a sequence of named blocks
(name, width, unit, doc) declared here, or, for the blocks an actuator or a task adds, in its own module with the
same ``Block``. The kernels read fixed blocks through module-level integers taken from these declarations
(``SIGMA = STATE["sigma_BN"]``); blocks whose place depends on the task or the actuator are found through ``ix``.
``AttitudeCore.info`` is built from the blocks that carry an ``info`` kind, so its keys are the declaration's.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CONSTANTS", "INDICES", "OUTPUTS", "PARAMETERS", "STATE", "Block", "Layout"]

#: ``Block.info`` kinds: a float (scalar per spacecraft), a flag (``value > 0``), a vector of the block's width.
FLOAT, FLAG, VECTOR = "float", "flag", "vector"


@dataclass(frozen=True)
class Block:
    """A named run of consecutive entries of one array.

    Args:
        name: the block's name; with ``info`` set, also its key in ``AttitudeCore.info``.
        width: number of entries (columns of ``x`` and ``p``, rows of ``y``, entries of ``cfg`` and ``ix``).
        unit: the unit of its values (``"-"``: none).
        doc: what it holds.
        info: ``FLOAT``, ``FLAG`` or ``VECTOR`` when the block is an info entry, else None.
    """

    name: str
    width: int
    unit: str
    doc: str
    info: str | None = None


class Layout:
    """Blocks laid end to end from ``start``: ``layout["name"]`` is a block's first index, ``layout.size`` the end."""

    def __init__(self, array: str, blocks: Iterable[Block], start: int = 0) -> None:
        self.array, self.blocks, self.start = array, tuple(blocks), start
        self.offsets: dict[str, int] = {}
        k = start
        for b in self.blocks:
            if b.name in self.offsets or b.width < 0 or b.info not in (None, FLOAT, FLAG, VECTOR):
                raise ValueError(f"layout of {array}: block {b.name!r} is repeated, has a negative width or an unknown info kind.")
            self.offsets[b.name] = k
            k += b.width
        self.end = k

    @property
    def size(self) -> int:
        """Entries from 0 to the end of the last block."""
        return self.end

    def __getitem__(self, name: str) -> int:
        return self.offsets[name]

    def __contains__(self, name: object) -> bool:
        return name in self.offsets

    def block(self, name: str) -> Block:
        """The block named ``name``."""
        return next(b for b in self.blocks if b.name == name)

    def pack(self, values: Mapping[str, Any], dtype: type = float) -> list[Any]:
        """The entries of every block from ``values`` (one value or ``width`` values per block name), in layout order.

        ``AssertionError`` naming the block when a value is missing, unknown or of the wrong width.
        """
        unknown = set(values) - set(self.offsets)
        assert not unknown, f"layout of {self.array}: no blocks {sorted(unknown)}"
        out: list[Any] = []
        for b in self.blocks:
            assert b.name in values, f"layout of {self.array}: no value for block {b.name!r}"
            v = [dtype(e) for e in np.ravel(values[b.name])]
            assert len(v) == b.width, f"layout of {self.array}: block {b.name!r} has width {b.width}, got {len(v)} values"
            out.extend(v)
        return out

    def table(self) -> str:
        """The blocks as a markdown table (index, name, unit, doc)."""
        rows = ["| index | name | unit | quantity |", "|---|---|---|---|"]
        for b in self.blocks:
            k = self.offsets[b.name]
            index = f"{k}" if b.width == 1 else f"{k}-{k + b.width - 1}"
            rows.append(f"| {index} | {b.name} | {b.unit} | {b.doc} |")
        return "\n".join(rows)


def info_blocks(layouts: Sequence[Layout]) -> list[tuple[str, Block, int]]:
    """``(array, block, offset)`` of every info block of ``layouts``, in their order."""
    return [(lay.array, b, lay[b.name]) for lay in layouts for b in lay.blocks if b.info is not None]


# ------------------------------------------------------------------------ state x (N, .)
#: The state columns every spacecraft has; the task's state follows, then the actuator's, then the delay buffer.
STATE = Layout(
    "x",
    [
        Block("sigma_BN", 3, "-", "MRPs of [BN], the true attitude", VECTOR),
        Block("omega_BN_B", 3, "rad/s", "true body rate", VECTOR),
        Block("r_BN_N", 3, "m", "position relative to the central body"),
        Block("v_BN_N", 3, "m/s", "velocity"),
    ],
)

# ---------------------------------------------------------------------- outputs y (., N)
#: The output rows every spacecraft has; the task's rows follow, then the actuator's, then the navigation block.
OUTPUTS = Layout(
    "y",
    [
        Block("attitude_error_deg", 1, "deg", "principal angle of the true sigma_BR", FLOAT),
        Block("rate_error", 1, "rad/s", "|true omega_BR_B|", FLOAT),
        Block("torque_B", 3, "N m", "body torque applied, mean over the last step (after delay and misalignment)", VECTOR),
        Block("time", 1, "s", "time since reset", FLOAT),
        Block("reference_valid", 1, "-", "1.0 while the guidance has a reference, else 0.0", FLAG),
        Block("sigma_BR", 3, "-", "guidance message: attitude error MRPs (navigated state)", VECTOR),
        Block("omega_BR_B", 3, "rad/s", "guidance message: rate error", VECTOR),
        Block("omega_RN_B", 3, "rad/s", "guidance message: reference rate", VECTOR),
        Block("domega_RN_B", 3, "rad/s^2", "guidance message: reference acceleration", VECTOR),
        Block("reward_attitude", 1, "-", "attitude cost w_att (Phi / pi)^p", FLOAT),
        Block("reward_rate", 1, "-", "rate cost w_rate min(|omega_BR_B| / rate_scale, 1)", FLOAT),
        Block("reward_control", 1, "-", "control cost w_ctrl times the actuator's effort", FLOAT),
        Block("reward_action_rate", 1, "-", "action-rate cost w_du sum |u - u_prev| / action_dim", FLOAT),
        Block("reward", 1, "-", "reward of the last step"),
        Block("integral", 3, "s", "conditional integral of sigma_BR, kept from step to step"),
        Block("out_of_range", 1, "-", "1.0: the last step's rate left the RK4's accurate range (terminated)"),
    ],
)

#: Rows from ``ix[NAV_Y]`` with a navigation option (``attitude_gym.envs.uncertainty``).
NAVIGATION = Layout(
    "y",
    [
        Block("sigma_BN_nav", 3, "-", "attitude the guidance saw", VECTOR),
        Block("omega_BN_B_nav", 3, "rad/s", "rate the guidance saw", VECTOR),
        Block("true_sigma_BR", 3, "-", "attitude error of the true state", VECTOR),
        Block("true_omega_BR_B", 3, "rad/s", "rate error of the true state", VECTOR),
    ],
)

# ------------------------------------------------------------------- parameters p (N, .)
#: The parameter columns every spacecraft has; the actuator's columns follow, then the uncertainty values.
PARAMETERS = Layout(
    "p",
    [
        Block("inertia", 9, "kg m^2", "inertia [I], row-major"),
        Block("inertia_inv", 9, "1/(kg m^2)", "[I]^-1, row-major"),
        Block("max_torque", 3, "N m", "per-axis torque limits"),
        Block("gyro", 18, "1/rad", "gyroscopic coefficients of [I] (envs.dynamics._gyroscopic_coefficients)"),
    ],
)

#: Columns from ``ix[UNCERTAINTY_P]``: the per-episode uncertainty values, set at reset.
UNCERTAINTY_PARAMETERS = Layout(
    "p",
    [
        Block("disturbance", 3, "N m", "the episode's constant disturbance torque"),
        Block("gyro_bias", 3, "rad/s", "the episode's gyro bias"),
        Block("misalignment", 9, "-", "torque-axis rotation R, row-major (torque actuator)"),
        Block("failed_wheel", 1, "-", "index of the wheel that fails (-1.0: none)"),
        Block("failure_time", 1, "s", "when it fails"),
        Block("control_delay", 1, "control periods", "the episode's control delay (the delay buffer's write slot)"),
    ],
)

# ------------------------------------------------------------------- float constants cfg
#: Entries of the constant vector shared by every task; the task's follow from ``CFG_TASK``.
CONSTANTS = Layout(
    "cfg",
    [
        Block("dt", 1, "s", "RK4 step"),
        Block("control_period", 1, "s", "env step"),
        Block("mu", 1, "m^3/s^2", "gravitational parameter"),
        Block("gravity_gradient", 1, "-", "1.0: gravity-gradient torque on"),
        Block("disturbance_torque", 3, "N m", "constant disturbance"),
        Block("disturbance_torque_std", 1, "N m", "std of the random disturbance per step"),
        Block("attitude_weight", 1, "-", "w_att"),
        Block("rate_weight", 1, "-", "w_rate"),
        Block("control_weight", 1, "-", "w_ctrl"),
        Block("attitude_exponent", 1, "-", "p"),
        Block("rate_scale", 1, "rad/s", "rate scale of observation and reward"),
        Block("accel_scale", 1, "rad/s^2", "acceleration scale of the observation"),
        Block("shared_inertia", 1, "-", "1.0: every spacecraft has the nominal inertia (read from row 0 of p)"),
        Block("action_rate_weight", 1, "-", "w_du"),
        Block("integral_gate", 1, "rad", "attitude error below which the integral runs"),
        Block("integral_scale", 1, "s", "the integral's observation scale"),
        Block("terminal_reward", 1, "-", "reward of a step that left the accurate range"),
        Block("actuator_obs_scale", 8, "-", "scales of the actuator's observation entries (wheels: 1 / speed limit)"),
        Block("navigation", 1, "-", "1.0: the guidance sees the navigated state"),
        Block("attitude_noise", 1, "rad", "star-tracker noise"),
        Block("gyro_noise", 1, "rad/s", "gyro noise"),
        Block("misalignment", 1, "-", "1.0: torque-axis misalignment on"),
        Block("disturbance_episode", 1, "-", "1.0: per-episode disturbance on"),
        Block("failures", 1, "-", "1.0: wheel failures on"),
        Block("delay", 1, "-", "1.0: a control delay is on, 2.0: drawn per episode (control_delay_max)"),
        Block("shared_actuator", 1, "-", "1.0: every spacecraft's actuator parameters (torque limits; wheel set, [M]) are row 0's of p"),
    ],
)

# ------------------------------------------------------------------------ indices ix (int64)
#: The int64 entries of the configuration: counts and the first index of every block whose place varies.
INDICES = Layout(
    "ix",
    [
        Block("substeps", 1, "-", "RK4 steps per env step"),
        Block("obs_mode", 1, "-", "ObservationScaling.mode_index"),
        Block("obs_action", 1, "-", "first observation entry of the previous action, or -1"),
        Block("obs_integral", 1, "-", "first observation entry of the error integral, or -1"),
        Block("obs_actuator", 1, "-", "first observation entry of the actuator's entries, or -1"),
        Block("actuator_obs_y", 1, "-", "first output row the actuator's observation entries are read from"),
        Block("actuator_obs_size", 1, "-", "number of the actuator's observation entries"),
        Block("action_y", 1, "-", "first output row of the clipped action"),
        Block("action_dim", 1, "-", "entries of one action"),
        Block("actuator_x", 1, "-", "first state column of the actuator's state"),
        Block("actuator_y", 1, "-", "first output row of the actuator's outputs"),
        Block("delay", 1, "-", "control delay [control periods]"),
        Block("delay_x", 1, "-", "first state column of the delay buffer"),
        Block("nav_y", 1, "-", "first output row of the navigation block"),
        Block("uncertainty_p", 1, "-", "first parameter column of the per-episode uncertainty values"),
    ],
)

# Fixed offsets, as module-level integers for the kernels (numba reads them as compile-time constants).
SIGMA, OMEGA, R, V = (STATE[b.name] for b in STATE.blocks)
TASK = STATE.size  # first column of the task's own state
ATT_ERR_DEG, RATE_ERR, TORQUE, TIME, REF_VALID = (OUTPUTS[b.name] for b in OUTPUTS.blocks[:5])
GUID = OUTPUTS["sigma_BR"]  # the guidance message: 12 rows, sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B
G_SIGMA_BR, G_OMEGA_BR_B, G_OMEGA_RN_B, G_DOMEGA_RN_B = (OUTPUTS[b.name] for b in OUTPUTS.blocks[5:9])
R_ATT, R_RATE, R_CTRL, R_DU, REWARD, INTEGRAL, OUT_OF_RANGE = (OUTPUTS[b.name] for b in OUTPUTS.blocks[9:])
OUT_TASK = OUTPUTS.size  # first row of the task's own outputs
NY_SIGMA, NY_OMEGA, NY_TRUE_SIGMA_BR, NY_TRUE_OMEGA_BR = (NAVIGATION[b.name] for b in NAVIGATION.blocks)
NY_SIZE = NAVIGATION.size
P_INERTIA, P_INERTIA_INV, P_MAX_TORQUE, P_GYRO = (PARAMETERS[b.name] for b in PARAMETERS.blocks)
P_ACTUATOR = PARAMETERS.size  # first column of the actuator's parameters
UN_DIST, UN_BIAS, UN_MISALIGN, UN_FAIL_WHEEL, UN_FAIL_TIME, UN_DELAY = (
    UNCERTAINTY_PARAMETERS[b.name] for b in UNCERTAINTY_PARAMETERS.blocks
)
UN_SIZE = UNCERTAINTY_PARAMETERS.size
C_DT, C_PERIOD, C_MU, C_GG, C_DIST, C_DIST_STD = (CONSTANTS[b.name] for b in CONSTANTS.blocks[:6])
C_W_ATT, C_W_RATE, C_W_CTRL, C_EXPONENT, C_RATE_SCALE, C_ACCEL_SCALE = (CONSTANTS[b.name] for b in CONSTANTS.blocks[6:12])
C_SHARED_INERTIA, C_W_DU, C_INTEGRAL_GATE, C_INTEGRAL_SCALE, C_TERMINAL_REWARD = (CONSTANTS[b.name] for b in CONSTANTS.blocks[12:17])
C_ACT_OBS_SCALE, C_NAV, C_ATT_NOISE, C_GYRO_NOISE = (CONSTANTS[b.name] for b in CONSTANTS.blocks[17:21])
C_MISALIGN, C_DIST_EPISODE, C_FAIL, C_DELAY, C_SHARED_ACTUATOR = (CONSTANTS[b.name] for b in CONSTANTS.blocks[21:])
CFG_TASK = CONSTANTS.size  # first entry of the task's constants
I_SUBSTEPS, I_OBS_MODE, I_OBS_ACTION, I_OBS_INTEGRAL = (INDICES[b.name] for b in INDICES.blocks[:4])
I_OBS_ACTUATOR, I_ACT_OBS_Y, I_ACT_OBS_SIZE = (INDICES[b.name] for b in INDICES.blocks[4:7])
I_ACTION_Y, I_ACTION_DIM, I_ACTUATOR_X, I_ACTUATOR_Y = (INDICES[b.name] for b in INDICES.blocks[7:11])
I_DELAY, I_DELAY_X, I_NAV_Y, I_UNCERTAINTY_P = (INDICES[b.name] for b in INDICES.blocks[11:])
IX_TASK = INDICES.size  # first entry of the task's indices
