"""`dynstall-bench-sweep`: what Dask costs and gains in scripts/sweep (docs/performance.md, "Dask sweeps").

Four runs of the same --cases aeroelastic cases (implicit co-simulation of the FMUs, --duration s
each, two trajectories), alternating within each repeat so that a drift of the machine's load
hits all of them alike:

- dask1, dask2: a LocalCluster of 1 and of 2 workers (one thread each, the cluster of
  scripts/sweep: `driver.local_cluster`), the workers warmed up first (imports, FMUs written);
  wall time from the first submit to the last result, gathered as they finish (as_completed,
  as scripts/sweep does);
- pool1, pool2: the bare-CPU reference, the same case function in 1 and in 2 processes of
  `multiprocessing` (spawn, warmed up the same way), no Dask: what the machine gives.

Speed-up = t(1) / t(2), for Dask and for the pool; "Dask gets X of the Y the machine gives".

Wall-clock speed-ups on a shared machine are noise (the kernel's autogroup scheduling gives each
session a share of the cores), so every run also accounts for the CPU (psutil: user + system
seconds of each process over the run, this process split by thread):

- work: the CPU of the cases themselves (the thread that ran each case, time.thread_time);
- overhead: everything else — this process (the client's main thread; its IO loop thread, which
  runs the LocalCluster's scheduler, the two Nanny objects and the client's comms; its other
  threads), each worker process beyond its cases (its event loop, heartbeats, monitors),
  multiprocessing's resource tracker; per case and as a fraction of the work;
- busy: the sum of the rows' `seconds` against the wall span (workers x span); core share:
  the work's CPU over that busy time, the share of a core a running case got (1 on free cores);
- tail: from the first worker going idle (its last case ended) to the last result;
- the speed-up these CPU seconds imply on 2 free cores (CPU-bound, no waits, cases dealt as
  workers free up): t1 = max(W1, (W1 + O1) / 2), t2 = max((W2 + O2) / 2, ceil(n / 2) W2 / n),
  bound t1 / t2 (`cpu_bound_speedup`) = the overhead's limit W2 / t2 (`overhead_limit`: Dask's
  part) times W1 / W2 (the same cases' CPU when two run at once: the machine's part).

Plus the per-case overhead of Dask on --tiny-cases tiny cases against the same function
(`runner.run_case`) in a plain loop in this process: (t_dask - t_loop) / cases.

Medians of --repeats; the load average (os.getloadavg) recorded; everything in --out (JSON).
A process's CPU comes from the kernel in ticks of 10 ms, a case's thread CPU in nanoseconds: a
difference of the two (a worker beyond its cases) is good to +-0.01 s per process and run.
"""

from __future__ import annotations

import contextlib
import json
import logging
import multiprocessing
import os
import pathlib
import statistics
import sys
import threading
import time
import warnings

from ..cli import ArgumentParser, Progress
from ..paths import FMU_DIR
from . import runner
from .spec import parse_spec

PROG = "dynstall-bench-sweep"
RUNS = ("dask1", "dask2", "pool1", "pool2")
#: the environment a Nanny gives its worker (distributed.nanny.pre-spawn-environ), given to the pool too
ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _spec(duration: float, n: int, perturbation: float) -> str:
    offsets = ", ".join(repr(round(0.001 * k, 6)) for k in range(n))
    return (f'tool = "aeroelastic"\n[fixed]\nduration = {duration!r}\ntransient = 0\nperturbation = {perturbation!r}\n'
            f'benettin = false\nplots = false\n[vary]\ncg_offset = [{offsets}]\n')


# --------------------------------------------------------------------------- one case, timed


def timed_case(tool: str, argv: list[str], fmus: dict[str, bytes], index: int) -> tuple[dict, dict]:
    """runner.run_case, and when and where it ran: (row, {pid, start, end (time.monotonic, one
    clock for every process of this machine), cpu_s (the CPU of the thread that ran it)})."""
    start, cpu = time.monotonic(), time.thread_time()
    row = runner.run_case(tool, argv, fmus, index)
    return row, {"pid": os.getpid(), "start": start, "end": time.monotonic(), "cpu_s": time.thread_time() - cpu}


#: the FMUs of a pool process (set once by its initializer)
_POOL_FMUS: dict[str, bytes] = {}


def _pool_init(fmus: dict[str, bytes], tool: str, argv: list[str], ready):
    _POOL_FMUS.update(fmus)
    runner.run_case(tool, argv, fmus, -1)  # warm: imports, FMUs written
    ready.put(os.getpid())


def _pool_case(job: tuple[str, list[str], int]) -> tuple[dict, dict]:
    tool, argv, index = job
    return timed_case(tool, argv, _POOL_FMUS, index)


# --------------------------------------------------------------------------- CPU accounting


def _cpu(p) -> float:
    t = p.cpu_times()
    return t.user + t.system


class CpuMeter:
    """CPU seconds (user + system) of this process, by thread group, and of other processes.

    `threads`: label -> native thread ids of this process (the main thread is "client main
    thread", the rest "client other threads"); `pids`: label -> process ids. A process's key is
    "<label> <pid>"."""

    def __init__(self, threads: dict[str, set[int]], pids: dict[str, list[int]]):
        import psutil

        self._psutil = psutil
        self.me = psutil.Process()
        self.threads = threads
        self.procs = {label: [psutil.Process(pid) for pid in ps] for label, ps in pids.items()}

    def snapshot(self) -> dict[str, float]:
        total = _cpu(self.me)
        out = {"client main thread": 0.0, **{label: 0.0 for label in self.threads}}
        main = threading.main_thread().native_id
        for t in self.me.threads():
            label = "client main thread" if t.id == main else \
                next((k for k, ids in self.threads.items() if t.id in ids), None)
            if label is not None:
                out[label] += t.user_time + t.system_time
        out["client other threads"] = total - sum(out.values())
        for label, procs in self.procs.items():
            for p in procs:
                try:
                    out[f"{label} {p.pid}"] = _cpu(p)
                except self._psutil.NoSuchProcess:
                    out[f"{label} {p.pid}"] = 0.0
        return out

    @staticmethod
    def delta(before: dict, after: dict) -> dict:
        return {k: after[k] - before[k] for k in after}


def _threads_started(make):
    """(make(), the native ids of the threads of this process it started)."""
    before = {t.native_id for t in threading.enumerate()}
    obj = make()
    return obj, {t.native_id for t in threading.enumerate()} - before


def account(rows: list[dict], stamps: list[dict], cpu: dict[str, float], t_submit: float,
            t_results: list[float], n_workers: int, worker_label: str) -> dict:
    """The CPU and time accounting of one run: `rows` (run_case's) and `stamps` (timed_case's) of
    its cases; `cpu` the CPU seconds over the run of each process ("<label> <pid>") and thread
    group of this process — those labelled "idle ..." belong to the clusters and pools not in
    this run and are kept apart, those of `worker_label` are the processes that ran the cases;
    `t_submit` the first submit and `t_results` the times the results came back (time.monotonic)."""
    work = sum(s["cpu_s"] for s in stamps)
    groups: dict[str, float] = {}
    for k, v in cpu.items():
        head, _, tail = k.rpartition(" ")
        label = head if tail.isdigit() else k
        groups[label] = groups.get(label, 0.0) + v
    idle = sum(v for k, v in groups.items() if k.startswith("idle "))
    total = sum(v for k, v in groups.items() if not k.startswith("idle "))
    groups = {"work (cases)": work, f"{worker_label} (beyond its cases)": groups.pop(worker_label, 0.0) - work,
              **groups}
    overhead = total - work
    span = max(t_results) - t_submit
    per_worker: dict[int, dict] = {}
    for s in stamps:
        w = per_worker.setdefault(s["pid"], {"cases": 0, "work_s": 0.0, "last_end": s["end"]})
        w["cases"] += 1
        w["work_s"] += s["cpu_s"]
        w["last_end"] = max(w["last_end"], s["end"])
    # a worker that ran no case was idle from the start
    first_idle = min(w["last_end"] for w in per_worker.values()) if len(per_worker) >= n_workers else t_submit
    busy = sum(r["seconds"] for r in rows)
    return {
        "cases": len(rows), "workers": n_workers, "wall_s": span, "busy_s": busy,
        "utilisation": busy / (n_workers * span), "core_share": work / busy, "cpu_s": cpu, "cpu_groups_s": groups,
        "work_cpu_s": work, "overhead_cpu_s": overhead, "idle_others_cpu_s": idle,
        "work_cpu_per_case_s": work / len(rows), "overhead_cpu_per_case_s": overhead / len(rows),
        "overhead_fraction": overhead / work, "tail_s": max(t_results) - first_idle,
        "cases_per_worker": sorted(w["cases"] for w in per_worker.values()),
        "largest_worker_work_s": max(w["work_s"] for w in per_worker.values()),
        "stamps": [{**s, "start": s["start"] - t_submit, "end": s["end"] - t_submit} for s in stamps],
    }


def cpu_bound_speedup(one: dict, two: dict, cores: int = 2) -> float:
    """The speed-up of run `two` over run `one` (accounts) that their CPU seconds allow on `cores`
    free cores, CPU-bound with no waits. A run takes at least all its CPU (work and overhead)
    spread over the cores, and at least what its busiest worker must do: the cases are dealt to
    the workers as they finish, so on equal cores one ends with ceil(cases / workers) cases of the
    mean CPU (the tail of a sweep with few cases per worker). The one-worker run's overhead runs
    beside its worker, on the other core."""
    t1 = max(one["work_cpu_s"], (one["work_cpu_s"] + one["overhead_cpu_s"]) / cores)
    return t1 / _cpu_bound_time(two, cores)


def _cpu_bound_time(run: dict, cores: int) -> float:
    busiest = -(-run["cases"] // run["workers"]) * run["work_cpu_s"] / run["cases"]
    return max(busiest, (run["work_cpu_s"] + run["overhead_cpu_s"]) / cores)


def overhead_limit(two: dict, cores: int = 2) -> float:
    """The part of `cpu_bound_speedup` that is the overhead's and the tail's: the speed-up of
    `two` over one worker doing the same work (W2) without overhead, W2 / t2 — 2 / (1 + O2 / W2)
    for an even number of cases on 2 cores. The rest of the bound is W1 / W2 (when O1 <= W1):
    how much more CPU the same cases took when two ran at once (the machine: shared caches,
    clock, what else runs)."""
    return two["work_cpu_s"] / _cpu_bound_time(two, cores)


# --------------------------------------------------------------------------- the runs


def _check(rows: list[dict]):
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise RuntimeError(f"a benchmark case failed: {bad[0]['error']}")


def _dask_run(client, spec, shipped, meter: CpuMeter, n_workers: int) -> tuple[dict, list[dict]]:
    """(the account of a run of `spec`'s cases on `client`, the rows)"""
    from dask.distributed import as_completed

    cases = spec.cases()
    before = meter.snapshot()
    t_submit = time.monotonic()
    futures = [client.submit(timed_case, spec.tool.name, spec.argv(c), shipped, i, pure=False)
               for i, c in enumerate(cases)]
    results, t_results = [], []
    for f in as_completed(futures):
        results.append(f.result())
        t_results.append(time.monotonic())
    cpu = meter.delta(before, meter.snapshot())
    rows = [r for r, _ in results]
    _check(rows)
    return account(rows, [s for _, s in results], cpu, t_submit, t_results, n_workers, "worker"), rows


def _pool_run(pool, spec, meter: CpuMeter, n_workers: int) -> tuple[dict, list[dict]]:
    jobs = [(spec.tool.name, spec.argv(c), i) for i, c in enumerate(spec.cases())]
    before = meter.snapshot()
    t_submit = time.monotonic()
    results, t_results = [], []
    for res in pool.imap_unordered(_pool_case, jobs, chunksize=1):
        results.append(res)
        t_results.append(time.monotonic())
    cpu = meter.delta(before, meter.snapshot())
    rows = [r for r, _ in results]
    _check(rows)
    return account(rows, [s for _, s in results], cpu, t_submit, t_results, n_workers, "pool process"), rows


def _tiny_dask(client, spec, shipped) -> float:
    t0 = time.perf_counter()
    rows = client.gather([client.submit(runner.run_case, spec.tool.name, spec.argv(c), shipped, i, pure=False)
                          for i, c in enumerate(spec.cases())])
    el = time.perf_counter() - t0
    _check(rows)
    return el


@contextlib.contextmanager
def _environ(values: dict):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


# --------------------------------------------------------------------------- the report


def summary_table(med: dict[str, dict]) -> str:
    """The medians of each run as a text table."""
    head = ("run", "wall s", "busy %", "core share", "work CPU s", "overhead CPU s", "overhead/case ms", "overhead %", "tail s",
            "cases/worker")
    lines = [head]
    for name in RUNS:
        a = med[name]
        lines.append((name, f"{a['wall_s']:.2f}", f"{100 * a['utilisation']:.0f}", f"{a['core_share']:.2f}",
                      f"{a['work_cpu_s']:.2f}",
                      f"{a['overhead_cpu_s']:.2f}", f"{1e3 * a['overhead_cpu_per_case_s']:.0f}",
                      f"{100 * a['overhead_fraction']:.1f}", f"{a['tail_s']:.2f}",
                      "/".join(str(n) for n in a["cases_per_worker"])))
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w) if i else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths)))
                     for r in lines)


def _median_account(accounts: list[dict]) -> dict:
    out = {}
    for k, v in accounts[0].items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[k] = statistics.median(a[k] for a in accounts)
        elif k == "cpu_groups_s":
            out[k] = {g: statistics.median(a[k].get(g, 0.0) for a in accounts) for g in v}
        elif k == "cases_per_worker":
            out[k] = v
    return out


def main(argv=None) -> int:
    import psutil
    from dask.distributed import Client

    from . import driver

    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--cases", type=int, default=24, help="speed-up: cases per run")
    p.add_argument("--duration", type=float, default=0.5, help="speed-up: simulated time per case, s")
    p.add_argument("--tiny-cases", type=int, default=20, help="overhead: cases per run")
    p.add_argument("--tiny-duration", type=float, default=0.0314, help="overhead: simulated time per case, s")
    p.add_argument("--repeats", type=int, default=5, help="runs of each measurement (the median is reported)")
    p.add_argument("--idle", type=float, default=3.0, help="s of an idle period measured first (what the idle "
                                                           "clusters and pools burn), 0 for none")
    p.add_argument("--out", default="out/bench/sweep.json", help="the JSON written")
    args = p.parse_args(argv)
    p.check_at_least("--cases", args.cases, 2)
    p.check_at_least("--tiny-cases", args.tiny_cases, 1)
    p.check_at_least("--repeats", args.repeats, 1)
    p.check_positive("--duration", args.duration, "s")
    p.check_positive("--tiny-duration", args.tiny_duration, "s")
    p.check_positive("--idle", args.idle, "s", allow_zero=True)
    p.check_output("--out", args.out)
    p.arguments_checked()
    # two clusters: the second's scheduler finds the HTTP port 8787 taken and picks another
    warnings.filterwarnings("ignore", message="Port 8787 is already in use")
    fmus = {n: (FMU_DIR / n).read_bytes() for n in ("DynamicStall.fmu", "AirfoilSection.fmu")}
    big = parse_spec(_spec(args.duration, args.cases, 0.01))
    tiny = parse_spec(_spec(args.tiny_duration, args.tiny_cases, 0.0))
    warm_argv = tiny.argv(tiny.cases()[0])
    load = {"before": os.getloadavg()}
    result: dict = {"cases": args.cases, "duration_s": args.duration, "tiny_cases": args.tiny_cases,
                    "tiny_duration_s": args.tiny_duration, "repeats": args.repeats, "cpu_count": os.cpu_count(),
                    "dask_config": driver.LOCAL_CLUSTER_CONFIG}
    accounts: dict[str, list[dict]] = {k: [] for k in RUNS}
    times: dict[str, list[float]] = {"loop_tiny_s": [], "dask_tiny_s": []}
    loads: list[float] = []
    # The clusters and pools stay up and the runs alternate within each repeat, so that a change of
    # the machine's load (shared) hits every side alike. What the idle ones burn meanwhile is
    # accounted apart ("idle ...").
    clusters, clients, pools, threads, workers, pool_pids = {}, {}, {}, {}, {}, {}
    try:
        for n in (1, 2):
            clusters[n], ids = _threads_started(lambda: driver.local_cluster(n))
            clients[n], more = _threads_started(lambda: Client(clusters[n]))
            names = {t.native_id: t.name for t in threading.enumerate()}
            threads[f"dask{n} IO loop"] = {i for i in ids | more if names.get(i) == "IO loop"}
            threads[f"dask{n} nanny threads"] = (ids | more) - threads[f"dask{n} IO loop"]
        ctx = multiprocessing.get_context("spawn")
        ready = ctx.SimpleQueue()
        with _environ(ONE_THREAD_ENV):
            for n in (1, 2):
                pools[n], threads[f"pool{n} threads"] = _threads_started(
                    lambda: ctx.Pool(n, initializer=_pool_init, initargs=(fmus, "aeroelastic", warm_argv, ready)))
                pool_pids[n] = [ready.get() for _ in range(n)]  # each has run its initializer
        shipped = {n: c.scatter(fmus, broadcast=True, hash=False) for n, c in clients.items()}
        for n, c in clients.items():  # warm: imports, FMUs written, on every worker
            workers[n] = list(c.run(os.getpid).values())
            c.gather([c.submit(runner.run_case, "aeroelastic", warm_argv, shipped[n], -1, pure=False, workers=[w])
                      for w in c.scheduler_info()["workers"]])
        known = {pid for ps in (*workers.values(), *pool_pids.values()) for pid in ps}
        others = [q.pid for q in psutil.Process().children(recursive=True) if q.pid not in known]

        def meter(active: str) -> CpuMeter:
            """Everything, labelled: the processes and threads of `active` (a run), the others idle."""
            t = {(k if k.startswith(active + " ") else "idle " + k): v for k, v in threads.items()}
            pids = {"other processes": others}
            for m in (1, 2):
                pids["worker" if active == f"dask{m}" else f"idle dask{m} worker"] = workers[m]
                pids["pool process" if active == f"pool{m}" else f"idle pool{m} process"] = pool_pids[m]
            return CpuMeter(t, pids)

        if args.idle > 0:  # what everything burns while nothing runs
            m = meter("none")
            before = m.snapshot()
            time.sleep(args.idle)
            after = m.snapshot()
            idle = {}
            for k, v in CpuMeter.delta(before, after).items():
                head, _, tail = k.rpartition(" ")
                label = (head if tail.isdigit() else k).removeprefix("idle ")
                idle[label] = idle.get(label, 0.0) + v / args.idle
            result["idle_cpu_per_s"] = idle
        runner.run_case("aeroelastic", warm_argv, fmus)  # warm this process for the loop
        with Progress(args.repeats, f"{PROG}: repeats", "repeats", every_s=0.0) as progress:
            for _ in range(args.repeats):
                for n in (1, 2):
                    accounts[f"dask{n}"].append(_dask_run(clients[n], big, shipped[n], meter(f"dask{n}"), n)[0])
                for n in (1, 2):
                    accounts[f"pool{n}"].append(_pool_run(pools[n], big, meter(f"pool{n}"), n)[0])
                times["dask_tiny_s"].append(_tiny_dask(clients[1], tiny, shipped[1]))
                t0 = time.perf_counter()
                for i, c in enumerate(tiny.cases()):
                    runner.run_case("aeroelastic", tiny.argv(c), fmus, i)
                times["loop_tiny_s"].append(time.perf_counter() - t0)
                loads.append(os.getloadavg()[0])
                progress.note(", ".join(f"{k} {v[-1]['wall_s']:.1f} s" for k, v in accounts.items()))
                progress.update()
    finally:
        logging.getLogger("distributed").setLevel(logging.ERROR)  # the clusters' closing chatter
        for pl in pools.values():
            pl.terminate()
            pl.join()
        for n, cl in clusters.items():
            if n in clients:
                with contextlib.suppress(Exception):
                    clients[n].close()
            cl.close()
    load["during"] = loads
    load["after"] = os.getloadavg()
    med = {k: _median_account(v) for k, v in accounts.items()}
    wall = {k: [a["wall_s"] for a in v] for k, v in accounts.items()}
    speedup = {kind: statistics.median(a / b for a, b in zip(wall[f"{kind}1"], wall[f"{kind}2"]))
               for kind in ("dask", "pool")}
    bound = {kind: statistics.median(cpu_bound_speedup(a, b) for a, b in
                                     zip(accounts[f"{kind}1"], accounts[f"{kind}2"])) for kind in ("dask", "pool")}
    limit = {kind: statistics.median(overhead_limit(b) for b in accounts[f"{kind}2"]) for kind in ("dask", "pool")}
    inflation = {kind: statistics.median(b["work_cpu_s"] / a["work_cpu_s"] for a, b in
                                         zip(accounts[f"{kind}1"], accounts[f"{kind}2"])) for kind in ("dask", "pool")}
    tmed = {k: statistics.median(v) for k, v in times.items()}
    result |= {"runs": accounts, "median": med, "speedup_2_over_1": speedup, "cpu_bound_speedup_2_free_cores": bound,
               "overhead_limit_2_cores": limit, "work_2_over_1": inflation,
               "tiny_runs": times, "tiny_case_loop_s": tmed["loop_tiny_s"] / args.tiny_cases,
               "dask_overhead_per_case_s": (tmed["dask_tiny_s"] - tmed["loop_tiny_s"]) / args.tiny_cases,
               "loadavg": load}
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(report(result, str(out)))
    return 0


def report(result: dict, where: str) -> str:
    """The summary printed at the end (from the JSON's content)."""
    med, speedup, bound, load = (result["median"], result["speedup_2_over_1"],
                                 result["cpu_bound_speedup_2_free_cores"], result["loadavg"])
    lines = [f"{result['cases']} cases of {result['duration_s']:g} s (implicit co-simulation, two trajectories), "
             f"medians of {result['repeats']} repeats:", summary_table(med), "overhead CPU by where it went "
             "(median s per run; 'beyond its cases': the CPU of the processes that ran the cases less the cases'):"]
    for k in RUNS:
        parts = [f"{g} {v:.2f}" for g, v in med[k]["cpu_groups_s"].items()
                 if g != "work (cases)" and not g.startswith("idle ") and abs(v) >= 0.005]
        lines.append(f"  {k}: {', '.join(parts) or 'all below 0.005'}; idle others {med[k]['idle_others_cpu_s']:.2f}")
    if "idle_cpu_per_s" in result:
        lines.append("idle, nothing running (CPU s per s): " + ", ".join(
            f"{k} {v:.3f}" for k, v in result["idle_cpu_per_s"].items() if abs(v) >= 0.0005))
    lines.append(f"speed-up 2 over 1 (wall, median of the per-repeat ratios): Dask {speedup['dask']:.2f}x, bare "
                 f"processes {speedup['pool']:.2f}x: Dask gets {speedup['dask']:.2f} of the {speedup['pool']:.2f} "
                 f"the machine gives ({100 * speedup['dask'] / speedup['pool']:.0f} %)")
    lines.append(f"speed-up the CPU seconds allow on 2 free cores: Dask {bound['dask']:.2f}x, bare processes "
                 f"{bound['pool']:.2f}x (medians per repeat), of which")
    limit, inflation = result["overhead_limit_2_cores"], result["work_2_over_1"]
    lines.append(f"  the overhead and tail of the 2-worker run, W2/t2 = 2/(1 + O2/W2): Dask {limit['dask']:.2f}x, "
                 f"bare processes {limit['pool']:.2f}x")
    lines.append(f"  the work of a case with two at once, W2/W1: Dask {inflation['dask']:.3f}, bare processes "
                 f"{inflation['pool']:.3f} (the machine: shared caches and clock, the other sessions)")
    lines.append(f"{result['tiny_cases']} tiny cases ({result['tiny_duration_s']:g} s, one trajectory): plain loop "
                 f"{1e3 * result['tiny_case_loop_s']:.1f} ms/case, Dask overhead "
                 f"{1e3 * result['dask_overhead_per_case_s']:.1f} ms/case (wall)")
    lines.append(f"load average before {load['before'][0]:.2f}, during "
                 f"{', '.join(f'{x:.2f}' for x in load['during'])}, after {load['after'][0]:.2f} "
                 f"({result['cpu_count']} CPUs); {where}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
