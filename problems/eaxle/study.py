"""The e-axle tip-in / tip-out study: runs, the shuffle mode (transient, linear), clunk, energy, anti-jerk tuning.

Scenarios (the vehicle rolling at 30 km/h, no torque, at t = 0):

* ``tip-in``: the torque request rises from 0 to 250 N m in 50 ms at t = 0.1 s; 1 s.
* ``tip-out``: the tip-in, then at t = 1.0 s the request falls to −100 N m
  (regenerative braking) in 50 ms: the gear backlash is traversed (clunk); 2 s.
* ``tip-in-anti-jerk``, ``tip-out-anti-jerk``: the same with the anti-jerk
  control (:class:`~workbench.control.anti_jerk.AntiJerk`) on, its gain tuned
  by :meth:`EaxleTipIn.anti_jerk_gain`.
* ``run-up``: 150 N m from 30 km/h for 6 s (to about 75 km/h): the gear-mesh
  orders sweep through the spectrum.

The shuffle mode is measured three ways: from the transient (a damped
sinusoid fitted to the vehicle acceleration after the tip-in), from
:func:`linearize.linearize` at the tip-in's operating point (continuous
control, mesh-averaged stiffness) and, in the tests, from a hand-derived
two-inertia model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np
from scipy.optimize import curve_fit

from linearize import DrivetrainMode, linearize, snapshot
from linearize.modal_tuning import tune_mode_damping
from linearize.tuning import symbolic_linear_model
from problems.eaxle.parameters import EaxleParams
from problems.eaxle.system import SIDES, build_eaxle_system, rolling_start
from workbench.errors import InputError
from workbench.results import Results
from workbench.solvers import RK4, Recording, Sampled, simulate
from workbench.system import System

V0 = 30.0 / 3.6
"""Start speed, m/s (30 km/h)."""
T_TIP = 0.1
"""Start of the tip-in, s."""
RISE = 0.05
"""Rise time of the request, s."""
T_DRIVE = 250.0
"""Tip-in torque, N m."""
T_OUT = 1.0
"""Start of the tip-out, s."""
T_REGEN = -100.0
"""Regenerative torque after the tip-out, N m."""
RK4_STEP = 10e-6
"""Inner RK4 step, s (10 per control period; the stiffest mesh mode, ~3 kHz, needs h ω ≲ 0.2)."""
SHUFFLE_BAND_HZ = (2.0, 30.0)
RIPPLE_ORDER = 24
"""Lowest torque-ripple order of the PMSM per revolution (the period the linearisation averages over)."""
N_ROTOR_ANGLES = 8
MESH_STAGES = ("stage1", "stage2")
T_RUN_UP = 150.0
"""Torque request of the run-up, N m (inside the voltage limit up to its end speed)."""
RUN_UP_END = 6.0
"""End of the run-up, s (30 → about 75 km/h)."""
CASES = ("tip-in", "tip-out", "tip-in-anti-jerk", "tip-out-anti-jerk", "run-up")


def request_points(case: str) -> list[tuple[float, float]]:
    """The torque request of a case, (t s, T N m) points, linear in between."""
    if case == "run-up":
        return [(0.0, 0.0), (T_TIP, 0.0), (T_TIP + RISE, T_RUN_UP)]
    pts = [(0.0, 0.0), (T_TIP, 0.0), (T_TIP + RISE, T_DRIVE)]
    if case.startswith("tip-out"):
        pts += [(T_OUT, T_DRIVE), (T_OUT + RISE, T_REGEN)]
    return pts


def case_end(case: str) -> float:
    """Default end time of a case, s."""
    return {"run-up": RUN_UP_END}.get(case, 2.0 if case.startswith("tip-out") else 1.0)


# ------------------------------------------------------------------ transient measures
def damped_sine_fit(t: np.ndarray, y: np.ndarray, f_guess: float) -> dict:
    """Fit ``y = a + b t + c t² + A e^(−σ t) sin(2π f t + φ)`` (least squares); f (Hz), ζ, σ (1/s)."""
    t0 = t - t[0]

    def model(tt, a, b, c, A, s, f, ph):
        return a + b * tt + c * tt**2 + A * np.exp(-s * tt) * np.sin(2 * np.pi * f * tt + ph)

    amp = 0.5 * float(np.ptp(y))
    best = None
    for ph in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        try:
            popt, _ = curve_fit(model, t0, y, p0=[float(np.mean(y)), 0.0, 0.0, amp, 5.0, f_guess, ph], maxfev=20000)
        except RuntimeError:
            continue
        err = float(np.sum((model(t0, *popt) - y) ** 2))
        if best is None or err < best[0]:
            best = (err, popt)
    if best is None:
        raise InputError("shuffle fit", "no damped sinusoid fits the vehicle acceleration")
    _, (a, b, c, A, s, f, ph) = best
    f = abs(f)
    wd = 2 * math.pi * f
    zeta = s / math.hypot(s, wd)
    rms = math.sqrt(best[0] / len(y))
    return {"frequency_Hz": f, "damping_ratio": zeta, "decay_rate": s, "fit_rms": rms, "amplitude": abs(A)}


def oscillation_p2p(t: np.ndarray, y: np.ndarray, window: tuple[float, float]) -> float:
    """Peak-to-peak of ``y`` over ``window`` (s): the shuffle's swing once the request has settled."""
    m = (t >= window[0]) & (t < window[1])
    return float(np.ptp(y[m]))


def wheel_torque(res: Results) -> np.ndarray:
    """Torque the two half-shafts deliver to the wheels, N m (``Shaft.torque`` is positive when b leads a)."""
    return -(res["shaft_left.torque"] + res["shaft_right.torque"])


def rise_time(res: Results, level: float = 0.9) -> float:
    """Time from the start of the tip-in until the wheel torque first reaches ``level`` of its final value, s."""
    t, T = res.t, wheel_torque(res)
    final = float(np.mean(T[(t >= T_OUT - 0.2) & (t < T_OUT)]))
    k = np.flatnonzero((t > T_TIP) & (T >= level * final))
    return float(t[k[0]] - T_TIP) if k.size else math.nan


def backlash_events(res: Results, after: float) -> dict:
    """Backlash traversals (contact flips from one flank to the other) and contact losses in the stage meshes."""
    t = res.t
    counts = {"traversals": 0, "contact_losses": 0}
    impacts: list[dict] = []
    peak_max = 0.0
    for st in MESH_STAGES:
        c = res[f"{st}.contact"]
        F = np.abs(res[f"{st}.force"])
        k_on = [k for k in range(1, len(c)) if c[k] != 0 and c[k - 1] == 0 and t[k] >= after]
        for k in k_on:
            before = np.flatnonzero(c[:k] != 0)
            if before.size == 0:
                continue
            flipped = c[before[-1]] != c[k]
            counts["traversals" if flipped else "contact_losses"] += 1
            peak = float(np.max(F[k : k + int(0.02 / (t[1] - t[0]))]))
            if flipped:
                impacts.append({"stage": st, "t_s": float(t[k]), "force_N_peak": peak})
                peak_max = max(peak_max, peak)
    return {**counts, "impact_force_N_max": peak_max, "impacts": impacts}


def energy_balance(res: Results) -> dict:
    """Motor work against stored energies, losses and road-load work; residual relative to ∫|P_motor| dt."""
    t = res.t

    def integral(y):
        return np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])

    P_motor = res["motor.torque"] * res["rotor.speed"]
    W_motor = integral(P_motor)
    kinetic = sum(res[f"{b}.kinetic_energy"] for b in ("rotor", "intermediate", "cage", "side_left", "side_right"))
    kinetic = kinetic + sum(res[f"wheel_{s}.kinetic_energy"] for s in SIDES) + res["vehicle.kinetic_energy"]
    elastic = sum(res[f"{st}.mesh.elastic_energy"] for st in MESH_STAGES)
    elastic = elastic + sum(res[f"shaft_{s}.elastic_energy"] + res[f"wheel_{s}.tyre_elastic_energy"] for s in SIDES)
    losses_P = res["rotor_drag.power_loss"] + res["gear_loss.power_loss"]
    losses_P = losses_P + sum(res[f"{st}.mesh.damping_power"] for st in MESH_STAGES)
    losses_P = losses_P + sum(res[f"shaft_{s}.damping_power"] + res[f"wheel_{s}.slip_power"] for s in SIDES)
    road_P = res["vehicle.rolling_power"] + res["vehicle.drag_power"]
    parametric_P = sum(res[f"{st}.mesh.parametric_power"] for st in MESH_STAGES)
    stored = kinetic + elastic + res["vehicle.potential_energy"]
    residual = W_motor - (stored - stored[0]) - integral(losses_P) - integral(road_P) + integral(parametric_P)
    scale = float(integral(np.abs(P_motor))[-1])
    return {
        "motor_work_J": float(W_motor[-1]),
        "losses_J": float(integral(losses_P)[-1]),
        "road_load_work_J": float(integral(road_P)[-1]),
        "stored_change_J": float(stored[-1] - stored[0]),
        "residual_J_max": float(np.max(np.abs(residual))),
        "relative": float(np.max(np.abs(residual)) / scale),
    }


# ------------------------------------------------------------------ the problem
@dataclass
class EaxleTipIn:
    """``eaxle-tip-in``: tip-in, tip-out with clunk, and anti-jerk control of an EV e-axle."""

    params: EaxleParams = field(default_factory=EaxleParams)
    name: str = "eaxle-tip-in"
    description: str = (
        "EV e-axle (150 kW PMSM, two helical stages 9.59:1, open differential, unequal half-shafts, 1800 kg): "
        "tip-in 0-250 N m at 30 km/h, tip-out to regen (clunk), anti-jerk control, run-up"
    )
    cases: tuple[str, ...] = CASES
    t_end: float = RUN_UP_END
    fs: float = 20e3
    solvers: tuple[str, ...] = ("rk4",)
    zeta_min: float = 0.7
    """Required shuffle damping ratio of the tuned anti-jerk."""
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def solver(self, name: str | None = None, **settings):
        from workbench.problem import choose_solver

        inner = choose_solver({"rk4": RK4(max_step=RK4_STEP)}, name, self.name, **settings)
        assert isinstance(inner, RK4)
        return Sampled(rate=self.params.control_rate, inner=inner)

    def system(self, case: str, *, digital: bool = True) -> System:
        key = ("system", case, digital)
        if key not in self._cache:
            self._cache[key] = build_eaxle_system(
                self.params, request_points(case), digital=digital, anti_jerk=case.endswith("anti-jerk")
            )
        return self._cache[key]

    def start(self) -> dict:
        return rolling_start(self.params, V0)

    def run(
        self,
        case: str,
        *,
        t_end=None,
        fs=None,
        solver=None,
        progress=None,
        params=None,
        recording: Recording | None = None,
    ) -> Results:
        if case not in CASES:
            raise InputError("case", f"unknown case '{case}' of {self.name}; valid cases are: {', '.join(CASES)}")
        t_end = case_end(case) if t_end is None else t_end
        prm = {"vehicle.v0": V0} | (params or {})
        if case.endswith("anti-jerk") and "anti_jerk.K" not in prm:
            prm["anti_jerk.K"] = self.anti_jerk_gain()["K"]
        return simulate(
            self.system(case),
            t_end,
            self.fs if fs is None else fs,
            solver=solver or self.solver(),
            params=prm,
            x0=self.start(),
            progress=progress,
            meta={"problem": self.name, "case": case},
            recording=recording,
        )

    # -------------------------------------------------------------- linear analysis
    def continuous_run(self, case: str = "tip-in", t_end: float = 1.0) -> Results:
        key = ("continuous run", case, t_end)
        if key not in self._cache:
            self._cache[key] = simulate(
                self.system(case, digital=False),
                t_end,
                10e3,
                solver=RK4(max_step=RK4_STEP),
                params={"vehicle.v0": V0},
                x0=self.start(),
            )
        return self._cache[key]

    def operating_point(self, case: str, t: float):
        sys_ = self.system(case, digital=False)
        return sys_, snapshot(sys_, self.continuous_run(case, case_end(case)), t)

    def linear_model(self, case: str, t: float, K: float | None = None):
        """The linearisation at time ``t`` of the case's continuous run, averaged over the rotor angle.

        Returns ``(model, correction)``: the model has ``A`` averaged over
        :data:`N_ROTOR_ANGLES` rotor angles across one period of the PMSM's
        torque ripple (``2π / 24`` rad; the mesh stiffness is mesh-averaged as
        well). The ripple's slope dT/dθ acts as a spring of up to ±100 N m/rad on
        the rotor, against the ≈ 230 N m/rad of the half-shafts referred to the
        motor: linearised at one instant, the shuffle moves by ±10 % with the
        rotor's angle. ``correction = A_avg − A(op)`` does not depend on the
        anti-jerk gain (the gain does not enter the machine's maps).
        """
        sys_, op = self.operating_point(case, t)
        if K is not None:
            op = op.with_values({"anti_jerk.K": K})
        theta0 = float(op.as_dict()["rotor.angle"])
        period = 2 * math.pi / RIPPLE_ORDER
        models = [
            linearize(
                sys_,
                op.with_values({"rotor.angle": theta0 + k * period / N_ROTOR_ANGLES}),
                outputs=[],
                stiffness="mesh-average",
            )
            for k in range(N_ROTOR_ANGLES)
        ]
        A_avg = np.mean([m.A for m in models], axis=0)
        return replace(models[0], A=A_avg), A_avg - models[0].A

    def shuffle_mode(self, case: str = "tip-in", t: float = 0.5, K: float | None = None):
        """The shuffle mode of :meth:`linear_model` at time ``t`` of the case's continuous run."""
        return pick_shuffle(self.linear_model(case, t, K)[0].modes())

    def anti_jerk_gain(self) -> dict:
        """Tune K (cached): minimise K² subject to a shuffle damping ratio >= zeta_min at the operating points."""
        if "anti-jerk" in self._cache:
            return self._cache["anti-jerk"]
        points = [
            ("tip-in-anti-jerk", 0.3),
            ("tip-in-anti-jerk", 0.6),
            ("tip-in-anti-jerk", 0.9),
            ("tip-out-anti-jerk", 1.6),
        ]
        K = ca.MX.sym("K")
        models, targets, before = [], [], []
        for case, t in points:
            lm, correction = self.linear_model(case, t, K=0.0)  # lm.op: the operating point, K = 0
            m = symbolic_linear_model(
                self.system(case, digital=False), lm.op, {"anti_jerk.K": K}, stiffness="mesh-average"
            )
            fA = ca.Function("A", [K], [m.A + ca.DM(correction)])
            models.append(lambda th, fA=fA: fA(th["anti_jerk.K"]))
            mode = pick_shuffle(lm.modes())
            targets.append(mode.eigenvalue)
            before.append(mode)
        result = tune_mode_damping(
            models,
            {"anti_jerk.K": 0.0},
            {"anti_jerk.K": (0.0, 200.0)},
            targets,
            zeta_min=self.zeta_min,
            objective=lambda th: (th["anti_jerk.K"] / 100.0) ** 2,
            trust={"anti_jerk.K": 10.0},
            max_outer=40,
        )
        out = {
            "K": float(result.theta["anti_jerk.K"]),
            "points": [{"case": c, "t_s": t} for c, t in points],
            "zeta_before": [m.damping_ratio for m in before],
            "zeta_after": [float(z) for z in result.zeta],
            "ipopt_status": result.status,
            "outer_iterations": result.outer_iterations,
        }
        self._cache["anti-jerk"] = out
        return out

    # -------------------------------------------------------------- summary and report
    def summary(self, runs: dict[str, Results]) -> dict:
        from problems.eaxle.report import summarise

        return summarise(self, runs)

    def report(self, runs: dict[str, Results], summary: dict, out_dir) -> list:
        from problems.eaxle.report import write_report

        return write_report(self, runs, summary, out_dir)


def pick_shuffle(modes) -> DrivetrainMode:
    """The shuffle: the oscillatory mode in the shuffle band with the most elastic energy in the half-shafts.

    (The wheels' own modes against the tyres, ~25 Hz, store their energy in the tyres.)
    """
    best, score = None, -1.0
    for m in modes:
        if not (SHUFFLE_BAND_HZ[0] <= m.damped_frequency_Hz <= SHUFFLE_BAND_HZ[1]):
            continue
        share = getattr(m, "elastic_energy_share", {}) or {}
        s = sum(v for k, v in share.items() if k.startswith("shaft_"))
        if s > score:
            best, score = m, s
    if best is None:
        raise InputError("shuffle", f"no oscillatory mode between {SHUFFLE_BAND_HZ[0]} and {SHUFFLE_BAND_HZ[1]} Hz")
    return best


def eaxle_problem() -> EaxleTipIn:
    """Entry point of ``workbench run eaxle-tip-in``."""
    return EaxleTipIn()
