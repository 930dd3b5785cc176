"""Every layout of a simple planetary stage, built from connectors and checked against physics."""

from problems.planetary_layouts.layouts import (
    CASES,
    LayoutSet,
    PlanetaryLayoutsProblem,
    build,
    planetary_layouts_problem,
)

__all__ = ["CASES", "LayoutSet", "PlanetaryLayoutsProblem", "build", "planetary_layouts_problem"]
