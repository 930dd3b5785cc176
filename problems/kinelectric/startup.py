"""The KinelectricDrive start-up: system assembly, the run, and its headline figures.

Bodies (one positive sense of rotation about the gear axis):

* ``sun``      IM rotor + flywheel + sun (Inertia)
* ``ring``     PMSM rotor + ring (Inertia)
* ``carrier``  carrier + output shaft, held by a motion target (speed 0)
* ``gear.planet1`` … ``gear.planet3``, each its own body (of the gear)

The gear (``gear``) is the ideal constraint or the dynamic composite of
meshes; the drives are the IM (``im``, field-oriented speed control) on the
sun and the PMSM (``pmsm``, torque control) on the ring, both digital at
16 kHz, or (``drives="torque-sources"``) ideal torque sources with a
continuous speed PI. Swapping the gear or the drives changes blocks, not
the signal names of the bodies.

Derived at run time: the IM speed PI's gains follow the inertias they were
designed for (``kp = 2 ζ ω_n J_eq``, ``ki = ω_n² J_eq``, J_eq the gear train's
inertia referred to the sun), so overriding ``sun.J`` keeps the speed loop at
its design point; the mesh damping's reference masses follow the bodies'
inertias the same way (:class:`~workbench.components.mesh.GearMesh`).
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from problems.kinelectric.drives import DriveSettings, drive_blocks
from problems.kinelectric.metrics import carrier_oscillation, torque_ripple_pct
from problems.kinelectric.parameters import KinelectricDrive, StartupScenario
from problems.kinelectric.stiffness import check_keying, gear_pairs, key_gain, stiffness_tables
from workbench.components.mechanics import Inertia, MotionTarget, TorqueActuator, TorqueRamp
from workbench.components.planetary import DynamicPlanetaryGear, IdealPlanetaryGear, planet_names, stationary_ratio
from workbench.contact_events import contact_summary
from workbench.control.pi import SpeedPI
from workbench.control.references import SpeedRamp
from workbench.errors import InputError
from workbench.problem import choose_solver
from workbench.results import Results
from workbench.scenario import Scenario
from workbench.solvers import CVODES, IDAS, RK4, BackendOptions, Recording, Sampled, simulate
from workbench.system import System
from workbench.units import rad_s_to_rpm

GEARS = ("ideal", "dynamic")
DRIVES = ("machines", "torque-sources")
RECORDED_CHANNELS = (
    "*.speed",
    "im.torque",
    "pmsm.torque",
    "carrier.*",
    "im.flux",
    "im.current",
    "im.torque_ref",
    "im.flux_ref",
    "pmsm.current",
    "pmsm_ref.torque",
    "*.hold_u_*.value",
    "gear.*.force",
    "gear.*.stiffness",
    "gear.*.load",
    "gear.*.mesh_phase",
    "gear.*_torque",
)
"""What runs with machines record besides the states (shell patterns; a leaner set runs faster)."""

SCENARIO_UNITS = {"im.speed_ref": "rad/s", "pmsm.torque_ref": "N m"}
"""The reference inputs a scenario file may drive (runs with machines), with their ports' SI units."""

RK4_STEP = 12.5e-6
"""s: RK4 step of the runs with machines. It keeps the 5-10 kHz planet modes well inside RK4's stability
limit (h w < 2.8) and the carrier torque within 1e-5 (RMS) of an rtol 1e-9 IDAS run (tests/benchmarks)."""


def sun_referred_inertia(drive: KinelectricDrive) -> float:
    """Inertia of the carrier-held gear train referred to the sun, kg m².

    J_eq = J_s + J_r (z_s/z_r)² + N J_p (z_s/z_p)² (rigid gear, carrier held).
    """
    return (
        drive.J_sun
        + drive.J_ring * (drive.z_sun / drive.z_ring) ** 2
        + drive.n_planets * drive.J_planet * (drive.z_sun / drive.z_planet) ** 2
    )


def speed_pi_gains(J, omega_n: float, zeta: float):
    """PI gains that place the speed loop J s² + kp s + ki at (ω_n, ζ).

    kp = 2 ζ ω_n J (N m s/rad), ki = ω_n² J (N m/rad); ``J`` a number or a CasADi expression.
    """
    if not (omega_n > 0 and zeta > 0):
        raise InputError("speed_loop", f"omega_n and zeta must be > 0, got {omega_n!r}, {zeta!r}")
    return 2.0 * zeta * omega_n * J, omega_n**2 * J


PLANET_ANGLE_SCALE, PLANET_SPEED_SCALE = 500.0, 600.0
"""Nominal planet angle (rad) and speed (rad/s) for the solver's error control."""


def build_gear(drive: KinelectricDrive, gear: str, energy_outputs: bool = True):
    """The gear ``"gear"``: ``"ideal"`` (rigid constraint) or ``"dynamic"`` (a mesh element per tooth mesh).

    ``energy_outputs``: the meshes' elastic-energy and parametric-power
    outputs (costly; the start-up leaves them out). The dynamic gear's tables
    are keyed as ``drive.stiffness_keying`` says: by each mesh's own force, or
    by a machine torque through a gain (the gear's input ``load_key_signal``).
    """
    if gear == "ideal":
        return IdealPlanetaryGear(
            "gear",
            drive.z_sun,
            drive.z_planet,
            drive.z_ring,
            drive.n_planets,
            m_n=drive.m_n,
            beta=drive.beta,
            J_planet=drive.J_planet,
            m_planet=drive.m_planet,
            planet_angle_scale=PLANET_ANGLE_SCALE,
            planet_speed_scale=PLANET_SPEED_SCALE,
        )
    check_keying(drive.stiffness_keying)
    sp, rp = gear_pairs(drive)
    table_sp, table_rp = stiffness_tables(drive)
    key = key_gain(drive.stiffness_keying, sp, rp, drive.n_planets)
    return DynamicPlanetaryGear(
        "gear",
        sp,
        rp,
        drive.n_planets,
        table_sp,
        table_rp,
        J_planet=drive.J_planet,
        m_planet=drive.m_planet,
        phasing=drive.mesh_phasing,
        load_key_gain=None if key is None else key[1],
        D=drive.damping_factor,
        scale=drive.stiffness_scale,
        backlash=drive.backlash,
        energy_outputs=energy_outputs,
        planet_angle_scale=PLANET_ANGLE_SCALE,
        planet_speed_scale=PLANET_SPEED_SCALE,
    )


def planet_inertia_names(drive: KinelectricDrive, gear: str) -> list[str]:
    """The parameters holding the planets' inertia in the gear's system."""
    if gear == "ideal":
        return ["gear.J_planet"] * drive.n_planets
    return [f"gear.{p}.J" for p in planet_names(drive.n_planets)]


def build_startup_system(
    drive: KinelectricDrive | None = None,
    scenario: StartupScenario | None = None,
    gear: str = "dynamic",
    drives: str = "machines",
    settings: DriveSettings | None = None,
    external: frozenset[str] = frozenset(),
) -> System:
    """The start-up drivetrain as one symbolic system.

    Parameters
    ----------
    drive, scenario
        Parameter set and scenario (default the paper's, uncalibrated stiffness).
    gear : str
        Gear model, one of :data:`GEARS`.
    drives : str
        ``"machines"``: IM with FOC and PMSM with torque control, digital
        controllers (run with the sampled backend); ``"torque-sources"``:
        ideal torque actuators with a continuous speed PI.
    settings : DriveSettings
        Drive and control settings (machines only).
    external : frozenset of str
        Reference inputs of the drives (``im.speed_ref``, rad/s; ``pmsm.torque_ref``, N m) that the run
        drives (a scenario file) instead of the reference blocks ``speed_ref`` and ``pmsm_ref``, which are
        then left out (machines only).
    """
    drive = KinelectricDrive() if drive is None else drive
    scenario = StartupScenario() if scenario is None else scenario
    settings = DriveSettings() if settings is None else settings
    if gear not in GEARS:
        raise InputError("gear", f"unknown gear model '{gear}'; valid gear models are: {', '.join(GEARS)}")
    if drives not in DRIVES:
        raise InputError("drives", f"unknown drives '{drives}'; valid drives are: {', '.join(DRIVES)}")
    if external and drives != "machines":
        raise InputError("external", f"the drives '{drives}' have no reference inputs to drive; only 'machines' do")
    kp, ki = speed_pi_gains(sun_referred_inertia(drive), scenario.speed_loop_omega_n, scenario.speed_loop_zeta)
    gear_model = build_gear(drive, gear, energy_outputs=False)
    blocks = [
        Inertia("sun", drive.J_sun),
        Inertia("ring", drive.J_ring, angle_scale=200.0, speed_scale=250.0),
        MotionTarget("carrier", drive.J_carrier, speed=scenario.carrier_speed),
        gear_model,
    ]
    connections = [("sun.flange", "gear.sun"), ("ring.flange", "gear.ring"), ("carrier.flange", "gear.carrier")]
    if drives == "machines":
        drive_b, drive_c = drive_blocks(scenario, settings, kp, ki, external)
        blocks += drive_b
        connections += drive_c + [("im.shaft", "sun.flange"), ("pmsm.shaft", "ring.flange")]
        pi = "im.control"
    else:
        blocks += [
            SpeedRamp("speed_ref", scenario.ramp_slope, scenario.target_speed),
            SpeedPI("im_speed_ctrl", kp, ki, scenario.im_torque_max),
            TorqueActuator("im"),
            TorqueRamp("pmsm", scenario.load_torque, scenario.load_rise_time),
        ]
        connections += [
            ("speed_ref.speed", "im_speed_ctrl.reference"),
            ("sun.speed", "im_speed_ctrl.speed"),
            ("im_speed_ctrl.torque", "im.torque_ref"),
            ("im.flange", "sun.flange"),
            ("pmsm.flange", "ring.flange"),
        ]
        pi = "im_speed_ctrl"
    key = key_gain(drive.stiffness_keying, *gear_pairs(drive), drive.n_planets) if gear == "dynamic" else None
    if key is not None:
        connections.append((key[0], "gear.load_key_signal"))
    # the speed PI follows the inertias it was designed for (module docstring)
    planets = planet_inertia_names(drive, gear)
    c_ring, c_planet = (drive.z_sun / drive.z_ring) ** 2, (drive.z_sun / drive.z_planet) ** 2
    omega_n, zeta = scenario.speed_loop_omega_n, scenario.speed_loop_zeta

    def J_eq(P):  # as sun_referred_inertia, of the parameters
        planet_sum = (
            drive.n_planets * P[planets[0]] if gear == "ideal" else sum(P[q] for q in planets[1:]) + P[planets[0]]
        )
        return P["sun.J"] + P["ring.J"] * c_ring + planet_sum * c_planet

    kp_name, ki_name = (f"{pi}.speed_kp", f"{pi}.speed_ki") if drives == "machines" else (f"{pi}.kp", f"{pi}.ki")
    derived = {
        kp_name: lambda P: speed_pi_gains(J_eq(P), omega_n, zeta)[0],
        ki_name: lambda P: speed_pi_gains(J_eq(P), omega_n, zeta)[1],
    }
    name = f"kinelectric-startup/{gear}/{drives}" + ("/external-references" if external else "")
    return System(blocks, connections, external=sorted(external), derived=derived, name=name)


def scenario_figures(res: Results, scenario: dict) -> dict:
    """Figures of a run driven by a scenario file: which file, and how the drives followed its references.

    ``sun_speed_error_rpm_*``: sun speed − IM speed reference (the recorded input ``im.speed_ref``, held on
    each output interval), max abs, RMS and at the end; ``pmsm_torque_error_Nm_max_abs``: PMSM air-gap torque
    (with its ripple) − torque reference. The overshoot against the paper's ramp is undefined when the
    scenario drives the speed reference.
    """
    out: dict[str, object] = {"scenario": scenario}
    undefined: dict[str, str] = {}
    if "im.speed_ref" in scenario["inputs"]:
        err = rad_s_to_rpm(res["sun.speed"] - res.on_grid_of("im.speed_ref", "sun.speed"))
        out |= {
            "sun_speed_error_rpm_max_abs": float(np.max(np.abs(err))),
            "sun_speed_error_rpm_rms": float(np.sqrt(np.mean(err**2))),
            "sun_speed_error_rpm_at_end": float(err[-1]),
            "im_torque_Nm_min": float(np.min(res["im.torque"])),
            "overshoot_pct": None,
        }
        undefined["overshoot_pct"] = "the scenario drives the IM speed reference (no paper ramp to overshoot)"
    if "pmsm.torque_ref" in scenario["inputs"]:
        out["pmsm_torque_error_Nm_max_abs"] = float(
            np.max(np.abs(res["pmsm.torque"] - res.on_grid_of("pmsm.torque_ref", "pmsm.torque")))
        )
    if undefined:
        out["undefined"] = undefined
    return out


@dataclass
class StartupProblem:
    """``kinelectric-startup``: the paper's speed-controlled start-up of the IM under load."""

    drive: KinelectricDrive = field(default_factory=lambda: KinelectricDrive.calibrated("own-load"))
    """The physical keying (each mesh's own load) with the stiffness scale fitted to 468 Hz at t = 0.2 s."""
    scenario: StartupScenario = field(default_factory=StartupScenario)
    name: str = "kinelectric-startup"
    description: str = (
        "KinelectricDrive start-up: IM (FOC, 16 kHz digital control) ramps 2300 rpm/s to 12,000 rpm, "
        "PMSM (torque control) loads 10 Nm, carrier held (Franck et al. 2021)"
    )
    cases: tuple[str, ...] = GEARS
    drives: str = "machines"
    settings: DriveSettings = field(default_factory=DriveSettings)
    channels: tuple[str, ...] | None = RECORDED_CHANNELS
    """Outputs recorded in runs with machines (states always; None: all)."""
    _systems: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def t_end(self) -> float:
        return self.scenario.t_end

    @property
    def fs(self) -> float:
        return self.scenario.fs

    @property
    def solvers(self) -> tuple[str, ...]:
        return ("rk4", "cvodes", "idas") if self.drives == "machines" else ("idas", "cvodes", "rk4")

    def solver(self, name: str | None = None, **settings) -> BackendOptions:
        """The run's option set. With machines: the sampled backend at the control rate, its inner
        integrator ``name`` (``"rk4"``, h = :data:`RK4_STEP`, or the adaptive reference ``"cvodes"``/``"idas"``)
        with ``settings``; with torque sources the continuous backend ``name`` (default IDAS)."""
        defaults = {"rk4": RK4(max_step=RK4_STEP), "cvodes": CVODES(), "idas": IDAS()}
        if self.drives != "machines":
            # rtol = atol = 1e-8: at IDAS's own default (1e-6) the dynamic gear's carrier torque is 1.6e-4 of its
            # range off an rtol 1e-10 run over 0.1 s; at 1e-8 it is 2e-6, for about 10 % more time
            continuous = {"idas": IDAS(rtol=1e-8, atol=1e-8), "cvodes": CVODES(rtol=1e-8, atol=1e-8), "rk4": RK4()}
            return choose_solver({k: continuous[k] for k in self.solvers}, name, self.name, **settings)
        inner = choose_solver(defaults, name, self.name, **settings)
        assert isinstance(inner, (RK4, CVODES, IDAS))
        return Sampled(rate=self.settings.control_rate, inner=inner)

    def system(self, gear: str = "dynamic", external: frozenset[str] = frozenset()) -> System:
        """The start-up system with this gear model (built once per set of settings); ``external``: the
        reference inputs a scenario drives (:func:`build_startup_system`), one system per set."""
        key = (gear, self.drive, self.scenario, self.drives, self.settings, frozenset(external))
        if key not in self._systems:
            self._systems[key] = build_startup_system(
                self.drive, self.scenario, gear, self.drives, self.settings, frozenset(external)
            )
        return self._systems[key]

    def scenario_inputs(self, case: str = "dynamic") -> dict[str, str]:
        """The inputs a scenario file may drive (name → SI unit): with machines the IM speed reference
        ``im.speed_ref`` (rad/s) and the PMSM torque reference ``pmsm.torque_ref`` (N m), in every case;
        each one a scenario gives replaces its reference block (``speed_ref``, ``pmsm_ref``), the other
        keeps the paper's. With torque sources: none."""
        if self.drives != "machines":
            return {}
        return dict(SCENARIO_UNITS)

    def recorded_channels(self, gear: str = "dynamic", external: frozenset[str] = frozenset()) -> list[str] | None:
        """The patterns of :attr:`channels` that this gear model's system has (None: record all)."""
        if self.channels is None:
            return None
        names = self.system(gear, external).y_names
        return [c for c in self.channels if fnmatch.filter(names, c)]

    def run(
        self,
        case: str = "dynamic",
        *,
        t_end: float | None = None,
        fs: float | None = None,
        solver: BackendOptions | None = None,
        params: dict | None = None,
        progress: Callable[[float, float], None] | None = None,
        scenario: Scenario | None = None,
        recording: Recording | None = None,
    ) -> Results:
        """Simulate the start-up with one gear model (default 7 s at 80 kHz), ``solver`` as :meth:`solver` gives.

        ``scenario``: a scenario file (:class:`~workbench.scenario.Scenario`; not the paper's
        :attr:`StartupProblem.scenario` parameters) whose columns drive the reference inputs of
        :meth:`scenario_inputs`; the run then lasts the scenario (unless ``t_end`` says otherwise, at most
        its length unless it holds its last values) and its path and hash go into ``meta["scenario"]``.
        ``recording`` streams the channels to a file as the run goes.
        """
        if case not in GEARS:
            raise InputError("case", f"unknown case '{case}' of {self.name}; valid cases are: {', '.join(GEARS)}")
        external: frozenset[str] = frozenset()
        inputs = None
        meta: dict[str, object] = {"problem": self.name, "gear": case, "drives": self.drives}
        if scenario is not None:
            accepts = self.scenario_inputs(case)
            if not accepts:
                raise InputError("scenario", f"{self.name} ({self.drives}) takes no scenario file")
            scenario.check_inputs(accepts, self.name)
            t_end = scenario.t_end if t_end is None else t_end
            scenario.check_t_end(t_end)
            external = frozenset(scenario.table)
            inputs = scenario.inputs()
            meta["scenario"] = scenario.record()
        t_end = self.t_end if t_end is None else t_end
        fs = self.fs if fs is None else fs
        channels = self.recorded_channels(case, external) if self.drives == "machines" else None
        return simulate(
            self.system(case, external),
            t_end,
            fs,
            solver=solver or self.solver(),
            params=params,
            inputs=inputs,
            channels=channels,
            progress=progress,
            meta=meta,
            recording=recording,
        )

    def summary(self, runs: dict[str, Results]) -> dict:
        """Headline figures per gear model (summary.json)."""
        return {case: self.run_summary(res) for case, res in runs.items()}

    def run_summary(self, res: Results) -> dict:
        """Headline figures of a run (keys carry their units)."""
        t = res.t

        def last_s(ch):  # the last second of a channel (each on its own grid)
            tt = res.time(ch)
            return tt >= tt[-1] - 1.0

        target = self.scenario.target_speed
        ramp_end = target / self.scenario.ramp_slope
        after = res.time("sun.speed") >= ramp_end
        sun_rpm = rad_s_to_rpm(res["sun.speed"])
        out: dict[str, object] = {
            "t_end_s": float(t[-1]),
            "sun_speed_rpm_at_end": float(sun_rpm[-1]),
            "ring_speed_rpm_at_end": float(rad_s_to_rpm(res["ring.speed"][-1])),
            "speed_ratio_at_end": float(res["sun.speed"][-1] / res["ring.speed"][-1]),
            "stationary_ratio": stationary_ratio(self.drive.z_sun, self.drive.z_ring),
            "carrier_torque_Nm_mean_last_s": float(np.mean(res["carrier.torque"][last_s("carrier.torque")])),
            "im_torque_Nm_max": float(np.max(res["im.torque"])),
            "pmsm_torque_Nm_mean_last_s": float(np.mean(res["pmsm.torque"][last_s("pmsm.torque")])),
            "overshoot_pct": float(100.0 * (np.max(res["sun.speed"][after]) / target - 1.0)) if after.any() else None,
            "wall_time_s": float(res.meta["stats"]["wall_time_s"]),
            "realtime_factor": float(res.meta["stats"]["wall_time_s"] / t[-1]),
            "recording_s": float(res.meta["stats"].get("record_s") or 0.0),
        }
        if not after.any():
            out["undefined"] = {"overshoot_pct": f"the run ends before the speed ramp does (at {ramp_end:.4g} s)"}
        scenario = res.meta.get("scenario")
        if scenario is not None:
            out |= scenario_figures(res, scenario)
        if t[-1] >= 0.2:
            out["pmsm_torque_Nm_at_0p2s"] = res.at("pmsm.torque", 0.2)
        if t[-1] >= 7.0:
            out["im_speed_rpm_at_7s"] = float(rad_s_to_rpm(res.at("sun.speed", 7.0)))
            out["pmsm_speed_rpm_at_7s"] = float(rad_s_to_rpm(res.at("ring.speed", 7.0)))
        out |= carrier_oscillation(res)
        for key, ch in (("pmsm_torque_ripple_pct", "pmsm.torque"), ("carrier_torque_ripple_pct", "carrier.torque")):
            out[key] = torque_ripple_pct(res.time(ch)[last_s(ch)], res[ch][last_s(ch)])
        meshes = sorted({c.rsplit(".", 1)[0] for c in res.channels if fnmatch.fnmatch(c, "gear.[sr]p*.force")})
        if meshes:  # dynamic gear
            carrier = res["carrier.torque"][last_s("carrier.torque")]
            sp = [m for m in meshes if m.startswith("gear.sp")]
            mean_sp = np.array([np.mean(res[f"{m}.force"][last_s(f"{m}.force")]) for m in sp])
            clamping = res.meta.get("table_clamping", {})
            out |= {
                "carrier_torque_Nm_p2p_last_s": float(np.ptp(carrier)),
                "mesh_force_N_max": float(max(np.max(res[f"{m}.force"]) for m in meshes)),
                "planet_load_share": [float(v) for v in mean_sp / mean_sp.sum()],
                "table_clamped_fraction": float(max((c["fraction"] for c in clamping.values()), default=0.0)),
            }
            out |= contact_summary(res, "gear.[sr]p*.force")
        return out

    def report(self, runs: dict[str, Results], summary: dict, out_dir: Path) -> list[Path]:
        # imported here: the report's figures and spectra (matplotlib, 0.3 s) are not needed to run, nor by sweeps
        from problems.kinelectric.report import write_startup_report

        return write_startup_report(self, runs, summary, out_dir)


def startup_problem() -> StartupProblem:
    """Entry point of ``kinelectric-startup`` (registered in pyproject.toml): machines with digital control."""
    return StartupProblem()


def startup_problem_torque_sources() -> StartupProblem:
    """Entry point of ``kinelectric-startup-torque-sources``: ideal torque sources stand in for the drives."""
    return StartupProblem(
        name="kinelectric-startup-torque-sources",
        drives="torque-sources",
        description="KinelectricDrive start-up with ideal torque sources for the machines "
        "(continuous speed PI on the sun, torque ramp on the ring)",
    )
