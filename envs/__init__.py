"""Gymnasium environments for spacecraft attitude control on Basilisk's flight guidance.

Importing this package registers:

* ``AttitudeGym/OrbitAxisSpin-v0``: put a body axis on an orbit-frame axis and spin about it.
* ``AttitudeGym/OpNavPoint-v0``: point a camera at a planet heading from optical navigation.
* ``AttitudeGym/OpNavSearch-v0``: the same with a 40 deg field of view, so the planet must be found.
* ``AttitudeGym/OrbitAxisSpinWheels-v0`` and ``AttitudeGym/OpNavPointWheels-v0``: the first two tasks on reaction
  wheels (``actuator="wheels"``, the default 4-wheel pyramid of ``envs.wheels``); every id takes the option.

Each has a native vector env: ``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``.
In a process that never imports this package (a ``SubprocVecEnv`` or RLlib worker), the id
``"attitude_gym.envs:AttitudeGym/OrbitAxisSpin-v0"`` imports it first.

Importing also starts numba's compiler (about 0.5 s, once per process: its registries and the BLAS
lookup), which the first kernel call would otherwise do. Worker processes forked after the import
(``SubprocVecEnv`` with ``fork``, or with ``forkserver`` when the main script imports ``envs``) then
inherit it instead of each paying it: ``bench/subproc_startup.py`` measures it.
"""

from typing import Any

from gymnasium.envs.registration import register, registry

from attitude_gym.envs.opnav_point_env import OpNavPointEnv, OpNavPointVectorEnv
from attitude_gym.envs.orbit_axis_spin_env import OrbitAxisSpinEnv, OrbitAxisSpinVectorEnv
from attitude_gym.guidance.kinematics import _dot

__all__ = ["ENV_IDS", "WHEEL_ENV_IDS", "OpNavPointEnv", "OpNavPointVectorEnv", "OrbitAxisSpinEnv", "OrbitAxisSpinVectorEnv"]


def __getattr__(name: str):
    """``envs.sb3`` without importing it: imported (with Stable-Baselines3) when first used, not at ``import attitude_gym.envs``."""
    if name == "sb3":
        import importlib

        return importlib.import_module("attitude_gym.envs.sb3")
    raise AttributeError(f"module 'attitude_gym.envs' has no attribute {name!r}")


#: the registered environment ids
ENV_IDS = ("AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0", "AttitudeGym/OpNavSearch-v0")
#: the registered ids of the tasks on reaction wheels (the first two of ``ENV_IDS`` with ``actuator="wheels"``)
WHEEL_ENV_IDS = ("AttitudeGym/OrbitAxisSpinWheels-v0", "AttitudeGym/OpNavPointWheels-v0")

_SPECS: dict[str, tuple[str, str, int, dict[str, Any]]] = {
    "AttitudeGym/OrbitAxisSpin-v0": ("attitude_gym.envs:OrbitAxisSpinEnv", "attitude_gym.envs:OrbitAxisSpinVectorEnv", 300, {}),
    "AttitudeGym/OpNavPoint-v0": ("attitude_gym.envs:OpNavPointEnv", "attitude_gym.envs:OpNavPointVectorEnv", 300, {}),
    "AttitudeGym/OpNavSearch-v0": (
        "attitude_gym.envs:OpNavPointEnv",
        "attitude_gym.envs:OpNavPointVectorEnv",
        600,
        {"fov_deg": 40.0, "search_pattern": "spiral"},
    ),
    "AttitudeGym/OrbitAxisSpinWheels-v0": (
        "attitude_gym.envs:OrbitAxisSpinEnv",
        "attitude_gym.envs:OrbitAxisSpinVectorEnv",
        300,
        {"actuator": "wheels"},
    ),
    "AttitudeGym/OpNavPointWheels-v0": (
        "attitude_gym.envs:OpNavPointEnv",
        "attitude_gym.envs:OpNavPointVectorEnv",
        300,
        {"actuator": "wheels"},
    ),
}

_dot((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # the first kernel call of a process initialises numba's CPU target

# order_enforce=False: the envs raise envs.base.ResetNeeded themselves on a step or render before reset, so gym.make
# adds TimeLimit and PassiveEnvChecker but not OrderEnforcing (the same check, a wrapper call more per step).
for _id, (_entry, _vector_entry, _steps, _kwargs) in _SPECS.items():
    if _id not in registry:
        register(
            id=_id, entry_point=_entry, vector_entry_point=_vector_entry, max_episode_steps=_steps, kwargs=_kwargs, order_enforce=False
        )
