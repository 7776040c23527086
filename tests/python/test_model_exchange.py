"""FMI 2.0 Model Exchange of both FMUs (issue 12, items 1, 2 and the ME part of 6).

Truths, each independent of the code under test:
- DynamicStall: the Co-Simulation FMU on the paper's prescribed pitch case (Laxman and
  Venkatesan 2007, Section III.A: theta = 15 + 10 cos(omega t) deg, k = 0.1, V = 99 m/s,
  b = 0.2 m), exact rates as inputs, at a communication step fine enough that its own
  discretization error is below 1e-4: Model Exchange integrated by CVODE must agree with it.
- AirfoilSection: free vibration of the uncoupled section (cg_offset = 0) is h0 cos(w t),
  w = sqrt(K_h / m), and phi0 cos(w_phi t), w_phi = sqrt(K_phi / I_phi) (Eq. 24 without loads).
- The event indicator is |alpha_eff| - theta_d(M), theta_d = 15 (1 - M^2) deg (Appendix I,
  below Eq. A2), computed here by hand.
- The FMI 2.0 state machine (section 3.2.3): calls in the wrong state return fmi2Error.
- fmpy validate reports nothing.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model

from dynstall.fmu import PAPER_START, set_values
from dynstall.model_exchange import FMU_DIR, DEG, pitch_motion, run_co_simulation, run_model_exchange

DS = FMU_DIR / "DynamicStall.fmu"
SECTION = FMU_DIR / "AirfoilSection.fmu"
MODELS = {"quasi_steady": 1, "petot": 2, "modified": 3}


@pytest.fixture(scope="module", autouse=True)
def _fmus_exist():
    # a missing archive is a failure, never a skip (scripts/build-fmu writes both; scripts/test runs it)
    for f in (DS, SECTION):
        if not f.exists():
            pytest.fail(f"{f} not built: build it with scripts/build-fmu (scripts/test does)")


# ------------------------------------------------------------- ME = CS on the paper's case

@pytest.mark.parametrize("model", list(MODELS))
def test_model_exchange_with_cvode_equals_co_simulation_over_the_last_cycle(model):
    """Deep stall (alpha up to 25 deg, theta_d = 13.65 deg at M = 0.3): CVODE through every
    stall onset and reattachment (two state events a cycle) without failure, and CL, CM, CD
    within 1e-4 of Co-Simulation over the fifth cycle. Co-Simulation at step 0.000785 s
    (the paper's 0.00314 s / 4): its motion polynomials make it second order in the step,
    2e-3 off at 0.00314 s (docs/model-exchange.md has the convergence table)."""
    inputs, omega = pitch_motion()
    period = 2 * math.pi / omega
    step = 0.00314 / 4
    params = {"model": MODELS[model], "rates": 1, "semichord": 0.2, **PAPER_START}
    n = int(round(5 * period / step))
    t, cs = run_co_simulation(DS, params, inputs, step, n, ["CL", "CM", "CD"])
    me, stats = run_model_exchange(DS, params, inputs, t, ["CL", "CM", "CD"], rtol=1e-9)
    last = t >= t[-1] - period
    diff = {k: float(np.max(np.abs(me[k][last] - cs[k][last]))) for k in ("CL", "CM", "CD")}
    print(f"{model}: max |ME - CS| over the last cycle {diff}; CVODE {stats}")
    assert stats["state_events"] == 10  # |alpha_eff| crosses theta_d twice per cycle
    for k, d in diff.items():
        assert d <= 1e-4, f"{model} {k}: {d}"


def test_fmpy_simulate_fmu_model_exchange_through_deep_stall():
    """fmpy's own ME driver (simulate_fmu, CVode, a dense input table) runs the deep-stall
    case without solver failure and stops at every event. (fmpy 0.3.32 sets the inputs only
    before event-indicator evaluations, not before derivative evaluations, so its accuracy
    is that of the table's density; the accuracy test above uses dynstall.model_exchange's exact inputs.)"""
    inputs, omega = pitch_motion()
    period = 2 * math.pi / omega
    tt = np.linspace(0.0, 2 * period, 20001)
    rows = [tuple([t] + [inputs(t)[n] for n in ("pitch", "pitch_rate", "pitch_acceleration", "velocity")])
            for t in tt]
    signals = np.array(rows, dtype=[("time", float), ("pitch", float), ("pitch_rate", float),
                                    ("pitch_acceleration", float), ("velocity", float)])
    r = simulate_fmu(str(DS), fmi_type="ModelExchange", solver="CVode", stop_time=tt[-1],
                     output_interval=period / 200, input=signals, relative_tolerance=1e-6,
                     start_values={"model": 3, "rates": 1, "semichord": 0.2, "initial_state": 2},
                     output=["CL", "stalled"], record_events=True)
    assert np.all(np.isfinite(r["CL"]))
    assert 1.0 < r["CL"].max() < 3.0
    switches = np.count_nonzero(np.diff(r["stalled"].astype(int)))
    assert switches == 4, switches


# ------------------------------------------------------------- section: closed form

def test_section_free_vibration_through_fmpy_cvode_matches_the_closed_form():
    m, k_h, i_phi, k_phi = 7.95, 4396.0, 0.115, 734.2
    r = simulate_fmu(str(SECTION), fmi_type="ModelExchange", solver="CVode", stop_time=1.0,
                     output_interval=1e-3, relative_tolerance=1e-9,
                     start_values={"plunge_start": 0.01, "twist_start": 0.002},
                     output=["plunge", "twist", "plunge_acceleration"])
    t = r["time"]
    err_h = np.max(np.abs(r["plunge"] - 0.01 * np.cos(math.sqrt(k_h / m) * t)))
    err_phi = np.max(np.abs(r["twist"] - 0.002 * np.cos(math.sqrt(k_phi / i_phi) * t)))
    print(f"free vibration: max |h - h0 cos wt| = {err_h:.2e} m, max |phi - phi0 cos wt| = {err_phi:.2e} rad")
    assert err_h < 1e-7 and err_phi < 1e-7
    # The acceleration output is the derivative of the rate: -w^2 h.
    assert np.max(np.abs(r["plunge_acceleration"] + k_h / m * r["plunge"])) < 1e-9


# ------------------------------------------------------------- FMI rules

def _model(path, name="rules"):
    """An instantiated FMU2Model whose messages are collected (dynstall.fmu's logger) in
    `fmu.messages`."""
    from dynstall.fmu import collectors, make_callbacks, unique_name

    md = read_model_description(str(path))
    tmp = tempfile.mkdtemp(prefix="me_rules_")
    unzip = extract(str(path), tmp)
    name = unique_name(name)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName=name)
    fmu.messages = collectors[name] = []
    fmu.instantiate(callbacks=make_callbacks())
    return fmu, md, tmp


def _logged(fmu) -> str:
    return "\n".join(text for _, _, text in fmu.messages)


def _vr(md, name):
    return next(v.valueReference for v in md.modelVariables if v.name == name)


def _initialized(params=None, inputs=None):
    fmu, md, tmp = _model(DS)
    set_values(fmu, md, {"rates": 1, **PAPER_START, **(params or {})})
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    set_values(fmu, md, inputs or {})
    fmu.exitInitializationMode()
    return fmu, md, tmp


def test_event_indicator_is_the_stall_margin_and_changes_sign_at_theta_d():
    fmu, md, tmp = _initialized()
    try:
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        pitch, plunge_velocity = _vr(md, "pitch"), _vr(md, "plunge_velocity")
        for v in (99.0, 150.0):
            mach = v / 330.0
            theta_d = 15.0 * (1.0 - mach * mach)
            fmu.setReal([_vr(md, "velocity")], [v])
            for alpha_deg in (theta_d - 1e-6, theta_d + 1e-6, -theta_d - 1e-6, -theta_d + 1e-6, 0.0, 20.0):
                # Half of alpha_eff from pitch, half from plunge velocity (alpha = theta + hdot / V).
                fmu.setReal([pitch, plunge_velocity], [0.5 * alpha_deg * DEG, 0.5 * alpha_deg * DEG * v])
                z = _indicators(fmu)
                expected = abs(alpha_deg) - theta_d
                assert z == pytest.approx(expected, abs=1e-9), (v, alpha_deg)
                assert (z >= 0) == (abs(alpha_deg) >= theta_d)
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)


def _indicators(fmu, n=1):
    import ctypes
    z = (ctypes.c_double * n)()
    fmu.getEventIndicators(z, n)
    return z[0]


def test_stalled_changes_only_at_events():
    fmu, md, tmp = _initialized(inputs={"pitch": 10 * DEG})
    try:
        stalled = _vr(md, "stalled")
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        assert fmu.getBoolean([stalled]) == [False]
        fmu.setReal([_vr(md, "pitch")], [20 * DEG])  # past theta_d = 13.65 deg
        assert _indicators(fmu) > 0
        assert fmu.getBoolean([stalled]) == [False], "stalled is discrete: it waits for the event"
        fmu.enterEventMode()
        needed, terminate, *_ = fmu.newDiscreteStates()
        assert not needed and not terminate
        assert fmu.getBoolean([stalled]) == [True]
    finally:
        fmu.terminate()
        fmu.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)


def test_calls_in_the_wrong_state_are_errors():
    import ctypes
    fmu, md, tmp = _model(DS)
    try:
        x = (ctypes.c_double * 8)()
        with pytest.raises(FMICallException):
            fmu.getDerivatives(x, 8)  # Instantiated
        with pytest.raises(FMICallException):
            fmu.setTime(0.1)  # Instantiated
        set_values(fmu, md, {"rates": 1, "reverse_flow": 1})  # velocity <= 0 refused
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        with pytest.raises(FMICallException):
            fmu.enterContinuousTimeMode()  # InitializationMode
        fmu.exitInitializationMode()  # -> EventMode
        with pytest.raises(FMICallException):
            fmu.setContinuousStates(x, 8)  # only in ContinuousTimeMode
        with pytest.raises(FMICallException):
            fmu.completedIntegratorStep()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        with pytest.raises(FMICallException):
            fmu.newDiscreteStates()  # only in EventMode
        with pytest.raises(FMICallException):
            fmu.getDerivatives(x, 7)  # wrong nx
        with pytest.raises(FMICallException):
            fmu.setInteger([_vr(md, "model")], [2])  # fixed parameter after initialization
        # A Co-Simulation function on a Model Exchange instance.
        do_step = fmu.dll.fmi2DoStep
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        status = do_step(fmu.component, 0.0, 0.01, 1)
        assert status == 3
        # Bad input: the message names the variable and the value; the state is kept.
        fmu.getDerivatives(x, 8)
        before = list(x)
        with pytest.raises(FMICallException):
            fmu.setReal([_vr(md, "velocity")], [-5.0])
        fmu.getDerivatives(x, 8)
        assert list(x) == before
        bad = (ctypes.c_double * 8)(*([0.0] * 7 + [float("nan")]))
        with pytest.raises(FMICallException):
            fmu.setContinuousStates(bad, 8)
        fmu.getDerivatives(x, 8)
        assert list(x) == before
        out = _logged(fmu)
        assert "velocity = -5" in out
        assert "x[7] (drag_stall_rate) = NaN" in out
        assert "only; this instance was instantiated for Model Exchange" in out
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)


def test_rates_differentiate_is_refused_in_model_exchange_with_the_reason():
    fmu, md, tmp = _model(DS)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        with pytest.raises(FMICallException):
            fmu.exitInitializationMode()
        out = _logged(fmu)
        assert "rates = differentiate (2): Model Exchange has no communication steps" in out
        assert "set rates = inputs (1)" in out
    finally:
        fmu.freeInstance()
        shutil.rmtree(tmp, ignore_errors=True)


def test_unused_states_stay_at_zero_for_petot_and_quasi_steady():
    """8 states are declared (the modified model's); Petot uses 7 (no auxiliary of Eq. 17),
    quasi-steady none: their derivatives are zero and the states stay zero."""
    inputs, omega = pitch_motion()
    t = np.linspace(0.0, 2 * math.pi / omega, 41)
    for model, unused in (("petot", ["lift_circulatory_aux"]),
                          ("quasi_steady", ["lift_circulatory_state", "lift_circulatory_aux", "lift_stall_state",
                                            "lift_stall_rate", "moment_stall_state", "moment_stall_rate",
                                            "drag_stall_state", "drag_stall_rate"])):
        out, _ = run_model_exchange(DS, {"model": MODELS[model], "rates": 1, "semichord": 0.2, **PAPER_START}, inputs, t,
                                    unused, rtol=1e-7)
        for name in unused:
            assert np.all(out[name] == 0.0), (model, name)


def test_model_description_declares_model_exchange_and_fmpy_validate_is_clean():
    for path, nx, nz in ((DS, 8, 1), (SECTION, 4, 0)):
        md = read_model_description(str(path), validate=True)
        assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
        assert md.numberOfContinuousStates == nx and md.numberOfEventIndicators == nz
        assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.providesDirectionalDerivative
        for u in md.derivatives:
            assert u.variable.derivative is not None
        r = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(path)], capture_output=True, text=True)
        assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr
