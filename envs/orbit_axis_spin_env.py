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

import numba
import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.base import AttitudeEnv, AttitudeVectorEnv
from attitude_gym.envs.core import AttitudeCore
from attitude_gym.envs.orbit import OrbitSampler
from attitude_gym.envs.step import (
    BLOCK,
    C_MU,
    C_NAV,
    C_PERIOD,
    CFG_TASK,
    OMEGA,
    REF_VALID,
    SIGMA,
    TASK,
    R,
    V,
    _actions_finite,
    _advance_block,
    _finish,
    _get3,
    _nav_state,
    _navigate,
    _reset_common,
    _set_guidance,
    _set_true_error,
    pack_constants,
)
from attitude_gym.guidance._jit import jit, jit_parallel
from attitude_gym.guidance.kinematics import _dcm_to_mrp
from attitude_gym.guidance.orbit_axis_spin import OrbitAxisSpin, _initial_spin_angle, _spun_reference
from attitude_gym.guidance.orbit_frames import _orbit_frame, orbit_frame_arrays
from attitude_gym.guidance.tracking_error import _tracking_error

__all__ = ["OrbitAxisSpinEnv", "OrbitAxisSpinVectorEnv"]

MU_EARTH = 3.986004418e14  # [m^3/s^2]
R_EARTH = 6378.1363e3  # [m]


PHI = TASK  # state column: spin angle [rad]
K_VELOCITY, K_O_SPIN, K_B_SPIN, K_OMEGA_SPIN = CFG_TASK, CFG_TASK + 1, CFG_TASK + 2, CFG_TASK + 3  # constants


@jit
def _orbit_reference(x, n, cfg):
    """``sigma_R0N``, ``omega_R0N_N``, ``domega_R0N_N`` of the configured orbit frame."""
    R0N, omega, domega = _orbit_frame(cfg[K_VELOCITY] > 0.0, _get3(x, n, R), _get3(x, n, V), cfg[C_MU])
    return _dcm_to_mrp(R0N), omega, domega


@jit
def _guidance(x, y, n, cfg, dt):
    """Orbit frame -> orbitAxisSpin (spin angle advanced by ``dt`` [s]) -> tracking error: spin angle in ``x``, message in ``y``.

    The message is the navigated state's (``_nav_state``); with a navigation option the true state's errors are stored too.
    """
    sigma_R0N, omega_R0N_N, domega_R0N_N = _orbit_reference(x, n, cfg)
    x[n, PHI] = x[n, PHI] + cfg[K_OMEGA_SPIN] * dt
    ref = _spun_reference(sigma_R0N, omega_R0N_N, domega_R0N_N, x[n, PHI], int(cfg[K_O_SPIN]), int(cfg[K_B_SPIN]), cfg[K_OMEGA_SPIN])
    sigma_BN, omega_BN_B = _nav_state(x, y, n, cfg)
    _set_guidance(y, n, _tracking_error(sigma_BN, omega_BN_B, ref[0], ref[1], ref[2]))
    if cfg[C_NAV] > 0.0:
        _set_true_error(y, n, cfg, _tracking_error(_get3(x, n, SIGMA), _get3(x, n, OMEGA), ref[0], ref[1], ref[2]))
    y[REF_VALID, n] = 1.0


@jit
def _step_block(x, p, y, keys, steps, cfg, actions, obs, start, stop):
    """Spacecraft ``start`` to ``stop - 1``, one phase at a time (smaller compiled loops run faster); how many left the RK4's range."""
    out = _advance_block(x, p, y, keys, steps, cfg, actions, start, stop)
    for n in range(start, stop):
        steps[n] += 1
        _navigate(x, p, y, keys, steps[n], cfg, n)
        _guidance(x, y, n, cfg, cfg[C_PERIOD])
    for n in range(start, stop):
        _finish(y, n, cfg, obs)
    return out


@jit
def _step_serial(x, p, y, keys, steps, cfg, actions, obs):
    """One env step of every spacecraft; how many left the accurate range, or -1 (and nothing done) if an action is not finite."""
    if not _actions_finite(actions):
        return -1
    out = 0
    for start in range(0, x.shape[0], BLOCK):
        out += _step_block(x, p, y, keys, steps, cfg, actions, obs, start, min(start + BLOCK, x.shape[0]))
    return out


@jit_parallel
def _step_parallel(x, p, y, keys, steps, cfg, actions, obs):
    """``_step_serial`` on all cores, a block of spacecraft at a time."""
    if not _actions_finite(actions):
        return -1
    n_blocks = (x.shape[0] + BLOCK - 1) // BLOCK
    out = 0
    for b in numba.prange(n_blocks):
        out += _step_block(x, p, y, keys, steps, cfg, actions, obs, b * BLOCK, min((b + 1) * BLOCK, x.shape[0]))
    return out


@jit
def _reset(mask, x, p, y, keys, steps, cfg, obs):
    """Initialise the spin angle the short way and evaluate the guidance of the masked spacecraft."""
    for n in range(x.shape[0]):
        if mask[n]:
            _reset_common(x, y, steps, n)
            _navigate(x, p, y, keys, 0, cfg, n)
            sigma_R0N = _orbit_reference(x, n, cfg)[0]
            x[n, PHI] = _initial_spin_angle(_nav_state(x, y, n, cfg)[0], sigma_R0N, int(cfg[K_O_SPIN]), int(cfg[K_B_SPIN]))
            _guidance(x, y, n, cfg, 0.0)
            _finish(y, n, cfg, obs)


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
    task_state_size = 1  # the spin angle [rad], column PHI
    kernels = (_step_serial, _step_parallel, _reset)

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

    def _task_config(self) -> list[float]:
        velocity = 1.0 if self.orbit_frame == "velocity" else 0.0
        return pack_constants(
            CFG_TASK,
            (K_VELOCITY, velocity),
            (K_O_SPIN, self.spin.o_spin),
            (K_B_SPIN, self.spin.b_spin),
            (K_OMEGA_SPIN, self.spin.omega_spin),
            end=K_OMEGA_SPIN + 1,
        )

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
    low Earth orbit is turned by a commanded body torque. Basilisk's flight guidance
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
    ``envs.core.AttitudeCore``, what each models in ``envs.uncertainty``, their documented levels in ``envs.perturbations``.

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
