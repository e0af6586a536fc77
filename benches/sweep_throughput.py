"""Throughput of the local sweep backend: runs per second with 1 and with 2 (or all) workers on
the same walks, the time to the first row (worker start-up plus one walk), and the CPU time
per run of the parent and its workers together (less sensitive than wall time to other load).

    python benches/sweep_throughput.py [--runs 12] [--steps 3] [--repeat 2]

Each configuration is timed ``--repeat`` times and the best is printed (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import resource
import time

from gzmp.studies import Backend, plan_runs


def _cpu() -> float:
    """CPU seconds (user + system) of this process and its finished children."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _time(base: dict, runs: list[dict], workers: int) -> tuple[float, float, float]:
    """Seconds to the first row and for all rows (including starting and stopping the pool),
    and CPU seconds per run."""
    c0 = _cpu()
    t0 = time.perf_counter()
    first = None
    n = 0
    with Backend("local", workers) as pool:
        for row in pool.unordered(base, runs):
            assert not row["error"], row["error"]
            if first is None:
                first = time.perf_counter() - t0
            n += 1
    assert n == len(runs)
    return first or 0.0, time.perf_counter() - t0, (_cpu() - c0) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    base = {"plan": {"n_steps": args.steps}, "walk": {"disturbance": {"amplitude": 8.0}}}
    runs = plan_runs({"walk.disturbance.seed": list(range(args.runs))})
    rates = {}
    for workers in sorted({1, max(2, os.cpu_count() or 1)}):
        times = [_time(base, runs, workers) for _ in range(args.repeat)]
        first, total, cpu = (min(t[i] for t in times) for i in range(3))
        rates[workers] = len(runs) / total
        print(
            f"{workers} worker(s): {len(runs)} walks of {args.steps} steps in {total:.2f} s "
            f"= {rates[workers]:.2f} runs/s, first row after {first:.2f} s, "
            f"{cpu:.3f} CPU s per run"
        )
    top = max(rates)
    print(f"speed-up with {top} workers: {rates[top] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
