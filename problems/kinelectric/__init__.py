"""The KinelectricDrive of Franck et al. (Energies 2021, 14, 1108): parameters and scenarios."""

from problems.kinelectric.parameters import KinelectricDrive, StartupScenario
from problems.kinelectric.startup import (
    StartupProblem,
    build_startup_system,
    startup_problem,
    startup_problem_torque_sources,
)

__all__ = [
    "KinelectricDrive",
    "StartupScenario",
    "StartupProblem",
    "build_startup_system",
    "startup_problem",
    "startup_problem_torque_sources",
]
