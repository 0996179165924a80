"""Number checks shared by the controllers' settings (``agents.control``) and the run settings (``agents.runs``)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["is_finite_number"]


def is_finite_number(value: Any) -> bool:
    """``value`` is a finite real number; an int too large for a float is not (no OverflowError)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False
