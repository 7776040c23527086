"""Bit-identity of the packaged FMUs through refactors (issue 11).

Every output and local variable of both FMUs, at every communication point of the paper's
prescribed cases (Laxman & Venkatesan 2007, Section III.A: pitch oscillation about 15 deg
at k = 0.1 for NACA 0012 and NACA 23010, pulsating flow, pitch + plunge + pulsating; the
three models; rates as inputs and rates differentiated from samples; the table polar) and
of the typical section (Eq. 24) under prescribed loads, is hashed (SHA-256 of the IEEE 754
binary64 bytes). The reference hashes in tests/data/bit_identity.json were written by the
FMUs built at commit b8bbc83, before the refactor of issue 11; this test asserts that the
FMUs built now give the same bits.

Truth: the FMUs as they were before the refactor (the project's rule that results stay
bit-identical through refactors, docs/contract.md). The cases are driven through fmpy's
FMU2Slave alone, with no project code, so that the harness cannot change with the code
it checks.

It also stores FMU states serialized by the reference FMUs (state version 1): they must
restore here and continue bit for bit, and these FMUs must serialize the same bytes, in
version 2 (issue 16): the header says 2, and DynamicStall's payload ends in the block that
version 2 added (docs/contract.md, FMU state) with the values that reproduce version 1.

Issue 16 made initial_state = steady the default; the reference FMUs started from zero states,
so DynamicStall is driven here with initial_state = zero wherever the FMU has that parameter.

Regenerate (only when a change of numbers is intended, and say so in the commit), from
FMUs built at the reference commit:
    BIT_IDENTITY_FMU_DIR=DIR .venv/bin/python tests/python/test_bit_identity.py --write --commit SHA
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import pathlib
import shutil
import struct
import sys
import tempfile

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
REFERENCE = REPO / "tests" / "data" / "bit_identity.json"
FMU_DIR = pathlib.Path(os.environ.get("BIT_IDENTITY_FMU_DIR", REPO / "target" / "fmu"))
STEP = 0.00314  # the paper's step, Section III.A
DEG = math.pi / 180.0


def _slave(fmu_path: pathlib.Path, tmp: pathlib.Path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    unzip = extract(str(fmu_path), str(tmp / fmu_path.stem))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bit")
    fmu.instantiate()
    vr = {v.name: v for v in md.modelVariables}
    watched = sorted(v.name for v in md.modelVariables if v.causality in ("output", "local"))
    return fmu, vr, watched


def _set(fmu, vr, values: dict):
    for name, value in values.items():
        v = vr[name]
        if v.type == "Real":
            fmu.setReal([v.valueReference], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            fmu.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            fmu.setBoolean([v.valueReference], [bool(value)])
        else:
            fmu.setString([v.valueReference], [str(value)])


def _run(fmu_path, tmp, params, inputs_at, n_steps, serialize_at=None, resume_from=None):
    """Steps the FMU n_steps times at STEP, inputs of each instant set before the step;
    returns {variable: array over the n_steps + 1 instants} for every output and local
    (Integer and Boolean values as binary64). `serialize_at = k`: also returns the
    serialized FMU state after k steps; `resume_from = (k, bytes)`: starts from that
    state at step k instead of from t = 0."""
    fmu, vr, watched = _slave(fmu_path, tmp)
    if "initial_state" in vr:  # issue 16: the references start from zero states
        params = {**params, "initial_state": 2}
    _set(fmu, vr, params)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    _set(fmu, vr, inputs_at(0.0))
    fmu.exitInitializationMode()
    first = 0
    if resume_from is not None:
        first, blob = resume_from
        state = fmu.deSerializeFMUstate(blob)
        fmu.setFMUstate(state)
        fmu.freeFMUstate(state)
    serialized = None
    reals = [vr[n].valueReference for n in watched if vr[n].type == "Real"]
    integers = [vr[n].valueReference for n in watched if vr[n].type in ("Integer", "Enumeration")]
    booleans = [vr[n].valueReference for n in watched if vr[n].type == "Boolean"]
    order = ([n for n in watched if vr[n].type == "Real"]
             + [n for n in watched if vr[n].type in ("Integer", "Enumeration")]
             + [n for n in watched if vr[n].type == "Boolean"])
    rows = []
    for i in range(first, n_steps + 1):
        t = i * STEP
        if i == serialize_at:
            state = fmu.getFMUstate()
            serialized = bytes(fmu.serializeFMUstate(state))
            fmu.freeFMUstate(state)
        _set(fmu, vr, inputs_at(t))
        row = list(fmu.getReal(reals)) if reals else []
        row += [float(x) for x in fmu.getInteger(integers)] if integers else []
        row += [float(x) for x in fmu.getBoolean(booleans)] if booleans else []
        rows.append(row)
        if i < n_steps:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP)
    fmu.terminate()
    fmu.freeInstance()
    data = np.array(rows, dtype="<f8")
    series = {name: data[:, j] for j, name in enumerate(order)}
    return (series, serialized) if serialize_at is not None else series


def _pitch(theta0, theta1, omega):
    def at(t):
        c, s = math.cos(omega * t), math.sin(omega * t)
        return theta0 + theta1 * c, -theta1 * omega * s, -theta1 * omega**2 * c
    return at


def _dynamic_stall_cases():
    v0, b = 99.0, 0.2
    cases = {}
    for airfoil, name in ((1, "naca0012"), (2, "naca23010")):
        omega = 0.1 * v0 / b
        pitch = _pitch(15 * DEG, 10 * DEG, omega)
        for model, mname in ((1, "quasi_steady"), (2, "petot"), (3, "modified")):
            def inputs(t, pitch=pitch):
                th, thd, thdd = pitch(t)
                return {"pitch": th, "pitch_rate": thd, "pitch_acceleration": thdd,
                        "velocity": v0}
            cases[f"pitch_k0.1_{name}_{mname}"] = (
                {"model": model, "airfoil": airfoil, "rates": 1, "semichord": b}, inputs, 160)
    # Pulsating flow (Figs. 5-7): V = V0 (1 + mu cos wt), k = 0.314 on the mean speed.
    omega = 0.314 * v0 / b
    mu = 0.2

    def velocity(t):
        return v0 * (1 + mu * math.cos(omega * t)), -v0 * mu * omega * math.sin(omega * t)

    pitch = _pitch(10 * DEG, 5 * DEG, omega)
    for model, mname in ((2, "petot"), (3, "modified")):
        def pulsating(t, pitch=pitch):
            th, thd, thdd = pitch(t)
            v, vd = velocity(t)
            return {"pitch": th, "pitch_rate": thd, "pitch_acceleration": thdd,
                    "velocity": v, "velocity_rate": vd}

        def combined(t, pitch=pitch):
            inp = pulsating(t)
            h1 = 0.05
            inp.update({"plunge": h1 * math.sin(omega * t),
                        "plunge_velocity": h1 * omega * math.cos(omega * t),
                        "plunge_acceleration": -h1 * omega**2 * math.sin(omega * t)})
            return inp
        cases[f"pulsating_{mname}"] = ({"model": model, "rates": 1, "semichord": b}, pulsating, 200)
        cases[f"pitch_plunge_pulsating_{mname}"] = (
            {"model": model, "rates": 1, "semichord": b}, combined, 200)
    # The default: rates differentiated from the samples.
    pitch = _pitch(15 * DEG, 10 * DEG, 0.1 * v0 / b)
    cases["pitch_k0.1_differentiate_modified"] = (
        {"model": 3, "rates": 2, "semichord": b},
        lambda t: {"pitch": pitch(t)[0], "velocity": v0}, 160)
    # The table polar shipped in the FMU's resources.
    cases["pitch_k0.1_table_modified"] = (
        {"model": 3, "airfoil": 3, "rates": 1, "polar_file": "naca0012_M0.3.csv",
         "polar_lift_slope": 2 * math.pi, "polar_zero_lift_angle": 0.0, "semichord": b},
        lambda t: {"pitch": pitch(t)[0], "pitch_rate": pitch(t)[1],
                   "pitch_acceleration": pitch(t)[2], "velocity": v0}, 160)
    return cases


def _section_cases():
    omega = 0.314 * 99.0 / 0.2

    def loads(t):
        return {"lift": 2000.0 * math.sin(omega * t) + 500.0,
                "moment": 150.0 * math.cos(1.7 * omega * t)}
    return {
        "section_forced": ({}, loads, 300),
        "section_cg_offset": ({"cg_offset": 0.03, "twist_start": 0.01}, loads, 300),
    }


def _digest(series: dict) -> dict:
    out = {}
    for name, x in series.items():
        out[name] = {"sha256": hashlib.sha256(np.ascontiguousarray(x, dtype="<f8").tobytes()).hexdigest(),
                     "last": float(x[-1])}
    return out


def compute(tmp: pathlib.Path) -> dict:
    result = {}
    for fmu_name, cases in (("DynamicStall", _dynamic_stall_cases()),
                            ("AirfoilSection", _section_cases())):
        fmu_path = FMU_DIR / f"{fmu_name}.fmu"
        for case, (params, inputs, n) in cases.items():
            result[f"{fmu_name}/{case}"] = _digest(_run(fmu_path, tmp, params, inputs, n))
    return result


# FMU states serialized after RESUME_STEP steps by the reference FMUs; the run resumed
# from them must continue as the reference's own resumed run did.
RESUME_STEP = 60
RESUME_CASES = ("DynamicStall/pitch_k0.1_differentiate_modified", "AirfoilSection/section_cg_offset")


def _case(key):
    fmu_name, case = key.split("/")
    cases = _dynamic_stall_cases() if fmu_name == "DynamicStall" else _section_cases()
    return FMU_DIR / f"{fmu_name}.fmu", cases[case]


def compute_states(tmp: pathlib.Path, blobs: dict | None = None) -> dict:
    """{case: {"state": hex of the state serialized at RESUME_STEP, "resumed": digest of the
    run resumed from `blobs[case]` (default: from the state just serialized)}}."""
    out = {}
    for key in RESUME_CASES:
        fmu_path, (params, inputs, n) = _case(key)
        _, blob = _run(fmu_path, tmp, params, inputs, n, serialize_at=RESUME_STEP)
        start = bytes.fromhex(blobs[key]) if blobs else blob
        resumed = _run(fmu_path, tmp, params, inputs, n, resume_from=(RESUME_STEP, start))
        out[key] = {"state": blob.hex(), "resumed": _digest(resumed)}
    return out


STATE_VERSION = 2
#: DynamicStall's block of state version 2, as the reference cases leave it (docs/contract.md,
#: FMU state): initial_state = zero (i32 2), rate_filter_frequency = 100 Hz (f64), rates is not
#: filtered (bool 0), the unused rate filter (time and 3 x (value, rate, input, slope), all 0);
#: then issue 14's low-speed fields: min_velocity = 1 m/s (f64), reverse_flow = handled (i32 2),
#: the regime of the last communication point = normal (i32 0).
VERSION_2_BLOCK = (struct.pack("<id?", 2, 100.0, False) + struct.pack("<13d", *[0.0] * 13)
                   + struct.pack("<dii", 1.0, 2, 0))


def _fnv1a(data: bytes) -> int:
    h = 0xcbf29ce484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def _in_version_2(state_hex: str, fmu_name: str) -> str:
    """The version-1 state `state_hex` as version 2 writes it: version 2 in the header,
    DynamicStall's payload extended by VERSION_2_BLOCK, length and FNV-1a checksum recomputed
    (the envelope of docs/contract.md, FMU state)."""
    b = bytes.fromhex(state_hex)
    magic, version, model = b[:8], struct.unpack("<I", b[8:12])[0], b[12:20]
    length = struct.unpack("<Q", b[20:28])[0]
    payload = b[28:-8]
    assert version == 1 and length == len(payload) and struct.unpack("<Q", b[-8:])[0] == _fnv1a(b[:-8])
    if fmu_name == "DynamicStall":
        payload += VERSION_2_BLOCK
    body = magic + struct.pack("<I", STATE_VERSION) + model + struct.pack("<Q", len(payload)) + payload
    return (body + struct.pack("<Q", _fnv1a(body))).hex()


def test_fmu_state_format_is_unchanged_and_resumes_bit_for_bit(tmp_path):
    """A state serialized by the reference FMUs (version 1) restores in these and continues
    exactly as it did in the reference; these FMUs serialize, at the same point, the same bytes
    in version 2 (the version-1 fields unchanged, then the block version 2 added)."""
    reference = json.loads(REFERENCE.read_text())["states"]
    now = compute_states(tmp_path, {k: v["state"] for k, v in reference.items()})
    for key in RESUME_CASES:
        assert now[key]["state"] == _in_version_2(reference[key]["state"], key.split("/")[0]), \
            f"{key}: the serialized state changed"
        # Every variable the reference has continues bit for bit (variables added since, such
        # as Model Exchange's der(...) and lift_circulatory_aux, have no reference).
        resumed = now[key]["resumed"]
        changed = [n for n, ref in reference[key]["resumed"].items() if resumed.get(n) != ref]
        assert not changed, f"{key}: the resumed run changed in {changed}"


def test_packaged_fmus_are_bit_identical_to_the_reference(tmp_path):
    reference = json.loads(REFERENCE.read_text())["cases"]
    now = compute(tmp_path)
    assert sorted(now) == sorted(reference)
    moved = []
    for case, series in reference.items():
        for name, ref in series.items():
            got = now[case].get(name)
            if got is None or got["sha256"] != ref["sha256"]:
                moved.append(f"{case} {name}: last {ref['last']!r} -> "
                             f"{None if got is None else got['last']!r}")
    assert not moved, "outputs changed bits:\n" + "\n".join(moved)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Write tests/data/bit_identity.json from the FMUs in target/fmu/.")
    parser.add_argument("--write", action="store_true", help="write the reference (default: compare)")
    parser.add_argument("--commit", default="", help="the commit the FMUs were built from (recorded)")
    args = parser.parse_args(argv)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bit_identity_"))
    try:
        return _main(args, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _main(args, tmp) -> int:
    now = compute(tmp)
    if args.write:
        REFERENCE.parent.mkdir(parents=True, exist_ok=True)
        states = compute_states(tmp)
        REFERENCE.write_text(json.dumps({"built_from_commit": args.commit, "cases": now,
                                         "states": states}, indent=1, sort_keys=True) + "\n")
        print(REFERENCE)
        return 0
    data = json.loads(REFERENCE.read_text())
    reference = data["cases"]
    # As the test compares: the reference's series, by hash (variables added since have no
    # reference to meet).
    bad = [c for c in reference
           if any(now.get(c, {}).get(name, {}).get("sha256") != ref["sha256"] for name, ref in reference[c].items())]
    states = compute_states(tmp, {k: v["state"] for k, v in data["states"].items()})
    bad += [f"{k} (state)" for k in data["states"]
            if any(states[k]["resumed"].get(n) != ref for n, ref in data["states"][k]["resumed"].items())
            or states[k]["state"] != _in_version_2(data["states"][k]["state"], k.split("/")[0])]
    print("bit-identical" if not bad else "changed: " + ", ".join(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
