"""The zero-order hold between a digital controller and the plant."""

from __future__ import annotations

from workbench.block import Block, Equations, Port, Symbols


class SampleHold(Block):
    """Zero-order hold between a digital controller's output and the plant.

    Wire the controller's output to ``command`` and ``value`` to the plant.
    The sampled-data backend (:class:`~workbench.solvers.sampled.Sampled`)
    drives the input ``held`` (an external input by design) with the command
    sampled at each control instant, delayed as set there. Outputs: ``value``
    (the held command, applied) and ``sampled`` (the command the controller
    computes now).

    Parameters
    ----------
    name : str
    unit : str
        Unit of the command.
    """

    is_sample_hold = True
    """Marks the blocks the sampled backend drives (continuous backends refuse systems with them)."""

    def __init__(self, name: str, unit: str = "1"):
        self._unit = unit
        super().__init__(name)

    def inputs(self):
        return [
            Port("command", self._unit, doc="command computed by the digital controller"),
            Port("held", self._unit, doc="held value (driven by the sampled backend)", external=True),
        ]

    def outputs(self):
        return [
            Port("value", self._unit, doc="held command applied to the plant"),
            Port("sampled", self._unit, doc="the controller's command now (before the hold)"),
        ]

    def equations(self, s: Symbols) -> Equations:
        return Equations(out={"value": s.u["held"] + 0 * s.t, "sampled": s.u["command"] + 0 * s.t})


def hold_connections(control_output: str, hold: str, plant_input: str) -> list[tuple[str, str]]:
    """``control_output → hold.command`` and ``hold.value → plant_input``."""
    return [(control_output, f"{hold}.command"), (f"{hold}.value", plant_input)]
