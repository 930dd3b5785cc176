"""Calibration of parameters to measured (or published) eigenfrequencies: a CasADi/IPOPT NLP.

NLP (:func:`fit_frequencies`)
    ``min Σ_j w_j (f_j(θ) / f_j* − 1)²`` over parameters θ within bounds,
    ``f_j(θ)`` CasADi expressions (e.g. from a reduced model of the gear mode
    with a stiffness law, whose derivatives CasADi then gives exactly: no
    finite differences, no eigen-solver inside the NLP), solved with IPOPT
    (``nlpsol``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from workbench.errors import InputError

__all__ = ["CalibrationResult", "fit_frequencies"]


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`fit_frequencies`.

    Attributes
    ----------
    parameters : dict
        Fitted values by name.
    fixed : dict
        Parameters held at given values.
    f_fit_Hz, f_target_Hz : ndarray
        Model frequencies at the solution and the targets (all points,
        including those not fitted, for which ``f_fit_Hz`` is a prediction).
    fitted : tuple of bool
        Which points entered the objective.
    objective : float
    success : bool
        IPOPT's ``success`` flag.
    iterations : int
    status : str
        IPOPT's return status.
    """

    parameters: dict
    fixed: dict
    f_fit_Hz: np.ndarray
    f_target_Hz: np.ndarray
    fitted: tuple
    objective: float
    success: bool
    iterations: int
    status: str

    @property
    def diff_pct(self) -> np.ndarray:
        return 100.0 * (self.f_fit_Hz / self.f_target_Hz - 1.0)


def fit_frequencies(
    model,
    targets_Hz: Sequence[float],
    parameters: Mapping[str, tuple[float, float, float]],
    *,
    fixed: Mapping[str, float] | None = None,
    fit_points: Sequence[bool] | None = None,
    tol: float = 1e-12,
    print_level: int = 0,
) -> CalibrationResult:
    """Fit parameters so that model frequencies meet targets, with IPOPT.

    Parameters
    ----------
    model : callable
        ``model(params) -> list of CasADi expressions`` (Hz), one per target;
        ``params`` maps every parameter name (free: an ``MX`` symbol; fixed:
        its float) to its value.
    targets_Hz : sequence of float
        Target frequencies, Hz (> 0).
    parameters : dict
        Free parameters: name → ``(start, lower bound, upper bound)``.
    fixed : dict, optional
        Parameters held at given values (name → value).
    fit_points : sequence of bool, optional
        Which targets enter the objective (default all); the others are
        predictions.
    tol : float
        IPOPT tolerance.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    InputError
        Bad targets, bounds or start values; fewer fitted points than free
        parameters is allowed (the NLP is then underdetermined: IPOPT returns
        one solution).
    """
    f_t = np.asarray(targets_Hz, dtype=float).ravel()
    if f_t.size == 0 or not np.all(np.isfinite(f_t)) or np.any(f_t <= 0):
        raise InputError("targets_Hz", f"expected frequencies > 0 Hz, got {targets_Hz!r}")
    fit = np.ones(f_t.size, bool) if fit_points is None else np.asarray(fit_points, bool)
    if fit.shape != f_t.shape or not fit.any():
        raise InputError("fit_points", f"expected {f_t.size} flags with at least one True, got {fit_points!r}")
    if not parameters:
        raise InputError("parameters", "nothing to fit: give at least one free parameter")
    fixed = dict(fixed or {})
    names = list(parameters)
    for n, (x0, lo, hi) in parameters.items():
        if not (lo <= x0 <= hi):
            raise InputError(n, f"start value {x0!r} outside its bounds [{lo!r}, {hi!r}]")
    x = ca.MX.sym("theta", len(names))
    params = {n: x[i] for i, n in enumerate(names)} | {n: float(v) for n, v in fixed.items()}
    f = ca.vertcat(*model(params))
    if f.numel() != f_t.size:
        raise InputError("model", f"the model gives {f.numel()} frequencies for {f_t.size} targets")
    r = f / f_t - 1.0
    obj = ca.sumsqr(r[np.nonzero(fit)[0].tolist()])
    solver = ca.nlpsol(
        "frequency_fit",
        "ipopt",
        {"x": x, "f": obj},
        {"ipopt.print_level": print_level, "print_time": False, "ipopt.tol": tol, "ipopt.sb": "yes"},
    )
    sol = solver(
        x0=[parameters[n][0] for n in names],
        lbx=[parameters[n][1] for n in names],
        ubx=[parameters[n][2] for n in names],
    )
    stats = solver.stats()
    xs = np.asarray(sol["x"]).ravel()
    f_fit = np.asarray(ca.Function("f_fit", [x], [f])(xs)).ravel()
    return CalibrationResult(
        {n: float(v) for n, v in zip(names, xs)},
        fixed,
        f_fit,
        f_t,
        tuple(bool(b) for b in fit),
        float(sol["f"]),
        bool(stats["success"]),
        int(stats.get("iter_count", -1)),
        str(stats["return_status"]),
    )
