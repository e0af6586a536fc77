"""Speed of footstep planning and of one replan, beside PlaCo's when it is installed.

Run: ``python benches/compare_replanning.py [--repeats 200] [--out results/bench_replanning.md]``

Workload (biped12, its step limits, the paper's timing, dt = 5 ms, general model, N_L = 400):

* plan: ``gzmp.planning.plan_to_target`` from the initial stance to (1.5 m, 0.5 m, 90°) — the
  footholds and their times.
* replan: at t = 2.4 s (the second step's swing in the air) to a new target (0.6 m, 0.3 m,
  0.4 rad): the footholds from the stance kept (``footholds_from``), the new plan
  (``gzmp.Plan.replanned``: the swing retargeted), its ZMP reference from the next generator
  sample on, and ``Generator.replace`` + ``truncate`` of the online queue — what the issue
  times. Also reported: the same plus the sole trajectories of the tail at 1 ms (what the
  closed loop also needs; the momentum prediction of a tail is timed apart, it is optional).
* PlaCo (``pip install placo``, bench only): ``FootstepsPlannerNaive.plan`` to the same target,
  and one ``WalkPatternGenerator.replan`` (its QP over the remaining supports) on biped12's URDF
  with its frames renamed to PlaCo's conventions, same timing, feet spacing and COM height.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import math
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gzmp import config, prediction
from gzmp.planning import footholds_from, plan_to_target

TARGET = (1.5, 0.5, math.pi / 2)
NEW_TARGET = (0.6, 0.3, 0.4)
REPLAN_AT = 2.4


def timeit(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median and min wall time of ``fn()`` [ms] after one warm-up call."""
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts)), 1e3 * min(ts)


def gzmp_rows(repeats: int) -> list[tuple[str, float, float]]:
    cfg = config.from_dict({"plan": {"target": list(TARGET)}})
    limits = cfg.step_limits()
    parametric = cfg.plan.parametric
    plan = plan_to_target(parametric, TARGET, limits)
    gen = cfg.generator.build()
    dt = gen.dt
    zmp = plan.zmp_reference(dt)
    k = round(REPLAN_AT / dt)

    def fresh() -> None:
        gen.reset(com=zmp[0])
        gen.push(zmp[k:])

    def replan(feet: bool) -> Any:
        poses = footholds_from(plan, REPLAN_AT, NEW_TARGET, limits)
        new = plan.replanned(REPLAN_AT, poses)
        tail = new.zmp_reference(dt, start=k)
        gen.replace(0, tail)
        gen.truncate(len(tail))
        if feet:
            new.swing_trajectories(0.001, start=5 * k)
        return new

    fresh()
    rows = [
        (
            "gzmp: plan to the target (footholds + times)",
            *timeit(lambda: plan_to_target(parametric, TARGET, limits), repeats),
        )
    ]
    rows.append(
        (
            "gzmp: one replan (footholds + ZMP reference + replace)",
            *timeit(lambda: replan(False), repeats),
        )
    )
    rows.append(
        (
            "gzmp: one replan + the tail's sole trajectories at 1 ms",
            *timeit(lambda: replan(True), repeats),
        )
    )
    new = replan(False)
    robot = cfg.built_robot()
    t0 = time.perf_counter()
    prediction.plan_with_predicted_momentum(robot, gen, new)
    rows.append(
        (
            "gzmp: the legs' momentum predicted over a whole replanned walk (optional)",
            1e3 * (time.perf_counter() - t0),
            float("nan"),
        )
    )
    return rows  # fmt: skip


def placo_rows(repeats: int) -> list[tuple[str, float, float]]:
    try:
        import placo
    except ImportError:
        return []
    import tempfile

    from gzmp import robots

    cfg = config.from_dict({})
    plan = cfg.plan
    urdf = (robots.folder("biped12") / "biped12.urdf").read_text()
    for a, b in (("l_sole", "left_foot"), ("r_sole", "right_foot"), ('"pelvis"', '"trunk"')):
        urdf = urdf.replace(a, b)
    folder = Path(tempfile.mkdtemp())
    (folder / "robot.urdf").write_text(urdf)
    robot = placo.HumanoidRobot(str(folder), 0, urdf)
    posture = robots.biped12().posture
    robot.state.q = np.asarray(posture)
    robot.update_kinematics()
    p = placo.HumanoidParameters()
    p.dt = 0.005
    p.single_support_duration = plan.single_support
    p.double_support_ratio = plan.double_support / plan.single_support
    p.startend_double_support_ratio = 1.0
    p.planned_timesteps = 400
    p.walk_com_height = 0.27
    p.walk_foot_height = plan.swing_height
    p.feet_spacing = plan.step_width
    p.foot_length, p.foot_width = plan.foot_length, plan.foot_width
    p.walk_max_dx_forward = plan.stride
    p.walk_max_dx_backward = 0.1
    p.walk_max_dy = 0.05
    p.walk_max_dtheta = 0.35
    planner = placo.FootstepsPlannerNaive(p)

    def frame(x: float, y: float, yaw: float) -> Any:
        m = np.eye(4)
        m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        m[:2, 3] = [x, y]
        return m

    def targets(t: tuple[float, float, float]) -> tuple[Any, Any]:
        x, y, yaw = t
        w = p.feet_spacing / 2
        return (
            frame(x - w * math.sin(yaw), y + w * math.cos(yaw), yaw),
            frame(x + w * math.sin(yaw), y - w * math.cos(yaw), yaw),
        )

    left, right = frame(0, p.feet_spacing / 2, 0), frame(0, -p.feet_spacing / 2, 0)

    def plan_steps(t: tuple[float, float, float]) -> Any:
        planner.configure(*targets(t))
        return planner.plan(placo.HumanoidRobot_Side.left, left, right)

    rows = [
        (
            "PlaCo: FootstepsPlannerNaive.plan to the target",
            *timeit(lambda: plan_steps(TARGET), repeats),
        )
    ]
    walk = placo.WalkPatternGenerator(robot, p)
    supports = placo.FootstepsPlanner.make_supports(
        plan_steps(TARGET), 0.0, True, p.has_double_support(), True
    )
    t0 = time.perf_counter()
    trajectory = walk.plan(supports, robot.com_world(), 0.0)
    whole = 1e3 * (time.perf_counter() - t0)
    rows.append(("PlaCo: WalkPatternGenerator.plan, the whole walk (once)", whole, float("nan")))
    planner.configure(*targets(NEW_TARGET))
    ts = []
    for _ in range(min(repeats, 5)):
        t0 = time.perf_counter()
        if walk.can_replan_supports(trajectory, REPLAN_AT):
            new_supports = walk.replan_supports(planner, trajectory, REPLAN_AT, REPLAN_AT)
            walk.replan(new_supports, trajectory, REPLAN_AT)
        ts.append(time.perf_counter() - t0)
    rows.append(
        (
            "PlaCo: one replan (replan_supports + replan, its QP)",
            1e3 * float(np.median(ts)),
            1e3 * min(ts),
        )
    )
    return rows  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    rows = gzmp_rows(args.repeats)
    try:
        rows += placo_rows(args.repeats)
        placo_version = md.version("placo")
    except md.PackageNotFoundError:
        placo_version = "not installed"
    lines = [
        f"machine: {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, gzmp {md.version('gzmp')}, placo {placo_version}",
        "",
        "| what | median [ms] | min [ms] |",
        "|---|---|---|",
        *(f"| {name} | {med:.3f} | {lo:.3f} |" for name, med, lo in rows),
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
