"""``workbench sweep`` (workbench.sweep): a two-inertia spec swept on a local Dask cluster, a failing point,
resuming, the metrics against the closed form, the compile cache across workers, and every bad input refused
before any work. Engine-level: imports no problems."""

from __future__ import annotations

import json
import signal
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from workbench import interrupts
from workbench import sweep as sweep_module
from workbench.cli import main
from workbench.components.mechanics import Inertia, SpringDamper, TorqueRamp
from workbench.errors import InputError
from workbench.sweep import (
    Engine,
    ProblemRef,
    check_start_method,
    match_parameters,
    parse_param,
    plan_sweep,
    points_of,
    resolve_axes,
    run_sweep,
    worker_start_method,
)
from workbench.system import System

J1, C, J2, TORQUE = 0.01, 500.0, 0.5, 2.0

SPEC = """
title = "Two-inertia drivetrain for the sweep tests"
connections = [
    ["drive.flange", "motor.flange"],
    ["motor.flange", "shaft.a"],
    ["shaft.b", "load.flange"],
]

[components.motor]
type = "Inertia"
J = {J1}

[components.shaft]
type = "SpringDamper"
c = {C}
d = 0.0

[components.load]
type = "Inertia"
J = {J2}

[components.drive]
type = "TorqueActuator"

[scenario.inputs."drive.torque_ref"]
points = [[0.0, 0.0], [0.1, {TORQUE}]]
interpolation = "hold"

[run]
t_end = 0.5
fs = 4000.0
solver = "rk4"
channels = ["*.speed", "shaft.torque"]
"""

PEAK = "torque_Nm_peak_abs.shaft.torque"
"""Summary key of the peak shaft torque (N m)."""


def step_peak(d: float) -> float:
    """Peak shaft torque (N m) after a torque step T on J1 (shaft c, d; load J2) from rest, by scipy's step
    response of tau/T = J2/(J1+J2) (w² + 2ζw s)/(s² + 2ζw s + w²), w² = c (1/J1 + 1/J2), 2ζw = d (1/J1 + 1/J2)."""
    from scipy.signal import step

    m = 1 / J1 + 1 / J2
    t, y = step(([d * m, C * m] if d else [C * m], [1.0, d * m, C * m]), T=np.linspace(0.0, 0.3, 300_001))
    return TORQUE * J2 / (J1 + J2) * float(np.max(y))


@pytest.fixture
def spec(tmp_path) -> Path:
    path = tmp_path / "two.toml"
    path.write_text(textwrap.dedent(SPEC.format(J1=J1, C=C, J2=J2, TORQUE=TORQUE)).lstrip("\n"))
    return path


@pytest.fixture(scope="module")
def engine():
    e = Engine(workers=2)
    yield e
    e.close()


def read(path: Path) -> dict:
    return json.loads(path.read_text())


# ------------------------------------------------------------------------------------------ end to end
def test_failed_point_is_recorded_and_a_resumed_sweep_reruns_only_it(spec, tmp_path, monkeypatch, capsys):
    """LocalCluster of 2 workers (the CLI's own), 2 points: c = 500 N m/rad runs; c = 1e9 N m/rad makes the
    shaft mode (3e5 rad/s) far too fast for RK4 at h = 0.25 ms, the run turns non-finite and the point
    fails. With a fresh compile cache the shared code is built once for both workers."""
    monkeypatch.setenv("WORKBENCH_CACHE", str(tmp_path / "cache"))  # inherited by the workers
    out = tmp_path / "sweep"
    argv = ["sweep", str(spec), "--param", "shaft.c=500,1e9", "--metric", PEAK, "--workers", "2"]
    argv += ["--out", str(out), "--quiet"]
    assert main(argv) == 1  # a point failed
    s = read(out / "summary.json")
    assert s["engine"] == "dask" and s["workers"] == 2 and s["scheduler"].startswith("tcp://")
    assert s["start_method"] == ("fork" if sys.platform.startswith("linux") else "spawn")
    ok, bad = s["points"]
    assert ok["params"] == {"shaft.c": 500.0} and ok["status"] == "ok" and ok["error"] is None
    assert bad["params"] == {"shaft.c": 1e9} and bad["status"] == "failed"
    assert "SolverError" in bad["error"] and "non-finite" in bad["error"]
    assert not ok["skipped"] and not bad["skipped"]
    key = f"two.{PEAK}"
    assert s["metrics"] == [key]
    assert ok["metrics"][key] == pytest.approx(step_peak(0.0), rel=2e-3)
    assert bad["metrics"][key] is None
    # each point's own files; the failed one has no results
    assert (out / "points/000/results.h5").is_file() and not (out / "points/001/results.h5").exists()
    p0 = read(out / "points/000/summary.json")
    assert p0["status"] == "ok" and p0["params"] == {"shaft.c": 500.0}
    assert p0["summary"]["two"]["torque_Nm_peak_abs"]["shaft.torque"] == ok["metrics"][key]
    assert read(out / "points/001/summary.json")["status"] == "failed"
    # compiled once: exactly one point built the code, the other loaded it (or reused it in process)
    origins = [o for p in s["points"] for o in p["compiled"]["two"]]
    assert origins.count("built") == 1, origins
    # metrics.nc over the grid: the failed point NaN
    ds = xr.open_dataset(out / "metrics.nc")
    assert list(ds[key].dims) == ["shaft.c"]
    assert ds[key].values[0] == pytest.approx(ok["metrics"][key]) and np.isnan(ds[key].values[1])
    assert list(ds["ok"].values) == [1.0, 0.0]
    ds.close()

    # resume: the finished point is skipped (its files untouched), the failed one runs again
    m_ok = (out / "points/000/results.h5").stat().st_mtime_ns
    m_bad = (out / "points/001/summary.json").stat().st_mtime_ns
    assert main(argv) == 1
    s2 = read(out / "summary.json")
    assert [p["skipped"] for p in s2["points"]] == [True, False]
    assert (out / "points/000/results.h5").stat().st_mtime_ns == m_ok
    assert (out / "points/001/summary.json").stat().st_mtime_ns > m_bad
    assert s2["points"][0]["metrics"] == ok["metrics"]
    # a changed grid (another t_end) is another point: nothing is skipped
    assert main([*argv, "--t-end", "0.4"]) == 1
    assert [p["skipped"] for p in read(out / "summary.json")["points"]] == [False, False]
    capsys.readouterr()


def test_peak_falls_with_damping_as_the_closed_form_says(spec, tmp_path, engine):
    """Shaft damping 0, 0.5, 2 N m s/rad (ζ = 0, 0.11, 0.45): the peak shaft torque after the step within 0.5 %
    of the linear step response (its closed form at d = 0: 2 T J2/(J1+J2)); it must fall with d."""
    plan = plan_sweep(str(spec), ["shaft.d=0,0.5,2"], metrics=[PEAK], out=tmp_path / "d")
    s = run_sweep(plan, engine, progress=False)
    peaks = [p["metrics"][f"two.{PEAK}"] for p in s["points"]]
    assert all(p["status"] == "ok" for p in s["points"])
    for d, peak in zip((0.0, 0.5, 2.0), peaks):
        assert peak == pytest.approx(step_peak(d), rel=5e-3), d
    assert peaks[0] > peaks[1] > peaks[2]


def test_grid_and_zip_and_globs_over_kinds(spec, tmp_path, engine):
    """--grid: 2 x 2 points with two dims; --zip: a point dim; 'inertia.*.J' sets both inertias to one value."""
    plan = plan_sweep(str(spec), ["shaft.c=400,600", "inertia.*.J=0.02,0.5"], metrics=[PEAK], out=tmp_path / "g")
    assert [t.point for t in plan.tasks][1] == {"shaft.c": 400.0, "inertia.*.J": 0.5}  # first axis slowest
    assert plan.tasks[1].params["two"] == {"shaft.c": 400.0, "motor.J": 0.5, "load.J": 0.5}
    run_sweep(plan, engine, progress=False)
    ds = xr.open_dataset(tmp_path / "g" / "metrics.nc")
    assert ds[f"two.{PEAK}"].dims == ("shaft.c", "inertia.*.J") and ds[f"two.{PEAK}"].shape == (2, 2)
    # equal inertias share the step torque equally: peak T/2 (1 + 1) = T, whatever c
    assert np.allclose(ds[f"two.{PEAK}"].values[:, 1], TORQUE, rtol=5e-3)
    ds.close()
    plan = plan_sweep(str(spec), ["shaft.c=400,600", "shaft.d=0,1"], mode="zip", out=tmp_path / "z")
    s = run_sweep(plan, engine, progress=False)
    assert [p["params"] for p in s["points"]] == [
        {"shaft.c": 400.0, "shaft.d": 0.0},
        {"shaft.c": 600.0, "shaft.d": 1.0},
    ]
    ds = xr.open_dataset(tmp_path / "z" / "metrics.nc")
    assert ds[f"two.{PEAK}"].dims == ("point",) and list(ds["shaft.d"].values) == [0.0, 1.0]
    assert len(s["metrics"]) > 5  # default: every number of the summary
    ds.close()


def test_an_existing_scheduler_runs_the_same_tasks(spec, tmp_path, engine, capsys):
    out = tmp_path / "remote"
    argv = ["sweep", str(spec), "--param", "shaft.d=0,2", "--scheduler", engine.address, "--out", str(out)]
    assert main([*argv, "--quiet"]) == 0
    s = read(out / "summary.json")
    assert s["scheduler"] == engine.address and s["workers"] == 2
    assert [p["status"] for p in s["points"]] == ["ok", "ok"]
    capsys.readouterr()


def test_an_unknown_metric_stops_at_the_first_finished_point(spec, tmp_path, engine):
    plan = plan_sweep(str(spec), ["shaft.d=0,2"], metrics=["torque_Nm_peak_abs.shaft.torqe"], out=tmp_path / "m")
    with pytest.raises(InputError) as info:
        run_sweep(plan, engine, progress=False)
    assert info.value.field == "--metric" and "torque_Nm_peak_abs.shaft.torque" in info.value.message
    assert not (tmp_path / "m" / "summary.json").exists()


# ------------------------------------------------------------------------------------------ workers' start
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="workers are forked on Linux only")
def test_local_workers_are_forks_that_hold_the_problem_the_checks_built(spec, tmp_path):
    """Forked after the checks, a worker holds the client's build (no imports, no rebuilt systems); a spawned
    worker (``start_method="spawn"``) starts empty. The worker's own ``WORKER_PROBLEMS`` is read there (the
    module travels by reference)."""
    plan = plan_sweep(str(spec), ["shaft.d=0,2"], out=tmp_path / "f")
    assert plan.problem in sweep_module.WORKER_PROBLEMS  # the checks' build, kept in this process

    def held() -> bool:
        return plan.problem in sweep_module.WORKER_PROBLEMS

    for method, expected in (("fork", True), ("spawn", False)):
        e = Engine(workers=1, start_method=method)
        try:
            assert e.start_method == method
            assert list(e.client.run(held).values()) == [expected], method
        finally:
            e.close()


def test_forked_workers_ignore_ctrl_c_and_die_on_sigterm_whatever_the_client_does():
    """The CLI turns SIGINT and SIGTERM into stop requests in the client; its forks must not inherit that (a
    worker that only notes SIGTERM would outlive a ``kill`` of the process group)."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with interrupts.soft_interrupts((signal.SIGINT, signal.SIGTERM)):
        assert signal.getsignal(signal.SIGTERM) is interrupts.request
        e = Engine(workers=1)
        try:
            handlers = e.client.run(lambda: (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)))
        finally:
            e.close()
        assert signal.getsignal(signal.SIGTERM) is interrupts.request  # the client's own are back
    assert list(handlers.values()) == [(signal.SIG_IGN, signal.SIG_DFL)]
    assert {s: signal.getsignal(s) for s in before} == before


def test_the_start_method_follows_the_user_s_dask_configuration_and_is_checked(monkeypatch):
    monkeypatch.setenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", "forkserver")
    assert worker_start_method() == "forkserver"
    monkeypatch.setenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", "spawn")
    assert worker_start_method() == "spawn"  # named: kept, though it is Dask's default
    monkeypatch.delenv("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD")
    assert worker_start_method() == ("fork" if sys.platform.startswith("linux") else "spawn")
    with pytest.raises(InputError, match="one of spawn, fork, forkserver, got 'thread'") as info:
        check_start_method("thread", None)
    assert info.value.field == "start_method"
    with pytest.raises(InputError, match="local cluster only"):
        Engine(scheduler="tcp://127.0.0.1:9", start_method="fork")  # refused before any connection


# ------------------------------------------------------------------------------------------ bad input
def refused(argv, capsys, *needles):
    """The command exits 2 before any work, and its message holds the needles."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    for n in needles:
        assert n in err, err
    return err


@pytest.mark.parametrize(
    "param, needles",
    [
        ("shaft.c", ["--param", "no '='"]),
        ("shaft.c=", ["--param", "empty value"]),
        ("shaft.c=1,,2", ["--param", "empty value"]),
        ("shaft.c=1,abc", ["--param", "'abc' is not a number"]),
        ("shaft.c=nan", ["--param", "not a finite number"]),
        ("=1,2", ["--param", "name before '='"]),
        ("shaft.k=1,2", ["--param", "matches no parameter", "shaft.c"]),
        ("mesh.*.D=0.1", ["--param", "matches no parameter", "kinds here: inertia, spring_damper"]),
        ("shaft.c=500,-1", ["--param", "shaft.c=-1", "outside the allowed range"]),
        ("motor.J=0.01,0", ["--param", "motor.J=0", "outside the allowed range"]),
    ],
)
def test_bad_param_is_refused_before_any_work(spec, tmp_path, capsys, param, needles):
    out = tmp_path / "o"
    refused(["sweep", str(spec), "--param", param, "--out", str(out), "--quiet"], capsys, *needles)
    assert not (out / "points").exists()


def test_bad_options_are_refused_before_any_work(spec, tmp_path, capsys):
    out = tmp_path / "o"
    base = ["sweep", str(spec), "--out", str(out), "--quiet"]
    refused([*base, "--param", "shaft.c=1,2", "--param", "shaft.d=0,1,2", "--zip"], capsys, "--zip", "equal lengths")
    refused([*base, "--param", "shaft.c=1,1"], capsys, "--param", "repeated")
    refused([*base, "--param", "shaft.c=1", "--param", "shaft.c=2"], capsys, "given twice")
    refused([*base, "--param", "shaft.*=1", "--param", "shaft.c=2"], capsys, "matched by both")
    refused([*base, "--param", "shaft.c=1", "--workers", "0"], capsys, "--workers", "integer >= 1")
    refused([*base, "--param", "shaft.c=1", "--case", "nope"], capsys, "--case", "valid cases are: two")
    refused([*base, "--param", "shaft.c=1", "--t-end", "-1"], capsys, "--t-end", "> 0")
    refused([*base], capsys, "--param", "at least one")
    assert not (out / "points").exists()
    blocker = tmp_path / "file"
    blocker.write_text("")
    refused(
        ["sweep", str(spec), "--param", "shaft.c=1", "--out", str(blocker), "--quiet"], capsys, "--out", "is a file"
    )


def test_unreachable_scheduler_names_the_address(spec, tmp_path, capsys):
    out = tmp_path / "o"
    argv = ["sweep", str(spec), "--param", "shaft.c=1", "--scheduler", "tcp://127.0.0.1:9", "--out", str(out)]
    refused(argv, capsys, "--scheduler", "tcp://127.0.0.1:9", "cannot reach")
    argv[argv.index("tcp://127.0.0.1:9")] = "localhost"
    refused(argv, capsys, "--scheduler", "'localhost' is not a scheduler address", "tcp://host:port")
    assert not (out / "points").exists()


def test_out_that_cannot_be_created_is_refused(spec, capsys):
    """/proc refuses new folders, even to root."""
    refused(
        ["sweep", str(spec), "--param", "shaft.c=1", "--out", "/proc/workbench-sweep", "--quiet"],
        capsys,
        "--out",
        "cannot write into /proc/workbench-sweep",
    )


def derived_system() -> System:
    """A shaft whose damping is derived from its stiffness (d = 1e-3 c), for the refusals of derived names."""
    return System(
        [Inertia("motor", J=0.01), SpringDamper("shaft", c=500.0), Inertia("load", J=0.5), TorqueRamp("drive", 1, 0.1)],
        [("drive.flange", "motor.flange"), ("motor.flange", "shaft.a"), ("shaft.b", "load.flange")],
        derived={"shaft.d": lambda P: 1e-3 * P["shaft.c"]},
    )


def test_derived_parameters_and_kind_aliases():
    system = derived_system()
    with pytest.raises(InputError, match=r"derived parameters.*shaft\.d from shaft\.c"):
        resolve_axes(["shaft.d=0.1"], {"only": system})
    with pytest.raises(InputError, match="derived"):
        resolve_axes(["spring_damper.*=1"], {"only": system})  # a glob that reaches a derived one too
    assert match_parameters(system, "inertia.*.J") == ["motor.J", "load.J"]
    assert match_parameters(system, "*.J") == ["motor.J", "load.J"]
    assert match_parameters(system, "spring_damper.shaft.c") == ["shaft.c"]
    assert match_parameters(system, "inertia.shaft.c") == []  # the alias carries the block's own kind
    assert parse_param(" shaft.c = 1, 2.5e3 ") == ("shaft.c", (1.0, 2500.0))
    axes = resolve_axes(["shaft.c=1,2", "*.J=3,4,5"], {"only": system})
    assert len(points_of(axes, "grid")) == 6


def test_a_worker_refuses_a_spec_file_that_is_not_the_planned_one(spec):
    ref = ProblemRef.of(str(spec))
    assert ref.load().cases == ("two",)
    spec.write_text(spec.read_text().replace("c = 500.0", "c = 600.0"))
    with pytest.raises(InputError, match="not the one the sweep was started with"):
        ref.load()
    assert ProblemRef.of(str(spec)).identity() != ref.identity()  # so its points' hashes differ: they rerun


def test_the_workers_a_sweep_starts_run_without_the_statistical_profiler(engine):
    """It samples the task thread's stack every 10 ms on each worker's event loop (docs/sweeps.md)."""
    import dask

    from workbench.sweep import WORKER_PROFILER

    settings = engine.client.run(lambda: dask.config.get(WORKER_PROFILER))
    assert len(settings) == 2 and not any(settings.values())


def test_the_workers_a_sweep_starts_run_without_dask_s_malloc_trim_threshold(engine):
    """Dask's MALLOC_TRIM_THRESHOLD_ fixes glibc's mmap threshold: every larger array is mapped anew (docs/sweeps.md)."""
    import os

    environ = engine.client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert len(environ) == 2 and all(v is None for v in environ.values())


def test_metrics_with_names_outside_ascii_are_written_escaped(tmp_path):
    """netCDF3 (scipy) takes ASCII names: a metric key, an axis pattern and an attribute with other characters are
    stored as Python escapes, which decode back to the names; the values are the metrics'."""
    import dask

    from workbench.sweep import Axis, metrics_dataset

    rows = [{"status": "ok", "metrics": {"ΔT_max": 1.5, "µ": 2.0}}, {"status": "failed", "metrics": {}}]
    ds = metrics_dataset(
        [Axis("Δ.c", (1.0, 2.0))], [{"Δ.c": 1.0}, {"Δ.c": 2.0}], rows, "grid", ["ΔT_max", "µ"],
        {"problem": "/home/jürgen/spëc.toml", "cases": ["Gang 1 – Δ"], "sweep_mode": "grid"},
    )  # fmt: skip
    with dask.config.set(scheduler="synchronous"):
        ds.to_netcdf(str(tmp_path / "m.nc"), engine="scipy", format="NETCDF3_64BIT")
    back = xr.open_dataset(tmp_path / "m.nc").load()
    names = {v: back[v].attrs["summary_key"].encode().decode("unicode_escape") for v in back.data_vars}
    assert set(names.values()) == {"ΔT_max", "µ", "ok"}
    by_key = {k: v for v, k in names.items()}
    np.testing.assert_array_equal(back[by_key["ΔT_max"]].values, [1.5, np.nan])
    assert back.attrs["problem"].encode().decode("unicode_escape") == "/home/jürgen/spëc.toml"
    assert [d.encode().decode("unicode_escape") for d in back.dims] == ["Δ.c"]
