"""The DynamicStall demo: deep dynamic stall of a pitching NACA 0012 through fmpy.

θ = 15 + 10 cos(kτ) deg, τ = Vt/b, k = 0.1, M = 0.3 (V = 99 m/s, b = 0.2 m), for a few
cycles with model = modified (the default), petot and quasi_steady, each fed the exact
analytic pitch rates (rates = inputs); and once more with the default rates =
differentiate, where the FMU derives the rates from the pitch samples alone. Writes
out/demo.csv (every sample of every run) and out/demo.png (CL, CM, CD against θ over the
last cycle). Run it through scripts/demo, which builds the FMU and the Python
environment first (console script: dynstall-demo).
"""

import csv
import math
import pathlib
import sys

import numpy as np

from .cli import ArgumentParser, fail, prog_name
from .paths import DEFAULT_FMU, REPO

PROG = prog_name("dynstall-demo")
#: the FMU's default speed of sound, m/s (M = V / 330)
SPEED_OF_SOUND_MPS = 330.0


def enumeration_value(model_description, variable_name, item_name):
    """The integer of an enumeration item, e.g. ('model', 'petot') -> 2."""
    variable = next(v for v in model_description.modelVariables if v.name == variable_name)
    return next(int(i.value) for i in variable.declaredType.items if i.name == item_name)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1])
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="the DynamicStall FMU")
    p.add_argument("--out", default=str(REPO / "out"), help="output folder (demo.csv, demo.png)")
    p.add_argument("--velocity", type=float, default=99.0,
                   help="flow speed V, m/s (> 0 and below the speed of sound 330 m/s; 99: M = 0.3)")
    p.add_argument("--semichord", type=float, default=0.2, help="semichord b, m (> 0)")
    p.add_argument("--reduced-frequency", type=float, default=0.1, help="k = ωb/V, 1 (> 0)")
    p.add_argument("--mean-deg", type=float, default=15.0, help="mean pitch θ0, deg")
    p.add_argument("--amplitude-deg", type=float, default=10.0, help="pitch amplitude, deg (>= 0)")
    p.add_argument("--cycles", type=int, default=5, help="cycles simulated, 1 (>= 1; the last is plotted)")
    p.add_argument("--steps-per-cycle", type=int, default=200, help="communication steps per cycle, 1 (>= 2)")
    return p


def check(p: ArgumentParser, args):
    p.check_positive("--velocity", args.velocity, "m/s")
    p.check_below("--velocity", args.velocity, SPEED_OF_SOUND_MPS,
                  f"m/s: the Mach number V/{SPEED_OF_SOUND_MPS:g} must be < 1")
    p.check_positive("--semichord", args.semichord, "m")
    p.check_positive("--reduced-frequency", args.reduced_frequency)
    p.check_finite("--mean-deg", args.mean_deg, "deg")
    p.check_positive("--amplitude-deg", args.amplitude_deg, "deg", allow_zero=True)
    p.check_at_least("--cycles", args.cycles, 1)
    p.check_at_least("--steps-per-cycle", args.steps_per_cycle, 2)
    p.check_output("--out", args.out, folder=True)
    p.arguments_checked()
    if not pathlib.Path(args.fmu).is_file():
        p.bad("--fmu", f"{args.fmu} not found (build it with scripts/build-fmu)")


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    check(parser, args)
    try:
        return run(args)
    except Exception as e:  # an FMU that refuses the case: the reason, no traceback
        return fail(parser.prog, f"the simulation failed: {type(e).__name__}: {e}")


def run(args) -> int:
    from fmpy import read_model_description, simulate_fmu

    fmu = args.fmu
    md = read_model_description(fmu)

    V, b, k = args.velocity, args.semichord, args.reduced_frequency
    omega = k * V / b                      # rad/s: kτ = k·V·t/b
    period = 2 * math.pi / omega
    dt = period / args.steps_per_cycle     # communication step
    stop = args.cycles * period
    t = np.linspace(0.0, stop, args.cycles * args.steps_per_cycle + 1)

    # The motion and its exact rates, in SI units (rad).
    mean, amplitude = math.radians(args.mean_deg), math.radians(args.amplitude_deg)
    theta = mean + amplitude * np.cos(omega * t)
    theta_rate = -amplitude * omega * np.sin(omega * t)
    theta_acceleration = -amplitude * omega**2 * np.cos(omega * t)

    # fmpy takes inputs as a structured array: a 'time' column, then one per input
    # (an input without a column keeps its start value, and fmpy warns about it).
    zero = np.zeros_like(t)
    columns = {
        "pitch": theta, "pitch_rate": theta_rate, "pitch_acceleration": theta_acceleration,
        "plunge": zero, "plunge_velocity": zero, "plunge_acceleration": zero,
        "velocity": np.full_like(t, V), "velocity_rate": zero,
    }

    def input_table(columns):
        dtype = [("time", float)] + [(name, float) for name in columns]
        return np.array(list(zip(t, *columns.values())), dtype=dtype)

    with_rates = input_table(columns)
    # rates=differentiate: only the values matter; the rate columns are ignored (zero).
    pitch_only = input_table({n: (c if n in ("pitch", "plunge", "velocity") else zero)
                              for n, c in columns.items()})

    runs = {  # name: (model, rates, input)
        "modified": ("modified", "inputs", with_rates),
        "petot": ("petot", "inputs", with_rates),
        "quasi_steady": ("quasi_steady", "inputs", with_rates),
        "modified_differentiate": ("modified", "differentiate", pitch_only),
    }
    outputs = ["CL", "CM", "CD", "stalled"]
    results = {}
    for name, (model, rates, signals) in runs.items():
        results[name] = simulate_fmu(
            fmu,
            start_time=0.0,
            stop_time=stop,
            output_interval=dt,
            input=signals,
            start_values={
                "model": enumeration_value(md, "model", model),
                "rates": enumeration_value(md, "rates", rates),
                # the paper's start: all aerodynamic states zero
                "initial_state": enumeration_value(md, "initial_state", "zero"),
                "semichord": b,
            },
            output=outputs,
        )
        r = results[name]
        if len(r) != len(t) or not np.allclose(r["time"], t, rtol=0, atol=1e-9):
            return fail(PROG, f"{name}: unexpected time grid from simulate_fmu")
        for o in ("CL", "CM", "CD"):
            if not np.all(np.isfinite(r[o])):
                return fail(PROG, f"{name}: {o} is not finite")

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "demo.csv"
    with open(csv_path, "w", newline="") as f:
        writer = csv.writer(f)
        header = ["time_s", "pitch_deg"]
        for name in runs:
            header += [f"{o}_{name}" for o in outputs]
        writer.writerow(header)
        for i in range(len(t)):
            row = [f"{t[i]:.9g}", f"{math.degrees(theta[i]):.9g}"]
            for name in runs:
                r = results[name]
                row += [f"{r['CL'][i]:.9g}", f"{r['CM'][i]:.9g}", f"{r['CD'][i]:.9g}",
                        str(int(r["stalled"][i]))]
            writer.writerow(row)

    last = t >= stop - period - 1e-12
    png_path = out / "demo.png"
    plot(png_path, np.degrees(theta[last]), {n: results[n][last] for n in runs}, args)

    # rates = differentiate against exact rates: how close, over the last cycle.
    exact, derived = results["modified"], results["modified_differentiate"]
    print(f"demo: k = {k}, M = {V / 330.0:.2f}, b = {b} m, {args.cycles} cycles of "
          f"{period * 1e3:.1f} ms, step {dt * 1e3:.3f} ms")
    for o in ("CL", "CM", "CD"):
        diff = np.max(np.abs(derived[o][last] - exact[o][last]))
        span = np.ptp(exact[o][last])
        print(f"demo: {o}: rates=differentiate vs exact rates, last cycle: max difference "
              f"{diff:.3g} ({100 * diff / span:.2f}% of its range {span:.3g})")
    for name in ("modified", "petot", "quasi_steady"):
        r = results[name]
        print(f"demo: {name:>12}: CL max {np.max(r['CL'][last]):.3f}, "
              f"CM min {np.min(r['CM'][last]):.3f}, CD max {np.max(r['CD'][last]):.3f}")
    print(csv_path)
    print(png_path)
    return 0


def plot(path, theta_deg, results, args):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # Modified and Petot share the moment and drag equations (Eqs. 4–7): their CM and CD
    # curves coincide, so Petot is dashed over the solid modified curve, and those panels say so.
    styles = {
        "modified": dict(color="C0", lw=2.0, label="modified (Eqs. 16–18, 4–7)"),
        "petot": dict(color="C1", lw=1.5, ls=(0, (5, 3)), label="Petot ONERA EDLin (Eqs. 1–7), dashed"),
        "quasi_steady": dict(color="C2", lw=1.5, ls="--", label="quasi-steady (Eqs. 22–23)"),
        "modified_differentiate": dict(color="k", lw=0.8, ls=":",
                                       label="modified, rates from samples"),
    }
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), constrained_layout=True)
    for ax, o, label in zip(axes, ("CL", "CM", "CD"),
                            ("lift coefficient CL", "moment coefficient CM (quarter chord)",
                             "drag coefficient CD")):
        for name, r in results.items():
            ax.plot(theta_deg, r[o], **styles[name])
        ax.set_xlabel("pitch θ [deg]")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        if o in ("CM", "CD"):  # an empty corner: bottom left for CM, top left for CD
            y, va = (0.02, "bottom") if o == "CM" else (0.98, "top")
            ax.text(0.02, y, f"modified and Petot share {o} (Eqs. 4–7):\nthe dashed curve lies on the solid one",
                    transform=ax.transAxes, fontsize=8, color="0.3", va=va)
    axes[0].legend(fontsize=8, loc="upper left")
    fig.suptitle(f"DynamicStall FMU: θ = {args.mean_deg:g} + {args.amplitude_deg:g} cos(kτ) deg, "
                 f"k = {args.reduced_frequency:g}, M = {args.velocity / 330.0:.2f}, "
                 f"b = {args.semichord:g} m — last of {args.cycles} cycles")
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
