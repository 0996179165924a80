"""Differential tests of envs.dynamics and envs.orbit against the Basilisk wheel.

Basilisk set-up: one ``spacecraft.Spacecraft`` (hub only, ``r_BcB_B = 0``, no gravity
body, so the translational and rotational equations decouple and the hub obeys
exactly Euler's equations) with an ``extForceTorque.ExtForceTorque`` effector fed by
a ``CmdTorqueBodyMsg``, integrated by the spacecraft's default ``svIntegratorRK4``
at a 0.1 s task period. The torque message is written at the start of every 1 s
control period and the simulation executed to the period's end.

What decides when the torque is applied (read in Basilisk's source):

* ``ExtForceTorque::UpdateState`` only *reads* the input message into a buffer;
  ``computeForceTorque``, called by the spacecraft's equations of motion at every
  RK4 stage, uses that buffer.
* ``Spacecraft::UpdateState(t)`` integrates from the previous tick to ``t``.
* ``SysModelTask`` calls ``UpdateState`` of its models in descending priority
  (``AddNewObject``: "highest goes first"; equal priorities keep insertion order).

So the effector must have the higher priority: then at the tick ``t_k + 0.1`` it
reads the torque of period ``k`` before the hub integrates ``[t_k, t_k + 0.1]``, and
the torque is held over exactly ``[t_k, t_{k+1}]`` -- the zero-order hold of
``envs.dynamics.propagate``. With the order reversed, the first 0.1 s tick of every
period still uses the previous period's torque; ``test_reversed_priority_delays_torque_one_tick``
shows that Basilisk then equals ``propagate`` with exactly that one-tick delay.
"""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.simulation import extForceTorque, spacecraft
from Basilisk.utilities import SimulationBaseClass, macros, orbitalMotion

from attitude_gym.envs.dynamics import propagate
from attitude_gym.envs.orbit import elements_to_rv

pytestmark = pytest.mark.basilisk

INERTIA = np.array([[12.0, 1.1, -0.6], [1.1, 9.0, 0.4], [-0.6, 0.4, 7.0]])  # [kg m^2]
DT = 0.1  # RK4 step = Basilisk task period [s]
PERIOD = 1.0  # control period [s]
N_PERIODS = 60


def _run_basilisk(sigma0, omega0, torques, effector_first=True):
    """Basilisk states (sigma_BN, omega_BN_B) at the end of each control period, and the MRP switch count."""
    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("dynProcess")
    proc.addTask(sim.CreateNewTask("dynTask", macros.sec2nano(DT)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "spacecraft"
    sc.hub.mHub = 100.0
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = INERTIA.tolist()
    sc.hub.sigma_BNInit = [[x] for x in sigma0]
    sc.hub.omega_BN_BInit = [[x] for x in omega0]
    ext = extForceTorque.ExtForceTorque()
    ext.ModelTag = "extTorque"
    sc.addDynamicEffector(ext)
    payload = messaging.CmdTorqueBodyMsgPayload()
    payload.torqueRequestBody = list(torques[0])
    msg = messaging.CmdTorqueBodyMsg().write(payload)
    ext.cmdTorqueInMsg.subscribeTo(msg)
    first, second = (ext, sc) if effector_first else (sc, ext)
    sim.AddModelToTask("dynTask", first, None, 200)
    sim.AddModelToTask("dynTask", second, None, 100)
    sim.InitializeSimulation()
    sigmas, omegas = [], []
    for k, torque in enumerate(torques):
        payload.torqueRequestBody = list(torque)
        msg.write(payload, macros.sec2nano(k * PERIOD))
        sim.ConfigureStopTime(macros.sec2nano((k + 1) * PERIOD))
        sim.ExecuteSimulation()
        state = sc.scStateOutMsg.read()
        sigmas.append(state.sigma_BN)
        omegas.append(state.omega_BN_B)
    return np.array(sigmas), np.array(omegas), sc.hub.MRPSwitchCount


def _case(seed):
    rng = np.random.default_rng(seed)
    sigma0 = rng.uniform(-0.5, 0.5, 3)
    omega0 = rng.uniform(-0.1, 0.1, 3)  # tumbling [rad/s]
    torques = rng.uniform(-0.05, 0.05, (N_PERIODS, 3))  # [N m]
    return sigma0, omega0, torques


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_basilisk_spacecraft_with_zoh_torque(seed):
    sigma0, omega0, torques = _case(seed)
    bsk_sigma, bsk_omega, switches = _run_basilisk(sigma0, omega0, torques)
    sigma, omega = sigma0, omega0
    err_sigma = err_omega = 0.0
    for k in range(N_PERIODS):
        sigma, omega = propagate(sigma, omega, torques[k], INERTIA, PERIOD, DT)
        err_sigma = max(err_sigma, np.abs(sigma - bsk_sigma[k]).max())
        err_omega = max(err_omega, np.abs(omega - bsk_omega[k]).max())
    assert switches > 0  # the shadow-set switch was exercised on both sides
    assert err_sigma < 1e-9, err_sigma
    assert err_omega < 1e-9, err_omega


def test_reversed_priority_delays_torque_one_tick():
    sigma0, omega0, torques = _case(0)
    bsk_sigma, bsk_omega, _ = _run_basilisk(sigma0, omega0, torques, effector_first=False)
    sigma, omega = sigma0, omega0  # one-tick-delayed torque
    zoh_sigma, zoh_omega = sigma0, omega0  # the intended zero-order hold
    zoh_gap = 0.0
    for k in range(N_PERIODS):
        previous = torques[max(k - 1, 0)]
        sigma, omega = propagate(sigma, omega, previous, INERTIA, DT, DT)
        sigma, omega = propagate(sigma, omega, torques[k], INERTIA, PERIOD - DT, DT)
        np.testing.assert_allclose(bsk_sigma[k], sigma, rtol=0, atol=1e-9)
        np.testing.assert_allclose(bsk_omega[k], omega, rtol=0, atol=1e-9)
        zoh_sigma, zoh_omega = propagate(zoh_sigma, zoh_omega, torques[k], INERTIA, PERIOD, DT)
        zoh_gap = max(zoh_gap, np.abs(zoh_omega - bsk_omega[k]).max())
    assert zoh_gap > 1e-4  # the wrong order is visibly wrong


def test_elements_to_rv_matches_basilisk():
    mu = orbitalMotion.MU_EARTH * 1e9  # [km^3/s^2] -> [m^3/s^2]
    rng = np.random.default_rng(7)
    for _ in range(20):
        oe = orbitalMotion.ClassicElements()
        oe.a = rng.uniform(6.8e6, 4.5e7)
        oe.e = rng.uniform(0.0, 0.9)
        oe.i, oe.Omega, oe.omega, oe.f = rng.uniform(0.0, np.pi), *rng.uniform(-np.pi, np.pi, 3)
        r_bsk, v_bsk = orbitalMotion.elem2rv(mu, oe)
        r, v = elements_to_rv(mu, oe.a, oe.e, oe.i, oe.Omega, oe.omega, oe.f)
        np.testing.assert_allclose(r, np.ravel(r_bsk), rtol=0, atol=1e-12 * np.linalg.norm(r))
        np.testing.assert_allclose(v, np.ravel(v_bsk), rtol=0, atol=1e-12 * np.linalg.norm(v))
