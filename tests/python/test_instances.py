"""Instances share no mutable state (docs/contract.md, "Behaviour").

Truth: each configuration run alone (a solo run, its instance freed before the next is
made). Two or more instances with different parameters, made from one unzip folder in
this process, stepped interleaved (and, in the last test, in parallel threads), must
give every output bit for bit as their solo runs.
"""

import math
import threading

import pytest

from conftest import REAL_OUTPUTS, harmonic_pitch, harmonic_plunge, combine, run_motion

DEG = math.pi / 180.0
OMEGA = 0.1 * 99.0 / 0.2
STEP = 0.00314
N_STEPS = 120

CONFIGS = [
    ({"model": "modified", "semichord": 0.2},
     harmonic_pitch(15 * DEG, 10 * DEG, OMEGA)),
    ({"model": "petot", "semichord": 0.35, "air_density": 1.0, "rates": "inputs"},
     combine(pitch=harmonic_pitch(10 * DEG, 8 * DEG, 30.0), plunge=harmonic_plunge(0.05, 30.0))),
    ({"model": "quasi_steady", "semichord": 0.1, "span": 3.0},
     harmonic_pitch(5 * DEG, 2 * DEG, 60.0)),
]


def solo(new_instance, params, motion):
    inst = new_instance(params)
    run = run_motion(inst, motion, STEP, N_STEPS, with_rates=params.get("rates") == "inputs")
    rows = [list(map(float, r)) for r in zip(*(run[n] for n in REAL_OUTPUTS))]
    inst.free()
    return rows


def step_rows(inst, motion, k, with_rates):
    """Set the inputs of t_k, read the outputs, step to t_{k+1}: one row. The same
    calls, with the same arguments, as run_motion makes for the solo runs."""
    t = k * STEP
    values = motion.values(t, with_rates)
    inst.fmu.setReal([inst.vr(n) for n in values], list(values.values()))
    row = [float(x) for x in inst.outputs()]
    if k < N_STEPS:
        inst.fmu.doStep(t, (k + 1) * STEP - t)
        inst.time = (k + 1) * STEP
    return row


def test_two_instances_interleaved_equal_solo_runs(new_instance):
    expected = [solo(new_instance, p, m) for p, m in CONFIGS[:2]]
    a = new_instance(CONFIGS[0][0])
    b = new_instance(CONFIGS[1][0])
    rows_a, rows_b = [], []
    for k in range(N_STEPS + 1):
        rows_a.append(step_rows(a, CONFIGS[0][1], k, False))
        rows_b.append(step_rows(b, CONFIGS[1][1], k, True))
    assert rows_a == expected[0]
    assert rows_b == expected[1]
    # The parameters each instance holds are its own.
    assert a.get("semichord") == 0.2 and b.get("semichord") == 0.35
    assert a.get("model") == 3 and b.get("model") == 2


def test_three_instances_uneven_interleaving(new_instance):
    """One instance steps twice for every step of another; a third is reset midway
    and must still not disturb the others."""
    expected = [solo(new_instance, p, m) for p, m in CONFIGS]
    insts = [new_instance(p) for p, _ in CONFIGS]
    rates = [p.get("rates") == "inputs" for p, _ in CONFIGS]
    rows = [[], [], []]
    k = [0, 0, 0]
    disturber = new_instance({"model": "modified", "semichord": 0.5})
    while min(k) <= N_STEPS:
        for i, repeat in enumerate((1, 2, 1)):
            for _ in range(repeat):
                if k[i] <= N_STEPS:
                    rows[i].append(step_rows(insts[i], CONFIGS[i][1], k[i], rates[i]))
                    k[i] += 1
        # An extra instance that is stepped with other inputs and reset now and then.
        disturber.fmu.setReal([disturber.vr("pitch")], [0.3])
        disturber.fmu.doStep(disturber.time, STEP)
        disturber.time += STEP
        if k[0] % 37 == 0:
            disturber.fmu.reset()
            disturber.initialize({"model": "modified", "semichord": 0.5})
    for i in range(3):
        assert rows[i] == expected[i], f"instance {i} ({CONFIGS[i][0]}) differs from its solo run"


def test_instances_in_parallel_threads_equal_solo_runs(new_instance):
    expected = [solo(new_instance, p, m) for p, m in CONFIGS]
    insts = [new_instance(p) for p, _ in CONFIGS]
    results = [None] * len(CONFIGS)
    errors = []

    def work(i):
        try:
            rates = CONFIGS[i][0].get("rates") == "inputs"
            results[i] = [step_rows(insts[i], CONFIGS[i][1], k, rates) for k in range(N_STEPS + 1)]
        except Exception as e:  # reported below, in the main thread
            errors.append((i, repr(e)))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(CONFIGS))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors
    for i in range(len(CONFIGS)):
        assert results[i] == expected[i], f"thread {i} differs from its solo run"


@pytest.mark.full
def test_many_instances_in_many_threads_long_runs(new_instance):
    """Long test (scripts/test --full): eight instances, the three configurations
    repeated, 2000 steps each in eight threads, against solo runs."""
    global N_STEPS
    saved, N_STEPS = N_STEPS, 2000
    try:
        configs = [CONFIGS[i % len(CONFIGS)] for i in range(8)]
        expected = [solo(new_instance, p, m) for p, m in CONFIGS]
        insts = [new_instance(p) for p, _ in configs]
        results = [None] * len(configs)

        def work(i):
            rates = configs[i][0].get("rates") == "inputs"
            results[i] = [step_rows(insts[i], configs[i][1], k, rates) for k in range(N_STEPS + 1)]

        threads = [threading.Thread(target=work, args=(i,)) for i in range(len(configs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=600)
        for i in range(len(configs)):
            assert results[i] == expected[i % len(CONFIGS)], f"thread {i} differs from its solo run"
    finally:
        N_STEPS = saved
