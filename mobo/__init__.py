"""mobo: multi-objective behaviour fusion for robot obstacle avoidance.

The public names are listed in ``__all__``; see README.md for a tour and
docs/formulation.md for the mathematics.
"""

from mobo.controller import Command, Controller, FaultModel, Observation, RobotSpec
from mobo.exceptions import (
    ConfigError,
    MissingDependency,
    MoboError,
    ScenarioError,
    SolverError,
    SolverNotFound,
    UnknownNameError,
)
from mobo.geometry import arc_distance
from mobo.reliability import k_out_of_n
from mobo.scenario import build_world, list_scenarios, load_scenario
from mobo.simulate import Episode, simulate

__version__ = "0.1.0"

__all__ = [
    "Command",
    "ConfigError",
    "Controller",
    "Episode",
    "FaultModel",
    "MissingDependency",
    "MoboError",
    "Observation",
    "RobotSpec",
    "ScenarioError",
    "SolverError",
    "SolverNotFound",
    "UnknownNameError",
    "__version__",
    "arc_distance",
    "build_world",
    "k_out_of_n",
    "list_scenarios",
    "load_scenario",
    "simulate",
]
