"""The command lines (issue 11, items 6 and 9): the installed package's console scripts and
the scripts/* wrappers in front of them.

Truths: python/pyproject.toml's [project.scripts] (every entry point listed there answers
--help with exit 0, from the venv's bin/ as installed); the conventions of dynstall.cli
(a bad argument: exit 2 and ONE stderr line `<prog>: error: argument <name>: …` naming the
value, no traceback, before anything is built; a run that diverges: exit 1 with the reason);
the section's positive-definite limit |cg_offset| < √(m I)/(m 2b) (src/models/airfoil_section.rs,
mass matrix [[m, S], [S, I]], S = m·cg_offset·2b).

A genuine divergence: cg_offset = 0.25 (below the limit 0.2877) — the twist passes 1 rad at
t = 0.039–0.041 s with the paper's step, its half and its quarter alike (so it is the system,
not the integrator).

The wrapper tests stop at the argument check, before scripts/build-fmu or cargo run: they
build nothing. The other runs call the entry points directly.
"""

from __future__ import annotations

import io
import json
import math
import os
import pathlib
import subprocess
import sys
import tomllib

import pytest

from dynstall import cli
from dynstall.cosim import aeroelastic as ae
from dynstall.cosim.master import CoSimulationError

from conftest import REPO, entry_point

PYPROJECT = REPO / "python" / "pyproject.toml"
ENV = {k: v for k, v in os.environ.items() if k not in ("DYNSTALL_PROG", "DYNSTALL_CHECK_ONLY")}


def entry_points() -> list[str]:
    return sorted(tomllib.loads(PYPROJECT.read_text())["project"]["scripts"])


def run(command, timeout=120, **kw):
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=ENV, cwd=REPO, **kw)


def one_error_line(p, *words):
    """Exit 2, exactly one line on stderr with `error: argument` and every word, no traceback."""
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert len(lines) == 1, p.stderr
    assert "error: argument" in lines[0] and "Traceback" not in p.stderr, p.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


# --------------------------------------------------------------------------- entry points


def test_pyproject_lists_the_entry_points():
    names = entry_points()
    for expected in ("dynstall-demo", "dynstall-aeroelastic", "dynstall-identify", "dynstall-validate",
                     "dynstall-aerodyn2csv", "dynstall-make-polar", "dynstall-bench-fmpy", "dynstall-bench-report"):
        assert expected in names, names


@pytest.mark.parametrize("name", entry_points())
def test_every_entry_point_answers_help(name):
    """Each console script of pyproject.toml, as installed in the venv, prints its help with
    every option's default."""
    p = run([entry_point(name), "--help"], timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("usage: " + name), p.stdout[:200]
    assert "Traceback" not in p.stderr
    if name not in ("dynstall-aeroelastic-study",):  # its only argument is a positional choice
        assert "(default: " in p.stdout, p.stdout


@pytest.mark.parametrize("wrapper", ["demo", "aeroelastic", "identify", "validate", "aerodyn2csv",
                                     "make-naca0012-polar"])
def test_wrappers_help_without_building(wrapper):
    """scripts/<tool> --help: the help of its entry point, named as typed, nothing built first."""
    p = run(["bash", str(REPO / "scripts" / wrapper), "--help"], timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(f"usage: scripts/{wrapper}"), p.stdout[:200]
    assert "Compiling" not in p.stderr and "Finished" not in p.stderr, p.stderr


# --------------------------------------------------------------------------- bad arguments


def test_aeroelastic_negative_duration():
    line = one_error_line(run(["bash", str(REPO / "scripts" / "aeroelastic"), "--duration", "-1"]),
                          "--duration", "-1")
    assert line.startswith("scripts/aeroelastic: error:"), line


def test_aeroelastic_cg_offset_beyond_the_definite_limit():
    """0.5 of the chord: the mass matrix is not positive definite — a bad argument (exit 2),
    never reported as a divergence."""
    p = run(["bash", str(REPO / "scripts" / "aeroelastic"), "--cg-offset", "0.5"])
    line = one_error_line(p, "--cg-offset", "0.5", "positive definite")
    assert "DIVERGED" not in p.stdout + p.stderr
    assert f"{ae.cg_offset_limit():.6f}" in line


def test_demo_zero_velocity():
    one_error_line(run(["bash", str(REPO / "scripts" / "demo"), "--velocity", "0"]), "--velocity", "0")


@pytest.mark.parametrize("name, args, words", [
    ("dynstall-demo", ["--cycles", "0"], ["--cycles", "0"]),
    ("dynstall-demo", ["--velocity", "400"], ["--velocity", "400"]),
    ("dynstall-demo", ["--semichord", "nan"], ["--semichord", "nan"]),
    ("dynstall-aeroelastic", ["--step", "0"], ["--step", "0"]),
    ("dynstall-aeroelastic", ["--model", "onera"], ["--model", "onera"]),
    ("dynstall-aeroelastic", ["--sweep", "0", "0.3"], ["--sweep", "0.3"]),
    ("dynstall-aeroelastic", ["--max-iterations", "0"], ["--max-iterations", "0"]),
    ("dynstall-aeroelastic", ["--duration", "x"], ["--duration", "'x'"]),
    ("dynstall-identify", ["--loop", "data=x.csv,mach=0.3,k=0.1,mean=15,amplitude=10", "--cycles", "1"],
     ["--cycles", "1"]),
    ("dynstall-identify", ["--loop", "data=/no/such.csv,mach=0.3,k=0.1,mean=15,amplitude=10"],
     ["--loop", "/no/such.csv"]),
    ("dynstall-validate", ["--points-per-cycle", "0"], ["--points-per-cycle", "0"]),
    ("dynstall-bench-fmpy", ["--steps", "0"], ["--steps", "0"]),
    ("dynstall-make-polar", ["--mach", "1"], ["--mach", "1"]),
    ("dynstall-aerodyn2csv", ["tests/data/synthetic_cambered.dat", "--table", "0"], ["--table", "0"]),
])
def test_bad_arguments_one_line_exit_2(name, args, words):
    line = one_error_line(run([entry_point(name), *args]), *words)
    assert line.startswith(f"{name}: error:"), line


def test_check_only_pass_accepts_good_arguments():
    """What the wrappers run before they build: good arguments, exit 0, nothing done."""
    p = subprocess.run([entry_point("dynstall-aeroelastic"), "--cg-offset", "0.05", "--out", "/nonexistent/x"],
                       capture_output=True, text=True, timeout=60, env={**ENV, "DYNSTALL_CHECK_ONLY": "1"})
    assert p.returncode == 0 and not p.stdout and not p.stderr, (p.stdout, p.stderr)


# --------------------------------------------------------------------------- runs


def test_a_diverging_run_exits_1_with_the_reason(tmp_path):
    """cg_offset 0.25 (definite: below 0.2877) diverges within 0.05 s: exit 1, the time and the
    reason on stderr, summary.json says so."""
    p = run([entry_point("dynstall-aeroelastic"), "--cg-offset", "0.25", "--duration", "0.5", "--no-benettin",
             "--no-plots", "--perturbation", "0", "--out", str(tmp_path)], timeout=120)
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert "DIVERGED at t = 0.0" in p.stderr and "exceeds its bound" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["diverged_at_s"] is not None and 0 < s["diverged_at_s"] < 0.1


def test_a_bounded_run_exits_0(tmp_path):
    p = run([entry_point("dynstall-aeroelastic"), "--duration", "0.2", "--no-benettin", "--no-plots",
             "--perturbation", "0", "--out", str(tmp_path)], timeout=120)
    assert p.returncode == 0, (p.stdout, p.stderr)
    assert json.loads((tmp_path / "summary.json").read_text())["diverged_at_s"] is None


def test_refused_parameters_are_a_set_up_error_not_a_divergence():
    """The master: an FMU that refuses its parameters in initialization raises
    CoSimulationError (the CLI's checks come first; this is the library's own guard)."""
    with pytest.raises(CoSimulationError, match="cg_offset"):
        ae.run(0.1, cg_offset=0.5)


def test_cg_offset_limit_is_the_definite_limit():
    limit = ae.cg_offset_limit()
    assert limit == pytest.approx(math.sqrt(7.95 * 0.115) / (7.95 * 2 * 0.209), rel=1e-15)
    assert ae.cg_offset_is_definite(0.99 * limit) and not ae.cg_offset_is_definite(1.01 * limit)
    assert not ae.cg_offset_is_definite(-1.01 * limit) and not ae.cg_offset_is_definite(float("nan"))


# --------------------------------------------------------------------------- progress


def test_progress_plain_lines_off_a_terminal():
    out = io.StringIO()
    with cli.Progress(4, "work", "steps", every_s=0.0, stream=out) as p:
        for _ in range(4):
            p.update()
    lines = out.getvalue().splitlines()
    assert lines and lines[0].startswith("work: 1/4 steps (25 %)") and "ETA" in lines[0], lines
    assert lines[-1].startswith("work: 4/4 steps (100 %)"), lines


def test_bench_report_records_quick(tmp_path):
    (tmp_path / "fmpy.json").write_text(json.dumps({"suite": "fmpy", "results": [
        {"suite": "fmpy", "name": "fmpy_loop", "model": "modified", "case": "deep_stall", "unit": "ns",
         "per": "step", "note": "", "samples": [1.0, 2.0, 3.0]}]}))
    p = run([entry_point("dynstall-bench-report"), "--dir", str(tmp_path), "--quick"])
    assert p.returncode == 0, p.stderr
    report = json.loads((tmp_path / "bench.json").read_text())
    assert report["quick"] is True and report["meta"]["quick"] is True


@pytest.mark.parametrize("args", [[], ["--openfast", "/nonexistent/openfast"], ["--openfast", ".", "--steps", "50"],
                                  ["--openfast", ".", "--models", "4,x"], ["--openfast", ".", "--bogus"]])
def test_bench_unsteadyaero_refuses_bad_arguments_in_one_line(args):
    """scripts/bench-unsteadyaero with bad arguments: one line on stderr naming the problem, exit 2,
    nothing built (no OpenFAST source is needed to check that)."""
    p = run(["bash", str(REPO / "scripts" / "bench-unsteadyaero"), *args], timeout=30)
    assert p.returncode == 2, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scripts/bench-unsteadyaero: "), p.stderr
    assert p.stdout == "", p.stdout


def test_bench_report_takes_the_unsteadyaero_step_it_is_given(tmp_path):
    """unsteadyaero.json (scripts/bench-unsteadyaero) gives the driver's step and the speed-up
    against it: its time over the station-step timed beside it (closed form: 6,000 / 400 = 15,
    6,000 / 500 = 12), and the goal of issue 13 (≥ 15×) is a lower bound: met at exactly 15,
    missed below. A file that is not such a result is refused in one line, exit 1."""
    beside = {"fmi3_station_step deep_stall N=8": {"median_ns": 400.0},
              "fmi3_station_step deep_stall N=128": {"median_ns": 500.0}}
    (tmp_path / "unsteadyaero.json").write_text(json.dumps({
        "openfast_commit": "2895884d2", "compiler": "gfortran",
        "models": {"4": {"UAMod": 4, "name": "HGM", "time": {"user_us_per_step": 6.0}, "ir_per_step": 30000.0}},
        "fmu_beside": {"rows": beside}}))
    p = run([entry_point("dynstall-bench-report"), "--dir", str(tmp_path)])
    assert p.returncode == 0, p.stderr
    rows = {(r["name"], r["case"]): r for r in json.loads((tmp_path / "bench.json").read_text())["results"]}
    assert rows[("ua_driver_step", "deep_stall")]["median"] == 6000.0
    assert rows[("callgrind_ir_ua_driver_step", "deep_stall")]["median"] == 30000.0
    at8 = rows[("speedup_fmi3_vs_unsteadyaero_measured", "deep_stall N=8")]
    at128 = rows[("speedup_fmi3_vs_unsteadyaero_measured", "deep_stall N=128")]
    assert (at8["median"], at8["met"]) == (15.0, True)
    assert (at128["median"], at128["met"]) == (12.0, False)
    (tmp_path / "unsteadyaero.json").write_text('{"models": {"4": {"time": {"user_us_per_step": 6.0}}}}')
    p = run([entry_point("dynstall-bench-report"), "--dir", str(tmp_path)])
    assert p.returncode == 1 and "Traceback" not in p.stderr, p.stderr
    assert p.stderr.strip().count("\n") == 0 and "unsteadyaero.json" in p.stderr and "UAMod" in p.stderr, p.stderr


# --------------------------------------------------------------------------- README


def test_readme_python_snippet_runs_without_warnings(fmu_path):
    """The snippet of README.md, "Using the FMU from Python", runs from the repository root and
    fmpy prints no "missing input" warning."""
    text = (REPO / "README.md").read_text()
    section = text[text.index("## Using the FMU from Python"):]
    code = section[section.index("```python\n") + len("```python\n"):]
    code = code[:code.index("```")]
    p = run([sys.executable, "-c", code], timeout=120)
    assert p.returncode == 0, p.stderr
    assert "Warning" not in p.stdout + p.stderr, p.stdout + p.stderr
    assert 1.5 < float(p.stdout.strip().splitlines()[-1]) < 2.0


# --------------------------------------------------------------------------- validate --check


def test_validate_check_compares_within_the_stated_tolerance(tmp_path, capsys):
    """scripts/validate --check: a number that moved by more than 1e-6·|committed| + 1e-9 fails
    (exit 1, named on stderr); one within it, or equal, passes."""
    from dynstall import validate

    committed = {"a": 1.0, "b": 2e-12, "c": -0.5}
    path = tmp_path / "summary.json"
    assert validate.check_numbers(dict(committed), committed, path) == 0
    assert validate.check_numbers({**committed, "a": 1.0 + 5e-7}, committed, path) == 0
    assert validate.check_numbers({**committed, "a": 1.0 + 2e-6}, committed, path) == 1
    assert "moved: a" in capsys.readouterr().err
    assert validate.check_numbers({**committed, "b": 5e-9}, committed, path) == 1
    assert validate.check_numbers({"a": 1.0, "b": 2e-12}, committed, path) == 1  # c no longer computed


def test_committed_validation_summary_links_the_figures_stored_once():
    """docs/validation/summary.md links each figure where it is stored, once, in the FMU's
    documentation folder; summary.json holds its numbers; neither holds a date."""
    import re

    text = (REPO / "docs" / "validation" / "summary.md").read_text()
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert len(links) == 9, links
    for link in links:
        assert link.startswith("../../modelDescription/DynamicStall/documentation/validation_"), link
        assert (REPO / "docs" / "validation" / link).resolve().is_file(), link
    assert not list((REPO / "docs" / "validation").glob("*.png"))
    assert not re.search(r"20\d\d-\d\d-\d\d|Generated in", text)
    numbers = json.loads((REPO / "docs" / "validation" / "summary.json").read_text())
    assert len(numbers) > 200 and all(isinstance(v, float) for v in numbers.values())
