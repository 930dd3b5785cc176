"""Continuous stand-ins for sampling delays (for linearisation of sampled-data loops).

:class:`PadeDelay` is the first-order Padé approximation of a pure delay
``tau``::

    G(s) = (1 - s tau/2) / (1 + s tau/2)
    d x/dt = (2/tau) (u - x),     y = 2 x - u

Unit gain at all frequencies, phase ``-2 atan(w tau/2)`` (≈ ``-w tau`` for
``w tau << 1``). A digital controller with zero-order hold and a one-sample
computation delay acts, up to the Nyquist frequency, like its continuous law
followed by a delay of 1.5 sample periods (1 for the computation, 1/2 for the
hold); :func:`workbench.sampled` runs the exact sampled system, this block is
for the linear models the tuning NLPs use.
"""

from __future__ import annotations

from workbench.block import Block, Equations, Parameter, Port, Symbols, Variable


class PadeDelay(Block):
    """First-order Padé delay ``(1 - s tau/2)/(1 + s tau/2)`` (module docstring).

    Parameters
    ----------
    name : str
    tau : float
        Delay, s (> 0).
    unit : str
        Unit of the delayed signal.
    scale : float
        Nominal magnitude of the signal (state scaling).
    """

    def __init__(self, name: str, tau: float, unit: str = "1", *, scale: float = 1.0):
        self._unit, self._scale = unit, scale
        super().__init__(name, tau=tau)

    def states(self):
        return [
            Variable("x", self._unit, 0.0, self._scale, "Padé delay state (steady state: the input)", kind="control")
        ]

    def parameters(self):
        return [Parameter("tau", 1e-4, "s", 1e-12, 1e3, "delay")]

    def inputs(self):
        return [Port("u", self._unit, doc="signal before the delay")]

    def outputs(self):
        return [Port("y", self._unit, doc="delayed signal")]

    def equations(self, s: Symbols) -> Equations:
        x, u = s.x["x"], s.u["u"]
        return Equations(ode={"x": 2.0 / s.p["tau"] * (u - x)}, out={"y": 2.0 * x - u})
