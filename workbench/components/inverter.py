r"""Average-value two-level inverter and DC link.

:class:`AverageInverter` -- the default inverter model: the switching is averaged over a PWM period, so the
applied voltage equals the command inside the linear-modulation range of
space-vector PWM and is scaled back onto its circle outside::

    U_max = U_dc / sqrt(3)                       (phase peak, amplitude-invariant dq)
    u = u_ref * min(1, U_max / |u_ref|)          (V; any dq or alpha-beta frame)
    i_dc = 1.5 (u_d i_d + u_q i_q) / U_dc        (A, lossless: DC power = AC power)

``i_dc`` > 0 is drawn from the DC link (motoring). Connectors: ``ac``
(imposes ``u_d, u_q``; takes the machine's ``i_d, i_q``) and ``dc`` (takes
``u_dc``; imposes ``i_dc``). A switched model (carrier comparison, dead time)
is a later option.

:class:`DcLink` -- the DC supply: an ideal source ``U0`` (default), or with a
source resistance ``R_source`` (algebraic DC voltage, IDAS), or with a DC-link
capacitor ``C`` fed through ``R_source`` (a state)::

    ideal:         u_dc = U0
    resistive:     0 = u_dc - U0 + R_source i_dc                  (algebraic variable)
    capacitor:     C du_dc/dt = (U0 - u_dc) / R_source - i_dc     (state)

``i_dc`` sums all connected inverters (``many=True``); connector ``dc``
imposes ``u_dc``. The start value of a capacitor's voltage is ``U0``.
"""

from __future__ import annotations

import math

import casadi as ca

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable, dc_port, dq_port
from workbench.errors import InputError


def limit_voltage(u_d, u_q, u_dc):
    """Scale (u_d, u_q) onto the linear-modulation circle U_dc / sqrt(3) if outside (pure)."""
    u_max = u_dc / math.sqrt(3.0)
    mag = ca.sqrt(u_d**2 + u_q**2 + 1e-12)
    k = ca.fmin(1.0, u_max / mag)
    return k * u_d, k * u_q, mag / u_max


class AverageInverter(Block):
    """Average-value inverter: voltage command -> applied voltage with the DC-link limit.

    Inputs: ``u_d_ref``, ``u_q_ref`` (V, command), ``i_d``, ``i_q`` (A, machine
    currents in the same frame), ``u_dc`` (V).

    Outputs: ``u_d``, ``u_q`` (V, applied), ``i_dc`` (A, drawn from the DC link),
    ``power_dc`` (W), ``modulation`` (|u_ref| / U_max, -).
    """

    def connectors(self):
        return [dq_port("ac", imposes="voltage"), dc_port("dc", imposes="current")]

    def inputs(self):
        return [
            Port("u_d_ref", "V", doc="voltage command, d"),
            Port("u_q_ref", "V", doc="voltage command, q"),
            Port("i_d", "A", doc="machine current, d"),
            Port("i_q", "A", doc="machine current, q"),
            Port("u_dc", "V", doc="DC-link voltage"),
        ]

    def outputs(self):
        return [
            Port("u_d", "V", doc="applied voltage, d"),
            Port("u_q", "V", doc="applied voltage, q"),
            Port("i_dc", "A", doc="DC current drawn from the link"),
            Port("power_dc", "W", doc="DC power drawn from the link"),
            Port("modulation", "1", doc="|u_ref| / (U_dc / sqrt 3)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        u_dc = s.u["u_dc"]
        u_d, u_q, m = limit_voltage(s.u["u_d_ref"], s.u["u_q_ref"], u_dc)
        P = 1.5 * (u_d * s.u["i_d"] + u_q * s.u["i_q"])
        return Equations(out={"u_d": u_d, "u_q": u_q, "i_dc": P / u_dc, "power_dc": P, "modulation": m})


class DcLink(Block):
    """DC supply of the drives: an ideal source ``U0``, optionally with source resistance and capacitor.

    Inputs: ``i_dc`` (A, sum of the inverters' DC currents, ``many=True``).
    Outputs: ``u_dc`` (V) (a state with a capacitor, an algebraic variable with
    only a resistance), ``power`` (W, delivered by the source ``U0``).

    Parameters
    ----------
    name : str
    U0 : float
        Source voltage, V.
    R_source : float
        Source resistance, Ohm (>= 0; > 0 needed with a capacitor).
    C : float or None
        DC-link capacitance, F (None: no capacitor).
    """

    def __init__(self, name: str, U0: float, R_source: float = 0.0, C: float | None = None):
        if C is not None and not C > 0:
            raise InputError(f"{name}.C", f"capacitance must be > 0 F or None, got {C!r}")
        if C is not None and not R_source > 0:
            raise InputError(f"{name}.R_source", "a DC-link capacitor needs a source resistance > 0 Ohm")
        self.mode = "capacitor" if C is not None else ("resistive" if R_source > 0 else "ideal")
        vals = {"U0": U0, "R_source": R_source} | ({"C": C} if C is not None else {})
        super().__init__(name, **vals)

    def states(self):
        return (
            [Variable("u_dc", "V", "U0", 50.0, "DC-link voltage", kind="electrical")]
            if self.mode == "capacitor"
            else []
        )

    def algebraics(self):
        return [Variable("u_dc", "V", "U0", 50.0, "DC-link voltage")] if self.mode == "resistive" else []

    def connectors(self):
        return [dc_port("dc", imposes="voltage")]

    def parameters(self):
        p = [
            Parameter("U0", 1.0, "V", 1e-6, 1e5, "source voltage"),
            Parameter("R_source", 0.0, "Ohm", 0.0, 1e6, "source resistance"),
        ]
        if self.mode == "capacitor":
            p.append(Parameter("C", 1e-3, "F", 1e-12, 1e3, "DC-link capacitance"))
        return p

    def inputs(self):
        return [Port("i_dc", "A", many=True, doc="DC current drawn by the inverters")]

    def outputs(self):
        out = [Port("power", "W", doc="power delivered by the source")]
        if self.mode == "ideal":
            out.insert(0, Port("u_dc", "V", doc="DC-link voltage"))
        return out

    def equations(self, s: Symbols) -> Equations:
        U0, R, i = s.p["U0"], s.p["R_source"], s.u["i_dc"]
        if self.mode == "ideal":
            return Equations(out={"u_dc": U0, "power": U0 * i})
        if self.mode == "resistive":
            u = s.z["u_dc"]
            return Equations(alg={"kirchhoff": u - U0 + R * i}, out={"power": U0 * (U0 - u) / R})
        u = s.x["u_dc"]
        i_src = (U0 - u) / R
        return Equations(ode={"u_dc": (i_src - i) / s.p["C"]}, out={"power": U0 * i_src})
