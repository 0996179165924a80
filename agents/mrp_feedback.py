"""MRP PD feedback baseline: Basilisk's mrpFeedback control law, usable as a policy.

Control law (Basilisk mrpFeedback, control law type 0, no integral term;
Schaub and Junkins, sec. 8.4), in body components::

    L_r = K sigma_BR + P omega_BR_B - [omega_RN_B~]([I] omega_BN_B)
          + [I](omega_BN_B x omega_RN_B - domega_RN_B) + L_known
    torque_B = -L_r,  saturated per axis at the env's torque limit

with ``omega_BN_B = omega_BR_B + omega_RN_B``, gains ``K`` [N m] and ``P`` [N m s],
the inertia ``[I]`` [kg m^2] the controller assumes (the env's nominal one) and a
known external torque ``L_known`` [N m].

As a policy, :meth:`MRPFeedback.predict` has Stable-Baselines3's signature and acts
from the env observation alone (it decodes the guidance message from the
observation with the env's documented scaling), so SB3's ``evaluate_policy`` and
``agents.evaluation`` score it exactly like a trained agent.

Gains: :func:`gains_from_settling_time` is a documented rule (linearised closed
loop, ``sigma ~ Phi/4``); :func:`agents.tuning.tune_pd_gains` searches gains on the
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
    """MRP PD feedback (Basilisk mrpFeedback, no integral term).

    Args:
        K: attitude gain [N m], > 0.
        P: rate gain [N m s], > 0.
        inertia: inertia tensor the controller assumes [kg m^2], (3, 3).
        known_torque_B: known external torque to compensate [N m], (3,).
        max_torque: per-axis saturation [N m], scalar or (3,); ``None`` for none.
            Also the torque that action 1 maps to, for :meth:`predict`.
        observation_scaling: how the env scales the guidance message into the
            observation (for :meth:`predict`); ``None`` for the default one.
    """

    def __init__(
        self,
        K: float,
        P: float,
        inertia: ArrayLike,
        known_torque_B: ArrayLike = (0.0, 0.0, 0.0),
        max_torque: float | ArrayLike | None = None,
        observation_scaling: ObservationScaling | None = None,
    ) -> None:
        self.K = as_positive_scalar(K, "K")
        self.P = as_positive_scalar(P, "P")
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
    def from_env(cls, env: Any, K: float | None = None, P: float | None = None, settling_time: float = 20.0) -> MRPFeedback:
        """The baseline for an env (single, vector or wrapped): its nominal inertia, torque limit and scaling.

        Gains default to :func:`gains_from_settling_time` with ``settling_time`` [s]
        (20 s: on OpNavPoint the heading turns with the orbit while the memo's reference
        rate is zero, so softer gains leave a steady lag of ``~4 P |omega_orbit| / K`` rad).
        """
        core = getattr(env, "unwrapped", env).core
        if K is None or P is None:
            K_rule, P_rule = gains_from_settling_time(core.inertia_nominal, settling_time)
            K = K_rule if K is None else K
            P = P_rule if P is None else P
        return cls(K, P, core.inertia_nominal, max_torque=core.max_torque_nominal, observation_scaling=core.obs_scaling)

    def unsaturated_torque(self, guid: AttGuidMsg) -> Array:
        """``-L_r`` [N m] before saturation, (3,) or (N, 3)."""
        I = self.inertia  # noqa: E741 (the inertia tensor [I], as in the equations)
        omega_BN_B = guid.omega_BR_B + guid.omega_RN_B
        I_omega = omega_BN_B @ I.T
        L_r = (
            self.K * guid.sigma_BR
            + self.P * guid.omega_BR_B
            - np.cross(guid.omega_RN_B, I_omega)
            + (np.cross(omega_BN_B, guid.omega_RN_B) - guid.domega_RN_B) @ I.T
            + self.known_torque_B
        )
        return -L_r

    def torque(self, guid: AttGuidMsg) -> Array:
        """Commanded torque [N m], saturated per axis at ``max_torque`` (if set)."""
        if not isinstance(guid, AttGuidMsg):
            raise ValueError(f"guid must be an AttGuidMsg, got {type(guid).__name__}.")
        u = self.unsaturated_torque(guid)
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
        return self.action(self.observation_scaling.decode(obs)), None

    def action(self, guid: AttGuidMsg) -> NDArray[np.float32]:
        """The normalised action in [-1, 1] (float32) for a guidance message: ``-L_r / max_torque``, clipped."""
        if self.max_torque is None:
            raise ValueError("action() needs max_torque (the torque that action 1 maps to); build with MRPFeedback.from_env(env).")
        return np.clip(self.unsaturated_torque(guid) / self.max_torque, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        return f"MRPFeedback(K={self.K:.6g}, P={self.P:.6g})"
