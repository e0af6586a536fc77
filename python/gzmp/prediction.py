"""The pattern with the legs' angular momentum predicted from the plan
(``shared/notes/walking.md``), for plotting and planning without a walk.

The generator's output equation p = C X + d previews a known ZMP offset d. Along a walking plan
the angular momentum of the swinging legs is known in advance: with both soles, the COM (the
pattern's x, y at the constant height) and an upright base prescribed, the stance kinematics
gives q(t), v(t) and H_known(t) (:func:`gzmp.predict_momentum`). The COM pattern depends on d and
d on the COM: the two are iterated to a fixed point — once, in Rust, by the :class:`gzmp.Walker`
a walk is made of. :func:`plan_with_predicted_momentum` asks a Walker for it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Generator, Robot, Trajectory, Walker

__all__ = ["PredictedPlan", "plan_with_predicted_momentum"]


@dataclass(frozen=True)
class PredictedPlan:
    """A pattern generated with the predicted leg momentum as its known ZMP offset."""

    pattern: Trajectory
    """The generator's pattern for the settled offset."""
    prediction: dict[str, Any]
    """The settled prediction: ``zmp_offset``, ``ham``, ``ham_rate`` (N, 2)."""
    passes: int
    """Predictions made (the first one is for the pattern without offset)."""
    changes: list[float]
    """max |Δd| [m] between consecutive offsets, one per pass after the first."""

    @property
    def zmp_offset(self) -> NDArray[np.float64]:
        """The offset d the pattern was generated with, (N, 2) [m]."""
        return np.asarray(self.pattern.zmp_offset)


def plan_with_predicted_momentum(
    robot: Robot,
    generator: Generator,
    plan: Any,
    *,
    tolerance: float | None = None,
    max_passes: int | None = None,
) -> PredictedPlan:
    """The prediction ↔ pattern fixed point of ``plan`` (a :class:`gzmp.FootstepPlan` or any
    plan with ``zmp_reference(dt)`` and ``swing_trajectories(dt)``) for ``robot`` and
    ``generator`` (the sole trajectories sampled at the generator's period); ``tolerance`` [m]
    and ``max_passes`` default to ``gzmp.defaults()["walk"]``'s.

    Raises ``NotConvergedError`` (from ``gzmp.errors``) when ``max_passes`` are not enough,
    ``InvalidArgumentError`` when the plan cannot be reached by the robot's legs or the
    iteration diverges.
    """
    dt = generator.dt
    zmp_ref = plan.zmp_reference(dt)
    feet = plan.swing_trajectories(dt)
    settings: dict[str, Any] = {"predicted": True}
    if tolerance is not None:
        settings["prediction_tolerance"] = float(tolerance)
    if max_passes is not None:
        settings["prediction_passes"] = int(max_passes)
    walker = Walker.from_arrays(
        robot, generator, zmp_ref, feet.left, feet.right, generator.com_height, dt=dt,
        settings=settings,
    )  # fmt: skip
    known = walker.known_momentum
    assert known is not None
    pattern = generator.run(zmp_ref, zmp_offset=known["zmp_offset"])
    report = walker.prediction
    return PredictedPlan(pattern, dict(known), report["passes"], list(report["changes"][1:]))
