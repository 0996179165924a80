"""Properties of the wheel-aware classical controllers (no Basilisk): the torque-mode laws as a limit, rwMotorTorque's
minimum-norm map, the inertia a wheel env's law assumes, and ``from_env`` against the wheel env's documented interface."""

from __future__ import annotations

import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray
from attitude_gym.envs.observation import ObservationScaling
from attitude_gym.guidance.messages import AttGuidMsg


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _inertia(rng):
    return (q := _rotation(rng)) @ np.diag(rng.uniform(5.0, 10.0, 3)) @ q.T


def _pyramid(elevation_deg=30.0):
    e, az = math.radians(elevation_deg), np.radians([45.0, 135.0, 225.0, 315.0])
    return np.stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.full(4, np.sin(e))], axis=1)


def _guid(rng, n=None):
    shape = (3,) if n is None else (n, 3)
    sigma = rng.normal(size=shape)
    sigma *= rng.uniform(0.0, 1.0, shape[:-1])[..., None] / np.linalg.norm(sigma, axis=-1, keepdims=True)
    return AttGuidMsg(sigma, rng.normal(size=shape) * 0.05, rng.normal(size=shape) * 0.02, rng.normal(size=shape) * 1e-3)


def _wheels(rng, axes=None, **kwargs):
    axes = _pyramid() @ _rotation(rng).T if axes is None else axes
    return WheelArray(axes, rng.uniform(0.01, 0.1, len(axes)), **kwargs)


# ------------------------------------------------------------------ the torque-mode laws as a limit
def test_wheel_laws_reduce_to_the_torque_laws_when_the_wheels_hold_no_momentum():
    """Wheels at rest in N (Omega_i = -g_i . omega_BN_B) or all unavailable: the torque-mode torque, bit for bit."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        inertia, guid = _inertia(rng), _guid(rng, 4)
        wheels = _wheels(rng)
        omega = guid.omega_BR_B + guid.omega_RN_B
        at_rest = -(omega @ wheels.axes.T)
        off = WheelArray(wheels.axes, wheels.inertia, available=np.zeros(4, dtype=bool))
        K, P, Ki, int_sigma = rng.uniform(0.1, 10.0), rng.uniform(0.5, 50.0), rng.uniform(0.0, 0.1), rng.normal(size=(4, 3))
        for law_type in (0, 1):
            pd = MRPFeedback(K, P, inertia, Ki=Ki, control_law_type=law_type)
            expected = pd.torque(guid, int_sigma)
            for w, speeds in ((wheels, at_rest), (off, rng.normal(size=(4, 4)) * 100.0)):
                pd_w = MRPFeedback(K, P, inertia, Ki=Ki, control_law_type=law_type, wheels=w)
                np.testing.assert_array_equal(pd_w.torque(guid, int_sigma, speeds), expected)
        gains = {"K3": 0.5, "Ki": 1.0, "integral_limit": 0.05, "dt": 0.5}
        steer, steer_w = MRPSteering(0.3, 0.05, 20.0, inertia, **gains), MRPSteering(0.3, 0.05, 20.0, inertia, wheels=wheels, **gains)
        for _ in range(3):
            guid = _guid(rng, 4)
            speeds = -((guid.omega_BR_B + guid.omega_RN_B) @ wheels.axes.T)
            np.testing.assert_array_equal(steer_w.torque(guid, speeds), steer.torque(guid))
    # and with momentum in the wheels the torque does change
    busy = MRPFeedback(K, P, inertia, wheels=wheels)
    assert np.abs(busy.torque(guid, None, np.full((4, 4), 100.0)) - MRPFeedback(K, P, inertia).torque(guid)).max() > 1e-3


# ------------------------------------------------------------------ rwMotorTorque
@pytest.mark.parametrize("layout", ["orthogonal", "pyramid", "random"])
def test_motor_torques_reproduce_the_request_on_the_control_axes_with_minimum_norm(layout):
    rng = np.random.default_rng(["orthogonal", "pyramid", "random"].index(layout))
    for _ in range(30):
        axes = {"orthogonal": np.eye(3), "pyramid": _pyramid(rng.uniform(20, 60)) @ _rotation(rng).T}.get(layout)
        if axes is None:
            axes = rng.normal(size=(rng.integers(3, 7), 3))
        wheels = WheelArray(axes, 0.05)
        k = int(rng.integers(1, 4))
        C = _rotation(rng)[:k]
        G = wheels.axes
        if np.linalg.cond(C @ G.T @ G @ C.T) > 1e6:
            continue
        law = RWMotorTorque(wheels, C)
        L = rng.normal(size=(5, 3))
        u = law.motor_torque(L)
        # the wheels exert -sum u_i g_i on the body: the request, on the control axes
        np.testing.assert_allclose(law.body_torque(u) @ C.T, L @ C.T, rtol=0, atol=1e-12 * np.abs(L).max())
        # minimum norm: the pseudo-inverse solution, and orthogonal to every motor torque that exerts nothing on C
        np.testing.assert_allclose(u, -(L @ C.T) @ np.linalg.pinv(C @ G.T).T, rtol=0, atol=1e-12 * np.abs(u).max())
        null = np.linalg.svd(C @ G.T)[2][k:]  # motor torques with no effect on the control axes
        assert np.abs(u @ null.T).max(initial=0.0) <= 1e-12 * np.abs(u).max()
        if k == 3 and len(G) == 3:  # square: the unique solution
            np.testing.assert_allclose(u @ G, -L, rtol=0, atol=1e-12 * np.abs(L).max())


def test_rw_motor_torque_availability_and_its_errors():
    wheels = WheelArray(_pyramid(), 0.05, max_torque=0.1, available=[True, False, True, True])
    law = RWMotorTorque(wheels)
    L = np.array([0.01, -0.02, 0.005])
    u = law.motor_torque(L)
    assert u[1] == 0.0
    np.testing.assert_allclose(law.body_torque(u), L, atol=1e-15)  # three wheels left still span the body
    big = 1e3 * L  # every available wheel beyond its limit: the action saturates at +-1
    np.testing.assert_array_equal(law.action(big), np.sign(law.motor_torque(big)).astype(np.float32))
    np.testing.assert_array_equal(law.action(L), (law.motor_torque(L) / 0.1).astype(np.float32))
    # fewer wheels than control axes: Basilisk's zero torques; wheels that cannot span the axes: refused
    np.testing.assert_array_equal(RWMotorTorque(WheelArray(np.eye(3), 0.05, available=[1, 1, 0])).motor_torque(L), np.zeros(3))
    with pytest.raises(ValueError, match="do not span"):
        RWMotorTorque(WheelArray([[1, 0, 0], [2, 0, 0], [0, 1, 0]], 0.05))
    for bad, match in (
        ({"axes": np.eye(3)[:, :2], "inertia": 0.05}, "shape \\(N, 3\\)"),
        ({"axes": [[1, 0, 0], [0, 0, 0]], "inertia": 0.05}, "nonzero"),
        ({"axes": np.eye(3), "inertia": [0.05, -1.0, 0.05]}, "wheel_inertia"),
        ({"axes": np.eye(3), "inertia": 0.05, "max_torque": [0.1, 0.1]}, "wheel_max_torque"),
        ({"axes": np.eye(3), "inertia": 0.05, "available": [1, 2, 0]}, "wheel_available"),
        ({"axes": np.eye(3), "inertia": 0.05, "speed_observation": (-1, 1.0)}, "index"),
    ):
        with pytest.raises(ValueError, match=match):
            WheelArray(**bad)
    with pytest.raises(ValueError, match="control_axes"):
        RWMotorTorque(wheels, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="wheel_speeds"):
        MRPFeedback(1.0, 1.0, np.eye(3), wheels=wheels).torque(AttGuidMsg(*np.zeros((4, 3))), None, np.zeros(3))
    with pytest.raises(ValueError, match="wheel_speeds"):
        MRPSteering(1.0, 0.1, 1.0, np.eye(3), wheels=wheels).torque(AttGuidMsg(*np.zeros((4, 3))))


# ------------------------------------------------------------------ the inertia decision
def test_from_env_inertia_gives_the_true_momentum_and_the_exact_closed_loop():
    """With [I] = [I_env] - sum Js g g^T the law's momentum is the env's H = [I_env] omega + sum Js Omega g, and on the
    wheel equations of motion the PD law gives Schaub's closed loop [I] (d/dt_B omega_BR) = -omega_BR x H - K sigma - P omega_BR."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        I_env = _inertia(rng)
        wheels = _wheels(rng, max_torque=1.0, speed_observation=(12, 600.0))
        env = _stub_env(I_env, wheels)
        pd = MRPFeedback.from_env(env, K=rng.uniform(0.1, 5.0), P=rng.uniform(1.0, 20.0))
        np.testing.assert_allclose(pd.inertia, I_env - (wheels.axes.T * wheels.inertia) @ wheels.axes, atol=1e-15)
        guid, Omega = _guid(rng), rng.uniform(-300.0, 300.0, 4)
        omega = guid.omega_BR_B + guid.omega_RN_B
        H_true = I_env @ omega + (wheels.inertia * Omega) @ wheels.axes
        H = pd.momentum(omega, Omega)
        np.testing.assert_allclose(H, H_true, rtol=0, atol=1e-13 * np.abs(H_true).max())
        # the wheel equations of motion (Basilisk's BalancedWheels back-substitution):
        # ([I_env] - sum Js g g^T) omega_dot = -omega x [I_env] omega - sum Js Omega omega x g - sum u g
        u = pd.motor_torque(guid, Omega)
        I_rw = I_env - (wheels.axes.T * wheels.inertia) @ wheels.axes
        rhs = -np.cross(omega, I_env @ omega) - np.cross(omega, (wheels.inertia * Omega) @ wheels.axes) - u @ wheels.axes
        omega_dot = np.linalg.solve(I_rw, rhs)
        d_omega_BR = omega_dot - guid.domega_RN_B + np.cross(omega, guid.omega_RN_B)  # the B-frame derivative
        closed = I_rw @ d_omega_BR + np.cross(guid.omega_BR_B, H_true) + pd.K * guid.sigma_BR + pd.P * guid.omega_BR_B
        np.testing.assert_allclose(closed, 0.0, atol=1e-12 * max(1.0, np.abs(rhs).max()))
        # the env's whole inertia in the law would not close it
        wrong = MRPFeedback(pd.K, pd.P, I_env, wheels=wheels)
        assert np.abs(wrong.momentum(omega, Omega) - H_true).max() > 1e-6


def test_wheels_too_large_for_the_spacecraft_are_refused():
    with pytest.raises(ValueError, match="not positive definite"):
        WheelArray(np.eye(3), 2.0).body_inertia(np.eye(3))


# ------------------------------------------------------------------ from_env on the documented interface
def _stub_env(inertia, wheels, observe_error_integral=False, max_speed=600.0):
    """An object with the wheel env's documented properties, its speeds appended after the integral."""
    scaling = ObservationScaling()
    n_task = 2
    obs_dim = scaling.size + n_task + (3 if observe_error_integral else 0) + wheels.n
    core = SimpleNamespace(
        inertia_nominal=inertia, max_torque_nominal=np.full(3, 0.2), obs_scaling=scaling, control_period=0.5,
        observe_error_integral=observe_error_integral, obs_dim=obs_dim, integral_scale=100.0,
    )  # fmt: skip
    scale = np.broadcast_to(max_speed, (wheels.n,)).astype(float)
    base = SimpleNamespace(
        core=core, inertia=inertia, max_torque=None, actuator="wheels", wheel_axes=wheels.axes, wheel_inertia=wheels.inertia,
        wheel_max_torque=np.full(wheels.n, 0.02) if wheels.max_torque is None else wheels.max_torque,
        wheel_max_speed=scale, wheel_speed_observation=(obs_dim - wheels.n, scale),
        observation_scaling=scaling, control_period=0.5,
        error_integral_observation=(obs_dim - wheels.n - 3, 100.0) if observe_error_integral else None,
    )  # fmt: skip
    return SimpleNamespace(unwrapped=base)


def _observation(env, guid, speeds, integral=None):
    base = env.unwrapped
    lead = np.shape(speeds)[:-1]
    obs = np.zeros((*lead, base.core.obs_dim))
    obs[..., : base.core.obs_scaling.size] = base.core.obs_scaling.encode(guid)
    index, scale = base.wheel_speed_observation
    obs[..., index:] = speeds / scale
    if integral is not None:
        obs[..., index - 3 : index] = integral / base.core.integral_scale
    return obs


@pytest.mark.parametrize("n_env", [None, 3])
def test_mrp_feedback_from_a_wheel_env_acts_on_the_wheels(n_env):
    rng = np.random.default_rng(11)
    I_env, wheels = _inertia(rng), _wheels(rng, max_torque=rng.uniform(2.0, 5.0, 4))
    env = _stub_env(I_env, wheels, observe_error_integral=True, max_speed=rng.uniform(400.0, 800.0, 4))
    pd = MRPFeedback.from_env(env, Ki=0.01)
    assert pd.max_torque is None and pd.wheels is not None and pd.integral_observation == (env.unwrapped.core.obs_dim - 7, 100.0)
    lead = () if n_env is None else (n_env,)
    guid, speeds, integral = _guid(rng, n_env), rng.uniform(-300, 300, (*lead, 4)), rng.normal(size=(*lead, 3)) * 0.01
    obs = _observation(env, guid, speeds, integral)
    action, state = pd.predict(obs)
    assert state is None and action.dtype == np.float32 and action.shape == (*lead, 4)
    decoded = env.unwrapped.core.obs_scaling.decode(obs)
    u = pd.motor_torque(decoded, obs[..., -4:] * env.unwrapped.wheel_speed_observation[1], pd.K * 100.0 * obs[..., -7:-4])
    np.testing.assert_array_equal(action, np.clip(u / wheels.max_torque, -1.0, 1.0).astype(np.float32))
    np.testing.assert_allclose(pd.wheels.speeds_from_observation(obs), speeds, rtol=1e-12)
    assert np.all(np.abs(action) <= 1.0) and np.any(np.abs(action) < 1.0)


def test_mrp_steering_from_a_wheel_env_acts_on_the_wheels_and_carries_its_integral():
    rng = np.random.default_rng(12)
    I_env, wheels = _inertia(rng), _wheels(rng, max_torque=0.03)
    env = _stub_env(I_env, wheels)
    steer = MRPSteering.from_env(env, Ki=0.5, integral_limit=0.05)
    assert steer.max_torque is None and steer.dt == 0.5
    np.testing.assert_allclose(steer.inertia, I_env - (wheels.axes.T * wheels.inertia) @ wheels.axes, atol=1e-15)
    twin = MRPSteering.from_env(env, Ki=0.5, integral_limit=0.05)
    state = None
    for k in range(4):
        guid, speeds = _guid(rng, 3), rng.uniform(-300, 300, (3, 4))
        obs = _observation(env, guid, speeds)
        action, state = steer.predict(obs, state, np.full(3, k == 0))
        expected = twin.action(env.unwrapped.core.obs_scaling.decode(obs), obs[:, -4:] * 600.0)  # the stateful form
        np.testing.assert_array_equal(action, expected)
        np.testing.assert_array_equal(state, twin.integral)
        assert action.shape == (3, 4) and action.dtype == np.float32


def test_from_env_in_torque_mode_is_unchanged():
    """An env without the wheel interface (today's envs): torque actions at the nominal inertia and torque limit."""
    env = gym.make("AttitudeGym/OrbitAxisSpin-v0")
    try:
        pd, steer = MRPFeedback.from_env(env), MRPSteering.from_env(env)
        core = env.unwrapped.core
        assert pd.wheels is None and steer.wheels is None
        np.testing.assert_array_equal(pd.inertia, core.inertia_nominal)
        np.testing.assert_array_equal(pd.max_torque, core.max_torque_nominal)
        obs, _ = env.reset(seed=0)
        assert pd.predict(obs)[0].shape == (3,) and steer.predict(obs)[0].shape == (3,)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["AttitudeGym/OrbitAxisSpin-v0", "AttitudeGym/OpNavPoint-v0"])
def test_from_env_on_the_real_wheel_env(env_id):
    """Runs once the wheel env (branch wheels-env) is merged: the laws read its interface and close the loop."""
    try:
        env = gym.make(env_id, actuator="wheels")
    except TypeError:
        pytest.skip("the envs have no actuator option yet (the wheel env is not merged)")
    try:
        base = env.unwrapped
        if getattr(base, "actuator", None) != "wheels":
            pytest.skip("the env does not expose the wheel interface yet")
        n = len(base.wheel_axes)
        pd, steer = MRPFeedback.from_env(env), MRPSteering.from_env(env)
        obs, info = env.reset(seed=1)
        np.testing.assert_allclose(pd.wheels.speeds_from_observation(obs), info["wheel_speeds"], rtol=0,
                                   atol=1e-6 * float(np.max(base.wheel_max_speed)))  # fmt: skip
        state, errors = None, []
        for k in range(60):
            action, _ = pd.predict(obs)
            steer_action, state = steer.predict(obs, state, np.array([k == 0]))
            assert action.shape == (n,) and steer_action.shape == (n,) and action.dtype == np.float32
            H_true = base.inertia @ info["omega_BN_B"] + (base.wheel_inertia * info["wheel_speeds"]) @ base.wheel_axes
            np.testing.assert_allclose(pd.momentum(info["omega_BN_B"], info["wheel_speeds"]), H_true, rtol=1e-12,
                                       atol=1e-12 * np.abs(H_true).max())  # fmt: skip
            obs, _, terminated, truncated, info = env.step(action)
            errors.append(float(np.linalg.norm(pd.observation_scaling.decode(obs).sigma_BR)))
            if terminated or truncated:
                break
        assert np.all(np.isfinite(errors))
    finally:
        env.close()
