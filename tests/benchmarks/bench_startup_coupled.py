"""Benchmark: the coupled 7 s start-up (dynamic gear, IM + PMSM drives, 16 kHz digital control, 80 kHz output).

Prints, measured in this process:
* wall time and real-time factor of the compiled fast path (sampled RK4),
  and the process's peak memory;
* its error against a tight-tolerance reference (the slow reference loop:
  one CVODES call per control period, rtol = atol = 1e-9) over a segment:
  RMS of the carrier-torque difference relative to the carrier torque's RMS;
* time per simulated second of the fast path, of the slow reference loop,
  and of scipy solve_ivp (LSODA) on the same equations (one call per
  control period, controller sampled in Python), and the ratios.

    python tests/benchmarks/bench_startup_coupled.py [--t-end 7] [--segment 0.05]
"""

from __future__ import annotations

import argparse
import resource
import time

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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=7.0)
    ap.add_argument("--fs", type=float, default=80e3)
    ap.add_argument("--segment", type=float, default=0.05, help="length of the reference and LSODA segments, s")
    a = ap.parse_args()
    pr = startup_problem()
    sys_ = pr.system("dynamic")
    t0 = time.perf_counter()
    pr.run("dynamic", t_end=0.01, fs=a.fs)  # builds (and compiles, or loads from the cache) the fast path
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = pr.run("dynamic", t_end=a.t_end, fs=a.fs)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    print(f"coupled start-up, dynamic gear, {a.t_end:g} s, {len(res.t):,} samples x {len(res.channels)} channels")
    print(f"  build + compile (first call, cached after): {build:.1f} s")
    print(
        f"  fast path (sampled RK4, h = {res.meta['solver']['inner']['step_s'] * 1e6:.2f} us): {wall:.2f} s wall, "
        f"real-time factor {wall / a.t_end:.3f}"
    )
    print(f"  peak memory of this process: {peak:.2f} GiB")

    seg = a.segment
    fast = pr.run("dynamic", t_end=seg, fs=a.fs)
    t0 = time.perf_counter()
    ref = pr.run("dynamic", t_end=seg, fs=a.fs, solver=pr.solver("cvodes", rtol=1e-9, atol=1e-9))
    wall_ref = time.perf_counter() - t0
    e = fast["carrier.torque"] - ref["carrier.torque"]
    rms = np.sqrt(np.mean(ref["carrier.torque"] ** 2))
    print(
        f"  error vs reference over the first {seg:g} s: carrier torque RMS difference {np.sqrt(np.mean(e**2)):.3e} N m "
        f"= {100 * np.sqrt(np.mean(e**2)) / rms:.4f} % of its RMS; max |mesh force difference| "
        f"{np.max(np.abs(fast['gear.sp1.force'] - ref['gear.sp1.force'])):.3e} N"
    )
    wall_lsoda = lsoda_segment(sys_, seg, a.fs, pr.settings.control_rate)
    per = {"fast path": wall / a.t_end, "reference loop (CVODES)": wall_ref / seg, "scipy LSODA loop": wall_lsoda / seg}
    for k, v in per.items():
        print(f"  {k:26s}: {v:8.3f} s per simulated second  (ratio to fast path {v / per['fast path']:.1f})")


if __name__ == "__main__":
    main()
