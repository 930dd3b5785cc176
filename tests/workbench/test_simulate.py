"""Transient runs against analytic solutions; solver options, inputs, failures, results files."""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.io

from workbench import (
    CVODES,
    IDAS,
    RK4,
    Block,
    Equations,
    InputError,
    Port,
    Results,
    SolverError,
    System,
    Variable,
    simulate,
)
from workbench.components.mechanics import Inertia, TorqueActuator
from workbench.solvers import STATS_KEYS, solver_options


def free_inertia(J=0.5):
    """A body driven by the external torque ``body.torque`` (the actuator's command)."""
    return System(
        [Inertia("body", J, angle_scale=1.0, speed_scale=1.0), TorqueActuator("motor")],
        [("motor.flange", "body.flange")],
        external=["motor.torque_ref"],
        name="free",
    )


TORQUE = "motor.torque_ref"


@pytest.mark.parametrize("solver", ["idas", "cvodes", "rk4"])
def test_free_inertia_under_constant_torque(solver):
    J, T = 0.5, 2.0
    opts = {"rtol": 1e-10, "atol": 1e-10} if solver != "rk4" else {}
    res = simulate(free_inertia(J), 2.0, 1000.0, inputs={TORQUE: T}, solver=solver, **opts)
    t = res.t
    np.testing.assert_allclose(res["body.speed"], T * t / J, rtol=0, atol=1e-7)
    np.testing.assert_allclose(res["body.angle"], T * t**2 / (2 * J), rtol=0, atol=1e-6)
    assert res.units["body.speed"] == "rad/s"


def test_parameters_are_symbolic_no_rebuild():
    sys_ = free_inertia()
    r1 = simulate(sys_, 1.0, 100.0, inputs={TORQUE: 1.0})
    built = sys_.cached_keys()
    r2 = simulate(sys_, 1.0, 100.0, inputs={TORQUE: 1.0}, params={"body.J": 0.25})
    assert sys_.cached_keys() == built  # nothing new was built for the second run
    assert r1["body.speed"][-1] == pytest.approx(2.0, rel=1e-8)
    assert r2["body.speed"][-1] == pytest.approx(4.0, rel=1e-8)
    assert r2.meta["parameters"]["body.J"] == {"value": 0.25, "unit": "kg m^2"}


def test_piecewise_constant_input_is_zero_order_hold():
    """The value at sample k holds on (t_{k-1}, t_k]: speed is the running sum of T dt / J."""
    J, fs = 2.0, 50.0
    torque = lambda t: np.sin(7.0 * t) + (t > 0.3)  # noqa: E731
    res = simulate(free_inertia(J), 1.0, fs, inputs={TORQUE: torque}, rtol=1e-10, atol=1e-10, chunk=7)
    t_left = np.concatenate([[0.0], res.t[:-1]])
    expected = np.concatenate([[0.0], np.cumsum(torque(t_left)[1:] / fs / J)])
    np.testing.assert_allclose(res["body.speed"], expected, atol=1e-7)
    np.testing.assert_allclose(res[TORQUE][1:], torque(t_left)[1:])
    fixed = simulate(free_inertia(J), 1.0, fs, inputs={TORQUE: torque}, solver="rk4", chunk=7)  # the same hold
    np.testing.assert_allclose(fixed["body.speed"], expected, atol=1e-9)


def test_progress_callback_reaches_the_end():
    seen = []
    simulate(free_inertia(), 0.5, 1000.0, chunk=100, progress=lambda t, te: seen.append((t, te)))
    assert [round(t, 9) for t, _ in seen] == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert all(te == 0.5 for _, te in seen)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"t_end": 0.0}, "t_end"),
        ({"t_end": -1.0}, "t_end"),
        ({"t_end": math.inf}, "t_end"),
        ({"fs": 0.0}, "fs"),
        ({"fs": -5.0}, "fs"),
        ({"fs": 3.3}, "fs"),
    ],
)
def test_bad_grid_is_an_error(kwargs, field):
    args = {"t_end": 1.0, "fs": 100.0} | kwargs
    with pytest.raises(InputError) as e:
        simulate(free_inertia(), args["t_end"], args["fs"])
    assert e.value.field == field


def test_bad_options_and_names():
    with pytest.raises(InputError, match="unknown solver 'rk45'; valid solvers are: idas, cvodes, rk4, sampled") as e:
        simulate(free_inertia(), 1.0, 10.0, solver="rk45")
    assert e.value.field == "solver"
    with pytest.raises(InputError) as e:
        IDAS(rtol=0.0)
    assert e.value.field == "rtol"
    with pytest.raises(InputError, match="unknown input 'motor.torq'.*motor.torque_ref"):
        simulate(free_inertia(), 1.0, 10.0, inputs={"motor.torq": 1.0})
    with pytest.raises(InputError, match="unknown state"):
        simulate(free_inertia(), 1.0, 10.0, x0={"body.sped": 1.0})
    with pytest.raises(InputError, match="NaN"):
        simulate(free_inertia(), 1.0, 10.0, inputs={TORQUE: math.nan})


def test_an_option_a_backend_does_not_take_is_an_error():
    with pytest.raises(
        InputError, match="option 'rtol' does not apply to solver 'rk4'; its options are: max_step"
    ) as e:
        simulate(free_inertia(), 1.0, 10.0, solver="rk4", rtol=1e-8)
    assert e.value.field == "rtol"
    with pytest.raises(InputError, match="option 'max_step_size' does not apply to solver 'idas'"):
        solver_options("idas", max_step_size=1e-3)
    with pytest.raises(InputError, match="not both"):
        simulate(free_inertia(), 1.0, 10.0, solver=CVODES(), rtol=1e-8)
    from workbench.control.sample_hold import SampleHold

    with pytest.raises(InputError, match="integrates a continuous system, but the system has .* sample-and-holds"):
        simulate(System([SampleHold("h", "V")], external=["h.command"]), 1.0, 10.0)
    with pytest.raises(InputError, match="no SampleHold"):
        simulate(free_inertia(), 1.0, 10.0, solver="sampled", rate=10.0)


@pytest.mark.parametrize("solver", [IDAS(), CVODES(), RK4()])
def test_every_backend_gives_the_same_result_layout(solver):
    res = simulate(free_inertia(), 0.1, 100.0, solver=solver, inputs={TORQUE: 1.0}, channels=["body.kinetic_energy"])
    assert set(STATS_KEYS) <= set(res.meta["stats"]) and res.meta["stats"]["output_samples"] == 11
    assert res.meta["solver"]["solver"] == solver.name
    assert set(res.channels) == {"body.angle", "body.speed", "body.kinetic_energy", TORQUE}


class BlowUp(Block):
    """dx/dt = x², x(0) = 1: x = 1/(1 − t) escapes to infinity at t = 1 s."""

    def states(self):
        return [Variable("x", "1", 1.0)]

    def equations(self, s):
        return Equations(ode={"x": s.x["x"] ** 2})


def test_solver_failure_says_when_and_keeps_the_partial_result():
    with pytest.raises(SolverError) as e:
        simulate(System([BlowUp("b")]), 2.0, 100.0, chunk=10)
    err = e.value
    # x = 1/(1 - t) blows up at t = 1: the failing chunk is retried in shorter ones, so every sample before the
    # blow-up is kept, not only those of the chunks before it
    assert err.t_reached == pytest.approx(0.99)
    assert "between t = 0.99 s and 1 s" in str(err) and "kept up to t = 0.99" in str(err)
    part = err.partial
    assert part.t[-1] == pytest.approx(err.t_reached)
    early = part.t <= 0.9  # (near the singularity the global error grows as x²; the solver's tolerance is local)
    np.testing.assert_allclose(part["b.x"][early], 1.0 / (1.0 - part.t[early]), rtol=1e-4)
    np.testing.assert_allclose(part["b.x"], 1.0 / (1.0 - part.t), rtol=2e-3)
    assert "IDASolve returned" in str(err)  # the solver's own verdict is passed on
    assert "failed" in part.meta


class RunsDry(Block):
    """dx/dt = -1, x(0) = 1.005, output y = sqrt(x): y is NaN from the first sample after t = 1.005 s."""

    def states(self):
        return [Variable("x", "1", 1.005)]

    def outputs(self):
        return [Port("y", "1")]

    def equations(self, s):
        return Equations(ode={"x": -1.0}, out={"y": ca.sqrt(s.x["x"])})


@pytest.mark.parametrize("solver", ["rk4", "cvodes"])
def test_a_non_finite_output_is_an_error_naming_channel_and_time(solver):
    with pytest.raises(SolverError) as e:
        simulate(System([RunsDry("d")]), 2.0, 100.0, solver=solver)
    err = e.value
    assert "output 'd.y' is not finite" in str(err) and "t = 1.01 s" in str(err)
    part = err.partial
    assert part.t[-1] == pytest.approx(1.0) and np.all(np.isfinite(part["d.y"]))
    np.testing.assert_allclose(part["d.y"], np.sqrt(1.005 - part.t), atol=1e-6)


class Huge(Block):
    """Outputs a = b = 1e308 (their sum overflows: finite values), c = 0 until t = 1 s, then +inf."""

    def states(self):
        return [Variable("x", "1", 0.0)]

    def outputs(self):
        return [Port("a", "1"), Port("b", "1"), Port("c", "1")]

    def equations(self, s):
        big = 1e308 + 0 * s.x["x"]
        return Equations(ode={"x": 0.0}, out={"a": big, "b": big, "c": ca.if_else(s.t > 1.0, ca.inf, 0.0)})


@pytest.mark.parametrize("solver", ["rk4", "cvodes"])
def test_finite_outputs_whose_sum_overflows_are_kept_and_an_infinity_is_found(solver):
    """The record checks a block's sum first (a NaN or an infinity anywhere makes it non-finite), then every
    value: an overflowing sum of finite values is no failure, the first infinite value still is."""
    with pytest.raises(SolverError) as e:
        simulate(System([Huge("h")]), 2.0, 100.0, solver=solver)
    assert "output 'h.c' is not finite" in str(e.value) and "t = 1.01 s" in str(e.value)
    part = e.value.partial
    assert part.t[-1] == pytest.approx(1.0) and np.all(part["h.a"] == 1e308) and np.all(part["h.c"] == 0.0)


def test_a_non_finite_output_may_be_kept_with_a_warning():
    with pytest.warns(UserWarning, match="'d.y' is not finite"):
        res = simulate(System([RunsDry("d")]), 2.0, 100.0, solver="rk4", nonfinite="warn")
    assert res.meta["nonfinite"] == {"first_channel": "d.y", "first_time_s": pytest.approx(1.01)}
    assert len(res.t) == 201 and np.isnan(res["d.y"][-1])
    with pytest.raises(InputError, match="nonfinite"):
        simulate(System([RunsDry("d")]), 1.0, 100.0, nonfinite="ignore")


def test_results_round_trip_hdf5_mat_csv(tmp_path):
    res = simulate(free_inertia(), 0.2, 100.0, inputs={TORQUE: 1.5}, meta={"problem": "unit-test"})
    path = res.save(tmp_path / "r.h5", group="ideal")
    res.save(path, group="other")
    back = Results.load(path, group="ideal")
    assert back.channels == res.channels
    np.testing.assert_array_equal(back["body.speed"], res["body.speed"])
    assert back.units == res.units and back.meta["problem"] == "unit-test"
    assert back.meta["versions"]["casadi"] == ca.__version__
    with pytest.raises(InputError, match="unknown result group"):
        Results.load(path, group="dynamic")
    with pytest.raises(InputError, match="holds several runs; pass group= one of: ideal, other"):
        Results.load(path)
    single = res.save(tmp_path / "one.h5", group="ideal")  # as the CLI writes a one-case run
    np.testing.assert_array_equal(Results.load(single)["body.speed"], res["body.speed"])
    m = scipy.io.loadmat(res.to_mat(tmp_path / "r.mat"))
    np.testing.assert_allclose(m["body_speed"].ravel(), res["body.speed"])
    csv = np.loadtxt(res.to_csv(tmp_path / "r.csv", ["body.speed"]), delimiter=",", skiprows=1)
    np.testing.assert_allclose(csv[:, 1], res["body.speed"])
    with pytest.raises(InputError, match="unknown channel"):
        res["body.sped"]
    with pytest.raises(InputError, match="outside the result"):
        res.at("body.speed", 1.0)
