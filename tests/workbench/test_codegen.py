"""Compiled functions against CasADi's virtual machine, where the generated C is specialised (workbench.codegen)."""

from __future__ import annotations

import os
import threading

import casadi as ca
import numpy as np
import pytest

from workbench.codegen import CompiledFunction, resolve_compiler, specialise_source

pytestmark = pytest.mark.skipif(resolve_compiler() is None, reason="needs a C compiler")


def table_function(lookup_mode: str, ndim: int) -> ca.Function:
    """x (1 × n) -> the table's outputs at every x, through an interpolant of 13 outputs (ndim 1) or 3 (ndim 2)."""
    rng = np.random.default_rng(11)
    g1 = np.linspace(0.0, 2.0, 65) if lookup_mode == "exact" else np.sort(rng.uniform(0.0, 2.0, 40))
    if ndim == 1:
        m = 13
        f = ca.interpolant("rows", "linear", [g1], rng.standard_normal(g1.size * m), {"lookup_mode": [lookup_mode]})
    else:
        m, g2 = 3, np.linspace(-1.0, 1.0, 7)
        values = rng.standard_normal(g1.size * g2.size * m)
        f = ca.interpolant("map2", "linear", [g1, g2], values, {"lookup_mode": [lookup_mode, "exact"]})
    x = ca.MX.sym("x", ndim)
    expr = ca.Function("at", [x], [f(x)]).expand()
    return ca.Function("tables", [x], [expr(x)]).map(50)


@pytest.mark.parametrize("lookup_mode", ["exact", "binary"])
@pytest.mark.parametrize("ndim", [1, 2])
def test_compiled_interpolation_equals_the_virtual_machine(lookup_mode, ndim, tmp_path):
    """Inside, on the grid points, at both ends and beyond them (linear extrapolation of the end segments)."""
    f = table_function(lookup_mode, ndim)
    rng = np.random.default_rng(5)
    x = np.vstack([np.concatenate([[0.0, 2.0, -0.3, 2.4, 1.0], rng.uniform(-0.2, 2.2, 45)])] * ndim)
    if ndim == 2:
        x[1] = rng.uniform(-1.2, 1.2, 50)
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        f.generate("tables.c", {"with_header": False})
    finally:
        os.chdir(cwd)
    source = (tmp_path / "tables.c").read_text()
    specialised = specialise_source(source)
    assert ("casadi_interpn_1d(res[0]" in specialised) == (ndim == 1)  # only 1-D tables are specialised
    assert "static inline casadi_int casadi_low(" in specialised  # the look-up inlined for every table
    compiled = CompiledFunction(f)
    assert compiled.compiled
    vm = np.asarray(f(x))
    np.testing.assert_allclose(compiled(x)[0], vm, rtol=1e-14, atol=1e-14)


def test_two_threads_calling_one_compiled_function_get_their_own_results():
    """The compiled code runs without the GIL, so each thread needs its own work vectors (a Dask worker with
    several threads runs sweep points this way): every call equals the virtual machine's."""
    xs, ks = ca.SX.sym("x", 8), ca.SX.sym("k")
    step = ca.Function("step", [xs, ks], [xs + 1e-4 * ca.sin(ks * xs[::-1]) * ca.cos(xs)])
    heavy = step.mapaccum("steps", 20000)  # a loop in C; its states pass through the work vector
    x, k = ca.MX.sym("x", 8), ca.MX.sym("k")
    f = ca.Function("heavy", [x, k], [heavy(x, k)[:, -1]])
    compiled = CompiledFunction(f)
    assert compiled.compiled
    rng = np.random.default_rng(3)
    inputs = [(rng.standard_normal(8), float(rng.uniform(0.5, 3.0))) for _ in range(24)]
    expected = [np.asarray(f(x0, k0)).ravel() for x0, k0 in inputs]
    got: dict[int, np.ndarray] = {}

    def calls(first: int) -> None:
        for i in range(first, len(inputs), 2):
            got[i] = compiled(*inputs[i])[0].ravel()

    threads = [threading.Thread(target=calls, args=(first,)) for first in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i, want in enumerate(expected):
        np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=1e-15, err_msg=f"call {i}")


def accumulated_steps(n: int):
    """A step (x[2], s; t, p[3], u[1x2]) -> (x', s', X[2x2], Y[3x2]) and CasADi's mapaccum of n of them (t and u
    per step, p one block for all): the reference of the loop in C."""
    from workbench.codegen import Accumulation

    x, s, t, p, u = ca.MX.sym("x", 2), ca.MX.sym("s"), ca.MX.sym("t"), ca.MX.sym("p", 3), ca.MX.sym("u", 1, 2)
    x1 = ca.vertcat(x[0] + 0.1 * ca.sin(x[1] * p[0]) + u[0], x[1] * p[1] - 0.2 * x[0] * t + u[1])
    s1 = s + ca.sumsqr(x1) * p[2]
    X = ca.horzcat(x, x1)
    Y = ca.vertcat(ca.horzcat(t, t), ca.horzcat(s, s1), u)
    step = ca.Function("step", [x, s, t, p, u], [x1, s1, X, Y], ["x", "s", "t", "p", "u"], ["x1", "s1", "X", "Y"])
    acc = step.mapaccum("steps", n, 2)
    X0, S0, T, P, U = (
        ca.MX.sym("x0", 2),
        ca.MX.sym("s0"),
        ca.MX.sym("T", 1, n),
        ca.MX.sym("P", 3),
        ca.MX.sym("U", 1, 2 * n),
    )
    xn, sn, Xs, Ys = acc(X0, S0, T, P, U)
    run = ca.Function("run_steps", [X0, S0, T, P, U], [xn[:, -1], sn[:, -1], Xs, Ys])
    return run, Accumulation(step, n, 2)


def test_the_loop_in_c_equals_casadi_s_mapaccum():
    """Every output of 37 steps (fed-back states, per-step and shared inputs) as CasADi's virtual machine
    computes them through its nested mapaccum."""
    run, acc = accumulated_steps(37)
    compiled = CompiledFunction(run, accumulate=acc)
    assert compiled.compiled
    rng = np.random.default_rng(7)
    args = [rng.uniform(-1, 1, 2), 0.3, rng.uniform(0, 1, (1, 37)), [0.9, 0.95, 0.01], rng.uniform(-0.1, 0.1, (1, 74))]
    want = [np.asarray(v) for v in run(*args)]
    for got, ref in zip(compiled(*args), want):
        np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("compile", [True, False])
def test_the_loop_sums_what_it_writes_and_a_nan_makes_its_sum_non_finite(compile):
    """call_summed: the outputs as the plain call gives them, and beside them the sum of each listed
    output's values (in C, or by numpy on the virtual machine); a NaN in one step's input shows in the sums
    of the outputs it reaches, and only there."""
    from workbench.codegen import Accumulation
    from workbench.errors import InputError

    run, acc = accumulated_steps(37)
    summing = Accumulation(acc.step, acc.n, acc.n_accum, sums=(2, 3))
    cf = CompiledFunction(run, compile=compile, accumulate=summing)
    assert cf.compiled is compile
    rng = np.random.default_rng(3)
    args = [rng.uniform(-1, 1, 2), 0.3, rng.uniform(0, 1, (1, 37)), [0.9, 0.95, 0.01], rng.uniform(-0.1, 0.1, (1, 74))]
    want = [np.asarray(v) for v in run(*args)]
    out = [np.empty(w.size) for w in want]
    sums = np.full(2, -1.0)
    cf.call_summed(*args, out=out, sums=sums)
    for got, ref in zip(out, want):
        np.testing.assert_allclose(got, ref.reshape(-1, order="F"), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(sums, [want[2].sum(), want[3].sum()], rtol=1e-12)
    args[4] = args[4].copy()
    args[4][0, 51] = np.nan  # step 25's first input: Y of step 25 and X from step 25 on
    cf.call_summed(*args, out=out, sums=sums)
    assert np.isnan(sums).all()
    args[4][0, 51] = 0.0
    args[3] = [0.9, 0.95, np.nan]  # p[2] reaches s' (in Y), not x' (in X)
    cf.call_summed(*args, out=out, sums=sums)
    assert np.isfinite(sums[0]) and np.isnan(sums[1])
    with pytest.raises(InputError, match="sums"):
        cf.call_summed(*args, out=out, sums=np.zeros(3))
    with pytest.raises(InputError, match="sums no outputs"):
        CompiledFunction(run, compile=compile, accumulate=acc).call_summed(*args, out=out, sums=np.zeros(2))


def test_a_loop_over_a_function_of_another_layout_is_refused():
    from workbench.codegen import Accumulation, accumulation_source
    from workbench.errors import WorkbenchError

    run, acc = accumulated_steps(5)
    with pytest.raises(WorkbenchError, match="not 6 accumulated steps"):
        accumulation_source("run_steps", Accumulation(acc.step, 6, 2), run)
    with pytest.raises(WorkbenchError, match="fed-back values"):
        accumulation_source("run_steps", Accumulation(acc.step, 5, 3), run)
    with pytest.raises(WorkbenchError, match=r"sums \[1\] must name distinct per-step outputs, each in 2\.\.3"):
        accumulation_source("run_steps", Accumulation(acc.step, 5, 2, sums=(1,)), run)  # a fed-back output
    with pytest.raises(WorkbenchError, match=r"sums \[2, 2\]"):
        accumulation_source("run_steps", Accumulation(acc.step, 5, 2, sums=(2, 2)), run)
    with pytest.raises(WorkbenchError, match=r"sums \[4\]"):
        accumulation_source("run_steps", Accumulation(acc.step, 5, 2, sums=(4,)), run)
