"""Robustness of the closed-loop walks: the largest hip push each controller survives, and the
success rate under the paper's random disturbance over many seeds.

    python scripts/robustness.py --out results/robustness [--seeds 100] [--workers 2]
        [--controllers "table_cart,table_cart + stepping"] [--levels 16,24]

Writes ``robustness.json``, ``robustness.md`` (the README's tables) and ``robustness.png``.
"Survives" means the walk ends without a fall (COM below 0.7 z_c, pelvis tilt over 0.7 rad, a
diverged simulation, or the measured ZMP outside the planned support polygon for over 0.1 s).
The push acts on the pelvis at 2.5 s (single support on the right foot), forward (+x) or
sideways (+y), for 0.1 s or 0.3 s; its largest survivable magnitude is bracketed by bisection to
0.5 N. The random disturbance is footnote 4's (resampled every 5 ms with probability 0.5).
"+ stepping" rows walk with capture-point stepping (``[walk] stepping = true``,
``gzmp.replanning``).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import pathlib
import time
from typing import Any

import numpy as np

from gzmp import experiments, walking
from gzmp.errors import GzmpError

STEPPING = {"walk.stepping": True}
CONTROLLERS = {  # label: (experiment, overrides)
    "table_cart": ("table_cart", {}),
    "general (literal)": ("general", {"push": 0.0}),
    "general_predicted": ("general_predicted", {"push": 0.0}),
    "table_cart + stepping": ("table_cart", STEPPING),
    "general_predicted + stepping": ("general_predicted", {"push": 0.0, **STEPPING}),
}
RANDOM = {  # label: (experiment, overrides)
    "table_cart": ("table_cart", {}),
    "general (literal)": ("general_random", {}),
    "general_predicted": ("general_predicted_random", {}),
    "table_cart + stepping": ("table_cart", STEPPING),
    "general_predicted + stepping": ("general_predicted_random", STEPPING),
}
DIRECTIONS = {"forward": 0.0, "sideways": math.pi / 2}
DURATIONS = (0.1, 0.3)
LEVELS = (8.0, 12.0, 16.0, 24.0)
PUSH_STEPS = 5  # walks of 5 steps (8 s) for the push tests: the push is at 2.5 s


def survives(name: str, overrides: dict[str, Any]) -> bool:
    try:
        m = walking.run(experiments.configuration(name, **overrides)).metrics
    except GzmpError:  # a walk that cannot go on (e.g. a replan out of reach) did not survive
        return False
    return not m["fell"]


def _push_task(args: tuple[str, str, float, float]) -> dict[str, Any]:
    label, direction, duration, resolution = args
    name, base = CONTROLLERS[label]
    common = {
        **base,
        "n_steps": PUSH_STEPS,
        "push_angle": DIRECTIONS[direction],
        "push_start": 2.5,
        "push_end": 2.5 + duration,
    }
    lo, hi = 0.0, 20.0
    while survives(name, {**common, "push": hi}) and hi < 1000.0:  # bracket the threshold
        lo, hi = hi, 2.0 * hi
    walks = 0
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        walks += 1
        if survives(name, {**common, "push": mid}):
            lo = mid
        else:
            hi = mid
    return {
        "controller": label,
        "direction": direction,
        "duration_s": duration,
        "largest_survived_n": lo,
        "smallest_failed_n": hi,
        "impulse_ns": lo * duration,
    }


def _random_task(args: tuple[str, float, int]) -> dict[str, Any]:
    label, level, seed = args
    name, base = RANDOM[label]
    try:
        cfg = experiments.configuration(name, **base, random_amplitude=level, seed=seed)
        m = walking.run(cfg).metrics
    except GzmpError as e:
        return {
            "controller": label, "level_n": level, "seed": seed, "fell": True,
            "fell_at_s": None, "error": str(e), "zmp_error_rms_m": None,
            "zmp_error_p99_m": None,
        }  # fmt: skip
    return {
        "controller": label,
        "level_n": level,
        "seed": seed,
        "fell": m["fell"],
        "fell_at_s": m["fell_at_s"],
        "zmp_error_rms_m": m["zmp_error_rms_m"],
        "zmp_error_p99_m": max(m["zmp_error_p99_m"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="results/robustness")
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--workers", type=int, default=multiprocessing.cpu_count())
    parser.add_argument("--resolution", type=float, default=0.5, help="[N] of the bisection")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated")
    parser.add_argument("--levels", default=",".join(f"{lv:g}" for lv in LEVELS))
    parser.add_argument(
        "--reuse-pushes", default=None, help="pushes.json of an earlier run: its rows are kept"
    )
    args = parser.parse_args()
    controllers = [c.strip() for c in args.controllers.split(",")]
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        parser.error(f"unknown controller {unknown[0]!r}; known: {', '.join(CONTROLLERS)}")
    levels = tuple(float(x) for x in args.levels.split(","))
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    reused = json.loads(pathlib.Path(args.reuse_pushes).read_text()) if args.reuse_pushes else []
    reused = [p for p in reused if p["controller"] in controllers]
    done = {(p["controller"], p["direction"], p["duration_s"]) for p in reused}
    push_jobs = [
        (c, d, t, args.resolution)
        for c in controllers
        for d in DIRECTIONS
        for t in DURATIONS
        if (c, d, t) not in done
    ]
    random_jobs = [(c, lv, s) for c in controllers for lv in levels for s in range(args.seeds)]
    with multiprocessing.Pool(args.workers) as pool:
        pushes = reused + pool.map(_push_task, push_jobs)
        t1 = time.perf_counter()
        (out / "pushes.json").write_text(json.dumps(pushes, indent=2) + "\n")
        randoms = pool.map(_random_task, random_jobs, chunksize=4)
    t2 = time.perf_counter()
    rates = []
    for c in controllers:
        for lv in levels:
            rows = [r for r in randoms if r["controller"] == c and r["level_n"] == lv]
            ok = [r for r in rows if not r["fell"]]
            rates.append(
                {
                    "controller": c,
                    "level_n": lv,
                    "seeds": len(rows),
                    "success_rate": len(ok) / len(rows),
                    "zmp_error_rms_median_m": float(np.median([r["zmp_error_rms_m"] for r in ok]))
                    if ok
                    else None,
                    "zmp_error_p99_max_m": max(r["zmp_error_p99_m"] for r in ok) if ok else None,
                    "errors": sum(1 for r in rows if r.get("error")),
                }
            )
    results = {
        "pushes": pushes,
        "random": rates,
        "random_runs": randoms,
        "seconds": {"pushes": t1 - t0, "random": t2 - t1},
        "workers": args.workers,
    }
    (out / "robustness.json").write_text(json.dumps(results, indent=2) + "\n")
    md = [
        "| controller | push | 0.1 s: largest survived [N] | 0.3 s: largest survived [N] |",
        "|---|---|---|---|",
    ]
    for c in controllers:
        for d in DIRECTIONS:
            cells = [
                next(
                    p
                    for p in pushes
                    if p["controller"] == c and p["direction"] == d and p["duration_s"] == t
                )
                for t in DURATIONS
            ]
            md.append(
                f"| {c} | {d} | "
                + " | ".join(
                    f"{p['largest_survived_n']:.1f} ({p['impulse_ns']:.2f} N·s)" for p in cells
                )
                + " |"
            )
    md += [
        "",
        f"| controller | {' | '.join(f'{lv:g} N' for lv in levels)} |",
        "|---|" + "---|" * len(levels),
    ]
    for c in controllers:
        cells = [
            next(r for r in rates if r["controller"] == c and r["level_n"] == lv) for lv in levels
        ]
        md.append(
            f"| {c} | "
            + " | ".join(f"{100 * r['success_rate']:.0f} % of {r['seeds']}" for r in cells)
            + " |"
        )
    (out / "robustness.md").write_text("\n".join(md) + "\n")
    _figure(pushes, rates, controllers, out / "robustness.png")
    print("\n".join(md))
    print(f"pushes {t1 - t0:.0f} s, random {t2 - t1:.0f} s on {args.workers} workers")


def _figure(
    pushes: list[dict[str, Any]],
    rates: list[dict[str, Any]],
    controllers: list[str],
    path: pathlib.Path,
) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    ax_push, ax_rate = fig.subplots(1, 2)
    cases = [(d, t) for d in DIRECTIONS for t in DURATIONS]
    width = 0.8 / len(controllers)
    for i, c in enumerate(controllers):
        values = [
            next(
                p["largest_survived_n"]
                for p in pushes
                if p["controller"] == c and p["direction"] == d and p["duration_s"] == t
            )
            for d, t in cases
        ]
        ax_push.bar(np.arange(len(cases)) + i * width, values, width, label=c)
    ax_push.set_xticks(np.arange(len(cases)) + 0.4 - width / 2, [f"{d}\n{t} s" for d, t in cases])
    ax_push.set_ylabel("largest survived push [N]")
    ax_push.set_title("hip push at 2.5 s")
    ax_push.legend(fontsize="small")
    for c in controllers:
        rs = [r for r in rates if r["controller"] == c]
        ax_rate.plot(
            [r["level_n"] for r in rs],
            [100 * r["success_rate"] for r in rs],
            "o--" if "stepping" in c else "o-",
            label=c,
        )
    ax_rate.set_xlabel("random disturbance amplitude [N]")
    ax_rate.set_ylabel("walks without a fall [%]")
    ax_rate.set_ylim(-5, 105)
    ax_rate.set_title(f"random disturbance, {rates[0]['seeds']} seeds each")
    ax_rate.legend(fontsize="small")
    for ax in (ax_push, ax_rate):
        ax.grid(True, linewidth=0.4, alpha=0.6)
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
