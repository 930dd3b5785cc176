"""Modal analysis of linear(ised) mechanical systems.

Two entry points:

* :func:`modes_from_mass_stiffness` -- second-order form ``M q'' + C q' + K q = 0``
  (``q`` generalised coordinates, e.g. rotations in rad; ``M`` in kg m^2,
  ``K`` in N m/rad, ``C`` in N m s/rad for rotations).  Undamped systems are
  solved with :func:`scipy.linalg.eigh` (``K phi = w^2 M phi``), damped ones
  through their first-order state-space form.
* :func:`modes_from_state_space` -- first-order form ``x' = A x`` as it comes
  out of the linearisation of a DAE/ODE (states named; some of them are
  positions, their derivatives are velocities; other states, e.g. currents or
  controller integrators, are allowed and only show up in the eigenvalues).

Definitions (``lambda`` is an eigenvalue of the first-order system)

* natural frequency ``f_n = |lambda| / (2 pi)`` in Hz,
* damped frequency ``f_d = |Im lambda| / (2 pi)`` in Hz,
* damping ratio ``zeta = -Re(lambda) / |lambda|``.

Complex eigenvalues come in conjugate pairs; one :class:`Mode` is reported per
pair (the one with ``Im lambda > 0``).  Real eigenvalues are reported one by
one with the label ``'real pole'``.  Zero eigenvalues whose eigenvector moves
the positions are rigid-body modes (label ``'rigid-body'``; ``f_n = f_d = 0``
and ``zeta`` reported as 0.0: no restoring force, no dissipation).  A rigid
body gives a *double* (defective) zero eigenvalue of ``A``; it is reported
once (the number of rigid-body modes is the rank of their position shapes).

Mode shapes are given over the position coordinates, normalised so that the
largest ``|amplitude|`` is 1 and that component is real and positive.
Kinetic-energy shares are ``Re(conj(v_i) (M v)_i) / (v^H M v)`` with ``v`` the
modal velocity; they sum to 1 (for a diagonal ``M`` each lies in [0, 1]).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from workbench.errors import InputError

__all__ = [
    "Mode",
    "modes_from_mass_stiffness",
    "modes_from_state_space",
    "RIGID_BODY",
    "REAL_POLE",
    "OSCILLATORY",
    "UNSTABLE_REAL_POLE",
    "normalise_shape",
]

RIGID_BODY = "rigid-body"
REAL_POLE = "real pole"
OSCILLATORY = "oscillatory"
UNSTABLE_REAL_POLE = "unstable real pole"

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Mode:
    """One mode of vibration.

    Attributes
    ----------
    frequency_Hz : float
        Undamped natural frequency ``f_n = |lambda| / (2 pi)`` (Hz).
    damped_frequency_Hz : float
        Damped natural frequency ``f_d = |Im lambda| / (2 pi)`` (Hz); equals
        ``frequency_Hz`` for an undamped mode, 0 for a real pole.
    damping_ratio : float
        ``zeta = -Re(lambda) / |lambda|`` (1); 0.0 for rigid-body modes.
    eigenvalue : complex
        Eigenvalue ``lambda`` of the first-order system (1/s), ``Im >= 0``.
        For undamped modes ``lambda = i omega``.
    shape : dict
        Position coordinate name -> amplitude (float for undamped modes,
        complex otherwise), max ``|amplitude|`` = 1.
    kinetic_energy_share : dict
        Coordinate name -> fraction of the mode's kinetic energy (sums to 1);
        empty when no mass matrix was given.
    label : str
        ``'rigid-body'``, ``'oscillatory'``, ``'real pole'``,
        ``'unstable real pole'``, or a more specific label set by a model
        (e.g. ``'planet mode'``).
    """

    frequency_Hz: float
    damped_frequency_Hz: float
    damping_ratio: float
    eigenvalue: complex
    shape: dict
    kinetic_energy_share: dict
    label: str

    @property
    def natural_frequency_Hz(self) -> float:
        """Alias of :attr:`frequency_Hz` (undamped natural frequency, Hz)."""
        return self.frequency_Hz

    @property
    def omega_n(self) -> float:
        """Undamped natural angular frequency (rad/s)."""
        return _TWO_PI * self.frequency_Hz

    def __str__(self) -> str:
        top = sorted(self.kinetic_energy_share.items(), key=lambda kv: -kv[1])[:3]
        energy = ", ".join(f"{k} {100 * v:.1f} %" for k, v in top)
        return (
            f"{self.label}: f_n = {self.frequency_Hz:.6g} Hz, f_d = "
            f"{self.damped_frequency_Hz:.6g} Hz, zeta = {self.damping_ratio:.4g}"
            + (f" (kinetic energy: {energy})" if energy else "")
        )


# --------------------------------------------------------------------------- helpers
def _square_matrix(field: str, value, n: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(field, f"expected a real square matrix, got {value!r}") from exc
    if a.ndim == 0 and (n is None or n == 1):
        a = a.reshape(1, 1)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise InputError(field, f"expected a square matrix, got shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise InputError(field, f"expected shape ({n}, {n}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(field, "matrix holds NaN or infinite values")
    return a


def _check_symmetric(field: str, a: np.ndarray) -> None:
    scale = max(float(np.max(np.abs(a))), np.finfo(float).tiny)
    if np.max(np.abs(a - a.T)) > 1e-9 * scale:
        raise InputError(field, "matrix must be symmetric")


def _names(field: str, names, n: int, default_prefix: str = "q") -> list[str]:
    if names is None:
        return [f"{default_prefix}{i}" for i in range(n)]
    names = [str(s) for s in names]
    if len(names) != n:
        raise InputError(field, f"expected {n} names, got {len(names)}")
    if len(set(names)) != n:
        dup = sorted({s for s in names if names.count(s) > 1})
        raise InputError(field, f"names must be unique; repeated: {', '.join(dup)}")
    return names


def normalise_shape(vec: np.ndarray) -> np.ndarray:
    """Scale so that max |.| = 1 and that component is real positive."""
    k = int(np.argmax(np.abs(vec)))
    peak = vec[k]
    if abs(peak) == 0.0:
        return vec.copy()
    return vec / peak


def _energy_share(v: np.ndarray, M: np.ndarray | None) -> np.ndarray | None:
    if M is None:
        return None
    Mv = M @ v
    total = np.real(np.vdot(v, Mv))
    if not np.isfinite(total) or total <= 0.0:
        return None
    return np.real(np.conj(v) * Mv) / total


def _mode(lam, shape_vec, names, share, label, real_shape: bool) -> Mode:
    lam = complex(lam)
    mag = abs(lam)
    if label == RIGID_BODY:
        f_n = f_d = zeta = 0.0
        lam = 0j
    else:
        f_n = mag / _TWO_PI
        f_d = abs(lam.imag) / _TWO_PI
        zeta = (-lam.real / mag if mag > 0 else 0.0) + 0.0  # no '-0.0'
    shape: dict[str, float] | dict[str, complex]
    if real_shape:
        shape = {n: float(np.real(a)) for n, a in zip(names, shape_vec)}
    else:
        shape = {n: complex(a) for n, a in zip(names, shape_vec)}
    shares = {} if share is None else {n: float(s) for n, s in zip(names, share)}
    return Mode(
        frequency_Hz=float(f_n),
        damped_frequency_Hz=float(f_d),
        damping_ratio=float(zeta),
        eigenvalue=lam,
        shape=shape,
        kinetic_energy_share=shares,
        label=label,
    )


def _sort(modes: list[Mode]) -> list[Mode]:
    order = {RIGID_BODY: 0}
    return sorted(modes, key=lambda m: (order.get(m.label, 1), m.frequency_Hz))


# --------------------------------------------------------------------------- second order
def modes_from_mass_stiffness(
    M,
    K,
    C=None,
    names: Sequence[str] | None = None,
    *,
    rigid_rtol: float = 1e-9,
) -> list[Mode]:
    """Modes of ``M q'' + C q' + K q = 0``.

    Parameters
    ----------
    M : (n, n) array_like
        Symmetric positive-definite mass matrix (kg m^2 for rotations, kg for
        translations).
    K : (n, n) array_like
        Symmetric stiffness matrix (N m/rad, N/m); may be singular (rigid-body
        modes).
    C : (n, n) array_like, optional
        Viscous damping matrix (N m s/rad, N s/m).  ``None`` or all zeros:
        undamped analysis with :func:`scipy.linalg.eigh`; otherwise the
        first-order form ``[[0, I], [-M^-1 K, -M^-1 C]]`` is solved with
        :func:`modes_from_state_space` (non-proportional damping allowed).
    names : sequence of str, optional
        Coordinate names (default ``q0, q1, ...``).
    rigid_rtol : float
        An undamped eigenvalue ``omega^2`` with ``|omega^2| <= rigid_rtol *
        max|omega^2|`` is a rigid-body mode.  (For the damped path the
        tolerance on ``|lambda|`` is ``sqrt(rigid_rtol)`` relative, because a
        rigid body gives a defective double zero eigenvalue whose computed
        value is only accurate to about ``sqrt(eps)``.)

    Returns
    -------
    list of Mode
        Rigid-body modes first, then sorted by natural frequency.
    """
    M = _square_matrix("M", M)
    n = M.shape[0]
    K = _square_matrix("K", K, n)
    _check_symmetric("M", M)
    _check_symmetric("K", K)
    names = _names("names", names, n)
    if not (0.0 < rigid_rtol < 1.0):
        raise InputError("rigid_rtol", f"expected 0 < rigid_rtol < 1, got {rigid_rtol!r}")
    try:
        scipy.linalg.cholesky(M, lower=True)
    except np.linalg.LinAlgError as exc:
        raise InputError("M", "mass matrix must be positive definite") from exc

    if C is not None:
        C = _square_matrix("C", C, n)
        if not np.any(C):
            C = None
    if C is not None:
        Minv = np.linalg.inv(M)
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
        state_names = [f"{s}" for s in names] + [f"{s}.rate" for s in names]
        return modes_from_state_space(
            A,
            state_names,
            position_states=names,
            velocity_states=[f"{s}.rate" for s in names],
            mass_matrix=M,
            rigid_rtol=math.sqrt(rigid_rtol),
        )

    w2, V = scipy.linalg.eigh(K, M)
    scale = float(np.max(np.abs(w2))) if w2.size else 0.0
    modes = []
    for j in range(n):
        phi = normalise_shape(V[:, j])
        lam: complex
        if scale == 0.0 or abs(w2[j]) <= rigid_rtol * scale:
            label, lam = RIGID_BODY, 0.0
        elif w2[j] > 0.0:
            label, lam = OSCILLATORY, 1j * math.sqrt(w2[j])
        else:  # negative stiffness: divergence, lambda = +sqrt(-w2)
            label, lam = UNSTABLE_REAL_POLE, math.sqrt(-w2[j])
        modes.append(_mode(lam, phi, names, _energy_share(phi, M), label, real_shape=True))
    return _sort(modes)


# --------------------------------------------------------------------------- first order
def modes_from_state_space(
    A,
    state_names: Sequence[str],
    position_states: Sequence[str],
    velocity_states: Sequence[str],
    mass_matrix=None,
    *,
    rigid_rtol: float = 1e-6,
) -> list[Mode]:
    """Modes of ``x' = A x`` with named states.

    Parameters
    ----------
    A : (n, n) array_like or object with attribute ``A``
        State matrix (1/s), e.g. from a linearisation or a
        ``control.StateSpace``.
    state_names : sequence of str
        Names of the ``n`` states, in the order of ``A``.
    position_states : sequence of str
        The states that are positions (rad or m); mode shapes are given over
        these.
    velocity_states : sequence of str
        The time derivatives of ``position_states``, same order and length.
    mass_matrix : (p, p) array_like, optional
        Mass matrix over ``position_states`` (kg m^2 / kg), used for the
        kinetic-energy shares (``v^H M v`` with ``v`` the modal velocities).
        Without it ``kinetic_energy_share`` is empty.
    rigid_rtol : float
        ``|lambda| <= rigid_rtol * max|lambda|`` counts as a zero eigenvalue.

    Returns
    -------
    list of Mode
        One per complex-conjugate pair (``Im lambda > 0``), one per real pole
        (label ``'real pole'``, or ``'unstable real pole'`` if ``lambda > 0``),
        one per independent rigid-body motion; rigid-body modes first, then
        sorted by natural frequency ``|lambda| / 2 pi``.
    """
    A = _square_matrix("A", getattr(A, "A", A))
    n = A.shape[0]
    state_names = _names("state_names", state_names, n)
    index = {s: i for i, s in enumerate(state_names)}
    position_states = list(position_states)
    velocity_states = list(velocity_states)
    for field, group in (("position_states", position_states), ("velocity_states", velocity_states)):
        for s in group:
            if s not in index:
                raise InputError(field, f"'{s}' is not a state; states are: {', '.join(state_names)}")
        if len(set(group)) != len(group):
            raise InputError(field, "names must be unique")
    if len(velocity_states) != len(position_states):
        raise InputError(
            "velocity_states",
            f"expected one velocity per position state ({len(position_states)}), got {len(velocity_states)}",
        )
    if set(position_states) & set(velocity_states):
        raise InputError("velocity_states", "a state cannot be both position and velocity")
    p = len(position_states)
    M = None
    if mass_matrix is not None:
        M = _square_matrix("mass_matrix", mass_matrix, p)
        _check_symmetric("mass_matrix", M)
    if not (0.0 < rigid_rtol < 1.0):
        raise InputError("rigid_rtol", f"expected 0 < rigid_rtol < 1, got {rigid_rtol!r}")

    ipos = [index[s] for s in position_states]
    ivel = [index[s] for s in velocity_states]
    lam, V = scipy.linalg.eig(A)
    mag = np.abs(lam)
    scale = float(np.max(mag)) if n else 0.0
    zero_tol = rigid_rtol * scale
    modes: list[Mode] = []
    zero_pos = []  # position parts of zero-eigenvalue vectors
    for j in range(n):
        v = V[:, j]
        vnorm = np.linalg.norm(v)
        pos = v[ipos]
        vel = v[ivel]
        if scale == 0.0 or mag[j] <= zero_tol:
            if p and np.linalg.norm(pos) > 1e-6 * vnorm:
                zero_pos.append(pos)
                continue
            modes.append(_mode(0.0, np.zeros(p), position_states, None, REAL_POLE, False))
            continue
        is_real = abs(lam[j].imag) <= 1e-9 * mag[j]
        if not is_real and lam[j].imag < 0.0:
            continue  # the conjugate partner carries the mode
        label = (UNSTABLE_REAL_POLE if lam[j].real > 0 else REAL_POLE) if is_real else OSCILLATORY
        value = complex(lam[j].real, 0.0) if is_real else complex(lam[j])
        if is_real:
            pos = np.real(pos)
            vel = np.real(vel)
        shape = normalise_shape(pos) if p and np.linalg.norm(pos) > 1e-12 * vnorm else np.zeros(p)
        share = _energy_share(vel, M) if np.linalg.norm(vel) > 1e-12 * vnorm else None
        modes.append(_mode(value, shape, position_states, share, label, real_shape=False))

    if zero_pos:
        P = np.array(zero_pos).T  # (p, m)
        U, sv, _ = np.linalg.svd(P, full_matrices=False)
        rank = int(np.sum(sv > 1e-6 * sv[0]))
        basis = U[:, :rank]
        # prefer real rigid shapes: a rigid-body null space is real, take the
        # real/imaginary parts and re-orthonormalise
        R = np.hstack([basis.real, basis.imag])
        Ur, sr, _ = np.linalg.svd(R, full_matrices=False)
        basis = Ur[:, : int(np.sum(sr > 1e-6 * sr[0]))][:, :rank]
        for k in range(basis.shape[1]):
            phi = normalise_shape(basis[:, k])
            modes.append(_mode(0.0, phi, position_states, _energy_share(phi, M), RIGID_BODY, real_shape=True))
    return _sort(modes)
