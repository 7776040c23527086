"""Writes the static polar of the paper's Appendix I (NACA 0012, analytic, Mach-dependent)
at one Mach number as a CSV table for airfoil=table, so that airfoil=table can be checked
against airfoil=naca0012. An independent transcription of Eqs. A1-A6 (Laxman & Venkatesan,
J. Aircraft 2007), extended to negative angles by symmetry (dCz, dCm odd; dCd even; dCd held
at its theta_max value beyond 25 deg), as docs/models.md describes.

    scripts/make-naca0012-polar [--mach 0.3] [--out modelDescription/DynamicStall/resources/naca0012_M0.3.csv]

Console script: dynstall-make-polar.
"""
import math
import sys

from .cli import ArgumentParser, prog_name
from .paths import REPO

PROG = prog_name("dynstall-make-polar")
#: the FMU's resources/ folder (packaged by scripts/build-fmu)
RESOURCES = REPO / "modelDescription" / "DynamicStall" / "resources"


def appendix_i(theta_deg, mach):
    """(cl, cd, cm) of Appendix I at effective angle theta_deg (deg)."""
    p0 = 0.10 * (1 - mach**8) / math.sqrt(1 - mach**2)
    theta_d = 15 * (1 - mach**2)
    p1 = 0.1 * mach**4
    c1 = 0.7 * (1 - mach)
    h1 = -0.5 + (1.5 - mach) * mach**2
    c2 = -0.09 - 0.08 * math.exp(-30 * (mach - 0.6) ** 2)
    h2 = -0.4 - 0.21 * math.atan(22 * (0.45 - mach))
    cd0, theta_max = 0.008, 25.0
    theta_mach = 18 - 2 * math.atan(4 * mach)
    u = (theta_max - theta_d) / (theta_mach - theta_d)
    a = abs(theta_deg)
    sign = 1.0 if theta_deg >= 0 else -1.0
    if a < theta_d:
        dcz = dcm = dcd = 0.0
    else:
        dcz = (p0 - p1) * (a - theta_d) - c1 * (math.exp(h1 * (a - theta_d)) - 1)
        dcm = c2 * (math.exp(h2 * (a - theta_d)) - 1)
        held = min(a, theta_max)
        dcd = (cd0 - 0.30) * (1 - ((theta_max - held) / (theta_max - theta_d)) ** u)
    cl = p0 * theta_deg - sign * dcz
    cm = 0.0 - sign * dcm
    cd = cd0 - dcd
    return cl, cd, cm


def main(argv=None) -> int:
    ap = ArgumentParser(prog=PROG, description=__doc__)
    ap.add_argument("--mach", type=float, default=0.3, help="Mach number M, 1 (0 <= M < 1)")
    ap.add_argument("--step", type=float, default=0.1, help="angle spacing, deg (> 0)")
    ap.add_argument("--limit", type=float, default=30.0, help="largest |angle|, deg (> 0, at most 180)")
    ap.add_argument("--out", default=None,
                    help="CSV written (default: modelDescription/DynamicStall/resources/naca0012_M<mach>.csv)")
    args = ap.parse_args(argv)
    ap.check_positive("--mach", args.mach, allow_zero=True)
    ap.check_below("--mach", args.mach, 1.0, "subsonic")
    ap.check_positive("--step", args.step, "deg")
    ap.check_positive("--limit", args.limit, "deg")
    if args.limit > 180:
        ap.bad("--limit", f"{args.limit:g} deg: must be at most 180")
    ap.check_output("--out", args.out)
    ap.arguments_checked()
    out = args.out or str(RESOURCES / f"naca0012_M{args.mach:g}.csv")
    theta_d = 15 * (1 - args.mach**2)
    n = int(round(args.limit / args.step))
    angles = {round(k * args.step, 10) for k in range(-n, n + 1)} | {theta_d, -theta_d}
    with open(out, "w") as f:
        f.write(f"# NACA 0012 static polar of Laxman & Venkatesan (2007), Appendix I, at M = {args.mach:g}\n")
        f.write(f"# sampled every {args.step:g} deg on [-{args.limit:g}, {args.limit:g}] plus the stall angles "
                f"+-{theta_d:.4f} deg; written by scripts/make-naca0012-polar\n")
        f.write("alpha_deg,cl,cd,cm\n")
        for a in sorted(angles):
            cl, cd, cm = appendix_i(a, args.mach)
            f.write(f"{a:.10g},{cl:.12g},{cd:.12g},{cm:.12g}\n")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
