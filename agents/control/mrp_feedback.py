"""MRP PD feedback baseline: Basilisk's mrpFeedback control law, usable as a policy.

Control law (Basilisk mrpFeedback, control law type 0; Schaub and Junkins, sec. 8.4),
in body components::

    z   = K int(sigma_BR dt) + [I] omega_BR_B                 (only with Ki > 0; else z = 0)
    L_r = K sigma_BR + P omega_BR_B + P Ki z - [(omega_RN_B + Ki z)~]([I] omega_BN_B)
          + [I](omega_BN_B x omega_RN_B - domega_RN_B) + L_known
    torque_B = -L_r,  saturated per axis at the env's torque limit

with ``omega_BN_B = omega_BR_B + omega_RN_B``, gains ``K`` [N m], ``P`` [N m s] and
``Ki`` [1/s], the inertia ``[I]`` [kg m^2] the controller assumes (the env's nominal one)
and a known external torque ``L_known`` [N m]. ``Ki = 0`` (the default) is the PD law.

The integral: Basilisk keeps ``int(sigma_BR dt)`` as controller state (clipped at an
integral limit). Here it is read from the env's observation instead (envs with
``observe_error_integral=True``: the conditional integral of ``sigma_BR`` that runs only
within ``integral_gate_deg`` of the reference and restarts from zero outside it), so the
controller stays a function of the observation, the closed loop stays Markov for a learned
residual on top of it, and the gate is the anti-windup (a slew never charges the integral).
Why an integral at all: on OpNavPoint the memo's reference rate is zero while the heading
turns with the orbit, so the PD law lags by ``~4 P |omega| / K``; with ``Ki > 0`` the steady
state needs ``sigma_BR = 0`` (the integral supplies the torque), and the linearised loop
``I s^3 + P (1 + Ki I) s^2 + (K/4) s + P Ki K / 4`` is stable for every ``Ki > 0``
(Routh: ``P (1 + Ki I) K / 4 > I P Ki K / 4``), its slowest pole near ``s = -P Ki``.

As a policy, :meth:`MRPFeedback.predict` has Stable-Baselines3's signature and acts
from the env observation alone (it decodes the guidance message from the
observation with the env's documented scaling), so SB3's ``evaluate_policy`` and
``agents.evaluation`` score it exactly like a trained agent.

Gains: :func:`gains_from_settling_time` is a documented rule (linearised closed
loop, ``sigma ~ Phi/4``); :func:`agents.control.tuning.tune_pd_gains` searches gains on the
env reward over training seeds, the objective the agents optimise.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envs.observation import ObservationScaling
from guidance._validation import as_matrix33, as_positive_scalar, as_vector3
from guidance.messages import AttGuidMsg

__all__ = ["MRPFeedback", "gains_from_settling_time"]

Array = NDArray[np.float64]


def gains_from_settling_time(inertia: ArrayLike, settling_time: float, damping_ratio: float = 0.9) -> tuple[float, float]:
    """PD gains ``(K [N m], P [N m s])`` for a 2 % settling time of the linearised loop.

    With ``sigma ~ Phi/4`` the linearised error dynamics per axis are
    ``I Phi'' = -K Phi / 4 - P Phi'``, so ``omega_n = sqrt(K / (4 I))`` and
    ``zeta = P / (2 I omega_n)``; ``t_s = 4 / (zeta omega_n)``. ``I`` is the largest
    principal moment, so every axis settles at least this fast (torque limits aside).
    """
    J = as_matrix33(inertia, "inertia", batch=False)
    t_s = as_positive_scalar(settling_time, "settling_time")
    zeta = as_positive_scalar(damping_ratio, "damping_ratio")
    moment = float(np.linalg.eigvalsh(J)[-1])
    omega_n = 4.0 / (zeta * t_s)
    return 4.0 * moment * omega_n**2, 2.0 * zeta * moment * omega_n


class MRPFeedback:
    """MRP PD feedback (Basilisk mrpFeedback), with its integral term optional.

    Args:
        K: attitude gain [N m], > 0.
        P: rate gain [N m s], > 0.
        Ki: integral gain [1/s], >= 0 (0: PD). With ``Ki > 0`` :meth:`predict` needs an env
            with ``observe_error_integral=True`` (``integral_observation``).
        inertia: inertia tensor the controller assumes [kg m^2], (3, 3).
        known_torque_B: known external torque to compensate [N m], (3,).
        max_torque: per-axis saturation [N m], scalar or (3,); ``None`` for none.
            Also the torque that action 1 maps to, for :meth:`predict`.
        observation_scaling: how the env scales the guidance message into the
            observation (for :meth:`predict`); ``None`` for the default one.
        integral_observation: ``(index, scale [s])``: the observation's entries ``index``
            to ``index + 2`` are ``int(sigma_BR dt) / scale`` (the env's error integral);
            ``None`` when the env does not observe it.
    """

    def __init__(
        self,
        K: float,
        P: float,
        inertia: ArrayLike,
        known_torque_B: ArrayLike = (0.0, 0.0, 0.0),
        max_torque: float | ArrayLike | None = None,
        observation_scaling: ObservationScaling | None = None,
        Ki: float = 0.0,
        integral_observation: tuple[int, float] | None = None,
    ) -> None:
        self.K = as_positive_scalar(K, "K")
        self.P = as_positive_scalar(P, "P")
        if isinstance(Ki, bool) or not isinstance(Ki, int | float | np.floating) or not np.isfinite(Ki) or Ki < 0.0:
            raise ValueError(f"Ki must be a finite number >= 0 [1/s] (0: no integral term), got {Ki!r}.")
        self.Ki = float(Ki)
        if integral_observation is not None:
            index, scale = integral_observation
            if int(index) != index or index < 0 or not np.isfinite(scale) or scale <= 0.0:
                raise ValueError(f"integral_observation must be (index >= 0, scale > 0 [s]), got {integral_observation!r}.")
            integral_observation = (int(index), float(scale))
        self.integral_observation = integral_observation
        self.inertia = as_matrix33(inertia, "inertia", batch=False).copy()
        self.known_torque_B = as_vector3(known_torque_B, "known_torque_B", batch=False).copy()
        if max_torque is None:
            self.max_torque = None
        else:
            mt = np.broadcast_to(np.asarray(max_torque, dtype=np.float64), (3,)).copy()
            if not np.all(np.isfinite(mt)) or np.any(mt <= 0.0):
                raise ValueError(f"max_torque must be positive on every axis [N m] or None, got {max_torque!r}.")
            self.max_torque = mt
        if observation_scaling is not None and not isinstance(observation_scaling, ObservationScaling):
            raise ValueError(f"observation_scaling must be an envs.observation.ObservationScaling, got {observation_scaling!r}.")
        self.observation_scaling = observation_scaling or ObservationScaling()

    @classmethod
    def from_env(
        cls, env: Any, K: float | None = None, P: float | None = None, settling_time: float = 20.0, Ki: float = 0.0
    ) -> MRPFeedback:
        """The baseline for an env (single, vector or wrapped): its nominal inertia, torque limit and scaling.

        Gains default to :func:`gains_from_settling_time` with ``settling_time`` [s]
        (20 s: on OpNavPoint the heading turns with the orbit while the memo's reference
        rate is zero, so softer gains leave a steady lag of ``~4 P |omega_orbit| / K`` rad).
        Also ``Ki`` [1/s] (default 0); an env with ``observe_error_integral=True`` supplies the
        integral the term needs.
        """
        sc = getattr(env, "unwrapped", env)  # the nominal-spacecraft contract of envs.base
        if K is None or P is None:
            K_rule, P_rule = gains_from_settling_time(sc.inertia, settling_time)
            K = K_rule if K is None else K
            P = P_rule if P is None else P
        integral = sc.error_integral_observation
        pd = cls(K, P, sc.inertia, max_torque=sc.max_torque, observation_scaling=sc.observation_scaling, integral_observation=integral)
        return pd.with_integral_gain(Ki) if Ki > 0.0 else pd

    def with_integral_gain(self, Ki: float, integral_observation: tuple[int, float] | None = None) -> MRPFeedback:
        """This law with the integral gain ``Ki`` [1/s] (and where the observation holds the integral)."""
        integral_observation = integral_observation or self.integral_observation
        if Ki > 0.0 and integral_observation is None:
            raise ValueError("Ki > 0 needs the env's error integral in the observation: make the env with observe_error_integral=True.")
        return MRPFeedback(
            self.K, self.P, self.inertia, self.known_torque_B, self.max_torque, self.observation_scaling, Ki, integral_observation
        )

    def integral_from_observation(self, observation: ArrayLike) -> Array | None:
        """``K int(sigma_BR dt)`` [N m s] from raw observations, (N, 3); ``None`` when ``Ki = 0``."""
        if self.Ki == 0.0:
            return None
        if self.integral_observation is None:
            raise ValueError("Ki > 0 needs integral_observation (the env's observe_error_integral=True); build with from_env.")
        index, scale = self.integral_observation
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float64))
        if obs.shape[-1] < index + 3:
            raise ValueError(f"observation has {obs.shape[-1]} entries; the error integral is at {index}..{index + 2}.")
        return self.K * scale * obs[:, index : index + 3]

    def unsaturated_torque(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None) -> Array:
        """``-L_r`` [N m] before saturation, (3,) or (N, 3).

        ``int_sigma``: ``K int(sigma_BR dt)`` [N m s], the integral term's state (needed iff ``Ki > 0``).
        """
        I = self.inertia  # noqa: E741 (the inertia tensor [I], as in the equations)
        omega_BN_B = guid.omega_BR_B + guid.omega_RN_B
        I_omega = omega_BN_B @ I.T
        omega_gyro = guid.omega_RN_B
        L_r = self.K * guid.sigma_BR + self.P * guid.omega_BR_B
        if self.Ki > 0.0:
            if int_sigma is None:
                raise ValueError("Ki > 0: pass int_sigma (K int(sigma_BR dt) [N m s]), e.g. from integral_from_observation(obs).")
            z = np.asarray(int_sigma, dtype=np.float64).reshape(np.shape(guid.sigma_BR)) + guid.omega_BR_B @ I.T
            L_r = L_r + self.P * self.Ki * z
            omega_gyro = omega_gyro + self.Ki * z
        L_r = L_r - np.cross(omega_gyro, I_omega) + (np.cross(omega_BN_B, guid.omega_RN_B) - guid.domega_RN_B) @ I.T + self.known_torque_B
        return -L_r

    def torque(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None) -> Array:
        """Commanded torque [N m], saturated per axis at ``max_torque`` (if set)."""
        if not isinstance(guid, AttGuidMsg):
            raise ValueError(f"guid must be an AttGuidMsg, got {type(guid).__name__}.")
        u = self.unsaturated_torque(guid, int_sigma)
        return u if self.max_torque is None else np.clip(u, -self.max_torque, self.max_torque)

    def predict(
        self,
        observation: ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """Actions in [-1, 1] from env observations, (obs_dim,) or (N, obs_dim); SB3's signature."""
        if self.max_torque is None:
            raise ValueError("predict() needs max_torque (the torque that action 1 maps to); build with MRPFeedback.from_env(env).")
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] < 12 or obs.ndim > 2:
            raise ValueError(f"observation must have shape (obs_dim,) or (N, obs_dim) with obs_dim >= 12, got {obs.shape}.")
        int_sigma = self.integral_from_observation(obs)
        action = self.action(self.observation_scaling.decode(obs), None if int_sigma is None else int_sigma.reshape((*obs.shape[:-1], 3)))
        return action, None

    def action(self, guid: AttGuidMsg, int_sigma: ArrayLike | None = None) -> NDArray[np.float32]:
        """The normalised action in [-1, 1] (float32) for a guidance message: ``-L_r / max_torque``, clipped."""
        if self.max_torque is None:
            raise ValueError("action() needs max_torque (the torque that action 1 maps to); build with MRPFeedback.from_env(env).")
        return np.clip(self.unsaturated_torque(guid, int_sigma) / self.max_torque, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        return f"MRPFeedback(K={self.K:.6g}, P={self.P:.6g}" + (f", Ki={self.Ki:.6g})" if self.Ki > 0.0 else ")")
