"""One case, as a worker runs it: the FMUs (shipped as bytes) written once per worker process
into a local temporary folder, the tool's main(argv) run into a fresh per-case folder with its
output captured, its summary read and flattened into one row. Nothing here raises: whatever
happens, the case is a row (status "ok", "diverged" or "error", with the message and the
seconds it took).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import pathlib
import shutil
import tempfile
import time
import zipfile

from .spec import TOOLS

#: folders of the FMUs already written in this process, by content hash
_FMU_DIRS: dict[str, pathlib.Path] = {}


def stored_zip(data: bytes) -> bytes:
    """The same archive with every member stored (not deflated): the same files, names, times and
    attributes, so the FMU unzipped from it is the same, byte for byte — but unzipping it, which
    every case does for each FMU and trajectory (dynstall.cosim.master), is a copy instead of an
    inflate (docs/performance.md, "Dask sweeps"). Bytes that are not a ZIP archive come back as
    they are."""
    try:
        src = zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        return data
    out = io.BytesIO()
    with src, zipfile.ZipFile(out, "w", compression=zipfile.ZIP_STORED) as dst:
        for info in src.infolist():
            copy = zipfile.ZipInfo(info.filename, date_time=info.date_time)
            copy.external_attr, copy.create_system, copy.comment = info.external_attr, info.create_system, info.comment
            copy.compress_type = zipfile.ZIP_STORED
            dst.writestr(copy, src.read(info))
    return out.getvalue()


def fmu_dir_for(fmus: dict[str, bytes]) -> pathlib.Path:
    """A worker-local folder holding these FMUs (written once per process and content, as
    `stored_zip` archives)."""
    digest = hashlib.sha256(b"".join(hashlib.sha256(fmus[n]).digest() + n.encode() for n in sorted(fmus))).hexdigest()
    d = _FMU_DIRS.get(digest)
    if d is None or not all((d / n).is_file() for n in fmus):
        d = pathlib.Path(tempfile.mkdtemp(prefix=f"dynstall-sweep-fmus-{digest[:12]}-"))
        for name, data in fmus.items():
            (d / name).parent.mkdir(parents=True, exist_ok=True)
            (d / name).write_bytes(stored_zip(data))
        _FMU_DIRS[digest] = d
    return d


def run_case(tool: str, argv: list[str], fmus: dict[str, bytes], index: int = 0, keep_dir=None) -> dict:
    """Runs one case of `tool` with `argv` (the tool's options, without --out/--fmu-dir).

    Returns {"case", "status", "error", "seconds", "fields": {...}, "poincare_h_m": [...] or None,
    "summary_json": str or None, "worker": host:pid}."""
    started = time.perf_counter()
    row = {"case": index, "status": "error", "error": None, "seconds": None, "fields": {},
           "poincare_h_m": None, "summary_json": None, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    out_dir = pathlib.Path(tempfile.mkdtemp(prefix=f"dynstall-sweep-case{index}-"))
    stdout, stderr = io.StringIO(), io.StringIO()
    try:
        t = TOOLS[tool]
        # the tool names itself (dynstall-aeroelastic, ...) in its messages, not as the sweep's
        # wrapper that started this worker (DYNSTALL_PROG=scripts/sweep is inherited)
        os.environ.pop("DYNSTALL_PROG", None)
        module = t.load()
        fmu_dir = fmu_dir_for(fmus)
        code = None
        env_check = os.environ.pop("DYNSTALL_CHECK_ONLY", None)  # a worker never stops at the checks
        try:
            with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
                code = module.main(list(argv) + ["--out", str(out_dir), "--fmu-dir", str(fmu_dir)])
        except SystemExit as e:  # argparse (exit 2) and tools that exit instead of returning
            code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
        finally:
            if env_check is not None:
                os.environ["DYNSTALL_CHECK_ONLY"] = env_check
        code = 0 if code is None else code
        summary_path = out_dir / t.summary
        summary = json.loads(summary_path.read_text()) if summary_path.is_file() else None
        if summary is not None:
            row["summary_json"] = json.dumps(summary, sort_keys=True)
            row["fields"] = FLATTEN[tool](summary)
            if tool == "aeroelastic":
                row["poincare_h_m"] = poincare_of_case(out_dir, summary)
        diverged = summary is not None and summary.get("diverged_at_s") is not None
        if diverged:
            row["status"] = "diverged"
            row["error"] = summary.get("diverged_reason")
        elif code == 0 and summary is not None:
            row["status"] = "ok"
        else:
            lines = [ln for ln in stderr.getvalue().splitlines() if ln.strip() and "ETA" not in ln]
            why = lines[-1] if lines else f"exit status {code}, no {t.summary} written"
            row["error"] = f"exit status {code}: {why}"
    except BaseException as e:  # noqa: BLE001  (a case never ends the sweep)
        row["status"] = "error"
        row["error"] = f"{type(e).__name__}: {' '.join(str(e).split())}"
    finally:
        if keep_dir is not None:
            shutil.copytree(out_dir, pathlib.Path(keep_dir) / f"case_{index:05d}", dirs_exist_ok=True)
        shutil.rmtree(out_dir, ignore_errors=True)
    row["seconds"] = time.perf_counter() - started
    return row


# --------------------------------------------------------------------------- flattening


def _num(x):
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, (int, float)):
        return float(x) if math.isfinite(x) else None
    return None


def flatten_aeroelastic(s: dict) -> dict:
    """The aeroelastic summary as columns: the harmonic at the forcing frequency (heave_m,
    torsion_rad; from the harmonic fit when periodic, else the Hann spectrum's largest bin
    within one frequency resolution of it),
    the response type and the Lyapunov estimates."""
    from ..cosim.aeroelastic import FORCING_HZ

    window = s.get("analysis_window_s") or [0.0, None]
    # the fit's exact frequency, or the spectrum's bin next to it (resolution 1/window)
    resolution = 1.0 / (window[1] - window[0]) if window[1] is not None and window[1] > window[0] else 0.0
    near = [h for h in s.get("harmonics") or [] if abs(h["freq_hz"] - FORCING_HZ) <= max(0.05, resolution)]
    first = min(near, key=lambda h: abs(h["freq_hz"] - FORCING_HZ)) if near else {}
    return {
        "heave_m": _num(first.get("heave_m")),
        "torsion_rad": _num(first.get("torsion_rad")),
        "periodic": s.get("periodic"),
        "period_multiple": s.get("period_multiple"),
        "trajectories_converge": s.get("trajectories_converge"),
        "lyapunov_per_s": _num(s.get("lyapunov_per_s")),
        "lyapunov_benettin_per_s": _num(s.get("lyapunov_benettin_per_s")),
        "mean_heave_m": _num(s.get("mean_heave_m")),
        "mean_torsion_rad": _num(s.get("mean_torsion_rad")),
        "diverged_at_s": _num(s.get("diverged_at_s")),
        "iterations_mean": _num(s.get("iterations_mean")),
    }


def flatten_flutter(s: dict) -> dict:
    return {
        "flutter_speed_mps": _num(s.get("flutter_speed_mps")),
        "flutter_frequency_hz": _num(s.get("flutter_frequency_hz")),
        "unstable_at_first_speed": s.get("unstable_at_first_speed"),
    }


def flatten_scalars(s: dict) -> dict:
    """Any tool's summary: its top-level numbers, booleans and strings (e.g. the rotor's
    model, revolutions, beta0_deg, beta1c_deg, beta1s_deg, CT, stalled_fraction)."""
    out = {}
    for k, v in s.items():
        if isinstance(v, (bool, str)) or v is None:
            out[k] = v
        elif isinstance(v, (int, float)):
            out[k] = _num(v)
    return out


FLATTEN = {"aeroelastic": flatten_aeroelastic, "flutter": flatten_flutter, "rotor": flatten_scalars}


def poincare_of_case(out_dir: pathlib.Path, summary: dict) -> list[float] | None:
    """h at t = nT after the analysis window's start, from the case's timeseries.csv."""
    import numpy as np

    from ..cosim import analysis as an
    from ..cosim.aeroelastic import PERIOD_S

    path = out_dir / "timeseries.csv"
    if not path.is_file():
        return None
    with open(path) as f:
        names = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    if len(data) < 4:
        return []
    col = {n: data[:, i] for i, n in enumerate(names)}
    window = summary.get("analysis_window_s") or [0.0]
    return [float(v) for v in an.poincare_samples(col["t"], col["h"], col["hd"], PERIOD_S, window[0])]
