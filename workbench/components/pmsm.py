r"""PMSM, extended dq (edq) model, voltage driven (paper Sec. 3, eqs. 5-7).

The machine is read from flux-linkage and torque tables over (i_d, i_q, theta)
(:class:`~workbench.maps.pmsm.PmsmMaps`, FEM or synthetic) and the
precomputed partials of the flux linkages, so saturation, cross saturation and
slotting (6k-th harmonics, cogging) enter without any analytic machine law.

Frame and angles
----------------
Amplitude-invariant Park transform in the rotor frame; the d axis lies on the
magnet flux when the mechanical rotor angle ``theta`` (the angle of the flange
``rotor``, the node of the body the rotor sits on) is 0. The electrical
angle is ``p * theta``; the maps wrap theta into their period themselves, so the
input may be any (large, negative) angle. ``omega`` is the mechanical speed of
that body (rad/s), ``omega_el = p * omega``.

Equations (SI)::

    psi = psi(i, theta),  L_diff = d psi / d i  (2 x 2, tables),  d psi/d theta (tables)
    u = R i + L_diff di/dt + d psi/d theta * omega + omega_el A psi,   A = [[0, -1], [1, 0]]
    di/dt = L_diff^-1 (u - R i - omega_el A psi - d psi/d theta * omega)

    (2 x 2 solved explicitly: det = L_dd L_qq - L_dq L_qd)

    torque   = T(i_d, i_q, theta)            table, N m, on the rotor
    power_el = 1.5 (u_d i_d + u_q i_q)       W, electrical power INTO the machine
    copper_loss = 1.5 R (i_d^2 + i_q^2)      W
    power_mech  = torque * omega             W, mechanical power delivered to the rotor body

Sign convention: motor convention, in the drivetrain's common positive sense of
rotation. ``torque`` is the air-gap torque the machine applies to the body at its
``rotor`` flange, positive in the positive sense; ``power_el > 0`` means the
machine draws power from the inverter (connector ``ac``: the inverter imposes
``u_d, u_q``, the machine its currents ``i_d, i_q``). Energy balance::

    power_el = copper_loss + d(magnetic_energy)/dt + power_mech

In the KinelectricDrive start-up the ring turns at about -2400 rpm while the
PMSM applies +10 N m to it: ``power_mech = 10 * (-251) < 0``, i.e. the PMSM
brakes the ring and works as a generator (``power_el`` < 0, it feeds the DC
link). Its q current is then positive (torque positive) while the back EMF
``omega_el psi_d`` is negative.

"""

from __future__ import annotations

import math

import casadi as ca

from workbench.block import Block, Body, Equations, Flange, Parameter, Port, Storage, Symbols, Variable, dq_port
from workbench.checks import is_positive
from workbench.errors import InputError
from workbench.maps.pmsm import PmsmMaps


class PmsmEdq(Block):
    """Voltage-driven extended dq model of a PMSM from flux/torque maps.

    States: ``i_d``, ``i_q`` (A, scale ``current_scale``).

    Flange ``rotor`` (the body the rotor sits on; with ``J_rotor > 0`` the
    rotor is a body of the machine, ``<name>.rotor``). Connector ``ac``
    (:func:`~workbench.block.dq_port`): inputs ``u_d``, ``u_q`` (V,
    rotor-frame voltages from the inverter), currents ``i_d``, ``i_q``.

    Parameters (symbolic): ``R_s`` (Ohm, phase resistance).

    Outputs: ``torque`` (N m, on the rotor), ``psi_d``, ``psi_q`` (Wb),
    ``power_el`` (W, into the machine), ``copper_loss`` (W), ``power_mech``
    (W, to the rotor body), ``speed`` (rad/s, of the rotor, for a speed
    measurement), ``theta_el`` (rad, electrical angle wrapped into
    [0, 2 pi)), ``current`` (A, |i| peak), ``magnetic_energy`` (J, only if a
    ``magnetic_energy`` function is given), ``clamp_id``, ``clamp_iq``
    (A, >= 0, how far the current lies outside the map grid; kind ``"clamp"``,
    counted by :func:`~workbench.simulate.simulate`).

    Parameters
    ----------
    name : str
        Use ``"pmsm"`` in a drivetrain (signal ``pmsm.torque``).
    maps : PmsmMaps
        Flux-linkage and torque tables (pole pairs from the maps).
    R_s : float
        Phase resistance, Ohm (>= 0).
    method : {"bspline", "linear"}
        Interpolation of the tables (see :meth:`PmsmMaps.casadi`).
    magnetic_energy : casadi.Function, optional
        ``(i_d, i_q, theta) -> W`` stored magnetic energy in J (e.g.
        :func:`~workbench.maps.pmsm.synthetic_coenergy`, output
        ``W_mag``); tables alone do not define it.
    current_scale : float
        Nominal current for the solver's error control, A.
    J_rotor : float
        Rotor inertia, kg m² (0: the rotor's inertia is part of the body it
        is connected to).
    """

    def __init__(
        self,
        name: str,
        maps: PmsmMaps,
        R_s: float,
        *,
        method: str = "bspline",
        magnetic_energy: ca.Function | None = None,
        current_scale: float = 100.0,
        J_rotor: float = 0.0,
    ):
        if not isinstance(maps, PmsmMaps):
            raise InputError(f"{name}.maps", f"expected a PmsmMaps, got {type(maps).__name__}")
        if method not in ("bspline", "linear"):
            raise InputError(f"{name}.method", f"must be 'bspline' or 'linear', got {method!r}")
        if magnetic_energy is not None and not isinstance(magnetic_energy, ca.Function):
            raise InputError(f"{name}.magnetic_energy", "expected a casadi.Function (i_d, i_q, theta) -> W_mag")
        if not is_positive(current_scale):
            raise InputError(f"{name}.current_scale", f"must be > 0 A, got {current_scale!r}")
        if not J_rotor >= 0:
            raise InputError(f"{name}.J_rotor", f"rotor inertia must be >= 0 kg m², got {J_rotor!r}")
        self.maps = maps
        self.method = method
        self.magnetic_energy = magnetic_energy
        self._iscale = float(current_scale)
        self._has_rotor = J_rotor > 0
        super().__init__(name, R_s=R_s, **({"J_rotor": J_rotor} if self._has_rotor else {}))

    @property
    def pole_pairs(self) -> int:
        return self.maps.pole_pairs

    def states(self):
        return [
            Variable(
                "i_d", "A", 0.0, self._iscale, "d-axis current (rotor frame, amplitude invariant)", kind="electrical"
            ),
            Variable("i_q", "A", 0.0, self._iscale, "q-axis current", kind="electrical"),
        ]

    def parameters(self):
        prm = [Parameter("R_s", 10e-3, "Ohm", 0.0, 1e3, "phase resistance")]
        if self._has_rotor:
            prm.append(Parameter("J_rotor", 1e-3, "kg m^2", 1e-12, 1e3, "rotor inertia"))
        return prm

    def flanges(self):
        return [Flange("rotor", "the rotor (d axis on the magnet at angle 0)")]

    def bodies(self):
        return [Body("rotor", f"{self.name}.rotor")] if self._has_rotor else []

    def connectors(self):
        return [dq_port("ac", imposes="current")]

    def storages(self):
        return [Storage("magnetic", currents=("i_d", "i_q"), fluxes=("psi_d", "psi_q"), factor=1.5)]

    def inputs(self):
        return [
            Port("u_d", "V", doc="d-axis voltage (rotor frame)"),
            Port("u_q", "V", doc="q-axis voltage (rotor frame)"),
        ]

    def outputs(self):
        out = [
            Port("torque", "N m", doc="air-gap torque on the rotor, positive in the common positive sense"),
            Port("psi_d", "Wb", doc="d-axis flux linkage"),
            Port("psi_q", "Wb", doc="q-axis flux linkage"),
            Port("power_el", "W", doc="electrical power into the machine, 1.5 (u_d i_d + u_q i_q)"),
            Port("copper_loss", "W", doc="stator copper loss 1.5 R (i_d^2 + i_q^2)"),
            Port("power_mech", "W", doc="mechanical power to the rotor body, torque * speed"),
            Port("speed", "rad/s", doc="rotor speed (the measurement a speed or torque controller reads)"),
            Port("theta_el", "rad", doc="electrical angle p*angle wrapped into [0, 2 pi)"),
            Port("current", "A", doc="current space-vector magnitude (phase peak)"),
        ]
        if self.magnetic_energy is not None:
            out.append(Port("magnetic_energy", "J", doc="stored magnetic energy"))
        out += [
            Port("clamp_id", "A", doc="|i_d| outside the map grid", kind="clamp"),
            Port("clamp_iq", "A", doc="|i_q| outside the map grid", kind="clamp"),
        ]
        return out

    def equations(self, s: Symbols) -> Equations:
        i_d, i_q = s.x["i_d"], s.x["i_q"]
        u_d, u_q = s.u["u_d"], s.u["u_q"]
        rotor = s.flange("rotor")
        theta, w = rotor.angle, rotor.speed
        R = s.p["R_s"]
        p = self.pole_pairs
        w_el = p * w
        m = self.maps.casadi(i_d, i_q, theta, method=self.method)
        psi_d, psi_q = m["psi_d"], m["psi_q"]
        a, b = m["dpsid_did"], m["dpsid_diq"]
        c, d = m["dpsiq_did"], m["dpsiq_diq"]
        # right-hand side u - R i - omega_el A psi - dpsi/dtheta omega
        v_d = u_d - R * i_d + w_el * psi_q - m["dpsid_dtheta"] * w
        v_q = u_q - R * i_q - w_el * psi_d - m["dpsiq_dtheta"] * w
        det = a * d - b * c
        did = (d * v_d - b * v_q) / det
        diq = (a * v_q - c * v_d) / det
        T = m["T"]
        two_pi = 2.0 * math.pi
        th_el = ca.fmod(ca.fmod(p * theta, two_pi) + two_pi, two_pi)
        out = {
            "torque": T,
            "psi_d": psi_d,
            "psi_q": psi_q,
            "power_el": 1.5 * (u_d * i_d + u_q * i_q),
            "copper_loss": 1.5 * R * (i_d**2 + i_q**2),
            "power_mech": T * w,
            "speed": w + 0 * s.t,
            "theta_el": th_el,
            "current": ca.sqrt(i_d**2 + i_q**2),
            "clamp_id": ca.fabs(m["clamp_id"]),
            "clamp_iq": ca.fabs(m["clamp_iq"]),
        }
        if self.magnetic_energy is not None:
            f = self.magnetic_energy
            names = [f.name_out(k) for k in range(f.n_out())]
            res = f(i_d, i_q, theta)
            values = list(res) if isinstance(res, (list, tuple)) else [res]
            out["magnetic_energy"] = values[names.index("W_mag")] if "W_mag" in names else values[0]
        inertia = {"rotor": s.p["J_rotor"]} if self._has_rotor else {}
        return Equations(ode={"i_d": did, "i_q": diq}, out=out, torque={"rotor": -T}, inertia=inertia)
