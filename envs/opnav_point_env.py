"""``AttitudeGym/OpNavPoint-v0`` and ``AttitudeGym/OpNavSearch-v0``: point a camera at a planet seen by optical navigation."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from envs import noise
from envs.base import AttitudeEnv, AttitudeVectorEnv
from envs.core import AttitudeCore
from envs.orbit import OrbitSampler
from guidance._validation import as_nonnegative_scalar, as_vector3
from guidance.kinematics import _mrp_to_dcm
from guidance.messages import AttGuidMsg
from guidance.opnav_point import OpNavPoint

__all__ = ["OpNavPointEnv", "OpNavPointVectorEnv"]

MU_MARS = 4.282837e13  # [m^3/s^2]
R_MARS = 3396.19e3  # [m]
_NOISE_HEADING = 0  # noise stream id


class OpNavPointCore(AttitudeCore):
    """Mars-orbit task: camera heading measurement -> ``OpNavPoint``.

    Args (beyond ``AttitudeCore``'s):
        camera_axis_C: camera boresight ``h_c`` in camera components (C = B by default).
        sigma_CB: MRP of the camera frame relative to the body.
        heading_noise_deg: standard deviation of the angular heading noise per axis [deg].
        fov_deg: full cone angle of the camera field of view [deg]; ``None`` (default)
            measures the planet in every attitude, a value in (0, 360) leaves it
            unmeasured outside ``fov_deg / 2`` from the boresight (search mode).
        search_rate_B: body-fixed search rate used while no heading is available [rad/s].
        opnav_axis_spin_rate: spin rate about the heading while one is available [rad/s].
        small_angle: collinearity angle of ``OpNavPoint`` [rad].
        time_out: how long the last heading is held in the inertial frame [s].
        altitude_range: range of the semi-major axis' altitude above the surface [m].
        max_eccentricity: eccentricity drawn from U(0, max); the periapsis must stay 100 km up.
    """

    mu = MU_MARS
    extra_obs = 1

    def __init__(
        self,
        num_envs: int,
        *,
        camera_axis_C: Any = (0.0, 0.0, 1.0),
        sigma_CB: Any = (0.0, 0.0, 0.0),
        heading_noise_deg: float = 0.01,
        fov_deg: float | None = None,
        search_rate_B: Any = (0.02, 0.0, 0.0),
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
        self.heading_noise = np.deg2rad(as_nonnegative_scalar(heading_noise_deg, "heading_noise_deg"))
        if fov_deg is None:
            self.half_fov = np.pi
        else:
            fov = as_nonnegative_scalar(fov_deg, "fov_deg")
            if not 0.0 < fov < 360.0:
                raise ValueError(f"fov_deg must be in (0, 360) degrees or None (always measured), got {fov_deg!r}.")
            self.half_fov = np.deg2rad(fov) / 2.0
        self.orbits = OrbitSampler(self.mu, R_MARS, altitude_range, max_eccentricity)
        super().__init__(num_envs, **kwargs)
        self.heading_valid = np.ones(self.num_envs, dtype=bool)

    def _sample_orbit(self, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.orbits.sample(rng)

    def measure_heading(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Camera measurement: heading to the planet centre in C components [m], and whether it is in view."""
        CB = self.nav.CB
        h_B = np.einsum("nij,nj->ni", _mrp_to_dcm(self.sigma_BN), -self.r_BN_N)
        h_C = h_B @ CB.T
        dist = np.linalg.norm(h_C, axis=1, keepdims=True)
        u = h_C / dist
        if self.heading_noise > 0.0:
            z = noise.standard_normal(self.noise_keys, self.step_count, _NOISE_HEADING, 3)
            z -= np.einsum("ni,ni->n", z, u)[:, None] * u
            u = u + self.heading_noise * z
            u /= np.linalg.norm(u, axis=1, keepdims=True)
        in_view = np.arccos(np.clip(u @ self.camera_axis_C, -1.0, 1.0)) <= self.half_fov
        return u * dist, in_view

    def _reset_guidance(self, mask: NDArray[np.bool_]) -> None:
        self.nav.reset(mask)

    def _guidance(self, dt: float) -> tuple[AttGuidMsg, NDArray[np.bool_]]:
        h_C, self.heading_valid = self.measure_heading()
        hold = {"sigma_BN": self.sigma_BN, "time": self.time} if self.nav.time_out > 0.0 else {}
        guid = self.nav.update_camera(h_C, self.omega_BN_B, valid=self.heading_valid, **hold)
        return guid, np.broadcast_to(self.nav.heading_available, (self.num_envs,)).copy()

    def _extra_observation(self) -> NDArray[np.float64]:
        return self.reference_valid.astype(np.float64)[:, None]

    def info(self) -> dict[str, Any]:
        """Core diagnostics plus ``heading_valid`` (the planet was measured this step)."""
        return {**super().info(), "heading_valid": self.heading_valid.copy()}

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

    ## Observation Space

    ``Box(-1, 1, (19,), float32)``, scaled as in ``OrbitAxisSpin-v0`` (``envs.observation``):

    | index | quantity        | unit    | scale                     |
    |-------|-----------------|---------|---------------------------|
    | 0-2   | sigma_BR        | -       | 1                         |
    | 3-5   | omega_BR_B      | rad/s   | ``rate_scale`` (0.5)      |
    | 6-8   | omega_RN_B      | rad/s   | ``rate_scale`` (0.5)      |
    | 9-11  | domega_RN_B     | rad/s^2 | ``accel_scale`` (0.01)    |
    | 12-17 | sqrt maps of sigma_BR, omega_BR_B | | as in ``OrbitAxisSpin-v0`` |
    | 18    | heading available | -     | 1 if the guidance has a heading, else 0 (last entry) |

    ## Rewards

    As ``OrbitAxisSpin-v0``: ``-(w_att (Phi/pi)^p + w_rate min(|omega_BR_B|/rate_scale, 1) +
    w_ctrl |action|^2/3)``, where ``Phi`` is the pointing error; while no heading is
    available ``Phi`` counts as ``pi``, so looking away from the planet is never rewarded.

    ## Starting State

    Attitude uniform over SO(3), rate uniform in a ball of ``max_initial_rate``; orbit
    altitude U(10000, 20000) km, eccentricity U(0, 0.05), orbit normal uniform on the
    sphere, angles U(0, 2 pi). ``reset(options={"sigma_BN": ..., "omega_BN_B": ...})``.

    ## Episode End

    Truncation after 300 steps (OpNavSearch-v0: 600). No termination.

    ## Arguments

    ``camera_axis_C`` ((0, 0, 1)), ``sigma_CB``, ``heading_noise_deg`` (0.01),
    ``fov_deg`` (None), ``search_rate_B`` [rad/s] ((0.02, 0, 0)), ``opnav_axis_spin_rate``,
    ``small_angle`` [rad], ``time_out`` [s], ``altitude_range`` [m], ``max_eccentricity``,
    and the spacecraft arguments of ``envs.core.AttitudeCore``; ``render_mode``.

    ## Version History

    * v0: initial version.

    ## Example

    >>> import gymnasium as gym, envs
    >>> env = gym.make("AttitudeGym/OpNavPoint-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, bool(info["heading_valid"])
    ((19,), True)
    """

    core_class = OpNavPointCore


class OpNavPointVectorEnv(AttitudeVectorEnv):
    """Native vector version of :class:`OpNavPointEnv`: ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``."""

    core_class = OpNavPointCore
