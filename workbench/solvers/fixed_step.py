"""Compiled fixed-step Runge–Kutta over chunks of output samples (backend ``"rk4"``).

A drivetrain's steps are set by accuracy, not stability (explicit RK4 is
stable up to h ω ≈ 2.8 for its highest mode), and a compiled fixed-step
integrator beats the adaptive solvers by avoiding their per-step overhead.
This backend builds, for a :class:`~workbench.system.System`:

* one classical RK4 step of the ODE (the algebraic variables eliminated, see
  :attr:`System.ode_dae`), repeated per output sample so that the step stays
  below ``max_step`` (h = 1 / (fs · steps)), the inputs ``u`` held per sample
  as in every run;
* accumulated over a chunk of output samples (``mapaccum``) together with
  the recorded outputs at every sample;
* generated to C, compiled and called on numpy buffers
  (:class:`~workbench.codegen.CompiledFunction`), so nothing is copied.

It is an explicit method: it does not check its own error. Use it where a
tight-tolerance adaptive run (IDAS) has shown the step to be fine enough.
Non-finite states stop the run; the samples before are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.codegen import CompiledFunction
from workbench.errors import InputError
from workbench.solvers.base import BackendOptions, RunSetup, evaluate_without_states, positive, whole
from workbench.solvers.recording import Recorder, RunFailure
from workbench.system import System


@dataclass(frozen=True)
class RK4(BackendOptions):
    """Settings of the compiled fixed-step RK4 backend.

    Attributes
    ----------
    max_step : float
        Largest RK4 step h, s; each output sample gets the fewest whole
        steps that keep h <= max_step (``inf``: one step per output sample).
    substeps : int, optional
        RK4 steps per output sample, overriding ``max_step``.
    chunk : int
        Output samples per compiled call.
    compile : bool
        Generate and compile C (False: CasADi's virtual machine, for checks).
    dense_output : bool
        Inside a sampled run only (``Sampled(inner=RK4(..., dense_output=True))``): the steps are set per
        control period (the fewest whole steps with h <= ``max_step``), not per output sample, and the
        outputs between steps come from each step's continuous extension (third order,
        :func:`rk4_dense`). An approximation beside the steps' own: measure its error against a tight
        reference (docs/performance.md does for the start-up). Not with ``substeps``; refused by the
        continuous ``rk4`` backend and in sampled runs with external inputs.
    """

    name = "rk4"
    max_step: float = math.inf
    substeps: int | None = None
    chunk: int = 8000
    compile: bool = True
    dense_output: bool = False

    def __post_init__(self):
        positive("max_step", self.max_step, allow_inf=True)
        if self.substeps is not None:
            whole("substeps", self.substeps)
        whole("chunk", self.chunk)
        if not isinstance(self.dense_output, bool):
            raise InputError("dense_output", f"expected True or False, got {self.dense_output!r}")
        if self.dense_output and self.substeps is not None:
            raise InputError(
                "substeps",
                "does not apply with dense_output (its steps are per control period, not per output sample); "
                "set max_step instead",
            )

    def steps_per_period(self, Ts: float) -> int:
        """RK4 steps per control period of ``Ts`` s with ``dense_output``: the fewest with h <= max_step."""
        if not math.isfinite(self.max_step):
            return 1
        return max(1, math.ceil(Ts / self.max_step - 1e-9))

    def check_setup(self, setup: RunSetup) -> None:
        if self.dense_output:
            raise InputError(
                "dense_output",
                "applies inside a sampled run only (Sampled(inner=RK4(..., dense_output=True))); the rk4 "
                "backend steps per output sample: set max_step or substeps",
            )

    def steps_per_sample(self, fs: float) -> int:
        """RK4 steps per output sample at the output rate ``fs`` (Hz)."""
        if self.substeps is not None:
            return int(self.substeps)
        if not math.isfinite(self.max_step):
            return 1
        return max(1, math.ceil(1.0 / (fs * self.max_step) - 1e-9))

    def record_at(self, fs: float) -> dict:
        """The settings as stored in a result's metadata, with the step h (s) at the output rate ``fs``."""
        n = self.steps_per_sample(fs)
        return self.record() | {"step_s": 1.0 / (fs * n), "steps_per_sample": n}

    def run(self, setup: RunSetup, rec: Recorder, progress) -> dict:
        return _run(self, setup, rec, progress)


def rk4_steps(f: ca.Function, t0, x, p, u, h: float, n: int, mask=None, k1=None):
    """``n`` classical RK4 steps of ``dx/dt = mask · f(t, x, p, u)`` from (t0, x), step h (s), u held.

    ``mask`` (0/1 per state, optional) freezes states, e.g. a digital
    controller's between its samples. ``k1`` (optional): f(t0, x, p, u), already
    evaluated by the caller (unmasked), for the first step.
    """

    def g(t, xx):
        return f(t, xx, p, u) if mask is None else mask * f(t, xx, p, u)

    first = k1
    for i in range(n):
        ti = t0 + i * h
        k1 = g(ti, x) if i or first is None else (first if mask is None else mask * first)
        x, _ = rk4_stages(g, ti, x, h, k1)
    return x


def rk4_stages(g, t, x, h: float, k1):
    """One classical RK4 step of ``dx/dt = g(t, x)`` from (t, x) with its first stage ``k1`` = g(t, x) given;
    returns the new state and the four stages (k1, k2, k3, k4), for :func:`rk4_dense`."""
    k2 = g(t + h / 2, x + h / 2 * k1)
    k3 = g(t + h / 2, x + h / 2 * k2)
    k4 = g(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), (k1, k2, k3, k4)


def rk4_dense(x, h: float, stages, theta: float):
    """The state at t + θ h (0 < θ < 1) inside an RK4 step from (t, x), by the step's own continuous
    extension (Hairer, Nørsett & Wanner, Solving ODEs I, II.6: third order, no further evaluation):
    x + h (b1 k1 + b2 (k2 + k3) + b4 k4), b1 = θ − 3θ²/2 + 2θ³/3, b2 = θ² − 2θ³/3, b4 = −θ²/2 + 2θ³/3
    (at θ = 1 the step's weights 1/6, 1/3, 1/6)."""
    k1, k2, k3, k4 = stages
    b1 = theta - 1.5 * theta**2 + 2.0 / 3.0 * theta**3
    b2 = theta**2 - 2.0 / 3.0 * theta**3
    b4 = -0.5 * theta**2 + 2.0 / 3.0 * theta**3
    return x + h * (b1 * k1 + b2 * (k2 + k3) + b4 * k4)


def expanded(f: ca.Function) -> ca.Function:
    """``f`` expanded to SX where possible (faster to evaluate and to generate), else as it is.

    With common subexpressions merged: the assembly substitutes each signal definition on its own,
    so an expression used by several outputs (a mesh force in the carrier torque, the bearing
    forces, the per-mesh torques) is copied into each; the start-up's 108 recorded outputs take
    1,832 instead of 9,252 operations (docs/performance.md)."""
    try:
        return f.expand(f.name(), {"cse": True})
    except RuntimeError:
        return f


def ode_functions(system: System, *y_indices) -> list[ca.Function]:
    """``rhs(t, x, p, u)`` (scaled, z eliminated) and, per index list in ``y_indices``, the outputs
    ``y(t, x, p, u)`` of those indices (None: all), each expanded to SX where possible.

    Selecting the outputs before expanding leaves out every operation that only
    unrecorded outputs need (the generated code is that much shorter and faster).
    """
    dae = system.ode_dae
    t, x, p, u = system.t, system.x, system.p, system.u
    z = (
        ca.Function("z_of_x", [t, x, p, u], [dae["z_of_x"]])(t, x, p, u)
        if "z_of_x" in dae
        else ca.DM.zeros(system.z.shape)
    )
    y_all = system.output_function(t, x, z, p, u)
    out = [expanded(ca.Function("rhs", [t, x, p, u], [dae["ode"]]))]
    for k, idx in enumerate(y_indices):
        full = idx is None or list(idx) == list(range(system.y.numel()))
        out.append(expanded(ca.Function(f"y{k}", [t, x, p, u], [y_all if full else y_all[list(idx)]])))
    return out


def rk4_chunk_function(system: System, dt: float, substeps: int, n: int, y_index=None) -> ca.Function:
    """``(x0, t0, p, U) -> (X, Y)``: n output samples of ``substeps`` RK4 steps each.

    ``x0`` scaled states (nx), ``t0`` the start time (s), ``p`` parameters,
    ``U`` inputs (nu × n, column k held on (t_k−1, t_k]); ``X`` the scaled
    states at t0 + dt·(1..n) (nx × n), ``Y`` the recorded outputs there (ny × n).
    """
    f, y_point = ode_functions(system, y_index)
    x, p, u = system.x, system.p, system.u
    nu = u.numel()
    X, T0, P, Uk = (ca.MX.sym(n_, s_) for n_, s_ in (("x", x.numel()), ("t0", 1), ("p", p.numel()), ("u", max(nu, 1))))
    step = ca.Function("rk4_sample", [X, T0, P, Uk], [rk4_steps(f, T0, X, P, Uk[:nu], dt / substeps, substeps)])
    acc = step.mapaccum("rk4_chunk", n)
    y_map = y_point.map(n)
    x0, t0, P0 = ca.MX.sym("x0", x.numel()), ca.MX.sym("t0"), ca.MX.sym("p", p.numel())
    U = ca.MX.sym("U", max(nu, 1), n)  # at least one row: mapaccum over an empty argument builds slowly
    t_start = t0 + dt * ca.DM(np.arange(n)).T  # start of each sample interval
    Xs = acc(x0, t_start, P0, U)
    Ys = y_map(t_start + dt, Xs, P0, U[:nu, :])
    return ca.Function("rk4_run", [x0, t0, P0, U], [Xs, Ys], ["x0", "t0", "p", "U"], ["X", "Y"])


def _run(opts: RK4, setup: RunSetup, rec: Recorder, progress) -> dict:
    if not setup.system.x.numel():
        return evaluate_without_states(setup, rec)
    system, p = setup.system, setup.p
    fs = setup.fs
    sub = opts.steps_per_sample(fs)
    y_index = tuple(setup.y_index)
    key = ("rk4", setup.dt, sub, opts.chunk, opts.compile, y_index)
    runner = system.cached(
        key,
        lambda: CompiledFunction(rk4_chunk_function(system, setup.dt, sub, opts.chunk, y_index), compile=opts.compile),
    )
    n_out, n = setup.n_out, opts.chunk
    nx, ny = len(system.x_names), len(y_index)
    nu = len(system.u_names)
    Xbuf, Ybuf = np.empty(nx * n), np.empty((n, ny))
    Uchunk = np.zeros((max(nu, 1), n), order="F")
    x = setup.x0
    k = 1
    while k < n_out:
        m = min(n, n_out - k)
        if nu:
            Uchunk[:, :m] = setup.inputs(k, k + m)
            Uchunk[:, m:] = Uchunk[:, [m - 1]]
        target = rec.buffer(k, m)
        direct = m == n and target.flags.c_contiguous  # a block of rows is one chunk's (ny × n) column-major
        runner(x, setup.time(k - 1), p, Uchunk, out=[Xbuf, target if direct else Ybuf])
        if not direct:
            target[...] = Ybuf[:m]
        X = Xbuf.reshape((nx, n), order="F")[:, :m]
        bad = ~np.all(np.isfinite(X), axis=0)
        if bad.any():
            kept = k + int(np.argmax(bad))
            rec.commit(k, kept - k)
            raise RunFailure(
                f"fixed-step RK4 produced non-finite states at t = {setup.time(kept):.6g} s "
                f"(step h = {1 / (fs * sub):.3g} s too large, or the model diverges)",
                kept,
            )
        rec.commit(k, m)
        x = X[:, -1].copy()
        k += m
        if progress is not None:
            progress(setup.time(k - 1), setup.t_end)
    return {
        "integrator_calls": -(-(n_out - 1) // n),
        "steps": (n_out - 1) * sub,
        "rhs_evaluations": 4 * (n_out - 1) * sub,
        "compiled": runner.compiled,
    }
