"""Replanning a closed-loop walk: new targets or footholds at any time, and capture-point
stepping for push recovery.

A :class:`Replanner` is the callback the Rust loop (``gzmp._gzmp.run_walk(replan=...)``) calls
at every generator sample. It holds the plan in force (a :class:`gzmp.Plan`) and,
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
Step adaptation after a push (``[walk] stepping = true``) is not a replan from here: the
:class:`gzmp.Walker` adapts the swing's foothold and touchdown itself, in Rust, at every
generator sample of single support (``rust/src/walk/stepping.rs``). A replan from here after an
adaptation starts from this replanner's plan, not the adapted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Plan
from gzmp.errors import ReplanError
from gzmp.planning import (
    StepRegion,
    footholds_from,
    to_step,
)
from gzmp.robots import StepLimits

__all__ = ["NOTICE", "Replanner"]

FloatArray = NDArray[np.float64]
Callback = Callable[[dict[str, Any], "Replanner"], Any]

NOTICE = 3.0
"""A swing in the air is retargeted only with at least this many LIPM time constants √(z_c/g)
before its touchdown: the preview controller then re-plans the COM with its ZMP near the
reference. With less notice it asked for ZMP excursions of 20 cm on Talos (z_c = 0.88 m, 0.65 s
before touchdown), and the swing lands as planned instead, the new footholds after it."""


def _target(value: Any, where: str) -> FloatArray:
    target = np.asarray(value, dtype=float).reshape(-1)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ReplanError(f"{where}: a target is [x, y, yaw] (3 finite numbers), got {value!r}")
    return target


class Replanner:
    """The replan callback of a closed-loop walk (module docstring).

    Args:
        robot: the :class:`gzmp.Robot` walked.
        plan: the plan the walk starts with (a :class:`gzmp.Plan`).
        generator: the walk's :class:`gzmp.Generator` (copied for the momentum prediction).
        sim_dt: [s] the simulator period.
        limits: the robot's resolved :class:`gzmp.robots.StepLimits`.
        schedule: ``(at, target)`` or ``(at, footholds (M, 3))`` pairs, ``at`` [s].
        callback: ``callback(state, replanner)`` → None, a target or footholds.
        goal: the stance centre ``[x, y, yaw]`` the walk heads for (default: the plan's
            final one).
        min_swing_left: [s] a swing in the air with less to go lands as planned (default: 0.3
            single supports or :data:`NOTICE` time constants √(z_c/g), the larger).

    A call returns None or a replan ``{"plan", "reason", "rebase"}``; the loop tells
    :meth:`accepted` when the walker took it (a foothold the legs cannot reach along the tail
    is refused by the walker's prediction).
    """

    def __init__(
        self,
        robot: Any,
        plan: Plan,
        generator: Any,
        sim_dt: float,
        limits: StepLimits,
        *,
        schedule: Sequence[tuple[float, Any]] = (),
        callback: Callback | None = None,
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
        self._offered: list[tuple[Plan, dict[str, Any]]] = []
        for at, what in schedule:
            self.at(at, what)

    # ------------------------------------------------------------------ schedule

    @staticmethod
    def _final_centre(plan: Plan) -> FloatArray:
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
        return None

    def _replan(self, state: dict[str, Any], what: Any, why: str) -> dict[str, Any]:
        t = float(state["time"])
        self._offered = []
        if isinstance(what, Plan):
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
                f"{why}: a replan is a target [x, y, yaw], footholds (M, 3) or a Plan, got "
                f"an array of shape {arr.shape}"
            )
        new = self.plan.replanned(t, poses, min_swing_left=self.min_swing_left)
        self._check_limits(new, t)
        return self._offer(state, new, reason, target, None)

    def _check_limits(self, plan: Plan, t: float) -> None:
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

    def accepted(self, index: int) -> None:
        """The walker took replan ``index`` of the last call: it becomes the plan in force."""
        plan, event = self._offered[index]
        self.plan = plan
        self.events.append(event)
        self._offered = []

    # ------------------------------------------------------------------ the tail

    def _offer(
        self,
        state: dict[str, Any],
        plan: Plan,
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
