r"""Rotor-flux-oriented control (FOC) of the induction machine, continuous time.

Structure (all inside :class:`InductionFoc`; each step is a pure function a
sampled implementation can call)::

    speed_ref, speed --[speed PI, torque limit, anti-windup]--> T_ref
    t, speed         --[flux reference: magnetising ramp, field weakening]--> psi_ref, dpsi_ref/dt
    psi_ref, T_ref   --[i_sd = psi/L_M + dpsi/dt / R_R,  i_sq = T / (1.5 p psi_hat)]--> i_ref (current limit)
    i_ref, i         --[dq current PI in the flux frame + decoupling + voltage limit]--> u
    i_sd, i_sq       --[current-model flux observer]--> psi_hat, slip, flux angle

Current-model flux observer (inverse-Gamma, flux frame, model parameters of the design)::

    d psi_hat/dt = R_R i_sd - (R_R / L_M) psi_hat
    w_slip = R_R i_sq / max(psi_hat, psi_min)
    d theta/dt = w_psi = p * speed + w_slip          (flux angle, rad el.)

Magnetising at start: the flux reference ramps linearly from 0 to
``psi_R_rated`` over ``t_mag`` (default 0.1 s, about 3 rotor time constants)
from t = 0; the feed-forward ``dpsi_ref/dt / R_R`` in i_sd makes the observed
flux follow the ramp exactly. The torque-producing current is bounded by the
current limit and by the flux (``i_sq = T / (1.5 p max(psi_hat, psi_min))``);
the speed reference should start its ramp after ``t_mag`` (the speed PI
already holds the rotor at its reference while magnetising). Above the
field-weakening speed ``w_fw`` the flux reference falls as ``w_fw / |w_r|``.

Current PI in the flux frame (inverse-Gamma plant ``1 / (L_sigma s + R_s + R_R)``
per axis after decoupling)::

    v_d = kp e_d + I_d - w_psi L_sigma i_q - (R_R / L_M) psi_hat
    v_q = kp e_q + I_q + w_psi L_sigma i_d + w_r psi_hat
    u = v min(1, (U_dc / sqrt 3) / |v|),   dI/dt = ki e + (u - v) / t_aw
    kp = w_c L_sigma,  ki = w_c (R_s + R_R)     (bandwidth w_c, pole-zero cancellation)

Speed PI: ``T = clamp(kp_w e + I_w, +-T_max)``, ``dI_w/dt = ki_w e + (T - T_pi)/t_aw_w``.

Output frame: ``frame="flux"`` (default) gives u_d, u_q in the estimated flux
frame and ``frame_speed = w_psi`` to drive an
:class:`~workbench.components.induction.InductionMachine` in that frame (no
rotation); ``frame="stationary"`` rotates the voltages by the flux angle
(alpha-beta, machine ``frame_speed`` 0) and expects alpha-beta currents.

Sampled use: per sample call :func:`im_foc_law` with the held measurements and
the controller states, hold ``u`` (after the delay) and update every state by
``x += Ts * dx`` (flux angle: ``theta += Ts * w_psi``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable
from workbench.checks import is_positive
from workbench.components.induction import InductionMachineParams
from workbench.errors import InputError

FRAMES = ("flux", "stationary")


@dataclass(frozen=True)
class InductionFocDesign:
    """Design of the IM field-oriented control (SI).

    Attributes
    ----------
    machine : InductionMachineParams
        The controller's machine model (observer, decoupling, gains).
    current_bandwidth : float
        Current-loop bandwidth [rad/s].
    speed_kp, speed_ki : float
        Speed PI gains [N m s/rad], [N m/rad].
    torque_max : float
        Torque limit [N m].
    t_mag : float
        Magnetising ramp time from t = 0 [s].
    w_fw : float
        Field-weakening onset, electrical rotor speed [rad/s] (inf: none).
    psi_min : float
        Floor of the flux estimate in the slip and i_sq laws [Wb].
    speed_t_aw, current_t_aw : float or None
        Anti-windup time constants [s] (defaults 0.01 s and 1/current_bandwidth).
    sample_time : float or None
        Period of the later sampled implementation for the stability check [s].
    """

    machine: InductionMachineParams
    current_bandwidth: float
    speed_kp: float
    speed_ki: float
    torque_max: float
    t_mag: float = 0.1
    w_fw: float = math.inf
    psi_min: float = 1e-3
    speed_t_aw: float = 0.01
    current_t_aw: float | None = None
    sample_time: float | None = 1.0 / 16000.0

    def __post_init__(self):
        for f in ("current_bandwidth", "torque_max", "t_mag", "psi_min", "speed_t_aw", "w_fw"):
            v = getattr(self, f)
            if not is_positive(v, allow_inf=True):  # inf: no limit (w_fw: no field weakening)
                raise InputError(f, f"must be > 0, got {v!r}")
        for f in ("speed_kp", "speed_ki"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f, f"gain must be a finite number >= 0, got {v!r}")
        self.check()

    def gains(self) -> dict:
        m, wc = self.machine, self.current_bandwidth
        return {
            "kp": wc * m.L_sigma,
            "ki": wc * (m.R_s + m.R_R),
            "t_aw": 1.0 / wc if self.current_t_aw is None else self.current_t_aw,
            "speed_kp": self.speed_kp,
            "speed_ki": self.speed_ki,
            "speed_t_aw": self.speed_t_aw,
            "torque_max": self.torque_max,
            "current_max": m.current_max,
            "R_R": m.R_R,
            "L_M": m.L_M,
            "L_sigma": m.L_sigma,
            "pole_pairs": m.pole_pairs,
            "psi_rated": m.psi_R_rated,
            "t_mag": self.t_mag,
            "w_fw": self.w_fw,
            "psi_min": self.psi_min,
        }

    def check(self):
        """Current loop stable (continuous and, if sampled, with one sample delay); raise naming the gain."""
        g = self.gains()
        L, R = self.machine.L_sigma, self.machine.R_s + self.machine.R_R
        if self.sample_time is not None:
            Ts = self.sample_time
            phi = math.exp(-R * Ts / L)
            gam = (1 - phi) / R
            A = np.array([[phi, gam, 0.0], [-g["kp"], 0.0, 1.0], [-g["ki"] * Ts, 0.0, 1.0]])
            rho = float(np.max(np.abs(np.linalg.eigvals(A))))
            if rho >= 1.0:
                raise InputError(
                    "kp",
                    f"current gain {g['kp']:.4g} V/A (bandwidth {self.current_bandwidth:.4g} rad/s) "
                    f"is unstable sampled at {Ts:.4g} s with one sample delay (spectral radius {rho:.4f})",
                )


def im_flux_reference(g: Mapping, t, speed):
    """Flux reference (Wb) and its time derivative (Wb/s): magnetising ramp from t = 0, field weakening."""
    ramp = ca.fmin(t / g["t_mag"], 1.0)
    dramp = ca.if_else(t < g["t_mag"], 1.0 / g["t_mag"], 0.0)
    w_r = ca.fabs(g["pole_pairs"] * speed)
    fw = ca.fmin(1.0, g["w_fw"] / ca.fmax(w_r, 1e-9)) if math.isfinite(g["w_fw"]) else 1.0
    return g["psi_rated"] * ramp * fw, g["psi_rated"] * dramp * fw


def im_speed_law(g: Mapping, speed_ref, speed, x_w) -> dict:
    """Speed PI with torque limit and back-calculation anti-windup: ``torque_ref``, ``dx_w``."""
    e = speed_ref - speed
    t_pi = g["speed_kp"] * e + x_w
    t_lim = ca.fmin(ca.fmax(t_pi, -g["torque_max"]), g["torque_max"])
    return {"torque_ref": t_lim, "dx_w": g["speed_ki"] * e + (t_lim - t_pi) / g["speed_t_aw"], "error": e}


def im_foc_law(g: Mapping, t, speed_ref, speed, i_d, i_q, u_dc, states: Mapping, torque_ref=None) -> dict:
    """One evaluation of the whole FOC (pure; floats or CasADi).

    ``states``: ``x_w`` (N m, speed integrator), ``psi_hat`` (Wb), ``x_d``,
    ``x_q`` (V, current integrators). ``i_d, i_q`` are in the (estimated)
    flux frame. If ``torque_ref`` is given the speed PI is bypassed.

    Returns the voltage command ``u_d, u_q`` (V, flux frame), the references,
    ``w_psi`` (rad/s el., frame speed = d theta/dt), ``w_slip`` and the state
    derivatives ``dx_w, dpsi_hat, dx_d, dx_q``.
    """
    sp = im_speed_law(g, speed_ref, speed, states["x_w"])
    T_ref = sp["torque_ref"] if torque_ref is None else torque_ref
    psi_ref, dpsi_ref = im_flux_reference(g, t, speed)
    psi = states["psi_hat"]
    psi_f = ca.fmax(psi, g["psi_min"])
    RR, LM, Ls, p = g["R_R"], g["L_M"], g["L_sigma"], g["pole_pairs"]
    i_d_ref = ca.fmin(psi_ref / LM + dpsi_ref / RR, g["current_max"])
    i_q_max = ca.sqrt(ca.fmax(g["current_max"] ** 2 - i_d_ref**2, 0.0))
    i_q_ref = ca.fmin(ca.fmax(T_ref / (1.5 * p * psi_f), -i_q_max), i_q_max)
    w_r = p * speed
    w_slip = RR * i_q / psi_f
    w_psi = w_r + w_slip
    e_d, e_q = i_d_ref - i_d, i_q_ref - i_q
    v_d = g["kp"] * e_d + states["x_d"] - w_psi * Ls * i_q - (RR / LM) * psi
    v_q = g["kp"] * e_q + states["x_q"] + w_psi * Ls * i_d + w_r * psi
    u_max = u_dc / math.sqrt(3.0)
    mag = ca.sqrt(v_d**2 + v_q**2 + 1e-12)
    k = ca.fmin(1.0, u_max / mag)
    u_d, u_q = k * v_d, k * v_q
    return {
        "u_d": u_d,
        "u_q": u_q,
        "torque_ref": T_ref,
        "flux_ref": psi_ref,
        "i_d_ref": i_d_ref,
        "i_q_ref": i_q_ref,
        "w_psi": w_psi,
        "w_slip": w_slip,
        "modulation": mag / u_max,
        "speed_error": sp["error"],
        "dx_w": sp["dx_w"],
        "dpsi_hat": RR * i_d - (RR / LM) * psi,
        "dx_d": g["ki"] * e_d + (u_d - v_d) / g["t_aw"],
        "dx_q": g["ki"] * e_q + (u_q - v_q) / g["t_aw"],
    }


class InductionFoc(Block):
    """Rotor-flux-oriented speed control of an induction machine (continuous time).

    States: ``x_w`` (N m, speed PI), ``psi_hat`` (Wb, observed rotor flux),
    ``angle`` (rad el., flux angle), ``x_d``, ``x_q`` (V, current PIs).

    Inputs: ``speed_ref`` (rad/s, mechanical; e.g. a
    :class:`~workbench.control.references.SpeedRamp`), ``speed`` (rad/s),
    ``i_d``, ``i_q`` (A, measured, in the output frame), ``u_dc`` (V, DC link),
    and with ``speed_control=False`` ``torque_ref`` (N m) instead of the speed PI.

    Parameters (symbolic): ``speed_kp``, ``speed_ki``, ``torque_max``, ``kp``, ``ki``.

    Outputs: ``u_d``, ``u_q`` (V, in the output frame), ``frame_speed``
    (rad/s el.; 0 in the stationary frame), ``torque_ref`` (N m), ``flux_ref``
    (Wb), ``i_d_ref``, ``i_q_ref`` (A, flux frame), ``slip_speed`` (rad/s el.),
    ``modulation`` (-).

    Parameters
    ----------
    name : str
    design : InductionFocDesign
    frame : {"flux", "stationary"}
    speed_control : bool
    digital : bool
        The controller runs sampled (with the sampled-data backend and
        sample-and-holds on its commands).
    """

    def __init__(
        self,
        name: str,
        design: InductionFocDesign,
        *,
        frame: str = "flux",
        speed_control: bool = True,
        digital: bool = False,
    ):
        if not isinstance(design, InductionFocDesign):
            raise InputError(f"{name}.design", f"expected an InductionFocDesign, got {type(design).__name__}")
        if frame not in FRAMES:
            raise InputError(f"{name}.frame", f"must be one of {FRAMES}, got {frame!r}")
        self.design, self.frame, self.speed_control, self.digital = design, frame, bool(speed_control), bool(digital)
        g = design.gains()
        super().__init__(
            name, speed_kp=g["speed_kp"], speed_ki=g["speed_ki"], torque_max=g["torque_max"], kp=g["kp"], ki=g["ki"]
        )

    def states(self):
        return [
            Variable("x_w", "N m", 0.0, 10.0, "speed PI integrator", kind="control"),
            Variable("psi_hat", "Wb", 0.0, 0.01, "observed rotor flux magnitude", kind="control"),
            Variable("angle", "rad", 0.0, 1e3, "observed rotor-flux angle (electrical)", kind="control"),
            Variable("x_d", "V", 0.0, 1.0, "d current PI integrator", kind="control"),
            Variable("x_q", "V", 0.0, 1.0, "q current PI integrator", kind="control"),
        ]

    def parameters(self):
        return [
            Parameter("speed_kp", 1.0, "N m s/rad", 0.0, 1e9, "speed PI proportional gain"),
            Parameter("speed_ki", 1.0, "N m/rad", 0.0, 1e12, "speed PI integral gain"),
            Parameter("torque_max", 10.5, "N m", 1e-9, 1e6, "torque limit"),
            Parameter("kp", 0.01, "V/A", 0.0, 1e6, "current PI proportional gain"),
            Parameter("ki", 1.0, "V/(A s)", 0.0, 1e12, "current PI integral gain"),
        ]

    def inputs(self):
        ports = [
            Port("speed_ref", "rad/s", doc="speed reference (mechanical)"),
            Port("speed", "rad/s", doc="measured rotor speed (mechanical)"),
            Port("i_d", "A", doc="measured stator current, d (output frame)"),
            Port("i_q", "A", doc="measured stator current, q (output frame)"),
            Port("u_dc", "V", doc="DC-link voltage (measured)"),
        ]
        if not self.speed_control:
            ports.append(Port("torque_ref", "N m", doc="torque reference (speed PI bypassed)"))
        return ports

    def outputs(self):
        return [
            Port("u_d", "V", doc="voltage command, d (output frame)"),
            Port("u_q", "V", doc="voltage command, q (output frame)"),
            Port("frame_speed", "rad/s", doc="electrical speed of the output frame"),
            Port("torque_ref", "N m", doc="torque reference (after the limit)"),
            Port("flux_ref", "Wb", doc="rotor-flux reference"),
            Port("i_d_ref", "A", doc="flux-producing current reference"),
            Port("i_q_ref", "A", doc="torque-producing current reference"),
            Port("slip_speed", "rad/s", doc="slip speed of the observer (electrical)"),
            Port("modulation", "1", doc="|u_unlimited| / (U_dc / sqrt 3)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        g = self.design.gains() | {k: s.p[k] for k in ("speed_kp", "speed_ki", "torque_max", "kp", "ki")}
        th = s.x["angle"]
        if self.frame == "flux":
            i_d, i_q = s.u["i_d"], s.u["i_q"]
        else:  # alpha-beta -> flux frame
            c, sn = ca.cos(th), ca.sin(th)
            i_d = c * s.u["i_d"] + sn * s.u["i_q"]
            i_q = -sn * s.u["i_d"] + c * s.u["i_q"]
        st = {k: s.x[k] for k in ("x_w", "psi_hat", "x_d", "x_q")}
        r = im_foc_law(
            g,
            s.t,
            s.u["speed_ref"],
            s.u["speed"],
            i_d,
            i_q,
            s.u["u_dc"],
            st,
            None if self.speed_control else s.u["torque_ref"],
        )
        if self.frame == "flux":
            u_d, u_q, w_k = r["u_d"], r["u_q"], r["w_psi"]
        else:
            c, sn = ca.cos(th), ca.sin(th)
            u_d, u_q, w_k = c * r["u_d"] - sn * r["u_q"], sn * r["u_d"] + c * r["u_q"], 0.0 * th
        return Equations(
            ode={"x_w": r["dx_w"], "psi_hat": r["dpsi_hat"], "angle": r["w_psi"], "x_d": r["dx_d"], "x_q": r["dx_q"]},
            out={
                "u_d": u_d,
                "u_q": u_q,
                "frame_speed": w_k,
                "torque_ref": r["torque_ref"],
                "flux_ref": r["flux_ref"],
                "i_d_ref": r["i_d_ref"],
                "i_q_ref": r["i_q_ref"],
                "slip_speed": r["w_slip"],
                "modulation": r["modulation"],
            },
        )
