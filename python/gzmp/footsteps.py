"""Footstep plans: ZMP reference, support polygons and swing-foot trajectories.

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

ZMP reference. Piecewise linear in time (Kajita's reference): it rests at the midpoint
of the initial feet, moves to the first support foot during the last
``double_support`` seconds of the start phase, sits at the support-foot centre in each
single support, moves linearly from the old to the new support-foot centre in each
double support, and after the last touchdown moves to the midpoint of the final feet
(during that double support) and rests there. Every move happens while both feet are
down, along a segment between points of the two soles, so the reference lies inside
the support polygon at every instant.

Footsteps are indexed k = 0..n_steps+1 with alternating sides: k = 0 is the initial
pose of the first swing foot, k = 1 the initial support foot, and footstep k >= 2 is
step k - 1, which swings the foot from footstep k - 2 while footstep k - 1 supports.

Invalid fields and arguments raise :class:`gzmp.errors.InvalidArgumentError` (a
``ValueError``) whose message names the field and its value.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp import robots
from gzmp.errors import InvalidArgumentError

__all__ = [
    "FootTrajectories",
    "FootTrajectory",
    "FootstepPlan",
    "Footsteps",
    "paper_walk",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

LEFT = 1
"""Side code of the left foot in :attr:`Footsteps.side`."""
RIGHT = -1
"""Side code of the right foot in :attr:`Footsteps.side`."""

_EPS_T = 1e-9  # [s] tolerance on phase boundaries against round-off in k * dt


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
    """Both feet over the walk: ``time (N,) [s]``, ``left`` and ``right``."""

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


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InvalidArgumentError(f"{name} must be a real number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidArgumentError(f"{name} must be finite, got {x}")
    return x


def _min_jerk(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Min-jerk quintic s(tau), 0 -> 1 with zero first and second derivatives at both
    ends; returns s, ds/dtau, d2s/dtau2."""
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return s, ds, dds


def _bump(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """h(tau) = 64 tau^3 (1 - tau)^3: 0 -> 1 (at tau = 1/2) -> 0 with zero first and
    second derivatives at both ends; returns h, dh/dtau, d2h/dtau2."""
    a = tau * (1.0 - tau)
    h = 64.0 * a**3
    dh = 192.0 * a**2 * (1.0 - 2.0 * tau)
    ddh = 384.0 * a * ((1.0 - 2.0 * tau) ** 2 - a)
    return h, dh, ddh


MAX_SAMPLES = 50_000_000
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

    # ------------------------------------------------------------------ timing

    @property
    def step_duration(self) -> float:
        """[s] one step: single support + double support."""
        return self.single_support + self.double_support

    @property
    def duration(self) -> float:
        """[s] the whole walk: start + n_steps steps + end."""
        return self.start_duration + self.n_steps * self.step_duration + self.end_duration

    def _check_dt(self, dt: float) -> float:
        dt = _real("dt", dt)
        if dt <= 0.0:
            raise InvalidArgumentError(f"dt must be positive, got {dt}")
        shortest = min(
            ("single_support", self.single_support),
            ("double_support", self.double_support),
            ("start_duration", self.start_duration),
            ("end_duration", self.end_duration),
            key=lambda item: item[1],
        )
        if dt > shortest[1]:
            name, value = shortest
            raise InvalidArgumentError(
                f"dt must not exceed the shortest phase ({name} = {value} s), got {dt}"
            )
        return dt

    def samples(self, dt: float) -> int:
        """Number of samples N = round(duration / dt) at period ``dt`` [s] (at most
        :data:`MAX_SAMPLES`)."""
        n = round(self.duration / self._check_dt(dt))
        if n > MAX_SAMPLES:
            raise InvalidArgumentError(
                f"dt = {dt} s samples the {self.duration} s plan {n:.3g} times; at most "
                f"{MAX_SAMPLES} samples (use a larger dt or a shorter plan)"
            )
        return n

    def sample_times(self, dt: float) -> FloatArray:
        """``(N,)`` [s] sample times t_k = k * dt, k = 0..N-1."""
        return np.arange(self.samples(dt), dtype=float) * self._check_dt(dt)

    # --------------------------------------------------------------- footholds

    def footsteps(self) -> Footsteps:
        """The footholds, initial feet first, then one per step (:class:`Footsteps`)."""
        n, k_total = self.n_steps, self.n_steps + 2
        first = LEFT if self.first_swing == "left" else RIGHT
        side = np.array([first * (-1) ** k for k in range(k_total)], dtype=np.int64)
        heading = self.turn * np.arange(n + 1, dtype=float)
        centre = np.zeros((n + 1, 2))
        for i in range(1, n + 1):
            chord = 0.5 * (heading[i - 1] + heading[i])
            centre[i] = centre[i - 1] + self.stride * np.array([math.cos(chord), math.sin(chord)])
        # centre-line pose of footstep k
        pose = np.concatenate(([0, 0], np.arange(1, n + 1)))
        yaw = heading[pose]
        normal = np.column_stack((-np.sin(yaw), np.cos(yaw)))
        position = centre[pose] + (0.5 * self.step_width * side)[:, None] * normal
        liftoff = np.full(k_total, np.nan)
        liftoff[2:] = self.start_duration + np.arange(n) * self.step_duration
        time = np.zeros(k_total)
        time[2:] = liftoff[2:] + self.single_support
        return Footsteps(position=position, yaw=yaw, side=side, time=time, liftoff=liftoff)

    def _schedule(self, t: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
        """Per time: newest landed footstep, swinging footstep (or -1), swing tau."""
        rel = (t - self.start_duration) / self.step_duration
        i = np.floor(rel + _EPS_T / self.step_duration).astype(np.int64)
        local = t - self.start_duration - i * self.step_duration
        swing = (i >= 0) & (i < self.n_steps) & (local < self.single_support - _EPS_T)
        landed = np.clip(np.where(swing, i, i + 1), 0, self.n_steps)
        swinging = np.where(swing, i + 2, -1)
        tau = np.where(swing, np.clip(local / self.single_support, 0.0, 1.0), 0.0)
        return landed + 1, swinging, tau

    def phases(self, dt: float) -> NDArray[np.str_]:
        """``(N,)`` label per sample at t_k = k * dt: ``"left"`` or ``"right"`` (the
        foot supporting alone) or ``"double"``."""
        steps = self.footsteps()
        _, swinging, _ = self._schedule(self.sample_times(dt))
        support_side = steps.side[np.maximum(swinging - 1, 0)]
        label = np.where(support_side == LEFT, "left", "right")
        return np.where(swinging >= 0, label, "double")

    def support_polygon(self, t: float) -> FloatArray:
        """``(V, 2)`` [m] counter-clockwise support polygon at time ``t`` [s].

        One sole box in single support, the convex hull of both in double support (computed
        by the walk's own polygon code, ``gzmp._gzmp.support_polygon``). Before 0 the initial
        stance applies, after :attr:`duration` the final stance.
        """
        from gzmp._gzmp import support_polygon

        t = _real("t", t)
        steps = self.footsteps()
        newest, swinging, _ = self._schedule(np.array([t]))
        feet = [int(swinging[0]) - 1] if swinging[0] >= 0 else [int(newest[0]), int(newest[0]) - 1]
        soles = np.array([[*steps.position[k], steps.yaw[k]] for k in feet])
        return np.asarray(support_polygon(soles, (self.foot_length, self.foot_width)))

    def support_polygons(self, t: FloatArray, max_vertices: int = 8) -> tuple[FloatArray, IntArray]:
        """The support polygons at many times at once: a table ``(P, max_vertices, 2)`` [m] of
        the distinct polygons (counter-clockwise, NaN-padded) and ``(N,)`` indices into it, one
        per time in ``t`` ``(N,)`` [s]; ``table[index[k]]`` is :meth:`support_polygon` (t[k])."""
        t = np.asarray(t, dtype=np.float64)
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise InvalidArgumentError(f"t must be a finite (N,) array of times, got {t.shape}")
        newest, swinging, _ = self._schedule(t)
        keys = np.where(swinging >= 0, -swinging, newest)  # < 0: single support on a foot
        distinct, index = np.unique(keys, return_inverse=True)
        table = np.full((len(distinct), max_vertices, 2), np.nan)
        first = np.zeros(len(distinct), dtype=np.int64)
        first[index[::-1]] = np.arange(len(t))[::-1]  # the first sample of each polygon
        for j in range(len(distinct)):
            poly = self.support_polygon(float(t[first[j]]))
            table[j, : len(poly)] = poly[:max_vertices]
        return table, index.astype(np.int64)

    # ----------------------------------------------------------- trajectories

    def zmp_reference(self, dt: float) -> FloatArray:
        """``(N, 2)`` [m] ZMP reference p_d(k) at t_k = k * dt, piecewise linear in time
        (module docstring)."""
        t = self.sample_times(dt)
        steps = self.footsteps()
        pos, ds, t0 = steps.position, self.double_support, self.start_duration
        knot_t: list[float] = [0.0]
        knot_p: list[FloatArray] = [0.5 * (pos[0] + pos[1])]
        shift = min(ds, t0)
        if t0 - shift > 0.0:
            knot_t.append(t0 - shift)
            knot_p.append(knot_p[0])
        knot_t.append(t0)
        knot_p.append(pos[1])
        last = len(steps) - 1
        for k in range(2, last + 1):
            knot_t.append(float(steps.time[k]))
            knot_p.append(pos[k - 1])
            knot_t.append(float(steps.time[k]) + ds)
            knot_p.append(pos[k] if k < last else 0.5 * (pos[last - 1] + pos[last]))
        kp = np.array(knot_p)
        return np.column_stack([np.interp(t, knot_t, kp[:, j]) for j in range(2)])

    def swing_trajectories(self, dt: float) -> FootTrajectories:
        """Sole-centre trajectories of both feet at t_k = k * dt.

        A swing moves x, y and yaw along a minimum-jerk quintic and lifts z along
        ``swing_height * 64 tau^3 (1 - tau)^3`` (apex at mid-swing), tau = swing time /
        single_support; velocity and acceleration vanish at lift-off and touchdown. A
        foot on the ground is stationary at its foothold with z = 0.
        """
        dt = self._check_dt(dt)
        t = self.sample_times(dt)
        steps = self.footsteps()
        newest, swinging, tau = self._schedule(t)
        s, ds, dds = _min_jerk(tau)
        h, dh, ddh = _bump(tau)
        ss = self.single_support
        n = t.shape[0]
        feet: dict[int, FootTrajectory] = {}
        for code in (LEFT, RIGHT):
            # the foot's newest foothold: the newest landed footstep or, as sides
            # alternate, the one before it
            home = np.where(steps.side[newest] == code, newest, newest - 1)
            moving = (swinging >= 0) & (steps.side[np.maximum(swinging, 0)] == code)
            start = np.where(moving, swinging - 2, home)
            goal = np.where(moving, swinging, home)
            dp = steps.position[goal] - steps.position[start]
            dyaw = steps.yaw[goal] - steps.yaw[start]
            sm = np.where(moving, s, 0.0)
            position = np.zeros((n, 3))
            velocity = np.zeros((n, 3))
            acceleration = np.zeros((n, 3))
            position[:, :2] = steps.position[start] + dp * sm[:, None]
            velocity[:, :2] = dp * (np.where(moving, ds, 0.0) / ss)[:, None]
            acceleration[:, :2] = dp * (np.where(moving, dds, 0.0) / ss**2)[:, None]
            position[:, 2] = np.where(moving, self.swing_height * h, 0.0)
            velocity[:, 2] = np.where(moving, self.swing_height * dh / ss, 0.0)
            acceleration[:, 2] = np.where(moving, self.swing_height * ddh / ss**2, 0.0)
            feet[code] = FootTrajectory(
                position=position,
                velocity=velocity,
                acceleration=acceleration,
                yaw=steps.yaw[start] + dyaw * sm,
                yaw_rate=dyaw * np.where(moving, ds, 0.0) / ss,
                yaw_acc=dyaw * np.where(moving, dds, 0.0) / ss**2,
                contact=~moving,
            )
        return FootTrajectories(time=t, left=feet[LEFT], right=feet[RIGHT])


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
