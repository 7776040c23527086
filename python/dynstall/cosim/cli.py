"""`scripts/aeroelastic`: the paper's aeroelastic case (Laxman & Venkatesan 2007, Section
III.B) as a co-simulation of DynamicStall.fmu and AirfoilSection.fmu.

For one model and centre-of-mass offset it runs the response from rest and a second one with
ϕ(0) = δ, and writes into --out DIR: timeseries.csv, time_histories.png, spectra.png,
phase_planes.png, divergence.png and summary.json. --sweep runs several offsets and prints
a table like the paper's Table 3.

Exit status: 0 the response stayed bounded; 1 it diverged (or a run failed), with the time and
the reason on stderr; 2 a bad argument (one line naming it).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

from ..cli import ArgumentParser, Progress, fail, prog_name
from ..paths import FMU_DIR, REPO
from . import section


class _Lazy:
    """A module imported when first used: --help and the argument checks need neither numpy,
    scipy nor fmpy."""

    def __init__(self, name: str):
        self._name, self._module = name, None

    def __getattr__(self, attr):
        if self._module is None:
            import importlib

            self._module = importlib.import_module(self._name, __package__)
        return getattr(self._module, attr)


ae = _Lazy(".aeroelastic")
an = _Lazy(".analysis")
master = _Lazy(".master")
np = _Lazy("numpy")
PROG = prog_name("dynstall-aeroelastic")
DEFAULT_SWEEP = [0.0, 0.03, 0.04, 0.05]


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--model", default="modified", choices=["quasi_steady", "petot", "modified"],
                   help="DynamicStall's aerodynamic model")
    p.add_argument("--cg-offset", type=float, default=0.0,
                   help="centre of mass aft of the elastic axis, fraction of the chord 2b "
                        f"(|x| < {section.cg_offset_limit():.4f}: the mass matrix must be positive definite)")
    p.add_argument("--mean-speed", type=float, default=None, metavar="V0",
                   help="mean flow speed V0 of V(t) = V0 (1 + 0.4 cos ωt), m/s (> 0; default: the paper's "
                        "113, Section III.B)")
    p.add_argument("--duration", type=float, default=30.0, help="simulated time, s (> 0)")
    p.add_argument("--transient", type=float, default=None,
                   help="time discarded before the response is analysed, s (>= 0; default: min(10, duration/2))")
    p.add_argument("--coupling", default="implicit", choices=["implicit", "explicit", "model-exchange", "monolithic"],
                   help="co-simulation coupling; model-exchange: both FMUs' states in one integrator (scipy "
                        "solve_ivp, the added-mass loop solved with the directional derivatives); or the Rust "
                        "monolithic integrator")
    p.add_argument("--jacobian", default="iqn", choices=["iqn", "fmu", "fmu-plain"],
                   help="implicit coupling: the interface update — IQN-ILS quasi-Newton (iqn), Newton with the "
                        "FMUs' Jacobians from fmi2GetDirectionalDerivative with the structure's step response "
                        "and a secant correction (fmu), or with the feedthrough alone (fmu-plain)")
    p.add_argument("--step", type=float, default=section.STEP_S, help="communication step, s (> 0)")
    p.add_argument("--tolerance", type=float, default=1e-10,
                   help="implicit coupling: interface tolerance, relative (> 0)")
    p.add_argument("--max-iterations", type=int, default=30, help="implicit coupling: iterations per step (>= 1)")
    p.add_argument("--interpolation", default="linear", choices=["linear", "hold"],
                   help="inputs within a step: slopes/means (linear) or held")
    p.add_argument("--perturbation", type=float, default=0.01,
                   help="ϕ(0) of the second trajectory, rad (the paper's δ); 0: none")
    p.add_argument("--plunge-damping", type=float, default=0.0, help="viscous plunge damping, N.s/m (as the AirfoilSection FMU: negative values give a growing response)")
    p.add_argument("--twist-damping", type=float, default=0.0, help="viscous twist damping, N.m.s/rad (negative values give a growing response)")
    p.add_argument("--benettin", action=argparse.BooleanOptionalAction, default=True,
                   help="also the Benettin estimate of the largest exponent (monolithic)")
    p.add_argument("--benettin-transient", type=float, default=50.0, help="Benettin: transient discarded, s (>= 0)")
    p.add_argument("--benettin-averaging", type=float, default=200.0, help="Benettin: averaging time, s (> 0)")
    p.add_argument("--plots", action=argparse.BooleanOptionalAction, default=True, help="write the PNG plots")
    p.add_argument("--out", default="out/aeroelastic", help="output folder")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where DynamicStall.fmu and AirfoilSection.fmu are")
    p.add_argument("--sweep", nargs="*", type=float, default=None, metavar="OFFSET",
                   help="run these offsets (fractions of the chord; none given: 0 0.03 0.04 0.05) "
                        "and print a Table-3-like table")
    return p


def check_cg_offset(p: ArgumentParser, option: str, value: float):
    p.check_finite(option, value)
    if not section.cg_offset_is_definite(value):
        p.bad(option, f"{value:g}: |cg_offset| must be < {section.cg_offset_limit():.6f} (fraction of the chord), "
                      f"else the section's mass matrix (m = {section.MASS_KG:g} kg, I = {section.INERTIA_KGM2:g} "
                      f"kg.m2, b = {section.SEMICHORD_M:g} m) is not positive definite")


def check(p: ArgumentParser, args):
    """Every argument before any work (exit 2 with one line naming the bad one)."""
    if args.mean_speed is not None:
        p.check_positive("--mean-speed", args.mean_speed, "m/s")
    p.check_positive("--duration", args.duration, "s")
    p.check_positive("--step", args.step, "s")
    if args.step > args.duration:
        p.bad("--step", f"{args.step:g} s: longer than --duration {args.duration:g} s")
    if args.transient is not None:
        p.check_positive("--transient", args.transient, "s", allow_zero=True)
    p.check_positive("--tolerance", args.tolerance)
    p.check_at_least("--max-iterations", args.max_iterations, 1)
    if args.jacobian != "iqn" and args.coupling != "implicit":
        p.bad("--jacobian", f"{args.jacobian}: only with --coupling implicit (not {args.coupling})")
    p.check_finite("--perturbation", args.perturbation, "rad")
    p.check_finite("--plunge-damping", args.plunge_damping, "N.s/m")
    p.check_finite("--twist-damping", args.twist_damping, "N.m.s/rad")
    p.check_positive("--benettin-transient", args.benettin_transient, "s", allow_zero=True)
    p.check_positive("--benettin-averaging", args.benettin_averaging, "s")
    if args.sweep is not None:
        for cg in args.sweep:
            check_cg_offset(p, "--sweep", cg)
    else:
        check_cg_offset(p, "--cg-offset", args.cg_offset)
    p.check_output("--out", args.out, folder=True)
    p.arguments_checked()
    fmu_dir = pathlib.Path(args.fmu_dir)
    if args.coupling != "monolithic":
        for name in ("DynamicStall.fmu", "AirfoilSection.fmu"):
            if not (fmu_dir / name).is_file():
                p.bad("--fmu-dir", f"{fmu_dir}: no {name} there (build it with scripts/build-fmu)")


def parse(argv=None):
    p = build_parser()
    args = p.parse_args(argv)
    check(p, args)
    return args


# --------------------------------------------------------------------------- running


def mean_speed(args) -> float:
    """V0 of the flow, m/s: --mean-speed, or the paper's (dynstall.cosim.aeroelastic.VELOCITY_MEAN_MPS)."""
    return ae.VELOCITY_MEAN_MPS if args.mean_speed is None else args.mean_speed


def simulate(args, cg_offset: float, twist_start: float, progress: Progress | None = None) -> dict:
    """One trajectory: columns (t, h, hd, hdd, phi, phid, phidd, CL, CM, ...), and how it ended."""
    n_steps = int(round(args.duration / args.step))
    v0 = mean_speed(args)
    if args.coupling == "monolithic":
        extra = ["--plunge-damping", repr(args.plunge_damping), "--twist-damping", repr(args.twist_damping)]
        m = ae.monolithic(model=args.model, cg_offset=cg_offset, duration=args.duration, step=args.step,
                          twist_start=twist_start, extra_args=extra, velocity_mean=v0)
        s = m.pop("summary")
        cols = {k: v for k, v in m.items()}
        if progress is not None:
            progress.update(n_steps)
        return {"columns": cols, "diverged_at": s["diverged_at_s"], "reason": s["diverged_reason"],
                "iterations": None, "unconverged_steps": 0}
    section = {"plunge_damping": args.plunge_damping, "twist_damping": args.twist_damping}
    if args.coupling == "model-exchange":
        from . import model_exchange as me

        try:
            m = me.run(args.duration, model=args.model, cg_offset=cg_offset, twist_start=twist_start, step=args.step,
                       fmu_dir=args.fmu_dir, section_parameters=section, velocity_mean=v0)
        except me.ModelExchangeError as e:
            raise master.CoSimulationError(str(e)) from None
        if progress is not None:
            progress.update(n_steps)
        return {"columns": m["columns"], "diverged_at": m["diverged_at"], "reason": m["reason"],
                "iterations": None, "unconverged_steps": 0}
    sim = ae.build(model=args.model, cg_offset=cg_offset, coupling=args.coupling, step=args.step,
                   twist_start=twist_start, fmu_dir=args.fmu_dir, tolerance=args.tolerance,
                   max_iterations=args.max_iterations, interpolation=args.interpolation,
                   section_parameters=section, jacobian=args.jacobian, velocity_mean=v0)
    r = sim.run(args.duration, progress=progress.update if progress is not None else None)
    cols = ae.as_columns(r)
    its = np.concatenate([[0], r.iterations]).astype(float) if len(r.time) else np.zeros(0)
    cols["iterations"] = its[: len(r.time)]
    return {"columns": cols, "diverged_at": r.diverged_at, "reason": r.reason, "iterations": r.iterations,
            "unconverged_steps": r.unconverged_steps, "worst_residual": r.worst_residual}


def analyse(cols: dict, transient: float) -> dict:
    """Period, harmonics and means of the response after `transient`."""
    t = cols["t"]
    w = t >= transient
    if w.sum() < 10 or t[-1] - transient < 2 * ae.PERIOD_S:
        return {"period_multiple": None, "period_mismatch": {}, "harmonics": [], "mean_heave_m": None,
                "mean_torsion_rad": None, "window_s": [float(transient), float(t[-1]) if len(t) else None]}
    n, mismatch = an.detect_period(t[w], [cols["h"][w], cols["phi"][w]], [cols["hd"][w], cols["phid"][w]],
                                   ae.PERIOD_S)
    hs = an.harmonics(t[w], {"heave_m": cols["h"][w], "torsion_rad": cols["phi"][w]}, ae.FORCING_HZ, n)
    return {
        "period_multiple": n,
        "period_mismatch": {str(k): v for k, v in mismatch.items()},
        "harmonics": hs,
        "mean_heave_m": float(np.mean(cols["h"][w])),
        "mean_torsion_rad": float(np.mean(cols["phi"][w])),
        "window_s": [float(transient), float(t[-1])],
    }


def lyapunov_two_trajectories(a: dict, b: dict, delta: float) -> dict:
    n = min(len(a["t"]), len(b["t"]))
    if n < 10 or a["t"][n - 1] - a["t"][0] < 3 * ae.PERIOD_S:
        return {}  # too short (e.g. diverged early) for a slope over the mean curve
    t = a["t"][:n]
    out = {}
    for key, name in (("phi", "pitch"), ("h", "heave")):
        r = an.two_trajectory_lyapunov(t, a[key][:n], b[key][:n], delta, ae.PERIOD_S)
        out[name] = r
    return out


def steps_of_case(args) -> int:
    """Communication steps of one case: its trajectories (one, or two with --perturbation)."""
    return int(round(args.duration / args.step)) * (2 if args.perturbation else 1)


def run_case(args, cg_offset: float, out_dir: pathlib.Path, quiet: bool = False,
             progress: Progress | None = None) -> dict:
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.time()
    transient = args.transient if args.transient is not None else min(10.0, args.duration / 2)
    own = progress is None
    if own:
        progress = Progress(steps_of_case(args), f"{PROG}: {100 * cg_offset:g} %", "steps")
    try:
        main = simulate(args, cg_offset, 0.0, progress)
        perturbed = simulate(args, cg_offset, args.perturbation, progress) if args.perturbation else None
    finally:
        if own:
            progress.close()
    cols = main["columns"]
    result = analyse(cols, transient)
    lyap = lyapunov_two_trajectories(cols, perturbed["columns"], args.perturbation) if perturbed else {}
    converge = None
    if lyap and main["diverged_at"] is None and perturbed["diverged_at"] is None:
        converge = bool(lyap["pitch"]["final_ratio"] < 1e-3 and lyap["heave"]["final_ratio"] < 1e-3)
    bounded = main["diverged_at"] is None
    # Periodic: the response repeats after n forcing periods. (The second trajectory can settle
    # on another periodic orbit — coexisting attractors — so convergence is reported apart.)
    periodic = bool(bounded and result["period_multiple"] is not None)
    benettin = None
    if args.benettin and bounded:
        try:
            benettin = ae.benettin(model=args.model, cg_offset=cg_offset, step=args.step,
                                   transient=args.benettin_transient, averaging=args.benettin_averaging,
                                   extra_args=["--plunge-damping", repr(args.plunge_damping),
                                               "--twist-damping", repr(args.twist_damping)],
                                   velocity_mean=mean_speed(args))
        except Exception as e:  # the estimate is an extra; its failure is reported, not fatal
            benettin = {"error": str(e)}
    summary = {
        "model": args.model,
        "cg_offset": cg_offset,
        "mean_speed_mps": mean_speed(args),
        "coupling": args.coupling,
        "jacobian": args.jacobian if args.coupling == "implicit" else None,
        "step_s": args.step,
        "duration_s": args.duration,
        "analysis_window_s": result["window_s"],
        "harmonics": result["harmonics"],
        "period_multiple": result["period_multiple"],
        "period_mismatch": result["period_mismatch"],
        "periodic": periodic,
        "trajectories_converge": converge,
        "lyapunov_per_s": (max(lyap["pitch"]["slope_per_s"], lyap["heave"]["slope_per_s"]) if lyap else None),
        "lyapunov_pitch_per_s": lyap["pitch"]["slope_per_s"] if lyap else None,
        "lyapunov_heave_per_s": lyap["heave"]["slope_per_s"] if lyap else None,
        "lyapunov_fit_window_s": {k: v["fit_window_s"] for k, v in lyap.items()} if lyap else None,
        "final_difference_ratio": {k: v["final_ratio"] for k, v in lyap.items()} if lyap else None,
        "perturbation_rad": args.perturbation or None,
        "lyapunov_benettin_per_s": (benettin or {}).get("lyapunov_per_s"),
        "benettin": benettin,
        "mean_heave_m": result["mean_heave_m"],
        "mean_torsion_rad": result["mean_torsion_rad"],
        "diverged_at_s": main["diverged_at"],
        "diverged_reason": main["reason"],
        "perturbed_diverged_at_s": perturbed["diverged_at"] if perturbed else None,
        "iterations_mean": (float(np.mean(main["iterations"])) if main["iterations"] is not None
                            and len(main["iterations"]) else None),
        "iterations_max": (int(np.max(main["iterations"])) if main["iterations"] is not None
                           and len(main["iterations"]) else None),
        "unconverged_steps": main["unconverged_steps"],
        "runtime_s": None,
    }
    write_csv(out_dir / "timeseries.csv", cols, perturbed["columns"] if perturbed else None)
    if args.plots:
        plot(out_dir, cols, perturbed["columns"] if perturbed else None, summary, lyap, transient)
    summary["runtime_s"] = time.time() - started
    (out_dir / "summary.json").write_text(json.dumps(_finite(summary), indent=2) + "\n")
    if not quiet:
        describe(summary, out_dir)
    return summary


def _finite(x):
    """JSON has no NaN or infinity: they become null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    return x


def write_csv(path: pathlib.Path, cols: dict, perturbed: dict | None):
    names = [k for k in ("t", "h", "hd", "hdd", "phi", "phid", "phidd", "CL", "CM", "lift", "moment",
                         "alpha_eff", "iterations") if k in cols]
    data = [cols[k] for k in names]
    if perturbed is not None:
        n = min(len(cols["t"]), len(perturbed["t"]))
        data = [d[:n] for d in data] + [perturbed["h"][:n], perturbed["phi"][:n]]
        names += ["h_perturbed", "phi_perturbed"]
    np.savetxt(path, np.column_stack(data) if data and len(data[0]) else np.zeros((0, len(names))),
               delimiter=",", header=",".join(names), comments="", fmt="%.10g")


def describe(s: dict, out_dir: pathlib.Path):
    print(f"model {s['model']}, cg_offset {s['cg_offset']:.3f}, mean speed {s['mean_speed_mps']:g} m/s, "
          f"coupling {s['coupling']}, step {s['step_s']} s")
    if s["diverged_at_s"] is not None:
        print(f"  DIVERGED at t = {s['diverged_at_s']:.4f} s: {s['diverged_reason']}")
    per = s["period_multiple"]
    print(f"  periodic: {s['periodic']} (period: {f'{per} forcing period(s)' if per else 'none found up to 8'}),"
          f" trajectories converge: {s['trajectories_converge']}")
    if s["lyapunov_per_s"] is not None:
        print(f"  two-trajectory slopes (paper's method): pitch {s['lyapunov_pitch_per_s']:.3f} /s, "
              f"heave {s['lyapunov_heave_per_s']:.3f} /s")
    if s["lyapunov_benettin_per_s"] is not None:
        print(f"  Benettin largest exponent: {s['lyapunov_benettin_per_s']:.3f} /s")
    if s["iterations_mean"] is not None:
        print(f"  implicit iterations per step: mean {s['iterations_mean']:.2f}, max {s['iterations_max']}, "
              f"unconverged steps {s['unconverged_steps']}")
    print("  freq Hz   heave m   torsion rad")
    for h in s["harmonics"][:30]:
        print(f"  {h['freq_hz']:7.2f}  {h['heave_m']:8.4f}  {h['torsion_rad']:8.4f}")
    print(f"  written: {out_dir}/timeseries.csv, summary.json and the plots (*.png)")


# --------------------------------------------------------------------------- plots


def plot(out_dir: pathlib.Path, cols: dict, perturbed: dict | None, s: dict, lyap: dict, transient: float):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = cols["t"]
    title = f"{s['model']}, x_cg = {100 * s['cg_offset']:.1f} % chord, V0 = {s['mean_speed_mps']:g} m/s, {s['coupling']}"
    fig, ax = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    for a, key, label in zip(ax, ["h", "phi", "CL", "CM"], ["h (m, down)", "ϕ (rad, nose up)", "CL", "CM"]):
        a.plot(t, cols[key], lw=0.7)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t (s)")
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out_dir / "time_histories.png", dpi=110)
    plt.close(fig)

    w = t >= transient
    if w.sum() > 16:
        fig, ax = plt.subplots(2, 1, figsize=(10, 7))
        for a, key, hk, label in zip(ax, ["h", "phi"], ["heave_m", "torsion_rad"], ["heave (m)", "torsion (rad)"]):
            f, amp = an.amplitude_spectrum(t[w], cols[key][w])
            a.plot(f, amp, lw=0.8, label="FFT (Hann)")
            hs = s["harmonics"]
            if hs:
                a.plot([h["freq_hz"] for h in hs], [h[hk] for h in hs], "o", ms=4, mfc="none",
                       label="harmonic fit" if s["period_multiple"] else "peaks")
            a.set_xlim(0, 22)
            a.set_ylabel(f"amplitude, {label}")
            a.grid(alpha=0.3)
            a.legend()
        ax[0].set_title(f"single-sided amplitude spectra, t ≥ {transient:g} s — {title}")
        ax[1].set_xlabel("frequency (Hz)")
        fig.tight_layout()
        fig.savefig(out_dir / "spectra.png", dpi=110)
        plt.close(fig)

        fig, ax = plt.subplots(1, 2, figsize=(11, 5))
        ax[0].plot(cols["h"][w], cols["hd"][w], lw=0.5)
        ax[0].set_xlabel("h (m)")
        ax[0].set_ylabel(r"$\dot{h}$ (m/s)")
        ax[1].plot(cols["phi"][w], cols["phid"][w], lw=0.5)
        ax[1].set_xlabel(r"$\phi$ (rad)")
        ax[1].set_ylabel(r"$\dot{\phi}$ (rad/s)")
        for a in ax:
            a.grid(alpha=0.3)
        fig.suptitle(f"phase planes, t ≥ {transient:g} s — {title}")
        fig.tight_layout()
        fig.savefig(out_dir / "phase_planes.png", dpi=110)
        plt.close(fig)

    if lyap:
        n = min(len(t), len(perturbed["t"]))
        fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        for a, name, sym in zip(ax, ["pitch", "heave"], ["ϕ", "h"]):
            r = lyap[name]
            a.plot(t[:n], r["ln_ratio"], lw=0.4, color="0.6", label=f"ln|Δ{sym}/δ|")
            a.plot(t[:n], r["mean_curve"], lw=1.2, label="mean over one forcing period")
            w0, w1 = r["fit_window_s"]
            m = (t[:n] >= w0) & (t[:n] <= w1)
            if m.sum() >= 2:
                c = np.polyfit(t[:n][m], r["mean_curve"][m], 1)
                a.plot(t[:n][m], np.polyval(c, t[:n][m]), "k--", lw=1.2,
                       label=f"slope {r['slope_per_s']:.3f} /s on [{w0:.1f}, {w1:.1f}] s")
            a.set_ylabel(f"ln|Δ{sym}/δ|")
            a.grid(alpha=0.3)
            a.legend(loc="lower right")
        ax[0].set_title(f"divergence of two trajectories, ϕ(0) = 0 and {s['perturbation_rad']} rad — {title}")
        ax[1].set_xlabel("t (s)")
        fig.tight_layout()
        fig.savefig(out_dir / "divergence.png", dpi=110)
        plt.close(fig)


# --------------------------------------------------------------------------- sweep


def table(summaries: list[dict]) -> str:
    """A table like the paper's Table 3: frequency rows, heave and torsion per offset."""
    rows: dict[float, dict] = {}
    for k, s in enumerate(summaries):
        for h in s["harmonics"]:
            f = round(h["freq_hz"], 2)
            rows.setdefault(f, {})[k] = (h["heave_m"], h["torsion_rad"])
    offs = [f"{100 * s['cg_offset']:g}%" for s in summaries]
    head = "freq Hz | " + " ".join(f"{o:>7}" for o in offs) + " | " + " ".join(f"{o:>7}" for o in offs)
    lines = ["         heave (m)" + " " * max(0, 8 * len(offs) - 16) + "    torsion (rad)", head,
             "-" * len(head)]
    for f in sorted(rows):
        cells_h = [f"{rows[f][k][0]:7.3f}" if k in rows[f] else "      —" for k in range(len(summaries))]
        cells_t = [f"{rows[f][k][1]:7.3f}" if k in rows[f] else "      —" for k in range(len(summaries))]
        lines.append(f"{f:7.2f} | " + " ".join(cells_h) + " | " + " ".join(cells_t))
    lines.append("")
    for s in summaries:
        lyap = s["lyapunov_benettin_per_s"]
        lines.append(
            f"{100 * s['cg_offset']:g}%: periodic {s['periodic']}, period {s['period_multiple']}, "
            f"two-trajectory slope pitch {fmt(s['lyapunov_pitch_per_s'])} heave {fmt(s['lyapunov_heave_per_s'])} /s, "
            f"Benettin {fmt(lyap)} /s, diverged at {s['diverged_at_s']}")
    return "\n".join(lines)


def fmt(x):
    return "—" if x is None else f"{x:.3f}"


def diverged_line(s: dict) -> str:
    return (f"model {s['model']}, cg_offset {s['cg_offset']:g}: DIVERGED at t = {s['diverged_at_s']:.4f} s: "
            f"{s['diverged_reason']}")


def main(argv=None) -> int:
    args = parse(argv)
    out = pathlib.Path(args.out)
    try:
        if args.sweep is not None:
            offsets = args.sweep or DEFAULT_SWEEP
            summaries = []
            with Progress(steps_of_case(args) * len(offsets), f"{PROG}: sweep of {len(offsets)} offsets",
                          "steps") as progress:
                for cg in offsets:
                    progress.note(f"{100 * cg:g} %")
                    s = run_case(args, cg, out / f"cg_{cg:.3f}", quiet=True, progress=progress)
                    summaries.append(s)
                    if not progress.interactive:
                        print(f"offset {100 * cg:g} %: done in {s['runtime_s']:.1f} s", file=sys.stderr)
            text = table(summaries)
            (out / "table3.txt").write_text(text + "\n")
            print(text)
            print(f"\nwritten: {out}/cg_*/ and {out}/table3.txt")
            diverged = [s for s in summaries if s["diverged_at_s"] is not None]
            if diverged:
                return fail(PROG, "\n".join(diverged_line(s) for s in diverged))
            return 0
        s = run_case(args, args.cg_offset, out)
    except master.CoSimulationError as e:  # a set-up the FMUs refused: not a divergence
        return fail(PROG, f"the co-simulation could not start: {e}")
    except Exception as e:  # e.g. the monolithic integrator failed
        return fail(PROG, f"the run failed: {type(e).__name__}: {e}")
    if s["diverged_at_s"] is not None:
        return fail(PROG, diverged_line(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
