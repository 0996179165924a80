"""Differential tests of the reaction-wheel dynamics (``envs.dynamics.propagate_wheels``) against Basilisk's wheel.

Basilisk set-up: one ``spacecraft.Spacecraft`` hub (``r_BcB_B = 0``, no gravity body) with a
``reactionWheelStateEffector.ReactionWheelStateEffector`` of ``BalancedWheels`` at the centre of mass
(``rWB_B = 0``, no friction, no power limit), built with ``simIncludeRW.rwFactory`` ("custom"), fed an
``ArrayMotorTorqueMsg``, integrated by the default RK4 at a 0.1 s task period. How our arguments map to Basilisk's:

* ``inertia`` (the whole spacecraft's, wheels included) is ``sc.hub.IHubPntBc_B``: a balanced wheel adds no
  mass properties of its own (its ``IEffPntB_B`` is zero), and ``Js g g^T`` enters through the back-substitution
  ``matrixD -= Js g g^T``;
* ``wheel_inertia`` is each wheel's ``Js``; ``wheel_max_torque`` is ``u_max``; ``wheel_max_speed`` is ``Omega_max``;
  the wheel speeds are ``Omega`` (relative to the body), set exactly in rad/s on the wheel configs.

The effector runs before the hub in every tick (higher priority), so at tick ``t + dt`` it reads the period's
command, clips it at ``u_max`` and applies the speed limit with the speeds at ``t`` (the end of the previous
integration, ``postIntegration`` refreshes them) before the hub integrates ``[t, t + dt]``: one decision per RK4
step, with the speeds at its start, as ``propagate_wheels`` does. The wheel speeds are read from the wheel state
(``rwOutMsgs`` are written before the hub integrates, so they lag one tick).
"""

import numpy as np
import pytest

pytest.importorskip("Basilisk")

from Basilisk.architecture import messaging
from Basilisk.simulation import extForceTorque, reactionWheelStateEffector, spacecraft
from Basilisk.utilities import SimulationBaseClass, macros, simIncludeRW

from attitude_gym.envs.dynamics import propagate_wheels
from attitude_gym.envs.wheels import DEFAULT_WHEEL_AXES

pytestmark = pytest.mark.basilisk

DT = 0.1  # RK4 step = Basilisk task period [s]
PERIOD = 1.0  # control period [s]
N_PERIODS = 60
TOL = 1e-12


def _run_basilisk(case):
    """Basilisk's sigma_BN, omega_BN_B and wheel speeds at the end of each control period."""
    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("dynProcess")
    proc.addTask(sim.CreateNewTask("dynTask", macros.sec2nano(DT)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "spacecraft"
    sc.hub.mHub = 100.0
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = case["inertia"].tolist()
    sc.hub.sigma_BNInit = [[x] for x in case["sigma"]]
    sc.hub.omega_BN_BInit = [[x] for x in case["omega"]]
    factory = simIncludeRW.rwFactory()
    for g, js, u_max, w_max, w0 in zip(case["axes"], case["js"], case["u_max"], case["w_max"], case["speeds"], strict=True):
        rw = factory.create("custom", list(g), Js=float(js), u_max=float(u_max), RWModel=messaging.BalancedWheels)
        rw.gsHat_B = [[x] for x in g]  # exactly our unit axes (the factory renormalises)
        rw.Omega, rw.Omega_max = float(w0), float(w_max)  # [rad/s] exactly (the factory takes rpm)
    rw_effector = reactionWheelStateEffector.ReactionWheelStateEffector()
    factory.addToSpacecraft("wheels", rw_effector, sc)
    payload = messaging.ArrayMotorTorqueMsgPayload()
    payload.motorTorque = list(case["commands"][0]) + [0.0] * (messaging.MAX_EFF_CNT - len(case["js"]))
    msg = messaging.ArrayMotorTorqueMsg().write(payload)
    rw_effector.rwMotorCmdInMsg.subscribeTo(msg)
    sim.AddModelToTask("dynTask", rw_effector, None, 300)
    if case["external"] is not None:
        ext = extForceTorque.ExtForceTorque()
        ext.ModelTag = "extTorque"
        ext.extTorquePntB_B = [[x] for x in case["external"]]
        sc.addDynamicEffector(ext)
        sim.AddModelToTask("dynTask", ext, None, 200)
    sim.AddModelToTask("dynTask", sc, None, 100)
    sim.InitializeSimulation()
    speeds_state = sc.dynManager.getStateObject(rw_effector.nameOfReactionWheelOmegasState)
    out = []
    for k, command in enumerate(case["commands"]):
        payload.motorTorque = list(command) + [0.0] * (messaging.MAX_EFF_CNT - len(command))
        msg.write(payload, macros.sec2nano(k * PERIOD))
        sim.ConfigureStopTime(macros.sec2nano((k + 1) * PERIOD))
        sim.ExecuteSimulation()
        state = sc.scStateOutMsg.read()
        out.append((np.array(state.sigma_BN), np.array(state.omega_BN_B), np.ravel(speeds_state.getState())))
    return out


def _random_inertia(rng):
    moments = rng.uniform(5.0, 15.0, 3)
    moments[2] = min(moments[2], 0.95 * (moments[0] + moments[1]))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    J = q @ np.diag(moments) @ q.T
    return 0.5 * (J + J.T)


def _case(seed, layout, regime):
    """A random spacecraft and 60 s of random commands; ``regime`` "free", "clip" (commands beyond u_max) or "saturate"."""
    rng = np.random.default_rng(seed)
    axes = np.eye(3) if layout == "orthogonal" else DEFAULT_WHEEL_AXES
    if layout == "pyramid" and seed % 2:  # a random pyramid: four axes at a random cant angle, turned about z
        beta, phi = rng.uniform(0.4, 1.1), rng.uniform(0.0, np.pi)
        alphas = phi + np.arange(4) * np.pi / 2
        axes = np.stack([np.cos(beta) * np.cos(alphas), np.cos(beta) * np.sin(alphas), np.full(4, np.sin(beta))], axis=1)
    nw = axes.shape[0]
    js = rng.uniform(1e-4, 3e-4, nw)
    u_max = rng.uniform(0.005, 0.02, nw)
    w_max = rng.uniform(300.0, 700.0, nw)
    speeds = rng.uniform(-0.5, 0.5, nw) * w_max
    commands = rng.uniform(-0.8, 0.8, (N_PERIODS, nw)) * u_max
    if regime == "clip":
        commands = rng.uniform(-3.0, 3.0, (N_PERIODS, nw)) * u_max
    elif regime == "saturate":  # start near the limit and push towards it, so wheels hit it and stay there
        speeds = np.sign(rng.uniform(-1, 1, nw)) * rng.uniform(0.9, 0.99, nw) * w_max
        commands = np.sign(speeds) * u_max * rng.uniform(0.5, 2.0, (N_PERIODS, nw))
        commands[N_PERIODS // 2 :: 7] *= -1.0  # and sometimes back off it
    return {
        "inertia": _random_inertia(rng),
        "sigma": rng.uniform(-0.5, 0.5, 3),
        "omega": rng.uniform(-0.02, 0.02, 3),
        "axes": axes,
        "js": js,
        "u_max": u_max,
        "w_max": w_max,
        "speeds": speeds,
        "commands": commands,
        "external": rng.uniform(-1e-3, 1e-3, 3) if seed % 3 == 2 else None,
    }


def _run_ours(case):
    sigma, omega, speeds = case["sigma"], case["omega"], case["speeds"]
    out = []
    for command in case["commands"]:
        sigma, omega, speeds, applied = propagate_wheels(
            sigma,
            omega,
            speeds,
            command,
            case["inertia"],
            case["axes"],
            case["js"],
            PERIOD,
            DT,
            wheel_max_torque=case["u_max"],
            wheel_max_speed=case["w_max"],
            extra_torque_B=case["external"],
        )
        out.append((sigma, omega, speeds, applied))
    return out


@pytest.mark.parametrize("layout", ["orthogonal", "pyramid"])
@pytest.mark.parametrize("regime", ["free", "clip", "saturate"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_basilisk_reaction_wheels(seed, layout, regime):
    case = _case(seed, layout, regime)
    bsk = _run_basilisk(case)
    ours = _run_ours(case)
    err = np.zeros(3)
    for (b_sigma, b_omega, b_speeds), (sigma, omega, speeds, _) in zip(bsk, ours, strict=True):
        err = np.maximum(err, [np.abs(sigma - b_sigma).max(), np.abs(omega - b_omega).max(), np.abs(speeds - b_speeds).max()])
    assert err[0] < TOL and err[1] < TOL, err  # sigma_BN [-], omega_BN_B [rad/s]
    assert err[2] < TOL * np.max(case["w_max"]), err  # wheel speeds [rad/s], relative to their size
    applied = np.array([a for *_, a in ours])
    if regime == "clip":
        assert np.all(np.abs(applied) <= case["u_max"] * (1 + 1e-12)) and np.any(np.isclose(np.abs(applied), case["u_max"]))
    if regime == "saturate":  # the speed limit acted: some step had a command zeroed
        clipped = np.clip(case["commands"], -case["u_max"], case["u_max"])
        assert np.any(np.abs(applied) < np.abs(clipped) * (1 - 1e-9))
