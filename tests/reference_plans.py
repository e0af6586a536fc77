"""A frozen copy of the numpy plans gzmp had before its curves moved to Rust (``gzmp.Plan``):
``FootstepPlan``'s ZMP reference, swings, phases and support polygons, and ``StepPlan`` whole
(stops, retargeted swings, replans). The tests prove ``gzmp.Plan`` equal to them; nothing
outside the tests uses this file. Copied verbatim from python/gzmp/footsteps.py and
planning.py at afdf5e6, only renamed (``RefFootstepPlan``, ``RefStepPlan``) and made
self-contained."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp.errors import InvalidArgumentError, ReplanError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

LEFT = 1
RIGHT = -1
MAX_SAMPLES = 50_000_000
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


@dataclass(frozen=True)
class RefFootstepPlan:
    """The old ``gzmp.FootstepPlan``'s curves (its fields without validation)."""

    n_steps: int
    stride: float
    step_width: float
    single_support: float
    double_support: float
    start_duration: float
    end_duration: float
    turn: float
    first_swing: str
    swing_height: float
    foot_length: float
    foot_width: float

    @classmethod
    def of(cls, plan: Any) -> RefFootstepPlan:
        """The reference of a (validated) ``gzmp.FootstepPlan``."""
        return cls(**{f.name: getattr(plan, f.name) for f in dataclasses.fields(cls)})

    @property
    def step_duration(self) -> float:
        return self.single_support + self.double_support

    @property
    def duration(self) -> float:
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
class RefStepPlan:
    """The old ``gzmp.planning.StepPlan`` (a walk as explicit footholds and times).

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
    def from_plan(cls, plan: Any) -> RefStepPlan:
        """The footholds and timing of a parametric :class:`gzmp.FootstepPlan` (same ZMP
        reference and trajectories)."""
        return cls(
            steps=plan.footsteps(),
            **_timing_of(plan),
        )

    @classmethod
    def from_footholds(
        cls,
        plan: Any,
        poses: Any,
        sides: Any,
        *,
        first_liftoff: float | None = None,
        initial: Footsteps | None = None,
    ) -> RefStepPlan:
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
    ) -> RefStepPlan:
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
    ) -> RefStepPlan:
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
