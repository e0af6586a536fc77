"""Walks to a target, and a walk whose target changes twice, in closed loop (issue 19).

    python scripts/walk_to_target.py --out results/targets [--robot examples/talos.toml]
        [--experiment general_predicted]

Two walks of the robot (default biped12; ``--robot`` a configuration file with a ``[robot]``
table), each written by ``gzmp.scenario.simulate`` (log, metrics, ``walk_NAME.png`` with the
replans as dotted lines, ``footprints_NAME.png`` with the COM marked where the walk replanned,
``walk_NAME.gif``):

* ``to_target``: from standing to (1.5 m, 0.5 m, 90°) — the stance centre, feet together;
* ``replanned``: towards (2.0 m, 0, 0), at 3 s to (0.8 m, 0.6 m, 90°), at 6 s to
  (1.2 m, -0.3 m, -30°).

Prints and writes ``targets.md``: ZMP error RMS, support margin, steps, replans, fall.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

from gzmp import config, experiments, scenario

WALKS = {
    "to_target": {"plan.target": [1.5, 0.5, math.pi / 2]},
    "replanned": {
        "plan.target": [2.0, 0.0, 0.0],
        "plan.replan": [
            {"at": 3.0, "target": [0.8, 0.6, math.pi / 2]},
            {"at": 6.0, "target": [1.2, -0.3, -math.pi / 6]},
        ],
    },
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/targets")
    parser.add_argument("--robot", default=None, help="a configuration file (its [robot])")
    parser.add_argument("--experiment", default="general_predicted")
    parser.add_argument("--no-animation", action="store_true")
    args = parser.parse_args()
    base = config.load(args.robot) if args.robot else config.from_dict({})
    robot = base.built_robot().name
    out = pathlib.Path(args.out)
    rows = []
    for label, overrides in WALKS.items():
        cfg = experiments.configuration(args.experiment, base, push=0.0, **overrides)
        cfg = cfg.with_overrides({"name": f"{robot}_{label}"})
        t0 = time.perf_counter()
        m = scenario.simulate(cfg, out, animate=not args.no_animation)
        rows.append(
            {
                "robot": robot,
                "walk": label,
                "experiment": args.experiment,
                "zmp_error_rms_mm": 1e3 * m["zmp_error_rms_m"],
                "support_margin_min_mm": 1e3 * m["support_margin_min_m"],
                "simulated_s": m["simulated_s"],
                "replans": [r["time_s"] for r in m.get("replans", [])],
                "fell": m["fell"],
                "stop_reason": m["stop_reason"],
                "wall_s": time.perf_counter() - t0,
            }
        )
    lines = [
        "| robot | walk | ZMP err RMS [mm] | ZMP to support edge, min [mm] | walk [s] | "
        "replans at [s] | fell |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['robot']} | {r['walk']} ({r['experiment']}) | {r['zmp_error_rms_mm']:.2f} | "
            f"{r['support_margin_min_mm']:.1f} | {r['simulated_s']:.1f} | "
            f"{', '.join(f'{t:g}' for t in r['replans']) or '-'} | "
            f"{'yes: ' + str(r['stop_reason']) if r['fell'] else 'no'} |"
        )
    text = "\n".join(lines)
    print(text)
    (out / f"targets_{robot}.md").write_text(text + "\n")
    (out / f"targets_{robot}.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
