"""Guidance messages, mirroring Basilisk's ``AttRefMsgPayload`` and ``AttGuidMsgPayload``.

Each field is a float64 array of shape ``(3,)`` for one spacecraft or ``(N, 3)``
for a batch of ``N``; all fields of one message share that shape. Construction
converts and checks the fields (``ValueError`` on wrong shapes or non-finite
values), so a message that exists is well formed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from attitude_gym.guidance.validation import as_vector3

__all__ = ["AttGuidMsg", "AttRefMsg"]

Array = NDArray[np.float64]


class _Message:
    """Shared construction checks and batch helpers of the message dataclasses."""

    def __post_init__(self) -> None:
        shape = None
        for f in fields(self):  # type: ignore[arg-type]
            arr = as_vector3(getattr(self, f.name), f"{type(self).__name__}.{f.name}")
            if shape is None:
                shape = arr.shape
            elif arr.shape != shape:
                raise ValueError(
                    f"{type(self).__name__}.{f.name} has shape {arr.shape} but the other fields "
                    f"have shape {shape}; all fields must be (3,) or all (N, 3) with the same N."
                )
            object.__setattr__(self, f.name, arr)

    @classmethod
    def _trusted(cls, *arrays: Array):
        """Build from float64 arrays already checked by the caller (skips the checks; a hot path of the envs)."""
        msg = object.__new__(cls)
        names = cls.__dict__.get("_names")
        if names is None:
            names = tuple(f.name for f in fields(cls))  # type: ignore[arg-type]
            cls._names = names  # type: ignore[attr-defined]
        if len(arrays) != len(names):
            raise TypeError(f"{cls.__name__} has {len(names)} fields, got {len(arrays)} arrays.")
        msg.__dict__.update(zip(names, arrays, strict=True))
        return msg

    @property
    def batch_size(self) -> int | None:
        """``N`` for a batched message, ``None`` for a single one."""
        first = getattr(self, fields(self)[0].name)  # type: ignore[arg-type]
        return None if first.ndim == 1 else first.shape[0]

    def __getitem__(self, index: int | slice | ArrayLike):
        """Select spacecraft of a batched message (``msg[i]``, ``msg[mask]``)."""
        if self.batch_size is None:
            raise TypeError(f"{type(self).__name__} holds one spacecraft and cannot be indexed.")
        return type(self)(*(getattr(self, f.name)[index] for f in fields(self)))  # type: ignore[arg-type]

    def copy(self):
        """A deep copy (the arrays are copied)."""
        return type(self)(*(getattr(self, f.name).copy() for f in fields(self)))  # type: ignore[arg-type]

    def __eq__(self, other: object) -> bool:
        """Exact field-wise equality (the arrays compared with ``np.array_equal``)."""
        if type(other) is not type(self):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))  # type: ignore[arg-type]

    __hash__ = None  # type: ignore[assignment]  (mutable arrays)

    def allclose(self, other: _Message, atol: float = 1e-12, rtol: float = 0.0) -> bool:
        """Field-wise ``np.allclose`` against another message of the same type."""
        if type(other) is not type(self):
            return False
        return all(
            np.allclose(getattr(self, f.name), getattr(other, f.name), atol=atol, rtol=rtol)
            for f in fields(self)  # type: ignore[arg-type]
        )


@dataclass(frozen=True, eq=False)
class AttRefMsg(_Message):
    """Attitude reference of a frame R relative to the inertial frame N.

    Attributes:
        sigma_RN: MRP of R relative to N [-].
        omega_RN_N: angular velocity of R relative to N, N components [rad/s].
        domega_RN_N: inertial derivative of ``omega_RN``, N components [rad/s^2].
    """

    sigma_RN: Array
    omega_RN_N: Array
    domega_RN_N: Array


@dataclass(frozen=True, eq=False)
class AttGuidMsg(_Message):
    """Attitude tracking error of the body frame B relative to a reference frame R.

    Attributes:
        sigma_BR: MRP of B relative to R, ``|sigma_BR| <= 1`` [-].
        omega_BR_B: angular velocity of B relative to R, B components [rad/s].
        omega_RN_B: angular velocity of R relative to N, B components [rad/s].
        domega_RN_B: inertial derivative of ``omega_RN``, B components [rad/s^2].
    """

    sigma_BR: Array
    omega_BR_B: Array
    omega_RN_B: Array
    domega_RN_B: Array

    #: the field names, also the keys of the message in an env's ``info`` dict
    FIELDS: ClassVar[tuple[str, ...]] = ("sigma_BR", "omega_BR_B", "omega_RN_B", "domega_RN_B")

    @classmethod
    def from_info(cls, info: Mapping[str, Any]) -> AttGuidMsg:
        """The guidance message of an AttitudeGym env's ``info`` (single: fields (3,); vector env: (N, 3)).

        The env flattens the message into the info keys ``FIELDS`` (so that every info value is an array);
        this reassembles it, checked (``ValueError`` if a key is missing or a field is malformed).
        """
        missing = [name for name in cls.FIELDS if name not in info]
        if missing:
            raise ValueError(f"info has no {missing}: give the info dict of an AttitudeGym env's reset() or step().")
        return cls(*(info[name] for name in cls.FIELDS))
