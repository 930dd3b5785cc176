"""Summary (summary.json) and report (README.md with figures) of the e-axle tip-in study."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from problems.eaxle.study import (
    CASES,
    RISE,
    T_DRIVE,
    T_OUT,
    T_REGEN,
    T_TIP,
    V0,
    backlash_events,
    damped_sine_fit,
    energy_balance,
    oscillation_p2p,
    rise_time,
)
from workbench.plots.spectra import plot_spectrogram
from workbench.plots.timeseries import figure, plot_channels, save_figure
from workbench.signals import spectrogram

FIT_WINDOW = (T_TIP + RISE + 0.01, T_OUT - 0.01)
"""Where the shuffle is fitted and its oscillation measured, s."""


def _shuffle_fit(res, f_guess: float) -> dict:
    t = res.t
    m = (t >= FIT_WINDOW[0]) & (t <= FIT_WINDOW[1])
    return damped_sine_fit(t[m], res["vehicle.accel"][m], f_guess)


def summarise(problem, runs: dict) -> dict:
    """Headline figures (SI, units in the keys). Figures whose runs were not made are null, with the reason."""
    P = problem.params
    out: dict = {"parameters": "ILLUSTRATIVE typical values (problems/eaxle/parameters.py), not a specific car"}
    undefined: dict = {}
    lin = problem.shuffle_mode("tip-in", 0.5)
    out["shuffle_frequency_linear_Hz"] = lin.damped_frequency_Hz
    out["shuffle_natural_frequency_linear_Hz"] = lin.frequency_Hz
    out["shuffle_damping_linear"] = lin.damping_ratio
    out["linearised_at"] = {"case": "tip-in (continuous control)", "t_s": 0.5, "stiffness": "mesh-average"}
    out["ratio"] = P.ratio
    if "tip-in" in runs:
        res = runs["tip-in"]
        fit = _shuffle_fit(res, lin.damped_frequency_Hz)
        out["shuffle_frequency_Hz"] = fit["frequency_Hz"]
        out["shuffle_damping_transient"] = fit["damping_ratio"]
        out["shuffle_fit_rms_mps2"] = fit["fit_rms"]
        out["shuffle_frequency_deviation_rel"] = fit["frequency_Hz"] / lin.damped_frequency_Hz - 1
        t = res.t
        out["shuffle_fit_window_s"] = [FIT_WINDOW[0], min(FIT_WINDOW[1], float(t[-1]))]
        steady_keys = ("torque_split_left_right", "wheel_torque_Nm_steady", "vehicle_accel_mps2_steady")
        if t[-1] < T_OUT - 1e-9:
            for k in (*steady_keys, "tip_in_rise_time_s"):
                out[k] = None
                undefined[k] = f"the run ends at {t[-1]:g} s, before the steady window {T_OUT - 0.2:g} to {T_OUT:g} s"
        else:
            steady = (t >= T_OUT - 0.2) & (t < T_OUT)
            left, right = (-float(np.mean(res[f"shaft_{s}.torque"][steady])) for s in ("left", "right"))
            out["torque_split_left_right"] = [left / (left + right), right / (left + right)]
            out["wheel_torque_Nm_steady"] = left + right
            out["vehicle_accel_mps2_steady"] = float(np.mean(res["vehicle.accel"][steady]))
            out["tip_in_rise_time_s"] = rise_time(res)
    else:
        for k in ("shuffle_frequency_Hz", "torque_split_left_right"):
            out[k] = None
            undefined[k] = "the tip-in case was not run"
    if "tip-out" in runs:
        ev = backlash_events(runs["tip-out"], after=T_OUT)
        out["backlash_traversals"] = ev["traversals"]
        out["contact_losses_after_tip_out"] = ev["contact_losses"]
        out["impact_force_N_max"] = ev["impact_force_N_max"]
        out["impacts"] = ev["impacts"][:10]
    else:
        for k in ("backlash_traversals", "impact_force_N_max"):
            out[k] = None
            undefined[k] = "the tip-out case was not run"
    balances = {case: energy_balance(res) for case, res in runs.items()}
    out["energy"] = balances
    out["energy_balance_rel"] = max(b["relative"] for b in balances.values()) if balances else None
    if (
        "tip-in" in runs
        and "tip-in-anti-jerk" in runs
        and min(runs[c].t[-1] for c in ("tip-in", "tip-in-anti-jerk")) >= T_OUT - 1e-9
    ):
        gain = problem.anti_jerk_gain()
        before, after = runs["tip-in"], runs["tip-in-anti-jerk"]
        settled = (T_TIP + RISE, T_OUT)
        p2p0 = oscillation_p2p(before.t, before["vehicle.accel"], settled)
        p2p1 = oscillation_p2p(after.t, after["vehicle.accel"], settled)
        try:
            zeta_after_transient = _shuffle_fit(after, lin.damped_frequency_Hz)["damping_ratio"]
        except Exception:  # a well-damped response may not show a sinusoid to fit
            zeta_after_transient = None
        r0, r1 = rise_time(before), rise_time(after)
        out["anti_jerk"] = {
            "K_Nms_per_rad": gain["K"],
            "p2p_before_mps2": p2p0,
            "p2p_after_mps2": p2p1,
            "reduction_dB": 20 * math.log10(p2p0 / p2p1),
            "shuffle_damping_before": min(gain["zeta_before"]),
            "shuffle_damping_after": min(gain["zeta_after"]),
            "shuffle_damping_transient_before": out.get("shuffle_damping_transient"),
            "shuffle_damping_transient_after": zeta_after_transient,
            "rise_time_before_s": r0,
            "rise_time_after_s": r1,
            "rise_time_ratio": r1 / r0,
            "zeta_min": problem.zeta_min,
            "tuning_points": gain["points"],
            "zeta_at_points_before": gain["zeta_before"],
            "zeta_at_points_after": gain["zeta_after"],
            "ipopt_status": gain["ipopt_status"],
            "outer_iterations": gain["outer_iterations"],
        }
    else:
        out["anti_jerk"] = None
        undefined["anti_jerk"] = f"needs the tip-in and tip-in-anti-jerk cases run to t = {T_OUT:g} s at least"
    if undefined:
        out["undefined"] = undefined
    return out


def _fmt(x, nd=4):
    if x is None:
        return "n/a"
    if isinstance(x, float):
        return f"{x:.{nd}g}"
    return str(x)


def write_report(problem, runs: dict, summary: dict, out_dir) -> list[Path]:
    """Figures and README.md into ``out_dir``."""
    out = Path(out_dir)
    files: list[Path] = []
    P = problem.params

    def save(fig, name):
        path = out / name
        save_figure(fig, path)
        files.append(path)

    for case, res in runs.items():
        fig, ax = figure(3, 1, size=(8, 2.8))
        res_wheel = {"wheel_left.speed": "left wheel", "wheel_right.speed": "right wheel", "cage.speed": "cage"}
        plot_channels(res, res_wheel, ax=ax[0], ylabel="speed in rad/s", title=f"{case}: speeds")
        ax[0].plot(res.t, res["rotor.speed"] / P.ratio, lw=0.8, label="motor / ratio")
        ax[0].legend(fontsize=8)
        plot_channels(res, {"motor.torque": "motor (air gap)"}, ax=ax[1], ylabel="torque in N m", title="motor torque")
        ax[2].plot(res.t, -res["shaft_left.torque"], lw=1, label="left half-shaft (8 kN m/rad)")
        ax[2].plot(res.t, -res["shaft_right.torque"], lw=1, label="right half-shaft (15 kN m/rad)")
        ax[2].set(xlabel="time t in s", ylabel="torque in N m", title="half-shaft torques (to the wheels)")
        ax[2].legend(fontsize=8)
        ax[2].grid(True, alpha=0.3)
        save(fig, f"speeds_torques_{case}.png")

    if "tip-in" in runs:
        fig, ax = figure(2, 1, size=(8, 3))
        for case in ("tip-in", "tip-in-anti-jerk"):
            if case in runs:
                r = runs[case]
                ax[0].plot(r.t, r["vehicle.accel"], lw=1, label=case)
                jerk = np.gradient(r["vehicle.accel"], r.t)
                ax[1].plot(r.t, jerk, lw=0.8, label=case)
        ax[0].set(ylabel="acceleration in m/s²", title="vehicle acceleration (what the passenger feels)")
        ax[1].set(xlabel="time t in s", ylabel="jerk in m/s³", title="vehicle jerk")
        for a in ax[:2]:
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8)
        save(fig, "vehicle_acceleration_anti_jerk.png")

    if "tip-out" in runs:
        r = runs["tip-out"]
        m = (r.t >= T_OUT - 0.02) & (r.t <= T_OUT + 0.25)
        fig, ax = figure(2, 1, size=(8, 3))
        for st in ("stage1", "stage2"):
            ax[0].plot(r.t[m], r[f"{st}.force"][m] / 1e3, lw=0.8, label=f"{st} normal tooth force")
            ax[1].plot(r.t[m], r[f"{st}.contact"][m], lw=0.8, label=f"{st} contact")
        ax[0].set(ylabel="force in kN", title="clunk: tooth forces through the torque reversal")
        ax[1].set(xlabel="time t in s", ylabel="flank (+1, 0, -1)", title="mesh contact (0: in the backlash)")
        for a in ax[:2]:
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8)
        save(fig, "clunk_tooth_forces.png")

    if "run-up" in runs:
        r = runs["run-up"]
        z1, z2 = P.z_stage1
        stage2_order = P.z_stage2[0] * z1 / z2  # stage-2 pinion teeth per motor revolution (on the intermediate)
        for st, orders, f_max in (
            ("stage1", [z1, 2 * z1], 5000.0),
            ("stage2", [stage2_order, 2 * stage2_order], 1500.0),
        ):
            spec = spectrogram(r.t, r[f"{st}.force"], window_s=0.1, unit="N")
            names = ", ".join(f"{o:.4g}" for o in orders)
            ax = plot_spectrogram(  # (axes, image)
                spec,
                order_lines=(r.t, r["rotor.speed"], orders),
                f_max=f_max,
                title=f"run-up, {st} tooth force: mesh orders {names} (per motor revolution)",
            )
            save(ax[0].figure, f"mesh_orders_{st}.png")

    (out / "README.md").write_text(_readme(summary))
    files.append(out / "README.md")
    return files


def _readme(s: dict) -> str:
    aj = s.get("anti_jerk") or {}
    lines = [
        "# eaxle-tip-in: tip-in, clunk and anti-jerk control of an EV e-axle",
        "",
        "Generated by `workbench run eaxle-tip-in`; do not edit by hand.",
        "",
        "**The parameters are illustrative**: typical published values for a mid-size EV (150 kW / 300 N m PMSM, "
        "1800 kg, 0.33 m wheels), not a specific car (`problems/eaxle/parameters.py`). The PMSM's maps are synthetic "
        "(the engine's energy-consistent generator).",
        "",
        "Layout: PMSM (torque control, digital at 10 kHz) → two helical stages 23:71 and 19:59 "
        f"(ratio {s['ratio']:.4g}, dynamic meshes: ISO 6336 stiffness, 60/80 µm backlash, contact loss) → "
        "open differential → half-shafts 8 and 15 kN m/rad → wheels with relaxation tyres → vehicle "
        "(rolling resistance, drag). Why two stages rather than a planetary with the ring held: production "
        "e-axles of this ratio mostly use two parallel stages, and their backlash gives the clunk.",
        "",
        f"Scenarios from {V0 * 3.6:.0f} km/h: tip-in 0 → {T_DRIVE:.0f} N m in {RISE * 1e3:.0f} ms at t = {T_TIP} s; "
        f"tip-out to {T_REGEN:.0f} N m (regen) in {RISE * 1e3:.0f} ms at t = {T_OUT} s; both with the anti-jerk on; "
        "a run-up at 150 N m for 6 s.",
        "",
        "## The shuffle mode, three ways",
        "",
        "| method | frequency | damping ratio |",
        "|---|---|---|",
        f"| transient (damped sine fitted to the vehicle acceleration after the tip-in) | "
        f"{_fmt(s.get('shuffle_frequency_Hz'))} Hz | {_fmt(s.get('shuffle_damping_transient'))} |",
        f"| linearisation at t = 0.5 s of the tip-in (continuous control, mesh-averaged stiffness), damped | "
        f"{_fmt(s['shuffle_frequency_linear_Hz'])} Hz | {_fmt(s['shuffle_damping_linear'])} |",
        f"| same, undamped natural frequency | {_fmt(s['shuffle_natural_frequency_linear_Hz'])} Hz | |",
        "",
        "The hand-derived two-inertia model (reflected inertias, series stiffness of the half-shafts and the "
        "tyres' relaxation springs) is in `tests/problems/eaxle/test_eaxle.py`, which compares it with the "
        "linearisation.",
        "",
        "## Steady drive, clunk, energy",
        "",
        f"- Torque split left/right in steady drive: {_fmt((s.get('torque_split_left_right') or [None])[0], 8)} / "
        f"{_fmt((s.get('torque_split_left_right') or [None, None])[1], 8)} (the open differential's equal split, "
        "through half-shafts of different stiffness).",
        f"- Backlash traversals after the tip-out (both stages): {_fmt(s.get('backlash_traversals'))}; contact "
        f"losses that returned to the same flank: {_fmt(s.get('contact_losses_after_tip_out'))}; largest tooth "
        f"force within 20 ms after an impact: {_fmt(s.get('impact_force_N_max'))} N.",
        f"- Energy balance (motor work = kinetic + elastic + potential + losses + road-load work − parametric "
        f"work of the mesh stiffness), largest residual over each run relative to ∫|P_motor| dt: "
        f"{_fmt(s.get('energy_balance_rel'), 3)}.",
        "",
        "## Anti-jerk control",
        "",
        "The motor torque request gets `−K (ω_motor / i − ω_wheels − (i / k) dT_request/dt)`: a damper across "
        "the half-shafts, minus the twist rate a tip-in winds them up with on purpose (a feed-forward from the "
        "request, k the half-shafts' stiffness at the cage), so the tip-in is not slowed "
        "(`workbench/control/anti_jerk.py`). K is tuned by the same NLP machinery as "
        "`workbench tune kinelectric-active-damping` (`linearize.modal_tuning.tune_mode_damping`: minimise K² "
        f"subject to a shuffle damping ratio ≥ {_fmt(aj.get('zeta_min'))} at the linearised operating points).",
        "",
    ]
    if aj:
        lines += [
            "| | without | with anti-jerk |",
            "|---|---|---|",
            f"| K in N m s/rad | 0 | {_fmt(aj['K_Nms_per_rad'])} |",
            f"| shuffle damping (linear, least over the tuning points) | {_fmt(aj['shuffle_damping_before'])} | "
            f"{_fmt(aj['shuffle_damping_after'])} |",
            f"| vehicle acceleration p2p after the request settles (t = 0.15 to 1 s) in m/s² | "
            f"{_fmt(aj['p2p_before_mps2'])} | "
            f"{_fmt(aj['p2p_after_mps2'])} |",
            f"| wheel-torque rise time to 90 % in s | {_fmt(aj['rise_time_before_s'])} | "
            f"{_fmt(aj['rise_time_after_s'])} |",
            "",
            f"Reduction {aj['reduction_dB']:.1f} dB; rise time ratio {aj['rise_time_ratio']:.3g}; IPOPT "
            f"{aj['ipopt_status']} after {aj['outer_iterations']} outer iterations. The rise-time limit is "
            "checked in the transient, not imposed in the NLP.",
            "",
        ]
    lines += [
        "## Figures",
        "",
        "![](vehicle_acceleration_anti_jerk.png)",
        "",
        "![](clunk_tooth_forces.png)",
        "",
        "Run-up (150 N m from 30 km/h for 6 s): the mesh orders in the tooth forces. Stage 2's order "
        "(19 · 23/71 = 6.155 per motor revolution) and its harmonics dominate both stages' forces; stage 1's "
        "own order 23 is weak, because its overlap ratio ε_β = 2.02 is nearly whole, so the total contact-line "
        "length (and the mesh stiffness) hardly varies over a mesh period (stage 2: ε_β = 1.45).",
        "",
        "![](mesh_orders_stage1.png)",
        "",
        "![](mesh_orders_stage2.png)",
        "",
    ]
    lines += [f"![](speeds_torques_{c}.png)" for c in CASES] + [""]
    return "\n".join(lines)
