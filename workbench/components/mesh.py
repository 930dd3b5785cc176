"""The gear-mesh force element (paper Sec. 2.2 and 4.3): one block per tooth mesh.

A 1-D spring ``c`` and damper ``k`` along the line of action in the *normal*
section of a helical mesh, between a wheel (sun or ring) and a planet, both
carried relative to the carrier. The block has three flanges: ``wheel``,
``planet`` and ``carrier`` (the planet's pin is on the carrier).

Deflection (Lin & Parker torsional form, transverse base-circle kinematics,
projected onto the normal line of action with cos β_b)::

    external (sun–planet):  dδ/dt = cos β_b [ r_b1 (ω_1 − ω_c) + r_b2 (ω_2 − ω_c) ]
    internal (ring–planet): dδ/dt = cos β_b [ r_b1 (ω_1 − ω_c) − r_b2 (ω_2 − ω_c) ]

Body 1 is the wheel (sun or ring), body 2 the planet. The deflection is a
state of the block, integrated from these speeds, scaled to µm: absolute
angles reach thousands of rad, and their tolerance would swamp a µm
deflection (measured: a run on absolute angles was 5 times faster and its mesh force
2.4 N wrong). Constant offsets (planet position errors
``offset``) and the optional transmission-error path ``s(φ)`` are added::

    δ_eff = δ + offset + s(φ),     s(φ) = te1 sin φ + te2 sin 2φ      (m)

The path is built where a mesh has a transmission error when it is built (``te1`` or ``te2``
not zero), or where ``transmission_error=True`` asks for it (to vary te1, te2 from zero at run
time, in a sweep); elsewhere s(φ) = 0 costs nothing (its sine and cosine were a fifth of the
start-up's compiled time, docs/performance.md) and overriding te1 or te2 is refused by name.

Mesh phase φ (rad, one mesh period = 2π)::

    external: φ = z_1 (θ_1 − θ_c) + γ        internal: φ = −z_1 (θ_1 − θ_c) + γ

with the planet's phase offset γ (mesh phasing).

Normal force, acting only while the teeth touch (contact loss and backlash)::

    δ_eff > 0            F_N = max(c δ_eff + k dδ_eff/dt, 0)           drive flank
    δ_eff < −j           F_N = min(c (δ_eff + j) + k dδ_eff/dt, 0)     back flank
    otherwise            F_N = 0                                       in the backlash

``j`` is the backlash along the normal line of action (m). The max/min stop
the damper from pulling the teeth together.

Stiffness ``c = scale · table(φ, load)`` from a 2-D
:class:`~workbench.maps.mesh_stiffness.MeshStiffnessTable`, linearly
interpolated, the angle wrapped and the load clamped (the clamp distance is
an output so runs can report it). The load the table is keyed by is, by
default, the mesh's **own instantaneous elastic force**: the spring is then
the nonlinear, conservative law F_e = c(φ, F_e) δ_c, solved exactly per load
segment of the bilinear table
(:meth:`~workbench.maps.mesh_stiffness.MeshStiffnessTable.casadi_own_load`).
(A low-pass filtered own force would be simpler but feeds energy into the
gear mode: the lagging stiffness acts as negative damping.) Alternatively the
table is keyed by any signal wired to ``load_key`` (the paper's likely keying
by a machine torque), F_e = c(φ, load_key) δ_c. Damping from the damping
factor D::

    k = 2 D sqrt(c · m_ref),      m_ref = m_1 m_2 / (m_1 + m_2),  m_i = J_i / (r_bi cos β_b)²

the equivalent mass of the two gears along the normal line of action (the
gear pair's own mass: this gives a drivetrain mode much slower than the
mesh's own frequency far less than D of damping). ``J_i`` is the inertia of
the body at the flange (read from the node, so it follows a run-time
override of that body's inertia); a flange whose motion is prescribed counts
as infinitely heavy (``m_ref`` is then the other body's mass).

Reactions (power consistent: F_N dδ/dt = −Σ T ω), the torques the mesh
applies to the bodies (the flanges receive their negatives)::

    T_1 = −F_N cos β_b r_b1,   T_2 = ∓F_N cos β_b r_b2 (− external, + internal)
    T_c = F_N cos β_b (r_b1 ± r_b2)       (on the carrier, through the planet's pin)

Force components (paper eqs. 2–4, rotation about −β and +α_n) in the
carrier frame, acting on the planet: tangential F_t = F_N cos α_n cos β,
radial F_r = F_N sin α_n (outward from the sun mesh, inward from the ring
mesh), axial F_a = F_N cos α_n sin β.

Translations (option ``line_angle``, used by the translational planetary,
:mod:`workbench.components.planetary_translation`): the wheel centre moves by
``u_w`` (m, fixed frame) and the planet centre deviates by ``u_p`` from its
nominal orbit point; the transverse line of action has the direction
``d = (-sin a, cos a)``, ``a = theta_c + line_angle`` (``line_angle = psi - alpha_w``
for a sun mesh, ``psi + alpha_w`` for a ring mesh, Lin & Parker's). The
deflection then holds the translations exactly as a function of the
configuration, ``delta = cos beta_b [rotational part + (u_w - u_p) . d]``, so::

    dδ/dt += cos β_b [ (du_w − du_p) · d + ω_c (u_w − u_p) · (ẑ × d) ]

and the mesh pushes the wheel centre by ``−F_N cos β_b d``, the planet centre
by ``+F_N cos β_b d`` (its pin, a spring of its own, passes that on to the
carrier), and the carrier only by ``−F_N cos β_b [(u_w − u_p) · (ẑ × d) −
(r_b1 ± r_b2 − carrier_arm)]``: the rotation of the line with the carrier, and
what is left of the rigid-pin torque when ``carrier_arm = r_c cos α_w``
differs from the base radii (zero for consistent geometry), so that the
power balance is exact. The same line serves the back flank (the lumped model's
simplification). The radial and tangential components ``F_r``, ``F_t`` are
then not wired to the planet pins (the pins are springs of their own).

Energy terms (outputs): elastic energy V(φ, δ_c) = ∫₀^δc F_e dδ (δ_c the
spring's compression, 0 in the backlash; in closed form per load segment of
the bilinear table for the own-load keying, ½ c δ_c² for the signal keying), parametric power ∂V/∂φ dφ/dt (the work the
changing mesh stiffness does; for the signal keying without the part from a
changing load key), damping power (F_N − F_e) dδ_eff/dt >= 0, so that
``power = F_N dδ_eff/dt = dV/dt − parametric power + damping power`` (the
power the mesh takes from the bodies).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from workbench.block import Block, Elastic, Equations, Flange, Parameter, Port, Symbols, Variable
from workbench.checks import is_positive
from workbench.components.gear_geometry import GearGeometry
from workbench.errors import InputError
from workbench.maps.axes import periodic_key
from workbench.maps.mesh_stiffness import MeshStiffnessTable


def helical_force_components(F_N, alpha_n: float, beta: float):
    """Tangential, radial and axial force from the normal tooth force (paper eqs. 3–4).

    ``[F_t, F_r, F_a] = S01 · S12 · [F_N, 0, 0]`` with ``S12`` the rotation by
    +α_n about z and ``S01`` the rotation by −β about y::

        F_t = F_N cos α_n cos β,   F_r = F_N sin α_n,   F_a = F_N cos α_n sin β

    Works on floats, numpy arrays and CasADi expressions (N in, N out).
    """
    ca_, sa = math.cos(alpha_n), math.sin(alpha_n)
    cb, sb = math.cos(-beta), math.sin(-beta)
    S12 = np.array([[ca_, -sa, 0.0], [sa, ca_, 0.0], [0.0, 0.0, 1.0]])
    S01 = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    col = (S01 @ S12)[:, 0]
    return col[0] * F_N, col[1] * F_N, col[2] * F_N


class GearMesh(Block):
    """One tooth mesh between a wheel (sun or ring, flange ``wheel``) and a planet (flange ``planet``) on a carrier.

    Parameters
    ----------
    name : str
        E.g. ``"gear.sp1"``.
    pair : GearGeometry
        Geometry; ``pair.internal`` selects the ring–planet form. For the
        external pair gear 1 is the sun; for the internal pair gear 1 is the
        planet and gear 2 the ring (the GearGeometry convention), and this block
        takes the ring as its wheel.
    table : MeshStiffnessTable
        Stiffness along the normal line of action [N/m] over (mesh phase, load).
    phase : float
        Mesh phase offset γ of this mesh, rad.
    own_load_key : bool
        True: the table's load axis is keyed by this mesh's own elastic force
        (nonlinear spring, see module docstring). False: by the ``load_key``
        input (wire any signal, e.g. a machine torque through a gain).
    D, scale, backlash, offset, te1, te2 : float
        Defaults of the symbolic parameters (see module docstring).
    transmission_error : bool, optional
        Build the transmission-error path s(φ): True always, False never (te1 = te2 = 0 then),
        None (default) where te1 or te2 is not zero. Without it te1 and te2 are build-time
        constants.
    energy_outputs : bool
        Give ``elastic_energy`` and ``parametric_power`` (for energy
        balances). Costly for the own-load spring (an 8-point quadrature of
        the force law at every output sample); long runs may leave them out.
    line_angle : float, optional
        With translations: angle of the transverse line of action in the
        carrier frame, rad (module docstring); adds the inputs ``wheel_u_x``,
        ``wheel_u_y``, ``wheel_v_x``, ``wheel_v_y``, ``planet_u_x``,
        ``planet_u_y``, ``planet_du_x``, ``planet_du_y`` and the outputs
        ``wheel_F_x``, ``wheel_F_y``, ``planet_F_x``, ``planet_F_y`` (N, fixed frame).
    carrier_arm : float
        With ``line_angle``: ``r_c cos alpha_w`` (m), the carrier radius
        projected on the line of action.
    """

    kind = "mesh"

    def __init__(
        self,
        name: str,
        pair: GearGeometry,
        table: MeshStiffnessTable,
        *,
        phase: float = 0.0,
        own_load_key: bool = True,
        D: float = 0.05,
        scale: float = 1.0,
        backlash: float = 50e-6,
        offset: float = 0.0,
        te1: float = 0.0,
        te2: float = 0.0,
        transmission_error: bool | None = None,
        deflection_scale: float = 1e-6,
        energy_outputs: bool = True,
        line_angle: float | None = None,
        carrier_arm: float = 0.0,
    ):
        if not isinstance(pair, GearGeometry):
            raise InputError(f"{name}.pair", f"expected a GearGeometry, got {type(pair).__name__}")
        if not isinstance(table, MeshStiffnessTable):
            raise InputError(f"{name}.table", f"expected a MeshStiffnessTable, got {type(table).__name__}")
        if not D >= 0:
            raise InputError(f"{name}.D", f"damping factor must be >= 0, got {D!r}")
        if not is_positive(scale):
            raise InputError(f"{name}.scale", f"stiffness scale must be > 0, got {scale!r}")
        if transmission_error is None:
            transmission_error = te1 != 0.0 or te2 != 0.0
        if not isinstance(transmission_error, bool):
            raise InputError(f"{name}.transmission_error", f"expected True, False or None, got {transmission_error!r}")
        if not transmission_error and (te1 != 0.0 or te2 != 0.0):
            raise InputError(
                f"{name}.transmission_error",
                f"is False, but te1 = {te1!r} m, te2 = {te2!r} m give a transmission error: leave it at None or True",
            )
        self.transmission_error = transmission_error
        self.pair, self.table, self.own_load_key = pair, table, bool(own_load_key)
        if self.own_load_key:
            table.check_own_load_keying()
        self.internal = pair.internal
        if self.internal:  # GearGeometry: gear 1 = planet, gear 2 = ring; here body 1 = ring
            self.r_b1, self.r_b2, self.z_1 = abs(pair.base_radius2), pair.base_radius1, pair.z2
        else:
            self.r_b1, self.r_b2, self.z_1 = pair.base_radius1, pair.base_radius2, pair.z1
        self._deflection_scale = deflection_scale
        self.energy_outputs = bool(energy_outputs)
        if line_angle is not None and not math.isfinite(line_angle):
            raise InputError(f"{name}.line_angle", f"expected a finite angle (rad), got {line_angle!r}")
        self.line_angle = None if line_angle is None else float(line_angle)
        if line_angle is not None and not is_positive(carrier_arm):
            raise InputError(f"{name}.carrier_arm", f"expected r_c cos(alpha_w) > 0 m, got {carrier_arm!r}")
        self.carrier_arm = float(carrier_arm)
        super().__init__(name, D=D, scale=scale, backlash=backlash, offset=offset, te1=te1, te2=te2, phase=phase)

    def flanges(self):
        return [Flange("wheel", "sun or ring"), Flange("planet", "the planet"), Flange("carrier", "the carrier")]

    def states(self):
        return [
            Variable(
                "deflection",
                "m",
                0.0,
                self._deflection_scale,
                "integrated kinematic deflection along the normal line of action",
                kind="mechanical",
            )
        ]

    def elastic(self):
        return [
            Elastic("deflection", "force", kind="mesh", angle_flanges=("wheel", "carrier"), phase_parameter="phase")
        ]

    def parameters(self):
        without = "" if self.transmission_error else "; not built: give the mesh transmission_error=True to vary it"
        te = [
            Parameter(
                name,
                0.0,
                "m",
                -1e-3,
                1e-3,
                f"transmission-error path, {which} mesh harmonic amplitude{without}",
                build_time=not self.transmission_error,
            )
            for name, which in (("te1", "1st"), ("te2", "2nd"))
        ]
        return [
            Parameter("D", 0.05, "1", 0.0, 10.0, "damping factor"),
            Parameter("scale", 1.0, "1", 1e-6, 1e6, "factor on the stiffness table"),
            Parameter("backlash", 50e-6, "m", 0.0, 1.0, "backlash along the normal line of action"),
            Parameter("offset", 0.0, "m", -1e-2, 1e-2, "constant deflection offset (planet position errors)"),
            *te,
            Parameter("phase", 0.0, "rad", doc="mesh phase offset of this mesh"),
        ]

    def inputs(self):
        ports = [] if self.own_load_key else [Port("load_key", "N", doc="load the stiffness table is keyed by")]
        if self.line_angle is not None:
            ports += [
                Port(f"{body}_{q}_{c}", unit, doc=f"{what} of the {body} centre along {c} (fixed frame)")
                for body, q, unit, what in (
                    ("wheel", "u", "m", "translation"),
                    ("wheel", "v", "m/s", "velocity"),
                    ("planet", "u", "m", "deviation from the nominal orbit point"),
                    ("planet", "du", "m/s", "rate of the deviation"),
                )
                for c in ("x", "y")
            ]
        return ports

    def outputs(self):
        return [
            Port("force", "N", doc="normal tooth force F_N (>0 on the drive flank)"),
            Port("stiffness", "N/m", doc="mesh stiffness c (secant: F_e / compression)"),
            Port("load", "N", doc="load the stiffness table is keyed by"),
            Port("damping", "N s/m", doc="mesh damping constant k"),
            Port("mesh_phase", "rad", doc="mesh phase wrapped to [0, 2 pi)"),
            Port("deflection_eff", "m", doc="effective deflection incl. offset and transmission error"),
            Port("contact", "1", doc="1 drive flank, -1 back flank, 0 in the backlash"),
            Port("F_t", "N", doc="tangential force on the planet (carrier frame)"),
            Port("F_r", "N", doc="radial force on the planet, outward positive (carrier frame)"),
            Port("F_a", "N", doc="axial force"),
            Port("wheel_torque", "N m", doc="torque of the mesh on the sun or ring"),
            Port("planet_torque", "N m", doc="torque of the mesh on the planet"),
            Port("carrier_torque", "N m", doc="torque of the mesh on the carrier (through the planet pin)"),
            *(
                [
                    Port("elastic_energy", "J", doc="integral of the spring force over the compression"),
                    Port("parametric_power", "W", doc="work rate of the changing mesh stiffness, dV/dphi dphi/dt"),
                ]
                if self.energy_outputs
                else []
            ),
            Port("damping_power", "W", doc="power dissipated in the damper"),
            Port("power", "W", doc="power the mesh takes from the bodies, F_N dδ_eff/dt"),
            Port("load_clamp", "N", doc="how far the load key lies outside the table's load axis", kind="clamp"),
            *(
                [
                    Port(f"{body}_F_{c}", "N", doc=f"force of the mesh on the {body} centre along {c} (fixed frame)")
                    for body in ("wheel", "planet")
                    for c in ("x", "y")
                ]
                if self.line_angle is not None
                else []
            ),
        ]

    def reference_mass(self, wheel, planet):
        """``m_ref`` (kg) from the inertias at the wheel and planet flanges (a prescribed one is infinitely heavy)."""
        cbb = math.cos(self.pair.beta_b)
        if wheel.prescribed and planet.prescribed:
            raise InputError(
                self.name,
                "the motion of both the wheel and the planet is prescribed; the mesh has "
                "no reference mass for its damping",
            )
        m1 = wheel.inertia / (self.r_b1 * cbb) ** 2
        m2 = planet.inertia / (self.r_b2 * cbb) ** 2
        if wheel.prescribed:
            return m2
        if planet.prescribed:
            return m1
        return m1 * m2 / (m1 + m2)

    def equations(self, s: Symbols) -> Equations:
        p, u = s.p, s.u
        wheel, planet, carrier = s.flange("wheel"), s.flange("planet"), s.flange("carrier")
        cbb = math.cos(self.pair.beta_b)
        sign2 = -1.0 if self.internal else 1.0
        w1 = wheel.speed - carrier.speed
        w2 = planet.speed - carrier.speed
        d_kin_rate = cbb * (self.r_b1 * w1 + sign2 * self.r_b2 * w2)
        if self.line_angle is not None:  # translations (module docstring)
            a = carrier.angle + self.line_angle
            d, zd = (-ca.sin(a), ca.cos(a)), (-ca.cos(a), -ca.sin(a))  # line direction and z x d
            rel = (u["wheel_u_x"] - u["planet_u_x"], u["wheel_u_y"] - u["planet_u_y"])
            rel_rate = (u["wheel_v_x"] - u["planet_du_x"], u["wheel_v_y"] - u["planet_du_y"])
            lever = rel[0] * zd[0] + rel[1] * zd[1]  # d delta_t / d theta_c from the line's rotation
            d_kin_rate = d_kin_rate + cbb * (rel_rate[0] * d[0] + rel_rate[1] * d[1] + carrier.speed * lever)
        dir1 = -1.0 if self.internal else 1.0
        phi = dir1 * self.z_1 * (wheel.angle - carrier.angle) + p["phase"]
        phi_rate = dir1 * self.z_1 * w1
        # one sine and cosine (the compiler merges them into one sincos call), the second harmonic by the
        # double-angle identities: one library call per mesh and right-hand side instead of four (docs/performance.md)
        delta = s.x["deflection"] + p["offset"]
        delta_rate = d_kin_rate
        if self.transmission_error:
            sin1, cos1 = ca.sin(phi), ca.cos(phi)
            sin2, cos2 = 2 * (sin1 * cos1), cos1 * cos1 - sin1 * sin1
            s_te = p["te2"] * sin2 + p["te1"] * sin1  # in this order sin and cos are evaluated next to each other
            delta = delta + s_te
            delta_rate = delta_rate + (p["te1"] * cos1 + 2 * p["te2"] * cos2) * phi_rate

        j = p["backlash"]
        drive, back = delta > 0, delta < -j
        compression = ca.if_else(drive, delta, ca.if_else(back, delta + j, 0.0))  # spring compression (signed)
        d_abs = ca.fabs(compression)
        F_e_abs, c, load, clamp = self._spring(phi, d_abs, p["scale"], None if self.own_load_key else u["load_key"])
        F_e = ca.sign(compression) * F_e_abs
        k = 2.0 * p["D"] * ca.sqrt(c * self.reference_mass(wheel, planet))
        F = ca.if_else(
            drive, ca.fmax(F_e + k * delta_rate, 0.0), ca.if_else(back, ca.fmin(F_e + k * delta_rate, 0.0), 0.0)
        )
        F_t, F_r, F_a = helical_force_components(F, self.pair.alpha_n, self.pair.beta)
        # torques the flanges receive (the bodies get their negatives)
        on_wheel = F * cbb * self.r_b1
        on_planet = sign2 * F * cbb * self.r_b2
        on_carrier = -(F * cbb * (self.r_b1 + sign2 * self.r_b2))
        if self.line_angle is not None:  # the pins carry the mesh force; what is left (module docstring)
            on_carrier = -(F * cbb * (self.r_b1 + sign2 * self.r_b2 - self.carrier_arm)) + F * cbb * lever
        out = {
            "force": F,
            "stiffness": c,
            "load": load,
            "damping": k,
            "mesh_phase": periodic_key(phi, 2 * math.pi),
            "deflection_eff": delta,
            "contact": ca.if_else(drive, 1.0, ca.if_else(back, -1.0, 0.0)),
            "F_t": F_t,
            "F_r": -F_r if self.internal else F_r,
            "F_a": F_a,
            "wheel_torque": -on_wheel,
            "planet_torque": -on_planet,
            "carrier_torque": -on_carrier,
            "damping_power": (F - F_e) * delta_rate,
            "power": F * delta_rate,
            "load_clamp": clamp,
        }
        if self.line_angle is not None:
            out |= {
                "wheel_F_x": -F * cbb * d[0],
                "wheel_F_y": -F * cbb * d[1],
                "planet_F_x": F * cbb * d[0],
                "planet_F_y": F * cbb * d[1],
            }
        if self.energy_outputs:
            V, dV_dphi = self._elastic_energy(phi, d_abs, p["scale"], None if self.own_load_key else u["load_key"])
            out |= {"elastic_energy": V, "parametric_power": dV_dphi * phi_rate}
        return Equations(
            ode={"deflection": d_kin_rate},
            torque={"wheel": on_wheel, "planet": on_planet, "carrier": on_carrier},
            out=out,
        )

    def _spring(self, phi, d, scale, load_key):
        """Elastic force magnitude (N), secant stiffness (N/m), table load key (N) and clamp (N) at compression d >= 0."""
        if load_key is None:  # own instantaneous force: F = scale c(φ, F) d
            F_tab, secant, clamp = self.table.casadi_own_load_secant(phi, scale * d)
            return F_tab, scale * secant, F_tab, clamp
        c_tab, lo, hi = self.table.casadi(phi, load_key)
        return scale * c_tab * d, scale * c_tab, load_key + 0 * phi, lo + hi

    def _elastic_energy(self, phi, d, scale, load_key):
        """V = ∫₀^d F_e(φ, s) ds (J) and ∂V/∂φ (J/rad).

        Exact for both keyings: the own-load spring's closed form per load
        segment of the bilinear table (so ∂V/∂d is the spring force itself,
        and the energy account closes to the solver's tolerance), ½ c d² for
        the signal keying.
        """
        a, dd, sc, key = (ca.MX.sym(n) for n in ("phi", "d", "scale", "key"))
        if load_key is None:  # F_e(s) = F_tab(scale s), so V = ∫₀^(scale d) F_tab du / scale
            V = self.table.casadi_own_load_energy(a, sc * dd) / sc
        else:
            V = 0.5 * sc * self.table.casadi(a, key)[0] * dd**2
        f = ca.Function("elastic_energy", [a, dd, sc, key], [V, ca.jacobian(V, a)])
        return f(phi, d, scale, 0.0 if load_key is None else load_key)
