"""rates=differentiate against rates=inputs fed the exact analytic rates.

The FMU's stated design: from the last three samples (non-uniform grid allowed) it
estimates first derivatives to second order and second derivatives to first order.
Truth: the same FMU with rates=inputs and exact rates (itself checked against the closed
form in test_quasi_steady.py), and for the quasi-steady model the leading error term that
follows from that design, worked out here:

  one-sided three-point formulas on a uniform step H:
    θ̇ ≈ θ̇ − (H²/3)·θ⃛,   θ̈ ≈ θ̈ − H·θ⃛
  quasi-steady CL (Eq. 22 ÷ qS) = 2πθ + 3πbθ̇/V + πb²θ̈/(2V²), so
    ΔCL ≈ −θ⃛·(πbH²/V + πb²H/(2V²))

So for pitch the error is second order where VH/b ≫ ½ (the θ̇ term) and first order
where VH/b ≪ ½ (the θ̈ term); alpha_eff = θ + ḣ/V in pure plunge carries only the first
derivative and must be second order. The measured errors and orders are printed
(pytest -s) for the record.
"""

import math

import numpy as np
import pytest

from conftest import combine, harmonic_pitch, harmonic_plunge, run_motion

DEG = math.pi / 180.0
V = 99.0
B = 0.2
OMEGA = 0.1 * V / B  # k = 0.1: 49.5 rad/s
PERIOD = 2 * math.pi / OMEGA
CYCLES = 4  # error measured over the last cycle, after the start transient

PITCH = harmonic_pitch(4 * DEG, 3 * DEG, OMEGA)  # attached flow
PITCH_JERK_AMPLITUDE = 3 * DEG * OMEGA**3
PLUNGE = harmonic_plunge(0.05, OMEGA)
PLUNGE_JERK_AMPLITUDE = 0.05 * OMEGA**3

STEPS_PER_CYCLE = (40, 80, 160)  # H = 3.2 ms (≈ the paper's 3.14 ms), 1.6 ms, 0.8 ms


def last_cycle_error(inst_factory, params, motion, steps_per_cycle, output,
                     host_derivatives=(), nonuniform=False):
    """max |output(differentiate) − output(inputs)| over the last cycle."""
    n = steps_per_cycle * CYCLES
    h = PERIOD / steps_per_cycle
    if nonuniform:  # steps alternate 1.3·h and 0.7·h: the grid is not uniform
        step = [h * (1.3 if k % 2 == 0 else 0.7) for k in range(n)]
    else:
        step = h
    exact = inst_factory({**params, "rates": "inputs"})
    ref = run_motion(exact, motion, step, n, outputs=[output])
    derived = inst_factory({**params, "rates": "differentiate"})
    got = run_motion(derived, motion, step, n, outputs=[output], with_rates=False,
                     host_derivatives=host_derivatives)
    last = ref.time >= (CYCLES - 1) * PERIOD * (1 - 1e-9)
    return float(np.max(np.abs(got[output][last] - ref[output][last]))), float(
        np.max(np.abs(ref[output][last]))
    )


def observed_orders(errors):
    return [
        math.log(errors[i] / errors[i + 1]) / math.log(STEPS_PER_CYCLE[i + 1] / STEPS_PER_CYCLE[i])
        for i in range(len(errors) - 1)
    ]


def report(title, errors, scale, predicted=None):
    orders = observed_orders(errors)
    lines = [f"{title}: peak |output| {scale:.4g}"]
    for i, n in enumerate(STEPS_PER_CYCLE):
        line = f"  H = T/{n:<3d} = {PERIOD / n * 1e3:.3f} ms: max error {errors[i]:.4g}"
        if predicted is not None:
            line += f" (leading-term prediction {predicted[i]:.4g}, ratio {errors[i] / predicted[i]:.3f})"
        lines.append(line)
    lines.append("  observed orders: " + ", ".join(f"{p:.2f}" for p in orders))
    print("\n".join(lines))
    return orders


def test_plunge_first_derivative_is_second_order(new_instance):
    """alpha_eff = ḣ/V in pure plunge: the first-derivative estimate alone."""
    params = {"model": "quasi_steady"}
    results = [last_cycle_error(new_instance, params, PLUNGE, n, "alpha_eff")
               for n in STEPS_PER_CYCLE]
    errors = [e for e, _ in results]
    predicted = [(PERIOD / n) ** 2 / 3 * PLUNGE_JERK_AMPLITUDE / V for n in STEPS_PER_CYCLE]
    orders = report("plunge-only alpha_eff, quasi_steady", errors, results[0][1], predicted)
    for p in orders:
        assert 1.8 <= p <= 2.3, f"first-derivative order {p:.2f}, claimed 2"
    for e, bound in zip(errors, predicted):
        assert e <= 1.1 * bound, f"error {e:.3g} exceeds 1.1 × the leading term {bound:.3g}"


def test_plunge_first_derivative_nonuniform_grid(new_instance):
    """The same on a grid whose steps alternate 1.3h and 0.7h: still second order."""
    params = {"model": "quasi_steady"}
    results = [last_cycle_error(new_instance, params, PLUNGE, n, "alpha_eff", nonuniform=True)
               for n in STEPS_PER_CYCLE]
    errors = [e for e, _ in results]
    orders = report("plunge-only alpha_eff, quasi_steady, non-uniform steps", errors,
                    results[0][1])
    for p in orders:
        assert 1.8 <= p <= 2.3, f"first-derivative order on a non-uniform grid {p:.2f}, claimed 2"


def test_pitch_quasi_steady_error_and_order(new_instance):
    """Pitch only, quasi-steady CL: error within the leading term of the design's
    formulas, and shrinking at between first and second order (see module doc)."""
    params = {"model": "quasi_steady"}
    results = [last_cycle_error(new_instance, params, PITCH, n, "CL") for n in STEPS_PER_CYCLE]
    errors = [e for e, _ in results]
    predicted = []
    for n in STEPS_PER_CYCLE:
        h = PERIOD / n
        predicted.append(PITCH_JERK_AMPLITUDE * (math.pi * B * h**2 / V
                                                 + math.pi * B**2 * h / (2 * V**2)))
    orders = report("pitch-only CL, quasi_steady", errors, results[0][1], predicted)
    for e, bound in zip(errors, predicted):
        assert e <= 1.1 * bound, f"CL error {e:.3g} exceeds 1.1 × the leading term {bound:.3g}"
    for p, (n0, n1) in zip(orders, zip(STEPS_PER_CYCLE, STEPS_PER_CYCLE[1:])):
        # Order the two leading terms give between these steps, with a margin.
        h0, h1 = PERIOD / n0, PERIOD / n1
        e0 = math.pi * B * h0**2 / V + math.pi * B**2 * h0 / (2 * V**2)
        e1 = math.pi * B * h1**2 / V + math.pi * B**2 * h1 / (2 * V**2)
        expected = math.log(e0 / e1) / math.log(n1 / n0)
        assert expected - 0.25 <= p <= expected + 0.25, (
            f"observed order {p:.2f}, the design's formulas give {expected:.2f}"
        )


def test_pitch_modified_model_error_shrinks(new_instance):
    """Pitch only, the default model (modified): CL and CM from differentiated rates
    approach those from exact rates, at least at first order."""
    params = {"model": "modified"}
    for output in ("CL", "CM"):
        results = [last_cycle_error(new_instance, params, PITCH, n, output)
                   for n in STEPS_PER_CYCLE]
        errors = [e for e, _ in results]
        scale = results[0][1]
        orders = report(f"pitch-only {output}, modified", errors, scale)
        # Measured: CL 1.52, 1.33; CM 1.60, 1.43 (between the first-order θ̈ part
        # and the second-order θ̇ part, as for the quasi-steady model).
        for p in orders:
            assert p >= 1.1, f"{output}: error shrinks at order {p:.2f} only"
        assert errors[0] <= 0.02 * scale, (
            f"{output}: at H = T/{STEPS_PER_CYCLE[0]} the differentiation error "
            f"{errors[0]:.3g} exceeds 2% of the peak {scale:.3g}"
        )


@pytest.mark.parametrize("model", ["quasi_steady", "modified"])
def test_host_derivatives_orders_1_and_2_equal_exact_rates(new_instance, model):
    """rates=differentiate with exact θ̇, θ̈ (and ḣ, ḧ, V̇) set through
    fmi2SetRealInputDerivatives: they take precedence over the samples, so the result
    equals rates=inputs fed the same exact rates."""
    motion = combine(pitch=PITCH, plunge=harmonic_plunge(0.02, OMEGA, phase=0.5))
    params = {"model": model}
    for n in (40, 160):
        for output in ("CL", "CM"):
            error, scale = last_cycle_error(new_instance, params, motion, n, output,
                                            host_derivatives=(1, 2))
            print(f"host derivatives 1+2, {model}, T/{n}, {output}: max difference {error:.3g}")
            assert error <= 1e-9 * scale, (
                f"{output} with host derivatives (orders 1, 2) differs from rates=inputs by "
                f"{error:.3g} (peak {scale:.3g})"
            )


def test_host_derivative_order_1_only(new_instance):
    """Only first derivatives from the host (order 1): θ̈ then comes from the samples,
    so this isolates the second-derivative estimate — first order, as claimed, and
    below the error with no host derivatives at all."""
    params = {"model": "quasi_steady"}
    sampled = [last_cycle_error(new_instance, params, PITCH, n, "CL")[0] for n in STEPS_PER_CYCLE]
    results = [last_cycle_error(new_instance, params, PITCH, n, "CL", host_derivatives=(1,))
               for n in STEPS_PER_CYCLE]
    errors = [e for e, _ in results]
    orders = report("pitch-only CL, quasi_steady, host derivative order 1", errors, results[0][1])
    for p in orders:
        assert 0.9 <= p <= 1.2, f"second-derivative order {p:.2f}, claimed 1"
    for e, s in zip(errors, sampled):
        assert e <= s * (1 + 1e-9), (
            f"host first derivatives made CL worse ({e:.3g}) than samples alone ({s:.3g})"
        )
