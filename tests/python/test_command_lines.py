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


def test_progress_draws_a_bar_on_a_terminal_that_reports_no_size(monkeypatch):
    """A pty nobody sized (`script`, `docker exec -t`, some CI runners: 0 columns, 0 lines) is
    still a terminal: the bar is drawn (before: tqdm's dynamic size gave 0 x -1 and it drew
    nothing at all, while the plain lines were off too)."""
    master, slave = os.openpty()
    assert os.get_terminal_size(slave) == (0, 0)
    stream = io.TextIOWrapper(os.fdopen(slave, "wb", buffering=0), write_through=True)
    monkeypatch.setattr(sys, "stderr", stream)  # tqdm sizes sys.stderr from its terminal
    try:
        with cli.Progress(3, "work", "steps") as p:
            assert p.interactive
            p.update(3)
        os.set_blocking(master, False)
        drawn = os.read(master, 65536).decode("utf-8", "replace")
    finally:
        stream.close()
        os.close(master)
    assert "work:" in drawn and "/3" in drawn, repr(drawn)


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


# --------------------------------------------------------------------------- the audit's fixes
# Truth: the conventions of dynstall.cli (module docstring): a bad argument — here an output
# path that cannot be created, a loop value out of its range, a file that does not exist — is
# ONE stderr line `<prog>: error: argument <name>: <value>…`, exit 2, no traceback, before any
# work; a run with nothing to do or that fails is one line and exit 1. None of these needs the
# FMI: they stop at the argument checks (or, for the polar file, at a listing of the FMU's zip).

LOOP = "data=data/mcalister1982/frame9217_cl.csv,mach=0.29,k=0.098,mean=15,amplitude=10"
LOOP_9210 = LOOP.replace("9217", "9210")
BLOCKED = "{tmp}/a_file/x"  # under a regular file: no folder can be created there


def in_process(monkeypatch, capsys, name, args):
    """The entry point `name` of pyproject.toml called in this process (the module's main(), as
    the console script calls it), from the repository root; its exit status and output as a
    CompletedProcess. An exception other than SystemExit fails the test (the traceback case)."""
    import importlib

    module, function = tomllib.loads(PYPROJECT.read_text())["project"]["scripts"][name].split(":")
    for variable in ("DYNSTALL_PROG", "DYNSTALL_CHECK_ONLY"):
        monkeypatch.delenv(variable, raising=False)
    monkeypatch.chdir(REPO)
    capsys.readouterr()
    try:
        code = getattr(importlib.import_module(module), function)(list(args))
    except SystemExit as e:
        code = e.code
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess([name, *args], code, out, err)


@pytest.mark.parametrize("name, args, option", [
    ("dynstall-demo", ["--out", BLOCKED], "--out"),
    ("dynstall-aeroelastic", ["--out", BLOCKED], "--out"),
    ("dynstall-identify", ["--loop", LOOP, "--json", BLOCKED], "--json"),
    ("dynstall-identify", ["--loop", LOOP, "--plot", BLOCKED], "--plot"),
    ("dynstall-identify", ["--cross-validate", "--loop", LOOP, "--loop", LOOP_9210, "--out-dir", BLOCKED], "--out-dir"),
    ("dynstall-validate", ["--out", BLOCKED], "--out"),
    ("dynstall-aerodyn2csv", ["tests/data/synthetic_cambered.dat", "--out", BLOCKED], "--out"),
    ("dynstall-make-polar", ["--out", BLOCKED], "--out"),
    ("dynstall-bench-fmpy", ["--json", BLOCKED], "--json"),
    ("dynstall-flutter", ["--out", BLOCKED], "--out"),
    ("dynstall-rotor", ["--out", BLOCKED], "--out"),
    ("dynstall-sweep", ["docs/sweeps/table3.toml", "--out", BLOCKED], "--out"),
    ("dynstall-bench-sweep", ["--out", BLOCKED], "--out"),
    ("dynstall-build-ssp", ["--out", BLOCKED], "--out"),
    ("dynstall-cosim-libcosim", ["--out", BLOCKED], "--out"),
])
def test_an_output_that_cannot_be_created_is_a_bad_argument(tmp_path, monkeypatch, capsys, name, args, option):
    """Before: a traceback (NotADirectoryError / FileExistsError) at the end of the run — after
    12 s of runs for validate, after the whole fit for identify — or exit 1 after the work."""
    (tmp_path / "a_file").write_text("")
    args = [a.format(tmp=tmp_path) for a in args]
    line = one_error_line(in_process(monkeypatch, capsys, name, args), option, str(tmp_path / "a_file" / "x"))
    assert line.startswith(f"{name}: error:") and "not a folder" in line, line


def test_an_output_folder_that_is_a_file_is_a_bad_argument(tmp_path):
    (tmp_path / "f").write_text("")
    one_error_line(run([entry_point("dynstall-demo"), "--out", str(tmp_path / "f")]), "--out", "is not a folder")


@pytest.mark.parametrize("loop, args, words", [
    (LOOP.replace("mach=0.29,", ""), ["--mach", "-1"], ["--mach", "-1"]),
    (LOOP.replace("mach=0.29,", ""), ["--mach", "1"], ["--mach", "1", "< 1"]),
    (LOOP.replace("k=0.098,", ""), ["--k", "0"], ["--k", "0"]),
    (LOOP.replace(",amplitude=10", ""), ["--amplitude", "-1"], ["--amplitude", "-1"]),
    (LOOP + ",mach=5", [], ["--loop", "mach = 5", "0 < mach < 1"]),
    (LOOP.replace("k=0.098", "k=inf"), [], ["--loop", "k = inf", "k > 0"]),
    (LOOP.replace("mean=15", "mean=nan"), [], ["--loop", "mean = nan"]),
    (LOOP.replace("amplitude=10", "amplitude=x"), [], ["--loop", "amplitude = 'x'", "not a number"]),
])
def test_identify_names_the_loop_value_out_of_range(monkeypatch, capsys, loop, args, words):
    """Before: `need 0 < mach < 1, k > 0, amplitude > 0, semichord > 0` for any of them, without
    the value; k = inf and mean = nan were accepted."""
    one_error_line(in_process(monkeypatch, capsys, "dynstall-identify", ["--loop", loop, *args]), *words)


def test_identify_refuses_a_polar_file_that_is_nowhere(fmu_path, tmp_path):
    """airfoil=table with a polar_file that is neither a file nor in the FMU's resources/: exit 2
    naming it (before: exit 1 from fmi2EnterInitializationMode, after the FMU was loaded)."""
    common = ["--loop", LOOP, "--fmu", str(fmu_path), "--json", str(tmp_path / "i.json"), "--plot", ""]
    one_error_line(run([entry_point("dynstall-identify"), *common, "--airfoil", "table", "--polar-file",
                        "/no/such.csv"]), "--polar-file", "/no/such.csv", "naca0012_M0.3.csv")
    one_error_line(run([entry_point("dynstall-identify"), *common[:1], LOOP + ",airfoil=table,polar_file=nope.csv",
                        *common[2:]]), "--loop", "nope.csv")


@pytest.mark.parametrize("name, args, words", [
    ("dynstall-build-ssp", ["--fmu-dir", "/no/such"], ["--fmu-dir", "/no/such"]),
    ("dynstall-options-figures", ["--fmu", "/no/such.fmu", "--out", "."], ["--fmu", "/no/such.fmu"]),
    ("dynstall-sweep", ["/no/such.toml", "--out", "{tmp}/sweep"], ["SPEC.toml", "/no/such.toml"]),
])
def test_a_missing_input_is_a_bad_argument(tmp_path, name, args, words):
    """Before: exit 1 without the option's name (build-ssp, options-figures); the spec's path
    printed twice without the argument's name (sweep)."""
    line = one_error_line(run([entry_point(name), *[a.format(tmp=tmp_path) for a in args]]), *words)
    assert line.count(words[1]) == 1, line


def test_bench_report_without_results_fails(tmp_path):
    """An empty --dir: exit 1, one line naming it, nothing written (before: an empty table, exit 0)."""
    p = run([entry_point("dynstall-bench-report"), "--dir", str(tmp_path)])
    assert p.returncode == 1 and "Traceback" not in p.stderr, (p.returncode, p.stderr)
    assert p.stderr.strip().count("\n") == 0 and str(tmp_path) in p.stderr, p.stderr
    assert not list(tmp_path.iterdir())


def test_aeroelastic_study_without_the_fmus_fails_in_one_line(monkeypatch, capsys, tmp_path):
    """Before: a traceback from the first run."""
    from dynstall import paths
    from dynstall.cosim import study

    monkeypatch.setattr(paths, "FMU_DIR", tmp_path)
    assert study.main(["steps"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "DynamicStall.fmu" in err[0] and "not found" in err[0], err


@pytest.mark.parametrize("script, args, code, words", [
    ("build-fmu", ["--bogus"], 2, ["unknown option", "--bogus"]),
    ("build-fmu", ["NoSuchModel"], 2, ["unknown FMU", "NoSuchModel", "DynamicStall"]),
    ("build-fmu", ["../modelDescription/DynamicStall"], 2, ["unknown FMU"]),
    ("valgrind", ["--bogus"], 2, ["unknown option", "--bogus"]),
    ("valgrind", ["no_such_test"], 2, ["unknown test target", "no_such_test", "lifecycle"]),
])
def test_build_scripts_refuse_bad_arguments_before_building(script, args, code, words):
    """Before: build-fmu exit 1 (and an option taken for an FMU id); valgrind passed them to
    cargo (exit 1, ten lines)."""
    p = run(["bash", str(REPO / "scripts" / script), *args], timeout=30)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == code and len(lines) == 1, (p.returncode, p.stderr)
    assert lines[0].startswith(f"scripts/{script}: ") and all(w in lines[0] for w in words), lines
    assert "cargo" not in p.stderr and "Compiling" not in p.stderr


def test_valgrind_help_builds_nothing():
    p = run(["bash", str(REPO / "scripts" / "valgrind"), "--help"], timeout=30)
    assert p.returncode == 0 and "scripts/valgrind TEST..." in p.stdout and not p.stderr, (p.stdout, p.stderr)


@pytest.mark.parametrize("wrapper, args, words", [
    ("demo", ["--fmu", "/no/such.fmu"], ["--fmu", "/no/such.fmu"]),
    ("options-figures", ["--fmu", "/no/such.fmu", "--out", "."], ["--fmu", "/no/such.fmu"]),
    ("flutter", ["--fmu-dir", "/no/such"], ["--fmu-dir", "/no/such"]),
    ("rotor", ["--fmu-dir", "/no/such"], ["--fmu-dir", "/no/such"]),
    ("build-ssp", ["--fmu-dir", "/no/such"], ["--fmu-dir", "/no/such"]),
    ("sweep", ["docs/sweeps/table3.toml", "--out", "{tmp}/sweep", "--fmu-dir", "/no/such"], ["--fmu-dir", "/no/such"]),
])
def test_wrappers_refuse_before_building(tmp_path, wrapper, args, words):
    """The wrappers with --fmu (demo, options-figures) or --fmu-dir (flutter, rotor, build-ssp,
    sweep; aeroelastic too) build no FMU, as scripts/identify (before: the build, then the refusal)."""
    p = run(["bash", str(REPO / "scripts" / wrapper), *[a.format(tmp=tmp_path) for a in args]], timeout=60)
    line = one_error_line(p, *words)
    assert line.startswith(f"scripts/{wrapper}: error:"), line
    assert "Compiling" not in p.stderr and "Finished" not in p.stderr


def test_check_output_accepts_what_can_be_created(tmp_path):
    """The check refuses only what cannot be written: a missing chain of folders under a
    writable one, an existing file to overwrite, '' (no output) all pass."""
    p = cli.ArgumentParser(prog="t")
    p.check_output("--out", tmp_path / "a" / "b" / "c", folder=True)
    p.check_output("--json", tmp_path / "new" / "x.json")
    (tmp_path / "old.json").write_text("{}")
    p.check_output("--json", tmp_path / "old.json")
    p.check_output("--plot", "")
    p.check_output("--report", None)
    with pytest.raises(SystemExit) as e:
        p.check_output("--json", tmp_path)  # a folder where a file goes
    assert e.value.code == 2


class _Anything:
    """A stand-in for any result of a run (a number, a column, a record): every operation gives
    another one, so the study's formatting runs without integrating anything."""

    def __getattr__(self, name):
        return _Anything()

    def __call__(self, *a, **k):
        return _Anything()

    def __getitem__(self, k):
        return _Anything()

    def __iter__(self):
        return iter([_Anything(), _Anything()])

    def __format__(self, spec):
        return "0"

    def __float__(self):
        return 0.0

    __truediv__ = __rtruediv__ = __sub__ = __rsub__ = __mul__ = __rmul__ = __add__ = __radd__ = __call__
    __ge__ = __gt__ = __le__ = __lt__ = __abs__ = __neg__ = __call__


@pytest.mark.parametrize("command", ["coupling", "steps", "route", "lyapunov", "jacobian"])
def test_aeroelastic_study_progress_counts_every_run(monkeypatch, capsys, command):
    """dynstall-aeroelastic-study runs for minutes: its bar's total is the number of runs the
    measurement makes (monolithic integrations, co-simulations, Benettin estimates, the Model
    Exchange run), and it reaches it: each run is counted once. The runs are stubbed (counted)."""
    from dynstall.cosim import analysis, model_exchange, study

    made = []
    for module, name in ((ae, "monolithic"), (ae, "run"), (ae, "benettin"), (model_exchange, "run")):
        monkeypatch.setattr(module, name, lambda *a, _n=f"{module.__name__}.{name}", **k: made.append(_n) or _Anything())
    for name in ("harmonic_fit", "detect_period", "two_trajectory_lyapunov"):
        monkeypatch.setattr(analysis, name, lambda *a, **k: _Anything())
    monkeypatch.setattr(study, "first_harmonic", lambda *a, **k: (_Anything(), _Anything()))
    monkeypatch.setattr(ae, "as_columns", lambda r: _Anything())
    counted = []

    class Bar:
        def __init__(self, total, what, unit, **k):
            counted.append([total, 0])

        def update(self, n=1):
            counted[-1][1] += n

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(cli, "Progress", Bar)
    for f in ("DynamicStall.fmu", "AirfoilSection.fmu"):  # main() checks that they exist
        assert (REPO / "target" / "fmu" / f).is_file(), f"target/fmu/{f} missing: scripts/build-fmu first"
    assert study.main([command]) == 0, capsys.readouterr().err
    assert counted == [[len(made), len(made)]], (counted, made)
    assert len(made) > 0
