"""Identification of the mesh damping factor D from a carrier-torque free decay (linearize.identification).

The record is made by the workbench (carrier-held planetary, constant mesh
stiffness, zero backlash, D = 0.05 on all meshes) with 2 % Gaussian noise;
a real measured record is the intended input of the fit.
"""

import math

import numpy as np
import pytest
from builders import J_RING, J_SUN, flat_table, planetary

from linearize.identification import FitError, fit_parameters, load_record
from workbench import IDAS, InputError, simulate
from workbench.components.mechanics import Inertia

D_TRUE, FS, T_END, NOISE = 0.05, 20000.0, 0.03, 0.02
X0 = {"gear.sp1.deflection": 1e-6}


@pytest.fixture(scope="module")
def decay(tmp_path_factory):
    """System, mesh names and the noisy free-decay record written to CSV and read back."""
    c = 5.0e7
    sys_, gear = planetary(
        Inertia("sun", J_SUN, angle_scale=1.0, speed_scale=1.0),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=1.0),
        table_sp=flat_table(c),
        table_rp=flat_table(c),
        D=D_TRUE,
        backlash=0.0,
        energy_outputs=False,
    )
    r = simulate(sys_, T_END, FS, x0=X0, solver=IDAS(rtol=1e-9, atol=1e-10))
    y = r["carrier.torque"]
    rms = float(np.sqrt(np.mean(y**2)))
    r.data["carrier.torque"] = y + NOISE * rms * np.random.default_rng(7).standard_normal(y.size)
    path = r.to_csv(tmp_path_factory.mktemp("record") / "decay.csv", ["carrier.torque", "ring.speed"])
    t, x = load_record(path, "carrier.torque")
    return sys_, [f"{m}.D" for m in gear.meshes], t, x, path, rms


def test_fit_recovers_the_mesh_damping(decay):
    sys_, names, t, x, _, rms = decay
    assert t.size == round(T_END * FS) + 1 and rms > 0.1  # N m
    fit = fit_parameters(sys_, t, x, "carrier.torque", {"D": (0.02, 1e-4, 1.0, names)}, x0=X0)
    assert fit.success and fit.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert fit.values["D"] == pytest.approx(D_TRUE, rel=0.05)
    assert set(fit.parameters) == set(names) and len(set(fit.parameters.values())) == 1
    # residual at the noise floor: about the 2 % noise, not more
    assert fit.relative_residual == pytest.approx(NOISE, rel=0.2)
    assert fit.at_bound == [] and fit.iterations < 50 and fit.solve_time < 20.0
    print(
        f"\nD true {D_TRUE}, fitted {fit.values['D']:.5f} ({100 * (fit.values['D'] / D_TRUE - 1):+.2f} %), "
        f"noise {100 * NOISE:g} % of RMS {rms:.3g} N m, residual RMS {fit.residual_rms:.4g} N m "
        f"({100 * fit.relative_residual:.2f} %), {fit.iterations} iterations, {fit.solve_time:.2f} s, {fit.status}"
    )


def test_tie_argument_is_the_same_as_a_names_list(decay):
    sys_, names, t, x, _, _ = decay
    fit = fit_parameters(sys_, t, x, "carrier.torque", {"D_mesh": (0.1, 1e-4, 1.0)}, tie={"D_mesh": names}, x0=X0)
    assert fit.values["D_mesh"] == pytest.approx(D_TRUE, rel=0.05)


def test_load_record_from_hdf5_group(decay, tmp_path):
    pytest.importorskip("h5py")
    from workbench.results import Results

    _, _, t, x, _, _ = decay
    path = tmp_path / "runs.h5"
    Results(t, {"carrier.torque": x}, {"carrier.torque": "N m"}).save(path, group="bench")
    t2, x2 = load_record(f"{path}::bench", "carrier.torque")
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(x2, x)
    t3, _ = load_record(path, "carrier.torque", group="bench")
    np.testing.assert_array_equal(t3, t)


def test_bad_records(decay, tmp_path):
    sys_, names, t, x, path, _ = decay
    with pytest.raises(InputError) as e:
        load_record(path, "carrier.torq")
    assert e.value.field == "carrier.torq" and "carrier.torque" in str(e.value) and "ring.speed" in str(e.value)

    bad = tmp_path / "jitter.csv"
    tj = t.copy()
    tj[100] += 0.3 / FS  # one late sample
    np.savetxt(bad, np.column_stack([tj, x]), delimiter=",", header="t [s],carrier.torque [N m]", comments="")
    with pytest.raises(InputError, match="not uniform") as e:
        load_record(bad, "carrier.torque")
    assert e.value.field == "t"
    back = tmp_path / "back.csv"
    tb = t.copy()
    tb[[10, 11]] = tb[[11, 10]]
    np.savetxt(back, np.column_stack([tb, x]), delimiter=",", header="t [s],carrier.torque [N m]", comments="")
    with pytest.raises(InputError, match="not strictly increasing"):
        load_record(back, "carrier.torque")
    nan = tmp_path / "nan.csv"
    xn = x.copy()
    xn[5] = math.nan
    np.savetxt(nan, np.column_stack([t, xn]), delimiter=",", header="t [s],carrier.torque [N m]", comments="")
    with pytest.raises(InputError, match="NaN") as e:
        load_record(nan, "carrier.torque")
    assert e.value.field == "carrier.torque"

    spec = {"D": (0.02, 1e-4, 1.0, names)}
    with pytest.raises(InputError) as e:
        fit_parameters(sys_, tj, x, "carrier.torque", spec, x0=X0)
    assert e.value.field == "record_t"
    with pytest.raises(InputError) as e:
        fit_parameters(sys_, t, x, "carrier.torq", spec, x0=X0)
    assert e.value.field == "carrier.torq"
    with pytest.raises(InputError) as e:
        fit_parameters(sys_, t, x[:-1], "carrier.torque", spec, x0=X0)
    assert e.value.field == "record_x"
    with pytest.raises(InputError) as e:
        fit_parameters(sys_, t, x, "carrier.torque", {"D": (0.02, 1e-4, 1.0, ["gear.sp9.D"])}, x0=X0)
    assert e.value.field == "gear.sp9.D"
    with pytest.raises(InputError, match="outside its bounds"):
        fit_parameters(sys_, t, x, "carrier.torque", {"D": (2.0, 1e-4, 1.0, names)}, x0=X0)
    with pytest.raises(InputError, match="allowed range"):
        fit_parameters(sys_, t, x, "carrier.torque", {"D": (0.02, -1.0, 1.0, names)}, x0=X0)


def test_bounds_that_exclude_the_solution_and_ipopt_failure(decay):
    """Bounds that exclude the true D: IPOPT converges *on the bound* (its status is a success), so the
    fit reports ``at_bound`` and a residual far above the noise; an IPOPT failure raises FitError with the status."""
    sys_, names, t, x, _, _ = decay
    fit = fit_parameters(sys_, t, x, "carrier.torque", {"D": (0.5, 0.2, 1.0, names)}, x0=X0)
    assert fit.at_bound == ["D"] and fit.values["D"] == pytest.approx(0.2, rel=1e-4)
    assert fit.relative_residual > 5 * NOISE
    with pytest.raises(FitError) as e:
        fit_parameters(
            sys_, t, x, "carrier.torque", {"D": (0.5, 1e-4, 1.0, names)}, x0=X0, ipopt_options={"max_iter": 1}
        )
    assert e.value.status == "Maximum_Iterations_Exceeded" and "Maximum_Iterations_Exceeded" in str(e.value)
    assert e.value.result.iterations == 1
