"""The declared env argument: one dataclass field with its default, unit, accepted values, doc and checked range.

``attitude_gym.envs.config`` groups the shared arguments and every actuator (``attitude_gym.envs.wheels``) declares
its own with :func:`arg`; the constructor signature, its docs, ``LIMITS`` and the Limits table are generated from
these fields. A module of its own, so that an actuator's arguments need not import the config (which reads the
actuator registry).
"""

from __future__ import annotations

from dataclasses import field
from typing import Any

import numpy as np

__all__ = ["arg"]


def arg(default: Any, unit: str, accepted: str, doc: str, *, limit: tuple[str, Any] | None = None) -> Any:
    """A config field: ``default``, ``unit`` (``"-"``: none), the ``accepted`` values (text), ``doc``.

    ``limit``: ``(key, bound)`` of ``LIMITS`` that this field's range gives (the core's checks read it there).
    """
    metadata = {"unit": unit, "accepted": accepted, "doc": doc, "limit": limit}
    if isinstance(default, np.ndarray | tuple):
        return field(default_factory=lambda: default, metadata=metadata)
    return field(default=default, metadata=metadata)
