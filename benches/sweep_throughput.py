"""Throughput of gzmp.sweep on the local process pool: runs per second with 1 and with all
workers (the issue's "scales with cores"), on the same 12 walks.

    python benches/sweep_throughput.py [--runs 12] [--steps 3]
"""

from __future__ import annotations

import argparse
import os
import time

import gzmp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=12)
    parser.add_argument("--steps", type=int, default=3)
    args = parser.parse_args()
    base = {"plan": {"n_steps": args.steps}, "walk": {"disturbance": {"amplitude": 8.0}}}
    grid = {"walk.disturbance.seed": list(range(args.runs))}
    cores = os.cpu_count() or 1
    rates = {}
    for workers in sorted({1, cores}):
        t0 = time.perf_counter()
        rows = gzmp.sweep(base, grid, workers=workers, progress=False)
        elapsed = time.perf_counter() - t0
        assert all(not r["error"] for r in rows)
        rates[workers] = len(rows) / elapsed
        print(
            f"{workers} worker(s): {len(rows)} walks of {args.steps} steps in {elapsed:.2f} s "
            f"= {rates[workers]:.2f} runs/s"
        )
    if len(rates) > 1:
        print(f"speed-up with {cores} workers: {rates[cores] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
