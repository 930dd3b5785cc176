"""Identification of system parameters from a measured time series: a CasADi/IPOPT least-squares NLP.

Intended input
    A **real measured record**, e.g. the carrier reaction torque of a test
    bench during a free decay (or any run whose inputs are known), as CSV or
    HDF5. The demonstration in ``tests/linearize/test_identification.py`` uses a record
    made *by the workbench itself* with a known mesh damping factor D and
    Gaussian noise added, so that the fit can be checked against the truth;
    it is not a validation against measurement.

Records (:func:`load_record`)
    CSV with the header :meth:`workbench.results.Results.to_csv` writes
    (``t [s],name [unit],...``; first column the time in s), or an HDF5 file
    written by :meth:`workbench.results.Results.save` (a group as
    ``"file.h5::group"`` or ``group=``). The time axis must be strictly
    increasing and uniform, the values free of NaN.

Fit (:func:`fit_parameters`)
    Single shooting: one integrator over the record's own time grid, made by
    the run front's SUNDIALS backend (:func:`workbench.solvers.integrator`,
    options :class:`~workbench.solvers.CVODES` or :class:`~workbench.solvers.IDAS`),
    called with the fitted parameters θ as CasADi symbols. With CVODES
    (default) the ODE :attr:`System.ode_dae` is integrated together with its
    forward sensitivity states ``S = dx/dθ`` (``dS/dt = f_x S + f_θ``, built
    by CasADi's symbolic Jacobians), so one run gives the residual
    ``y_sim(t_k; θ) − y_meas(t_k)`` and its exact Jacobian J. With IDAS the
    DAE :attr:`System.dae` is integrated and CasADi differentiates the
    integrator call (slower; not exercised by the tests). The NLP::

        min_θ  ½ Σ_k (y_sim(t_k; θ) − y_meas(t_k))² / (N · rms(y_meas)²)     θ_low <= θ <= θ_high

    is solved by IPOPT with the Gauss–Newton Hessian Jᵀ J (passed as
    ``hess_lag``; gradient Jᵀ r as ``grad_f``). IPOPT's default tolerance
    here is ``tol = 1e-5`` on the scaled gradient: the gradient is only as
    accurate as the integration (rtol), and a tighter tol makes IPOPT stall
    in line searches on integration noise.

Tied parameters
    One fitted value may set several system parameters (e.g. the damping
    factor D of all meshes). In ``params`` the key is the *label* of the
    fitted value; the value is ``(initial, low, high)`` — the label is then
    the system parameter's qualified name — or ``(initial, low, high, names)``
    with ``names`` the list of qualified parameter names it sets. The
    ``tie`` argument (``{label: names}``) does the same for 3-tuples.

The record's sampling is the simulation's output grid: the first sample is
the initial state ``x0`` at ``t = record_t[0]``; inputs are held piecewise
constant between samples as in every run (:func:`workbench.solvers.input_matrix`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from workbench.errors import InputError, WorkbenchError, unknown_name
from workbench.solvers import CVODES, IDAS, AdaptiveOptions, input_matrix, integrator
from workbench.system import System

__all__ = ["FitError", "ParameterFit", "fit_parameters", "load_record", "check_time_axis"]


# ------------------------------------------------------------------ records
def check_time_axis(t, field: str = "t", rel_tol: float = 1e-6) -> float:
    """Check that ``t`` is finite, strictly increasing and uniform; return the step (s).

    Raises
    ------
    InputError
        ``field``, saying which sample breaks the rule.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise InputError(field, f"expected a 1-D time axis of at least 3 samples, got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        k = int(np.flatnonzero(~np.isfinite(t))[0])
        raise InputError(field, f"time axis holds NaN or infinite values (first at sample {k})")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InputError(
            field, f"time axis is not strictly increasing: t[{k + 1}] = {t[k + 1]!r} s <= t[{k}] = {t[k]!r} s"
        )
    step = (t[-1] - t[0]) / (t.size - 1)
    dev = np.max(np.abs(dt - step))
    if dev > rel_tol * step:
        k = int(np.argmax(np.abs(dt - step)))
        raise InputError(
            field,
            f"time axis is not uniform: step {dt[k]!r} s at sample {k} against the mean step {step!r} s "
            f"(tolerance {rel_tol:g} of the step); resample the record onto a uniform grid",
        )
    return float(step)


def _split_header(col: str) -> str:
    col = col.strip()
    if col.endswith("]") and "[" in col:
        return col[: col.rindex("[")].strip()
    return col


RESAMPLE_METHODS = ("linear",)
"""How :func:`load_record` puts a record with a non-uniform time axis onto a uniform grid."""


def load_record(
    path,
    channel: str,
    *,
    time_column: str = "t",
    group: str | None = None,
    unit: str | None = None,
    fs: float | None = None,
    method: str = "linear",
) -> tuple[np.ndarray, np.ndarray]:
    """Read one measured channel over time from CSV, HDF5, ASAM MDF4 or a MAT file.

    Parameters
    ----------
    path : str or Path
        ``.csv`` (header ``t [s],name [unit],...`` as written by
        :meth:`Results.to_csv`), an HDF5 file written by :meth:`Results.save` or
        streamed by a run (``.h5``/``.hdf5``; ``"file.h5::group"`` selects a
        group), an MDF file (``.mf4``/``.mdf``, e.g. from a test bench or
        :meth:`Results.to_mf4`; read with asammdf), or a MAT file (``.mat``:
        the workbench's own, or any with a time vector named ``time_column``
        and the channel as a vector variable; MATLAB names, dots written ``_``).
    channel : str
        Channel name without the unit, e.g. ``"carrier.torque"``.
    time_column : str
        Name of the time column of a CSV or the time variable of a MAT file
        (default ``"t"``, in s).
    group : str, optional
        HDF5 group (alternative to ``::group``).
    unit : str, optional
        The unit the caller expects (e.g. ``"N m"``, ``"kN m"``, ``"rpm"``): the
        record's own unit must have its dimension, and the values are converted
        to it. A record that gives no unit (a foreign MAT file) is then an error.
    fs : float, optional
        Resample to a uniform grid ``t0 + k / fs`` (Hz) by ``method``; without
        it a record whose time axis is not uniform is an error.
    method : str
        ``"linear"``: linear interpolation between the record's samples (no
        anti-alias filter: use it to remove jitter of a time axis, not to
        lower the rate).

    Returns
    -------
    (t, x) : ndarray, ndarray
        Time (s) and values, shape (n,).

    Raises
    ------
    InputError
        ``path`` for a missing or unreadable file; ``channel`` for an
        unknown channel (the valid ones are listed); ``unit`` for a unit of
        another dimension than the record's, or a record without a unit;
        ``t`` for a time axis that is not strictly increasing or (without
        ``fs``) not uniform; ``channel`` for NaN values.
    """
    if method not in RESAMPLE_METHODS:
        raise InputError("method", f"expected one of {', '.join(RESAMPLE_METHODS)}, got {method!r}")
    if fs is not None and not (isinstance(fs, (int, float)) and np.isfinite(fs) and fs > 0):
        raise InputError("fs", f"expected a sampling rate in Hz > 0, got {fs!r}")
    spath = str(path)
    if "::" in spath:
        spath, g = spath.split("::", 1)
        if group is not None and group != g:
            raise InputError("group", f"two groups given: '{g}' in the path and '{group}' as argument")
        group = g
    p = Path(spath)
    if not p.is_file():
        raise InputError("path", f"no record file '{p}'")
    suffix = p.suffix.lower()
    if group is not None and suffix not in (".h5", ".hdf5", ".hdf"):
        raise InputError("group", f"a group applies only to HDF5 records, not to '{p.name}'")
    if suffix in (".h5", ".hdf5", ".hdf"):
        from workbench.results import Results

        res = Results.load(p, group)
        if channel not in res.data:
            raise unknown_name("channel", channel, list(res.data))
        t, x = np.asarray(res.time(channel), dtype=float), np.asarray(res.data[channel], dtype=float)
        record_unit: str | None = res.units.get(channel, "")
    elif suffix in (".mf4", ".mdf"):
        from workbench.mdf import read_mf4

        t, x, record_unit = read_mf4(p, channel)
    elif suffix == ".mat":
        from workbench.results import Results

        if Results.is_own_mat(p):  # names and units restored
            res = Results.from_mat(p)
            t, x, record_unit = res.t, np.asarray(res[channel], dtype=float), res.units.get(channel, "")
        else:  # a record from elsewhere: its time vector and the channel's variable, no units
            res = Results.from_mat(p, time=time_column, channels=[channel])
            t, x, record_unit = res.t, res[channel], ""
    else:
        t, x, record_unit = _csv_record(p, channel, time_column)
    if unit is not None:
        x = _converted(x, record_unit, unit, channel, p)
    if np.any(np.isnan(x)):
        k = int(np.flatnonzero(np.isnan(x))[0])
        raise InputError(
            channel, f"record holds NaN values ({int(np.isnan(x).sum())} samples, first at t = {t[k]!r} s)"
        )
    if fs is None:
        try:
            check_time_axis(t, "t")
        except InputError as err:
            raise InputError(
                err.field, f"{err.message}; pass fs=... to resample the record onto a uniform grid"
            ) from None
        return t, x
    if t.size < 2 or np.any(np.diff(t) <= 0):
        check_time_axis(t, "t")  # names the sample that breaks the order
    n = int(np.floor((t[-1] - t[0]) * fs * (1 + 1e-12))) + 1
    grid = t[0] + np.arange(n) / fs
    return grid, np.interp(grid, t, x)


def _converted(x: np.ndarray, record_unit: str | None, unit: str, channel: str, path: Path) -> np.ndarray:
    """``x`` (in ``record_unit``) in ``unit``; an InputError if the record has no unit or another dimension."""
    from workbench.spec.quantities import parse_unit

    if not record_unit:
        raise InputError(
            "unit", f"'{path.name}' gives no unit for '{channel}', so it cannot be checked against {unit!r}"
        )
    have, want = parse_unit(record_unit), parse_unit(unit)
    if have.dim != want.dim:
        raise InputError("unit", f"'{channel}' in '{path.name}' is in {record_unit!r}, which is not a unit of {unit!r}")
    return x if have.factor == want.factor else x * (have.factor / want.factor)


def _csv_record(p: Path, channel: str, time_column: str) -> tuple[np.ndarray, np.ndarray, str]:
    with open(p, encoding="utf-8") as f:
        header = f.readline().strip().lstrip("#").strip()
    raw = [c.strip() for c in header.split(",")]
    cols = [_split_header(c) for c in raw]
    if time_column not in cols:
        raise InputError("time_column", f"no time column '{time_column}' in '{p}'; columns are: {', '.join(cols)}")
    if channel not in cols:
        raise unknown_name("channel", channel, [c for c in cols if c != time_column])
    try:
        data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2, usecols=(cols.index(time_column), cols.index(channel)))
    except ValueError as e:
        raise InputError("path", f"cannot read '{p}' as numbers: {e}") from None
    cell = raw[cols.index(channel)]
    unit = cell[cell.rindex("[") + 1 : -1].strip() if cell.endswith("]") and "[" in cell else ""
    return data[:, 0], data[:, 1], unit


# ------------------------------------------------------------------ fit
class FitError(WorkbenchError, RuntimeError):
    """IPOPT did not solve the identification NLP.

    Attributes
    ----------
    status : str
        IPOPT's return status (e.g. ``"Maximum_Iterations_Exceeded"``).
    result : ParameterFit
        The last iterate (values, residual, iterations).
    """

    def __init__(self, status: str, result: ParameterFit):
        self.status, self.result = status, result
        super().__init__(
            f"fit: IPOPT failed with status '{status}' after {result.iterations} iterations "
            f"(last iterate {result.values}, residual RMS {result.residual_rms:.4g})"
        )


@dataclass
class ParameterFit:
    """Result of :func:`fit_parameters`.

    Attributes
    ----------
    values : dict
        Label → fitted value.
    parameters : dict
        Qualified system parameter name → fitted value (tied names expanded).
    status : str
        IPOPT's return status.
    success : bool
    residual_rms : float
        RMS of ``y_sim − y_meas`` at the fitted values (unit of the channel).
    relative_residual : float
        ``residual_rms / rms(y_meas)``.
    iterations : int
    solve_time : float
        Wall time of the IPOPT solve, s.
    at_bound : list of str
        Labels whose fitted value sits on a bound (then the bound, not the
        record, decided the value).
    simulated : ndarray
        The fitted model's output on the record's grid.
    """

    values: dict[str, float]
    parameters: dict[str, float]
    status: str
    success: bool
    residual_rms: float
    relative_residual: float
    iterations: int
    solve_time: float
    at_bound: list[str] = field(default_factory=list)
    simulated: np.ndarray | None = None


def _fit_spec(system: System, params, tie) -> tuple[list[str], list[list[str]], np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(params, Mapping) or not params:
        raise InputError("params", "give at least one parameter to fit: {label: (initial, low, high[, names])}")
    tie = dict(tie or {})
    for label in tie:
        if label not in params:
            raise InputError("tie", f"tie names the label '{label}', which is not in params ({', '.join(params)})")
    labels, groups, x0, lo, hi = [], [], [], [], []
    seen: dict[str, str] = {}
    valid = set(system.p_names)
    for label, spec in params.items():
        spec = tuple(spec)
        if len(spec) not in (3, 4):
            raise InputError(label, f"expected (initial, low, high) or (initial, low, high, names), got {spec!r}")
        names = list(spec[3]) if len(spec) == 4 else list(tie.get(label, [label]))
        if len(spec) == 4 and label in tie:
            raise InputError(label, "names given both in params and in tie; give them once")
        if not names:
            raise InputError(label, "ties no parameter names")
        for n in names:
            if n not in valid:
                raise unknown_name("parameter", n, valid)
            if n in seen:
                raise InputError(n, f"parameter is fitted twice (by '{seen[n]}' and '{label}')")
            seen[n] = label
        try:
            v0, l, h = (float(v) for v in spec[:3])
        except (TypeError, ValueError):
            raise InputError(label, f"initial, low and high must be numbers, got {spec[:3]!r}") from None
        if not (math.isfinite(v0) and l < h):
            raise InputError(label, f"need a finite start and low < high, got initial {v0!r}, bounds [{l!r}, {h!r}]")
        if not l <= v0 <= h:
            raise InputError(label, f"start value {v0!r} outside its bounds [{l!r}, {h!r}]")
        for n in names:  # the bounds must lie in every tied parameter's declared range
            decl = system.parameter(n)
            if l < decl.low or h > decl.high:
                raise InputError(
                    label,
                    f"bounds [{l!r}, {h!r}] leave the allowed range [{decl.low!r}, {decl.high!r}] {decl.unit} of {n}",
                )
        labels.append(str(label))
        groups.append(names)
        x0.append(v0)
        lo.append(l)
        hi.append(h)
    return labels, groups, np.array(x0), np.array(lo), np.array(hi)


def fit_parameters(
    system: System,
    record_t,
    record_x,
    channel: str,
    params: Mapping[str, Sequence],
    *,
    fixed: Mapping[str, float] | None = None,
    x0: Mapping[str, float] | None = None,
    inputs: Mapping | None = None,
    tie: Mapping[str, Sequence[str]] | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-9,
    solver: str | AdaptiveOptions = "cvodes",
    ipopt_options: Mapping | None = None,
    raise_on_failure: bool = True,
) -> ParameterFit:
    """Fit system parameters so that the simulated ``channel`` matches a record (least squares, IPOPT).

    Parameters
    ----------
    system : System
    record_t, record_x : array_like, shape (n,)
        The record: uniform, strictly increasing time (s) and the measured
        values of ``channel`` (its SI unit). The record's grid is the
        simulation's output grid; the simulation starts at ``record_t[0]``
        in the state ``x0``.
    channel : str
        Output of the system compared with the record (e.g. ``"carrier.torque"``).
    params : dict
        ``label -> (initial, low, high)`` (label = qualified parameter name)
        or ``label -> (initial, low, high, [names...])`` (one fitted value
        for all ``names``; see the module docstring).
    fixed : dict, optional
        Overrides of the other (not fitted) parameters.
    x0 : dict, optional
        Start state by state name, physical units (others: declared starts).
    inputs : dict, optional
        External inputs as in :func:`~workbench.solvers.simulate` (constant
        or function of the time grid); others take their port default.
    tie : dict, optional
        ``label -> [names...]`` for 3-tuple entries of ``params``.
    solver : str or CVODES or IDAS
        ``"cvodes"`` (default; z eliminated, :attr:`System.ode_dae`) or
        ``"idas"``, or their option set; a name takes the tolerances below.
    rtol, atol : float
        Integrator tolerances for a solver given by name (atol on the *scaled*
        states).
    ipopt_options : dict, optional
        Extra IPOPT options (``{"max_iter": 50}``, ...).
    raise_on_failure : bool
        If True (default) a failed solve raises :class:`FitError`.

    Returns
    -------
    ParameterFit

    Raises
    ------
    InputError
        For bad arguments (unknown channel, parameter or state; a time axis
        that is not uniform; a record of the wrong length or with NaN; a
        start outside its bounds; bounds outside the parameter's allowed
        range).
    FitError
        If IPOPT does not report success; carries IPOPT's status.
    """
    t = np.asarray(record_t, dtype=float).ravel()
    y_meas = np.asarray(record_x, dtype=float).ravel()
    check_time_axis(t, "record_t")
    if y_meas.shape != t.shape:
        raise InputError("record_x", f"expected {t.size} values (one per sample of record_t), got {y_meas.size}")
    if not np.all(np.isfinite(y_meas)):
        raise InputError("record_x", f"record holds {int((~np.isfinite(y_meas)).sum())} NaN or infinite values")
    iy = system.index("y", channel)
    opts: AdaptiveOptions
    if isinstance(solver, str):
        if solver not in ("cvodes", "idas"):
            raise InputError("solver", f"expected 'cvodes' or 'idas', got {solver!r}")
        opts = (CVODES if solver == "cvodes" else IDAS)(rtol=rtol, atol=atol, max_num_steps=100000)
    elif isinstance(solver, AdaptiveOptions):
        opts = solver
    else:
        raise InputError("solver", f"expected 'cvodes', 'idas' or their option set, got {solver!r}")
    labels, groups, v0, lo, hi = _fit_spec(system, params, tie)
    for name in fixed or {}:
        for lab, g in zip(labels, groups):
            if name in g:
                raise InputError(name, f"parameter is both fixed and fitted (by '{lab}')")
    p_num = system.parameters(fixed)
    xs0 = system.start_state(x0, p_num) / system.x_scale
    U = input_matrix(system, inputs, t)

    # parameter vector as an expression of the fitted values
    theta = ca.MX.sym("theta", len(labels))
    pos = {n: k for k, n in enumerate(system.p_names)}
    entries = [ca.MX(float(v)) for v in p_num]
    for j, names in enumerate(groups):
        for name in names:
            entries[pos[name]] = theta[j]
    p_expr = ca.vertcat(*entries) if entries else ca.MX(0, 1)

    # integrator over the record grid, started at record_t[0]
    n = t.size
    scale = float(np.sqrt(np.mean(y_meas**2)))
    if not scale > 0:
        raise InputError("record_x", "record is all zeros; nothing to fit")
    U_out = (
        np.column_stack([U[:, 1], U[:, 1:]]) if U.size else np.zeros((0, n))
    )  # sample 0 takes the first interval's input
    if opts.name == "cvodes":
        Y, Jy = _ode_shooting(system, t, xs0, U, U_out, theta, p_expr, iy, opts)
    else:
        Y = _dae_shooting(system, t, xs0, U, U_out, p_num, p_expr, iy, opts)
        Jy = ca.jacobian(Y, theta)  # IDAS sensitivities through CasADi's derivative of the integrator
    r = (Y - ca.DM(y_meas)) / scale
    Jr = Jy / scale
    obj = 0.5 * ca.sumsqr(r) / n
    # Gauss-Newton: gradient J^T r, Hessian J^T J, J the residual's exact sensitivity
    p_nlp, lam_f, lam_g = ca.MX.sym("p", 0, 1), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 0, 1)
    grad_f = ca.Function("nlp_grad_f", [theta, p_nlp], [obj, ca.mtimes(Jr.T, r) / n], ["x", "p"], ["f", "grad_f_x"])
    hess = ca.Function(
        "nlp_hess_l",
        [theta, p_nlp, lam_f, lam_g],
        [ca.triu(lam_f * ca.mtimes(Jr.T, Jr) / n)],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
    )

    ip = {
        "print_level": 0,
        "tol": 1e-5,
        "acceptable_tol": 1e-4,
        "acceptable_iter": 3,
        "max_iter": 100,
        "sb": "yes",
        "mu_strategy": "adaptive",
    }
    ip.update(ipopt_options or {})
    problem: dict[str, Any] = {"x": theta, "f": obj}
    options: dict[str, Any] = {
        "ipopt": ip,
        "print_time": False,
        "error_on_fail": False,
        "grad_f": grad_f,
        "hess_lag": hess,
    }
    nlp = ca.nlpsol("parameter_fit", "ipopt", problem, options)
    resid = ca.Function("residual", [theta], [Y])
    t0 = time.perf_counter()
    out = nlp(x0=v0, lbx=lo, ubx=hi)
    wall = time.perf_counter() - t0
    stats = nlp.stats()
    th = np.asarray(out["x"]).ravel()
    y_fit = np.asarray(resid(th)).ravel()
    rms = float(np.sqrt(np.mean((y_fit - y_meas) ** 2)))
    width = hi - lo
    at_bound = [lab for lab, v, l, h, w in zip(labels, th, lo, hi, width) if v - l <= 1e-6 * w or h - v <= 1e-6 * w]
    res = ParameterFit(
        values={lab: float(v) for lab, v in zip(labels, th)},
        parameters={nm: float(v) for names, v in zip(groups, th) for nm in names},
        status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
        residual_rms=rms,
        relative_residual=rms / scale,
        iterations=int(stats.get("iter_count", -1)),
        solve_time=wall,
        at_bound=at_bound,
        simulated=y_fit,
    )
    if raise_on_failure and not res.success:
        raise FitError(res.status, res)
    return res


def _expand(F_build):
    try:
        return F_build(True)
    except Exception:  # blocks whose expressions cannot be expanded to SX
        return F_build(False)


def _ode_shooting(system: System, t, xs0, U, U_out, theta, p_expr, iy, opts):
    """Output ``channel`` and its Jacobian wrt theta on the grid, CVODES on the ODE with sensitivity states.

    The sensitivities ``S = d x_scaled / d theta`` are integrated with the
    states (``dS/dt = f_x S + f_theta``, ``S(t0) = 0``), so one CVODES run
    gives the residual and its exact Jacobian.
    """
    dae = system.ode_dae
    nx, nth = system.x.numel(), theta.numel()
    tau = ca.MX.sym("t_offset")
    tt = system.t + tau
    sub = lambda e: ca.substitute(ca.substitute(e, system.t, tt), system.p, p_expr)  # noqa: E731
    ode = sub(dae["ode"])
    y = system.y[iy]
    if system.z.numel():
        y = ca.substitute(y, system.z, dae["z_of_x"])
    y = sub(y)
    S = ca.MX.sym("S", nx, nth)
    dS = ca.mtimes(ca.jacobian(ode, system.x), S) + ca.jacobian(ode, theta)
    aug = {
        "t": system.t,
        "x": ca.vertcat(system.x, ca.vec(S)),
        "p": ca.vertcat(theta, tau),
        "u": system.u,
        "ode": ca.vertcat(ode, ca.vec(dS)),
    }
    grid = t[1:] - t[0]
    Fs = _expand(lambda e: integrator("identification_sens", opts, aug, grid, expand=e))
    dy = ca.mtimes(ca.jacobian(y, system.x), S) + ca.jacobian(y, theta)
    yf = ca.Function("y_channel", [system.t, system.x, S, theta, tau, system.u], [y, dy])
    n = t.size
    pa = ca.vertcat(theta, t[0])
    u_args = {"u": U[:, 1:]} if U.size else {}
    xa0 = np.concatenate([xs0, np.zeros(nx * nth)])
    XA = ca.horzcat(ca.DM(xa0), Fs(x0=xa0, p=pa, **u_args)["xf"])
    tk = ca.DM(t - t[0]).T
    # residual and Jacobian from the same (augmented) trajectory: consistent values for IPOPT's line search
    Y, dY = yf.map(n)(tk, XA[:nx, :], ca.reshape(XA[nx:, :], nx, nth * n), ca.repmat(theta, 1, n), t[0], U_out)
    return ca.reshape(Y, n, 1), ca.reshape(dY, nth, n).T


def _dae_shooting(system: System, t, xs0, U, U_out, p_num, p_expr, iy, opts):
    """Output ``channel`` on the grid, IDAS on the DAE with the parameters symbolic."""
    n = t.size
    tau = ca.MX.sym("t_offset")
    d = {k: (ca.substitute(v, system.t, system.t + tau) if k in ("ode", "alg") else v) for k, v in system.dae.items()}
    d["p"] = ca.vertcat(system.p, tau)
    F = integrator("identification_sim", opts, d, t[1:] - t[0])
    args = {"x0": xs0, "p": ca.vertcat(p_expr, t[0])}
    if U.size:
        args["u"] = U[:, 1:]
    if system.z.numel():
        args["z0"] = system.consistent_z(t[0], xs0, p_num, U[:, 1] if U.size else np.zeros(0))
    sol = F(**args)
    X = ca.horzcat(ca.DM(xs0), sol["xf"])
    Z = ca.DM(0, n)
    if system.z.numel():  # z at the first sample: consistent with x0 for the symbolic parameters
        g0 = ca.Function(
            "g0",
            [system.z, system.p],
            [ca.substitute(system.alg, ca.vertcat(system.t, system.x, system.u), ca.vertcat(t[0], xs0, U_out[:, 0]))],
        )
        zsolve = ca.rootfinder("z0_fit", "newton", g0, {"abstol": 1e-12})
        Z = ca.horzcat(zsolve(ca.DM(system.z_start / system.z_scale), p_expr), sol["zf"])
    yf = ca.Function("y_channel", [system.t, system.x, system.z, system.p, system.u], [system.y[iy]])
    Y = yf.map(n)(ca.DM(t).T, X, Z, ca.repmat(p_expr, 1, n), U_out)
    return ca.reshape(Y, n, 1)
