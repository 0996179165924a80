"""A policy as a Basilisk flight-software module: :class:`PolicyModule`.

Inputs, read every control period (the module's task period):

* ``attNavInMsg`` (``NavAttMsg``): the navigated attitude and rate (kept in :attr:`PolicyModule.log`);
* ``attGuidInMsg`` (``AttGuidMsg``): the guidance message the observation is built from;
* ``trueGuidInMsg`` (``AttGuidMsg``, optional): the same guidance on the true state, which the reward then prices
  (with the env's sensor errors on, its reward uses the true errors);
* ``opnavInMsg`` (``OpNavMsg``, opNav tasks): whether the guidance has a heading (its ``valid`` flag);
* wheels: ``rwSpeedsInMsg`` (``RWSpeedMsg``, the speeds relative to the body) and ``rwParamsInMsg``
  (``RWArrayConfigMsg``, the nominal wheel set the flight software knows: ``numRW`` and ``uMax``).

Output: ``cmdTorqueOutMsg`` (``CmdTorqueBodyMsg``, torque mode: ``torqueRequestBody = action * torque_scale`` [N m])
or ``rwMotorTorqueOutMsg`` (``ArrayMotorTorqueMsg``: ``motorTorque = action * uMax`` [N m]), the action clipped to
[-1, 1] as the env clips it.

The policy is any of:

* an object with SB3's ``predict(observation, state, episode_start, deterministic)``: the project's policy protocol
  (``agents.evaluation``; PD, MRP steering, ``agents.control.residual.ResidualPolicy``), an SB3 model, or
  ``agents.evaluation.NormalizedPolicy``. It is called on a batch of one observation, its state threaded from call
  to call with ``episode_start`` True on the first, as ``agents.evaluation.rollout`` does (a recurrent policy's
  LSTM state, sb3-contrib's ``RecurrentPPO``, is carried so); the module's ``Reset`` drops the state;
* a plain callable ``observation (obs_dim,) float32 -> action``.

Timing: put the module in the flight-software task after the guidance, and that task after the dynamics task at
shared ticks; the command it writes at ``t_k`` is then read by the actuator at ``t_k + dt`` before the hub
integrates ``[t_k, t_k + dt]``, the env's zero-order hold over ``[t_k, t_k+1]`` (``attitude_gym.basilisk.scenario``).
At each call after the first it also prices the period that ended (:class:`~attitude_gym.basilisk.observation.ObservationBuilder`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from Basilisk.architecture import messaging, sysModel
from numpy.typing import NDArray

from attitude_gym.basilisk.env_state import EnvState
from attitude_gym.basilisk.observation import ObservationBuilder
from attitude_gym.guidance.messages import AttGuidMsg

__all__ = ["PolicyLog", "PolicyModule", "as_policy_function"]

MAX_EFF_CNT = messaging.MAX_EFF_CNT  # the length of Basilisk's per-wheel message arrays


@dataclass
class PolicyLog:
    """What the module saw and did, one entry per call (control period); ``rewards`` one per ended period."""

    times: list[float] = field(default_factory=list)
    observations: list[NDArray[np.float32]] = field(default_factory=list)
    actions: list[NDArray[np.float64]] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    sigma_BN_nav: list[NDArray[np.float64]] = field(default_factory=list)
    omega_BN_B_nav: list[NDArray[np.float64]] = field(default_factory=list)
    wheel_speeds: list[NDArray[np.float64]] = field(default_factory=list)
    #: the guidance the reward prices (on the true state: ``trueGuidInMsg`` when linked), per call
    sigma_BR_true: list[NDArray[np.float64]] = field(default_factory=list)
    omega_BR_B_true: list[NDArray[np.float64]] = field(default_factory=list)
    reference_valid: list[bool] = field(default_factory=list)


def as_policy_function(policy: Any, deterministic: bool = True) -> Callable[[NDArray[np.float32], bool], NDArray[np.float64]]:
    """``f(observation, episode_start) -> action`` for a policy with ``predict`` (state threaded) or a plain callable."""
    if hasattr(policy, "predict"):
        state: list[Any] = [None]

        def act(obs: NDArray[np.float32], start: bool) -> NDArray[np.float64]:
            action, state[0] = policy.predict(obs[None], state=state[0], episode_start=np.array([start]), deterministic=deterministic)
            return np.asarray(action, dtype=np.float64).reshape(-1)

        return act
    if callable(policy):
        return lambda obs, start: np.asarray(policy(obs), dtype=np.float64).reshape(-1)
    raise TypeError(
        f"policy must have SB3's predict(observation, state, episode_start, deterministic) or be callable, got {type(policy).__name__}."
    )


class PolicyModule(sysModel.SysModel):
    """A policy flown as a Basilisk Python module (see the module docstring).

    Args:
        policy: the policy (``predict`` or a callable).
        state: the episode it flies (:func:`attitude_gym.basilisk.env_state.read_env`): observation layout,
            scaling, reward weights, the torque scale of torque mode and the wheel speed limits of the observation.
        deterministic: passed to ``predict``.
    """

    def __init__(self, policy: Any, state: EnvState, deterministic: bool = True) -> None:
        super().__init__()
        self.ModelTag = "policyModule"
        self.attNavInMsg = messaging.NavAttMsgReader()
        self.attGuidInMsg = messaging.AttGuidMsgReader()
        self.trueGuidInMsg = messaging.AttGuidMsgReader()
        self.opnavInMsg = messaging.OpNavMsgReader()
        self.rwSpeedsInMsg = messaging.RWSpeedMsgReader()
        self.rwParamsInMsg = messaging.RWArrayConfigMsgReader()
        self.cmdTorqueOutMsg = messaging.CmdTorqueBodyMsg()
        self.rwMotorTorqueOutMsg = messaging.ArrayMotorTorqueMsg()
        self.state = state
        self.builder = ObservationBuilder(state)
        self.policy, self.deterministic = policy, deterministic
        self.act = as_policy_function(policy, deterministic)
        self.log = PolicyLog()
        self._first = True
        self._u_max = np.zeros(0)
        #: the spiral scan's phase this period, where the env observes it (``OpNavSearchSetup.phase``); None: no scan
        self.scan_phase: Callable[[], float] | None = None
        #: the exception raised in the last update, if any (Basilisk re-raises it as a bare SWIG director error)
        self.error: Exception | None = None

    def Reset(self, CurrentSimNanos: int) -> None:
        """Check the inputs, zero the outputs, start an episode (the policy's state dropped)."""
        needed = [("attNavInMsg", self.attNavInMsg), ("attGuidInMsg", self.attGuidInMsg)]
        if self.state.wheels:
            needed += [("rwSpeedsInMsg", self.rwSpeedsInMsg), ("rwParamsInMsg", self.rwParamsInMsg)]
        if self.state.heading_flag_index >= 0:
            needed.append(("opnavInMsg", self.opnavInMsg))
        for name, reader in needed:
            if not reader.isLinked():
                raise RuntimeError(f"PolicyModule.{name} is not linked: subscribe it before InitializeSimulation.")
        self.cmdTorqueOutMsg.write(messaging.CmdTorqueBodyMsgPayload(), CurrentSimNanos, self.moduleID)
        self.rwMotorTorqueOutMsg.write(messaging.ArrayMotorTorqueMsgPayload(), CurrentSimNanos, self.moduleID)
        if self.state.wheels:
            config = self.rwParamsInMsg()
            n = int(config.numRW)
            if n != self.state.action_dim:
                raise ValueError(f"rwParamsInMsg has numRW={n} wheels; the policy's env has {self.state.action_dim}.")
            self._u_max = np.array(config.uMax[:n], dtype=np.float64)
        self.builder.reset()
        self.act = as_policy_function(self.policy, self.deterministic)  # a new episode: no state carried over (a recurrent policy's LSTM)
        self._first = True

    def UpdateState(self, CurrentSimNanos: int) -> None:
        """One control period: price the last one, build the observation, ask the policy, write the command."""
        try:
            self._update(CurrentSimNanos)
        except Exception as exc:
            self.error = exc
            raise

    def _update(self, CurrentSimNanos: int) -> None:
        g = self.attGuidInMsg()
        guid = AttGuidMsg(g.sigma_BR, g.omega_BR_B, g.omega_RN_B, g.domega_RN_B)
        valid = bool(self.opnavInMsg().valid) if self.state.heading_flag_index >= 0 else True
        speeds = np.array(self.rwSpeedsInMsg().wheelSpeeds[: self.state.action_dim], dtype=np.float64) if self.state.wheels else np.zeros(0)
        priced = guid
        if self.trueGuidInMsg.isLinked():
            t = self.trueGuidInMsg()
            priced = AttGuidMsg(t.sigma_BR, t.omega_BR_B, t.omega_RN_B, t.domega_RN_B)
        if not self._first:
            self.log.rewards.append(self.builder.reward(priced, valid, self.log.actions[-1]))
        phase = self.scan_phase() if self.scan_phase is not None else 0.0
        obs = self.builder.observation(guid, valid, speeds, self._first, phase)
        action = np.clip(self.act(obs, self._first), -1.0, 1.0)
        if action.shape != (self.state.action_dim,):
            raise ValueError(f"the policy returned an action of shape {action.shape}; the env's is ({self.state.action_dim},).")
        if not np.all(np.isfinite(action)):
            raise ValueError(f"the policy returned a non-finite action {action.tolist()} at t = {CurrentSimNanos * 1e-9:g} s.")
        self._first = False
        nav = self.attNavInMsg()
        log = self.log
        log.times.append(CurrentSimNanos * 1e-9)
        log.observations.append(obs)
        log.actions.append(action)
        log.sigma_BN_nav.append(np.array(nav.sigma_BN))
        log.omega_BN_B_nav.append(np.array(nav.omega_BN_B))
        log.wheel_speeds.append(speeds)
        log.sigma_BR_true.append(np.array(priced.sigma_BR, dtype=np.float64))
        log.omega_BR_B_true.append(np.array(priced.omega_BR_B, dtype=np.float64))
        log.reference_valid.append(valid)
        if self.state.wheels:
            payload = messaging.ArrayMotorTorqueMsgPayload()
            payload.motorTorque = [*(action * self._u_max).tolist(), *[0.0] * (MAX_EFF_CNT - len(action))]
            self.rwMotorTorqueOutMsg.write(payload, CurrentSimNanos, self.moduleID)
        else:
            payload = messaging.CmdTorqueBodyMsgPayload()
            payload.torqueRequestBody = (action * self.state.torque_scale).tolist()
            self.cmdTorqueOutMsg.write(payload, CurrentSimNanos, self.moduleID)
