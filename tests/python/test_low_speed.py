"""Low speed and reverse flow through the packaged FMU (issue 14 item 1, docs/low-speed.md).

Truths, each independent of the code under test:
- the bounds of docs/low-speed.md, Bounds, computed here from the airfoil data alone (the
  table's rows; Appendix I's NACA 0012 at M = 0, CzL = 0.1 deg^-1 alpha below stall) and from
  Greenberg's added mass (Eq. 22 of Laxman & Venkatesan 2007) at the clamped speed;
- the dimensional loads are the coefficients times 1/2 rho V^2 S (docs/contract.md,
  Conventions), so they vanish as V -> 0;
- the geometry of a blade section in forward flight, U_T(psi) = Omega r + mu Omega R sin psi,
  periodic in psi, reversing where sin psi < -r/(mu R);
- the table itself: in reverse flow with a +-180 deg table, CL, CM, CD are the table's values at
  theta + 180 deg;
- FMI rules: an error names the variable and the value and leaves the instance unchanged; a
  restored FMU state continues bit for bit; a warning is fmi2Warning in logStatusWarning;
- the FMU before issue 14: the version-1 state of tests/data/bit_identity.json (built at
  b8bbc83) restores with reverse_flow = error.
"""

from __future__ import annotations

import ctypes
import json
import math
import pathlib

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException

from conftest import FMI2_ERROR, FMI2_OK, FMI2_WARNING, FMU_PATH, raw_do_step

DEG = math.pi / 180.0
B = 0.2
RHO = 1.225
K_RATE = 3.5  # > (A2 - A1 B2)/B3 = 2.67 (Eq. 15) and alpha~/lambda = 3.12 (Eq. 2)
REPO = pathlib.Path(__file__).resolve().parents[2]


def q_s(v):
    return 0.5 * RHO * v * v * 2 * B * 1.0


def naca0012_cl_max_over_circle():
    """max |CL| of the analytic NACA 0012 continuation over the circle at M = 0 (docs/low-speed.md):
    Appendix I's Cz = CzL - dCz (p0 = 0.1/deg, theta_d = 15 deg, p1 = 0, c1 = 0.7, h1 = -0.5) up to
    25 deg, blended to the flat plate CL = sin 2a by 45 deg."""
    a = np.linspace(0.0, 90.0, 90001)
    dcz = np.where(a >= 15.0, 0.1 * (a - 15.0) - 0.7 * (np.exp(-0.5 * (a - 15.0)) - 1.0), 0.0)
    cz = 0.1 * a - dcz
    f = np.where(a <= 25, 0.0, np.where(a >= 45, 1.0, 0.5 * (1 - np.cos(np.pi * (a - 25) / 20))))
    cl = (1 - f) * cz + f * np.sin(2 * a * DEG)
    return float(np.max(np.abs(cl)))


def drive(inst, v_of_t, h, n, theta=8 * DEG, plunge_velocity=0.0):
    """Steps with exact rates (rates = inputs); returns arrays of V at the step ends, CL, lift,
    regime and the step statuses."""
    rows = []
    inst.set("pitch", theta)
    inst.set("plunge_velocity", plunge_velocity)
    for k in range(n):
        t = k * h
        v, vdot = v_of_t(t)
        inst.set("velocity", v)
        inst.set("velocity_rate", vdot)
        status = raw_do_step(inst, t, h)
        assert status in (FMI2_OK, FMI2_WARNING), (t, status, inst.texts())
        inst.time = t + h
        rows.append((v + vdot * h, inst.get("CL"), inst.get("lift"), inst.get("regime"), status))
    return [np.array(c) for c in zip(*rows)]


def test_the_issues_ramp_to_zero_is_finite_and_the_loads_vanish():
    """The issue's example, through simulate_fmu with the default rates = differentiate: V from
    99 m/s to 0+ in 2 s at pitch 8 deg gave CL = -1.1e10 with fmi2OK. Now every output is finite,
    CL stays within the stated bound (added mass at V_min with the ramp's V-dot, plus the data),
    and the lift vanishes with V."""
    t = np.linspace(0.0, 2.0, 2001)
    v = np.maximum(99.0 * (1 - t / 2.0), 1e-6)
    names = ["pitch", "velocity"]
    signals = np.array(list(zip(t, np.full_like(t, 8 * DEG), v)),
                       dtype=[("time", float)] + [(n, float) for n in names])
    r = simulate_fmu(str(FMU_PATH), stop_time=2.0, output_interval=0.001, input=signals,
                     start_values={"semichord": B}, output=["CL", "CM", "CD", "lift", "regime"])
    for name in ["CL", "CM", "CD", "lift"]:
        assert np.all(np.isfinite(r[name])), name
    vt = np.interp(r["time"], t, v)
    w0_rate = 49.5 * 8 * DEG
    # Greenberg's added mass and the circulatory rate response at V_min = 1 m/s, the data's CL,
    # and the circulatory lag of a 50 m/s2 deceleration (the states at most hold the circulation
    # of the speed one time constant b/V_min earlier: 99 m/s x 2 pi alpha / V_min at worst).
    bound = (1.0008 * naca0012_cl_max_over_circle() + (math.pi + 2 * math.pi * K_RATE) * B * w0_rate
             + 2 * math.pi * 8 * DEG * 99.0)
    assert np.max(np.abs(r["CL"])) < bound
    low = vt < 1.0
    assert np.any(r["regime"][low] == 1)
    assert np.all(np.abs(r["lift"][low]) <= bound * q_s(vt[low]) + 1e-12)
    assert abs(r["lift"][-1]) < 1e-6


def test_ramp_through_zero_to_reverse_and_back(new_instance):
    """99 -> -10 -> 99 m/s at 0.2 m/s2: for V <= 0 |CL| <= max|CL| of the data; between 0 and
    V_min |CL| <= C(0) max|CL| + (pi + 2 pi K) b |V-dot theta| / V_min^2; |lift| <= that x q S;
    |dCL| per step <= 2 max|CL| (the flow flips at V = 0); back at 99 m/s the steady lift of a
    section held there."""
    inst = new_instance({"rates": "inputs", "semichord": B, "max_step": 0.05})
    rate = 0.2
    t_down = 109.0 / rate

    def ramp(t):
        if t < t_down:
            return 99.0 - rate * t, -rate
        v = -10.0 + rate * (t - t_down)
        return (v, rate) if v < 99.0 else (99.0, 0.0)

    h = 0.05
    v, cl, lift, regime, status = drive(inst, ramp, h, int((2 * t_down + 30) / h))
    clb = naca0012_cl_max_over_circle()
    assert np.all(np.abs(cl[v <= 0]) <= clb + 1e-9)
    band = (v > 0) & (v < 1.0)
    bound = 1.0008 * clb + (math.pi + 2 * math.pi * K_RATE) * B * rate * 8 * DEG
    assert np.all(np.abs(cl[band]) <= bound)
    assert np.all(np.abs(lift[v < 1.0]) <= bound * q_s(v[v < 1.0]) * (1 + 1e-9) + 1e-15)
    assert np.max(np.abs(np.diff(cl))) <= 2 * clb
    assert set(regime) == {0, 1, 2}
    held = new_instance({"rates": "inputs", "semichord": B, "max_step": 0.05})
    _, cl_held, *_ = drive(held, lambda t: (99.0, 0.0), h, 600)
    assert abs(cl[-1] - cl_held[-1]) < 1e-6


def test_sign_flip_within_one_step(new_instance):
    """+5 m/s to -5 m/s in one step (V-dot = -200 m/s2) and back: finite, in the reverse regime
    at the end, |CL| <= max|CL| of the data there."""
    inst = new_instance({"rates": "inputs", "semichord": B})
    clb = naca0012_cl_max_over_circle()
    h = 0.05
    for k in range(20):
        v = 5.0 if k % 2 == 0 else -5.0
        inst.set("velocity", v)
        inst.set("velocity_rate", -2 * v / h)
        assert raw_do_step(inst, k * h, h) in (FMI2_OK, FMI2_WARNING)
        cl = inst.get("CL")
        assert math.isfinite(cl) and math.isfinite(inst.get("lift"))
        if v > 0:
            assert inst.get("regime") == 2
            assert abs(cl) <= clb + 1e-9


def test_a_rotor_section_through_the_reverse_flow_region(new_instance):
    """U_T = Omega r + mu Omega R sin psi, r/R = 0.3 < mu = 0.4, four revolutions: the section
    reverses on the retreating side; revolutions 3 and 4 agree to 1e-9 of the peak; CL within the
    data's bound wherever V <= 0."""
    omega, radius, r, mu = 27.0, 8.18, 0.3 * 8.18, 0.4
    per_rev = 720
    h = 2 * math.pi / omega / per_rev
    inst = new_instance({"rates": "inputs", "semichord": B})

    def ut(t):
        psi = omega * t
        return omega * r + mu * omega * radius * math.sin(psi), mu * omega**2 * radius * math.cos(psi)

    v, cl, lift, regime, _ = drive(inst, ut, h, 4 * per_rev, theta=6 * DEG)
    assert np.any(regime == 2)
    rev3, rev4 = cl[2 * per_rev:3 * per_rev], cl[3 * per_rev:]
    assert np.max(np.abs(rev3 - rev4)) <= 1e-9 * np.max(np.abs(cl))
    assert np.all(np.abs(cl[v <= 0]) <= naca0012_cl_max_over_circle() + 1e-9)
    # Reverse flow exactly where sin psi < -r/(mu R) (away from the band's edges).
    psi = (np.arange(1, 4 * per_rev + 1) * h * omega) % (2 * math.pi)
    deep = np.sin(psi) < -(r + 2.0 / omega) / (mu * radius)
    assert np.all(regime[deep] == 2)


def test_regime_output_and_one_warning_per_entry(new_instance):
    inst = new_instance({"rates": "inputs", "min_velocity": 2.0})
    speeds = [10.0, 1.5, 1.0, -2.5, -3.0, 3.0, 0.5]
    expect = [0, 1, 1, 2, 2, 0, 1]
    statuses = []
    for k, (v, e) in enumerate(zip(speeds, expect)):
        inst.set("velocity", v)
        statuses.append(raw_do_step(inst, k * 0.01, 0.01))
        assert inst.get("regime") == e
    assert statuses == [FMI2_OK, FMI2_WARNING, FMI2_OK, FMI2_WARNING, FMI2_OK, FMI2_OK, FMI2_WARNING]
    warnings = [(c, t) for s, c, t in inst.messages if s == FMI2_WARNING]
    assert len(warnings) == 3 and all(c == "logStatusWarning" for c, _ in warnings)
    assert "velocity = 1.5 m/s: entering the low_speed regime" in warnings[0][1]
    assert "t = 0.04 s" in warnings[1][1] and "entering the reverse regime" in warnings[1][1]


def test_reverse_flow_error_refuses_and_keeps_the_instance(new_instance):
    inst = new_instance({"rates": "inputs", "reverse_flow": "error"})
    inst.set("pitch", 0.1)
    assert raw_do_step(inst, 0.0, 0.01) == FMI2_OK
    before = inst.outputs()
    for v in (0.0, -3.0):
        inst.set("velocity", v)
        inst.clear_messages()
        assert raw_do_step(inst, 0.01, 0.01) == FMI2_ERROR
        assert any(f"velocity = {v:g} m/s" in t for t in inst.texts(FMI2_ERROR)), inst.texts()
    inst.set("velocity", 99.0)
    inst.set("pitch", 0.1)
    assert inst.outputs() == before
    assert raw_do_step(inst, 0.01, 0.01) == FMI2_OK
    # NaN and Inf are errors in the handled mode too.
    handled = new_instance({"rates": "inputs"})
    for v in (math.nan, math.inf):
        with pytest.raises(FMICallException):
            handled.set("velocity", v)


def test_states_saved_in_one_regime_resume_bit_for_bit_in_another(new_instance):
    a = new_instance({"rates": "inputs"})
    b = new_instance({"rates": "inputs"})
    for inst, v in ((a, 0.3), (b, -7.0)):
        inst.set("pitch", 0.2)
        inst.set("velocity", v)
        raw_do_step(inst, 0.0, 0.01)
    blob = a.fmu.serializeFMUstate(a.fmu.getFMUstate())
    state = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(state)
    b.fmu.freeFMUstate(state)
    names = ["CL", "CM", "CD", "lift", "lift_circulatory_state", "lift_stall_state"]
    for k in range(1, 40):
        rows = []
        for inst in (a, b):
            inst.set("velocity", 0.3 - 0.4 * k)
            raw_do_step(inst, k * 0.01, 0.01)
            rows.append(inst.get_reals(names) + [inst.get("regime")])
        assert rows[0] == rows[1], k


def test_reverse_flow_with_a_360_degree_table_is_the_table(new_instance, tmp_path):
    alpha = np.arange(-180.0, 181.0, 10.0)
    cl, cd, cm = np.sin(2 * alpha * DEG), 0.01 + 2 * np.sin(alpha * DEG) ** 2, -0.25 * np.sin(alpha * DEG)
    path = tmp_path / "circle.csv"
    path.write_text("alpha_deg,cl,cd,cm\n" + "".join(
        f"{a:g},{float(x)!r},{float(y)!r},{float(z)!r}\n" for a, x, y, z in zip(alpha, cl, cd, cm)))
    inst = new_instance({"airfoil": "table", "polar_file": str(path), "rates": "inputs"})
    for theta, row in ((10.0, -170.0), (-30.0, 150.0), (40.0, -140.0)):
        inst.set("pitch", theta * DEG)
        inst.set("velocity", -20.0)
        i = int(np.flatnonzero(alpha == row)[0])
        assert abs(inst.get("CL") - cl[i]) < 1e-12
        assert abs(inst.get("CM") - cm[i]) < 1e-12 and abs(inst.get("CD") - cd[i]) < 1e-12
        assert abs(inst.get("lift") - cl[i] * q_s(20.0)) < 1e-9
        assert inst.get("regime") == 2


def test_a_version_1_state_restores_with_reverse_flow_error(new_instance):
    """The state the FMU of b8bbc83 serialized (tests/data/bit_identity.json) is version 1: it
    restores here and the instance refuses V <= 0, as the FMU that saved it did."""
    ref = json.loads((REPO / "tests" / "data" / "bit_identity.json").read_text())
    blob = bytes.fromhex(ref["states"]["DynamicStall/pitch_k0.1_differentiate_modified"]["state"])
    assert int.from_bytes(blob[8:12], "little") == 1
    inst = new_instance({"model": "modified", "rates": "differentiate", "semichord": B})
    state = inst.fmu.deSerializeFMUstate(blob)
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    assert inst.get("reverse_flow") == 1
    inst.set("velocity", -1.0)
    t = 60 * 0.00314
    assert raw_do_step(inst, t, 0.00314) == FMI2_ERROR


def test_model_exchange_derivatives_are_finite_through_zero_speed():
    """Model Exchange: the same right-hand side; finite derivatives and outputs at V = 1, 0, -5 m/s,
    and the regime output."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    from dynstall.fmu import set_values

    md = read_model_description(str(FMU_PATH))
    unzip = extract(str(FMU_PATH))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="me_low_speed")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        set_values(fmu, md, {"rates": 1})
        fmu.enterInitializationMode()
        set_values(fmu, md, {"pitch": 0.15, "velocity": 0.5, "velocity_rate": -1.0})
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        for v, regime in ((1.0, 0), (0.0, 1), (-5.0, 2)):
            fmu.setReal([vr["velocity"]], [v])
            dx = (ctypes.c_double * 8)()
            fmu.getDerivatives(dx, 8)
            assert all(math.isfinite(x) for x in dx)
            assert all(math.isfinite(x) for x in fmu.getReal([vr["CL"], vr["lift"]]))
            assert fmu.getInteger([vr["regime"]])[0] == regime
        fmu.terminate()
    finally:
        fmu.freeInstance()
