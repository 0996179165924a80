"""Batched simulation core shared by the single and the native vector environments.

``AttitudeCore`` holds N spacecraft in the flat arrays of ``attitude_gym.envs.layout`` and advances them together,
one compiled call per step (``attitude_gym.envs.dispatch``): the actuator's dynamics (``attitude_gym.envs.actuators``),
the task's guidance chain, the observation and the reward. The single env is this core with N = 1, the vector env
the same core with N sub-envs, so no physics or guidance is written twice. Task subclasses
(``attitude_gym.envs.orbit_axis_spin_env``, ``attitude_gym.envs.opnav_point_env``) supply the orbits, the guidance
and their blocks of the arrays. Every spacecraft is reset from its own seeded generator; per-step noise comes from
counter-based streams keyed at reset (``attitude_gym.envs.noise``). The reward, the accurate range of the RK4 and
the termination are described in ARCHITECTURE.md ("The step").
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.envs import config as _config
from attitude_gym.envs import noise
from attitude_gym.envs import uncertainty as _uncertainty
from attitude_gym.envs.actuators import ACTUATORS, make_actuator
from attitude_gym.envs.config import DEFAULT_INERTIA, LIMITS, EnvConfig
from attitude_gym.envs.dispatch import bind_arrays
from attitude_gym.envs.dynamics import MOMENT_ROUNDOFF, _whole_steps, check_inertia, gyroscopic_coefficient_rows
from attitude_gym.envs.info import InfoBuilder
from attitude_gym.envs.layout import (
    ATT_ERR_DEG,
    CFG_TASK,
    CONSTANTS,
    GUID,
    INDICES,
    IX_TASK,
    NAVIGATION,
    NY_SIZE,
    OMEGA,
    OUT_OF_RANGE,
    OUT_TASK,
    OUTPUTS,
    P_INERTIA,
    P_MAX_TORQUE,
    RATE_ERR,
    REF_VALID,
    REWARD,
    SIGMA,
    STATE,
    TASK,
    TIME,
    TORQUE,
    UN_BIAS,
    UN_DELAY,
    UN_DIST,
    UN_FAIL_TIME,
    UN_FAIL_WHEEL,
    UN_MISALIGN,
    UN_SIZE,
    Layout,
    R,
    V,
    info_blocks,
)
from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.envs.orbit import OrbitSampler
from attitude_gym.envs.step import N_NORMALS, N_UNIFORMS, PARALLEL_MIN_ENVS, U_INERTIA, _initial_states
from attitude_gym.guidance.kinematics import mrp_shadow, mrp_to_dcm
from attitude_gym.guidance.messages import AttGuidMsg
from attitude_gym.guidance.validation import (
    as_bounded_scalar,
    as_finite_scalar,
    as_nonnegative_scalar,
    as_positive_scalar,
    as_vector3,
    check_magnitude,
)

__all__ = ["DEFAULT_INERTIA", "LIMITS", "TERMINATION_HORIZON", "AttitudeCore"]

Array = NDArray[np.float64]

#: Steps of worst-case reward that the terminating step of an episode costs (see the module docstring).
TERMINATION_HORIZON = 10_000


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

    The arguments are ``attitude_gym.envs.config``'s fields, flat (``gym.make(id, dt=0.05)``); a value outside its
    range is a ``ValueError`` naming the argument and the range (``LIMITS``). ``self.config`` holds them grouped
    (``EnvConfig``). The uncertainty options (``attitude_gym.envs.uncertainty`` records what each models) are hidden
    from the controllers: ``envs.base``'s nominal spacecraft keeps the nominal values, and the guidance that builds
    the observation sees only the navigated state, while the reward and ``info["attitude_error_deg"]`` use the true
    one. The error integral (``observe_error_integral``): ``z += sigma_BR dt`` while the attitude error is below
    ``integral_gate_deg`` and the reference valid, ``z = 0`` otherwise, observed as
    ``clip(z / (integral_time tan(gate / 4)), -1, 1)``, so that a policy can remove a steady bias the way integral
    action does, without winding up in a slew.

    Args (generated from ``attitude_gym.envs.config``):
        num_envs: number of spacecraft N, >= 1.
    """

    #: gravitational parameter of the central body [m^3/s^2]; set by the task.
    mu: float
    #: number of task-specific observation entries after the guidance entries.
    extra_obs: int = 0
    #: the task's blocks of the state (from ``TASK``), outputs (from ``OUT_TASK``), constants (from ``CFG_TASK``) and
    #: indices (from ``IX_TASK``), see ``attitude_gym.envs.layout``
    task_state: ClassVar[Layout] = Layout("x", [], start=TASK)
    task_outputs: ClassVar[Layout] = Layout("y", [], start=OUT_TASK)
    task_constants: ClassVar[Layout] = Layout("cfg", [], start=CFG_TASK)
    task_indices: ClassVar[Layout] = Layout("ix", [], start=IX_TASK)
    #: the task's compiled kernels (``attitude_gym.envs.dispatch.TaskKernels``)
    kernels: ClassVar[Any]
    #: the initial orbits; set by the task before ``AttitudeCore.__init__``.
    orbits: OrbitSampler
    #: the step kernel with the core's arrays bound (``dispatch.bind_arrays``); None until the first step
    _step_call: Any = None
    #: ``info(0)`` of a core with N = 1, bound to its arrays (``envs.info.InfoBuilder.bind_one``); None until first used
    _info_call: Any = None

    def __init__(self, num_envs: int, **kwargs: Any) -> None:
        cfg = self.config = EnvConfig.from_kwargs(kwargs)
        sc, rw, ob, un = cfg.spacecraft, cfg.reward, cfg.observation, cfg.uncertainty
        self.actuator_model = act = make_actuator(cfg.actuator.actuator, cfg.actuator.arguments)
        self.actuator = act.name
        self.n_wheels = act.n_wheels
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not 1 <= num_envs <= 2**31 - 1:
            raise ValueError(f"num_envs must be a positive integer (at most 2**31 - 1), got {num_envs!r}.")
        self.num_envs = int(num_envs)
        self.inertia_nominal = check_inertia(sc.inertia, "inertia")
        if self.inertia_nominal.shape != (3, 3):
            raise ValueError(f"inertia must have shape (3, 3), got {self.inertia_nominal.shape}.")
        moments = np.linalg.eigvalsh(self.inertia_nominal)
        lo, hi = LIMITS["inertia"]
        slack = MOMENT_ROUNDOFF * abs(moments[-1])  # eigvalsh's round-off scales with the largest moment, not with each edge
        if not (lo * (1.0 - 1e-9) - slack <= moments[0] and moments[-1] <= hi * (1.0 + 1e-9) + slack):  # round-off passes, NaN fails
            raise ValueError(f"inertia: principal moments must be in [{lo:g}, {hi:g}] kg m^2, got {moments.tolist()}.")
        torque = np.full(3, as_finite_scalar(sc.max_torque, "max_torque")) if np.ndim(sc.max_torque) == 0 else sc.max_torque
        self.max_torque_nominal = as_vector3(torque, "max_torque", batch=False).copy()
        if not np.all((self.max_torque_nominal > 0.0) & (self.max_torque_nominal <= LIMITS["max_torque"])):  # NaN fails
            raise ValueError(f"max_torque must be in (0, {LIMITS['max_torque']:g}] N m on every axis, got {self.max_torque_nominal}.")
        dt_low, dt_high = LIMITS["dt"]
        self.dt = as_bounded_scalar(sc.dt, "dt", dt_low, dt_high, "s")
        self.control_period = as_bounded_scalar(sc.control_period, "control_period", 0.0, LIMITS["control_period"], "s", open_low=True)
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
        self.max_initial_rate = as_bounded_scalar(
            sc.max_initial_rate, "max_initial_rate", 0.0, LIMITS["commanded_rate_dt"] / self.dt, "rad/s"
        )
        self.inertia_randomization = self._fraction(sc.inertia_randomization, "inertia_randomization")
        self.max_torque_randomization = self._fraction(sc.max_torque_randomization, "max_torque_randomization")
        self._check_randomized_inertia_is_physical()
        act.check_spacecraft(self)
        self.disturbance_torque = check_magnitude(
            as_vector3(sc.disturbance_torque, "disturbance_torque", batch=False).copy(), "disturbance_torque", LIMITS["max_torque"], "N m"
        )
        self.disturbance_torque_std = as_bounded_scalar(
            sc.disturbance_torque_std, "disturbance_torque_std", 0.0, LIMITS["max_torque"], "N m"
        )
        if not isinstance(sc.gravity_gradient, bool | np.bool_):
            raise ValueError(f"gravity_gradient must be True or False, got {sc.gravity_gradient!r}.")
        self.gravity_gradient = bool(sc.gravity_gradient)
        self.attitude_weight = as_bounded_scalar(rw.attitude_weight, "attitude_weight", 0.0, LIMITS["weight"])
        self.attitude_exponent = as_positive_scalar(rw.attitude_exponent, "attitude_exponent")
        if not self.attitude_exponent <= 2.0:
            raise ValueError(f"attitude_exponent must be in (0, 2], got {self.attitude_exponent}.")
        self.rate_weight = as_bounded_scalar(rw.rate_weight, "rate_weight", 0.0, LIMITS["weight"])
        self.control_weight = as_bounded_scalar(rw.control_weight, "control_weight", 0.0, LIMITS["weight"])
        self.obs_scaling = ObservationScaling(ob.rate_scale, ob.accel_scale, ob.observation_scaling)
        self.action_rate_weight = as_bounded_scalar(rw.action_rate_weight, "action_rate_weight", 0.0, LIMITS["weight"])
        if not isinstance(ob.observe_action, bool | np.bool_):
            raise ValueError(f"observe_action must be True or False, got {ob.observe_action!r}.")
        self.observe_action = bool(ob.observe_action)
        if not isinstance(ob.observe_error_integral, bool | np.bool_):
            raise ValueError(f"observe_error_integral must be True or False, got {ob.observe_error_integral!r}.")
        self.observe_error_integral = bool(ob.observe_error_integral)
        self.integral_gate = np.deg2rad(as_positive_scalar(ob.integral_gate_deg, "integral_gate_deg"))
        if not self.integral_gate <= np.pi:
            raise ValueError(f"integral_gate_deg must be in (0, 180], got {ob.integral_gate_deg!r}.")
        self.integral_time = as_bounded_scalar(ob.integral_time, "integral_time", 0.0, LIMITS["integral_time"], "s", open_low=True)
        self.uncertainty = _uncertainty.Uncertainty(
            disturbance_torque_randomization=un.disturbance_torque_randomization,
            attitude_noise_deg=un.attitude_noise_deg,
            gyro_noise_std=un.gyro_noise_std,
            gyro_bias_std=un.gyro_bias_std,
            actuator_misalignment_deg=un.actuator_misalignment_deg,
            control_delay=un.control_delay,
            control_delay_max=un.control_delay_max,
            wheel_failure_probability=un.wheel_failure_probability,
            wheel_failure_window=un.wheel_failure_window,
            wheels=act.n_wheels > 0,
            control_period=self.control_period,
        )
        act.check_uncertainty(self)

        self._lay_out()

    def _lay_out(self) -> None:
        """Place the task's and the actuator's blocks in the arrays, pack the constants and indices, pick the kernels."""
        n, act, delay = self.num_envs, self.actuator_model, self.uncertainty.delay
        self._actuator_x = self.task_state.end  # first state column of the actuator's state
        self._delay_x = self._actuator_x + act.state.size  # first state column of the control delay's action buffer
        self._x = np.zeros((n, self._delay_x + ((delay + 1) * self.action_dim if delay else 0)))
        self._actuator_y = self.task_outputs.end  # first output row of the actuator's block
        self._nav_y = self._actuator_y + act.outputs.size  # first output row of the navigation block
        self._y = np.zeros((self._nav_y + NY_SIZE, n))
        self._uncertainty_p = act.parameters.end  # first parameter column of the per-episode uncertainty values
        self._p = np.zeros((n, self._uncertainty_p + UN_SIZE))
        row = self._parameters(self.inertia_nominal, self.max_torque_nominal)
        self._p[:, : row.size] = row
        act.init_parameters(self)
        self._p[:, self._uncertainty_p + UN_MISALIGN : self._uncertainty_p + UN_MISALIGN + 9] = np.eye(3).ravel()
        self._p[:, self._uncertainty_p + UN_FAIL_WHEEL] = -1.0
        self._p[:, self._uncertainty_p + UN_DELAY] = delay  # the largest delay; control_delay_max draws each episode's
        self._keys = np.zeros(n, dtype=np.uint64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._act_obs = 0 if act.obs_block is None else act.outputs.block(act.obs_block).width
        self._obs_actuator = self.obs_dim - self._act_obs if self._act_obs else -1
        self._obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        self._cfg = np.array(self._config() + self.task_constants.pack(self._task_config()), dtype=np.float64)
        self._cfg.flags.writeable = False
        self._ix = np.array(self._indices() + self.task_indices.pack(self._task_indices(), int), dtype=np.int64)
        self._ix.flags.writeable = False
        serial, parallel = self.kernels.step(act.name, act.advance_block)
        self._step_kernel = parallel if n >= PARALLEL_MIN_ENVS else serial
        self._step_call = self._info_call = None  # bound to these arrays on the first step
        self._info_plan = self._plan_info()

    def _config(self) -> list[float]:
        """The constants shared by every task (``layout.CONSTANTS``), the actuator's entries from it."""
        u = self.uncertainty
        return CONSTANTS.pack(
            {
                "dt": self.dt,
                "control_period": self.control_period,
                "mu": self.mu,
                "gravity_gradient": 1.0 if self.gravity_gradient else 0.0,
                "disturbance_torque": self.disturbance_torque,
                "disturbance_torque_std": self.disturbance_torque_std,
                "attitude_weight": self.attitude_weight,
                "rate_weight": self.rate_weight,
                "control_weight": self.control_weight,
                "attitude_exponent": self.attitude_exponent,
                "rate_scale": self.obs_scaling.rate_scale,
                "accel_scale": self.obs_scaling.accel_scale,
                "shared_inertia": 1.0 if self.inertia_randomization == 0.0 else 0.0,
                "action_rate_weight": self.action_rate_weight,
                "integral_gate": self.integral_gate,
                "integral_scale": self.integral_scale,
                "terminal_reward": self.terminal_reward,
                "navigation": 1.0 if u.navigation else 0.0,
                "attitude_noise": u.attitude_noise,
                "gyro_noise": u.gyro_noise,
                "disturbance_episode": 1.0 if u.disturbance_radius > 0.0 else 0.0,
                "delay": (2.0 if u.random_delay else 1.0) if u.delay else 0.0,
                **self.actuator_model.constants(self),
            }
        )

    def _indices(self) -> list[int]:
        """The int64 indices shared by every task (``layout.INDICES``)."""
        act, integral = self.actuator_model, self.error_integral_observation
        return INDICES.pack(
            {
                "substeps": self.n_substeps,
                "obs_mode": self.obs_scaling.mode_index,
                "obs_action": self.obs_scaling.size + self.extra_obs if self.observe_action else -1,
                "obs_integral": integral[0] if integral is not None else -1,
                "obs_actuator": self._obs_actuator,
                "actuator_obs_y": self._actuator_y + (act.outputs[act.obs_block] if act.obs_block is not None else 0),
                "actuator_obs_size": self._act_obs,
                "action_y": self._actuator_y + act.outputs["action"],
                "action_dim": self.action_dim,
                "actuator_x": self._actuator_x,
                "actuator_y": self._actuator_y,
                "delay": self.uncertainty.delay,
                "delay_x": self._delay_x,
                "nav_y": self._nav_y,
                "uncertainty_p": self._uncertainty_p,
            },
            int,
        )

    def _info_layouts(self) -> list[Layout]:
        """The layouts whose info blocks make ``info``, in its order."""
        layouts = [OUTPUTS, STATE]
        if self.uncertainty.navigation:
            layouts.append(Layout("y", NAVIGATION.blocks, start=self._nav_y))
        return [*layouts, Layout("y", self.actuator_model.outputs.blocks, start=self._actuator_y), self.task_outputs]

    def _plan_info(self) -> list[tuple[str, str, int, int, str]]:
        """``(key, array, first index, width, kind)`` of every info entry, from the declared blocks, in ``info``'s order."""
        return [(b.name, array, k, b.width, str(b.info)) for array, b, k in info_blocks(self._info_layouts())]

    def info_entries(self) -> list[tuple[str, str, str]]:
        """``(key, unit, meaning)`` of every ``info`` entry of this configuration, from the declared blocks, in ``info``'s order."""
        return [(b.name, b.unit, b.doc) for _, b, _ in info_blocks(self._info_layouts())]

    # ------------------------------------------------------------------ task hooks
    @abstractmethod
    def _task_config(self) -> dict[str, Any]:
        """The values of the task's constants (``task_constants``), by block name."""

    def _task_indices(self) -> dict[str, Any]:
        """The values of the task's indices (``task_indices``), by block name."""
        return {}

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
        a = self._actuator_y + self.actuator_model.outputs["action"]
        return self._y[a : a + self.action_dim].T

    step_count = property(lambda self: self._steps, doc="Steps since reset, (N,) int64.")
    out_of_range = property(
        lambda self: self._y[OUT_OF_RANGE] > 0.0, doc="Where the last step's rate left the RK4's accurate range (it terminated), (N,) bool."
    )
    noise_keys = property(lambda self: self._keys, doc="Per-spacecraft noise stream keys, (N,) uint64.")
    max_torque = property(lambda self: self._p[:, P_MAX_TORQUE : P_MAX_TORQUE + 3], doc="Per-axis torque limits [N m], (N, 3).")

    @property
    def action_dim(self) -> int:
        """Length of one action (the actuator's)."""
        return self.actuator_model.action_dim

    def __getattr__(self, name: str) -> Any:
        """The actuator's attributes for the core (``core.wheels``, ``core.wheel_speeds``, ...; None for another actuator's)."""
        model = self.__dict__.get("actuator_model")
        if model is None or name.startswith("__"):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        getter = type(model).CORE_ATTRIBUTES.get(name)
        if getter is not None:
            return getter(model, self)
        for cls in ACTUATORS.values():
            if name in cls.CORE_ATTRIBUTES:
                default = cls.CORE_DEFAULTS.get(name)
                return None if default is None else default(self)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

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
        with ``|sigma| > 1`` is stored as its shadow set, the same attitude), and the actuator's options
        (wheels: ``"wheel_speeds"``, ``"failed_wheel"`` and ``"failure_time"``). A rate must be finite and inside the RK4's accurate range,
        ``|omega_BN_B| <= LIMITS["rate_dt"] / dt``; beyond it reset raises ``ValueError`` and changes nothing.
        """
        act = self.actuator_model
        known = {"sigma_BN", "omega_BN_B"} | act.RESET_OPTIONS
        unknown = set(options or {}) - known
        if unknown:
            owners = {o: cls.name for cls in ACTUATORS.values() for o in cls.RESET_OPTIONS if o in unknown}
            hint = "".join(f" ({o!r} needs actuator={name!r})" for o, name in sorted(owners.items()))
            raise ValueError(f"unknown reset options {sorted(unknown)}; the options are {sorted(known)}{hint}.")
        act_options = act.check_options(self, options or {})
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
        for i in idx.tolist():  # only the draws stay in Python: each spacecraft has its own generator
            rng = rngs[i]
            normals[i] = rng.standard_normal(N_NORMALS)
            uniforms[i] = rng.random(N_UNIFORMS)
            self._keys[i] = noise.new_keys(rng)
            act.draw_reset(self, i, rng)  # after the core's draws, which stay the same for every actuator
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
        self._y[self._actuator_y : self._actuator_y + act.outputs.size, idx] = 0.0
        act.reset_state(self, idx, act_options)
        self._obs = self._obs.copy()  # copy on write: the last observation handed out stays as it was
        self.kernels.reset(m, x, self._p, self._y, self._keys, self._steps, self._cfg, self._ix, self._obs)

    def step(self, action: ArrayLike) -> tuple[Array, NDArray[np.bool_]]:
        """Apply normalised torques ``action`` (N, action_dim) for one control period; return (reward, terminated).

        ``reward`` is a view of the core's reward row, valid until the next step (copy it to keep it).
        ``terminated`` is True where the rate left the RK4's accurate range (see the module docstring).
        """
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.num_envs, self.action_dim):
            raise ValueError(f"action must have shape ({self.num_envs}, {self.action_dim}), got {a.shape}.")
        out_of_range = self.step_checked(a)
        terminated = self._y[OUT_OF_RANGE] > 0.0 if out_of_range else np.zeros(self.num_envs, dtype=bool)
        return self._y[REWARD], terminated

    def step_checked(self, action: Array) -> int:
        """``step`` of actions already known to be a float64 array of shape (N, action_dim); how many spacecraft left the range.

        The envs' own step calls this after their checks (the single env reads its reward and flag from the
        outputs itself). A non-finite action is still refused here, by the kernel, before anything changes.
        """
        flags = action.flags
        if not (flags.c_contiguous and flags.aligned):  # the types the kernel is bound for (``_step_owned``)
            action = np.array(action, order="C")
        return self._step_owned(action)

    def _step_owned(self, action: Array) -> int:
        """``step_checked`` of a C-contiguous, aligned float64 array of shape (N, action_dim) (such as a fresh one)."""
        step = self._step_call
        if step is None:  # once per core (and per copy: ``__getstate__`` drops it)
            step = self._step_call = bind_arrays(
                self._step_kernel,
                (self._x, self._p, self._y, self._keys, self._steps, self._cfg, self._ix),
                (np.zeros((self.num_envs, self.action_dim)), self._obs),
            )
        obs = np.empty_like(self._obs)  # every row is written: a fresh array, never one handed out before
        out_of_range: int = step(action, obs)
        if out_of_range < 0:
            raise ValueError("action contains NaN or infinite values; actions must be finite numbers in [-1, 1].")
        self._obs = obs
        return out_of_range

    # ------------------------------------------------------------ observation etc.
    @property
    def obs_dim(self) -> int:
        """Length of one observation."""
        action = self.action_dim if self.observe_action else 0
        return self.obs_scaling.size + self.extra_obs + action + (3 if self.observe_error_integral else 0) + self._act_obs

    @property
    def error_integral_observation(self) -> tuple[int, float] | None:
        """``(index, scale [s])`` of the error integral in the observation, or None when not observed.

        The integral's three entries come last, before the actuator's entries (a wheel env's speeds).

        The one owner of where the integral sits: the step kernel's ``C_OBS_INTEGRAL`` and the
        controllers (through ``envs.base``'s nominal-spacecraft contract) both read it here.
        """
        return (self.obs_dim - 3 - self._act_obs, self.integral_scale) if self.observe_error_integral else None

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

    def info(self, index: int | None = None, mask: NDArray[np.bool_] | None = None) -> dict[str, Any]:
        """Per-spacecraft diagnostics: arrays with leading dimension N, or the values of spacecraft ``index``.

        The entries are the declared info blocks (``attitude_gym.envs.layout``: the shared outputs, the true
        ``sigma_BN`` and ``omega_BN_B``, the navigation block with a navigation option, the actuator's and the task's
        blocks). Every value is a number or a numpy array (as TorchRL and other batching clients need): the guidance
        message is flattened into its four fields ``sigma_BR``, ``omega_BR_B``, ``omega_RN_B``, ``domega_RN_B``
        (``AttGuidMsg.FIELDS``); ``AttGuidMsg.from_info(info)`` gives it back as a message. With ``mask`` (batch info
        only), the entries are followed by ``"_" + key: mask`` for every entry (the vector env's masks).
        """
        if index is not None and index == 0 and self.num_envs == 1:
            return self._info_of_one()
        builder = self._info_functions()
        if index is not None:
            return builder.single(self._y, self._x, index)
        if mask is not None:
            return builder.masked(self._y, self._x, mask)
        return builder.batch(self._y, self._x)  # views of one snapshot of the rows read

    def _info_functions(self) -> InfoBuilder:
        builder = self.__dict__.get("_info_builder")
        if builder is None or builder.plan is not self._info_plan:  # built once per layout (envs.info)
            builder = self._info_builder = InfoBuilder(self._info_plan)
        return builder

    def _info_of_one(self) -> dict[str, Any]:
        """``info(0)`` of a core with N = 1 (the single env's step): one gather from each array, bound once."""
        info = self._info_call
        if info is None:  # once per core (and per copy: ``__getstate__`` drops it)
            info = self._info_call = self._info_functions().bind_one(self._y, self._x)
        return info()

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
        J_inv: Array = np.linalg.inv(J)  # type: ignore[assignment]  # numpy types inv as floating[Any]
        return np.concatenate([J.reshape(-1, 9), J_inv.reshape(-1, 9), max_torque, gyroscopic_coefficient_rows(J, J_inv)], axis=1)

    def _randomize_inertia(self, idx: NDArray[np.intp], u: Array) -> None:
        """Scale the principal moments of spacecraft ``idx`` by U(1 - a, 1 + a) (from their uniform numbers ``u``, (k, 3))."""
        J = _uncertainty.randomized_inertias(self.inertia_nominal, self.inertia_randomization, u)
        rows = self._parameter_rows(J, self._p[idx, P_MAX_TORQUE : P_MAX_TORQUE + 3])
        self._p[idx, : rows.shape[1]] = rows
        self.actuator_model.inertia_changed(self, idx)

    def _draw_episode(self, idx: NDArray[np.intp]) -> None:
        """The per-episode uncertainty values of spacecraft ``idx`` from their new noise keys (``envs.uncertainty``)."""
        u, p, r = self.uncertainty, self._p, self._uncertainty_p
        if u.delay:
            self._x[idx, self._delay_x :] = 0.0  # the delay buffer: zero torque until the first action arrives
        if not idx.size:
            return
        values = u.draw_episode(self._keys[idx], self.n_wheels)
        if "disturbance" in values:
            p[idx, r + UN_DIST : r + UN_DIST + 3] = values["disturbance"]
        if "bias" in values:
            p[idx, r + UN_BIAS : r + UN_BIAS + 3] = values["bias"]
        if "failed_wheel" in values:
            p[idx, r + UN_FAIL_WHEEL] = values["failed_wheel"]
            p[idx, r + UN_FAIL_TIME] = values["failure_time"]
        if "control_delay" in values:
            p[idx, r + UN_DELAY] = values["control_delay"]
        self.actuator_model.start_episode(self, idx, values)

    @property
    def episode_uncertainty(self) -> dict[str, Array]:
        """The TRUE per-episode uncertainty values (copies, for tests and analysis; never for a controller).

        ``disturbance_torque`` (N, 3) [N m], ``gyro_bias`` (N, 3) [rad/s], ``torque_misalignment`` (N, 3, 3) (torque mode;
        the identity without), ``failed_wheel`` (N,) int (-1: none), ``failure_time`` (N,) [s], ``control_delay`` (N,) int
        [control periods] (the episode's: ``control_delay_max`` draws it). The true wheel axes and
        availability are ``wheel_axes`` and ``wheel_available``.
        """
        p, r = self._p, self._uncertainty_p
        return {
            "disturbance_torque": p[:, r + UN_DIST : r + UN_DIST + 3].copy(),
            "gyro_bias": p[:, r + UN_BIAS : r + UN_BIAS + 3].copy(),
            "torque_misalignment": p[:, r + UN_MISALIGN : r + UN_MISALIGN + 9].reshape(-1, 3, 3).copy(),
            "failed_wheel": p[:, r + UN_FAIL_WHEEL].astype(np.int64),
            "failure_time": p[:, r + UN_FAIL_TIME].copy(),
            "control_delay": p[:, r + UN_DELAY].astype(np.int64),
        }

    def __getstate__(self) -> dict[str, Any]:
        """Pickle (and ``copy.deepcopy``) without the kernel and info bound to the arrays (a copy binds its own)."""
        state = dict(self.__dict__)
        state.pop("_step_call", None)
        state.pop("_info_call", None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickle (and ``copy.deepcopy``): the constants and indices stay read-only, as the compiled kernels were specialised for."""
        self.__dict__.update(state)
        self._cfg.flags.writeable = False
        self._ix.flags.writeable = False

    # -------------------------------------------------------------------- rendering
    @property
    def free_axis_B(self) -> Array | None:
        """The body axis (unit, B) about which the task leaves the attitude free, or None: the guidance sets the whole attitude."""
        return None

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


def _generated_signature_and_doc() -> None:
    """``AttitudeCore.__init__``'s signature and its docstring's argument list, from ``attitude_gym.envs.config``."""
    init = AttitudeCore.__init__
    head = [
        inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD),
        inspect.Parameter("num_envs", inspect.Parameter.POSITIONAL_OR_KEYWORD),
    ]
    init.__signature__ = inspect.Signature([*head, *_config.parameters()], return_annotation=None)  # type: ignore[attr-defined]
    AttitudeCore.__doc__ = f"{(AttitudeCore.__doc__ or '').rstrip()}\n{_config.args_doc()}\n"


_generated_signature_and_doc()
