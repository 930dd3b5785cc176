r"""PMSM torque and current control (continuous time; the control law is a pure function).

Structure::

    torque_ref --[reference: i_d = 0 or MTPA table]--> (i_d_ref, i_q_ref)
               --[dq current PI + decoupling + voltage limit + anti-windup]--> (u_d, u_q)

Control law (per axis x in {d, q}; gains may be floats or CasADi symbols)::

    e_x   = i_x_ref - i_x
    v_d   = kp_d e_d + I_d - omega_el psi_q_hat          psi_d_hat = psi_f + L_d i_d
    v_q   = kp_q e_q + I_q + omega_el psi_d_hat          psi_q_hat = L_q i_q
    u     = v * min(1, U_max / |v|),   U_max = U_dc / sqrt(3)   (linear modulation, SVPWM)
    dI_x/dt = ki_x e_x + (u_x - v_x) / t_aw               back-calculation anti-windup

The feed-forward cancels the rotational voltage ``omega_el A psi`` of the machine
(exactly for constant-inductance maps), so each axis sees ``1 / (L s + R)``.

Design from a bandwidth ``omega_c`` (rad/s), pole-zero cancellation::

    kp = omega_c L,  ki = omega_c R    ->  closed loop  omega_c / (s + omega_c)

(first order: -3 dB at omega_c, 10-90 % rise time ln 9 / omega_c).

Stability check (:meth:`PmsmCurrentControlDesign.check`): the continuous loop
``L s^2 + (R + kp) s + ki`` needs ``kp > -R`` and ``ki >= 0``; if a
``sample_time`` is given (default 1/16 kHz, what the later sampled control
will use) the discrete loop -- exact ZOH plant, ``delay_samples`` of
computation delay, forward-Euler integrator -- must have all eigenvalues inside
the unit circle. With one sample of delay this limits ``omega_c Ts`` to below
about 1 (16 kHz: omega_c < ~1.6e4 rad/s). A failing design raises
:class:`~workbench.errors.InputError` naming the gain (``kp_d``, ``ki_q``, ...).

A sampled implementation calls :func:`pmsm_current_control_law` once per
sample with the held measurements and the integrator states, applies
``u_d, u_q`` after the delay, and updates ``I_x += Ts * dI_x`` (forward Euler,
the same discretisation the stability check assumes).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable
from workbench.checks import is_positive, is_real
from workbench.errors import InputError

REFERENCES = ("id0", "mtpa")
GAIN_NAMES = ("kp_d", "ki_d", "kp_q", "ki_q")


# --------------------------------------------------------------------------- pure laws
def pmsm_current_control_law(g: Mapping, i_d_ref, i_q_ref, i_d, i_q, speed, u_dc, x_d, x_q) -> dict:
    """dq current control law: PI + decoupling + voltage limit + anti-windup (pure).

    Works on floats and CasADi expressions alike.

    Parameters
    ----------
    g : mapping
        ``kp_d, ki_d, kp_q, ki_q`` (V/A, V/(A s)), ``t_aw`` (s), decoupling model
        ``psi_f`` (Wb), ``L_d``, ``L_q`` (H), ``pole_pairs``.
    i_d_ref, i_q_ref, i_d, i_q : A
    speed : rad/s, mechanical rotor speed
    u_dc : V, DC-link voltage
    x_d, x_q : V, integrator states

    Returns
    -------
    dict
        ``u_d, u_q`` (V, limited command), ``v_d, v_q`` (V, before the limit),
        ``dx_d, dx_q`` (V/s, integrator derivatives), ``modulation`` (|v| / U_max).
    """
    w_el = g["pole_pairs"] * speed
    e_d = i_d_ref - i_d
    e_q = i_q_ref - i_q
    v_d = g["kp_d"] * e_d + x_d - w_el * g["L_q"] * i_q
    v_q = g["kp_q"] * e_q + x_q + w_el * (g["psi_f"] + g["L_d"] * i_d)
    u_max = u_dc / math.sqrt(3.0)
    mag = ca.sqrt(v_d**2 + v_q**2 + 1e-12)
    k = ca.fmin(1.0, u_max / mag)
    u_d, u_q = k * v_d, k * v_q
    return {
        "u_d": u_d,
        "u_q": u_q,
        "v_d": v_d,
        "v_q": v_q,
        "dx_d": g["ki_d"] * e_d + (u_d - v_d) / g["t_aw"],
        "dx_q": g["ki_q"] * e_q + (u_q - v_q) / g["t_aw"],
        "modulation": mag / u_max,
    }


def pmsm_current_reference(design: PmsmCurrentControlDesign, torque_ref):
    """Current references (i_d_ref, i_q_ref) in A for a torque reference in N m (pure).

    Without a table (``design.torque_table is None``): ``i_d = 0``,
    ``i_q = T / (1.5 p psi_f)``. With a table (i_d = 0 or MTPA from the maps):
    linear interpolation of ``i_d(T)`` and ``i_q(T)``, the torque clamped to the
    table's range. Floats or CasADi expressions.
    """
    if design.torque_table is None:
        return 0.0 * torque_ref, torque_ref / (1.5 * design.pole_pairs * design.psi_f)
    T, idt, iqt = (list(v) for v in design.torque_table)
    Tc = ca.fmin(ca.fmax(torque_ref, T[0]), T[-1])
    fd = ca.interpolant("id_of_T", "linear", [T], idt)
    fq = ca.interpolant("iq_of_T", "linear", [T], iqt)
    i_d, i_q = fd(Tc), fq(Tc)
    if not isinstance(torque_ref, (ca.MX, ca.SX)):
        return float(i_d), float(i_q)
    return i_d, i_q


# --------------------------------------------------------------------------- tables
def _mean_torque_grid(maps, i_d, i_q) -> np.ndarray:
    """Angle-averaged table torque at arrays of currents (linear interpolation)."""
    th = maps.theta
    T = maps.evaluate(np.asarray(i_d)[..., None], np.asarray(i_q)[..., None], th, method="linear")["T"]
    return T.mean(axis=-1)


def torque_current_table(maps, reference: str = "mtpa", i_max: float | None = None, n: int = 201):
    """1-D table ``(T, i_d, i_q)`` computed once from the maps (angle-averaged torque).

    ``reference="id0"``: i_d = 0, i_q from the torque at i_d = 0.
    ``reference="mtpa"``: maximum torque per ampere: for each current magnitude
    ``I`` in ``[0, i_max]`` the current angle maximising the mean torque is found
    on a fine grid (parabolic refinement), giving ``T(I), i_d(I), i_q(I)``; the
    negative half mirrors i_q (torque odd in i_q). Returns three tuples of floats
    over increasing T.
    """
    if reference not in REFERENCES:
        raise InputError("reference", f"must be one of {REFERENCES}, got {reference!r}")
    lim = (
        min(-maps.i_d[0], maps.i_d[-1], -maps.i_q[0], maps.i_q[-1])
        if reference == "mtpa"
        else min(-maps.i_q[0], maps.i_q[-1])
    )
    i_max = float(lim if i_max is None else min(i_max, lim))
    if not is_positive(i_max):
        raise InputError("i_max", f"must be > 0 A and inside the map grid, got {i_max!r}")
    I = np.linspace(0.0, i_max, n)
    if reference == "id0":
        idv = np.zeros(n)
        iqv = I
        T = _mean_torque_grid(maps, idv, iqv)
    else:
        beta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 721)  # current angle from the q axis, i_d = -I sin(beta)
        db = beta[1] - beta[0]
        idv, iqv, T = np.zeros(n), np.zeros(n), np.zeros(n)
        for k, Ik in enumerate(I[1:], start=1):
            Tb = _mean_torque_grid(maps, -Ik * np.sin(beta), Ik * np.cos(beta))
            j = int(np.clip(np.argmax(Tb), 1, beta.size - 2))
            y0, y1, y2 = Tb[j - 1], Tb[j], Tb[j + 1]
            den = y0 - 2 * y1 + y2
            b = beta[j] + (0.5 * db * (y0 - y2) / den if den < 0 else 0.0)
            idv[k], iqv[k] = -Ik * np.sin(b), Ik * np.cos(b)
        T = _mean_torque_grid(maps, idv, iqv)
    T[0] = 0.0
    if np.any(np.diff(T) <= 0):
        raise InputError("maps", f"the {reference} torque is not increasing with the current up to {i_max:g} A")
    Tt = np.concatenate((-T[:0:-1], T))
    idt = np.concatenate((idv[:0:-1], idv))
    iqt = np.concatenate((-iqv[:0:-1], iqv))
    return tuple(map(float, Tt)), tuple(map(float, idt)), tuple(map(float, iqt))


def maps_linear_parameters(maps) -> dict:
    """``psi_f`` (Wb), ``L_d``, ``L_q`` (H) of the maps at zero current (angle means)."""
    ev = maps.evaluate(0.0, 0.0, maps.theta, method="linear")
    return {
        "psi_f": float(np.mean(ev["psi_d"])),
        "L_d": float(np.mean(ev["dpsid_did"])),
        "L_q": float(np.mean(ev["dpsiq_diq"])),
    }


# --------------------------------------------------------------------------- design
@dataclass(frozen=True)
class PmsmCurrentControlDesign:
    """Design of the PMSM current loop from a bandwidth (all SI).

    Attributes
    ----------
    pole_pairs : int
    R_s : float
        Phase resistance of the controller's model, Ohm.
    L_d, L_q : float
        Inductances of the controller's model, H (> 0).
    psi_f : float
        PM flux linkage of the model, Wb (> 0).
    bandwidth : float
        Current-loop bandwidth omega_c, rad/s (> 0).
    sample_time : float or None
        Period of the sampled implementation used in the stability check, s
        (default 1/16 kHz); None checks the continuous loop only.
    delay_samples : int
        Computation delay in samples for the check (default 1).
    t_aw : float or None
        Anti-windup time constant, s (default 1 / bandwidth).
    kp_d, ki_d, kp_q, ki_q : float or None
        Gains overriding the bandwidth design (V/A, V/(A s)).
    torque_table : tuple or None
        ``(T, i_d, i_q)`` reference table (see :func:`torque_current_table`);
        None: i_d = 0 and ``i_q = T / (1.5 p psi_f)``.
    i_max : float
        Current magnitude the reference is limited to, A (documentation of the table range).
    """

    pole_pairs: int
    R_s: float
    L_d: float
    L_q: float
    psi_f: float
    bandwidth: float
    sample_time: float | None = 1.0 / 16000.0
    delay_samples: int = 1
    t_aw: float | None = None
    kp_d: float | None = None
    ki_d: float | None = None
    kp_q: float | None = None
    ki_q: float | None = None
    torque_table: tuple | None = field(default=None, repr=False)
    i_max: float = math.inf

    def __post_init__(self):
        for f in ("R_s",):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f, f"must be >= 0, got {v!r}")
        for f in ("L_d", "L_q", "psi_f", "bandwidth"):
            v = getattr(self, f)
            if not (is_real(v) and math.isfinite(v) and v > 0):
                raise InputError(f, f"must be a finite number > 0, got {v!r}")
        if self.sample_time is not None and not self.sample_time > 0:
            raise InputError("sample_time", f"must be > 0 s or None, got {self.sample_time!r}")
        if int(self.delay_samples) != self.delay_samples or self.delay_samples < 0:
            raise InputError("delay_samples", f"must be a whole number >= 0, got {self.delay_samples!r}")
        self.check()

    # -- construction ------------------------------------------------------
    @classmethod
    def from_maps(
        cls,
        maps,
        R_s: float,
        bandwidth: float,
        reference: str = "id0",
        i_max: float | None = None,
        n_table: int = 201,
        **kw,
    ) -> PmsmCurrentControlDesign:
        """Design from maps: model L_d, L_q, psi_f at zero current; reference table from the maps."""
        lp = maps_linear_parameters(maps)
        table = torque_current_table(maps, reference, i_max, n_table)
        return cls(
            maps.pole_pairs,
            R_s,
            lp["L_d"],
            lp["L_q"],
            lp["psi_f"],
            bandwidth,
            torque_table=table,
            i_max=math.hypot(table[1][-1], table[2][-1]) if i_max is None else i_max,
            **kw,
        )

    # -- gains -------------------------------------------------------------
    def gains(self) -> dict:
        """``kp_d, ki_d, kp_q, ki_q, t_aw`` and the decoupling model (``psi_f, L_d, L_q, pole_pairs``)."""
        wc = self.bandwidth
        g = {
            "kp_d": wc * self.L_d if self.kp_d is None else self.kp_d,
            "ki_d": wc * self.R_s if self.ki_d is None else self.ki_d,
            "kp_q": wc * self.L_q if self.kp_q is None else self.kp_q,
            "ki_q": wc * self.R_s if self.ki_q is None else self.ki_q,
            "t_aw": 1.0 / wc if self.t_aw is None else self.t_aw,
        }
        return g | {"psi_f": self.psi_f, "L_d": self.L_d, "L_q": self.L_q, "pole_pairs": self.pole_pairs}

    def closed_loop_eigenvalues(self, axis: str) -> np.ndarray:
        """Eigenvalues of one current axis (``"d"`` or ``"q"``): s-plane if continuous, z-plane if sampled."""
        g = self.gains()
        L = self.L_d if axis == "d" else self.L_q
        kp, ki, R = g[f"kp_{axis}"], g[f"ki_{axis}"], self.R_s
        if self.sample_time is None:
            return np.roots([L, R + kp, ki])
        Ts, nd = self.sample_time, int(self.delay_samples)
        phi = math.exp(-R * Ts / L)
        gam = (1.0 - phi) / R if R > 0 else Ts / L
        # state: [i, d_1..d_nd (delayed commands), I]; u_cmd = -kp i + I (reference 0)
        n = 2 + nd
        A = np.zeros((n, n))
        A[0, 0] = phi
        if nd == 0:
            A[0, 0] += -gam * kp
            A[0, n - 1] = gam
        else:
            A[0, 1] = gam
            for j in range(1, nd):
                A[j, j + 1] = 1.0
            A[nd, 0], A[nd, n - 1] = -kp, 1.0
        A[n - 1, 0], A[n - 1, n - 1] = -ki * Ts, 1.0
        return np.linalg.eigvals(A)

    def check(self):
        """Raise :class:`InputError` naming the gain if a current loop is not stable."""
        g = self.gains()
        if not is_positive(g["t_aw"], allow_inf=True):
            raise InputError("t_aw", f"anti-windup time constant must be > 0 s, got {g['t_aw']!r}")
        for ax in ("d", "q"):
            kp, ki = g[f"kp_{ax}"], g[f"ki_{ax}"]
            for nm, v in ((f"kp_{ax}", kp), (f"ki_{ax}", ki)):
                if not (is_real(v) and math.isfinite(v)):
                    raise InputError(nm, f"gain must be a finite number, got {v!r}")
            if ki < 0:
                raise InputError(f"ki_{ax}", f"integral gain {ki!r} V/(A s) < 0 makes the {ax} current loop unstable")
            if kp + self.R_s <= 0:
                raise InputError(f"kp_{ax}", f"proportional gain {kp!r} V/A <= -R makes the {ax} current loop unstable")
            if self.sample_time is not None:
                rho = float(np.max(np.abs(self.closed_loop_eigenvalues(ax))))
                if rho >= 1.0:
                    raise InputError(
                        f"kp_{ax}",
                        f"gain {kp:.4g} V/A (bandwidth {self.bandwidth:.4g} rad/s) gives an unstable sampled "
                        f"{ax} current loop at Ts = {self.sample_time:.4g} s with {self.delay_samples} sample(s) "
                        f"delay (spectral radius {rho:.4f} >= 1); lower the bandwidth (omega_c Ts < ~1)",
                    )

    def with_bandwidth(self, bandwidth: float) -> PmsmCurrentControlDesign:
        return replace(self, bandwidth=bandwidth)


# --------------------------------------------------------------------------- block
class PmsmTorqueControl(Block):
    """Torque control of a PMSM: current references + dq current PI (continuous time).

    States: ``x_d``, ``x_q`` (V, PI integrators).

    Inputs: ``torque_ref`` (N m), ``i_d``, ``i_q`` (A, measured), ``speed``
    (rad/s, mechanical), ``u_dc`` (V, DC link).

    Parameters (symbolic, tunable without rebuild; defaults from the design):
    ``kp_d``, ``kp_q`` (V/A), ``ki_d``, ``ki_q`` (V/(A s)), ``t_aw`` (s). The
    stability check runs on the design; overriding gains at run time bypasses it.

    Outputs: ``u_d``, ``u_q`` (V, limited voltage command), ``i_d_ref``,
    ``i_q_ref`` (A), ``modulation`` (|u_unlimited| / (U_dc / sqrt 3), -),
    ``voltage_limited`` (1 while the voltage limit is active, else 0).

    Parameters
    ----------
    name : str
    design : PmsmCurrentControlDesign
    digital : bool
        The controller runs sampled (with the sampled-data backend and
        sample-and-holds on its commands).
    """

    def __init__(self, name: str, design: PmsmCurrentControlDesign, *, digital: bool = False):
        if not isinstance(design, PmsmCurrentControlDesign):
            raise InputError(f"{name}.design", f"expected a PmsmCurrentControlDesign, got {type(design).__name__}")
        self.design = design
        self.digital = bool(digital)
        g = design.gains()
        super().__init__(name, **{k: g[k] for k in (*GAIN_NAMES, "t_aw")})

    def states(self):
        return [
            Variable("x_d", "V", 0.0, 10.0, "d-axis PI integrator", kind="control"),
            Variable("x_q", "V", 0.0, 10.0, "q-axis PI integrator", kind="control"),
        ]

    def parameters(self):
        return [
            Parameter("kp_d", 0.0, "V/A", -1e6, 1e6, "d-axis proportional gain"),
            Parameter("ki_d", 0.0, "V/(A s)", 0.0, 1e12, "d-axis integral gain"),
            Parameter("kp_q", 0.0, "V/A", -1e6, 1e6, "q-axis proportional gain"),
            Parameter("ki_q", 0.0, "V/(A s)", 0.0, 1e12, "q-axis integral gain"),
            Parameter("t_aw", 1e-3, "s", 1e-12, 1e6, "anti-windup time constant"),
        ]

    def inputs(self):
        return [
            Port("torque_ref", "N m", doc="torque reference"),
            Port("i_d", "A", doc="measured d current"),
            Port("i_q", "A", doc="measured q current"),
            Port("speed", "rad/s", doc="mechanical rotor speed"),
            Port("u_dc", "V", doc="DC-link voltage (measured)"),
        ]

    def outputs(self):
        return [
            Port("u_d", "V", doc="d voltage command (limited)"),
            Port("u_q", "V", doc="q voltage command (limited)"),
            Port("i_d_ref", "A", doc="d current reference"),
            Port("i_q_ref", "A", doc="q current reference"),
            Port("modulation", "1", doc="|u_unlimited| / (U_dc / sqrt 3)"),
            Port("voltage_limited", "1", doc="1 while the voltage limit is active"),
        ]

    def equations(self, s: Symbols) -> Equations:
        d = self.design
        g = {k: s.p[k] for k in (*GAIN_NAMES, "t_aw")} | {
            "psi_f": d.psi_f,
            "L_d": d.L_d,
            "L_q": d.L_q,
            "pole_pairs": d.pole_pairs,
        }
        i_d_ref, i_q_ref = pmsm_current_reference(d, s.u["torque_ref"])
        r = pmsm_current_control_law(
            g, i_d_ref, i_q_ref, s.u["i_d"], s.u["i_q"], s.u["speed"], s.u["u_dc"], s.x["x_d"], s.x["x_q"]
        )
        return Equations(
            ode={"x_d": r["dx_d"], "x_q": r["dx_q"]},
            out={
                "u_d": r["u_d"],
                "u_q": r["u_q"],
                "i_d_ref": i_d_ref,
                "i_q_ref": i_q_ref,
                "modulation": r["modulation"],
                "voltage_limited": ca.if_else(r["modulation"] > 1.0, 1.0, 0.0),
            },
        )
