"""Drivetrain workbench: transient simulation and NVH analysis of electric drivetrains.

Components (blocks and composites with flanges, electrical connectors and
signal ports) are connected into one :class:`System`, a symbolic DAE with
named states, parameters, inputs and outputs, and run by :func:`simulate`
(one front, backends IDAS, CVODES, compiled RK4 and sampled-data control)
into :class:`Results`.
"""

from workbench.block import (
    Block,
    Body,
    Elastic,
    Equations,
    Flange,
    FlangeSymbols,
    Parameter,
    Port,
    PowerPort,
    Storage,
    Symbols,
    Variable,
    dc_port,
    dq_port,
)
from workbench.composite import Composite
from workbench.errors import InputError, RunInterrupted, SolverError, WorkbenchError
from workbench.results import Results
from workbench.solvers import CVODES, IDAS, RK4, Sampled, simulate, solver_options
from workbench.system import System

__version__ = "0.2.0"

__all__ = [
    "Block",
    "Body",
    "Composite",
    "Elastic",
    "Equations",
    "Flange",
    "FlangeSymbols",
    "Parameter",
    "Port",
    "PowerPort",
    "Storage",
    "Symbols",
    "Variable",
    "dc_port",
    "dq_port",
    "InputError",
    "SolverError",
    "RunInterrupted",
    "WorkbenchError",
    "Results",
    "simulate",
    "solver_options",
    "IDAS",
    "CVODES",
    "RK4",
    "Sampled",
    "System",
]
