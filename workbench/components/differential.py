"""An open (bevel) differential: the cage drives two side shafts with equal torque.

Flanges ``cage`` (the crown wheel and cage), ``left`` and ``right`` (the
side gears). The ideal open differential imposes the Willis relation of a
planetary with stationary ratio −1::

    w_left + w_right = 2 w_cage

with one Lagrange multiplier ``torque`` (N m): the side gears receive
``T`` each and the cage ``−2 T`` (generalised torques ``Gᵀ T``, ``G = [1, 1, −2]``,
so the constraint does no work). Whatever the side shafts' speeds, the
torque splits equally: ``T_left = T_right = T_cage / 2``, the property that
lets one wheel spin on ice. The spider gears are massless; their inertia
and the side gears' mesh compliance are left out (say so where it matters:
they add modes far above the driveline shuffle). Imposed on acceleration
level with Baumgarte stabilisation (index 1).
"""

from __future__ import annotations

from workbench.block import Block, Equations, Flange, Port, Symbols, Variable
from workbench.components.constraints import speed_constraints


class Differential(Block):
    """Ideal open differential (module docstring).

    Outputs ``left_torque``, ``right_torque`` (N m, torque on each side
    gear), ``cage_torque`` (N m, on the cage) and ``willis_residual``
    (rad/s, ``w_left + w_right − 2 w_cage``).

    Parameters
    ----------
    name : str
    baumgarte : float
        κ, 1/s.
    """

    def __init__(self, name: str, *, baumgarte: float = 200.0):
        self._kappa = float(baumgarte)
        super().__init__(name)

    def flanges(self):
        return [
            Flange("cage", "crown wheel and cage"),
            Flange("left", "left side gear"),
            Flange("right", "right side gear"),
        ]

    def algebraics(self):
        return [Variable("torque", "N m", 0.0, 100.0, "torque on each side gear")]

    def outputs(self):
        return [
            Port("left_torque", "N m", doc="torque of the differential on the left side gear"),
            Port("right_torque", "N m", doc="torque of the differential on the right side gear"),
            Port("cage_torque", "N m", doc="torque of the differential on the cage"),
            Port("willis_residual", "rad/s", doc="w_left + w_right - 2 w_cage; zero for an exact solution"),
        ]

    def equations(self, s: Symbols) -> Equations:
        row = ("torque", "willis", {"left": 1.0, "right": 1.0, "cage": -2.0})
        on, alg = speed_constraints(s, [row], self._kappa, ("cage", "left", "right"))
        residual = s.flange("left").speed + s.flange("right").speed - 2 * s.flange("cage").speed
        return Equations(
            alg=alg,
            torque={f: -t for f, t in on.items()},
            out={
                "left_torque": on["left"],
                "right_torque": on["right"],
                "cage_torque": on["cage"],
                "willis_residual": residual,
            },
        )
