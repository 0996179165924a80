"""Cost of "the same work as one env step", done by Basilisk (``bsk``) driven from Python.

One env step is one 1 s control period: 10 RK4 steps of 0.1 s of rigid-body attitude dynamics with
the commanded torque held constant, then the guidance evaluated. The Basilisk equivalent, built once
per task (construction is not timed):

* dynamics task, 0.1 s: ``ExtForceTorque`` (priority 300, so it reads the torque before the hub
  integrates), ``Spacecraft`` (hub only, mass 50 kg, inertia ``INERTIA`` [kg m^2] about the centre of
  mass, default ``svIntegratorRK4``, point-mass gravity of the central body), ``SimpleNav`` (no noise);
* FSW task, 1 s, run after the dynamics task at the same tick, so it sees the state at the step's end:
  ``"orbit_axis_spin"``: ``hillPoint`` (circular Earth orbit, r = 7000 km; ``celBodyInMsg`` left
  unconnected, which Basilisk 2.12.1 allows: the planet is then at the origin) -> ``attTrackingError``;
  ``"opnav_point"``: ``opNavPoint`` (camera = body frame, boresight +z; circular Mars orbit at 15000 km
  altitude); then ``mrpFeedback`` (K = 0.5, P = 5, no integral term) on the guidance message.

One timed step (``BasiliskEnvStep.step``), all from Python:

1. write the standalone ``CmdTorqueBodyMsg``: the ``mrpFeedback`` torque of the previous step read back
   (closed loop, the default) or the fixed ``TORQUE`` [N m] (``feedback=False``);
2. ``"opnav_point"`` only: write the standalone ``OpNavMsg`` with the true planet heading, ``r_BN_C``
   computed in Python from the nav messages of the step's start (so ``opNavPoint``, run at the step's
   end, sees a 1 s old heading, where the env measures after propagating);
3. ``sim.ConfigureStopTime(t + 1 s)`` and ``sim.ExecuteSimulation()``: 10 dynamics ticks and 1 FSW tick;
4. read the guidance message's four vectors (``sigma_BR``, ``omega_BR_B``, ``omega_RN_B``, ``domega_RN_B``).

``basilisk_step_us`` returns the median over repeats of the mean wall time of one such step [us], after
checked warm-up steps (sim time +1 s, +10 spacecraft updates and +1 guidance update per step, guidance
finite and changing). ``driver="StepUntilStop"`` replaces step 3 by ``sim.TotalSim.StepUntilStop`` (the
C++ scheduler alone, without ``ExecuteSimulation``'s Python event and progress-bar bookkeeping).
``run_isolated`` runs any such measurement in a fresh, optionally CPU-pinned subprocess.

Run: ``python bench/basilisk_step.py [--steps N] [--repeats R] [--cpu C]``. Basilisk stays optional: it is
imported inside the functions.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

TASKS = ("orbit_axis_spin", "opnav_point")
INERTIA = ((10.0, 0.2, -0.1), (0.2, 9.0, 0.15), (-0.1, 0.15, 7.0))  # [kg m^2]
MASS = 50.0  # [kg]
TORQUE = (0.01, -0.005, 0.002)  # fixed commanded torque of feedback=False [N m]
SIGMA0 = (0.1, -0.2, 0.3)  # initial MRP sigma_BN
OMEGA0 = (0.01, -0.02, 0.03)  # initial omega_BN_B [rad/s]
DT = 0.1  # dynamics task period = RK4 step [s]
PERIOD = 1.0  # control period = FSW task period [s]
MU_EARTH = 3.986004418e14  # [m^3/s^2]
MU_MARS = 4.282837e13  # [m^3/s^2]
R_ORBIT = {"orbit_axis_spin": 7000e3, "opnav_point": 3396.19e3 + 15000e3}  # circular orbit radius [m]
K, P = 0.5, 5.0  # mrpFeedback gains [N m], [N m s]
DRIVERS = ("ExecuteSimulation", "StepUntilStop")
REPO_ROOT = Path(__file__).resolve().parents[1]
_NS = 1_000_000_000
_MODULE = "bench.basilisk_step"  # importable name, also when this file runs as __main__


def _require_basilisk() -> None:
    try:
        importlib.import_module("Basilisk.simulation.spacecraft")
    except ImportError as exc:
        raise RuntimeError("this benchmark needs Basilisk: pip install bsk (or pip install -e '.[bsk]')") from exc


def _col(v: tuple[float, ...]) -> list[list[float]]:
    return [[float(x)] for x in v]


def _rotate_by_mrp(s: list[float], r: list[float]) -> list[float]:
    """``[BN(s)] r``: ``r + (8 s x (s x r) - 4 (1 - |s|^2) s x r) / (1 + |s|^2)^2``, plain Python floats."""
    s1, s2, s3 = s
    r1, r2, r3 = r
    ss = s1 * s1 + s2 * s2 + s3 * s3
    c1, c2, c3 = s2 * r3 - s3 * r2, s3 * r1 - s1 * r3, s1 * r2 - s2 * r1
    d1, d2, d3 = s2 * c3 - s3 * c2, s3 * c1 - s1 * c3, s1 * c2 - s2 * c1
    den = (1.0 + ss) ** 2
    a, b = 8.0 / den, 4.0 * (1.0 - ss) / den
    return [r1 + a * d1 - b * c1, r2 + a * d2 - b * c2, r3 + a * d3 - b * c3]


def _expect(ok: bool, what: str) -> None:
    if not ok:
        raise RuntimeError(f"Basilisk step check failed: {what}")


class BasiliskEnvStep:
    """One Basilisk simulation of a task, stepped one 1 s control period at a time (see the module docstring).

    Every Basilisk module and standalone message is kept as an attribute: the C++ side holds raw
    pointers, so an object collected by Python would leave a dangling subscription.

    Args:
        task: ``"orbit_axis_spin"`` or ``"opnav_point"``.
        feedback: write the ``mrpFeedback`` torque read back (True) or the fixed ``TORQUE`` (False).
        driver: ``"ExecuteSimulation"`` (``ConfigureStopTime`` + ``ExecuteSimulation``) or
            ``"StepUntilStop"`` (``sim.TotalSim.StepUntilStop``, the C++ scheduler alone).
    """

    def __init__(self, task: str, *, feedback: bool = True, driver: str = "ExecuteSimulation") -> None:
        if task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {task!r}.")
        if driver not in DRIVERS:
            raise ValueError(f"driver must be one of {DRIVERS}, got {driver!r}.")
        _require_basilisk()
        from Basilisk.architecture import messaging
        from Basilisk.fswAlgorithms import attTrackingError, hillPoint, mrpFeedback, opNavPoint
        from Basilisk.simulation import extForceTorque, simpleNav, spacecraft
        from Basilisk.utilities import SimulationBaseClass, macros, simIncludeGravBody

        self.task, self.feedback, self.driver = task, feedback, driver
        sim = self.sim = SimulationBaseClass.SimBaseClass()
        proc = self.proc = sim.CreateNewProcess("process")
        proc.addTask(sim.CreateNewTask("dynTask", macros.sec2nano(DT)), 200)  # higher priority runs first at a shared tick
        proc.addTask(sim.CreateNewTask("fswTask", macros.sec2nano(PERIOD)), 100)

        sc = self.sc = spacecraft.Spacecraft()
        sc.ModelTag = "spacecraft"
        sc.hub.mHub = MASS
        sc.hub.r_BcB_B = _col((0.0, 0.0, 0.0))
        sc.hub.IHubPntBc_B = [list(row) for row in INERTIA]
        sc.hub.sigma_BNInit = _col(SIGMA0)
        sc.hub.omega_BN_BInit = _col(OMEGA0)
        mu, r = (MU_EARTH if task == "orbit_axis_spin" else MU_MARS), R_ORBIT[task]
        sc.hub.r_CN_NInit = _col((r, 0.0, 0.0))
        sc.hub.v_CN_NInit = _col((0.0, math.sqrt(mu / r), 0.0))
        self.grav = simIncludeGravBody.gravBodyFactory()
        body = self.grav.createEarth() if task == "orbit_axis_spin" else self.grav.createMars()
        body.isCentralBody, body.mu = True, mu
        self.grav.addBodiesTo(sc)

        self.ext = extForceTorque.ExtForceTorque()
        self.ext.ModelTag = "extTorque"
        sc.addDynamicEffector(self.ext)
        self.torque = messaging.CmdTorqueBodyMsgPayload()
        self.torque.torqueRequestBody = list(TORQUE)
        self.torque_msg = messaging.CmdTorqueBodyMsg().write(self.torque)
        self.ext.cmdTorqueInMsg.subscribeTo(self.torque_msg)
        self.nav = simpleNav.SimpleNav()
        self.nav.ModelTag = "simpleNav"
        self.nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
        for prio, model in ((300, self.ext), (200, sc), (100, self.nav)):
            sim.AddModelToTask("dynTask", model, None, prio)

        if task == "orbit_axis_spin":
            self.ref = hillPoint.hillPoint()
            self.ref.ModelTag = "hillPoint"
            self.ref.transNavInMsg.subscribeTo(self.nav.transOutMsg)
            self.guid = attTrackingError.attTrackingError()
            self.guid.ModelTag = "attTrackingError"
            self.guid.attNavInMsg.subscribeTo(self.nav.attOutMsg)
            self.guid.attRefInMsg.subscribeTo(self.ref.attRefOutMsg)
            self.guid_out = self.guid.attGuidOutMsg
            fsw = [self.ref, self.guid]
        else:
            self.guid = opNavPoint.opNavPoint()
            self.guid.ModelTag = "opNavPoint"
            self.guid.alignAxis_C = [0.0, 0.0, 1.0]
            self.guid.smallAngle = math.radians(0.01)
            self.guid.timeOut = 10.0  # [s]; Basilisk uses a measurement only while younger than timeOut
            self.opnav = messaging.OpNavMsgPayload()
            self.opnav_msg = messaging.OpNavMsg().write(self.opnav)
            self.camera = messaging.CameraConfigMsgPayload()
            self.camera.sigma_CB = [0.0, 0.0, 0.0]
            self.camera_msg = messaging.CameraConfigMsg().write(self.camera)
            self.guid.opnavDataInMsg.subscribeTo(self.opnav_msg)
            self.guid.imuInMsg.subscribeTo(self.nav.attOutMsg)
            self.guid.cameraConfigInMsg.subscribeTo(self.camera_msg)
            self.guid_out = self.guid.attGuidanceOutMsg
            fsw = [self.guid]
        self.veh = messaging.VehicleConfigMsgPayload()
        self.veh.ISCPntB_B = [x for row in INERTIA for x in row]
        self.veh_msg = messaging.VehicleConfigMsg().write(self.veh)
        self.ctrl = mrpFeedback.mrpFeedback()
        self.ctrl.ModelTag = "mrpFeedback"
        self.ctrl.K, self.ctrl.P, self.ctrl.Ki = K, P, -1.0
        self.ctrl.guidInMsg.subscribeTo(self.guid_out)
        self.ctrl.vehConfigInMsg.subscribeTo(self.veh_msg)
        fsw.append(self.ctrl)
        for i, model in enumerate(fsw):  # guidance chain, then control, in this order
            sim.AddModelToTask("fswTask", model, None, 100 * (len(fsw) - i))

        sim.InitializeSimulation()
        sim.ConfigureStopTime(0)  # the t = 0 tick: nav, guidance and torque messages written once
        sim.ExecuteSimulation()
        self.t_ns = 0

    @property
    def time_s(self) -> float:
        """Simulation time [s]."""
        return self.sim.TotalSim.CurrentNanos / _NS

    def step(self) -> tuple[list[float], list[float], list[float], list[float]]:
        """One env step; return the guidance ``(sigma_BR, omega_BR_B, omega_RN_B, domega_RN_B)`` at its end."""
        t = self.t_ns
        if self.feedback:
            self.torque.torqueRequestBody = self.ctrl.cmdTorqueOutMsg.read().torqueRequestBody
        self.torque_msg.write(self.torque, t)
        if self.task == "opnav_point":
            # planet-to-craft position in camera = body components; C = B
            self.opnav.r_BN_C = _rotate_by_mrp(self.nav.attOutMsg.read().sigma_BN, self.nav.transOutMsg.read().r_BN_N)
            self.opnav.valid, self.opnav.timeTag = 1, t / _NS
            self.opnav_msg.write(self.opnav, t)
        t += _NS
        if self.driver == "ExecuteSimulation":
            self.sim.ConfigureStopTime(t)
            self.sim.ExecuteSimulation()
        else:
            self.sim.TotalSim.StepUntilStop(t, -1)
        self.t_ns = t
        g = self.guid_out.read()
        return g.sigma_BR, g.omega_BR_B, g.omega_RN_B, g.domega_RN_B

    def checked_steps(self, n: int) -> None:
        """Run ``n`` steps, checking what one step must do; raise RuntimeError otherwise."""
        for _ in range(n):
            t0, sc0, guid0 = self.sim.TotalSim.CurrentNanos, self.sc.CallCounts, self.guid.CallCounts
            state = self.sc.scStateOutMsg.read()  # a C++ message: read() is a live view, so copy now
            before = (list(state.sigma_BN), list(state.omega_BN_B), list(state.r_BN_N))
            g = self.guid_out.read()  # a C message: read() returns a copy
            last = [list(g.sigma_BR), list(g.omega_BR_B)]
            guid = self.step()
            state = self.sc.scStateOutMsg.read()
            after = (list(state.sigma_BN), list(state.omega_BN_B), list(state.r_BN_N))
            _expect(self.sim.TotalSim.CurrentNanos == t0 + _NS, "sim time did not advance by 1 s")
            _expect(self.sc.CallCounts == sc0 + round(PERIOD / DT), "not 10 dynamics (RK4) updates per step")
            _expect(self.guid.CallCounts == guid0 + 1, "not 1 guidance update per step")
            _expect(self.guid_out.header.timeWritten == t0 + _NS, "guidance not written at the step's end")
            _expect(math.isclose(self.nav.attOutMsg.read().timeTag, (t0 + _NS) / _NS, abs_tol=1e-9), "nav not updated at the step's end")
            _expect(all(a != b for a, b in zip(before, after, strict=True)), "spacecraft state did not change")
            _expect(all(math.isfinite(x) for v in guid for x in v), f"non-finite guidance {guid}")
            _expect([list(guid[0]), list(guid[1])] != last, "guidance did not change")


def basilisk_step_us(
    task: str, steps: int = 300, repeats: int = 7, *, warmup: int = 5, feedback: bool = True, driver: str = "ExecuteSimulation"
) -> float:
    """Median over ``repeats`` of the mean wall time of one 1 s env step [us] for task in {"orbit_axis_spin", "opnav_point"}.

    One sim is built (untimed), ``warmup`` checked steps run, then ``repeats`` blocks of ``steps`` steps
    are timed, the sim continuing from block to block. ``feedback`` and ``driver``: see ``BasiliskEnvStep``.
    """
    if steps < 1 or repeats < 1:
        raise ValueError(f"steps and repeats must be >= 1, got {steps} and {repeats}.")
    env = BasiliskEnvStep(task, feedback=feedback, driver=driver)
    env.checked_steps(warmup)
    step = env.step
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        samples.append((time.perf_counter() - t0) / steps)
    return statistics.median(samples) * 1e6


_CHILD = """\
import os, sys
result_out = os.fdopen(os.dup(1), "w")  # the result goes here; everything else printed goes to stderr
os.dup2(2, 1)
cpu = {cpu!r}
if cpu is not None:
    os.sched_setaffinity(0, {{cpu}})
import importlib, json
module, _, name = {target!r}.partition(":")
result = getattr(importlib.import_module(module), name)(*json.loads({args!r}))
sys.stdout.flush()
result_out.write(json.dumps(result) + "\\n")
result_out.flush()
"""


def run_isolated(target: str, args: list[Any] | tuple[Any, ...] = (), cpu: int | None = None, *, timeout: float | None = 600.0) -> Any:
    """Call ``target`` (``"module:function"``) with JSON-serialisable ``args`` in a fresh ``python -c`` subprocess.

    The child (``sys.executable``, cwd = repo root, repo root prepended to ``PYTHONPATH``) pins itself to
    ``cpu`` with ``os.sched_setaffinity`` before importing anything heavy; ``cpu=None`` keeps the inherited
    affinity. The child's fd 1 is redirected to its stderr, so library output (Basilisk's C++ logging
    included) never reaches the result line, which the child writes alone on the original stdout.

    Returns:
        The function's JSON-decoded return value.

    Raises:
        ValueError: bad ``target`` or ``cpu``.
        RuntimeError: the child failed (with the tail of its stderr).
    """
    module, sep, name = target.partition(":")
    if not (module and sep and name):
        raise ValueError(f"target must be 'module:function', got {target!r}.")
    if cpu is not None:
        if not hasattr(os, "sched_setaffinity"):
            raise ValueError("CPU pinning needs os.sched_setaffinity (Linux).")
        if cpu not in os.sched_getaffinity(0):
            raise ValueError(f"cpu {cpu} is not in this process's affinity {sorted(os.sched_getaffinity(0))}.")
    code = _CHILD.format(cpu=cpu, target=target, args=json.dumps(list(args)))
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), env.get("PYTHONPATH", "")) if p)
    cmd = [sys.executable, "-c", code]
    proc = subprocess.run(cmd, cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=timeout, check=False)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        tail = "\n".join(proc.stderr.strip().splitlines()[-20:])
        raise RuntimeError(f"{target}{tuple(args)} failed in the subprocess (exit {proc.returncode}):\n{tail}")
    return json.loads(lines[-1])


def run_pinned(fn_name: str, *args: Any, cpu: int | None) -> float:
    """``run_isolated`` of ``fn_name`` (this module's function, or ``"module:function"``) as a float."""
    target = fn_name if ":" in fn_name else f"{_MODULE}:{fn_name}"
    return float(run_isolated(target, list(args), cpu))


def main(argv: list[str] | None = None) -> None:
    """Print the Basilisk step cost of both tasks, pinned and unpinned, each in a fresh subprocess."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="steps per timed repeat")
    parser.add_argument("--repeats", type=int, default=7, help="timed repeats (the median is reported)")
    parser.add_argument("--cpu", type=int, default=0, help="CPU of the pinned runs")
    args = parser.parse_args(argv)
    _require_basilisk()
    from importlib.metadata import version

    affinity = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"machine: {platform.platform()}, {platform.machine()}, {os.cpu_count()} CPUs ({affinity} usable)")
    print(f"Python {platform.python_version()}, Basilisk (bsk) {version('bsk')}")
    print(f"one step = torque write + ExecuteSimulation of 1 s (10 x 0.1 s RK4, FSW at 1 s) + guidance read; {args.repeats} x {args.steps}")
    print(f"medians [us/step]; each figure from a fresh subprocess; last column: {DRIVERS[1]} instead of ExecuteSimulation\n")
    print(f"{'task':16} {f'pinned cpu {args.cpu}':>14} {'unpinned':>10} {f'{DRIVERS[1]} pinned':>20}")
    target = f"{_MODULE}:basilisk_step_us"
    for task in TASKS:
        pinned = run_isolated(target, [task, args.steps, args.repeats], args.cpu)
        unpinned = run_isolated(target, [task, args.steps, args.repeats], None)
        raw = run_isolated(f"{_MODULE}:_step_until_stop_us", [task, args.steps, args.repeats], args.cpu)
        print(f"{task:16} {pinned:14.1f} {unpinned:10.1f} {raw:20.1f}")


def _step_until_stop_us(task: str, steps: int, repeats: int) -> float:
    """``basilisk_step_us`` with ``driver="StepUntilStop"`` (positional arguments, for ``run_isolated``)."""
    return basilisk_step_us(task, steps, repeats, driver="StepUntilStop")


if __name__ == "__main__":
    main()
