"""Vehicle and wheel (relaxation tyre) against closed forms: steady slip, coast-down, grade, energy balance."""

import math

import casadi as ca
import numpy as np
import pytest

from workbench import InputError, System, simulate
from workbench.components.mechanics import MotionTarget, TorqueRamp
from workbench.components.vehicle import Vehicle, Wheel, log_cosh, tyre_energy, tyre_force

TIGHT = {"rtol": 1e-10, "atol": 1e-10}

# a car's wheel: radius, relaxation length, slip stiffness, saturation force
R, SIGMA, C_KAPPA, F_MAX = 0.3, 0.3, 1e5, 5e3


def wheel_on_a_test_bench(w0, **wheel):
    """A wheel spun at the constant speed w0 (rad/s) on a road moving at the external ``w.vehicle_speed``."""
    return System(
        [Wheel("w", 1.0, R, C_kappa=C_KAPPA, F_max=F_MAX, sigma=SIGMA, **wheel), MotionTarget("drive", speed=w0)],
        [("drive.flange", "w.hub")],
        external=["w.vehicle_speed"],
    )


@pytest.mark.parametrize("kappa", [1e-3, 0.05, -0.2])
def test_tyre_force_at_steady_slip_and_its_first_order_rise(kappa):
    """At constant v0 the deflection ODE is linear: u = sigma kappa (1 - exp(-v0 t / sigma)), kappa = (w0 r - v0)/v0.

    v_eps = 1 mm/s makes the smooth |v| differ from v0 = 10 m/s by (v_eps/v0)²/2 = 5e-9 relative; 1 s is 33
    relaxation times (sigma/v0 = 30 ms), so exp(-33) of the transient is left.
    """
    v0 = 10.0
    w0 = v0 * (1.0 + kappa) / R
    res = simulate(wheel_on_a_test_bench(w0, v_eps=1e-3), 1.0, 1000.0, inputs={"w.vehicle_speed": v0}, **TIGHT)
    F_ss = F_MAX * math.tanh(C_KAPPA * kappa / F_MAX)
    assert res["w.force"][-1] == pytest.approx(F_ss, rel=1e-6)
    assert res["w.slip"][-1] == pytest.approx(kappa, rel=1e-6)
    # steady state: dV/dt = 0, so the patch dissipates all it receives, F (w0 r - v0) = F kappa v0
    assert res["w.slip_power"][-1] == pytest.approx(F_ss * kappa * v0, rel=1e-6)
    # the reaction torque the bench supplies: the tyre brakes the wheel with F r
    assert res["drive.torque"][-1] == pytest.approx(F_ss * R, rel=1e-6)
    # the whole transient, through the saturation
    t = res.t
    exact = F_MAX * np.tanh(C_KAPPA * kappa * (1.0 - np.exp(-v0 * t / SIGMA)) / F_MAX)
    np.testing.assert_allclose(res["w.force"], exact, rtol=0, atol=1e-6 * abs(F_ss))
    assert np.all(res["w.slip_power"] >= 0.0)
    if abs(kappa) <= 1e-3:  # small slip: C kappa / F_max = 0.02, linear within (0.02)²/3 ~ 1e-4
        for tk in (SIGMA / v0, 2 * SIGMA / v0):  # 30 ms and 60 ms: on the 1 ms grid
            linear = C_KAPPA * kappa * (1.0 - math.exp(-v0 * tk / SIGMA))
            assert res.at("w.force", tk) == pytest.approx(linear, rel=1e-3)


# coast-down car: rolling resistance F0 = c_rr m g, drag k v² with k = rho c_d_A / 2
M, C_RR, C_D_A, RHO, G = 1500.0, 0.01, 0.7, 1.2, 9.81


@pytest.mark.parametrize("overrides", [{}, {"car.m": 1000.0, "car.v0": 20.0, "car.c_rr": 0.015}])
def test_coast_down_against_the_closed_form(overrides):
    """m dv/dt = -(F0 + k v²): v = sqrt(F0/k) tan(atan(v0 sqrt(k/F0)) - sqrt(F0 k) t / m), zero at
    t_stop = m / sqrt(F0 k) atan(v0 sqrt(k/F0)). No wheels: the summing input ``force`` has no source (0).

    The closed form holds for v >> v_eps (tanh(v/v_eps) = 1 - 2e-87 at v = 1 m/s with v_eps = 10 mm/s).
    Near standstill the smooth sign weakens the rolling resistance to a viscous drag, and v decays
    exponentially instead of reaching 0: the smoothed speed falls below v_eps/10 = 1 mm/s about
    (ln(1/sinh(0.1)) - ln 2) v_eps m / F0 = 1.6 v_eps m / F0 = 0.16 s (0.08 %) after t_stop. Also checks
    that m, c_rr and the start speed v0 are run-time parameters (the second case overrides them).
    """
    car = Vehicle("car", M, c_rr=C_RR, c_d_A=C_D_A, rho_air=RHO, v_eps=0.01, v0=30.0)
    system = System([car], [])
    res = simulate(system, 200.0, 20.0, params=overrides, **TIGHT)
    m, v0, c_rr = overrides.get("car.m", M), overrides.get("car.v0", 30.0), overrides.get("car.c_rr", C_RR)
    F0, k = c_rr * m * G, 0.5 * RHO * C_D_A
    t_stop = m / math.sqrt(F0 * k) * math.atan(v0 * math.sqrt(k / F0))
    t, v = res.t, res["car.speed"]
    assert v[0] == v0
    moving = t < t_stop
    exact = math.sqrt(F0 / k) * np.tan(math.atan(v0 * math.sqrt(k / F0)) - math.sqrt(F0 * k) * t[moving] / m)
    fast = exact > 1.0
    assert fast.sum() > 100
    np.testing.assert_allclose(v[moving][fast], exact[fast], rtol=1e-6)
    i = int(np.argmax(v < 1e-3))  # first sample below 1 mm/s
    assert i > 0
    t_sim = float(np.interp(1e-3, [v[i], v[i - 1]], [t[i], t[i - 1]]))
    assert t_sim == pytest.approx(t_stop, rel=5e-3)
    assert np.all(res["car.rolling_power"] >= 0.0) and np.all(res["car.drag_power"] >= 0.0)


def test_coasting_uphill_decelerates_at_g_sin_plus_rolling():
    """No drag, v > 0 uphill: dv/dt = -g (sin(grade) + c_rr cos(grade)), so v and x are polynomials in t."""
    m, c_rr, grade, v0 = 1200.0, 0.012, 0.08, 15.0
    car = Vehicle("car", m, c_rr=c_rr, c_d_A=0.0, grade=grade, v0=v0)
    res = simulate(System([car], []), 2.0, 100.0, **TIGHT)  # v falls to 11.3 m/s: tanh(v/v_eps) = 1
    a = G * (math.sin(grade) + c_rr * math.cos(grade))
    t = res.t
    x = v0 * t - 0.5 * a * t**2
    np.testing.assert_allclose(res["car.speed"], v0 - a * t, rtol=1e-9)
    np.testing.assert_allclose(res["car.x"], x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res["car.accel"], -a, rtol=1e-9)
    np.testing.assert_allclose(res["car.potential_energy"], m * G * math.sin(grade) * x, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("grade", [0.06, -0.04])
def test_road_load_force_holds_the_speed_on_a_grade(grade):
    """A tyre force m g (sin(grade) + c_rr cos(grade)) + rho c_d_A v²/2 holds v: x = v t, road_load equals it."""
    m, c_rr, c_d_A, rho, v = 1400.0, 0.011, 0.65, 1.2, 25.0
    car = Vehicle("car", m, c_rr=c_rr, c_d_A=c_d_A, rho_air=rho, grade=grade, v0=v)
    F = m * G * (math.sin(grade) + c_rr * math.cos(grade)) + 0.5 * rho * c_d_A * v**2
    res = simulate(System([car], [], external=["car.force"]), 5.0, 10.0, inputs={"car.force": F}, **TIGHT)
    np.testing.assert_allclose(res["car.speed"], v, rtol=1e-9)
    np.testing.assert_allclose(res["car.x"], v * res.t, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(res["car.road_load"], F, rtol=1e-9)
    np.testing.assert_allclose(res["car.drag_power"], 0.5 * rho * c_d_A * v**3, rtol=1e-9)
    np.testing.assert_allclose(res["car.rolling_power"], c_rr * m * G * math.cos(grade) * v, rtol=1e-9)


def cumulative(t, y):
    """Trapezoidal running integral of y over t, from 0."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])


@pytest.mark.parametrize(
    "case",
    [
        {"torque": 400.0, "grade": 0.03, "v0": 0.0},  # drive away uphill from standstill
        {"torque": -900.0, "grade": -0.05, "v0": 20.0},  # brake downhill from 20 m/s (negative slip)
    ],
)
def test_energy_balance_of_a_wheel_driving_a_vehicle(case):
    """Motor work = Δ(kinetic energies + tyre elastic energy + potential energy) + ∫ dissipated power dt."""
    v0 = case["v0"]
    blocks = [
        Wheel("wheel", 1.2, R, C_kappa=C_KAPPA, F_max=4e3, sigma=SIGMA),
        TorqueRamp("motor", case["torque"], 1.0),
        Vehicle("car", M, c_rr=0.012, c_d_A=0.6, grade=case["grade"], v0=v0),
    ]
    connections = [("motor.flange", "wheel.hub"), ("wheel.force", "car.force"), ("car.speed", "wheel.vehicle_speed")]
    res = simulate(System(blocks, connections), 6.0, 1000.0, x0={"wheel.speed": v0 / R}, **TIGHT)
    t = res.t
    work = cumulative(t, res["motor.power"])
    stored = sum(
        res[q] - res[q][0]
        for q in ("wheel.kinetic_energy", "car.kinetic_energy", "wheel.tyre_elastic_energy", "car.potential_energy")
    )
    dissipated = cumulative(t, res["wheel.slip_power"] + res["car.rolling_power"] + res["car.drag_power"])
    assert abs(work[-1]) > 1e3  # the balance is not trivially 0 = 0
    assert np.max(np.abs(work - stored - dissipated)) <= 1e-5 * abs(work[-1])
    for q in ("wheel.slip_power", "car.rolling_power", "car.drag_power"):
        assert np.all(res[q] >= 0.0), q
    assert np.sign(res["wheel.force"][-1]) == np.sign(case["torque"])  # the tyre pushes (or brakes) the car


def test_tyre_helpers_on_floats_numpy_and_casadi():
    # log cosh: exact at moderate y, |y| - log 2 far out, where cosh itself would overflow
    y = np.array([-3.0, 0.0, 0.5, 20.0])
    np.testing.assert_allclose(log_cosh(y), np.log(np.cosh(y)), rtol=1e-14, atol=1e-15)
    assert log_cosh(1e4) == pytest.approx(1e4 - math.log(2.0), rel=1e-15)
    # the force: slope C_kappa at 0, limit F_max; the energy: its integral, ½ (C/sigma) u² at small u
    assert tyre_force(1e-6, C_KAPPA, F_MAX) == pytest.approx(C_KAPPA * 1e-6, rel=1e-9)
    assert tyre_force(10.0, C_KAPPA, F_MAX) == pytest.approx(F_MAX, rel=1e-12)
    u = 1e-5
    assert tyre_energy(u / SIGMA, SIGMA, C_KAPPA, F_MAX) == pytest.approx(0.5 * C_KAPPA / SIGMA * u**2, rel=1e-6)
    assert np.isfinite(tyre_energy(1e6, SIGMA, C_KAPPA, F_MAX))
    k = ca.MX.sym("k")
    dV = ca.Function("dV", [k], [ca.jacobian(tyre_energy(k, SIGMA, C_KAPPA, F_MAX), k)])
    for kk in (-0.3, 0.02, 0.4):  # dV/dkappa = sigma F(kappa): V is the integral of F du with u = sigma kappa
        assert float(dV(kk)) == pytest.approx(SIGMA * F_MAX * math.tanh(C_KAPPA * kk / F_MAX), rel=1e-12)


WHEEL_ARGS = {"J": 1.0, "r": R, "C_kappa": C_KAPPA, "F_max": F_MAX, "sigma": SIGMA, "v_eps": 0.1}
VEHICLE_ARGS = {"m": M, "c_rr": C_RR, "c_d_A": C_D_A, "rho_air": RHO, "grade": 0.0, "g": G, "v_eps": 0.1, "v0": 0.0}
BAD_POSITIVE = [0.0, -1.0, math.nan, math.inf, True, "1"]


@pytest.mark.parametrize("bad", BAD_POSITIVE)
@pytest.mark.parametrize("field", sorted(WHEEL_ARGS))
def test_wheel_refuses_non_positive_and_non_finite_values(field, bad):
    with pytest.raises(InputError, match=r"> 0") as err:
        Wheel("w", **(WHEEL_ARGS | {field: bad}))
    assert err.value.field == f"w.{field}"


@pytest.mark.parametrize(
    "field, bad, expected",
    [(f, b, "> 0") for f in ("m", "rho_air", "g", "v_eps") for b in BAD_POSITIVE]
    + [(f, b, ">= 0") for f in ("c_rr", "c_d_A") for b in (-0.1, math.nan, math.inf, None)]
    + [("grade", b, r"\[-π/2, π/2\]") for b in (2.0, -1.6, math.nan, math.inf)]
    + [("v0", b, "finite") for b in (math.nan, -math.inf, "fast")],
)
def test_vehicle_refuses_bad_values(field, bad, expected):
    args = VEHICLE_ARGS | {field: bad}
    with pytest.raises(InputError, match=expected) as err:
        Vehicle("car", args.pop("m"), **args)
    assert err.value.field == f"car.{field}"


def test_zero_rolling_resistance_and_drag_are_allowed_and_parameters_have_ranges():
    Vehicle("car", M, c_rr=0.0, c_d_A=0.0)  # a frictionless cart is a valid model
    system = System([Vehicle("car", M, c_rr=C_RR, c_d_A=C_D_A)], [])
    with pytest.raises(InputError, match="outside the allowed range") as err:
        simulate(system, 1.0, 10.0, params={"car.c_rr": -0.01})
    assert err.value.field == "car.c_rr"
