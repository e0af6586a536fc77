"""Parametric walks (:class:`FootstepPlan`, the ``[plan]`` table) and the data types of a plan.

World frame: x forward, y left, z up; SI units. Yaw is in radians, counter-clockwise
about z, and unwrapped (it accumulates ``turn`` per step, never wrapped to (-pi, pi]).

Placement (Kajita style). A centre line starts at the origin with heading 0; each step
advances it by ``stride`` along the chord of the turn (the mean of the old and new
heading) and turns it by ``turn``, so a turning walk follows a circular arc. Step i
(1..n_steps) lands its foot at the i-th centre-line pose, ``step_width / 2`` to the
foot's side, with yaw ``i * turn``. The feet start side by side at the origin, so

* the first step is a half step: the first swing foot moves one ``stride`` (from beside
  the support foot to one stride ahead of it); every later swing moves two strides;
* there is no closing step: the walk ends with the feet staggered by one stride, the
  last foot at heading ``n_steps * turn``, and the ZMP reference (hence the COM) comes
  to rest at the midpoint of the two final feet.

Timing. ``start_duration`` of double support, then ``n_steps`` steps of
``single_support`` (swing foot in the air) followed by ``double_support`` (both feet
down), then ``end_duration`` of standing. The defaults (the paper's walk) last
1 + 9 x (0.85 + 0.15) + 1 = 11 s.

Curves. A :class:`FootstepPlan` is the parametric *description* of a walk; :meth:`FootstepPlan.plan`
builds the walk itself, a :class:`gzmp.Plan` (footholds and times), which computes the ZMP
reference, the sole trajectories and the support polygons in Rust, once. The curve methods of
a :class:`FootstepPlan` (``zmp_reference``, ``swing_trajectories``, ``support_polygon(s)``,
``phases``, ``samples``, ``sample_times``, ``duration``) are those of its plan. The ZMP
reference (Kajita's, piecewise linear in time) rests at the midpoint of the initial feet, moves
to the first support foot during the last ``double_support`` seconds of the start phase, sits at
the support-foot centre in each single support, moves linearly from the old to the new
support-foot centre in each double support, and after the last touchdown moves to the midpoint
of the final feet (during that double support) and rests there: every move happens while both
feet are down, so the reference lies inside the support polygon at every instant.

Footsteps are indexed k = 0..n_steps+1 with alternating sides: k = 0 is the initial
pose of the first swing foot, k = 1 the initial support foot, and footstep k >= 2 is
step k - 1, which swings the foot from footstep k - 2 while footstep k - 1 supports.

Invalid fields and arguments raise :class:`gzmp.errors.InvalidArgumentError` (a
``ValueError``) whose message names the field and its value.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp import robots
from gzmp._gzmp import Plan
from gzmp.errors import InvalidArgumentError

__all__ = [
    "FootTrajectories",
    "FootTrajectory",
    "FootstepPlan",
    "Footsteps",
    "Plan",
    "Retarget",
    "paper_walk",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

LEFT = 1
"""Side code of the left foot in :attr:`Footsteps.side`."""
RIGHT = -1
"""Side code of the right foot in :attr:`Footsteps.side`."""


@dataclass(frozen=True, eq=False)
class Footsteps:
    """Planned footholds, initial feet included.

    Attributes:
        position: ``(K, 2)`` [m] sole centres on the ground, K = n_steps + 2.
        yaw: ``(K,)`` [rad] foot headings (unwrapped).
        side: ``(K,)`` int, +1 left / -1 right; alternates along k.
        time: ``(K,)`` [s] touchdown times (0 for the two initial feet).
        liftoff: ``(K,)`` [s] lift-off times of the swing that lands footstep k
            (NaN for the two initial feet).
    """

    position: FloatArray
    yaw: FloatArray
    side: IntArray
    time: FloatArray
    liftoff: FloatArray

    def __len__(self) -> int:
        return int(self.yaw.shape[0])


@dataclass(frozen=True, eq=False)
class FootTrajectory:
    """Sampled trajectory of one foot (sole centre), at samples t_k = k * dt.

    Attributes:
        position: ``(N, 3)`` [m]; z = 0 on the ground.
        velocity: ``(N, 3)`` [m/s].
        acceleration: ``(N, 3)`` [m/s^2].
        yaw: ``(N,)`` [rad].
        yaw_rate: ``(N,)`` [rad/s].
        yaw_acc: ``(N,)`` [rad/s^2].
        contact: ``(N,)`` bool, True while the foot is on the ground.
    """

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    yaw: FloatArray
    yaw_rate: FloatArray
    yaw_acc: FloatArray
    contact: NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class FootTrajectories:
    """Both feet over the walk: ``time (N,) [s]``, ``left`` and ``right``
    (:meth:`gzmp.Plan.swing_trajectories`)."""

    time: FloatArray
    left: FootTrajectory
    right: FootTrajectory

    def foot(self, side: str) -> FootTrajectory:
        """The trajectory of ``"left"`` or ``"right"``."""
        if side == "left":
            return self.left
        if side == "right":
            return self.right
        raise InvalidArgumentError(f"side must be 'left' or 'right', got {side!r}")


@dataclass(frozen=True)
class Retarget:
    """A swing changed in the air (:attr:`gzmp.Plan.retargets`): footstep ``footstep`` was
    heading for ``position`` [m], ``yaw`` [rad] with touchdown at ``touchdown`` [s] until time
    ``at`` [s]; from ``at`` it goes to the plan's (or the next retarget's) foothold and
    touchdown."""

    footstep: int
    at: float
    position: tuple[float, float]
    yaw: float
    touchdown: float


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidArgumentError(f"{name} must be a real number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidArgumentError(f"{name} must be finite, got {x}")
    return x


MAX_SAMPLES: int = Plan.MAX_SAMPLES
"""Most samples a plan is cut into (400 MB per (N, 2) float64 array; about 69 h at 5 ms)."""


#: Fields of a plan that depend on the robot; unset (None) they come from it
#: (:meth:`FootstepPlan.for_robot`), and from the paper's robot without one.
ROBOT_FIELDS = (
    "n_steps", "stride", "step_width", "single_support", "double_support", "start_duration",
    "end_duration", "swing_height", "foot_length", "foot_width",
)  # fmt: skip

STRIDE_PER_LEG = 0.25
"""Default stride of a robot without plan defaults, per leg length (hip height, straight)."""
SWING_HEIGHT_PER_LEG = 0.08
"""Default swing apex of a robot without plan defaults, per leg length."""
START_TIME_CONSTANTS = 6.0
"""Default standing start of a robot without plan defaults, in LIPM time constants
sqrt(z_c / g) (at least 1 s): a taller robot needs a longer start for its pattern to begin at
rest (Talos: 1.8 s)."""


@dataclass(frozen=True)
class FootstepPlan:
    """A straight or turning walk; the module docstring gives placement and timing.

    Attributes:
        n_steps: number of swing steps (integer >= 1).
        stride: [m] centre-line advance per step (finite; 0 steps in place, < 0 walks
            backwards).
        step_width: [m] lateral distance between the sole centres (>= foot_width).
        single_support: [s] swing time of each step.
        double_support: [s] both-feet time after each touchdown.
        start_duration: [s] standing at the start (ZMP between the feet, then moving to
            the first support foot).
        end_duration: [s] standing at the end, ZMP between the final feet.
        turn: [rad] heading change per step, |turn| <= pi/2 (> 0 turns left).
        first_swing: ``"left"`` or ``"right"``, the foot that lifts first.
        swing_height: [m] apex of the swing foot above the ground.
        foot_length: [m] sole box length (along the foot's x).
        foot_width: [m] sole box width.
        target: ``(x, y, yaw)`` [m, m, rad] or None: walk to this stance centre instead
            (footsteps planned within the robot's step limits by :mod:`gzmp.planning`;
            ``n_steps`` and ``turn`` are then unused, ``stride`` is the cruise step).
        replan: changes of target mid-walk, ``({"at": t, "target": (x, y, yaw)}, ...)`` with
            increasing ``t`` [s] (:mod:`gzmp.replanning`).

    The fields of :data:`ROBOT_FIELDS` left unset (None) are the paper's walk for the paper's
    robot (``gzmp/robots/biped12/robot.toml``); :meth:`for_robot` fills them for another.
    """

    n_steps: int = None  # type: ignore[assignment]
    stride: float = None  # type: ignore[assignment]
    step_width: float = None  # type: ignore[assignment]
    single_support: float = None  # type: ignore[assignment]
    double_support: float = None  # type: ignore[assignment]
    start_duration: float = None  # type: ignore[assignment]
    end_duration: float = None  # type: ignore[assignment]
    turn: float = 0.0
    first_swing: str = "right"
    swing_height: float = None  # type: ignore[assignment]
    foot_length: float = None  # type: ignore[assignment]
    foot_width: float = None  # type: ignore[assignment]
    target: tuple[float, ...] | None = None
    replan: tuple[Mapping[str, Any], ...] = ()

    @classmethod
    def for_robot(
        cls, robot: Any, defaults: Mapping[str, Any] | None = None, **fields: Any
    ) -> FootstepPlan:
        """A plan for ``robot`` (a :class:`gzmp.Robot`): ``fields`` given, else ``defaults``
        (a robot description's ``[plan]`` table), else derived from the robot — sole size,
        the posture's step width, stride and swing apex from the leg length
        (:data:`STRIDE_PER_LEG`, :data:`SWING_HEIGHT_PER_LEG`), a start of
        :data:`START_TIME_CONSTANTS` time constants — else the paper's walk."""
        length, width = robot.sole_size
        leg = robot.leg_length
        derived = {
            "step_width": robot.step_width,
            "foot_length": length,
            "foot_width": width,
            "stride": round(STRIDE_PER_LEG * leg, 3),
            "swing_height": round(SWING_HEIGHT_PER_LEG * leg, 3),
            "start_duration": round(
                max(1.0, START_TIME_CONSTANTS * math.sqrt(robot.com_height / robot.gravity)), 1
            ),
        }
        values = {**derived, **dict(defaults or {}), **fields}
        return cls(**values)

    def __post_init__(self) -> None:
        unset = [name for name in ROBOT_FIELDS if getattr(self, name) is None]
        if unset:
            paper = _paper_defaults()
            for name in unset:
                object.__setattr__(self, name, paper[name])
        n = self.n_steps
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidArgumentError(f"n_steps must be an integer >= 1, got {n!r}")
        object.__setattr__(self, "n_steps", int(n))
        positive = (
            "step_width",
            "single_support",
            "double_support",
            "start_duration",
            "end_duration",
            "swing_height",
            "foot_length",
            "foot_width",
        )
        for name in ("stride", "turn", *positive):
            object.__setattr__(self, name, _real(name, getattr(self, name)))
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise InvalidArgumentError(f"{name} must be positive, got {getattr(self, name)}")
        if abs(self.turn) > math.pi / 2:
            raise InvalidArgumentError(f"turn must satisfy |turn| <= pi/2 rad, got {self.turn}")
        if self.step_width < self.foot_width:
            raise InvalidArgumentError(
                f"step_width must be at least foot_width ({self.foot_width} m) so the "
                f"feet do not overlap, got {self.step_width}"
            )
        if self.first_swing not in ("left", "right"):
            raise InvalidArgumentError(
                f"first_swing must be 'left' or 'right', got {self.first_swing!r}"
            )
        if self.target is not None:
            object.__setattr__(self, "target", _target("target", self.target))
        object.__setattr__(self, "replan", _replans(self.replan))

    @property
    def parametric(self) -> FootstepPlan:
        """This plan without its ``target`` and ``replan`` (the parametric walk)."""
        return dataclasses.replace(self, target=None, replan=())

    @property
    def step_duration(self) -> float:
        """[s] one step: single support + double support."""
        return self.single_support + self.double_support

    def params(self) -> dict[str, float]:
        """The timing and geometry a :class:`gzmp.Plan` takes from this walk (keyword arguments
        of :meth:`gzmp.Plan.from_footholds`; the stride as a length, ``abs(stride)``)."""
        return {
            "single_support": self.single_support,
            "double_support": self.double_support,
            "start_duration": self.start_duration,
            "end_duration": self.end_duration,
            "swing_height": self.swing_height,
            "foot_length": self.foot_length,
            "foot_width": self.foot_width,
            "step_width": self.step_width,
            "stride": abs(self.stride),
        }

    # --------------------------------------------------------------- footholds

    def initial_stance(self) -> tuple[FloatArray, FloatArray]:
        """The initial feet ``(left, right)``, each ``[x, y, yaw]``: side by side at the
        origin, ``step_width`` apart, heading 0."""
        half = 0.5 * self.step_width
        return np.array([0.0, half, 0.0]), np.array([0.0, -half, 0.0])

    def footholds(self) -> FloatArray:
        """``(n_steps, 3)`` ``[x, y, yaw]`` of the steps, the first of ``first_swing``'s foot
        (placement: the module docstring)."""
        n = self.n_steps
        first = LEFT if self.first_swing == "left" else RIGHT
        side = first * (-1.0) ** np.arange(n)
        heading = self.turn * np.arange(n + 1, dtype=float)
        centre = np.zeros((n + 1, 2))
        for i in range(1, n + 1):
            chord = 0.5 * (heading[i - 1] + heading[i])
            centre[i] = centre[i - 1] + self.stride * np.array([math.cos(chord), math.sin(chord)])
        yaw = heading[1:]
        normal = np.column_stack((-np.sin(yaw), np.cos(yaw)))
        position = centre[1:] + (0.5 * self.step_width * side)[:, None] * normal
        return np.column_stack([position, yaw])

    def plan(self) -> Plan:
        """The walk as a :class:`gzmp.Plan`: the initial feet, then one foothold per step at
        the nominal timing (cached). A plan with a ``target`` has no footholds of its own: they
        come from the robot's step limits (:meth:`gzmp.config.Config.planned`)."""
        cached = self.__dict__.get("_plan")
        if cached is None:
            if self.target is not None:
                raise InvalidArgumentError(
                    f"this plan walks to target = {list(self.target)}: its footsteps come from "
                    f"the robot's step limits (Config.planned(), or "
                    f"gzmp.planning.plan_to_target(plan, plan.target, limits))"
                )
            left, right = self.initial_stance()
            cached = Plan.from_footholds(
                left, right, self.footholds(), first_swing=self.first_swing, **self.params()
            )
            object.__setattr__(self, "_plan", cached)
        return cached

    def footsteps(self) -> Footsteps:
        """The footholds, initial feet first, then one per step (:meth:`gzmp.Plan.footsteps`)."""
        return self.plan().footsteps()

    # ----------------------------------------------- the curves: those of plan()

    @property
    def duration(self) -> float:
        """[s] the whole walk: start + n_steps steps + end (:attr:`gzmp.Plan.duration`)."""
        return self.plan().duration

    def samples(self, dt: float) -> int:
        """:meth:`gzmp.Plan.samples`."""
        return self.plan().samples(dt)

    def sample_times(self, dt: float) -> FloatArray:
        """:meth:`gzmp.Plan.sample_times`."""
        return self.plan().sample_times(dt)

    def phases(self, dt: float) -> NDArray[np.str_]:
        """:meth:`gzmp.Plan.phases`."""
        return self.plan().phases(dt)

    def support_polygon(self, t: float) -> FloatArray:
        """:meth:`gzmp.Plan.support_polygon`."""
        return self.plan().support_polygon(t)

    def support_polygons(self, t: FloatArray) -> tuple[FloatArray, IntArray]:
        """:meth:`gzmp.Plan.support_polygons`."""
        return self.plan().support_polygons(t)

    def zmp_reference(self, dt: float) -> FloatArray:
        """:meth:`gzmp.Plan.zmp_reference`."""
        return self.plan().zmp_reference(dt)

    def swing_trajectories(self, dt: float) -> FootTrajectories:
        """:meth:`gzmp.Plan.swing_trajectories`."""
        return self.plan().swing_trajectories(dt)


def _target(name: str, value: Any) -> tuple[float, ...]:
    if isinstance(value, str | bytes) or not hasattr(value, "__len__") or len(value) != 3:
        raise InvalidArgumentError(f"{name} must be [x, y, yaw] [m, m, rad], got {value!r}")
    return tuple(_real(f"{name}[{i}]", x) for i, x in enumerate(value))


def _replans(value: Any) -> tuple[dict[str, Any], ...]:
    """The replan schedule, checked: entries ``{"at": t >= 0, "target": (x, y, yaw)}`` with
    increasing ``t``."""
    if isinstance(value, Mapping) or isinstance(value, str | bytes):
        raise InvalidArgumentError(f"replan must be a list of {{at, target}} tables, got {value!r}")
    out: list[dict[str, Any]] = []
    for i, entry in enumerate(value):
        if not isinstance(entry, Mapping) or set(entry) != {"at", "target"}:
            raise InvalidArgumentError(
                f"replan[{i}] must be a table {{ at = t, target = [x, y, yaw] }}, got {entry!r}"
            )
        at = _real(f"replan[{i}].at", entry["at"])
        if at < 0 or (out and at <= out[-1]["at"]):
            raise InvalidArgumentError(
                f"replan[{i}].at must be >= 0 and after the previous replan, got {at}"
            )
        out.append({"at": at, "target": _target(f"replan[{i}].target", entry["target"])})
    return tuple(out)


@functools.cache
def _paper_defaults() -> dict[str, Any]:
    """The paper's walk: the paper's robot's ``[plan]`` defaults and its sole size."""
    description, _ = robots.packaged(robots.PAPER_ROBOT)
    length, width = description.sole_size or (None, None)
    return {**robots.plan_defaults(), "foot_length": length, "foot_width": width}


def paper_walk() -> FootstepPlan:
    """The walk of Park & Youm's simulations (the defaults): 9 steps of 0.15 m, each
    0.85 s single + 0.15 s double support, 1 s standing at either end: 11 s in all,
    2200 samples at 5 ms."""
    return FootstepPlan()
