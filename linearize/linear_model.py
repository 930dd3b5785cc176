"""The linear model of a drivetrain at an operating point: matrices, names, transfer functions, modes.

A :class:`LinearModel` is what :func:`~linearize.linearization.linearize`
returns: ``dx' = A dx + B du, dy = C dx + D du`` in physical units, with
the names and units of its signals and the physical facts its modes are
labelled with (body inertias, tangent stiffnesses of the elastic elements,
stored-energy matrices of machines). It hands over a python-control
``StateSpace`` (:meth:`LinearModel.to_control`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from workbench.errors import InputError, unknown_name

from .operating_point import OperatingPoint

__all__ = ["LinearModel", "control_name"]


def control_name(name: str) -> str:
    """The python-control signal name of a workbench name: dots become underscores (``sun.speed`` → ``sun_speed``)."""
    return name.replace(".", "_")


@dataclass(frozen=True, eq=False)
class LinearModel:
    """``dx' = A dx + B du, dy = C dx + D du`` about an operating point, physical units.

    Attributes
    ----------
    A, B, C, D : ndarray
    state_names, input_names, output_names : tuple of str
        Workbench names (dotted); :meth:`to_control` turns dots into underscores.
    state_units, input_units, output_units : tuple of str
    state_scale : ndarray
        The states' declared nominal magnitudes (solver scaling; nothing here depends on it).
    state_kinds : tuple of str
        Each state's declared kind (``"mechanical"``, ``"electrical"``, ``"control"`` or ``""``).
    op : OperatingPoint
    stiffness : str
        ``'frozen'``, ``'mesh-average'`` or ``'full'``.
    bodies : dict
        Body name → total inertia J at its node (kg m²).
    body_tags : dict
        Body name → its tags (e.g. ``("planet",)``).
    elastic : dict
        Elastic element (block) → tangent stiffness d force / d deflection at
        the point (N/m or N m/rad; averaged for ``'mesh-average'``).
    elastic_states, elastic_kinds : dict
        Elastic element → its deflection state, and its kind (``"mesh"``, ``"shaft"``, ...).
    storages : dict
        Block → (kind, H): the Hessian of its stored energy over the states
        (physical units), e.g. a machine's magnetic energy.
    y0 : ndarray
        Outputs at the operating point.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    state_names: tuple
    input_names: tuple
    output_names: tuple
    state_units: tuple
    input_units: tuple
    output_units: tuple
    state_scale: np.ndarray
    state_kinds: tuple
    op: OperatingPoint
    stiffness: str
    bodies: dict
    body_tags: dict
    elastic: dict
    elastic_states: dict
    elastic_kinds: dict
    storages: dict = field(default_factory=dict)
    y0: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def meshes(self) -> dict:
        """Gear meshes (elastic elements of kind ``"mesh"``) → tangent stiffness, N/m."""
        return {k: v for k, v in self.elastic.items() if self.elastic_kinds[k] == "mesh"}

    def index(self, kind: str, name: str) -> int:
        """Position of ``name`` among the ``'state'``, ``'input'`` or ``'output'`` names."""
        names = {"state": self.state_names, "input": self.input_names, "output": self.output_names}[kind]
        try:
            return names.index(name)
        except ValueError:
            raise unknown_name(kind, name, names) from None

    def poles(self) -> np.ndarray:
        """Eigenvalues of A (1/s), sorted by magnitude."""
        lam = scipy.linalg.eigvals(self.A)
        return lam[np.argsort(np.abs(lam), kind="stable")]

    def to_control(self, name: str = "linear_model"):
        """A python-control ``StateSpace`` with named signals (dots replaced by underscores, see :func:`control_name`)."""
        import control

        labels = {}
        for kind, names in (("states", self.state_names), ("inputs", self.input_names), ("outputs", self.output_names)):
            conv = [control_name(n) for n in names]
            if len(set(conv)) != len(conv):
                dup = sorted({c for c in conv if conv.count(c) > 1})
                raise InputError(kind, f"names collide when dots become underscores: {dup}")
            labels[kind] = conv
        return control.ss(self.A, self.B, self.C, self.D, name=name, **labels)

    def transfer(self, input: str, output: str, s) -> np.ndarray:
        """``G(s) = C (sI − A)⁻¹ B + D`` for one input/output pair at the complex points ``s``."""
        i, o = self.index("input", input), self.index("output", output)
        s = np.atleast_1d(np.asarray(s, dtype=complex))
        n = self.A.shape[0]
        return np.array([self.C[o] @ np.linalg.solve(sk * np.eye(n) - self.A, self.B[:, i]) + self.D[o, i] for sk in s])

    def modes(self, *, wheels: Sequence[str] = (), **kwargs) -> list:
        """Modes of A, labelled for a drivetrain (see :func:`~linearize.drivetrain_modes.drivetrain_modes`)."""
        from .drivetrain_modes import drivetrain_modes

        return drivetrain_modes(self, wheels=wheels, **kwargs)

    def gear_mode(self, wheels: Sequence[str], **kwargs):
        """The mode labelled ``'gear mode'`` with the central bodies ``wheels`` (see :meth:`modes`).

        Raises
        ------
        InputError
            If there is none (no oscillatory mode dominated by the wheels).
        """
        from .drivetrain_modes import GEAR_MODE

        for m in self.modes(wheels=wheels, **kwargs):
            if m.label == GEAR_MODE:
                return m
        raise InputError(
            "modes", f"no gear mode: no oscillatory mode has most of its kinetic energy in the wheels {list(wheels)}"
        )
