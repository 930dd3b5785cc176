"""Tests of the PMSM flux/torque maps (workbench.maps.pmsm) and their plots."""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from machine_data import TEST_PMSM

from workbench.errors import InputError
from workbench.maps.pmsm import (
    CLAMP_NAMES,
    OUTPUT_NAMES,
    PmsmMaps,
    default_period,
    iq_for_torque,
    linear_pmsm_maps,
    read_pmsm_maps,
    synthetic_coenergy,
    synthetic_pmsm_maps,
    torque_ripple,
    torque_spectrum,
    write_pmsm_maps,
)

P = 10
PSI_F, L_D, L_Q = 8e-3, 40e-6, 70e-6


@pytest.fixture(scope="module")
def syn():
    return synthetic_pmsm_maps(TEST_PMSM)


@pytest.fixture(scope="module")
def lin():
    return linear_pmsm_maps(PSI_F, L_D, L_Q, P, n_id=5, n_iq=6, n_theta=8)


def _random_points(maps, n=200, seed=0, margin=0.0):
    rng = np.random.default_rng(seed)
    span_d = maps.i_d[-1] - maps.i_d[0]
    span_q = maps.i_q[-1] - maps.i_q[0]
    i_d = rng.uniform(maps.i_d[0] - margin * span_d, maps.i_d[-1] + margin * span_d, n)
    i_q = rng.uniform(maps.i_q[0] - margin * span_q, maps.i_q[-1] + margin * span_q, n)
    th = rng.uniform(-50.0, 50.0, n)
    return i_d, i_q, th


def _call(fun, i_d, i_q, th):
    f = fun.map(i_d.size)
    res = f(i_d, i_q, th)
    return {k: np.asarray(res[i]).ravel() for i, k in enumerate(OUTPUT_NAMES + CLAMP_NAMES)}


# ---------------------------------------------------------------- linear maps
@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_linear_maps_reproduce_analytic_torque(lin, method):
    i_d, i_q, th = _random_points(lin, seed=1)
    T_ref = 1.5 * P * (PSI_F * i_q + (L_D - L_Q) * i_d * i_q)
    for res in (_call(lin.casadi_function(method), i_d, i_q, th), lin.evaluate(i_d, i_q, th, method)):
        scale = np.max(np.abs(T_ref))
        assert np.max(np.abs(res["T"] - T_ref)) <= 1e-9 * scale
        assert np.allclose(res["psi_d"], L_D * i_d + PSI_F, rtol=0, atol=1e-9 * PSI_F)
        assert np.allclose(res["psi_q"], L_Q * i_q, rtol=0, atol=1e-9 * PSI_F)
        assert np.allclose(res["dpsid_did"], L_D, rtol=1e-9, atol=0)
        assert np.allclose(res["dpsiq_diq"], L_Q, rtol=1e-9, atol=0)
        for k in ("dpsid_diq", "dpsiq_did", "dpsid_dtheta", "dpsiq_dtheta"):
            assert np.max(np.abs(res[k])) <= 1e-9 * L_Q


# ---------------------------------------------------- energy consistency
def test_continuous_synthetic_machine_conserves_power():
    """P_in = copper loss + dW/dt + T omega along a trajectory, to rounding."""
    par = TEST_PMSM
    f = synthetic_coenergy(par)
    p, R = par.pole_pairs, par.R_s
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.array([rng.uniform(-250, 250), rng.uniform(-250, 250), rng.uniform(-3, 3)])
        xdot = np.array([rng.uniform(-1e5, 1e5), rng.uniform(-1e5, 1e5), rng.uniform(-300, 300)])
        r = [float(v) for v in f(*x)]
        W_dq, psi_d, psi_q, T, Ldd, Ldq, Lqd, Lqq, dd_th, dq_th, W = r
        i_d, i_q, _ = x
        did, diq, w = xdot
        dpsid = Ldd * did + Ldq * diq + dd_th * w
        dpsiq = Lqd * did + Lqq * diq + dq_th * w
        u_d = R * i_d + dpsid - p * w * psi_q
        u_q = R * i_q + dpsiq + p * w * psi_d
        P_in = 1.5 * (u_d * i_d + u_q * i_q)
        # dW/dt by AD of the stored energy
        xs = ca.SX.sym("x", 3)
        Wfun = ca.Function("W", [xs], [ca.jtimes(f(xs[0], xs[1], xs[2])[10], xs, ca.DM(xdot))])
        dWdt = float(Wfun(x))
        balance = P_in - 1.5 * R * (i_d**2 + i_q**2) - dWdt - T * w
        assert abs(balance) <= 1e-9 * (abs(P_in) + abs(T * w) + abs(dWdt))
        # reciprocity of the exact differential inductances
        assert abs(Ldq - Lqd) <= 1e-12 * abs(Ldd)


def _loop_work(maps, method="bspline", n=4000):
    """Net energy [J] taken from a closed current-angle cycle, and the gross work."""
    p = maps.pole_pairs
    s = np.linspace(0.0, 1.0, n + 1)
    i_d = -60.0 + 40.0 * np.cos(2 * np.pi * s)
    i_q = 120.0 + 80.0 * np.sin(2 * np.pi * s + 0.3)
    th = maps.theta0 + maps.period * s  # one map period: closed, the map is periodic
    e = maps.evaluate(i_d, i_q, th, method)
    a = lambda x: 0.5 * (x[1:] + x[:-1])  # noqa: E731
    el = 1.5 * (a(i_d) * np.diff(e["psi_d"]) + a(i_q) * np.diff(e["psi_q"]))
    el += 1.5 * p * (a(e["psi_d"]) * a(i_q) - a(e["psi_q"]) * a(i_d)) * np.diff(th)
    mech = a(e["T"]) * np.diff(th)
    return float(np.sum(el - mech)), float(np.sum(np.abs(mech)))


def test_closed_cycle_gives_zero_net_energy(syn):
    net, gross = _loop_work(syn)
    assert gross > 1.0
    assert abs(net) < 1e-6  # J; the harmonic (ripple) work in this cycle is ~1e-3 J
    # Sensitivity: the same torque with flux tables stripped of their angle harmonics
    # is not energy consistent, and the check sees it.
    flat = PmsmMaps(
        syn.i_d,
        syn.i_q,
        syn.theta,
        np.broadcast_to(syn.psi_d.mean(axis=2, keepdims=True), syn.shape),
        np.broadcast_to(syn.psi_q.mean(axis=2, keepdims=True), syn.shape),
        syn.T,
        syn.pole_pairs,
    )
    net_bad, _ = _loop_work(flat)
    assert abs(net_bad) > 200 * abs(net) and abs(net_bad) > 5e-4


def test_maxwell_reciprocity_of_tables(syn):
    pt = syn.partials
    L_max = max(np.max(np.abs(pt["dpsid_did"])), np.max(np.abs(pt["dpsiq_diq"])))
    # central differences of exact flux samples: O(h^2), h = 20.7 A
    assert np.max(np.abs(pt["dpsid_diq"] - pt["dpsiq_did"])) < 2e-3 * L_max
    # cross saturation is really there (the test is not trivially 0 = 0)
    assert np.max(np.abs(pt["dpsid_diq"])) > 0.02 * L_max


def test_angle_derivatives_consistent_with_torque(syn):
    """dT/di_d - 1.5 p (L_dd i_q - psi_q - L_qd i_d) = 1.5 dpsi_d/dtheta, and the q analogue.

    Compared on the angle-varying part (the angle mean of dpsi/dtheta is zero; the
    mean part carries the O(h^2) error of differentiating the large fundamental).
    """
    p = syn.pole_pairs
    pt = syn.partials
    I, Q, _ = np.meshgrid(syn.i_d, syn.i_q, syn.theta, indexing="ij")
    dT_did = np.gradient(syn.T, syn.i_d, axis=0, edge_order=2)
    dT_diq = np.gradient(syn.T, syn.i_q, axis=1, edge_order=2)
    r_d = dT_did - 1.5 * p * (pt["dpsid_did"] * Q - syn.psi_q - pt["dpsiq_did"] * I)
    r_q = dT_diq - 1.5 * p * (syn.psi_d + pt["dpsid_diq"] * Q - pt["dpsiq_diq"] * I)
    for r, key in ((r_d, "dpsid_dtheta"), (r_q, "dpsiq_dtheta")):
        ref = 1.5 * pt[key]
        ac = r - r.mean(axis=2, keepdims=True)
        assert np.max(np.abs(ref)) > 1e-4  # the angle harmonics are present
        assert np.max(np.abs(ac - ref)) < 0.02 * np.max(np.abs(ref))
        # a wrong sign of the angle term would fail
        assert np.max(np.abs(ac + ref)) > 1.0 * np.max(np.abs(ref))


def test_differential_inductance_positive_definite(syn):
    pt = syn.partials
    det = pt["dpsid_did"] * pt["dpsiq_diq"] - pt["dpsid_diq"] * pt["dpsiq_did"]
    assert np.all(pt["dpsid_did"] > 0) and np.all(pt["dpsiq_diq"] > 0) and np.all(det > 0)


def test_synthetic_nominal_values():
    par = TEST_PMSM
    f = synthetic_coenergy(par)
    th = np.linspace(0, default_period(par.pole_pairs), 64, endpoint=False)
    res = f.map(th.size)(np.zeros(th.size), np.zeros(th.size), th)
    assert np.mean(np.asarray(res[1])) == pytest.approx(par.psi_f, rel=1e-9)
    assert np.mean(np.asarray(res[4])) == pytest.approx(par.L_d, rel=1e-3)
    assert np.mean(np.asarray(res[7])) == pytest.approx(par.L_q, rel=1e-3)
    # cogging only at zero current: amplitude at order 120
    T0 = np.asarray(res[3]).ravel()
    C = np.fft.rfft(T0) / th.size * 2
    assert abs(C[2]) == pytest.approx(par.cogging_amplitude, rel=1e-9)
    assert np.max(np.abs(np.delete(C, 2))) < 1e-12


# ------------------------------------------------------------- order spectrum
def test_torque_orders_at_the_reference_torque(syn):
    par = TEST_PMSM
    T_ref = par.ripple_ref_torque
    i_q = iq_for_torque(syn, T_ref, i_d=0.0)
    orders, amp, _ = torque_spectrum(syn, 0.0, i_q)
    assert amp[0] == pytest.approx(T_ref, rel=1e-9)
    designed = dict(zip(par.ripple_orders, par.ripple_amplitudes))
    for o, a in zip(orders[1:], amp[1:]):
        if o in designed:
            assert a == pytest.approx(designed[o], rel=0.02), o
        else:
            assert a < 1e-6, o  # N m: nothing else above 1e-5 % of the mean
    assert amp[list(orders).index(60)] > amp[list(orders).index(120)] > 3 * amp[list(orders).index(180)]
    rip = torque_ripple(syn, 0.0, i_q)
    a = np.array(par.ripple_amplitudes)
    assert rip["rms_rel"] == pytest.approx(math.sqrt(np.sum(a**2) / 2) / T_ref, rel=0.03)  # Parseval
    assert rip["rms_rel"] / 2 < rip["half_pp_rel"] <= np.sum(a) / T_ref  # a zero-mean wave's bounds


def test_ripple_design_follows_parameters():
    par = dataclasses.replace(
        TEST_PMSM,
        ripple_orders=(60, 120),
        ripple_amplitudes=(0.05, 0.03),
        ripple_phases=(0.0, 0.0),
        ripple_ref_torque=20.0,
    )
    m = synthetic_pmsm_maps(par, n_id=12, n_iq=40, n_theta=24)
    i_q = iq_for_torque(m, 20.0)
    orders, amp, _ = torque_spectrum(m, 0.0, i_q)
    assert amp[1] == pytest.approx(0.05, rel=0.03)
    assert amp[2] == pytest.approx(0.03, rel=0.03)
    assert np.all(amp[3:] < 1e-6)
    with pytest.raises(InputError) as e:
        synthetic_pmsm_maps(dataclasses.replace(par, ripple_orders=(60, 90)))
    assert e.value.field == "ripple_orders"


# ------------------------------------------------------- casadi vs numpy etc.
@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_casadi_matches_numpy(syn, method):
    i_d, i_q, th = _random_points(syn, n=300, seed=5, margin=0.1)
    c = _call(syn.casadi_function(method), i_d, i_q, th)
    r = syn.evaluate(i_d, i_q, th, method)
    for k in OUTPUT_NAMES + CLAMP_NAMES:
        scale = max(np.max(np.abs(r[k])), 1e-30)
        assert np.max(np.abs(c[k] - r[k])) <= 1e-10 * scale, k
    # the MX-expression interface gives the same numbers
    x = ca.MX.sym("x", 3)
    e = syn.casadi(x[0], x[1], x[2], method)
    f = ca.Function("f", [x], [e["T"], e["psi_q"]])
    T, psi_q = f([i_d[0], i_q[0], th[0]])
    assert float(T) == pytest.approx(r["T"][0], rel=1e-10, abs=1e-12)
    assert float(psi_q) == pytest.approx(r["psi_q"][0], rel=1e-10, abs=1e-15)


def test_bspline_interpolates_nodes_and_is_smooth_across_wrap(syn):
    idx = (3, 17, 0), (29, 0, 59), (12, 12, 31)
    for i, j, k in idx:
        v = syn.evaluate(syn.i_d[i], syn.i_q[j], syn.theta[k], "bspline")
        assert v["T"] == pytest.approx(syn.T[i, j, k], rel=1e-9, abs=1e-12)
        assert v["psi_d"] == pytest.approx(syn.psi_d[i, j, k], rel=1e-9)
    # periodic spline: value and slope continuous at the wrap theta0 = theta0 + period
    h = 1e-6
    left = syn.evaluate(10.0, 80.0, np.array([-2 * h, -h]), "bspline")["T"]
    right = syn.evaluate(10.0, 80.0, np.array([0.0, h]), "bspline")["T"]
    s_left, s_right = (left[1] - left[0]) / h, (right[1] - right[0]) / h
    assert abs(s_left) > 1.0  # N m/rad: the ripple slope is there
    assert s_right == pytest.approx(s_left, rel=1e-3)
    assert right[0] - left[1] == pytest.approx(s_left * h, rel=1e-3)


def test_theta_wrap_around(syn):
    i_d, i_q, th = _random_points(syn, n=50, seed=7)
    fun = syn.casadi_function("bspline")
    base = _call(fun, i_d, i_q, th)
    for shift in (syn.period, -syn.period, 37 * syn.period, -1000 * syn.period):
        other = _call(fun, i_d, i_q, th + shift)
        for k in OUTPUT_NAMES:
            scale = np.max(np.abs(base[k]))
            assert np.max(np.abs(other[k] - base[k])) <= 1e-8 * scale, (k, shift)
    # a negative angle is the periodic continuation, not a clamp to theta0
    v1 = syn.evaluate(50.0, 80.0, -0.3 * syn.period, "bspline")["T"]
    v2 = syn.evaluate(50.0, 80.0, 0.7 * syn.period, "bspline")["T"]
    v0 = syn.evaluate(50.0, 80.0, 0.0, "bspline")["T"]
    assert v1 == pytest.approx(v2, rel=1e-12) and abs(v1 - v0) > 1e-4


@pytest.mark.parametrize("method", ["linear", "bspline"])
def test_clamping_reports_distance(syn, method):
    fun = syn.casadi_function(method)
    hi_d, lo_q = syn.i_d[-1], syn.i_q[0]
    out = fun(hi_d + 50.0, lo_q - 20.0, 0.01)
    res = {k: float(out[i]) for i, k in enumerate(OUTPUT_NAMES + CLAMP_NAMES)}
    assert res["clamp_id"] == pytest.approx(50.0)
    assert res["clamp_iq"] == pytest.approx(-20.0)
    edge = fun(hi_d, lo_q, 0.01)
    assert float(edge[2]) == pytest.approx(res["T"], rel=1e-6)
    assert abs(res["T"]) > 1.0  # not the B-spline's zero outside its knots
    inside = fun(0.0, 0.0, 0.01)
    assert float(inside[9]) == 0.0 and float(inside[10]) == 0.0


# ----------------------------------------------------------------- file I/O
def _same(a: PmsmMaps, b: PmsmMaps, rtol=1e-12):
    assert a.shape == b.shape and a.pole_pairs == b.pole_pairs
    assert b.period == pytest.approx(a.period, rel=1e-12)
    for k in ("i_d", "i_q", "theta", "psi_d", "psi_q", "T"):
        assert np.allclose(getattr(a, k), getattr(b, k), rtol=rtol, atol=0), k


@pytest.fixture(scope="module")
def small():
    return synthetic_pmsm_maps(TEST_PMSM, n_id=6, n_iq=5, n_theta=12)


def test_npz_roundtrip(small, tmp_path):
    _same(small, read_pmsm_maps(write_pmsm_maps(small, tmp_path / "m.npz")))


def test_mat_roundtrip_and_names(small, tmp_path):
    _same(small, read_pmsm_maps(write_pmsm_maps(small, tmp_path / "m.mat")))
    import scipy.io

    scipy.io.savemat(
        tmp_path / "s.mat",
        {
            "idVec": small.i_d,
            "iqVec": small.i_q,
            "thetaVec": np.rad2deg(small.theta),
            "FluxD": small.psi_d,
            "FluxQ": small.psi_q,
            "Torque": small.T,
        },
    )
    m = read_pmsm_maps(
        tmp_path / "s.mat",
        theta_unit="deg",
        pole_pairs=10,
        names={"i_d": "idVec", "i_q": "iqVec", "theta": "thetaVec", "psi_d": "FluxD", "psi_q": "FluxQ", "T": "Torque"},
    )
    _same(small, m, rtol=1e-12)


@pytest.mark.parametrize("unit", ["rad", "deg"])
def test_csv_roundtrip(small, tmp_path, unit):
    path = write_pmsm_maps(small, tmp_path / f"m_{unit}.csv", theta_unit=unit)
    _same(small, read_pmsm_maps(path), rtol=1e-12)


def test_csv_shuffled_rows_and_closed_axis(small, tmp_path):
    # a user file: rows in any order, angle in degrees, closed periodic axis
    th = np.concatenate((small.theta, [small.theta0 + small.period]))
    rows = []
    for i, a in enumerate(small.i_d):
        for j, b in enumerate(small.i_q):
            for k, t in enumerate(th):
                kk = k % small.theta.size
                rows.append((small.T[i, j, kk], b, np.rad2deg(t), a, small.psi_q[i, j, kk], small.psi_d[i, j, kk]))
    rng = np.random.default_rng(0)
    rng.shuffle(rows)
    path = tmp_path / "user.csv"
    with open(path, "w") as fh:
        fh.write("T_Nm,i_q_A,theta_deg,i_d_A,psi_q_Wb,psi_d_Wb\n")
        for r in rows:
            fh.write(",".join(f"{v:.17g}" for v in r) + "\n")
    m = read_pmsm_maps(path, pole_pairs=10)
    _same(small, m, rtol=1e-12)
    # incomplete grid
    with open(path, "w") as fh:
        fh.write("T_Nm,i_q_A,theta_deg,i_d_A,psi_q_Wb,psi_d_Wb\n")
        for r in rows[:-1]:
            fh.write(",".join(f"{v:.17g}" for v in r) + "\n")
    with pytest.raises(InputError, match="not complete"):
        read_pmsm_maps(path, pole_pairs=10)


# --------------------------------------------------------------- bad input
def _args(m):
    return dict(i_d=m.i_d, i_q=m.i_q, theta=m.theta, psi_d=m.psi_d, psi_q=m.psi_q, T=m.T, pole_pairs=m.pole_pairs)


def test_bad_inputs(small):
    a = _args(small)
    bad = dict(a, i_d=small.i_d[::-1].copy())
    with pytest.raises(InputError) as e:
        PmsmMaps(**bad)
    assert e.value.field.endswith("i_d")
    with pytest.raises(InputError) as e:
        PmsmMaps(**dict(a, psi_q=small.psi_q[:, :-1, :]))
    assert e.value.field.endswith("psi_q") and "shape" in str(e.value)
    T = small.T.copy()
    T[1, 2, 3] = np.nan
    with pytest.raises(InputError) as e:
        PmsmMaps(**dict(a, T=T))
    assert e.value.field.endswith("T") and "NaN" in str(e.value)
    th = small.theta.copy()
    th[-1] = th[0] + 1.5 * small.period
    with pytest.raises(InputError) as e:
        PmsmMaps(**dict(a, theta=th))
    assert e.value.field.endswith("theta")
    # closed axis whose last layer does not repeat the first
    thc = np.concatenate((small.theta, [small.theta0 + small.period]))
    pd = np.concatenate((small.psi_d, small.psi_d[..., 1:2]), axis=-1)
    with pytest.raises(InputError) as e:
        PmsmMaps(
            **dict(
                a,
                theta=thc,
                psi_d=pd,
                psi_q=np.concatenate((small.psi_q, small.psi_q[..., :1]), -1),
                T=np.concatenate((small.T, small.T[..., :1]), -1),
            )
        )
    assert e.value.field.endswith("psi_d")
    with pytest.raises(InputError) as e:
        PmsmMaps(**dict(a, pole_pairs=2.5))
    assert e.value.field == "pole_pairs"
    with pytest.raises(InputError) as e:
        small.casadi_function("cubic")
    assert e.value.field == "method"


def test_closed_axis_is_opened(small):
    thc = np.concatenate((small.theta, [small.theta0 + small.period]))
    close = lambda v: np.concatenate((v, v[..., :1]), axis=-1)  # noqa: E731
    m = PmsmMaps(small.i_d, small.i_q, thc, close(small.psi_d), close(small.psi_q), close(small.T), 10)
    _same(small, m)
    for k in m.partials:
        assert np.allclose(m.partials[k], small.partials[k], rtol=1e-12, atol=0)


# -------------------------------------------------------------------- plots
def test_plots(syn):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from workbench.plots.pmsm import plot_torque_map, plot_torque_orders

    fig, ax = plot_torque_map(syn, 30.0, normalise=True)
    assert ax.get_xlabel() and ax.get_ylabel()
    fig2, ax2 = plot_torque_orders(syn, 3.0, 30.0, max_order=600)
    heights = [p.get_height() for p in ax2.patches]
    assert len(heights) == 10 and max(heights) > 0.005
    plt.close(fig)
    plt.close(fig2)
    assert math.isfinite(heights[0])


def test_map_files_name_the_problem(small, tmp_path):
    with pytest.raises(InputError, match="unknown PMSM map format '.txt'; known formats are: .npz, .mat, .csv"):
        write_pmsm_maps(small, tmp_path / "m.txt")
    with pytest.raises(InputError, match="no such file"):
        read_pmsm_maps(tmp_path / "missing.npz")
    path = write_pmsm_maps(small, tmp_path / "m.npz")
    with pytest.raises(InputError, match="apply to MAT files only") as e:
        read_pmsm_maps(path, names={"i_d": "idVec"})
    assert e.value.field == "names"


def test_linear_maps_that_overflow_are_refused_by_name():
    """An inductance so large that L i leaves the float range is an InputError naming it, not inf in a table."""
    from workbench.maps.pmsm.synthetic import linear_pmsm_maps

    with pytest.raises(InputError, match="L_d.*overflow"):
        linear_pmsm_maps(0.1, 1e307, 1e-3, 4)
    with pytest.raises(InputError, match="L_q.*overflow"):
        linear_pmsm_maps(0.1, 1e-3, 1e307, 4)
