"""Residual RL on a classical law: a learned correction added to the tuned PD (mrpFeedback) or MRP steering baseline.

The env receives::

    action = clip(a_base(obs) + scale * g(obs) * a_res, -1, 1)

where ``a_base`` is the classical law's action (``base: pd``, :class:`agents.MRPFeedback`, or
``base: steering``, :class:`agents.MRPSteering`, with the run's tuned gains, acting from the raw
observation), ``a_res`` in [-1, 1]^3 is the learned policy's action
(any SB3 algorithm; it sees the same, normalised observation as a pure agent) and ``g`` in
[0, 1] is a gain schedule that fades the residual out near the reference::

    e^2 = (Phi / gate_angle)^2 + (|omega_BR_B| / gate_rate)^2,    g = g_0 + (1 - g_0) min(1, e^2)

with ``Phi`` the principal angle of ``sigma_BR`` [rad]. Why: near zero error a network's
output has a bias and a gain that the learning signal barely constrains (a 1e-3 bias of
the normalised torque is a 0.01 deg offset against PD's attitude gain), and an unbounded
local gain under a 1 s zero-order hold makes a limit cycle (the chatter of the pure agents).
With the schedule the closed loop at the reference is exactly the PD law, so it inherits
PD's zero steady-state error and smooth torque, while the residual reshapes the large-angle
slew, where PD (a linear law under saturation) is far from time-optimal. ``g`` is quadratic
in the errors at zero, so the residual adds no gain there (no kink, no relay). What the schedule
guarantees is that the reference stays an equilibrium of the closed loop; that the loop reaches
it needs the residual at the schedule's edge to be weaker than PD's restoring torque there
(``K tan(gate_angle / 4)``, 8 % of the limit with the default OrbitAxisSpin gains), which a
trained residual is measured for (the steady-state error of the evaluation), not assumed to do. Exploration
noise passes through ``g`` too: it vanishes at the reference. ``gate_angle_deg=None`` drops the
schedule (``g = 1``), the plain residual of the ablation. The floor ``g_0`` (``gate_floor``,
default 0) keeps a fraction of the residual at the reference: it lets the residual cancel a
steady bias of the PD law (on OpNavPoint the memo's zero reference rate makes PD lag the
turning heading by ``~4 P |omega| / K``) at the price of a local gain ``g_0`` times the network's.
The better remedy for that lag is classical: ``integral_gain`` (``Ki`` [1/s]) gives the law under the
residual mrpFeedback's integral term, on the env's gated error integral (``observe_error_integral``),
which removes the lag while the residual stays exactly zero at the reference.

Reaction wheels (an env with ``actuator="wheels"``): the actions are the N wheels' motor torques as
fractions of ``wheel_max_torque``, so ``a_base`` is the wheel-aware law's rwMotorTorque output
(``MRPFeedback``/``MRPSteering`` built by ``from_env`` on the wheel env, which decode the wheel speeds
from the observation) and ``a_res`` has N entries, one per wheel; ``scale`` is then a fraction of
the wheel torque limit and the schedule ``g`` is unchanged (it reads only the guidance errors).

The null-space channel (``null_space: true``, wheels only): the gated residual cannot move momentum between
the wheels at the reference (``g = 0`` there), which is where it matters: a wheel that is spinning fast when it
fails strands its momentum. With the channel the policy's action has ``N + d`` entries, ``d = N - rank(G)``
the dimension of the null space of the nominal wheel axes (``d = 1`` for the 4-wheel pyramid,
``n = (1, -1, 1, -1) / 2``)::

    action = clip(a_base + scale g a_res[:N] + null_space_scale B a_res[N:], -1, 1)

``a_res[:N]`` in [-1, 1]^N is the gated residual as above; ``a_res[N:]`` in [-1, 1]^d, NOT gated, is mapped
through ``B`` (N, d), an orthonormal basis of the motor-torque fractions ``a`` with no body torque,
``sum_i a_i u_max,i g_i = 0`` (:func:`wheel_null_space`, from the env's nominal ``wheel_axes`` and
``wheel_max_torque``: the wheel actuator's nominal contract); ``null_space_scale`` is its range as a fraction of
the wheel torque limit. It changes the wheel speeds [rad/s] without a body torque [N m] on the nominal wheels
(a misaligned or failed wheel leaves a torque of the size of the error, as on a flying spacecraft). The SB3
model's action space then has ``N + d`` entries ([-1, 1]; the last ``d`` are the null-space motor-torque
fractions), the env's stays ``N``.

This is "residual RL", a different claim from "pure RL": the classical law supplies the
structure and the precision; the learned part is measured by what it adds to it.

Pieces: :func:`residual_step` is the one formula; :class:`ResidualVectorWrapper` applies it in
training (a Gymnasium vector wrapper on the native vector env, under both backends' adapters and
any observation normalisation, so the classical law sees raw observations; it restarts a stateful
base after each autoreset, in either autoreset mode) and :class:`ResidualPolicy` in evaluation (the
same ``predict`` signature as any policy). Both take the tuned baseline and add the integral gain
through :meth:`ResidualConfig.base_law`; :meth:`ResidualConfig.build_base` makes it from a record's gains.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from attitude_gym.agents.control.allocation import null_space
from attitude_gym.agents.control.families import FAMILIES, FDI_FAMILIES, ControllerFamily
from attitude_gym.agents.control.fault_detection import FaultDetectionState, WheelFaultDetection
from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.rw_motor_torque import WheelArray
from attitude_gym.agents.numbers import is_finite_number as _finite
from attitude_gym.guidance.messages import AttGuidMsg

__all__ = [
    "BASES",
    "ResidualConfig",
    "ResidualPolicy",
    "ResidualVectorWrapper",
    "agent_action_dim",
    "null_space_basis",
    "residual_action",
    "residual_action_dim",
    "residual_step",
    "wheel_null_space",
]

#: the classical laws a residual can be added to: the controller families' names, and on wheels their fault-tolerant
#: variants (``pd_fdi``, ``steering_fdi``: the L-infinity map inside the wheel FDI, on the gains of the base's record)
BASES = (*FAMILIES, *FDI_FAMILIES)


@dataclass(frozen=True)
class ResidualConfig:
    """How the residual is added to the classical law's action, and which law (``base``) it is.

    Args:
        scale: the residual's full range as a fraction of the torque limit, > 0 (1: it can
            cancel a saturated PD command).
        gate_angle_deg: attitude error [deg] at which the residual reaches full strength, > 0;
            ``None``: no schedule (``g = 1`` everywhere).
        gate_rate: rate error [rad/s] at which the residual reaches full strength, > 0.
        gate_floor: the schedule's value at zero error ``g_0``, in [0, 1).
        integral_gain: the integral gain ``Ki`` [1/s] of the classical law under the residual, >= 0
            (0: the PD law; > 0: mrpFeedback's integral term on the env's error integral, which
            :meth:`env_kwargs` turns on with ``observe_error_integral=True``). PD base only.
        base: the classical law under the residual: ``"pd"`` (mrpFeedback, ``agents.MRPFeedback``)
            or ``"steering"`` (MRP steering on a rate servo, ``agents.MRPSteering``), each with the
            run's tuned gains.
        zero_init: the do-no-harm start: the actor's last layer is zero at step 0, so the policy's
            deterministic residual is 0 and the agent IS its base law until training moves it (False:
            the algorithm's own initialisation, as the runs before it).
        init_log_std: the policy's initial log standard deviation of the residual (a fraction of
            ``scale``) with ``zero_init``, in [-10, 2]; None: the algorithm's ``log_std_init``.
        keep_best: with ``zero_init``, the run's model is the best of its EvalCallback evaluations (on the
            EvalCallback seeds, disjoint from the held-out ones), the one at step 0, the base law itself,
            included: a residual that learned nothing better than its base falls back to it.
        null_space: wheels only: ``d`` more action entries, NOT gated, through an orthonormal basis of the null
            space of the nominal wheel axes (module docstring): the policy redistributes wheel momentum anywhere,
            the reference included, without a body torque.
        null_space_scale: the null-space channel's full range as a fraction of the wheel torque limit, in (0, 1].
    """

    scale: float = 1.0
    gate_angle_deg: float | None = 1.0
    gate_rate: float = 0.002
    gate_floor: float = 0.0
    integral_gain: float = 0.0
    base: str = "pd"
    zero_init: bool = False
    init_log_std: float | None = None
    keep_best: bool = False
    null_space: bool = False
    null_space_scale: float = 0.1

    def __post_init__(self) -> None:
        for name in ("scale", "gate_rate") + (("gate_angle_deg",) if self.gate_angle_deg is not None else ()):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not _finite(value) or value <= 0:
                raise ValueError(f"residual {name} must be a positive finite number, got {value!r}.")
        g0 = self.gate_floor
        if isinstance(g0, bool) or not isinstance(g0, int | float) or not 0.0 <= g0 < 1.0:
            raise ValueError(f"residual gate_floor must be a number in [0, 1), got {g0!r}.")
        ki = self.integral_gain
        if isinstance(ki, bool) or not isinstance(ki, int | float) or not _finite(ki) or ki < 0.0:
            raise ValueError(f"residual integral_gain must be a finite number >= 0 [1/s], got {ki!r}.")
        if self.base not in BASES:
            raise ValueError(f"residual base must be one of {BASES}, got {self.base!r}.")
        if self.base != "pd" and ki > 0.0:
            own = "tunes its own" if self.base == "steering" else "has its record's gains, no Ki of its own"
            raise ValueError(f"residual integral_gain is the PD base's integral term; the {self.base} base {own} (set it to 0).")
        for flag in ("zero_init", "keep_best", "null_space"):
            if not isinstance(getattr(self, flag), bool):
                raise ValueError(f"residual {flag} must be true or false, got {getattr(self, flag)!r}.")
        if self.keep_best and not self.zero_init:
            raise ValueError("residual keep_best picks among evaluations that start at the base law: it needs zero_init: true.")
        ls = self.init_log_std
        if ls is not None:
            if not self.zero_init:
                raise ValueError("residual init_log_std is the do-no-harm start's spread; set zero_init: true or drop init_log_std.")
            if isinstance(ls, bool) or not isinstance(ls, int | float) or not _finite(ls) or not -10.0 <= ls <= 2.0:
                raise ValueError(f"residual init_log_std must be a number in [-10, 2] (log of the residual's std), got {ls!r}.")
        ns = self.null_space_scale
        if isinstance(ns, bool) or not isinstance(ns, int | float) or not _finite(ns) or not 0.0 < ns <= 1.0:
            raise ValueError(f"residual null_space_scale must be a number in (0, 1] (a fraction of the wheel torque limit), got {ns!r}.")
        if self.null_space and self.fault_tolerant:
            raise ValueError(
                f"residual null_space is a direction with no body torque on all the wheels; the {self.base} base isolates failed ones, "
                "where it would torque the body: drop null_space or use the pd or steering base."
            )

    @property
    def family(self) -> ControllerFamily:
        """The controller family whose tuned baseline (its record's gains) the residual sits on: PD or steering.

        A fault-tolerant base (``pd_fdi``, ``steering_fdi``) has the gains of its base family's record (``gains_of``).
        """
        fdi = FDI_FAMILIES.get(self.base)
        return FAMILIES[fdi.gains_of if fdi is not None and fdi.gains_of else self.base]

    @property
    def fault_tolerant(self) -> bool:
        """Whether the base is a fault-tolerant wheel law (``pd_fdi``, ``steering_fdi``)."""
        return self.base in FDI_FAMILIES

    def controller(self, env: Any, gains: dict[str, Any]) -> Any:
        """The base's controller of the tuned ``gains`` on ``env``, before :meth:`base_law` (the FDI law for a fault-tolerant base)."""
        if self.fault_tolerant and getattr(getattr(env, "unwrapped", env), "actuator", "torque") != "wheels":
            raise ValueError(f"residual base {self.base!r} is a reaction-wheel law (FDI and the L-infinity map): train it on a wheel env.")
        return FDI_FAMILIES[self.base].build(env, gains) if self.fault_tolerant else self.family.build(env, gains)

    def required_env_kwargs(self) -> dict[str, Any]:
        """The env options the base law needs: ``observe_error_integral=True`` when ``integral_gain > 0``."""
        return {"observe_error_integral": True} if self.integral_gain > 0.0 else {}

    def env_kwargs(self, env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
        """``env_kwargs`` with :meth:`required_env_kwargs` added; ValueError if the caller set one of them otherwise."""
        out = dict(env_kwargs or {})
        for key, value in self.required_env_kwargs().items():
            if out.get(key, value) != value:
                raise ValueError(
                    f"the residual settings have integral_gain {self.integral_gain} > 0, which needs {key}={value}; "
                    f"drop --env-kwargs {key}:{out[key]} or set integral_gain: 0."
                )
            out[key] = value
        return out

    def base_law(self, law: Any) -> Any:
        """The classical law the residual is added to: ``law`` (the tuned baseline), with this config's integral gain on PD."""
        return law.with_integral_gain(self.integral_gain) if self.integral_gain > 0.0 else law

    def build_base(self, env: Any, gains: dict[str, Any]) -> Any:
        """The law under the residual for ``env``: the family's controller of the tuned ``gains`` (a record's), through :meth:`base_law`."""
        return self.base_law(self.controller(env, gains))

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> ResidualConfig:
        """From a YAML/config mapping (``None``: the defaults); anything else, or an unknown key, is a ValueError naming the valid ones."""
        names = tuple(f.name for f in fields(cls))
        if d is not None and not isinstance(d, dict):
            raise ValueError(f"residual settings must be a mapping of {', '.join(names)}, got {str(d)[:60]!r}.")
        d = dict(d or {})
        unknown = set(d) - set(names)
        if unknown:
            raise ValueError(f"unknown residual settings {sorted(unknown)}; the settings are {', '.join(names)}.")
        return cls(**d)

    def as_dict(self) -> dict[str, Any]:
        """JSON/YAML-friendly form; the null-space keys only when the channel is on (the folders trained before it read the same)."""
        out = asdict(self)
        if not self.null_space:
            del out["null_space"], out["null_space_scale"]
        return out


def wheel_null_space(wheels: Any) -> NDArray[np.float64]:
    """``B`` (N, d): an orthonormal basis of the motor-torque fractions with no body torque on the nominal ``wheels``.

    The columns span the null space of ``A = [u_max,1 g_1 ... u_max,N g_N]`` (3, N) [N m per unit action]
    (``agents.control.allocation.null_space``), made unique (the same on every LAPACK, so a model trained on
    one machine acts the same on another): Gram-Schmidt on the columns of the projector ``B B^T``, in wheel
    order. The 4-wheel pyramid gives ``n = (1, -1, 1, -1) / 2``. ValueError if the wheels have no null space.
    """
    u_max = wheels.max_torque if wheels.max_torque is not None else np.ones(wheels.n)
    basis = null_space(wheels.axes.T * u_max)  # (N, N - 3): the wheel envs' axes span the body
    d, projector = basis.shape[1], basis @ basis.T
    if d == 0:
        raise ValueError(f"residual null_space: the {wheels.n} wheels span no null space (N = rank {wheels.n}); set null_space: false.")
    columns: list[NDArray[np.float64]] = []
    for j in range(wheels.n):
        v = projector[:, j] - sum((c @ projector[:, j]) * c for c in columns)
        if np.linalg.norm(v) > 1e-9:
            columns.append(v / np.linalg.norm(v))
        if len(columns) == d:
            break
    return np.stack(columns, axis=1)


def null_space_basis(base: Any, cfg: ResidualConfig) -> NDArray[np.float64] | None:
    """:func:`wheel_null_space` of the base law's wheels with the channel on, None with it off; ValueError without wheels."""
    if not cfg.null_space:
        return None
    wheels = getattr(base, "wheels", None)
    if wheels is None:
        raise ValueError("residual null_space redistributes reaction-wheel momentum: it needs a wheel env (actuator='wheels').")
    return wheel_null_space(wheels)


def agent_action_dim(env: Any, cfg: ResidualConfig | None) -> int:
    """The learned policy's action entries on ``env`` (single, vector or wrapped): the env's, plus the null-space ones if on."""
    n = int(np.prod(env.single_action_space.shape if hasattr(env, "single_action_space") else env.action_space.shape))
    if cfg is None or not cfg.null_space:
        return n
    if getattr(env.unwrapped, "actuator", "torque") != "wheels":
        raise ValueError("residual null_space redistributes reaction-wheel momentum: it needs a wheel env (actuator='wheels').")
    return n + wheel_null_space(WheelArray.from_env(env)).shape[1]


def residual_action_dim(base: Any, cfg: ResidualConfig) -> int:
    """The learned policy's action entries: 3 (torque), N (wheels), N + d with the null-space channel (module docstring)."""
    wheels = getattr(base, "wheels", None)
    basis = null_space_basis(base, cfg)
    return (3 if wheels is None else wheels.n) + (0 if basis is None else basis.shape[1])


def gain_schedule(obs: NDArray[Any], base: MRPFeedback, cfg: ResidualConfig) -> NDArray[np.float64]:
    """``g`` in [0, 1] per observation row, (N,), from the guidance message in the raw observations."""
    return _schedule(base.observation_scaling.decode(np.atleast_2d(obs)), cfg)


def _schedule(guid: AttGuidMsg, cfg: ResidualConfig) -> NDArray[np.float64]:
    """``g`` of each spacecraft of a batch guidance message, (N,)."""
    if cfg.gate_angle_deg is None:
        return np.ones(guid.sigma_BR.shape[0])
    phi = 4.0 * np.arctan(np.linalg.norm(guid.sigma_BR, axis=-1))
    e2 = (phi / math.radians(cfg.gate_angle_deg)) ** 2 + (np.linalg.norm(guid.omega_BR_B, axis=-1) / cfg.gate_rate) ** 2
    return cfg.gate_floor + (1.0 - cfg.gate_floor) * np.minimum(1.0, e2)


def residual_step(
    obs: NDArray[Any],
    residual: NDArray[Any],
    base: Any,
    cfg: ResidualConfig,
    state: Any = None,
    episode_start: Any = None,
    null_basis: NDArray[Any] | None = None,
) -> tuple[NDArray[np.float32], Any]:
    """The action the env receives, ``clip(a_base + scale g a_res [+ null_space_scale B a_null], -1, 1)``, and the base law's new state.

    ``obs``: raw observations (N, obs_dim); the action is (N, 3) or (N, n_wheels). ``residual``: (N,
    :func:`residual_action_dim`) entries. ``base`` is the classical law itself (``cfg.base_law`` of the tuned
    baseline): an ``MRPFeedback`` (stateless: its integral is in the observation) or an ``MRPSteering``,
    whose rate-servo integral is ``state`` (SB3's recurrent convention; rows where ``episode_start`` is True
    restart it). ``null_basis``: :func:`wheel_null_space` of the base's wheels, computed here when None.
    """
    obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
    wheels = getattr(base, "wheels", None)
    n_actions = 3 if wheels is None else wheels.n
    basis = null_space_basis(base, cfg) if null_basis is None else null_basis
    n_res = n_actions + (0 if basis is None else basis.shape[1])
    res = np.asarray(residual, dtype=np.float64)
    if res.size != obs.shape[0] * n_res:
        what = "one per body axis" if wheels is None else "one per wheel" + (" plus the null-space entries" if cfg.null_space else "")
        raise ValueError(f"residual must hold {n_res} entries per observation row ({what}), got shape {res.shape} for {obs.shape[0]} rows.")
    res = np.clip(res.reshape(obs.shape[0], n_res), -1.0, 1.0)
    guid = base.observation_scaling.decode(obs)  # once, for the base action and the schedule
    if isinstance(base, MRPFeedback):
        speeds = None if wheels is None else wheels.speeds_from_observation(obs)
        a_base = base.action(guid, base.integral_from_observation(obs), speeds)
    else:
        a_base, state = base.predict(obs, state=state, episode_start=episode_start)
    g = _schedule(guid, cfg)
    gated = res[:, :n_actions]
    if isinstance(base, WheelFaultDetection):  # an isolated wheel gets no command (rwAvailability), residual included
        gated = np.where(state.isolated, 0.0, gated)
    action = a_base + cfg.scale * g[:, None] * gated
    if basis is not None:
        action = action + cfg.null_space_scale * res[:, n_actions:] @ basis.T
    out = np.clip(action, -1.0, 1.0).astype(np.float32)
    if isinstance(base, WheelFaultDetection):
        state = _commanded(base, state, out)
    return out, state


def _commanded(fdi: WheelFaultDetection, state: FaultDetectionState, action: NDArray[np.float32]) -> FaultDetectionState:
    """The detector's state with the command it last returned replaced by what the env applies: base plus residual.

    The innovation compares each wheel's speed change with the torque it was commanded; the detector records its own
    law's command, so under a residual it must record the sum, or a healthy wheel with a residual would be flagged.
    """
    assert fdi.wheels.max_torque is not None
    commands = state.commands.copy()
    commands[:, 0] = np.clip(action.astype(np.float64), -1.0, 1.0) * fdi.wheels.max_torque
    return replace(state, commands=commands)


def residual_action(obs: NDArray[Any], residual: NDArray[Any], base: Any, cfg: ResidualConfig) -> NDArray[np.float32]:
    """:func:`residual_step`'s action for a stateless base (PD), or the first step of a stateful one."""
    return residual_step(obs, residual, base, cfg)[0]


class ResidualVectorWrapper(gym.vector.VectorWrapper):
    """Training wrapper of both backends: the agent's actions are residuals, the env receives :func:`residual_step`'s action.

    Put it directly on the native vector env (below SB3's adapter or RLlib's runner and any
    normalisation): the classical law needs raw observations. A stateful base (steering's
    rate-servo integral) is carried from step to step and restarted in each sub-env's first step
    of an episode, in either autoreset mode (``SAME_STEP``: the step after a done one;
    ``NEXT_STEP``: the step after the reset step, whose action the env ignores).

    Args:
        env: the native vector env of an AttitudeGym id (``gym.make_vec(..., vectorization_mode="vector_entry_point")``).
        base: the tuned classical baseline (``MRPFeedback`` or ``MRPSteering`` with the run's gains);
            the residual is added to ``cfg.base_law(base)``.
        cfg: the residual settings.
    """

    def __init__(self, env: gym.vector.VectorEnv, base: Any, cfg: ResidualConfig) -> None:
        super().__init__(env)
        self.base, self.cfg = cfg.base_law(base), cfg
        self.null_basis = null_space_basis(self.base, cfg)
        if self.null_basis is not None:  # the agent's actions: the N gated entries, then the d null-space ones
            dim = self.base.wheels.n + self.null_basis.shape[1]
            self.single_action_space = gym.spaces.Box(-1.0, 1.0, (dim,), dtype=np.float32)
            self.action_space = gym.vector.utils.batch_space(self.single_action_space, env.num_envs)
        self._next_step = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP) is AutoresetMode.NEXT_STEP
        self._obs: NDArray[Any] | None = None
        self._state: Any = None
        self._starts = np.ones(env.num_envs, dtype=bool)
        self._done = np.zeros(env.num_envs, dtype=bool)

    def reset(self, *, seed: Any = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset and remember the observations the next residuals act on."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = np.asarray(obs)
        self._state, self._starts, self._done = None, np.ones(self.num_envs, dtype=bool), np.zeros(self.num_envs, dtype=bool)
        return obs, info

    def step(self, actions: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        """Step with the classical action of the current observations plus the residuals ``actions``."""
        if self._obs is None:
            raise RuntimeError("reset() must be called before step().")
        action, self._state = residual_step(self._obs, actions, self.base, self.cfg, self._state, self._starts, self.null_basis)
        obs, reward, terminated, truncated, info = self.env.step(action)
        done = np.logical_or(terminated, truncated)
        # same-step autoreset: obs already starts the next episode; next-step: the step after the reset step does
        self._obs, self._starts, self._done = np.asarray(obs), (self._done if self._next_step else done), done
        return obs, reward, terminated, truncated, info


class ResidualPolicy:
    """Evaluation policy: the classical law plus the learned residual, with SB3's ``predict`` signature.

    The state it returns is ``(the residual's state, the base law's state)``; pass it back, with
    ``episode_start``, as SB3's ``evaluate_policy`` and ``agents.evaluation`` do.

    Args:
        base: the tuned baseline the residual was trained on (``cfg.base_law`` adds PD's integral gain).
        residual: the learned policy (e.g. ``agents.evaluation.NormalizedPolicy``), acting on raw observations.
        cfg: the residual settings it was trained with.
    """

    def __init__(self, base: Any, residual: Any, cfg: ResidualConfig) -> None:
        self.base, self.residual, self.cfg = cfg.base_law(base), residual, cfg
        self.null_basis = null_space_basis(self.base, cfg)

    def predict(
        self, observation: NDArray[Any], state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[NDArray[np.float32], Any]:
        """Actions in [-1, 1] for observations (obs_dim,) or (N, obs_dim), and the new state."""
        obs = np.asarray(observation)
        res_state, base_state = state if state is not None else (None, None)
        res, res_state = self.residual.predict(obs, state=res_state, episode_start=episode_start, deterministic=deterministic)
        action, base_state = residual_step(obs, res, self.base, self.cfg, base_state, episode_start, self.null_basis)
        return (action[0] if obs.ndim == 1 else action), (res_state, base_state)
