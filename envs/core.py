"""Batched simulation core shared by the single and the native vector environments.

``AttitudeCore`` holds N spacecraft (attitude, rates, orbit, inertia, torque
limit) as ``(N, ...)`` float64 arrays and advances them together: one RK4
attitude propagation (``envs.dynamics``), one Kepler orbit propagation
(``envs.orbit``) and one guidance evaluation (``guidance``) per control period, for
any N. The single env is this core with N = 1; the vector env is the same core
with N sub-envs, so no physics or guidance is written twice.

Task subclasses (``envs.orbit_axis_spin_env``, ``envs.opnav_point_env``) supply the
orbit sampling and the guidance chain. Randomness: every spacecraft is reset
from its own seeded ``numpy.random.Generator`` (the env's ``np_random``); per-step
noise comes from counter-based streams keyed at reset (``envs.noise``).

Reward (per step, dense, bounded in ``[-(w_att + w_rate + w_ctrl), 0]``)::

    r = -(w_att * (Phi / pi)^p + w_rate * min(|omega_BR_B| / rate_scale, 1) + w_ctrl * |u|^2 / 3)

with ``Phi`` the principal angle of ``sigma_BR`` [rad] (taken as ``pi`` when the
task has no valid reference, so that losing the target is never rewarded) and
``u`` the clipped action in [-1, 1]^3. The exponent ``p`` (default 0.5) makes the
attitude term steep near zero error: with ``p = 1`` a 1 deg residual costs only
0.006 per step and a learner has little reason to remove it; with ``p = 0.5`` it
costs 0.075, and 0.1 deg still costs 0.024.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envs import noise
from envs.dynamics import _rk4_attitude, _whole_steps, check_inertia
from envs.observation import ObservationScaling
from envs.orbit import _kepler_propagate
from guidance._validation import as_nonnegative_scalar, as_positive_scalar, as_vector3
from guidance.kinematics import _mrp_principal_angle, _mrp_shadow, _mrp_to_dcm
from guidance.messages import AttGuidMsg

__all__ = ["DEFAULT_INERTIA", "AttitudeCore"]

Array = NDArray[np.float64]

#: Nominal inertia of a 50 kg class microsatellite [kg m^2], deliberately not diagonal.
DEFAULT_INERTIA = np.array([[10.0, 0.2, -0.1], [0.2, 9.0, 0.15], [-0.1, 0.15, 7.0]])

_NOISE_DISTURBANCE = 1  # noise stream ids; tasks use 0 and >= 2


def _sample_mrp(rng: np.random.Generator) -> Array:
    """Attitude uniform over SO(3): a uniform unit quaternion, as an MRP with |sigma| <= 1."""
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    if q[0] < 0.0:
        q = -q
    return q[1:] / (1.0 + q[0])


def _sample_ball(rng: np.random.Generator, radius: float) -> Array:
    """A vector uniform in the ball of ``radius``."""
    d = rng.standard_normal(3)
    d /= np.linalg.norm(d)
    return d * radius * rng.uniform() ** (1.0 / 3.0)


class AttitudeCore(ABC):
    """N spacecraft under commanded body torque, with a guidance chain that produces the observation.

    Args:
        num_envs: number of spacecraft N, >= 1.
        inertia: nominal inertia tensor [kg m^2], symmetric, positive definite, physical.
        max_torque: per-axis torque limit [N m], scalar or (3,), > 0; action 1 maps to it.
        dt: RK4 integration step [s], > 0.
        control_period: env step, torque held constant over it [s]; a whole number of ``dt``.
        max_initial_rate: initial body rates are uniform in the ball of this radius [rad/s].
        inertia_randomization: each principal moment is scaled by U(1 - a, 1 + a) at reset, a in [0, 1).
        max_torque_randomization: each axis' torque limit is scaled by U(1 - b, 1 + b) at reset.
        disturbance_torque: constant body disturbance torque [N m], (3,).
        disturbance_torque_std: standard deviation of a random body torque drawn each step [N m].
        gravity_gradient: whether to apply the gravity-gradient torque.
        attitude_weight, rate_weight, control_weight: reward weights ``w_att, w_rate, w_ctrl`` >= 0.
        attitude_exponent: exponent ``p`` of the attitude term, in (0, 2].
        rate_scale: rates are divided by this in the observation and reward [rad/s], > 0.
        accel_scale: reference accelerations are divided by this in the observation [rad/s^2], > 0.
        observation_scaling: ``"hybrid"`` (default), ``"linear"`` or ``"sqrt"``, see ``envs.observation``.
    """

    #: gravitational parameter of the central body [m^3/s^2]; set by the task.
    mu: float
    #: number of task-specific observation entries after the 12 guidance entries.
    extra_obs: int = 0

    def __init__(
        self,
        num_envs: int,
        *,
        inertia: ArrayLike = DEFAULT_INERTIA,
        max_torque: float | ArrayLike = 0.05,
        dt: float = 0.1,
        control_period: float = 1.0,
        max_initial_rate: float = 0.02,
        inertia_randomization: float = 0.0,
        max_torque_randomization: float = 0.0,
        disturbance_torque: ArrayLike = (0.0, 0.0, 0.0),
        disturbance_torque_std: float = 0.0,
        gravity_gradient: bool = False,
        attitude_weight: float = 1.0,
        attitude_exponent: float = 0.5,
        rate_weight: float = 0.1,
        control_weight: float = 0.01,
        rate_scale: float = 0.5,
        accel_scale: float = 0.01,
        observation_scaling: str = "hybrid",
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}.")
        self.num_envs = int(num_envs)
        self.inertia_nominal = check_inertia(inertia, "inertia")
        if self.inertia_nominal.shape != (3, 3):
            raise ValueError(f"inertia must have shape (3, 3), got {self.inertia_nominal.shape}.")
        torque = np.broadcast_to(np.asarray(max_torque, dtype=np.float64), (3,)) if np.ndim(max_torque) == 0 else max_torque
        self.max_torque_nominal = as_vector3(torque, "max_torque", batch=False).copy()
        if np.any(self.max_torque_nominal <= 0.0):
            raise ValueError(f"max_torque must be positive on every axis [N m], got {self.max_torque_nominal}.")
        self.dt = as_positive_scalar(dt, "dt")
        self.control_period = as_positive_scalar(control_period, "control_period")
        try:
            self.n_substeps = _whole_steps(self.control_period, self.dt)
        except ValueError:
            raise ValueError(
                f"control_period ({self.control_period} s) must be a whole number (>= 1) of integration steps dt ({self.dt} s)."
            ) from None
        self.max_initial_rate = as_nonnegative_scalar(max_initial_rate, "max_initial_rate")
        self.inertia_randomization = self._fraction(inertia_randomization, "inertia_randomization")
        self.max_torque_randomization = self._fraction(max_torque_randomization, "max_torque_randomization")
        self._check_randomized_inertia_is_physical()
        self.disturbance_torque = as_vector3(disturbance_torque, "disturbance_torque", batch=False).copy()
        self.disturbance_torque_std = as_nonnegative_scalar(disturbance_torque_std, "disturbance_torque_std")
        if not isinstance(gravity_gradient, bool | np.bool_):
            raise ValueError(f"gravity_gradient must be True or False, got {gravity_gradient!r}.")
        self.gravity_gradient = bool(gravity_gradient)
        self.attitude_weight = as_nonnegative_scalar(attitude_weight, "attitude_weight")
        self.attitude_exponent = as_positive_scalar(attitude_exponent, "attitude_exponent")
        if self.attitude_exponent > 2.0:
            raise ValueError(f"attitude_exponent must be in (0, 2], got {self.attitude_exponent}.")
        self.rate_weight = as_nonnegative_scalar(rate_weight, "rate_weight")
        self.control_weight = as_nonnegative_scalar(control_weight, "control_weight")
        self.obs_scaling = ObservationScaling(rate_scale, accel_scale, observation_scaling)

        n = self.num_envs
        self.sigma_BN = np.zeros((n, 3))
        self.omega_BN_B = np.zeros((n, 3))
        self.r_BN_N = np.zeros((n, 3))
        self.v_BN_N = np.zeros((n, 3))
        self.time = np.zeros(n)
        self.step_count = np.zeros(n, dtype=np.int64)
        self.inertia = np.tile(self.inertia_nominal, (n, 1, 1))
        self.inertia_inv = np.linalg.inv(self.inertia)
        self.max_torque = np.tile(self.max_torque_nominal, (n, 1))
        self.torque_B = np.zeros((n, 3))
        self.action = np.zeros((n, 3))
        self.noise_keys = np.zeros(n, dtype=np.uint64)
        self.guid: AttGuidMsg | None = None
        self.reference_valid = np.ones(n, dtype=bool)
        self.reward_terms: dict[str, Array] = {}

    # ------------------------------------------------------------------ task hooks
    @abstractmethod
    def _sample_orbit(self, rng: np.random.Generator) -> tuple[Array, Array]:
        """Initial ``(r_BN_N [m], v_BN_N [m/s])`` of one spacecraft relative to the central body."""

    @abstractmethod
    def _reset_guidance(self, mask: NDArray[np.bool_]) -> None:
        """Re-initialise guidance state (spin angle, held heading) of the masked spacecraft."""

    @abstractmethod
    def _guidance(self, dt: float) -> tuple[AttGuidMsg, NDArray[np.bool_]]:
        """Guidance for all spacecraft after ``dt`` [s]; returns the message and where it has a reference."""

    def _extra_observation(self) -> Array:
        """Task-specific observation entries, shape ``(N, extra_obs)``, in [-1, 1]."""
        return np.zeros((self.num_envs, 0))

    # ------------------------------------------------------------------ reset/step
    def reset(self, mask: NDArray[np.bool_], rngs: Sequence[np.random.Generator], options: Mapping[str, Any] | None = None) -> None:
        """Draw new initial states for the masked spacecraft, each from its own generator.

        ``options`` may hold ``"sigma_BN"`` and ``"omega_BN_B"``, (3,) for all masked
        spacecraft or (N, 3), which then replace the sampled values exactly (an MRP
        with ``|sigma| > 1`` is stored as its shadow set, the same attitude).
        """
        idx = np.flatnonzero(mask)
        for i in idx:
            rng = rngs[i]
            self.sigma_BN[i] = _sample_mrp(rng)
            self.omega_BN_B[i] = _sample_ball(rng, self.max_initial_rate)
            self.r_BN_N[i], self.v_BN_N[i] = self._sample_orbit(rng)
            self._randomize_spacecraft(i, rng)
            self.noise_keys[i] = noise.new_keys(rng)
        unknown = set(options or {}) - {"sigma_BN", "omega_BN_B"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; the options are 'sigma_BN' and 'omega_BN_B'.")
        for key, target in (("sigma_BN", self.sigma_BN), ("omega_BN_B", self.omega_BN_B)):
            if options and options.get(key) is not None:
                value = as_vector3(options[key], f"options['{key}']")
                if value.ndim == 2 and value.shape[0] != self.num_envs:
                    raise ValueError(f"options['{key}'] has shape {value.shape}; give (3,) or ({self.num_envs}, 3).")
                target[idx] = value if value.ndim == 1 else value[idx]
        self.sigma_BN[idx] = _mrp_shadow(self.sigma_BN[idx])
        self.time[idx] = 0.0
        self.step_count[idx] = 0
        self.torque_B[idx] = 0.0
        self.action[idx] = 0.0
        self._reset_guidance(mask)
        self.guid, self.reference_valid = self._guidance(0.0)
        previous = self.reward_terms
        self._compute_reward(np.zeros((self.num_envs, 3)))
        if previous:  # the sub-envs that were not reset keep the terms of their last step
            self.reward_terms = {k: np.where(mask, v, previous[k]) for k, v in self.reward_terms.items()}

    def step(self, action: ArrayLike) -> tuple[Array, NDArray[np.bool_]]:
        """Apply normalised torques ``action`` (N, 3) for one control period; return (reward, terminated)."""
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.num_envs, 3):
            raise ValueError(f"action must have shape ({self.num_envs}, 3), got {a.shape}.")
        if not np.all(np.isfinite(a)):
            raise ValueError("action contains NaN or infinite values; actions must be finite numbers in [-1, 1].")
        u = np.clip(a, -1.0, 1.0)
        self.action = u
        self.torque_B = u * self.max_torque
        total = self.torque_B + self.disturbance_torque
        if self.disturbance_torque_std > 0.0:
            total = total + self.disturbance_torque_std * noise.standard_normal(self.noise_keys, self.step_count, _NOISE_DISTURBANCE, 3)
        gg = (self.r_BN_N, self.mu) if self.gravity_gradient else (None, 0.0)
        self.sigma_BN, self.omega_BN_B = _rk4_attitude(
            self.sigma_BN, self.omega_BN_B, total, self.inertia, self.inertia_inv, self.n_substeps, self.dt, *gg
        )
        self.r_BN_N, self.v_BN_N = _kepler_propagate(self.r_BN_N, self.v_BN_N, self.mu, self.control_period)
        self.time = self.time + self.control_period
        self.step_count = self.step_count + 1
        self.guid, self.reference_valid = self._guidance(self.control_period)
        reward = self._compute_reward(u)
        return reward, np.zeros(self.num_envs, dtype=bool)

    # ------------------------------------------------------------ observation etc.
    @property
    def obs_dim(self) -> int:
        """Length of one observation."""
        return self.obs_scaling.size + self.extra_obs

    def observation(self) -> NDArray[np.float32]:
        """Scaled guidance message (and task entries), float32, shape (N, obs_dim), in [-1, 1]."""
        assert self.guid is not None, "reset() must be called first"
        obs = np.concatenate([self.obs_scaling.encode(self.guid), self._extra_observation()], axis=1)
        return np.clip(obs, -1.0, 1.0).astype(np.float32)

    def info(self) -> dict[str, Any]:
        """Per-spacecraft diagnostics, arrays with leading dimension N."""
        g = self.guid
        assert g is not None, "reset() must be called first"
        return {
            "attitude_error_deg": np.degrees(_mrp_principal_angle(g.sigma_BR)),
            "rate_error": np.linalg.norm(g.omega_BR_B, axis=1),
            "torque_B": self.torque_B.copy(),
            "time": self.time.copy(),
            "reference_valid": self.reference_valid.copy(),
            "guidance": g,
            **{f"reward_{k}": v for k, v in self.reward_terms.items()},
        }

    def _compute_reward(self, u: Array) -> Array:
        assert self.guid is not None
        phi = np.where(self.reference_valid, _mrp_principal_angle(self.guid.sigma_BR), np.pi)
        terms = {
            "attitude": self.attitude_weight * (phi / np.pi) ** self.attitude_exponent,
            "rate": self.rate_weight * np.minimum(np.linalg.norm(self.guid.omega_BR_B, axis=1) / self.rate_scale, 1.0),
            "control": self.control_weight * np.einsum("ij,ij->i", u, u) / 3.0,
        }
        self.reward_terms = terms
        return -(terms["attitude"] + terms["rate"] + terms["control"])

    @property
    def rate_scale(self) -> float:
        """Rate scale of the observation and the reward [rad/s]."""
        return self.obs_scaling.rate_scale

    @property
    def reward_range(self) -> tuple[float, float]:
        """Bounds of the per-step reward."""
        return -(self.attitude_weight + self.rate_weight + self.control_weight), 0.0

    # --------------------------------------------------------------------- helpers
    @staticmethod
    def _fraction(x: float, name: str) -> float:
        value = as_nonnegative_scalar(x, name)
        if value >= 1.0:
            raise ValueError(f"{name} must be in [0, 1) (a relative spread), got {value}.")
        return value

    def _check_randomized_inertia_is_physical(self) -> None:
        a = self.inertia_randomization
        moments = np.linalg.eigvalsh(self.inertia_nominal)
        if a > 0.0 and (moments[0] + moments[1]) * (1.0 - a) < moments[2] * (1.0 + a):
            raise ValueError(
                f"inertia_randomization={a} can scale the principal moments {moments} into an unphysical "
                "inertia (I1 + I2 < I3); use a smaller spread."
            )

    def _randomize_spacecraft(self, i: int, rng: np.random.Generator) -> None:
        f_inertia = rng.uniform(1.0 - self.inertia_randomization, 1.0 + self.inertia_randomization, 3)
        f_torque = rng.uniform(1.0 - self.max_torque_randomization, 1.0 + self.max_torque_randomization, 3)
        if self.inertia_randomization > 0.0:
            moments, axes = np.linalg.eigh(self.inertia_nominal)
            J = (axes * (moments * f_inertia)) @ axes.T
            self.inertia[i] = 0.5 * (J + J.T)
            self.inertia_inv[i] = np.linalg.inv(self.inertia[i])
        self.max_torque[i] = self.max_torque_nominal * f_torque

    # -------------------------------------------------------------------- rendering
    @abstractmethod
    def _pointing(self, i: int) -> tuple[Array, Array]:
        """The body axis to point (B components) and where it should point (N components), unit vectors."""

    def render_state(self, i: int) -> dict[str, Any]:
        """What a renderer draws for spacecraft ``i``: frames, pointing axis and target, errors."""
        assert self.guid is not None, "reset() must be called first"
        BN = _mrp_to_dcm(self.sigma_BN[i])
        BR = _mrp_to_dcm(self.guid.sigma_BR[i])
        axis_B, target_N = self._pointing(i)
        return {
            "BN": BN,
            "RN": BR.T @ BN,
            "axis_N": BN.T @ axis_B,
            "target_N": target_N,
            "attitude_error_deg": float(np.degrees(_mrp_principal_angle(self.guid.sigma_BR[i]))),
            "rate_error": float(np.linalg.norm(self.guid.omega_BR_B[i])),
            "torque_B": self.torque_B[i].copy(),
            "max_torque": self.max_torque[i].copy(),
            "time": float(self.time[i]),
            "reference_valid": bool(self.reference_valid[i]),
        }
