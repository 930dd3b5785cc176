"""Benchmark: the coupled 7 s start-up (dynamic gear, IM + PMSM drives, 16 kHz digital control, 80 kHz output).

Prints, measured in this process:
* wall time and real-time factor of the compiled fast path (sampled RK4, the
  problem's own solver: h = 12.5 µs, a step per output sample), and of its
  dense-output option (``RK4(max_step=T_s/3, dense_output=True)``: three steps
  per control period, h = 20.8 µs, the outputs between them from each step's
  continuous extension; ``--dense-steps N`` sets the steps, 0 skips it), and
  the process's peak memory;
* its error against a tight-tolerance reference (the slow reference loop:
  one CVODES call per control period, rtol = atol = 1e-9) over the first
  ``--ref-segment`` seconds (default 1 s, which includes the first crossing
  of the gear resonance): RMS of the carrier-torque difference relative to
  the carrier torque's RMS, and relative to the RMS of its oscillation about
  its 10 ms running mean (centred moving average; the same second);
* time per simulated second of the fast path (the full run), of the slow
  reference loop (over the reference segment) and of scipy solve_ivp (LSODA)
  on the same equations (one call per control period, controller sampled in
  Python) over the shorter ``--segment`` from t = 0 (default 0.05 s: LSODA
  takes some 15 s per simulated second), and the ratios.

Each fast path and the LSODA loop run ``--repeat`` times (default 3) and the
shortest wall time counts, as ``timeit`` advises: the longer ones measure
what else the machine was doing (a shared virtual machine's run-to-run
spread is some 30 %). The reference loop runs once: it is the accuracy
referee, and its ratio is far from any goal.

The reference loop takes some 30-60 s per simulated second on a 2-core
machine, so the default reference second costs about a minute.

``--json FILE`` writes ``realtime_factor`` (fast-path wall time / simulated
time), ``ratio_vs_scipy`` and ``ratio_vs_reference`` (time per simulated
second of the LSODA loop resp. the reference loop over that of the fast
path), ``error_pct_of_oscillation`` (the carrier-torque error above, %) and
``peak_rss_GiB`` (the process's peak resident memory at the end), with the
segments they were measured on; under ``dense_output`` the same four numbers
for the dense-output option.

    python tests/benchmarks/bench_startup_coupled.py [--t-end 7] [--segment 0.05] [--ref-segment 1] [--dense-steps 3]
        [--repeat 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from problems.kinelectric import startup_problem
from workbench.solvers.sampled import SampledLayout, sampled_functions


def lsoda_segment(system, t_end, fs, control_rate):
    """LSODA per control period on the same masked ODE, controller sampled as the sampled backend does (delay 1)."""
    lay = SampledLayout(system)
    f, _, commands = sampled_functions(system, lay)
    p = system.parameters()
    x = system.start_state(p=p) / system.x_scale
    u = system.u_default.copy()
    Ts = 1.0 / control_rate
    pending = u[lay.iu_hold].copy()
    t0 = time.perf_counter()
    for k in range(int(round(t_end * control_rate))):
        tk = k * Ts
        u[lay.iu_hold] = pending
        cmd = np.asarray(commands(tk, x, p, u)).ravel()
        x_dig = x + Ts * (1 - lay.mask) * np.asarray(f(tk, x, p, u)).ravel()
        sol = solve_ivp(
            lambda t, xx: lay.mask * np.asarray(f(t, xx, p, u)).ravel(),
            (tk, tk + Ts),
            x,
            method="LSODA",
            rtol=1e-6,
            atol=1e-7,
        )
        x = lay.mask * sol.y[:, -1] + (1 - lay.mask) * x_dig
        pending = cmd
    return time.perf_counter() - t0


def running_mean(v: np.ndarray, n: int) -> np.ndarray:
    """Centred moving average over ``n`` samples (shorter windows at the ends)."""
    c = np.concatenate([[0.0], np.cumsum(v)])
    i = np.arange(len(v))
    lo, hi = np.maximum(i - n // 2, 0), np.minimum(i - n // 2 + n, len(v))
    return (c[hi] - c[lo]) / (hi - lo)


def fast_path(pr, solver, t_end: float, fs: float, seg: float, repeat: int):
    """One build run and ``repeat`` timed runs of ``t_end`` s; returns (shortest wall s, build s, step µs,
    samples, channels, carrier torque and sun–planet-1 mesh force over the first ``seg`` s of the last run,
    every run's wall s)."""
    t0 = time.perf_counter()
    pr.run("dynamic", t_end=0.01, fs=fs, solver=solver)  # builds (and compiles, or loads from the cache)
    build = time.perf_counter() - t0
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = pr.run("dynamic", t_end=t_end, fs=fs, solver=solver)
        walls.append(time.perf_counter() - t0)
        first = res.t <= seg + 0.5 / fs  # the fast path over the reference segment: the same run
        out = (
            min(walls),
            build,
            res.meta["solver"]["inner"]["step_s"] * 1e6,
            len(res.t),
            len(res.channels),
            res["carrier.torque"][first].copy(),
            res["gear.sp1.force"][first].copy(),
            walls,
        )
        del res  # the next run's record takes its place
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=7.0)
    ap.add_argument("--fs", type=float, default=80e3)
    ap.add_argument("--segment", type=float, default=0.05, help="length of the LSODA segment, s")
    ap.add_argument("--ref-segment", type=float, default=1.0, help="length of the reference segment, s")
    ap.add_argument(
        "--dense-steps", type=int, default=3, help="RK4 steps per control period of the dense-output option (0: skip)"
    )
    ap.add_argument(
        "--repeat", type=int, default=3, help="timed runs of each fast path and of the LSODA loop; the shortest counts"
    )
    ap.add_argument("--json", type=Path, help="write the headline numbers to this file")
    a = ap.parse_args()
    pr = startup_problem()
    sys_ = pr.system("dynamic")
    Ts = 1.0 / pr.settings.control_rate
    seg = min(a.ref_segment, a.t_end)
    paths = {"fast path": pr.solver("rk4")}
    if a.dense_steps:
        paths["dense output"] = pr.solver("rk4", max_step=Ts / a.dense_steps, dense_output=True)
    if a.repeat < 1:
        ap.error(f"--repeat must be at least 1, got {a.repeat}")
    runs = {name: fast_path(pr, solver, a.t_end, a.fs, seg, a.repeat) for name, solver in paths.items()}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    wall, build, step_us, n, nch = runs["fast path"][:5]
    print(f"coupled start-up, dynamic gear, {a.t_end:g} s, {n:,} samples x {nch} channels")
    print(f"  build + compile (first call, cached after): {build:.1f} s")
    for name, (w, _, h_us, *_rest, walls) in runs.items():
        how = "an output sample per step" if name == "fast path" else f"{a.dense_steps} steps per control period"
        print(
            f"  {name} (sampled RK4, h = {h_us:.2f} us, {how}): {w:.2f} s wall, real-time factor {w / a.t_end:.3f}"
            f" (shortest of {', '.join(f'{x:.2f}' for x in walls)} s)"
        )
    print(f"  peak memory of this process: {peak:.2f} GiB")

    t0 = time.perf_counter()
    ref = pr.run("dynamic", t_end=seg, fs=a.fs, solver=pr.solver("cvodes", rtol=1e-9, atol=1e-9))
    wall_ref = time.perf_counter() - t0
    tq_ref = ref["carrier.torque"]
    rms = np.sqrt(np.mean(tq_ref**2))
    osc = tq_ref - running_mean(tq_ref, int(round(0.01 * a.fs)))
    rms_osc = np.sqrt(np.mean(osc**2))
    print(f"  carrier torque oscillation about its 10 ms running mean over the first {seg:g} s: RMS {rms_osc:.3e} N m")
    error = {}
    for name, (*_head, tq, force, _walls) in runs.items():
        rms_e = np.sqrt(np.mean((tq - tq_ref) ** 2))
        error[name] = 100 * rms_e / rms_osc
        print(
            f"  {name}: carrier torque RMS difference to the reference {rms_e:.3e} N m = {100 * rms_e / rms:.4f} % "
            f"of its RMS, {error[name]:.4f} % of its oscillation; max |mesh force difference| "
            f"{np.max(np.abs(force - ref['gear.sp1.force'])):.3e} N"
        )
    lseg = a.segment
    walls_lsoda = [lsoda_segment(sys_, lseg, a.fs, pr.settings.control_rate) for _ in range(a.repeat)]
    wall_lsoda = min(walls_lsoda)
    print(f"  scipy LSODA loop over {lseg:g} s: shortest of {', '.join(f'{x:.2f}' for x in walls_lsoda)} s")
    per = {name: r[0] / a.t_end for name, r in runs.items()}
    per |= {"reference loop (CVODES)": wall_ref / seg, "scipy LSODA loop": wall_lsoda / lseg}
    spans = {name: a.t_end for name in runs} | {"reference loop (CVODES)": seg, "scipy LSODA loop": lseg}
    for k, v in per.items():
        ratios = ", ".join(f"{v / per[name]:.1f}" for name in runs)
        print(f"  {k:26s}: {v:8.3f} s per simulated second over {spans[k]:g} s  (ratio to {', '.join(runs)}: {ratios})")
    if a.json is not None:

        def headline(name: str) -> dict:
            return {
                "realtime_factor": per[name],
                "ratio_vs_scipy": per["scipy LSODA loop"] / per[name],
                "ratio_vs_reference": per["reference loop (CVODES)"] / per[name],
                "error_pct_of_oscillation": error[name],
            }

        out = headline("fast path") | {
            "peak_rss_GiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2,
            "t_end_s": a.t_end,
            "reference_segment_s": seg,
            "lsoda_segment_s": lseg,
            "repeat": a.repeat,
            "wall_s": {"fast_path": wall, "reference": wall_ref, "lsoda": wall_lsoda},
            "wall_s_every_run": {"fast_path": runs["fast path"][-1], "lsoda": walls_lsoda},
        }
        if "dense output" in runs:
            out["dense_output"] = headline("dense output") | {
                "steps_per_control_period": a.dense_steps,
                "step_us": runs["dense output"][2],
                "wall_s": runs["dense output"][0],
                "wall_s_every_run": runs["dense output"][-1],
            }
        a.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"  wrote {a.json}")


if __name__ == "__main__":
    main()
