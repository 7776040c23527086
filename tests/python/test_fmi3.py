"""FMI 3.0 archives (issue 13, item 3): fmpy drives target/fmu/fmi3/*.fmu in Co-Simulation and
Model Exchange, with one station and with a blade of stations.

Truths, each independent of the FMI 3 layer under test:
- the FMI 2.0 FMU (target/fmu/DynamicStall.fmu, the same model code behind the FMI 2 API the
  rest of the suite checks): each station of an FMI 3 instance is one FMI 2 instance
  (docs/fmi3.md; the spec of issue 13), so with the same inputs, parameters and steps the
  FMI 3 outputs must equal the FMI 2 ones bit for bit — Co-Simulation over the paper's
  prescribed cases (Laxman and Venkatesan 2007, Section III.A, dynstall.cases), Model
  Exchange derivatives and event indicators at the same states and inputs, and the same
  CVODE integration;
- a blade of 4 stations, each with its own motion (mean, amplitude and frequency of pitch,
  plunge, velocity) and semichord, equals 4 separate FMI 2 runs bit for bit;
- FMI 3.0 rules: the array layout (each variable's N elements contiguous, in the order of the
  value references), fmi3DoStep's out-arguments, stations settable only in configuration
  mode, fmpy's validator (schema, model structure, start values) reports nothing.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.fmi3 import FMU3Model, FMU3Slave, fmi3LogMessageCallback
from fmpy.validation import validate_fmu

from dynstall import cases as vc
from dynstall.fmu import Fmu, collectors, event_iteration, make_callbacks, set_values, unique_name
from dynstall.model_exchange import ExactInputCVode, ExactInputs, pitch_motion
from dynstall.motion import Motion, combine, harmonic_pitch, harmonic_plunge, pulsating_velocity, run_motion

from conftest import REPO, full_run

FMU2_DIR = REPO / "target" / "fmu"
FMU3_DIR = FMU2_DIR / "fmi3"
DS2, DS3 = FMU2_DIR / "DynamicStall.fmu", FMU3_DIR / "DynamicStall.fmu"
SECTION3 = FMU3_DIR / "AirfoilSection.fmu"
STATIONS_VR = 700
INPUTS = ("pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity",
          "plunge_acceleration", "velocity", "velocity_rate")
OUTPUTS = ("CL", "CM", "CD", "lift", "moment", "drag", "alpha_eff", "mach")
FMI3_OK, FMI3_ERROR = 0, 3


@pytest.fixture(scope="module", autouse=True)
def _fmus_exist():
    # scripts/build-fmu writes every one of them (scripts/test runs it first): a missing archive is
    # a failure, never a skip that would pass the whole FMI 3 suite unseen
    for f in (DS2, DS3, SECTION3):
        if not f.exists():
            pytest.fail(f"{f} not built: build it with scripts/build-fmu (scripts/test does)")


@pytest.fixture(scope="module")
def fmi2():
    package = Fmu(DS2)
    yield package
    package.close()


@pytest.fixture(scope="module")
def ds3():
    tmp = tempfile.mkdtemp(prefix="fmi3_ds_")
    unzip = extract(str(DS3), tmp)
    yield unzip, read_model_description(unzip)
    shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------- an FMI 3 blade


class Blade:
    """One fmpy FMU3Slave/FMU3Model of DynamicStall with `stations` stations (set in
    configuration mode), its messages collected, values set and read by name and station."""

    def __init__(self, unzip, md, stations: int = 1, kind: str = "cs"):
        self.md, self.n = md, stations
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []
        cls = FMU3Slave if kind == "cs" else FMU3Model
        iface = md.coSimulation if kind == "cs" else md.modelExchange
        self.fmu = cls(guid=md.guid, unzipDirectory=unzip, modelIdentifier=iface.modelIdentifier,
                       instanceName=unique_name("fmi3_"))

        def log(_env, status, category, message):
            self.messages.append((status, (category or b"").decode(), (message or b"").decode()))

        self.fmu.instantiate(loggingOn=True, logMessage=log)
        self.time = 0.0
        if stations != 1:
            self.fmu.enterConfigurationMode()
            self.fmu.setUInt64([STATIONS_VR], [stations])
            self.fmu.exitConfigurationMode()

    def vr(self, name):
        return self.vars[name].valueReference

    def set(self, name, value):
        """A shared value (scalar) or a per-station list; enumerations by item name."""
        v = self.vars[name]
        values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value]
        if v.type == "Float64":
            self.fmu.setFloat64([v.valueReference], [float(x) for x in values])
        elif v.type == "Enumeration":
            items = {i.name: int(i.value) for i in v.declaredType.items}
            self.fmu.setInt64([v.valueReference], [items[x] if isinstance(x, str) else int(x) for x in values])
        elif v.type == "Int32":
            self.fmu.setInt32([v.valueReference], [int(x) for x in values])
        elif v.type == "Boolean":
            self.fmu.setBoolean([v.valueReference], [bool(x) for x in values])
        elif v.type == "String":
            self.fmu.setString([v.valueReference], [str(x) for x in values])
        else:
            raise TypeError(f"{name}: {v.type}")

    def initialize(self, params: dict, inputs: dict):
        for name, value in params.items():
            self.set(name, value)
        self.fmu.enterInitializationMode(startTime=0.0)
        self.set_inputs(inputs)
        self.fmu.exitInitializationMode()

    def set_inputs(self, inputs: dict):
        """{name: [value per station]}, all in one fmi3SetFloat64 call."""
        names = list(inputs)
        flat = [float(x) for n in names for x in inputs[n]]
        self.fmu.setFloat64([self.vr(n) for n in names], flat)

    def get(self, names) -> np.ndarray:
        """[variable, station] from one fmi3GetFloat64 call."""
        out = self.fmu.getFloat64([self.vr(n) for n in names], len(names) * self.n)
        return np.array(out).reshape(len(names), self.n)

    def free(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()


def station_inputs(motions, t) -> dict:
    values = [m.values(t) for m in motions]
    return {n: [v[n] for v in values] for n in INPUTS if n in values[0]}


def run_blade(unzip, md, motions, params, per_station, step, n_steps):
    """The FMI 3 blade through the motions (one per station) as dynstall.motion.run_motion
    drives an FMI 2 instance: at each t_k set every input, read the outputs, step.
    Returns {output: array [time, station]} and every fmi3DoStep's out-arguments."""
    blade = Blade(unzip, md, len(motions))
    try:
        blade.initialize({**params, **per_station}, station_inputs(motions, 0.0))
        times = step * np.arange(n_steps + 1)
        rows, returns = [], []
        for k, t in enumerate(times):
            t = float(t)
            blade.set_inputs(station_inputs(motions, t))
            rows.append(blade.get(OUTPUTS))
            if k < n_steps:
                h = float(times[k + 1]) - t
                returns.append((h, t, blade.fmu.doStep(t, h)))
        data = np.array(rows)  # [time, output, station]
        return {n: data[:, i, :] for i, n in enumerate(OUTPUTS)}, returns
    finally:
        blade.free()


def run_fmi2(fmi2, motion, params, step, n_steps):
    inst = fmi2.instance(params, motion.values(0.0))
    try:
        return run_motion(inst, motion, step, n_steps=n_steps, outputs=OUTPUTS)
    finally:
        inst.free()


def assert_bits_equal(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    same = a.view(np.uint64) == b.view(np.uint64)
    if not same.all():
        i = np.argwhere(~same)[0]
        pytest.fail(f"{what}: first difference at {tuple(i)}: {a[tuple(i)]!r} != {b[tuple(i)]!r} "
                    f"({np.count_nonzero(~same)} of {same.size} values differ)")


# --------------------------------------------------------------------------- the description


def test_both_archives_are_fmi3_and_fmpy_validate_reports_nothing():
    for path in (DS3, SECTION3):
        problems = validate_fmu(str(path))
        assert problems == [], f"{path.name}: {problems}"
        r = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
        assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr
        md = read_model_description(str(path))
        md2 = read_model_description(str(FMU2_DIR / path.name))
        assert md.fmiVersion == "3.0"
        assert md.guid == md2.guid, "instantiationToken = the FMI 2 guid"
        assert md.coSimulation is not None and md.modelExchange is not None
        # Same value references, same names (FMI 3 VR = FMI 2 VR for every variable).
        by_vr3 = {v.valueReference: v.name for v in md.modelVariables}
        for v in md2.modelVariables:
            assert by_vr3.get(v.valueReference) == v.name, (path.name, v.name)


def test_array_variables_are_dimensioned_by_stations_and_shared_parameters_are_scalars(ds3):
    _, md = ds3
    md2 = read_model_description(str(DS2))
    by_name = {v.name: v for v in md.modelVariables}
    stations = by_name["stations"]
    assert (stations.valueReference, stations.type, stations.causality, stations.variability) == \
        (STATIONS_VR, "UInt64", "structuralParameter", "fixed")
    assert int(stations.start) == 1
    per_station = {"semichord", "span"}
    for v2 in md2.modelVariables:
        v = by_name[v2.name]
        arrayed = v2.causality in ("input", "output", "local") or v2.name in per_station
        dims = [d.valueReference for d in v.dimensions]
        assert dims == ([STATIONS_VR] if arrayed else []), (v.name, dims)
    assert len(md.derivatives) == 8 and len(md.eventIndicators) == 1


# --------------------------------------------------------------------------- CS, one station


CS_MODELS = ("modified", "petot", "quasi_steady")


def case_params(case, model):
    return {"model": model, "rates": "inputs", **case.params}


@pytest.mark.parametrize("model", CS_MODELS)
@pytest.mark.parametrize("key", list(vc.paper_cases()))
def test_one_station_equals_fmi2_bit_for_bit_on_every_paper_case(fmi2, ds3, key, model, request):
    """One cycle of each case at the paper's step (every case and model; with --full the
    cycles the validation runs: settle + 2)."""
    case = vc.paper_cases()[key]
    n = vc.steps_per_cycle_for(case, None)
    cycles = case.settle_cycles() + 2 if full_run(request.config) else 1
    step = case.period_s / n
    params = case_params(case, model)
    shared = {k: v for k, v in params.items() if k != "semichord"}
    ref = run_fmi2(fmi2, case.motion, params, step, n * cycles)
    got, returns = run_blade(*ds3, [case.motion], shared, {"semichord": [params["semichord"]]}, step, n * cycles)
    for name in OUTPUTS:
        assert_bits_equal(got[name][:, 0], ref[name], f"{key} {model} {name}")
    for h, t, (event, terminate, early, last) in returns:
        assert (event, terminate, early) == (False, False, False)
        assert last == t + h


# --------------------------------------------------------------------------- CS, a blade


def blade_motions():
    """Four stations, four different motions (NACA 0012, rates exact): the paper's k = 0.1
    pitch, its Fig. 7b combined case, a plunging station and a pulsating-flow station."""
    cases = vc.paper_cases()
    deg = math.pi / 180
    return [
        cases["pitch_k0.1"].motion,
        cases["combined_theta12"].motion,
        combine(pitch=harmonic_pitch(4 * deg, 3 * deg, 31.0), plunge=harmonic_plunge(0.05, 17.0, velocity=70.0),
                velocity=Motion(velocity=lambda t: 70.0)),
        combine(pitch=harmonic_pitch(13 * deg, 7 * deg, 9.0, phase=0.7),
                velocity=pulsating_velocity(45.0, 0.3, 9.0, phase=0.2)),
    ]


SEMICHORDS = [0.2, 0.2, 0.35, 0.12]
SPANS = [1.0, 0.5, 1.0, 2.0]


@pytest.mark.parametrize("model", ("modified", "petot"))
def test_four_stations_with_four_motions_equal_four_fmi2_runs_bit_for_bit(fmi2, ds3, model, request):
    motions = blade_motions()
    step, n_steps = 0.00314, (2000 if full_run(request.config) else 400)
    shared = {"model": model, "rates": "inputs", "airfoil": "naca0012"}
    got, returns = run_blade(*ds3, motions, shared, {"semichord": SEMICHORDS, "span": SPANS}, step, n_steps)
    for s, m in enumerate(motions):
        ref = run_fmi2(fmi2, m, {**shared, "semichord": SEMICHORDS[s], "span": SPANS[s]}, step, n_steps)
        for name in OUTPUTS:
            assert_bits_equal(got[name][:, s], ref[name], f"{model} station {s} {name}")
    # The stations really differ (else the test could not tell a layout error).
    assert np.ptp(got["CL"][-1]) > 0.1
    assert all(r[2] == (False, False, False, r[1] + r[0]) for r in returns)


def test_stations_is_refused_outside_configuration_mode_and_zero_is_refused(ds3):
    blade = Blade(*ds3, stations=1)
    try:
        with pytest.raises(FMICallException):
            blade.fmu.setUInt64([STATIONS_VR], [4])  # Instantiated, not configuration mode
        assert any(s == FMI3_ERROR and "stations" in t for s, _, t in blade.messages), blade.messages
        blade.fmu.enterConfigurationMode()
        with pytest.raises(FMICallException):
            blade.fmu.setUInt64([STATIONS_VR], [0])
        assert any(s == FMI3_ERROR and "stations" in t and "0" in t for s, _, t in blade.messages), blade.messages
        blade.fmu.setUInt64([STATIONS_VR], [3])
        blade.fmu.exitConfigurationMode()
        blade.n = 3
        blade.fmu.enterInitializationMode(startTime=0.0)
        assert blade.fmu.getUInt64([STATIONS_VR]) == [3]
        assert blade.get(["semichord"]).tolist() == [[0.2, 0.2, 0.2]], "start values on every station"
        blade.fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            blade.fmu.setUInt64([STATIONS_VR], [2])  # Step mode
        assert blade.fmu.getUInt64([STATIONS_VR]) == [3]
    finally:
        blade.free()


# --------------------------------------------------------------------------- ME


def _me2(fmi2, params):
    name = unique_name("fmi2me_")
    collectors[name] = []
    md = fmi2.md
    fmu = FMU2Model(guid=md.guid, unzipDirectory=str(fmi2.unzip_dir),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    fmu.instantiate(callbacks=make_callbacks())
    set_values(fmu, md, params)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, name


def _fmi2_derivatives(fmu, x, inputs, md, nz):
    fmu.setContinuousStates((ctypes.c_double * len(x))(*x), len(x))
    by_name = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setReal([by_name[n] for n in inputs], list(inputs.values()))
    dx, z = (ctypes.c_double * len(x))(), (ctypes.c_double * nz)()
    fmu.getDerivatives(dx, len(x))
    fmu.getEventIndicators(z, nz)
    return list(dx), list(z)


@pytest.mark.parametrize("model", ("modified", "petot", "quasi_steady"))
@pytest.mark.parametrize("stations", (1, 4))
def test_model_exchange_derivatives_per_station_equal_fmi2_bit_for_bit(fmi2, ds3, model, stations):
    """At random states and each station's own inputs (attached and stalled), the FMI 3
    derivatives (variable-major: x1[0..N], x2[0..N], ...) and event indicators equal FMI 2's
    at that station's states and inputs."""
    rng = np.random.default_rng(13)
    motions = blade_motions()[:stations] if stations > 1 else [vc.paper_cases()["pitch_k0.1"].motion]
    semichord = SEMICHORDS[:stations] if stations > 1 else [0.2]
    shared = {"model": model, "rates": "inputs", "airfoil": "naca0012"}
    blade = Blade(*ds3, stations=stations, kind="me")
    refs = []
    try:
        blade.initialize({**shared, "semichord": semichord}, station_inputs(motions, 0.0))
        blade.fmu.updateDiscreteStates()
        blade.fmu.enterContinuousTimeMode()
        nx = blade.fmu.getNumberOfContinuousStates()
        nz = blade.fmu.getNumberOfEventIndicators()
        assert (nx, nz) == (8 * stations, stations)
        for s in range(stations):
            fmu, name = _me2(fmi2, {**shared, "semichord": semichord[s]})
            set_values(fmu, fmi2.md, motions[s].values(0.0))
            fmu.exitInitializationMode()
            event_iteration(fmu)
            fmu.enterContinuousTimeMode()
            refs.append((fmu, name))
        nominal = np.array([1.0, 1000.0, 100.0, 10000.0, 10.0, 1000.0, 10.0, 1000.0])
        for t in np.linspace(0.0, 0.2, 7):
            x = rng.normal(size=(8, stations)) * nominal[:, None] * 0.3  # [state, station]
            inputs = station_inputs(motions, float(t))
            blade.fmu.setTime(float(t))
            blade.fmu.setContinuousStates((ctypes.c_double * nx)(*x.ravel()), nx)
            blade.set_inputs(inputs)
            dx3, z3 = (ctypes.c_double * nx)(), (ctypes.c_double * nz)()
            blade.fmu.getContinuousStateDerivatives(dx3, nx)
            blade.fmu.getEventIndicators(z3, nz)
            dx3 = np.array(dx3).reshape(8, stations)
            for s, (fmu, _) in enumerate(refs):
                fmu.setTime(float(t))
                dx2, z2 = _fmi2_derivatives(fmu, list(x[:, s]), {n: v[s] for n, v in inputs.items()},
                                            fmi2.md, 1)
                assert_bits_equal(dx3[:, s], dx2, f"{model} t={t} station {s} derivatives")
                assert_bits_equal([z3[s]], z2, f"{model} t={t} station {s} event indicator")
            xs = (ctypes.c_double * nx)()
            blade.fmu.getContinuousStates(xs, nx)
            assert_bits_equal(np.array(xs).reshape(8, stations), x, "fmi3GetContinuousStates layout")
    finally:
        blade.free()
        for fmu, name in refs:
            fmu.terminate()
            fmu.freeInstance()
            collectors.pop(name, None)


class _Fmi3Adapter:
    """fmpy's CVODE wrapper and ExactInputs call fmu.setReal: the FMI 3 one is setFloat64."""

    def __init__(self, fmu):
        self.fmu = fmu

    def setReal(self, vrs, values):
        self.fmu.setFloat64(vrs, values)


def _cvode(fmu, nx, nz, get_dx, inputs, period):
    solver = ExactInputCVode(nx=nx, nz=nz, get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                             get_dx=get_dx, get_z=fmu.getEventIndicators,
                             get_nominals=fmu.getNominalsOfContinuousStates, set_time=fmu.setTime,
                             input=inputs, startTime=0.0, maxStep=period / 50, relativeTolerance=1e-8,
                             maxNumSteps=100000)
    return solver


def _integrate(fmu, solver, inputs, times, enter_event, iterate, enter_ct, read):
    t, rows, events = 0.0, [], 0
    for t_out in times:
        while t < t_out and not math.isclose(t, t_out, rel_tol=0, abs_tol=1e-12):
            state_event, _, t = solver.step(t, float(t_out))
            fmu.setTime(t)
            inputs.apply(t)
            if state_event:
                events += 1
                enter_event()
                iterate()
                enter_ct()
                solver.reset(t)
        fmu.setTime(float(t_out))
        inputs.apply(float(t_out))
        rows.append(read())
    return np.array(rows), events


def _fmi3_event_iteration(fmu):
    while True:
        needed, terminate, *_ = fmu.updateDiscreteStates()
        assert not terminate
        if not needed:
            return


def test_model_exchange_with_cvode_equals_fmi2_model_exchange_bit_for_bit(fmi2, ds3):
    """The deep-stall pitch case (θ = 15 + 10 cos ωt deg, k = 0.1) over two cycles through
    fmpy's CVODE with the inputs exact at every evaluation, stall events included: the
    same solver on the same function values gives the same numbers."""
    inputs_at, omega = pitch_motion()
    period = 2 * math.pi / omega
    times = np.linspace(0.0, 2 * period, 201)
    params = {"model": 3, "rates": 1, "semichord": 0.2}
    md2 = fmi2.md
    vrs2 = [next(v.valueReference for v in md2.modelVariables if v.name == n) for n in ("CL", "CM", "CD")]

    fmu2, name = _me2(fmi2, params)
    try:
        inputs2 = ExactInputs(fmu2, md2, inputs_at)
        inputs2.apply(0.0)
        fmu2.exitInitializationMode()
        event_iteration(fmu2)
        fmu2.enterContinuousTimeMode()
        solver2 = _cvode(fmu2, 8, 1, fmu2.getDerivatives, inputs2, period)
        ref, events2 = _integrate(fmu2, solver2, inputs2, times, fmu2.enterEventMode,
                                  lambda: event_iteration(fmu2), fmu2.enterContinuousTimeMode,
                                  lambda: fmu2.getReal(vrs2))
        del solver2
    finally:
        fmu2.terminate()
        fmu2.freeInstance()
        collectors.pop(name, None)

    blade = Blade(*ds3, stations=1, kind="me")
    try:
        blade.set("model", 3)
        blade.set("rates", 1)
        blade.set("semichord", 0.2)
        blade.fmu.enterInitializationMode(startTime=0.0)
        adapter = _Fmi3Adapter(blade.fmu)
        inputs3 = ExactInputs(adapter, blade.md, inputs_at)
        inputs3.apply(0.0)
        blade.fmu.exitInitializationMode()
        _fmi3_event_iteration(blade.fmu)
        blade.fmu.enterContinuousTimeMode()
        solver3 = _cvode(blade.fmu, 8, 1, blade.fmu.getContinuousStateDerivatives, inputs3, period)
        got, events3 = _integrate(blade.fmu, solver3, inputs3, times, blade.fmu.enterEventMode,
                                  lambda: _fmi3_event_iteration(blade.fmu), blade.fmu.enterContinuousTimeMode,
                                  lambda: blade.get(["CL", "CM", "CD"])[:, 0])
        del solver3
    finally:
        blade.free()
    assert events2 == 4, "two stall onsets and two reattachments in two cycles"
    assert events3 == events2
    assert_bits_equal(got, ref, "ME CL, CM, CD through CVODE")
