"""Sampled-data (digital) control: controllers that run at a control rate, with hold and delay (backend ``"sampled"``).

A digital controller is an ordinary block (its control law written as
continuous-time equations) declared ``digital``; the run treats it as
sampled:

* at each sample instant t_k = k T_s the controller's inputs (the measured
  plant signals) are sampled, its outputs (the commands) are computed, and
  its states take one forward-Euler step, x_{k+1} = x_k + T_s f(x_k, y_k);
  between samples they stay constant;
* each command reaches the plant through a
  :class:`~workbench.control.sample_hold.SampleHold`, which holds it for one
  period (zero-order hold) and, with the default one-sample computation
  delay, applies the command computed at t_k during [t_{k+1}, t_{k+2}) —
  what a real drive controller does.

With ``inner=RK4(...)`` (default) the plant is integrated by compiled
fixed-step RK4, controller and plant step composed into one function and
accumulated over many control periods; with ``RK4(..., dense_output=True)``
the steps are set per control period instead of per output sample and the
outputs between them come from each step's continuous extension
(:func:`dense_period_function`; its error on the start-up is in
docs/performance.md). With ``inner=CVODES(...)`` or
``IDAS(...)`` it is the slow reference the fast path is tested against: a
Python loop of one adaptive integrator call per control period.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from workbench.codegen import Accumulation, CompiledFunction
from workbench.errors import InputError
from workbench.solvers.base import BackendOptions, RunSetup, positive, whole
from workbench.solvers.fixed_step import RK4, ode_functions, rk4_dense, rk4_stages, rk4_steps
from workbench.solvers.recording import Recorder, RunFailure
from workbench.solvers.sundials import CVODES, IDAS, AdaptiveOptions, integrator
from workbench.system import System

MAX_OUTPUTS_PER_PERIOD = 64
"""Output samples per control period a sampled run supports (its period function unrolls them)."""


@dataclass(frozen=True)
class Sampled(BackendOptions):
    """Settings of the sampled-data backend.

    Attributes
    ----------
    rate : float
        Sampling rate of the digital controllers, Hz. The output rate must
        be a whole multiple of it and the end time a whole number of periods.
    delay : int
        Computation delay in samples: 1 (default) or 0.
    inner : RK4, CVODES or IDAS
        How the plant is integrated between samples (module docstring). All
        three integrate the ODE form (algebraic variables eliminated, so they
        must enter linearly, as rigid-gear constraint forces do); the run goes
        period by period, so the inner option set's ``chunk`` does not apply
        and must stay at its default.
    periods_per_call : int
        Control periods per compiled call (``inner=RK4``). The call's loop in C writes each period's
        states and outputs straight into the call's buffers, so larger calls only save Python round
        trips: the start-up's 7 s took 3 % less time with 1,600 periods (8.8 MB of buffers) than with
        400 (docs/performance.md; with CasADi's nested mapaccum, which copied every period's outputs
        from level to level, 400 had been 10 % faster than 1,600).
    """

    name = "sampled"
    rate: float = 0.0
    delay: int = 1
    inner: RK4 | CVODES | IDAS = field(default_factory=RK4)
    periods_per_call: int = 1600

    def __post_init__(self):
        positive("rate", self.rate)
        if self.delay not in (0, 1):
            raise InputError("delay", f"computation delay must be 0 or 1 samples, got {self.delay!r}")
        if not isinstance(self.inner, (RK4, AdaptiveOptions)):
            raise InputError("inner", f"expected RK4(...), CVODES(...) or IDAS(...), got {self.inner!r}")
        default_chunk = type(self.inner)().chunk
        if self.inner.chunk != default_chunk:
            raise InputError(
                "inner.chunk",
                f"does not apply inside a sampled run (it goes period by period; periods_per_call sets the "
                f"compiled batch); leave it at {default_chunk}, got {self.inner.chunk!r}",
            )
        whole("periods_per_call", self.periods_per_call)

    def record_at(self, fs: float) -> dict:
        if isinstance(self.inner, RK4) and self.inner.dense_output:
            n = self.inner.steps_per_period(1.0 / self.rate)
            inner = self.inner.record() | {"step_s": 1.0 / (self.rate * n), "steps_per_period": n}
        elif isinstance(self.inner, RK4):
            inner = self.inner.record_at(fs)
        else:
            inner = self.inner.record()
        return {
            "solver": "sampled",
            "rate_Hz": self.rate,
            "delay_samples": self.delay,
            "inner": inner,
            "periods_per_call": self.periods_per_call,
        }

    def check_system(self, system: System) -> None:
        holds = set(hold_blocks(system))
        if not holds:
            raise InputError(
                "system", "has no SampleHold block: a sampled run needs the commands to pass through holds"
            )
        check_holds(system, holds)
        try:
            _ = system.ode_dae  # builds and checks the ODE form
        except InputError:
            raise InputError(
                "solver",
                "a sampled run integrates the ODE form (algebraic variables eliminated), but this system's "
                "algebraic equations are nonlinear in z; no sampled backend can run it",
            ) from None

    def check_setup(self, setup: RunSetup) -> None:
        self.outputs_per_period(setup)
        if isinstance(self.inner, RK4) and self.inner.dense_output:
            external = SampledLayout(setup.system).iu_ext
            if external:
                names = ", ".join(setup.system.u_names[i] for i in external)
                raise InputError(
                    "inner.dense_output",
                    f"needs a sampled run without external inputs (they are held per output sample, which a "
                    f"step may straddle); this run has {names}: leave dense_output off",
                )

    def outputs_per_period(self, setup: RunSetup) -> int:
        """Output samples per control period (checked: a whole number, at most :data:`MAX_OUTPUTS_PER_PERIOD`,
        and a whole number of periods in the run)."""
        fs = setup.fs
        m = fs / self.rate
        if abs(m - round(m)) > 1e-9 or round(m) < 1:
            raise InputError(
                "fs",
                f"output rate {fs!r} Hz must be a whole multiple of the control rate {self.rate!r} Hz (ratio {m:g})",
            )
        m = int(round(m))
        if m > MAX_OUTPUTS_PER_PERIOD:
            raise InputError(
                "fs",
                f"output rate {fs!r} Hz gives {m} output samples per control period; at most "
                f"{MAX_OUTPUTS_PER_PERIOD} are supported (the period function is built per output sample): "
                f"use fs <= {MAX_OUTPUTS_PER_PERIOD * self.rate:g} Hz",
            )
        if (setup.n_out - 1) % m:
            raise InputError(
                "t_end", f"must be a whole number of control periods (1/{self.rate:g} s), got {setup.t_end!r} s"
            )
        return m

    def run(self, setup: RunSetup, rec: Recorder, progress) -> dict:
        lay = SampledLayout(setup.system)
        m = self.outputs_per_period(setup)
        if isinstance(self.inner, RK4):
            return _run_compiled(self, lay, setup, rec, m, progress)
        return _run_reference(self, lay, setup, rec, m, progress)


def check_holds(system: System, holds: set[str]) -> None:
    """Every signal from the digital side (a digital block's output, a hold's ``sampled``) to a continuous block
    passes through a hold; otherwise the plant would see the controller's algebra change within a period.

    Raises
    ------
    InputError
        Naming the connection that bypasses the holds.
    """
    digital = set(system.digital_blocks)
    external = set(system.u_names)
    for owner, block in system.blocks.items():
        if owner in digital or owner in holds:
            continue
        for port in block.inputs():
            sink = f"{owner}.{port.name}"
            if sink in external:
                continue
            for src in system.signal_sources(sink):
                src_owner, src_port = src.rsplit(".", 1)
                if src_owner in digital or (src_owner in holds and src_port == "sampled"):
                    raise InputError(
                        f"{src} -> {sink}",
                        f"a digital signal drives the continuous block '{owner}' without a hold; put a "
                        "SampleHold between them (workbench.control.sample_hold.hold_connections) or mark "
                        f"'{owner}' digital",
                    )


def hold_blocks(system: System) -> list[str]:
    """Names of the system's sample-and-hold blocks, in system order."""
    return [n for n, b in system.blocks.items() if getattr(b, "is_sample_hold", False)]


class SampledLayout:
    """Where the digital states, the holds and the external inputs sit in a system's vectors."""

    def __init__(self, system: System):
        self.holds = hold_blocks(system)
        self.iu_hold = [system.index("u", f"{h}.held") for h in self.holds]
        self.iy_cmd = [system.index("y", f"{h}.sampled") for h in self.holds]
        digital = set(system.digital_blocks)
        self.ix_digital = [i for i, owner in enumerate(system.x_owners) if owner in digital]
        self.iu_ext = [i for i in range(len(system.u_names)) if i not in self.iu_hold]
        mask = np.ones(len(system.x_names))
        mask[self.ix_digital] = 0.0
        self.mask = mask

    def u_full(self, u_ext, held):
        """The system's input vector from the external inputs and the held commands (MX)."""
        parts: list = [None] * (len(self.iu_ext) + len(self.iu_hold))
        for k, i in enumerate(self.iu_ext):
            parts[i] = u_ext[k]
        for k, i in enumerate(self.iu_hold):
            parts[i] = held[k]
        return ca.vertcat(*parts) if parts else ca.MX(0, 1)


def sampled_functions(system: System, lay: SampledLayout, y_index=None) -> list[ca.Function]:
    """``ode(t, x, p, u)`` (scaled, z eliminated), the outputs ``y(t, x, p, u)`` (``y_index``, None: all)
    and the holds' commands ``cmd(t, x, p, u)``, as expanded functions."""
    return ode_functions(system, y_index, lay.iy_cmd)


def plant_rhs(rhs: ca.Function, lay: SampledLayout) -> ca.Function:
    """``rhs(t, x, p, u)`` with the digital states' rows zero.

    Between samples the controller's states are frozen (their rows masked), so the plant's RK4
    stages need not compute their derivatives: the zero rows drop those operations (in the
    start-up the current references' table look-ups and the controllers' algebra, 1,914 → 1,748
    operations) from the four stages of every step. The controller's own step at the sample
    uses the full right-hand side. An expanded (SX) ``rhs`` is masked as it is, without a second
    expansion; otherwise the mask multiplies its call."""
    mask = ca.DM(lay.mask)
    args: list = rhs.sx_in() if rhs.is_a("SXFunction") else rhs.mx_in()
    return ca.Function("rhs_plant", args, [rhs.call(args)[0] * mask], rhs.name_in(), rhs.name_out())


@dataclass(frozen=True)
class PeriodStart:
    """What both period functions build first: the expanded functions, the period's arguments and the
    sample at t_k (the commands and the controller's Euler step, with the currently applied holds)."""

    f: ca.Function
    y: ca.Function
    f_plant: ca.Function
    X: ca.MX
    Pend: ca.MX
    Tk: ca.MX
    P: ca.MX
    Uext: ca.MX
    mask: ca.DM
    cmd: ca.MX
    f0: ca.MX
    x_step: ca.MX
    held: ca.MX
    """The holds' values over the period: the pending ones (delay 1) or the new commands at once (delay 0)."""


def period_start(
    system: System, lay: SampledLayout, Ts: float, m: int, delay: int, y_index: list[int] | None
) -> PeriodStart:
    """The shared beginning of :func:`period_function` and :func:`dense_period_function`."""
    f, y, commands = sampled_functions(system, lay, y_index)
    f_plant = plant_rhs(f, lay)
    nx, nh, ne, npar = len(system.x_names), len(lay.holds), len(lay.iu_ext), len(system.p_names)
    X, Pend, Tk, P = ca.MX.sym("x", nx), ca.MX.sym("pending", nh), ca.MX.sym("t_k"), ca.MX.sym("p", npar)
    Uext = ca.MX.sym("U_ext", external_rows(ne), m)
    mask = ca.DM(lay.mask)
    u0 = lay.u_full(Uext[:, 0] if ne else [], Pend)
    cmd = commands(Tk, X, P, u0)
    f0 = f(Tk, X, P, u0)
    x_step = X + Ts * (1 - mask) * f0
    held = Pend if delay == 1 else cmd
    return PeriodStart(f, y, f_plant, X, Pend, Tk, P, Uext, mask, cmd, f0, x_step, held)


def fused_outputs(f_plant: ca.Function, y: ca.Function) -> ca.Function | None:
    """``(t, x, p, u) -> (f_plant, y)`` as one CSE'd function, where both are expanded (SX): at an output
    instant inside a period the outputs and the next step's first stage share their work. None otherwise."""
    if not (f_plant.is_a("SXFunction") and y.is_a("SXFunction")):
        return None
    args = f_plant.sx_in()
    return ca.Function("f_and_y", args, [*f_plant.call(args), *y.call(args)], {"cse": True})


def period_result(s: PeriodStart, x_next, xs: list, ys: list) -> ca.Function:
    """The period function ``(x, pending, t_k, p, U_ext) -> (x_next, pending_next, X, Y)`` of what was built."""
    return ca.Function(
        "control_period",
        [s.X, s.Pend, s.Tk, s.P, s.Uext],
        [x_next, s.cmd, ca.horzcat(*xs), ca.horzcat(*ys)],
        ["x", "pending", "t_k", "p", "U_ext"],
        ["x_next", "pending_next", "X", "Y"],
    )


def period_function(
    system: System, lay: SampledLayout, Ts: float, m: int, substeps: int, delay: int, y_index: list[int] | None = None
) -> ca.Function:
    """One control period: ``(x, pending, t_k, p, U_ext) -> (x_next, pending_next, X, Y)``.

    ``U_ext`` holds the external inputs over the period's m output samples
    (n_ext × m); ``X``, ``Y`` are the scaled states and the outputs
    (``y_index`` of them, default all) at the m output times
    t_k + (1..m) T_s / m.
    """
    s = period_start(system, lay, Ts, m, delay, y_index)
    ne, Tk, P, Uext, mask = len(lay.iu_ext), s.Tk, s.P, s.Uext, s.mask
    dt = Ts / m
    h = dt / substeps
    xs, ys, xk = [], [], s.X
    # Where nothing changes between an output instant and the next step (no external inputs, inside a
    # period), the outputs and the next step's first stage k1 = f(t, x) are one CSE'd function, and at
    # the period's start (delay 1) the controller's f(t_k, x, u0) is the first step's k1.
    fy = fused_outputs(s.f_plant, s.y) if ne == 0 and delay == 1 else None
    k1 = mask * s.f0 if fy is not None else None
    for j in range(m):
        uj = lay.u_full(Uext[:, j] if ne else [], s.held)
        xk = rk4_steps(s.f_plant, Tk + j * dt, xk, P, uj, h, substeps, k1=k1)
        if j == m - 1:
            xk = mask * xk + (1 - mask) * s.x_step  # the controller's states take their step at the period's end
            ys.append(s.y(Tk + (j + 1) * dt, xk, P, uj))
        elif fy is not None:
            k1, yj = fy(Tk + (j + 1) * dt, xk, P, uj)
            ys.append(yj)
        else:
            ys.append(s.y(Tk + (j + 1) * dt, xk, P, uj))
        xs.append(xk)
    return period_result(s, xk, xs, ys)


def dense_period_function(
    system: System, lay: SampledLayout, Ts: float, m: int, steps: int, delay: int, y_index: list[int] | None = None
) -> ca.Function:
    """One control period as :func:`period_function`, with ``steps`` RK4 steps of h = T_s / steps over the
    period and the m outputs at their instants t_k + (1..m) T_s / m from the steps' continuous extension
    (:func:`~workbench.solvers.fixed_step.rk4_dense`), so the step need not divide the output interval.

    An output instant at a step's end takes that step's state (and, inside the period, its outputs share
    the next step's first stage); the last one is the period's end, where the controller's states take
    their step. Needs a system without external inputs (they are held per output sample, which a step
    may straddle): :meth:`Sampled.check_setup` refuses it before the run.
    """
    if lay.iu_ext:
        raise InputError("inner.dense_output", "needs a sampled run without external inputs")
    s = period_start(system, lay, Ts, m, delay, y_index)
    Tk, P, mask, y = s.Tk, s.P, s.mask, s.y
    u = lay.u_full([], s.held)
    h = Ts / steps

    def g(t, xx):
        return s.f_plant(t, xx, P, u)

    fy = fused_outputs(s.f_plant, y)
    # with delay 1 the plant sees the holds' current values, as the controller's f(t_k) did: its first stage
    k1 = mask * s.f0 if delay == 1 else g(Tk, s.X)
    xs: list = [None] * m
    ys: list = [None] * m
    x = s.X
    for i in range(steps):
        x_next, stages = rk4_stages(g, Tk + i * h, x, h, k1)
        k1 = None
        for j in range(m):
            at = (j + 1) * steps  # output j's instant in units of T_s / (m steps); step i spans (i m, (i + 1) m]
            if not i * m < at <= (i + 1) * m:
                continue
            t_j = Tk + (j + 1) * (Ts / m)
            if j == m - 1:
                xs[j] = mask * x_next + (1 - mask) * s.x_step  # the controller's states step at the period's end
                ys[j] = y(t_j, xs[j], P, u)
            elif at == (i + 1) * m:
                xs[j] = x_next
                if fy is not None:
                    k1, ys[j] = fy(t_j, x_next, P, u)
                else:
                    ys[j] = y(t_j, x_next, P, u)
            else:
                xs[j] = rk4_dense(x, h, stages, (at - i * m) / m)
                ys[j] = y(t_j, xs[j], P, u)
        if k1 is None and i + 1 < steps:
            k1 = g(Tk + (i + 1) * h, x_next)
        x = x_next
    return period_result(s, xs[-1], xs, ys)


def external_rows(n: int) -> int:
    """Rows of the external-input argument of a compiled run: at least one (CasADi's mapaccum over an empty
    0 × m argument is some 30 times slower to build; the padding row is unused)."""
    return max(n, 1)


def _initial(setup: RunSetup, lay: SampledLayout) -> np.ndarray:
    """The holds' start values: their input values of the first interval (the recorder's first sample used them)."""
    return setup.first_input()[lay.iu_hold].copy()


def _run_compiled(opts: Sampled, lay: SampledLayout, setup: RunSetup, rec: Recorder, m: int, progress) -> dict:
    system, p = setup.system, setup.p
    fs, Ts = setup.fs, 1.0 / opts.rate
    inner = opts.inner
    assert isinstance(inner, RK4)
    dense = inner.dense_output
    sub = inner.steps_per_period(Ts) if dense else inner.steps_per_sample(fs)  # steps per period, resp. per sample
    steps = (setup.n_out - 1) // m * sub if dense else (setup.n_out - 1) * sub
    npc, y_index = opts.periods_per_call, tuple(setup.y_index)
    key = (
        "sampled",
        tuple(lay.ix_digital),
        tuple(lay.holds),
        Ts,
        m,
        sub,
        dense,
        inner.compile,
        opts.delay,
        npc,
        y_index,
    )

    def build():
        if dense:
            period = dense_period_function(system, lay, Ts, m, sub, opts.delay, list(y_index))
        else:
            period = period_function(system, lay, Ts, m, sub, opts.delay, list(y_index))
        acc = period.mapaccum("control_periods", npc, 2)  # the virtual machine's form; compiled: a loop in C
        nx, nh, npar, ne = len(system.x_names), len(lay.holds), len(system.p_names), external_rows(len(lay.iu_ext))
        X0, P0 = ca.MX.sym("x0", nx), ca.MX.sym("pending0", nh)
        Tk, P, Uc = ca.MX.sym("t_k", 1, npc), ca.MX.sym("p", npar), ca.MX.sym("U", ne, m * npc)
        xn, pn, Xs, Ys = acc(X0, P0, Tk, P, Uc)
        # mapaccum returns the accumulated outputs of every period; keep the last
        run = ca.Function("sampled_run", [X0, P0, Tk, P, Uc], [xn[:, -1], pn[:, -1], Xs, Ys])
        # the states and the outputs (outputs 2, 3) summed in C as they are written: their NaN checks
        return CompiledFunction(run, compile=inner.compile, accumulate=Accumulation(period, npc, 2, sums=(2, 3)))

    stepper = system.cached(key, build)
    pending = _initial(setup, lay)
    x = setup.x0
    n_periods = (setup.n_out - 1) // m
    ny = len(y_index)
    Xbuf = np.empty(len(x) * m * npc)
    Ybuf = np.empty((m * npc, ny))
    Uc = np.zeros((external_rows(len(lay.iu_ext)), m * npc), order="F")
    sums = np.zeros(2)
    k = 0
    while k < n_periods:
        n = min(npc, n_periods - k)
        cols = slice(1 + k * m, 1 + (k + n) * m)
        if len(lay.iu_ext):
            Uc[:, : n * m] = setup.inputs(cols.start, cols.stop)[lay.iu_ext]
            Uc[:, n * m :] = Uc[:, [n * m - 1]]
        tk = setup.time(k * m) + Ts * np.arange(npc)
        xn, pn = np.empty(len(x)), np.empty(len(pending))
        # sums of the call's states and outputs (the padded periods of a last call included): a NaN or an
        # infinity anywhere makes them non-finite, and only then are the values themselves looked at
        stepper.call_summed(x, pending, tk, p, Uc, out=[xn, pn, Xbuf, Ybuf], sums=sums)
        Xc = Xbuf.reshape((len(x), -1), order="F")[:, : n * m]
        bad = None if np.isfinite(sums[0]) else ~np.all(np.isfinite(Xc), axis=0)
        good = n * m if bad is None or not bad.any() else int(np.argmax(bad))
        rec.write(cols.start, Ybuf[:good], finite=bool(np.isfinite(sums[1])))
        if good < n * m:
            kept = cols.start + good
            raise RunFailure(f"sampled RK4 run produced non-finite states at t = {setup.time(kept):.6g} s", kept)
        x, pending = xn, pn  # (after a last, partly padded call these are not used)
        k += n
        if progress is not None:
            progress(setup.time(k * m), setup.t_end)
    return {
        "control_periods": n_periods,
        "steps": steps,
        "rhs_evaluations": 4 * steps,
        "integrator_calls": -(-n_periods // npc),
        "compiled": stepper.compiled,
    }


def _run_reference(opts: Sampled, lay: SampledLayout, setup: RunSetup, rec: Recorder, m: int, progress) -> dict:
    """The slow reference: one adaptive integrator call per control period, in Python."""
    system, p = setup.system, setup.p
    Ts, inner = 1.0 / opts.rate, opts.inner
    assert isinstance(inner, AdaptiveOptions)
    f_ode, y_fun, cmd_fun = sampled_functions(system, lay, setup.y_index)
    t, xs, ps, us = system.t, system.x, system.p, system.u
    t_off = ca.MX.sym("t_offset")
    ode = ca.DM(lay.mask) * f_ode(t + t_off, xs, ps, us)
    integ = integrator(
        "period",
        inner,
        {"t": t, "x": xs, "p": ca.vertcat(ps, t_off), "u": us, "ode": ode},
        (Ts / m) * np.arange(1, m + 1),
    )
    y_map = y_fun.map(m)
    pending = _initial(setup, lay)
    x = setup.x0
    n_periods = (setup.n_out - 1) // m
    steps = rhs = 0
    for k in range(n_periods):
        tk = setup.time(k * m)
        cols = slice(1 + k * m, 1 + (k + 1) * m)
        U = setup.inputs(cols.start, cols.stop)
        u0 = U[:, 0].copy()
        u0[lay.iu_hold] = pending
        cmd = np.asarray(cmd_fun(tk, x, p, u0)).ravel()
        x_digital = x + Ts * (1 - lay.mask) * np.asarray(f_ode(tk, x, p, u0)).ravel()
        held = pending if opts.delay == 1 else cmd
        Uk = U.copy()
        Uk[lay.iu_hold] = held[:, None]
        try:
            X = np.asarray(integ(x0=x, p=np.concatenate([p, [tk]]), u=Uk)["xf"])
        except RuntimeError as e:
            raise RunFailure(
                f"reference loop ({inner.name}) failed in the control period starting at t = {tk:.6g} s",
                cols.start,
                str(e),
            ) from e
        st = integ.stats()
        steps += st.get("nsteps", 0)
        rhs += st.get("nfevals", 0)
        X[:, -1] = lay.mask * X[:, -1] + (1 - lay.mask) * x_digital
        rec.write(cols.start, np.asarray(y_map(setup.times(cols.start, cols.stop)[None, :], X, p, Uk)).T)
        x, pending = X[:, -1], cmd
        if progress is not None:
            progress(setup.time(cols.stop - 1), setup.t_end)
    return {"control_periods": n_periods, "integrator_calls": n_periods, "steps": steps, "rhs_evaluations": rhs}
