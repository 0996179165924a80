"""The declared array layout (``attitude_gym.envs.layout``) agrees with the kernels, the core's packing and ``info``."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import attitude_gym.envs as envs
from attitude_gym.envs import layout
from attitude_gym.envs.actuators import ACTUATORS, actuator_arguments
from attitude_gym.envs.actuators import wheels as wheel_actuator
from attitude_gym.envs.dynamics import _gyroscopic_coefficients

ENVS = Path(layout.__file__).resolve().parent
SHARED = ("STATE", "OUTPUTS", "NAVIGATION", "PARAMETERS", "UNCERTAINTY_PARAMETERS", "CONSTANTS", "INDICES")
NAV_OPTIONS = {"attitude_noise_deg": 0.1, "gyro_bias_std": 1e-4}


def _offset_names(module: object, layouts: tuple[str, ...]) -> dict[tuple[str, int], list[str]]:
    """``(layout, offset) -> [constant names]`` of the module-level integers that ``module`` takes from ``layouts``."""
    tree = ast.parse(Path(module.__file__).read_text())  # type: ignore[attr-defined]
    names: dict[tuple[str, int], list[str]] = {}
    for node in tree.body:
        if not isinstance(node, ast.Assign):
            continue
        used = {n.id for n in ast.walk(node.value) if isinstance(n, ast.Name)} & set(layouts)
        if len(used) != 1:
            continue
        source = next(iter(used))
        for target in node.targets:
            for t in target.elts if isinstance(target, ast.Tuple) else [target]:
                if isinstance(t, ast.Name) and isinstance(getattr(module, t.id), int):
                    names.setdefault((source, getattr(module, t.id)), []).append(t.id)
    return names


def _kernel_sources() -> str:
    """Every module of ``attitude_gym.envs`` but the declaration itself."""
    return "\n".join(p.read_text() for p in sorted(ENVS.rglob("*.py")) if p.name != "layout.py")


@pytest.mark.parametrize("name", SHARED)
def test_every_shared_block_has_an_offset_that_a_kernel_reads(name: str) -> None:
    lay = getattr(layout, name)
    names, sources = _offset_names(layout, SHARED), _kernel_sources()
    for block in lay.blocks:
        constants = names.get((name, lay[block.name]), [])
        assert constants, f"{name}: block {block.name!r} has no offset constant in envs.layout"
        assert any(re.search(rf"\b{c}\b", sources) for c in constants), f"{name}: no module reads block {block.name!r} ({constants})"


def test_wheel_blocks_have_offsets_that_its_kernel_reads() -> None:
    source = Path(wheel_actuator.__file__).read_text()
    names = _offset_names(wheel_actuator, ("_FIXED", "PER_WHEEL"))
    for lay_name in ("_FIXED", "PER_WHEEL"):
        lay = getattr(wheel_actuator, lay_name)
        for block in lay.blocks:
            constants = names[(lay_name, lay[block.name])]
            kernel = source[source.index("def _fail_wheels") : source.index("def _wheel_uniform")]
            assert any(re.search(rf"\b{c}\b", kernel) for c in constants), f"{lay_name}: the wheel kernels never read {block.name!r}"


def test_layouts_are_contiguous_and_the_tasks_follow_the_shared_blocks() -> None:
    assert layout.STATE.size == layout.TASK and layout.OUTPUTS.size == layout.OUT_TASK
    assert layout.CONSTANTS.size == layout.CFG_TASK and layout.INDICES.size == layout.IX_TASK
    for name in SHARED:
        lay = getattr(layout, name)
        ends = [lay[b.name] + b.width for b in lay.blocks]
        assert [lay[b.name] for b in lay.blocks[1:]] == ends[:-1] and lay.size == ends[-1]
    assert "| 0-2 | sigma_BN | - |" in layout.STATE.table()


def _declared_info(core: object) -> list[str]:
    act = core.actuator_model  # type: ignore[attr-defined]
    lays = [layout.OUTPUTS, layout.STATE]
    if core.uncertainty.navigation:  # type: ignore[attr-defined]
        lays.append(layout.NAVIGATION)
    lays += [act.outputs, core.task_outputs]  # type: ignore[attr-defined]
    return [b.name for lay in lays for b in lay.blocks if b.info is not None]


@pytest.mark.parametrize("env_id", envs.ENV_IDS + envs.WHEEL_ENV_IDS)
@pytest.mark.parametrize("options", [{}, NAV_OPTIONS], ids=["nominal", "navigation"])
def test_info_keys_are_the_declared_info_blocks(env_id: str, options: dict) -> None:
    env = gym.make(env_id, **options)
    _, info = env.reset(seed=0)
    core = env.unwrapped.core
    declared = _declared_info(core)
    assert list(info) == declared
    vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **options)
    _, vinfo = vec.reset(seed=0)
    assert [k for k in vinfo if not k.startswith("_")] == declared
    for key in declared:  # the vector env's sub-env 0 is the single env
        np.testing.assert_array_equal(np.asarray(vinfo[key])[0], np.asarray(info[key]), err_msg=key)
    assert ("sigma_BN_nav" in info) == bool(options)


def test_parameter_columns_are_the_cores_packing() -> None:
    env = gym.make("AttitudeGym/OrbitAxisSpinWheels-v0", inertia_randomization=0.2)
    env.reset(seed=3)
    core = env.unwrapped.core
    J = core.inertia[0]
    J_inv = np.linalg.inv(J)
    p = core._p[0]
    np.testing.assert_array_equal(p[layout.P_INERTIA : layout.P_INERTIA + 9], J.ravel())
    np.testing.assert_array_equal(p[layout.P_INERTIA_INV : layout.P_INERTIA_INV + 9], J_inv.ravel())
    np.testing.assert_array_equal(p[layout.P_MAX_TORQUE : layout.P_MAX_TORQUE + 3], core.max_torque[0])
    G = _gyroscopic_coefficients(tuple(map(tuple, J)), tuple(map(tuple, J_inv)))
    np.testing.assert_array_equal(p[layout.P_GYRO : layout.P_GYRO + 18], G)
    assert core._parameters(J, core.max_torque[0]).size == layout.P_ACTUATOR
    act = core.actuator_model
    assert act.parameters.start == layout.P_ACTUATOR and core._uncertainty_p == act.parameters.end
    assert core._p.shape[1] == act.parameters.end + layout.UN_SIZE
    np.testing.assert_array_equal(core.wheel_axes[0], act.wheels.axes)
    assert core.wheel_available.all()


@pytest.mark.parametrize("actuator", sorted(ACTUATORS))
def test_constants_and_indices_are_packed_from_every_declared_block(actuator: str) -> None:
    core = gym.make("AttitudeGym/OrbitAxisSpin-v0", actuator=actuator, observe_action=True, control_delay=1).unwrapped.core
    assert core._cfg.size == core.task_constants.end and core._ix.size == core.task_indices.end
    assert core._ix.dtype == np.int64 and core._ix[layout.I_ACTION_DIM] == core.action_dim
    assert core._ix[layout.I_DELAY] == 1 and core._cfg[layout.C_DELAY] == 1.0
    assert core._ix[layout.I_OBS_ACTION] == core.obs_scaling.size and core._ix[layout.I_SUBSTEPS] == core.n_substeps


def test_each_actuator_argument_has_one_owner_and_the_envs_accept_it() -> None:
    owners = actuator_arguments()
    assert {name for name, _ in owners.values()} <= set(ACTUATORS)
    params = inspect.signature(envs.OrbitAxisSpinEnv).parameters
    assert set(owners) <= set(params)


@pytest.mark.parametrize(
    ("actuator", "options", "shared"),
    [
        ("torque", {}, True),
        ("torque", {"inertia_randomization": 0.1, "actuator_misalignment_deg": 0.5, "control_delay": 1}, True),
        ("torque", {"max_torque_randomization": 0.1}, False),
        ("wheels", {}, True),
        ("wheels", {"disturbance_torque_randomization": 1e-5, "gyro_bias_std": 1e-5, "control_delay": 1}, True),
        ("wheels", {"inertia_randomization": 0.1}, False),
        ("wheels", {"actuator_misalignment_deg": 0.5}, False),
        ("wheels", {"wheel_failure_probability": 1.0}, False),
    ],
)
def test_shared_actuator_parameters_are_row_0s_bit_for_bit(actuator: str, options: dict, shared: bool) -> None:
    """``C_SHARED_ACTUATOR`` (the step reads row 0) only where every spacecraft's actuator columns equal row 0's exactly."""
    venv = gym.make_vec("AttitudeGym/OrbitAxisSpin-v0", num_envs=7, vectorization_mode="vector_entry_point", actuator=actuator, **options)
    venv.reset(seed=3)
    core = venv.unwrapped.core
    rng = np.random.default_rng(0)
    for t in range(4):
        venv.step(rng.uniform(-1.0, 1.0, venv.action_space.shape))
        core.reset(np.arange(7) % 2 == t % 2, [np.random.default_rng(10 * t + i) for i in range(7)])  # every other one again
    assert core._cfg[layout.C_SHARED_ACTUATOR] == (1.0 if shared else 0.0)
    act = core.actuator_model
    cols = slice(layout.P_MAX_TORQUE, layout.P_MAX_TORQUE + 3) if actuator == "torque" else slice(act.parameters.start, act.parameters.end)
    rows = core._p[:, cols]
    if shared:
        np.testing.assert_array_equal(rows.view(np.int64), np.broadcast_to(rows[0], rows.shape).view(np.int64))


def test_the_delay_constant_says_whether_the_episode_draws_it() -> None:
    """``C_DELAY`` is 2.0 with ``control_delay_max`` (the step reads each episode's delay), 1.0 for a fixed one (``ix[I_DELAY]``)."""
    cases = (({}, 0.0), ({"control_delay": 2}, 1.0), ({"control_delay": 1, "control_delay_max": 1}, 1.0), ({"control_delay_max": 2}, 2.0))
    for kwargs, flag in cases:
        core = gym.make("AttitudeGym/OrbitAxisSpin-v0", **kwargs).unwrapped.core
        assert core._cfg[layout.C_DELAY] == flag, kwargs
        if flag == 1.0:  # every row holds the fixed delay, which the kernel takes from ix
            assert np.all(core._p[:, core._uncertainty_p + layout.UN_DELAY] == core._ix[layout.I_DELAY])
