"""``AttitudeGym/OrbitAxisSpin-v0``: put a body axis on an orbit-frame axis and spin about it.

Decision (issue 26): the reference is initialised from the navigated attitude. The memo
(AVS-SIM-orbitAxisSpin, section 4) initialises the spin angle ``phi_spin,0`` from "the actual body frame"
``[BN]``, which in flight is what navigation says: Basilisk's ``orbitAxisSpin`` reads it from its
``attNavInMsg``, and a flight reference cannot start from a truth it never sees. So at reset the spin angle is
initialised the short way from the navigated attitude (``sigma_BN_nav``, equal to the true one without
``attitude_noise_deg``), and that one reference is used twice: by the guidance on the navigated state (the
observation) and on the true state (the reward, ``info["attitude_error_deg"]``, ``true_sigma_BR``). With
star-tracker noise the reference therefore starts up to the noise's rotation about the spin axis away from where
the true attitude would have put it; the true error is measured against the reference the spacecraft flies.
``tests/test_hardening.py`` checks the spin angle against the navigated attitude of the reset.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.base import AttitudeEnv, AttitudeVectorEnv
from attitude_gym.envs.core import AttitudeCore
from attitude_gym.envs.dispatch import TaskKernels
from attitude_gym.envs.layout import C_MU, C_NAV, CFG_TASK, IX_TASK, OMEGA, REF_VALID, SIGMA, TASK, Block, Layout, R, V
from attitude_gym.envs.orbit import OrbitSampler
from attitude_gym.envs.step import _finish, _get3, _nav_state, _set_guidance, _set_true_error
from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _dcm_to_mrp
from attitude_gym.guidance.orbit_axis_spin import OrbitAxisSpin, _initial_spin_angle, _spun_reference
from attitude_gym.guidance.orbit_frames import _orbit_frame, orbit_frame_arrays
from attitude_gym.guidance.tracking_error import _tracking_error

__all__ = ["OrbitAxisSpinEnv", "OrbitAxisSpinVectorEnv"]

MU_EARTH = 3.986004418e14  # [m^3/s^2]
R_EARTH = 6378.1363e3  # [m]


#: The task's blocks: its state column, constants and indices (``attitude_gym.envs.layout``).
TASK_STATE = Layout("x", [Block("spin_angle", 1, "rad", "spin angle phi of the reference")], start=TASK)
TASK_CONSTANTS = Layout(
    "cfg",
    [Block("velocity_frame", 1, "-", "1.0: the velocity frame, 0.0: the Hill frame"), Block("omega_spin", 1, "rad/s", "spin rate")],
    start=CFG_TASK,
)
TASK_INDICES = Layout("ix", [Block("o_spin", 1, "-", "orbit axis to spin about"), Block("b_spin", 1, "-", "body axis")], start=IX_TASK)
PHI = TASK_STATE["spin_angle"]
K_VELOCITY, K_OMEGA_SPIN = TASK_CONSTANTS["velocity_frame"], TASK_CONSTANTS["omega_spin"]
IX_O_SPIN, IX_B_SPIN = TASK_INDICES["o_spin"], TASK_INDICES["b_spin"]


@jit_inline
def _orbit_reference(x, n, cfg):
    """``sigma_R0N``, ``omega_R0N_N``, ``domega_R0N_N`` of the configured orbit frame."""
    R0N, omega, domega = _orbit_frame(cfg[K_VELOCITY] > 0.0, _get3(x, n, R), _get3(x, n, V), cfg[C_MU])
    return _dcm_to_mrp(R0N), omega, domega


@jit_inline
def _guidance(x, y, keys, cfg, ix, n, step, dt):
    """Orbit frame -> orbitAxisSpin (spin angle advanced by ``dt`` [s]) -> tracking error: spin angle in ``x``, message in ``y``.

    The message is the navigated state's (``_nav_state``); with a navigation option the true state's errors are stored too.
    """
    sigma_R0N, omega_R0N_N, domega_R0N_N = _orbit_reference(x, n, cfg)
    x[n, PHI] = x[n, PHI] + cfg[K_OMEGA_SPIN] * dt
    ref = _spun_reference(sigma_R0N, omega_R0N_N, domega_R0N_N, x[n, PHI], ix[IX_O_SPIN], ix[IX_B_SPIN], cfg[K_OMEGA_SPIN])
    sigma_BN, omega_BN_B = _nav_state(x, y, n, cfg, ix)
    _set_guidance(y, n, _tracking_error(sigma_BN, omega_BN_B, ref[0], ref[1], ref[2]))
    if cfg[C_NAV] > 0.0:
        _set_true_error(y, n, ix, _tracking_error(_get3(x, n, SIGMA), _get3(x, n, OMEGA), ref[0], ref[1], ref[2]))
    y[REF_VALID, n] = 1.0


@jit
def _start_episode(x, y, cfg, ix, n):
    """Initialise the spin angle the short way from the navigated attitude."""
    sigma_R0N = _orbit_reference(x, n, cfg)[0]
    x[n, PHI] = _initial_spin_angle(_nav_state(x, y, n, cfg, ix)[0], sigma_R0N, ix[IX_O_SPIN], ix[IX_B_SPIN])


KERNELS = TaskKernels("orbit_axis_spin", guidance=_guidance, finish=_finish, start_episode=_start_episode)


class OrbitAxisSpinCore(AttitudeCore):
    """Earth-orbit task: guidance ``hill_point`` / ``velocity_point`` -> ``OrbitAxisSpin`` -> tracking error.

    Args (beyond ``AttitudeCore``'s):
        orbit_frame: ``"hill"`` or ``"velocity"``, the orbit frame R0.
        o_spin: orbit axis index to spin about (0, 1, 2).
        b_spin: body axis index to put on it (0, 1, 2).
        omega_spin: spin rate [rad/s], at most 0.25 / dt in magnitude (half the RK4's accurate range).
        altitude_range: circular-orbit altitude range [m] for the semi-major axis.
        max_eccentricity: eccentricity drawn from U(0, max); the periapsis must stay 100 km up.
    """

    mu = MU_EARTH
    task_state, task_constants, task_indices = TASK_STATE, TASK_CONSTANTS, TASK_INDICES
    kernels = KERNELS

    def __init__(
        self,
        num_envs: int,
        *,
        orbit_frame: str = "hill",
        o_spin: int = 0,
        b_spin: int = 2,
        omega_spin: float = float(np.deg2rad(0.5)),
        altitude_range: tuple[float, float] = (400e3, 800e3),
        max_eccentricity: float = 0.01,
        **kwargs: Any,
    ) -> None:
        if orbit_frame not in ("hill", "velocity"):
            raise ValueError(f"orbit_frame must be 'hill' or 'velocity', got {orbit_frame!r}.")
        self.orbit_frame = orbit_frame
        self.spin = OrbitAxisSpin(o_spin, b_spin, omega_spin)
        self.orbits = OrbitSampler(self.mu, R_EARTH, altitude_range, max_eccentricity)
        super().__init__(num_envs, **kwargs)
        self._check_rate("omega_spin", self.spin.omega_spin)

    def _task_config(self) -> dict[str, Any]:
        return {"velocity_frame": 1.0 if self.orbit_frame == "velocity" else 0.0, "omega_spin": self.spin.omega_spin}

    def _task_indices(self) -> dict[str, Any]:
        return {"o_spin": self.spin.o_spin, "b_spin": self.spin.b_spin}

    @property
    def spin_angle(self) -> NDArray[np.float64]:
        """Spin angle ``phi`` [rad] of every spacecraft's reference, (N,)."""
        return self._x[:, PHI].copy()

    def _pointing(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        R0N = orbit_frame_arrays(self.orbit_frame == "velocity", self.r_BN_N[i], self.v_BN_N[i], self.mu)[0]  # spacecraft i only
        return np.eye(3)[self.spin.b_spin], R0N[self.spin.o_spin]


class OrbitAxisSpinEnv(AttitudeEnv):
    """Spin about an orbit-frame axis (Basilisk orbitAxisSpin guidance).

    ## Description

    A rigid spacecraft (full inertia tensor, default about 10 kg m^2) in a randomised
    low Earth orbit is turned by a commanded body torque (``actuator="wheels"``, the
    ``...Wheels-v0`` ids: by the motor torques of a 4-wheel pyramid). Basilisk's flight guidance
    defines the task: the Hill frame (``orbit_frame="hill"``: i_r, i_theta, i_h) or the
    velocity frame (``"velocity"``: i_n, i_v, i_h) feeds ``OrbitAxisSpin``, which asks
    body axis ``b_spin`` to lie on orbit axis ``o_spin`` and spin about it at
    ``omega_spin``. The spin angle is initialised the short way from the navigated attitude at
    every reset (with star-tracker noise, ``attitude_noise_deg``, what navigation says, as Basilisk's
    ``orbitAxisSpin`` reads ``navAttMsg``: see the module docstring). The observation is the attitude
    tracking error of the body relative to that reference; the reward is computed from it.

    Dynamics: Euler's equations and MRP kinematics by RK4 (``dt``, default 0.1 s), the
    torque held over each control period (one env step, default 1 s); Kepler orbit.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: body torque ``torque_B = action * max_torque`` [N m]
    (default 0.05 N m per axis). Out-of-range actions are clipped to [-1, 1]; NaN or
    infinite actions raise ``ValueError``.

    With ``actuator="wheels"`` (``AttitudeGym/OrbitAxisSpinWheels-v0``): ``Box(-1, 1, (n_wheels,), float32)``, the motor
    torque of each reaction wheel as a fraction of ``wheel_max_torque`` (default 4 wheels in a pyramid, 0.01 N m,
    0.2 N m s at 6000 rpm; ``envs.wheels``); the body feels ``torque_B = -sum_i g_i u_i``. A wheel at its speed
    limit ``wheel_max_speed`` gets no torque that would spin it further.

    ## Observation Space

    ``Box(-1, 1, (18,), float32)``: the guidance message ``AttGuidMsg``, each vector divided by its
    scale and clipped to [-1, 1], then the attitude and rate errors again through the signed
    square root ``x -> x_hat sqrt(min(|x|, 1))``, which magnifies small residuals
    (``observation_scaling="hybrid"``; ``"linear"`` keeps entries 0-11 only, ``"sqrt"`` maps
    entries 0-11 by the square root instead), see ``envs.observation``:

    | index | quantity    | unit     | scale             |
    |-------|-------------|----------|-------------------|
    | 0-2   | sigma_BR    | -        | 1                 |
    | 3-5   | omega_BR_B  | rad/s    | ``rate_scale`` (0.5) |
    | 6-8   | omega_RN_B  | rad/s    | ``rate_scale`` (0.5) |
    | 9-11  | domega_RN_B | rad/s^2  | ``accel_scale`` (0.01) |
    | 12-14 | sqrt map of sigma_BR   | - | 1             |
    | 15-17 | sqrt map of omega_BR_B | rad/s | ``rate_scale`` |
    | 18-20 | previous action | - | only with ``observe_action=True`` |
    | last 3 | integral of sigma_BR | s | only with ``observe_error_integral=True`` (see ``envs.core``) |
    | last n_wheels | wheel speeds | rad/s | ``wheel_max_speed``, only with ``actuator="wheels"`` (``wheel_speed_observation``) |

    With wheels the previous action (``observe_action=True``) has ``n_wheels`` entries.
    ``info`` holds ``sigma_BN`` and ``omega_BN_B`` (the true body state) in both modes, and with wheels
    ``wheel_speeds`` [rad/s], ``wheel_torques`` [N m] (applied, mean over the step, after clipping and speed limit)
    and ``torque_B`` (the body torque the wheels exert, mean over the step).

    ``ObservationScaling.decode`` inverts the map, and ``omega_BN_B = omega_BR_B + omega_RN_B``,
    so a PD law acts from the observation alone.

    ## Rewards

    ``r = -(w_att (Phi/pi)^p + w_rate min(|omega_BR_B|/rate_scale, 1) + w_ctrl |action|^2/3)``,
    ``Phi`` the principal angle of ``sigma_BR``, ``p`` = ``attitude_exponent`` (0.5, steep near
    zero error so that residual errors matter); weights ``attitude_weight`` (1),
    ``rate_weight`` (0.1), ``control_weight`` (0.01). ``action_rate_weight`` ``w_du`` (default 0)
    adds ``w_du sum_i |a_i - a_prev_i| / 3``, a price on torque changes (``a_prev`` is the previous
    action, 0 at reset; a policy can only avoid the price knowingly with ``observe_action=True``).
    Per step the reward lies in ``[-(w_att + w_rate + w_ctrl + 2 w_du), 0]`` (``core.reward_range``), but for
    a terminating step (see Episode End).

    ## Starting State

    Attitude uniform over SO(3); body rate uniform in a ball of ``max_initial_rate``
    (0.02 rad/s); orbit: altitude U(400, 800) km, eccentricity U(0, 0.01), orbit normal
    uniform on the sphere, node, periapsis and true anomaly U(0, 2 pi).
    ``reset(options={"sigma_BN": ..., "omega_BN_B": ...})`` sets attitude and rate exactly
    (a rate of at most ``0.5 / dt``, else ``ValueError``).
    Inertia and torque limit can be randomised (``inertia_randomization``,
    ``max_torque_randomization``).

    ## Episode End

    Truncation after ``max_episode_steps`` = 300 steps (300 s, enough for a 180 deg slew
    and settling at the default torque limit). Termination only when the body's rate leaves
    the RK4's accurate range, ``|omega_BN_B| dt > 0.5`` rad in an integration step (a spin-up by
    saturated torque): that step keeps the state it started from and is rewarded
    ``core.terminal_reward`` (10,000 steps of the worst reward), so ending early never pays
    (see ``envs.core``). The task has no other failure state.

    ## Arguments

    Actuator (``actuator`` "torque" or "wheels", the wheel set, reset option ``"wheel_speeds"``) and uncertainty
    options (all off by default, hidden from the controllers): every id takes them; their ranges are in
    ``envs.core.AttitudeCore``, what each models in ``envs.uncertainty``, their documented levels in ``envs.uncertainty_levels``.

    ``orbit_frame``, ``o_spin`` (0), ``b_spin`` (2), ``omega_spin`` [rad/s] (0.5 deg/s),
    ``altitude_range`` [m], ``max_eccentricity``, and the spacecraft arguments of
    ``envs.core.AttitudeCore``: ``inertia``, ``max_torque``, ``dt``, ``control_period``,
    ``max_initial_rate``, ``inertia_randomization``, ``max_torque_randomization``,
    ``disturbance_torque``, ``disturbance_torque_std``, ``gravity_gradient``, reward
    weights, ``action_rate_weight``, ``rate_scale``, ``accel_scale``, ``observation_scaling``,
    ``observe_action``, ``observe_error_integral``, ``integral_gate_deg``, ``integral_time``;
    ``render_mode`` ("human", "rgb_array").

    ## Version History

    * v0: initial version.

    ## Example

    >>> import gymnasium as gym, attitude_gym.envs
    >>> env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape
    (18,)
    """

    core_class = OrbitAxisSpinCore


class OrbitAxisSpinVectorEnv(AttitudeVectorEnv):
    """Native vector version of :class:`OrbitAxisSpinEnv`: ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``."""

    core_class = OrbitAxisSpinCore
