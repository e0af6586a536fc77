"""gzmp — walking pattern generation by ZMP preview control.

Kajita's table-cart preview control and Park & Youm's *general* ZMP preview control, which
adds the horizontal angular momentum about the COM as a pattern variable so that the ZMP
equation is exact for the full multibody dynamics. The numerics run in Rust (``gzmp._gzmp``).

>>> import gzmp
>>> robot = gzmp.robots.biped12()
>>> gen = gzmp.Generator("general", dt=0.005, com_height=0.3, mass=robot.mass, lambda_h=10.0)
>>> plan = gzmp.FootstepPlan()
>>> traj = gen.run(plan.zmp_reference(gen.dt))
>>> traj.com.shape
(2200, 2)

A whole walk: ``gzmp.run(config) -> gzmp.Walk``; the online walk in a loop of one's own:
``gzmp.Walker(config)`` (``start``, then ``tick(q, v)`` every ``walker.dt``); the pattern
controller alone: ``gzmp.Controller(robot)``.
"""

from __future__ import annotations

from gzmp import errors, robots
from gzmp._gzmp import (
    MAX_PREVIEW_STEPS,
    Controller,
    ControlOutput,
    FootTarget,
    Gains,
    Generator,
    Model,
    PatternSample,
    Plan,
    Robot,
    Simulator,
    Targets,
    Trajectory,
    Walker,
    __version__,
    controller_defaults,
    defaults,
    predict_momentum,
)
from gzmp.errors import (
    ConcurrentUseError,
    ConfigError,
    ConfigWarning,
    EmptyQueueError,
    GzmpError,
    InternalError,
    InvalidArgumentError,
    InvalidModelError,
    ModelWarning,
    NoStabilizingSolutionError,
    NotConvergedError,
    ReplanError,
    RobotFellError,
    SimulationDivergedError,
    UnreachableTargetError,
)
from gzmp.footsteps import FootstepPlan, paper_walk

_SUBMODULES = (
    "analysis", "animation", "bench", "cli", "config", "experiments", "footsteps", "planning",
    "plotting", "prediction", "progress", "replanning", "scenario", "studies",
    "viewer", "walk_figures", "walking",
)  # fmt: skip
_FUNCTIONS = {
    "sweep": "gzmp.studies",
    "tune": "gzmp.studies",
    "run": "gzmp.walking",
    "Walk": "gzmp.walking",
    "view": "gzmp.viewer",
}


def __getattr__(name: str) -> object:
    """Submodules load on first use (``gzmp.config``, ``gzmp.walking``, …): importing gzmp
    stays fast and matplotlib is not imported until something is drawn."""
    import importlib

    if name in _SUBMODULES:
        return importlib.import_module(f"gzmp.{name}")
    if name in _FUNCTIONS:  # gzmp.sweep(...), gzmp.tune(...)
        return getattr(importlib.import_module(_FUNCTIONS[name]), name)
    raise AttributeError(f"module 'gzmp' has no attribute {name!r}")


__all__ = [
    "MAX_PREVIEW_STEPS",
    "ConcurrentUseError",
    "ConfigError",
    "ConfigWarning",
    "ControlOutput",
    "Controller",
    "EmptyQueueError",
    "FootTarget",
    "FootstepPlan",
    "Gains",
    "Generator",
    "GzmpError",
    "InternalError",
    "InvalidArgumentError",
    "InvalidModelError",
    "Model",
    "ModelWarning",
    "NoStabilizingSolutionError",
    "NotConvergedError",
    "PatternSample",
    "Plan",
    "ReplanError",
    "Robot",
    "RobotFellError",
    "SimulationDivergedError",
    "Simulator",
    "Targets",
    "Trajectory",
    "UnreachableTargetError",
    "Walk",
    "Walker",
    "__version__",
    "controller_defaults",
    "defaults",
    "errors",
    "paper_walk",
    "predict_momentum",
    "robots",
    "run",
]
