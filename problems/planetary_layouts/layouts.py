"""``planetary-layouts``: every layout of a simple planetary stage, built from connectors and checked against physics.

Cases: the held member in {carrier, ring, sun, none} × the gear in {ideal,
dynamic} × 3, 4 or 5 planets (24 cases). Which member is held is wiring: a
:class:`~workbench.components.mechanics.Fixed` on that flange. The gear
(``gear``) is the ideal constraint or the dynamic composite of meshes with
the same flanges.

Load case (all from rest, 0.5 s): the input member is driven by a torque
ramp (20 N m in 20 ms) and the output member carries a viscous brake to
ground (a dynamometer: ``-d ω``), sized for a time constant of 20 ms with
the layout's inertia referred to the output (:func:`referred_inertia`), so
that after 25 time constants the gear runs at constant speed. With no
member held, the sun and the ring are both driven, their torques in the
static ratio of the gear (``T_r = T_s z_r / z_s``), and the carrier carries
the brake.

Checks per case (``summary.json``):

* ``willis_rel_err``: the Willis relation ``(ω_s − ω_c) = i0 (ω_r − ω_c)``,
  ``i0 = −z_r / z_s``. Ideal gear: the largest residual over the run, relative
  to the largest ``|ω_s − ω_c|``. Dynamic gear: the residual of the speeds'
  means over the second half of the run (the meshes' deflections breathe,
  so the relation holds in the mean), relative to the mean ``|ω_s − ω_c|``.
* ``power_balance_rel``: the energy the drives put in against the kinetic
  energy of every body (sun, ring, carrier, each planet's spin and their
  orbit, computed here from the speeds and the parameters), the energy the
  meshes took from the bodies (``∫ Σ F_N dδ/dt``) and what the brake
  dissipated; relative to the energy put in. The integrals are states of the
  run (so to the solver's tolerance). It checks that the torques the gear
  applies to all bodies, the planets' orbit mass on the carrier included,
  are consistent with the mesh forces and the kinematics. The meshes take
  about a thousandth of the energy put in, so this balance does not check
  the meshes' own account (work = change of elastic energy − work of the
  changing stiffness + damping work); tests/workbench/test_dynamic_gear.py
  and test_mesh_stiffness.py do. Their elastic energy and damping work are
  reported beside.
* ``static_torque_rel_err``: at the end, the gear's torques on the members
  against the static ratios ``T_s : T_r : T_c = 1 : z_r/z_s : −(1 + z_r/z_s)``
  (exact for an ideal gear at constant speed; the dynamic gear's, averaged
  over the last 0.1 s, for information).
* ``build_s``, ``run_s``: wall times of the system's assembly and of the run.

Geometry (the workbench's choice, not a published gear): z = 30/30/90 (so
3, 4 and 5 equally spaced planets assemble), normal module 1.5 mm, 20°
pressure angle, 15° helix, 20 mm face width; ISO 6336 mesh stiffness.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.components.gear_geometry import planetary_pairs
from workbench.components.mechanics import Damper, Fixed, Inertia, TorqueRamp
from workbench.components.planetary import (
    MEMBERS,
    DynamicPlanetaryGear,
    IdealPlanetaryGear,
    planet_names,
)
from workbench.control.basic import Integrator
from workbench.errors import InputError
from workbench.maps.mesh_stiffness import generate_mesh_stiffness
from workbench.problem import choose_solver
from workbench.results import Results
from workbench.solvers import CVODES, IDAS, BackendOptions, Recording, simulate
from workbench.system import System
from workbench.units import deg_to_rad

HELD = ("carrier", "ring", "sun", "none")
GEARS = ("ideal", "dynamic")
PLANETS = (3, 4, 5)
DRIVEN = {"carrier": ("sun",), "ring": ("sun",), "sun": ("ring",), "none": ("sun", "ring")}
"""Held member → the members driven by torque ramps."""
OUTPUT = {"carrier": "ring", "ring": "carrier", "sun": "carrier", "none": "carrier"}
"""Held member → the member with the brake."""


@dataclass(frozen=True)
class LayoutSet:
    """The planetary stage and the load case of the study (SI)."""

    z_sun: int = 30
    z_planet: int = 30
    z_ring: int = 90
    m_n: float = 1.5e-3
    alpha_n: float = deg_to_rad(20.0)
    beta: float = deg_to_rad(15.0)
    face_width: float = 20e-3
    J: dict = field(default_factory=lambda: {"sun": 2.0e-3, "ring": 20.0e-3, "carrier": 10.0e-3})
    """Inertias of the central members (with what turns with them), kg m²."""
    J_planet: float = 7.0e-5
    """kg m², about a steel disc of the planet's pitch diameter and the face width."""
    m_planet: float = 0.26
    """kg."""
    drive_torque: float = 20.0
    """N m, the final torque of the (sun's) drive."""
    rise_time: float = 0.02
    """s."""
    time_constant: float = 0.02
    """s, of the output's speed with the brake (sets the brake's damping)."""
    D: float = 0.1
    """mesh damping factor."""
    stiffness_loads: tuple[float, ...] = (0.0, 20.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1500.0, 3000.0)
    """N, the load axis of the mesh-stiffness tables."""


def case_name(held: str, gear: str, n: int) -> str:
    return f"held-{held}/{gear}/{n}-planets"


CASES = tuple(case_name(h, g, n) for h, g, n in itertools.product(HELD, GEARS, PLANETS))


def parse_case(case: str) -> tuple[str, str, int]:
    if case not in CASES:
        raise InputError("case", f"unknown case '{case}'; valid cases are: {', '.join(CASES)}")
    held, gear, n = case.split("/")
    return held[len("held-") :], gear, int(n.split("-")[0])


def static_ratios(s: LayoutSet) -> dict:
    """Gear torques on the members relative to the sun's: 1, z_r/z_s, −(1 + z_r/z_s)."""
    k = s.z_ring / s.z_sun
    return {"sun": 1.0, "ring": k, "carrier": -(1.0 + k)}


def kinetic_form(s: LayoutSet, n: int, w: dict) -> float:
    """``2 E_kin`` (kg m² rad²/s²) of the rigid gear train at member speeds ``w`` (planets' spin and orbit included)."""
    w_planet = w["carrier"] - s.z_sun / s.z_planet * (w["sun"] - w["carrier"])
    sp, _ = planetary_pairs(s.z_sun, s.z_planet, s.z_ring, s.m_n, s.alpha_n, s.beta, s.face_width)
    J = sum(s.J[m] * w[m] ** 2 for m in MEMBERS)
    return J + n * (s.J_planet * w_planet**2 + s.m_planet * sp.working_centre_distance**2 * w["carrier"] ** 2)


def referred_inertia(s: LayoutSet, held: str, n: int) -> float:
    """Inertia the brake sees at the output member, kg m² (planets' spin and orbit included).

    With a held member the train has one degree of freedom: the speeds follow
    from the Willis relation for a unit output speed. With none held it has
    two, the carrier speed q1 and the sun's speed relative to it q2; the drive
    torques in the static ratio put no generalised force on q2, so q2 follows
    q1 through the inertia coupling alone and the carrier sees the Schur
    complement ``M11 − M12² / M22`` of the train's mass matrix.
    """
    out = OUTPUT[held]
    i0 = -s.z_ring / s.z_sun  # the Willis ratio from the tooth numbers (not the component's own)
    if held == "none":
        rigid = {"sun": 1.0, "ring": 1.0, "carrier": 1.0}  # q1: the whole set turning with the carrier
        relative = {"sun": 1.0, "ring": 1.0 / i0, "carrier": 0.0}  # q2: the Willis motion with the carrier still
        both = {m: rigid[m] + relative[m] for m in MEMBERS}
        M11, M22 = kinetic_form(s, n, rigid), kinetic_form(s, n, relative)
        M12 = 0.5 * (kinetic_form(s, n, both) - M11 - M22)
        return M11 - M12**2 / M22
    w = {"sun": 1.0, "ring": 1.0, "carrier": 1.0, held: 0.0}
    free = next(m for m in MEMBERS if m not in (held, out))
    # (w_s - w_c) = i0 (w_r - w_c) with w_held = 0 and w_out = 1, solved for the third member
    if free == "sun":
        w["sun"] = w["carrier"] + i0 * (w["ring"] - w["carrier"])
    elif free == "ring":
        w["ring"] = w["carrier"] + (w["sun"] - w["carrier"]) / i0
    else:
        w["carrier"] = (w["sun"] - i0 * w["ring"]) / (1.0 - i0)
    return kinetic_form(s, n, w)


def build(s: LayoutSet, held: str, gear: str, n: int) -> System:
    """The system of one case (module docstring)."""
    g: IdealPlanetaryGear | DynamicPlanetaryGear
    if gear == "ideal":
        g = IdealPlanetaryGear(
            "gear",
            s.z_sun,
            s.z_planet,
            s.z_ring,
            n,
            m_n=s.m_n,
            beta=s.beta,
            J_planet=s.J_planet,
            m_planet=s.m_planet,
            planet_angle_scale=10.0,
            planet_speed_scale=100.0,
        )
    else:
        sp, rp = planetary_pairs(s.z_sun, s.z_planet, s.z_ring, s.m_n, s.alpha_n, s.beta, s.face_width)
        tables = [generate_mesh_stiffness(pair, s.stiffness_loads, n_angle=32) for pair in (sp, rp)]
        g = DynamicPlanetaryGear(
            "gear",
            sp,
            rp,
            n,
            *tables,
            J_planet=s.J_planet,
            m_planet=s.m_planet,
            D=s.D,
            planet_angle_scale=10.0,
            planet_speed_scale=100.0,
        )
    free = [m for m in MEMBERS if m != held]
    blocks: list = [g, Fixed("ground")]
    conns = [("ground.flange", "brake.b")]
    blocks += [Inertia(m, s.J[m], angle_scale=10.0, speed_scale=100.0) for m in free]
    conns += [(f"{m}.flange", f"gear.{m}") for m in free]
    if held != "none":
        blocks.append(Fixed("hold"))
        conns.append(("hold.flange", f"gear.{held}"))
    ratios = static_ratios(s)
    for m in DRIVEN[held]:
        T = s.drive_torque * (ratios[m] if held == "none" else 1.0)
        blocks.append(TorqueRamp(f"drive_{m}", T, s.rise_time))
        conns += [(f"drive_{m}.flange", f"{m}.flange"), (f"drive_{m}.power", "energy.drives.u")]
    out = OUTPUT[held]
    blocks.append(Damper("brake", referred_inertia(s, held, n) / s.time_constant))
    conns += [("brake.a", f"{out}.flange"), ("brake.power", "energy.brake.u")]
    scale = 100.0  # J, about the energy of the run
    blocks += [Integrator("energy.drives", scale=scale), Integrator("energy.brake", scale=scale)]
    if isinstance(g, DynamicPlanetaryGear):
        blocks += [Integrator("energy.meshes", scale=scale), Integrator("energy.damping", scale=scale)]
        for mesh in g.meshes:
            conns += [(f"{mesh}.power", "energy.meshes.u"), (f"{mesh}.damping_power", "energy.damping.u")]
    return System(blocks, conns, name=f"planetary-layouts/{held}/{gear}/{n}")


def kinetic_energy(s: LayoutSet, res: Results, planets: list[str], r_carrier: float) -> np.ndarray:
    """Kinetic energy of every body over the run, J: the free members, each planet's spin and the planets' orbit
    (computed here from the speeds and the parameters, not taken from the gear)."""
    w = speeds(res)
    E = sum(0.5 * s.J[m] * w[m] ** 2 for m in MEMBERS)  # a held member's speed is 0
    E = E + sum(0.5 * s.J_planet * res[f"{p}.speed"] ** 2 for p in planets)
    return E + 0.5 * len(planets) * s.m_planet * r_carrier**2 * w["carrier"] ** 2


def speeds(res: Results) -> dict:
    """Speeds of the three members (a held one is 0), rad/s."""
    return {m: res[f"{m}.speed"] if f"{m}.speed" in res else np.zeros_like(res.t) for m in MEMBERS}


def checks(s: LayoutSet, held: str, gear: str, n: int, res: Results, r_carrier: float) -> dict:
    """The case's checks (module docstring)."""
    w = speeds(res)
    i0 = -s.z_ring / s.z_sun  # the Willis ratio from the tooth numbers (not the component's own)
    resid = (w["sun"] - w["carrier"]) - i0 * (w["ring"] - w["carrier"])
    rel = w["sun"] - w["carrier"]
    if gear == "ideal":
        willis = float(np.max(np.abs(resid)) / np.max(np.abs(rel)))
    else:
        half = res.t >= res.t[-1] / 2
        willis = float(abs(np.mean(resid[half])) / np.mean(np.abs(rel[half])))
    planets = [f"gear.{p}" for p in planet_names(n)]
    E_kin = kinetic_energy(s, res, planets, r_carrier)
    W_in = float(res["energy.drives.y"][-1])
    W_meshes = float(res["energy.meshes.y"][-1]) if gear == "dynamic" else 0.0
    balance = abs(W_in - float(E_kin[-1] - E_kin[0]) - W_meshes - float(res["energy.brake.y"][-1])) / W_in
    extra = {}
    if gear == "dynamic":
        V = np.sum([res[f"gear.{side}{k + 1}.elastic_energy"] for k in range(n) for side in ("sp", "rp")], axis=0)
        extra = {
            "mesh_energy_J": W_meshes,
            "mesh_elastic_energy_J": float(V[-1]),
            "mesh_damping_work_J": float(res["energy.damping.y"][-1]),
        }
    ratios = static_ratios(s)
    last = res.t >= res.t[-1] - 0.1 if gear == "dynamic" else res.t >= res.t[-1]
    T = {m: float(np.mean(res[f"gear.{m}_torque"][last])) for m in MEMBERS}
    static = max(abs(T[m] / T["sun"] / ratios[m] - 1.0) for m in ("ring", "carrier"))
    return {
        "willis_rel_err": willis,
        "willis_metric": "max over the run" if gear == "ideal" else "mean, second half",
        "power_balance_rel": float(balance),
        "energy_in_J": W_in,
        "static_torque_rel_err": float(static),
        "output_speed_rad_s": float(w[OUTPUT[held]][-1]),
        **extra,
    }


@dataclass
class PlanetaryLayoutsProblem:
    """``planetary-layouts`` (module docstring)."""

    layouts: LayoutSet = field(default_factory=LayoutSet)
    name: str = "planetary-layouts"
    description: str = (
        "every planetary layout (held carrier/ring/sun/none x ideal/dynamic gear x 3/4/5 planets) "
        "under a short load case: Willis, power balance, static torque ratios"
    )
    cases: tuple[str, ...] = CASES
    t_end: float = 0.5
    fs: float = 2000.0
    solvers: tuple[str, ...] = ("cvodes", "idas")
    _systems: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def solver(self, name: str | None = None, **settings) -> BackendOptions:
        """CVODES (default) or IDAS at rtol = atol = 1e-8 (the checks' values at that tolerance are in
        reports/planetary-layouts/)."""
        defaults = {"cvodes": CVODES(rtol=1e-8, atol=1e-8), "idas": IDAS(rtol=1e-8, atol=1e-8)}
        return choose_solver(defaults, name, self.name, **settings)

    def system(self, case: str) -> System:
        """The system of a layout case (built once per problem; its build time is kept for the summary)."""
        if case not in self._systems:
            held, gear, n = parse_case(case)
            t0 = time.perf_counter()
            system = build(self.layouts, held, gear, n)
            self._systems[case] = (system, time.perf_counter() - t0)
        return self._systems[case][0]

    def run(
        self,
        case: str,
        *,
        t_end: float | None = None,
        fs: float | None = None,
        solver: BackendOptions | None = None,
        params: dict | None = None,
        progress: Callable[[float, float], None] | None = None,
        recording: Recording | None = None,
    ) -> Results:
        """Simulate one layout (``params`` override the system's parameters, e.g. in a sweep)."""
        held, gear, n = parse_case(case)
        system = self.system(case)
        build_s = self._systems[case][1]
        res = simulate(
            system,
            self.t_end if t_end is None else t_end,
            self.fs if fs is None else fs,
            solver=solver or self.solver(),
            params=params,
            progress=progress,
            meta={"problem": self.name, "case": case, "held": held, "gear": gear, "planets": n, "build_s": build_s},
            recording=recording,
        )
        return res

    def summary(self, runs: dict[str, Results]) -> dict:
        s = self.layouts
        sp, _ = planetary_pairs(s.z_sun, s.z_planet, s.z_ring, s.m_n, s.alpha_n, s.beta, s.face_width)
        r_c = sp.working_centre_distance  # no profile shift: the ideal gear's r_s + r_p too
        out = []
        for case, res in runs.items():
            held, gear, n = parse_case(case)
            out.append(
                {
                    "held": held,
                    "gear": gear,
                    "planets": n,
                    "build_s": float(res.meta["build_s"]),
                    "run_s": float(res.meta["stats"]["wall_time_s"]),
                    **checks(s, held, gear, n, res, r_c),
                }
            )
        return {"layouts": out}

    def report(self, runs: dict[str, Results], summary: dict, out_dir: Path) -> list[Path]:
        from problems.planetary_layouts.report import write_report

        return write_report(self, runs, summary, Path(out_dir))


def planetary_layouts_problem() -> PlanetaryLayoutsProblem:
    """Entry point of ``planetary-layouts`` (registered in pyproject.toml)."""
    return PlanetaryLayoutsProblem()
