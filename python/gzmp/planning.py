"""Footstep placement to a goal: from the initial stance, and from the stance a replan keeps.

Two things live here, both in the world frame of :mod:`gzmp.footsteps` (x forward, y left, z
up; SI units; yaw counter-clockwise, unwrapped):

* :func:`plan_footsteps` / :func:`plan_to_target`: a planner from the current stance to a
  target pose ``(x, y, yaw)`` of the stance centre (the midpoint of the two sole centres and
  their mean heading), within the robot's step limits (:class:`gzmp.robots.StepLimits`).
  Each step places the swinging foot where its own target foothold would be, expressed in
  the frame of the standing foot and clipped to the step region (a box or an ellipse in
  step space, the heading change first), so steps go forwards, backwards, sideways,
  diagonally or turn on the spot as the target needs. Far from the target (more than three
  strides) the feet head for it, near it they turn to the target heading; the walk ends with
  the feet side by side at the target (a closing step where needed). A target the limits
  cannot reach within ``max_steps`` is an :class:`~gzmp.errors.UnreachableTargetError`.

* :func:`footholds_from`: the footholds to a target from the stance a replan of a
  :class:`gzmp.Plan` keeps (:meth:`gzmp.Plan.stance_at`), for :meth:`gzmp.Plan.replanned`.

The walks they make are :class:`gzmp.Plan` objects: footholds and times, whose ZMP reference, sole
trajectories (retargeted swings included), support polygons and replans are computed in Rust.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Plan
from gzmp.errors import InvalidArgumentError, UnreachableTargetError
from gzmp.footsteps import LEFT, RIGHT, FootstepPlan, Retarget
from gzmp.robots import StepLimits

__all__ = [
    "Retarget",
    "StepRegion",
    "plan_footsteps",
    "plan_to_target",
]

FloatArray = NDArray[np.float64]

_TOL = 1e-6  # [m] / [rad]: a foot within this of its target has arrived
FAR_STRIDES = 3.0
"""Farther than this many strides from the target the feet head for it; nearer they turn to the
target heading."""
SOLE_GAP = 0.005
"""[m] least gap the planner leaves between the two soles (rotated soles are checked exactly)."""


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _pose(name: str, value: Any) -> FloatArray:
    try:
        pose = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name} must be [x, y, yaw], got {value!r}") from None
    if pose.shape != (3,) or not np.all(np.isfinite(pose)):
        raise InvalidArgumentError(f"{name} must be 3 finite numbers [x, y, yaw], got {value!r}")
    return pose


def _corners(pose: Sequence[float], size: tuple[float, float]) -> list[tuple[float, float]]:
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * size[0], 0.5 * size[1]
    return [
        (x + c * u - s * v, y + s * u + c * v)
        for u, v in ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw))
    ]


def soles_overlap(
    a: Sequence[float], b: Sequence[float], size: tuple[float, float], gap: float = 0
) -> bool:
    """True when two sole boxes of ``size`` (length, width) [m] at poses ``a``, ``b``
    ``[x, y, yaw]`` come closer than ``gap`` [m] (separating axes of the two rectangles)."""
    reach = math.hypot(*size) + gap
    if (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 >= reach * reach:
        return False
    ca, cb = _corners(a, size), _corners(b, size)
    for yaw in (float(a[2]), float(b[2])):
        c, s = math.cos(yaw), math.sin(yaw)
        for ux, uy in ((c, s), (-s, c)):
            pa = [x * ux + y * uy for x, y in ca]
            pb = [x * ux + y * uy for x, y in cb]
            if max(pa) + gap <= min(pb) or max(pb) + gap <= min(pa):
                return False
    return True


@dataclass(frozen=True)
class StepRegion:
    """Where one step may land, in step space: ``dx`` forward and ``dy`` towards the swinging
    foot's side, both in the frame of the standing foot, and ``dyaw`` (positive: the swinging
    foot turns away from the standing one); a box, or (``ellipse``) the ellipsoid through the
    box's extremes centred on ``(0, width, 0)``, so a step cannot be long, wide and turning at
    once. From resolved :class:`gzmp.robots.StepLimits`;
    ``forward`` and ``backward`` may be shortened to a walk's stride (:meth:`for_walk`)."""

    forward: float
    backward: float
    outward: float
    inward: float
    turn: float
    width: float
    ellipse: bool

    @classmethod
    def of(cls, limits: StepLimits) -> StepRegion:
        """The region of resolved ``limits`` (every value set)."""
        return _region(limits)

    @classmethod
    def _of(cls, limits: StepLimits) -> StepRegion:
        unset = [f.name for f in dataclasses.fields(limits) if getattr(limits, f.name) is None]
        if unset:
            raise InvalidArgumentError(
                f"step limits {', '.join(unset)} unset: resolve them against a robot "
                f"(StepLimits.resolved(robot))"
            )
        return cls(
            forward=float(limits.forward),  # type: ignore[arg-type]
            backward=float(limits.backward),  # type: ignore[arg-type]
            outward=float(limits.outward),  # type: ignore[arg-type]
            inward=float(limits.inward),  # type: ignore[arg-type]
            turn=float(limits.turn),  # type: ignore[arg-type]
            width=float(limits.width),  # type: ignore[arg-type]
            ellipse=limits.shape == "ellipse",
        )

    def for_walk(self, stride: float) -> StepRegion:
        """This region with its forward and backward reach cut to ``stride`` [m] (> 0)."""
        if stride <= 0 or (stride >= self.forward and stride >= self.backward):
            return self
        return _cut(self, stride)

    def _scale(self, dx: float, dy: float, dyaw: float) -> float:
        """(dx/a)² + ((dy − width)/b)² + (dyaw/turn)² with the semi-axes of the octant."""
        a = self.forward if dx >= 0 else self.backward
        u = dy - self.width
        b = (self.outward - self.width) if u >= 0 else (self.width - self.inward)
        lateral = (u / b) ** 2 if b > 0 else (0.0 if u == 0 else math.inf)
        return (dx / a) ** 2 + lateral + (dyaw / self.turn) ** 2

    def violation(self, dx: float, dy: float, dyaw: float, tol: float = 1e-9) -> str | None:
        """What a step breaks (a message naming the limit), or None inside the region."""
        if dx > self.forward + tol:
            return f"{dx:.4f} m forward exceeds forward = {self.forward} m"
        if -dx > self.backward + tol:
            return f"{-dx:.4f} m backward exceeds backward = {self.backward} m"
        if dy > self.outward + tol:
            return f"stance width {dy:.4f} m exceeds outward = {self.outward} m"
        if dy < self.inward - tol:
            return f"stance width {dy:.4f} m is below inward = {self.inward} m"
        if abs(dyaw) > self.turn + tol:
            return f"heading change {abs(dyaw):.4f} rad exceeds turn = {self.turn} rad"
        if self.ellipse and self._scale(dx, dy, dyaw) > 1.0 + 1e-6:
            return (
                f"step (dx {dx:.4f} m, width {dy:.4f} m, turn {dyaw:.4f} rad) lies outside the "
                f"ellipsoid of the step limits (forward {self.forward}, backward "
                f"{self.backward}, inward {self.inward}, outward {self.outward}, width "
                f"{self.width} m, turn {self.turn} rad)"
            )
        return None

    def clip(self, dx: float, dy: float, dyaw: float) -> tuple[float, float, float]:
        """The step ``(dx, dy, dyaw)`` moved into the region (the heading clamped, then the
        box, then radially towards the nominal step ``(0, width, 0)`` for the ellipsoid)."""
        dyaw = min(max(dyaw, -self.turn), self.turn)
        dx = min(max(dx, -self.backward), self.forward)
        dy = min(max(dy, self.inward), self.outward)
        if self.ellipse:
            r = self._scale(dx, dy, dyaw)
            if r > 1.0:
                k = 1.0 / math.sqrt(r) * (1.0 - 1e-12)
                dx, dy, dyaw = dx * k, self.width + (dy - self.width) * k, dyaw * k
        return dx, dy, dyaw


@functools.lru_cache(maxsize=64)
def _region(limits: StepLimits) -> StepRegion:
    return StepRegion._of(limits)


@functools.lru_cache(maxsize=64)
def _cut(region: StepRegion, stride: float) -> StepRegion:
    return dataclasses.replace(
        region, forward=min(region.forward, stride), backward=min(region.backward, stride)
    )


def to_step(
    support: Sequence[float], side: int, landing: Sequence[float]
) -> tuple[float, float, float]:
    """A landing pose ``[x, y, yaw]`` of the foot of ``side`` (+1 left, -1 right) as a step
    ``(dx, dy, dyaw)`` from the standing foot's pose ``support`` (see :class:`StepRegion`)."""
    c, s = math.cos(support[2]), math.sin(support[2])
    ex, ey = landing[0] - support[0], landing[1] - support[1]
    return (
        float(c * ex + s * ey),
        float(side * (-s * ex + c * ey)),
        float(side * (landing[2] - support[2])),
    )


def from_step(support: Sequence[float], side: int, step: tuple[float, float, float]) -> FloatArray:
    """The landing pose of a step ``(dx, dy, dyaw)`` of the foot of ``side`` (inverse of
    :func:`to_step`)."""
    return np.array(_from_step(support, side, step))


def _from_step(
    support: Sequence[float], side: int, step: tuple[float, float, float]
) -> tuple[float, float, float]:
    dx, dy, dyaw = step
    c, s = math.cos(support[2]), math.sin(support[2])
    ly = side * dy
    return (
        float(support[0] + c * dx - s * ly),
        float(support[1] + s * dx + c * ly),
        float(support[2] + side * dyaw),
    )


Pose = tuple[float, float, float]


def _clear(
    region: StepRegion, support: Pose, side: int, step: tuple[float, float, float],
    size: tuple[float, float],
) -> tuple[float, float, float]:  # fmt: skip
    """``step`` with the soles kept apart: widened, then the turn reduced, within the region."""
    dx, dy, dyaw = step
    for _ in range(60):
        if not soles_overlap(support, _from_step(support, side, (dx, dy, dyaw)), size, SOLE_GAP):
            return dx, dy, dyaw
        if dy < region.outward - 1e-9:
            dx, dy, dyaw = region.clip(dx, dy + 0.005, dyaw)
        else:
            dyaw *= 0.8
    return dx, dy, 0.0


def _foot_targets(target: Pose, width: float) -> dict[int, Pose]:
    c, s = math.cos(target[2]), math.sin(target[2])
    return {
        side: (target[0] - s * side * width / 2, target[1] + c * side * width / 2, target[2])
        for side in (LEFT, RIGHT)
    }


def _remaining(feet: dict[int, Pose], goals: dict[int, Pose], width: float) -> float:
    return sum(
        math.hypot(feet[s][0] - goals[s][0], feet[s][1] - goals[s][1])
        + width * abs(feet[s][2] - goals[s][2])
        for s in (LEFT, RIGHT)
    )


def plan_footsteps(
    left: Any,
    right: Any,
    target: Any,
    limits: StepLimits,
    *,
    stride: float,
    step_width: float,
    sole_size: tuple[float, float],
    first_swing: str | None = None,
    max_steps: int = 200,
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Footholds from the stance ``left``, ``right`` (sole poses ``[x, y, yaw]``) to ``target``
    (the stance centre ``[x, y, yaw]``, the feet ``step_width`` apart), each step within
    ``limits`` (resolved :class:`gzmp.robots.StepLimits`) with its forward and backward reach
    cut to ``stride`` [m]; soles of ``sole_size`` never overlap.

    ``first_swing``: ``"left"``, ``"right"`` or None (the foot on the side the target lies or
    turns to). Returns ``(M, 3)`` poses and ``(M,)`` sides (+1 left, -1 right, alternating);
    ``M = 0`` when the feet stand at the target already. Raises
    :class:`~gzmp.errors.UnreachableTargetError` when ``max_steps`` are not enough or the limits
    allow no progress.
    """
    feet: dict[int, Pose] = {
        LEFT: tuple(map(float, _pose("left", left))),  # type: ignore[dict-item]
        RIGHT: tuple(map(float, _pose("right", right))),  # type: ignore[dict-item]
    }
    goal: Pose = tuple(map(float, _pose("target", target)))  # type: ignore[assignment]
    region = StepRegion.of(limits).for_walk(float(stride))
    width = min(max(float(step_width), region.inward), region.outward)
    goals = _foot_targets(goal, width)
    if _remaining(feet, goals, width) < _TOL:
        return np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    far = FAR_STRIDES * region.forward

    def centre() -> tuple[float, float]:
        return 0.5 * (feet[LEFT][0] + feet[RIGHT][0]), 0.5 * (feet[LEFT][1] + feet[RIGHT][1])

    if first_swing is None:
        cx, cy = centre()
        heading = 0.5 * (feet[LEFT][2] + feet[RIGHT][2])
        ex, ey = goal[0] - cx, goal[1] - cy
        lateral = -math.sin(heading) * ex + math.cos(heading) * ey
        turn = (
            _wrap(math.atan2(ey, ex) - heading) if math.hypot(ex, ey) > far else goal[2] - heading
        )
        cue = lateral if abs(lateral) > 0.01 else turn
        side = LEFT if cue > 0 else RIGHT
    elif first_swing in ("left", "right"):
        side = LEFT if first_swing == "left" else RIGHT
    else:
        raise InvalidArgumentError(
            f"first_swing must be 'left', 'right' or None, got {first_swing!r}"
        )
    poses: list[Pose] = []
    sides: list[int] = []
    best = _remaining(feet, goals, width)
    stalled = 0
    patience = 2 * math.ceil(math.pi / region.turn) + 6  # turning to the path and back
    for _ in range(max_steps):
        support = feet[-side]
        cx, cy = centre()
        ex, ey = goal[0] - cx, goal[1] - cy
        if math.hypot(ex, ey) > far:
            yaw_goal = support[2] + _wrap(math.atan2(ey, ex) - support[2])
        else:
            yaw_goal = goal[2]
        yaw = support[2] + min(max(yaw_goal - support[2], -region.turn), region.turn)
        half = side * width / 2
        aim = (goal[0] - math.sin(yaw) * half, goal[1] + math.cos(yaw) * half, yaw)
        step = _clear(region, support, side, region.clip(*to_step(support, side, aim)), sole_size)
        landing = _from_step(support, side, step)
        target_foot = goals[side]
        if (
            math.hypot(landing[0] - target_foot[0], landing[1] - target_foot[1]) < _TOL
            and abs(landing[2] - target_foot[2]) < _TOL
            # a target on the region's edge may lie a hair outside it: the foot then stays
            # where the region let it land, within _TOL of the target
            and region.violation(*to_step(support, side, target_foot)) is None
        ):
            landing = target_foot
        poses.append(landing)
        sides.append(side)
        feet[side] = landing
        left_to_go = _remaining(feet, goals, width)
        if left_to_go < _TOL:
            return np.array(poses), np.array(sides, dtype=np.int64)
        if left_to_go < best - 1e-4:
            best, stalled = left_to_go, 0
        else:
            stalled += 1
            if stalled >= patience:
                raise UnreachableTargetError(
                    f"target {list(goal)} is unreachable within the step limits "
                    f"(forward {region.forward}, backward {region.backward}, inward "
                    f"{region.inward}, outward {region.outward} m, turn {region.turn} rad): no "
                    f"progress after {len(poses)} steps, {best:.3f} m still to go"
                )
        side = -side
    raise UnreachableTargetError(
        f"target {list(goal)} is unreachable in max_steps = {max_steps} steps "
        f"({_remaining(feet, goals, width):.3f} m still to go); raise max_steps or the limits"
    )


def plan_to_target(
    plan: FootstepPlan,
    target: Sequence[float],
    limits: StepLimits,
    *,
    max_steps: int = 200,
) -> Plan:
    """A walk (:class:`gzmp.Plan`) from ``plan``'s initial stance to ``target`` ``[x, y, yaw]``
    (the stance centre) with ``plan``'s timing, stride (the cruise step) and step width, the
    first swing planned, within the robot's ``limits`` (resolved
    :class:`gzmp.robots.StepLimits`)."""
    left, right = plan.initial_stance()
    poses, sides = plan_footsteps(
        left, right, target, limits,
        stride=abs(plan.stride), step_width=plan.step_width,
        sole_size=(plan.foot_length, plan.foot_width), first_swing=None, max_steps=max_steps,
    )  # fmt: skip
    first = plan.first_swing if len(sides) == 0 else ("left" if sides[0] == LEFT else "right")
    return Plan.from_footholds(left, right, poses, first_swing=first, **plan.params())


def footholds_from(
    plan: Plan,
    t: float,
    target: Sequence[float],
    limits: StepLimits,
    *,
    min_swing_left: float = 0.0,
    max_steps: int = 200,
) -> FloatArray:
    """Footholds ``(M, 3)`` to ``target`` from the stance a replan at ``t`` keeps
    (:meth:`gzmp.Plan.stance_at`), for :meth:`gzmp.Plan.replanned` with the same
    ``min_swing_left``: the planner from the standing foot, the next side fixed."""
    at = plan.stance_at(t, min_swing_left)
    s = plan.steps
    support = at["support"]
    other = support - 1 if at["swinging"] < 0 else at["swinging"] - 2
    feet = {int(s.side[support]): np.array([*s.position[support], s.yaw[support]]),
            int(s.side[other]): np.array([*s.position[other], s.yaw[other]])}  # fmt: skip
    poses, _ = plan_footsteps(
        feet[LEFT], feet[RIGHT], target, limits, stride=plan.stride, step_width=plan.step_width,
        sole_size=(plan.foot_length, plan.foot_width),
        first_swing="left" if at["next_side"] == LEFT else "right", max_steps=max_steps,
    )  # fmt: skip
    return poses


__all__ += ["footholds_from", "from_step", "soles_overlap", "to_step"]
