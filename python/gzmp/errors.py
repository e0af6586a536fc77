"""Exceptions raised by gzmp.

Every gzmp error derives from :class:`GzmpError`. Errors that are the caller's fault (bad
arguments, weights that admit no stabilizing controller, stepping without a reference) also
derive from :class:`ValueError`, so ``except ValueError`` works as it would for numpy.
:class:`ModelWarning` is the warning category of what a model loader tolerated.
"""

from __future__ import annotations

__all__ = [
    "ConcurrentUseError",
    "ConfigError",
    "ConfigWarning",
    "EmptyQueueError",
    "GzmpError",
    "InternalError",
    "InvalidArgumentError",
    "InvalidModelError",
    "ModelWarning",
    "NoStabilizingSolutionError",
    "NotConvergedError",
    "ReplanError",
    "RobotFellError",
    "SimulationDivergedError",
    "UnreachableTargetError",
]


class GzmpError(Exception):
    """Base class of every gzmp error."""


class InvalidArgumentError(GzmpError, ValueError):
    """An argument has the wrong shape, type, sign or a non-finite value; the message names it."""


class ConfigError(InvalidArgumentError):
    """A configuration file (TOML) or mapping is wrong: a missing file, a misspelt key, a value of
    the wrong type or out of range; the message names the file, the section and the key."""


class ConfigWarning(UserWarning):
    """A configuration is valid but questionable, e.g. a generator mass that is not the
    robot's; the message names the table and the key."""


class NoStabilizingSolutionError(GzmpError, ValueError):
    """The Riccati equation has no stabilizing solution for these weights (e.g. λ_H = 0)."""


class InvalidModelError(GzmpError, ValueError):
    """A robot model (URDF) is malformed; the message names the link or joint."""


class ModelWarning(UserWarning):
    """A robot model loaded, but with something physically questionable or missing: a point mass,
    a semi-definite or round-off-negative inertia (clamped), moments violating the triangle
    inequality, a massless link with inertia, a collision mesh that could not be loaded. The
    message lists them, each naming the link; ``Model.warnings`` has them all. Silence it with
    ``warnings.simplefilter("ignore", gzmp.ModelWarning)``; ``strict=True`` refuses instead."""


class NotConvergedError(GzmpError, RuntimeError):
    """An iterative solver stopped before reaching its tolerance."""


class SimulationDivergedError(GzmpError, RuntimeError):
    """A simulation step produced a non-finite or runaway state; the message names the step."""


class EmptyQueueError(GzmpError, ValueError):
    """``Generator.step`` was called with no reference queued."""


class UnreachableTargetError(InvalidArgumentError):
    """The footstep planner cannot reach a target within the robot's step limits and its step
    budget (or a given footstep breaks the limits); the message says which limit and by how
    much."""


class ReplanError(InvalidArgumentError):
    """A replan a walk cannot take: one that starts in the past (before the next generator
    sample), changes a foothold already stood on, or arrives malformed; the message says which."""


class ConcurrentUseError(GzmpError, RuntimeError):
    """A stateful object (a :class:`gzmp.Walker`, a :class:`gzmp.Controller`) was called from a
    second thread while a first was inside one of its methods; give each thread its own."""


class InternalError(GzmpError, RuntimeError):
    """A bug in gzmp (a Rust panic caught at the boundary). Please report it."""


class RobotFellError(GzmpError, RuntimeError):
    """The robot fell during a closed-loop walk (asked for with ``raise_on_fall=True``).

    Attributes: ``time`` [s] when the fall was detected, ``reason`` (which criterion: COM
    height, base tilt, a diverged simulation, or the ZMP off the support polygon), and the
    ``log`` and ``metrics`` of the walk up to then.
    """

    def __init__(self, time: float, reason: str, log: object = None, metrics: object = None):
        super().__init__(f"the robot fell at t = {time:.3f} s: {reason}")
        self.time = time
        self.reason = reason
        self.log = log
        self.metrics = metrics

    def __reduce__(self) -> tuple[type, tuple[float, str, object, object]]:
        # picklable across process pools and Ray (the default would pass only the message)
        return (type(self), (self.time, self.reason, self.log, self.metrics))
