"""scripts/rotor (python/dynstall/rotor/, docs/rotor.md): a flapping rotor whose blade stations
are DynamicStall FMU stations.

Truths (none of them a number from the tool's own runs):
- hover coning, centrally hinged, uniform inflow, no cut-out, no tip loss:
  β0 = (γ/ν_β²)(θ0/8 + θ_tw/10 − λ/6) and C_T = (σa/2)(θ0/3 + θ_tw/4 − λ/2) (blade-element
  theory, Johnson, Helicopter Theory §5; Leishman, Principles of Helicopter Aerodynamics §3),
  with a tolerance that is the sum of two bounds computed here: the midpoint rule's error of the
  stations (the closed form's integrals against the stations' sums) and the terms the closed form
  linearizes away (cos φ ≈ 1 and the drag's D sin φ, with Cd0 = 0.008 of the quasi-steady model's
  static drag, docs/models.md §4);
- forward flight, ν_β = 1: the classical first-harmonic solution
  β0 = γ[θ0(1 + μ²)/8 + θ_tw(1/10 + μ²/12) + μθ1s/6 − λ/6],
  β1c = −θ1s − (8/3)μ[θ0 − ¾λ + ¾θ_tw + ¾μθ1s]/(1 − μ²/2),
  β1s = θ1c − (4/3)μβ0/(1 + μ²/2)
  (docs/rotor.md, Validation, derives it), within what that solution neglects (higher
  harmonics, the reverse-flow region, the inflow angle: 0.06 deg at μ = 0.3); and the same
  classical flap equation, β'' + β = γ·½∫ r(u_T²θ − u_T u_P) dr with the reverse-flow region
  dropped (as the stations are skipped where the FMU has no reverse-flow regime), integrated here
  by scipy to 1e-10 (no first-harmonic truncation): 0.012 deg; with the FMU's reverse-flow regime,
  between that solution and the one whose reverse-flow region carries Johnson's reversed linear
  lift |u_T|(u_Tθ − u_P), ± 0.012 deg;
- refinement: the stations are a midpoint rule and the coupling is second order, so halving
  dr or h must divide the change by ≈ 4 (observed order in [1.6, 2.6]);
- FMI 3 arrays = FMI 2 instances bit for bit (docs/fmi3.md: each station is one FMI 2 model);
- retreating-blade stall (full run): the stalled region of a high-thrust rotor at μ = 0.35 lies on
  the retreating side, ψ ≈ 200–340°, where the literature puts it (docs/rotor.md, Stall).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess

import numpy as np
import pytest

from dynstall.rotor.cli import simulate
from dynstall.rotor.config import RotorConfig

from conftest import REPO, entry_point

#: the FMI 2 FMU's folder; DYNSTALL_ROTOR_FMU_DIR points the tests at another build (before a merge)
FMU_DIR = pathlib.Path(os.environ.get("DYNSTALL_ROTOR_FMU_DIR", REPO / "target" / "fmu"))
FMI3_FMU = pathlib.Path(os.environ.get("DYNSTALL_FMI3_FMU", FMU_DIR / "fmi3" / "DynamicStall.fmu"))
CD0 = 0.008          # the quasi-steady model's drag: CdL = Cd0 of Appendix I (docs/models.md §4)
A = 2 * math.pi      # the quasi-steady model's lift slope (Eq. 22) = the slope in the Lock number


def deg(x):
    return math.degrees(x)


def classical_cfg(**kw) -> RotorConfig:
    """The classical theory's rotor: one centrally hinged blade, no cut-out, no tip loss,
    quasi-steady aerodynamics, uniform inflow."""
    base = dict(model="quasi_steady", blades=1, stations=20, hinge_offset=0.0, root_cutout=0.0, tip_loss=1.0,
                flap_frequency=1.0, mach_number=0.3, revolutions=5, steps_per_rev=72, theta1c=0.0, theta1s=0.0)
    base.update(kw)
    return RotorConfig(**base)


def run(cfg, fmi=2, fmu_dir=FMU_DIR, calls="cabi"):
    warnings = []
    res = simulate(cfg, fmi, fmu_dir, calls=calls, warn=warnings.append)
    res.host_warnings = warnings
    return res


# --------------------------------------------------------------------------- hover


@pytest.mark.parametrize("nu,lam", [(1.0, 0.0), (1.0, 0.05), (1.1, 0.05)])
def test_hover_coning_and_thrust_closed_form(fmu_path, nu, lam):
    cfg = classical_cfg(mu=0.0, flap_frequency=nu, inflow=lam, theta0=math.radians(12), twist=math.radians(-8),
                        revolutions=4)
    res = run(cfg)
    g, th0, tw, N = cfg.lock_number, cfg.theta0, cfg.twist, cfg.stations
    closed = g / nu ** 2 * (th0 / 8 + tw / 10 - lam / 6)
    x = (np.arange(N) + 0.5) / N
    dx = 1.0 / N
    lift = x * (x * (th0 + tw * x) - lam)                  # u_T (u_T θ − u_P) per (½ρac(ΩR)²)
    quadrature = g / nu ** 2 * 0.5 * np.sum(x * lift) * dx - closed
    phi = np.arctan2(lam, x)
    linearized = g / nu ** 2 * 0.5 * np.sum(x * (np.abs(lift) * (1 - np.cos(phi)) + CD0 / A * x * x * np.sin(phi))) * dx
    tol = abs(quadrature) + linearized + 1e-6 * abs(closed)
    beta0 = res.harmonics["beta0"]
    assert abs(beta0 - closed) <= tol, (deg(beta0), deg(closed), deg(tol))
    # a steady hover: no first harmonic, but what is left of the start from β = 0, which decays as
    # exp(−γψ/16) (the flap mode's aerodynamic damping ratio γ/16 at ν_β = 1), before the last revolution
    transient = 2 * abs(closed) * math.exp(-g / 16 * 2 * math.pi * (cfg.revolutions - 1))
    assert abs(res.harmonics["beta1c"]) < transient and abs(res.harmonics["beta1s"]) < transient
    # thrust: σ of one blade; the coned blade's lift tilts by β0
    sigma = cfg.chord / (math.pi * cfg.radius)
    ct_closed = sigma * A / 2 * (th0 / 3 + tw / 4 - lam / 2) * math.cos(beta0)
    ct_quad = sigma * A / 2 * np.sum(lift) * dx * math.cos(beta0) - ct_closed
    ct_lin = sigma * A / 2 * np.sum(np.abs(lift) * (1 - np.cos(phi)) + CD0 / A * x * x * np.sin(phi)) * dx
    # and what is left of the start: a flap rate of at most ν·transient per rad adds u_P = x β'
    ct_transient = sigma * A / 2 * nu * transient / 3
    assert abs(res.ct - ct_closed) <= abs(ct_quad) + ct_lin + ct_transient + 1e-6 * ct_closed, (res.ct, ct_closed)


# --------------------------------------------------------------------------- forward flight


def first_harmonic(g, mu, th0, tw, t1c, t1s, lam):
    """The classical first-harmonic flapping of a centrally hinged blade, ν_β = 1 (module doc)."""
    b0 = g * (th0 * (1 + mu * mu) / 8 + tw * (1 / 10 + mu * mu / 12) + mu * t1s / 6 - lam / 6)
    b1c = -t1s - (8 / 3) * mu * (th0 - 0.75 * lam + 0.75 * tw + 0.75 * mu * t1s) / (1 - mu * mu / 2)
    b1s = t1c - (4 / 3) * mu * b0 / (1 + mu * mu / 2)
    return np.array([b0, b1c, b1s])


def classical_flap_equation(g, mu, th0, tw, t1c, t1s, lam, reverse="drop", revolutions=20):
    """β'' + β = γ·½∫ r|u_T|(u_Tθ − u_P) dr, u_T = r + μ sin ψ, u_P = λ + rβ' + μβ cos ψ,
    θ = θ0 + θ_tw r + θ1c cos ψ + θ1s sin ψ: over r ∈ [a, 1], a = max(0, −μ sin ψ), where u_T > 0,
    and over the reverse-flow region r < a either nothing (reverse = "drop") or the same lift with
    |u_T| = −u_T (reverse = "sign": Johnson's form of the classical lift, negative for positive pitch
    in reverse flow); the integrals in closed form; integrated by scipy, harmonics of the last
    revolution."""
    from scipy.integrate import solve_ivp

    def rhs(psi, y):
        b, bd = y
        s, c = math.sin(psi), math.cos(psi)
        a = max(0.0, -mu * s)
        # ∫_a^1 r^k dr, less ∫_0^a r^k dr when the reverse-flow region carries the reversed lift
        I = [(1 - a ** (k + 1)) / (k + 1) - (a ** (k + 1) / (k + 1) if reverse == "sign" else 0.0) for k in range(5)]
        thc = th0 + t1c * c + t1s * s
        lift = thc * (I[3] + 2 * mu * s * I[2] + mu * mu * s * s * I[1]) \
            + tw * (I[4] + 2 * mu * s * I[3] + mu * mu * s * s * I[2])
        flow = (lam + mu * b * c) * (I[2] + mu * s * I[1]) + bd * (I[3] + mu * s * I[2])
        return [bd, -b + g * 0.5 * (lift - flow)]

    end = 2 * math.pi * revolutions
    sol = solve_ivp(rhs, [0, end], [0.0, 0.0], rtol=1e-10, atol=1e-12, dense_output=True, max_step=0.1)
    psi = end - 2 * math.pi + np.arange(360) * 2 * math.pi / 360
    b = sol.sol(psi)[0]
    return np.array([b.mean(), 2 * np.mean(b * np.cos(psi)), 2 * np.mean(b * np.sin(psi))])


FORWARD = dict(theta0=math.radians(12), twist=math.radians(-8), theta1c=math.radians(1), theta1s=math.radians(-4))
LAMBDA = 0.04


@pytest.mark.parametrize("mu", [0.1, pytest.param(0.2, marks=pytest.mark.full), 0.3])
def test_forward_flight_flapping_classical(fmu_path, mu):
    """A narrow chord (b/R = 0.0012) makes the non-circulatory terms of Eq. 22, which the classical
    theory has not, negligible; the Lock number is kept."""
    cfg = classical_cfg(mu=mu, chord=0.02, inflow=LAMBDA, **FORWARD)
    res = run(cfg)
    got = np.array([res.harmonics[k] for k in ("beta0", "beta1c", "beta1s")])
    args = (cfg.lock_number, mu, cfg.theta0, cfg.twist, cfg.theta1c, cfg.theta1s, LAMBDA)
    closed = first_harmonic(*args)
    assert np.all(np.abs(got - closed) <= math.radians(0.2 * mu)), (np.degrees(got), np.degrees(closed))
    tol = math.radians(0.012)
    dropped = classical_flap_equation(*args, reverse="drop")
    if res.skipped_fraction:  # the FMU without a reverse-flow regime: those stations carry no load
        assert np.all(np.abs(got - dropped) <= tol), (np.degrees(got), np.degrees(dropped))
    else:
        # with the FMU's reverse-flow regime (issue 14 item 1) they carry the static data at θ ± 180°:
        # lift of the sign of Johnson's reversed linear lift and at most its size (the data saturate
        # where |u_P/u_T| is large), so the flapping lies between the two classical solutions
        reversed_ = classical_flap_equation(*args, reverse="sign")
        lo, hi = np.minimum(dropped, reversed_) - tol, np.maximum(dropped, reversed_) + tol
        assert np.all((got >= lo) & (got <= hi)), (np.degrees(got), np.degrees(dropped), np.degrees(reversed_))
    # the low-speed stations (U_T <= 1 m/s) were skipped where the FMU cannot take them, and said so
    if not res.skipped_fraction:
        return
    assert any("skipped" in w for w in res.host_warnings), res.host_warnings


# --------------------------------------------------------------------------- refinement


def observed_order(a, b, c):
    """log2 of the ratio of successive changes of the three results (one per refinement)."""
    return np.log2(np.abs(b - a) / np.abs(c - b))


@pytest.mark.full
def test_stations_and_steps_converge_second_order(fmu_path):
    def harmonics(**kw):
        res = run(classical_cfg(mu=0.3, chord=0.02, inflow=LAMBDA, **FORWARD, **kw))
        return np.array([res.harmonics[k] for k in ("beta0", "beta1c", "beta1s")])

    st = [harmonics(stations=n, steps_per_rev=72) for n in (10, 20, 40)]
    order = observed_order(*st)
    assert np.all((order > 1.6) & (order < 2.6)), order
    tm = [harmonics(stations=10, steps_per_rev=s) for s in (36, 72, 144)]
    order = observed_order(*tm)[1:]  # β1c and β1s; β0's change is at round-off level by 72 steps
    assert np.all((order > 1.6) & (order < 2.6)), order


# --------------------------------------------------------------------------- low speed and backends


def test_low_speed_stations(fmu_path):
    """μ = 0.5 puts stations on the retreating side in reverse flow (U_T < 0 inboard of r/R = μ|sin ψ|):
    with the FMU's reverse-flow regime they run and report it (regime 2 where U_T <= −min_velocity);
    without it they are skipped, exactly those with U_T <= 1 m/s, with a warning."""
    cfg = classical_cfg(mu=0.5, stations=10, inflow=0.02, theta0=math.radians(8), revolutions=2, steps_per_rev=36)
    res = run(cfg)
    d = res.disk
    reverse = d["u_t"] < -1.0
    assert reverse.any()
    if res.skipped_fraction:
        assert np.all(d["skipped"][d["u_t"] <= 1.0] > 0)
        assert not np.any(d["skipped"][d["u_t"] > 1.0 + cfg.mu * cfg.tip_speed * 2 * math.pi / cfg.steps_per_rev])
        assert any("no reverse-flow handling" in w for w in res.host_warnings)
    else:
        assert np.all(d["regime"][reverse] == 2), d["regime"][reverse]
        assert np.all(d["regime"][d["u_t"] > 5.0] == 0)
    assert np.all(np.isfinite(res.beta)) and np.all(np.isfinite(res.hub["thrust"]))


@pytest.mark.parametrize("model", ["quasi_steady", "modified"])
def test_fmi3_arrays_equal_fmi2_instances_bit_for_bit(fmu_path, tmp_path, model):
    if not FMI3_FMU.is_file():  # scripts/build-fmu writes it: missing is a failure, not a skip
        pytest.fail(f"no FMI 3 FMU at {FMI3_FMU}: build it with scripts/build-fmu, or set DYNSTALL_FMI3_FMU")
    fmu_dir = tmp_path / "fmus"
    (fmu_dir / "fmi3").mkdir(parents=True)
    (fmu_dir / "DynamicStall.fmu").symlink_to(FMU_DIR / "DynamicStall.fmu")
    (fmu_dir / "fmi3" / "DynamicStall.fmu").symlink_to(FMI3_FMU)
    cfg = RotorConfig(model=model, blades=2, stations=6, revolutions=2, steps_per_rev=36)
    two = run(cfg, fmi=2, fmu_dir=fmu_dir)
    three = run(cfg, fmi=3, fmu_dir=fmu_dir)
    assert two.backend == "fmi2" and three.backend == "fmi3"
    for name in ("beta", "beta_dot", "flap_moment"):
        assert np.array_equal(getattr(two, name), getattr(three, name)), name
    for name in ("CL", "alpha_eff", "stalled"):
        assert np.array_equal(two.disk[name], three.disk[name]), name


def test_fmpy_and_direct_calls_give_the_same_numbers(fmu_path):
    cfg = RotorConfig(model="modified", blades=1, stations=4, revolutions=2, steps_per_rev=24)
    a = run(cfg, calls="fmpy")
    b = run(cfg, calls="cabi")
    assert np.array_equal(a.beta, b.beta) and np.array_equal(a.disk["CL"], b.disk["CL"])


# --------------------------------------------------------------------------- command line


def run_cli(*args, timeout=600):
    env = {k: v for k, v in os.environ.items() if k not in ("DYNSTALL_PROG", "DYNSTALL_CHECK_ONLY")}
    return subprocess.run([entry_point("dynstall-rotor"), *args], capture_output=True, text=True, timeout=timeout,
                          env=env, cwd=REPO)


@pytest.mark.parametrize("args,word", [
    (["--mu", "-0.1"], "--mu"),
    (["--inflow", "lots"], "--inflow"),
    (["--root-cutout", "0.01", "--hinge-offset", "0.05"], "--root-cutout"),
    (["--stations", "0"], "--stations"),
    (["--theta0", "nan"], "--theta0"),
    (["--tip-loss", "1.2"], "--tip-loss"),
    (["--mu", "0.7"], "--mu"),           # the advancing tip past M = 1
])
def test_bad_arguments_exit_2_with_one_line(args, word):
    p = run_cli(*args, timeout=60)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, (p.returncode, p.stderr)
    assert "error: argument" in lines[0] and word in lines[0] and "Traceback" not in p.stderr


def test_command_line_writes_its_files(fmu_path, tmp_path):
    out = tmp_path / "rotor"
    p = run_cli("--model", "modified", "--mu", "0.3", "--blades", "2", "--stations", "5", "--revolutions", "2",
                "--steps-per-rev", "24", "--fmi", "2", "--out", str(out))
    assert p.returncode == 0, p.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"model", "revolutions", "beta0_deg", "beta1c_deg", "beta1s_deg", "CT", "stalled_fraction"}
    assert summary["model"] == "modified" and summary["revolutions"] == 2
    assert 0 <= summary["stalled_fraction"] <= 1 and summary["CT"] > 0
    for name in ("rotor.csv", "disk.csv", "rotor.json", "rotor_disk.png"):
        assert (out / name).is_file(), name
    rows = (out / "rotor.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 24


# --------------------------------------------------------------------------- stall on the disk


@pytest.mark.full
def test_retreating_blade_stall_region(fmu_path):
    """Modified model, μ = 0.35, C_T/σ ≈ 0.11, trimmed to zero first-harmonic flapping at a 6°
    forward shaft tilt: the outboard stall lies on the retreating side at ψ ≈ 270–340° (the
    literature's ψ ≈ 270–330°, outboard; docs/rotor.md, Stall), nothing stalls on the advancing
    side, and what stalls inboard hugs the reverse-flow circle (|α_eff| large where U_T is small)."""
    cfg = RotorConfig(model="modified", mu=0.35, theta0=math.radians(24), theta1s=math.radians(-8),
                      theta1c=math.radians(2), shaft_angle=math.radians(6), trim=True, revolutions=12)
    res = run(cfg)
    assert abs(res.harmonics["beta1c"]) < math.radians(0.2) and abs(res.harmonics["beta1s"]) < math.radians(0.2)
    assert res.ct / cfg.solidity > 0.09  # high thrust
    d = res.disk
    st = (d["stalled"] > 0) & (d["skipped"] == 0)
    psi = np.degrees(d["psi"]) % 360
    x = np.broadcast_to(res.r / cfg.radius, d["stalled"].shape)
    outboard = st & (x > 0.7)
    assert outboard.any()
    assert np.all((psi[outboard] > 250) & (psi[outboard] < 350)), np.unique(np.round(psi[outboard]))
    assert not np.any(st & (psi > 20) & (psi < 160))       # the advancing side
    inboard = st & (x <= 0.7)
    assert np.all(np.abs(d["u_t"][inboard]) < 0.3 * cfg.tip_speed)
