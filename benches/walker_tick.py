"""One ``gzmp.Walker.tick`` from Python: the median over a walk's first second, standing at the
plan's start in double support, for biped12 and Unitree G1 full body (``examples/g1.toml``,
29 joints, nv 35; needs ``example-robot-data``). The same tick from Rust is ``cargo bench
--bench walker`` (``walker_tick/*_double_support``). Budget: ≤ 60 µs median on G1.

Run: ``python benches/walker_tick.py [--ticks 1000] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import time

import numpy as np

import gzmp
from gzmp import config

ROOT = pathlib.Path(__file__).resolve().parent.parent


def median_tick_us(cfg: config.Config, ticks: int, repeats: int) -> float:
    """Median per-tick time [µs] of ``repeats`` runs of ``ticks`` ticks from the start."""
    walker = gzmp.Walker(cfg)
    q0 = walker.initial_configuration()
    v0 = np.zeros(walker.robot.model.nv)
    runs = []
    for _ in range(repeats):
        walker.start(q0, v0)
        t0 = time.perf_counter()
        for _ in range(ticks):
            walker.tick(q0, v0)
        runs.append((time.perf_counter() - t0) / ticks)
    return 1e6 * statistics.median(runs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ticks", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    cases = {"biped12": config.from_dict({"walk": {"predicted": False}})}
    try:
        g1 = config.load(ROOT / "examples" / "g1.toml")
        cases["g1"] = g1.with_overrides({"walk.predicted": False, "plan.n_steps": 1})
    except gzmp.GzmpError as e:
        print(f"G1 skipped: {e}")
    print("| robot (nv) | Walker.tick from Python, median [µs] |\n|---|---:|")
    for name, cfg in cases.items():
        nv = cfg.built_robot().model.nv
        print(f"| {name} ({nv}) | {median_tick_us(cfg, args.ticks, args.repeats):.1f} |")


if __name__ == "__main__":
    main()
