"""Input checks shared by the guidance, dynamics and env modules.

Every public entry point turns user input into float64 arrays here, so that bad
input fails early with a ``ValueError`` that names the argument and says what was
expected, instead of a silent NaN or a crash deep inside a kernel.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_axis_index",
    "as_bounded_scalar",
    "as_finite_scalar",
    "as_matrix33",
    "as_nonnegative_scalar",
    "as_positive_scalar",
    "as_real_array",
    "as_vector3",
    "check_magnitude",
]


def _finite_or_raise(arr: NDArray[np.float64], name: str) -> None:
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = f" at index {tuple(int(i) for i in bad)}" if arr.ndim else ""
        raise ValueError(f"{name} must be finite, got a NaN or infinite value{where}.")


def _no_strings(x: object, name: str, what: str) -> None:
    """Refuse text where numbers are expected (numpy would silently parse ``"0.05"``)."""
    if isinstance(x, np.ndarray) and x.dtype.kind in "biuf":
        return  # the common case, at no cost
    if isinstance(x, str | bytes) or np.asarray(x).dtype.kind in "US":
        raise ValueError(f"{name} must be {what} of numbers, not text, got {x!r}.")


def _leaves(x: object) -> list[object]:
    """The scalars of a nested sequence (a numpy array's are the array itself: its dtype says what they are)."""
    if isinstance(x, list | tuple):
        return [leaf for item in x for leaf in _leaves(item)]
    return [x]


def as_real_array(x: object, name: str, what: str) -> NDArray[np.float64]:
    """``x`` as a float64 array, refusing what ``as_finite_scalar`` refuses of a scalar.

    Text, bools and complex numbers are a ``ValueError`` naming ``name`` (numpy would parse ``"1e-3"``, turn
    ``True`` into 1.0 and drop an imaginary part with only a warning); so is a Python int beyond float64's range
    (numpy's ``OverflowError``). ``what`` describes the expected value, e.g. ``"a number or a sequence of 4 numbers
    [kg m^2]"``. Shape and range are the caller's to check; a ragged or otherwise unparsable value is a ``TypeError``.
    """
    for leaf in _leaves(x):
        kind = leaf.dtype.kind if isinstance(leaf, np.ndarray | np.generic) else None
        if isinstance(leaf, bool | str | bytes | complex) or kind in ("b", "U", "S", "c"):
            raise ValueError(f"{name} must be {what}, real numbers only (no text, bools or complex numbers), got {x!r}.")
        if isinstance(leaf, np.ndarray) and kind == "O":
            as_real_array(leaf.tolist(), name, what)
    try:
        return np.array(x, dtype=np.float64)
    except OverflowError as exc:  # a Python int beyond float64's range, e.g. 10**400
        raise ValueError(f"{name} must be {what} within float64's range (|x| < 1.8e308), got an integer too large for a float.") from exc
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be {what}, got {x!r}.") from None


def as_vector3(x: ArrayLike, name: str, *, batch: bool = True) -> NDArray[np.float64]:
    """Return ``x`` as a float64 array of shape ``(3,)`` or, if ``batch``, ``(N, 3)``.

    Raises ``ValueError`` naming ``name`` on a wrong shape, text, or a non-finite entry.
    """
    _no_strings(x, name, "an array")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except OverflowError as exc:  # a Python int beyond float64's range, e.g. 10**400
        raise ValueError(f"{name} must be an array of finite numbers within float64's range (|x| < 1.8e308), got {x!r}.") from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be an array of numbers with shape (3,), got {x!r}.") from exc
    ok = arr.shape == (3,) or (batch and arr.ndim == 2 and arr.shape[1] == 3)
    if not ok:
        expected = "(3,) or (N, 3)" if batch else "(3,)"
        raise ValueError(f"{name} must have shape {expected}, got shape {arr.shape}.")
    _finite_or_raise(arr, name)
    return arr


def as_matrix33(x: ArrayLike, name: str, *, batch: bool = True) -> NDArray[np.float64]:
    """Return ``x`` as a float64 array of shape ``(3, 3)`` or, if ``batch``, ``(N, 3, 3)``."""
    _no_strings(x, name, "a 3x3 array")
    try:
        arr = np.asarray(x, dtype=np.float64)
    except OverflowError as exc:
        raise ValueError(f"{name} must be a 3x3 array of finite numbers within float64's range (|x| < 1.8e308), got {x!r}.") from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a 3x3 array of numbers, got {x!r}.") from exc
    ok = arr.shape == (3, 3) or (batch and arr.ndim == 3 and arr.shape[1:] == (3, 3))
    if not ok:
        expected = "(3, 3) or (N, 3, 3)" if batch else "(3, 3)"
        raise ValueError(f"{name} must have shape {expected}, got shape {arr.shape}.")
    _finite_or_raise(arr, name)
    return arr


def as_axis_index(x: object, name: str) -> int:
    """Return ``x`` as an axis index in {0, 1, 2}; bools and non-integers are refused."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise ValueError(f"{name} must be an integer axis index 0, 1 or 2, got {x!r}.")
    if not 0 <= int(x) <= 2:
        raise ValueError(f"{name} must be an axis index 0, 1 or 2, got {int(x)}.")
    return int(x)


def as_finite_scalar(x: object, name: str) -> float:
    """Return ``x`` as a finite Python float (numbers only: bools and strings are refused)."""
    if isinstance(x, bool | str | bytes):
        raise ValueError(f"{name} must be a real number, got {x!r}.")
    try:
        value = float(x)  # type: ignore[arg-type]
    except OverflowError as exc:  # a Python int beyond float64's range, e.g. 10**400
        raise ValueError(
            f"{name} must be a finite number within float64's range (|x| < 1.8e308), got an integer too large for a float."
        ) from exc
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {x!r}.") from exc
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}.")
    return value


def as_positive_scalar(x: object, name: str) -> float:
    """Return ``x`` as a finite float > 0."""
    value = as_finite_scalar(x, name)
    if not value > 0.0:
        raise ValueError(f"{name} must be positive, got {value}.")
    return value


def as_nonnegative_scalar(x: object, name: str) -> float:
    """Return ``x`` as a finite float >= 0."""
    value = as_finite_scalar(x, name)
    if not value >= 0.0:
        raise ValueError(f"{name} must be non-negative, got {value}.")
    return value


def as_bounded_scalar(x: object, name: str, low: float, high: float, unit: str = "", *, open_low: bool = False) -> float:
    """Return ``x`` as a float in ``[low, high]`` (``(low, high]`` if ``open_low``); the message gives the range and unit."""
    value = as_finite_scalar(x, name)
    if not (low <= value <= high) or (open_low and value == low):  # written so that a NaN fails
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low:g}, {high:g}]{' ' + unit if unit else ''}, got {value:g}.")
    return value


def check_magnitude(arr: NDArray[np.float64], name: str, high: float, unit: str = "") -> NDArray[np.float64]:
    """Raise unless every entry of ``arr`` has ``|entry| <= high``; return ``arr``."""
    if not np.all(np.abs(arr) <= high):  # written so that a NaN fails
        raise ValueError(f"{name} must have entries of at most {high:g}{' ' + unit if unit else ''} in magnitude, got {arr.tolist()}.")
    return arr
