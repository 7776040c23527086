"""The master uses the FMUs' directional derivatives (issue 12, item 4):

* the implicit co-simulation with Newton's method on the interface, its Jacobian assembled from
  fmi2GetDirectionalDerivative (``jacobian="fmu"``), against IQN-ILS (``"iqn"``, the default):
  fewer iterations per step, the same response to the coupling tolerance;
* the Model Exchange mode (dynstall.cosim.model_exchange: both FMUs' 12 states in one
  integrator, the added-mass loop solved with the directional derivatives) against the Rust
  monolithic integration (aeroelastic-monolithic): equal to within the monolithic RK4's own
  error, which goes to the ME solution as its substep shrinks (≤ 5e-7 of the peak at 1/128 of
  the paper's step);
* the command line's new options refuse what they cannot do (exit 2, one line).

Numbers and commands: docs/aeroelastic.md, "The master with the FMUs' Jacobians".
Short runs (fast: well under 20 s together).
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

from dynstall.cosim import aeroelastic as ae
from dynstall.cosim import model_exchange as me

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", autouse=True)
def built():
    for fmu in ("DynamicStall.fmu", "AirfoilSection.fmu"):
        if not (ae.FMU_DIR / fmu).is_file():
            pytest.fail(f"{ae.FMU_DIR / fmu} not found: build with scripts/build-fmu (scripts/test does)")
    ae._monolithic_binary()  # built if missing (test_aeroelastic.py rebuilds it when out of date)


_runs: dict = {}


def cosim(jacobian, cg=0.03, duration=0.3):
    key = (jacobian, cg, duration)
    if key not in _runs:
        r = ae.run(duration, cg_offset=cg, jacobian=jacobian)
        assert r.diverged_at is None, r.reason
        _runs[key] = r
    return _runs[key]


# --------------------------------------------------------------------------- Newton vs IQN-ILS


def test_newton_with_the_fmu_jacobian_needs_fewer_iterations_than_iqn_ils():
    # Measured over 0.3 s at 3 % (96 steps, the paper's step): IQN-ILS 4.00 per step (max 4);
    # Newton with the FMU Jacobian 3.84 (max 4; 3 in 15 of the steps). Over 20 s: see the docs.
    iqn, newton = cosim("iqn"), cosim("fmu")
    print(f"\niterations per step: IQN-ILS {iqn.iterations.mean():.3f} (max {iqn.iterations.max()}), "
          f"Newton (FMU Jacobian) {newton.iterations.mean():.3f} (max {newton.iterations.max()})")
    assert iqn.iterations.mean() >= 3.95
    assert newton.iterations.mean() <= 3.9
    assert newton.iterations.max() <= iqn.iterations.max()
    assert newton.unconverged_steps == 0 and iqn.unconverged_steps == 0
    assert newton.worst_residual <= 1e-9


def test_newton_gives_the_same_response_as_iqn_ils():
    iqn, newton = cosim("iqn"), cosim("fmu")
    assert np.array_equal(iqn.time, newton.time)
    for ref in ("section.plunge", "section.twist", "aero.lift", "aero.moment"):
        peak = np.max(np.abs(iqn[ref]))
        diff = np.max(np.abs(newton[ref] - iqn[ref])) / peak
        assert diff <= 1e-8, (ref, diff)  # the coupling tolerance is 1e-10 per step


def test_feedthrough_alone_converges_but_slowly():
    # Without the structure's step response the Newton update only knows the added-mass loop:
    # it converges linearly (about 9.4 iterations per step measured).
    plain = cosim("fmu-plain", duration=0.1)
    iqn = cosim("iqn", duration=0.1)
    assert plain.unconverged_steps == 0
    assert plain.iterations.mean() > iqn.iterations.mean()
    peak = np.max(np.abs(iqn["section.plunge"]))
    assert np.max(np.abs(plain["section.plunge"] - iqn["section.plunge"])) <= 1e-7 * peak


# --------------------------------------------------------------------------- Model Exchange


def test_model_exchange_equals_the_monolithic_integration():
    duration = 0.5
    got = me.run(duration, cg_offset=0.03)
    assert got["diverged_at"] is None, got["reason"]
    assert got["events"] > 0  # the stall switch is crossed (events)
    c = got["columns"]
    errors = {}
    for div in (8, 128):
        m = ae.monolithic(cg_offset=0.03, duration=duration, max_step=ae.STEP_S / div)
        assert np.allclose(m["t"], c["t"], rtol=0, atol=1e-9)
        errors[div] = {k: float(np.max(np.abs(c[k] - m[k])) / np.max(np.abs(m[k])))
                       for k in ("h", "hd", "phi", "phid", "hdd", "phidd", "CL", "CM")}
    print("\nME vs monolithic (max |difference| / peak):")
    for div, e in errors.items():
        print(f"  monolithic substep step/{div}: " + "  ".join(f"{k} {v:.2e}" for k, v in e.items()))
    # The stated tolerance: 5e-7 of the peak against the monolithic at 1/128 of the step
    # (measured ≤ 2.6e-7), and the difference is the monolithic's RK4 error: it shrinks with its step.
    for k, v in errors[128].items():
        assert v <= 5e-7, (k, v)
        assert v < errors[8][k] / 20, (k, v, errors[8][k])


# --------------------------------------------------------------------------- command line


def one_error_line(capsys, args, *words):
    from dynstall.cosim import cli

    with pytest.raises(SystemExit) as e:
        cli.main(args)
    lines = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2, (e.value.code, lines)
    assert len(lines) == 1, lines
    assert "error: argument" in lines[0], lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def test_jacobian_needs_the_implicit_coupling(capsys):
    one_error_line(capsys, ["--coupling", "explicit", "--jacobian", "fmu"], "--jacobian", "implicit")
    one_error_line(capsys, ["--coupling", "model-exchange", "--jacobian", "fmu"], "--jacobian", "implicit")


def test_unknown_jacobian_and_coupling_are_refused(capsys):
    one_error_line(capsys, ["--jacobian", "broyden"], "--jacobian", "broyden")
    one_error_line(capsys, ["--coupling", "cvode"], "--coupling", "cvode")
