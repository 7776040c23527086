"""Merges the benchmark results of scripts/bench into one table and one JSON file.

Reads, from --dir (default out/bench): core.json (cargo bench --bench core), cabi.json
(bench_cabi), fmpy.json (bench_fmpy.py), callgrind/*.out with their .txt (valgrind
--tool=callgrind of bench_cabi's loop), callgrind-calls/*.out with their .txt (bench_cabi
--callgrind-calls: the Model Exchange and directional-derivative calls) and callgrind-fmi3/N*.out
with their .txt (bench_cabi --callgrind-fmi3: the FMI 3 blade loop per station count), and
unsteadyaero.json when it is there (scripts/bench-unsteadyaero: OpenFAST's UnsteadyAero driver step
measured on this machine, with the FMU's station-step timed in the same window). Prints the table (medians, min–max, targets) and
writes bench.json plus a dated copy. Needs only the standard library and callgrind_annotate.
--quick records that the samples come from scripts/bench --quick (a short pass that checks
that everything runs; its figures are not for comparison): "quick": true in bench.json.
Console script: dynstall-bench-report.
"""

import datetime
import glob
import json
import os
import pathlib
import platform
import re
import statistics
import subprocess
import sys

from .cli import ArgumentParser, fail, prog_name

PROG = prog_name("dynstall-bench-report")

# Targets of issue 6 on this 2-core machine: (suite, name, model, case) -> (limit, what).
TARGETS = {
    ("core", "rk4_substep", "modified", "deep_stall"): (150.0, "≤ 150 ns/substep"),
    ("core", "rk4_substep_frozen", "modified", "deep_stall"): (150.0, "≤ 150 ns/substep"),
    ("core", "rk4_substep_chained", "modified", "deep_stall"): (150.0, "≤ 150 ns/substep"),
    ("derived", "do_step_alone", "modified", "deep_stall"): (300.0, "≤ 300 ns (fmi2DoStep)"),
    ("cabi", "cabi_step", "modified", "deep_stall"): (300.0, "≤ 300 ns (if Set/Get count)"),
    ("derived", "fmu_share_of_fmpy_loop", "modified", "deep_stall"): (10.0, "≤ 10 %"),
    ("cabi", "heap_per_instance_stepped", "modified", "-"): (4096.0, "≤ 4 KiB"),
    ("cabi", "rss_per_instance", "modified", "-"): (4096.0, "≤ 4 KiB"),
    ("cabi", "instantiate_free", "modified", "-"): (20000.0, "≤ 20 µs"),
}
# Issue 13: a station-step through the FMI 3 C ABI ≥ 15× faster than one step of OpenFAST's
# UnsteadyAero driver. The estimate of that step, ≈ 3 µs/step on this kind of machine,
# gives ≤ 200 ns at every blade size; scripts/bench-unsteadyaero measures the step itself
# (unsteadyaero.json), and the speed-up against it is taken in the window where both ran.
UNSTEADYAERO_STEP_NS = 3000.0
SPEEDUP_GOAL = 15.0
FMI3_STATIONS = (1, 8, 32, 128)
# Targets that are lower bounds (met when the median is ≥ the limit); the rest are upper bounds.
AT_LEAST = set()
for _n in FMI3_STATIONS:
    TARGETS[("cabi", "fmi3_station_step", "modified", f"deep_stall N={_n}")] = (
        UNSTEADYAERO_STEP_NS / SPEEDUP_GOAL, "≤ 200 ns (15× the issue's 3 µs estimate)")
    for _name in ("speedup_fmi3_vs_unsteadyaero_measured", "ir_speedup_fmi3_vs_unsteadyaero"):
        _key = ("derived", _name, "modified", f"deep_stall N={_n}")
        TARGETS[_key] = (SPEEDUP_GOAL, "≥ 15× (the measured UnsteadyAero step)")
        AT_LEAST.add(_key)

# The order of the table.
ORDER = [
    "rk4_substep", "rk4_substep_frozen", "rk4_substep_chained", "derivatives", "loads", "fastest_rate_per_s", "check_motion", "model_step",
    "cabi_step", "do_step_alone", "cabi_step_differentiate", "callgrind_ir_per_step",
    "callgrind_ir_do_step", "callgrind_ir_set_real", "callgrind_ir_get_real",
    "me_get_derivatives", "ratio_me_get_derivatives", "callgrind_ir_me_get_derivatives",
    "callgrind_ir_me_get_derivatives_alone", "callgrind_ir_me_set_real", "callgrind_ir_me_set_continuous_states",
    "ir_ratio_me_get_derivatives",
    "dd_cs_feedthrough", "ratio_dd_cs_feedthrough", "callgrind_ir_dd_cs_feedthrough", "ir_ratio_dd_cs_feedthrough",
    "dd_me_column", "ratio_dd_me_column", "callgrind_ir_dd_me_column", "ir_ratio_dd_me_column",
    "cabi_step_beside_me",
    "fmi3_station_step", "ratio_fmi3_station_step", "speedup_fmi3_vs_unsteadyaero", "callgrind_ir_fmi3_station_step",
    "ua_driver_step", "callgrind_ir_ua_driver_step", "speedup_fmi3_vs_unsteadyaero_measured", "ir_speedup_fmi3_vs_unsteadyaero",
    "ir_ratio_fmi3_station_step", "fmi3_blade_step", "fmi3_calls_per_step", "cabi_step_beside_fmi3",
    "fmpy_loop", "fmpy_loop_cpu", "fmpy_simulate", "fmu_share_of_fmpy_loop", "fmu_share_of_fmpy_simulate",
    "instantiate_free", "instantiate_init_free", "heap_per_instance", "heap_per_instance_stepped",
    "rss_per_instance", "parallel_sequential", "parallel_threads", "parallel_speedup",
    "parallel_cpu_sequential", "parallel_cpu_threads",
]


def summary(samples):
    return statistics.median(samples), min(samples), max(samples)


def load(path):
    try:
        return json.loads(pathlib.Path(path).read_text())["results"]
    except FileNotFoundError:
        return []


def callgrind_rows(directory):
    """Instructions per step from each callgrind run: total and per exported function."""
    rows = []
    for out in sorted(glob.glob(os.path.join(directory, "callgrind", "*.out"))):
        stem = pathlib.Path(out).stem  # model.case
        model, case = stem.split(".", 1)
        log = pathlib.Path(out).with_suffix(".txt").read_text()
        m = re.search(r"(\d+) steps of", log)
        if not m:
            continue
        steps = int(m.group(1))
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", out], capture_output=True,
                              text=True, check=True).stdout
        total = None
        per_function = {}
        for line in text.splitlines():
            mm = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$", line)
            if not mm:
                continue
            ir, name = int(mm.group(1).replace(",", "")), mm.group(2)
            if name.startswith("PROGRAM TOTALS"):
                total = ir
            for fn in ("fmi2DoStep", "fmi2SetReal", "fmi2GetReal"):
                if re.search(r":%s( \[|$)" % fn, name):
                    per_function[fn] = max(per_function.get(fn, 0), ir)
        if total is None:
            continue
        base = {"suite": "callgrind", "model": model, "case": case, "unit": "Ir", "per": "step"}
        rows.append(dict(base, name="callgrind_ir_per_step", samples=[total / steps],
                         note="instructions per step (set 8 + do + get 3), bench_cabi loop"))
        for fn, key in (("fmi2DoStep", "do_step"), ("fmi2SetReal", "set_real"), ("fmi2GetReal", "get_real")):
            if fn in per_function:
                rows.append(dict(base, name=f"callgrind_ir_{key}", samples=[per_function[fn] / steps],
                                 note=f"inclusive in {fn}"))
    return rows


# bench_cabi --callgrind-calls: the loop of each row and what is inside it.
CALL_LOOPS = ("me_get_derivatives", "dd_cs_feedthrough", "dd_me_column")
ME_FUNCTIONS = (("fmi2GetDerivatives", "me_get_derivatives_alone"), ("fmi2SetReal", "me_set_real"),
                ("fmi2SetContinuousStates", "me_set_continuous_states"))


def callgrind_call_rows(directory):
    """Instructions per Model Exchange / directional-derivative call (bench_cabi --callgrind-calls)."""
    rows = []
    for out in sorted(glob.glob(os.path.join(directory, "callgrind-calls", "*.out"))):
        model, case = pathlib.Path(out).stem.split(".", 1)
        log = pathlib.Path(out).with_suffix(".txt").read_text()
        calls = {m.group(1): int(m.group(2)) for m in re.finditer(r"^calls (\w+) (\d+)", log, re.M)}
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", out], capture_output=True,
                              text=True, check=True).stdout
        inclusive = {}
        for line in text.splitlines():
            mm = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$", line)
            if not mm:
                continue
            ir, name = int(mm.group(1).replace(",", "")), mm.group(2)
            m = re.search(r"callgrind_call_(\w+)( \[|$)", name)
            if m:
                inclusive[m.group(1)] = max(inclusive.get(m.group(1), 0), ir)
            for fn, _ in ME_FUNCTIONS:
                if re.search(r":%s( \[|$)" % fn, name):
                    inclusive[fn] = max(inclusive.get(fn, 0), ir)
        base = {"suite": "callgrind", "model": model, "case": case, "unit": "Ir", "per": "call"}
        for loop in CALL_LOOPS:
            if loop in inclusive and calls.get(loop):
                rows.append(dict(base, name=f"callgrind_ir_{loop}", samples=[inclusive[loop] / calls[loop]],
                                 note=f"instructions per call of bench_cabi's {loop} loop ({calls[loop]} calls)"))
        n = calls.get("me_get_derivatives")
        for fn, key in ME_FUNCTIONS:
            if n and fn in inclusive:
                rows.append(dict(base, name=f"callgrind_ir_{key}", samples=[inclusive[fn] / n],
                                 note=f"inclusive in {fn}, per me_get_derivatives call"))
    return rows


def callgrind_fmi3_rows(directory):
    """Instructions per station-step of the FMI 3 blade loop (bench_cabi --callgrind-fmi3)."""
    rows = []
    outs = glob.glob(os.path.join(directory, "callgrind-fmi3", "N*.out"))
    for out in sorted(outs, key=lambda p: int(re.sub(r"\D", "", pathlib.Path(p).stem) or 0)):
        log = pathlib.Path(out).with_suffix(".txt").read_text()
        m = re.search(r"(\d+) stations: (\d+) steps of (\w+) (\w+), (\d+) host calls", log)
        if not m:
            continue
        n, steps, model, case, calls = int(m.group(1)), int(m.group(2)), m.group(3), m.group(4), int(m.group(5))
        text = subprocess.run(["callgrind_annotate", "--inclusive=yes", out], capture_output=True,
                              text=True, check=True).stdout
        total = next((int(mm.group(1).replace(",", "")) for mm in
                      (re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?PROGRAM TOTALS", l) for l in text.splitlines()) if mm), None)
        if total is None:
            continue
        rows.append({"suite": "callgrind", "name": "callgrind_ir_fmi3_station_step", "model": model,
                     "case": f"{case} N={n}", "unit": "Ir", "per": "station-step", "samples": [total / (steps * n)],
                     "note": f"instructions of the FMI 3 blade loop per station-step ({steps} steps, "
                             f"{calls / steps:g} host calls per step)"})
    return rows


def unsteadyaero_rows(directory):
    """The UnsteadyAero driver's step from unsteadyaero.json (scripts/bench-unsteadyaero), per UA
    model: its user CPU time and Ir per step, and the FMU's speed-up against it. The time ratio
    uses the FMU's station-steps timed in the same window (the machine's clock moves between
    runs); the Ir ratio, which does not depend on the window, is derived with the callgrind rows."""
    path = pathlib.Path(directory, "unsteadyaero.json")
    if not path.is_file():
        return []
    try:
        ua = json.loads(path.read_text())
        return _unsteadyaero_rows(ua)
    except (ValueError, KeyError, TypeError, AttributeError, ZeroDivisionError) as e:
        raise SystemExit(f"{PROG}: {path}: not a result of scripts/bench-unsteadyaero "
                         f"({type(e).__name__}: {e}); run it again or remove the file")


def _unsteadyaero_rows(ua: dict) -> list:
    where = f"OpenFAST {ua.get('openfast_commit', '?')[:9]}, {ua.get('compiler', '?')}"
    beside = ua.get("fmu_beside", {}).get("rows", {})
    out = []
    for m in ua.get("models", {}).values():
        model = f"UAMod {m['UAMod']}"
        t = m.get("time", {})
        if "user_us_per_step" in t:
            ua_ns = 1000.0 * t["user_us_per_step"]
            out.append({"suite": "unsteadyaero", "name": "ua_driver_step", "model": model, "case": "deep_stall",
                        "unit": "ns", "per": "step", "samples": [ua_ns],
                        "note": f"{m.get('name', model)}: user CPU per driver step, 2N − N runs ({where})"})
            if m["UAMod"] == 4:
                for case, r in beside.items():
                    name, _, fmu_case = case.partition(" ")
                    if name == "fmi3_station_step":
                        out.append({"suite": "derived", "name": "speedup_fmi3_vs_unsteadyaero_measured",
                                    "model": "modified", "case": fmu_case, "unit": "x", "per": "UA step",
                                    "samples": [ua_ns / r["median_ns"]],
                                    "note": f"HGM driver step {ua_ns:.0f} ns / the station-step timed beside it "
                                            f"({r['median_ns']:.0f} ns); goal ≥ 15"})
        # Counted with glibc's memset on its vector loop (callgrind counts `rep stosb` per byte).
        ir = m.get("ir_per_step") or m.get("callgrind", {}).get("vector", {}).get("ir_per_step")
        if ir:
            out.append({"suite": "unsteadyaero", "name": "callgrind_ir_ua_driver_step", "model": model,
                        "case": "deep_stall", "unit": "Ir", "per": "step", "samples": [float(ir)],
                        "note": f"{m.get('name', model)}: Ir per driver step, 2M − M callgrind runs ({where})"})
    return out


def derived_rows(rows):
    """fmi2DoStep alone (time × its share of the instructions) and the FMU's share of fmpy."""
    by = {(r["suite"], r["name"], r["model"], r["case"]): r for r in rows}
    out = []
    for (suite, name, model, case), r in list(by.items()):
        if suite != "cabi" or name != "cabi_step":
            continue
        total = by.get(("callgrind", "callgrind_ir_per_step", model, case))
        do_step = by.get(("callgrind", "callgrind_ir_do_step", model, case))
        if total and do_step:
            share = do_step["samples"][0] / total["samples"][0]
            out.append({"suite": "derived", "name": "do_step_alone", "model": model, "case": case,
                        "unit": "ns", "per": "step", "samples": [x * share for x in r["samples"]],
                        "note": f"cabi_step × fmi2DoStep's share of its instructions ({share:.0%})"})
    for (suite, name, model, case), r in list(by.items()):
        step = by.get(("callgrind", "callgrind_ir_per_step", model, case))
        if suite != "callgrind" or name.removeprefix("callgrind_ir_") not in CALL_LOOPS or not step:
            continue
        loop = name.removeprefix("callgrind_ir_")
        out.append({"suite": "derived", "name": f"ir_ratio_{loop}", "model": model, "case": case,
                    "unit": "x", "per": "step Ir", "samples": [r["samples"][0] / step["samples"][0]],
                    "note": f"{name} / callgrind_ir_per_step (instructions of a cabi_step)"})
    for (suite, name, model, case), r in list(by.items()):
        if suite == "cabi" and name == "fmi3_station_step":
            out.append({"suite": "derived", "name": "speedup_fmi3_vs_unsteadyaero", "model": model, "case": case,
                        "unit": "x", "per": "3 µs step", "samples": [UNSTEADYAERO_STEP_NS / x for x in r["samples"]],
                        "note": "3 µs (one UnsteadyAero driver step, issue 13) / fmi3_station_step; goal ≥ 15"})
        ua_ir = by.get(("unsteadyaero", "callgrind_ir_ua_driver_step", "UAMod 4", "deep_stall"))
        if suite == "callgrind" and name == "callgrind_ir_fmi3_station_step" and ua_ir:
            out.append({"suite": "derived", "name": "ir_speedup_fmi3_vs_unsteadyaero", "model": model, "case": case,
                        "unit": "x", "per": "UA step Ir", "samples": [ua_ir["samples"][0] / r["samples"][0]],
                        "note": "Ir of one HGM driver step / callgrind_ir_fmi3_station_step; goal ≥ 15"})
        step = by.get(("callgrind", "callgrind_ir_per_step", model, "deep_stall"))
        if suite == "callgrind" and name == "callgrind_ir_fmi3_station_step" and step:
            out.append({"suite": "derived", "name": "ir_ratio_fmi3_station_step", "model": model, "case": case,
                        "unit": "x", "per": "step Ir", "samples": [r["samples"][0] / step["samples"][0]],
                        "note": "callgrind_ir_fmi3_station_step / callgrind_ir_per_step (FMI 2, one station)"})
    cabi = by.get(("cabi", "cabi_step", "modified", "deep_stall"))
    if cabi:
        fmu_ns = statistics.median(cabi["samples"])
        for host in ("fmpy_loop_cpu", "fmpy_simulate"):
            h = by.get(("fmpy", host, "modified", "deep_stall"))
            if h:
                share_name = "fmu_share_of_fmpy_loop" if host == "fmpy_loop_cpu" else f"fmu_share_of_{host}"
                out.append({"suite": "derived", "name": share_name, "model": "modified",
                            "case": "deep_stall", "unit": "%", "per": "step",
                            "samples": [100.0 * fmu_ns / x for x in h["samples"]],
                            "note": f"median cabi_step ({fmu_ns:.0f} ns, CPU) / {host} per step"})
    return out


def fmt(x, unit):
    if unit in ("Ir", "bytes"):
        return f"{x:,.0f}"
    if unit == "x":
        return f"{x:.2f}"
    return f"{x:,.1f}" if x < 100 else f"{x:,.0f}"


def main(argv=None) -> int:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--dir", default="out/bench", help="folder of the stage results; bench.json is written there")
    p.add_argument("--quick", action="store_true",
                   help="the samples are from scripts/bench --quick: record \"quick\": true")
    args = p.parse_args(argv)
    d = args.dir
    if not os.path.isdir(d):
        p.bad("--dir", f"{d}: no such folder (scripts/bench writes it)")
    rows = load(os.path.join(d, "core.json")) + load(os.path.join(d, "cabi.json")) + load(os.path.join(d, "fmpy.json"))
    rows += callgrind_rows(d)
    rows += callgrind_call_rows(d)
    rows += callgrind_fmi3_rows(d)
    rows += unsteadyaero_rows(d)
    if not rows:  # nothing measured: an empty table would pass for a report
        return fail(p.prog, f"{d}: no benchmark results there (core.json, cabi.json, fmpy.json, callgrind*/, "
                            "unsteadyaero.json: scripts/bench writes them)")
    rows += derived_rows(rows)
    order = {n: i for i, n in enumerate(ORDER)}
    model_order = {"quasi_steady": 0, "petot": 1, "modified": 2}
    rows.sort(key=lambda r: (order.get(r["name"], 99), r["case"] != "attached", model_order.get(r["model"], 3)))

    table = []
    for r in rows:
        med, lo, hi = summary(r["samples"])
        key = (r["suite"], r["name"], r["model"], r["case"])
        target = TARGETS.get(key)
        verdict, met = "", None
        if target:
            met = med >= target[0] if key in AT_LEAST else med <= target[0]
            verdict = f"{target[1]}: {'met' if met else 'MISSED'}"
        table.append(dict(r, median=med, min=lo, max=hi, target=target[1] if target else None, met=met))
        r["_line"] = (f"{r['name']:<37} {r['model']:<13} {r['case']:<20} {fmt(med, r['unit']):>10} "
                      f"{fmt(lo, r['unit']):>10}–{fmt(hi, r['unit']):<10} {r['unit'] + '/' + r['per']:<19} {verdict}")
    print(f"{'benchmark':<37} {'model':<13} {'case':<20} {'median':>10} {'min–max':^21} {'unit':<19} target")
    for r in rows:
        print(r["_line"])

    meta = {
        "quick": bool(args.quick),
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
        "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip(),
        "dirty": bool(subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True).stdout.strip()),
        "machine": platform.machine(),
        "cpu": next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?"),
        "cores": os.cpu_count(),
        "load_average": os.getloadavg(),
    }
    result = {"quick": bool(args.quick), "meta": meta, "results": [{k: v for k, v in r.items() if not k.startswith("_")} for r in table]}
    text = json.dumps(result, indent=1)
    pathlib.Path(d, "bench.json").write_text(text)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    pathlib.Path(d, f"bench-{stamp}.json").write_text(text)
    print(f"\nwritten: {d}/bench.json (and bench-{stamp}.json); load average at the end {meta['load_average']}"
          + ("; quick pass: the figures check that everything runs, they are not for comparison" if args.quick else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
