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
        c, left, right = s.flange("cage"), s.flange("left"), s.flange("right")
        T = s.z["torque"]
        speed_c = left.speed + right.speed - 2 * c.speed
        accel_c = left.accel + right.accel - 2 * c.accel
        on = {"cage": -2 * T, "left": T, "right": T}
        return Equations(
            alg={"willis": accel_c + self._kappa * speed_c},
            torque={k: -v for k, v in on.items()},
            out={"left_torque": T, "right_torque": T, "cage_torque": -2 * T, "willis_residual": speed_c},
        )
