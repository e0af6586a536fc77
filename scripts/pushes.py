"""Pushes at the base: whether a walk survives one (:func:`walk_survives`), the largest
survived by bisection (:func:`bisect`), and what the feet and motors could hold statically (the
*ankle limit*, :func:`ankle_limit`). The one owner of these for ``scripts/robustness.py``'s maps.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from gzmp import config, walking
from gzmp.errors import GzmpError

# ---------------------------------------------------------------------- survival and bisection


def walk_survives(cfg: config.Config) -> dict[str, Any]:
    """Walks ``cfg``: ``survived`` (no fall, the end of the plan reached), ``reason`` (why not,
    else None), ``replans`` (the walk's replans: steps moved by stepping), ``wall_s``."""
    t0 = time.perf_counter()
    try:
        m = walking.run(cfg).metrics
    except GzmpError as e:  # a walk that cannot go on (e.g. a replan out of reach)
        return {
            "survived": False,
            "reason": f"{type(e).__name__}: {e}",
            "replans": None,
            "wall_s": time.perf_counter() - t0,
        }
    # The loop ends at the end of the walker's plan unless a fall or the caller stops it (a
    # stop reason). A walk whose steps were adapted ends where its adapted plan does, which
    # the Walk does not carry (its plan is the one it started with); one that was not adapted
    # must also have walked its whole plan.
    reason = m["stop_reason"]
    if reason is None and not m.get("replans"):
        if m["simulated_s"] < m["planned_s"] - 1.5 * cfg.walk.sim_dt:
            reason = f"stopped at {m['simulated_s']:.3f} s of {m['planned_s']} s"
    return {
        "survived": reason is None and not m["fell"],
        "reason": reason,
        "replans": len(m.get("replans", [])),
        "wall_s": time.perf_counter() - t0,
    }


def bisect(
    survives: Callable[[float], dict[str, Any]], first: float, resolution: float, ceiling: float
) -> dict[str, Any]:
    """The largest ``x`` in [0, ``ceiling``] that ``survives(x)["survived"]``, 0 assumed
    survived: doubled from ``first`` while it survives, then bisected until the bracket is at
    most ``resolution`` wide. Returns ``lo`` (the largest survived, 0 if none), ``hi`` (the
    smallest fallen; None when ``ceiling`` survived) and ``walks`` (every probe: ``x`` and
    ``survives(x)``'s fields, in order)."""
    if not (first > 0.0 and resolution > 0.0 and ceiling >= first):
        raise ValueError(
            f"bisect: need 0 < first <= ceiling, resolution > 0; got "
            f"{first}, {ceiling}, {resolution}"
        )
    walks: list[dict[str, Any]] = []

    def probe(x: float) -> bool:
        r = survives(x)
        walks.append({"x": x, **r})
        return bool(r["survived"])

    lo, hi = 0.0, first
    while probe(hi):  # bracket the threshold
        lo = hi
        if hi >= ceiling:
            return {"lo": lo, "hi": None, "walks": walks}
        hi = min(2.0 * hi, ceiling)
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return {"lo": lo, "hi": hi, "walks": walks}


# ---------------------------------------------------------------------- the ankle limit


def polygon_reach(polygon: np.ndarray, origin: Sequence[float], angle: float) -> float:
    """[m] distance from ``origin`` (2,) inside the convex counter-clockwise ``polygon`` (V, 2)
    [m] to its boundary along the direction ``angle`` [rad]."""
    e = np.array([math.cos(angle), math.sin(angle)])
    p = np.asarray(polygon, dtype=float)
    o = np.asarray(origin, dtype=float)
    reach = math.inf
    for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
        normal = np.array([b[1] - a[1], a[0] - b[0]])  # outward for a counter-clockwise polygon
        toward = float(normal @ e)
        if toward > 1e-12:
            reach = min(reach, float(normal @ (a - o)) / toward)
    return max(reach, 0.0)


def effort_reach(cfg: config.Config, angle: float, stance: str, reach: float) -> float:
    """[m] the farthest CoP (≤ ``reach``) along ``angle`` [rad] from the ``stance`` ("left" /
    "right") sole's centre that the stance leg's effort limits hold statically: τ = g(q) − Jᵀ w
    at the nominal posture, w the weight M g at that CoP (bisected to round-off)."""
    robot = cfg.built_robot()
    model = robot.model
    q = np.asarray(robot.posture, dtype=float)
    frame = robot.sole_frames[0 if stance == "left" else 1]
    weight = np.array([0.0, 0.0, model.mass * float(-model.gravity_vector[2])])
    jac = np.asarray(model.frame_jacobian(q, frame, "local_world_aligned"))
    gravity = np.asarray(model.gravity(q))
    e = np.array([math.cos(angle), math.sin(angle), 0.0])
    effort = np.asarray(model.effort_limits)  # (nv − 6,) [N·m]
    leg = np.abs(jac[:, 6:]).sum(axis=0) > 1e-9  # the joints between the base and the sole

    def holds(d: float) -> bool:
        w = np.concatenate([weight, np.cross(d * e, weight)])
        return bool(np.all(np.abs((gravity - jac.T @ w)[6:])[leg] <= effort[leg]))

    if holds(reach):
        return reach
    lo, hi = 0.0, reach
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo


def ankle_limit(cfg: config.Config, plan: Any, t: float, angle: float) -> dict[str, Any]:
    """The ankle limit of a push along ``angle`` [rad] at ``t`` [s] of ``plan``: the distance
    ``d_m`` from the planned ZMP to the farthest CoP the support allows (single support: the
    stance sole and the stance leg's effort limits; double support: the hull of both soles),
    ``limit_ns`` = M ω d [N·s], ``binding`` ("sole", "effort" or "both soles") and
    ``stance`` ("left", "right" or "double")."""
    dt = cfg.generator.dt
    stance = str(plan.phases(dt)[min(round(t / dt), plan.samples(dt) - 1)])
    origin = plan.zmp_reference(dt, min(round(t / dt), plan.samples(dt) - 1))[0]
    d = polygon_reach(plan.support_polygon(t), origin, angle)
    binding = "both soles" if stance == "double" else "sole"
    if stance != "double":
        held = effort_reach(cfg, angle, stance, d)
        if held < d - 1e-9:
            d, binding = held, "effort"
    model = cfg.built_robot().model
    omega = math.sqrt(float(-model.gravity_vector[2]) / cfg.generator.com_height)
    return {"d_m": d, "limit_ns": model.mass * omega * d, "binding": binding, "stance": stance}
