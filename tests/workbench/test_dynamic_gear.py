"""The gear-mesh force element and the dynamic planetary gear.

Checks: helical force decomposition (textbook relations), free vibration with
constant mesh stiffness against the analytic eigenvalues of the same lumped
model, static load sharing (equal, and the direction a planet position error
shifts it), geometric mesh phasing cancelling the mesh fundamental on sun and
ring, the power balance of a loaded run with angle- and load-dependent
stiffness, table clamping reports, and bad input.
"""

import math

import numpy as np
import pytest
from builders import J_CARRIER, J_PLANET, J_RING, J_SUN, M_PLANET, PLANETS, RP, SP, flat_table, planetary

from linearize.planetary import planetary_torsional_model
from workbench import InputError, simulate
from workbench.components.mechanics import Inertia, MotionTarget, TorqueRamp
from workbench.components.mesh import GearMesh, helical_force_components
from workbench.components.planetary import DynamicPlanetaryGear, check_planet_angles, mesh_phases
from workbench.maps.mesh_stiffness import MeshStiffnessTable, generate_mesh_stiffness
from workbench.solvers import TableClampWarning
from workbench.units import deg_to_rad

LOADS = (0.0, 5.0, 10.0, 20.0, 40.0, 70.0, 100.0, 150.0, 200.0, 300.0, 500.0, 800.0)


def peak_frequency(x, fs, f_lo, f_hi):
    """Frequency of the largest spectral peak in [f_lo, f_hi] (Hann window, log-parabolic interpolation)."""
    x = x - np.mean(x)
    X = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    f = np.fft.rfftfreq(len(x), 1.0 / fs)
    band = np.flatnonzero((f >= f_lo) & (f <= f_hi))
    k = band[np.argmax(X[band])]
    a, b, c = np.log(X[k - 1 : k + 2])
    return f[k] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0])


def test_helical_decomposition_matches_textbook():
    F_N, a_n, beta = 1000.0, deg_to_rad(20.0), deg_to_rad(20.0)
    F_t, F_r, F_a = helical_force_components(F_N, a_n, beta)
    a_t = math.atan(math.tan(a_n) / math.cos(beta))
    assert F_t == pytest.approx(F_N * math.cos(a_n) * math.cos(beta), rel=1e-12)
    assert F_r == pytest.approx(F_t * math.tan(a_t), rel=1e-12)  # F_r = F_t tan(alpha_t)
    assert F_a == pytest.approx(F_t * math.tan(beta), rel=1e-12)  # F_a = F_t tan(beta)
    assert math.sqrt(F_t**2 + F_r**2 + F_a**2) == pytest.approx(F_N, rel=1e-12)


def test_free_vibration_matches_analytic_eigenvalues():
    """Constant stiffness, no damping, no backlash: FFT peaks of a free vibration vs the lumped model's modes (0.5 %)."""
    c, fs = 5.0e7, 25000.0
    sys_, _ = planetary(
        Inertia("sun", J_SUN, angle_scale=1.0, speed_scale=1.0),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=1.0),
        table_sp=flat_table(c),
        table_rp=flat_table(c),
        D=0.0,
        backlash=0.0,
    )
    r = simulate(sys_, 0.4, fs, x0={"gear.sp1.deflection": 1e-6, "gear.rp2.deflection": 0.5e-6}, rtol=1e-8, atol=1e-9)
    model = planetary_torsional_model(
        J_sun=J_SUN,
        J_ring=J_RING,
        J_carrier=J_CARRIER,
        J_planet=J_PLANET,
        m_planet=M_PLANET,
        r_b_sun=SP.base_radius1,
        r_b_ring=abs(RP.base_radius2),
        r_b_planet=SP.base_radius2,
        r_carrier=SP.working_centre_distance,
        k_sp=c,
        k_rp=c,
        n_planets=3,
        carrier="fixed",
        beta_b=SP.beta_b,
    )
    f = sorted({round(m.frequency_Hz, 6) for m in model.modes() if m.frequency_Hz > 1.0})
    gear_mode, planet_modes = f[0], f[1:]
    assert peak_frequency(r["ring.speed"], fs, 100.0, 2000.0) == pytest.approx(gear_mode, rel=5e-3)
    found = [peak_frequency(r["gear.planet1.speed"], fs, fm - 12.0, fm + 12.0) for fm in planet_modes]
    for got, want in zip(found, planet_modes):
        assert got == pytest.approx(want, rel=5e-3)
    # no damping: energy is conserved up to the BDF method's own numerical damping of the
    # 5 kHz planet modes (measured 0.16 % over 0.4 s at rtol 1e-8; 1e-4 at rtol 1e-9)
    E = sum(r[f"{b}.kinetic_energy"] for b in ["sun", "ring", *PLANETS]) + sum(
        r[f"{m}.elastic_energy"] for m in _meshes()
    )
    assert np.ptp(E) < 5e-3 * E[0]


def _meshes():
    return [f"gear.{s}{k}" for s in ("sp", "rp") for k in (1, 2, 3)]


def _static(tangential_errors=None):
    """Sun held, ring loaded with 10 N m, heavy damping to settle; returns the final sun-mesh forces."""
    sys_, _ = planetary(
        MotionTarget("sun", J_SUN),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=1.0),
        table_sp=flat_table(5e7),
        table_rp=flat_table(5e7),
        D=0.5,
        tangential_errors=tangential_errors,
        extra=[TorqueRamp("load", 10.0, 0.02)],
        conns=[("load.flange", "ring.flange")],
    )
    r = simulate(sys_, 0.25, 2000.0, rtol=1e-9, atol=1e-10)
    return r, np.array([r[f"gear.sp{k}.force"][-1] for k in (1, 2, 3)])


def test_static_load_sharing_equal_planets():
    r, F = _static()
    # each planet carries T / (N r_b) in the transverse plane; the normal force is that / cos(beta_b)
    T_sun = 10.0 * 19 / 95
    F_expected = T_sun / (3 * SP.base_radius1 * math.cos(SP.beta_b))
    np.testing.assert_allclose(F, F_expected, rtol=1e-3)
    assert r["carrier.torque"][-1] == pytest.approx(-(10.0 + T_sun), rel=1e-3)


def test_planet_position_error_shifts_load_sharing():
    """A planet pin ahead in the sense the sun drives it (tangential error > 0) unloads that planet."""
    _, F = _static(tangential_errors=[0.3e-6, 0.0, 0.0])
    share = F / F.sum()
    assert share[0] < 1 / 3 - 0.02 and share[1] > 1 / 3 and share[2] > 1 / 3
    assert share[1] == pytest.approx(share[2], rel=1e-6)
    _, F = _static(tangential_errors=[-0.3e-6, 0.0, 0.0])
    assert F[0] / F.sum() > 1 / 3 + 0.02


def _constant_speed_run(phasing, full=False, w_sun=100.0):
    """Sun driven at constant speed, ring loaded 10 N m, ISO table; sun torque from the meshes (N m) and fs."""
    table_sp = generate_mesh_stiffness(SP, LOADS, n_angle=64)
    table_rp = generate_mesh_stiffness(RP, LOADS, n_angle=64)
    fs = 20000.0
    ring = Inertia("ring", J_RING, angle_scale=1.0, speed_scale=10.0)
    sys_, gear = planetary(
        MotionTarget("sun", J_SUN, speed=w_sun),
        ring,
        table_sp=table_sp,
        table_rp=table_rp,
        D=0.3,
        phasing=phasing,
        extra=[TorqueRamp("load", 10.0, 1e-3)],
        conns=[("load.flange", "ring.flange")],
    )
    x0 = {"ring.speed": -w_sun * 19 / 95, **{f"{p}.speed": -w_sun * 19 / 38 for p in PLANETS}}
    x0 |= {f"{m}.deflection": 1.5e-6 for m in gear.meshes}
    r = simulate(sys_, 0.3, fs, x0=x0, rtol=1e-7, atol=1e-8)
    if full:
        return r
    m = r.t >= 0.15
    sun_torque = r["gear.sun_torque"][m]
    ring_torque = r["gear.ring_torque"][m]
    np.testing.assert_allclose(sun_torque, sum(r[f"gear.sp{k}.wheel_torque"] for k in (1, 2, 3))[m], rtol=1e-12)
    f_mesh = 19 * w_sun / (2 * math.pi)
    return sun_torque, ring_torque, fs, f_mesh


def _amplitude(x, fs, f):
    """Amplitude of the component at frequency f (least-squares fit of a sine and cosine)."""
    t = np.arange(len(x)) / fs
    A = np.column_stack([np.cos(2 * math.pi * f * t), np.sin(2 * math.pi * f * t), np.ones_like(t)])
    a, b, _ = np.linalg.lstsq(A, x, rcond=None)[0]
    return math.hypot(a, b)


def test_geometric_phasing_cancels_the_mesh_fundamental():
    """z_s = 19, z_r = 95, 3 equal planets: order 95 (w.r.t. the ring) on sun and ring < 1 % of in-phase."""
    s_in, r_in, fs, f_mesh = _constant_speed_run("in-phase")
    s_geo, r_geo, _, _ = _constant_speed_run("geometric")
    a_in, a_geo = _amplitude(s_in, fs, f_mesh), _amplitude(s_geo, fs, f_mesh)
    b_in, b_geo = _amplitude(r_in, fs, f_mesh), _amplitude(r_geo, fs, f_mesh)
    assert a_in > 1e-3 * abs(np.mean(s_in)) and b_in > 1e-3 * abs(np.mean(r_in))  # in-phase keeps it
    assert a_geo < 0.01 * a_in and b_geo < 0.01 * b_in
    # the third mesh harmonic (order 285) is not cancelled by three planets
    assert _amplitude(s_geo, fs, 3 * f_mesh) > 0.3 * _amplitude(s_in, fs, 3 * f_mesh)


def test_carrier_torque_orders_95_and_190_with_in_phase_meshing():
    """Order tracking of the run's carrier torque against the ring angle: in-phase planets give orders 95 and 190."""
    from workbench.signals import dominant_orders, order_spectrum

    runs = {ph: _constant_speed_run(ph, full=True, w_sun=400.0) for ph in ("in-phase", "geometric")}  # 1.9 ring revs
    amp = {}
    for ph, r in runs.items():
        m = r.t >= 0.15
        x = r["carrier.torque"][m]
        amp[ph] = order_spectrum(r.t[m], x - x.mean(), r["ring.angle"][m])
        if ph == "in-phase":
            orders, _ = dominant_orders(r.t[m], x - x.mean(), r["ring.angle"][m], n=2, min_order=5.0)
            assert sorted(round(o) for o in orders) == [95, 190]
    assert amp["geometric"].at(95) < 0.01 * amp["in-phase"].at(95)


def test_mesh_phases_of_geometric_phasing():
    sp, rp = mesh_phases(19, 95, [0.0, 2 * math.pi / 3, 4 * math.pi / 3], "geometric")
    np.testing.assert_allclose(np.array(sp) / (2 * math.pi), [0.0, 2 / 3, 1 / 3], atol=1e-12)
    np.testing.assert_allclose(np.array(rp) / (2 * math.pi), [0.0, 2 / 3, 1 / 3], atol=1e-12)
    assert mesh_phases(19, 95, [0.0, 1.0], "in-phase") == ([0.0, 0.0], [0.0, 0.0])


def test_power_balance_with_varying_stiffness():
    """∫P_ext dt = ΔE_kin + ΔV + ∫P_damp − ∫P_param, within 1 % of the transmitted energy."""
    table_sp = generate_mesh_stiffness(SP, LOADS, n_angle=64)
    table_rp = generate_mesh_stiffness(RP, LOADS, n_angle=64)
    sun = Inertia("sun", J_SUN, angle_scale=10.0, speed_scale=100.0)
    ring = Inertia("ring", J_RING, angle_scale=10.0, speed_scale=100.0)
    sys_, gear = planetary(
        sun,
        ring,
        table_sp=table_sp,
        table_rp=table_rp,
        D=0.05,
        extra=[TorqueRamp("drive", 3.0, 0.05), TorqueRamp("load", 10.0, 0.05)],
        conns=[("drive.flange", "sun.flange"), ("load.flange", "ring.flange")],
    )
    x0 = {"sun.speed": 200.0, "ring.speed": -40.0, **{f"{p}.speed": -100.0 for p in PLANETS}}
    r = simulate(sys_, 0.15, 40000.0, x0=x0, rtol=1e-8, atol=1e-9)

    def integral(p):
        return np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(r.t))

    p_ext = r["drive.power"] + r["load.power"] + r["carrier.power_in"]
    ekin = sum(r[f"{b}.kinetic_energy"] for b in ["sun", "ring", *PLANETS])
    V = sum(r[f"{m}.elastic_energy"] for m in gear.meshes)
    damp = integral(sum(r[f"{m}.damping_power"] for m in gear.meshes))
    param = integral(sum(r[f"{m}.parametric_power"] for m in gear.meshes))
    transmitted = integral(np.abs(r["load.torque"] * r["ring.speed"]))
    residual = integral(p_ext) - (ekin[-1] - ekin[0] + V[-1] - V[0] + damp - param)
    assert transmitted > 25.0  # J
    assert abs(residual) < 0.01 * transmitted
    assert damp > 0.0 and np.all(np.array([r[f"{m}.damping_power"] for m in gear.meshes]) > -1e-9)


def test_each_mesh_energy_account_closes():
    """Per mesh: ∫F_N dδ/dt dt = ΔV − ∫P_param dt + ∫P_damp dt (the mesh element's docstring). The integrals
    are states of the run (error-controlled at their own size), so the account must close to the solver's
    tolerance; an elastic energy that is not the integral of the spring force, or a parametric power that is
    not ∂V/∂φ dφ/dt, would leave a residual far above it (an 8-point Gauss quadrature of V left 2e-3 here; exact: ~2e-6)."""
    from workbench.control.basic import Integrator

    table_sp = generate_mesh_stiffness(SP, LOADS, n_angle=64)
    table_rp = generate_mesh_stiffness(RP, LOADS, n_angle=64)
    sun = Inertia("sun", J_SUN, angle_scale=10.0, speed_scale=100.0)
    ring = Inertia("ring", J_RING, angle_scale=10.0, speed_scale=100.0)
    meshes = ["gear.sp1", "gear.rp1"]
    extra = [TorqueRamp("drive", 3.0, 0.05), TorqueRamp("load", 10.0, 0.05)]
    extra += [Integrator(f"W.{m}.{k}", scale=1e-4) for m in meshes for k in ("power", "damping", "param")]
    conns = [("drive.flange", "sun.flange"), ("load.flange", "ring.flange")]
    for m in meshes:
        conns += [(f"{m}.power", f"W.{m}.power.u"), (f"{m}.damping_power", f"W.{m}.damping.u")]
        conns += [(f"{m}.parametric_power", f"W.{m}.param.u")]
    sys_, _ = planetary(sun, ring, table_sp=table_sp, table_rp=table_rp, D=0.05, extra=extra, conns=conns)
    x0 = {"sun.speed": 200.0, "ring.speed": -40.0, **{f"{p}.speed": -100.0 for p in PLANETS}}
    r = simulate(sys_, 0.05, 20000.0, x0=x0, rtol=1e-9, atol=1e-9)
    for m in meshes:
        W, damp, param = (float(r[f"W.{m}.{k}.y"][-1]) for k in ("power", "damping", "param"))
        dV = float(r[f"{m}.elastic_energy"][-1] - r[f"{m}.elastic_energy"][0])
        terms = abs(dV) + abs(param) + abs(damp)
        assert terms > 1e-6 and abs(param) > 1e-3 * terms  # the stiffness variation does work here
        assert abs(W - (dV - param + damp)) < 1e-5 * terms, (m, W, dV, param, damp)


def test_table_clamping_is_counted_and_warned():
    table = MeshStiffnessTable([0.0, math.pi], [0.0, 50.0], np.full((2, 2), 5e7))  # 75 N per mesh exceeds 50 N
    with pytest.warns(TableClampWarning, match="clamped"):
        r, F = _static_with(table)
    info = r.meta["table_clamping"]
    assert set(info) == {f"{m}.load_clamp" for m in _meshes()}
    rec = info["gear.rp1.load_clamp"]
    assert 0.5 < rec["fraction"] < 1.0
    assert rec["max"] == pytest.approx(np.max(r["gear.rp1.load"]) - 50.0, rel=1e-6)
    assert F[0] == pytest.approx(10.0 / (3 * abs(RP.base_radius2) * math.cos(RP.beta_b)), rel=1e-3)  # still in balance


def _static_with(table):
    sys_, _ = planetary(
        MotionTarget("sun", J_SUN),
        Inertia("ring", J_RING, angle_scale=1.0, speed_scale=1.0),
        table_sp=table,
        table_rp=table,
        D=0.5,
        extra=[TorqueRamp("load", 10.0, 0.02)],
        conns=[("load.flange", "ring.flange")],
    )
    r = simulate(sys_, 0.2, 2000.0, rtol=1e-9, atol=1e-10)
    return r, np.array([r[f"gear.rp{k}.force"][-1] for k in (1, 2, 3)])


def test_bad_input():
    t = flat_table(5e7)
    with pytest.raises(InputError) as e:
        GearMesh("gear.x", SP, t, D=-0.1)
    assert e.value.field == "gear.x.D"
    with pytest.raises(InputError) as e:
        check_planet_angles(19, 95, [0.0, deg_to_rad(100.0), deg_to_rad(240.0)])
    assert e.value.field == "planet_angles" and "planet 2" in str(e.value)
    check_planet_angles(19, 95, [0.0, 2 * math.pi * 37 / 114, 2 * math.pi * 77 / 114])  # unequal but assemblable
    with pytest.raises(InputError, match="unknown mesh phasing"):
        mesh_phases(19, 95, [0.0], "random")
    with pytest.raises(InputError) as e:
        DynamicPlanetaryGear("gear", SP, RP, 3, t, t, J_planet=J_PLANET, tangential_errors=[0.0])
    assert e.value.field == "tangential_errors"
    steep = MeshStiffnessTable([0.0, math.pi], [0.0, 10.0, 20.0], [[1e7, 1e8, 1e9]] * 2)
    with pytest.raises(InputError, match="grows too fast"):
        GearMesh("gear.y", SP, steep)
