"""`scripts/rotor`: a flapping rotor in forward flight coupled to the DynamicStall FMU.

N_b rigid blades flapping about a hinge (offset e, rotating flap frequency ν_β, Lock number γ),
N_s stations per blade, each a DynamicStall station with its pitch, plunge velocity (flapping and
inflow) and tangential velocity U_T as inputs; the stations' lift gives the flap moment, which
closes the loop at every step. ψ = 0 downstream, β positive up, β = β0 + β1c cos ψ + β1s sin ψ,
θ = θ0 + θ_tw r/R + θ1c cos ψ + θ1s sin ψ (θ0 at the rotor centre); angles in degrees here.
The defaults are a UH-60A-like rotor (docs/rotor.md, Default rotor, with the sources); the
controls are inputs, not a trim.

Writes DIR/summary.json {"model", "revolutions", "beta0_deg", "beta1c_deg", "beta1s_deg", "CT",
"stalled_fraction"}, DIR/rotor.json (configuration, hub loads over the last revolution, inflow,
stall region, warnings, timing), DIR/rotor.csv (time series), DIR/disk.csv and
DIR/rotor_disk.png (CL, α_eff and the stalled region over ψ and r/R, last revolution).
--bench: revolutions per second through fmpy and through the C ABI, and the share of the time
spent inside the FMU, for every backend available (DIR/bench.json).

Exit status: 0 done; 1 the run failed (an FMU call refused, the flapping diverged); 2 a bad
argument (one line naming it).
"""

from __future__ import annotations

import math
import pathlib
import sys

from ..cli import ArgumentParser, Progress, fail, prog_name
from ..paths import FMU_DIR
from .config import RotorConfig

PROG = prog_name("dynstall-rotor")
MODELS = ["quasi_steady", "petot", "modified"]
DEFAULTS = RotorConfig()


def fmu_path(fmu_dir: pathlib.Path, fmi: int) -> pathlib.Path:
    return fmu_dir / "DynamicStall.fmu" if fmi == 2 else fmu_dir / "fmi3" / "DynamicStall.fmu"


def build_parser() -> ArgumentParser:
    d = DEFAULTS
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--model", default=d.model, choices=MODELS, help="DynamicStall's aerodynamic model")
    p.add_argument("--mu", type=float, default=d.mu, help="advance ratio μ = V cos α_s/(ΩR)")
    p.add_argument("--theta0", type=float, default=math.degrees(d.theta0),
                   help="collective θ0 at the rotor centre, deg (θ at 0.75R = θ0 + 0.75 θ_tw)")
    p.add_argument("--theta1c", type=float, default=math.degrees(d.theta1c), help="lateral cyclic θ1c, deg")
    p.add_argument("--theta1s", type=float, default=math.degrees(d.theta1s), help="longitudinal cyclic θ1s, deg")
    p.add_argument("--twist", type=float, default=math.degrees(d.twist), help="linear twist θ_tw, root to tip, deg")
    p.add_argument("--inflow", default=d.inflow, metavar="LAMBDA|momentum",
                   help="uniform inflow ratio λ (positive down through the disk), or momentum theory with "
                        "Drees's variation")
    p.add_argument("--lock-number", type=float, default=d.lock_number, help="γ = ρ a c R⁴/I_β with a = 2π/rad")
    p.add_argument("--flap-frequency", type=float, default=d.flap_frequency,
                   help="rotating flap frequency ν_β, per rev")
    p.add_argument("--hinge-offset", type=float, default=d.hinge_offset, help="flap hinge offset e/R")
    p.add_argument("--root-cutout", type=float, default=d.root_cutout, help="root cut-out r0/R (>= hinge offset)")
    p.add_argument("--tip-loss", type=float, default=d.tip_loss, help="tip-loss factor B: no lift outboard of B·R")
    p.add_argument("--blades", type=int, default=d.blades, help="number of blades N_b")
    p.add_argument("--stations", type=int, default=d.stations, help="stations per blade N_s")
    p.add_argument("--revolutions", type=int, default=d.revolutions, help="revolutions simulated")
    p.add_argument("--steps-per-rev", type=int, default=d.steps_per_rev, help="communication steps per revolution")
    p.add_argument("--out", default="out/rotor", help="output folder")
    p.add_argument("--trim", action="store_true",
                   help="adjust θ1c, θ1s each revolution towards zero first-harmonic flapping (β1c = β1s = 0); "
                        "--theta1c/--theta1s are the start")
    p.add_argument("--radius", type=float, default=d.radius, help="rotor radius R, m")
    p.add_argument("--chord", type=float, default=d.chord, help="blade chord c, m")
    p.add_argument("--omega", type=float, default=d.omega, help="rotor speed Ω, rad/s")
    p.add_argument("--shaft-angle", type=float, default=math.degrees(d.shaft_angle),
                   help="shaft (disk) tilt α_s, forward positive, deg: λ = μ tan α_s + λ_i (momentum inflow)")
    p.add_argument("--mach", type=float, default=None,
                   help="a fixed Mach number for every station (default: M = U_T/a at each station)")
    p.add_argument("--speed-of-sound", type=float, default=d.speed_of_sound, help="a, m/s")
    p.add_argument("--air-density", type=float, default=d.air_density, help="ρ, kg/m3")
    p.add_argument("--min-velocity", type=float, default=None,
                   help="the FMU's `min_velocity`, m/s, where it has reverse-flow handling (default: the FMU's own); "
                        "without it, stations with U_T <= 1 m/s are skipped")
    p.add_argument("--fmi", choices=["2", "3", "auto"], default="auto",
                   help="FMI 2 (one instance per station) or FMI 3 arrays (one instance per blade); auto: 3 when "
                        "DIR/fmi3/DynamicStall.fmu exists in --fmu-dir")
    p.add_argument("--calls", choices=["cabi", "fmpy"], default="cabi",
                   help="FMU calls through ctypes on the library directly, or through fmpy's methods (same numbers)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR),
                   help="where DynamicStall.fmu (FMI 2) and fmi3/DynamicStall.fmu are")
    p.add_argument("--plot", action=__import__("argparse").BooleanOptionalAction, default=True,
                   help="write rotor_disk.png")
    p.add_argument("--bench", action="store_true",
                   help="time the run through fmpy and the C ABI for each available FMI version instead (bench.json)")
    return p


def check(parser: ArgumentParser, a) -> RotorConfig:
    for opt, v in (("--theta0", a.theta0), ("--theta1c", a.theta1c), ("--theta1s", a.theta1s),
                   ("--twist", a.twist), ("--shaft-angle", a.shaft_angle)):
        parser.check_finite(opt, v, "deg")
        if abs(v) >= 90:
            parser.bad(opt, f"{v:g} deg: must be within (-90, 90) deg")
    parser.check_positive("--mu", a.mu, allow_zero=True)
    parser.check_below("--mu", a.mu, 1.0, "an advance ratio of a helicopter rotor")
    if a.inflow == "momentum":
        inflow: str | float = "momentum"
    else:
        try:
            inflow = float(a.inflow)
        except ValueError:
            parser.bad("--inflow", f"{a.inflow!r}: must be a number (λ) or 'momentum'")
        if not math.isfinite(inflow) or abs(inflow) >= 1:
            parser.bad("--inflow", f"{a.inflow}: λ must be finite and within (-1, 1)")
    parser.check_positive("--lock-number", a.lock_number)
    parser.check_positive("--flap-frequency", a.flap_frequency, "per rev")
    parser.check_positive("--hinge-offset", a.hinge_offset, allow_zero=True)
    parser.check_below("--hinge-offset", a.hinge_offset, 1.0, "a fraction of R")
    parser.check_positive("--root-cutout", a.root_cutout, allow_zero=True)
    parser.check_below("--root-cutout", a.root_cutout, 1.0, "a fraction of R")
    if a.root_cutout < a.hinge_offset:
        parser.bad("--root-cutout", f"{a.root_cutout:g}: must be >= the hinge offset {a.hinge_offset:g} "
                                    "(no station inboard of the hinge)")
    parser.check_positive("--tip-loss", a.tip_loss)
    if not a.root_cutout < a.tip_loss <= 1.0:
        parser.bad("--tip-loss", f"{a.tip_loss:g}: must be in (root cut-out {a.root_cutout:g}, 1]")
    parser.check_at_least("--blades", a.blades, 1)
    parser.check_at_least("--stations", a.stations, 1)
    parser.check_at_least("--revolutions", a.revolutions, 2, "the harmonics come from the last, after a transient")
    parser.check_at_least("--steps-per-rev", a.steps_per_rev, 8, "the Fourier analysis of the last revolution")
    for opt, v, unit in (("--radius", a.radius, "m"), ("--chord", a.chord, "m"), ("--omega", a.omega, "rad/s"),
                         ("--speed-of-sound", a.speed_of_sound, "m/s"), ("--air-density", a.air_density, "kg/m3")):
        parser.check_positive(opt, v, unit)
    if a.chord >= a.radius:
        parser.bad("--chord", f"{a.chord:g} m: must be smaller than the radius {a.radius:g} m")
    if a.mach is not None:
        parser.check_positive("--mach", a.mach, allow_zero=True)
        parser.check_below("--mach", a.mach, 1.0, "the models are subsonic")
    if a.min_velocity is not None:
        parser.check_positive("--min-velocity", a.min_velocity, "m/s")
    tip_mach = (1 + a.mu) * a.omega * a.radius / a.speed_of_sound
    if a.mach is None and tip_mach >= 1:
        parser.bad("--mu", f"{a.mu:g}: the advancing tip would reach M = {tip_mach:.3f} (>= 1, refused by the FMU)")
    return RotorConfig(
        model=a.model, blades=a.blades, stations=a.stations, radius=a.radius, chord=a.chord, omega=a.omega,
        lock_number=a.lock_number, flap_frequency=a.flap_frequency, hinge_offset=a.hinge_offset,
        root_cutout=a.root_cutout, tip_loss=a.tip_loss, mu=a.mu, theta0=math.radians(a.theta0),
        twist=math.radians(a.twist), theta1c=math.radians(a.theta1c), theta1s=math.radians(a.theta1s),
        inflow=inflow, shaft_angle=math.radians(a.shaft_angle), air_density=a.air_density,
        speed_of_sound=a.speed_of_sound, mach_number=a.mach, min_velocity=a.min_velocity, trim=a.trim, revolutions=a.revolutions,
        steps_per_rev=a.steps_per_rev)


def choose_fmi(parser, text: str, fmu_dir: pathlib.Path) -> int:
    if text == "auto":
        return 3 if fmu_path(fmu_dir, 3).is_file() else 2
    fmi = int(text)
    if not fmu_path(fmu_dir, fmi).is_file():
        parser.bad("--fmi", f"{fmi}: no {fmu_path(fmu_dir, fmi)} (build it with scripts/build-fmu)")
    return fmi


def simulate(cfg: RotorConfig, fmi: int, fmu_dir, calls: str = "cabi", progress: bool = False, warn=None):
    """One run: the backend made, the loop run, the backend freed; returns simulate.Result."""
    from .backends import make_backend
    from .simulate import run

    _, dr = cfg.station_radii()
    backend = make_backend(fmi, fmu_path(pathlib.Path(fmu_dir), fmi), cfg, cfg.stations, dr, calls=calls)
    try:
        total = cfg.revolutions * cfg.steps_per_rev
        with Progress(total, "rotor", "step", enabled=progress) as bar:
            return run(cfg, backend, progress=lambda n: bar.update(), warn=warn)
    finally:
        backend.close()


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    cfg = check(parser, args)
    parser.check_output("--out", args.out, folder=True)
    parser.arguments_checked()
    fmu_dir = pathlib.Path(args.fmu_dir)
    if not fmu_path(fmu_dir, 2).is_file() and not fmu_path(fmu_dir, 3).is_file():
        parser.bad("--fmu-dir", f"{fmu_dir}: no DynamicStall.fmu (build it with scripts/build-fmu)")
    fmi = choose_fmi(parser, args.fmi, fmu_dir)
    out = pathlib.Path(args.out)
    if args.bench:
        from .bench import bench

        try:
            bench(cfg, fmu_dir, out, fmi_versions=[v for v in (2, 3) if fmu_path(fmu_dir, v).is_file()])
        except Exception as e:
            return fail(PROG, str(e) or type(e).__name__)
        return 0
    from .output import write_all

    def warn(text):
        sys.stderr.write(f"{PROG}: warning: {text}\n")

    try:
        res = simulate(cfg, fmi, fmu_dir, calls=args.calls, progress=True, warn=warn)
    except Exception as e:  # an FMU call refused, the flapping diverged
        return fail(PROG, str(e) or type(e).__name__)
    paths = write_all(res, out, plot=args.plot)
    h = res.harmonics
    print(f"{cfg.model}, mu = {cfg.mu:g}, FMI {fmi}: beta0 = {math.degrees(h['beta0']):.4f} deg, "
          f"beta1c = {math.degrees(h['beta1c']):.4f} deg, beta1s = {math.degrees(h['beta1s']):.4f} deg, "
          f"CT = {res.ct:.6f}, stalled {100 * res.stalled_fraction:.1f} % of the disk"
          + (f"; trimmed theta1c = {math.degrees(res.cfg.theta1c):.3f} deg, theta1s = "
             f"{math.degrees(res.cfg.theta1s):.3f} deg" if cfg.trim else ""))
    for p in paths.values():
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
