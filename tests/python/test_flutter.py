"""scripts/flutter (issue 12, item 5): linear stability of AirfoilSection + DynamicStall at rest,
from the FMUs' Model Exchange Jacobians (fmi2GetDirectionalDerivative).

Independent truths:

(b) the quasi-steady model (Eqs. 22–23, Greenberg with C(k) = 1) on Eq. 24 written out by hand
    (docs/aeroelastic.md, "Flutter boundary"): (M_s + M_a) q̈ + C_a q̇ + (K_s + K_a) q = 0,
    q = [h, ϕ], whose characteristic quartic a4 λ⁴ + a3 λ³ + a2 λ² + a1 λ + a0 has the
    coefficients below; its roots are the eigenvalues, and the Hurwitz condition
    H = a3 a2 a1 − a4 a1² − a3² a0 = 0 (a pair λ = ±iω, ω² = a1/a3) is the flutter speed —
    neither uses the FMUs;
(a) a Co-Simulation of the two FMUs (dynstall.cosim master, explicit, 1 ms) just below and
    just above the flutter speed: a small twist decays / grows, at the rate Re λ predicts;
    the JSON document and the command line's conventions (dynstall.cli: exit 2, one line).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from dynstall import flutter as fl
from dynstall.cosim.master import CoSimulation, Fmu, connect
from dynstall.paths import FMU_DIR

from conftest import REPO, entry_point

ENV = {k: v for k, v in os.environ.items() if k not in ("DYNSTALL_PROG", "DYNSTALL_CHECK_ONLY")}
RHO = 1.225


def section_defaults() -> dict:
    """AirfoilSection's start values, from its model description (the tool's defaults)."""
    root = ET.parse(REPO / "modelDescription" / "AirfoilSection" / "modelDescription.xml").getroot()
    out = {}
    for sv in root.iter("ScalarVariable"):
        start = next(iter(sv)).get("start")
        if sv.get("causality") == "parameter" and start is not None:
            out[sv.get("name")] = float(start)
    return out


# --------------------------------------------------------------------------- (b) closed form


def quartic(V, cg_offset, p=None, rho=RHO):
    """The characteristic polynomial of the quasi-steady section, derived by hand.

    Loads (Eqs. 22–23 at the quarter chord, per unit span, θ = ϕ, W0 = Vϕ + ḣ, W1 = bϕ̇):
        L = πρb²(ḧ + Vϕ̇ + ½bϕ̈) + 2πρbV(ḣ + Vϕ + bϕ̇)
        M = −(π/2)ρb³(ḧ + Vϕ̇) − (π/2)ρb³Vϕ̇ − (3π/8)ρb⁴ϕ̈
    into m ḧ + Sϕ ϕ̈ + c_h ḣ + K_h h = −L, Sϕ ḧ + Iϕ ϕ̈ + c_ϕ ϕ̇ + K_ϕ ϕ = M."""
    p = p or section_defaults()
    m, I, Kh, Kp, b = p["mass"], p["inertia"], p["plunge_stiffness"], p["twist_stiffness"], p["semichord"]
    ch, cp = p.get("plunge_damping", 0.0), p.get("twist_damping", 0.0)
    S = m * cg_offset * 2 * b
    pi = math.pi
    m11, m12, m22 = m + pi * rho * b**2, S + 0.5 * pi * rho * b**3, I + 3 * pi / 8 * rho * b**4
    c11, c12, c22 = ch + 2 * pi * rho * b * V, 3 * pi * rho * b**2 * V, cp + pi * rho * b**3 * V
    k11, k12, k22 = Kh, 2 * pi * rho * b * V**2, Kp
    # det [[m11 λ² + c11 λ + k11, m12 λ² + c12 λ + k12], [m12 λ², m22 λ² + c22 λ + k22]]
    a4 = m11 * m22 - m12**2
    a3 = m11 * c22 + c11 * m22 - m12 * c12
    a2 = m11 * k22 + c11 * c22 + k11 * m22 - m12 * k12
    a1 = c11 * k22 + k11 * c22
    a0 = k11 * k22
    return a4, a3, a2, a1, a0


def hurwitz(V, cg_offset):
    a4, a3, a2, a1, a0 = quartic(V, cg_offset)
    return a3 * a2 * a1 - a4 * a1**2 - a3**2 * a0


def closed_form_flutter(cg_offset, lo=5.0, hi=325.0):
    """The lowest root of H(V) (a polynomial in V) in [lo, hi], and ω = √(a1/a3) there."""
    from scipy.optimize import brentq

    grid = np.linspace(lo, hi, 3201)
    h = hurwitz(grid, cg_offset)
    k = np.flatnonzero((h[:-1] > 0) & (h[1:] <= 0))
    if not len(k):
        return None, None
    v = brentq(hurwitz, grid[k[0]], grid[k[0] + 1], args=(cg_offset,), xtol=1e-12, rtol=1e-15)
    a4, a3, a2, a1, a0 = quartic(v, cg_offset)
    return v, math.sqrt(a1 / a3) / (2 * math.pi)


def test_section_defaults_are_the_papers():
    p = section_defaults()
    assert (p["mass"], p["inertia"], p["plunge_stiffness"], p["twist_stiffness"], p["semichord"]) == \
        (7.95, 0.115, 4396.0, 734.2, 0.209)


@pytest.mark.parametrize("cg_offset", [0.0, 0.03, 0.05, 0.10, -0.04])
def test_quasi_steady_eigenvalues_equal_the_closed_form(cg_offset):
    """The tool's eigenvalues (FMU Jacobians, exact added-mass loop) are the roots of the
    hand-derived quartic to 1e-8 relative, at speeds from 5 to 325 m/s."""
    speeds = [5.0, 30.0, 77.0, 113.0, 158.2, 240.0, 325.0]
    with fl.Linearization("quasi_steady", cg_offset) as lin:
        assert len(lin.active(lin.matrix(100.0))) == 4  # quasi-steady: no aerodynamic state moves
        for V in speeds:
            fmu = np.sort_complex(lin.eigenvalues(V))
            exact = np.roots(quartic(V, cg_offset))
            for lam in fmu:
                nearest = exact[np.argmin(np.abs(exact - lam))]
                assert abs(lam - nearest) <= 1e-8 * abs(nearest), (V, lam, nearest)
            # and as polynomials: the FMU matrix's characteristic polynomial, normalized
            A = lin.matrix(V)
            keep = lin.active(A)
            poly = np.poly(A[np.ix_(keep, keep)])
            ref = np.array(quartic(V, cg_offset)) / quartic(V, cg_offset)[0]
            assert np.allclose(poly, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max()), (V, poly, ref)


@pytest.mark.parametrize("cg_offset", [0.0, 0.03, 0.05, 0.10])
def test_quasi_steady_flutter_speed_is_the_hurwitz_root(cg_offset):
    """Bisection on the FMU eigenvalues against the root of the Hurwitz determinant: within the
    0.01 m/s of the bisection; the frequency within 1e-3 relative (the bracket's width)."""
    v_exact, f_exact = closed_form_flutter(cg_offset)
    result = fl.analyse("quasi_steady", cg_offset, speeds=list(np.arange(5.0, 325.0 + 1e-9, 5.0)))
    if v_exact is None:
        assert result["flutter_speed_mps"] is None
        return
    assert abs(result["flutter_speed_mps"] - v_exact) <= 0.0051, (result["flutter_speed_mps"], v_exact)
    lo, hi = result["flutter_bracket_mps"]
    assert hi - lo <= 0.01 and lo <= v_exact <= hi
    assert result["flutter_frequency_hz"] == pytest.approx(f_exact, rel=1e-3)


def test_quasi_steady_without_offset_does_not_flutter():
    """cg at the elastic axis (quarter chord = aerodynamic centre): the closed form is stable at
    every speed of the range (H > 0), and so is the tool."""
    assert all(hurwitz(v, 0.0) > 0 for v in np.linspace(5, 325, 321))
    assert closed_form_flutter(0.0) == (None, None)


# --------------------------------------------------------------------------- (a) time simulation


def simulate_twist(model, cg_offset, V, duration=3.0, step=1e-3, twist0=1e-3):
    """DynamicStall + AirfoilSection, Co-Simulation (explicit), steady V, θ = ϕ, from ϕ(0)."""
    conns = [connect("aero.pitch", "section.twist", within_step="hold"),
             connect("aero.pitch_rate", "section.twist_rate", within_step="hold"),
             connect("aero.pitch_acceleration", "section.twist_acceleration", within_step="hold"),
             connect("aero.plunge", "section.plunge", within_step="hold"),
             connect("aero.plunge_velocity", "section.plunge_velocity", within_step="hold"),
             connect("aero.plunge_acceleration", "section.plunge_acceleration", within_step="hold"),
             connect("aero.velocity", offset=V, within_step="hold"),
             connect("section.lift", "aero.lift"), connect("section.moment", "aero.moment")]
    fmus = [Fmu("aero", str(FMU_DIR / "DynamicStall.fmu"), {"model": model, "semichord": 0.209, "rates": "inputs"}),
            Fmu("section", str(FMU_DIR / "AirfoilSection.fmu"), {"cg_offset": cg_offset, "twist_start": twist0})]
    r = CoSimulation(fmus, conns, step, coupling="explicit", order=["aero", "section"],
                     record=["section.twist"]).run(duration)
    assert r.diverged_at is None, r.reason
    return np.asarray(r.time), np.asarray(r.values["section.twist"])


def growth_rate(t, y, after=0.5):
    """Slope of ln|peaks of y| after `after` s (the other modes have died out by then)."""
    a = np.abs(y)
    k = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:])) + 1
    k = k[t[k] > after]
    return np.polyfit(t[k], np.log(a[k]), 1)[0]


@pytest.fixture(scope="module")
def modified_5():
    return fl.analyse("modified", 0.05, speeds=list(np.arange(5.0, 325.0 + 1e-9, 5.0)))


@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_time_simulation_decays_below_and_grows_above(modified_5, factor):
    """Modified model, cg 5 %: 3 s of co-simulation from a 1 mrad twist at 0.97 and 1.03 V_f.
    Below: the twist decays; above: it grows; the rate equals max Re λ within 3 %."""
    vf = modified_5["flutter_speed_mps"]
    assert 100 < vf < 140, vf
    V = factor * vf
    t, y = simulate_twist("modified", 0.05, V)
    rate = growth_rate(t, y)
    last = np.abs(y[t > t[-1] - 0.3]).max()
    with fl.Linearization("modified", 0.05) as lin:
        predicted = lin.eigenvalues(V).real.max()
    if factor < 1:
        assert predicted < 0 and rate < 0 and last < 0.1e-3, (predicted, rate, last)
    else:
        assert predicted > 0 and rate > 0 and last > 5e-3, (predicted, rate, last)
    assert rate == pytest.approx(predicted, rel=0.03), (rate, predicted)


# --------------------------------------------------------------------------- JSON and plot


def test_json_document_and_plot(tmp_path):
    assert fl.main(["--model", "petot", "--cg-offset", "0.05", "--speeds", "10:300:10",
                    "--set", "twist_damping=0.1", "--out", str(tmp_path)]) == 0
    doc = json.loads((tmp_path / "flutter.json").read_text())
    for key in ("model", "cg_offset", "flutter_speed_mps", "flutter_frequency_hz", "speeds_mps", "modes"):
        assert key in doc, key
    assert doc["model"] == "petot" and doc["cg_offset"] == 0.05
    assert doc["speeds_mps"] == pytest.approx(list(np.arange(10.0, 300.0 + 1e-9, 10.0)))
    assert doc["section_parameters"]["twist_damping"] == 0.1
    assert doc["aero_parameters"]["semichord"] == 0.209 and doc["aero_parameters"]["air_density"] == 1.225
    n = len(doc["speeds_mps"])
    labels = [m["label"] for m in doc["modes"]]
    assert "structure 1 (heave)" in labels and "structure 2 (torsion)" in labels, labels
    for mode in doc["modes"]:
        assert len(mode["frequency_hz"]) == n and len(mode["damping_ratio"]) == n
        assert all(f >= 0 for f in mode["frequency_hz"]) and all(-1 <= z <= 1 for z in mode["damping_ratio"])
    vf, ff = doc["flutter_speed_mps"], doc["flutter_frequency_hz"]
    assert isinstance(vf, float) and 10 < vf < 300 and 1 < ff < 20
    lo, hi = doc["flutter_bracket_mps"]
    assert 0 < hi - lo <= 0.01
    # the flutter mode's damping changes sign in the grid interval that holds V_f
    zeta = np.array(doc["modes"][doc["flutter_mode"]]["damping_ratio"])
    k = int(np.searchsorted(doc["speeds_mps"], vf))
    assert zeta[k - 1] > 0 >= zeta[k]
    png = (tmp_path / "flutter.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000


def test_no_flutter_in_the_range_is_null(tmp_path):
    assert fl.main(["--model", "quasi_steady", "--speeds", "5:325:20", "--out", str(tmp_path), "--no-plot"]) == 0
    doc = json.loads((tmp_path / "flutter.json").read_text())
    assert doc["flutter_speed_mps"] is None and doc["flutter_frequency_hz"] is None
    assert not (tmp_path / "flutter.png").exists()


def test_jacobians_come_from_directional_derivatives():
    """Both FMUs declare fmi2GetDirectionalDerivative, and the section's Jacobian from it is
    Eq. 24's state matrix: [ḧ, ϕ̈] = −M⁻¹K [h, ϕ] + M⁻¹ [−L, M]."""
    with fl.Linearization("modified", 0.05) as lin:
        assert lin.section.md.modelExchange.providesDirectionalDerivative
        assert lin.aero.md.modelExchange.providesDirectionalDerivative
        p = section_defaults()
        S = p["mass"] * 0.05 * 2 * p["semichord"]
        Minv = np.linalg.inv(np.array([[p["mass"], S], [S, p["inertia"]]]))
        K = np.diag([p["plunge_stiffness"], p["twist_stiffness"]])
        assert np.allclose(lin.As[[1, 3]][:, [0, 2]], -Minv @ K, rtol=1e-12)
        assert np.allclose(lin.Bs[[1, 3]], Minv @ np.diag([-1.0, 1.0]), rtol=1e-12)


# --------------------------------------------------------------------------- command line


def run(command, timeout=120, env=None):
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env or ENV, cwd=REPO)


@pytest.mark.parametrize("args, words", [
    (["--speeds", "5:1:1"], ["--speeds", "5:1:1"]),
    (["--speeds", "fast"], ["--speeds", "fast"]),
    (["--speeds", "5:340:5"], ["--speeds", "340", "speed_of_sound"]),
    (["--cg-offset", "0.3"], ["--cg-offset", "0.3", "positive definite"]),
    (["--model", "onera"], ["--model", "onera"]),
    (["--set", "stiffness=1"], ["--set", "stiffness"]),
    (["--set", "mass"], ["--set", "mass", "NAME=VALUE"]),
    (["--set", "mass=heavy"], ["--set", "mass=heavy"]),
    (["--set", "section.lift_a0=1"], ["--set", "lift_a0"]),
    (["--set", "airfoil=naca4412"], ["--set", "naca4412"]),
    (["--set", "cg_offset=0.1"], ["--set", "cg_offset", "--cg-offset"]),
    (["--set", "model=2"], ["--set", "model", "--model"]),
])
def test_bad_arguments_one_line_exit_2(args, words):
    p = run([entry_point("dynstall-flutter"), *args], env={**ENV, "DYNSTALL_CHECK_ONLY": "1"})
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, (p.returncode, p.stderr)
    assert lines[0].startswith("dynstall-flutter: error: argument") and "Traceback" not in p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_a_value_the_fmu_refuses_is_a_bad_argument(tmp_path):
    """mass = 0 passes the name and type check; AirfoilSection refuses it: still exit 2, one line."""
    p = run([entry_point("dynstall-flutter"), "--set", "mass=0", "--speeds", "5:50:5", "--out", str(tmp_path)])
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "mass" in lines[0], p.stderr


def test_wrapper_help_and_argument_check_build_nothing():
    p = run(["bash", str(REPO / "scripts" / "flutter"), "--help"])
    assert p.returncode == 0 and p.stdout.startswith("usage: scripts/flutter"), p.stderr
    p = run(["bash", str(REPO / "scripts" / "flutter"), "--cg-offset", "nan"])
    assert p.returncode == 2 and "Compiling" not in p.stderr, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("scripts/flutter: error: argument --cg-offset")
