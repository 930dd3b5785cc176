"""Composites: components made of components, under one name prefix.

A :class:`Composite` (a planetary gear of meshes and planets, a drive of
machine, inverter and controller) is built from member blocks (or
composites) whose names start with the composite's name and a dot, so two
composites of one kind can share a system (``"front.gear.sp1"``,
``"rear.gear.sp1"``). It declares:

* :meth:`Composite.members` -- the member blocks and composites;
* :meth:`Composite.connections` -- the wiring among them and to its own
  exported connectors, as ``(a, b)`` pairs of qualified names, exactly as a
  :class:`~workbench.system.System` takes them;
* its exported connectors: :meth:`Composite.flanges` (junction points that
  internal connections join member flanges to), :meth:`Composite.inputs`
  (an exported input fans out to the member inputs it is connected to),
  :meth:`Composite.outputs` (an exported output is one member output under
  the composite's name; it is also recorded as a channel) and
  :meth:`Composite.connectors` (electrical connectors over exported ports).

From outside, a composite is used like a block: ``connect("gear.sun",
"sun.flange")``, ``("pmsm.torque", "ctrl.torque")``. The system flattens
it: its members become blocks of the system, its junctions join nodes, its
exported ports pass signals through. A composite has no equations of its
own; where a part has physics, it is a member block.

Example (a shaft of two spring-damper halves with a body between)::

    class TwoPieceShaft(Composite):
        def __init__(self, name, c, d, J_mid):
            super().__init__(name)
            self.parts = [SpringDamper(f"{name}.half1", c=2 * c, d=2 * d), Inertia(f"{name}.mid", J_mid),
                          SpringDamper(f"{name}.half2", c=2 * c, d=2 * d)]

        def members(self):
            return self.parts

        def flanges(self):
            return [Flange("a"), Flange("b")]

        def connections(self):
            n = self.name
            return [(f"{n}.a", f"{n}.half1.a"), (f"{n}.half1.b", f"{n}.mid.flange"),
                    (f"{n}.mid.flange", f"{n}.half2.a"), (f"{n}.half2.b", f"{n}.b")]
"""

from __future__ import annotations

from workbench.block import Block, Flange, Port, PowerPort, check_name


class Composite:
    """Base class of composites (module docstring).

    Parameters
    ----------
    name : str
        The prefix of every member's name (dotted names allowed).
    """

    def __init__(self, name: str):
        self.name = check_name("name", name, dotted=True)

    def members(self) -> list[Block | Composite]:  # pragma: no cover - abstract
        raise NotImplementedError

    def connections(self) -> list[tuple[str, str]]:
        return []

    def flanges(self) -> list[Flange]:
        return []

    def inputs(self) -> list[Port]:
        return []

    def outputs(self) -> list[Port]:
        return []

    def connectors(self) -> list[PowerPort]:
        return []

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r})"
