"""Footsteps to a goal, and footstep plans that can change in the middle of a walk.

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

* :class:`StepPlan`: a walk as explicit footholds and times (any number of steps, any
  timing, stops in between), with the interface of :class:`gzmp.FootstepPlan` —
  ``footsteps()``, ``zmp_reference(dt)``, ``swing_trajectories(dt)``, ``support_polygon(t)``
  — and :meth:`StepPlan.replanned`, which keeps what the robot stands on and replaces the
  rest. A swing in the air can be retargeted: its trajectory becomes the old one, re-timed
  by ``φ(t) = t_r + s + c s³`` (s = t − t_r) to the new touchdown, plus a minimum-jerk
  correction from 0 to the new foothold; position, velocity and acceleration stay
  continuous at the replan time t_r and vanish at touchdown. Both ZMP reference and
  trajectories can be sampled from any sample on (``start=``), which is what a replan
  hands to the closed loop.

ZMP reference of a :class:`StepPlan` (Kajita's, as :class:`gzmp.FootstepPlan`'s): at the
stance centre at the start; over the last ``double_support`` seconds before the first lift-off
it moves to the first support foot; in single support it sits at the support foot; in a double
support of the nominal length it moves linearly from the old to the new support foot; a longer
double support is a stop (to the midpoint of the feet within ``double_support``, rest, and back
to the next support foot in the last ``double_support`` seconds); after the last touchdown it
moves to the midpoint of the final feet and rests for ``end_duration``.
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

from gzmp.errors import InvalidArgumentError, ReplanError, UnreachableTargetError
from gzmp.footsteps import (
    LEFT,
    MAX_SAMPLES,
    RIGHT,
    FootstepPlan,
    Footsteps,
    FootTrajectories,
    FootTrajectory,
    _bump,
    _min_jerk,
)
from gzmp.robots import StepLimits

__all__ = [
    "Retarget",
    "StepPlan",
    "StepRegion",
    "plan_footsteps",
    "plan_to_target",
]

FloatArray = NDArray[np.float64]

_EPS_T = 1e-9  # [s] tolerance on phase boundaries against round-off in k * dt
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


@dataclass(frozen=True)
class Retarget:
    """A swing changed in the air: footstep ``footstep`` was heading for ``position`` [m],
    ``yaw`` [rad] with touchdown at ``touchdown`` [s] until time ``at`` [s]; from ``at`` it goes
    to the plan's (or the next retarget's) foothold and touchdown."""

    footstep: int
    at: float
    position: tuple[float, float]
    yaw: float
    touchdown: float


def _times(plan: Any, dt: float, start: int) -> FloatArray:
    n = plan.samples(dt)
    if not (isinstance(start, int | np.integer) and 0 <= start <= n):
        raise InvalidArgumentError(f"start must be a sample index in [0, {n}], got {start!r}")
    return np.arange(int(start), n, dtype=float) * dt


def _timing_of(plan: Any) -> dict[str, Any]:
    """The timing and geometry fields a :class:`StepPlan` takes from a plan."""
    return {
        "single_support": plan.single_support,
        "double_support": plan.double_support,
        "start_duration": plan.start_duration,
        "end_duration": plan.end_duration,
        "swing_height": plan.swing_height,
        "foot_length": plan.foot_length,
        "foot_width": plan.foot_width,
        "step_width": plan.step_width,
        "stride": abs(plan.stride),
    }


@dataclass(frozen=True, eq=False)
class StepPlan:
    """A walk as explicit footholds and times (module docstring).

    Attributes:
        steps: the footholds (:class:`gzmp.footsteps.Footsteps`, initial feet first, sides
            alternating; ``time`` the touchdowns, ``liftoff`` the lift-offs, increasing).
        single_support: [s] nominal swing time (of steps added by :meth:`replanned`).
        double_support: [s] the ZMP's transfer time; a longer double support is a stop.
        start_duration: [s] standing before a walk restarts from rest.
        end_duration: [s] standing after the last touchdown (ZMP at the feet's midpoint).
        swing_height: [m] swing apex.
        foot_length, foot_width: [m] sole box.
        step_width: [m] nominal stance width (of the planner).
        stride: [m] cruise step length (of the planner).
        retargets: swings changed in the air, in time order.
    """

    steps: Footsteps
    single_support: float
    double_support: float
    start_duration: float
    end_duration: float
    swing_height: float
    foot_length: float
    foot_width: float
    step_width: float
    stride: float
    retargets: tuple[Retarget, ...] = ()

    def __post_init__(self) -> None:
        s = self.steps
        k = len(s)
        if k < 2:
            raise InvalidArgumentError(f"a plan needs the two initial feet, got {k} footsteps")
        if s.position.shape != (k, 2) or not math.isfinite(float(s.position.sum() + s.yaw.sum())):
            raise InvalidArgumentError(
                f"footstep positions (K, 2) and yaws must be finite, got {s.position.shape}"
            )
        side = s.side
        if not (abs(int(side[0])) == 1 and bool((side[1:] == -side[:-1]).all())):
            raise InvalidArgumentError(f"footstep sides must alternate +1/-1, got {side.tolist()}")
        if k > 2:
            lo, td = s.liftoff[2:], s.time[2:]
            if not (math.isfinite(float(lo.sum())) and bool((td > lo + _EPS_T).all())):
                raise InvalidArgumentError("every step must lift off before it touches down")
            if lo[0] < -_EPS_T or bool((lo[1:] < td[:-1] - _EPS_T).any()):
                raise InvalidArgumentError(
                    "a step must lift off after the previous touchdown (and at t >= 0)"
                )
        for name in ("single_support", "double_support", "start_duration", "end_duration",
                     "swing_height", "foot_length", "foot_width", "step_width"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"{name} must be positive, got {value}")

    # ------------------------------------------------------------------ building

    @classmethod
    def from_plan(cls, plan: FootstepPlan) -> StepPlan:
        """The footholds and timing of a parametric :class:`gzmp.FootstepPlan` (same ZMP
        reference and trajectories)."""
        return cls(
            steps=plan.footsteps(),
            **_timing_of(plan),
        )

    @classmethod
    def from_footholds(
        cls,
        plan: FootstepPlan,
        poses: Any,
        sides: Any,
        *,
        first_liftoff: float | None = None,
        initial: Footsteps | None = None,
    ) -> StepPlan:
        """A walk from ``plan``'s initial feet through the footholds ``poses`` ``(M, 3)``
        ``[x, y, yaw]`` of ``sides`` ``(M,)`` (alternating, +1 left), with ``plan``'s timing
        (the first lift-off at ``first_liftoff``, default its ``start_duration``)."""
        if initial is None:
            initial = plan.parametric.footsteps()
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        sides = np.asarray(sides, dtype=np.int64).reshape(-1)
        order = [1, 0] if len(sides) and sides[0] != initial.side[0] else [0, 1]
        m = len(poses)
        if m and np.any(sides[1:] == sides[:-1]):
            raise InvalidArgumentError("footstep sides must alternate")
        first = plan.start_duration if first_liftoff is None else first_liftoff
        lo = first + np.arange(m) * (plan.single_support + plan.double_support)
        return cls(
            steps=Footsteps(
                position=np.concatenate([initial.position[order], poses[:, :2]]),
                yaw=np.concatenate([initial.yaw[order], poses[:, 2]]),
                side=np.concatenate([initial.side[order], sides]).astype(np.int64),
                time=np.concatenate([np.zeros(2), lo + plan.single_support]),
                liftoff=np.concatenate([np.full(2, np.nan), lo]),
            ),
            **_timing_of(plan),
        )

    def _append(
        self, keep: int, poses: FloatArray, sides: NDArray[np.int64], liftoff: float
    ) -> StepPlan:
        """The first ``keep`` footsteps, then ``poses`` lifting off from ``liftoff`` at the
        nominal timing."""
        s = self.steps
        m = len(poses)
        if m and sides[0] == s.side[keep - 1]:
            raise InvalidArgumentError(
                f"the first new footstep must be of the other foot than footstep {keep - 1} "
                f"(sides alternate), got side {int(sides[0])}"
            )
        if m and np.any(sides[1:] == sides[:-1]):
            raise InvalidArgumentError("footstep sides must alternate")
        lo = liftoff + np.arange(m) * (self.single_support + self.double_support)
        return dataclasses.replace(
            self,
            steps=Footsteps(
                position=np.concatenate([s.position[:keep], poses[:, :2]]),
                yaw=np.concatenate([s.yaw[:keep], poses[:, 2]]),
                side=np.concatenate([s.side[:keep], sides]).astype(np.int64),
                time=np.concatenate([s.time[:keep], lo + self.single_support]),
                liftoff=np.concatenate([s.liftoff[:keep], lo]),
            ),
            retargets=tuple(r for r in self.retargets if r.footstep < keep),
        )

    # ------------------------------------------------------------------ timing

    def footsteps(self) -> Footsteps:
        """The footholds (:class:`gzmp.footsteps.Footsteps`)."""
        return self.steps

    @property
    def n_steps(self) -> int:
        """Steps (footholds after the two initial feet)."""
        return len(self.steps) - 2

    @property
    def duration(self) -> float:
        """[s] to the end of the standing after the last touchdown."""
        last = float(self.steps.time[-1]) if len(self.steps) > 2 else 0.0
        return last + self.double_support + self.end_duration

    def samples(self, dt: float) -> int:
        """Samples N = round(duration / dt)."""
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise InvalidArgumentError(f"dt must be positive, got {dt!r}")
        n = round(self.duration / dt)
        if n > MAX_SAMPLES:
            raise InvalidArgumentError(
                f"dt = {dt} s samples the plan {n:.3g} times; at most {MAX_SAMPLES}"
            )
        return n

    def sample_times(self, dt: float) -> FloatArray:
        """``(N,)`` [s] t_k = k dt."""
        return np.arange(self.samples(dt), dtype=float) * dt

    def phase_at(self, t: float) -> tuple[int, int]:
        """``(newest, swinging)`` at time ``t``: the newest footstep on the ground and the one in
        the air (-1 when both feet stand)."""
        s = self.steps
        for k in range(2, len(s)):
            if s.liftoff[k] - _EPS_T <= t < s.time[k] - _EPS_T:
                return k - 1, k
        landed = [k for k in range(2, len(s)) if s.time[k] - _EPS_T <= t]
        return (landed[-1] if landed else 1), -1

    # ------------------------------------------------------------------ the ZMP

    def _zmp_knots(self) -> tuple[FloatArray, FloatArray]:
        s, ds = self.steps, self.double_support
        pos = s.position
        times: list[float] = [0.0]
        points: list[FloatArray] = [0.5 * (pos[0] + pos[1])]

        def knot(t: float, p: FloatArray) -> None:
            if t > times[-1] + _EPS_T:
                times.append(t)
                points.append(p)
            else:  # same instant: the later value holds from here on
                points[-1] = p

        last = len(s) - 1
        for k in range(2, last + 1):
            landed = float(s.time[k - 1]) if k > 2 else 0.0
            lift = float(s.liftoff[k])
            stop = k == 2 or lift - landed > 2.0 * ds + _EPS_T
            if stop:
                mid = 0.5 * (pos[k - 2] + pos[k - 1])
                if k > 2:
                    knot(landed + ds, mid)
                knot(max(lift - min(ds, lift), times[-1]), mid)
            knot(lift, pos[k - 1])
            knot(float(s.time[k]), pos[k - 1])
        if last >= 2:
            knot(float(s.time[last]) + ds, 0.5 * (pos[last - 1] + pos[last]))
        return np.array(times), np.array(points)

    def zmp_reference(self, dt: float, start: int = 0) -> FloatArray:
        """``(N - start, 2)`` [m] ZMP reference at t_k = k dt, k = start..N-1."""
        t = _times(self, dt, start)
        kt, kp = self._zmp_knots()
        return np.column_stack([np.interp(t, kt, kp[:, j]) for j in range(2)])

    def support_polygon(self, t: float) -> FloatArray:
        """``(V, 2)`` [m] support polygon at time ``t`` (``gzmp._gzmp.support_polygon``)."""
        from gzmp._gzmp import support_polygon

        newest, swinging = self.phase_at(float(t))
        feet = [swinging - 1] if swinging >= 0 else [newest, newest - 1]
        soles = np.array([[*self.steps.position[k], self.steps.yaw[k]] for k in feet])
        return np.asarray(support_polygon(soles, (self.foot_length, self.foot_width)))

    # ------------------------------------------------------------------ the feet

    def _swing(self, k: int, t: FloatArray, level: int | None = None) -> tuple[FloatArray, ...]:
        """Footstep ``k``'s swing at times ``t`` (inside it): xy+yaw (N, 3) position, velocity,
        acceleration and z (N,) position, velocity, acceleration, through its retargets."""
        s = self.steps
        chain = [r for r in self.retargets if r.footstep == k]
        if level is None:
            level = len(chain)
        goal_of = [
            *(np.array([*r.position, r.yaw]) for r in chain),
            np.array([*s.position[k], s.yaw[k]]),
        ]
        touchdown_of = [*(r.touchdown for r in chain), float(s.time[k])]
        if level == 0:
            lo, td = float(s.liftoff[k]), touchdown_of[0]
            span = td - lo
            tau = np.clip((t - lo) / span, 0.0, 1.0)
            m, dm, ddm = _min_jerk(tau)
            h, dh, ddh = _bump(tau)
            start = np.array([*s.position[k - 2], s.yaw[k - 2]])
            delta = goal_of[0] - start
            return (
                start + delta * m[:, None],
                delta * (dm / span)[:, None],
                delta * (ddm / span**2)[:, None],
                self.swing_height * h,
                self.swing_height * dh / span,
                self.swing_height * ddh / span**2,
            )
        r = chain[level - 1]
        new_span = touchdown_of[level] - r.at
        old_span = touchdown_of[level - 1] - r.at
        sv = np.clip(t - r.at, 0.0, new_span)
        c = (old_span - new_span) / new_span**3
        phi, dphi, ddphi = r.at + sv + c * sv**3, 1.0 + 3.0 * c * sv**2, 6.0 * c * sv
        before = t < r.at
        p0, v0, a0, z0, zv0, za0 = self._swing(k, np.where(before, t, phi), level - 1)
        dphi = np.where(before, 1.0, dphi)
        ddphi = np.where(before, 0.0, ddphi)
        m, dm, ddm = _min_jerk(np.where(before, 0.0, sv / new_span))
        delta = goal_of[level] - goal_of[level - 1]
        return (
            p0 + delta * m[:, None],
            v0 * dphi[:, None] + delta * (dm / new_span)[:, None],
            a0 * (dphi**2)[:, None] + v0 * ddphi[:, None] + delta * (ddm / new_span**2)[:, None],
            z0,
            zv0 * dphi,
            za0 * dphi**2 + zv0 * ddphi,
        )

    def swing_trajectories(self, dt: float, start: int = 0) -> FootTrajectories:
        """Sole-centre trajectories of both feet at t_k = k dt, k = start..N-1 (as
        :meth:`gzmp.FootstepPlan.swing_trajectories`, retargeted swings included)."""
        t = _times(self, dt, start)
        s = self.steps
        n = len(t)
        feet: dict[int, FootTrajectory] = {}
        for code in (LEFT, RIGHT):
            ks = [k for k in range(len(s)) if s.side[k] == code]
            pos, vel, acc = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
            yaw, rate, yacc = np.empty(n), np.zeros(n), np.zeros(n)
            contact = np.ones(n, dtype=bool)
            cursor, current = 0, ks[0]
            for k in ks[1:]:  # each swing is one run of samples: [lift-off, touchdown)
                lo = int(np.searchsorted(t, s.liftoff[k] - _EPS_T))
                td = int(np.searchsorted(t, s.time[k] - _EPS_T))
                pos[cursor:lo, :2] = s.position[current]
                yaw[cursor:lo] = s.yaw[current]
                if td > lo:
                    p, v, a, z, zv, za = self._swing(k, t[lo:td])
                    pos[lo:td, :2], pos[lo:td, 2], yaw[lo:td] = p[:, :2], z, p[:, 2]
                    vel[lo:td, :2], vel[lo:td, 2], rate[lo:td] = v[:, :2], zv, v[:, 2]
                    acc[lo:td, :2], acc[lo:td, 2], yacc[lo:td] = a[:, :2], za, a[:, 2]
                    contact[lo:td] = False
                cursor, current = max(td, lo), k
            pos[cursor:, :2] = s.position[current]
            yaw[cursor:] = s.yaw[current]
            feet[code] = FootTrajectory(
                position=pos, velocity=vel, acceleration=acc, yaw=yaw, yaw_rate=rate,
                yaw_acc=yacc, contact=contact,
            )  # fmt: skip
        return FootTrajectories(time=t, left=feet[LEFT], right=feet[RIGHT])

    # ------------------------------------------------------------------ replanning

    def stance_at(self, t: float, min_swing_left: float = 0.0) -> dict[str, Any]:
        """What a replan at time ``t`` [s] keeps: ``keep`` (footsteps 0..keep-1 stay),
        ``swinging`` (the footstep in the air that the replan retargets, or -1), ``support``
        (the footstep the planner steps from), ``next_side`` (+1/-1, the next foot to land on a
        new foothold) and ``liftoff`` (the lift-off of the first new step, for ``swinging``
        = -1). A swing with less than ``min_swing_left`` [s] to go lands as planned and the
        new footholds follow it."""
        newest, swinging = self.phase_at(t)
        s = self.steps
        if swinging >= 0 and float(s.time[swinging]) - t >= max(min_swing_left, 1e-3):
            return {
                "keep": swinging, "swinging": swinging, "support": swinging - 1,
                "next_side": int(s.side[swinging]), "liftoff": float(s.liftoff[swinging]),
            }  # fmt: skip
        if swinging >= 0:  # too late to move it
            return {
                "keep": swinging + 1, "swinging": -1, "support": swinging,
                "next_side": int(-s.side[swinging]),
                "liftoff": float(s.time[swinging]) + self.double_support,
            }  # fmt: skip
        nxt = newest + 1
        if nxt < len(s) and s.liftoff[nxt] > t + _EPS_T:
            liftoff = float(s.liftoff[nxt])
            if newest >= 2 and liftoff - float(s.time[newest]) > 2 * self.double_support + _EPS_T:
                # resting mid-walk: restart no earlier than a start phase from now
                liftoff = max(liftoff, t + self.start_duration)
        else:  # at rest at the end: a new start
            liftoff = max(t + self.start_duration, float(s.time[newest]) + self.double_support)
        return {
            "keep": newest + 1, "swinging": -1, "support": newest,
            "next_side": int(-s.side[newest]), "liftoff": liftoff,
        }  # fmt: skip

    def replanned(
        self,
        t: float,
        poses: Any,
        sides: Any = None,
        *,
        touchdown: float | None = None,
        min_swing_left: float = 0.0,
    ) -> StepPlan:
        """This plan up to time ``t`` [s], then the footholds ``poses`` ``(M, 3)``
        ``[x, y, yaw]``, alternating from the next foot to land (:meth:`stance_at`; ``sides``,
        when given, must say the same).

        Footholds already landed stay. A swing in the air at ``t`` with at least
        ``min_swing_left`` [s] to go is retargeted to ``poses[0]``, its touchdown moved to
        ``touchdown`` when given (after ``t``, within 1.5 times what was left of it); otherwise
        it lands as planned and ``poses`` follow it. New steps take the nominal timing from the
        next lift-off. Raises :class:`~gzmp.errors.ReplanError` for a time outside the plan,
        sides that do not alternate from the next foot, or a bad touchdown."""
        t = float(t)
        if not (math.isfinite(t) and 0 <= t <= self.duration + _EPS_T):
            raise ReplanError(f"a replan at t = {t} s lies outside the plan [0, {self.duration}] s")
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(poses)):
            raise ReplanError("replanned footholds must be finite")
        at = self.stance_at(t, min_swing_left)
        s = self.steps
        k = at["swinging"]
        expected = (at["next_side"] * (-1) ** np.arange(len(poses))).astype(np.int64)
        if sides is not None and not np.array_equal(np.asarray(sides).reshape(-1), expected):
            first = "left" if at["next_side"] > 0 else "right"
            raise ReplanError(
                f"the replanned footholds must alternate from the {first} foot (the next to land "
                f"at t = {t:.3f} s), got sides {np.asarray(sides).tolist()}"
            )
        if k < 0:
            if touchdown is not None:
                raise ReplanError(f"no swing to move the touchdown of at t = {t:.3f} s")
            return self._append(at["keep"], poses, expected, at["liftoff"])
        if len(poses) == 0:
            raise ReplanError(f"footstep {k} is in the air at t = {t:.3f} s: it needs a foothold")
        old_td = float(s.time[k])
        new_td = old_td if touchdown is None else float(touchdown)
        left = old_td - t
        if not (t + 1e-3 <= new_td <= t + 1.5 * left + _EPS_T):
            raise ReplanError(
                f"the touchdown of footstep {k} can move to ({t:.3f}, {t + 1.5 * left:.3f}] s "
                f"at t = {t:.3f} s, got {new_td}"
            )
        record = Retarget(
            footstep=k, at=t, position=(float(s.position[k][0]), float(s.position[k][1])),
            yaw=float(s.yaw[k]), touchdown=old_td,
        )  # fmt: skip
        kept = tuple(r for r in self.retargets if r.footstep <= k)
        moved = self._append(k, poses[:1], expected[:1], float(s.liftoff[k]))
        moved.steps.time[k] = new_td
        moved = dataclasses.replace(moved, retargets=(*kept, record))
        return moved._append(k + 1, poses[1:], expected[1:], new_td + self.double_support)


def plan_to_target(
    plan: FootstepPlan,
    target: Sequence[float],
    limits: StepLimits,
    *,
    max_steps: int = 200,
) -> StepPlan:
    """A walk from ``plan``'s initial stance to ``target`` ``[x, y, yaw]`` (the stance centre)
    with ``plan``'s timing, stride (the cruise step), step width and first swing (None plans
    it) and the robot's ``limits`` (resolved :class:`gzmp.robots.StepLimits`)."""
    initial = plan.parametric.footsteps()
    left = next(k for k in (0, 1) if initial.side[k] == LEFT)
    pose = lambda k: np.array([*initial.position[k], initial.yaw[k]])  # noqa: E731
    poses, sides = plan_footsteps(
        pose(left), pose(1 - left), target, limits,
        stride=abs(plan.stride), step_width=plan.step_width,
        sole_size=(plan.foot_length, plan.foot_width), first_swing=None, max_steps=max_steps,
    )  # fmt: skip
    return StepPlan.from_footholds(plan, poses, sides, initial=initial)


def footholds_from(
    plan: StepPlan,
    t: float,
    target: Sequence[float],
    limits: StepLimits,
    *,
    min_swing_left: float = 0.0,
    max_steps: int = 200,
) -> FloatArray:
    """Footholds ``(M, 3)`` to ``target`` from the stance a replan at ``t`` keeps
    (:meth:`StepPlan.stance_at`), for :meth:`StepPlan.replanned` with the same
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
