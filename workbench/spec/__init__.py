"""Declarative drivetrain specs: a TOML file that says what a Python script would build and run.

A spec file maps one-to-one onto the Python API (``docs/spec.md`` documents the schema):

* ``[components.<name>]`` with ``type = "<Type>"`` and arguments: the constructor call
  ``Type("<name>", **arguments)`` of the class registered under that type name
  (:mod:`workbench.spec.registry`); an argument that is an object (a gear pair, a stiffness
  table, PMSM maps, a control design) is a table with ``factory = "<name>"``, inline or a
  ``[data.<name>]`` table referred to as ``"@<name>"``;
* ``connections = [["a.flange", "b.flange"], ...]``: the ``System`` connections;
* ``[scenario]``: the external inputs over time (``simulate(inputs=...)``), which also makes
  them ``System(external=...)``;
* ``[define]`` and ``[derived]``: parameters derived from others at run time
  (``System(derived=...)``), as arithmetic expressions;
* ``[params]``: run-time overrides (``simulate(params=...)``);
* ``[run]``: ``t_end``, ``fs``, the solver and its settings, ``sampled`` (digital control),
  the recorded ``channels``;
* ``[cases.<name>]``: variants of the above (components replaced or added, connections
  added, expressions and parameters changed), one run each.

Values are plain numbers in SI (the unit the argument declares) or strings with a unit,
``"0.01 kg m^2"``, ``"3000 rpm"`` (:mod:`workbench.spec.quantities`). Every error names the
file, the line and the item (:mod:`workbench.spec.locate`), e.g.
``drivetrain.toml:14: components.shaft.c: expected a torsional stiffness in N m/rad, got "5 kg" (a mass)``.

``workbench check FILE.toml`` validates a spec; ``workbench run FILE.toml`` runs it
(:class:`~workbench.spec.problem.SpecProblem`, a :class:`~workbench.problem.Problem`).
"""

from workbench.spec.load import Case, RunSettings, Spec, SpecError, read_spec
from workbench.spec.locate import Locator, item_text
from workbench.spec.problem import SpecProblem, load_spec, run_summary
from workbench.spec.quantities import Quantity, parse_quantity, parse_unit
from workbench.spec.registry import (
    COMPONENT_TYPES,
    FACTORIES,
    Constructor,
    component_types,
    factories,
    register_component,
    register_factory,
)

__all__ = [
    "COMPONENT_TYPES",
    "FACTORIES",
    "Case",
    "Constructor",
    "Locator",
    "Quantity",
    "RunSettings",
    "Spec",
    "SpecError",
    "SpecProblem",
    "component_types",
    "factories",
    "item_text",
    "load_spec",
    "parse_quantity",
    "parse_unit",
    "read_spec",
    "register_component",
    "register_factory",
    "run_summary",
]
