"""The classical controllers against Basilisk, to 1e-12: PD against mrpFeedback (control law type 0, with and without its
integral term), MRP steering against mrpSteering + rateServoFullNonlinear over several steps."""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import mrpFeedback, mrpSteering, rateServoFullNonlinear

from attitude_gym.agents.control.mrp_feedback import MRPFeedback
from attitude_gym.agents.control.mrp_steering import MRPSteering
from attitude_gym.guidance.messages import AttGuidMsg

pytestmark = pytest.mark.basilisk


def _basilisk_torque(K, P, inertia, guid, known_torque):
    module = mrpFeedback.mrpFeedback()
    module.K, module.P = K, P
    module.Ki = -1.0  # no integral term
    module.controlLawType = 0
    module.knownTorquePntB_B = list(known_torque)
    guid_payload = messaging.AttGuidMsgPayload()
    guid_payload.sigma_BR, guid_payload.omega_BR_B = list(guid.sigma_BR), list(guid.omega_BR_B)
    guid_payload.omega_RN_B, guid_payload.domega_RN_B = list(guid.omega_RN_B), list(guid.domega_RN_B)
    config = messaging.VehicleConfigMsgPayload()
    config.ISCPntB_B = list(np.asarray(inertia).ravel())
    guid_msg = messaging.AttGuidMsg().write(guid_payload)
    config_msg = messaging.VehicleConfigMsg().write(config)
    module.guidInMsg.subscribeTo(guid_msg)
    module.vehConfigInMsg.subscribeTo(config_msg)
    module.SelfInit()
    module.Reset(0)
    module.UpdateState(0)
    return np.array(module.cmdTorqueOutMsg.read().torqueRequestBody)


def _random_inertia(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    moments = rng.uniform(5.0, 10.0, 3)  # any three of these obey the triangle inequality
    return q @ np.diag(moments) @ q.T


def test_pd_matches_basilisk_mrp_feedback_on_random_inputs():
    rng = np.random.default_rng(42)
    for _ in range(100):
        K, P = rng.uniform(0.1, 10.0), rng.uniform(0.5, 50.0)
        inertia = _random_inertia(rng)
        known = rng.normal(size=3) * 0.01
        guid = AttGuidMsg(rng.normal(size=3) * 0.5, rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.05, rng.normal(size=3) * 1e-3)
        ours = MRPFeedback(K, P, inertia, known_torque_B=known).torque(guid)
        theirs = _basilisk_torque(K, P, inertia, guid, known)
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12 * max(1.0, np.abs(theirs).max()))


def test_pd_saturates_per_axis():
    guid = AttGuidMsg([0.9, -0.9, 0.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    pd = MRPFeedback(10.0, 1.0, np.diag([10.0, 9.0, 7.0]), max_torque=(0.05, 0.1, 0.5))
    unsat = _basilisk_torque(10.0, 1.0, np.diag([10.0, 9.0, 7.0]), guid, np.zeros(3))
    np.testing.assert_allclose(pd.unsaturated_torque(guid), unsat, atol=1e-12)
    np.testing.assert_allclose(pd.torque(guid), np.clip(unsat, [-0.05, -0.1, -0.5], [0.05, 0.1, 0.5]), atol=1e-15)


# ------------------------------------------------------------- MRP steering + rate servo
def _guid_payload(guid):
    payload = messaging.AttGuidMsgPayload()
    payload.sigma_BR, payload.omega_BR_B = list(guid.sigma_BR), list(guid.omega_BR_B)
    payload.omega_RN_B, payload.domega_RN_B = list(guid.omega_RN_B), list(guid.domega_RN_B)
    return payload


class _BasiliskSteering:
    """Basilisk's mrpSteering feeding rateServoFullNonlinear (no wheels), called once per control step of ``dt`` seconds."""

    def __init__(self, gains, inertia, known_torque, dt):
        self.steering = mrpSteering.mrpSteering()
        self.steering.K1, self.steering.K3, self.steering.omega_max = gains["K1"], gains["K3"], gains["omega_max"]
        self.steering.ignoreOuterLoopFeedforward = int(gains["ignore_outer_loop_feedforward"])
        self.servo = rateServoFullNonlinear.rateServoFullNonlinear()
        self.servo.P = gains["P"]
        self.servo.Ki = gains["Ki"] if gains["Ki"] > 0 else -1.0  # Basilisk turns the integral off with a negative gain
        self.servo.integralLimit = gains["integral_limit"]
        self.servo.knownTorquePntB_B = list(known_torque)
        config = messaging.VehicleConfigMsgPayload()
        config.ISCPntB_B = list(np.asarray(inertia).ravel())
        self.config_msg = messaging.VehicleConfigMsg().write(config)
        self.guid_msg = messaging.AttGuidMsg()
        self.steering.guidInMsg.subscribeTo(self.guid_msg)
        self.servo.guidInMsg.subscribeTo(self.guid_msg)
        self.servo.vehConfigInMsg.subscribeTo(self.config_msg)
        self.servo.rateSteeringInMsg.subscribeTo(self.steering.rateCmdOutMsg)
        self.dt_ns, self.calls = round(dt * 1e9), 0

    def step(self, guid):
        if self.calls == 0:  # a message must exist before Reset
            self.guid_msg.write(_guid_payload(guid))
            self.steering.SelfInit(), self.servo.SelfInit()
            self.steering.Reset(0), self.servo.Reset(0)
        self.calls += 1
        t = self.calls * self.dt_ns  # the first call after Reset at t > 0: Basilisk integrates from the second call on
        self.guid_msg.write(_guid_payload(guid), t)
        self.steering.UpdateState(t)
        self.servo.UpdateState(t)
        rate = self.steering.rateCmdOutMsg.read()
        return np.array(self.servo.cmdTorqueOutMsg.read().torqueRequestBody), np.array(rate.omega_BastR_B), np.array(rate.omegap_BastR_B)


def _random_steering_gains(rng, integral=True, feedforward=True):
    return {
        "K1": rng.uniform(0.02, 1.0),
        "K3": rng.uniform(0.0, 2.0),
        "omega_max": rng.uniform(0.005, 0.2),
        "P": rng.uniform(0.5, 50.0),
        "Ki": rng.uniform(0.01, 5.0) if integral else 0.0,
        "integral_limit": rng.uniform(0.005, 0.1),
        "ignore_outer_loop_feedforward": not feedforward,
    }


def _random_guid(rng, n=None):
    shape = (3,) if n is None else (n, 3)
    sigma = rng.normal(size=shape)
    sigma *= rng.uniform(0.0, 1.0, shape[:-1])[..., None] / np.linalg.norm(sigma, axis=-1, keepdims=True)  # |sigma| <= 1
    return AttGuidMsg(sigma, rng.normal(size=shape) * 0.05, rng.normal(size=shape) * 0.02, rng.normal(size=shape) * 1e-3)


@pytest.mark.parametrize(("integral", "feedforward"), [(True, True), (True, False), (False, True)])
def test_steering_matches_basilisk_mrp_steering_and_rate_servo_over_steps(integral, feedforward):
    """Random gains, inertias and guidance sequences, 12 control steps each, so the integral and its limit are exercised."""
    rng = np.random.default_rng(7 + 2 * integral + feedforward)
    clamped = 0
    for _ in range(25):
        gains = _random_steering_gains(rng, integral, feedforward)
        inertia, known = _random_inertia(rng), rng.normal(size=3) * 0.01
        dt = round(rng.uniform(0.1, 2.0) * 1e9) * 1e-9  # a whole number of ns, as Basilisk's clock measures it
        ours = MRPSteering(gains["K1"], gains["omega_max"], gains["P"], inertia, K3=gains["K3"], Ki=gains["Ki"],
                           integral_limit=gains["integral_limit"], known_torque_B=known, dt=dt,
                           ignore_outer_loop_feedforward=gains["ignore_outer_loop_feedforward"])  # fmt: skip
        theirs = _BasiliskSteering(gains, inertia, known, dt)
        for _ in range(12):
            guid = _random_guid(rng)
            u_bsk, omega_ast_bsk, omega_ast_p_bsk = theirs.step(guid)
            omega_ast, omega_ast_p = ours.rate_command(guid)
            u = ours.torque(guid)
            np.testing.assert_allclose(omega_ast, omega_ast_bsk, rtol=0, atol=1e-12 * max(1.0, np.abs(omega_ast_bsk).max()))
            np.testing.assert_allclose(omega_ast_p, omega_ast_p_bsk, rtol=0, atol=1e-12 * max(1.0, np.abs(omega_ast_p_bsk).max()))
            np.testing.assert_allclose(u, u_bsk, rtol=0, atol=1e-12 * max(1.0, np.abs(u_bsk).max()))
            np.testing.assert_allclose(ours.integral, np.array(theirs.servo.z), rtol=0, atol=1e-12)
            clamped += int(np.any(np.isclose(np.abs(ours.integral), gains["integral_limit"], rtol=1e-12)))
    assert (clamped > 0) == integral  # the integral limit was reached in some steps


def test_steering_predict_matches_basilisk_row_by_row():
    """The policy form: batch observations (one Basilisk module pair per row), the integral carried as SB3 state."""
    from attitude_gym.envs.observation import ObservationScaling

    rng = np.random.default_rng(3)
    gains = _random_steering_gains(rng)
    inertia, n, dt = _random_inertia(rng), 6, 1.0
    scaling = ObservationScaling()
    ours = MRPSteering(gains["K1"], gains["omega_max"], gains["P"], inertia, K3=gains["K3"], Ki=gains["Ki"],
                       integral_limit=gains["integral_limit"], dt=dt, max_torque=1e3, observation_scaling=scaling)  # fmt: skip
    pairs = [_BasiliskSteering(gains, inertia, np.zeros(3), dt) for _ in range(n)]
    state, start = None, np.ones(n, dtype=bool)
    for _ in range(10):
        guid = _random_guid(rng, n)
        action, state = ours.predict(scaling.encode(guid), state, start)  # float64 observations: decoded to round-off
        start = np.zeros(n, dtype=bool)
        u_bsk = np.array([pair.step(guid[i])[0] for i, pair in enumerate(pairs)])
        # the float32 action carries 7 digits; the float64 state is compared at 1e-12
        np.testing.assert_allclose(action, u_bsk / 1e3, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(state, np.array([pair.servo.z for pair in pairs]), rtol=0, atol=1e-12)


def test_integral_term_matches_basilisk_mrp_feedback_over_steps():
    """Basilisk accumulates int_sigma += K dt sigma_BR at each call after the first; ours reads that integral."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        K, P, Ki = rng.uniform(0.1, 10.0), rng.uniform(0.5, 50.0), rng.uniform(1e-3, 0.1)
        dt = round(rng.uniform(0.1, 2.0), 9)  # Basilisk times are integer nanoseconds
        inertia = _random_inertia(rng)
        guid = AttGuidMsg(rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.01, rng.normal(size=3) * 1e-4)
        module = mrpFeedback.mrpFeedback()
        module.K, module.P, module.Ki, module.integralLimit = K, P, Ki, 1e9
        module.controlLawType = 0
        payload = messaging.AttGuidMsgPayload()
        payload.sigma_BR, payload.omega_BR_B = list(guid.sigma_BR), list(guid.omega_BR_B)
        payload.omega_RN_B, payload.domega_RN_B = list(guid.omega_RN_B), list(guid.domega_RN_B)
        config = messaging.VehicleConfigMsgPayload()
        config.ISCPntB_B = list(inertia.ravel())
        guid_msg, config_msg = messaging.AttGuidMsg().write(payload), messaging.VehicleConfigMsg().write(config)
        module.guidInMsg.subscribeTo(guid_msg)
        module.vehConfigInMsg.subscribeTo(config_msg)
        module.SelfInit()
        module.Reset(0)
        ours_law = MRPFeedback(K, P, inertia, Ki=Ki)
        for k in range(5):
            module.UpdateState(round((k + 1) * dt * 1e9))  # a call at time 0 would leave the next dt = 0 too
            theirs = np.array(module.cmdTorqueOutMsg.read().torqueRequestBody)
            int_sigma = K * k * dt * np.asarray(guid.sigma_BR)  # the first call has dt = 0
            ours = ours_law.torque(guid, int_sigma)
            np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12 * max(1.0, np.abs(theirs).max()))
        # the integral term is really there: without it the torque differs
        assert np.abs(MRPFeedback(K, P, inertia).torque(guid) - theirs).max() > 1e-6
