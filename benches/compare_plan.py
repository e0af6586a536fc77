"""Speed of a plan's curves: ``gzmp.Plan`` (Rust) beside the numpy plans it replaced.

Run: ``python benches/compare_plan.py [--repeats 50] [--out results/bench_plan.md]``

Workload: the paper's 11 s walk (9 steps, ``gzmp.FootstepPlan()``) sampled at 1 ms (11,000
samples) — what a walk samples at its start — and the same walk with its second step's swing
retargeted twice mid-air (the tail a replan hands to the loop). The numpy side is the frozen
copy of the old implementation the tests compare with (``tests/reference_plans.py``:
``FootstepPlan``'s and ``StepPlan``'s vectorised numpy). Each row is the median over
``--repeats`` calls, the two sides interleaved (so a loaded machine slows both alike); the
ratio is numpy / gzmp. The criterion figures of the Rust calls alone: ``cargo bench --bench
plan``.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import gzmp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from reference_plans import RefFootstepPlan, RefStepPlan

DT = 0.001


def medians(calls: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Median wall time [ms] of each call, interleaved, after one warm-up call each."""
    for fn in calls.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(repeats):
        for name, fn in calls.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: 1e3 * float(np.median(ts)) for name, ts in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()

    walk = gzmp.FootstepPlan()
    plan = walk.plan()
    old_param = RefFootstepPlan.of(walk)
    old_steps = RefStepPlan.from_plan(old_param)
    poses = [[0.35, 0.1, 0.3], [0.5, -0.02, 0.3]]
    again = [[0.32, 0.12, 0.4], [0.5, 0.0, 0.4]]
    moved = plan.replanned(2.4, poses, touchdown=2.7).replanned(2.55, again, touchdown=2.75)
    old_moved = old_steps.replanned(2.4, poses, touchdown=2.7).replanned(
        2.55, again, touchdown=2.75
    )
    k = round(2.55 / DT)
    rows = [
        (
            "sole trajectories, 11 s at 1 ms",
            {
                "gzmp.Plan": lambda: plan.swing_trajectories(DT),
                "numpy FootstepPlan": lambda: old_param.swing_trajectories(DT),
                "numpy StepPlan": lambda: old_steps.swing_trajectories(DT),
            },
        ),
        (
            "ZMP reference, 11 s at 1 ms",
            {
                "gzmp.Plan": lambda: plan.zmp_reference(DT),
                "numpy FootstepPlan": lambda: old_param.zmp_reference(DT),
                "numpy StepPlan": lambda: old_steps.zmp_reference(DT),
            },
        ),
        (
            "retargeted twice: the tail's soles from 2.55 s at 1 ms",
            {
                "gzmp.Plan": lambda: moved.swing_trajectories(DT, start=k),
                "numpy StepPlan": lambda: old_moved.swing_trajectories(DT, k),
            },
        ),
        (
            "one replan (retarget) + the tail's ZMP reference at 5 ms",
            {
                "gzmp.Plan": lambda: plan.replanned(2.4, poses).zmp_reference(0.005, 480),
                "numpy StepPlan": lambda: old_steps.replanned(2.4, poses).zmp_reference(0.005, 480),
            },
        ),
    ]
    lines = [
        f"python {platform.python_version()}, numpy {np.__version__}, gzmp {gzmp.__version__}, "
        f"{platform.machine()}; median of {args.repeats}",
        "",
        "| workload | implementation | median [ms] | numpy / gzmp |",
        "|---|---|---|---|",
    ]
    for label, calls in rows:
        result = medians(calls, args.repeats)
        ours = result["gzmp.Plan"]
        for name, ms in result.items():
            ratio = "" if name == "gzmp.Plan" else f"{ms / ours:.1f}×"
            lines.append(f"| {label} | {name} | {ms:.3f} | {ratio} |")
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
