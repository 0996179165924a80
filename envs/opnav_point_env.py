"""``AttitudeGym/OpNavPoint-v0`` and ``AttitudeGym/OpNavSearch-v0``: point a camera at a planet seen by optical navigation."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs import noise
from attitude_gym.envs.base import AttitudeEnv, AttitudeVectorEnv
from attitude_gym.envs.core import LIMITS, AttitudeCore
from attitude_gym.envs.dispatch import TaskKernels
from attitude_gym.envs.layout import C_NAV, CFG_TASK, FLAG, FLOAT, IX_TASK, OMEGA, OUT_TASK, REF_VALID, SIGMA, TASK, TIME, Block, Layout, R
from attitude_gym.envs.orbit import OrbitSampler
from attitude_gym.envs.step import _const3, _finish, _get3, _nav_state, _set3, _set_guidance, _set_true_error
from attitude_gym.guidance.compiler import jit, jit_inline
from attitude_gym.guidance.kinematics import _cross, _dot, _matTvec, _matvec, _mrp_to_dcm, _norm, _scale
from attitude_gym.guidance.opnav_point import OpNavPoint, _heading_available, _hold, _opnav_error
from attitude_gym.guidance.search_scan import MIN_SPACING_DEG, TABLE_SIZE, SpiralScan, _spiral_rate
from attitude_gym.guidance.validation import as_bounded_scalar, as_finite_scalar, as_nonnegative_scalar, as_positive_scalar, as_vector3

__all__ = ["OpNavPointEnv", "OpNavPointVectorEnv"]

MU_MARS = 4.282837e13  # [m^3/s^2]
SEARCH_PATTERNS = ("body_fixed", "spiral")
R_MARS = 3396.19e3  # [m]

#: The task's blocks (``attitude_gym.envs.layout``).
TASK_STATE = Layout(
    "x",
    [
        Block("held_N", 3, "m", "held heading in N"),
        Block("held_time", 1, "s", "its time"),
        Block("search_from", 1, "s", "time of the last heading (the spiral's start)"),
    ],
    start=TASK,
)
TASK_OUTPUTS = Layout(
    "y",
    [
        Block("heading_valid", 1, "-", "the camera measured the planet this step", FLAG),
        Block("pointing_error_deg", 1, "deg", "angle between the camera axis and the TRUE planet direction", FLOAT),
        Block("scan_phase", 1, "-", "the spiral scan's phase tau / T in [0, 1) (0 while a heading is available)"),
    ],
    start=OUT_TASK,
)
TASK_CONSTANTS = Layout(
    "cfg",
    [
        Block("h_c", 3, "-", "camera axis in B"),
        Block("e_180", 3, "-", "180 deg eigen-axis"),
        Block("small_angle", 1, "rad", "collinearity angle"),
        Block("search_rate", 3, "rad/s", "body-fixed search rate"),
        Block("spin_rate", 1, "rad/s", "spin rate about the heading"),
        Block("min_unit_mag", 1, "-", "smallest heading norm taken as a heading"),
        Block("time_out", 1, "s", "how long a heading is held"),
        Block("CB", 9, "-", "[CB], row-major"),
        Block("axis_C", 3, "-", "camera axis in C"),
        Block("cos_half_fov", 1, "-", "cos(fov / 2), -1: always in view"),
        Block("heading_noise", 1, "rad", "heading noise"),
        Block("scan", 1, "-", "1.0: the spiral scan"),
        Block("scan_speed", 1, "rad/s", "the spiral's boresight speed"),
        Block("scan_period", 1, "s", "the spiral's period T"),
        Block("scan_e1", 3, "-", "the spiral's e_1"),
        Block("scan_b", 3, "-", "the spiral's b"),
        Block("scan_kappa", TABLE_SIZE + 1, "-", "the spiral's kappa table"),
        Block("scan_dkappa", TABLE_SIZE + 1, "-", "the spiral's dkappa table"),
    ],
    start=CFG_TASK,
)
TASK_INDICES = Layout(
    "ix",
    [Block("obs_heading", 1, "-", "observation entry of the heading flag"), Block("obs_phase", 1, "-", "of the scan phase, or -1")],
    start=IX_TASK,
)
HELD_N, HELD_TIME, SEARCH_FROM = (TASK_STATE[b.name] for b in TASK_STATE.blocks)
HEADING_VALID, POINTING_ERR_DEG, SCAN_PHASE = (TASK_OUTPUTS[b.name] for b in TASK_OUTPUTS.blocks)
K_H_C, K_E_180, K_SMALL, K_SEARCH, K_SPIN, K_MIN_MAG, K_TIME_OUT, K_CB, K_AXIS_C, K_COS_HALF_FOV, K_NOISE = (
    TASK_CONSTANTS[b.name] for b in TASK_CONSTANTS.blocks[:11]
)
K_SCAN, K_SCAN_SPEED, K_SCAN_T, K_SCAN_E1, K_SCAN_B, K_SCAN_KAPPA, K_SCAN_DKAPPA = (
    TASK_CONSTANTS[b.name] for b in TASK_CONSTANTS.blocks[11:]
)
IX_OBS_FLAG, IX_OBS_PHASE = TASK_INDICES["obs_heading"], TASK_INDICES["obs_phase"]


@jit_inline
def _measure_heading(x, n, cfg, key, step):
    """Noisy heading to the planet centre in C components [m], whether it is in view, and ``[BN]``."""
    BN = _mrp_to_dcm(_get3(x, n, SIGMA))
    h_B = _matvec(BN, (-x[n, R], -x[n, R + 1], -x[n, R + 2]))
    h_C = _matvec(_camera_dcm(cfg), h_B)
    dist = _norm(h_C)
    u = (h_C[0] / dist, h_C[1] / dist, h_C[2] / dist)
    sd = cfg[K_NOISE]
    if sd > 0.0:
        z = noise._normal3(key, step, noise.STREAM_HEADING)
        zu = _dot(z, u)
        z = (z[0] - zu * u[0], z[1] - zu * u[1], z[2] - zu * u[2])
        u = (u[0] + sd * z[0], u[1] + sd * z[1], u[2] + sd * z[2])
        un = _norm(u)
        u = (u[0] / un, u[1] / un, u[2] / un)
    in_view = _dot(u, _const3(cfg, K_AXIS_C)) >= cfg[K_COS_HALF_FOV]  # angle <= half the field of view
    return _scale(dist, u), in_view, BN


@jit
def _camera_dcm(cfg):
    """``[CB]`` from the constants."""
    return (_const3(cfg, K_CB), _const3(cfg, K_CB + 3), _const3(cfg, K_CB + 6))


@jit_inline
def _guidance(x, y, keys, cfg, ix, n, step, dt):
    """Camera measurement -> opNavPoint (with the heading hold when ``time_out > 0``): held heading in ``x``, message in ``y``.

    The camera measures with the true attitude; the hold and the rate are the navigated state's (``_nav_state``). With
    a navigation option the same chain on the true state (same measurement) gives the true errors, stored too.
    """
    h_C, in_view, BN = _measure_heading(x, n, cfg, keys[n], step)
    h_cam = _matTvec(_camera_dcm(cfg), h_C)
    available_cam = _heading_available(h_cam, in_view, cfg[K_MIN_MAG])
    nav = cfg[C_NAV] > 0.0
    sigma_nav, omega_nav = _nav_state(x, y, n, cfg, ix)
    h_B, available = h_cam, available_cam
    if cfg[K_TIME_OUT] > 0.0:
        BN_nav = _mrp_to_dcm(sigma_nav) if nav else BN
        h_B, available, held_N, held_time = _hold(h_B, available, BN_nav, y[TIME, n], _get3(x, n, HELD_N), x[n, HELD_TIME], cfg[K_TIME_OUT])
        _set3(x, n, HELD_N, held_N)
        x[n, HELD_TIME] = held_time
    search_rate, search_accel, phase = _const3(cfg, K_SEARCH), (0.0, 0.0, 0.0), 0.0
    if cfg[K_SCAN] > 0.0:  # the spiral scan: the search's reference rate turns with the time since the last heading
        if available:
            x[n, SEARCH_FROM] = y[TIME, n]
        tau = y[TIME, n] - x[n, SEARCH_FROM]
        period = cfg[K_SCAN_T]
        kappa = cfg[K_SCAN_KAPPA : K_SCAN_KAPPA + TABLE_SIZE + 1]
        dkappa = cfg[K_SCAN_DKAPPA : K_SCAN_DKAPPA + TABLE_SIZE + 1]
        search_rate, search_accel = _spiral_rate(
            tau, cfg[K_SCAN_SPEED], period, _const3(cfg, K_SCAN_E1), _const3(cfg, K_SCAN_B), kappa, dkappa
        )
        phase = (tau % period) / period
    if nav:
        h_true, available_true = h_cam, available_cam
        if cfg[K_TIME_OUT] > 0.0:
            h_true, available_true, _, _ = _hold(
                h_cam, available_cam, BN, y[TIME, n], _get3(x, n, HELD_N), x[n, HELD_TIME], cfg[K_TIME_OUT]
            )
        h_c, e_180 = _const3(cfg, K_H_C), _const3(cfg, K_E_180)
        spin = cfg[K_SPIN]
        _set_true_error(y, n, ix, _opnav_error(h_true, _get3(x, n, OMEGA), available_true, h_c, e_180, cfg[K_SMALL], search_rate, spin))
    g = _opnav_error(
        h_B,
        omega_nav,
        available,
        _const3(cfg, K_H_C),
        _const3(cfg, K_E_180),
        cfg[K_SMALL],
        search_rate,
        cfg[K_SPIN],
    )
    if not available:
        g = (g[0], g[1], g[2], search_accel)
    _set_guidance(y, n, g)
    y[SCAN_PHASE, n] = phase
    y[REF_VALID, n] = 1.0 if available else 0.0
    y[HEADING_VALID, n] = 1.0 if in_view else 0.0
    # the pointing error a control engineer judges: against the true planet direction, not the noisy measurement
    h_c = _const3(cfg, K_H_C)
    true_B = _matvec(BN, (-x[n, R], -x[n, R + 1], -x[n, R + 2]))
    y[POINTING_ERR_DEG, n] = math.degrees(math.atan2(_norm(_cross(h_c, true_B)), _dot(h_c, true_B)))


@jit_inline
def _finish_opnav(y, n, cfg, ix, obs):
    """``_finish`` and the task's entries: the heading flag and the scan phase."""
    _finish(y, n, cfg, ix, obs)
    obs[n, ix[IX_OBS_FLAG]] = y[REF_VALID, n]
    k = ix[IX_OBS_PHASE]
    if k >= 0:
        obs[n, k] = y[SCAN_PHASE, n]


@jit
def _start_episode(x, y, cfg, ix, n):
    """Forget the held heading; the spiral starts at reset."""
    x[n, HELD_TIME] = -math.inf
    x[n, SEARCH_FROM] = 0.0


KERNELS = TaskKernels("opnav_point", guidance=_guidance, finish=_finish_opnav, start_episode=_start_episode)


@jit
def _batch_measure_heading(x, keys, steps, cfg, h_C, in_view):
    for n in range(x.shape[0]):
        h, view, _ = _measure_heading(x, n, cfg, keys[n], steps[n])
        _set3(h_C, n, 0, h)
        in_view[n] = view


class OpNavPointCore(AttitudeCore):
    """Mars-orbit task: camera heading measurement -> ``OpNavPoint``.

    Args (beyond ``AttitudeCore``'s):
        camera_axis_C: camera boresight ``h_c`` in camera components (C = B by default).
        sigma_CB: MRP of the camera frame relative to the body.
        heading_noise_deg: standard deviation of the angular heading noise per axis [deg].
        fov_deg: full cone angle of the camera field of view [deg]; ``None`` (default)
            measures the planet in every attitude, a value in (0, 360) leaves it
            unmeasured outside ``fov_deg / 2`` from the boresight (search mode).
        search_rate_B: body-fixed search rate used while no heading is available [rad/s], at most 0.25 / dt
            (``search_pattern="body_fixed"``, the memo's); with the spiral, the direction of its sweep.
        search_pattern: ``"body_fixed"`` (the memo's constant search rate) or ``"spiral"``
            (``guidance.search_scan.SpiralScan``: a reference rate whose boresight path covers the
            sphere, restarted whenever the heading is lost; its phase is then one more observation entry).
        scan_speed: the spiral's boresight speed over the sky [rad/s], > 0.
        scan_spacing_deg: the angle between the spiral's turns [deg], in (0, 180); ``None``: 0.8 of
            ``fov_deg`` (32 deg without a field of view).
        opnav_axis_spin_rate: spin rate about the heading while one is available [rad/s], at most 0.25 / dt.
        small_angle: collinearity angle of ``OpNavPoint`` [rad].
        time_out: how long the last heading is held in the inertial frame [s].
        altitude_range: range of the semi-major axis' altitude above the surface [m].
        max_eccentricity: eccentricity drawn from U(0, max); the periapsis must stay 100 km up.
    """

    mu = MU_MARS
    extra_obs = 1
    task_state, task_outputs, task_constants, task_indices = TASK_STATE, TASK_OUTPUTS, TASK_CONSTANTS, TASK_INDICES
    kernels = KERNELS

    def __init__(
        self,
        num_envs: int,
        *,
        camera_axis_C: Any = (0.0, 0.0, 1.0),
        sigma_CB: Any = (0.0, 0.0, 0.0),
        heading_noise_deg: float = 0.01,
        fov_deg: float | None = None,
        search_rate_B: Any = (0.02, 0.0, 0.0),
        search_pattern: str = "body_fixed",
        scan_speed: float = 0.05,
        scan_spacing_deg: float | None = None,
        opnav_axis_spin_rate: float = 0.0,
        small_angle: float = float(np.deg2rad(0.01)),
        time_out: float = 0.0,
        altitude_range: tuple[float, float] = (10000e3, 20000e3),
        max_eccentricity: float = 0.05,
        **kwargs: Any,
    ) -> None:
        axis_C = as_vector3(camera_axis_C, "camera_axis_C", batch=False)
        if not np.any(axis_C):
            raise ValueError("camera_axis_C must be a non-zero vector (the camera boresight in camera components).")
        self.nav = OpNavPoint(
            axis_C,
            small_angle=small_angle,
            omega_RN_B=as_vector3(search_rate_B, "search_rate_B", batch=False),
            opnav_axis_spin_rate=opnav_axis_spin_rate,
            sigma_CB=sigma_CB,
            time_out=time_out,
        )
        self.camera_axis_C = self.nav.CB @ self.nav.h_c_B
        self.heading_noise = np.deg2rad(as_bounded_scalar(heading_noise_deg, "heading_noise_deg", 0.0, 180.0, "deg"))
        if fov_deg is None:
            self.half_fov = np.pi
        else:
            fov = as_nonnegative_scalar(fov_deg, "fov_deg")
            if not 0.0 < fov < 360.0:
                raise ValueError(f"fov_deg must be in (0, 360) degrees or None (always measured), got {fov_deg!r}.")
            self.half_fov = np.deg2rad(fov) / 2.0
        if search_pattern not in SEARCH_PATTERNS:
            raise ValueError(f"search_pattern must be one of {SEARCH_PATTERNS}, got {search_pattern!r}.")
        self.search_pattern = search_pattern
        self.scan: SpiralScan | None = None
        # checked whatever the pattern, so that a bad value is refused even where it is not used
        as_positive_scalar(scan_speed, "scan_speed")
        if scan_spacing_deg is not None and not MIN_SPACING_DEG <= as_finite_scalar(scan_spacing_deg, "scan_spacing_deg") < 180.0:
            raise ValueError(
                f"scan_spacing_deg must be in [{MIN_SPACING_DEG:g}, 180) degrees or None (0.8 fov_deg), got {scan_spacing_deg!r}."
            )
        if search_pattern == "spiral":
            spacing = (0.8 * (fov_deg if fov_deg is not None else 40.0)) if scan_spacing_deg is None else scan_spacing_deg
            try:
                self.scan = SpiralScan(self.nav.h_c_B, scan_speed, spacing, sweep_axis_B=self.nav.omega_RN_B)
            except ValueError as exc:  # SpiralScan names its own arguments (speed, spacing_deg)
                raise ValueError(f"scan_speed, scan_spacing_deg (0.8 fov_deg by default): {exc}") from None
        self.extra_obs = 1 if self.scan is None else 2  # heading flag (and the scan phase)
        self.orbits = OrbitSampler(self.mu, R_MARS, altitude_range, max_eccentricity)
        super().__init__(num_envs, **kwargs)
        self._check_rate("search_rate_B", float(np.linalg.norm(self.nav.omega_RN_B)))
        if self.scan is not None:
            self._check_scan_rate()
        self._check_rate("opnav_axis_spin_rate", self.nav.opnav_axis_spin_rate)

    def _check_scan_rate(self) -> None:
        """Refuse a spiral whose largest rate exceeds the commanded-rate limit, saying which arguments set it and what to change."""
        assert self.scan is not None
        bound_dt = LIMITS["commanded_rate_dt"]
        bound, rate = bound_dt / self.dt, self.scan.max_rate
        if rate * self.dt <= bound_dt:
            return
        speed, spacing = self.scan.speed, math.degrees(self.scan.spacing)
        # the largest rate is speed / sin(spacing / 2) (at the start of a pass): proportional to the speed, and
        # about that at a wider spacing (the ramps of the pitch change it slightly, hence "about", with 1 % margin)
        min_spacing = 1.01 * math.degrees(2.0 * math.asin(min(1.0, speed / bound)))
        spacing_hint = f"a scan_spacing_deg of about {min_spacing:.3g} deg or more, " if min_spacing < 180.0 else ""
        raise ValueError(
            f"scan_speed={speed:g} rad/s with scan_spacing_deg={spacing:g} (0.8 fov_deg by default) gives the spiral scan a "
            f"largest rate of {rate:.4g} rad/s (about scan_speed / sin(scan_spacing_deg / 2)), beyond the commanded-rate limit "
            f"{bound:g} rad/s ({bound_dt} / dt, half the RK4's accurate range, at dt={self.dt:g} s): give "
            f"{spacing_hint}a scan_speed of at most {speed * bound / rate:.4g} rad/s, or a dt of at most {bound_dt / rate:.4g} s."
        )

    def _task_config(self) -> dict[str, Any]:
        nav = self.nav
        scan = self.scan.constants() if self.scan is not None else [0.0, 1.0, *([0.0] * (6 + 2 * (TABLE_SIZE + 1)))]
        return {
            "h_c": nav.h_c_B,
            "e_180": nav.e_180_B,
            "small_angle": nav.small_angle,
            "search_rate": nav.omega_RN_B,
            "spin_rate": nav.opnav_axis_spin_rate,
            "min_unit_mag": nav.min_unit_mag,
            "time_out": nav.time_out,
            "CB": nav.CB,
            "axis_C": self.camera_axis_C,
            "cos_half_fov": -1.0 if self.half_fov >= np.pi else float(np.cos(self.half_fov)),
            "heading_noise": self.heading_noise,
            "scan": 0.0 if self.scan is None else 1.0,
            "scan_speed": scan[0],
            "scan_period": scan[1],
            "scan_e1": scan[2:5],
            "scan_b": scan[5:8],
            "scan_kappa": scan[8 : 9 + TABLE_SIZE],
            "scan_dkappa": scan[9 + TABLE_SIZE :],
        }

    def _task_indices(self) -> dict[str, Any]:
        return {"obs_heading": self.obs_scaling.size, "obs_phase": -1 if self.scan is None else self.obs_scaling.size + 1}

    @property
    def heading_valid(self) -> NDArray[np.bool_]:
        """Where the camera measured the planet in the last step, (N,) bool."""
        return self._y[HEADING_VALID] > 0.0

    def measure_heading(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Camera measurement now: heading to the planet centre in C components [m], and whether it is in view."""
        h_C, in_view = np.empty((self.num_envs, 3)), np.empty(self.num_envs, dtype=np.bool_)
        _batch_measure_heading(self._x, self._keys, self._steps, self._cfg, h_C, in_view)
        return h_C, in_view

    @property
    def free_axis_B(self) -> NDArray[np.float64]:
        """The camera boresight ``h_c`` (B): opNavPoint's error aligns only it, the rotation about it is free."""
        out: NDArray[np.float64] = self.nav.h_c_B / np.linalg.norm(self.nav.h_c_B)
        return out

    def _pointing(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.nav.h_c_B, -self.r_BN_N[i] / np.linalg.norm(self.r_BN_N[i])


class OpNavPointEnv(AttitudeEnv):
    """Point a camera at a planet measured by optical navigation (Basilisk opNavPoint guidance).

    ## Description

    A rigid spacecraft (full inertia tensor, default about 10 kg m^2) in a randomised
    Mars orbit carries a body-fixed camera (boresight ``camera_axis_C`` in the camera
    frame C, ``sigma_CB`` relative to the body). Each step the camera measures the
    heading to the planet centre, with angular noise ``heading_noise_deg``, and only
    inside its field of view ``fov_deg`` (by default the planet is measured in every
    attitude). Basilisk's ``OpNavPoint`` turns the measurement into the tracking error
    that points the boresight at the planet, or, with no heading, a zero attitude
    error and a body-fixed search rate ``search_rate_B``.
    ``AttitudeGym/OpNavSearch-v0`` is the same env with a 40 deg field of view, so
    that the spacecraft has to find the planet first.

    ## Action Space

    ``Box(-1, 1, (3,), float32)``: body torque ``torque_B = action * max_torque`` [N m]
    (default 0.05 N m per axis). Out-of-range actions are clipped; NaN or infinite
    actions raise ``ValueError``.

    With ``actuator="wheels"`` (``AttitudeGym/OpNavPointWheels-v0``): ``Box(-1, 1, (n_wheels,), float32)``, the motor
    torque of each reaction wheel as a fraction of ``wheel_max_torque`` (default 4 wheels in a pyramid, 0.01 N m,
    0.2 N m s at 6000 rpm; ``envs.wheels``); the body feels ``torque_B = -sum_i g_i u_i``. A wheel at its speed
    limit ``wheel_max_speed`` gets no torque that would spin it further.

    ## Observation Space

    ``Box(-1, 1, (19,), float32)`` (20 with the spiral scan, the default of ``OpNavSearch-v0``), scaled as in
    ``OrbitAxisSpin-v0`` (``envs.observation``):

    | index | quantity        | unit    | scale                     |
    |-------|-----------------|---------|---------------------------|
    | 0-2   | sigma_BR        | -       | 1                         |
    | 3-5   | omega_BR_B      | rad/s   | ``rate_scale`` (0.5)      |
    | 6-8   | omega_RN_B      | rad/s   | ``rate_scale`` (0.5)      |
    | 9-11  | domega_RN_B     | rad/s^2 | ``accel_scale`` (0.01)    |
    | 12-17 | sqrt maps of sigma_BR, omega_BR_B | | as in ``OrbitAxisSpin-v0`` |
    | 18    | heading available | -     | 1 if the guidance has a heading, else 0 |
    | 19    | scan phase      | -       | ``tau / T`` of the spiral scan in [0, 1), only with ``search_pattern="spiral"`` |
    | next 3 | previous action | -      | only with ``observe_action=True`` |
    | last 3 | integral of sigma_BR | s | only with ``observe_error_integral=True`` (see ``envs.core``) |
    | last n_wheels | wheel speeds | rad/s | ``wheel_max_speed``, only with ``actuator="wheels"`` (``wheel_speed_observation``) |

    With wheels the previous action (``observe_action=True``) has ``n_wheels`` entries.
    ``info`` holds ``sigma_BN`` and ``omega_BN_B`` (the true body state) in both modes, and with wheels
    ``wheel_speeds`` [rad/s], ``wheel_torques`` [N m] (applied, mean over the step, after clipping and speed limit)
    and ``torque_B`` (the body torque the wheels exert, mean over the step).

    ## Rewards

    As ``OrbitAxisSpin-v0``: ``-(w_att (Phi/pi)^p + w_rate min(|omega_BR_B|/rate_scale, 1) +
    w_ctrl |action|^2/3 + w_du sum|action - previous action|/3)``, where ``Phi`` is the pointing
    error; while no heading is available ``Phi`` counts as ``pi``, so looking away from the planet
    is never rewarded. ``action_rate_weight`` ``w_du`` (default 0) prices torque changes.

    ## Starting State

    Attitude uniform over SO(3), rate uniform in a ball of ``max_initial_rate``; orbit
    altitude U(10000, 20000) km, eccentricity U(0, 0.05), orbit normal uniform on the
    sphere, angles U(0, 2 pi). ``reset(options={"sigma_BN": ..., "omega_BN_B": ...})`` (a rate of at
    most ``0.5 / dt``).

    ## Episode End

    Truncation after 300 steps (OpNavSearch-v0: 600). Termination only when the body's rate
    leaves the RK4's accurate range (``|omega_BN_B| dt > 0.5``), with ``core.terminal_reward``, as in
    ``OrbitAxisSpin-v0``.

    ## Arguments

    Actuator (``actuator`` "torque" or "wheels", the wheel set, reset option ``"wheel_speeds"``) and uncertainty
    options (all off by default, hidden from the controllers): every id takes them; their ranges are in
    ``envs.core.AttitudeCore``, what each models in ``envs.uncertainty``, their documented levels in ``envs.uncertainty_levels``.

    ``camera_axis_C`` ((0, 0, 1)), ``sigma_CB``, ``heading_noise_deg`` (0.01),
    ``fov_deg`` (None), ``search_rate_B`` [rad/s] ((0.02, 0, 0)), ``opnav_axis_spin_rate``,
    ``small_angle`` [rad], ``time_out`` [s], ``altitude_range`` [m], ``max_eccentricity``,
    and the spacecraft arguments of ``envs.core.AttitudeCore``; ``render_mode``.

    ## Version History

    * v0: initial version.

    ## Example

    >>> import gymnasium as gym, attitude_gym.envs
    >>> env = gym.make("AttitudeGym/OpNavPoint-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, bool(info["heading_valid"])
    ((19,), True)
    """

    core_class = OpNavPointCore


class OpNavPointVectorEnv(AttitudeVectorEnv):
    """Native vector version of :class:`OpNavPointEnv`: ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``."""

    core_class = OpNavPointCore
