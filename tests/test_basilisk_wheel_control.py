"""The wheel-aware classical controllers against Basilisk, to 1e-12 of the torque scale: mrpFeedback and
rateServoFullNonlinear with rwParamsInMsg / rwSpeedsInMsg (and rwAvailInMsg) connected, each feeding rwMotorTorque,
over multi-step sequences of random guidance messages and wheel speeds; rwMotorTorque alone on every wheel layout."""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import mrpFeedback, mrpSteering, rateServoFullNonlinear, rwMotorTorque

from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.agents.control.rw_motor_torque import RWMotorTorque, WheelArray
from attitude_gym.guidance.messages import AttGuidMsg

pytestmark = pytest.mark.basilisk

MAX_EFF = 36  # Basilisk's MAX_EFF_CNT: the length of every per-wheel array in its messages


def _padded(values, length):
    out = np.zeros(length)
    flat = np.asarray(values, dtype=np.float64).ravel()
    out[: flat.size] = flat
    return out.tolist()


def _random_rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _random_inertia(rng):
    return (q := _random_rotation(rng)) @ np.diag(rng.uniform(5.0, 10.0, 3)) @ q.T


def _pyramid(rng):
    """4 wheels on a pyramid of random elevation, in a random orientation in the body."""
    e = rng.uniform(np.radians(20.0), np.radians(60.0))
    az = np.radians([45.0, 135.0, 225.0, 315.0])
    axes = np.stack([np.cos(e) * np.cos(az), np.cos(e) * np.sin(az), np.full(4, np.sin(e))], axis=1)
    return axes @ _random_rotation(rng).T


def _random_axes(rng):
    """4 to 6 random spin axes that span the body well (cond([G][G]^T) < 1e3)."""
    while True:
        axes = rng.normal(size=(rng.integers(4, 7), 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        if np.linalg.cond(axes.T @ axes) < 1e3:
            return axes


LAYOUTS = {
    "orthogonal": lambda rng: np.eye(3),
    "orthogonal_rotated": lambda rng: _random_rotation(rng).T,
    "pyramid": _pyramid,
    "random": _random_axes,
}


def _random_wheels(rng, layout, unavailable=False):
    axes = LAYOUTS[layout](rng)
    n = axes.shape[0]
    available = np.ones(n, dtype=bool)
    if unavailable:
        available[rng.integers(n)] = False
    return WheelArray(axes, rng.uniform(0.01, 0.1, n), max_torque=rng.uniform(0.05, 0.5, n), available=available)


def _random_guid(rng):
    sigma = rng.normal(size=3)
    sigma *= rng.uniform(0.0, 1.0) / np.linalg.norm(sigma)
    return AttGuidMsg(sigma, rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.02, rng.normal(size=3) * 1e-3)


def _random_control_axes(rng, k):
    return _random_rotation(rng)[:k] if k < 3 else (np.eye(3) if rng.uniform() < 0.5 else _random_rotation(rng))


def _guid_payload(guid):
    payload = messaging.AttGuidMsgPayload()
    payload.sigma_BR, payload.omega_BR_B = list(guid.sigma_BR), list(guid.omega_BR_B)
    payload.omega_RN_B, payload.domega_RN_B = list(guid.omega_RN_B), list(guid.domega_RN_B)
    return payload


class _BasiliskWheels:
    """The wheel messages (RWArrayConfigMsg, RWSpeedMsg, RWAvailabilityMsg) and an rwMotorTorque fed by ``torque_msg``."""

    def __init__(self, wheels: WheelArray, control_axes, torque_msg):
        config = messaging.RWArrayConfigMsgPayload()
        config.GsMatrix_B = _padded(wheels.axes, 3 * MAX_EFF)
        config.JsList = _padded(wheels.inertia, MAX_EFF)
        config.uMax = _padded(wheels.max_torque, MAX_EFF)
        config.numRW = wheels.n
        self.config_msg = messaging.RWArrayConfigMsg().write(config)
        availability = messaging.RWAvailabilityMsgPayload()
        availability.wheelAvailability = [0 if i < wheels.n and wheels.available[i] else 1 for i in range(MAX_EFF)]  # 0: AVAILABLE
        self.avail_msg = messaging.RWAvailabilityMsg().write(availability)
        self.speed_msg = messaging.RWSpeedMsg()
        self.n = wheels.n
        self.motor = rwMotorTorque.rwMotorTorque()
        self.motor.controlAxes_B = _padded(control_axes, 9)
        self.motor.rwParamsInMsg.subscribeTo(self.config_msg)
        self.motor.rwAvailInMsg.subscribeTo(self.avail_msg)
        self.motor.vehControlInMsg.subscribeTo(torque_msg)
        self.motor.SelfInit()  # its output message exists from here on

    def connect(self, module):
        module.rwParamsInMsg.subscribeTo(self.config_msg)
        module.rwSpeedsInMsg.subscribeTo(self.speed_msg)
        module.rwAvailInMsg.subscribeTo(self.avail_msg)

    def write_speeds(self, speeds, t=0):
        payload = messaging.RWSpeedMsgPayload()
        payload.wheelSpeeds = _padded(speeds, MAX_EFF)
        self.speed_msg.write(payload, t)

    def motor_torque(self, t):
        self.motor.UpdateState(t)
        return np.array(self.motor.rwMotorTorqueOutMsg.read().motorTorque)[: self.n]


def _assert_close(ours, theirs, scale=None):
    scale = max(1.0, np.abs(theirs).max()) if scale is None else scale
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12 * scale)


# ------------------------------------------------------------------------------ rwMotorTorque alone
@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("n_axes", [3, 2, 1])
@pytest.mark.parametrize("unavailable", [False, True])
def test_rw_motor_torque_matches_basilisk(layout, n_axes, unavailable):
    """Random requested torques on every layout, 1 to 3 control axes, with and without an unavailable wheel."""
    rng = np.random.default_rng([list(LAYOUTS).index(layout), n_axes, unavailable])
    zeroed = compared = 0
    for _ in range(10):
        wheels = _random_wheels(rng, layout, unavailable)
        C = _random_control_axes(rng, n_axes)
        torque_msg = messaging.CmdTorqueBodyMsg()
        bsk = _BasiliskWheels(wheels, C, torque_msg)
        try:
            ours = RWMotorTorque(wheels, C)
        except ValueError:  # e.g. 3 orthogonal wheels, one lost: the two left cannot control 3 axes
            G = wheels.axes[wheels.available]
            assert G.shape[0] >= n_axes and np.linalg.matrix_rank(C @ G.T, tol=1e-6) < n_axes
            continue
        bsk.motor.Reset(0)
        for k in range(5):
            L = rng.normal(size=3) * rng.uniform(0.01, 1.0)
            payload = messaging.CmdTorqueBodyMsgPayload()
            payload.torqueRequestBody = list(L)
            torque_msg.write(payload, k)
            theirs = bsk.motor_torque(k)
            u = ours.motor_torque(L)
            _assert_close(u, theirs)
            zeroed, compared = zeroed + int(np.all(theirs == 0.0)), compared + 1
            assert np.all(u[~wheels.available] == 0.0)
            if not np.all(theirs == 0.0):  # the wheels exert the request on the control axes
                _assert_close(C @ ours.body_torque(u), C @ L)
    # only when fewer wheels are left than control axes (3 orthogonal, one lost) does Basilisk zero every torque
    assert compared >= 25
    assert zeroed == (compared if unavailable and layout.startswith("orthogonal") and n_axes == 3 else 0)


# ------------------------------------------------------------------------------ mrpFeedback with wheels
@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("control_law_type", [0, 1])
def test_mrp_feedback_with_wheels_matches_basilisk_over_steps(layout, control_law_type):
    """Random gains, inertias, wheels, guidance messages and wheel speeds, 8 calls each (the integral accumulates)."""
    rng = np.random.default_rng(100 + 10 * control_law_type + list(LAYOUTS).index(layout))
    for trial in range(12):
        K, P = rng.uniform(0.1, 10.0), rng.uniform(0.5, 50.0)
        Ki = rng.uniform(1e-3, 0.1) if trial % 3 else 0.0
        inertia, known = _random_inertia(rng), rng.normal(size=3) * 0.01
        wheels = _random_wheels(rng, layout, unavailable=layout != "orthogonal" and trial % 2 == 1)
        C = _random_control_axes(rng, 3 if trial % 4 else 2)
        dt = round(rng.uniform(0.1, 2.0), 9)
        ours = MRPFeedback(K, P, inertia, known_torque_B=known, Ki=Ki, control_law_type=control_law_type, wheels=wheels,
                           control_axes=C)  # fmt: skip

        module = mrpFeedback.mrpFeedback()
        module.K, module.P, module.Ki, module.integralLimit = K, P, Ki if Ki > 0 else -1.0, 1e9
        module.controlLawType = control_law_type
        module.knownTorquePntB_B = list(known)
        config = messaging.VehicleConfigMsgPayload()
        config.ISCPntB_B = list(inertia.ravel())
        config_msg, guid_msg = messaging.VehicleConfigMsg().write(config), messaging.AttGuidMsg()
        module.guidInMsg.subscribeTo(guid_msg)
        module.vehConfigInMsg.subscribeTo(config_msg)
        bsk = _BasiliskWheels(wheels, C, module.cmdTorqueOutMsg)
        bsk.connect(module)
        guid_msg.write(_guid_payload(_random_guid(rng)))
        bsk.write_speeds(np.zeros(wheels.n))
        module.SelfInit()
        module.Reset(0)
        bsk.motor.Reset(0)
        int_sigma = np.zeros(3)
        for k in range(8):
            guid, speeds = _random_guid(rng), rng.uniform(-200.0, 200.0, wheels.n)
            t = round((k + 1) * dt * 1e9)  # a call at time 0 would leave the next dt = 0 too
            guid_msg.write(_guid_payload(guid), t)
            bsk.write_speeds(speeds, t)
            module.UpdateState(t)
            theirs = np.array(module.cmdTorqueOutMsg.read().torqueRequestBody)
            u_bsk = bsk.motor_torque(t)
            if Ki > 0 and k > 0:  # Basilisk: int_sigma += K dt sigma_BR at each call after the first
                int_sigma = int_sigma + K * dt * np.asarray(guid.sigma_BR)
            torque = ours.torque(guid, int_sigma if Ki > 0 else None, speeds)
            _assert_close(torque, theirs)
            _assert_close(ours.motor_torque(guid, speeds, int_sigma if Ki > 0 else None), u_bsk)
            if Ki > 0:
                _assert_close(int_sigma, np.array(module.int_sigma))
        # the wheel term is really there: without the wheels' momentum the torque differs
        no_wheels = MRPFeedback(K, P, inertia, known_torque_B=known, Ki=Ki, control_law_type=control_law_type)
        assert np.abs(no_wheels.torque(guid, int_sigma if Ki > 0 else None) - theirs).max() > 1e-6


# ------------------------------------------------------------------------------ steering + servo with wheels
class _BasiliskSteeringWheels:
    """Basilisk's mrpSteering -> rateServoFullNonlinear (wheel inputs connected) -> rwMotorTorque, once per ``dt``."""

    def __init__(self, gains, inertia, known, dt, wheels, C):
        self.steering = mrpSteering.mrpSteering()
        self.steering.K1, self.steering.K3, self.steering.omega_max = gains["K1"], gains["K3"], gains["omega_max"]
        self.servo = rateServoFullNonlinear.rateServoFullNonlinear()
        self.servo.P = gains["P"]
        self.servo.Ki = gains["Ki"] if gains["Ki"] > 0 else -1.0
        self.servo.integralLimit = gains["integral_limit"]
        self.servo.knownTorquePntB_B = list(known)
        config = messaging.VehicleConfigMsgPayload()
        config.ISCPntB_B = list(np.asarray(inertia).ravel())
        self.config_msg, self.guid_msg = messaging.VehicleConfigMsg().write(config), messaging.AttGuidMsg()
        self.steering.guidInMsg.subscribeTo(self.guid_msg)
        self.servo.guidInMsg.subscribeTo(self.guid_msg)
        self.servo.vehConfigInMsg.subscribeTo(self.config_msg)
        self.servo.rateSteeringInMsg.subscribeTo(self.steering.rateCmdOutMsg)
        self.wheels = _BasiliskWheels(wheels, C, self.servo.cmdTorqueOutMsg)
        self.wheels.connect(self.servo)
        self.dt_ns, self.calls = round(dt * 1e9), 0

    def step(self, guid, speeds):
        if self.calls == 0:  # messages must exist before Reset
            self.guid_msg.write(_guid_payload(guid))
            self.wheels.write_speeds(speeds)
            self.steering.SelfInit(), self.servo.SelfInit()
            self.steering.Reset(0), self.servo.Reset(0), self.wheels.motor.Reset(0)
        self.calls += 1
        t = self.calls * self.dt_ns
        self.guid_msg.write(_guid_payload(guid), t)
        self.wheels.write_speeds(speeds, t)
        self.steering.UpdateState(t)
        self.servo.UpdateState(t)
        return np.array(self.servo.cmdTorqueOutMsg.read().torqueRequestBody), self.wheels.motor_torque(t)


@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("integral", [True, False])
def test_steering_with_wheels_matches_basilisk_over_steps(layout, integral):
    """Random gains, inertias, wheels, guidance and wheel speeds, 10 control steps each (integral and its limit)."""
    rng = np.random.default_rng(200 + 10 * integral + list(LAYOUTS).index(layout))
    clamped = 0
    for trial in range(10):
        gains = {
            "K1": rng.uniform(0.02, 1.0), "K3": rng.uniform(0.0, 2.0), "omega_max": rng.uniform(0.005, 0.2),
            "P": rng.uniform(0.5, 50.0), "Ki": rng.uniform(0.01, 5.0) if integral else 0.0,
            "integral_limit": rng.uniform(0.005, 0.1),
        }  # fmt: skip
        inertia, known = _random_inertia(rng), rng.normal(size=3) * 0.01
        wheels = _random_wheels(rng, layout, unavailable=layout != "orthogonal" and trial % 2 == 1)
        C = _random_control_axes(rng, 3 if trial % 4 else 2)
        dt = round(rng.uniform(0.1, 2.0) * 1e9) * 1e-9
        ours = MRPSteering(gains["K1"], gains["omega_max"], gains["P"], inertia, K3=gains["K3"], Ki=gains["Ki"],
                           integral_limit=gains["integral_limit"], known_torque_B=known, dt=dt, wheels=wheels,
                           control_axes=C)  # fmt: skip
        theirs = _BasiliskSteeringWheels(gains, inertia, known, dt, wheels, C)
        for _ in range(10):
            guid, speeds = _random_guid(rng), rng.uniform(-200.0, 200.0, wheels.n)
            torque_bsk, u_bsk = theirs.step(guid, speeds)
            torque = ours.torque(guid, speeds)
            _assert_close(torque, torque_bsk)
            _assert_close(ours.motor_map.motor_torque(torque), u_bsk)
            np.testing.assert_allclose(ours.integral, np.array(theirs.servo.z), rtol=0, atol=1e-12)
            clamped += int(np.any(np.isclose(np.abs(ours.integral), gains["integral_limit"], rtol=1e-12)))
        no_wheels = MRPSteering(gains["K1"], gains["omega_max"], gains["P"], inertia, K3=gains["K3"], Ki=gains["Ki"],
                                integral_limit=gains["integral_limit"], known_torque_B=known, dt=dt)  # fmt: skip
        assert np.abs(no_wheels.step(guid, ours.integral, np.zeros((), dtype=bool))[0] - torque_bsk).max() > 1e-6
    assert (clamped > 0) == integral


def test_steering_predict_with_wheels_matches_basilisk_row_by_row():
    """The policy form on a batch: wheel speeds decoded from the observation, the integral as SB3 state, wheel actions."""
    from attitude_gym.envs.observation import ObservationScaling

    rng = np.random.default_rng(5)
    n_env, scaling, dt = 5, ObservationScaling(), 0.5
    wheels0 = _random_wheels(rng, "pyramid")
    speed_scale = rng.uniform(300.0, 600.0, wheels0.n)
    index = scaling.size + 2  # two task entries between the guidance message and the wheel speeds
    wheels = WheelArray(wheels0.axes, wheels0.inertia, wheels0.max_torque * 1e3, speed_observation=(index, speed_scale))
    inertia = _random_inertia(rng)
    gains = {"K1": 0.3, "K3": 0.5, "omega_max": 0.05, "P": 20.0, "Ki": 1.0, "integral_limit": 0.05}
    ours = MRPSteering(gains["K1"], gains["omega_max"], gains["P"], inertia, K3=gains["K3"], Ki=gains["Ki"],
                       integral_limit=gains["integral_limit"], dt=dt, wheels=wheels, observation_scaling=scaling)  # fmt: skip
    rows = [_BasiliskSteeringWheels(gains, inertia, np.zeros(3), dt, wheels, np.eye(3)) for _ in range(n_env)]
    state, start = None, np.ones(n_env, dtype=bool)
    for _ in range(6):
        guids = [_random_guid(rng) for _ in range(n_env)]
        obs = np.zeros((n_env, index + wheels.n))
        obs[:, : scaling.size] = [scaling.encode(g) for g in guids]
        obs[:, index:] = rng.uniform(-0.5, 0.5, (n_env, wheels.n))
        action, state = ours.predict(obs, state, start)
        start = np.zeros(n_env, dtype=bool)
        decoded = scaling.decode(obs)  # what the observation says (float64: the message to round-off)
        u_bsk = np.array([row.step(decoded[i], obs[i, index:] * speed_scale)[1] for i, row in enumerate(rows)])
        assert action.dtype == np.float32 and action.shape == (n_env, wheels.n)
        np.testing.assert_allclose(action, np.clip(u_bsk / wheels.max_torque, -1, 1), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(state, np.array([row.servo.z for row in rows]), rtol=0, atol=1e-12)
