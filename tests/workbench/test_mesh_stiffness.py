"""Gear geometry, ISO 6336-1 mesh stiffness and the 2-D mesh stiffness table.

Worked example
--------------
Two KISSsoft (Release 03/2017, "Calculation method ISO 6336:2006 Method B")
reports published in the open-source repository gfsReboucas/Drivetrain
(NREL 5 MW wind-turbine gearbox, commit 2a41bf1ce829b76800693e2b52c91e5f74d074d4):

* ``@NREL_5MW/stage_01.rtf``, spur planetary stage: m_n = 45 mm, alpha_n = 20°,
  beta = 0, b = 491 mm, z = 19 (sun) / 17 (planet) / -56 (ring),
  x = 0.6170 / 0.8021 / -0.5013, tip alteration k*m_n = -10.861 mm (sun and
  planet), a = 863 mm, C_M = 0.800, C_R = 0.862 (rim, bs/b = 0.25),
  C_B = 0.975. Printed: eps_alpha = 1.115 (sun–planet) / 1.278 (planet–ring);
  c' = 12.362 / 13.289 N/(mm µm); c_gamma_alpha = 13.426 / 16.063 N/(mm µm).
* ``@NREL_5MW/stage_03.rtf``, helical parallel stage: m_n = 14 mm,
  alpha_n = 20°, beta = 10°, b = 360 mm, z = 24 / 95, x = 0.4800 / 0.6691,
  k*m_n = -0.938 mm, a = 861 mm, C_R = 0.898, C_B = 0.975. Printed:
  z_n = 25.037 / 99.104, eps_alpha = 1.463, eps_beta = 1.421,
  eps_gamma = 2.884, c' = 13.832 N/(mm µm), c_gamma_alpha = 18.632 N/(mm µm).

ISO 6336-1:2019 keeps the method-B formulas of the 2006 edition used there.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from workbench.components.gear_geometry import GearGeometry, planetary_pairs
from workbench.errors import InputError
from workbench.maps import mesh_stiffness as ms
from workbench.maps.mesh_stiffness import MeshStiffnessTable, generate_mesh_stiffness

MM = 1e-3
DEG = math.pi / 180
ISO_UNIT = ms.N_PER_MM_UM  # 1 N/(mm µm) in N/m²


# ----------------------------------------------------------------- fixtures
def kisssoft_planetary():
    """Sun–planet and planet–ring pairs of KISSsoft report stage_01.rtf (see module docstring)."""
    k = -10.861 / 45.0
    sun_planet = GearGeometry(19, 17, 45 * MM, 20 * DEG, 0.0, 491 * MM, x1=0.6170, x2=0.8021, k1=k, k2=k)
    planet_ring = GearGeometry(17, 56, 45 * MM, 20 * DEG, 0.0, 491 * MM, x1=0.8021, x2=-0.5013, k1=k, internal=True)
    return sun_planet, planet_ring


def kisssoft_helical():
    """Helical pair of KISSsoft report stage_03.rtf (see module docstring)."""
    k = -0.938 / 14.0
    return GearGeometry(
        24, 95, 14 * MM, 20 * DEG, 10 * DEG, 360 * MM, x1=0.48, x2=0.6691, k1=k, k2=k, centre_distance=861 * MM
    )


def reference_pairs():
    """The assumed KinelectricDrive gear: m_n 1 mm, 20°, beta 20°, b 15 mm, 19/38/95."""
    return planetary_pairs(19, 38, 95, 1.0 * MM, 20 * DEG, 20 * DEG, 15 * MM)


def small_table(include_end=True):
    pair, _ = reference_pairs()
    return generate_mesh_stiffness(pair, [0.0, 200.0, 1000.0, 3000.0], n_angle=48, include_end_point=include_end)


# ----------------------------------------------------------------- geometry
def test_contact_ratios_match_kisssoft_planetary_stage():
    """stage_01.rtf: eps_alpha 1.115 / 1.278, a_w 863 mm, alpha_wt 28.118° / 17.161°."""
    sun_planet, planet_ring = kisssoft_planetary()
    assert sun_planet.eps_alpha == pytest.approx(1.115, abs=1.5e-3)
    assert planet_ring.eps_alpha == pytest.approx(1.278, abs=1.5e-3)
    assert sun_planet.path_of_contact == pytest.approx(148.093 * MM, rel=1e-3)
    assert planet_ring.path_of_contact == pytest.approx(169.815 * MM, rel=1e-3)
    for pair, alpha_wt in ((sun_planet, 28.118), (planet_ring, 17.161)):
        assert pair.working_centre_distance == pytest.approx(863.0 * MM, rel=1e-5)
        assert pair.working_pressure_angle / DEG == pytest.approx(alpha_wt, abs=2e-3)
    assert planet_ring.tip_radius2 * 2 == pytest.approx(2475.118 * MM, rel=1e-6)
    assert sun_planet.eps_beta == 0.0


def test_contact_ratios_match_kisssoft_helical_stage():
    """stage_03.rtf: eps_alpha 1.463, eps_beta 1.421, eps_gamma 2.884, z_n 25.037 / 99.104."""
    pair = kisssoft_helical()
    assert pair.eps_alpha == pytest.approx(1.463, abs=1.5e-3)
    assert pair.eps_beta == pytest.approx(1.421, abs=1e-3)
    assert pair.eps_gamma == pytest.approx(2.884, abs=2e-3)
    assert pair.virtual_teeth1 == pytest.approx(25.037, abs=1e-3)
    assert pair.virtual_teeth2 == pytest.approx(99.104, abs=1e-3)
    assert pair.beta_b / DEG == pytest.approx(9.391, abs=1e-3)
    assert pair.alpha_t / DEG == pytest.approx(20.284, abs=1e-3)
    assert pair.base_pitch_t == pytest.approx(41.891 * MM, rel=1e-4)


def test_eps_beta_definition_and_reference_gear():
    sun_planet, planet_ring = reference_pairs()
    expected = 15 * MM * math.sin(20 * DEG) / (math.pi * 1 * MM)
    assert sun_planet.eps_beta == pytest.approx(expected, rel=1e-14)
    assert planet_ring.eps_beta == pytest.approx(expected, rel=1e-14)
    # unshifted gears: working = reference centre distance, equal for both meshes (coaxial)
    assert sun_planet.working_centre_distance == pytest.approx(planet_ring.working_centre_distance, rel=1e-12)
    assert sun_planet.working_pressure_angle == pytest.approx(sun_planet.alpha_t, rel=1e-9)


def test_internal_path_of_contact_formula():
    """Internal pair: g_alpha = sqrt(ra1²-rb1²) - sqrt(ra2²-rb2²) + a_w sin(alpha_wt) (unshifted)."""
    _, ring = reference_pairs()
    g = (
        math.sqrt(ring.tip_radius1**2 - ring.base_radius1**2)
        - math.sqrt(ring.tip_radius2**2 - ring.base_radius2**2)
        + (ring.z2 - ring.z1) * ring.transverse_module / 2 * math.sin(ring.alpha_t)
    )
    assert ring.path_of_contact == pytest.approx(g, rel=1e-12)
    assert ring.tip_radius2 == pytest.approx(ring.pitch_radius2 - 1 * MM, rel=1e-12)


# ----------------------------------------------------------------- ISO 6336
@pytest.mark.parametrize(
    "which, C_R, c_single, c_mesh",
    [
        ("sun_planet", 0.862, 12.362, 13.426),
        ("planet_ring", 0.862, 13.289, 16.063),
        ("helical", 0.898, 13.832, 18.632),
    ],
)
def test_iso_stiffness_matches_kisssoft(which, C_R, c_single, c_mesh):
    """c' and c_gamma_alpha within 3 % of the KISSsoft reports (actually < 0.1 %).

    The planet–ring value checks the internal-gear rule (z_n2 = infinity);
    the sun–planet value checks that gear 1 of the ISO formula is the
    pinion (17 teeth) even though the sun (19) is gear 1 of the pair.
    """
    sun_planet, planet_ring = kisssoft_planetary()
    pair = {"sun_planet": sun_planet, "planet_ring": planet_ring, "helical": kisssoft_helical()}[which]
    assert ms.single_stiffness(pair, C_R=C_R) / ISO_UNIT == pytest.approx(c_single, rel=0.03)
    assert ms.mesh_stiffness(pair, C_R=C_R) / ISO_UNIT == pytest.approx(c_mesh, rel=0.03)
    # tighter check that the formulas are the same, not just close
    assert ms.single_stiffness(pair, C_R=C_R) / ISO_UNIT == pytest.approx(c_single, rel=1e-3)


def test_basic_rack_factor_and_factors():
    assert ms.basic_rack_factor(20 * DEG) == pytest.approx(0.975, rel=1e-14)
    assert ms.basic_rack_factor(20 * DEG, dedendum=1.2) == pytest.approx(1.0, rel=1e-14)
    pair, _ = reference_pairs()
    c_th = ms.theoretical_single_stiffness(pair)
    assert ms.single_stiffness(pair) == pytest.approx(c_th * 0.8 * 0.975 * math.cos(20 * DEG), rel=1e-14)
    assert ms.mesh_stiffness(pair) == pytest.approx(ms.single_stiffness(pair) * (0.75 * pair.eps_alpha + 0.25))
    with pytest.raises(InputError) as e:
        ms.single_stiffness(pair, C_R=0.0)
    assert e.value.field == "C_R"


def test_low_load_law_exponent():
    """Below 100 N/mm the stiffness scales with (F_t K_A / b / 100 N/mm)^0.25; above it is constant."""
    pair, _ = reference_pairs()
    f_t_100 = 100.0 * 1e3 * pair.b  # F_t at 100 N/mm
    loads_n = ms.normal_load(np.array([0.05, 0.2, 0.8, 1.0, 2.0]) * f_t_100, pair)
    table = generate_mesh_stiffness(pair, loads_n, n_angle=32)
    means = table.mean_stiffness(loads_n)
    slope = np.diff(np.log(means[:4])) / np.diff(np.log(loads_n[:4]))
    np.testing.assert_allclose(slope, 0.25, rtol=1e-12)
    assert means[3] == pytest.approx(means[4], rel=1e-14)
    assert ms.low_load_factor(25e3) == pytest.approx(0.25**0.25, rel=1e-14)
    assert ms.low_load_factor(2e5) == 1.0
    # application factor enters the line load
    t2 = generate_mesh_stiffness(pair, loads_n, n_angle=32, application_factor=4.0)
    assert t2.mean_stiffness(loads_n[0]) == pytest.approx(means[0] * 4.0**0.25, rel=1e-12)


def test_low_load_floor_keeps_stiffness_positive_at_zero_load():
    pair, _ = reference_pairs()
    table = generate_mesh_stiffness(pair, [0.0, 10.0], n_angle=16)
    k_full = ms.total_stiffness(ms.mesh_stiffness(pair), pair.b)
    assert table.mean_stiffness(0.0) == pytest.approx(k_full * 0.01**0.25, rel=1e-12)
    assert np.all(table.values > 0)


# ----------------------------------------------------------------- angle shape
def test_contact_line_length_mean_and_spur_steps():
    phi = np.arange(20000) * (2 * math.pi / 20000)
    L = ms.contact_line_length(phi, 1.6, 1.3, b=0.02, beta_b=0.3)
    assert L.mean() == pytest.approx(1.6 * 0.02 / math.cos(0.3), rel=1e-4)
    spur = ms.contact_line_length(np.array([0.1, 0.49, 0.51, 0.9]) * 2 * math.pi, 1.5, 0.0, b=1.0)
    np.testing.assert_array_equal(spur, [2.0, 2.0, 1.0, 1.0])
    # integer overlap ratio: constant total contact-line length
    flat = ms.contact_line_length(phi[::100], 1.37, 2.0, b=1.0)
    np.testing.assert_allclose(flat, 1.37, rtol=1e-12)


def test_tooth_profile_weight_of_one_equals_analytic():
    phi = np.linspace(0, 2 * math.pi, 50)
    a = ms.contact_line_length(phi, 1.49, 1.63)
    w = ms.contact_line_length(phi, 1.49, 1.63, tooth_profile=lambda s: np.ones_like(s), n_face=4000)
    np.testing.assert_allclose(w, a, atol=2e-3)


@pytest.mark.parametrize("mesh", [0, 1])
def test_table_mean_equals_iso_mesh_stiffness(mesh):
    """Period mean of the table at >= 100 N/mm equals c_gamma_alpha * b (both meshes, both layouts)."""
    pair = reference_pairs()[mesh]
    k_mean = ms.total_stiffness(ms.mesh_stiffness(pair), pair.b)
    high = float(ms.normal_load(150e3 * pair.b, pair))
    for include_end in (True, False):
        table = generate_mesh_stiffness(pair, [0.0, high], n_angle=64, include_end_point=include_end)
        assert table.mean_stiffness(high) == pytest.approx(k_mean, rel=1e-12)
    # the shape itself has mean 1 (analytic, fine grid)
    phi = np.arange(8192) * (2 * math.pi / 8192)
    assert ms.stiffness_shape(phi, pair).mean() == pytest.approx(1.0, rel=1e-4)


def test_spur_table_mean_with_tooth_profile():
    sun_planet, _ = kisssoft_planetary()
    table = generate_mesh_stiffness(
        sun_planet, [0.0, 1e6], n_angle=90, tooth_profile=lambda s: 1.0 - 0.3 * (2 * s - 1) ** 2
    )
    k_mean = ms.total_stiffness(ms.mesh_stiffness(sun_planet), sun_planet.b)
    assert table.mean_stiffness(1e6) == pytest.approx(k_mean, rel=1e-12)
    assert table.values.max() / table.values.min() > 1.3  # one vs two tooth pairs


# ----------------------------------------------------------------- evaluation
@pytest.mark.parametrize("include_end", [True, False])
def test_periodic_wrap_and_load_clamping(include_end):
    table = small_table(include_end)
    phi = np.linspace(-7.0, 7.0, 37)
    for shift in (2 * math.pi, -2 * math.pi, 4 * math.pi):
        np.testing.assert_allclose(table.evaluate(phi + shift, 500.0), table.evaluate(phi, 500.0), rtol=1e-12)
    np.testing.assert_allclose(table.evaluate(phi, 1e5), table.evaluate(phi, 3000.0), rtol=0)
    np.testing.assert_allclose(table.evaluate(phi, -10.0), table.evaluate(phi, 0.0), rtol=0)

    p, f = ca.MX.sym("phi"), ca.MX.sym("F")
    fun = ca.Function("k", [p, f], list(table.casadi(p, f)))
    for x in (0.4, 2.5):
        c0 = float(fun(x, 500.0)[0])
        for shift in (2 * math.pi, -2 * math.pi):
            assert float(fun(x + shift, 500.0)[0]) == pytest.approx(c0, rel=1e-12)
    c, low, high = fun(1.0, -25.0)
    assert (float(low), float(high)) == (25.0, 0.0)
    assert float(c) == pytest.approx(table.evaluate(1.0, 0.0), rel=1e-12)
    c, low, high = fun(1.0, 3500.0)
    assert (float(low), float(high)) == (0.0, 500.0)
    c, low, high = fun(1.0, 1000.0)
    assert (float(low), float(high)) == (0.0, 0.0)


@pytest.mark.parametrize("include_end", [True, False])
def test_casadi_equals_numpy(include_end):
    table = small_table(include_end)
    rng = np.random.default_rng(1)
    phi = np.concatenate([rng.uniform(-20.0, 20.0, 200), table.angle, [2 * math.pi, -2 * math.pi, 0.0]])
    load = np.concatenate([rng.uniform(-100.0, 3500.0, 200), np.full(table.angle.size + 3, 700.0)])
    p, f = ca.MX.sym("phi"), ca.MX.sym("F")
    fun = ca.Function("k", [p, f], [table.casadi(p, f)[0]]).map(phi.size)
    c_casadi = np.asarray(fun(phi[None, :], load[None, :])).ravel()
    np.testing.assert_allclose(c_casadi, table.evaluate(phi, load), rtol=1e-12, atol=0)


def test_scaled():
    table = small_table()
    twice = table.scaled(2.0)
    np.testing.assert_allclose(twice.values, 2 * table.values, rtol=1e-15)
    with pytest.raises(InputError) as e:
        table.scaled(-1.0)
    assert e.value.field == "factor"


# ----------------------------------------------------------------- bad inputs
def _good():
    angle = np.linspace(0, 2 * math.pi, 5)
    load = np.array([0.0, 100.0, 200.0])
    values = np.full((5, 3), 1e8)
    return angle, load, values


def test_bad_table_inputs_name_the_field():
    angle, load, values = _good()
    MeshStiffnessTable(angle, load, values)  # the good one passes

    cases = [
        ((angle[[0, 2, 1, 3, 4]], load, values), "mesh_stiffness.angle"),  # non-monotonic angle
        ((angle, load[[0, 2, 1]], values), "mesh_stiffness.load"),  # non-monotonic load
        ((angle + 0.1, load, values), "mesh_stiffness.angle"),  # does not start at 0
        ((np.linspace(0, 7.0, 5), load, values), "mesh_stiffness.angle"),  # more than a period
        ((angle, load - 50.0, values), "mesh_stiffness.load"),  # negative load
        ((angle, load, values[:, :2]), "mesh_stiffness.values"),  # wrong shape
        ((angle, load, values.T), "mesh_stiffness.values"),  # transposed
    ]
    nonperiodic = values.copy()
    nonperiodic[-1, 1] *= 1.01
    cases.append(((angle, load, nonperiodic), "mesh_stiffness.values"))
    negative = values.copy()
    negative[2, 2] = -1.0
    cases.append(((angle, load, negative), "mesh_stiffness.values"))
    zero = values.copy()
    zero[1, 0] = 0.0
    cases.append(((angle, load, zero), "mesh_stiffness.values"))
    nan = values.copy()
    nan[1, 1] = np.nan
    cases.append(((angle, load, nan), "mesh_stiffness.values"))
    for args, field in cases:
        with pytest.raises(InputError) as e:
            MeshStiffnessTable(*args)
        assert e.value.field == field, (field, str(e.value))


def test_open_period_table_needs_no_equal_rows():
    angle = np.arange(4) * (math.pi / 2)  # excludes 2*pi
    values = np.array([[1e8, 2e8], [1.1e8, 2.1e8], [1.2e8, 2.2e8], [1.3e8, 2.3e8]])
    table = MeshStiffnessTable(angle, [0.0, 1.0], values)
    assert not table.includes_end_point
    # between the last point and 2*pi the interpolation closes the period
    assert table.evaluate(1.75 * math.pi, 0.0) == pytest.approx(0.5 * (1.3e8 + 1e8), rel=1e-14)


def test_bad_gear_inputs_name_the_field():
    ok = dict(z1=19, z2=38, m_n=1e-3, alpha_n=20 * DEG, beta=20 * DEG, b=15e-3)
    GearGeometry(**ok)
    cases = [
        (dict(m_n=0.0), "m_n"),
        (dict(m_n=-1e-3), "m_n"),
        (dict(b=0.0), "b"),
        (dict(alpha_n=0.0), "alpha_n"),
        (dict(alpha_n=math.pi / 2), "alpha_n"),
        (dict(beta=-0.1), "beta"),
        (dict(beta=math.pi / 2), "beta"),
        (dict(z1=4), "z1"),
        (dict(z2=3), "z2"),
        (dict(z1=19.5), "z1"),
        (dict(z2=25, internal=True), "z2"),
        (dict(x1=-3.0), "x1"),
    ]
    for change, field in cases:
        with pytest.raises(InputError) as e:
            GearGeometry(**{**ok, **change})
        assert e.value.field == field, (change, str(e.value))


def test_ring_tooth_number_must_fit_sun_and_planets():
    with pytest.raises(InputError) as e:
        planetary_pairs(19, 38, 96, 1e-3, 20 * DEG, 20 * DEG, 15e-3)
    assert e.value.field == "z_ring"
    sun_planet, planet_ring = planetary_pairs(19, 38, 95, 1e-3, 20 * DEG, 20 * DEG, 15e-3)
    assert not sun_planet.internal and planet_ring.internal
    assert (planet_ring.z1, planet_ring.z2) == (38, 95)


def test_generator_rejects_bad_loads():
    pair, _ = reference_pairs()
    with pytest.raises(InputError) as e:
        generate_mesh_stiffness(pair, [100.0, 50.0])
    assert e.value.field == "mesh_stiffness.load"
    with pytest.raises(InputError) as e:
        generate_mesh_stiffness(pair, [-1.0, 50.0])
    assert e.value.field == "mesh_stiffness.load"


# ----------------------------------------------------------------- I/O
@pytest.mark.parametrize("include_end", [True, False])
def test_npz_round_trip(tmp_path, include_end):
    table = small_table(include_end)
    path = tmp_path / "k.npz"
    table.save_npz(path)
    back = MeshStiffnessTable.from_npz(path)
    np.testing.assert_array_equal(back.angle, table.angle)
    np.testing.assert_array_equal(back.load, table.load)
    np.testing.assert_array_equal(back.values, table.values)


@pytest.mark.parametrize("angle_unit, load_unit", [("rad", "N"), ("deg", "kN")])
def test_csv_round_trip(tmp_path, angle_unit, load_unit):
    table = small_table()
    path = tmp_path / "k.csv"
    table.to_csv(path, angle_unit=angle_unit, load_unit=load_unit)
    back = MeshStiffnessTable.from_csv(path, angle_unit=angle_unit, load_unit=load_unit)
    np.testing.assert_allclose(back.angle, table.angle, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(back.load, table.load, rtol=1e-14)
    np.testing.assert_array_equal(back.values, table.values)


def test_csv_documented_example(tmp_path):
    path = tmp_path / "k.csv"
    path.write_text(
        "# mesh stiffness [N/m]\n"
        "phase_deg\\load_N, 0, 500, 1500\n"
        "0,   1.9e8, 2.6e8, 3.3e8\n"
        "120, 2.1e8, 2.9e8, 3.6e8\n"
        "240, 2.0e8, 2.7e8, 3.4e8\n"
    )
    table = MeshStiffnessTable.from_csv(path, angle_unit="deg")
    np.testing.assert_allclose(table.angle, [0, 2 * math.pi / 3, 4 * math.pi / 3])
    assert table.evaluate(2 * math.pi / 3, 1000.0) == pytest.approx(0.5 * (2.9e8 + 3.6e8))
    path.write_text("x, 0, 500\n0, 1e8, abc\n")
    with pytest.raises(InputError) as e:
        MeshStiffnessTable.from_csv(path)
    assert e.value.field == "mesh_stiffness.values"
    with pytest.raises(InputError) as e:
        MeshStiffnessTable.from_csv(path, angle_unit="grad")
    assert e.value.field == "angle_unit"


# ----------------------------------------------------------------- plot
def test_plot_mesh_stiffness_smoke():
    from workbench.plots.mesh import plot_mesh_stiffness

    table = small_table()
    fig, ax = plot_mesh_stiffness(table, loads=[0.0, 1000.0, 3000.0])
    assert len(ax.get_lines()) == 3
    assert "deg" in ax.get_xlabel() and "N/m" in ax.get_ylabel()
    assert ax.get_xlim() == (0.0, 360.0)
    fig2, ax2 = plot_mesh_stiffness(table)
    assert len(ax2.get_lines()) == 4


def test_own_load_elastic_energy_is_the_integral_of_the_spring_force():
    """V(φ, δ) = ∫₀^δ F(φ, s) ds against adaptive quadrature of the force, and ∂V/∂δ = F exactly (CasADi):
    the mesh's energy account (power = dV/dt − parametric power + damping power) rests on both."""
    from scipy.integrate import quad

    sp, _ = planetary_pairs(30, 30, 90, 1.5e-3, math.radians(20.0), math.radians(15.0), 20e-3)
    table = generate_mesh_stiffness(sp, (0.0, 20.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1500.0), n_angle=32)
    phi = 0.7
    d = np.array([1e-8, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5])  # from the first load segment to beyond the axis
    assert float(table.own_load_force(phi, d[-1])) > table.load[-1]  # the last point is clamped
    # the force has kinks where it passes the load axis' points (at δ_i = F_i / c(φ, F_i)): tell quad where
    kinks = [F / float(table.evaluate(phi, F)) for F in table.load[1:]]

    def integral(x):
        inside = [k for k in kinks if 0.0 < k < x]
        f = lambda s: float(table.own_load_force(phi, s))  # noqa: E731
        return quad(f, 0.0, x, points=inside or None, limit=200, epsabs=0.0, epsrel=1e-12)[0]

    reference = [integral(x) for x in d]
    np.testing.assert_allclose(table.own_load_energy(phi, d), reference, rtol=1e-8)
    a, x = ca.MX.sym("phi"), ca.MX.sym("d")
    V = table.casadi_own_load_energy(a, x)
    f = ca.Function("V", [a, x], [V, ca.jacobian(V, x)])
    for di, ref in zip(d, reference):
        v, dv = (float(o) for o in f(phi, di))
        assert v == pytest.approx(ref, rel=1e-8)
        assert dv == pytest.approx(float(table.own_load_force(phi, di)), rel=1e-10)


def test_own_load_force_solves_its_law_and_matches_the_numpy_reference():
    """The CasADi own-load force (segment counted, its coefficients looked up) solves F = c(φ, F) δ with c the
    table's bilinear interpolation (an independent evaluation: ``evaluate``), below, on and beyond the
    load axis, at wrapped and negative phases, and equals the numpy reference (every segment solved)."""
    sp, _ = planetary_pairs(30, 30, 90, 1.5e-3, math.radians(20.0), math.radians(15.0), 20e-3)
    table = generate_mesh_stiffness(sp, (0.0, 20.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1500.0), n_angle=32)
    a, x = ca.MX.sym("phi"), ca.MX.sym("d")
    force, secant, clamp = table.casadi_own_load_secant(a, x)
    f = ca.Function("own_load", [a, x], [force, secant, clamp])
    rng = np.random.default_rng(3)
    phis = np.concatenate([rng.uniform(-50.0, 50.0, 12), [0.0, table.period, -table.period, 1e4 + 0.3]])
    for phi in phis:
        # deflections from zero through every load point (their kinks) to beyond the axis
        kinks = np.array([F / float(table.evaluate(phi, F)) for F in table.load])
        d = np.concatenate([[0.0, 1e-9], kinks, kinks * (1 + 1e-9), 0.5 * (kinks[1:] + kinks[:-1]), [2 * kinks[-1]]])
        for di in d:
            F, sec, cl = (float(o) for o in f(phi, di))
            F_ref = float(table.own_load_force(phi, di))
            assert F == pytest.approx(F_ref, rel=1e-12, abs=1e-9)
            on_axis = min(max(F, table.load[0]), table.load[-1])
            assert F == pytest.approx(float(table.evaluate(phi, on_axis)) * di, rel=1e-9, abs=1e-9)
            assert cl == pytest.approx(max(F - table.load[-1], 0.0), abs=1e-9)
            if di > 0:
                assert sec == pytest.approx(F / di, rel=1e-12)


def test_own_load_force_on_a_non_uniform_phase_axis_and_its_slopes():
    """A phase axis with uneven steps (the coefficient table's axis is searched, not divided): the CasADi force
    equals the numpy reference, and its slopes dF/dδ and dF/dφ (what the linearisation uses) equal central
    differences of the reference away from the kinks."""
    angle = np.array([0.0, 0.4, 1.1, 2.0, 3.3, 4.1, 5.5, 2 * math.pi])
    load = np.array([0.0, 100.0, 400.0, 1000.0])
    base = 3e8 * (1.0 + 0.2 * np.cos(angle))[:, None]
    values = base * (1.0 + 0.3 * (load / 1000.0) ** 0.25)[None, :]
    table = MeshStiffnessTable(angle, load, values)
    table.check_own_load_keying()
    a, x = ca.MX.sym("phi"), ca.MX.sym("d")
    force = table.casadi_own_load(a, x)[0]
    f = ca.Function("own_load", [a, x], [force, ca.jacobian(force, x), ca.jacobian(force, a)])
    rng = np.random.default_rng(11)
    for phi, d in zip(rng.uniform(-20.0, 20.0, 40), rng.uniform(0.0, 5e-6, 40)):
        F, dF_dd, dF_dphi = (float(v) for v in f(phi, d))
        assert F == pytest.approx(float(table.own_load_force(phi, d)), rel=1e-12, abs=1e-9)
        hd, hp = 1e-12, 1e-7
        kinks = [L / float(table.evaluate(phi, L)) for L in load]
        if min(abs(d - k) for k in kinks) > 10 * hd and min(abs(table.wrap(phi) - g) for g in angle) > 10 * hp:
            fd = (table.own_load_force(phi, d + hd) - table.own_load_force(phi, d - hd)) / (2 * hd)
            assert dF_dd == pytest.approx(float(fd), rel=1e-5)
            fp = (table.own_load_force(phi + hp, d) - table.own_load_force(phi - hp, d)) / (2 * hp)
            assert dF_dphi == pytest.approx(float(fp), rel=1e-5, abs=1e-6 * abs(F) + 1e-9)


def test_the_casadi_own_load_force_refuses_a_table_its_count_cannot_key():
    """Stiffness growing faster than the load (F / c falling with F): no unique force-deflection law, refused by name."""
    angle = np.linspace(0.0, 2 * math.pi, 9)
    load = np.array([0.0, 100.0, 200.0])
    values = np.tile([1e8, 1e8, 5e8], (angle.size, 1))  # F/c: 0, 1e-6, 4e-7: falls
    table = MeshStiffnessTable(angle, load, values)
    with pytest.raises(InputError, match="mesh_stiffness.values"):
        table.casadi_own_load(ca.MX.sym("phi"), ca.MX.sym("d"))
