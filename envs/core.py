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

Speed: one env step is one call of a compiled kernel (``envs.step``, ``guidance._jit``) that runs,
for every spacecraft, the per-spacecraft kernels of the dynamics, the orbit, the
task's guidance chain, the observation and the reward -- the same kernels that the
public ``guidance`` functions and ``envs.dynamics.propagate`` run, so no formula is
written twice. To keep the per-call overhead to a few arguments, all spacecraft live
in three float64 arrays with named columns or rows (``envs.step``): the state ``x`` (N, .)
that carries over between steps (``sigma_BN`` and the other attributes are views of
it), the parameters ``p`` (N, .) set at reset, and the outputs ``y`` (., N) of the
last step, one row per quantity so that a batch's info entries are contiguous; the
constants of the configuration are one vector. A step runs in blocks of ``BLOCK``
spacecraft, phase by phase (dynamics with the RK4 in SIMD lanes, guidance,
observation and reward). From ``PARALLEL_MIN_ENVS`` spacecraft on, the blocks run on
all cores (``numba.prange``); a spacecraft computes the same bits either way.

Reaction wheels (``actuator="wheels"``): the action is one motor torque per wheel, the observation ends with
the wheel speeds over their limits, and the reward's ``|u|^2 / 3`` and ``sum |u_i - u_prev_i| / 3`` are taken
over the wheels' actions (divided by the number of wheels). The reward has no momentum-margin term: with no
momentum-dumping actuator the total angular momentum is conserved, so what the wheels store at rest is set by
the initial body momentum, not by the policy; a saturated wheel already costs through the attitude and rate
terms (it can no longer torque the body), and PD on the wheel ids reaches the speed limit in most episodes yet
settles (README, "Reaction wheels").

Reward (per step, dense, bounded in ``[-(w_att + w_rate + w_ctrl + 2 w_du), 0]``)::

    r = -(w_att * (Phi / pi)^p + w_rate * min(|omega_BR_B| / rate_scale, 1) + w_ctrl * |u|^2 / 3
          + w_du * sum_i |u_i - u_prev_i| / 3)

with ``Phi`` the principal angle of ``sigma_BR`` [rad] (taken as ``pi`` when the
task has no valid reference, so that losing the target is never rewarded) and
``u`` the clipped action in [-1, 1]^3. The exponent ``p`` (default 0.5) makes the
attitude term steep near zero error: with ``p = 1`` a 1 deg residual costs only
0.006 per step and a learner has little reason to remove it; with ``p = 0.5`` it
costs 0.075, and 0.1 deg still costs 0.024. The last term (``action_rate_weight`` ``w_du``,
default 0) prices torque changes: ``u_prev`` is the previous step's action (zero at reset), so a
policy that chatters between the limits pays up to ``2 w_du`` per step. A policy can only
avoid it knowingly if it sees ``u_prev``: ``observe_action=True`` appends it to the observation
(3 entries in [-1, 1], after the task's entries).

Accurate range and termination: the RK4 is accurate while every step turns the body by at most
``|omega_BN_B| dt <= 0.5`` rad (``envs.dynamics.MAX_RATE_DT``, with measured errors). The env never leaves
it silently. A step in which any RK4 step's rate ends beyond it (a body spun up by saturated torque, a
tumble of a small inertia, or NaN) is not applied: the spacecraft keeps the attitude and rate it started
the step from (the orbit and the time advance), the episode ends (``terminated=True``, ``out_of_range``)
and the step's reward is ``terminal_reward = reward_range[0] * TERMINATION_HORIZON`` (10,000 steps of the
worst reward; -11,100 with the default weights). Since no step rewards better than 0, that is no better
than the worst return of the up to 10,000 steps that ending the episode skips, so ending early never pays
in an episode of up to 10,000 steps (the registered ones have 300 and 600) or, without a time limit, in a
return discounted with gamma <= 0.9999. Stepping on after the end stays finite (it terminates again
while the torque holds). Initial states stay inside with room to spare: ``reset`` refuses a rate beyond
``0.5 / dt`` (``ValueError``), and ``max_initial_rate`` and the tasks' commanded rates may reach half of it,
so that a body that tracks them has room for transients. Which configurations terminate: the rate can
grow by ``max_torque / I_min`` [rad/s^2] per second of saturated torque, so with the default ``dt`` of
0.1 s (bound 5 rad/s) the default body (I_min = 7 kg m^2) at 0.05 N m needs about 700 s of full torque
(741 steps), a CubeSat of 0.008 kg m^2 at the same torque less than one; give such a body a torque limit
of its size, or a smaller ``dt``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.envs import noise
from attitude_gym.envs import step as _layout  # the constant vector's C_* indices and its packing check
from attitude_gym.envs import stiffness as _stiffness
from attitude_gym.envs import uncertainty as _uncertainty
from attitude_gym.envs import wheels as _wheels
from attitude_gym.envs.dynamics import (
    MAX_RATE_DT,
    MOMENT_ROUNDOFF,
    _whole_steps,
    check_inertia,
    gyroscopic_coefficient_rows,
    wheel_mass_property_rows,
)
from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.envs.orbit import OrbitSampler
from attitude_gym.envs.step import (
    ACTION,
    ATT_ERR_DEG,
    GUID,
    N_NORMALS,
    N_UNIFORMS,
    NY_OMEGA,
    NY_SIGMA,
    NY_SIZE,
    NY_TRUE_OMEGA_BR,
    NY_TRUE_SIGMA_BR,
    OMEGA,
    OUT_OF_RANGE,
    OUT_TASK,
    P_INERTIA,
    P_MAX_TORQUE,
    P_WHEEL,
    P_WHEEL_MINV,
    P_WHEEL_STRIDE,
    PARALLEL_MIN_ENVS,
    PR_BIAS,
    PR_DIST,
    PR_FAIL_TIME,
    PR_FAIL_WHEEL,
    PR_MISALIGN,
    PR_SIZE,
    PW_AVAILABLE,
    R_ATT,
    R_CTRL,
    R_DU,
    R_RATE,
    RATE_ERR,
    REF_VALID,
    REWARD,
    SIGMA,
    TASK,
    TIME,
    TORQUE,
    U_INERTIA,
    R,
    V,
    _advance_wheels_parallel,
    _advance_wheels_serial,
    _initial_states,
)
from attitude_gym.guidance._validation import (
    as_bounded_scalar,
    as_finite_scalar,
    as_nonnegative_scalar,
    as_positive_scalar,
    as_real_array,
    as_vector3,
    check_magnitude,
)
from attitude_gym.guidance.kinematics import mrp_shadow, mrp_to_dcm
from attitude_gym.guidance.messages import AttGuidMsg

__all__ = ["DEFAULT_INERTIA", "LIMITS", "TERMINATION_HORIZON", "AttitudeCore"]

Array = NDArray[np.float64]

#: The accepted ranges of the spacecraft arguments (beyond them a step would be inaccurate, overflow or take minutes):
#: principal moments of inertia [kg m^2]; torque limit and disturbance torques [N m]; RK4 step dt [s]; control period [s];
#: integration steps per env step; |omega_BN_B| dt [rad] of a reset state and of every RK4 step (the RK4's accurate
#: range, ``envs.dynamics.MAX_RATE_DT``: beyond it an episode ends); |rate| dt [rad] of the commanded rates and of
#: max_initial_rate (half the accurate range, so a body that follows them has room for transients); reward weights;
#: integral time scale [s].
LIMITS: dict[str, Any] = {
    "inertia": (1e-4, 1e5),
    "max_torque": 100.0,
    "dt": (1e-4, 10.0),
    "control_period": 3600.0,
    "substeps": 10_000,
    "rate_dt": MAX_RATE_DT,
    "commanded_rate_dt": MAX_RATE_DT / 2.0,
    "weight": 1e3,
    "integral_time": 1e6,
}

#: Steps of worst-case reward that the terminating step of an episode costs (see the module docstring).
TERMINATION_HORIZON = 10_000

#: Nominal inertia of a 50 kg class microsatellite [kg m^2], deliberately not diagonal.
DEFAULT_INERTIA = np.array([[10.0, 0.2, -0.1], [0.2, 9.0, 0.15], [-0.1, 0.15, 7.0]])


def _wheel_uniform(u: Array, w0: float) -> Array:
    """U(-w0, w0) from uniform numbers ``u`` in [0, 1) (``Generator.uniform``'s arithmetic)."""
    return -w0 + (w0 - -w0) * u


class _StateColumns:
    """Three columns of the state array as an assignable (N, 3) view: ``core.sigma_BN[i] = ...`` or ``core.sigma_BN = ...``."""

    def __init__(self, column: int, doc: str) -> None:
        self.column, self.__doc__ = column, doc

    def __get__(self, core: AttitudeCore | None, owner: type) -> Any:
        return self if core is None else core._x[:, self.column : self.column + 3]

    def __set__(self, core: AttitudeCore, value: ArrayLike) -> None:
        core._x[:, self.column : self.column + 3] = value


def _guidance_message(rows: Array, first: int) -> AttGuidMsg:
    """The batch guidance message held in the 12 rows ``rows[first:first + 12]``, fields as (N, 3) views of them."""
    return AttGuidMsg._trusted(*(rows[first + 3 * k : first + 3 * k + 3].T for k in range(4)))


class AttitudeCore(ABC):
    """N spacecraft under commanded body torque, with a guidance chain that produces the observation.

    Args (ranges in ``LIMITS``; a value outside is a ``ValueError`` naming the argument and its range):
        num_envs: number of spacecraft N, >= 1.
        inertia: nominal inertia tensor [kg m^2], symmetric, positive definite, physical, principal
            moments in [1e-4, 1e5].
        max_torque: per-axis torque limit [N m], scalar or (3,), in (0, 100]; action 1 maps to it.
        dt: RK4 integration step [s], in [1e-4, 10].
        control_period: env step, torque held constant over it [s]; a whole number (at most 10,000) of ``dt``,
            at most 3600 s.
        max_initial_rate: initial body rates are uniform in the ball of this radius [rad/s], in
            [0, 0.25 / dt] (half the RK4's accurate range).
        inertia_randomization: each principal moment is scaled by U(1 - a, 1 + a) at reset, a in [0, 1).
        max_torque_randomization: each axis' torque limit is scaled by U(1 - b, 1 + b) at reset.
        disturbance_torque: constant body disturbance torque [N m], (3,), entries within +-100.
        disturbance_torque_std: standard deviation of a random body torque drawn each step [N m], in [0, 100].
        gravity_gradient: whether to apply the gravity-gradient torque.
        attitude_weight, rate_weight, control_weight: reward weights ``w_att, w_rate, w_ctrl`` in [0, 1000].
        attitude_exponent: exponent ``p`` of the attitude term, in (0, 2].
        rate_scale: rates are divided by this in the observation and reward [rad/s], > 0.
        accel_scale: reference accelerations are divided by this in the observation [rad/s^2], > 0.
        observation_scaling: ``"hybrid"`` (default), ``"linear"`` or ``"sqrt"``, see ``envs.observation``.
        action_rate_weight: reward weight ``w_du`` in [0, 1000] of the torque changes (action-rate term).
        observe_action: whether the observation ends with the previous action (3 entries).
        observe_error_integral: whether the observation ends with the conditional integral of
            ``sigma_BR`` (3 entries, after the previous action if observed): ``z += sigma_BR dt`` while the
            attitude error is below ``integral_gate_deg`` and the reference valid, ``z = 0`` otherwise,
            observed as ``clip(z / (integral_time tan(gate / 4)), -1, 1)``. It lets a policy remove a steady
            bias the way integral action does, without winding up in a slew.
        integral_gate_deg: attitude error [deg] below which the integral runs, in (0, 180].
        integral_time: time scale of the integral's observation [s], in (0, 1e6].
        actuator: ``"torque"`` (default: the action is the body torque) or ``"wheels"`` (reaction wheels,
            Basilisk's ``BalancedWheels``: the action is each wheel's motor torque as a fraction of
            ``wheel_max_torque``, ``Box(-1, 1, (n_wheels,))``; ``inertia`` stays the whole spacecraft's,
            wheels included; see ``envs.wheels`` and ``envs.dynamics``). The wheel arguments below apply only
            with ``"wheels"`` (given with ``"torque"`` they are a ``ValueError``); ``None`` takes the default.
        wheel_axes: body-frame spin axes (n_wheels, 3), 3 to 8 wheels, finite, non-zero (normalised here),
            spanning 3D; default: a 4-wheel pyramid ``(+-1, +-1, 1) / sqrt(3)``.
        wheel_inertia: spin inertia Js [kg m^2], scalar or (n_wheels,), in [1e-7, 10] (default 3.18e-4: 0.2 N m s
            at 6000 rpm); ``inertia - sum Js g g^T`` must stay positive definite.
        wheel_max_torque: motor torque limit [N m], scalar or (n_wheels,), in (0, 100] (default 0.01).
        wheel_max_speed: wheel speed limit relative to the body [rad/s], scalar or (n_wheels,), in (0, 1e4]
            (default 628.3, 6000 rpm): a command that would spin a wheel at or beyond it further is zeroed
            (checked at every RK4 step).
        max_initial_wheel_speed: wheel speeds at reset are U(-w, w) per wheel [rad/s], w in
            [0, min(wheel_max_speed)] (default 0); ``reset(options={"wheel_speeds": ...})`` sets them exactly.

    Uncertainty options (``envs.uncertainty``, which records what each models; all default to 0, off, and are hidden
    from the controllers: ``envs.base``'s nominal spacecraft keeps the nominal values, and the guidance that builds
    the observation sees only the navigated state, while the reward and ``info["attitude_error_deg"]`` use the true one):
        disturbance_torque_randomization: radius [N m] of the ball, in [0, 100], in which a constant body torque is drawn
            per episode (uniform in volume).
        attitude_noise_deg: star-tracker noise [deg], in [0, 180]: each step the guidance sees the attitude turned by a
            rotation vector of N(0, s^2) components.
        gyro_noise_std: gyro noise [rad/s] per step and axis, in [0, 1].
        gyro_bias_std: gyro bias [rad/s] per episode and axis, N(0, b^2), in [0, 1].
        actuator_misalignment_deg: 1-sigma per axis [deg], in [0, 180], of a rotation per episode of the torque axes
            (torque mode: the body torque is ``R`` times the commanded one) or of each wheel's spin axis.
        control_delay: whole control periods, 0 to 3, by which the action is applied late (the first ``k`` steps of an
            episode apply zero torque).
        wheel_failure_probability: wheel mode only, in [0, 1]: the probability per episode that one random wheel stops
            producing torque (it spins on freely) at a time U(0, ``wheel_failure_window``) [s].
        wheel_failure_window: (0, 1e7] [s]; ``None``: 150 control periods (the first half of a registered episode).
    """

    #: gravitational parameter of the central body [m^3/s^2]; set by the task.
    mu: float
    #: number of task-specific observation entries after the guidance entries.
    extra_obs: int = 0
    #: number of task state columns after ``TASK`` in the state array.
    task_state_size: ClassVar[int] = 0
    #: number of task output rows after ``OUT_TASK`` in the output array.
    task_output_size: ClassVar[int] = 0
    #: the task's compiled ``(step_serial, step_parallel, reset)`` kernels, see ``envs.orbit_axis_spin_env``.
    kernels: ClassVar[tuple[Any, Any, Any]]
    #: the initial orbits; set by the task before ``AttitudeCore.__init__``.
    orbits: OrbitSampler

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
        action_rate_weight: float = 0.0,
        observe_action: bool = False,
        observe_error_integral: bool = False,
        integral_gate_deg: float = 2.0,
        integral_time: float = 100.0,
        actuator: str = "torque",
        wheel_axes: ArrayLike | None = None,
        wheel_inertia: float | ArrayLike | None = None,
        wheel_max_torque: float | ArrayLike | None = None,
        wheel_max_speed: float | ArrayLike | None = None,
        max_initial_wheel_speed: float | None = None,
        disturbance_torque_randomization: float = 0.0,
        attitude_noise_deg: float = 0.0,
        gyro_noise_std: float = 0.0,
        gyro_bias_std: float = 0.0,
        actuator_misalignment_deg: float = 0.0,
        control_delay: int = 0,
        wheel_failure_probability: float = 0.0,
        wheel_failure_window: float | None = None,
    ) -> None:
        self.actuator = _wheels.as_actuator(actuator)
        wheel_args = {
            "wheel_axes": wheel_axes,
            "wheel_inertia": wheel_inertia,
            "wheel_max_torque": wheel_max_torque,
            "wheel_max_speed": wheel_max_speed,
            "max_initial_wheel_speed": max_initial_wheel_speed,
        }
        if self.actuator == "torque":
            _wheels._unused(**wheel_args)
        self.wheels = None if self.actuator == "torque" else _wheels.WheelConfig(*wheel_args.values())
        self.n_wheels = 0 if self.wheels is None else self.wheels.count
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not 1 <= num_envs <= 2**31 - 1:
            raise ValueError(f"num_envs must be a positive integer (at most 2**31 - 1), got {num_envs!r}.")
        self.num_envs = int(num_envs)
        self.inertia_nominal = check_inertia(inertia, "inertia")
        if self.inertia_nominal.shape != (3, 3):
            raise ValueError(f"inertia must have shape (3, 3), got {self.inertia_nominal.shape}.")
        moments = np.linalg.eigvalsh(self.inertia_nominal)
        lo, hi = LIMITS["inertia"]
        slack = MOMENT_ROUNDOFF * abs(moments[-1])  # eigvalsh's round-off scales with the largest moment, not with each edge
        if not (lo * (1.0 - 1e-9) - slack <= moments[0] and moments[-1] <= hi * (1.0 + 1e-9) + slack):  # round-off passes, NaN fails
            raise ValueError(f"inertia: principal moments must be in [{lo:g}, {hi:g}] kg m^2, got {moments.tolist()}.")
        torque = np.full(3, as_finite_scalar(max_torque, "max_torque")) if np.ndim(max_torque) == 0 else max_torque
        self.max_torque_nominal = as_vector3(torque, "max_torque", batch=False).copy()
        if not np.all((self.max_torque_nominal > 0.0) & (self.max_torque_nominal <= LIMITS["max_torque"])):  # NaN fails
            raise ValueError(f"max_torque must be in (0, {LIMITS['max_torque']:g}] N m on every axis, got {self.max_torque_nominal}.")
        self.dt = as_bounded_scalar(dt, "dt", *LIMITS["dt"], "s")
        self.control_period = as_bounded_scalar(control_period, "control_period", 0.0, LIMITS["control_period"], "s", open_low=True)
        try:
            self.n_substeps = _whole_steps(self.control_period, self.dt)
        except ValueError:
            raise ValueError(
                f"control_period ({self.control_period} s) must be a whole number (>= 1) of integration steps dt ({self.dt} s)."
            ) from None
        if self.n_substeps > LIMITS["substeps"]:
            raise ValueError(
                f"control_period / dt = {self.n_substeps} integration steps per env step; at most {LIMITS['substeps']} are "
                "allowed (each env step would take too long): use a larger dt."
            )
        self.max_initial_rate = as_bounded_scalar(max_initial_rate, "max_initial_rate", 0.0, LIMITS["commanded_rate_dt"] / self.dt, "rad/s")
        self.inertia_randomization = self._fraction(inertia_randomization, "inertia_randomization")
        self.max_torque_randomization = self._fraction(max_torque_randomization, "max_torque_randomization")
        self._check_randomized_inertia_is_physical()
        if self.wheels is not None and self.max_torque_randomization > 0.0:
            raise ValueError("max_torque_randomization applies to actuator='torque' only; with wheels it must be 0.")
        self.disturbance_torque = check_magnitude(
            as_vector3(disturbance_torque, "disturbance_torque", batch=False).copy(), "disturbance_torque", LIMITS["max_torque"], "N m"
        )
        self.disturbance_torque_std = as_bounded_scalar(disturbance_torque_std, "disturbance_torque_std", 0.0, LIMITS["max_torque"], "N m")
        if not isinstance(gravity_gradient, bool | np.bool_):
            raise ValueError(f"gravity_gradient must be True or False, got {gravity_gradient!r}.")
        self.gravity_gradient = bool(gravity_gradient)
        self.attitude_weight = as_bounded_scalar(attitude_weight, "attitude_weight", 0.0, LIMITS["weight"])
        self.attitude_exponent = as_positive_scalar(attitude_exponent, "attitude_exponent")
        if not self.attitude_exponent <= 2.0:
            raise ValueError(f"attitude_exponent must be in (0, 2], got {self.attitude_exponent}.")
        self.rate_weight = as_bounded_scalar(rate_weight, "rate_weight", 0.0, LIMITS["weight"])
        self.control_weight = as_bounded_scalar(control_weight, "control_weight", 0.0, LIMITS["weight"])
        self.obs_scaling = ObservationScaling(rate_scale, accel_scale, observation_scaling)
        self.action_rate_weight = as_bounded_scalar(action_rate_weight, "action_rate_weight", 0.0, LIMITS["weight"])
        if not isinstance(observe_action, bool | np.bool_):
            raise ValueError(f"observe_action must be True or False, got {observe_action!r}.")
        self.observe_action = bool(observe_action)
        if not isinstance(observe_error_integral, bool | np.bool_):
            raise ValueError(f"observe_error_integral must be True or False, got {observe_error_integral!r}.")
        self.observe_error_integral = bool(observe_error_integral)
        self.integral_gate = np.deg2rad(as_positive_scalar(integral_gate_deg, "integral_gate_deg"))
        if not self.integral_gate <= np.pi:
            raise ValueError(f"integral_gate_deg must be in (0, 180], got {integral_gate_deg!r}.")
        self.integral_time = as_bounded_scalar(integral_time, "integral_time", 0.0, LIMITS["integral_time"], "s", open_low=True)
        self.uncertainty = _uncertainty.Uncertainty(
            disturbance_torque_randomization=disturbance_torque_randomization,
            attitude_noise_deg=attitude_noise_deg,
            gyro_noise_std=gyro_noise_std,
            gyro_bias_std=gyro_bias_std,
            actuator_misalignment_deg=actuator_misalignment_deg,
            control_delay=control_delay,
            wheel_failure_probability=wheel_failure_probability,
            wheel_failure_window=wheel_failure_window,
            wheels=self.wheels is not None,
            control_period=self.control_period,
        )
        if self.wheels is not None:  # [M] positive definite in every episode, the wheels' nutation inside the RK4's range
            _stiffness.check_wheel_configuration(self.wheels, self.inertia_nominal, self.dt, self.inertia_randomization, self.uncertainty)

        n, nw = self.num_envs, self.n_wheels
        self._wheel_x = TASK + self.task_state_size  # first state column of the wheel speeds
        self._wheel_y = OUT_TASK + self.task_output_size  # first output row of the wheel block
        self._delay_x = self._wheel_x + nw  # first state column of the control delay's action buffer
        delay = self.uncertainty.delay
        self._x = np.zeros((n, self._delay_x + ((delay + 1) * self.action_dim if delay else 0)))
        self._nav_y = self._wheel_y + 3 * nw  # first output row of the navigation block
        self._y = np.zeros((self._nav_y + NY_SIZE, n))
        self._p = np.tile(self._parameters(self.inertia_nominal, self.max_torque_nominal), (n, 1))
        if self.wheels is not None:
            self._p = np.concatenate([self._p, np.zeros((n, P_WHEEL + P_WHEEL_STRIDE * nw - self._p.shape[1]))], axis=1)
            self._set_wheel_parameters(np.zeros(1, dtype=np.intp), self.wheels.axes[None], np.ones((1, nw), dtype=bool))
            self._p[1:] = self._p[0]
        self._robust_p = self._p.shape[1]  # first parameter column of the per-episode uncertainty values
        self._p = np.concatenate([self._p, np.zeros((n, PR_SIZE))], axis=1)
        self._p[:, self._robust_p + PR_MISALIGN : self._robust_p + PR_MISALIGN + 9] = np.eye(3).ravel()
        self._p[:, self._robust_p + PR_FAIL_WHEEL] = -1.0
        self._keys = np.zeros(n, dtype=np.uint64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        self._cfg = np.array(self._config() + self._task_config(), dtype=np.float64)
        self._cfg.flags.writeable = False
        self._step_kernel = self.kernels[1] if n >= PARALLEL_MIN_ENVS else self.kernels[0]
        wheel_kernel = _advance_wheels_parallel if n >= PARALLEL_MIN_ENVS else _advance_wheels_serial
        self._wheel_kernel = None if self.wheels is None else wheel_kernel  # the dynamics phase of a wheel-mode step

    def _config(self) -> list[float]:
        """The constants shared by both tasks, packed at their ``C_*`` indices (``envs.step.pack_constants`` asserts the order)."""
        c, u = _layout, self.uncertainty
        integral = self.error_integral_observation
        return c.pack_constants(
            0,
            (c.C_DT, self.dt),
            (c.C_SUBSTEPS, self.n_substeps),
            (c.C_PERIOD, self.control_period),
            (c.C_MU, self.mu),
            (c.C_GG, 1.0 if self.gravity_gradient else 0.0),
            (c.C_DIST, self.disturbance_torque),
            (c.C_DIST_STD, self.disturbance_torque_std),
            (c.C_W_ATT, self.attitude_weight),
            (c.C_W_RATE, self.rate_weight),
            (c.C_W_CTRL, self.control_weight),
            (c.C_EXPONENT, self.attitude_exponent),
            (c.C_RATE_SCALE, self.obs_scaling.rate_scale),
            (c.C_ACCEL_SCALE, self.obs_scaling.accel_scale),
            (c.C_OBS_MODE, self.obs_scaling.mode_index),
            (c.C_SHARED_INERTIA, 1.0 if self.inertia_randomization == 0.0 else 0.0),
            (c.C_W_DU, self.action_rate_weight),
            (c.C_OBS_ACTION, self.obs_scaling.size + self.extra_obs if self.observe_action else -1.0),
            (c.C_OBS_INTEGRAL, integral[0] if integral is not None else -1.0),
            (c.C_INTEGRAL_GATE, self.integral_gate),
            (c.C_INTEGRAL_SCALE, self.integral_scale),
            (c.C_TERMINAL_REWARD, self.terminal_reward),
            (c.C_WHEELS, self.n_wheels),
            (c.C_WHEEL_X, self._wheel_x),
            (c.C_WHEEL_Y, self._wheel_y),
            (c.C_OBS_WHEELS, self.obs_dim - self.n_wheels if self.wheels is not None else -1.0),
            (c.C_WHEEL_SCALE, 1.0 / self.wheel_max_speed_padded()),
            (c.C_NAV, 1.0 if u.navigation else 0.0),
            (c.C_ATT_NOISE, u.attitude_noise),
            (c.C_GYRO_NOISE, u.gyro_noise),
            (c.C_MISALIGN, 1.0 if u.misalignment > 0.0 and self.wheels is None else 0.0),
            (c.C_DIST_EPISODE, 1.0 if u.disturbance_radius > 0.0 else 0.0),
            (c.C_FAIL, 1.0 if u.failures else 0.0),
            (c.C_DELAY, u.delay),
            (c.C_DELAY_X, self._delay_x),
            (c.C_NAV_Y, self._nav_y),
            (c.C_ROBUST_P, self._robust_p),
            end=c.CFG_TASK,
        )

    def wheel_max_speed_padded(self) -> Array:
        """The nominal wheel speed limits [rad/s], padded with 1.0 to ``envs.wheels.MAX_WHEELS`` entries."""
        padded = np.ones(_wheels.MAX_WHEELS)
        if self.wheels is not None:
            padded[: self.n_wheels] = self.wheels.max_speed
        return padded

    # ------------------------------------------------------------------ task hooks
    @abstractmethod
    def _task_config(self) -> list[float]:
        """The task's constants, appended to the shared ones at ``CFG_TASK``."""

    # ----------------------------------------------------------------- state views
    sigma_BN = _StateColumns(SIGMA, "MRPs [BN], (N, 3).")
    omega_BN_B = _StateColumns(OMEGA, "Body rates [rad/s], (N, 3).")
    r_BN_N = _StateColumns(R, "Positions [m], (N, 3).")
    v_BN_N = _StateColumns(V, "Velocities [m/s], (N, 3).")
    time = property(lambda self: self._y[TIME], doc="Time since reset [s], (N,).")
    torque_B = property(
        lambda self: self._y[TORQUE : TORQUE + 3].T,
        doc="Body torque applied in the last step [N m] (after any delay and misalignment), (N, 3).",
    )

    @property
    def action(self) -> Array:
        """Clipped action of the last step, (N, action_dim) view."""
        if self.wheels is None:
            return self._y[ACTION : ACTION + 3].T
        return self._y[self._wheel_y : self._wheel_y + self.n_wheels].T

    step_count = property(lambda self: self._steps, doc="Steps since reset, (N,) int64.")
    out_of_range = property(
        lambda self: self._y[OUT_OF_RANGE] > 0.0, doc="Where the last step's rate left the RK4's accurate range (it terminated), (N,) bool."
    )
    noise_keys = property(lambda self: self._keys, doc="Per-spacecraft noise stream keys, (N,) uint64.")
    max_torque = property(lambda self: self._p[:, P_MAX_TORQUE : P_MAX_TORQUE + 3], doc="Per-axis torque limits [N m], (N, 3).")

    @property
    def action_dim(self) -> int:
        """Length of one action: 3 body torque axes, or one entry per wheel."""
        return 3 if self.wheels is None else self.n_wheels

    @property
    def wheel_speeds(self) -> Array:
        """Wheel speeds relative to the body [rad/s], (N, n_wheels) view (assignable); (N, 0) in torque mode."""
        return self._x[:, self._wheel_x : self._wheel_x + self.n_wheels]

    @property
    def wheel_axes(self) -> Array:
        """The TRUE wheel spin axes of every spacecraft, unit vectors in B, (N, n_wheels, 3) (a copy; torque mode: None)."""
        if self.wheels is None:
            return None
        cols = self._p[:, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * self.n_wheels].reshape(self.num_envs, self.n_wheels, P_WHEEL_STRIDE)
        return cols[:, :, 0:3].copy()

    @property
    def wheel_available(self) -> NDArray[np.bool_]:
        """Which wheels can apply torque, (N, n_wheels) bool (a copy; torque mode: None)."""
        if self.wheels is None:
            return None
        cols = self._p[:, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * self.n_wheels].reshape(self.num_envs, self.n_wheels, P_WHEEL_STRIDE)
        return cols[:, :, PW_AVAILABLE] > 0.0

    @property
    def inertia(self) -> Array:
        """Inertia tensors [kg m^2], (N, 3, 3) (a copy)."""
        return self._p[:, P_INERTIA : P_INERTIA + 9].reshape(-1, 3, 3).copy()

    @property
    def reference_valid(self) -> NDArray[np.bool_]:
        """Where the guidance had a reference in the last step, (N,) bool."""
        return self._y[REF_VALID] > 0.0

    @property
    def guid(self) -> AttGuidMsg:
        """The guidance message of the last step or reset (copies), fields (N, 3)."""
        return _guidance_message(self._y[GUID : GUID + 12].copy(), 0)

    # ------------------------------------------------------------------ reset/step
    def reset(self, mask: NDArray[np.bool_], rngs: Sequence[np.random.Generator], options: Mapping[str, Any] | None = None) -> None:
        """Draw new initial states for the masked spacecraft, each from its own generator.

        ``options`` may hold ``"sigma_BN"`` and ``"omega_BN_B"``, (3,) for all masked
        spacecraft or (N, 3), which then replace the sampled values exactly (an MRP
        with ``|sigma| > 1`` is stored as its shadow set, the same attitude). A rate must be
        finite and inside the RK4's accurate range, ``|omega_BN_B| <= LIMITS["rate_dt"] / dt``;
        beyond it reset raises ``ValueError`` and changes nothing.
        """
        known = {"sigma_BN", "omega_BN_B"} | ({"wheel_speeds"} if self.wheels is not None else set())
        unknown = set(options or {}) - known
        if unknown:
            hint = " ('wheel_speeds' needs actuator='wheels')" if "wheel_speeds" in unknown else ""
            raise ValueError(f"unknown reset options {sorted(unknown)}; the options are {sorted(known)}{hint}.")
        speeds = None if not options or options.get("wheel_speeds") is None else self._check_wheel_speeds(options["wheel_speeds"])
        given = {}
        for key in ("sigma_BN", "omega_BN_B"):
            if options and options.get(key) is not None:
                value = as_vector3(options[key], f"options['{key}']")
                if value.ndim == 2 and value.shape[0] != self.num_envs:
                    raise ValueError(f"options['{key}'] has shape {value.shape}; give (3,) or ({self.num_envs}, 3).")
                given[key] = value
        if "omega_BN_B" in given:
            rates = np.linalg.norm(given["omega_BN_B"].reshape(-1, 3), axis=1)
            if not np.all(rates * self.dt <= LIMITS["rate_dt"] * (1.0 + 1e-12)):  # a rate built as edge * unit vector passes, NaN fails
                raise ValueError(
                    f"options['omega_BN_B'] has magnitude {float(rates.max()):.6g} rad/s, beyond the RK4's accurate range "
                    f"{LIMITS['rate_dt'] / self.dt:.6g} rad/s ({LIMITS['rate_dt']} / dt): give a smaller rate, or a smaller dt."
                )
        idx = np.flatnonzero(mask)
        x = self._x
        normals, uniforms = np.zeros((self.num_envs, N_NORMALS)), np.zeros((self.num_envs, N_UNIFORMS))
        for i in idx:  # only the draws stay in Python: each spacecraft has its own generator
            rng = rngs[i]
            normals[i] = rng.standard_normal(N_NORMALS)
            uniforms[i] = rng.random(N_UNIFORMS)
            self._keys[i] = noise.new_keys(rng)
            if self.wheels is not None:  # after the torque mode's draws, which stay the same
                w0 = self.wheels.max_initial_speed
                x[i, self._wheel_x : self._wheel_x + self.n_wheels] = _wheel_uniform(rng.random(self.n_wheels), w0)
        m = np.ascontiguousarray(mask, dtype=np.bool_)
        _initial_states(
            m,
            normals,
            uniforms,
            x,
            self._p,
            self.max_initial_rate,
            self.orbits.constants,
            self.max_torque_nominal,
            self.max_torque_randomization,
        )
        if self.inertia_randomization > 0.0 and idx.size:
            self._randomize_inertia(idx, uniforms[idx, U_INERTIA : U_INERTIA + 3])
        self._draw_episode(idx)
        for key, column in (("sigma_BN", SIGMA), ("omega_BN_B", OMEGA)):
            if key in given:
                value = given[key]
                x[idx, column : column + 3] = value if value.ndim == 1 else value[idx]
        if idx.size:
            x[idx, SIGMA : SIGMA + 3] = mrp_shadow(x[idx, SIGMA : SIGMA + 3])
        if self.wheels is not None:
            wx, wy, nw = self._wheel_x, self._wheel_y, self.n_wheels
            if speeds is not None:
                x[idx, wx : wx + nw] = speeds if speeds.ndim == 1 else speeds[idx]
            self._y[wy : wy + 2 * nw, idx] = 0.0  # actions and applied torques
            self._y[wy + 2 * nw : wy + 3 * nw, idx] = x[idx, wx : wx + nw].T
        self._obs = self._obs.copy()  # copy on write: the last observation handed out stays as it was
        self.kernels[2](m, x, self._p, self._y, self._keys, self._steps, self._cfg, self._obs)

    def step(self, action: ArrayLike) -> tuple[Array, NDArray[np.bool_]]:
        """Apply normalised torques ``action`` (N, action_dim) for one control period; return (reward, terminated).

        ``reward`` is a view of the core's reward row, valid until the next step (copy it to keep it).
        ``terminated`` is True where the rate left the RK4's accurate range (see the module docstring).
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.num_envs, self.action_dim):
            raise ValueError(f"action must have shape ({self.num_envs}, {self.action_dim}), got {a.shape}.")
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        obs = np.empty_like(self._obs)  # every row is written: a fresh array, never one handed out before
        state = (self._x, self._p, self._y, self._keys, self._steps, self._cfg, a)
        wheels_out = 0 if self._wheel_kernel is None else self._wheel_kernel(*state)
        if wheels_out < 0:
            raise ValueError("action contains NaN or infinite values; actions must be finite numbers in [-1, 1].")
        out_of_range = self._step_kernel(self._x, self._p, self._y, self._keys, self._steps, self._cfg, a, obs) + wheels_out
        if out_of_range < 0:
            raise ValueError("action contains NaN or infinite values; actions must be finite numbers in [-1, 1].")
        self._obs = obs
        terminated = self._y[OUT_OF_RANGE] > 0.0 if out_of_range else np.zeros(self.num_envs, dtype=bool)
        return self._y[REWARD], terminated

    # ------------------------------------------------------------ observation etc.
    @property
    def obs_dim(self) -> int:
        """Length of one observation."""
        action = self.action_dim if self.observe_action else 0
        return self.obs_scaling.size + self.extra_obs + action + (3 if self.observe_error_integral else 0) + self.n_wheels

    @property
    def error_integral_observation(self) -> tuple[int, float] | None:
        """``(index, scale [s])`` of the error integral in the observation, or None when not observed.

        The integral's three entries come last, before the wheel speeds of a wheel env.

        The one owner of where the integral sits: the step kernel's ``C_OBS_INTEGRAL`` and the
        controllers (through ``envs.base``'s nominal-spacecraft contract) both read it here.
        """
        return (self.obs_dim - 3 - self.n_wheels, self.integral_scale) if self.observe_error_integral else None

    @property
    def integral_scale(self) -> float:
        """The error integral's observation scale [s]: an entry is ``clip(int(sigma_BR dt) / integral_scale, -1, 1)``."""
        return self.integral_time * float(np.tan(self.integral_gate / 4.0))

    def observation(self) -> NDArray[np.float32]:
        """Scaled guidance message (and task entries), float32, shape (N, obs_dim), in [-1, 1].

        The core never writes into an array it has returned (steps fill a fresh one, resets copy
        first), so no copy is needed here: a kept observation never changes.
        """
        return self._obs

    def info(self, index: int | None = None) -> dict[str, Any]:
        """Per-spacecraft diagnostics: arrays with leading dimension N, or the values of spacecraft ``index``.

        Every value is a number or a numpy array (as TorchRL and other batching clients need): the guidance
        message is flattened into its four fields ``sigma_BR``, ``omega_BR_B``, ``omega_RN_B``, ``domega_RN_B``
        (``AttGuidMsg.FIELDS``); ``AttGuidMsg.from_info(info)`` gives it back as a message.
        """
        y = self._y
        if index is not None:  # the single env's hot path: one list of floats, two small arrays
            v = y[:, index].tolist()
            g = np.array(v[TORQUE : GUID + 12])  # torque and guidance message, adjacent rows
            return {
                "attitude_error_deg": v[ATT_ERR_DEG],
                "rate_error": v[RATE_ERR],
                "torque_B": g[0:3],
                "time": v[TIME],
                "reference_valid": v[REF_VALID] > 0.0,
                **{name: g[GUID - TORQUE + 3 * k : GUID - TORQUE + 3 * k + 3] for k, name in enumerate(AttGuidMsg.FIELDS)},
                "reward_attitude": v[R_ATT],
                "reward_rate": v[R_RATE],
                "reward_control": v[R_CTRL],
                "reward_action_rate": v[R_DU],
                **self._state_info(index),
            }
        y = y.copy()  # one snapshot of every row (one allocation); the entries are views of it
        return {
            "attitude_error_deg": y[ATT_ERR_DEG],
            "rate_error": y[RATE_ERR],
            "torque_B": y[TORQUE : TORQUE + 3].T,
            "time": y[TIME],
            "reference_valid": y[REF_VALID] > 0.0,
            **{name: y[GUID + 3 * k : GUID + 3 * k + 3].T for k, name in enumerate(AttGuidMsg.FIELDS)},
            "reward_attitude": y[R_ATT],
            "reward_rate": y[R_RATE],
            "reward_control": y[R_CTRL],
            "reward_action_rate": y[R_DU],
            **self._state_info(None, y),
        }

    def _state_info(self, index: int | None, y: Array | None = None) -> dict[str, Any]:
        """Info entries of the true state: ``sigma_BN``, ``omega_BN_B`` [rad/s]; with wheels ``wheel_speeds``, ``wheel_torques``.

        With a navigation option (``envs.uncertainty``): ``sigma_BN_nav``, ``omega_BN_B_nav`` [rad/s] (the state the guidance
        saw) and ``true_sigma_BR``, ``true_omega_BR_B`` [rad/s] (the errors of the true state, which the reward uses).

        ``wheel_speeds`` [rad/s] relative to the body; ``wheel_torques`` [N m]: each wheel's motor torque, mean over
        the last step, after clipping and the speed limit.
        """
        x = self._x
        rows = slice(None) if index is None else index
        info: dict[str, Any] = {"sigma_BN": x[rows, SIGMA : SIGMA + 3].copy(), "omega_BN_B": x[rows, OMEGA : OMEGA + 3].copy()}
        if self.uncertainty.navigation:  # what the guidance saw, and the true errors (envs.uncertainty)
            yy = self._y if y is None else y
            k = self._nav_y
            for name, row in (
                ("sigma_BN_nav", NY_SIGMA),
                ("omega_BN_B_nav", NY_OMEGA),
                ("true_sigma_BR", NY_TRUE_SIGMA_BR),
                ("true_omega_BR_B", NY_TRUE_OMEGA_BR),
            ):
                block = yy[k + row : k + row + 3, rows]
                info[name] = block.copy() if index is not None else block.T
        if self.wheels is not None:
            y = self._y if y is None else y
            wy, nw = self._wheel_y, self.n_wheels
            speeds, torques = y[wy + 2 * nw : wy + 3 * nw, rows], y[wy + nw : wy + 2 * nw, rows]
            info["wheel_speeds"] = speeds.copy() if index is not None else speeds.T
            info["wheel_torques"] = torques.copy() if index is not None else torques.T
        return info

    @property
    def rate_scale(self) -> float:
        """Rate scale of the observation and the reward [rad/s]."""
        return self.obs_scaling.rate_scale

    @property
    def reward_range(self) -> tuple[float, float]:
        """Bounds of the per-step reward of every step but a terminating one (which gets ``terminal_reward``)."""
        return -(self.attitude_weight + self.rate_weight + self.control_weight + 2.0 * self.action_rate_weight), 0.0

    @property
    def terminal_reward(self) -> float:
        """Reward of the step that ends an episode (rate out of the accurate range): ``TERMINATION_HORIZON`` worst steps."""
        return self.reward_range[0] * TERMINATION_HORIZON

    # --------------------------------------------------------------------- helpers
    def _check_rate(self, name: str, rate: float) -> None:
        """Refuse a commanded rate [rad/s] beyond half the RK4's accurate range, ``|rate| dt <= LIMITS["commanded_rate_dt"]``."""
        bound = LIMITS["commanded_rate_dt"]
        if not abs(rate) * self.dt <= bound:  # written so that a NaN rate fails
            raise ValueError(
                f"{name} must be at most {bound / self.dt:g} rad/s in magnitude ({bound} / dt, half the RK4's accurate range), "
                f"got {rate:g}: give a smaller rate, or a smaller dt."
            )

    @staticmethod
    def _fraction(x: float, name: str) -> float:
        value = as_nonnegative_scalar(x, name)
        if not value < 1.0:
            raise ValueError(f"{name} must be in [0, 1) (a relative spread), got {value}.")
        return value

    def _check_randomized_inertia_is_physical(self) -> None:
        a = self.inertia_randomization
        moments = np.linalg.eigvalsh(self.inertia_nominal)
        if a > 0.0 and not (moments[0] + moments[1]) * (1.0 - a) >= moments[2] * (1.0 + a):
            raise ValueError(
                f"inertia_randomization={a} can scale the principal moments {moments} into an unphysical "
                "inertia (I1 + I2 < I3); use a smaller spread."
            )

    @staticmethod
    def _parameters(J: Array, max_torque: Array) -> Array:
        """One row of the parameter array for inertia ``J`` [kg m^2] and torque limits [N m]."""
        return AttitudeCore._parameter_rows(J[None], max_torque[None])[0]

    @staticmethod
    def _parameter_rows(J: Array, max_torque: Array) -> Array:
        """The parameter rows (k, P_GYRO + 18) of inertias ``J`` (k, 3, 3) [kg m^2] and torque limits (k, 3) [N m]."""
        J_inv = np.linalg.inv(J)
        return np.concatenate([J.reshape(-1, 9), J_inv.reshape(-1, 9), max_torque, gyroscopic_coefficient_rows(J, J_inv)], axis=1)

    def _randomize_inertia(self, idx: NDArray[np.intp], u: Array) -> None:
        """Scale the principal moments of spacecraft ``idx`` by U(1 - a, 1 + a) (from their uniform numbers ``u``, (k, 3))."""
        J = _uncertainty.randomized_inertias(self.inertia_nominal, self.inertia_randomization, u)
        rows = self._parameter_rows(J, self._p[idx, P_MAX_TORQUE : P_MAX_TORQUE + 3])
        self._p[idx, : rows.shape[1]] = rows
        if self.wheels is not None:
            self._set_wheel_parameters(idx, *self._true_wheels(idx))

    def _draw_episode(self, idx: NDArray[np.intp]) -> None:
        """The per-episode uncertainty values of spacecraft ``idx`` from their new noise keys (``envs.uncertainty``)."""
        u, p, r = self.uncertainty, self._p, self._robust_p
        if u.delay:
            self._x[idx, self._delay_x :] = 0.0  # the delay buffer: zero torque until the first action arrives
        if not idx.size:
            return
        values = u.draw_episode(self._keys[idx], self.n_wheels)
        if "disturbance" in values:
            p[idx, r + PR_DIST : r + PR_DIST + 3] = values["disturbance"]
        if "bias" in values:
            p[idx, r + PR_BIAS : r + PR_BIAS + 3] = values["bias"]
        if "failed_wheel" in values:
            p[idx, r + PR_FAIL_WHEEL] = values["failed_wheel"]
            p[idx, r + PR_FAIL_TIME] = values["failure_time"]
        if self.wheels is None:
            if "misalignment" in values:
                p[idx, r + PR_MISALIGN : r + PR_MISALIGN + 9] = values["misalignment"].reshape(-1, 9)
        elif "misalignment" in values or u.failures:  # every wheel available again, on this episode's true axes
            ones = np.ones((idx.size, self.n_wheels), dtype=bool)
            if "misalignment" in values:
                axes = np.einsum("kwij,wj->kwi", values["misalignment"], self.wheels.axes)
            else:
                axes = np.broadcast_to(self.wheels.axes, (idx.size, self.n_wheels, 3))
            self._set_wheel_parameters(idx, axes, ones)

    @property
    def episode_uncertainty(self) -> dict[str, Array]:
        """The TRUE per-episode uncertainty values (copies, for tests and analysis; never for a controller).

        ``disturbance_torque`` (N, 3) [N m], ``gyro_bias`` (N, 3) [rad/s], ``torque_misalignment`` (N, 3, 3) (torque mode;
        the identity without), ``failed_wheel`` (N,) int (-1: none), ``failure_time`` (N,) [s]. The true wheel axes and
        availability are ``wheel_axes`` and ``wheel_available``.
        """
        p, r = self._p, self._robust_p
        return {
            "disturbance_torque": p[:, r + PR_DIST : r + PR_DIST + 3].copy(),
            "gyro_bias": p[:, r + PR_BIAS : r + PR_BIAS + 3].copy(),
            "torque_misalignment": p[:, r + PR_MISALIGN : r + PR_MISALIGN + 9].reshape(-1, 3, 3).copy(),
            "failed_wheel": p[:, r + PR_FAIL_WHEEL].astype(np.int64),
            "failure_time": p[:, r + PR_FAIL_TIME].copy(),
        }

    def _true_wheels(self, idx: NDArray[np.intp]) -> tuple[Array, NDArray[np.bool_]]:
        """The TRUE wheel axes (k, nw, 3) and availability (k, nw) of spacecraft ``idx`` (only their rows read)."""
        cols = self._p[idx, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * self.n_wheels].reshape(len(idx), self.n_wheels, P_WHEEL_STRIDE)
        return cols[:, :, 0:3].copy(), cols[:, :, PW_AVAILABLE] > 0.0

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickle (and ``copy.deepcopy``): the constant vector stays read-only, as the compiled kernels were specialised for."""
        self.__dict__.update(state)
        self._cfg.flags.writeable = False

    def _set_wheel_parameters(self, idx: NDArray[np.intp], axes: Array, available: NDArray[np.bool_]) -> None:
        """Give spacecraft ``idx`` (k,) the TRUE wheel axes ``axes`` (k, nw, 3), unit vectors, and availability masks (k, nw).

        The hook for per-episode misalignment and wheel failures: ``[M]`` and its gyroscopic coefficients follow
        the axes; the nominal ones (``wheels.axes``) stay what a controller is told.
        """
        cfg, k, nw = self.wheels, len(idx), self.n_wheels
        J = self._p[idx, P_INERTIA : P_INERTIA + 9].reshape(k, 3, 3)
        _, M_inv, G = wheel_mass_property_rows(J, axes, cfg.inertia)
        self._p[idx, P_WHEEL_MINV : P_WHEEL_MINV + 27] = np.concatenate([M_inv.reshape(k, 9), G], axis=1)
        limits = np.broadcast_to(np.column_stack([cfg.inertia, cfg.max_torque, cfg.max_speed]), (k, nw, 3))
        per_wheel = np.concatenate([axes, limits, np.asarray(available, dtype=np.float64)[:, :, None]], axis=2)
        self._p[idx, P_WHEEL : P_WHEEL + P_WHEEL_STRIDE * nw] = per_wheel.reshape(k, P_WHEEL_STRIDE * nw)

    def _check_wheel_speeds(self, value: ArrayLike) -> Array:
        """The reset option ``wheel_speeds`` [rad/s], (n_wheels,) or (N, n_wheels), finite and within the speed limits."""
        nw = self.n_wheels
        arr = as_real_array(value, "options['wheel_speeds']", f"numbers [rad/s], shape ({nw},) or ({self.num_envs}, {nw})")
        if arr.shape not in ((nw,), (self.num_envs, nw)):
            raise ValueError(f"options['wheel_speeds'] has shape {arr.shape}; give ({nw},) or ({self.num_envs}, {nw}) [rad/s].")
        if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > self.wheels.max_speed * (1.0 + 1e-12)):
            raise ValueError(
                f"options['wheel_speeds'] must be finite and within wheel_max_speed {self.wheels.max_speed.tolist()} rad/s, "
                f"got {arr.tolist()}."
            )
        return arr

    # -------------------------------------------------------------------- rendering
    @abstractmethod
    def _pointing(self, i: int) -> tuple[Array, Array]:
        """The body axis to point (B components) and where it should point (N components), unit vectors."""

    def render_state(self, i: int) -> dict[str, Any]:
        """What a renderer draws for spacecraft ``i``: frames, pointing axis and target, errors."""
        x, y = self._x[i], self._y[:, i]
        BN = mrp_to_dcm(x[SIGMA : SIGMA + 3])
        BR = mrp_to_dcm(y[GUID : GUID + 3])
        axis_B, target_N = self._pointing(i)
        return {
            "BN": BN,
            "RN": BR.T @ BN,
            "axis_N": BN.T @ axis_B,
            "target_N": target_N,
            "attitude_error_deg": float(y[ATT_ERR_DEG]),
            "rate_error": float(y[RATE_ERR]),
            "torque_B": y[TORQUE : TORQUE + 3].copy(),
            "max_torque": self._p[i, P_MAX_TORQUE : P_MAX_TORQUE + 3].copy(),
            "time": float(y[TIME]),
            "reference_valid": bool(y[REF_VALID] > 0.0),
        }
