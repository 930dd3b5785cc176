"""Compiled fixed-step RK4 against analytic solutions and the adaptive IDAS reference."""

import math

import numpy as np
import pytest

from workbench import RK4, Block, Equations, InputError, SolverError, System, Variable, simulate
from workbench.codegen import CompiledFunction
from workbench.components.mechanics import Inertia, TorqueActuator


class Oscillator(Block):
    """x'' + w² x = 0 with w = 2π · 500 Hz."""

    def states(self):
        return [Variable("x", "m", 1.0), Variable("v", "m/s", 0.0, 3000.0)]

    def equations(self, s):
        w = 2 * math.pi * 500.0
        return Equations(ode={"x": s.x["v"], "v": -(w**2) * s.x["x"]})


@pytest.mark.parametrize("compile_", [True, False])
def test_oscillator_against_the_analytic_solution(compile_):
    r = simulate(System([Oscillator("o")]), 0.02, 80e3, solver=RK4(substeps=2, chunk=300, compile=compile_))
    np.testing.assert_allclose(r["o.x"], np.cos(2 * math.pi * 500.0 * r.t), atol=1e-6)
    assert r.meta["solver"]["solver"] == "rk4" and r.meta["stats"]["compiled"] is compile_
    assert r.meta["solver"]["step_s"] == pytest.approx(1 / 160e3)


def test_inputs_are_held_per_sample_like_simulate():
    J, fs = 2.0, 50.0
    torque = lambda t: np.sin(7.0 * t) + (t > 0.3)  # noqa: E731
    sys_ = System(
        [Inertia("body", J, angle_scale=1.0, speed_scale=1.0), TorqueActuator("m")],
        [("m.flange", "body.flange")],
        external=["m.torque_ref"],
    )
    a = simulate(sys_, 1.0, fs, inputs={"m.torque_ref": torque}, solver=RK4(substeps=1, chunk=7))
    b = simulate(sys_, 1.0, fs, inputs={"m.torque_ref": torque}, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(a["body.speed"], b["body.speed"], atol=1e-9)


def test_compiled_equals_virtual_machine():
    import casadi as ca

    x = ca.MX.sym("x", 3, 4)
    p = ca.MX.sym("p")
    f = ca.Function("f_test", [x, p], [ca.sin(x) * p, ca.sum2(x)])
    a, b = CompiledFunction(f), CompiledFunction(f, compile=False)
    X = np.random.default_rng(0).normal(size=(3, 4))
    for u, v in zip(a(X, 0.7), b(X, 0.7)):
        np.testing.assert_allclose(u, v, rtol=1e-14)
    with pytest.raises(InputError, match="expected 12 numbers"):
        a(np.zeros(5), 1.0)


def test_divergence_is_reported_with_the_partial_result():
    class Unstable(Block):
        def states(self):
            return [Variable("x", "1", 1.0)]

        def equations(self, s):
            return Equations(ode={"x": s.x["x"] ** 3})

    with pytest.raises(SolverError, match="non-finite") as e:
        simulate(System([Unstable("u")]), 2.0, 100.0, solver=RK4(chunk=10, compile=False))
    assert 0.4 < e.value.t_reached < 0.6  # x = 1/sqrt(1 - 2t) escapes at t = 0.5 s
    assert e.value.partial.t[-1] == pytest.approx(e.value.t_reached)


def test_the_steps_continuous_extension_is_exact_for_a_quadratic_rate():
    """For dx/dt = f(t) the extension is a quadrature of f on the stage times: exact up to degree 2 (a cubic
    x), not for a cubic rate; at theta = 1 it is the step itself."""
    from workbench.solvers.fixed_step import rk4_dense, rk4_stages

    h, t0, x0 = 0.3, 0.7, 1.25
    for rate, exact, is_exact in (
        (lambda t: 2.0 - 3.0 * t + 1.5 * t**2, lambda t: 2.0 * t - 1.5 * t**2 + 0.5 * t**3, True),
        (lambda t: t**3, lambda t: t**4 / 4, False),
    ):
        x1, stages = rk4_stages(lambda t, x, f=rate: f(t), t0, x0, h, rate(t0))
        for theta in (0.2, 0.5, 0.9):
            got = rk4_dense(x0, h, stages, theta)
            want = x0 + exact(t0 + theta * h) - exact(t0)
            assert (abs(got - want) < 1e-14) == is_exact, (theta, got, want)
        assert abs(rk4_dense(x0, h, stages, 1.0) - x1) < 1e-15
