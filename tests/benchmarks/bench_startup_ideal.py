"""Benchmark: the 7 s ideal-gear start-up (torque sources) with the workbench (IDAS) against scipy solve_ivp (LSODA).

Both integrate the same equations (the system's DAE; for LSODA with the
constraint forces eliminated, System.ode_dae) in this process, to the same
tolerances, and are compared on the output grid. Prints wall times, their
ratio and the largest differences. Not a test: nothing is asserted.

    python tests/benchmarks/bench_startup_ideal.py [--fs 80000] [--t-end 7]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from problems.kinelectric import startup_problem_torque_sources
from workbench import IDAS


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fs", type=float, default=80e3)
    ap.add_argument("--t-end", type=float, default=7.0)
    ap.add_argument("--rtol", type=float, default=1e-7)
    ap.add_argument("--atol", type=float, default=1e-8)
    a = ap.parse_args()

    pr = startup_problem_torque_sources()  # continuous: the machines' digital control would need the sampled backend
    sys_ = pr.system("ideal")
    opts = IDAS(rtol=a.rtol, atol=a.atol)
    pr.run("ideal", t_end=0.01, fs=a.fs, solver=opts)  # build the integrators outside the timing
    t0 = time.perf_counter()
    res = pr.run("ideal", t_end=a.t_end, fs=a.fs, solver=opts)
    wall_wb = time.perf_counter() - t0

    ode = sys_.ode_dae
    f = ca.Function("f", [ode["t"], ode["x"], ode["p"], ode["u"]], [ode["ode"]])
    p, u = sys_.parameters(), sys_.u_default
    x0 = sys_.start_state(p=p) / sys_.x_scale
    n_calls = 0

    def rhs(t, x):
        nonlocal n_calls
        n_calls += 1
        return np.asarray(f(t, x, p, u)).ravel()

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, a.t_end), x0, method="LSODA", t_eval=res.t, rtol=a.rtol, atol=a.atol)
    wall_sp = time.perf_counter() - t0
    if not sol.success:
        print("LSODA failed:", sol.message)
    X = sol.y * sys_.x_scale[:, None]

    print(f"7 s ideal-gear start-up, {len(res.t):,} outputs at {a.fs / 1e3:g} kHz, rtol {a.rtol:g}, atol {a.atol:g}")
    print(
        f"  workbench IDAS : {wall_wb:7.2f} s wall  (real-time factor {wall_wb / a.t_end:.3f}; "
        f"{res.meta['stats']['steps']} steps, {res.meta['stats']['rhs_evaluations']} RHS evaluations)"
    )
    print(f"  scipy LSODA    : {wall_sp:7.2f} s wall  ({n_calls} RHS calls from Python)")
    print(
        f"  ratio LSODA / workbench: {wall_sp / wall_wb:.2f}  (the workbench returns all {len(res.channels)} channels, "
        f"LSODA only the {len(x0)} states; the smooth torque-source run needs few steps, so output handling dominates)"
    )
    for name in ("sun.speed", "ring.speed", "sun.angle"):
        i = sys_.index("x", name)
        d = np.max(np.abs(X[i] - res[name]))
        print(
            f"  max |difference| {name:10s}: {d:.3e} {res.units[name]}  (max |value| {np.max(np.abs(res[name])):.4g})"
        )


if __name__ == "__main__":
    main()
