"""Modal analysis (linearize.modes) and the torsional planetary (linearize.planetary).

Every frequency is checked against a closed form within 0.1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from linearize import (
    base_helix_angle,
    base_radius,
    equal_mesh_stiffness_for_frequency,
    frequency_for_referred_stiffness,
    modes_from_mass_stiffness,
    modes_from_state_space,
    planetary_torsional_model,
    referred_stiffness_for_frequency,
)
from workbench.errors import InputError

RTOL = 1e-3  # 0.1 %
TWO_PI = 2.0 * math.pi


def elastic(modes):
    return [m for m in modes if m.label != "rigid-body"]


def rigid(modes):
    return [m for m in modes if m.label == "rigid-body"]


# --------------------------------------------------------------------------- two-inertia systems
def test_free_free_two_inertia():
    J1, J2, k = 0.02, 0.5, 1.0e4
    M = np.diag([J1, J2])
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    modes = modes_from_mass_stiffness(M, K, names=["a", "b"])
    assert len(rigid(modes)) == 1 and modes[0].label == "rigid-body"
    assert modes[0].frequency_Hz == 0.0
    assert modes[0].shape["a"] == pytest.approx(modes[0].shape["b"])
    (m,) = elastic(modes)
    f = math.sqrt(k * (1 / J1 + 1 / J2)) / TWO_PI
    assert m.frequency_Hz == pytest.approx(f, rel=RTOL)
    assert m.damped_frequency_Hz == pytest.approx(f, rel=RTOL)
    assert m.damping_ratio == 0.0
    # opposite motion, amplitudes inversely proportional to the inertias
    assert m.shape["a"] / m.shape["b"] == pytest.approx(-J2 / J1, rel=1e-9)
    assert max(abs(v) for v in m.shape.values()) == pytest.approx(1.0)
    assert m.kinetic_energy_share["a"] == pytest.approx(J2 / (J1 + J2), rel=1e-9)
    assert sum(m.kinetic_energy_share.values()) == pytest.approx(1.0, abs=1e-12)


def test_geared_two_inertia_referred():
    """External mesh between gears of base radii r1, r2 (ratio n = r2/r1).

    Closed form: torsional stiffness at shaft 2 is k r2^2, inertia of shaft 1
    referred to shaft 2 is J1 n^2; f = sqrt(k r2^2 (1/J2 + 1/(J1 n^2)))/2pi.
    """
    J1, J2, k, r1, r2 = 3.0e-3, 0.2, 2.0e8, 0.012, 0.048
    n = r2 / r1
    Dm = np.array([[r1, r2]])  # delta = r1 th1 + r2 th2 (external mesh)
    K = k * Dm.T @ Dm
    modes = modes_from_mass_stiffness(np.diag([J1, J2]), K, names=["pinion", "wheel"])
    (r,) = rigid(modes)
    assert r.shape["pinion"] / r.shape["wheel"] == pytest.approx(-n, rel=1e-9)
    (m,) = elastic(modes)
    f = math.sqrt(k * r2**2 * (1 / J2 + 1 / (J1 * n**2))) / TWO_PI
    assert m.frequency_Hz == pytest.approx(f, rel=RTOL)
    # the same through the referred-stiffness helpers
    assert frequency_for_referred_stiffness(k * r2**2, J2, J1 * n**2) == pytest.approx(f, rel=RTOL)


def test_referred_stiffness_round_trip():
    K = referred_stiffness_for_frequency(468.0, 16.79e-3)
    assert K == pytest.approx(16.79e-3 * (TWO_PI * 468.0) ** 2, rel=1e-12)
    assert frequency_for_referred_stiffness(K, 16.79e-3) == pytest.approx(468.0, rel=1e-12)
    K2 = referred_stiffness_for_frequency(559.0, 0.01, 0.03)
    assert frequency_for_referred_stiffness(K2, 0.01, 0.03) == pytest.approx(559.0, rel=1e-12)
    with pytest.raises(InputError) as e:
        referred_stiffness_for_frequency(-1.0, 1.0)
    assert e.value.field == "f_Hz"
    with pytest.raises(InputError) as e:
        frequency_for_referred_stiffness(1.0, 0.0)
    assert e.value.field == "J"


# --------------------------------------------------------------------------- damping
def test_single_damped_oscillator():
    J, k, c = 0.05, 4.0e5, 9.0
    zeta = c / (2.0 * math.sqrt(k * J))
    (m,) = modes_from_mass_stiffness([[J]], [[k]], [[c]], names=["x"])
    f_n = math.sqrt(k / J) / TWO_PI
    assert m.label == "oscillatory"
    assert m.damping_ratio == pytest.approx(zeta, rel=RTOL)
    assert m.frequency_Hz == pytest.approx(f_n, rel=RTOL)
    assert m.damped_frequency_Hz == pytest.approx(f_n * math.sqrt(1 - zeta**2), rel=RTOL)
    assert m.eigenvalue.imag > 0
    assert m.kinetic_energy_share == {"x": pytest.approx(1.0)}


def test_overdamped_oscillator_gives_real_poles():
    J, k = 0.05, 4.0e5
    c = 3.0 * 2.0 * math.sqrt(k * J)  # zeta = 3
    modes = modes_from_mass_stiffness([[J]], [[k]], [[c]], names=["x"])
    assert [m.label for m in modes] == ["real pole", "real pole"]
    wn = math.sqrt(k / J)
    expected = sorted([wn * (3 - math.sqrt(8)), wn * (3 + math.sqrt(8))])
    got = [m.frequency_Hz * TWO_PI for m in modes]
    assert got == pytest.approx(expected, rel=RTOL)
    assert all(m.damping_ratio == pytest.approx(1.0) for m in modes)
    assert all(m.damped_frequency_Hz == 0.0 for m in modes)


def test_state_space_with_extra_state_and_rigid_body():
    """Free-free pair with a damper, plus a first-order lag state (tau) not
    coupled to the mechanics: A's eigenvalues are the rigid body (double 0),
    the damped pair and the real pole -1/tau."""
    J1, J2, k, c, tau = 0.02, 0.5, 1.0e4, 0.4, 2.0e-3
    M = np.diag([J1, J2])
    Kt = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Ct = c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    Minv = np.linalg.inv(M)
    A = np.zeros((5, 5))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Minv @ Kt
    A[2:4, 2:4] = -Minv @ Ct
    A[4, 4] = -1.0 / tau
    names = ["a.angle", "b.angle", "a.speed", "b.speed", "lag.y"]
    modes = modes_from_state_space(A, names, ["a.angle", "b.angle"], ["a.speed", "b.speed"], M)
    labels = [m.label for m in modes]
    assert labels.count("rigid-body") == 1
    assert labels.count("real pole") == 1
    assert labels.count("oscillatory") == 1
    osc = next(m for m in modes if m.label == "oscillatory")
    Jeff = J1 * J2 / (J1 + J2)
    assert osc.frequency_Hz == pytest.approx(math.sqrt(k / Jeff) / TWO_PI, rel=RTOL)
    assert osc.damping_ratio == pytest.approx(c / (2 * math.sqrt(k * Jeff)), rel=RTOL)
    assert sum(osc.kinetic_energy_share.values()) == pytest.approx(1.0, abs=1e-12)
    pole = next(m for m in modes if m.label == "real pole")
    assert pole.frequency_Hz == pytest.approx(1.0 / tau / TWO_PI, rel=RTOL)
    # sorted by frequency after the rigid-body mode
    f = [m.frequency_Hz for m in modes]
    assert f == sorted(f)
    # a control.StateSpace is accepted too
    control = pytest.importorskip("control")
    sys = control.ss(A, np.zeros((5, 1)), np.eye(5), np.zeros((5, 1)))
    again = modes_from_state_space(sys, names, ["a.angle", "b.angle"], ["a.speed", "b.speed"])
    assert [m.frequency_Hz for m in again] == pytest.approx(f, rel=1e-9)
    assert again[1].kinetic_energy_share == {}


# --------------------------------------------------------------------------- planetary, carrier held
def closed_form_carrier_fixed(J_s, J_r, J_p, r_s, r_r, r_p, k_s, k_r, N):
    """Closed form of the carrier-held torsional planetary (sun and ring free).

    Derivation (rotations th, base radii r, meshes
    delta_sn = r_s th_s + r_p th_n, delta_rn = r_r th_r - r_p th_n):

    * planet modes: th_s = th_r = 0, sum_n th_n = 0 (N - 1 independent
      shapes).  The sun and ring then feel no net torque, and each planet is a
      single oscillator of inertia J_p on the two meshes in parallel:
      omega^2 = r_p^2 (k_s + k_r) / J_p, multiplicity N - 1.
    * rotational modes: all planets alike (th_n = th_p).  Reduced 3-DOF system
      M = diag(J_s, J_r, N J_p),
      K = N [[k_s r_s^2, 0, k_s r_s r_p], [0, k_r r_r^2, -k_r r_r r_p],
             [k_s r_s r_p, -k_r r_r r_p, r_p^2 (k_s + k_r)]].
      det K = 0 (rigid rolling), so the two non-zero omega^2 solve
      x^2 - T x + P = 0 with T = tr(M^-1 K) and P the sum of the principal
      2x2 minors of M^-1 K:
      T = N k_s r_s^2/J_s + N k_r r_r^2/J_r + r_p^2 (k_s + k_r)/J_p,
      P = N k_s k_r [N r_s^2 r_r^2/(J_s J_r) + r_s^2 r_p^2/(J_s J_p)
                     + r_r^2 r_p^2/(J_r J_p)].
    Returns (planet-mode f, [rotational f low, high]) in Hz.
    """
    f_planet = math.sqrt(r_p**2 * (k_s + k_r) / J_p) / TWO_PI
    T = N * k_s * r_s**2 / J_s + N * k_r * r_r**2 / J_r + r_p**2 * (k_s + k_r) / J_p
    P = (
        N
        * k_s
        * k_r
        * (N * r_s**2 * r_r**2 / (J_s * J_r) + r_s**2 * r_p**2 / (J_s * J_p) + r_r**2 * r_p**2 / (J_r * J_p))
    )
    disc = math.sqrt(T * T - 4 * P)
    w2 = sorted([(T - disc) / 2, (T + disc) / 2])
    return f_planet, [math.sqrt(x) / TWO_PI for x in w2]


GEAR = dict(
    J_sun=2.0e-3,
    J_ring=9.0e-3,
    J_carrier=4.0e-3,
    J_planet=1.5e-4,
    m_planet=0.3,
    r_b_sun=0.015,
    r_b_ring=0.060,
    r_b_planet=0.0225,
)


@pytest.mark.parametrize("N", [1, 2, 3, 4, 5])
def test_carrier_fixed_planetary_closed_form(N):
    k_s, k_r = 3.0e8, 4.5e8
    model = planetary_torsional_model(**GEAR, r_carrier=None, k_sp=k_s, k_rp=k_r, n_planets=N, carrier="fixed")
    assert model.names == ("sun", "ring") + tuple(f"planet{n + 1}" for n in range(N))
    modes = model.modes()
    assert len(modes) == N + 2
    assert len(rigid(modes)) == 1
    r = rigid(modes)[0]
    # rigid rolling with the carrier held: ring turns r_s/r_r as fast as the sun, opposite
    assert r.shape["ring"] / r.shape["sun"] == pytest.approx(-GEAR["r_b_sun"] / GEAR["r_b_ring"], rel=1e-9)
    f_planet, f_rot = closed_form_carrier_fixed(
        GEAR["J_sun"],
        GEAR["J_ring"],
        GEAR["J_planet"],
        GEAR["r_b_sun"],
        GEAR["r_b_ring"],
        GEAR["r_b_planet"],
        k_s,
        k_r,
        N,
    )
    planet = [m for m in modes if m.label == "planet mode"]
    rot = [m for m in modes if m.label == "rotational mode"]
    assert len(planet) == N - 1
    assert len(rot) == 2
    for m in planet:
        assert m.frequency_Hz == pytest.approx(f_planet, rel=RTOL)
        assert abs(m.shape["sun"]) < 1e-6 and abs(m.shape["ring"]) < 1e-6
        assert sum(m.shape[f"planet{n + 1}"] for n in range(N)) == pytest.approx(0.0, abs=1e-9)
    assert [m.frequency_Hz for m in rot] == pytest.approx(f_rot, rel=RTOL)
    for m in rot:  # rotational modes: all planets move alike
        amps = [m.shape[f"planet{n + 1}"] for n in range(N)]
        assert amps == pytest.approx([amps[0]] * N, rel=1e-6, abs=1e-9)
    for m in modes:
        assert sum(m.kinetic_energy_share.values()) == pytest.approx(1.0, abs=1e-9)
        assert min(m.kinetic_energy_share.values()) >= -1e-12


def test_planetary_sign_convention_mesh_deflections():
    """Carrier held, sun turned +1 rad with the planets and ring rolling: no
    mesh deflects.  Turning the sun alone compresses every sun-planet mesh by
    r_b_sun (external mesh, + sense)."""
    model = planetary_torsional_model(**GEAR, r_carrier=None, k_sp=1e8, k_rp=1e8, n_planets=3)
    rs, rr, rp = GEAR["r_b_sun"], GEAR["r_b_ring"], GEAR["r_b_planet"]
    q = np.zeros(len(model.names))
    q[model.index("sun")] = 1.0
    q[model.index("ring")] = -rs / rr
    for n in range(3):
        q[model.index(f"planet{n + 1}")] = -rs / rp
    assert np.allclose(model.mesh_matrix @ q, 0.0, atol=1e-15)
    q = np.zeros(len(model.names))
    q[model.index("sun")] = 1.0
    d = dict(zip(model.mesh_names, model.mesh_matrix @ q))
    assert d["sp1"] == pytest.approx(rs) and d["rp1"] == 0.0


# --------------------------------------------------------------------------- planetary, carrier free
def test_free_carrier_rigid_modes_follow_willis():
    """Sun, ring and carrier free: two rigid-body modes, both obeying the
    kinematics r_s (th_s - th_c) + r_r (th_r - th_c) = 0; planet modes keep
    the closed-form frequency r_p^2 (k_s + k_r) / J_p with the carrier free."""
    rc = 0.0375 / math.cos(math.radians(22.0))  # r_c cos(alpha) = r_s + r_p = r_r - r_p = 0.0375
    k_s, k_r, N = 3.0e8, 4.5e8, 4
    model = planetary_torsional_model(
        **GEAR,
        r_carrier=rc,
        k_sp=k_s,
        k_rp=k_r,
        n_planets=N,
        carrier="free",
        alpha_sp=math.radians(22.0),
        alpha_rp=math.radians(22.0),
    )
    modes = model.modes()
    rig = rigid(modes)
    assert len(rig) == 2
    rs, rr = GEAR["r_b_sun"], GEAR["r_b_ring"]
    for m in rig:
        s = m.shape
        assert rs * (s["sun"] - s["carrier"]) + rr * (s["ring"] - s["carrier"]) == pytest.approx(0.0, abs=1e-9)
        q = np.array([s[n] for n in model.names])
        assert np.allclose(model.mesh_matrix @ q, 0.0, atol=1e-9)
    f_planet = math.sqrt(GEAR["r_b_planet"] ** 2 * (k_s + k_r) / GEAR["J_planet"]) / TWO_PI
    planet = [m for m in modes if m.label == "planet mode"]
    assert len(planet) == N - 1
    assert [m.frequency_Hz for m in planet] == pytest.approx([f_planet] * (N - 1), rel=RTOL)
    # carrier inertia includes the planets' translation: J_c + N m r_c^2
    i = model.index("carrier")
    assert model.M[i, i] == pytest.approx(GEAR["J_carrier"] + N * GEAR["m_planet"] * rc**2)


def test_free_carrier_ring_fixed_one_planet_closed_form():
    """Ring held, sun and carrier free, one planet.  The rigid mode is the
    fixed-ring reduction th_s / th_c = 1 + r_r / r_s.  With the sun held too
    (carrier + planet, 2 DOF), the potential energy written directly,
    V = k_s/2 (r_p th_p - a th_c)^2 + k_r/2 (-r_p th_p - b th_c)^2 with
    a = r_s + r_p, b = r_r - r_p, gives a 2x2 problem solved by the
    quadratic formula."""
    rs, rr, rp = GEAR["r_b_sun"], GEAR["r_b_ring"], GEAR["r_b_planet"]
    rc = 0.05
    k_s, k_r = 3.0e8, 4.5e8
    model = planetary_torsional_model(
        **GEAR, r_carrier=rc, k_sp=k_s, k_rp=k_r, n_planets=1, carrier="free", ring="fixed"
    )
    (r,) = rigid(model.modes())
    assert r.shape["sun"] / r.shape["carrier"] == pytest.approx(1 + rr / rs, rel=1e-9)

    model = planetary_torsional_model(
        **GEAR, r_carrier=rc, k_sp=k_s, k_rp=k_r, n_planets=1, carrier="free", ring="fixed", sun="fixed"
    )
    assert model.names == ("carrier", "planet1")
    a, b = rs + rp, rr - rp
    Jc = GEAR["J_carrier"] + GEAR["m_planet"] * rc**2
    Jp = GEAR["J_planet"]
    kcc = k_s * a * a + k_r * b * b
    kpp = (k_s + k_r) * rp * rp
    kcp = -k_s * a * rp + k_r * b * rp
    T = kcc / Jc + kpp / Jp
    P = (kcc * kpp - kcp * kcp) / (Jc * Jp)
    d = math.sqrt(T * T - 4 * P)
    f = [math.sqrt((T - d) / 2) / TWO_PI, math.sqrt((T + d) / 2) / TWO_PI]
    modes = model.modes()
    assert not rigid(modes)
    assert [m.frequency_Hz for m in modes] == pytest.approx(f, rel=RTOL)


@pytest.mark.parametrize("m_planet", [0.0, 0.66])
def test_fixed_ring_kahraman_closed_form(m_planet):
    """Fixed ring, sun and carrier free, N planets: the closed form of
    Kahraman's purely torsional model (A. Kahraman, "Natural modes of
    planetary gear trains", J. Sound Vib. 173(1) (1994) 125-130), in his
    translational coordinates u = r theta with equivalent masses m = J/r^2 and
    spur geometry r_c = r_s + r_p, r_r = r_s + 2 r_p (pressure angle taken as
    0, so the carrier terms are -u_c):

    omega^2 = sqrt((k_s + k_r)/m_p)^2, multiplicity N - 1, and the two roots of
    L1 x^2 + L2 x + L3 = 0 with L1 = m_p m_c m_s,
    L2 = -(N k_s m_p m_c + (k_r + k_s) m_c m_s + N (k_r + k_s) m_p m_s),
    L3 = N k_r k_s (N m_p + m_c + 4 m_s), plus one rigid-body mode.
    m_c is the carrier's equivalent mass including the planets carried
    (J_c/r_c^2 + N m_planet).  The formula was taken from an open-source port
    of the paper and checked against a hand derivation here, not against the
    printed paper.
    """
    rs, rp = 0.02, 0.03
    rr, rc = rs + 2 * rp, rs + rp
    ms, mp, mc0 = 0.4, 0.6, 5.0
    N, ks, kr = 4, 5.0e8, 6.0e8
    model = planetary_torsional_model(
        J_sun=ms * rs**2,
        J_ring=1.0,
        J_carrier=mc0 * rc**2,
        J_planet=mp * rp**2,
        m_planet=m_planet,
        r_b_sun=rs,
        r_b_ring=rr,
        r_b_planet=rp,
        r_carrier=rc,
        k_sp=ks,
        k_rp=kr,
        n_planets=N,
        carrier="free",
        ring="fixed",
    )
    mc = mc0 + N * m_planet
    L1 = mp * mc * ms
    L2 = -(N * ks * mp * mc + (kr + ks) * mc * ms + N * (kr + ks) * mp * ms)
    L3 = N * kr * ks * (N * mp + mc + 4 * ms)
    d = math.sqrt(L2 * L2 - 4 * L1 * L3)
    f_rot = [math.sqrt((-L2 - d) / (2 * L1)) / TWO_PI, math.sqrt((-L2 + d) / (2 * L1)) / TWO_PI]
    f_planet = math.sqrt((ks + kr) / mp) / TWO_PI
    modes = model.modes()
    assert len(rigid(modes)) == 1
    rot = [m.frequency_Hz for m in modes if m.label == "rotational mode"]
    planet = [m.frequency_Hz for m in modes if m.label == "planet mode"]
    assert rot == pytest.approx(f_rot, rel=RTOL)
    assert planet == pytest.approx([f_planet] * (N - 1), rel=RTOL)


def test_damped_planetary_energy_shares_and_undamped_limit():
    model = planetary_torsional_model(**GEAR, r_carrier=None, k_sp=3e8, k_rp=4.5e8, n_planets=3, c_sp=200.0, c_rp=300.0)
    damped = model.modes()
    undamped = model.modes(damped=False)
    assert len(damped) == len(undamped)
    for md, mu in zip(damped, undamped):
        assert md.label == mu.label
        assert sum(md.kinetic_energy_share.values()) == pytest.approx(1.0, abs=1e-9)
        if md.label != "rigid-body":
            assert 0.0 < md.damping_ratio < 0.1
            assert md.frequency_Hz == pytest.approx(mu.frequency_Hz, rel=1e-2)


# --------------------------------------------------------------------------- KinelectricDrive
def kinelectric_kwargs():
    an = beta = math.radians(20.0)
    m_n = 1.0e-3
    return dict(
        J_sun=32.80e-3,
        J_ring=16.79e-3,
        J_carrier=1.03e-3,
        J_planet=0.03e-3,
        m_planet=0.1,
        r_b_sun=base_radius(19, m_n, an, beta),
        r_b_ring=base_radius(95, m_n, an, beta),
        r_b_planet=base_radius(38, m_n, an, beta),
        r_carrier=m_n / math.cos(beta) * (19 + 38) / 2,
        n_planets=3,
        carrier="fixed",
    )


@pytest.mark.parametrize("f_target, K_design", [(468.0, 1.42e5), (559.0, 2.03e5)])
def test_kinelectric_gear_mode(f_target, K_design):
    """The project's background analysis: the 468/559 Hz mode is the PMSM/ring against the nearly still
    IM/flywheel, ~97 % of its kinetic energy in the ring, and needs a
    ring-referred torsional stiffness of ~1.42e5 / 2.03e5 N m/rad; planet
    modes sit at 5-6 kHz."""
    kw = kinelectric_kwargs()
    rs, rr, rp = kw["r_b_sun"], kw["r_b_ring"], kw["r_b_planet"]
    assert rs == pytest.approx(9.4272e-3, rel=1e-4)  # (1 mm / cos 20°) 19/2 cos(21.17°)
    # two-inertia check of that analysis: ring against the sun referred to the ring
    J_sun_ref = kw["J_sun"] * (rr / rs) ** 2
    K_ring = referred_stiffness_for_frequency(f_target, kw["J_ring"], J_sun_ref)
    assert K_ring == pytest.approx(K_design, rel=5e-3)

    k = equal_mesh_stiffness_for_frequency(f_target, **kw)
    model = planetary_torsional_model(k_sp=k, k_rp=k, **kw)
    modes = model.modes()
    first = elastic(modes)[0]
    assert first.frequency_Hz == pytest.approx(f_target, rel=RTOL)
    assert first.label == "rotational mode"
    share = first.kinetic_energy_share
    assert share["ring"] == pytest.approx(0.97, abs=0.01)
    # massless-planet estimate: N meshes of k/2 (sun and ring mesh in series)
    # on the ring base radius; the planets' inertia makes the full model need
    # slightly more stiffness
    k_massless = 2.0 * K_ring / (kw["n_planets"] * rr**2)
    assert 1.0 < k / k_massless < 1.02
    planet = [m for m in modes if m.label == "planet mode"]
    f_planet = math.sqrt(rp**2 * 2 * k / kw["J_planet"]) / TWO_PI
    assert len(planet) == 2
    assert [m.frequency_Hz for m in planet] == pytest.approx([f_planet] * 2, rel=RTOL)
    assert 5.0e3 < f_planet < 6.2e3
    # helical: the same torsional effect needs k_n = k / cos^2(beta_b) along the normal line of action
    bb = base_helix_angle(math.radians(20.0), math.radians(20.0))
    k_n = equal_mesh_stiffness_for_frequency(f_target, beta_b=bb, **kw)
    assert k_n == pytest.approx(k / math.cos(bb) ** 2, rel=1e-9)
    # shown with `pytest -s`
    print(
        f"\nKinelectricDrive {f_target:.0f} Hz: k per mesh (transverse LOA) = {k:.5g} N/m, "
        f"normal-section k_n = {k_n:.5g} N/m (beta_b = {math.degrees(bb):.3f} deg), "
        f"ring-referred two-inertia K = {K_ring:.5g} N m/rad, "
        f"ring KE share = {100 * share['ring']:.2f} %, sun {100 * share['sun']:.2f} %, "
        f"planets {100 * sum(v for n, v in share.items() if n.startswith('planet')):.2f} %; "
        f"planet modes {planet[0].frequency_Hz:.1f} Hz (x2), in-phase planet/rotational "
        f"mode {elastic(modes)[-1].frequency_Hz:.1f} Hz"
    )


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "change, field",
    [
        (dict(J_sun=0.0), "J_sun"),
        (dict(J_ring=-1.0), "J_ring"),
        (dict(J_planet=float("nan")), "J_planet"),
        (dict(m_planet=-0.1), "m_planet"),
        (dict(k_sp=0.0), "k_sp"),
        (dict(k_rp=[1e8, 1e8]), "k_rp"),
        (dict(c_sp=-1.0), "c_sp"),
        (dict(n_planets=0), "n_planets"),
        (dict(n_planets=2.5), "n_planets"),
        (dict(carrier="held"), "carrier"),
        (dict(ring="locked"), "ring"),
        (dict(r_b_ring=0.01), "r_b_ring"),
        (dict(carrier="free", r_carrier=None), "r_carrier"),
        (dict(carrier="free", r_carrier=0.05, alpha_sp=math.radians(20.0)), "alpha_sp"),
        (dict(planet_phase=[0.0, 1.0]), "planet_phase"),
        (dict(beta_b=2.0), "beta_b"),
    ],
)
def test_planetary_bad_input(change, field):
    kw = dict(GEAR, r_carrier=None, k_sp=1e8, k_rp=1e8, n_planets=3)
    kw.update(change)
    with pytest.raises(InputError) as e:
        planetary_torsional_model(**kw)
    assert e.value.field == field


def test_modes_bad_input():
    with pytest.raises(InputError) as e:
        modes_from_mass_stiffness(np.diag([1.0, -1.0]), np.eye(2))
    assert e.value.field == "M"
    with pytest.raises(InputError) as e:
        modes_from_mass_stiffness(np.eye(2), np.eye(3))
    assert e.value.field == "K"
    with pytest.raises(InputError) as e:
        modes_from_mass_stiffness(np.eye(2), [[1.0, 2.0], [0.0, 1.0]])
    assert e.value.field == "K"
    with pytest.raises(InputError) as e:
        modes_from_mass_stiffness(np.eye(2), np.eye(2), names=["a"])
    assert e.value.field == "names"
    with pytest.raises(InputError) as e:
        modes_from_state_space(np.zeros((2, 2)), ["x", "v"], ["y"], ["v"])
    assert e.value.field == "position_states" and "'y'" in str(e.value)
    with pytest.raises(InputError) as e:
        modes_from_state_space(np.zeros((2, 2)), ["x", "v"], ["x"], [])
    assert e.value.field == "velocity_states"
    with pytest.raises(InputError) as e:
        equal_mesh_stiffness_for_frequency(500.0, k_sp=1.0, **kinelectric_kwargs())
    assert e.value.field == "k_sp"
