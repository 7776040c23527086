"""FMU state through fmpy: fmi2GetFMUstate/SetFMUstate and Serialize/DeSerialize.

Truth: the instance's own continuation. A run is saved at a point in deep dynamic stall
(the demo's θ = 15 + 10 cos(kτ) deg, model=modified, rates=differentiate so that the
sample history is part of the state), continued, restored and continued again: every
output of every step must be equal (==, bit for bit). The same for bytes restored into a
new instance in this process and into one in another process. Corrupt or truncated bytes
must be refused with fmi2Error (fmpy raises FMICallException) and leave the instance
working as before.
"""

import json
import math
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest
from fmpy.fmi1 import FMICallException

from conftest import FMI2_ERROR, REAL_OUTPUTS, harmonic_pitch, run_motion

DEG = math.pi / 180.0
V, B = 99.0, 0.2
OMEGA = 0.1 * V / B
PERIOD = 2 * math.pi / OMEGA
STEP = 0.00314  # the paper's step
DEEP_STALL = harmonic_pitch(15 * DEG, 10 * DEG, OMEGA)
STATE_OUTPUTS = REAL_OUTPUTS + ["lift_circulatory_state", "lift_stall_state",
                                "moment_stall_state", "drag_stall_state"]

CASES = {
    "modified_differentiate": {"model": "modified"},
    "petot_inputs": {"model": "petot", "rates": "inputs"},
    "quasi_steady_differentiate": {"model": "quasi_steady"},
}


def continue_run(inst, n_after, with_rates):
    run = run_motion(inst, DEEP_STALL, STEP, n_after, outputs=STATE_OUTPUTS, with_rates=with_rates)
    return [list(map(float, row)) for row in zip(*(run[n] for n in STATE_OUTPUTS))]


def with_rates_for(params):
    return params.get("rates") == "inputs"


@pytest.mark.parametrize("case", list(CASES))
def test_get_set_state_continues_bit_for_bit(new_instance, case):
    params = CASES[case]
    rates = with_rates_for(params)
    inst = new_instance(params)
    run_motion(inst, DEEP_STALL, STEP, 57, with_rates=rates)
    t_saved = inst.time
    state = inst.fmu.getFMUstate()
    first = continue_run(inst, 43, rates)
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    second = continue_run(inst, 43, rates)
    assert first == second
    # The state can be set again (it is not consumed) and freed.
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    assert continue_run(inst, 43, rates) == first
    inst.fmu.freeFMUstate(state)


@pytest.mark.parametrize("case", list(CASES))
def test_serialize_round_trip_same_instance(new_instance, case):
    params = CASES[case]
    rates = with_rates_for(params)
    inst = new_instance(params)
    run_motion(inst, DEEP_STALL, STEP, 57, with_rates=rates)
    t_saved = inst.time
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    first = continue_run(inst, 43, rates)

    restored = inst.fmu.deSerializeFMUstate(blob)
    # Serializing the restored state gives the same bytes.
    assert inst.fmu.serializeFMUstate(restored) == blob
    inst.fmu.setFMUstate(restored)
    inst.fmu.freeFMUstate(restored)
    inst.time = t_saved
    assert continue_run(inst, 43, rates) == first


@pytest.mark.parametrize("case", list(CASES))
def test_serialized_state_restored_in_new_instance(new_instance, case):
    params = CASES[case]
    rates = with_rates_for(params)
    original = new_instance(params)
    run_motion(original, DEEP_STALL, STEP, 57, with_rates=rates)
    t_saved = original.time
    state = original.fmu.getFMUstate()
    blob = original.fmu.serializeFMUstate(state)
    original.fmu.freeFMUstate(state)
    expected = continue_run(original, 43, rates)

    fresh = new_instance(params)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    fresh.time = t_saved
    assert continue_run(fresh, 43, rates) == expected


_CHILD = textwrap.dedent(
    """
    import json, math, sys
    from fmpy import read_model_description
    from dynstall.fmu import Instance
    from dynstall.motion import harmonic_pitch, run_motion
    md = read_model_description({unzip_dir!r})
    inst = Instance({unzip_dir!r}, md, name="child")
    inst.initialize({params!r})
    blob = open({blob_path!r}, "rb").read()
    state = inst.fmu.deSerializeFMUstate(blob)
    inst.fmu.setFMUstate(state)
    inst.fmu.freeFMUstate(state)
    inst.time = {t_saved!r}
    DEG = math.pi / 180.0
    motion = harmonic_pitch(15 * DEG, 10 * DEG, {omega!r})
    run = run_motion(inst, motion, {step!r}, {n_after!r}, outputs={outputs!r},
                     with_rates={rates!r})
    rows = [[float(x).hex() for x in row] for row in zip(*(run[n] for n in {outputs!r}))]
    inst.free()
    print(json.dumps(rows))
    """
)


@pytest.mark.parametrize("case", ["modified_differentiate", "petot_inputs"])
def test_serialized_state_restored_in_another_process(new_instance, unzip_dir, tmp_path, case):
    params = CASES[case]
    rates = with_rates_for(params)
    original = new_instance(params)
    run_motion(original, DEEP_STALL, STEP, 57, with_rates=rates)
    t_saved = original.time
    state = original.fmu.getFMUstate()
    blob = original.fmu.serializeFMUstate(state)
    original.fmu.freeFMUstate(state)
    expected = continue_run(original, 43, rates)

    blob_path = tmp_path / "state.bin"
    blob_path.write_bytes(blob)
    script = _CHILD.format(
        unzip_dir=str(unzip_dir),
        params=params, blob_path=str(blob_path), t_saved=t_saved, omega=OMEGA,
        step=STEP, n_after=43, outputs=STATE_OUTPUTS, rates=rates,
    )
    child = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           timeout=120, env={**os.environ, "PYTHONHASHSEED": "1"})
    assert child.returncode == 0, f"child process failed:\n{child.stdout}\n{child.stderr}"
    rows = json.loads(child.stdout.strip().splitlines()[-1])
    got = [[float.fromhex(x) for x in row] for row in rows]
    assert got == expected


def corruptions(blob: bytes):
    """Byte strings that are not a valid serialized state of this FMU."""
    n = len(blob)
    yield "truncated to 1 byte", blob[:1]
    yield "truncated to 8 bytes", blob[:8]
    yield "truncated to half", blob[: n // 2]
    yield "one byte short", blob[:-1]
    yield "one byte extra", blob + b"\x00"
    yield "format tag zeroed", b"\x00" * 4 + blob[4:]
    yield "all 0xFF", b"\xff" * n
    yield "all zero", b"\x00" * n
    yield "pseudo-random bytes", bytes((i * 151 + 7) % 256 for i in range(n))
    yield "doubled", blob + blob


def test_corrupt_state_is_refused_and_instance_keeps_working(new_instance):
    params = CASES["modified_differentiate"]
    inst = new_instance(params)
    twin = new_instance(params)  # untouched, same history
    for x in (inst, twin):
        run_motion(x, DEEP_STALL, STEP, 57)
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    before = inst.outputs()

    for label, bad in corruptions(blob):
        inst.clear_messages()
        with pytest.raises(FMICallException) as caught:
            inst.fmu.deSerializeFMUstate(bad)
        assert caught.value.status == FMI2_ERROR, f"{label}: status {caught.value.status}"
        errors = inst.texts(min_status=FMI2_ERROR)
        assert errors, f"{label}: refused without a logged message"
        assert inst.outputs() == before, f"{label}: outputs changed"

    # The instance continues exactly like its untouched twin.
    assert continue_run(inst, 20, False) == continue_run(twin, 20, False)


@pytest.mark.full
def test_save_restore_at_many_points_of_a_long_run(new_instance):
    """Long test (scripts/test --full): along 20 cycles of deep stall, save every 37
    steps, run 11, restore (alternately from a state and from its bytes), rerun: equal."""
    inst = new_instance(CASES["modified_differentiate"])
    n_total = int(20 * PERIOD / STEP)
    done = 0
    while done < n_total:
        t_saved = inst.time
        state = inst.fmu.getFMUstate()
        first = continue_run(inst, 11, False)
        if (done // 37) % 2:
            blob = inst.fmu.serializeFMUstate(state)
            inst.fmu.freeFMUstate(state)
            state = inst.fmu.deSerializeFMUstate(blob)
        inst.fmu.setFMUstate(state)
        inst.fmu.freeFMUstate(state)
        inst.time = t_saved
        assert continue_run(inst, 11, False) == first, f"after {done} steps"
        run_motion(inst, DEEP_STALL, STEP, 37 - 11, with_rates=False)
        done += 37
