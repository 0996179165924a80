"""Attitude guidance after Basilisk's flight algorithms: numpy functions on one spacecraft or a batch, with numba kernels for the envs.

Modules, one concept each:

* :mod:`guidance.kinematics`: MRP, DCM, PRV and Euler-parameter kinematics (Schaub and Junkins).
* :mod:`guidance.messages`: ``AttRefMsg`` and ``AttGuidMsg``, Basilisk's guidance payloads.
* :mod:`guidance.orbit_frames`: Hill and velocity orbit frames (``hill_point``, ``velocity_point``).
* :mod:`guidance.tracking_error`: ``attitude_tracking_error`` of the body relative to a reference.
* :mod:`guidance.opnav_point`: ``OpNavPoint``, camera pointing at an optical-navigation heading.
* :mod:`guidance.orbit_axis_spin`: ``OrbitAxisSpin``, spin about an orbit-frame axis.
* :mod:`guidance.search_scan`: ``SpiralScan``, the spiral search of a lost planet (the OpNavSearch task).

Every function takes one spacecraft, ``(3,)``, or a batch, ``(N, 3)``.
"""

from attitude_gym.guidance.messages import AttGuidMsg, AttRefMsg
from attitude_gym.guidance.opnav_point import OpNavPoint
from attitude_gym.guidance.orbit_axis_spin import OrbitAxisSpin
from attitude_gym.guidance.orbit_frames import hill_point, velocity_point
from attitude_gym.guidance.tracking_error import attitude_tracking_error

__all__ = [
    "AttGuidMsg",
    "AttRefMsg",
    "OpNavPoint",
    "OrbitAxisSpin",
    "attitude_tracking_error",
    "hill_point",
    "velocity_point",
]
