"""Benchmark: 8 points of a kinelectric-startup run on 2 Dask workers against the same 8 points serial.

The points: the dynamic gear at 16 kHz for ``--t-end`` s each (default 30 s, about 5 s of work each), the
mesh damping swept.

Every side is a whole command in fresh processes, so each pays Python's imports and the problem's build:

* serial: ``python bench_sweep.py --serial OUT`` plans the sweep and calls ``workbench.sweep.run_point`` for
  each point in its own process (the same work per point as a worker does: run, summary, results.h5);
* two processes (the machine's bound, no Dask): two such commands at once, each running every other point.
  Their wall time is what two cores give two processes here, fixed costs included: the sweep cannot do
  better, so its ratio is printed against this one too;
* parallel: ``workbench sweep ... --workers 2`` (a LocalCluster of 2 processes, one thread each, forked from
  the command after its checks on Linux), which also starts the cluster and writes the sweep's summary.json
  and metrics.nc;
* warm cluster: the same command with ``--scheduler`` on a cluster of 2 workers that has run one sweep of the
  problem before (the workers keep the problem built: what a second sweep on a running cluster costs).

The compiled code is put into the disk cache first (a one-point warm-up), so no side compiles. Prints the
wall times and their ratios (the goal: <= 0.6 on 2 cores); the sweep's own ``wall_s`` (without the
cluster's start and the imports) is printed too. CPU seconds of each side are printed as well: on a machine
that other jobs load, two workers get less than two cores. Not a test: nothing is asserted.

    python tests/benchmarks/bench_sweep.py [--t-end 30.0] [--fs 16000] [--points 8]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PROBLEM = "kinelectric-startup"
CASE = "dynamic"


def values(n: int) -> str:
    """n mesh damping factors between 0.02 and 0.2."""
    return ",".join(f"{0.02 + 0.18 * i / max(n - 1, 1):.4f}" for i in range(n))


def serial(out: str, t_end: float, fs: float, n: int, part: int, parts: int) -> None:
    """Plan the sweep of ``n`` points and run every ``parts``-th of them from point ``part`` on, one by one."""
    from workbench.sweep import plan_sweep, run_point

    t0 = time.perf_counter()
    plan = plan_sweep(PROBLEM, [f"mesh.*.D={values(n)}"], cases=[CASE], t_end=t_end, fs=fs, out=out)
    rows = [run_point(task) for task in plan.tasks[part::parts]]
    print(json.dumps({"wall_s": time.perf_counter() - t0, "status": [r["status"] for r in rows]}))


def children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far (their own children included)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=30.0)
    ap.add_argument("--fs", type=float, default=16e3)
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--serial", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--part", default="0/1", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.serial:
        part, parts = (int(v) for v in a.part.split("/"))
        serial(a.serial, a.t_end, a.fs, a.points, part, parts)
        return
    common = ["--case", CASE, "--t-end", str(a.t_end), "--fs", str(a.fs), "--quiet"]
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        warm = [sys.executable, "-m", "workbench.cli", "sweep", PROBLEM, "--param", "mesh.*.D=0.05", *common]
        subprocess.run([*warm, "--workers", "1", "--out", f"{tmp}/warm"], check=True, capture_output=True)

        grid = ["--t-end", str(a.t_end), "--fs", str(a.fs), "--points", str(a.points)]
        c0 = children_cpu()
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, __file__, "--serial", f"{tmp}/serial", *grid], check=True, capture_output=True, text=True
        )
        t_serial = time.perf_counter() - t0
        cpu_serial = children_cpu() - c0
        inner = json.loads(proc.stdout.strip().splitlines()[-1])

        # the bound: two plain processes at once, each with its half of the points
        c0 = children_cpu()
        t0 = time.perf_counter()
        halves = [
            subprocess.Popen(
                [sys.executable, __file__, "--serial", f"{tmp}/half-{i}", "--part", f"{i}/2", *grid],
                stdout=subprocess.PIPE,
                text=True,
            )
            for i in range(2)
        ]
        outs = [h.communicate()[0] for h in halves]
        t_two = time.perf_counter() - t0
        cpu_two = children_cpu() - c0
        if any(h.returncode for h in halves):
            raise SystemExit(f"a half of the points failed: {[h.returncode for h in halves]}")
        two_status = [s for o in outs for s in json.loads(o.strip().splitlines()[-1])["status"]]

        c0 = children_cpu()
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "workbench.cli", "sweep", PROBLEM, "--param", f"mesh.*.D={values(a.points)}"]
        subprocess.run([*cmd, *common, "--workers", "2", "--out", f"{tmp}/parallel"], capture_output=True, check=False)
        t_parallel = time.perf_counter() - t0
        cpu_parallel = children_cpu() - c0
        summary = json.loads(Path(f"{tmp}/parallel/summary.json").read_text())

        # a cluster that is already up and has run a sweep of this problem (its workers keep the problem built)
        from workbench.sweep import Engine

        engine = Engine(workers=2)
        try:
            warm_cmd = [*cmd, *common, "--scheduler", engine.address]
            subprocess.run([*warm_cmd, "--out", f"{tmp}/warm-cluster-1"], capture_output=True, check=False)
            t0 = time.perf_counter()
            subprocess.run([*warm_cmd, "--out", f"{tmp}/warm-cluster-2"], capture_output=True, check=False)
            t_warm = time.perf_counter() - t0
            warm = json.loads(Path(f"{tmp}/warm-cluster-2/summary.json").read_text())
        finally:
            engine.close()

    ok = sum(p["status"] == "ok" for p in summary["points"])
    print(f"{a.points} points of {PROBLEM} [{CASE}], t_end = {a.t_end:g} s, fs = {a.fs:g} Hz")
    print(
        f"serial, one process:  {t_serial:6.2f} s wall, {cpu_serial:6.2f} s CPU  "
        f"(points run in {inner['wall_s']:.2f} s; {inner['status']})"
    )
    print(
        f"two processes:        {t_two:6.2f} s wall, {cpu_two:6.2f} s CPU  "
        f"(each every other point, no Dask: the machine's bound; {two_status.count('ok')} of {len(two_status)} ok)"
    )
    print(
        f"dask, 2 workers:      {t_parallel:6.2f} s wall, {cpu_parallel:6.2f} s CPU  "
        f"(sweep wall_s {summary['wall_s']:.2f} s after the cluster started; {ok} of {len(summary['points'])} ok)"
    )
    print(
        f"dask, warm cluster:   {t_warm:6.2f} s wall  (--scheduler of 2 workers that ran one sweep before; "
        f"{sum(p['status'] == 'ok' for p in warm['points'])} of {len(warm['points'])} ok)"
    )
    print(
        f"ratio parallel/serial: {t_parallel / t_serial:.2f} (goal <= 0.6); warm cluster/serial: {t_warm / t_serial:.2f}; "
        f"two processes/serial (the bound): {t_two / t_serial:.2f}; parallel/two processes: {t_parallel / t_two:.2f}"
    )
    print(
        f"(1-minute load average before: {load_before:.2f}, after: {os.getloadavg()[0]:.2f}, on {os.cpu_count()} "
        "cores: other processes' load slows the parallel side more)"
    )


if __name__ == "__main__":
    main()
