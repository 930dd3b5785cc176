"""FMI 2.0 Co-Simulation FMUs: FMPy runs them, and they give the workbench's own fixed-step run."""

import numpy as np
import pytest
from builders import two_inertia_shaft

from workbench import InputError, simulate
from workbench.fmu import PARAMETER_SUFFIX, export_fmu
from workbench.solvers import RK4

fmpy = pytest.importorskip("fmpy")


def two_inertia():
    """The shared two-inertia drivetrain (tests/builders.py)."""
    return two_inertia_shaft()


def test_an_fmu_run_by_fmpy_is_the_workbench_run(tmp_path):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    system, fs, solver = two_inertia(), 2000.0, RK4(max_step=1e-4)
    path = export_fmu(system, tmp_path, name="two_inertia", fs=fs, solver=solver, t_end=0.5)
    assert [p.name for p in tmp_path.iterdir()] == ["two_inertia.fmu"]
    assert validate_fmu(str(path)) == []
    t_in = np.arange(1001) / fs
    torque = np.sin(40.0 * t_in) + (t_in > 0.1)
    signal = np.array(list(zip(t_in, torque)), dtype=[("time", float), ("motor.torque_ref", float)])
    out = simulate_fmu(
        str(path),
        stop_time=0.5,
        output_interval=1 / fs,
        input=signal,
        output=["l.speed", "shaft.torque"],
        start_values={"l.J": 0.03},
    )
    # the workbench: the input held on (t_k-1, t_k] from its value at t_k-1, as FMPy sets it before each step
    ref = simulate(
        system,
        0.5,
        fs,
        solver=solver,
        params={"l.J": 0.03},
        inputs={"motor.torque_ref": lambda t: np.sin(40.0 * t) + (t > 0.1)},
    )
    for ch in ("l.speed", "shaft.torque"):
        np.testing.assert_allclose(out[ch], ref[ch], rtol=0, atol=1e-9 * np.ptp(ref[ch]))


def test_the_same_fmu_as_model_exchange_gives_the_ode_to_fmpys_integrator(tmp_path):
    from fmpy import simulate_fmu

    system, fs = two_inertia(), 2000.0
    path = export_fmu(system, tmp_path, name="two_inertia", fs=fs, solver=RK4(max_step=1e-4), t_end=0.5)
    t_in = np.arange(1001) / fs
    signal = np.array(list(zip(t_in, np.ones_like(t_in))), dtype=[("time", float), ("motor.torque_ref", float)])
    out = simulate_fmu(
        str(path),
        fmi_type="ModelExchange",
        stop_time=0.5,
        output_interval=1 / fs,
        input=signal,
        output=["l.speed", "shaft.torque"],
        relative_tolerance=1e-10,
    )
    ref = simulate(system, 0.5, fs, solver="idas", rtol=1e-11, atol=1e-11, inputs={"motor.torque_ref": 1.0})
    for ch in ("l.speed", "shaft.torque"):  # an independent integrator (FMPy's CVODE) on the FMU's derivatives
        np.testing.assert_allclose(out[ch], ref[ch], rtol=0, atol=1e-4 * np.ptp(ref[ch]))


def test_what_an_fmu_cannot_hold_is_refused(tmp_path):
    with pytest.raises(InputError, match="RK4"):
        export_fmu(two_inertia(), tmp_path, name="x", fs=1000.0, solver="idas")
    with pytest.raises(InputError, match="model identifier"):
        export_fmu(two_inertia(), tmp_path, name="two inertia", fs=1000.0, solver=RK4())
    assert PARAMETER_SUFFIX.strip()
