"""What a replan costs a closed-loop walk: the real-time factor (simulated time over the walk's
wall time, its set-up and prediction counted) of a walk to a target, and of the same walk whose
target changes twice mid-walk, on biped12 and Talos full body (``examples/talos.toml``); the
issue's bar: the replanned walk at ≥ 0.9× the speed of the walk without replans.

Run: ``python benches/replan_speed.py [--robots biped12,talos]``
"""

from __future__ import annotations

import argparse
import pathlib
import warnings

import gzmp
from gzmp import config, experiments

ROOT = pathlib.Path(__file__).resolve().parent.parent
TARGET = [1.5, 0.0, 0.0]
REPLANS = [{"at": 3.0, "target": [0.6, 0.4, 0.8]}, {"at": 6.0, "target": [1.0, -0.3, -0.5]}]


def walks(base: config.Config) -> dict[str, dict]:
    """The walk to TARGET, and the walk whose target changes twice; their metrics."""
    out = {}
    for label, extra in (("to target", {}), ("target changed twice", {"plan.replan": REPLANS})):
        cfg = experiments.configuration(
            "general_predicted", base, push=0.0, **{"plan.target": TARGET, **extra}
        )
        out[label] = gzmp.run(cfg).metrics
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="biped12,talos")
    args = parser.parse_args()
    bases = {"biped12": config.from_dict({}), "talos": None}
    print("| robot | walk | simulated [s] | real-time × | replans | replan share of wall |")
    print("|---|---|---:|---:|---:|---:|")
    for name in args.robots.split(","):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", gzmp.ModelWarning)
            base = bases.get(name) or config.load(ROOT / "examples" / f"{name}.toml")
            ms = walks(base)
        plain = ms["to target"]["real_time_factor"]
        for label, m in ms.items():
            t = m["timing"]
            share = (t["replan_s"] + t["prediction_s"] - t["setup_s"]) / t["total_s"]
            share = max(share, 0.0)
            print(
                f"| {name} | {label} | {m['simulated_s']:.1f} | {m['real_time_factor']:.2f} "
                f"({m['real_time_factor'] / plain:.2f}×) | {len(m.get('replans', []))} | "
                f"{100 * share:.1f} % |"
            )


if __name__ == "__main__":
    main()
