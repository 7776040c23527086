"""scripts/sweep (dynstall.sweep, issue 15): parameter studies on Dask distributed.

Truths: a case run on a Dask worker (FMUs shipped as bytes, a LocalCluster of two processes, or
a scheduler and two workers started as separate processes) is the same computation as the case
run here, one after another, so its summary numbers are equal bit for bit; a case whose option
value the tool refuses is a row with the tool's message naming the option and the value, and a
case with negative plunge damping (an unstable linear term: h grows like exp(|c|t/2m)) diverges
and is a row, while the sweep completes; --resume recomputes nothing; a bad spec is one line
naming the key and the value, exit 2 (the package's command-line rule).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import signal
import subprocess
import sys
import time

import distributed  # noqa: F401  (pinned in scripts/requirements.txt: missing is a failure, not a skip)
import pyarrow.parquet as pq
import pytest

from dynstall.sweep import driver, runner, spec as sp

REPO = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = REPO / "target" / "fmu"
BIN = pathlib.Path(sys.executable).parent
ENV = {k: v for k, v in os.environ.items() if k not in ("DYNSTALL_PROG", "DYNSTALL_CHECK_ONLY")}

# Six short cases: two bounded, two diverging (negative plunge damping), two refused (|cg| too large).
SPEC = """
tool = "aeroelastic"
[fixed]
model = "modified"
duration = 1.2
transient = 0.3
benettin = false
plots = false
[vary]
cg_offset = [0.0, 0.03, 0.9]
plunge-damping = [0.0, -400.0]
"""
#: the plunge mass of AirfoilSection (dynstall.cosim.section): growth rate |c|/(2m) of the heave
GROWTH_PER_S = 400.0 / (2 * 7.95)
NUMBERS = ["heave_m", "torsion_rad", "lyapunov_per_s", "mean_heave_m", "mean_torsion_rad", "diverged_at_s",
           "period_multiple", "periodic", "iterations_mean"]


def sequential(spec_text: str) -> list[dict]:
    """The cases of a spec run here, one after another, through the same runner."""
    s = sp.parse_spec(spec_text)
    fmus = {n: (FMU_DIR / n).read_bytes() for n in s.tool.fmus}
    return [runner.run_case(s.tool.name, s.argv(c), fmus, i) for i, c in enumerate(s.cases())]


def same_results(rows: list[dict], reference: list[dict]):
    assert len(rows) == len(reference)
    for r, ref in zip(sorted(rows, key=lambda r: r["case"]), reference):
        assert r["case"] == ref["case"]
        assert r["status"] == ref["status"], (r, ref)
        assert r["error"] == ref["error"]
        for k in NUMBERS:
            assert r.get(k) == ref["fields"].get(k), (r["case"], k)  # bit for bit
        assert r["poincare_h_m"] == ref["poincare_h_m"]
        assert r["summary_json"] == _without_runtime(ref["summary_json"], r["summary_json"])


def _without_runtime(ref_json, got_json):
    """The summaries equal but for the wall time each run measured."""
    if ref_json is None:
        return None
    ref, got = json.loads(ref_json), json.loads(got_json)
    ref["runtime_s"] = got["runtime_s"]
    return json.dumps(ref, sort_keys=True)


@pytest.fixture(scope="module")
def reference():
    return sequential(SPEC)


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "spec.toml").write_text(SPEC)
    code = driver.main([str(d / "spec.toml"), "--out", str(d / "out"), "--workers", "2", "--dashboard", ""])
    return d, code


def test_local_cluster_equals_cases_one_after_another(local_sweep, reference):
    d, code = local_sweep
    rows, meta = driver.read_results(d / "out" / "results.parquet")
    same_results(rows, reference)
    assert len({r["worker"] for r in rows}) >= 1
    assert code == 1  # the refused cases are errors: reported, after every case ran


def test_failing_and_diverging_cases_are_rows(local_sweep):
    d, _ = local_sweep
    rows, _ = driver.read_results(d / "out" / "results.parquet")
    assert len(rows) == 6
    by = {(r["cg_offset"], r["plunge-damping"]): r for r in rows}
    for damping in (0.0, -400.0):
        bad = by[(0.9, damping)]
        assert bad["status"] == "error"
        assert "--cg-offset" in bad["error"] and "0.9" in bad["error"]
    for cg in (0.0, 0.03):
        ok, div = by[(cg, 0.0)], by[(cg, -400.0)]
        assert ok["status"] == "ok" and ok["diverged_at_s"] is None and ok["heave_m"] > 0
        assert div["status"] == "diverged"
        # |h| from ~0.1 m to the 10 m limit (50 b) at exp(25 t): well within the 1.2 s run
        assert 0 < div["diverged_at_s"] < math.log(10 / 0.01) / GROWTH_PER_S + 0.3
    assert all(r["seconds"] is not None and r["seconds"] >= 0 for r in rows)


def test_parquet_reloads_with_its_metadata(local_sweep):
    d, _ = local_sweep
    table = pq.read_table(d / "out" / "results.parquet")
    meta = json.loads(table.schema.metadata[driver.META_KEY])
    assert meta["spec"] == sp.parse_spec(SPEC).as_json()
    assert meta["spec_text"] == SPEC
    from fmpy import read_model_description

    for name in ("DynamicStall.fmu", "AirfoilSection.fmu"):
        assert meta["fmus"][name]["guid"] == read_model_description(str(FMU_DIR / name)).guid
    import dask
    import pyarrow

    assert meta["versions"]["dask"] == dask.__version__ and meta["versions"]["pyarrow"] == pyarrow.__version__
    assert table.num_rows == 6
    import pyarrow.types as pt

    kind = table.schema.field("poincare_h_m").type
    assert pt.is_list(kind) and pt.is_float64(kind.value_type)
    assert {"cg_offset", "plunge-damping", "status", "error", "seconds", "heave_m", "torsion_rad", "periodic",
            "lyapunov_per_s", "diverged_at_s"} <= set(table.column_names)


def test_poincare_samples_are_h_at_multiples_of_the_period(local_sweep):
    d, _ = local_sweep
    rows, _ = driver.read_results(d / "out" / "results.parquet")
    from dynstall.cosim.aeroelastic import PERIOD_S

    r = next(r for r in rows if r["cg_offset"] == 0.0 and r["plunge-damping"] == 0.0)
    # t = nT in [0.3, 1.2] s: n = 2, 3, 4 (T = 0.2753 s)
    assert len(r["poincare_h_m"]) == math.floor(1.2 / PERIOD_S) - math.ceil(0.3 / PERIOD_S) + 1


def test_resume_recomputes_nothing(local_sweep):
    d, _ = local_sweep
    before = (d / "out" / "rows.jsonl").read_text()
    p = subprocess.run([str(BIN / "dynstall-sweep"), str(d / "spec.toml"), "--out", str(d / "out"), "--resume",
                        "--no-plots"], capture_output=True, text=True, env=ENV, timeout=120)
    assert "6 of 6 cases already" in p.stdout and "0 to run" in p.stdout, p.stdout + p.stderr
    assert (d / "out" / "rows.jsonl").read_text() == before
    assert "worker(s)" not in p.stdout  # no cluster was started


def test_resume_runs_only_the_missing_cases(local_sweep, reference, tmp_path, capsys):
    d, _ = local_sweep
    out = tmp_path / "out"
    out.mkdir()
    lines = (d / "out" / "rows.jsonl").read_text().splitlines()
    keep = [ln for ln in lines if json.loads(ln)["status"] != "ok"]  # drop the two bounded cases
    (out / "rows.jsonl").write_text("\n".join(keep) + "\n" + lines[0][:20])  # and a line torn by a crash
    code = driver.main([str(d / "spec.toml"), "--out", str(out), "--resume", "--workers", "1", "--dashboard", "",
                        "--no-plots"])
    assert code == 1
    rows, _ = driver.read_results(out / "results.parquet")
    same_results(rows, reference)
    # --retry-errors: the two refused cases once more (refused again, the same message), nothing else
    code = driver.main([str(d / "spec.toml"), "--out", str(out), "--resume", "--retry-errors", "--workers", "1",
                        "--dashboard", "", "--no-plots"])
    assert code == 1
    assert "4 of 6 cases already" in capsys.readouterr().out
    rows, _ = driver.read_results(out / "results.parquet")
    same_results(rows, reference)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_scheduler_and_two_worker_processes_give_the_same_results(tmp_path, reference):
    procs = []
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    try:
        procs.append(subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--dashboard-address", f"127.0.0.1:{_free_port()}"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=ENV,
                                      start_new_session=True, cwd=tmp_path))
        for k in range(2):
            procs.append(subprocess.Popen([str(BIN / "dask"), "worker", address, "--nthreads", "1", "--no-dashboard",
                                           "--name", f"w{k}"], stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL, env=ENV, start_new_session=True, cwd=tmp_path))
        from dask.distributed import Client

        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="5s") as c:
                    c.wait_for_workers(2, timeout=max(1, deadline - time.monotonic()))
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        (tmp_path / "spec.toml").write_text(SPEC)
        code = driver.main([str(tmp_path / "spec.toml"), "--out", str(tmp_path / "out"), "--scheduler", address,
                            "--no-plots"])
        assert code == 1
        rows, _ = driver.read_results(tmp_path / "out" / "results.parquet")
        same_results(rows, reference)
        assert len({r["worker"] for r in rows}) == 2  # both worker processes took cases
    finally:
        for p in reversed(procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


# --------------------------------------------------------------------------- the spec


def test_inclusive_float_safe_ranges():
    s = sp.parse_spec('tool = "aeroelastic"\n[vary]\ncg_offset = { start = -0.03, stop = 0.08, step = 0.0025 }\n')
    v = s.vary["cg_offset"]
    assert len(v) == 45 and v[0] == -0.03 and v[-1] == 0.08 and v[12] == 0.0 and v[24] == 0.03
    s = sp.parse_spec('tool = "aeroelastic"\n[vary]\nduration = { start = 0, stop = 1, step = 0.1 }\n')
    assert s.vary["duration"] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    s = sp.parse_spec('tool = "aeroelastic"\n[vary]\nmax_iterations = { start = 10, stop = 1, step = -3 }\n')
    assert s.vary["max_iterations"] == [10, 7, 4, 1]


def test_cases_are_the_product_and_argv_the_tools_options():
    s = sp.parse_spec('tool = "aeroelastic"\n[fixed]\nmodel = "petot"\nplots = false\nbenettin = true\n'
                      '[vary]\ncg_offset = [0.0, 0.05]\ncoupling = ["implicit", "explicit"]\n')
    assert s.cases() == [{"cg_offset": 0.0, "coupling": "implicit"}, {"cg_offset": 0.0, "coupling": "explicit"},
                         {"cg_offset": 0.05, "coupling": "implicit"}, {"cg_offset": 0.05, "coupling": "explicit"}]
    argv = s.argv(s.cases()[3])
    assert argv == ["--model", "petot", "--no-plots", "--benettin", "--cg-offset", "0.05", "--coupling", "explicit"]
    from dynstall.cosim import cli

    args = cli.build_parser().parse_args(argv)
    assert (args.model, args.plots, args.cg_offset, args.coupling) == ("petot", False, 0.05, "explicit")
    f = sp.parse_spec('tool = "flutter"\n[fixed]\nset = ["aero.lift_a0=0.3", "section.plunge_damping=1"]\n'
                      '[vary]\ncg_offset = [0.05]\n')
    assert f.argv(f.cases()[0]) == ["--set", "aero.lift_a0=0.3", "--set", "section.plunge_damping=1",
                                    "--cg-offset", "0.05"]


BAD_SPECS = [
    ('tool = "aeroelastic"\n[vary]\ncg_offset = [0.0]\nwobble = [1]\n', ["vary.wobble", "not an option"]),
    ('tool = "aeroelastic"\n[fixed]\nspeed = 3\n[vary]\ncg_offset = [0.0]\n', ["fixed.speed", "not an option"]),
    ('tool = "wind"\n[vary]\ncg_offset = [0.0]\n', ["tool", '"wind"']),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = { start = 0, stop = 1, step = 0 }\n', ["vary.cg_offset.step", "0"]),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = { start = 0, stop = -1, step = 0.1 }\n', ["vary.cg_offset", "stop"]),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = { start = 0, stop = 1 }\n', ["vary.cg_offset", "step"]),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = []\n', ["vary.cg_offset", "[]"]),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = 0.05\n', ["vary.cg_offset", "0.05"]),
    ('tool = "aeroelastic"\n[fixed]\nout = "x"\n[vary]\ncg_offset = [0.0]\n', ["fixed.out", "sweep"]),
    ('tool = "aeroelastic"\n[fixed]\nplots = 3\n[vary]\ncg_offset = [0.0]\n', ["fixed.plots", "3"]),
    ('tool = "aeroelastic"\n[fixed]\nno_plots = true\n[vary]\ncg_offset = [0.0]\n', ["fixed.no_plots", "plots = false"]),
    ('tool = "aeroelastic"\n[fixed]\nduration = true\n[vary]\ncg_offset = [0.0]\n', ["fixed.duration", "true"]),
    ('tool = "aeroelastic"\n[fixed]\ncg-offset = 0.0\n[vary]\ncg_offset = [0.0]\n', ["cg_offset"]),
    ('tool = "aeroelastic"\n[vary]\ncg_offset = [0.0, 0.0]\n', ["vary.cg_offset", "twice"]),
    ('tool = "aeroelastic"\n', ["vary", "missing"]),
    ('tool = "aeroelastic"\n[vary\n', ["TOML"]),
]


@pytest.mark.parametrize("text,words", BAD_SPECS)
def test_spec_errors_are_one_line_exit_2(tmp_path, capsys, text, words):
    """In-process (the command line's own process: test_bad_command_line_is_one_line_exit_2)."""
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(SystemExit) as e:
        driver.main([str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert e.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("dynstall-sweep: error: ")
    for w in words:
        assert w in lines[0], lines[0]
    assert not (tmp_path / "o").exists()  # nothing ran


def test_bad_command_line_is_one_line_exit_2(tmp_path):
    (tmp_path / "s.toml").write_text('tool = "aeroelastic"\n[vary]\ncg_offset = [0.0]\n')
    (tmp_path / "bad.toml").write_text(BAD_SPECS[0][0])
    for args, word in ((["--workers", "0"], "--workers"), ([], "vary.wobble"), (["--flutter", str(tmp_path / "nope.parquet")], "--flutter"),
                       (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers")):
        spec = tmp_path / ("bad.toml" if not args else "s.toml")
        p = subprocess.run([str(BIN / "dynstall-sweep"), str(spec), "--out", str(tmp_path / "o"),
                            *args], capture_output=True, text=True, env=ENV, timeout=60)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and word in p.stderr, p.stderr


def test_a_second_sweep_into_the_same_folder_is_refused(local_sweep):
    d, _ = local_sweep
    p = subprocess.run([str(BIN / "dynstall-sweep"), str(d / "spec.toml"), "--out", str(d / "out")],
                       capture_output=True, text=True, env=ENV, timeout=60)
    assert p.returncode == 2 and "--resume" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_resume_with_another_spec_is_refused(local_sweep, tmp_path):
    d, _ = local_sweep
    (tmp_path / "other.toml").write_text(SPEC.replace("duration = 1.2", "duration = 1.5"))
    p = subprocess.run([str(BIN / "dynstall-sweep"), str(tmp_path / "other.toml"), "--out", str(d / "out"),
                        "--resume"], capture_output=True, text=True, env=ENV, timeout=60)
    assert p.returncode == 2 and "another spec" in p.stderr and len(p.stderr.strip().splitlines()) == 1


# --------------------------------------------------------------------------- plots and other tools


def test_response_type_rule():
    from dynstall.sweep.plots import CHAOTIC_PER_S, response_type

    assert response_type({"status": "diverged"}) == "diverged"
    assert response_type({"status": "ok", "periodic": True, "lyapunov_per_s": 2.0}) == "periodic"
    assert response_type({"status": "ok", "periodic": False, "lyapunov_per_s": 2 * CHAOTIC_PER_S}) == "chaotic"
    assert response_type({"status": "ok", "periodic": False, "lyapunov_per_s": 0.0}) == "quasi-periodic"


def test_plots_are_written(local_sweep, tmp_path):
    d, _ = local_sweep
    rows, _ = driver.read_results(d / "out" / "results.parquet")
    from dynstall.sweep import plots

    two = plots.plot_all(tmp_path, rows, sp.parse_spec(SPEC))
    assert [p.name for p in two] == ["map.png"]
    one = sp.parse_spec(SPEC.replace("plunge-damping = [0.0, -400.0]\n", ""))
    assert [p.name for p in plots.plot_all(tmp_path, rows, one)] == ["bifurcation.png", "lyapunov.png"]
    for name in ("map.png", "bifurcation.png", "lyapunov.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_map_over_cg_and_mean_speed_gets_the_flutter_tools_boundary(tmp_path, monkeypatch):
    """An aeroelastic sweep over cg_offset and mean_speed (either order): map.png with, over it,
    the flutter speed that dynstall.flutter.analyse gives for the sweep's own model and damping at
    each of its offsets (quasi_steady here: another model would give another speed)."""
    from dynstall import flutter
    from dynstall.sweep import plots

    seen = []
    original = plots.response_map
    monkeypatch.setattr(plots, "response_map", lambda rows, x, y, path, fr=None, title="":
                        (seen.append((x, y, fr)), original(rows, x, y, path, fr, title)))
    for vary in ('cg_offset = [0.0, 0.05]\nmean_speed = [60, 113]\n', 'mean_speed = [60, 113]\ncg_offset = [0.0, 0.05]\n'):
        s = sp.parse_spec('tool = "aeroelastic"\n[fixed]\nmodel = "quasi_steady"\nplunge-damping = 5.0\n'
                          f'coupling = "monolithic"\n[vary]\n{vary}')
        rows = [{"case": k, **case, "status": "ok", "periodic": k % 2 == 0, "lyapunov_per_s": 1.0}
                for k, case in enumerate(s.cases())]
        assert [p.name for p in plots.plot_all(tmp_path, rows, s)] == ["map.png"]
        assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    direct = {cg: flutter.analyse("quasi_steady", cg, section_params={"plunge_damping": 5.0})["flutter_speed_mps"]
              for cg in (0.0, 0.05)}
    modified = flutter.analyse("modified", 0.05, section_params={"plunge_damping": 5.0})["flutter_speed_mps"]
    assert direct[0.0] is None and direct[0.05] is not None and abs(direct[0.05] - modified) > 5.0
    for x, y, fr in seen:
        assert {plots._norm(x), plots._norm(y)} == {"cg_offset", "mean_speed"}
        assert {r["cg_offset"]: r["flutter_speed_mps"] for r in fr} == direct
    assert len(seen) == 2


def test_flutter_case_equals_the_flutter_tool():
    from dynstall import flutter

    s = sp.parse_spec('tool = "flutter"\n[fixed]\nplot = false\nspeeds = "60:160:10"\n[vary]\ncg_offset = [0.05]\n')
    fmus = {n: (FMU_DIR / n).read_bytes() for n in s.tool.fmus}
    row = runner.run_case("flutter", s.argv(s.cases()[0]), fmus)
    direct = flutter.analyse("modified", 0.05, [60.0 + 10 * k for k in range(11)], {}, {}, FMU_DIR)
    assert row["status"] == "ok"
    assert row["fields"]["flutter_speed_mps"] == direct["flutter_speed_mps"]
    assert row["fields"]["flutter_frequency_hz"] == direct["flutter_frequency_hz"]


def test_rotor_case_reads_its_summary():
    """The rotor tool through the same mechanism: its summary.json's fields are the row's."""
    s = sp.parse_spec('tool = "rotor"\n[fixed]\nplot = false\nstations = 3\nsteps-per-rev = 36\n'
                      '[vary]\nrevolutions = [2]\n')
    fmus = {n: (FMU_DIR / n).read_bytes() for n in s.tool.fmus}
    row = runner.run_case("rotor", s.argv(s.cases()[0]), fmus)
    assert row["status"] == "ok", row["error"]
    summary = json.loads(row["summary_json"])
    for k in ("beta0_deg", "beta1c_deg", "beta1s_deg", "CT", "stalled_fraction"):
        assert row["fields"][k] == summary[k]
    assert summary["revolutions"] == 2


def test_poincare_samples_of_a_closed_form():
    """y = cos(πt/T) + 0.2 sin(2πt/T) (period 2T): at t = nT, (-1)^n exactly, the Hermite
    interpolation between samples off the grid notwithstanding (error O(dt^4))."""
    import numpy as np

    from dynstall.cosim.analysis import poincare_samples

    T, dt = 0.2753, 0.00314
    t = np.arange(0, 20 * T, dt)
    w = math.pi / T
    y = np.cos(w * t) + 0.2 * np.sin(2 * w * t)
    dy = -w * np.sin(w * t) + 0.4 * w * np.cos(2 * w * t)
    s = poincare_samples(t, y, dy, T, t_start=5 * T)
    n = np.arange(5, 5 + len(s))
    assert len(s) == math.floor(t[-1] / T) - 5 + 1
    assert np.max(np.abs(s - (-1.0) ** n)) < 1e-8


def test_wrapper_help_and_spec_check_build_nothing(tmp_path):
    """scripts/sweep answers --help and refuses a bad spec (exit 2, one line) before building."""
    p = subprocess.run(["bash", str(REPO / "scripts" / "sweep"), "--help"], capture_output=True, text=True,
                       env=ENV, timeout=120)
    assert p.returncode == 0 and p.stdout.startswith("usage: scripts/sweep"), p.stdout[:200] + p.stderr
    (tmp_path / "bad.toml").write_text('tool = "aeroelastic"\n[vary]\nwobble = [1]\n')
    p = subprocess.run(["bash", str(REPO / "scripts" / "sweep"), str(tmp_path / "bad.toml"), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, env=ENV, timeout=120)
    assert p.returncode == 2 and p.stderr.startswith("scripts/sweep: error: ") and "vary.wobble" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Compiling" not in p.stderr


# --------------------------------------------------------------------------- the worker's FMUs, the benchmark


def test_stored_fmus_unzip_to_the_same_files():
    """runner.stored_zip re-packs an FMU with every member stored: the archive holds the same
    members (names, bytes, times, attributes) as the FMU built, none of them deflated; what is
    not a ZIP archive is left as it is."""
    import io
    import zipfile

    for name in ("DynamicStall.fmu", "AirfoilSection.fmu"):
        data = (FMU_DIR / name).read_bytes()
        with zipfile.ZipFile(FMU_DIR / name) as a, zipfile.ZipFile(io.BytesIO(runner.stored_zip(data))) as b:
            assert a.namelist() == b.namelist()
            assert any(i.compress_type == zipfile.ZIP_DEFLATED for i in a.infolist())  # else this proves nothing
            for x, y in zip(a.infolist(), b.infolist()):
                assert y.compress_type == zipfile.ZIP_STORED
                assert (x.date_time, x.external_attr) == (y.date_time, y.external_attr)
                assert a.read(x) == b.read(y), x.filename
    assert runner.stored_zip(b"not a zip") == b"not a zip"


def test_a_case_on_the_workers_fmus_equals_the_tool_on_the_built_ones(tmp_path):
    """The tool run directly on target/fmu (the deflated FMUs as built) and the runner's case (on
    its stored copies) give the same summary, bit for bit but for the wall time."""
    from dynstall.cosim import cli

    s = sp.parse_spec(SPEC)
    case = s.cases()[0]  # bounded: cg offset 0, no plunge damping
    assert cli.main(s.argv(case) + ["--out", str(tmp_path), "--fmu-dir", str(FMU_DIR)]) in (0, None)
    direct = json.loads((tmp_path / "summary.json").read_text())
    row = runner.run_case("aeroelastic", s.argv(case), {n: (FMU_DIR / n).read_bytes() for n in s.tool.fmus})
    assert row["status"] == "ok", row["error"]
    assert row["summary_json"] == _without_runtime(json.dumps(direct, sort_keys=True), row["summary_json"])


#: this process's values of the LocalCluster's settings before bench_cluster started one
_CONFIG_BEFORE: dict = {}


@pytest.fixture(scope="module")
def bench_cluster():
    import dask
    from dask.distributed import Client

    _CONFIG_BEFORE.update({k: dask.config.get(k) for k in driver.LOCAL_CLUSTER_CONFIG})
    cluster = driver.local_cluster(2)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def test_the_local_cluster_workers_get_its_config(bench_cluster):
    """driver.LOCAL_CLUSTER_CONFIG reaches the worker processes of driver.local_cluster (which
    the sweep and the benchmark use), and leaves this process's config as it was."""
    import dask

    keys = list(driver.LOCAL_CLUSTER_CONFIG)
    got = bench_cluster.run(lambda: [dask.config.get(k) for k in keys])
    assert len(got) == 2
    for values in got.values():
        assert values == list(driver.LOCAL_CLUSTER_CONFIG.values())
    assert {k: dask.config.get(k) for k in keys} == _CONFIG_BEFORE
    assert _CONFIG_BEFORE != driver.LOCAL_CLUSTER_CONFIG  # Dask's defaults (else this proves nothing)


def test_bench_accounts_a_dask_run(bench_cluster):
    """The accounting of a real run of 4 tiny cases on 2 workers, against what must hold whatever
    the load: busy = the rows' seconds; a case's thread CPU <= its wall time <= the span; the
    cases ran on the cluster's worker processes (their pids), 4 in all; a worker process's CPU
    >= the CPU of the cases it ran; the tail lies within the span; work + overhead = all the
    CPU metered outside the idle ones."""
    import os

    from dynstall.sweep import bench

    s = sp.parse_spec(bench._spec(0.0314, 4, 0.0))
    fmus = {n: (FMU_DIR / n).read_bytes() for n in s.tool.fmus}
    pids = list(bench_cluster.run(os.getpid).values())
    shipped = bench_cluster.scatter(fmus, broadcast=True, hash=False)
    meter = bench.CpuMeter({}, {"worker": pids, "idle other": [os.getpid()]})
    a, rows = bench._dask_run(bench_cluster, s, shipped, meter, 2)
    assert a["cases"] == 4 and sum(a["cases_per_worker"]) == 4
    assert sorted(r["case"] for r in rows) == [0, 1, 2, 3]
    stamps = a["stamps"]  # times from the first submit
    assert {st["pid"] for st in stamps} <= set(pids)
    assert a["busy_s"] == sum(r["seconds"] for r in rows)
    assert 0 < a["core_share"] <= 1.0 + 0.01 * 4 / a["busy_s"]  # a thread gets at most one core
    for st, r in zip(stamps, rows):
        assert 0 < st["cpu_s"] <= st["end"] - st["start"] + 0.01
        assert r["seconds"] <= st["end"] - st["start"] <= a["wall_s"]
    for pid in pids:
        ran = sum(st["cpu_s"] for st in stamps if st["pid"] == pid)
        assert a["cpu_s"][f"worker {pid}"] >= ran - 0.01
    assert 0 <= a["tail_s"] <= a["wall_s"]
    assert a["work_cpu_s"] == pytest.approx(sum(st["cpu_s"] for st in stamps))
    metered = sum(v for k, v in a["cpu_s"].items() if not k.startswith("idle "))
    assert a["work_cpu_s"] + a["overhead_cpu_s"] == pytest.approx(metered)
    assert a["idle_others_cpu_s"] == pytest.approx(a["cpu_s"][f"idle other {os.getpid()}"])


def test_bench_cpu_bound_speedup_closed_form():
    """t1 = max(W1, (W1 + O1)/2), t2 = max(ceil(n/2) W2/n, (W2 + O2)/2) on 2 cores: 24 cases of
    10 s of work in all, no overhead, on one worker; on two: no overhead, 2 exactly; 2 s of
    overhead, t2 = 6, 10/6; 6 s, t2 = 8; 5 cases (no overhead): the busiest worker runs 3 of
    them, t2 = 6; a one-worker overhead above its work: t1 = (W1 + O1)/2."""
    from dynstall.sweep.bench import cpu_bound_speedup

    def run(n, workers, work, overhead):
        return {"cases": n, "workers": workers, "work_cpu_s": work, "overhead_cpu_s": overhead}

    one = run(24, 1, 10.0, 0.0)
    assert cpu_bound_speedup(one, run(24, 2, 10.0, 0.0)) == 2.0
    assert cpu_bound_speedup(one, run(24, 2, 10.0, 2.0)) == pytest.approx(10 / 6)
    assert cpu_bound_speedup(one, run(24, 2, 10.0, 6.0)) == pytest.approx(10 / 8)
    assert cpu_bound_speedup(run(5, 1, 10.0, 0.0), run(5, 2, 10.0, 0.0)) == pytest.approx(10 / 6)
    assert cpu_bound_speedup(run(24, 1, 10.0, 14.0), run(24, 2, 10.0, 0.0)) == pytest.approx(12 / 5)


def test_bench_bad_arguments_are_one_line_exit_2(capsys):
    from dynstall.sweep import bench

    for argv, words in ((["--cases", "1"], "--cases"), (["--idle", "-1"], "--idle"), (["--repeats", "0"], "--repeats")):
        with pytest.raises(SystemExit) as e:
            bench.main(argv)
        assert e.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err, err


def test_parquet_rewrites_take_at_most_their_share():
    """During a sweep results.parquet is rewritten every PARQUET_EVERY_S (5 s) while that is cheap,
    and less often when a rewrite is slow (many rows): the time spent writing, write/(write +
    wait), never exceeds PARQUET_SHARE (5 %), and never waits less than 5 s."""
    for w in (0.0, 0.01, 0.25, 0.9, 3.0, 60.0):
        wait = driver.parquet_interval(w)
        assert wait >= driver.PARQUET_EVERY_S == 5.0
        assert w / (w + wait) <= driver.PARQUET_SHARE == 0.05
    assert driver.parquet_interval(0.1) == 5.0 and driver.parquet_interval(0.9) == pytest.approx(18.0)


def test_bench_overhead_limit_closed_form():
    """W2/t2: 24 cases, 10 s of work, 2 s of overhead on 2 cores: t2 = 6, 10/6 = 2/(1 + 0.2);
    no overhead, 5 cases: the tail, t2 = 3 cases of 2 s, 10/6; and the bound is that limit
    times W1/W2 (12 s of work on one worker, 10 on two)."""
    from dynstall.sweep.bench import cpu_bound_speedup, overhead_limit

    two = {"cases": 24, "workers": 2, "work_cpu_s": 10.0, "overhead_cpu_s": 2.0}
    assert overhead_limit(two) == pytest.approx(2 / 1.2)
    assert overhead_limit({"cases": 5, "workers": 2, "work_cpu_s": 10.0, "overhead_cpu_s": 0.0}) == pytest.approx(10 / 6)
    one = {"cases": 24, "workers": 1, "work_cpu_s": 12.0, "overhead_cpu_s": 1.0}
    assert cpu_bound_speedup(one, two) == pytest.approx(overhead_limit(two) * 12.0 / 10.0)
