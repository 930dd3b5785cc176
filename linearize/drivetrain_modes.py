"""Modes of a linearised drivetrain, labelled by physics that does not depend on the solver's state scaling.

For each eigenvalue λ of ``A`` (physical units) with right and left
eigenvectors v, w:

* **participation factors** ``p_k = conj(w_k) v_k / (wᴴ v)`` say how much state
  k takes part in the mode; they do not change when the states are rescaled
  (``v_k → s_k v_k``, ``w_k → w_k / s_k``). The *mechanical share* is the part
  of ``Σ |p_k|`` on mechanical states (body angles and speeds, elastic
  deflections, states declared mechanical). Below the lower edge of
  ``mechanical_band`` a pole is an ``'electrical/control pole'``, within the
  band ``'electromechanical'`` (a pole that lives in both, such as a speed
  loop moving the shaft line: a complex pair of a two-state loop splits its
  participation exactly in half), above it a mechanical mode.
* **physical energies** of the mode, in the units of the states: kinetic
  ``½ J |v_ω|²`` per body, elastic ``½ k |v_δ|²`` per elastic element (k its
  tangent stiffness), magnetic ``½ vᴴ H v`` per machine (H the Hessian of its
  stored energy: ``½ L i²`` with the incremental inductances). Their shares
  and the elastic/kinetic ratio label the mechanical modes.

Zero eigenvalues are counted through the spectral projector P onto their
generalised eigenspace (also independent of the scaling): ``Σ P_kk`` over the
body speeds is the number of free rigid-body motions, over the
non-mechanical states the number of electrical/control integrators; the
rest are integrators of the kinematics (angles nothing depends on), not
modes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from workbench.errors import unknown_name

from .modes import OSCILLATORY, REAL_POLE, RIGID_BODY, UNSTABLE_REAL_POLE, Mode, normalise_shape
from .planetary import PLANET_MODE

__all__ = [
    "DrivetrainMode",
    "drivetrain_modes",
    "GEAR_MODE",
    "PLANET_MODE",
    "ELECTRICAL_POLE",
    "ELECTROMECHANICAL",
    "MECHANICAL_BAND",
    "GEAR_MODE_ENERGY_BAND",
    "participation_factors",
]

GEAR_MODE = "gear mode"
ELECTRICAL_POLE = "electrical/control pole"
ELECTROMECHANICAL = "electromechanical"
MECHANICAL_BAND = (0.2, 0.8)
"""Mechanical share of the participation: below, electrical/control pole; within, electromechanical."""
GEAR_MODE_ENERGY_BAND = (0.5, 2.0)
"""Elastic/kinetic energy ratio of a lightly damped mesh vibration (about 1); see :func:`drivetrain_modes`."""
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class DrivetrainMode(Mode):
    """A :class:`~linearize.modes.Mode` of a linearised drivetrain, with the energy picture.

    Attributes (besides those of :class:`Mode`)
    -------------------------------------------
    shape : dict
        Position state name → complex amplitude, relative to the largest body
        angle amplitude (which is 1, real): body angles in rad per rad,
        deflections in m (or rad) per rad of that angle.
    kinetic_energy_share : dict
        Body name → share of the mode's kinetic energy ½ J |v_ω|² (sums to 1).
    elastic_energy_share : dict
        Elastic element → share of the elastic energy ½ k |v_δ|² (sums to 1
        when elements deform).
    mechanical_share : float
        Share of the mode's participation factors on mechanical states.
    energy_ratio : float
        Elastic energy over kinetic energy, ½ Σ k |v_δ|² / ½ Σ J |v_ω|² (about 1
        for a vibration of the elastic elements, << 1 for motions that do not
        deform them; NaN without elastic elements).
    magnetic_energy_share : dict
        Machine (block) → share of the magnetic energy ½ vᴴ H v.
    energy_fractions : dict
        ``"kinetic"``, ``"elastic"``, ``"magnetic"`` → share of the mode's
        physical energy (sums to 1 when it has any).
    """

    elastic_energy_share: dict = field(default_factory=dict)
    mechanical_share: float = 1.0
    energy_ratio: float = math.nan
    magnetic_energy_share: dict = field(default_factory=dict)
    energy_fractions: dict = field(default_factory=dict)


def _share(weights: dict) -> dict:
    tot = sum(weights.values())
    return {k: (v / tot if tot > 0 else 0.0) for k, v in weights.items()}


def participation_factors(A: np.ndarray):
    """Eigenvalues, right eigenvectors and participation factors |p_ki| (state k, mode i) of ``A``."""
    lam, W, V = scipy.linalg.eig(A, left=True, right=True)
    norm = np.einsum("ki,ki->i", W.conj(), V)
    norm = np.where(np.abs(norm) > 0, norm, 1.0)
    P = np.abs(W.conj() * V / norm[None, :])
    return lam, V, P


def _zero_space_participation(A: np.ndarray, tol: float) -> np.ndarray:
    """Diagonal of the spectral projector onto the generalised eigenspace of |λ| <= tol (real part)."""
    T, Z, sdim = scipy.linalg.schur(A.astype(complex), output="complex", sort=lambda e: abs(e) <= tol)
    n = A.shape[0]
    if sdim == 0:
        return np.zeros(n)
    if sdim == n:
        return np.ones(n)
    T11, T12, T22 = T[:sdim, :sdim], T[:sdim, sdim:], T[sdim:, sdim:]
    X = scipy.linalg.solve_sylvester(T11, -T22, -T12)  # T11 X - X T22 = -T12
    Ps = np.zeros((n, n), complex)
    Ps[:sdim, :sdim] = np.eye(sdim)
    Ps[:sdim, sdim:] = X
    return np.real(np.diag(Z @ Ps @ Z.conj().T))


def drivetrain_modes(
    model,
    position_states: Sequence[str] | None = None,
    *,
    wheels: Sequence[str] = (),
    planets: Sequence[str] | None = None,
    rigid_rtol: float = 1e-6,
    mechanical_band: tuple[float, float] = MECHANICAL_BAND,
) -> list[DrivetrainMode]:
    """Modes of ``model.A``, labelled for a drivetrain (module docstring).

    Parameters
    ----------
    model : LinearModel
    position_states : list of str, optional
        States the mode shape is given over (default: body angles and elastic deflections).
    wheels : list of str
        Central bodies whose kinetic energy marks a gear mode (e.g. the sun
        and ring of a planetary); without them no mode is labelled the gear mode.
    planets : list of str, optional
        Planet bodies (default: bodies tagged ``"planet"``).
    rigid_rtol : float
        ``|λ| <= rigid_rtol · max|λ|`` counts as zero.
    mechanical_band : (float, float)
        :attr:`DrivetrainMode.mechanical_share` below the first number: an
        ``'electrical/control pole'``; below the second: ``'electromechanical'``.

    Labels
    ------
    ``'rigid-body'``: free motions of the bodies. ``'electrical/control
    pole'``: poles that live mostly in non-mechanical states (currents,
    controller integrators). ``'electromechanical'``: poles that live in
    both (the mechanical share within ``mechanical_band``). ``'real pole'`` / ``'unstable real pole'``: other
    real poles. ``'planet mode'``: oscillatory, more kinetic energy in the
    planets than in the wheels. ``'gear mode'``: the candidates are the
    oscillatory modes with more than half their kinetic energy in the wheels
    and an elastic/kinetic energy ratio within :data:`GEAR_MODE_ENERGY_BAND`
    (a vibration of the elastic elements stores about as much elastic as
    kinetic energy; modes the machines and controllers carry store little
    elastic energy); of these, the one with the largest share of its elastic
    energy in gear meshes (elastic kind ``"mesh"``), then the largest share of
    its kinetic energy in the wheels, then the lowest frequency. Damping does
    not enter the choice. ``'oscillatory'``: the rest.

    Returns
    -------
    list of DrivetrainMode
        Rigid-body modes first, then by natural frequency.
    """
    names = list(model.state_names)
    idx = {n: i for i, n in enumerate(names)}
    bodies = {b: J for b, J in model.bodies.items() if f"{b}.angle" in idx and f"{b}.speed" in idx}
    elastic = {e: k for e, k in model.elastic.items() if model.elastic_states[e] in idx}
    if position_states is None:
        position_states = [f"{b}.angle" for b in bodies] + [model.elastic_states[e] for e in elastic]
    for s in position_states:
        if s not in idx:
            raise unknown_name("state", s, names)
    ipos = [idx[s] for s in position_states]
    iang = [k for k, s in enumerate(position_states) if s.endswith(".angle")]
    ispeed = [idx[f"{b}.speed"] for b in bodies]
    idefl = [idx[model.elastic_states[e]] for e in elastic]
    mech = sorted(
        set(
            [idx[f"{b}.angle"] for b in bodies]
            + ispeed
            + idefl
            + ipos
            + [i for i, k in enumerate(model.state_kinds) if k == "mechanical"]
        )
    )
    nonmech = [i for i in range(len(names)) if i not in set(mech)]
    Jv = np.array(list(bodies.values()))
    kv = np.array([max(k, 0.0) for k in elastic.values()])
    if planets is None:
        planets = [b for b in bodies if "planet" in model.body_tags.get(b, ())]
    wheels = [b for b in wheels if b in bodies]

    lam, V, Pf = participation_factors(model.A)
    mag = np.abs(lam)
    scale = float(np.max(mag)) if mag.size else 0.0
    zero = mag <= rigid_rtol * scale if scale > 0 else np.ones(mag.shape, bool)

    def describe(v, p, value, label, real_shape=False):
        mshare = float(np.sum(p[mech]) / np.sum(p)) if p is not None and np.sum(p) > 0 else 1.0
        pos = v[ipos]
        ref = pos[iang] if iang else pos
        if ref.size and np.max(np.abs(ref)) > 0:
            k = int(np.argmax(np.abs(ref)))
            pos = pos / (ref[k])
        elif pos.size and np.max(np.abs(pos)) > 0:
            pos = normalise_shape(pos)
        ke_abs = {b: 0.5 * J * abs(v[i]) ** 2 for b, J, i in zip(bodies, Jv, ispeed)}
        pe_abs = {e: 0.5 * k * abs(v[i]) ** 2 for e, k, i in zip(elastic, kv, idefl)}
        me_abs = {b: max(0.5 * float(np.real(np.conj(v) @ H @ v)), 0.0) for b, (_, H) in model.storages.items()}
        E = {"kinetic": sum(ke_abs.values()), "elastic": sum(pe_abs.values()), "magnetic": sum(me_abs.values())}
        ratio = E["elastic"] / E["kinetic"] if elastic and E["kinetic"] > 0 else math.nan
        value = complex(value)
        if label == RIGID_BODY:
            f_n = f_d = zeta = 0.0
        else:
            f_n, f_d = abs(value) / _TWO_PI, abs(value.imag) / _TWO_PI
            zeta = (-value.real / abs(value) if abs(value) > 0 else 0.0) + 0.0
        shape = {s: (float(np.real(a)) if real_shape else complex(a)) for s, a in zip(position_states, pos)}
        return DrivetrainMode(
            frequency_Hz=float(f_n),
            damped_frequency_Hz=float(f_d),
            damping_ratio=float(zeta),
            eigenvalue=value,
            shape=shape,
            kinetic_energy_share=_share(ke_abs),
            label=label,
            elastic_energy_share=_share(pe_abs),
            mechanical_share=mshare,
            energy_ratio=ratio,
            magnetic_energy_share=_share(me_abs),
            energy_fractions=_share(E),
        )

    out: list[DrivetrainMode] = []
    # zero eigenvalues: counted by the spectral projector, rigid shapes from the body-speed part of the eigenspace
    nz = int(np.count_nonzero(zero))
    if nz:
        tol = rigid_rtol * scale
        diag = _zero_space_participation(model.A, tol)
        n_rigid = int(round(float(np.sum(diag[ispeed])))) if ispeed else 0
        n_nonmech = int(round(float(np.sum(diag[nonmech])))) if nonmech else 0
        if n_rigid:
            _, Z, sdim = scipy.linalg.schur(model.A.astype(complex), output="complex", sort=lambda e: abs(e) <= tol)
            S = Z[:, :sdim][ispeed]
            U = np.linalg.svd(np.hstack([S.real, S.imag]), full_matrices=False)[0]
            for k in range(min(n_rigid, U.shape[1])):
                v = np.zeros(len(names))
                shape = U[:, k]
                shape = shape / shape[int(np.argmax(np.abs(shape)))]
                v[ispeed] = shape
                v[[idx[f"{b}.angle"] for b in bodies]] = shape
                out.append(describe(v, None, 0.0, RIGID_BODY, real_shape=True))
        for _ in range(n_nonmech):
            out.append(DrivetrainMode(0.0, 0.0, 0.0, 0j, {}, {}, ELECTRICAL_POLE, {}, 0.0))

    order = [j for j in np.argsort(mag, kind="stable") if not zero[j]]
    meshes = {e for e in elastic if model.elastic_kinds.get(e) == "mesh"}
    candidates = []  # (index in out, ranking key) of wheel-dominated vibrations of the elastic elements
    for j in order:
        is_real = abs(lam[j].imag) <= 1e-9 * mag[j]
        if not is_real and lam[j].imag < 0:
            continue
        v = np.real(V[:, j]) if is_real else V[:, j]
        value = complex(lam[j].real, 0.0) if is_real else complex(lam[j])
        m = describe(v, Pf[:, j], value, OSCILLATORY)
        if m.mechanical_share < mechanical_band[0]:
            label = ELECTRICAL_POLE
        elif m.mechanical_share < mechanical_band[1]:
            label = ELECTROMECHANICAL
        elif is_real:
            label = UNSTABLE_REAL_POLE if value.real > 0 else REAL_POLE
        else:
            e_wheels = sum(m.kinetic_energy_share.get(b, 0.0) for b in wheels)
            e_planets = sum(m.kinetic_energy_share.get(b, 0.0) for b in planets)
            if planets and e_planets > e_wheels:
                label = PLANET_MODE
            else:
                label = OSCILLATORY
                no_elastic = math.isnan(m.energy_ratio)  # no elastic elements in the model
                in_band = GEAR_MODE_ENERGY_BAND[0] < m.energy_ratio < GEAR_MODE_ENERGY_BAND[1]
                if wheels and e_wheels > 0.5 and (no_elastic or in_band):
                    e_mesh = sum(m.elastic_energy_share.get(e, 0.0) for e in meshes)
                    # rounded so that numerical noise does not decide between equal candidates
                    key = (-round(e_mesh, 6), -round(e_wheels, 6), m.frequency_Hz)
                    candidates.append((len(out), key))
        out.append(dataclasses.replace(m, label=label))
    if candidates:
        k = min(candidates, key=lambda c: c[1])[0]
        out[k] = dataclasses.replace(out[k], label=GEAR_MODE)
    rank_order = {RIGID_BODY: 0}
    return sorted(out, key=lambda md: (rank_order.get(md.label, 1), md.frequency_Hz))
