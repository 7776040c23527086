"""Quasi-steady loads through fmpy against the closed form of Laxman & Venkatesan (2007),
Eqs. 22–23 (Greenberg's theory with C(k) = 1), evaluated here independently of the FMU.

Truth: L = ½ρS[πb(Ẇ0 + ½Ẇ1) + V(2πW0 + 2πW1)], M = ½ρS·2b[−(π/4)bẆ0 − (π/4)VW1 −
(3π/16)bẆ1], W0 = ḣ + Vθ, W1 = bθ̇ (θ in rad), S = 2b·span; CL = L/(qS), CM = M/(qS·2b),
q = ½ρV². The FMU runs model=quasi_steady, rates=inputs, fed the exact analytic rates.
Compared: the least-squares harmonics (amplitude and phase) of the FMU's CL, CM, lift,
moment after the first cycle, and every sample, to 1e-12 relative (round-off: see RELATIVE_TOLERANCE).
"""

import math

import numpy as np
import pytest

from conftest import (
    Motion,
    combine,
    fit_harmonics,
    harmonic_pitch,
    harmonic_plunge,
    pulsating_velocity,
    run_motion,
)

# The closed form and the FMU are the same algebra on the same inputs, so they differ by round-off
# only (the coefficients, and the least-squares harmonics of both): measured ≤ 4.8e-15 (a small
# third harmonic in pulsating flow), ≤ 4.4e-16 sample by sample; 1e-12 leaves 200 times that for
# another libm. An f32 π (2.8e-8) or a rounded constant in the code fails it.
RELATIVE_TOLERANCE = 1e-12
DEG = math.pi / 180.0


def closed_form(t, motion: Motion, semichord, span, air_density):
    """Eqs. 22–23 at the times t (arrays), and the coefficients per docs/contract.md ("Conventions")."""
    theta = np.array([motion.pitch(x) for x in t])
    theta_dot = np.array([motion.pitch_rate(x) for x in t])
    theta_ddot = np.array([motion.pitch_acceleration(x) for x in t])
    h_dot = np.array([motion.plunge_velocity(x) for x in t])
    h_ddot = np.array([motion.plunge_acceleration(x) for x in t])
    v = np.array([motion.velocity(x) for x in t])
    v_dot = np.array([motion.velocity_rate(x) for x in t])

    b = semichord
    area = 2.0 * b * span
    w0 = h_dot + v * theta
    w1 = b * theta_dot
    w0_dot = h_ddot + v_dot * theta + v * theta_dot
    w1_dot = b * theta_ddot

    lift = 0.5 * air_density * area * (
        math.pi * b * (w0_dot + 0.5 * w1_dot) + v * (2 * math.pi * w0 + 2 * math.pi * w1)
    )
    moment = 0.5 * air_density * area * 2 * b * (
        -(math.pi / 4) * b * w0_dot - (math.pi / 4) * v * w1 - (3 * math.pi / 16) * b * w1_dot
    )
    q = 0.5 * air_density * v**2
    return {
        "lift": lift,
        "moment": moment,
        "CL": lift / (q * area),
        "CM": moment / (q * area * 2 * b),
        "alpha_eff": theta + h_dot / v,
        "velocity": v,
    }


def assert_harmonics_match(name, t, got, want, omega, n_harmonics):
    fit_got, _ = fit_harmonics(t, got, omega, n_harmonics)
    fit_want, residual = fit_harmonics(t, want, omega, n_harmonics)
    scale = max(abs(c) for c in fit_want)
    assert residual <= 1e-9 * scale, f"{name}: closed form is not {n_harmonics} harmonics"
    for n, (g, w) in enumerate(zip(fit_got, fit_want)):
        if abs(w) < 1e-3 * scale:  # an (almost) absent harmonic: absolute check
            assert abs(g - w) <= RELATIVE_TOLERANCE * scale, (
                f"{name}: harmonic {n} is {g:.9g}, closed form {w:.9g}"
            )
            continue
        amplitude_error = abs(abs(g) - abs(w)) / abs(w)
        phase_error = abs(np.angle(g / w))
        assert amplitude_error <= RELATIVE_TOLERANCE, (
            f"{name}: harmonic {n} amplitude {abs(g):.12g} vs closed form {abs(w):.12g} "
            f"(relative error {amplitude_error:.3g})"
        )
        assert phase_error <= RELATIVE_TOLERANCE, (
            f"{name}: harmonic {n} phase {np.angle(g):.12g} vs closed form "
            f"{np.angle(w):.12g} rad (error {phase_error:.3g})"
        )


def assert_samples_match(name, got, want):
    scale = np.max(np.abs(want))
    worst = int(np.argmax(np.abs(got - want)))
    error = abs(got[worst] - want[worst]) / scale
    assert error <= RELATIVE_TOLERANCE, (
        f"{name}: sample {worst} is {got[worst]:.12g}, closed form {want[worst]:.12g} "
        f"(error {error:.3g} of the peak {scale:.6g})"
    )


OMEGA = 0.1 * 99.0 / 0.2  # k = 0.1 at V = 99 m/s, b = 0.2 m: 49.5 rad/s

CASES = {
    # name: (motion, parameters, harmonics in lift/moment)
    "pitch": (
        harmonic_pitch(4 * DEG, 3 * DEG, OMEGA),
        {},
        1,
    ),
    "pitch_nondefault_section": (
        harmonic_pitch(2 * DEG, 5 * DEG, 30.0, velocity=80.0, phase=0.4),
        {"semichord": 0.3, "span": 2.5, "air_density": 0.9},
        1,
    ),
    "plunge": (
        harmonic_plunge(0.05, OMEGA),
        {},
        1,
    ),
    "plunge_nondefault_section": (
        harmonic_plunge(0.08, 20.0, velocity=60.0, phase=-1.0),
        {"semichord": 0.15, "span": 0.5, "air_density": 1.3},
        1,
    ),
    "pitch_and_plunge": (
        combine(pitch=harmonic_pitch(3 * DEG, 2 * DEG, OMEGA, phase=0.9),
                plunge=harmonic_plunge(0.04, OMEGA)),
        {},
        1,
    ),
    # Pulsating flow: V = 99(1 + 0.3 cos Ωt), θ at the same frequency. L ∝ V²θ has
    # harmonics up to the third; CL, CM (÷V²) are compared sample by sample.
    "pulsating_velocity": (
        combine(pitch=harmonic_pitch(6 * DEG, 3 * DEG, OMEGA, phase=0.7),
                plunge=harmonic_plunge(0.02, OMEGA, phase=0.3),
                velocity=pulsating_velocity(99.0, 0.3, OMEGA)),
        {},
        3,
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_quasi_steady_matches_eqs_22_23(new_instance, case):
    motion, extra, n_harmonics = CASES[case]
    params = {"model": "quasi_steady", "rates": "inputs", **extra}
    inst = new_instance(params)
    b = inst.get("semichord")
    span = inst.get("span")
    rho = inst.get("air_density")
    assert (b, span, rho) == (
        extra.get("semichord", 0.2), extra.get("span", 1.0), extra.get("air_density", 1.225)
    )

    period = 2 * math.pi / motion.omega
    step = period / 200
    run = run_motion(inst, motion, step, n_steps=3 * 200)
    after_first_cycle = run.time >= period * (1 - 1e-9)
    t = run.time[after_first_cycle]
    want = closed_form(t, motion, b, span, rho)

    for name in ("CL", "CM", "lift", "moment", "alpha_eff"):
        assert_samples_match(f"{case}: {name}", run[name][after_first_cycle], want[name])
    for name in ("lift", "moment"):
        assert_harmonics_match(f"{case}: {name}", t, run[name][after_first_cycle], want[name],
                               motion.omega, n_harmonics)
    if n_harmonics == 1:  # constant V: the coefficients are single harmonics too
        for name in ("CL", "CM"):
            assert_harmonics_match(f"{case}: {name}", t, run[name][after_first_cycle],
                                   want[name], motion.omega, 1)
    # Mach in use: V / speed_of_sound (mach_from_velocity defaults to true).
    mach = run["mach"][after_first_cycle]
    np.testing.assert_allclose(mach, want["velocity"] / inst.get("speed_of_sound"),
                               rtol=1e-12)
