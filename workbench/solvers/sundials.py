"""Adaptive backends: SUNDIALS IDAS (the DAE) and CVODES (the ODE with the algebraic variables eliminated).

How a run goes:

* The run is split into chunks of output samples. One CasADi integrator with
  an output grid is built per chunk length and reused for every chunk (the
  time offset of the chunk is an extra parameter), so building costs nothing
  per chunk and progress can be reported between chunks.
* External inputs ``u`` are piecewise constant between output times (the
  integrator's ``u`` grid, so the hold costs no restart).
* Outputs are evaluated per chunk by the (recorded part of the) output
  function mapped over the chunk.

:func:`integrator` is the one place where a CasADi integrator is made from
these options; the sampled-data reference loop and the identification NLP
use it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.errors import InputError
from workbench.solvers.base import BackendOptions, RunSetup, evaluate_without_states, first_line, positive, whole
from workbench.solvers.recording import Recorder, RunFailure
from workbench.system import System


@dataclass(frozen=True)
class AdaptiveOptions(BackendOptions):
    """Settings of the adaptive SUNDIALS integrators.

    Attributes
    ----------
    rtol, atol : float
        Relative and absolute tolerances. They apply to the *scaled* states
        (value / declared scale), so ``atol`` is relative to each state's
        nominal magnitude.
    max_step : float
        Largest internal step, s (``inf``: no limit).
    chunk : int
        Output samples per integrator call (progress granularity). A call
        that fails is retried in shorter chunks down to one sample, so the
        result keeps every sample before the failure (``stats["chunk_retries"]``).
    max_num_steps : int
        Internal steps allowed between two output samples (SUNDIALS counts
        them per output interval).
    """

    rtol: float = 1e-6
    atol: float = 1e-7
    max_step: float = math.inf
    chunk: int = 4000
    max_num_steps: int = 200_000

    def __post_init__(self):
        positive("rtol", self.rtol)
        positive("atol", self.atol)
        positive("max_step", self.max_step, allow_inf=True)
        whole("chunk", self.chunk)
        whole("max_num_steps", self.max_num_steps)

    @property
    def ode_form(self) -> bool:
        return False

    def casadi_options(self) -> dict:
        """The integrator options CasADi takes."""
        opts = {"abstol": self.atol, "reltol": self.rtol, "max_num_steps": int(self.max_num_steps)}
        # a failing step re-evaluates the right-hand side many times; its NaN/inf warnings (thousands of
        # lines) are not printed: the failure itself reaches the user as a SolverError with the solver's verdict
        opts["show_eval_warnings"] = False
        if math.isfinite(self.max_step):
            opts["max_step_size"] = self.max_step
        return opts

    def run(self, setup: RunSetup, rec: Recorder, progress) -> dict:
        return _run(self, setup, rec, progress)


@dataclass(frozen=True)
class IDAS(AdaptiveOptions):
    """SUNDIALS IDAS on the DAE (BDF, variable order and step); the default backend."""

    name = "idas"


@dataclass(frozen=True)
class CVODES(AdaptiveOptions):
    """SUNDIALS CVODES (BDF) on the ODE: the algebraic variables are eliminated (:attr:`System.ode_dae`)."""

    name = "cvodes"

    @property
    def ode_form(self) -> bool:
        return True


def integrator(
    name: str, options: AdaptiveOptions, dae: dict, grid, *, calc_ic: bool | None = None, **extra
) -> ca.Function:
    """A CasADi integrator over the output ``grid`` (s, from 0) with the backend's settings.

    ``dae`` is a CasADi DAE dict (with ``z``/``alg`` for IDAS); ``calc_ic``
    (IDAS only, default on) makes IDAS compute consistent algebraic start
    values; ``extra`` are further CasADi options.
    """
    opts = options.casadi_options() | dict(extra)
    if options.name == "idas":
        opts["calc_ic"] = True if calc_ic is None else calc_ic
    elif calc_ic is not None:
        raise InputError("calc_ic", f"applies to IDAS only, not to {options.name}")
    return ca.integrator(name, options.name, dae, 0.0, np.asarray(grid, float), opts)


class ChunkRunner:
    """Integrators (one per chunk length) and mapped output functions for one system and one option set."""

    def __init__(self, system: System, opts: AdaptiveOptions):
        self.system, self.opts = system, opts
        self._integrators: dict = {}
        self._maps: dict = {}
        self._last: ca.Function | None = None
        t_off = ca.MX.sym("t_offset")
        dae = system.ode_dae if opts.ode_form else system.dae
        t = system.t
        self._dae = {
            k: (ca.substitute(v, t, t + t_off) if k in ("ode", "alg") else v) for k, v in dae.items() if k != "z_of_x"
        }
        self._dae["p"] = ca.vertcat(system.p, t_off)
        self._z_of_x: ca.Function | None = None
        if opts.ode_form and system.z.numel():
            self._z_of_x = ca.Function("z_of_x", [t, system.x, system.p, system.u], [dae["z_of_x"]])

    def _integrator(self, n: int, dt: float) -> ca.Function:
        key = (n, dt)
        if key not in self._integrators:
            self._integrators[key] = integrator(f"sim_{n}", self.opts, self._dae, dt * np.arange(1, n + 1))
        return self._integrators[key]

    def step(self, n, x, z, p, t0, U, dt):
        """Integrate one chunk of ``n`` samples from ``t0``; returns scaled (xf, zf), each (·, n)."""
        F = self._integrator(n, dt)
        self._last = F
        args = {"x0": x, "p": np.concatenate([p, [t0]]), "u": U}
        if not self.opts.ode_form and self.system.z.numel():
            args["z0"] = z
        r = F(**args)
        xf = np.asarray(r["xf"])
        if self._z_of_x is not None:  # ODE form: algebraic variables from the states
            tk = t0 + dt * np.arange(1, n + 1)
            zf = np.asarray(self._mapped(self._z_of_x, n)(tk[None, :], xf, p, U))
        elif self.system.z.numel():
            zf = np.asarray(r["zf"])
        else:
            zf = np.zeros((0, n))
        return xf, zf

    def outputs(self, n, tk, xf, zf, p, U, y_index: tuple[int, ...]):
        """The recorded outputs over one chunk, shape (n, len(y_index))."""
        f = self._output_function(y_index)
        return np.asarray(self._mapped(f, n)(tk[None, :], xf, zf, p, U)).T

    def _output_function(self, y_index: tuple[int, ...]) -> ca.Function:
        key = ("y", y_index)
        if key not in self._maps:
            s = self.system
            y = s.y if len(y_index) == s.y.numel() else s.y[list(y_index)]
            f = ca.Function("outputs", [s.t, s.x, s.z, s.p, s.u], [y])
            # Expanded to SX the output function evaluates about twice as fast on a
            # mapped chunk; MX stays where expansion is not possible.
            try:
                f = f.expand(f.name(), {"cse": True})  # merged subexpressions (docs/performance.md)
            except RuntimeError:
                pass
            self._maps[key] = f
        return self._maps[key]

    def _mapped(self, f: ca.Function, n: int) -> ca.Function:
        key = (f.name(), id(f), n)
        if key not in self._maps:
            self._maps[key] = f.map(n)
        return self._maps[key]

    def last_stats(self) -> dict:
        try:
            return self._last.stats() if self._last is not None else {}
        except RuntimeError:
            return {}


def _run(opts: AdaptiveOptions, setup: RunSetup, rec: Recorder, progress) -> dict:
    if not setup.system.x.numel():
        return evaluate_without_states(setup, rec)
    system, p = setup.system, setup.p
    key = ("sundials", opts.name, opts.rtol, opts.atol, opts.max_step, opts.max_num_steps)
    runner = system.cached(key, lambda: ChunkRunner(system, opts))
    dt, y_index = setup.dt, tuple(setup.y_index)
    x = setup.x0
    z = system.consistent_z(0.0, x, p, setup.first_input())
    stats = {"integrator_calls": 0, "steps": 0, "rhs_evaluations": 0, "chunk_retries": 0}
    k = 1  # next output sample to compute
    chunk = opts.chunk
    while k < setup.n_out:
        n = min(chunk, setup.n_out - k)
        t0 = setup.time(k - 1)
        Uk = setup.inputs(k, k + n)
        try:
            xf, zf = runner.step(n, x, z, p, t0, Uk, dt)
        except RuntimeError as e:
            if n > 1:  # retry in shorter chunks: keeps every sample up to the failing one
                chunk = max(1, n // 8)
                stats["chunk_retries"] += 1
                continue
            raise RunFailure(
                f"{opts.name.upper()} failed between t = {t0:.6g} s and {setup.time(k + n - 1):.6g} s: {first_line(e)}",
                k,
                str(e),
            ) from e
        rec.write(k, runner.outputs(n, setup.times(k, k + n), xf, zf, p, Uk, y_index))
        x, z = xf[:, -1], zf[:, -1]
        st = runner.last_stats()
        stats["integrator_calls"] += 1
        stats["steps"] += st.get("nsteps", 0)
        stats["rhs_evaluations"] += st.get("nfevals", 0)
        k += n
        if progress is not None:
            progress(setup.time(k - 1), setup.t_end)
    return stats
