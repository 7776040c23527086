"""Attached-flow lift of the Petot and modified models, through the FMU, against
Theodorsen's exact theory (NACA Report 496) — issue 3's first validation item.

Truth: Theodorsen's lift for harmonic pitch about the quarter chord (a = −1/2) and plunge
(positive down), noncirculatory + circulatory, with C(k) = H1⁽²⁾/(H1⁽²⁾ + iH0⁽²⁾) from
scipy's Hankel functions and the circulatory slope 2π replaced by the model's own
∂CzL/∂θ at the Mach number of the run (Appendix I, Eq. A1: p0 = 0.1(1 − M⁸)/√(1 − M²)
per degree). Written out in dynstall.cases.theodorsen_cl, independently of the FMU.

The runs: NACA 0012 at M = 0.05 (mach_from_velocity = false), V = 50 m/s, b = 0.2 m,
θ = 1° cos ωt or ḣ/V = 1° cos ωt, k = ωb/V = 0.05, 0.1, 0.2, 0.5, 1, rates = inputs with
exact rates, 2048 communication points per cycle, the last two cycles fitted after a
transient of τ = 100.

Error measure: |ΔC| = |CL_FMU − CL_Theodorsen| / |slope·Q/V|, Q = ḣ + Vθ + bθ̇ (the
circulatory lift with C = 1): the lift error expressed as an error in C(k), so that it
can be compared with the error of each model's approximation of C(k) (Eq. 15 for the
modified model, Petot's first-order (λ + α̃ik)/(λ + ik) for Petot's).

Finding (see docs/validation/summary.md): the ONERA lift equations multiply the
pitch-rate term W1 = bθ̇ by σ = 2π/√(1 − M²), not by ∂CzL/∂θ; with Appendix I's
p0 = 0.1/deg (5.73/rad) the pitch-rate part of the circulation is 9.7 % stronger than in
Theodorsen's theory with the same slope. In pitch, the modified model's lift at k = 1 is
therefore off by |ΔC| = 0.032, beyond the 0.029 of Eq. 15 (strict xfail below). Against
Theodorsen with σ on the bθ̇ term, every case is within the error of its own C(k).

Run with `-s` to see the table.
"""

import math

import numpy as np
import pytest

from dynstall import cases as vc

MODELS = ("modified", "petot")
MOTIONS = ("pitch", "plunge")

# Beyond the error of C(k) itself, the lift may differ by (i) the FMU's time
# discretization, first order in the communication step: ≤ 0.0012 in |ΔC| at 2048
# points per cycle (measured: the change of CL from 1024 to 2048 points, which for a
# first-order error equals the error left at 2048), and (ii) the model's Mach-corrected
# noncirculatory coefficients s, k̃ at M = 0.05 (π and π/2 at M = 0; 0.36 % and 0.49 %
# smaller: ≤ 0.002 in |ΔC| at k = 1).
ALLOWANCE_PER_K = 0.003
ALLOWANCE_NUMERICAL = 0.0015


def largest_c_error(model: str) -> float:
    """max over k = 0.005…2 of |C_approx(ik) − C(k)| (issue 3: 0.029 for Eq. 15, 0.058
    for the first-order C of Eq. 14, i.e. Petot's at M = 0)."""
    ks = np.geomspace(0.005, 2.0, 4001)
    if model == "modified":
        return max(abs(vc.eq15_c(k) - vc.theodorsen_c(k)) for k in ks)
    return max(abs(vc.petot_c(k, 0.0) - vc.theodorsen_c(k)) for k in ks)


def test_bounds_are_the_issues():
    """The bounds computed here are the issue's 0.029 and 0.058, rounded."""
    assert round(largest_c_error("modified"), 3) == 0.029
    assert round(largest_c_error("petot"), 3) == 0.058


def test_theodorsen_c_known_values():
    """C(k) from the Hankel functions against the classical tabulated values (e.g.
    Bisplinghoff, Ashley & Halfman, Aeroelasticity, 1955) F(0.1) = 0.832,
    G(0.1) = −0.172, F(1) = 0.539, G(1) = −0.100, and the limits C(0) = 1, C(∞) = 1/2."""
    for k, f, g in ((0.1, 0.832, -0.172), (1.0, 0.539, -0.100)):
        c = vc.theodorsen_c(k)
        assert abs(c.real - f) < 1.5e-3 and abs(c.imag - g) < 1.5e-3, (k, c)
    assert abs(vc.theodorsen_c(1e-6) - 1) < 1e-4
    assert abs(vc.theodorsen_c(1e4) - 0.5) < 1e-4


@pytest.fixture(scope="module")
def responses(fmu_path, unzip_dir, model_description):
    fmu = vc.Fmu(fmu_path, unzip_dir=unzip_dir, model_description=model_description)
    out = {}
    for motion in MOTIONS:
        for model in MODELS:
            for k in vc.THEODORSEN_K:
                out[(model, motion, k)] = vc.theodorsen_response(fmu, model, motion, k)
    print("\nAttached flow against Theodorsen (NACA 0012, M = 0.05, slope "
          f"{vc.appendix_lift_slope_per_rad('naca0012', vc.THEODORSEN_MACH):.4f}/rad):")
    print(vc.theodorsen_table(list(out.values())))
    return out


@pytest.mark.parametrize("k", vc.THEODORSEN_K)
@pytest.mark.parametrize("model", MODELS)
def test_plunge_lift_within_the_error_of_its_c(responses, model, k):
    """Plunge (W1 = 0): the lift differs from Theodorsen's by no more than the model's
    C(k) differs from the exact C(k) at that k, plus the allowance."""
    r = responses[(model, "plunge", k)]
    assert r.delta_c <= r.c_error_of_approximation + ALLOWANCE_PER_K, (
        f"{model} plunge k = {k}: |ΔC| = {r.delta_c:.4f}, its C(k) is off by "
        f"{r.c_error_of_approximation:.4f}")


@pytest.mark.parametrize("k", vc.THEODORSEN_K)
@pytest.mark.parametrize("model", MODELS)
def test_pitch_lift_within_the_error_of_its_c_with_sigma_on_pitch_rate(responses, model, k):
    """Pitch about the quarter chord, against Theodorsen with the model's split of the
    slope (∂CzL/∂θ on θ, σ = 2π/√(1 − M²) on bθ̇): within the error of its C(k)."""
    r = responses[(model, "pitch", k)]
    assert r.delta_c_sigma <= r.c_error_of_approximation + ALLOWANCE_PER_K, (
        f"{model} pitch k = {k}: |ΔC| = {r.delta_c_sigma:.4f}, its C(k) is off by "
        f"{r.c_error_of_approximation:.4f}")


def _global_cases():
    cases = []
    for motion in MOTIONS:
        for model in MODELS:
            for k in vc.THEODORSEN_K:
                marks = ()
                if (model, motion, k) == ("modified", "pitch", 1.0):
                    marks = pytest.mark.xfail(strict=True, reason=(
                        "the printed pitch-rate slope σ = 2π/β exceeds ∂CzL/∂θ = p0 by 9.7 %: "
                        "|ΔC| = 0.032 > 0.029 (see the module docstring)"))
                cases.append(pytest.param(model, motion, k, marks=marks,
                                          id=f"{model}-{motion}-k{k:g}"))
    return cases


@pytest.mark.parametrize("model, motion, k", _global_cases())
def test_lift_within_the_issues_bound(responses, model, motion, k):
    """The issue's statement: against Theodorsen with the model's slope ∂CzL/∂θ, the lift
    is within the largest error of the model's C(k) approximation (0.029 / 0.058),
    plus the numerical allowance. Amplitude and phase are printed in the table."""
    r = responses[(model, motion, k)]
    bound = largest_c_error(model) + ALLOWANCE_NUMERICAL
    assert r.delta_c <= bound, f"{model} {motion} k = {k}: |ΔC| = {r.delta_c:.4f} > {bound:.4f}"
    # |ΔC| bounds the relative amplitude and the phase error of the circulatory part;
    # the total lift's phase error stays below a few degrees.
    assert abs(r.phase_error_deg) < 4.0, f"phase error {r.phase_error_deg:.2f} deg"
