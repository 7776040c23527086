"""fmpy-driven benchmark of the packaged DynamicStall FMU (run by scripts/bench).

Two host loops over 10,000 communication steps of 0.00314 s, model = modified in deep
stall (θ = 15 ± 10 deg, k = 0.1, M = 0.3), rates = inputs, one substep per step:
  - fmpy_loop:      FMU2Slave, each step setReal(8 inputs), doStep, getReal(CL, CM, CD),
                    the inputs precomputed (so the host's own work is the least it can be,
                    and the FMU's share the largest);
  - fmpy_simulate:  fmpy.simulate_fmu with the same inputs as a signal table, recording
                    CL, CM, CD every step (instantiation and initialization included).
Wall time per step over repeated runs (and, for the loop, thread CPU time); the FMU's
share is computed by bench_report.py from the C-ABI CPU time per step (bench_cabi) of
the same work over the loop's CPU time per step. Console script: dynstall-bench-fmpy.
"""

import json
import math
import pathlib
import shutil
import statistics
import sys
import time

import numpy as np

from .cli import ArgumentParser, Progress, prog_name
from .fmu import Fmu
from .paths import DEFAULT_FMU, REPO

PROG = prog_name("dynstall-bench-fmpy")
STEP_S = 0.00314
INPUTS = ["pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity",
          "plunge_acceleration", "velocity", "velocity_rate"]
OUTPUTS = ["CL", "CM", "CD"]


def inputs_at(t, mean_deg=15.0, amplitude_deg=10.0, k=0.1, mach=0.3, a=330.0, b=0.2):
    """The 8 inputs at time t: pitch θ0 + Δθ sin ωt with exact rates, V = M a."""
    v = mach * a
    w = k * v / b
    amp, mean = math.radians(amplitude_deg), math.radians(mean_deg)
    s, c = math.sin(w * t), math.cos(w * t)
    return [mean + amp * s, amp * w * c, -amp * w * w * s, 0.0, 0.0, 0.0, v, 0.0]


def loop_once(fmu: Fmu, steps, table):
    # the package's FMU helper; loggingOn = false (only warnings and errors reach the logger)
    inst = fmu.new(name="bench", logging_on=False)
    slave = inst.fmu
    vr = {n: v.valueReference for n, v in inst.vars.items()}
    # modified, rates = inputs, initial_state = zero (the paper's start)
    slave.setInteger([vr["model"], vr["rates"], vr["initial_state"]], [3, 1, 2])
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    in_vrs = [vr[n] for n in INPUTS]
    out_vrs = [vr[n] for n in OUTPUTS]
    t = 0.0
    start, start_cpu = time.perf_counter(), time.thread_time()
    for k in range(steps):
        slave.setReal(in_vrs, table[k])
        slave.doStep(t, STEP_S)
        slave.getReal(out_vrs)
        t += STEP_S
    wall, cpu = time.perf_counter() - start, time.thread_time() - start_cpu
    inst.free()
    return wall / steps, cpu / steps


def simulate_once(unzipped, steps, signals):
    from fmpy import simulate_fmu

    start = time.perf_counter()
    simulate_fmu(str(unzipped), start_time=0.0, stop_time=steps * STEP_S, step_size=STEP_S,
                 output_interval=STEP_S, start_values={"model": 3, "rates": 1, "initial_state": 2},
                 input=signals, output=OUTPUTS, validate=False)
    return (time.perf_counter() - start) / steps


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="the DynamicStall FMU")
    p.add_argument("--steps", type=int, default=10_000, help="communication steps per run, 1 (>= 1)")
    p.add_argument("--repeats", type=int, default=7, help="timed runs of the loop, 1 (>= 1; simulate_fmu: half)")
    p.add_argument("--json", help="write the samples here (JSON)")
    return p


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    p.check_at_least("--steps", args.steps, 1)
    p.check_at_least("--repeats", args.repeats, 1)
    p.check_output("--json", args.json)
    p.arguments_checked()
    if not pathlib.Path(args.fmu).is_file():
        p.bad("--fmu", f"{args.fmu} not found (build it with scripts/build-fmu)")

    unzipped = pathlib.Path(REPO / "target" / "bench" / "fmpy-unzipped")
    shutil.rmtree(unzipped, ignore_errors=True)
    fmu = Fmu(args.fmu, unzip_dir=unzipped)

    table = [inputs_at(k * STEP_S) for k in range(args.steps)]
    # Input signals for simulate_fmu: one row per communication point (and the end).
    times = np.arange(args.steps + 1) * STEP_S
    dtype = [("time", np.float64)] + [(n, np.float64) for n in INPUTS]
    signals = np.array([tuple([t] + inputs_at(t)) for t in times], dtype=dtype)

    loop_once(fmu, min(args.steps, 1000), table)  # warm-up: load the library
    n_simulate = max(1, args.repeats // 2)
    with Progress(args.repeats + n_simulate, "fmpy benchmark", "runs") as progress:
        runs = []
        for _ in range(args.repeats):
            runs.append(loop_once(fmu, args.steps, table))
            progress.update()
        simulate = []
        for _ in range(n_simulate):
            simulate.append(simulate_once(unzipped, args.steps, signals) * 1e9)
            progress.update()
    loop = [wall * 1e9 for wall, _ in runs]
    loop_cpu = [cpu * 1e9 for _, cpu in runs]

    rows = [
        {"suite": "fmpy", "name": "fmpy_loop", "model": "modified", "case": "deep_stall", "unit": "ns",
         "per": "step", "note": f"FMU2Slave: setReal(8) + doStep + getReal(3), {args.steps} steps",
         "samples": loop},
        {"suite": "fmpy", "name": "fmpy_loop_cpu", "model": "modified", "case": "deep_stall", "unit": "ns",
         "per": "step", "note": "the same loop, thread CPU time (like bench_cabi's figures)",
         "samples": loop_cpu},
        {"suite": "fmpy", "name": "fmpy_simulate", "model": "modified", "case": "deep_stall", "unit": "ns",
         "per": "step", "note": f"fmpy.simulate_fmu with an input table, {args.steps} steps",
         "samples": simulate},
    ]
    for r in rows:
        print(f"{r['name']:<16} median {statistics.median(r['samples']):10.0f} ns/step   "
              f"min–max {min(r['samples']):.0f}–{max(r['samples']):.0f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({"suite": "fmpy", "step_s": STEP_S, "results": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
