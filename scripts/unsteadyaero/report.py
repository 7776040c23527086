"""Summarizes the runs of scripts/bench-unsteadyaero into one JSON and a short table.

Per step = (value at 2M steps - value at M steps) / M, so start-up, parsing and the airfoil
pre-processing cancel. Reads the run folder the script wrote: callgrind_annotate listings
(m<UAMod>-<steps>.<memset>.{self,incl}.txt), /usr/bin/time outputs (m<UAMod>-<steps>.time<r>),
and bench_cabi's JSON (fmu.json) when the FMU was run beside. Standard library only.
"""
import argparse
import json
import re
import statistics
import sys
from pathlib import Path

PROG = "scripts/bench-unsteadyaero"
LINE = re.compile(r"^\s*([\d,]+)\s+\([^)]*\)\s+(\S.*?)(?:\s+\[(.*)\])?\s*$")
MODEL_NAMES = {0: "none (steady)", 2: "Gonzalez (B-L variant)", 3: "Minnema/Pierce (B-L variant)",
               4: "HGM (continuous Hansen-Gaunaa-Madsen)", 5: "HGM with vortex", 6: "Oye",
               7: "Boeing-Vertol", 8: "HGM-360"}
# inclusive costs reported per step: what one UA update is, and what the driver adds
INCLUSIVE = {
    "UA_UpdateStates": "__unsteadyaero_MOD_ua_updatestates",
    "UA_CalcOutput": "__unsteadyaero_MOD_ua_calcoutput",
    "setUAinputsAlphaSim (driver: the prescribed motion)": "__ua_dvr_subs_MOD_setuainputsalphasim",
    "Dvr_WriteOutputs (driver: stores the output line)": "__ua_dvr_subs_MOD_dvr_writeoutputs",
    "Dvr_EndSim (driver: writes the .outb file)": "__ua_dvr_subs_MOD_dvr_endsim",
}


def pretty(name):
    """'./dir/file.c:func' or '???:__mod_MOD_sub' -> 'func' / 'mod::sub'."""
    func = name.split(":", 1)[1] if ":" in name else name
    m = re.match(r"^__(\w+?)_MOD_(\w+)((?:\.\w+)*)$", func)  # gfortran's module procedures, .constprop.0 kept
    return f"{m.group(1)}::{m.group(2)}{m.group(3)}" if m else func


def read_listing(path):
    """{function: Ir} and the program total of one callgrind_annotate listing."""
    costs, total = {}, None
    for line in Path(path).read_text(errors="replace").splitlines():
        m = LINE.match(line)
        if not m:
            continue
        ir, name = int(m.group(1).replace(",", "")), m.group(2)
        if name == "PROGRAM TOTALS":
            total = ir
        else:
            key = f"{pretty(name)} [{Path(m.group(3)).name}]" if m.group(3) else pretty(name)
            costs[key] = costs.get(key, 0) + ir
            costs.setdefault("raw:" + name.split(":", 1)[-1], 0)
            costs["raw:" + name.split(":", 1)[-1]] += ir
    if total is None:
        raise SystemExit(f"{PROG}: no PROGRAM TOTALS in {path}")
    return costs, total


def per_step(run, model, m_steps, memset, kind):
    (c1, t1), (c2, t2) = (read_listing(run / f"m{model}-{n}.{memset}.{kind}.txt") for n in (m_steps, 2 * m_steps))
    diff = {k: (c2.get(k, 0) - c1.get(k, 0)) / m_steps for k in set(c1) | set(c2)}
    return diff, t1, t2


def callgrind_block(run, model, m_steps):
    out = {}
    for memset in ("vector", "default"):
        self_diff, t1, t2 = per_step(run, model, m_steps, memset, "self")
        incl_diff, _, _ = per_step(run, model, m_steps, memset, "incl")
        step = (t2 - t1) / m_steps
        top = sorted(((k, v) for k, v in self_diff.items() if not k.startswith("raw:")), key=lambda kv: -kv[1])[:15]
        out[memset] = {
            "ir_total": {str(m_steps): t1, str(2 * m_steps): t2},
            "ir_per_step": round(step, 1),
            "inclusive_ir_per_step": {label: round(incl_diff.get("raw:" + sym, 0.0), 1) for label, sym in INCLUSIVE.items()},
            "top15_self_ir_per_step": [{"function": k, "ir_per_step": round(v, 1), "share": round(v / step, 4)} for k, v in top],
        }
    return out


def time_block(run, model, steps, repeats):
    med = {}
    raw = {}
    for n in (steps, 2 * steps):
        rows = [list(map(float, (run / f"m{model}-{n}.time{r}").read_text().split()[:3])) for r in range(1, repeats + 1)]
        raw[str(n)] = [{"user_s": u, "sys_s": s, "wall_s": w} for u, s, w in rows]
        med[n] = {"user_s": statistics.median(r[0] for r in rows),
                  "cpu_s": statistics.median(r[0] + r[1] for r in rows),
                  "wall_s": statistics.median(r[2] for r in rows)}
    us = {f"{k.replace('_s', '')}_us_per_step": round((med[2 * steps][k] - med[steps][k]) / steps * 1e6, 3)
          for k in ("user_s", "cpu_s", "wall_s")}
    return {"medians": {str(n): v for n, v in med.items()}, "runs": raw, **us}


def fmu_block(path):
    if not path.exists():
        return None
    rows = json.loads(path.read_text())["results"]
    keep = {}
    for r in rows:
        if r["name"] in ("fmi3_station_step", "cabi_step_beside_fmi3"):
            keep[f'{r["name"]} {r["case"]}'] = {"median_ns": round(statistics.median(r["samples"]), 1),
                                               "min_ns": min(r["samples"]), "max_ns": max(r["samples"])}
    return {"command": "bench_cabi --fmi3-only --repeats 11 --sample-ms 20 (thread CPU time)", "rows": keep}


def rounds_block(run, model, steps, repeats):
    """The ratio of the driver's step to the FMU's station-step, one per repeat: the driver's
    user time per step from that repeat's N and 2N runs, over the medians of the FMU run made
    right after them (thread CPU time). None without the FMU runs."""
    rounds = []
    for r in range(1, repeats + 1):
        path = run / f"fmu-m{model}-r{r}.json"
        if not path.exists():
            return None
        user = {n: float((run / f"m{model}-{n}.time{r}").read_text().split()[0]) for n in (steps, 2 * steps)}
        driver_ns = (user[2 * steps] - user[steps]) / steps * 1e9
        fmu = {f'{row["name"]} {row["case"]}': statistics.median(row["samples"])
               for row in json.loads(path.read_text())["results"]
               if row["name"] in ("fmi3_station_step", "cabi_step_beside_fmi3")}
        rounds.append({"repeat": r, "driver_ns_per_step": round(driver_ns, 1),
                       "fmu_median_ns": {k: round(v, 1) for k, v in fmu.items()},
                       "ratio": {k: round(driver_ns / v, 2) for k, v in fmu.items()}})
    ratios = {k: [x["ratio"][k] for x in rounds] for k in rounds[0]["ratio"]}
    summary = {k: {"median": round(statistics.median(v), 2), "min": min(v), "max": max(v)} for k, v in ratios.items()}
    return {"command": "bench_cabi --fmi3-only --repeats 3 --sample-ms 20, after each repeat's driver runs",
            "ratio_driver_step_over": summary, "repeats": rounds}


def main():
    ap = argparse.ArgumentParser(prog=PROG + " (report.py)")
    for name in ("run", "models", "commit", "compiler", "flags", "driver", "uptime-before", "uptime-after", "json"):
        ap.add_argument("--" + name, required=True)
    for name in ("steps", "callgrind-steps", "repeats", "callgrind"):
        ap.add_argument("--" + name, type=int, required=True)
    a = ap.parse_args()
    run = Path(a.run)
    result = {
        "what": "one time step of OpenFAST's unsteadyaero_driver (SimMod=1 pitch oscillation, one UA update per step)",
        "case": {"airfoil": "NACA 0012, the FMU's Appendix I polar at M = 0.3 (naca0012_M0.3.csv), UA coefficients computed by OpenFAST",
                 "mean_deg": 15.0, "amplitude_deg": 10.0, "k": 0.1, "mach": 0.3, "chord_m": 0.4, "U_mps": 99.0,
                 "steps_per_cycle": 40, "dt_s": round(1 / (40 * 7.87816968304882), 7),
                 "integration": "ABM4 (hard-wired in the driver; RK4 for the first steps)",
                 "outputs": "the driver's only option: every UA output channel stored per step, one .outb written at the end (both in the per-step figure)"},
        "openfast_commit": a.commit,
        "compiler": a.compiler,
        "fortran_flags": a.flags,
        "driver": a.driver,
        "per_step_method": "difference between runs of 2N and N steps, divided by N",
        "uptime_before": a.uptime_before.strip(),
        "uptime_after": a.uptime_after.strip(),
        "models": {},
    }
    for model in (int(m) for m in a.models.split(",")):
        block = {"UAMod": model, "name": MODEL_NAMES.get(model, "?")}
        if a.callgrind:
            block["callgrind"] = {"steps": [a.callgrind_steps, 2 * a.callgrind_steps], **callgrind_block(run, model, a.callgrind_steps)}
            block["ir_per_step"] = block["callgrind"]["vector"]["ir_per_step"]
        block["time"] = {"steps": [a.steps, 2 * a.steps], "repeats": a.repeats, **time_block(run, model, a.steps, a.repeats)}
        side = rounds_block(run, model, a.steps, a.repeats)
        if side:
            block["side_by_side"] = side
        result["models"][str(model)] = block
    fmu = fmu_block(run / "fmu.json")
    if fmu:
        result["fmu_beside"] = fmu
    Path(a.json).write_text(json.dumps(result, indent=2) + "\n")

    print(f"OpenFAST {a.commit}, {a.compiler}, flags: {a.flags}")
    for block in result["models"].values():
        print(f"UAMod {block['UAMod']} ({block['name']}):")
        if "callgrind" in block:
            cg = block["callgrind"]
            incl = cg["vector"]["inclusive_ir_per_step"]
            print(f"  Ir per step {cg['vector']['ir_per_step']:,.0f} (glibc default memset, rep stosb counted per byte: {cg['default']['ir_per_step']:,.0f})")
            print("  of which (inclusive): " + "; ".join(f"{k.split(' ')[0]} {v:,.0f}" for k, v in incl.items()))
            print("  top functions (self Ir per step): " + "; ".join(f"{t['function']} {t['ir_per_step']:,.0f}" for t in cg["vector"]["top15_self_ir_per_step"][:6]))
        t = block["time"]
        print(f"  time per step: user {t['user_us_per_step']:.3f} us, user+sys {t['cpu_us_per_step']:.3f} us, wall {t['wall_us_per_step']:.3f} us (medians of {t['repeats']})")
        if "side_by_side" in block:
            print("  the driver's step / the FMU's, per repeat (median, min-max of " + str(a.repeats) + "): " + "; ".join(
                f"{k.replace('fmi3_station_step deep_stall ', '').replace('cabi_step_beside_fmi3 deep_stall', 'FMI 2 step')} "
                f"{v['median']:.1f}x ({v['min']:.1f}-{v['max']:.1f})"
                for k, v in block["side_by_side"]["ratio_driver_step_over"].items()))
        span = t["medians"][str(2 * a.steps)]["user_s"] - t["medians"][str(a.steps)]["user_s"]
        if span < 0.2:
            print(f"  warning: the timed difference is {span:.2f} s, against /usr/bin/time's 0.01 s resolution: use more --steps")
    if fmu:
        print("FMU beside: " + "; ".join(f"{k} {v['median_ns']:.0f} ns" for k, v in fmu["rows"].items()))
    print(f"uptime before: {result['uptime_before']}\nuptime after:  {result['uptime_after']}\nJSON: {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
