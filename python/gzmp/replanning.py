"""Replanning a closed-loop walk: new targets or footholds at any time, and capture-point
stepping for push recovery.

A :class:`Replanner` is the callback the Rust loop (``gzmp._gzmp.run_walk(replan=...)``) calls
at every generator sample. It holds the plan in force (a :class:`gzmp.planning.StepPlan`) and,
when a replan is due, plans new footholds with :mod:`gzmp.planning` — footstep placement is
Python's — and hands the walk the new plan; the :class:`gzmp.Walker` samples it from its next
generator sample on and, when the walk previews the legs' predicted momentum, predicts the
tail's (in Rust: the prediction ↔ pattern fixed point from the generator's state, started
``prediction_lead_in`` earlier on the path walked and blended in over ``prediction_blend``).
What the robot stands on stays; a swing in the air is retargeted from where it is (continuous
position, velocity, acceleration); the generator takes the tail through ``replace``, so COM and
ZMP reference stay continuous. Replans come from

* a schedule: ``(at, target)`` or ``(at, footholds)`` pairs (a configuration's
  ``[plan] replan = [{ at = 3.0, target = [x, y, yaw] }, …]``), or :meth:`Replanner.at`;
* a callback ``callback(state, replanner)`` returning None, a target ``(x, y, yaw)`` or
  footholds ``(M, 3)``;
* capture-point stepping (``[walk] stepping = true``, :class:`Stepping`).

**What stepping is, honestly.** A capture-point step adjustment on top of the preview
controller, not a model-predictive step planner. At each generator sample the divergent
component of motion of the simulated robot, ξ = c + ċ/ω (ω = √(g/z_c), c and ċ the measured
COM and velocity), is compared with the pattern's, ξ_p = r + ṙ/ω. Under the linear inverted
pendulum the difference grows as e^{ωt} while the ZMP stays at the stance foot, so when the
difference expected at the next touchdown exceeds :attr:`Stepping.threshold`, the next
foothold is moved by it (and the touchdown brought forward when the swing can still be
shortened, which slows the growth), clipped to the robot's step limits; the steps after it are
replanned to the walk's goal, and the pattern is re-based on the measured COM position and
velocity (its ZMP kept), so the preview controller plans from where the robot is. Its limits:
the step limits bound what one step can absorb (biped12's legs reach only ~0.16 m at its COM
height), the timing change is bounded by the swing already under way, the ankle torque and the
angular momentum are left to the whole-body controller, and nothing here plans over more than
the next step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp.errors import InvalidArgumentError, ReplanError
from gzmp.footsteps import LEFT
from gzmp.planning import (
    StepPlan,
    StepRegion,
    footholds_from,
    from_step,
    plan_footsteps,
    to_step,
)
from gzmp.robots import StepLimits

__all__ = ["NOTICE", "Replanner", "Stepping"]

FloatArray = NDArray[np.float64]
Callback = Callable[[dict[str, Any], "Replanner"], Any]

NOTICE = 3.0
"""A swing in the air is retargeted only with at least this many LIPM time constants √(z_c/g)
before its touchdown: the preview controller then re-plans the COM with its ZMP near the
reference. With less notice it asked for ZMP excursions of 20 cm on Talos (z_c = 0.88 m, 0.65 s
before touchdown), and the swing lands as planned instead, the new footholds after it."""


@dataclass(frozen=True)
class Stepping:
    """Settings of the capture-point stepping (module docstring).

    Attributes:
        threshold: [m] DCM error expected at the next touchdown that moves the foothold.
        least_error: [m] DCM error below which nothing is done (the controller's own).
        min_swing: [s] the shortest swing left after a replan: a swing is brought forward to
            land no sooner than this after the replan (and not moved at all with less left).
        cooldown: [s] least time between two stepping replans.
        shorten: also bring the touchdown of a swing in the air forward (to ``min_swing``
            from now), so the error grows for less time. Off by default: on biped12 the
            hurried swing and the earlier ZMP transfer of the pattern tipped the pelvis past
            40° within 0.1 s in every push we tried (20–55 N).
        rebase: restart the pattern from the measured COM position and velocity (its ZMP
            kept). Off by default: told the robot's state, the preview controller (R = 1e-6)
            asks for a ZMP far outside the sole (up to 1.6 m in a 30 N push), which made every
            push worse in our runs.
    """

    threshold: float = 0.02
    least_error: float = 0.005
    min_swing: float = 0.15
    cooldown: float = 0.03
    shorten: bool = False
    rebase: bool = False

    def __post_init__(self) -> None:
        for name in ("threshold", "least_error", "min_swing", "cooldown"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidArgumentError(f"stepping {name} must be positive, got {value!r}")


def _target(value: Any, where: str) -> FloatArray:
    target = np.asarray(value, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ReplanError(f"{where}: a target is [x, y, yaw] (3 finite numbers), got {value!r}")
    return target


class Replanner:
    """The replan callback of a closed-loop walk (module docstring).

    Args:
        robot: the :class:`gzmp.Robot` walked.
        plan: the plan the walk starts with (a :class:`gzmp.planning.StepPlan`).
        generator: the walk's :class:`gzmp.Generator` (copied for the momentum prediction).
        sim_dt: [s] the simulator period.
        limits: the robot's resolved :class:`gzmp.robots.StepLimits`.
        schedule: ``(at, target)`` or ``(at, footholds (M, 3))`` pairs, ``at`` [s].
        callback: ``callback(state, replanner)`` → None, a target or footholds.
        stepping: :class:`Stepping` settings, or None (off).
        goal: the stance centre ``[x, y, yaw]`` the walk heads for (default: the plan's
            final one).
        min_swing_left: [s] a swing in the air with less to go lands as planned (default: 0.3
            single supports or :data:`NOTICE` time constants √(z_c/g), the larger).

    A call returns None, a replan ``{"plan", "reason", "rebase"}`` or (stepping) a list of
    alternatives, best first; the loop tells :meth:`accepted` which one the walker took (a
    foothold the legs cannot reach along the tail is refused by the walker's prediction).
    """

    def __init__(
        self,
        robot: Any,
        plan: StepPlan,
        generator: Any,
        sim_dt: float,
        limits: StepLimits,
        *,
        schedule: Sequence[tuple[float, Any]] = (),
        callback: Callback | None = None,
        stepping: Stepping | None = None,
        goal: Any = None,
        min_swing_left: float | None = None,
    ) -> None:
        self.robot = robot
        self.plan = plan
        self.generator = generator
        self.dt = float(generator.dt)
        self.sim_dt = float(sim_dt)
        self.ratio = round(self.dt / self.sim_dt)
        self.limits = limits
        self.region = StepRegion.of(limits)
        self.callback = callback
        self.stepping = stepping
        time_constant = math.sqrt(float(generator.com_height) / float(robot.gravity))
        self.min_swing_left = (
            max(0.3 * plan.single_support, NOTICE * time_constant)
            if min_swing_left is None
            else float(min_swing_left)
        )
        self.goal = _target(goal, "goal") if goal is not None else self._final_centre(plan)
        self.events: list[dict[str, Any]] = []
        """Every replan made: ``time`` [s], ``reason``, ``target`` (or None), ``footholds``."""
        self._pending: list[tuple[float, Any]] = []
        self._now = 0.0
        self._last_step = -math.inf
        self._offered: list[tuple[StepPlan, dict[str, Any]]] = []
        for at, what in schedule:
            self.at(at, what)

    # ------------------------------------------------------------------ schedule

    @staticmethod
    def _final_centre(plan: StepPlan) -> FloatArray:
        s = plan.steps
        return np.array([*(0.5 * (s.position[-1] + s.position[-2])), 0.5 * (s.yaw[-1] + s.yaw[-2])])

    def at(self, time: float, what: Any) -> None:
        """Schedules a replan at ``time`` [s]: to a target ``(x, y, yaw)`` or to footholds
        ``(M, 3)``. A time before the walk's present is a :class:`~gzmp.errors.ReplanError`
        (a replan into the past)."""
        time = float(time)
        if not math.isfinite(time) or time < self._now - 1e-9:
            raise ReplanError(
                f"a replan at t = {time} s is in the past: the walk is at t = {self._now:.3f} s"
            )
        self._pending.append((time, what))
        self._pending.sort(key=lambda e: e[0])

    @property
    def last_scheduled(self) -> float:
        """[s] time of the last pending scheduled replan (-inf without)."""
        return max((at for at, _ in self._pending), default=-math.inf)

    # ------------------------------------------------------------------ the callback

    def __call__(self, state: dict[str, Any]) -> dict[str, Any] | list[dict[str, Any]] | None:
        t = float(state["time"])
        self._now = t
        due = [e for e in self._pending if e[0] <= t + 1e-9]
        if due:
            self._pending = [e for e in self._pending if e[0] > t + 1e-9]
            _, what = due[-1]
            return self._replan(state, what, f"scheduled at {due[-1][0]:g} s")
        if self.callback is not None:
            what = self.callback(state, self)
            if what is not None:
                return self._replan(state, what, "callback")
        if self.stepping is not None:
            return self._step(state)
        return None

    def _replan(self, state: dict[str, Any], what: Any, why: str) -> dict[str, Any]:
        t = float(state["time"])
        self._offered = []
        if isinstance(what, StepPlan):
            return self._offer(state, what, why, None, None)
        arr = np.asarray(what, dtype=float)
        if arr.shape == (3,):
            self.goal = _target(arr, why)
            poses = footholds_from(
                self.plan, t, self.goal, self.limits, min_swing_left=self.min_swing_left
            )
            reason = f"{why}: target ({arr[0]:.3g} m, {arr[1]:.3g} m, {arr[2]:.3g} rad)"
            target = self.goal.tolist()
        elif arr.ndim == 2 and arr.shape[1] == 3:
            poses = arr
            if len(poses) >= 2:
                self.goal = np.array(
                    [*(0.5 * (poses[-1, :2] + poses[-2, :2])), 0.5 * (poses[-1, 2] + poses[-2, 2])]
                )
            reason = f"{why}: {len(poses)} footholds"
            target = None
        else:
            raise ReplanError(
                f"{why}: a replan is a target [x, y, yaw], footholds (M, 3) or a StepPlan, got "
                f"an array of shape {arr.shape}"
            )
        new = self.plan.replanned(t, poses, min_swing_left=self.min_swing_left)
        self._check_limits(new, t)
        return self._offer(state, new, reason, target, None)

    def _check_limits(self, plan: StepPlan, t: float) -> None:
        """Every new foothold within the step limits (explicit ones are the caller's)."""
        s = plan.steps
        first = plan.stance_at(t, self.min_swing_left)["keep"]
        first = min(first, len(s))
        for k in range(max(first, 2), len(s)):
            support = np.array([*s.position[k - 1], s.yaw[k - 1]])
            landing = np.array([*s.position[k], s.yaw[k]])
            why = self.region.violation(*to_step(support, int(s.side[k]), landing))
            if why is not None:
                raise ReplanError(f"replanned footstep {k} breaks the step limits: {why}")

    # ------------------------------------------------------------------ stepping

    def accepted(self, index: int) -> None:
        """The walker took replan ``index`` of the last call: it becomes the plan in force."""
        plan, event = self._offered[index]
        self.plan = plan
        self.events.append(event)
        self._offered = []

    def _step(self, state: dict[str, Any]) -> list[dict[str, Any]] | None:
        st = self.stepping
        assert st is not None
        t = float(state["time"])
        if t - self._last_step < st.cooldown:
            return None
        g, zc = float(self.robot.gravity), float(self.generator.com_height)
        omega = math.sqrt(g / zc)
        c, cd = np.asarray(state["com"])[:2], np.asarray(state["com_velocity"])[:2]
        x = np.asarray(state["pattern"])
        xi_m, xi_p = c + cd / omega, x[:2] + x[2:4] / omega
        plan = self.plan
        at = plan.stance_at(t, st.min_swing)
        s = plan.steps
        k = at["swinging"] if at["swinging"] >= 0 else at["keep"]
        if k >= len(s):  # no step left to move
            return None
        support = s.position[k - 1]
        _, in_air = plan.phase_at(t)
        # While one foot stands the error grows as e^(ω t) (the ZMP is confined to one sole);
        # in double support the controller has the whole polygon to correct it.
        alone = float(s.time[in_air]) - t if in_air >= 0 else 0.0
        error = xi_m - xi_p
        expected = error * math.exp(omega * alone)
        if np.hypot(*error) < st.least_error or np.hypot(*expected) < st.threshold:
            return None
        touchdown = float(s.time[k])
        new_td = touchdown
        aim = s.position[k] + expected
        if at["swinging"] >= 0 and st.shorten:  # land sooner: the error grows for less time
            new_td = round((t + st.min_swing) / self.dt) * self.dt
            if new_td < touchdown:
                aim = s.position[k] + error * math.exp(omega * (new_td - t))
            else:
                new_td = touchdown
        stand = np.array([*support, s.yaw[k - 1]])
        side = int(s.side[k])
        rebase = None
        if st.rebase:
            rebase = x.copy()
            rebase[:2] = c
            rebase[2:4] = cd
            acc = 6 if len(x) == 10 else 4
            rebase[acc : acc + 2] += (g / zc) * (c - x[:2])  # the pattern's ZMP kept
        self._last_step = t
        # A foothold the legs cannot reach along the tail (the walker's prediction refuses it)
        # is moved back halfway towards the planned one, twice at most: the alternatives.
        self._offered = []
        offers = []
        for share in (1.0, 0.5, 0.25):
            goal_xy = s.position[k] + share * (aim - s.position[k])
            step = self.region.clip(*to_step(stand, side, np.array([*goal_xy, s.yaw[k]])))
            landing = from_step(stand, side, step)
            rest, _ = plan_footsteps(
                *((landing, stand) if side == LEFT else (stand, landing)),
                self.goal,
                self.limits,
                stride=plan.stride,
                step_width=plan.step_width,
                sole_size=(plan.foot_length, plan.foot_width),
                first_swing="right" if side == LEFT else "left",
            )
            poses = np.vstack([landing[None, :], rest])
            if at["swinging"] >= 0:
                new = plan.replanned(
                    t, poses, touchdown=new_td if new_td != touchdown else None,
                    min_swing_left=st.min_swing,
                )  # fmt: skip
            else:
                new = plan.replanned(t, poses, min_swing_left=st.min_swing)
            moved = landing[:2] - s.position[k]
            reason = (
                f"stepping: DCM error {1e3 * np.hypot(*error):.0f} mm "
                f"({1e3 * np.hypot(*expected):.0f} mm expected); footstep {k} moved "
                f"({1e3 * moved[0]:+.0f}, {1e3 * moved[1]:+.0f}) mm, touchdown "
                f"{new_td - touchdown:+.3f} s"
            )
            offers.append(self._offer(state, new, reason, None, rebase))
        return offers

    # ------------------------------------------------------------------ the tail

    def _offer(
        self,
        state: dict[str, Any],
        plan: StepPlan,
        reason: str,
        target: list[float] | None,
        rebase: FloatArray | None,
    ) -> dict[str, Any]:
        """The replan of ``plan`` for the walker (sampled by it from its next generator sample
        on), kept as an offer until :meth:`accepted`."""
        if abs(round(plan.duration / self.dt) * self.dt - plan.duration) > 1e-9:
            raise ReplanError(
                f"the replanned walk lasts {plan.duration} s, not a whole number of generator "
                f"periods ({self.dt} s)"
            )
        s = plan.steps
        event = {
            "time": float(state["time"]),
            "reason": reason,
            "target": target,
            "footholds": np.column_stack([s.position, s.yaw]).tolist(),
        }
        self._offered.append((plan, event))
        return {"plan": plan, "reason": reason, "rebase": rebase}
