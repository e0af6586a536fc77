"""The largest push a robot survives without stepping, by bisection on the force.

    python scripts/push_limit.py examples/g1.toml --directions forward backward left right

Each walk is the configuration's own (``gzmp simulate FILE``) with ``[plan] n_steps`` steps
and a push at the base of ``--duration`` seconds from ``--start`` (default: G1's first single
support, 2.0–2.05 s). For each direction it bisects the force between a survived and a fallen
walk to ``--tolerance`` N and prints the impulse in N·s beside the robot's *ankle limit*
M ω d: the impulse whose capture point shift Δξ = Δv / ω equals the distance d from the
stance sole's centre to the farthest centre of pressure that the sole box and the stance
leg's effort limits allow in that direction (statically, at the nominal posture, the weight
M g on one foot; ω = √(g / z_c)).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from gzmp.config import load
from gzmp.walking import run

DIRECTIONS = {"forward": 0.0, "left": math.pi / 2, "backward": math.pi, "right": -math.pi / 2}


def ankle_limit(config, angle: float, stance: str) -> tuple[float, float]:
    """(d [m], M ω d [N·s]) in direction ``angle`` for the ``stance`` ("left"/"right") foot."""
    robot = config.built_robot()
    model = robot.model
    q = np.asarray(robot.posture, dtype=float)
    frame = robot.sole_frames[0 if stance == "left" else 1]
    mass, g = model.mass, float(-model.gravity_vector[2])
    jac = np.asarray(model.frame_jacobian(q, frame, "local_world_aligned"))
    gravity = np.asarray(model.gravity(q))
    e = np.array([math.cos(angle), math.sin(angle), 0.0])
    weight = np.array([0.0, 0.0, mass * g])

    def torques(d: float) -> np.ndarray:
        # τ = g(q) − Jᵀ w, w the ground reaction at the sole: the weight at CoP d e.
        moment = np.cross(d * e, weight)
        w = np.concatenate([weight, moment])
        return (gravity - jac.T @ w)[6:]

    effort = np.asarray(model.effort_limits)  # (nv − 6) [N·m]
    leg = np.abs(jac[:, 6:]).sum(axis=0) > 1e-9  # the joints between the base and the sole
    length, width = robot.sole_size
    reach = abs(0.5 * length / math.cos(angle)) if abs(math.cos(angle)) > 1e-9 else math.inf
    reach = min(reach, abs(0.5 * width / math.sin(angle)) if abs(math.sin(angle)) > 1e-9 else reach)
    lo, hi = 0.0, reach
    if np.any(np.abs(torques(hi))[leg] > effort[leg]):
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.all(np.abs(torques(mid))[leg] <= effort[leg]) else (lo, mid)
        reach = lo
    omega = math.sqrt(g / config.generator.com_height)
    return reach, mass * omega * reach


def survives(config, force: float, angle: float, start: float, duration: float) -> dict:
    cfg = config.with_overrides(
        {
            "walk.push.force": force,
            "walk.push.angle": angle,
            "walk.push.start": start,
            "walk.push.end": start + duration,
        }
    )
    t0 = time.perf_counter()
    walk = run(cfg)
    return {
        "force": force,
        "fell": walk.fell,
        "stop_reason": walk.stop_reason,
        "wall_s": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("config")
    p.add_argument("--directions", nargs="+", default=list(DIRECTIONS), choices=list(DIRECTIONS))
    p.add_argument("--start", type=float, default=2.0, help="push start [s]")
    p.add_argument("--duration", type=float, default=0.05, help="push duration [s]")
    p.add_argument("--n-steps", type=int, default=5)
    p.add_argument("--max-force", type=float, default=400.0, help="[N] upper end of the search")
    p.add_argument("--tolerance", type=float, default=5.0, help="[N]")
    p.add_argument(
        "--stance", choices=["left", "right"], default="left", help="stance foot at the push"
    )
    p.add_argument("--json", help="write the results here")
    args = p.parse_args(argv)
    config = load(args.config).with_overrides({"plan.n_steps": args.n_steps})
    results = []
    for name in args.directions:
        angle = DIRECTIONS[name]
        reach, limit = ankle_limit(config, angle, args.stance)
        lo, hi = 0.0, args.max_force
        runs = []
        top = survives(config, hi, angle, args.start, args.duration)
        runs.append(top)
        if not top["fell"]:
            lo = hi
        while hi - lo > args.tolerance:
            mid = 0.5 * (lo + hi)
            r = survives(config, mid, angle, args.start, args.duration)
            runs.append(r)
            lo, hi = (mid, hi) if not r["fell"] else (lo, mid)
            print(f"  {name}: {mid:.1f} N {'fell' if r['fell'] else 'ok'}", file=sys.stderr)
        impulse = lo * args.duration
        row = {
            "direction": name,
            "force_N": lo,
            "impulse_Ns": impulse,
            "cop_reach_m": reach,
            "ankle_limit_Ns": limit,
            "share": impulse / limit if limit > 0 else math.nan,
            "first_fall": next((r["stop_reason"] for r in runs if r["fell"]), None),
        }
        results.append(row)
        print(
            f"{name:8s} survived {lo:6.1f} N × {args.duration} s = {impulse:5.2f} N·s; "
            f"ankle limit {limit:5.2f} N·s (d = {reach * 1000:.0f} mm): {100 * row['share']:.0f} %"
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
