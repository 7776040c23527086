"""The AirfoilSection FMU alone (target/fmu/AirfoilSection.fmu, Eq. 24 of Laxman &
Venkatesan 2007), driven through fmpy.

Truths: the closed-form natural frequencies √(K/m)/2π of the uncoupled section and the
paper's 3.74 Hz / 12.72 Hz; the 2×2 eigenproblem (K − ω² M) v = 0, solved here with
scipy, for a coupled section; the closed-form response to a ramp load; the instance's own
continuation for FMU states (bit for bit); the rules for bad input of docs/contract.md ("Behaviour", "Errors and logging").
"""

from __future__ import annotations

import math
import pathlib

import numpy as np
import pytest
import scipy.linalg
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException

from conftest import FMI2_ERROR, Instance, status_of

REPO = pathlib.Path(__file__).resolve().parents[2]
SECTION_FMU = REPO / "target" / "fmu" / "AirfoilSection.fmu"

# Section III.B of the paper (the FMU's defaults).
M, I_PHI, K_H, K_PHI, B = 7.95, 0.115, 4396.0, 734.2, 0.209


@pytest.fixture(scope="session")
def section_md():
    if not SECTION_FMU.is_file():
        pytest.fail(f"{SECTION_FMU} not found: build it with scripts/build-fmu (scripts/test does)")
    return read_model_description(str(SECTION_FMU))


@pytest.fixture(scope="session")
def section_dir(section_md, tmp_path_factory):
    target = tmp_path_factory.mktemp("AirfoilSection_unzipped")
    extract(str(SECTION_FMU), str(target))
    return target


@pytest.fixture()
def new_section(section_dir, section_md):
    made = []

    def factory(params=None, initialize=True, name=None):
        inst = Instance(section_dir, section_md, name=name)
        made.append(inst)
        if initialize:
            inst.initialize(params or {})
        return inst

    yield factory
    for inst in made:
        inst.free()


OUTPUTS = ["plunge", "plunge_velocity", "plunge_acceleration", "twist", "twist_rate", "twist_acceleration"]


def free_run(inst, step: float, n: int):
    """Steps with zero loads; returns t and the outputs at every point."""
    vrs = [inst.vr(o) for o in OUTPUTS]
    rows = [inst.fmu.getReal(vrs)]
    for _ in range(n):
        inst.step(step)
        rows.append(inst.fmu.getReal(vrs))
    return step * np.arange(n + 1), np.asarray(rows)


def crossing_frequency(t, y):
    """Frequency from the upward zero crossings (linear interpolation), Hz."""
    s = np.sign(y)
    idx = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
    tc = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return (len(tc) - 1) / (tc[-1] - tc[0])


def test_declares_what_spec_says(section_md):
    cs = section_md.coSimulation
    assert cs.modelIdentifier == "AirfoilSection"
    assert cs.canHandleVariableCommunicationStepSize and cs.canInterpolateInputs
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    v = {x.name: x for x in section_md.modelVariables}
    for name, unit in [("lift", "N"), ("moment", "N.m")]:
        assert v[name].causality == "input" and v[name].unit == unit
    for name, unit in zip(OUTPUTS, ["m", "m/s", "m/s2", "rad", "rad/s", "rad/s2"]):
        assert v[name].causality == "output" and v[name].unit == unit, name
    for name, start in [("mass", 7.95), ("inertia", 0.115), ("plunge_stiffness", 4396.0),
                        ("twist_stiffness", 734.2), ("semichord", 0.209), ("cg_offset", 0.0),
                        ("plunge_damping", 0.0), ("twist_damping", 0.0), ("plunge_start", 0.0),
                        ("plunge_velocity_start", 0.0), ("twist_start", 0.0), ("twist_rate_start", 0.0)]:
        assert v[name].causality == "parameter" and float(v[name].start) == start, name
    assert "max_step" in v
    # Accelerations depend directly on the loads; the displacements and rates do not.
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in section_md.outputs}
    assert {"lift", "moment"} <= set(deps["plunge_acceleration"]) and {"lift", "moment"} <= set(deps["twist_acceleration"])
    # Model Exchange: the displacement and rate outputs are states, and depend on themselves only.
    assert deps["plunge"] == ["plunge"] and deps["twist_rate"] == ["twist_rate"]


@pytest.mark.parametrize("step", [0.00314, 0.01])
def test_free_vibration_at_the_uncoupled_natural_frequencies(new_section, step):
    """x_cg = 0: h and ϕ oscillate at √(K_h/m) and √(K_ϕ/Iϕ); the paper quotes 3.74 and 12.72 Hz."""
    inst = new_section({"plunge_start": 0.01, "twist_start": 0.002})
    t, y = free_run(inst, step, int(round(4.0 / step)))
    f_h = crossing_frequency(t, y[:, 0])
    f_phi = crossing_frequency(t, y[:, 3])
    exact_h = math.sqrt(K_H / M) / (2 * math.pi)
    exact_phi = math.sqrt(K_PHI / I_PHI) / (2 * math.pi)
    print(f"step {step}: heave {f_h:.5f} Hz (closed form {exact_h:.5f}, paper 3.74), "
          f"torsion {f_phi:.5f} Hz (closed form {exact_phi:.5f}, paper 12.72)")
    # The paper's values are printed to 0.01 Hz: within half of that (plus the 2e-4 of the
    # closed-form check below); measured 3.7425 and 12.717 Hz.
    assert abs(f_h - 3.74) <= 0.005 + 2e-4 * f_h and abs(f_phi - 12.72) <= 0.005 + 2e-4 * f_phi
    assert abs(f_h / exact_h - 1) < 2e-4 and abs(f_phi / exact_phi - 1) < 2e-4
    # Undamped and exact: the amplitude does not change.
    assert abs(np.max(np.abs(y[-400:, 0])) / 0.01 - 1) < 1e-3


@pytest.mark.parametrize("cg_offset", [0.03, 0.05, -0.04])
def test_coupled_modes_solve_the_eigenproblem(new_section, cg_offset):
    """x_cg ≠ 0: started on a mode shape of (K − ω² M) v = 0 (solved here), the section
    oscillates at that mode's frequency alone, in that shape."""
    s = M * cg_offset * 2 * B
    mass = np.array([[M, s], [s, I_PHI]])
    stiff = np.diag([K_H, K_PHI])
    w2, vecs = scipy.linalg.eigh(stiff, mass)
    for k in range(2):
        f_exact = math.sqrt(w2[k]) / (2 * math.pi)
        v = vecs[:, k] / np.max(np.abs(vecs[:, k])) * 0.01
        inst = new_section({"cg_offset": cg_offset, "plunge_start": v[0], "twist_start": v[1]})
        period = 1 / f_exact
        step = period / 97.3
        t, y = free_run(inst, step, int(round(12 * period / step)))
        f_h = crossing_frequency(t, y[:, 0])
        f_phi = crossing_frequency(t, y[:, 3])
        print(f"cg {cg_offset}: mode {k + 1} eigenproblem {f_exact:.5f} Hz, FMU heave {f_h:.5f}, twist {f_phi:.5f}")
        assert abs(f_h / f_exact - 1) < 1e-4 and abs(f_phi / f_exact - 1) < 1e-4
        # The shape stays: h/ϕ is the eigenvector's ratio throughout.
        big = np.abs(y[:, 3]) > 0.3 * np.max(np.abs(y[:, 3]))
        ratio = y[big, 0] / y[big, 3]
        assert np.allclose(ratio, v[0] / v[1], rtol=1e-6)


def test_ramp_load_through_input_derivatives_is_exact(new_section):
    """Truth: from rest, lift L(t) = L1 t (given as L = 0 with dL/dt = L1 each step, the FMU
    advancing the input along its slope) gives h = −(L1/K)(t − sin ωt/ω), x_cg = 0."""
    inst = new_section()
    l1, step = 500.0, 0.005
    w = math.sqrt(K_H / M)
    vr_l = inst.vr("lift")
    for k in range(200):
        inst.fmu.setRealInputDerivatives([vr_l], [1], [l1])
        inst.step(step)
        t = (k + 1) * step
        h = inst.get("plunge")
        exact = -(l1 / K_H) * (t - math.sin(w * t) / w)
        assert abs(h - exact) < 1e-12 + 1e-10 * abs(exact), (t, h, exact)
        # The input advanced along its slope.
        assert abs(inst.get("lift") - l1 * t) < 1e-9 * l1 * t
    # With the derivative consumed, the load is held from here on.
    held = inst.get("lift")
    inst.step(step)
    assert inst.get("lift") == held


def test_accelerations_follow_the_loads_at_one_communication_point(new_section):
    """Direct feedthrough: setting lift and moment changes ḧ, ϕ̈ at once (Eq. 24 at rest)."""
    cg = 0.04
    inst = new_section({"cg_offset": cg})
    s = M * cg * 2 * B
    for lift, moment in [(1000.0, 0.0), (0.0, 30.0), (-200.0, -5.0)]:
        inst.fmu.setReal([inst.vr("lift"), inst.vr("moment")], [lift, moment])
        a = np.linalg.solve([[M, s], [s, I_PHI]], [-lift, moment])
        got = inst.get_reals(["plunge_acceleration", "twist_acceleration"])
        assert np.allclose(got, a, rtol=1e-13, atol=0)
    assert inst.get("static_unbalance") == pytest.approx(s, rel=1e-15)


def drive(inst, n, step=0.00314, t0=0.0):
    """A fixed load history (with slopes), outputs after every step."""
    rows = []
    vrs = [inst.vr(o) for o in OUTPUTS]
    for k in range(n):
        t = t0 + k * step
        inst.fmu.setReal([inst.vr("lift"), inst.vr("moment")], [3000 * math.sin(20 * t), 40 * math.cos(31 * t)])
        inst.fmu.setRealInputDerivatives([inst.vr("lift")], [1], [60000 * math.cos(20 * t)])
        inst.fmu.doStep(t, step)
        rows.append(inst.fmu.getReal(vrs))
    return rows


def test_state_round_trip_is_bit_for_bit(new_section):
    params = {"cg_offset": 0.05, "twist_start": 0.01, "plunge_damping": 3.0}
    inst = new_section(params)
    drive(inst, 37)
    t_saved = 37 * 0.00314
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    first = drive(inst, 50, t0=t_saved)
    inst.fmu.setFMUstate(state)
    again = drive(inst, 50, t0=t_saved)
    assert first == again  # bit for bit
    other = new_section(params)
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    assert drive(other, 50, t0=t_saved) == first
    other.fmu.freeFMUstate(restored)
    inst.fmu.freeFMUstate(state)


def test_bad_input_is_refused_and_the_state_kept(new_section):
    inst = new_section({"cg_offset": 0.03, "plunge_start": 0.02})
    inst.step(0.01)
    before = inst.get_reals(OUTPUTS)
    inst.clear_messages()
    assert status_of(lambda: inst.fmu.fmi2SetReal(
        inst.fmu.component, *_array([inst.vr("lift")], [float("nan")]))) == FMI2_ERROR
    assert any("lift" in m and "nan" in m.lower() for m in inst.texts()), inst.texts()
    # An error leaves the instance in the error state; its FMU state restores work.
    assert inst.get_reals(OUTPUTS) == before
    inst.clear_messages()
    with pytest.raises(FMICallException):
        inst.fmu.setReal([9999], [1.0])
    assert any("9999" in m for m in inst.texts()), inst.texts()
    with pytest.raises(FMICallException):
        inst.fmu.setReal([inst.vr("plunge")], [1.0])  # an output


@pytest.mark.parametrize("params,word", [
    ({"mass": -1.0}, "mass"),
    ({"inertia": 0.0}, "inertia"),
    ({"twist_stiffness": -5.0}, "twist_stiffness"),
    ({"max_step": 0.0}, "max_step"),
])
def test_bad_parameters_are_refused(new_section, params, word):
    inst = new_section(initialize=False)
    inst.fmu.setupExperiment(startTime=0.0)
    (name, value), = params.items()
    with pytest.raises(FMICallException):
        inst.fmu.setReal([inst.vr(name)], [value])
    assert any(word in m for m in inst.texts()), inst.texts()


def test_indefinite_mass_matrix_is_refused_at_initialization(new_section):
    inst = new_section(initialize=False)
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.setReal([inst.vr("cg_offset")], [0.3])  # √(m Iϕ)/(m 2b) = 0.288
    with pytest.raises(FMICallException):
        inst.fmu.enterInitializationMode()
    assert any("cg_offset = 0.3" in m and "positive definite" in m for m in inst.texts()), inst.texts()
    # Corrected, it initializes.
    inst.fmu.setReal([inst.vr("cg_offset")], [0.05])
    inst.fmu.enterInitializationMode()
    inst.fmu.exitInitializationMode()


def test_corrupt_state_is_refused(new_section):
    inst = new_section()
    state = inst.fmu.getFMUstate()
    blob = bytearray(inst.fmu.serializeFMUstate(state))
    blob[len(blob) // 2] ^= 0xFF
    with pytest.raises(FMICallException):
        inst.fmu.deSerializeFMUstate(bytes(blob))
    inst.step(0.01)  # still works
    inst.fmu.freeFMUstate(state)


def test_calls_in_the_wrong_state_are_refused(new_section):
    inst = new_section(initialize=False)
    with pytest.raises(FMICallException):
        inst.fmu.doStep(0.0, 0.01)
    assert any("illegal call sequence" in m.lower() for m in inst.texts()), inst.texts()


def _array(vrs, values):
    from fmpy.fmi2 import fmi2Real, fmi2ValueReference
    return (fmi2ValueReference * len(vrs))(*vrs), len(vrs), (fmi2Real * len(values))(*values)
