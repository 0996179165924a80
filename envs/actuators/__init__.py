"""The actuators of the envs and their registry: ``gym.make(id, actuator=name, **its arguments)``.

* ``"torque"`` (``attitude_gym.envs.actuators.torque``): an ideal commanded body torque;
* ``"wheels"`` (``attitude_gym.envs.actuators.wheels``): reaction wheels, one motor torque per wheel.

A new actuator is a module with an ``Actuator`` subclass (``attitude_gym.envs.actuators.base``) and one entry in
``ACTUATORS``; the core, the step loop (``attitude_gym.envs.dispatch``), the env signatures and the nominal
contract (``attitude_gym.envs.base``) take it from here.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

from attitude_gym.envs.actuators.base import Actuator
from attitude_gym.envs.actuators.torque import TorqueActuator
from attitude_gym.envs.actuators.wheels import WheelActuator

__all__ = ["ACTUATORS", "Actuator", "actuator_arguments", "make_actuator"]

#: The registry: the ``actuator`` argument's values and their classes.
ACTUATORS: dict[str, type[Actuator]] = {cls.name: cls for cls in (TorqueActuator, WheelActuator)}


def actuator_arguments() -> dict[str, tuple[str, inspect.Parameter]]:
    """Every registered actuator's env arguments: name -> (the actuator that owns it, its parameter)."""
    return {p.name: (name, p) for name, cls in ACTUATORS.items() for p in cls.arguments()}


def make_actuator(actuator: object, kwargs: Mapping[str, Any]) -> Actuator:
    """The actuator named ``actuator`` built from its arguments in ``kwargs``.

    ``ValueError`` for an unknown name, or for another actuator's argument given (not None): it would be ignored.
    """
    if not isinstance(actuator, str) or actuator not in ACTUATORS:
        raise ValueError(f"actuator must be one of {tuple(ACTUATORS)}, got {actuator!r}.")
    owners = actuator_arguments()
    foreign = sorted(k for k, v in kwargs.items() if v is not None and owners[k][0] != actuator)
    if foreign:
        owner = owners[foreign[0]][0]
        raise ValueError(f"{', '.join(foreign)} only apply with actuator={owner!r}; drop them or pass actuator={owner!r}.")
    cls = ACTUATORS[actuator]
    return cls(cls.Arguments(**{k: v for k, v in kwargs.items() if owners[k][0] == actuator}))
