"""CPU time per simulated second of a pushed walk that adapts its steps against the same walk
without push or stepping (issue 24: >= 0.9x), three alternating runs of each, the minimum.

    python benches/stepping_speed.py examples/g1.toml      # 150 N x 0.05 s to the right
    python benches/stepping_speed.py examples/talos.toml   # 175 N x 0.1 s forward
"""

from __future__ import annotations

import math
import sys
import time

from gzmp.config import load
from gzmp.walking import run


def main(path: str) -> None:
    g1 = "g1" in path
    start, duration, force = (2.0, 0.05, 150.0) if g1 else (2.5, 0.1, 175.0)
    base = load(path).with_overrides({"plan.n_steps": 5})
    pushed = base.with_overrides(
        {
            "walk.push.force": force,
            "walk.push.angle": -math.pi / 2 if g1 else 0.0,
            "walk.push.start": start,
            "walk.push.end": start + duration,
            "walk.stepping": True,
        }
    )
    per_second: dict[str, list[float]] = {"plain": [], "pushed, stepping": []}
    for _ in range(3):
        for name, cfg in (("plain", base), ("pushed, stepping", pushed)):
            t0 = time.process_time()
            walk = run(cfg)
            cpu = time.process_time() - t0
            per_second[name].append(cpu / float(walk.t[-1]))
            print(f"{name}: {cpu:.2f} s CPU, fell {walk.fell}, {len(walk.replans)} adaptations")
    best = {k: min(v) for k, v in per_second.items()}
    ratio = best["plain"] / best["pushed, stepping"]
    print(f"CPU per simulated second {best}; speed ratio {ratio:.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
