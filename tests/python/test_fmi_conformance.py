"""The packaged FMU against the FMI 2.0 standard and against docs/contract.md ("Variables").

Truths: fmpy's validator and fmu-manipulation-toolbox's checker (both independent of
this project), the archive layout and the variable table written in
docs/contract.md, sections "Variables" and "Conventions" (copied below by hand, not read
from the FMU), the FMI 2.0 function
list of fmi2Functions.h, and fmpy's own life-cycle and simulate_fmu drivers.
"""

import math
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from conftest import REPO, archive_names

# ------------------------------------------------- docs/contract.md's tables ("Variables")

INPUTS = {  # name: (unit, start)
    "pitch": ("rad", 0.0),
    "pitch_rate": ("rad/s", 0.0),
    "pitch_acceleration": ("rad/s2", 0.0),
    "plunge": ("m", 0.0),
    "plunge_velocity": ("m/s", 0.0),
    "plunge_acceleration": ("m/s2", 0.0),
    "velocity": ("m/s", 99.0),
    "velocity_rate": ("m/s2", 0.0),
}
REAL_OUTPUTS = {"CL": "1", "CM": "1", "CD": "1", "lift": "N", "moment": "N.m", "drag": "N",
                "alpha_eff": "rad", "mach": "1"}
BOOLEAN_OUTPUTS = {"stalled"}
ENUMERATION_OUTPUTS = {"regime": {"normal": 0, "low_speed": 1, "reverse": 2}}  # docs/low-speed.md
PARAMETERS = {  # name: (type, unit or None, default)
    "model": ("Enumeration", None, "modified"),
    "airfoil": ("Enumeration", None, "naca0012"),
    "polar_file": ("String", None, ""),
    "rates": ("Enumeration", None, "differentiate"),
    "semichord": ("Real", "m", 0.2),
    "span": ("Real", "m", 1.0),
    "air_density": ("Real", "kg/m3", 1.225),
    "speed_of_sound": ("Real", "m/s", 330.0),
    "mach_from_velocity": ("Boolean", None, True),
    "mach_number": ("Real", "1", 0.3),
    "max_step": ("Real", "s", 0.00314),
    "initial_state": ("Enumeration", None, "steady"),
    "rate_filter_frequency": ("Real", "Hz", 100.0),
    "reverse_flow": ("Enumeration", None, "handled"),
    "min_velocity": ("Real", "m/s", 1.0),
}
STRUCTURAL = {"model", "airfoil", "polar_file", "rates", "mach_from_velocity", "initial_state",
              "rate_filter_frequency"}
ENUMERATIONS = {
    "model": {"quasi_steady": 1, "petot": 2, "modified": 3},
    "airfoil": {"naca0012": 1, "naca23010": 2, "table": 3},
    "rates": {"inputs": 1, "differentiate": 2, "filtered": 3},
    "initial_state": {"steady": 1, "zero": 2},
    "reverse_flow": {"error": 1, "handled": 2},
}
# Section III.A of the paper, and Eq. 15 (names as the modelDescription spells them).
COEFFICIENTS = {
    "lift_d1": -0.04, "lift_a0": 0.30, "lift_a1": 0.20, "lift_r0": 0.20, "lift_r1": 0.20,
    "lift_e1": -0.05,
    "moment_sigma1": 0.0, "moment_a0": 0.25, "moment_a1": 0.10, "moment_r0": 0.20,
    "moment_r1": 0.20, "moment_e1": 0.01,
    "drag_sigma0": 0.003, "drag_sigma1": -0.04, "drag_a0": 0.25, "drag_a1": 0.0,
    "drag_r0": 0.20, "drag_r1": 0.20, "drag_e1": -0.015,
    "ck_A1": 0.50, "ck_A2": 0.393, "ck_A3": 0.0439425, "ck_B2": 0.5515, "ck_B3": 0.0439075,
}

FMI2_FUNCTIONS = """
fmi2GetTypesPlatform fmi2GetVersion fmi2SetDebugLogging fmi2Instantiate fmi2FreeInstance
fmi2SetupExperiment fmi2EnterInitializationMode fmi2ExitInitializationMode fmi2Terminate
fmi2Reset fmi2GetReal fmi2GetInteger fmi2GetBoolean fmi2GetString fmi2SetReal
fmi2SetInteger fmi2SetBoolean fmi2SetString fmi2GetFMUstate fmi2SetFMUstate
fmi2FreeFMUstate fmi2SerializedFMUstateSize fmi2SerializeFMUstate fmi2DeSerializeFMUstate
fmi2GetDirectionalDerivative
fmi2SetRealInputDerivatives fmi2GetRealOutputDerivatives fmi2DoStep fmi2CancelStep
fmi2GetStatus fmi2GetRealStatus fmi2GetIntegerStatus fmi2GetBooleanStatus
fmi2GetStringStatus
fmi2EnterEventMode fmi2NewDiscreteStates fmi2EnterContinuousTimeMode fmi2CompletedIntegratorStep
fmi2SetTime fmi2SetContinuousStates fmi2GetDerivatives fmi2GetEventIndicators
fmi2GetContinuousStates fmi2GetNominalsOfContinuousStates
""".split()

#: Every function of the FMI 3.0 headers (fmi3FunctionTypes.h, fmi3Functions.h): the library
#: exports them all (hosts resolve every symbol), those of undeclared features answering fmi3Error
#: (docs/fmi3.md).
FMI3_FUNCTIONS = """
fmi3GetVersion fmi3SetDebugLogging fmi3InstantiateModelExchange fmi3InstantiateCoSimulation
fmi3InstantiateScheduledExecution fmi3FreeInstance fmi3EnterInitializationMode
fmi3ExitInitializationMode fmi3EnterEventMode fmi3Terminate fmi3Reset fmi3GetFloat32
fmi3GetFloat64 fmi3GetInt8 fmi3GetUInt8 fmi3GetInt16 fmi3GetUInt16 fmi3GetInt32 fmi3GetUInt32
fmi3GetInt64 fmi3GetUInt64 fmi3GetBoolean fmi3GetString fmi3GetBinary fmi3GetClock
fmi3SetFloat32 fmi3SetFloat64 fmi3SetInt8 fmi3SetUInt8 fmi3SetInt16 fmi3SetUInt16 fmi3SetInt32
fmi3SetUInt32 fmi3SetInt64 fmi3SetUInt64 fmi3SetBoolean fmi3SetString fmi3SetBinary fmi3SetClock
fmi3GetNumberOfVariableDependencies fmi3GetVariableDependencies fmi3GetFMUState fmi3SetFMUState
fmi3FreeFMUState fmi3SerializedFMUStateSize fmi3SerializeFMUState fmi3DeserializeFMUState
fmi3GetDirectionalDerivative fmi3GetAdjointDerivative fmi3EnterConfigurationMode
fmi3ExitConfigurationMode fmi3GetIntervalDecimal fmi3GetIntervalFraction fmi3GetShiftDecimal
fmi3GetShiftFraction fmi3SetIntervalDecimal fmi3SetIntervalFraction fmi3SetShiftDecimal
fmi3SetShiftFraction fmi3EvaluateDiscreteStates fmi3UpdateDiscreteStates
fmi3EnterContinuousTimeMode fmi3CompletedIntegratorStep fmi3SetTime fmi3SetContinuousStates
fmi3GetContinuousStateDerivatives fmi3GetEventIndicators fmi3GetContinuousStates
fmi3GetNominalsOfContinuousStates fmi3GetNumberOfEventIndicators fmi3GetNumberOfContinuousStates
fmi3EnterStepMode fmi3GetOutputDerivatives fmi3DoStep fmi3ActivateModelPartition
""".split()


# ------------------------------------------------------------- validators


def test_fmpy_validate_finds_no_problem(fmu_path):
    problems = validate_fmu(str(fmu_path))
    assert problems == [], "fmpy.validate:\n" + "\n".join(problems)


def test_fmutool_check_reports_no_problem(fmu_path, tmp_path):
    fmutool = pathlib.Path(sys.executable).parent / "fmutool"
    if not fmutool.exists():
        fmutool = shutil.which("fmutool")
    assert fmutool, "fmutool not installed (scripts/setup-venv installs fmu-manipulation-toolbox)"
    run = subprocess.run([str(fmutool), "-input", str(fmu_path), "-check"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    output = run.stdout + run.stderr
    assert run.returncode == 0, f"fmutool -check exited {run.returncode}:\n{output}"
    bad = [line for line in output.splitlines()
           if re.match(r"\s*(WARNING|ERROR|CRITICAL|FATAL)\b", line)]
    assert not bad, "fmutool -check:\n" + output
    assert "compliant with FMI-2.0" in output, output
    assert "No semantic error" in output, output


# ------------------------------------------------------------- archive


def packaged_build(fmu_path):
    """target/fmu/BUILD, as scripts/build-fmu wrote it: the libraries it packaged and how."""
    return dict(line.split("=", 1) for line in (fmu_path.parent / "BUILD").read_text().splitlines())


def packaged_libraries(fmu_path, platform):
    """{archive path: the file scripts/build-fmu packaged there}: the front library
    binaries/<platform>/DynamicStall.so, the library it depends on beside it, and the x86-64-v3
    build of that library under glibc-hwcaps/x86-64-v3/ (docs/contract.md, the artifacts)."""
    build = packaged_build(fmu_path)
    core = pathlib.Path(build["library"]).name
    files = {f"binaries/{platform}/DynamicStall.so": REPO / build["front"],
             f"binaries/{platform}/{core}": REPO / build["library"]}
    if "library_v3" in build:
        files[f"binaries/{platform}/glibc-hwcaps/x86-64-v3/{core}"] = REPO / build["library_v3"]
    return files


def test_archive_holds_exactly_the_spec_files(fmu_path):
    names = archive_names(fmu_path)
    assert len(names) == len(set(names)), f"duplicate entries: {names}"
    libraries = packaged_libraries(fmu_path, "linux64")
    required = {"modelDescription.xml", "documentation/index.html"} | set(libraries)
    assert required <= set(names), f"missing: {required - set(names)}"
    others = set(names) - required
    stray = [n for n in others if not (n.startswith("documentation/") or n.startswith("resources/"))]
    assert not stray, f"files docs/contract.md does not list: {stray}"
    with zipfile.ZipFile(fmu_path) as z:
        assert z.testzip() is None
        assert z.read("modelDescription.xml") == (
            REPO / "modelDescription" / "DynamicStall" / "modelDescription.xml").read_bytes(), (
            "the archive's modelDescription.xml is not the repository's")
        assert z.read("documentation/index.html") == (
            REPO / "modelDescription" / "DynamicStall" / "documentation" / "index.html").read_bytes()
        # The libraries scripts/build-fmu packaged (profile-guided builds, or plain ones), as it
        # records in target/fmu/BUILD: the archive holds them, not older builds.
        for name, library in libraries.items():
            assert z.read(name) == library.read_bytes(), (
                f"the archive's {name} is not {library} ({packaged_build(fmu_path)}): rebuild with scripts/build-fmu")


def test_front_library_loads_the_packaged_build(unzip_dir, fmu_path):
    """The FMU's DynamicStall.so holds no code: it depends on the library beside it by name,
    found through the run path $ORIGIN (and, on an x86-64-v3 CPU, in glibc-hwcaps/x86-64-v3/)."""
    readelf = shutil.which("readelf")
    assert readelf is not None, "readelf (binutils) not installed: apt-get install binutils"
    dynamic = subprocess.run([readelf, "-d", str(unzip_dir / "binaries" / "linux64" / "DynamicStall.so")],
                             capture_output=True, text=True, check=True).stdout
    core = pathlib.Path(packaged_build(fmu_path)["library"]).name
    assert f"Shared library: [{core}]" in dynamic, dynamic
    assert "Library runpath: [$ORIGIN]" in dynamic, dynamic


@pytest.mark.parametrize("which", ["library", "library_v3"])
def test_library_exports_the_whole_fmi2_and_fmi3_api_and_only_it(fmu_path, which):
    """The one library serves the FMI 2.0 and the FMI 3.0 archives (docs/contract.md, the
    artifacts): each of its builds exports every function of both standards' headers and
    nothing else."""
    build = packaged_build(fmu_path)
    if which not in build:
        pytest.skip(f"no {which} packaged (scripts/build-fmu: this CPU lacks x86-64-v3)")
    library = REPO / build[which]
    nm = shutil.which("nm")
    # binutils (nm) comes with the linker the Rust toolchain needs to build the library at all:
    # missing is a broken machine, a failure rather than a skip that would hide the export check
    assert nm is not None, "nm (binutils) not installed: apt-get install binutils"
    listing = subprocess.run([nm, "-D", "--defined-only", str(library)],
                             capture_output=True, text=True, check=True).stdout
    functions = {parts[2] for parts in (line.split() for line in listing.splitlines())
                 if len(parts) == 3 and parts[1] in "TtWi"}
    assert len(set(FMI2_FUNCTIONS)) == 44 and len(set(FMI3_FUNCTIONS)) == 75
    missing = sorted(set(FMI2_FUNCTIONS + FMI3_FUNCTIONS) - functions)
    assert not missing, f"not exported: {missing}"
    extra = sorted(functions - set(FMI2_FUNCTIONS) - set(FMI3_FUNCTIONS))
    assert not extra, f"exported beyond the FMI API: {extra[:20]}"


# ------------------------------------------------------------- model description


def test_variables_match_spec(model_description):
    md = model_description
    by_name = {v.name: v for v in md.modelVariables}

    for name, (unit, start) in INPUTS.items():
        v = by_name.get(name)
        assert v is not None, f"input {name} missing"
        assert (v.causality, v.variability, v.type) == ("input", "continuous", "Real"), name
        assert v.unit == unit, f"{name}: unit {v.unit}, docs/contract.md {unit}"
        assert float(v.start) == start, f"{name}: start {v.start}, docs/contract.md {start}"
    for name, unit in REAL_OUTPUTS.items():
        v = by_name.get(name)
        assert v is not None, f"output {name} missing"
        assert (v.causality, v.type) == ("output", "Real"), name
        assert v.unit == unit, f"{name}: unit {v.unit}, docs/contract.md {unit}"
    for name in BOOLEAN_OUTPUTS:
        v = by_name.get(name)
        assert v is not None and (v.causality, v.type) == ("output", "Boolean"), name
    for name, items in ENUMERATION_OUTPUTS.items():
        v = by_name.get(name)
        assert v is not None and (v.causality, v.type) == ("output", "Enumeration"), name
        assert {i.name: int(i.value) for i in v.declaredType.items} == items, name

    for name, (type_, unit, default) in PARAMETERS.items():
        v = by_name.get(name)
        assert v is not None, f"parameter {name} missing"
        assert v.causality == "parameter", name
        assert v.type == type_, f"{name}: type {v.type}, docs/contract.md {type_}"
        if unit is not None:
            assert v.unit == unit, f"{name}: unit {v.unit}, docs/contract.md {unit}"
        if type_ == "Enumeration":
            items = {i.name: int(i.value) for i in v.declaredType.items}
            assert items == ENUMERATIONS[name], f"{name}: items {items}"
            assert int(v.start) == items[default], f"{name}: default {v.start}, docs/contract.md {default}"
        elif type_ == "Real":
            assert float(v.start) == default, f"{name}: start {v.start}, docs/contract.md {default}"
        elif type_ == "Boolean":
            assert (str(v.start).lower() in ("true", "1")) == default, f"{name}: start {v.start}"
        else:
            assert (v.start or "") == default, name
        if name in STRUCTURAL:
            assert v.variability == "fixed", f"{name} is a structural choice: fixed"

    for name, value in COEFFICIENTS.items():
        v = by_name.get(name)
        assert v is not None, f"coefficient {name} missing"
        assert (v.causality, v.variability, v.type) == ("parameter", "tunable", "Real"), name
        assert float(v.start) == value, f"{name}: start {v.start}, the paper's {value}"

    # Aerodynamic states: local, described.
    locals_ = [v for v in md.modelVariables if v.causality == "local"]
    for expected in ("lift_circulatory_state", "lift_stall_state", "moment_stall_state",
                     "drag_stall_state"):
        assert expected in by_name and by_name[expected].causality == "local", expected
    assert all(v.description for v in locals_), "every state has a description"

    # Angles carry the deg display unit.
    for v in md.modelVariables:
        if v.unit == "rad":
            assert v.displayUnit == "deg", f"{v.name}: display unit {v.displayUnit}"
    # Units used are defined.
    defined = {u.name for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables if v.unit}
    assert used <= defined, f"undefined units: {used - defined}"


def test_capabilities_and_structure(model_description):
    md = model_description
    cs = md.coSimulation
    assert cs.modelIdentifier == "DynamicStall"
    assert md.fmiVersion == "2.0" and md.modelExchange.modelIdentifier == cs.modelIdentifier  # ME too (docs/model-exchange.md)
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canInterpolateInputs
    assert cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate
    assert not cs.canBeInstantiatedOnlyOncePerProcess
    # Every output is declared with its direct dependencies (added mass, pitch rate).
    declared = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert set(declared) == set(REAL_OUTPUTS) | BOOLEAN_OUTPUTS | set(ENUMERATION_OUTPUTS)
    for name in ("CL", "CM", "lift", "moment"):
        assert {"pitch", "pitch_rate", "pitch_acceleration", "plunge_velocity",
                "plunge_acceleration", "velocity"} <= declared[name], name
    assert {"pitch", "plunge_velocity", "velocity"} <= declared["alpha_eff"]
    categories = {c.name for c in md.logCategories}
    assert {"logStatusWarning", "logStatusError", "logAll"} <= categories


# ------------------------------------------------------------- life cycle


def test_life_cycle_through_fmpy(new_instance, model_description):
    inst = new_instance(initialize=False)
    assert inst.fmu.getVersion() == "2.0"
    assert inst.fmu.getTypesPlatform() == "default"
    # In initialization mode the FMU reports the XML's start values (code and XML agree).
    inst.fmu.setupExperiment(startTime=0.0)
    inst.fmu.enterInitializationMode()
    for v in model_description.modelVariables:
        if v.causality in ("input", "parameter") and v.start is not None:
            got = inst.get(v.name)
            if v.type == "Real":
                assert got == float(v.start), f"{v.name}: {got} vs start {v.start}"
            elif v.type in ("Integer", "Enumeration"):
                assert got == int(v.start), f"{v.name}: {got} vs start {v.start}"
            elif v.type == "Boolean":
                assert got == (str(v.start).lower() in ("true", "1")), v.name
    inst.fmu.setDebugLogging(True, [c.name for c in model_description.logCategories])
    inst.fmu.setDebugLogging(False, [])
    inst.fmu.exitInitializationMode()
    h = 0.00314
    for k in range(100):
        inst.set("pitch", math.radians(5.0) * math.sin(30.0 * k * h))
        inst.step(h)
    values = inst.outputs()
    assert all(math.isfinite(x) for x in values), values
    assert isinstance(inst.get("stalled"), bool)
    assert inst.fmu.getRealStatus(2) == pytest.approx(100 * h, abs=1e-12)  # LastSuccessfulTime
    inst.fmu.terminate()
    inst.fmu.freeInstance()
    inst._freed = True


def test_simulate_fmu_the_way_a_user_would(fmu_path):
    """fmpy.simulate_fmu with an input table and enumeration start values.

    Truths that the start values and the table reached the FMU, at the right times:
    - t = 0, θ = 15 deg at rest, initial_state = steady (the default): CL, CM, CD are Appendix I's
      static polar at M = 99/330 (Eqs. A1-A6, dynstall.polar.appendix_i, an independent
      transcription), and with model = petot (2) C(0) = 1: the modified model's C(0) = A3/B3 of
      Eq. 15 would put CL 1.3e-3 higher;
    - alpha_eff = θ (no plunge) from the fourth output point on (the differentiator has its three
      samples from there; at t = 0 exactly): fmpy sets the table's
      input at t_k and reads at t_k+1, where the FMU holds the input extrapolated with its
      differentiated rates (default rates = differentiate; the three-point formulas of
      test_differentiate.py: θ̇ off by (h²/3)θ⃛, θ̈ by hθ⃛), so by Taylor the error is
      θ⃛·h³ (1/6 + 1/3 + 1/2) = θ⃛·h³ ≤ 5°·40³·(1 ms)³ = 5.6e-6 rad (measured 5.58e-6; the next
      term is O(ωh) = 4 % of it: 10 % margin). A table read one sample late would be off by
      θ̇·h = 3.5e-3 rad."""
    from dynstall.polar import appendix_i

    t = np.linspace(0.0, 0.2, 201)
    theta = np.radians(10.0 + 5.0 * np.cos(40.0 * t))
    signals = np.array(list(zip(t, theta)), dtype=[("time", np.float64), ("pitch", np.float64)])
    result = simulate_fmu(str(fmu_path), stop_time=0.2, output_interval=0.001, input=signals,
                          start_values={"model": 2, "semichord": 0.25},
                          output=["CL", "CM", "CD", "alpha_eff", "stalled"])
    assert len(result) == 201
    for name in ("CL", "CM", "CD", "alpha_eff"):
        assert np.all(np.isfinite(result[name])), name
    assert np.max(result["CL"]) > 0.5  # 5–15 deg of pitch lifts
    static = appendix_i(15.0, 99.0 / 330.0)
    for name, want in zip(("CL", "CD", "CM"), static):
        assert abs(result[name][0] - want) < 1e-12, (name, result[name][0], want)
    h = 0.001
    jerk_max = math.radians(5.0) * 40.0**3
    alpha_error = np.abs(result["alpha_eff"] - np.radians(10.0 + 5.0 * np.cos(40.0 * result["time"])))
    assert alpha_error[0] == 0.0
    assert np.max(alpha_error[3:]) <= 1.1 * jerk_max * h**3, np.max(alpha_error[3:])


def test_documentation_lists_every_variable(fmu_path, model_description):
    """documentation/index.html names every variable with its value reference."""
    with zipfile.ZipFile(fmu_path) as z:
        html = z.read("documentation/index.html").decode("utf-8")
    missing = [v.name for v in model_description.modelVariables
               if f"<code>{v.name}</code>" not in html]
    assert not missing, f"not documented: {missing}"
    for v in model_description.modelVariables:
        assert re.search(rf"<code>{re.escape(v.name)}</code>\s*(</td><td class=\"num\">|\()\s*{v.valueReference}\b",
                         html), f"{v.name}: value reference {v.valueReference} not in the documentation"


def test_debug_logging_switches_categories(new_instance, model_description):
    """fmi2SetDebugLogging as FMI 2.0 §2.1.5 words it: loggingOn with no categories
    outputs all; with categories, only those; off with none, nothing."""
    declared = {c.name for c in model_description.logCategories}
    inst = new_instance({}, logging_on=False)
    vr = [inst.vr("CL")]

    inst.fmu.setDebugLogging(True, [])
    inst.clear_messages()
    inst.fmu.getReal(vr)
    assert any(c == "logAll" for _, c, _ in inst.messages), "logAll on: no message of a call"

    inst.fmu.setDebugLogging(True, ["logStatusError"])
    inst.clear_messages()
    inst.fmu.getReal(vr)
    assert inst.messages == [], (
        "only logStatusError is on, yet an OK call logged: " + repr(inst.messages))
    from conftest import raw_get

    raw_get(inst, "Real", [9999])
    assert [c for _, c, _ in inst.messages] == ["logStatusError"], inst.messages

    inst.fmu.setDebugLogging(False, [])
    inst.clear_messages()
    inst.fmu.getReal(vr)
    assert inst.messages == []

    inst.fmu.setDebugLogging(True, [])
    inst.fmu.getReal(vr)
    raw_get(inst, "Real", [9999])
    for _, category, _ in inst.messages:
        assert category in declared, f"message category {category!r} is not declared"
