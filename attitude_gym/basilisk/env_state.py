"""What a Basilisk scenario needs from an env, read in one place: :func:`read_env`.

Everything the scenario and the policy module know of an episode comes from :class:`EnvState`, filled right
after ``env.reset(seed=...)`` by :func:`read_env`. It reads the env's public contract (``envs.base``: the
nominal spacecraft, the observation scaling and layout), the reset ``info`` (the initial attitude, rate and wheel
speeds), and, where no public accessor exists, a short list of attributes of ``env.unwrapped.core`` (named in
:data:`CORE_ATTRIBUTES`). When the core's internals change, this function is the one place to follow them.

It also refuses, with a ``ValueError`` naming the option, an env configured with an option the scenario does not
mirror (the table in :mod:`attitude_gym.basilisk.scenario`). Besides the core's attributes it reads three
constants of the env's modules: the noise stream ids ``envs.step._NOISE_ATTITUDE``, ``_NOISE_GYRO``, ``_NOISE_DISTURBANCE`` and
``envs.opnav_point_env._NOISE_HEADING``, so that the Basilisk sensors draw the env's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.observation import ObservationScaling

__all__ = ["CORE_ATTRIBUTES", "CameraModel", "EnvState", "read_env"]

Array = NDArray[np.float64]

#: The attributes of ``env.unwrapped.core`` that :func:`read_env` reads (no public accessor exists for them).
CORE_ATTRIBUTES = (
    "dt",
    "mu",
    "r_BN_N",
    "v_BN_N",
    "inertia",
    "max_torque",
    "wheel_axes",
    "wheel_available",
    "disturbance_torque",
    "disturbance_torque_std",
    "gravity_gradient",
    "episode_uncertainty",
    "uncertainty",
    "attitude_weight",
    "attitude_exponent",
    "rate_weight",
    "control_weight",
    "action_rate_weight",
    "observe_action",
    "extra_obs",
    "integral_gate",
    "orbit_frame",
    "spin",
    "nav",
    "camera_axis_C",
    "heading_noise",
    "half_fov",
    "scan",
    "noise_keys",
)


@dataclass(frozen=True)
class CameraModel:
    """The opNav tasks' camera: what it measures and how (``envs.opnav_point_env``).

    Attributes:
        CB: ``[CB]``, body to camera components.
        axis_C: camera boresight in C components (unit).
        h_c_B: boresight in B components (unit), ``opNavPoint``'s ``alignAxis``.
        sigma_CB: MRP of C relative to B.
        heading_noise: 1-sigma angular heading noise [rad].
        cos_half_fov: cosine of half the field of view; -1: the planet is measured in every attitude.
        noise_stream: the env's noise stream id of the heading noise (``envs.noise``; the key is the episode's).
        small_angle: ``opNavPoint``'s collinearity angle [rad].
        search_rate_B: reference rate while no heading is available [rad/s].
        scan: the spiral search scan (``guidance.search_scan.SpiralScan``, ``search_pattern="spiral"``), or None.
    """

    CB: Array
    axis_C: Array
    h_c_B: Array
    sigma_CB: Array
    heading_noise: float
    cos_half_fov: float
    noise_stream: int
    small_angle: float
    search_rate_B: Array
    scan: Any = None


@dataclass(frozen=True)
class EnvState:
    """One episode of an env, as a Basilisk scenario builds it (after ``reset``; arrays are copies).

    Attributes:
        task: ``"orbit_axis_spin"`` or ``"opnav_point"``.
        dt: RK4 step = Basilisk dynamics task period [s]; control_period: env step = FSW task period [s].
        mu: gravitational parameter of the central body [m^3/s^2]; r_BN_N [m], v_BN_N [m/s]: the initial orbit.
        sigma_BN, omega_BN_B [rad/s], wheel_speeds [rad/s] (empty in torque mode): the initial state.
        inertia: the episode's TRUE inertia [kg m^2] (the hub's ``IHubPntBc_B``).
        torque_scale: the episode's TRUE per-axis torque limits [N m] that action 1 maps to (torque mode).
        disturbance_B: the constant body disturbance torque of the episode [N m] (``extTorquePntB_B``).
        wheel_axes: TRUE spin axes (n, 3) (``gsHat_B``); wheel_axes_nominal: what the flight software knows.
        wheel_inertia [kg m^2], wheel_max_torque [N m], wheel_max_speed [rad/s]: per wheel (nominal = true).
        attitude_noise [rad], gyro_noise [rad/s], gyro_bias [rad/s] (3,): the navigation errors (``envs.uncertainty``),
            drawn from the episode's noise_key on the env's nav_noise_streams ``(attitude, gyro)``.
        torque_misalignment: the episode's rotation of the torque axes (3, 3) (torque mode; the identity without).
        control_delay: whole control periods by which a command reaches the actuator.
        random_torque: ``(std [N m], the env's stream id)`` of the per-period random body torque (std 0: none).
        failed_wheel: the wheel that fails in this episode (-1: none), from the first control period that starts at
            or after failure_time [s].
        scaling: the observation scaling; obs_dim: observation length.
        heading_flag_index: observation entry of the "heading available" flag, or -1.
        action_index: first observation entry of the previous action, or -1.
        integral: ``(index, scale [s], gate [rad])`` of the error integral's entries, or None.
        wheel_speed_index: first observation entry of the wheel speeds, or -1.
        weights: reward weights ``(w_att, p, w_rate, w_ctrl, w_du)``.
        orbit_frame, o_spin, b_spin, omega_spin [rad/s]: the orbitAxisSpin task; camera: the opNav task's.
    """

    task: str
    dt: float
    control_period: float
    mu: float
    r_BN_N: Array
    v_BN_N: Array
    sigma_BN: Array
    omega_BN_B: Array
    wheel_speeds: Array
    inertia: Array
    torque_scale: Array
    disturbance_B: Array
    wheel_axes: Array
    wheel_axes_nominal: Array
    wheel_inertia: Array
    wheel_max_torque: Array
    wheel_max_speed: Array
    attitude_noise: float
    gyro_noise: float
    gyro_bias: Array
    nav_noise_streams: tuple[int, int]
    noise_key: int
    torque_misalignment: Array
    control_delay: int
    random_torque: tuple[float, int]
    failed_wheel: int
    failure_time: float
    scaling: ObservationScaling
    obs_dim: int
    heading_flag_index: int
    action_index: int
    integral: tuple[int, float, float] | None
    wheel_speed_index: int
    weights: tuple[float, float, float, float, float]
    orbit_frame: str = "hill"
    o_spin: int = 0
    b_spin: int = 2
    omega_spin: float = 0.0
    camera: CameraModel | None = None
    scan_phase_index: int = -1

    @property
    def wheels(self) -> bool:
        """Whether the spacecraft flies reaction wheels."""
        return self.wheel_axes.shape[0] > 0

    @property
    def navigation(self) -> bool:
        """Whether the guidance sees a navigated state with sensor errors (the reward then uses the true one)."""
        return self.attitude_noise > 0.0 or self.gyro_noise > 0.0 or bool(np.any(self.gyro_bias != 0.0))

    @property
    def misaligned(self) -> bool:
        """Whether the torque axes are misaligned (torque mode)."""
        return not np.array_equal(self.torque_misalignment, np.eye(3))

    @property
    def action_dim(self) -> int:
        """Length of one action: 3 body torque axes, or one entry per wheel."""
        return self.wheel_axes.shape[0] if self.wheels else 3


def _refuse(option: str, value: Any, why: str) -> None:
    raise ValueError(
        f"{option}={value!r} is not mirrored in Basilisk ({why}); fly the env without it (see attitude_gym.basilisk.scenario)."
    )


def read_env(env: Any, info: dict[str, Any]) -> EnvState:
    """The episode of ``env`` (a single env, right after ``reset``, whose ``info`` is given) as :class:`EnvState`.

    Raises:
        ValueError: the env uses an option that the scenario does not mirror (named in the message).
    """
    base = env.unwrapped
    core = base.core  # the attributes read below are CORE_ATTRIBUTES
    u = core.uncertainty
    if core.gravity_gradient:
        _refuse("gravity_gradient", True, "the env's gravity-gradient torque is not wired to Basilisk's GravityGradientEffector")
    from attitude_gym.envs.noise import STREAM_ATTITUDE as _NOISE_ATTITUDE
    from attitude_gym.envs.noise import STREAM_DISTURBANCE as _NOISE_DISTURBANCE
    from attitude_gym.envs.noise import STREAM_GYRO as _NOISE_GYRO
    from attitude_gym.envs.noise import STREAM_HEADING as _NOISE_HEADING

    episode = core.episode_uncertainty
    wheels = base.actuator == "wheels"
    n = len(base.wheel_axes) if wheels else 0
    scaling = base.observation_scaling
    integral = base.error_integral_observation
    speed_obs = base.wheel_speed_observation
    common: dict[str, Any] = {
        "dt": float(core.dt),
        "control_period": float(base.control_period),
        "mu": float(core.mu),
        "r_BN_N": np.array(core.r_BN_N[0]),
        "v_BN_N": np.array(core.v_BN_N[0]),
        "sigma_BN": np.array(info["sigma_BN"], dtype=np.float64),
        "omega_BN_B": np.array(info["omega_BN_B"], dtype=np.float64),
        "wheel_speeds": np.array(info["wheel_speeds"], dtype=np.float64) if wheels else np.zeros(0),
        "inertia": np.array(core.inertia[0]),
        "torque_scale": np.array(core.max_torque[0]),
        "disturbance_B": np.array(core.disturbance_torque) + episode["disturbance_torque"][0],
        "wheel_axes": np.array(core.wheel_axes[0]) if wheels else np.zeros((0, 3)),
        "wheel_axes_nominal": np.array(base.wheel_axes) if wheels else np.zeros((0, 3)),
        "wheel_inertia": np.array(base.wheel_inertia) if wheels else np.zeros(0),
        "wheel_max_torque": np.array(base.wheel_max_torque) if wheels else np.zeros(0),
        "wheel_max_speed": np.array(base.wheel_max_speed) if wheels else np.zeros(0),
        "attitude_noise": float(u.attitude_noise),
        "gyro_noise": float(u.gyro_noise),
        "gyro_bias": np.array(episode["gyro_bias"][0]),
        "nav_noise_streams": (int(_NOISE_ATTITUDE), int(_NOISE_GYRO)),
        "noise_key": int(core.noise_keys[0]),
        "torque_misalignment": np.array(episode["torque_misalignment"][0]),
        "control_delay": int(episode["control_delay"][0]),  # the episode's (control_delay_max draws it)
        "random_torque": (float(core.disturbance_torque_std), int(_NOISE_DISTURBANCE)),
        "failed_wheel": int(episode["failed_wheel"][0]),
        "failure_time": float(episode["failure_time"][0]),
        "scaling": scaling,
        "obs_dim": int(base.observation_space.shape[0]),
        "action_index": scaling.size + core.extra_obs if core.observe_action else -1,
        "integral": None if integral is None else (integral[0], float(integral[1]), float(core.integral_gate)),
        "wheel_speed_index": -1 if speed_obs is None else int(speed_obs[0]),
        "weights": (core.attitude_weight, core.attitude_exponent, core.rate_weight, core.control_weight, core.action_rate_weight),
    }
    if wheels and not np.all(core.wheel_available[0]):
        _refuse("wheel_available", core.wheel_available[0].tolist(), "ReactionWheelStateEffector has no wheel availability")
    assert n == common["wheel_axes"].shape[0]
    if hasattr(core, "spin"):
        return EnvState(
            task="orbit_axis_spin",
            heading_flag_index=-1,
            orbit_frame=core.orbit_frame,
            o_spin=core.spin.o_spin,
            b_spin=core.spin.b_spin,
            omega_spin=float(core.spin.omega_spin),
            **common,
        )
    nav = core.nav
    if nav.time_out > 0.0:
        _refuse("time_out", nav.time_out, "Basilisk's opNavPoint holds a heading differently at t = 0 and when a hold expires")
    if nav.opnav_axis_spin_rate != 0.0:
        _refuse("opnav_axis_spin_rate", nav.opnav_axis_spin_rate, "Basilisk's opNavPoint spins about the camera axis, not the heading")
    from attitude_gym.guidance.kinematics import dcm_to_mrp

    camera = CameraModel(
        CB=np.array(nav.CB),
        axis_C=np.array(core.camera_axis_C),
        h_c_B=np.array(nav.h_c_B),
        sigma_CB=dcm_to_mrp(nav.CB),
        heading_noise=float(core.heading_noise),
        cos_half_fov=-1.0 if core.half_fov >= np.pi else float(np.cos(core.half_fov)),
        noise_stream=int(_NOISE_HEADING),
        small_angle=float(nav.small_angle),
        search_rate_B=np.array(nav.omega_RN_B),
        scan=core.scan,
    )
    phase = scaling.size + 1 if core.scan is not None else -1  # the scan phase follows the heading flag (envs.opnav_point_env)
    return EnvState(task="opnav_point", heading_flag_index=scaling.size, camera=camera, scan_phase_index=phase, **common)
