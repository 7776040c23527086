"""The validation of the DynamicStall FMU: the figures the FMU carries and docs/validation/.

Drives the packaged FMU (target/fmu/DynamicStall.fmu) through fmpy with the cases of
dynstall.cases (python/dynstall/cases.py) — every validation case of Section III.A of
Laxman & Venkatesan (2007) (Figs. 2–7) and the attached-flow comparison with Theodorsen's
theory — and writes the figures, once, into the FMU's documentation folder
(modelDescription/DynamicStall/documentation/validation_<figure>.png, which scripts/build-fmu
packages), docs/validation/summary.md (every number in it measured by this run; it links the
figures there) and docs/validation/summary.json (the same numbers, unrounded, machine-readable).
Nothing written depends on the date or the run time: run twice on an unchanged tree, the files
are byte for byte the same.

--check recomputes every number (no file is written) and compares it with the committed
summary.json: a number has moved when |new − committed| > 1e-6·|committed| + 1e-9 (the results
are deterministic; the tolerance only absorbs a last-digit change of a libm). Exit 1 lists each
number that moved; exit 0 when none did.

Run it through scripts/validate, which builds the FMU first and packages the figures into it
afterwards (console script: dynstall-validate).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import sys

import numpy as np

from . import cases as vc
from .cli import ArgumentParser, Progress, fail, prog_name
from .fmu import Fmu
from .paths import DEFAULT_FMU, REPO

PROG = prog_name("dynstall-validate")
#: a committed number has moved when |new − committed| > RTOL·|committed| + ATOL
CHECK_RTOL = 1e-6
CHECK_ATOL = 1e-9
FIGURE_PREFIX = "validation_"

_plt = None


def pyplot():
    """matplotlib's pyplot on the Agg backend (imported when the figures are drawn)."""
    global _plt
    if _plt is None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        _plt = plt
    return _plt


MODEL_STYLE = {
    "modified": dict(color="#1f4e9c", lw=1.8, ls="-", label="modified model (Eqs. 16–18, 4–7)"),
    "petot": dict(color="#c0392b", lw=1.4, ls="--", label="Petot's model (Eqs. 1–7)"),
}
MEASURED_STYLE = dict(marker="o", ms=3.5, ls="none", mfc="none", color="#222222")
FMU_FIGURES = ("theodorsen", "fig2_pitch_k0.1_lift", "fig3a_pitch_k0.03", "fig3b_pitch_k0.05",
               "fig3c_pitch_k0.1", "fig4_naca23010", "fig5_pulsating_lift", "fig6_drag",
               "fig7_pitch_plunge_pulsating")
COEFFICIENT_LABEL = {"CL": "lift coefficient $C_L$ (–)", "CM": "moment coefficient $C_M$ (–), c/4, nose up",
                     "CD": "drag coefficient $C_D$ (–)"}


def direction_arrows(ax, x, y, color, fractions=(0.12, 0.45, 0.78)):
    """Arrows along a loop in the direction of time."""
    n = len(x)
    for f in fractions:
        i = int(f * (n - 2))
        ax.annotate("", xy=(x[i + 1], y[i + 1]), xytext=(x[i], y[i]),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=1.2, mutation_scale=13))


def plot_loop(ax, run: vc.CaseRun, name: str, x_name="alpha_eff", label=None, arrows=True, **style):
    last = run.last_cycle()
    x = np.degrees(last[x_name])
    y = last[name]
    kwargs = dict(MODEL_STYLE[run.model])
    kwargs.update(style)
    if label is not None:
        kwargs["label"] = label
    ax.plot(x, y, **kwargs)
    if arrows:
        direction_arrows(ax, x, y, kwargs["color"])


def finish(ax, xlabel, name):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(COEFFICIENT_LABEL[name])
    ax.grid(True, alpha=0.3)
    if name in ("CM", "CD"):
        note(ax, SAME_EQUATIONS)


def figure_legend(fig, ncol=3, bottom=0.08):
    """One legend for the whole figure, below the axes, from every axis' labelled lines."""
    seen = {}
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
    fig.legend(list(seen.values()), list(seen.keys()), loc="lower center", ncol=ncol, fontsize=8,
               frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 1))


SAME_EQUATIONS = "moment and drag: Eqs. 4–7 in both models (curves coincide)"


def note(ax, text):
    ax.text(0.02, 0.02, text, transform=ax.transAxes, fontsize=7, color="#555555", va="bottom")


def shown(path: pathlib.Path) -> str:
    """A path as the user reads it: relative to the repository when inside it."""
    try:
        return str(pathlib.Path(path).resolve().relative_to(REPO))
    except ValueError:
        return str(path)


def save(fig, out_dir: pathlib.Path, stem: str, written: list):
    """Writes FIGURE_PREFIX + stem + .png, deterministically: no Software or date chunk
    (matplotlib's PNG metadata), then a 128-colour palette (a third of the size, no visible
    loss for line plots), saved by Pillow without any metadata."""
    plt = pyplot()
    path = out_dir / f"{FIGURE_PREFIX}{stem}.png"
    fig.savefig(path, dpi=100, metadata={"Software": None})
    plt.close(fig)
    from PIL import Image

    with Image.open(path) as image:
        quantized = image.convert("RGB").quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    quantized.info = {}
    quantized.save(path, optimize=True)
    written.append(path)
    print(f"  wrote {shown(path)}", file=sys.stderr)


# --------------------------------------------------------------------------- figures


def figure_theodorsen(responses, out_dir, written):
    fig, axes = pyplot().subplots(1, 2, figsize=(11, 4.3), sharey=True)
    ks = np.geomspace(0.005, 2.0, 400)
    c_exact = np.array([vc.theodorsen_c(k) for k in ks])
    for ax, motion in zip(axes, ("pitch", "plunge")):
        ax.plot(ks, np.abs([vc.eq15_c(k) for k in ks] - c_exact), color=MODEL_STYLE["modified"]["color"],
                lw=1, label="|C(k) of Eq. 15 − C(k)|")
        ax.plot(ks, np.abs([vc.petot_c(k, vc.THEODORSEN_MACH) for k in ks] - c_exact),
                color=MODEL_STYLE["petot"]["color"], lw=1, ls="--", label="|Petot's C1(k) − C(k)|, M = 0.05")
        for model in ("modified", "petot"):
            rs = [r for r in responses if r.model == model and r.motion == motion]
            color = MODEL_STYLE[model]["color"]
            ax.plot([r.k for r in rs], [r.delta_c for r in rs], "o", color=color,
                    label=f"FMU, {model}: lift error vs Theodorsen (slope ∂CzL/∂θ)")
            if motion == "pitch":
                ax.plot([r.k for r in rs], [r.delta_c_sigma for r in rs], "s", mfc="none", color=color,
                        label=f"FMU, {model}: vs Theodorsen with σ on " + r"$b\dot{\theta}$")
        for bound, model in ((0.029, "modified"), (0.058, "petot")):
            ax.axhline(bound, color=MODEL_STYLE[model]["color"], lw=0.6, ls=":")
        ax.set_xscale("log")
        ax.set_xlabel("reduced frequency k = ωb/V (–)")
        ax.set_title(f"{motion} (θ̂ = 1° about c/4)" if motion == "pitch" else r"plunge ($\dot{h}/V$ amplitude 1°)",
                     fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("|ΔC| = |CL − CL_Theodorsen| / |slope·Q/V| (–)")
    fig.suptitle("Attached flow against Theodorsen's theory, NACA 0012 at M = 0.05 "
                 "(issue 3; dotted: 0.029, 0.058)", fontsize=11)
    figure_legend(fig, ncol=2, bottom=0.2)
    save(fig, out_dir, "theodorsen", written)


def figure_fig2(runs, out_dir, written):
    fig, ax = pyplot().subplots(figsize=(7, 5))
    loop = vc.read_measured("frame9217")
    ax.plot(loop.cl[:, 0], loop.cl[:, 1], **MEASURED_STYLE,
            label="measured, McAlister et al. 1982, frame 9217 (M = 0.290, k = 0.098)")
    for model in ("modified", "petot"):
        plot_loop(ax, runs[("pitch_k0.1", model)], "CL")
    ax.set_title("Fig. 2 — NACA 0012, θ = 15 + 10 cos(0.1τ) deg, M = 0.3: lift", fontsize=11)
    finish(ax, "angle of attack θ (deg)", "CL")
    figure_legend(fig, ncol=1, bottom=0.17)
    save(fig, out_dir, "fig2_pitch_k0.1_lift", written)


def figure_fig3(runs, out_dir, written):
    for letter, (frame, mach, k_frame, k) in zip("abc", reversed(vc.FRAMES)):
        fig, axes = pyplot().subplots(1, 3, figsize=(15, 4.6))
        loop = vc.read_measured(frame)
        for ax, name, data in zip(axes, ("CL", "CM", "CD"), (loop.cl, loop.cm, loop.cd)):
            ax.plot(data[:, 0], data[:, 1], **MEASURED_STYLE,
                    label=f"measured, McAlister et al. 1982, frame {frame[5:]} (M = {mach:.3f}, k = {k_frame:.3f})")
            for model in ("modified", "petot"):
                plot_loop(ax, runs[(f"pitch_k{k:g}", model)], name)
            finish(ax, "angle of attack θ (deg)", name)
        fig.suptitle(f"Fig. 3{letter} — NACA 0012, θ = 15 + 10 cos({k:g}τ) deg, M = 0.3: "
                     "lift, moment and drag loops", fontsize=11)
        figure_legend(fig, bottom=0.09)
        save(fig, out_dir, f"fig3{letter}_pitch_k{k:g}", written)


def figure_fig4(runs, out_dir, written):
    fig, axes = pyplot().subplots(2, 2, figsize=(11, 8))
    for row, (key, xlabel, what) in enumerate((
            ("naca23010_pitch", "angle of attack θ (deg)", "a) pitch θ = 0.06 + 5.05 sin(0.125τ) deg"),
            ("naca23010_plunge", r"effective angle $\theta_{eff} = \theta + \dot{h}/V$ (deg)",
             "b) plunge θ_eff = 0.26 + 3.10 sin(0.125τ) deg"))):
        for col, name in enumerate(("CL", "CM")):
            ax = axes[row, col]
            for model in ("modified", "petot"):
                plot_loop(ax, runs[(key, model)], name)
            ax.set_title(what, fontsize=9.5)
            finish(ax, xlabel, name)
    fig.suptitle("Fig. 4 — NACA 23010 (Appendix II data), M = 0.4, k = 0.125: lift and moment "
                 "(the paper's measured data, ref. 13, are not in the repository)", fontsize=10.5)
    figure_legend(fig, bottom=0.05)
    save(fig, out_dir, "fig4_naca23010", written)


def figure_fig5(runs, tau_runs, out_dir, written):
    fig, axes = pyplot().subplots(2, 2, figsize=(11, 8.4))
    for ax, letter, (theta0, phi) in zip(axes.flat, "abcd", ((6, 0), (6, 180), (12, 0), (12, 180))):
        key = f"pulsating_theta{theta0}_phi{phi}"
        for model in ("modified", "petot"):
            plot_loop(ax, runs[(key, model)], "CL")
        plot_loop(ax, tau_runs[key], "CL", color="#5d9c3f", lw=1.0, ls=":", arrows=False,
                  label="modified, reading τ = ∫V dt/b")
        ax.set_title(f"{letter}) θ = {theta0} + 6 cos(0.314τ + {phi}°) deg", fontsize=9.5)
        finish(ax, "angle of attack θ (deg)", "CL")
    fig.suptitle("Fig. 5 — NACA 0012 pitching in pulsating flow V = 6[1 + 0.356 cos(0.314τ)] m/s, "
                 "τ = V0 t/b: lift (the paper's measured data, ref. 9, are not in the repository)",
                 fontsize=10)
    figure_legend(fig, bottom=0.05)
    save(fig, out_dir, "fig5_pulsating_lift", written)


def figure_fig6(runs, out_dir, written):
    fig, axes = pyplot().subplots(1, 2, figsize=(12, 4.8), sharey=True)
    for ax, (prefix, what) in zip(axes, (("steady6", "a) pitching, V = 6 m/s"),
                                         ("pulsating", "b) pitching in V = 6[1 + 0.356 cos(0.314τ)] m/s"))):
        for theta0, color in ((6, "#2e8b57"), (12, "#1f4e9c")):
            key = f"{prefix}_theta{theta0}_phi0"
            plot_loop(ax, runs[(key, "modified")], "CD", color=color, lw=1.8,
                      label=f"modified, θ = {theta0} + 6 cos(0.314τ) deg")
            plot_loop(ax, runs[(key, "petot")], "CD", color="#c0392b", lw=1.0, arrows=False,
                      label="Petot (the same drag equations: coincides)")
        ax.set_title(what, fontsize=9.5)
        finish(ax, "angle of attack θ (deg)", "CD")
    fig.suptitle("Fig. 6 — NACA 0012, θ = θ0 + 6 cos(0.314τ + Φ) deg, Φ = 0: drag "
                 "(θ0 not given for Fig. 6: both 6 and 12 deg shown)", fontsize=10.5)
    figure_legend(fig, ncol=2, bottom=0.16)
    save(fig, out_dir, "fig6_drag", written)


def figure_fig7(runs, out_dir, written):
    fig, axes = pyplot().subplots(2, 3, figsize=(15, 8.4))
    for row, theta0 in enumerate((6, 12)):
        for col, name in enumerate(("CL", "CM", "CD")):
            ax = axes[row, col]
            for model in ("modified", "petot"):
                plot_loop(ax, runs[(f"combined_theta{theta0}", model)], name)
            ax.set_title(f"{'ab'[row]}) θ0 = {theta0} deg", fontsize=9.5)
            finish(ax, r"effective angle $\theta_{eff} = \theta + \dot{h}/V$ (deg)", name)
    fig.suptitle("Fig. 7 — NACA 0012, θ = θ0 + 6 cos(25t) deg, h = 0.42 sin(25t) m, "
                 "V = 100 + 39.6 cos(25t) m/s, b = 0.2 m (k = 0.05), M = V/330", fontsize=10.5)
    figure_legend(fig, bottom=0.05)
    save(fig, out_dir, "fig7_pitch_plunge_pulsating", written)


# --------------------------------------------------------------------------- summary


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--fmu", default=str(DEFAULT_FMU), help="the DynamicStall FMU")
    p.add_argument("--out", default=str(REPO / "docs" / "validation"),
                   help="folder of summary.md and summary.json")
    p.add_argument("--fmu-docs", default=str(REPO / "modelDescription" / "DynamicStall" / "documentation"),
                   help=f"folder of the figures, {FIGURE_PREFIX}<figure>.png: the FMU's documentation/ "
                        "(scripts/build-fmu packages it)")
    p.add_argument("--points-per-cycle", type=int, default=1440,
                   help="communication points per cycle of the plotted runs, 1 (>= 1; the paper's step "
                        "is used where it is finer)")
    p.add_argument("--check", action="store_true",
                   help="recompute and compare with the committed summary.json (tolerance "
                        f"|new − committed| <= {CHECK_RTOL:g}·|committed| + {CHECK_ATOL:g}); writes nothing; "
                        "exit 1 when a number moved")
    p.add_argument("--no-build", action="store_true",
                   help="scripts/validate only: use the FMU as it is (no build before, no repackaging after)")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    parser.check_at_least("--points-per-cycle", args.points_per_cycle, 1)
    out_dir, fmu_docs = pathlib.Path(args.out), pathlib.Path(args.fmu_docs)
    committed = out_dir / "summary.json"
    if args.check and not committed.is_file():
        parser.bad("--check", f"{shown(committed)} not found: nothing to compare with (run scripts/validate first)")
    if not args.check:  # --check writes nothing
        parser.check_output("--out", out_dir, folder=True)
        parser.check_output("--fmu-docs", fmu_docs, folder=True)
    parser.arguments_checked()
    if not pathlib.Path(args.fmu).is_file():
        parser.bad("--fmu", f"{args.fmu} not found (build it with scripts/build-fmu)")
    try:
        with Fmu(pathlib.Path(args.fmu)) as fmu:
            m = measure(fmu, args.points_per_cycle)
    except Exception as e:  # an FMU that refuses a case: the reason, no traceback
        return fail(PROG, f"a validation run failed: {type(e).__name__}: {e}")
    numbers = collect_numbers(m)
    if args.check:
        return check_numbers(numbers, json.loads(committed.read_text()), committed)

    out_dir.mkdir(parents=True, exist_ok=True)
    fmu_docs.mkdir(parents=True, exist_ok=True)
    print(f"{PROG}: figures", file=sys.stderr)
    written: list[pathlib.Path] = []
    runs, tau_runs = m["runs"], m["tau_runs"]
    figure_theodorsen(m["responses"], fmu_docs, written)
    figure_fig2(runs, fmu_docs, written)
    figure_fig3(runs, fmu_docs, written)
    figure_fig4(runs, fmu_docs, written)
    figure_fig5(runs, tau_runs, fmu_docs, written)
    figure_fig6(runs, fmu_docs, written)
    figure_fig7(runs, fmu_docs, written)
    stems = [p.name[len(FIGURE_PREFIX):-len(".png")] for p in written]
    assert sorted(stems) == sorted(FMU_FIGURES), stems
    figures = pathlib.Path(os.path.relpath(fmu_docs, out_dir)).as_posix()
    (out_dir / "summary.md").write_text(summary_text(m, figures))
    (out_dir / "summary.json").write_text(json.dumps(numbers, indent=1, sort_keys=True) + "\n")
    print(f"  wrote {shown(out_dir / 'summary.md')} and {shown(out_dir / 'summary.json')}", file=sys.stderr)
    return 0


def measure(fmu: Fmu, ppc: int) -> dict:
    """Every run of the validation (about 90 through the FMU), with a progress display."""
    cases = vc.paper_cases()
    models = ("modified", "petot")
    all_cases = {**cases, **vc.frame_condition_cases()}
    convergence_keys = ("pitch_k0.1", "naca23010_plunge", "pulsating_theta12_phi180", "combined_theta12")
    total = (2 * 2 * len(vc.THEODORSEN_K)) + 4 * len(all_cases) + 4 + len(convergence_keys) + 1
    with Progress(total, f"{PROG}: runs through the FMU", "runs") as progress:
        progress.note("Theodorsen")
        responses = []
        for motion in ("pitch", "plunge"):
            for model in models:
                for k in vc.THEODORSEN_K:
                    responses.append(vc.theodorsen_response(fmu, model, motion, k))
                    progress.update()
        runs, paper_runs = {}, {}
        for key, case in all_cases.items():
            progress.note(key)
            for model in models:
                runs[(key, model)] = vc.run_case(fmu, case, model, points_per_cycle=ppc)
                paper_runs[(key, model)] = vc.run_case(fmu, case, model, points_per_cycle=None)
                progress.update(2)
        tau_runs = {}
        progress.note("τ = ∫V dt/b")
        for theta0 in (6, 12):
            for phi in (0, 180):
                case = vc.pulsating_case(theta0, phi, reading="integral")
                tau_runs[f"pulsating_theta{theta0}_phi{phi}"] = vc.run_case(fmu, case, "modified",
                                                                             points_per_cycle=ppc)
                progress.update()
        progress.note("convergence")
        convergence = []
        for key in convergence_keys:
            fine = vc.run_case(fmu, cases[key], "modified", points_per_cycle=4 * ppc).last_cycle()
            rows = [(key, cases[key].figure)]
            for run in (paper_runs[(key, "modified")], runs[(key, "modified")]):
                last = run.last_cycle()
                rows.append((float(last["CL"].max()), float(last["CL"].min()), run.steps_per_cycle))
            rows.append((float(fine["CL"].max()), float(fine["CL"].min()), 4 * ppc))
            convergence.append(rows)
            progress.update()
        substep_check = vc.run_case(fmu, cases["naca23010_plunge"], "modified", points_per_cycle=None,
                                    extra_params={"max_step": 1e-5}).last_cycle()
        progress.update()
    return {"cases": cases, "models": models, "ppc": ppc, "responses": responses, "runs": runs,
            "paper_runs": paper_runs, "tau_runs": tau_runs, "convergence": convergence,
            "substep_check": substep_check}


# --------------------------------------------------------------------------- numbers


def collect_numbers(m: dict) -> dict:
    """Every number summary.md quotes, unrounded, by a stable name (summary.json)."""
    runs, paper_runs, models = m["runs"], m["paper_runs"], m["models"]
    out: dict[str, float] = {}
    for r in m["responses"]:
        base = f"theodorsen.{r.motion}.k{r.k:g}.{r.model}"
        out[f"{base}.c_error_of_approximation"] = r.c_error_of_approximation
        out[f"{base}.delta_c"] = r.delta_c
        out[f"{base}.delta_c_sigma"] = r.delta_c_sigma
        out[f"{base}.amplitude_error"] = r.amplitude_error
        out[f"{base}.phase_error_deg"] = r.phase_error_deg
    for frame, _, _, k in vc.FRAMES:
        loop = vc.read_measured(frame)
        for name, value in vc.loop_extremes(loop.cl[:, 1], loop.cm[:, 1]).items():
            out[f"measured.{frame}.{name}"] = value
        out[f"measured.{frame}.CD max"] = float(np.max(loop.cd[:, 1]))
        for label, key, model in [*((model, f"pitch_k{k:g}", model) for model in models),
                                  ("modified at frame M, k", f"pitch_{frame}", "modified")]:
            last = runs[(key, model)].last_cycle()
            for name, value in vc.loop_extremes(last["CL"], last["CM"]).items():
                out[f"measured_case.{frame}.{label}.{name}"] = value
        out[f"measured_case.{frame}.modified.CD max"] = float(np.max(runs[(f"pitch_k{k:g}", "modified")]
                                                                 .last_cycle()["CD"]))
    for key, case in m["cases"].items():
        for model in models:
            out[f"closure.{key}.{model}.paper_step"] = paper_runs[(key, model)].closure()
            out[f"closure.{key}.{model}.figure"] = runs[(key, model)].closure()
        last = runs[(key, "modified")].last_cycle()
        stalled_part = np.mean(np.abs(np.degrees(last["alpha_eff"])) >= 15 * (1 - last["mach"] ** 2)) \
            if case.params["airfoil"] == "naca0012" else 0.0
        out[f"case.{key}.period_s"] = case.period_s
        out[f"case.{key}.cycles"] = runs[(key, "modified")].n_cycles
        out[f"case.{key}.time_past_stall"] = float(stalled_part)
    for key, run in m["tau_runs"].items():
        mean_last, tau_last = runs[(key, "modified")].last_cycle(), run.last_cycle()
        out[f"tau.{key}.mean.CL max"] = float(mean_last["CL"].max())
        out[f"tau.{key}.mean.CL min"] = float(mean_last["CL"].min())
        out[f"tau.{key}.integral.CL max"] = float(tau_last["CL"].max())
        out[f"tau.{key}.integral.CL min"] = float(tau_last["CL"].min())
        out[f"tau.{key}.integral.closure"] = run.closure()
    for (key, _), *grids in m["convergence"]:
        for cl_max, cl_min, n in grids:
            out[f"convergence.{key}.{n}.CL max"] = cl_max
            out[f"convergence.{key}.{n}.CL min"] = cl_min
    out["plunge_paper_step.CL max"] = float(paper_runs[("naca23010_plunge", "modified")].last_cycle()["CL"].max())
    out["plunge_paper_step_substeps.CL max"] = float(m["substep_check"]["CL"].max())
    for key in ("steady6_theta6_phi0", "pitch_k0.1"):
        last = runs[(key, "modified")].last_cycle()
        out[f"drag.{key}.CD min"] = float(last["CD"].min())
        out[f"drag.{key}.CD max"] = float(last["CD"].max())
    out["points_per_cycle"] = m["ppc"]
    return {k: float(v) for k, v in out.items()}


def check_numbers(numbers: dict, committed: dict, path: pathlib.Path) -> int:
    """Compares the numbers just computed with the committed ones; 1 when any moved."""
    moved, missing, new = [], sorted(set(committed) - set(numbers)), sorted(set(numbers) - set(committed))
    for name in sorted(set(numbers) & set(committed)):
        a, b = committed[name], numbers[name]
        if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)):
            if not (a == b or (a is not None and b is not None and math.isnan(a) and math.isnan(b))):
                moved.append((name, a, b))
            continue
        if abs(b - a) > CHECK_RTOL * abs(a) + CHECK_ATOL:
            moved.append((name, a, b))
    for name, a, b in moved:
        print(f"{PROG}: moved: {name}: committed {a!r}, now {b!r}", file=sys.stderr)
    for name in missing:
        print(f"{PROG}: no longer computed: {name}", file=sys.stderr)
    for name in new:
        print(f"{PROG}: not in {shown(path)}: {name}", file=sys.stderr)
    if moved or missing or new:
        return fail(PROG, f"--check: {len(moved)} of {len(committed)} numbers moved beyond "
                          f"{CHECK_RTOL:g}·|committed| + {CHECK_ATOL:g}, {len(missing)} missing, {len(new)} new "
                          f"(against {shown(path)})")
    print(f"{PROG}: --check: all {len(numbers)} numbers of {shown(path)} reproduced within "
          f"{CHECK_RTOL:g}·|committed| + {CHECK_ATOL:g}")
    return 0


# --------------------------------------------------------------------------- summary


def summary_text(m: dict, figures: str) -> str:
    """docs/validation/summary.md; `figures`: the figures' folder relative to it."""
    cases, models, ppc = m["cases"], m["models"], m["ppc"]
    responses, runs, paper_runs, tau_runs = m["responses"], m["runs"], m["paper_runs"], m["tau_runs"]
    theodorsen = vc.theodorsen_table(responses)
    measured_rows = []
    for frame, mach, k_frame, k in vc.FRAMES:
        loop = vc.read_measured(frame)
        meas = vc.loop_extremes(loop.cl[:, 1], loop.cm[:, 1])
        cells = [f"{frame[5:]} (M {mach:.3f}, k {k_frame:.3f})", f"{k:g}"]
        for name in ("CL max", "CL min", "CM min"):
            values = [meas[name]]
            for model in models:
                values.append(vc.loop_extremes(runs[(f"pitch_k{k:g}", model)].last_cycle()["CL"],
                                               runs[(f"pitch_k{k:g}", model)].last_cycle()["CM"])[name])
            values.append(vc.loop_extremes(runs[(f"pitch_{frame}", "modified")].last_cycle()["CL"],
                                           runs[(f"pitch_{frame}", "modified")].last_cycle()["CM"])[name])
            cells.append(" / ".join(f"{v:.3f}" for v in values))
        measured_rows.append(cells)
    measured_table = md_table(
        ["frame (measured at)", "paper k", "CL max: measured / modified / Petot / modified at frame M, k",
         "CL min: same order", "CM min: same order"], measured_rows)
    drag_rows = []
    for frame, mach, k_frame, k in vc.FRAMES:
        loop = vc.read_measured(frame)
        last = runs[(f"pitch_k{k:g}", "modified")].last_cycle()
        drag_rows.append([frame[5:], f"{k:g}", f"{np.max(loop.cd[:, 1]):.3f}", f"{np.max(last['CD']):.3f}"])
    drag_table = md_table(["frame", "paper k", "CD max measured", "CD max modified"], drag_rows)

    case_rows = []
    for key, case in cases.items():
        closures = []
        for model in models:
            closures.append(f"{paper_runs[(key, model)].closure():.1e} / {runs[(key, model)].closure():.1e}")
        last = runs[(key, "modified")].last_cycle()
        stalled_part = np.mean(np.abs(np.degrees(last["alpha_eff"])) >= 15 * (1 - last["mach"] ** 2)) \
            if case.params["airfoil"] == "naca0012" else 0.0
        case_rows.append([case.figure, f"`{key}`", case.title, f"{case.period_s:.5f}",
                          f"{runs[(key, 'modified')].n_cycles}", *closures,
                          f"{100 * stalled_part:.0f} %"])
    case_table = md_table(["figure", "case", "motion", "period (s)", "cycles", "closure modified (paper step / figure)",
                           "closure Petot (same)", "time past θd (modified)"], case_rows)
    tau_rows = []
    for key, run in tau_runs.items():
        mean_last = runs[(key, "modified")].last_cycle()
        tau_last = run.last_cycle()
        tau_rows.append([f"`{key}`", f"{mean_last['CL'].max():.3f} / {mean_last['CL'].min():.3f}",
                         f"{tau_last['CL'].max():.3f} / {tau_last['CL'].min():.3f}", f"{run.closure():.1e}"])
    tau_table = md_table(["case", "CL max / min, τ = V0 t/b", "CL max / min, τ = ∫V dt/b", "closure (τ integral)"],
                         tau_rows)
    convergence = [[key, figure] + [f"{cl_max:.4f} / {cl_min:.4f} ({n})" for cl_max, cl_min, n in grids]
                   for (key, figure), *grids in m["convergence"]]
    convergence_table = md_table(
        ["case", "figure", "CL max / min at the paper's step (points per cycle)", f"same, {ppc} points",
         f"same, {4 * ppc} points"], convergence)

    under, cm_errors, cd_errors = [], [], []
    for frame, _, _, k in vc.FRAMES:
        loop = vc.read_measured(frame)
        last = runs[(f"pitch_k{k:g}", "modified")].last_cycle()
        d = np.max(loop.cl[:, 1]) - np.max(last["CL"])
        under.append(f"{d:.2f} at k = {k:g} ({100 * d / np.max(loop.cl[:, 1]):.0f} %)")
        cm_errors.append(abs(np.min(last["CM"]) - np.min(loop.cm[:, 1])) / abs(np.min(loop.cm[:, 1])))
        cd_errors.append(abs(np.max(last["CD"]) - np.max(loop.cd[:, 1])) / np.max(loop.cd[:, 1]))
    k01 = {model: runs[("pitch_k0.1", model)].last_cycle()["CL"].min() for model in models}

    def percent_range(values):
        return f"{100 * min(values):.0f}–{100 * max(values):.0f} %"

    slope = vc.appendix_lift_slope_per_rad("naca0012", vc.THEODORSEN_MACH)
    sigma = 2 * math.pi / math.sqrt(1 - vc.THEODORSEN_MACH**2)
    worst_modified_pitch = max(r.delta_c for r in responses if r.model == "modified" and r.motion == "pitch")
    return SUMMARY.format(
        figures=figures, prefix=FIGURE_PREFIX, rtol=f"{CHECK_RTOL:g}", atol=f"{CHECK_ATOL:g}",
        theodorsen=theodorsen, slope=slope, sigma=sigma, ratio=sigma / slope,
        worst_modified_pitch=worst_modified_pitch,
        measured_table=measured_table, under=", ".join(under),
        clmin_modified=k01["modified"], clmin_petot=k01["petot"],
        clmin_measured=float(np.min(vc.read_measured("frame9217").cl[:, 1])),
        cm_errors=percent_range(cm_errors), cd_errors=percent_range(cd_errors), drag_table=drag_table,
        case_table=case_table, tau_table=tau_table,
        convergence_table=convergence_table, ppc=ppc, fine=4 * ppc,
        cd6_min=runs[("steady6_theta6_phi0", "modified")].last_cycle()["CD"].min(),
        cd6_max=runs[("steady6_theta6_phi0", "modified")].last_cycle()["CD"].max(),
        cd_fig3_min=runs[("pitch_k0.1", "modified")].last_cycle()["CD"].min(),
        plunge_paper=paper_runs[("naca23010_plunge", "modified")].last_cycle()["CL"].max(),
        plunge_paper_substeps=m["substep_check"]["CL"].max(),
        plunge_fine=convergence[1][4].split(" / ")[0])


SUMMARY = """# Validation of the DynamicStall FMU

Every case of Section III.A of Laxman & Venkatesan (2007), *J. Aircraft* 44(4),
DOI 10.2514/1.24587 ("the paper"), run through the packaged FMU with fmpy, and the
attached-flow comparison with Theodorsen's theory (issue 3). Every number on this page
was measured by `scripts/validate`, which regenerates the page, `summary.json` (the same
numbers, unrounded) and the figures (in the FMU's documentation folder,
`modelDescription/DynamicStall/documentation/`). The results are deterministic: the files
do not change from one run to the next on an unchanged tree, and `scripts/validate --check`
recomputes every number and fails where one moved by more than
{rtol}·|committed| + {atol} from `summary.json`.

## How to reproduce

```
scripts/validate                      # builds the FMU, runs every case, writes docs/validation/ and
                                      # modelDescription/DynamicStall/documentation/validation_*.png,
                                      # repackages the FMU
scripts/validate --check              # recomputes, compares with summary.json, writes nothing
.venv/bin/python -m pytest -q tests/python/test_theodorsen.py -s     # the Theodorsen table, asserted
.venv/bin/python -m pytest -q tests/python/test_paper_cases.py -s    # every case, loop closure, measured loops
.venv/bin/python -m pytest -q tests/python/test_core_vs_fmu.py       # FMU = Rust core to 1e-12
scripts/test --full                   # everything, with the convergence checks (marker `full`)
```

How the FMU is driven: `fmpy.fmi2.FMU2Slave`, `rates = inputs`, the exact analytic rates of
each motion, the outputs read right after the inputs of each instant are set (so they belong
to that instant); a uniform grid that divides the period, so that every cycle samples the
same phases. Figures: {ppc} communication points per cycle; the loop-closure test and the
tables marked "paper's step" use the paper's step 0.00314 s, shortened to divide the period.
The cases are defined in `python/dynstall/cases.py` (module `dynstall.cases`).

## Readings of the paper (ambiguities and the choice made)

1. **τ = Vt/b when V varies (Figs. 5–7).** Read as τ = V0 t/b with the mean velocity V0: every
   motion is harmonic in t at ω = k V0/b (Figs. 5–6: ω = 0.314·6/0.2 = 9.42 rad/s). Why: the
   experiment the paper compares with (its ref. 9) drives V and θ with a cam as harmonic
   functions of t, and k is then the reduced frequency on the mean speed; Fig. 7's pulsating
   case is written in t directly with k = ωb/V0 (ω = 25 rad/s, k = 0.05), the same convention. The
   alternative τ = (1/b)∫V dt (the distance travelled in semichords) makes V and θ harmonic in
   τ, not in t, and the period 1/√(1 − 0.356²) = 1.07 times longer; it is implemented too
   (`TauIntegral`), its loops close as well and it changes the loops little (table below, and
   the dotted curves of Fig. 5). The literal τ = V(t)·t/b is not periodic and was discarded.
2. **Mach number in pulsating flow**: M = V/330 at every instant (the FMU's default
   `mach_from_velocity = true`, `docs/models.md` §6); in Figs. 5–6 M ≤ 0.025 anyway.
3. **Coefficients in pulsating flow** are normalized by the instantaneous dynamic pressure
   ½ρV² (docs/contract.md, "Conventions"); the paper does not say which it uses.
4. **Figs. 2–3 against the data**: the model runs at the paper's conditions (M = 0.3, k = 0.1,
   0.05, 0.03, θ = 15 + 10 cos kτ) and, for the table, also at each frame's own M and k. The
   frames are at k = 0.098, 0.049 and **0.024**: no frame in `data/mcalister1982` is at the
   paper's k = 0.03; frame 9213 (k = 0.024) is the nearest and is the one plotted in Fig. 3a.
   The frames write α = 15 + 10 sin kτ: only the phase differs, the loops against α are the same.
5. **Fig. 4b, plunge**: the paper gives θ_eff = 0.26 + 3.10 sin(0.125τ) deg with a fixed pitch of
   0.26 deg; read as ḣ/V = 3.10 deg·sin(0.125τ) (ḣ/V in rad as the model's α_eff = θ + ḣ/V),
   i.e. h = −(V·3.10°/ω) cos ωt = −0.0866 m·cos ωt, positive down, V = 132 m/s (M = 0.4).
6. **Fig. 6**: θ0 is not given for the drag figure; both θ0 = 6 and 12 deg are shown, Φ = 0, for
   a) pitching at constant V = 6 m/s and b) the same in the pulsating flow.
7. **Fig. 7**: "h̄ = h̄ sin ωt" read as h = 0.42 sin(ωt) m, positive down as the paper's
   W0 = ḣ + Vθ implies; θ = θ0 + 6 cos(ωt) deg (Φ = 0); x-axis θ_eff = θ + ḣ/V.
8. **Section III.A's b = 0.2 m** for every case, including Figs. 5–6 (the experiment's chord
   differs; with k and M given, b only scales time).
9. **Petot's C(k)** in the Theodorsen comparison is (λ + α̃ik)/(λ + ik) with λ, α̃ at the run's
   Mach number 0.05; the issue's bound 0.058 is that of Eq. 14 (M = 0).

## Attached flow against Theodorsen

NACA 0012 at M = 0.05 (`mach_from_velocity = false`), V = 50 m/s, b = 0.2 m; θ = 1° cos ωt about
the quarter chord, or plunge with ḣ/V = 1° cos ωt; 2048 points per cycle, the last two cycles
fitted after a transient of τ = 100. Truth: Theodorsen's lift (a = −1/2, plunge positive down),
noncirculatory + circulatory, C(k) from scipy's Hankel functions, the circulatory slope 2π
replaced by the model's ∂CzL/∂θ = {slope:.4f}/rad (Appendix I at M = 0.05). |ΔC| is the lift error
divided by the circulatory lift with C = 1 (slope·Q/V, Q = ḣ + Vθ + bθ̇), i.e. the error as an
error in C(k); "|C_model − C|" is the error of the model's own C(k) at that k. Phase error
= arg(CL_FMU/CL_Theodorsen), amplitude error = |CL_FMU|/|CL_Theodorsen| − 1.

{theodorsen}

![Theodorsen comparison]({figures}/{prefix}theodorsen.png)

**Finding: the pitch-rate term.** The ONERA lift equations (Eq. 2, Eq. 17) multiply W1 = bθ̇
by σ = 2π/√(1 − M²) = {sigma:.4f}/rad, not by ∂CzL/∂θ; with Appendix I's p0 = 0.1/deg the
pitch-rate part of the circulation is {ratio:.3f} times Theodorsen's with the same slope. In
plunge (no W1) both models are within the error of their C(k) at every k. In pitch the
modified model reaches |ΔC| = {worst_modified_pitch:.4f} at k = 1, beyond Eq. 15's 0.029 —
against Theodorsen with σ on the bθ̇ term (column "σ on bθ̇") every case is within its own C(k)
error again. The model is implemented as printed; `test_theodorsen.py` asserts both readings
and marks the k = 1 pitch case against the plain-slope reading as a strict expected failure.
Also: the largest |C(k) of Eq. 15 − C(k)| over k = 0.005…2 is 0.02926, at k ≈ 0.05, so the
issue's "0.029" is that value rounded down.

## Pitching NACA 0012 against the measured loops (Figs. 2–3)

θ = 15 + 10 cos(kτ) deg, M = 0.3 (V = 99 m/s, b = 0.2 m); measured: McAlister et al. (1982),
NASA TM-84245, `data/mcalister1982/` (digitized points; repeated frames at the same
conditions differ by about 0.1 in CL max). Each cell: measured / modified / Petot / modified
at the frame's own M and k ({ppc} points per cycle).

{measured_table}

{drag_table}

The paper says the modified model "slightly underpredicts" the measured CL max (Fig. 2) and
follows the reattachment better than Petot's model. Measured here: the modified model
underpredicts CL max at every k, by {under}; where that exceeds the frame-to-frame scatter
of 0.1, "slightly" does not describe it. At k = 0.1 its CL min (reattachment) is
{clmin_modified:.3f} against Petot's {clmin_petot:.3f} (measured {clmin_measured:.3f}), and its CL max
is above Petot's at every k. CM min is underpredicted by {cm_errors} and the CD peak by
{cd_errors} (relative), more than CL max — the paper's "better for lift than for moment and
drag". These statements are asserted by `test_paper_cases.py`.

![Fig. 2]({figures}/{prefix}fig2_pitch_k0.1_lift.png)
![Fig. 3a]({figures}/{prefix}fig3a_pitch_k0.03.png)
![Fig. 3b]({figures}/{prefix}fig3b_pitch_k0.05.png)
![Fig. 3c]({figures}/{prefix}fig3c_pitch_k0.1.png)

## Every case: runs, loop closure

Closure = the largest change of CL, CM or CD from the second-to-last to the last cycle,
sample by sample (the test requires < 1e-6); cycles = start transient (τ = 259, e⁻²⁵ of the
slowest attached-flow mode) + 2. "Time past θd": fraction of the cycle with |α_eff| ≥ 15(1 − M²).

{case_table}

![Fig. 4]({figures}/{prefix}fig4_naca23010.png)
![Fig. 5]({figures}/{prefix}fig5_pulsating_lift.png)
![Fig. 6]({figures}/{prefix}fig6_drag.png)
![Fig. 7]({figures}/{prefix}fig7_pitch_plunge_pulsating.png)

The paper's measured data of Figs. 4–6 (its refs. 13 and 9) are not in the repository; those
figures show the two models only. Moment and drag follow the same equations (4–7) in both
models and do not depend on the lift states, so their curves coincide.

**Observation: attached-flow drag and the σd reading.** Below stall the drag state Γd2 is never
forced, so CD = CdL + σd bẆ0/V² exactly, with σd = 0.003θ (θ in degrees, the core's reading of
σd = 0.003θ − 0.04|ΔCz|, `docs/models.md` §3). In Fig. 6a with θ0 = 6 deg (never stalled) this
term makes the drag loop span CD = {cd6_min:.3f} … {cd6_max:.3f} around CdL = 0.008 — negative on the
downstroke; in Fig. 3c (k = 0.1) the loop dips to {cd_fig3_min:.3f}. With θ in radians the term would
be 57 times smaller and the attached-flow drag would stay at 0.008 ± 0.001. The paper reports
"very good correlation" of Fig. 6 with the measured drag; its figure is not in our text copy of
the paper, so it remains the place to check the degree reading against.

Reading of τ in pulsating flow (modified model, {ppc} points per cycle):

{tau_table}

## Finding: the FMU is first-order accurate in the communication step

With `rates = inputs` the FMU extrapolates each input along its rates over a communication
step (a Taylor polynomial: θ, θ̇ and θ̈ of the step's start), so θ̈, ḧ and V̇ are held constant
across the step. They force the attached-flow states directly (Ẇ0, Ẇ1 in Eq. 2 and in the Eq. 17
realization), so the result has an error proportional to the communication step H, whatever
`max_step` is: substeps do not remove it. Modified model, CL max / CL min of the last cycle:

{convergence_table}

Fig. 4b plunge at the paper's step: CL max {plunge_paper:.4f}; with `max_step = 1e-5` (about 300
substeps per step) {plunge_paper_substeps:.4f}; with {fine} points per cycle {plunge_fine}. The
figures use {ppc} points per cycle, where the loop extremes are within 0.003 of those at
{fine} points (`test_loops_converge_with_the_communication_step`, marker `full`).
"""


if __name__ == "__main__":
    main()
