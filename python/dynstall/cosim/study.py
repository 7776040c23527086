"""The measurements behind docs/aeroelastic.md, one subcommand each:

  coupling   3.63 Hz amplitudes: implicit and explicit co-simulation vs the monolithic RK4
             (at the paper's step and at 1/8 of it), 0 % and 3 %, both models
  steps      7 % and 8 %: the paper's plain RK4 and the stability-substepped RK4 at the
             paper's step, halved and quartered (bounded? statistics)
  route      the modified model from 3 % to 5 % (monolithic): period and Benettin exponent
  jacobian   the implicit coupling's interface update (IQN-ILS, Newton with the FMUs'
             feedthrough Jacobians with and without the step response and secant correction)
             and the Model Exchange mode: iterations per step and errors vs the monolithic RK4,
             modified model, 0 % and 3 %, the paper's step
  lyapunov   5 %: Benettin's estimate against the step and the averaging time, and the
             paper's two-trajectory slope against its fit window (co-simulation)

Run: .venv/bin/dynstall-aeroelastic-study SUBCOMMAND (after scripts/setup-venv; needs the FMUs and
target/release/aeroelastic-monolithic, which scripts/aeroelastic builds). Each takes minutes: a
progress bar counts its runs (monolithic integrations, co-simulations, Benettin estimates).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import aeroelastic as ae
from . import analysis as an

F = ae.FORCING_HZ
T = ae.PERIOD_S


def first_harmonic(c, transient):
    w = c["t"] >= transient
    _, ah, _ = an.harmonic_fit(c["t"][w], c["h"][w], [F, 2 * F, 3 * F])
    _, ap, _ = an.harmonic_fit(c["t"][w], c["phi"][w], [F, 2 * F, 3 * F])
    return ah, ap


def coupling(bar, duration=20.0, transient=10.0):
    print(f"3.63 Hz (and 7.26 Hz) amplitudes over t in [{transient}, {duration}] s, step {ae.STEP_S} s\n")
    for model in ("modified", "quasi_steady"):
        for cg in (0.0, 0.03):
            ref = ae.monolithic(model=model, cg_offset=cg, duration=duration, step=ae.STEP_S / 8,
                                extra_args=["--every", "8"])
            bar.update()
            rh, rp = first_harmonic(ref, transient)
            rows = [("monolithic, step/8 (reference)", rh, rp, None)]
            m = ae.monolithic(model=model, cg_offset=cg, duration=duration)
            bar.update()
            rows.append(("monolithic, step", *first_harmonic(m, transient), None))
            for coupling_, step in (("implicit", ae.STEP_S), ("explicit", ae.STEP_S),
                                    ("implicit", ae.STEP_S / 2), ("explicit", ae.STEP_S / 2)):
                t0 = time.time()
                r = ae.run(duration, model=model, cg_offset=cg, coupling=coupling_, step=step)
                el = time.time() - t0
                bar.update()
                label = f"{coupling_} co-simulation" + (", step/2" if step < ae.STEP_S else "")
                rows.append((label, *first_harmonic(ae.as_columns(r), transient),
                             (r.iterations.mean(), r.iterations.max(), r.unconverged_steps, el)))
            print(f"{model}, {100 * cg:g} %:")
            for name, ah, ap, info in rows:
                extra = "" if info is None else (f"  iterations/step {info[0]:.2f} (max {info[1]}, unconverged "
                                                 f"{info[2]}), {info[3]:.1f} s wall")
                print(f"  {name:32} h1 {ah[0]:.5f} ({ah[0] / rh[0] - 1:+.2e})  phi1 {ap[0]:.5f} "
                      f"({ap[0] / rp[0] - 1:+.2e})  h2 {ah[1]:.5f} ({ah[1] / rh[1] - 1:+.2e})  phi2 {ap[1]:.5f} "
                      f"({ap[1] / rp[1] - 1:+.2e}){extra}")
            print()


def steps(bar, duration=200.0):
    print(f"monolithic RK4, modified model, {duration:g} s; statistics over t >= 20 s\n")
    for cg in (0.06, 0.07, 0.08):
        for label, step, plain in (("0.00314 plain (paper)", ae.STEP_S, True),
                                   ("0.00157 plain", ae.STEP_S / 2, True),
                                   ("0.000785 plain", ae.STEP_S / 4, True),
                                   ("0.00314 substepped", ae.STEP_S, False),
                                   ("0.00157 substepped", ae.STEP_S / 2, False),
                                   ("0.000785 substepped", ae.STEP_S / 4, False)):
            m = ae.monolithic(cg_offset=cg, duration=duration, step=step, plain_rk4=plain)
            bar.update()
            s = m["summary"]
            w = m["t"] >= 20.0
            if s["diverged_at_s"] is not None:
                print(f"  {100 * cg:g} %  {label:22} DIVERGED at t = {s['diverged_at_s']:.3f} s")
                continue
            print(f"  {100 * cg:g} %  {label:22} bounded; substeps max {s['substeps_max']}; "
                  f"mean h {np.mean(m['h'][w]):+.3f} m, rms h {np.std(m['h'][w]):.3f} m, max|h| "
                  f"{np.max(np.abs(m['h'][w])):.3f} m; rms phi {np.std(m['phi'][w]):.4f} rad, max|phi| "
                  f"{np.max(np.abs(m['phi'][w])):.3f} rad")
        b1 = ae.benettin(cg_offset=cg, step=ae.STEP_S)
        b2 = ae.benettin(cg_offset=cg, step=ae.STEP_S / 2, renorm_steps=20)
        bar.update(2)
        print(f"  {100 * cg:g} %  Benettin (substepped): {b1['lyapunov_per_s']:.3f} /s at 0.00314 s, "
              f"{b2['lyapunov_per_s']:.3f} /s at 0.00157 s\n")


def route(bar):
    print("modified model, monolithic RK4 at 0.00314 s (substepped): 120 s, analysed after 60 s\n")
    for cg in (0.0, 0.03, 0.035, 0.037, 0.038, 0.04, 0.041, 0.042, 0.044, 0.046, 0.048, 0.05, 0.055, 0.06):
        m = ae.monolithic(cg_offset=cg, duration=120.0)
        w = m["t"] >= 60.0
        n, mm = an.detect_period(m["t"][w], [m["h"][w], m["phi"][w]], [m["hd"][w], m["phid"][w]], T)
        b = ae.benettin(cg_offset=cg)
        bar.update(2)
        print(f"  {100 * cg:5.1f} %: period {str(n):>4} (mismatch after one period {mm[1]:.2e}), "
              f"Benettin {b['lyapunov_per_s']:+.3f} /s")


def lyapunov(bar):
    print("5 %, Benettin (monolithic), renormalized every 0.0314 s, d0 = 1e-7, transient 50 s:")
    for step in (ae.STEP_S, ae.STEP_S / 2, ae.STEP_S / 4, ae.STEP_S / 8):
        for averaging in (200.0, 1000.0):
            b = ae.benettin(cg_offset=0.05, step=step, averaging=averaging, renorm_steps=round(0.0314 / step))
            bar.update()
            blocks = b["block_exponents_per_s"]
            print(f"  step {step:.6f} s, {averaging:g} s: {b['lyapunov_per_s']:.3f} /s "
                  f"(5 blocks: {min(blocks):.2f}..{max(blocks):.2f})")
    print("\n5 %, the paper's two trajectories (implicit co-simulation, phi(0) = 0 and 0.01), 30 s:")
    a = ae.run(30.0, cg_offset=0.05)
    b = ae.run(30.0, cg_offset=0.05, twist_start=0.01)
    bar.update(2)
    for var, name in (("section.twist", "pitch"), ("section.plunge", "heave")):
        est = an.two_trajectory_lyapunov(a.time, a[var], b[var], 0.01, T)
        print(f"  {name}: automatic window {est['fit_window_s'][0]:.2f}..{est['fit_window_s'][1]:.2f} s: "
              f"{est['slope_per_s']:.3f} /s; saturates at ln|D/delta| = {est['final_ln_ratio']:.2f}")
        for window in ((T, 2.0), (T, 3.0), (0.5, 2.5), (1.0, 3.0), (T, 5.0)):
            e = an.two_trajectory_lyapunov(a.time, a[var], b[var], 0.01, T, window)
            print(f"     window {window[0]:.2f}..{window[1]:.2f} s: {e['slope_per_s']:.3f} /s")


def jacobian(bar, duration=20.0, transient=10.0):
    from . import model_exchange as me

    print(f"modified model, step {ae.STEP_S} s, {duration:g} s; amplitudes over t in [{transient}, {duration}] s\n")
    for cg in (0.0, 0.03):
        ref = ae.monolithic(cg_offset=cg, duration=duration, step=ae.STEP_S / 8, extra_args=["--every", "8"])
        same = ae.monolithic(cg_offset=cg, duration=duration)
        bar.update(2)
        rh, rp = first_harmonic(ref, transient)
        sh, sp = first_harmonic(same, transient)
        print(f"{100 * cg:g} %: reference (monolithic, step/8) h1 {rh[0]:.6f} m  phi1 {rp[0]:.6f} rad  "
              f"h2 {rh[1]:.6f} m  phi2 {rp[1]:.6f} rad")
        rows = [("monolithic, step", sh, sp, "")]
        for jac in ("iqn", "fmu", "fmu-plain"):
            t0 = time.time()
            r = ae.run(duration, cg_offset=cg, jacobian=jac)
            el = time.time() - t0
            bar.update()
            ah, ap = first_harmonic(ae.as_columns(r), transient)
            rows.append((f"implicit --jacobian {jac}", ah, ap,
                         f"  iterations/step {r.iterations.mean():.3f} (max {r.iterations.max()}, unconverged "
                         f"{r.unconverged_steps}), FMU steps {r.sweeps}, {el:.1f} s wall"))
        t0 = time.time()
        m = me.run(duration, cg_offset=cg)
        el = time.time() - t0
        bar.update()
        ah, ap = first_harmonic(m["columns"], transient)
        rows.append(("model-exchange (solve_ivp)", ah, ap, f"  {m['evaluations']} evaluations, {m['events']} "
                                                            f"events, {el:.1f} s wall"))
        for name, ah, ap, info in rows:
            print(f"  {name:28} h1 {ah[0] / rh[0] - 1:+.2e}  phi1 {ap[0] / rp[0] - 1:+.2e}  h2 {ah[1] / rh[1] - 1:+.2e}"
                  f"  phi2 {ap[1] / rp[1] - 1:+.2e} | vs monolithic at the step: h1 {ah[0] / sh[0] - 1:+.2e}  "
                  f"phi1 {ap[0] / sp[0] - 1:+.2e}{info}")
        print()


def main(argv=None) -> int:
    """Exit 0 measured, 1 a prerequisite is missing or a run failed (one line: what and why),
    2 a bad argument."""
    import subprocess

    from ..cli import ArgumentParser, Progress, fail
    from ..paths import FMU_DIR

    commands = {"coupling": coupling, "steps": steps, "route": route, "lyapunov": lyapunov,
                "jacobian": jacobian}
    # the runs of each measurement (monolithic integrations, co-simulations, Benettin estimates)
    runs = {"coupling": 2 * 2 * 6, "steps": 3 * 8, "route": 14 * 2, "lyapunov": 4 * 2 + 2, "jacobian": 2 * 6}
    p = ArgumentParser(prog="dynstall-aeroelastic-study", description=__doc__)
    p.add_argument("command", choices=list(commands), help="the measurement to run")
    args = p.parse_args(argv)
    p.arguments_checked()
    missing = [str(f) for f in (FMU_DIR / "DynamicStall.fmu", FMU_DIR / "AirfoilSection.fmu") if not f.is_file()]
    if missing:
        return fail(p.prog, f"{' and '.join(missing)} not found (scripts/aeroelastic builds the FMUs)")
    try:
        with Progress(runs[args.command], args.command, "runs") as bar:
            commands[args.command](bar)
    except subprocess.CalledProcessError as e:  # the monolithic integrator (or its build) refused
        why = (e.stderr or "").strip().splitlines()
        return fail(p.prog, f"{args.command}: {' '.join(map(str, e.cmd[:1]))} failed (exit {e.returncode})"
                            f"{': ' + why[-1] if why else ''}")
    except Exception as e:  # an FMU that refused a run: the reason, no traceback
        return fail(p.prog, f"{args.command}: the run failed: {type(e).__name__}: {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
