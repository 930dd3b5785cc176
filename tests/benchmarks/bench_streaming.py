"""Benchmark: what streaming the results to HDF5 costs, against holding them in memory, in one process.

Runs the dynamic-gear start-up with machines (sampled RK4 fast path) for ``--t-end`` s at
``--fs``, once with the result held in memory (the baseline) and once per storage setting
(gzip, lzf, no compression, float32, all channels at 1 kHz), and prints per setting the wall
time relative to the baseline, the file size and the peak of numpy's traced allocations
(tracemalloc) during the run (for the memory run plus its mapped record, which tracemalloc does
not see). Not a test: nothing is asserted.

    python tests/benchmarks/bench_streaming.py [--t-end 1] [--fs 80000]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from pathlib import Path

from problems.kinelectric import startup_problem
from workbench.solvers import Recording


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--fs", type=float, default=80e3)
    a = ap.parse_args()
    pr = startup_problem()
    pr.run("dynamic", t_end=0.01, fs=a.fs)  # build and compile outside the timing
    folder = Path(tempfile.mkdtemp(prefix="bench-streaming-"))
    settings = {
        "memory (baseline)": None,
        "gzip float64": {},
        "lzf float64": {"compression": "lzf"},
        "none float64": {"compression": "none"},
        "gzip float32": {"dtype": "float32"},
        "gzip all at 1 kHz": {"rates": {"*": 1000.0}},
    }
    base = None
    print(f"dynamic start-up, {a.t_end:g} s at {a.fs / 1e3:g} kHz")
    for label, opts in settings.items():
        path = folder / f"{len(label)}-{label.split()[0]}.h5"
        rec = None if opts is None else Recording(path, **opts)
        tracemalloc.start()
        t0 = time.perf_counter()
        res = pr.run("dynamic", t_end=a.t_end, fs=a.fs, recording=rec)
        wall = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        base = wall if base is None else base
        size = f"{path.stat().st_size / 2**20:8.1f} MiB" if rec is not None else " " * 12
        # the in-memory record is a mapping of its own (workbench.solvers.recording.result_array), which
        # tracemalloc does not see: its size is added
        mapped = sum(res[c].nbytes for c in res.channels) if rec is None else 0
        print(
            f"  {label:20s} {wall:7.2f} s  ratio {wall / base:5.2f}  file {size}  "
            f"peak traced {peak / 2**20:7.1f} MiB"
            + (f" + mapped record {mapped / 2**20:.1f} MiB" if mapped else "")
            + f"  ({len(res.channels)} channels)"
        )


if __name__ == "__main__":
    main()
