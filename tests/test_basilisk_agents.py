"""The PD baseline against Basilisk's mrpFeedback (control law type 0, with and without its integral term), to 1e-12."""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.fswAlgorithms import mrpFeedback

from agents.mrp_feedback import MRPFeedback
from guidance.messages import AttGuidMsg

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
