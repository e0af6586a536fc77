"""Planning with the legs' angular momentum predicted from the plan (``shared/notes/walking.md``).

The generator's output equation p = C X + d previews a known ZMP offset d. Along a walking plan,
the angular momentum of the swinging legs is known in advance: with both soles (footsteps and
swing trajectories), the COM (the pattern's x, y at the constant height) and an upright base
prescribed, the 18 coordinates of a legs-only biped are fixed — a bigger robot holds the rest
at its posture — so q(t), v(t) and H_known(t) follow from kinematics
(:func:`gzmp.predict_momentum`, in Rust). The COM pattern depends on d and d on the
COM, so the two are iterated: prediction → pattern with d = S Ḣ_known/(M g) → prediction, until
d changes by less than a tolerance.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Generator, Robot, Trajectory, predict_momentum
from gzmp.footsteps import FootstepPlan

__all__ = ["PredictedPlan", "plan_with_predicted_momentum"]


@dataclass(frozen=True)
class PredictedPlan:
    """A pattern generated with the predicted leg momentum as its known ZMP offset."""

    pattern: Trajectory
    """The generator's pattern for the last offset."""
    prediction: dict[str, Any]
    """The last prediction (q, v, h, h_rate, ham, ham_rate, zmp_offset, …)."""
    passes: int
    """Predictions made (the first one is for the pattern without offset)."""
    changes: list[float]
    """max |Δd| [m] between consecutive offsets, one per pass after the first."""

    @property
    def zmp_offset(self) -> NDArray[np.float64]:
        """The offset d the pattern was generated with, (N, 2) [m]."""
        return np.asarray(self.pattern.zmp_offset)


DIVERGED_OFFSET = 1.0
"""A change of the ZMP offset between passes larger than this [m] (beyond any sole) means the
iteration diverges."""


def plan_with_predicted_momentum(
    robot: Robot,
    generator: Generator,
    plan: FootstepPlan,
    *,
    tolerance: float = 1e-4,
    max_passes: int = 20,
) -> PredictedPlan:
    """Iterates prediction and pattern until the offset moves by less than ``tolerance`` [m]
    (``[walk] prediction_tolerance``), at most ``max_passes`` predictions
    (``[walk] prediction_max_passes``).

    Raises ``NotConvergedError`` (from ``gzmp.errors``) when ``max_passes`` are not enough or
    the iteration diverges (the change grows pass after pass, or passes 1 m), and
    ``InvalidArgumentError`` when the plan cannot be reached by the robot's legs (naming the
    sample, the binding joint limit and a setting to try).
    """
    from gzmp.errors import NotConvergedError

    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    if max_passes < 1:
        raise ValueError(f"max_passes must be ≥ 1, got {max_passes}")
    dt = generator.dt
    zmp_ref = plan.zmp_reference(dt)
    feet = plan.swing_trajectories(dt)
    height = np.full(len(zmp_ref), generator.com_height)
    offset = np.zeros_like(zmp_ref)
    pattern = generator.run(zmp_ref)
    changes: list[float] = []
    q_guess = None
    for passes in range(1, max_passes + 1):
        com = np.column_stack([pattern.com, height])
        prediction = predict_momentum(
            robot,
            com,
            feet.left.position,
            feet.left.yaw,
            feet.right.position,
            feet.right.yaw,
            dt,
            q_guess=q_guess,
        )
        q_guess = prediction["q"]  # each sample starts from its last solution
        new_offset = prediction["zmp_offset"]
        moved = np.abs(new_offset - offset).max(axis=1)
        change = float(moved.max())
        offset = new_offset
        pattern = generator.run(zmp_ref, zmp_offset=offset)
        if passes > 1:
            changes.append(change)
            if change < tolerance:
                return PredictedPlan(pattern, prediction, passes, changes)
            growing = len(changes) >= 3 and changes[-1] > changes[-2] > changes[-3]
            if change > DIVERGED_OFFSET or (growing and change > 100 * tolerance):
                raise NotConvergedError(
                    f"the momentum prediction diverges: the ZMP offset changed by "
                    f"{', '.join(f'{c:.2e}' for c in changes)} m over passes 2-{passes} "
                    f"(largest change at t = {float(np.argmax(moved)) * dt:.3f} s); the legs' "
                    f"predicted momentum moves the pattern more than the pattern settles it: a "
                    f"stance near straight knees (try a lower [generator] com_height) or a "
                    f"gait too fast for the robot (try a longer [plan] single_support), or walk "
                    f"without it ([walk] predicted = false)"
                )
    last = f"last change of the ZMP offset {changes[-1]:.2e} m" if changes else "no change yet"
    raise NotConvergedError(
        f"the momentum prediction did not settle within {max_passes} passes ({last}, "
        f"tolerance {tolerance:.1e} m); raise [walk] prediction_max_passes or "
        f"prediction_tolerance"
    )
