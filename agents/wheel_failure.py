"""Wheel failures that need a flown episode: the *loaded* level's failure, and the momentum-feasibility bound.

**The loaded failure** (``envs.uncertainty_levels``' wheel-failure level ``loaded``, the GNC worst case: the
most-loaded wheel fails at its peak speed). :func:`loaded_failures` gives, per seed, the wheel and the time of the
largest normalised wheel speed ``|Omega_i(t)| / Omega_max,i`` of that seed's nominal episode (the same env without
any failure) under the reference law, MRP PD at the rule point of its family (``agents.control.families.PD.rule``:
20 s settling time, damping ratio 0.9, the gains from the nominal spacecraft; on Basilisk's minimum-norm wheel map,
the flight default); the first step of the peak where it is held (a wheel at its limit). The failure time is the end
of that step, so from the next control period on (``envs.uncertainty``: the first that starts at or after it) that
wheel is dead with the peak speed stranded in it. The benchmark passes the
pair as the reset options ``failed_wheel`` and ``failure_time`` (``envs.actuators.wheels``). Decisions:

* Scheduled, not triggered. An in-kernel trigger (the first wheel to reach a fraction of its limit fails then) would
  be causal too, but it fails each controller at another time and wheel, or never (a law that keeps its wheels
  below the threshold would never meet the failure), so the controllers would not be compared on the same fault.
  The schedule is a function of the seed alone: every controller flies the same failure on a seed (paired), it is
  reproducible, and nothing of the flown episode is looked ahead at (it is fixed at reset).
* The reference law's peak is the loaded instant of the seed's slew: the initial body momentum the wheels must take
  up is the same for every controller. How much a flown controller has stranded in the dead wheel is measured, per
  seed, by ``stranded_speed_fraction`` (``agents.evaluation``), so the level's severity is an observed quantity.
  Measured (200 seeds from 60,000,000, the laws at their rule points): PD strands 0.97 / 0.98 of the limit
  (OrbitAxisSpinWheels / OpNavPointWheels), PD + FDI 0.93 / 0.95, steering, which flies another path (the same
  wheel on half of the seeds, 10-11 s apart), 0.74 / 0.77. A law's own worst case is ``loaded_failures`` of its own
  nominal rollout (not paired): for steering it is harsher, 28 % success against 44 % on the reference schedule on
  OrbitAxisSpinWheels (64 % against 66 % on OpNavPointWheels); for PD + FDI 20 % against 26 % (54 % against 53 %).

**The momentum-feasibility bound** (:func:`momentum_feasible`; the end state's ``x*``: :func:`required_speed_fraction`).
With no external torque the total angular momentum ``H = [I] omega_BN_B + sum_i Js_i Omega_i g_i`` is constant in N,
and a dead wheel's absolute spin momentum ``a_f = Js_f (Omega_f + g_f . omega_BN_B)`` is constant after its failure
(no motor torque, no friction: ``envs.uncertainty``). At the final reference state (the body on the reference
attitude ``R`` with the reference rate ``omega_RN``, both at the episode's end) the healthy wheels must hold, in R
components,

    h = [RN] H_N - [I] omega_RN - Js_f Omega_f* g_f,   Omega_f* = a_f / Js_f - g_f . omega_RN

and the least largest normalised speed that does so is the L-infinity distribution of ``h`` on the healthy wheels
(``agents.control.allocation.momentum_distribution``; for three wheels of the pyramid the unique solution):

    x* = min over allowed final attitudes of max over healthy i of |Omega_i| / Omega_max,i.

The allowed final attitudes: the reference alone, or, where the task leaves a rotation free (``core.free_axis_B``:
the OpNav tasks' camera boresight), every rotation about that axis (``FREE_AXIS_ANGLES`` angles over a turn): ``x*``
(:func:`required_speed_fraction`) describes the end state. Success (``agents.evaluation``) asks only for the attitude
within the tolerance over the last 30 s, and a body can be within it at the end while drifting off (a healthy
wheel saturated late), so the bound itself (:func:`momentum_feasible`) is taken over the hold: each healthy wheel's
mean normalised speed over the hold is at most ``1 + epsilon`` (``epsilon``: the speed limiter's one-step overshoot),
and the mean wheel momentum is the mean reference momentum (:func:`held_speed_fraction`: ``R(t)`` the flown
reference, whose rotation about a free axis is the body's own, with its own rate, the finite difference of its
attitude) up to what the tolerance allows
(:func:`tolerance_credit`: the attitude within it at every instant, the mean rate error within ``2 theta / L``):

    feasible  <=>  x_hold - credit <= 1 + epsilon.

A failure inside the hold is judged on the steps after it (its credit grows as ``1 / L``). Measured on the way: an
end-state test (``x*`` less a credit for a constant rate error) let PD and an agent succeed on 3 of 17,600 episodes it
called infeasible, each within 1 deg at the end but drifting. Assumptions: ``H_N`` and ``a_f`` are taken from the episode's
last state (so an external torque over the episode is accounted for up to then); torque limits, time and the path are ignored
(the bound is necessary, not sufficient: an infeasible episode cannot succeed; a feasible one may still fail); the
true inertia, axes and wheel inertias are used (a failure row has no other uncertainty); small-angle kinematics over
the hold (the error's rotation vector moves at the rate error); an episode that ended early (out of the RK4's range)
is judged on the path the rollout recorded, as its success is; ``x*`` (the end state, not the bound) takes the
guidance's reference rate, which on the OpNav tasks neglects the planet direction's own (the orbit rate, ~1e-3 rad/s).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from attitude_gym.guidance.kinematics import mrp_to_dcm

__all__ = [
    "FREE_AXIS_ANGLES",
    "FinalState",
    "held_speed_fraction",
    "loaded_failures",
    "momentum_feasible",
    "nominal_kwargs",
    "reference_law",
    "required_speed_fraction",
    "tolerance_credit",
]

Array = NDArray[np.float64]

#: angles over a turn about a free axis at which the final attitude is tried (0.5 deg apart)
FREE_AXIS_ANGLES = 720
#: the env options that make the failures: dropped for the loaded level's nominal episode
FAILURE_OPTIONS = ("wheel_failure_probability", "wheel_failure_window")


def reference_law(env: Any) -> Any:
    """The loaded level's reference law on ``env``: MRP PD at its family's rule point (module docstring)."""
    from attitude_gym.agents.control.families import PD

    return PD.controller(env, PD.rule)


def nominal_kwargs(env_kwargs: Mapping[str, Any] | None) -> dict[str, Any]:
    """``env_kwargs`` without the failure options: the env of the loaded level's nominal episode."""
    return {k: v for k, v in (env_kwargs or {}).items() if k not in FAILURE_OPTIONS}


def loaded_failures(nominal: Any) -> dict[str, NDArray[Any]]:
    """The loaded level's failure per seed: ``{"failed_wheel": (S,) int, "failure_time": (S,) [s]}``.

    ``nominal``: the ``agents.evaluation.Rollout`` of :func:`reference_law` on :func:`nominal_kwargs`; the result is the
    reset options of the failure rollouts on the same seeds.
    """
    if nominal.wheel_speeds is None or nominal.wheel_max_speed is None:
        raise ValueError("loaded_failures needs the rollout of a wheel env (its wheel speeds).")
    x = np.abs(nominal.wheel_speeds) / nominal.wheel_max_speed  # (T, S, N)
    T, S, N = x.shape
    flat = np.argmax(np.swapaxes(x, 0, 1).reshape(S, T * N), axis=1)  # the first (step, wheel) of the peak
    step, wheel = np.divmod(flat, N)
    return {"failed_wheel": wheel.astype(np.int64), "failure_time": nominal.time[step].astype(np.float64)}


class FinalState:
    """The TRUE state of every spacecraft at its episode's end, what the bound needs (arrays over spacecraft, N first).

    ``sigma_BN`` (N, 3), ``omega_BN_B`` (N, 3) [rad/s], ``wheel_speeds`` (N, n) [rad/s], ``wheel_axes`` (N, n, 3),
    ``inertia`` (N, 3, 3) [kg m^2], ``sigma_BR`` (N, 3) (true), ``omega_RN_B`` (N, 3) [rad/s], ``failed_wheel`` (N,)
    (-1: none), ``failure_time`` (N,) [s]; per wheel ``wheel_inertia`` (n,) [kg m^2], ``wheel_max_speed`` (n,) [rad/s] and
    ``wheel_max_torque`` (n,) [N m]; the RK4 step ``dt`` and the ``control_period`` [s]; ``free_axis_B`` (3,) or None;
    the episode's path (``set_path``), which :func:`momentum_feasible` averages over the success hold.
    """

    def __init__(self, core: Any) -> None:
        n, nw = core.num_envs, core.n_wheels
        self.wheel_inertia: Array = np.asarray(core.wheels.inertia, dtype=np.float64)
        self.wheel_max_speed: Array = np.asarray(core.wheels.max_speed, dtype=np.float64)
        self.wheel_max_torque: Array = np.asarray(core.wheels.max_torque, dtype=np.float64)
        self.dt, self.control_period = float(core.dt), float(core.control_period)
        self.free_axis_B: Array | None = core.free_axis_B
        #: the episode's path, TRUE (T, N, 3) each, and the time at the end of each step (T,) [s] (:meth:`set_path`)
        self.path_time, self.path_sigma_BN, self.path_sigma_BR, self.path_omega_RN_B = np.zeros(0), *(np.zeros((0, n, 3)),) * 3
        self.sigma_BN, self.omega_BN_B, self.sigma_BR, self.omega_RN_B = (np.zeros((n, 3)) for _ in range(4))
        self.wheel_speeds, self.wheel_axes, self.inertia = np.zeros((n, nw)), np.zeros((n, nw, 3)), np.zeros((n, 3, 3))
        self.failed_wheel, self.failure_time = np.zeros(n), np.zeros(n)

    def record(self, core: Any, info: Mapping[str, Any], rows: NDArray[np.bool_]) -> None:
        """Keep the state of spacecraft ``rows`` (N,) bool now (their episode has just ended; the vector env resets them next)."""
        u = core.episode_uncertainty
        now = {
            "sigma_BN": core.sigma_BN,
            "omega_BN_B": core.omega_BN_B,
            "wheel_speeds": core.wheel_speeds,
            "wheel_axes": core.wheel_axes,
            "inertia": core.inertia,
            "sigma_BR": info.get("true_sigma_BR", info["sigma_BR"]),
            "omega_RN_B": info["omega_RN_B"],
            "failed_wheel": u["failed_wheel"],
            "failure_time": u["failure_time"],
        }
        for name, value in now.items():
            getattr(self, name)[rows] = np.asarray(value)[rows]

    def set_path(self, time: Array, sigma_BN: Array, sigma_BR: Array, omega_RN_B: Array) -> None:
        """The recorded path: step end times (T,) [s]; true ``sigma_BN``, ``sigma_BR`` and ``omega_RN_B`` [rad/s], (T, N, 3)."""
        self.path_time, self.path_sigma_BN, self.path_sigma_BR, self.path_omega_RN_B = time, sigma_BN, sigma_BR, omega_RN_B


def _rotations(axis: Array, n: int) -> Array:
    """``n`` rotation matrices about the unit ``axis`` (3,), angles ``2 pi k / n``, (n, 3, 3) (Rodrigues)."""
    psi = 2.0 * np.pi * np.arange(n) / n
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    out: Array = np.eye(3) + np.sin(psi)[:, None, None] * K + (1.0 - np.cos(psi))[:, None, None] * (K @ K)
    return out


def _reference_momentum(s: FinalState) -> tuple[Array, Array]:
    """``H_R = [RN] H_N`` [N m s] and ``omega_RN`` in R components [rad/s] at the episode's end, (N, 3) each."""
    BN, BR = mrp_to_dcm(s.sigma_BN), mrp_to_dcm(s.sigma_BR)
    RN = np.swapaxes(BR, -1, -2) @ BN
    H_B = np.einsum("nij,nj->ni", s.inertia, s.omega_BN_B) + np.einsum("nw,nwi->ni", s.wheel_inertia * s.wheel_speeds, s.wheel_axes)
    H_R = np.einsum("nij,nkj,nk->ni", RN, BN, H_B)  # [RN][BN]^T H_B
    omega_R = np.einsum("nji,nj->ni", BR, s.omega_RN_B)  # [RB] omega_RN_B
    return H_R, omega_R


def required_speed_fraction(state: FinalState) -> Array:
    """``x*`` per spacecraft (N,): the least largest ``|Omega_i| / Omega_max,i`` of the healthy wheels at the reference.

    They must hold the momentum of the final reference state exactly (module docstring). Without a failure, every
    wheel is healthy.
    """
    from attitude_gym.agents.control.allocation import momentum_distribution

    s, (H_R, omega_R) = state, _reference_momentum(state)
    js, w_max = s.wheel_inertia, s.wheel_max_speed
    rotations = np.eye(3)[None] if s.free_axis_B is None else _rotations(np.asarray(s.free_axis_B, dtype=np.float64), FREE_AXIS_ANGLES)
    out = np.empty(len(s.failed_wheel))
    for n, f in enumerate(s.failed_wheel.astype(np.int64)):
        g = s.wheel_axes[n]
        h = rotations @ H_R[n] - s.inertia[n] @ omega_R[n]  # (angles, 3)
        healthy = np.arange(len(js)) != f
        if f >= 0:
            a_f = js[f] * (s.wheel_speeds[n, f] + g[f] @ s.omega_BN_B[n])  # the dead wheel's absolute spin momentum
            h = h - (a_f - js[f] * (g[f] @ omega_R[n])) * g[f]  # Js_f Omega_f* g_f
        speeds = momentum_distribution(g[healthy], js[healthy], h, w_max[healthy])
        out[n] = float((np.abs(speeds) / w_max[healthy]).max(axis=-1).min())
    return out


def _hold_window(s: FinalState, n: int, hold_s: float) -> tuple[NDArray[np.intp], bool]:
    """The steps of the success hold (the last ``hold_s``) in which spacecraft ``n``'s dead wheel is dead, and whether one is.

    A failure that took effect only inside the hold leaves the steps after it; one that never took effect, every step
    of the hold with every wheel healthy.
    """
    T = len(s.path_time)
    steps = np.arange(max(0, T - max(1, round(hold_s / s.control_period))), T)
    f, t_f = int(s.failed_wheel[n]), float(s.failure_time[n])
    starts = s.path_time - s.control_period  # the start of each recorded step
    dead = f >= 0 and T > 0 and t_f <= starts[-1] + 1e-9
    return (steps[starts[steps] >= t_f - 1e-9] if dead else steps), dead


def _flown_reference(s: FinalState, n: int, steps: NDArray[np.intp]) -> tuple[Array, Array]:
    """``[R(t)N]`` (k, 3, 3) and the reference's own rate in R components [rad/s] (k, 3) at ``steps`` of spacecraft ``n``.

    ``R(t)``: the body turned by the true ``sigma_BR``. Its rate is the finite difference of consecutive ``[RN]``
    (``[R_k N] = (I - [omega x] dt) [R_(k-1) N]``, to first order in the turn of one step), not the guidance's
    ``omega_RN_B``: opNavPoint reports zero while its reference follows the planet.
    """
    prev = np.maximum(steps - 1, 0)
    BN, BR = mrp_to_dcm(s.path_sigma_BN[:, n]), mrp_to_dcm(s.path_sigma_BR[:, n])
    RN = np.swapaxes(BR, -1, -2) @ BN  # (T, 3, 3)
    C = RN[steps] @ np.swapaxes(RN[prev], -1, -2)
    S = 0.5 * (np.swapaxes(C, -1, -2) - C)
    omega = np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=-1) / s.control_period
    omega[steps == 0] = 0.0  # no step before the first: its rate is not known (the hold never starts there in an episode)
    return RN[steps], omega


def tolerance_credit(state: FinalState, tolerance_deg: float, hold_s: float) -> Array:
    """How much lower than the held momentum's ``x*`` a path that passes the success test can be, (N,) (module docstring).

    Over the hold (``_hold_window``, ``L`` seconds) the attitude stays within ``theta = tolerance_deg`` of the
    reference, so each instant's ``[BN] H_N`` is within ``|H| theta`` of ``[RN] H_N`` and the reference rate's
    components within ``|omega_RN| theta``; the rate error's mean over the hold is at most ``2 theta / L`` (the
    error's rotation vector, whose rate it is to first order, moves by at most ``2 theta``). The least largest
    normalised speed is a norm of the momentum (the minimal L-infinity norm of ``A x = h``), so the held mean moves by
    at most ``kappa_A |H| theta + kappa_M (|omega_RN| theta + 2 theta / L)``, with ``kappa_A`` the largest row norm of
    ``pinv(A)`` (the minimum-norm solution is one solution) and ``kappa_M`` that of ``pinv(A) [M_f]``,
    ``[M_f] = [I] - Js_f g_f g_f^T`` (the dead wheel's relative speed follows the rate).
    """
    s, (H_R, omega_R) = state, _reference_momentum(state)
    js, w_max = s.wheel_inertia, s.wheel_max_speed
    theta = np.radians(tolerance_deg)
    out = np.empty(len(s.failed_wheel))
    for n in range(len(out)):
        steps, dead = _hold_window(s, n, hold_s)
        f = int(s.failed_wheel[n]) if dead else -1
        g = s.wheel_axes[n]
        healthy = np.arange(len(js)) != f
        P = np.linalg.pinv((g[healthy] * (js[healthy] * w_max[healthy])[:, None]).T)  # normalised speeds of a momentum
        M = s.inertia[n] - (js[f] * np.outer(g[f], g[f]) if f >= 0 else 0.0)
        kappa_A, kappa_M = np.linalg.norm(P, axis=1).max(), np.linalg.norm(P @ M, axis=1).max()
        rate = float(np.linalg.norm(_flown_reference(s, n, steps)[1], axis=-1).max()) if steps.size else float(np.linalg.norm(omega_R[n]))
        length = max(steps.size, 1) * s.control_period
        out[n] = kappa_A * np.linalg.norm(H_R[n]) * theta + kappa_M * (rate * theta + 2.0 * theta / length)
    return out


def held_speed_fraction(state: FinalState, hold_s: float) -> Array:
    """The bound's ``x_hold`` (N,): the least largest ``|Omega_i| / Omega_max,i`` of the healthy wheels for the held mean.

    The reference momentum ``[R(t)N] H_N - [I] omega_RN(t) - Js_f Omega_f*(t) g_f`` averaged over the steps of the
    success hold (``_hold_window``), ``R(t)`` the flown reference (its rotation about a free axis the body's own),
    ``H_N`` and ``a_f`` conserved.
    """
    from attitude_gym.agents.control.allocation import momentum_distribution

    s, js, w_max = state, state.wheel_inertia, state.wheel_max_speed
    BN_end = mrp_to_dcm(s.sigma_BN)
    H_B = np.einsum("nij,nj->ni", s.inertia, s.omega_BN_B) + np.einsum("nw,nwi->ni", js * s.wheel_speeds, s.wheel_axes)
    H_N = np.einsum("nji,nj->ni", BN_end, H_B)
    out = np.empty(len(s.failed_wheel))
    for n in range(len(out)):
        steps, dead = _hold_window(s, n, hold_s)
        f = int(s.failed_wheel[n]) if dead else -1
        g = s.wheel_axes[n]
        RN, omega_R = _flown_reference(s, n, steps)
        h = RN @ H_N[n] - omega_R @ s.inertia[n].T  # (steps, 3)
        if f >= 0:
            a_f = js[f] * (s.wheel_speeds[n, f] + g[f] @ s.omega_BN_B[n])  # the dead wheel's absolute spin momentum
            h = h - np.outer(a_f - js[f] * (omega_R @ g[f]), g[f])
        healthy = np.arange(len(js)) != f
        speeds = momentum_distribution(g[healthy], js[healthy], h.mean(axis=0), w_max[healthy])
        out[n] = float(np.max(np.abs(speeds) / w_max[healthy]))
    return out


def momentum_feasible(state: FinalState, tolerance_deg: float, hold_s: float) -> NDArray[np.bool_]:
    """The bound (module docstring), (N,): whether a path that passes the success test can hold the momentum.

    Feasible where ``held_speed_fraction - tolerance_credit <= 1 + epsilon``, ``epsilon`` the speed limiter's overshoot
    (a wheel can end one RK4 step's speed change past its limit, ``u_max dt / (Js Omega_max)``, the largest over the
    wheels): every healthy wheel's mean normalised speed over the hold is at most its largest, ``1 + epsilon``.
    """
    x = held_speed_fraction(state, hold_s) - tolerance_credit(state, tolerance_deg, hold_s)
    epsilon = float((state.wheel_max_torque * state.dt / (state.wheel_inertia * state.wheel_max_speed)).max())
    out: NDArray[np.bool_] = x <= 1.0 + epsilon
    return out
