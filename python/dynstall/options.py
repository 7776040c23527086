"""The figures of docs/options.md (issue 16): what `initial_state` and `rates` = filtered change.

    scripts/options-figures [--fmu target/fmu/DynamicStall.fmu] [--out docs]

writes, deterministically (no dates, no PNG metadata):
- OUT/options_initial_state.png: the first cycle of the paper's deep-stall pitch,
  theta = 15 + 10 cos(omega t) deg, k = 0.1, M = 0.3 (modified model), from zero states (the
  paper's) and from the steady start; and a constant alpha = 0.43 rad held from t = 0 (the
  issue's example).
- OUT/options_filtered_rates.png: the same pitch as a host feeds it from a 2 ms table stepped
  at 1 ms (linear interpolation, no derivatives): CL with the exact rates, with `rates` =
  differentiate, and with `rates` = filtered (default cut-off and one lower), over the second
  cycle, and their difference from the exact-rate run over 30 ms of its upstroke; and the
  median |d2 CL| of each.
Prints the numbers it plots. Console script: dynstall-options-figures.
"""

from __future__ import annotations

import math
import pathlib
import sys

import numpy as np

from .cli import ArgumentParser, Progress, prog_name
from .fmu import PAPER_START, Fmu
from .paths import DEFAULT_FMU, REPO

PROG = prog_name("dynstall-options-figures")
V, B, K = 99.0, 0.2, 0.1
OMEGA = K * V / B
DEG = math.pi / 180.0
PERIOD = 2 * math.pi / OMEGA


def theta(t):
    return (15 + 10 * np.cos(OMEGA * t)) * DEG


def run(fmu: Fmu, params: dict, t: np.ndarray, pitch: np.ndarray, exact_rates: bool = False) -> np.ndarray:
    """CL at the times t (a uniform grid), the pitch set before each step."""
    step = float(t[1] - t[0])
    inst = fmu.instance({"model": "modified", "semichord": B, **params}, {"pitch": float(pitch[0]), "velocity": V})
    cl = np.empty(len(t))
    a1 = 10 * DEG
    try:
        for i, ti in enumerate(t):
            if exact_rates:
                inst.set_many({"pitch": float(pitch[i]), "pitch_rate": -a1 * OMEGA * math.sin(OMEGA * ti),
                               "pitch_acceleration": -a1 * OMEGA**2 * math.cos(OMEGA * ti)})
            else:
                inst.set("pitch", float(pitch[i]))
            cl[i] = inst.get("CL")
            if i + 1 < len(t):
                inst.step(step)
    finally:
        inst.free()
    return cl


def jaggedness(cl) -> float:
    return float(np.median(np.abs(np.diff(cl, 2))))


def _save(fig, path: pathlib.Path):
    fig.savefig(path, dpi=100, metadata={"Software": None})


def main(argv=None) -> int:
    ap = ArgumentParser(prog=PROG, description=__doc__)
    ap.add_argument("--fmu", default=str(DEFAULT_FMU), help="the packaged DynamicStall FMU")
    ap.add_argument("--out", default=str(REPO / "docs"), help="folder the PNG files go to")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    if not out.is_dir():
        ap.bad("--out", f"{args.out}: not a folder")
    ap.arguments_checked()
    if not pathlib.Path(args.fmu).is_file():
        ap.bad("--fmu", f"{args.fmu} not found (build it with scripts/build-fmu)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fmu = Fmu(args.fmu)
    cut_offs = [float(fmu_start(fmu, "rate_filter_frequency")), 50.0]
    with Progress(6 + len(cut_offs), "options figures", "runs") as progress:
        # --- initial_state: the first cycle, and the constant angle
        t = np.arange(0.0, PERIOD + 1e-12, 0.00314 / 4)
        first = {name: run(fmu, {"initial_state": name, "rates": "inputs"}, t, theta(t), exact_rates=True)
                 for name in ("zero", "steady")}
        progress.update(2)
        tc = np.arange(0.0, 0.04 + 1e-12, 0.0005)
        hold = {name: run(fmu, {"initial_state": name}, tc, np.full_like(tc, 0.43)) for name in ("zero", "steady")}
        progress.update(2)
        # --- rates: a 2 ms table stepped at 1 ms
        tt = np.arange(0.0, 2 * PERIOD, 0.001)
        knots = np.arange(0.0, tt[-1] + 0.002, 0.002)
        table = np.interp(tt, knots, theta(knots))
        curves = {"exact rates (rates = inputs)": run(fmu, {**PAPER_START, "rates": "inputs"}, tt, theta(tt), True),
                  "rates = differentiate": run(fmu, {**PAPER_START, "rates": "differentiate"}, tt, table)}
        progress.update(2)
        for fc in cut_offs:
            curves[f"rates = filtered, {fc:g} Hz"] = run(
                fmu, {**PAPER_START, "rates": "filtered", "rate_filter_frequency": fc}, tt, table)
            progress.update()
    fmu.close()

    print(f"first cycle, zero start: CL from {first['zero'][0]:.3f}, min {first['zero'].min():.3f}; "
          f"steady start: CL from {first['steady'][0]:.3f}")
    print(f"alpha = 0.43 rad held: zero start min CL {hold['zero'].min():.3f} at "
          f"{1e3 * tc[np.argmin(hold['zero'])]:.1f} ms; steady start CL {hold['steady'][0]:.4f} throughout "
          f"(spread {np.ptp(hold['steady']):.1e})")
    second = tt >= PERIOD
    exact = curves["exact rates (rates = inputs)"][second]
    for name, cl in curves.items():
        c = cl[second]
        print(f"{name}: median |d2 CL| {jaggedness(c):.5f} ({jaggedness(c) / jaggedness(exact):.2f} x exact), "
              f"CL max {c.max():.4f} ({100 * (c.max() / exact.max() - 1):+.2f} %)")

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for name, style in (("zero", "-"), ("steady", "--")):
        a.plot(t / PERIOD, first[name], style, label=f"initial_state = {name}")
        b.plot(1e3 * tc, hold[name], style, label=f"initial_state = {name}")
    a.set(xlabel="t / period", ylabel="CL", title="first cycle, theta = 15 + 10 cos(omega t) deg, k = 0.1")
    b.set(xlabel="t (ms)", ylabel="CL", title="alpha = 0.43 rad held from t = 0")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.tight_layout()
    _save(fig, out / "options_initial_state.png")
    plt.close(fig)

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    zoom = (tt >= PERIOD + 0.55 * PERIOD) & (tt <= PERIOD + 0.55 * PERIOD + 0.03)
    reference = curves["exact rates (rates = inputs)"]
    for name, cl in curves.items():
        a.plot(tt[second] / PERIOD - 1, cl[second], label=name, lw=1)
        b.plot(1e3 * tt[zoom], (cl - reference)[zoom], ".-", label=name, lw=1, ms=3)
    a.set(xlabel="t / period - 1", ylabel="CL", title="second cycle: 2 ms pitch table stepped at 1 ms")
    b.set(xlabel="t (ms)", ylabel="CL - CL(exact rates)", title="30 ms of the upstroke, every communication point")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, out / "options_filtered_rates.png")
    plt.close(fig)
    for name in ("options_initial_state.png", "options_filtered_rates.png"):
        print(out / name)
    return 0


def fmu_start(fmu: Fmu, name: str):
    return next(v.start for v in fmu.md.modelVariables if v.name == name)


if __name__ == "__main__":
    sys.exit(main())
