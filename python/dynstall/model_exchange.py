"""A small Model Exchange host: fmpy's FMU2Model and its CVODE wrapper, with the inputs set
*exactly* (from a function of time) before every right-hand side and event indicator
evaluation, and the FMI 2.0 event iteration at every state event; and the Co-Simulation run
it is compared with. FMUs are unzipped and logged through dynstall.fmu (the one FMU helper).

fmpy's own simulate_fmu(fmi_type="ModelExchange") interpolates inputs from a table, and sets
them only before event-indicator evaluations; for a comparison at 1e-4 the inputs must be the
exact motion, hence this loop.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from fmpy.fmi2 import FMU2Model
from fmpy.sundials import CVodeSolver
from fmpy.sundials.libraries import sundials_cvode

from dynstall.fmu import Fmu, collectors, event_iteration, make_callbacks, set_values, unique_name
from dynstall.paths import REPO

FMU_DIR = REPO / "target" / "fmu"
DEG = math.pi / 180.0


class ExactInputs:
    """fmpy's Input protocol (apply, nextEvent), from a function t -> {name: value}."""

    def __init__(self, fmu, md, inputs_at):
        self.fmu, self.inputs_at = fmu, inputs_at
        by_name = {v.name: v for v in md.modelVariables}
        self.names = list(inputs_at(0.0))
        self.vrs = [by_name[n].valueReference for n in self.names]

    def apply(self, time, continuous=True, discrete=True, after_event=False):
        values = self.inputs_at(time)
        self.fmu.setReal(self.vrs, [float(values[n]) for n in self.names])

    def nextEvent(self, time):
        return math.inf


class ExactInputCVode(CVodeSolver):
    """fmpy's CVODE wrapper with the inputs set at every right-hand side evaluation too."""

    def f(self, t, y, ydot, user_data):
        self.input.apply(t)
        return super().f(t, y, ydot, user_data)

    def stats(self) -> dict:
        out = {}
        for key, fn in (("steps", "CVodeGetNumSteps"), ("rhs_evaluations", "CVodeGetNumRhsEvals"),
                        ("error_test_failures", "CVodeGetNumErrTestFails"),
                        ("root_evaluations", "CVodeGetNumGEvals")):
            n = ctypes.c_long(0)
            getattr(sundials_cvode, fn)(ctypes.c_void_p(self.cvode_mem), ctypes.byref(n))
            out[key] = n.value
        return out


def run_model_exchange(fmu_path, params: dict, inputs_at, times, outputs, rtol=1e-9, max_step=None):
    """Integrates the FMU in Model Exchange with CVODE (BDF) from t = 0, inputs exact; returns
    ({output: array at `times`}, {CVODE statistics, state events, restarts})."""
    package = Fmu(fmu_path)
    md = package.md
    name = unique_name("me")
    collectors[name] = messages = []
    try:
        fmu = FMU2Model(guid=md.guid, unzipDirectory=str(package.unzip_dir),
                        modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
        fmu.instantiate(callbacks=make_callbacks())
        set_values(fmu, md, params)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        inputs = ExactInputs(fmu, md, inputs_at)
        inputs.apply(0.0)
        fmu.exitInitializationMode()
        event_iteration(fmu, md.modelName)
        fmu.enterContinuousTimeMode()
        span = float(times[-1]) if len(times) else 1.0
        solver = ExactInputCVode(
            nx=md.numberOfContinuousStates, nz=md.numberOfEventIndicators,
            get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
            get_dx=fmu.getDerivatives, get_z=fmu.getEventIndicators,
            get_nominals=fmu.getNominalsOfContinuousStates, set_time=fmu.setTime,
            input=inputs, startTime=0.0, maxStep=max_step or span / 50.0,
            relativeTolerance=rtol, maxNumSteps=100000)
        by_name = {v.name: v for v in md.modelVariables}
        reals = [by_name[n].valueReference for n in outputs if by_name[n].type == "Real"]
        rows, t, events, totals = [], 0.0, 0, {}
        for t_out in times:
            while t < t_out and not math.isclose(t, t_out, rel_tol=0, abs_tol=1e-12):
                state_event, _, t = solver.step(t, float(t_out))
                fmu.setTime(t)
                inputs.apply(t)
                if state_event:
                    events += 1
                    fmu.enterEventMode()
                    event_iteration(fmu, md.modelName)
                    fmu.enterContinuousTimeMode()
                    # CVodeReInit zeroes CVODE's counters: keep the ones so far.
                    for key, n in solver.stats().items():
                        totals[key] = totals.get(key, 0) + n
                    solver.reset(t)
            fmu.setTime(float(t_out))
            inputs.apply(float(t_out))
            rows.append(list(fmu.getReal(reals)))
        stats = {key: totals.get(key, 0) + n for key, n in solver.stats().items()}
        stats["state_events"] = events
        fmu.terminate()
        fmu.freeInstance()
        del solver
        data = np.array(rows)
        return {n: data[:, j] for j, n in enumerate(n for n in outputs if by_name[n].type == "Real")}, stats
    finally:
        collectors.pop(name, None)
        package.close()


def run_co_simulation(fmu_path, params: dict, inputs_at, step, n_steps, outputs):
    """Steps the FMU in Co-Simulation (dynstall.fmu.Instance); the outputs at every
    communication point are read after the exact inputs of that instant are set."""
    package = Fmu(fmu_path)
    inst = package.instance(params, inputs_at(0.0))
    try:
        rows = []
        for i in range(n_steps + 1):
            inst.set_many(inputs_at(i * step))
            rows.append(inst.get_reals(outputs))
            if i < n_steps:
                inst.step(step)
        data = np.array(rows)
        return np.arange(n_steps + 1) * step, {n: data[:, j] for j, n in enumerate(outputs)}
    finally:
        inst.free()
        package.close()


def pitch_motion(theta0_deg=15.0, theta1_deg=10.0, k=0.1, velocity=99.0, semichord=0.2):
    """The paper's prescribed pitch, theta = theta0 + theta1 cos(omega t), omega = k V / b, exact
    rates (Laxman and Venkatesan 2007, Section III.A); returns (inputs_at, omega)."""
    omega = k * velocity / semichord
    th0, th1 = theta0_deg * DEG, theta1_deg * DEG

    def inputs_at(t):
        c, s = math.cos(omega * t), math.sin(omega * t)
        return {"pitch": th0 + th1 * c, "pitch_rate": -th1 * omega * s,
                "pitch_acceleration": -th1 * omega * omega * c, "velocity": velocity}
    return inputs_at, omega
