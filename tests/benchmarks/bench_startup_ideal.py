"""Benchmark: the 7 s ideal-gear start-up (torque sources) with the workbench (IDAS) against scipy solve_ivp (LSODA).

Both integrate the same equations (the system's DAE; for LSODA with the
constraint forces eliminated, System.ode_dae) in this process, to the same
tolerances (on the same scaled states), and are compared on the output grid
(LSODA's dense output at the workbench's output times). Timed, each after a
warm-up run that builds the integrators:

* the workbench run as ``workbench run`` makes it (all channels recorded);
* the workbench run recording only what LSODA returns (the states; the
  algebraic variables and clamp monitors are always recorded);
* the time inside the IDAS integrator calls of that run (the output
  handling between the calls left out), which is what LSODA's time compares
  with;
* scipy LSODA (its right-hand side a CasADi function called from Python).

Prints wall times, ratios and the largest differences of every state. Not a
test: nothing is asserted.

    python tests/benchmarks/bench_startup_ideal.py [--fs 80000] [--t-end 7] [--rtol 1e-7] [--atol 1e-8]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from problems.kinelectric import startup_problem_torque_sources
from workbench import IDAS, simulate
from workbench.solvers.sundials import ChunkRunner


class IdasClock:
    """Sums the wall time of the IDAS integrator calls (``ChunkRunner.step``) while installed."""

    def __init__(self):
        self.seconds = 0.0
        self.calls = 0
        self._step = ChunkRunner.step

    def __enter__(self):
        clock, step = self, self._step

        def timed(runner, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return step(runner, *args, **kwargs)
            finally:
                clock.seconds += time.perf_counter() - t0
                clock.calls += 1

        ChunkRunner.step = timed
        return self

    def __exit__(self, *exc):
        ChunkRunner.step = self._step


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
    states = list(sys_.x_names)
    pr.run("ideal", t_end=0.01, fs=a.fs, solver=opts)  # build the integrators outside the timing
    simulate(sys_, 0.01, a.fs, solver=opts, channels=states)
    t0 = time.perf_counter()
    res = pr.run("ideal", t_end=a.t_end, fs=a.fs, solver=opts)
    wall_all = time.perf_counter() - t0
    with IdasClock() as clock:
        t0 = time.perf_counter()
        res_x = simulate(sys_, a.t_end, a.fs, solver=opts, channels=states)
        wall_x = time.perf_counter() - t0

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

    st = res_x.meta["stats"]
    print(
        f"{a.t_end:g} s ideal-gear start-up, {len(res.t):,} outputs at {a.fs / 1e3:g} kHz, rtol {a.rtol:g}, atol {a.atol:g}"
    )
    print(
        f"  workbench IDAS, all {len(res.channels)} channels     : {wall_all:7.3f} s wall  "
        f"(real-time factor {wall_all / a.t_end:.3f})"
    )
    print(
        f"  workbench IDAS, {len(res_x.channels)} channels (states): {wall_x:7.3f} s wall  "
        f"({st['steps']} steps, {st['rhs_evaluations']} RHS evaluations, {st['integrator_calls']} integrator calls)"
    )
    print(f"    of which inside the IDAS calls     : {clock.seconds:7.3f} s ({clock.calls} calls)")
    print(f"  scipy LSODA (states only)            : {wall_sp:7.3f} s wall  ({n_calls} RHS calls from Python)")
    print(
        f"  ratio LSODA / IDAS calls: {wall_sp / clock.seconds:.2f};  LSODA / workbench run (states): "
        f"{wall_sp / wall_x:.2f};  LSODA / workbench run (all channels): {wall_sp / wall_all:.2f}"
    )
    worst = (0.0, "")
    for name in states:
        i = sys_.index("x", name)
        ref = res_x[name]
        d = np.max(np.abs(X[i] - ref))
        rel = d / max(np.max(np.abs(ref)), 1e-300)
        worst = max(worst, (rel, name))
        if name in ("sun.speed", "ring.speed", "sun.angle"):
            print(f"  max |difference| {name:10s}: {d:.3e} {res.units[name]}  (max |value| {np.max(np.abs(ref)):.4g})")
    print(f"  largest max |difference| / max |value| over the {len(states)} states: {worst[0]:.2e} ({worst[1]})")
    d_all = max(np.max(np.abs(res[n] - res_x[n])) for n in states)
    print(f"  (the two workbench runs agree in the states to {d_all:.1e})")


if __name__ == "__main__":
    main()
