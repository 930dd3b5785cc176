r"""Induction machine, fundamental-wave dq model (inverse-Gamma circuit).

Circuit and frame
-----------------
The inverse-Gamma equivalent circuit (all rotor quantities referred so that the
rotor leakage is moved to the stator side): stator resistance ``R_s``, total
leakage ``L_sigma`` (stator side), magnetising inductance ``L_M``, rotor
resistance ``R_R``. It is exact for a linear machine (equivalent to the T
circuit) and has one parameter fewer; with it the rotor flux ``psi_R`` is a
state and the torque law is simple.

The equations are written in a general dq frame rotating at ``frame_speed``
(electrical rad/s; input, default 0 = stator-fixed alpha-beta frame).
Complex notation ``x = x_d + j x_q``, amplitude-invariant transform::

    psi_s = L_sigma i_s + psi_R,     psi_R = L_M (i_s + i_R)
    u_s   = R_s i_s + d psi_s/dt + j w_k psi_s
    0     = R_R i_R + d psi_R/dt + j (w_k - w_r) psi_R,       w_r = p * speed

so with the states i_s (``i_d, i_q``) and psi_R (``psi_d, psi_q``)::

    d psi_R/dt = R_R i_s - (R_R / L_M) psi_R - j (w_k - w_r) psi_R
    L_sigma d i_s/dt = u_s - R_s i_s - j w_k L_sigma i_s - (R_R i_s - (R_R/L_M) psi_R + j w_r psi_R)

    torque  = 1.5 p Im(conj(psi_R) i_s) = 1.5 p (psi_d i_q - psi_q i_d)       (N m, on the rotor)
    slip_speed = R_R Im(conj(psi_R) i_s) / |psi_R|^2    (rad/s el., rotor-flux speed minus w_r)

Feeding the controller's frame: a rotor-flux-oriented controller that integrates
its flux angle from ``w_r + slip estimate`` can give that speed as the input
``frame_speed`` (``frame="input"``); the machine is then simulated in the
controller's (estimated) flux frame and the voltages and currents need no
rotation (smooth states, fast integration). The true rotor flux then has a q
component exactly when the observer is wrong. With ``frame="stationary"``
(no input, w_k = 0) the voltages are alpha-beta voltages (the controller
rotates them with its angle).

Sign convention: motor convention; ``torque`` acts on the body at the
``rotor`` flange in the common positive sense, ``power_el`` = 1.5 (u_d i_d +
u_q i_q) is drawn from the inverter (connector ``ac``);
``power_el = copper_loss + rotor_loss + d(magnetic_energy)/dt + power_mech``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as ca

from workbench.block import Block, Equations, Flange, Parameter, Port, Storage, Symbols, Variable, dq_port
from workbench.errors import InputError


@dataclass(frozen=True)
class InductionMachineParams:
    """Inverse-Gamma parameters of an induction machine and its limits (SI).

    Attributes
    ----------
    pole_pairs : int
        p [-].
    R_s : float
        Stator phase resistance [Ohm].
    R_R : float
        Rotor resistance (inverse-Gamma, stator referred) [Ohm].
    L_sigma : float
        Total leakage inductance (inverse-Gamma) [H].
    L_M : float
        Magnetising inductance (inverse-Gamma) [H].
    psi_R_rated : float
        Rated rotor-flux amplitude [Wb].
    torque_max : float
        Torque limit [N m].
    current_max : float
        Stator current limit (phase peak) [A].
    n_max_rpm : float
        Maximum speed [rpm].
    power_max : float
        Short-term power [W].
    u_dc : float
        DC-link voltage the machine is designed for [V].
    """

    pole_pairs: int
    R_s: float
    R_R: float
    L_sigma: float
    L_M: float
    psi_R_rated: float
    torque_max: float
    current_max: float
    n_max_rpm: float
    power_max: float
    u_dc: float

    @property
    def rotor_time_constant(self) -> float:
        """L_M / R_R [s]."""
        return self.L_M / self.R_R

    @property
    def base_speed(self) -> float:
        """Mechanical speed where power_max is reached at torque_max [rad/s]."""
        return self.power_max / self.torque_max

    def as_dict(self) -> dict:
        return asdict(self)


def steady_state_torque(prm: InductionMachineParams, u_amplitude: float, w_s: float, w_r: float) -> dict:
    """Equivalent-circuit steady state (phasors, amplitude invariant) at stator frequency ``w_s``.

    ``u_amplitude`` [V] phase peak, ``w_s`` stator and ``w_r`` rotor electrical
    speed [rad/s], slip speed ``w_slip = w_s - w_r``. Inverse-Gamma circuit::

        Z = R_s + j w_s L_sigma + (j w_s L_M || R_R w_s / w_slip)
        I_s = U / Z,   I_R = I_s * j w_s L_M / (j w_s L_M + R_R w_s / w_slip)
        T = 1.5 p |I_R|^2 R_R / w_slip            (air-gap power * p / w_s)

    Returns ``torque`` [N m], ``i_s`` [A], ``psi_R`` [Wb] (|psi_R| = L_M |I_s + I_R'|)
    and ``slip`` [-].
    """
    w_slip = w_s - w_r
    if w_slip == 0:
        return {
            "torque": 0.0,
            "i_s": abs(u_amplitude / (prm.R_s + 1j * w_s * (prm.L_sigma + prm.L_M))),
            "psi_R": abs(u_amplitude * prm.L_M / (prm.R_s + 1j * w_s * (prm.L_sigma + prm.L_M))),
            "slip": 0.0,
        }
    zm = 1j * w_s * prm.L_M
    zr = prm.R_R * w_s / w_slip
    Z = prm.R_s + 1j * w_s * prm.L_sigma + zm * zr / (zm + zr)
    I_s = u_amplitude / Z
    I_R = I_s * zm / (zm + zr)  # current through the rotor branch
    E = I_R * zr  # air-gap voltage = j w_s psi_R
    T = 1.5 * prm.pole_pairs * abs(I_R) ** 2 * prm.R_R / w_slip
    return {"torque": T, "i_s": abs(I_s), "psi_R": abs(E / w_s), "slip": w_slip / w_s}


class InductionMachine(Block):
    """Fundamental-wave inverse-Gamma induction machine in a frame of given speed.

    States: ``i_d``, ``i_q`` (A, stator current), ``psi_d``, ``psi_q`` (Wb, rotor flux),
    in the frame rotating at ``frame_speed``.

    Flange ``rotor``. Connector ``ac``: inputs ``u_d``, ``u_q`` (V, stator
    voltage in the frame), currents ``i_d``, ``i_q``. With ``frame="input"``
    the input ``frame_speed`` (rad/s electrical) sets the frame's speed;
    with ``frame="stationary"`` the frame is stator-fixed.

    Parameters (symbolic): ``R_s``, ``R_R`` (Ohm), ``L_sigma``, ``L_M`` (H).

    Outputs: ``torque`` (N m, on the rotor), ``flux`` (Wb, |psi_R|),
    ``current`` (A, |i_s|), ``slip_speed`` (rad/s el.), ``slip`` (-, slip
    speed / rotor-flux speed, regularised near zero frequency), ``power_el``,
    ``copper_loss`` (stator), ``rotor_loss``, ``power_mech`` (W),
    ``magnetic_energy`` (J), ``speed`` (rad/s, of the rotor, for a speed
    measurement).

    Parameters
    ----------
    name : str
    params : InductionMachineParams
    frame : {"input", "stationary"}
        The dq frame: set by the input ``frame_speed``, or stator-fixed.
    """

    def __init__(
        self,
        name: str,
        params: InductionMachineParams,
        *,
        frame: str = "input",
        current_scale: float = 100.0,
        flux_scale: float = 0.01,
    ):
        if frame not in ("input", "stationary"):
            raise InputError(f"{name}.frame", f"must be 'input' or 'stationary', got {frame!r}")
        self.frame = frame
        if not isinstance(params, InductionMachineParams):
            raise InputError(f"{name}.params", f"expected InductionMachineParams, got {type(params).__name__}")
        if int(params.pole_pairs) != params.pole_pairs or params.pole_pairs < 1:
            raise InputError(f"{name}.pole_pairs", f"must be a whole number >= 1, got {params.pole_pairs!r}")
        self.params = params
        self._scales = (current_scale, flux_scale)
        super().__init__(name, R_s=params.R_s, R_R=params.R_R, L_sigma=params.L_sigma, L_M=params.L_M)

    def states(self):
        ci, cf = self._scales
        return [
            Variable("i_d", "A", 0.0, ci, "stator current, d (frame)", kind="electrical"),
            Variable("i_q", "A", 0.0, ci, "stator current, q (frame)", kind="electrical"),
            Variable("psi_d", "Wb", 0.0, cf, "rotor flux (inverse Gamma), d (frame)", kind="electrical"),
            Variable("psi_q", "Wb", 0.0, cf, "rotor flux (inverse Gamma), q (frame)", kind="electrical"),
        ]

    def flanges(self):
        return [Flange("rotor", "the rotor")]

    def connectors(self):
        return [dq_port("ac", imposes="current")]

    def storages(self):
        return [Storage("magnetic", energy="magnetic_energy")]

    def parameters(self):
        return [
            Parameter("R_s", 3e-3, "Ohm", 0.0, 1e3, "stator resistance"),
            Parameter("R_R", 2.5e-3, "Ohm", 1e-9, 1e3, "rotor resistance (inverse Gamma)"),
            Parameter("L_sigma", 6e-6, "H", 1e-12, 1.0, "leakage inductance (inverse Gamma)"),
            Parameter("L_M", 80e-6, "H", 1e-12, 10.0, "magnetising inductance (inverse Gamma)"),
        ]

    def inputs(self):
        return [
            Port("u_d", "V", doc="stator voltage, d (frame)"),
            Port("u_q", "V", doc="stator voltage, q (frame)"),
            *([Port("frame_speed", "rad/s", doc="electrical speed of the dq frame")] if self.frame == "input" else []),
        ]

    def outputs(self):
        return [
            Port("torque", "N m", doc="air-gap torque on the rotor"),
            Port("flux", "Wb", doc="rotor flux magnitude |psi_R|"),
            Port("current", "A", doc="stator current magnitude (phase peak)"),
            Port("slip_speed", "rad/s", doc="rotor-flux speed minus electrical rotor speed"),
            Port("slip", "1", doc="slip speed / rotor-flux speed"),
            Port("power_el", "W", doc="electrical power into the machine"),
            Port("copper_loss", "W", doc="stator copper loss"),
            Port("rotor_loss", "W", doc="rotor copper loss"),
            Port("power_mech", "W", doc="mechanical power to the rotor body"),
            Port("magnetic_energy", "J", doc="stored magnetic energy"),
            Port("speed", "rad/s", doc="rotor speed (the measurement a speed controller reads)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        i_d, i_q, f_d, f_q = s.x["i_d"], s.x["i_q"], s.x["psi_d"], s.x["psi_q"]
        u_d, u_q = s.u["u_d"], s.u["u_q"]
        w_m = s.flange("rotor").speed
        w_k = s.u["frame_speed"] if self.frame == "input" else 0.0 * w_m
        Rs, RR, Ls, LM = s.p["R_s"], s.p["R_R"], s.p["L_sigma"], s.p["L_M"]
        p = int(self.params.pole_pairs)
        w_r = p * w_m
        a = RR / LM
        dfd = RR * i_d - a * f_d + (w_k - w_r) * f_q
        dfq = RR * i_q - a * f_q - (w_k - w_r) * f_d
        # d psi_R/dt + j w_k psi_R = R_R i_s - a psi_R + j w_r psi_R
        emf_d = RR * i_d - a * f_d - w_r * f_q
        emf_q = RR * i_q - a * f_q + w_r * f_d
        did = (u_d - Rs * i_d + w_k * Ls * i_q - emf_d) / Ls
        diq = (u_q - Rs * i_q - w_k * Ls * i_d - emf_q) / Ls
        cross = f_d * i_q - f_q * i_d
        T = 1.5 * p * cross
        f2 = f_d**2 + f_q**2
        w_slip = RR * cross / (f2 + 1e-12)
        w_psi = w_r + w_slip
        eps = 1.0  # rad/s: regularises the slip near zero flux speed
        i_Rd, i_Rq = f_d / LM - i_d, f_q / LM - i_q
        return Equations(
            ode={"i_d": did, "i_q": diq, "psi_d": dfd, "psi_q": dfq},
            torque={"rotor": -T},
            out={
                "torque": T,
                "flux": ca.sqrt(f2),
                "current": ca.sqrt(i_d**2 + i_q**2),
                "slip_speed": w_slip,
                "slip": w_slip * w_psi / (w_psi**2 + eps**2),
                "power_el": 1.5 * (u_d * i_d + u_q * i_q),
                "copper_loss": 1.5 * Rs * (i_d**2 + i_q**2),
                "rotor_loss": 1.5 * RR * (i_Rd**2 + i_Rq**2),
                "power_mech": T * w_m,
                "magnetic_energy": 1.5 * (0.5 * Ls * (i_d**2 + i_q**2) + 0.5 * f2 / LM),
                "speed": w_m + 0 * s.t,
            },
        )
