"""Sampled digital control: the compiled fast path against a closed-form recursion and the slow reference loop."""

import casadi as ca
import numpy as np
import pytest

from workbench import CVODES, IDAS, RK4, InputError, Sampled, SolverError, System, simulate
from workbench.block import Block, Equations, Port
from workbench.components.mechanics import Inertia, TorqueActuator
from workbench.control.pi import SpeedPI
from workbench.control.sample_hold import SampleHold, hold_connections

J, KP, KI, W_REF, FS, FC = 0.05, 0.4, 8.0, 100.0, 8000.0, 1000.0


def speed_loop(*extra):
    """A digital PI speed loop on an inertia (and the blocks ``extra``, unconnected), its reference external."""
    blocks = [
        *extra,
        Inertia("body", J, angle_scale=10.0, speed_scale=100.0),
        SpeedPI("ctrl", KP, KI, torque_max=1e3, digital=True),
        SampleHold("hold", "N m"),
        TorqueActuator("motor"),
    ]
    conns = [("body.speed", "ctrl.speed"), ("motor.flange", "body.flange")] + hold_connections(
        "ctrl.torque", "hold", "motor.torque_ref"
    )
    return System(blocks, conns, external=["ctrl.reference"])


def recursion(n_periods, delay):
    """Exact sampled loop: w_{k+1} = w_k + Ts T_applied / J, PI with forward-Euler integrator, one-sample delay."""
    Ts = 1.0 / FC
    w, I, pending, out = 0.0, 0.0, 0.0, [0.0]
    for _ in range(n_periods):
        e = W_REF - w
        cmd = KP * e + I
        I += Ts * KI * e
        applied = pending if delay else cmd
        w += Ts * applied / J
        pending = cmd
        out.append(w)
    return np.array(out)


@pytest.mark.parametrize("delay", [1, 0])
def test_fast_path_matches_the_exact_recursion(delay):
    r = simulate(
        speed_loop(),
        0.05,
        FS,
        solver=Sampled(rate=FC, delay=delay, inner=RK4(substeps=1), periods_per_call=16),
        inputs={"ctrl.reference": W_REF},
    )
    w = r["body.speed"][:: int(FS / FC)]
    np.testing.assert_allclose(w, recursion(50, delay), rtol=1e-10, atol=1e-9)
    # between samples the torque is held
    held = r["hold.value"][1:].reshape(-1, int(FS / FC))
    assert np.all(np.ptp(held, axis=1) == 0.0)


@pytest.mark.parametrize("inner", [CVODES(rtol=1e-12, atol=1e-12), IDAS(rtol=1e-12, atol=1e-12)])
def test_fast_path_agrees_with_the_slow_reference_loop(inner):
    fast = simulate(
        speed_loop(),
        0.1,
        FS,
        solver=Sampled(rate=FC, inner=RK4(substeps=2), periods_per_call=32),
        inputs={"ctrl.reference": W_REF},
    )
    slow = simulate(speed_loop(), 0.1, FS, solver=Sampled(rate=FC, inner=inner), inputs={"ctrl.reference": W_REF})
    assert slow.meta["solver"]["inner"]["solver"] == inner.name  # the reference uses the integrator it was given
    for ch in ("body.speed", "body.angle", "ctrl.integral", "hold.value"):
        np.testing.assert_allclose(fast[ch], slow[ch], rtol=1e-8, atol=1e-8, err_msg=ch)


def test_bad_rates_and_systems():
    sys_ = speed_loop()
    with pytest.raises(InputError, match="whole multiple of the control rate") as e:
        simulate(sys_, 0.01, 80e3, solver=Sampled(rate=15e3))
    assert e.value.field == "fs"
    with pytest.raises(InputError) as e:
        simulate(sys_, 0.0105, 8e3, solver=Sampled(rate=1e3))
    assert e.value.field == "t_end"
    with pytest.raises(InputError) as e:
        Sampled(rate=1e3, delay=2)
    assert e.value.field == "delay"
    with pytest.raises(InputError, match="SampleHold"):
        simulate(System([Inertia("b", 1.0)]), 0.01, 8e3, solver=Sampled(rate=1e3))
    with pytest.raises(InputError, match="integrates a continuous system"):
        simulate(sys_, 0.01, 8e3, solver="idas")


def test_a_digital_signal_that_bypasses_the_holds_is_refused():
    """A digital controller wired straight to the plant would act continuously within each period."""
    blocks = [
        Inertia("body", J, angle_scale=10.0, speed_scale=100.0),
        SpeedPI("ctrl", KP, KI, torque_max=1e3, digital=True),
        SampleHold("hold", "N m"),
        TorqueActuator("motor"),
        TorqueActuator("other"),
    ]
    conns = [("body.speed", "ctrl.speed"), ("motor.flange", "body.flange"), ("other.flange", "body.flange")]
    conns += hold_connections("ctrl.torque", "hold", "motor.torque_ref") + [("ctrl.torque", "other.torque_ref")]
    sys_ = System(blocks, conns, external=["ctrl.reference"])
    with pytest.raises(InputError) as e:
        simulate(sys_, 0.01, 8e3, solver=Sampled(rate=1e3))
    assert e.value.field == "ctrl.torque -> other.torque_ref" and "without a hold" in str(e.value)
    # the hold's own pass-through output (its command before the hold) is on the digital side too
    conns[-1] = ("hold.sampled", "other.torque_ref")
    with pytest.raises(InputError, match="without a hold"):
        simulate(System(blocks, conns, external=["ctrl.reference"]), 0.01, 8e3, solver=Sampled(rate=1e3))


def test_an_inner_chunk_does_not_apply_and_is_refused():
    with pytest.raises(InputError) as e:
        Sampled(rate=1e3, inner=RK4(chunk=3))
    assert e.value.field == "inner.chunk"
    with pytest.raises(InputError) as e:
        Sampled(rate=1e3, inner=CVODES(chunk=10))
    assert e.value.field == "inner.chunk"


# ------------------------------------------------------------------------------------------ dense output
def two_inertia_loop():
    """A speed loop on a motor inertia that drives a load through a shaft (a 200 Hz mode), its reference a
    ramp block: a sampled system without external inputs."""
    from workbench.components.mechanics import SpringDamper
    from workbench.control.references import SpeedRamp

    j1, j2 = 0.02, 0.05
    c = (2 * np.pi * 200.0) ** 2 / (1 / j1 + 1 / j2)
    blocks = [
        Inertia("motor", j1, angle_scale=10.0, speed_scale=100.0),
        SpringDamper("shaft", c, 2.0),
        Inertia("load", j2, angle_scale=10.0, speed_scale=100.0),
        SpeedRamp("ref", 4000.0, W_REF),
        SpeedPI("ctrl", 2.0, 40.0, torque_max=1e3, digital=True),
        SampleHold("hold", "N m"),
        TorqueActuator("drive"),
    ]
    conns = [
        ("ref.speed", "ctrl.reference"),
        ("motor.speed", "ctrl.speed"),
        ("drive.flange", "motor.flange"),
        ("motor.flange", "shaft.a"),
        ("shaft.b", "load.flange"),
    ] + hold_connections("ctrl.torque", "hold", "drive.torque_ref")
    return System(blocks, conns)


def test_dense_output_converges_at_fourth_order_to_the_reference_loop():
    """Steps per control period independent of the 8 outputs per period: against the tight CVODES loop the
    error at every output (all but the period's last between steps) falls about 16-fold when h halves."""
    sys_, t_end, fs = two_inertia_loop(), 0.05, 8 * FC
    ref = simulate(sys_, t_end, fs, solver=Sampled(rate=FC, inner=CVODES(rtol=1e-12, atol=1e-12)))
    errors = {}
    for steps in (3, 6):
        run = simulate(
            sys_, t_end, fs, solver=Sampled(rate=FC, inner=RK4(max_step=1 / (FC * steps), dense_output=True))
        )
        assert run.meta["solver"]["inner"]["steps_per_period"] == steps
        assert run.meta["stats"]["steps"] == steps * 50
        errors[steps] = max(float(np.max(np.abs(run[ch] - ref[ch]))) for ch in ("shaft.torque", "load.speed"))
    scale = float(np.max(np.abs(ref["shaft.torque"])))
    assert errors[3] < 1e-3 * scale
    assert errors[3] / errors[6] > 10.0, errors  # fourth order: 16; a wrong extension gives 2 to 8


def test_dense_output_where_it_does_not_apply_is_refused():
    with pytest.raises(InputError) as e:
        RK4(substeps=2, dense_output=True)
    assert e.value.field == "substeps"
    with pytest.raises(InputError) as e:
        simulate(System([Inertia("b", 1.0)]), 0.01, 1e3, solver=RK4(dense_output=True))
    assert e.value.field == "dense_output" and "sampled run" in e.value.message
    with pytest.raises(InputError) as e:  # the speed loop's reference is an external input
        simulate(speed_loop(), 0.01, FS, solver=Sampled(rate=FC, inner=RK4(max_step=3e-4, dense_output=True)),
                 inputs={"ctrl.reference": W_REF})  # fmt: skip
    assert e.value.field == "inner.dense_output" and "ctrl.reference" in e.value.message


# ------------------------------------------------------------------------------------------ NaN checks
class OutputOnly(Block):
    """No state; outputs dry = sqrt(0.0305 - t) (NaN from the first sample after t = 0.0305 s, while every
    state of the loop stays finite) and big = 1e308 twice (finite values whose sum overflows)."""

    def outputs(self):
        return [Port("dry", "1"), Port("big", "1"), Port("big2", "1")]

    def equations(self, s):
        return Equations(out={"dry": ca.sqrt(0.0305 - s.t), "big": 1e308 + 0 * s.t, "big2": 1e308 + 0 * s.t})


def test_the_compiled_loop_finds_a_nan_in_an_output_alone_and_keeps_finite_outputs_whose_sum_overflows():
    """The compiled sampled loop proves a block finite by sums made in C; where a sum is not finite the values
    are looked at: the first NaN of an output whose inputs and states are finite is an error naming channel
    and time, the rows before it kept; 1e308 + 1e308 (an overflowing sum of finite values) is no failure."""
    solver = Sampled(rate=FC, periods_per_call=16)
    with pytest.raises(SolverError) as e:
        simulate(speed_loop(OutputOnly("o")), 0.05, FS, solver=solver, inputs={"ctrl.reference": W_REF})
    assert "output 'o.dry' is not finite" in str(e.value) and "t = 0.030625 s" in str(e.value)
    part = e.value.partial
    assert part.t[-1] == pytest.approx(0.0305) and np.all(np.isfinite(part["o.dry"]))
    assert np.all(part["o.big"] == 1e308) and np.all(np.isfinite(part["body.speed"]))
    np.testing.assert_allclose(part["o.dry"], np.sqrt(0.0305 - part.t), rtol=1e-12, atol=1e-15)
    ok = simulate(speed_loop(OutputOnly("o")), 0.03, FS, solver=solver, inputs={"ctrl.reference": W_REF})
    assert ok.meta["stats"]["compiled"] is True and np.all(ok["o.big2"] == 1e308)
