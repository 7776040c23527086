"""`scripts/sweep`: a parameter study of one of the tools (aeroelastic, flutter, rotor) on Dask
distributed — a LocalCluster of --workers processes by default, or the scheduler at --scheduler
(e.g. tcp://10.0.0.5:8786, started with `dask scheduler`, workers with `dask worker ADDRESS`).

One task per case. The FMUs are read here once and scattered to every worker as bytes (the
workers need not share this machine's disk); each worker writes them once into a local
temporary folder and runs the tool's main() into a per-case folder. The rows are gathered as
they finish and appended to DIR/rows.jsonl at once (a crash loses nothing), and DIR/results.parquet
is rewritten from them every few seconds and at the end: one row per case with the varied
options, status (ok, diverged, error), error, seconds, the tool's summary flattened and, for the
aeroelastic tool, the Poincaré samples of h at t = nT. Its metadata hold the spec, the FMUs'
GUIDs and hashes, and the package versions. --resume runs only the cases not yet in DIR. At
the end the plots: DIR/bifurcation.png, DIR/lyapunov.png, and DIR/map.png for two varied
options (docs/sweeps.md).

Exit status: 0 every case ran (diverged cases included); 1 some case ended in an error (the
rows say why) or the cluster failed; 2 a bad argument or spec (one line naming it).
"""

from __future__ import annotations

import datetime
import hashlib
import importlib.metadata
import json
import os
import pathlib
import platform
import sys
import time

from ..cli import ArgumentParser, Progress, fail, prog_name
from ..paths import FMU_DIR
from .spec import SpecError, case_key, load_spec

PROG = prog_name("dynstall-sweep")
RESULTS = "results.parquet"
ROWS = "rows.jsonl"
META_KEY = b"dynstall.sweep"
#: the package versions recorded in the results' metadata
VERSIONS = ("dynstall", "dask", "distributed", "pyarrow", "numpy", "scipy", "fmpy", "matplotlib")


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep: tool, [fixed] and [vary] (docs/sweeps.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (results.parquet, rows.jsonl, plots)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://HOST:PORT); default: a LocalCluster on this machine")
    p.add_argument("--workers", type=int, default=None,
                   help="LocalCluster: worker processes, one thread each (default: the CPU count)")
    p.add_argument("--resume", action="store_true", help="run only the cases not yet in DIR")
    p.add_argument("--retry-errors", action="store_true",
                   help="with --resume: run the cases that ended in an error again too (their new rows replace the old)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the FMUs to ship are")
    p.add_argument("--plots", action=__import__("argparse").BooleanOptionalAction, default=True,
                   help="write the plots at the end")
    p.add_argument("--flutter", default=None, metavar="RESULTS.parquet",
                   help="a flutter sweep over cg_offset whose boundary is drawn over the response map")
    p.add_argument("--dashboard", default=":0", metavar="ADDRESS",
                   help="LocalCluster: the dashboard's address (:0 a free port; '' none)")
    return p


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in VERSIONS:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def fmu_info(fmu_dir: pathlib.Path, names) -> tuple[dict[str, bytes], dict]:
    from fmpy import read_model_description

    data, info = {}, {}
    for name in names:
        path = fmu_dir / name
        data[name] = path.read_bytes()
        info[name] = {"guid": read_model_description(str(path)).guid,
                      "sha256": hashlib.sha256(data[name]).hexdigest()}
    return data, info


# --------------------------------------------------------------------------- results


def row_record(spec, case: dict, r: dict) -> dict:
    """A worker's row as a results row: the case's values first, then the outcome."""
    rec = {"case": r["case"], "case_key": case_key(case), **case, "status": r["status"], "error": r["error"],
           "seconds": r["seconds"]}
    for k, v in r["fields"].items():
        rec.setdefault(k, v)
    rec["poincare_h_m"] = r["poincare_h_m"]
    rec["worker"] = r["worker"]
    rec["summary_json"] = r["summary_json"]
    return rec


def read_rows(out: pathlib.Path) -> list[dict]:
    """The rows so far: rows.jsonl (written as they came; a torn last line is dropped; of a
    case run twice, by --retry-errors, the last row)."""
    path = out / ROWS
    rows: dict[str, dict] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a crash
            rows.pop(r["case_key"], None)
            rows[r["case_key"]] = r
    return list(rows.values())


def write_parquet(out: pathlib.Path, rows: list[dict], metadata: dict):
    """DIR/results.parquet from the rows, in case order, atomically (write, then rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = sorted(rows, key=lambda r: r["case"])
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    columns = {}
    for n in names:
        values = [r.get(n) for r in rows]
        if n == "poincare_h_m":
            columns[n] = pa.array(values, type=pa.list_(pa.float64()))
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None for v in values) \
                and any(isinstance(v, float) for v in values):
            columns[n] = pa.array([None if v is None else float(v) for v in values], type=pa.float64())
        else:
            columns[n] = pa.array(values)
    table = pa.table(columns) if rows else pa.table({})
    table = table.replace_schema_metadata({META_KEY: json.dumps(metadata).encode()})
    tmp = out / (RESULTS + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, out / RESULTS)


def read_results(path) -> tuple[list[dict], dict]:
    """(rows, metadata) of a results.parquet."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    return table.to_pylist(), meta


#: results.parquet is rewritten from the rows at most this often during a sweep (s) ...
PARQUET_EVERY_S = 5.0
#: ... and so that rewriting it takes at most this share of the client's time (a sweep of
#: thousands of rows: 4500 rows of the extended Table 3's size take 0.9 s to write)
PARQUET_SHARE = 0.05


def parquet_interval(write_s: float) -> float:
    """The time until the next rewrite of results.parquet after one that took `write_s`."""
    return max(PARQUET_EVERY_S, write_s / PARQUET_SHARE)


# --------------------------------------------------------------------------- the cluster


#: Dask settings of the LocalCluster (its scheduler, nannies and workers get them): the periodic
#: work of an idle server, which took 0.10 of a core with 2 workers (the statistical profiler
#: sampling the worker's threads every 10 ms for the dashboard's Profile page, the event-loop
#: health tick every 20 ms, the memory monitor every 100 ms, the system monitor every 500 ms),
#: down to 0.02 (docs/performance.md, "Dask sweeps"). A case is seconds to minutes of one
#: thread's work holding little memory: checks once a second are soon enough.
LOCAL_CLUSTER_CONFIG: dict = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def local_cluster(n: int, dashboard: str | None = None):
    """The LocalCluster of a sweep: `n` worker processes of one thread each (a case redirects its
    process's output and runs the FMUs in-process: one case per process at a time)."""
    import dask
    from dask.distributed import LocalCluster

    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=dashboard or None,
                            silence_logs=40)


def start_client(args):
    from dask.distributed import Client

    if args.scheduler:
        return Client(args.scheduler, timeout="30s"), None
    cluster = local_cluster(args.workers or os.cpu_count() or 1, args.dashboard)
    return Client(cluster), cluster


def run(spec, args, out: pathlib.Path) -> int:
    from .runner import run_case

    fmu_dir = pathlib.Path(args.fmu_dir)
    missing = [n for n in spec.tool.fmus if not (fmu_dir / n).is_file()]
    if missing:
        build_parser().bad("--fmu-dir", f"{fmu_dir}: no {missing[0]} there (build it with scripts/build-fmu)")
    fmus, info = fmu_info(fmu_dir, [*spec.tool.fmus, *(n for n in spec.tool.optional_fmus if (fmu_dir / n).is_file())])
    metadata = {"spec": spec.as_json(), "spec_text": spec.text, "fmus": info, "versions": versions(),
                "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    cases = spec.cases()
    out.mkdir(parents=True, exist_ok=True)
    rows = read_rows(out)
    if rows and not args.resume:
        build_parser().bad("--out", f"{out}: holds the results of an earlier sweep; give --resume to complete "
                                    "them or another folder")
    if args.resume and (out / RESULTS).is_file():
        _, old = read_results(out / RESULTS)
        if old.get("spec") and old["spec"] != spec.as_json():
            build_parser().bad("--resume", f"{out}/{RESULTS} was written by another spec "
                                           f"({json.dumps(old['spec'])[:200]})")
        before = old.get("fmus") or {}
        if before and {k: v["guid"] for k, v in before.items()} != {k: v["guid"] for k, v in info.items()}:
            build_parser().bad("--resume", f"{out}/{RESULTS} was computed with other FMUs "
                                           '(' + ', '.join(f"{k} {v['guid']}" for k, v in before.items()) + ')')
        if before and before != info:  # same model descriptions, another build of the binaries
            print(f"{PROG}: warning: the FMUs have the GUIDs of {out}/{RESULTS} but other bytes (rebuilt); "
                  "both recorded in the metadata (fmus, fmus_before)", file=sys.stderr)
            metadata["fmus_before"] = before
    done = {r["case_key"] for r in rows if not (args.retry_errors and r["status"] == "error")}
    todo = [(i, c) for i, c in enumerate(cases) if case_key(c) not in done]
    if args.resume:
        print(f"{PROG}: --resume: {len(cases) - len(todo)} of {len(cases)} cases already in {out}, skipped; "
              f"{len(todo)} to run" + (" (the errors again)" if args.retry_errors else ""))
    retried = {case_key(c) for _, c in todo}
    rows = [r for r in rows if r["case_key"] not in retried]
    if todo:
        client, cluster = start_client(args)
        try:
            link = client.dashboard_link if (args.scheduler or args.dashboard) else None
            print(f"{PROG}: {len(todo)} cases of {spec.tool.name} on {len(client.scheduler_info()['workers'])} "
                  f"worker(s) at {client.scheduler.address}" + (f"; dashboard {link}" if link else ""), flush=True)
            shipped = client.scatter(fmus, broadcast=True, hash=False)  # once, to every worker
            futures = {}
            for i, c in todo:
                f = client.submit(run_case, spec.tool.name, spec.argv(c), shipped, i, pure=False,
                                  key=f"case-{i}-{case_key(c)}")
                futures[f] = (i, c)
            from dask.distributed import as_completed

            last_write, write_every = time.monotonic(), PARQUET_EVERY_S
            with open(out / ROWS, "a") as sink, \
                    Progress(len(todo), f"{PROG}: {spec.tool.name}", "cases", every_s=10.0) as progress:
                for f in as_completed(futures):
                    i, c = futures.pop(f)
                    try:
                        r = f.result()
                    except Exception as e:  # the worker died: still a row
                        r = {"case": i, "status": "error", "error": f"the task failed: {type(e).__name__}: {e}",
                             "seconds": None, "fields": {}, "poincare_h_m": None, "summary_json": None,
                             "worker": None}
                    rec = row_record(spec, c, r)
                    sink.write(json.dumps(rec) + "\n")
                    sink.flush()
                    os.fsync(sink.fileno())
                    rows.append(rec)
                    progress.note(f"{sum(x['status'] != 'ok' for x in rows)} not ok")
                    progress.update()
                    if time.monotonic() - last_write > write_every:
                        t0 = time.monotonic()
                        write_parquet(out, rows, metadata)
                        last_write = time.monotonic()
                        write_every = parquet_interval(last_write - t0)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    write_parquet(out, rows, metadata)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("ok", "diverged", "error")}
    print(f"{PROG}: {len(rows)} cases in {out / RESULTS}: {counts['ok']} ok, {counts['diverged']} diverged, "
          f"{counts['error']} error")
    if args.plots and rows:
        from . import plots

        for path in plots.plot_all(out, rows, spec, flutter=args.flutter, fmu_dir=args.fmu_dir):
            print(path)
    if counts["error"]:
        first = next(r for r in sorted(rows, key=lambda r: r["case"]) if r["status"] == "error")
        return fail(PROG, f"{counts['error']} case(s) ended in an error, the first (case {first['case']}, "
                          f"{first['case_key']}): {first['error']}")
    return 0


def main(argv=None) -> int:
    p = build_parser()
    args = p.parse_args(argv)
    if args.workers is not None:
        p.check_at_least("--workers", args.workers, 1)
        if args.scheduler:
            p.bad("--workers", f"{args.workers}: only for the LocalCluster, not with --scheduler {args.scheduler}")
    if args.retry_errors and not args.resume:
        p.bad("--retry-errors", "only with --resume")
    if args.flutter is not None and not pathlib.Path(args.flutter).is_file():
        p.bad("--flutter", f"{args.flutter}: no such file")
    if not pathlib.Path(args.spec).is_file():
        p.bad("SPEC.toml", f"{args.spec}: no such file")
    try:
        spec = load_spec(args.spec)
    except SpecError as e:
        p.error(f"{args.spec}: {e}")
    p.check_output("--out", args.out, folder=True)
    p.arguments_checked()
    try:
        return run(spec, args, pathlib.Path(args.out))
    except (OSError, TimeoutError) as e:
        return fail(PROG, f"the sweep failed: {type(e).__name__}: {e}")


if __name__ == "__main__":
    sys.exit(main())
