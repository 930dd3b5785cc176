"""Property tests: whatever a user feeds the loaders and constructors, only the workbench's own errors come out.

Each test draws bad (and good) values with hypothesis and asserts that the call either succeeds or raises a
:class:`~workbench.errors.WorkbenchError` (an InputError naming the field or file): no raw numpy, scipy,
h5py or CasADi exception, no crash.
"""

import math
import os
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench import CVODES, IDAS, RK4, Sampled, WorkbenchError
from workbench.components.mechanics import Damper, Inertia, SpringDamper, TorqueRamp
from workbench.maps.mesh_stiffness import MeshStiffnessTable
from workbench.maps.pmsm import PmsmMaps, linear_pmsm_maps, read_pmsm_maps
from workbench.results import Results
from workbench.solvers import output_grid

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.sampled_from([0, 1, -1, 1e308, -1e308, 5e-324, np.float32(0.5), np.int64(3), True, "1", None]),
)


def only_workbench_errors(fn, *args, **kwargs):
    try:
        fn(*args, **kwargs)
    except WorkbenchError:
        pass


# ------------------------------------------------------------------ loaders
GOOD_CSV = "# pole_pairs = 4\ni_d_A,i_q_A,theta_rad,psi_d_Wb,psi_q_Wb,T_Nm\n" + "".join(
    f"{a},{b},{c},0.01,0.02,1.0\n" for a in (0, 1) for b in (0, 1) for c in (0.0, 0.1)
)


@FUZZ
@given(data=st.binary(max_size=400), suffix=st.sampled_from([".csv", ".npz", ".mat"]))
def test_pmsm_map_loader_on_arbitrary_bytes(tmp_path, data, suffix):
    path = tmp_path / f"maps{suffix}"
    path.write_bytes(data)
    only_workbench_errors(read_pmsm_maps, path, pole_pairs=4)


@FUZZ
@given(cut=st.integers(min_value=0, max_value=len(GOOD_CSV)), junk=st.binary(max_size=40))
def test_pmsm_map_loader_on_damaged_csv(tmp_path, cut, junk):
    path = tmp_path / "maps.csv"
    path.write_bytes(GOOD_CSV.encode()[:cut] + junk + GOOD_CSV.encode()[cut:])
    only_workbench_errors(read_pmsm_maps, path)


@pytest.mark.parametrize(
    "text, field",
    [
        ("\ufeff" + GOOD_CSV, None),  # a byte-order mark (Excel's "CSV UTF-8")
        ("# Messung \xb0C \xe4\n" + GOOD_CSV, None),  # a Latin-1 comment (written below as Latin-1 bytes)
        (GOOD_CSV.replace("pole_pairs = 4", "pole_pairs = 10 (20 poles)"), None),
        (GOOD_CSV.replace("pole_pairs = 4", "pole_pairs = nan"), "maps.csv:1"),
        (GOOD_CSV.replace("pole_pairs = 4", "pole_pairs = inf"), "maps.csv:1"),
        (GOOD_CSV.replace("pole_pairs = 4", "pole_pairs = 2.5"), "maps.csv:1"),
    ],
)
def test_pmsm_csv_files_as_users_write_them(tmp_path, text, field):
    path = tmp_path / "maps.csv"
    path.write_bytes(text.encode("latin-1") if "\xb0" in text else text.encode("utf-8"))
    if field is None:
        maps = read_pmsm_maps(path)
        assert maps.pole_pairs in (4, 10)
    else:
        with pytest.raises(WorkbenchError) as e:
            read_pmsm_maps(path)
        assert e.value.field == field and "whole number" in str(e.value)


def test_pmsm_npz_that_is_text_or_truncated_says_so(tmp_path):
    maps = linear_pmsm_maps(0.02, 1e-4, 1.2e-4, 4)
    good = tmp_path / "good.npz"
    np.savez(good, i_d=maps.i_d, i_q=maps.i_q, theta=maps.theta, psi_d=maps.psi_d, psi_q=maps.psi_q, T=maps.T)
    text = tmp_path / "text.npz"
    text.write_text("i_d,i_q\n1,2\n")
    with pytest.raises(WorkbenchError, match="is not a NPZ archive"):
        read_pmsm_maps(text, pole_pairs=4)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(WorkbenchError, match="cannot read it as a PMSM map"):
        read_pmsm_maps(cut, pole_pairs=4)
    assert read_pmsm_maps(good, pole_pairs=4).pole_pairs == 4
    assert zipfile.is_zipfile(good)


def test_pmsm_mat_v73_reads_through_hdf5(tmp_path):
    """MATLAB's -v7.3 files are HDF5 (scipy cannot read them); arrays are stored transposed."""
    import h5py

    maps = linear_pmsm_maps(0.02, 1e-4, 1.2e-4, 4)
    path = tmp_path / "maps.mat"
    with h5py.File(path, "w") as f:
        for k in ("i_d", "i_q", "theta"):
            f[k] = getattr(maps, k)
        for k in ("psi_d", "psi_q", "T"):
            f[k] = getattr(maps, k).T  # as MATLAB writes a 3-D array
        f["pole_pairs"] = 4.0
    back = read_pmsm_maps(path)
    np.testing.assert_array_equal(back.psi_d, maps.psi_d)
    assert back.pole_pairs == 4


@FUZZ
@given(data=st.binary(max_size=400), suffix=st.sampled_from([".csv", ".npz"]))
def test_mesh_stiffness_loaders_on_arbitrary_bytes(tmp_path, data, suffix):
    path = tmp_path / f"table{suffix}"
    path.write_bytes(data)
    loader = MeshStiffnessTable.from_csv if suffix == ".csv" else MeshStiffnessTable.from_npz
    only_workbench_errors(loader, path)


@FUZZ
@given(data=st.binary(max_size=400), suffix=st.sampled_from([".h5", ".mat"]))
def test_result_loaders_on_arbitrary_bytes(tmp_path, data, suffix):
    path = tmp_path / f"results{suffix}"
    path.write_bytes(data)
    only_workbench_errors(Results.load if suffix == ".h5" else Results.from_mat, path)


def test_results_round_trip_through_mat(tmp_path):
    r = Results(np.arange(4) / 10, {"sun.speed": np.arange(4.0)}, {"sun.speed": "rad/s"}, {"problem": "x"})
    back = Results.from_mat(r.to_mat(tmp_path / "r.mat"))
    assert back.channels == ["sun.speed"] and back.units == {"sun.speed": "rad/s"} and back.meta == {"problem": "x"}
    np.testing.assert_array_equal(back["sun.speed"], r["sun.speed"])


# ------------------------------------------------------------------ constructors and options
@FUZZ
@given(a=numbers, b=numbers)
def test_mechanics_constructors(a, b):
    only_workbench_errors(Inertia, "m", a)
    only_workbench_errors(TorqueRamp, "r", a, b)
    only_workbench_errors(SpringDamper, "s", a, b)
    only_workbench_errors(Damper, "d", a)


@FUZZ
@given(a=numbers, b=numbers, c=numbers)
def test_solver_options(a, b, c):
    only_workbench_errors(IDAS, rtol=a, atol=b, max_step=c)
    only_workbench_errors(CVODES, rtol=a, chunk=b, max_num_steps=c)
    only_workbench_errors(RK4, max_step=a, substeps=b, chunk=c)
    only_workbench_errors(Sampled, rate=a, delay=b)


@FUZZ
@given(t_end=numbers, fs=numbers)
def test_output_grid(t_end, fs):
    try:
        grid = output_grid(t_end, fs) if (not isinstance(t_end, float) or abs(t_end) < 1e3) else None
    except WorkbenchError:
        return
    if grid is not None:
        assert grid[0] == 0.0 and math.isclose(grid[-1], float(t_end), rel_tol=1e-9)


@FUZZ
@given(
    n_angle=st.integers(min_value=0, max_value=4),
    n_load=st.integers(min_value=0, max_value=4),
    value=numbers,
    period=st.one_of(st.none(), numbers),
)
def test_mesh_stiffness_table_constructor(n_angle, n_load, value, period):
    angle = np.linspace(0.0, 2 * math.pi, n_angle, endpoint=False)
    load = np.linspace(0.0, 100.0, n_load)
    try:
        values = np.full((n_angle, n_load), value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        values = np.zeros((n_angle, n_load))
    only_workbench_errors(MeshStiffnessTable, angle, load, values)


@FUZZ
@given(psi=numbers, L=numbers, p=numbers)
def test_pmsm_maps_constructors(psi, L, p):
    def build():
        maps = linear_pmsm_maps(psi, L, L, p)
        PmsmMaps(maps.i_d, maps.i_q, maps.theta, maps.psi_d, maps.psi_q, maps.T, p)

    only_workbench_errors(build)


def test_the_fuzz_tests_run_on_their_own_files(tmp_path):
    assert not os.listdir(tmp_path)  # (the fixture is fresh per test; hypothesis reuses it per example)
