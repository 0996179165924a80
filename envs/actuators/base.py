"""What an actuator owns: its arguments, action, blocks of the arrays, dynamics kernel, info and nominal contract.

``AttitudeCore`` (``attitude_gym.envs.core``) holds one ``Actuator`` (``core.actuator_model``) and asks it for
everything that depends on how the body is torqued; nothing else in ``attitude_gym.envs`` branches on the
actuator. A new actuator is a subclass in a module of its own and one line in the registry
(``attitude_gym.envs.actuators.ACTUATORS``); ARCHITECTURE.md gives the recipe.
"""

from __future__ import annotations

import dataclasses
import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from attitude_gym.envs.layout import CONSTANTS, P_ACTUATOR, Block, Layout

if TYPE_CHECKING:
    from attitude_gym.envs.core import AttitudeCore

__all__ = ["Actuator"]

Array = NDArray[np.float64]

#: Most observation entries an actuator may have (the width of the constants' ``actuator_obs_scale``).
MAX_OBS = CONSTANTS.block("actuator_obs_scale").width


class Actuator(ABC):
    """One actuator of N spacecraft; subclasses set the class attributes and the hooks they need.

    Its constructor's keyword arguments are env arguments (``gym.make(id, **kwargs)``); ``None`` takes the default.
    """

    #: the value of the env argument ``actuator`` that selects it
    name: ClassVar[str]
    #: the compiled dynamics of a block of spacecraft, ``advance_block(x, p, y, keys, steps, cfg, ix, actions, start,
    #: stop) -> int`` (see ``attitude_gym.envs.dispatch``): clip the actions into its ``action`` output block, set
    #: ``y[R_CTRL]`` (its effort, weighted) and ``y[R_DU]``, integrate, then ``step._advance_orbit_and_time``
    advance_block: ClassVar[Any]
    #: the controller-facing nominal values it offers (``attitude_gym.envs.base``): name -> doc
    NOMINAL: ClassVar[Mapping[str, str]] = {}
    #: attributes it gives the core (``core.wheels``): name -> ``getter(actuator, core)``; another actuator's are None
    CORE_ATTRIBUTES: ClassVar[Mapping[str, Callable[[Any, AttitudeCore], Any]]] = {}
    #: what those attributes are on a core with another actuator (``default(core)``; unlisted: None)
    CORE_DEFAULTS: ClassVar[Mapping[str, Callable[[AttitudeCore], Any]]] = {}
    #: reset options it accepts (``reset(options={...})``) beyond the attitude and rate
    RESET_OPTIONS: ClassVar[frozenset[str]] = frozenset()

    #: number of reaction wheels (0 but for wheel actuators: ``envs.uncertainty``'s wheel failures need wheels)
    n_wheels: int = 0
    #: entries of one action
    action_dim: int
    #: its state columns (from ``ix[I_ACTUATOR_X]``), output rows (from ``ix[I_ACTUATOR_Y]``; one must be ``action``)
    #: and parameter columns (from ``P_ACTUATOR``)
    state: Layout
    outputs: Layout
    parameters: Layout
    #: the output block observed (scaled by ``obs_scales`` and clipped to [-1, 1]) at the end of the observation, or None
    obs_block: str | None = None

    #: its env arguments: a frozen dataclass of ``attitude_gym.envs.config.arg`` fields (default, unit, range, doc)
    Arguments: ClassVar[type]

    @abstractmethod
    def __init__(self, arguments: Any) -> None:
        """The actuator from its checked ``Arguments`` instance."""

    @classmethod
    def arguments(cls) -> list[inspect.Parameter]:
        """Its env arguments as keyword-only parameters with their declared defaults (``AttitudeCore``'s signature)."""
        return [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default) for f in dataclasses.fields(cls.Arguments)]

    def _layouts(self, state: Sequence[Block], outputs: Sequence[Block], parameters: Sequence[Block]) -> None:
        """Declare its blocks (relative to their starts; the parameters from ``P_ACTUATOR``)."""
        self.state, self.outputs = Layout("x", state), Layout("y", outputs)
        self.parameters = Layout("p", parameters, start=P_ACTUATOR)
        assert "action" in self.outputs, f"actuator {self.name!r} declares no 'action' output block"

    @property
    def obs_scales(self) -> Array:
        """The scales of its observation entries (``obs_block``)."""
        return np.zeros(0)

    # ---------------------------------------------------------------- hooks of the core
    def constants(self, core: AttitudeCore) -> dict[str, Any]:
        """Its entries of the constant vector (``layout.CONSTANTS``): the observation scales and the option flags it applies.

        ``shared_actuator`` (1.0: every row of its parameters is row 0's, so the step reads row 0, which stays in
        cache) is 0.0 here; an actuator sets it where its parameters are the same for every spacecraft.
        """
        scales = np.ones(MAX_OBS)
        scales[: self.obs_scales.size] = self.obs_scales
        return {"actuator_obs_scale": scales, "misalignment": 0.0, "failures": 0.0, "shared_actuator": 0.0}

    def check_spacecraft(self, core: AttitudeCore) -> None:
        """Refuse spacecraft arguments it cannot fly (called once the core's arguments are checked)."""
        return None

    def init_parameters(self, core: AttitudeCore) -> None:
        """Fill its parameter columns of every spacecraft with the nominal values."""
        return None

    def check_uncertainty(self, core: AttitudeCore) -> None:
        """Refuse uncertainty options it cannot fly on this spacecraft (called once ``core.uncertainty`` is built)."""
        return None

    def inertia_changed(self, core: AttitudeCore, idx: NDArray[np.intp]) -> None:
        """Spacecraft ``idx`` (k,) have a new inertia (``core._randomize_inertia``): update what depends on it."""
        return None

    def draw_reset(self, core: AttitudeCore, i: int, rng: np.random.Generator) -> None:
        """Draw spacecraft ``i``'s actuator state from its generator (after the core's own draws)."""
        return None

    def start_episode(self, core: AttitudeCore, idx: NDArray[np.intp], values: Mapping[str, Array]) -> None:
        """The per-episode uncertainty values ``values`` (``Uncertainty.draw_episode``) of spacecraft ``idx``."""
        return None

    def check_options(self, core: AttitudeCore, options: Mapping[str, Any]) -> dict[str, Any]:
        """Its reset options (``RESET_OPTIONS``) checked, before reset changes anything; ``ValueError`` naming a bad one."""
        return {}

    def reset_state(self, core: AttitudeCore, idx: NDArray[np.intp], options: Mapping[str, Any]) -> None:
        """Its state and output rows of spacecraft ``idx`` from its checked options, before the guidance is evaluated.

        The core has zeroed its output rows of ``idx``.
        """
        return None

    # ------------------------------------------------------------------------ what it offers
    def nominal(self, core: AttitudeCore) -> dict[str, Any]:
        """The values of ``NOMINAL`` for a controller: what it may assume (never the randomised, true ones)."""
        return {}

    @abstractmethod
    def effort(self, info: Mapping[str, Array], control_period: float) -> Array:
        """Control effort [N m s] of a rollout's info arrays (steps, N, ...), summed over the steps: (N,)."""
