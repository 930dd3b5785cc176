"""The e-axle as a System: PMSM drive, two helical stages, open differential, half-shafts, wheels, vehicle.

Bodies: ``rotor`` (PMSM rotor + stage-1 pinion), ``intermediate`` (stage-1
wheel + stage-2 pinion), ``cage`` (stage-2 wheel + differential),
``side_left``/``side_right`` (side gears), ``wheel_left``/``wheel_right``;
the vehicle's translation is the :class:`~workbench.components.vehicle.Vehicle`
``vehicle``. The torque request ``request`` (a scripted profile, N m) reaches
the PMSM's torque control directly or through the anti-jerk block
``anti_jerk``.

``digital=True`` samples the torque control (and the anti-jerk) at the
control rate with one sample of delay (the sampled-data backend);
``digital=False`` is the same plant with continuous control, which the
linearisation uses (at the shuffle's ~10 Hz a 10 kHz sample-and-hold lags by
0.2°: negligible).
"""

from __future__ import annotations

from functools import lru_cache

from problems.eaxle.parameters import EaxleParams
from workbench.block import Block
from workbench.components import gear_geometry
from workbench.components.differential import Differential
from workbench.components.drives import PmsmDrive
from workbench.components.gear_pair import GearPair
from workbench.components.inverter import DcLink
from workbench.components.losses import Drag, LoadLoss
from workbench.components.mechanics import Inertia
from workbench.components.shaft import Shaft
from workbench.components.vehicle import Vehicle, Wheel
from workbench.composite import Composite
from workbench.control.anti_jerk import AntiJerk
from workbench.control.pmsm_control import PmsmCurrentControlDesign
from workbench.control.references import Profile
from workbench.maps.pmsm import synthetic_pmsm_maps
from workbench.system import System

SIDES = ("left", "right")


@lru_cache(maxsize=2)
def pmsm_maps(params: EaxleParams):
    """The synthetic PMSM maps (generated once per process)."""
    return synthetic_pmsm_maps(params.pmsm)


def stage_geometry(params: EaxleParams, stage: int) -> gear_geometry.GearGeometry:
    """Geometry of stage 1 or 2 (external helical pair)."""
    z1, z2 = params.z_stage1 if stage == 1 else params.z_stage2
    m_n, beta, b = (
        (params.m_n_stage1, params.beta_stage1, params.b_stage1)
        if stage == 1
        else (params.m_n_stage2, params.beta_stage2, params.b_stage2)
    )
    return gear_geometry.GearGeometry(z1=z1, z2=z2, m_n=m_n, alpha_n=params.alpha_n, beta=beta, b=b)


def build_eaxle_system(params: EaxleParams, request_points, *, digital: bool = True, anti_jerk: bool = False) -> System:
    """The e-axle system with the torque request through ``request_points`` ((t s, T N m) pairs, linear)."""
    P = params
    maps = pmsm_maps(P)
    design = PmsmCurrentControlDesign.from_maps(maps, P.pmsm.R_s, P.current_bandwidth, sample_time=1.0 / P.control_rate)
    g1, g2 = stage_geometry(P, 1), stage_geometry(P, 2)
    blocks: list[Block | Composite] = [
        Profile("request", request_points, "N m"),
        PmsmDrive("motor", maps, P.pmsm.R_s, design, digital=digital, method="linear"),
        DcLink("dc", U0=P.u_dc),
        Inertia("rotor", P.J_rotor, speed_scale=500.0),
        Drag("rotor_drag", T_c=P.drag_T_c, c_v=P.drag_c_v, w_eps=1.0),
        LoadLoss("gear_loss", P.stage_efficiency**2, w_eps=1.0),
        GearPair("stage1", g1, loads_N=(0.0, 2e3, 6e3, 2e4, 6e4), D=P.mesh_D, backlash=P.backlash_stage1),
        Inertia("intermediate", P.J_intermediate, speed_scale=200.0),
        GearPair("stage2", g2, loads_N=(0.0, 5e3, 1.5e4, 5e4, 1.5e5), D=P.mesh_D, backlash=P.backlash_stage2),
        Inertia("cage", P.J_cage, speed_scale=50.0),
        Differential("diff"),
        Vehicle("vehicle", P.m_vehicle, c_rr=P.c_rr, c_d_A=P.c_d_A),
    ]
    conns = [
        ("dc.dc", "motor.dc"),
        ("motor.shaft", "rotor.flange"),
        ("rotor.flange", "rotor_drag.flange"),
        ("rotor.flange", "gear_loss.flange"),
        ("motor.torque", "gear_loss.load"),
        ("rotor.flange", "stage1.gear1"),
        ("stage1.gear2", "intermediate.flange"),
        ("intermediate.flange", "stage2.gear1"),
        ("stage2.gear2", "cage.flange"),
        ("cage.flange", "diff.cage"),
    ]
    for side, c in zip(SIDES, (P.c_shaft_left, P.c_shaft_right)):
        blocks += [
            Inertia(f"side_{side}", P.J_side, speed_scale=50.0),
            Shaft(f"shaft_{side}", c, P.d_shaft, twist_scale=1e-2),
            Wheel(f"wheel_{side}", P.J_wheel, P.r_wheel, C_kappa=P.C_kappa, F_max=P.F_max, sigma=P.sigma),
        ]
        conns += [
            (f"diff.{side}", f"side_{side}.flange"),
            (f"side_{side}.flange", f"shaft_{side}.a"),
            (f"shaft_{side}.b", f"wheel_{side}.hub"),
            ("vehicle.speed", f"wheel_{side}.vehicle_speed"),
            (f"wheel_{side}.force", "vehicle.force"),
        ]
    if anti_jerk:
        k_cage = 4.0 / (1.0 / P.c_shaft_left + 1.0 / P.c_shaft_right)  # both shafts through the differential
        blocks.append(AntiJerk("anti_jerk", P.ratio, 0.0, compliance=P.ratio / k_cage, digital=digital))
        conns += [
            ("request.value", "anti_jerk.torque_ref_in"),
            ("rotor.speed", "anti_jerk.motor_speed"),
            ("wheel_left.speed", "anti_jerk.wheel_speed"),
            ("wheel_right.speed", "anti_jerk.wheel_speed"),
            ("anti_jerk.torque_ref_out", "motor.torque_ref"),
        ]
    else:
        conns.append(("request.value", "motor.torque_ref"))
    name = "eaxle" + ("+anti-jerk" if anti_jerk else "") + ("" if digital else " (continuous control)")
    return System(blocks, conns, name=name)


def rolling_start(params: EaxleParams, v0: float) -> dict:
    """Start values of the body speeds (rad/s) for the vehicle rolling at ``v0`` (m/s), no slip, no twist."""
    w_wheel = v0 / params.r_wheel
    (a, b), _ = params.z_stage1, params.z_stage2
    w_rotor = params.ratio * w_wheel
    return {
        "wheel_left.speed": w_wheel,
        "wheel_right.speed": w_wheel,
        "side_left.speed": w_wheel,
        "side_right.speed": w_wheel,
        "cage.speed": w_wheel,
        "intermediate.speed": -w_rotor * a / b,
        "rotor.speed": w_rotor,
    }
