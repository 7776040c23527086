"""`scripts/cosim-libcosim`: the SSP package of the aeroelastic case (target/ssp/Aeroelastic.ssp)
run in libcosim, the Open Simulation Platform's co-simulation library (libcosimpy), a master
this repository did not write; prints the heave and torsion harmonics and writes
timeseries.csv and summary.json into --out.

libcosim reads the system, the parameter bindings and its fixed-step algorithm (step 0.00314 s,
the OSP annotation of the DefaultExperiment) from the package. Its fixed-step algorithm is of
Jacobi type: every FMU steps from the inputs set at t, the outputs are read right after the
step and only then passed on; inputs are held over a step (no fmi2SetRealInputDerivatives).
--cg-offset sets AirfoilSection's cg_offset as an initial value on top of the package's
binding (0 %), as a user of libcosim would. --log-level sets libcosim's own log level
(trace: every FMI call the FMUs log, and libcosim's own messages; libcosim writes its log to
standard output).

Exit status: 0 the run completed bounded; 1 it failed (an FMU error, libcosim's message on
stderr) or diverged (|h| > 50 b or |ϕ| > 1 rad); 2 a bad argument.
"""

from __future__ import annotations

import json
import math
import os
import pathlib

from ..cli import ArgumentParser, Progress, fail, prog_name
from ..cosim import section as sec
from .package import DEFAULT_SSP, STEP_S

PROG = prog_name("dynstall-cosim-libcosim")

LEVELS = ("trace", "debug", "info", "warning", "error", "fatal")


def columns() -> dict:
    """Recorded "component.variable" -> column name: those of dynstall.cosim.aeroelastic (the
    project's runs of the case) and the section's static unbalance (to see the cg offset set)."""
    from ..cosim.aeroelastic import COLUMNS

    return {**COLUMNS, "section.static_unbalance": "static_unbalance"}


def limits() -> dict:
    """The divergence bounds of dynstall.cosim.aeroelastic (|h| > 50 b, |ϕ| > 1 rad)."""
    from ..cosim import aeroelastic as ae

    return {"section.plunge": ae.PLUNGE_LIMIT_M, "section.twist": ae.TWIST_LIMIT_RAD}


class LibcosimError(Exception):
    """libcosim refused the package or a step failed (its message)."""


def set_log_level(level: str):
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(getattr(CosimLogLevel, level.upper()))


def run(ssp: os.PathLike | str = DEFAULT_SSP, duration: float = 40.0, cg_offset: float | None = None,
        step: float | None = None, progress=None, log_level: str | None = "warning") -> dict:
    """Runs the package for `duration` s; returns {"t": times, column: values, ...,
    "diverged_at": t or None, "reason": str or None}. `step` (s) overrides the package's
    algorithm (rounded to libcosim's nanoseconds); `cg_offset` the section's binding;
    `log_level` libcosim's output level (None: leave it as it is)."""
    import numpy as np
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    if log_level is not None:
        set_log_level(log_level)
    ssp = str(pathlib.Path(ssp).resolve())
    try:
        if step is None:
            ex = CosimExecution.from_ssp_file(ssp)
            step = STEP_S
        else:
            ex = CosimExecution.from_ssp_file(ssp, step_size=int(round(step * 1e9)))
    except AssertionError as e:
        raise LibcosimError(f"libcosim cannot load {ssp}: {e}") from None
    slaves = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {}
    for name, index in slaves.items():
        refs[name] = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    reads = {}
    cols = columns()
    bound = limits()
    for ref, col in cols.items():
        comp, var = ref.split(".", 1)
        if comp not in refs or var not in refs[comp]:
            raise LibcosimError(f"{ref}: not a variable libcosim knows in {ssp}")
        reads.setdefault(comp, []).append((col, refs[comp][var]))
    if cg_offset is not None:
        ex.real_initial_value(slaves["section"], refs["section"]["cg_offset"], float(cg_offset))
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    n_steps = int(round(duration / step))
    rows = {col: [] for col in cols.values()}
    times = []
    diverged_at, reason = None, None

    def record(t):
        for comp, pairs in reads.items():
            vals = observer.last_real_values(slaves[comp], [vr for _, vr in pairs])
            for (col, _), x in zip(pairs, vals):
                rows[col].append(x)
        times.append(t)

    for k in range(n_steps):
        t = (k + 1) * step
        if not ex.step(1):
            from libcosimpy._internal import get_last_error_message

            diverged_at, reason = t - step, f"libcosim: the step from t = {t - step:.6g} s failed: " \
                                            f"{get_last_error_message()}"
            break
        record(t)
        h, phi = rows["h"][-1], rows["phi"][-1]
        if not (math.isfinite(h) and math.isfinite(phi)) or abs(h) > bound["section.plunge"] \
                or abs(phi) > bound["section.twist"]:
            diverged_at, reason = t, f"h = {h:.6g} m, phi = {phi:.6g} rad at t = {t:.6g} s"
            break
        if progress is not None:
            progress(1)
    out = {"t": np.asarray(times)}
    out.update({col: np.asarray(v) for col, v in rows.items()})
    out["diverged_at"], out["reason"] = diverged_at, reason
    return out


# --------------------------------------------------------------------------- the project's master


def reference(duration: float = 40.0, cg_offset: float = 0.0, exchange: str = "jacobi", step: float = STEP_S,
              fmu_dir: os.PathLike | str | None = None, progress=None) -> dict:
    """The same three FMUs, parameters and connections (dynstall.ssp.package) in the project's
    master (dynstall.cosim.master, explicit coupling, inputs held over a step: no input
    derivatives, as libcosim gives none), with its columns.

    exchange = "gauss-seidel": the master's explicit coupling as it is (after the step the inputs
    are set FMU by FMU in the order signals, aero, section, each from the outputs as they are
    then — through the direct feedthrough an FMU later in the order sees the inputs just set).
    exchange = "jacobi": libcosim's — every output read right after the step, then every input
    set (`_JacobiCoSimulation`)."""
    from ..cosim import master as m
    from ..paths import FMU_DIR
    from .package import COMPONENTS, CONNECTIONS, parameters

    if exchange not in ("jacobi", "gauss-seidel"):
        raise ValueError(f"exchange {exchange!r}: 'jacobi' or 'gauss-seidel'")
    fmu_dir = pathlib.Path(fmu_dir or FMU_DIR)
    values = parameters(cg_offset)
    fmus = [m.Fmu(name, str(fmu_dir / file), values[name]) for name, file in COMPONENTS.items()]
    conns = [m.connect(f"{b}.{bc}", f"{a}.{ac}", within_step="hold") for a, ac, b, bc in CONNECTIONS]
    cls = _jacobi_class() if exchange == "jacobi" else m.CoSimulation
    cols = columns()
    sim = cls(fmus, conns, step, coupling="explicit", interpolation="hold", order=list(COMPONENTS),
              record=list(cols), limits=limits())
    r = sim.run(duration, progress=progress)
    out = {"t": r.time[1:]}  # from the end of the first step, as libcosim's observer records
    out.update({cols[ref]: v[1:] for ref, v in r.values.items()})
    out["diverged_at"], out["reason"] = r.diverged_at, r.reason
    return out


def _jacobi_class():
    from ..cosim.master import CoSimulation

    class _JacobiCoSimulation(CoSimulation):
        """The explicit coupling with libcosim's exchange: step every FMU, read every output,
        then set every input (fixed_step_algorithm: do_step on all, then transfer)."""

        def _explicit_step(self, t, u_now, u_before):
            self._step_all(t)
            end = self._evaluate(t + self.step)
            self._set_all(t + self.step, end)
            self.sweeps += 1
            return end, 1, 0.0

    return _JacobiCoSimulation


# --------------------------------------------------------------------------- command line


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--ssp", default=str(DEFAULT_SSP), help="the SSP package (scripts/build-ssp writes it)")
    p.add_argument("--duration", type=float, default=40.0, help="simulated time, s (> 0)")
    p.add_argument("--transient", type=float, default=None,
                   help="time discarded before the harmonics, s (>= 0, < duration; default: min(10, duration/2))")
    p.add_argument("--cg-offset", type=float, default=None,
                   help="AirfoilSection's cg_offset (fraction of the chord) set over the package's binding; "
                        "default: the package's (0)")
    p.add_argument("--step", type=float, default=None,
                   help="communication step, s (> 0), over the package's fixed-step algorithm (0.00314 s)")
    p.add_argument("--log-level", default="warning", choices=LEVELS,
                   help="libcosim's output level (its log goes to standard output)")
    p.add_argument("--compare", action="store_true",
                   help="also run the same FMUs in the project's master (explicit, inputs held) with libcosim's "
                        "Jacobi exchange and with its own Gauss-Seidel one, and print the harmonics side by side")
    p.add_argument("--out", default="out/libcosim", help="output folder (timeseries.csv, summary.json)")
    return p


def check(p: ArgumentParser, args):
    p.check_positive("--duration", args.duration, "s")
    if args.transient is None:
        args.transient = min(10.0, args.duration / 2)
    p.check_positive("--transient", args.transient, "s", allow_zero=True)
    if args.transient >= args.duration:
        p.bad("--transient", f"{args.transient:g} s: not shorter than --duration {args.duration:g} s")
    if args.step is not None:
        p.check_positive("--step", args.step, "s")
        if args.step > args.duration:
            p.bad("--step", f"{args.step:g} s: longer than --duration {args.duration:g} s")
        if abs(args.step * 1e9 - round(args.step * 1e9)) > 1e-6 * args.step * 1e9:
            p.bad("--step", f"{args.step!r} s: libcosim counts time in whole nanoseconds")
    if args.cg_offset is not None:
        p.check_finite("--cg-offset", args.cg_offset)
        if not sec.cg_offset_is_definite(args.cg_offset):
            p.bad("--cg-offset", f"{args.cg_offset:g}: |cg_offset| must be < {sec.cg_offset_limit():.6f} "
                                 "(the section's mass matrix must be positive definite)")
    p.check_output("--out", args.out, folder=True)
    p.arguments_checked()
    if not pathlib.Path(args.ssp).is_file():
        p.bad("--ssp", f"{args.ssp}: no such file (build it with scripts/build-ssp)")


def _write_csv(path: pathlib.Path, cols: dict):
    import numpy as np

    names = ["t"] + list(columns().values())
    np.savetxt(path, np.column_stack([cols[n] for n in names]) if len(cols["t"]) else np.zeros((0, len(names))),
               delimiter=",", header=",".join(names), comments="", fmt="%.10g")


def main(argv=None) -> int:
    from ..cosim.cli import analyse

    p = build_parser()
    args = p.parse_args(argv)
    check(p, args)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    step = args.step or STEP_S
    n = int(round(args.duration / step))
    runs = [("libcosim", None)] + ([("master-jacobi", "jacobi"), ("master-gauss-seidel", "gauss-seidel")]
                                   if args.compare else [])
    results = {}
    with Progress(n * len(runs), f"{p.prog}", "steps") as bar:
        for name, exchange in runs:
            try:
                if exchange is None:
                    cols = run(args.ssp, args.duration, args.cg_offset, args.step, progress=bar.update,
                               log_level=args.log_level)
                else:
                    cols = reference(args.duration, args.cg_offset or 0.0, exchange, step, progress=bar.update)
            except LibcosimError as e:
                return fail(p.prog, str(e))
            results[name] = cols
    summary = {"ssp": str(args.ssp), "duration_s": args.duration, "step_s": step, "cg_offset": args.cg_offset,
               "transient_s": args.transient}
    for name, cols in results.items():
        a = analyse(cols, args.transient)
        summary[name] = {"diverged_at_s": cols["diverged_at"], "diverged_reason": cols["reason"],
                         "period_multiple": a["period_multiple"], "harmonics": a["harmonics"],
                         "mean_heave_m": a["mean_heave_m"], "mean_torsion_rad": a["mean_torsion_rad"]}
    _write_csv(out / "timeseries.csv", results["libcosim"])
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    cg = args.cg_offset if args.cg_offset is not None else 0.0
    print(f"libcosim, {args.ssp}, cg_offset {cg:g}, step {step:g} s, {args.duration:g} s "
          f"(harmonics after {args.transient:g} s)")
    for name in results:
        s = summary[name]
        per = s["period_multiple"]
        state = f"diverged at {s['diverged_at_s']:.4f} s: {s['diverged_reason']}" if s["diverged_at_s"] is not None \
            else f"period {per} forcing period(s)" if per else "no period up to 8 (spectral peaks)"
        print(f"  {name}: {state}")
    print("  " + " | ".join(f"{name:>28}" for name in results))
    print("  " + " | ".join(f"{'f Hz':>6} {'heave m':>9} {'torsion rad':>11}" for _ in results))
    rows = max(len(summary[n]["harmonics"]) for n in results)
    for i in range(min(rows, 30)):
        cells = []
        for name in results:
            hs = summary[name]["harmonics"]
            cells.append(f"{hs[i]['freq_hz']:6.2f} {hs[i]['heave_m']:9.4f} {hs[i]['torsion_rad']:11.4f}"
                         if i < len(hs) else " " * 28)
        print("  " + " | ".join(cells))
    print(f"  {out / 'timeseries.csv'}, {out / 'summary.json'}")
    if results["libcosim"]["diverged_at"] is not None:
        return fail(p.prog, f"the libcosim run diverged: {results['libcosim']['reason']}")
    return 0
