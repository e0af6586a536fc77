"""Robustness of the closed-loop walks: the largest push each walk survives, found by bisection.

Two maps, one bisection, one survival criterion and one ankle limit (``scripts/pushes.py``):

**A robot's push map** (``--robot``, a configuration file or a packaged robot's name)::

    python scripts/robustness.py --robot examples/g1.toml [--stepping off,on] [--workers 2]
        [--directions forward,left,...] [--phases single,double] [--resolution 0.25]
        [--start 2.0] [--duration 0.05] [--n-steps 5] [--out results/robustness_g1]

The configuration's own walk (``gzmp simulate FILE``) with ``[plan] n_steps`` steps, pushed at
the base in eight directions (forward, backward, +y, −y and the four diagonals) once in single
support and once in double support, with and without ``[walk] stepping``. The single-support
push starts at ``--start`` for ``--duration`` (default: the protocols of issue 24,
:data:`PROTOCOLS` — G1 at 2.0 s for 0.05 s, Talos at 2.5 s for 0.1 s —, otherwise 0.1 s
centred in the first single support); the double-support push is as long, centred in the
double support that ends that single support (the plan's touchdown and next lift-off). For each
case the largest survived impulse J = F·duration is bracketed by bisection to ``--resolution``
N·s and reported beside the *ankle limit* M ω d (``pushes.ankle_limit``): the impulse whose
capture-point shift J / (M ω) equals the distance d from the planned ZMP to the farthest centre
of pressure the support allows in that direction, statically — in single support the stance
sole's box and the stance leg's effort limits with the weight M g on that foot (at the nominal
posture), in double support the hull of both soles (the effort limits not checked: two legs
share the load); ω = √(g / z_c). Writes ``map.json`` (every walk of every bisection),
``map.md`` (the README's table) and ``map.png`` (a polar plot) to ``--out``; ``--reuse`` keeps
the rows of an earlier ``map.json`` (e.g. run without stepping first, then with).

**biped12's maps** (no ``--robot``; the README's "Robustness" tables)::

    python scripts/robustness.py --out results/robustness [--seeds 100] [--workers 2]
        [--controllers "table_cart,table_cart + stepping"] [--levels 16,24]

Writes ``robustness.json``, ``robustness.md`` and ``robustness.png``: the largest force of a
pelvis push at 2.5 s (single support on the right foot), forward (+x) or sideways (+y), for
0.1 s or 0.3 s, bracketed by bisection to ``--resolution`` N (default 0.5 N), and the success
rate under footnote 4's random disturbance (resampled every 5 ms with probability 0.5) over
many seeds. "+ stepping" rows walk with ``[walk] stepping = true`` (``gzmp.replanning``).

"Survives" means the walk ends without a fall and reaches the end of its plan (the plan walked,
replanned or not); a fall is the Walker's criterion: COM below 0.7 z_c, base tilt over 0.7 rad,
a diverged simulation, and — for planned walks — the measured ZMP outside the planned support
polygon for over 0.1 s, for stepping walks a link other than the feet touching the ground. A
walk that cannot go on (a replan out of reach, a gzmp error) did not survive. The scripts run
under ``nice`` (``--nice``, default 10) on ``--workers`` processes (default 2).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import multiprocessing
import os
import pathlib
import sys
import time
import warnings
from typing import Any

import numpy as np
from pushes import ankle_limit, bisect, walk_survives

from gzmp import config, experiments, robots, walking
from gzmp.errors import GzmpError, ModelWarning

# ---------------------------------------------------------------------- a robot's push map

ROBOT_DIRECTIONS = {
    "forward": 0.0,
    "forward_left": math.pi / 4,
    "left": math.pi / 2,
    "backward_left": 3 * math.pi / 4,
    "backward": math.pi,
    "backward_right": -3 * math.pi / 4,
    "right": -math.pi / 2,
    "forward_right": -math.pi / 4,
}
"""Push directions [rad] in the ground plane: 0 forward (+x), π/2 left (+y)."""
LABELS = {"left": "left (+y)", "right": "right (−y)"}
PHASES = ("single", "double")
PROTOCOLS = {"g1": (2.0, 0.05), "talos": (2.5, 0.1)}
"""Issue 24's protocols, by configuration name: the single-support push's start and duration
[s] (G1: in the first single support; Talos: late in it)."""
DEFAULT_DURATION = 0.1  # [s] of a push of another robot, centred in its first single support


def robot_config(spec: str, n_steps: int | None) -> config.Config:
    """The configuration of ``--robot``: a packaged robot's name or a TOML file, ``n_steps``
    steps (None: the file's)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        if spec in robots.names():
            cfg = config.from_dict({"name": spec, "robot": {"urdf": spec}}, source=f"<{spec}>")
        else:
            cfg = config.load(spec)
        return cfg.with_overrides({"plan.n_steps": n_steps}) if n_steps else cfg


def push_windows(plan: Any, start: float | None, duration: float) -> dict[str, float]:
    """The pushes' start [s] per phase: ``single`` at ``start`` (None: ``duration`` centred in
    the first single support), ``double`` centred in the double support that ends it (from its
    start when longer than that double support)."""
    steps = plan.footsteps()
    if start is None:
        k = 2  # the first step: its swing is the first single support
        start = 0.5 * (steps.liftoff[k] + steps.time[k]) - 0.5 * duration
    swinging = plan.phase_at(start + 0.5 * duration)[1]
    if swinging < 0:
        raise ValueError(f"the push at {start:.3f} s is not in single support")
    touchdown = float(steps.time[swinging])
    nxt = steps.liftoff[swinging + 1] if swinging + 1 < len(steps.liftoff) else math.inf
    double = min(float(nxt), touchdown + plan.double_support) - touchdown
    return {"single": start, "double": touchdown + max(0.0, 0.5 * (double - duration))}


@functools.lru_cache(maxsize=4)
def _robot_config(spec: str, n_steps: int | None) -> config.Config:  # one load per worker
    return robot_config(spec, n_steps)


def _pushed(
    spec: str,
    n_steps: int | None,
    stepping: bool,
    angle: float,
    start: float,
    duration: float,
    impulse: float,
) -> dict[str, Any]:
    overrides: dict[str, Any] = {"walk.stepping": stepping}
    if impulse > 0.0:
        overrides.update(
            {
                "walk.push.force": impulse / duration,
                "walk.push.angle": angle,
                "walk.push.start": start,
                "walk.push.end": start + duration,
            }
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        cfg = _robot_config(spec, n_steps).with_overrides(overrides)
    return walk_survives(cfg)


def _map_task(task: dict[str, Any]) -> dict[str, Any]:
    t0 = time.perf_counter()
    run = functools.partial(
        _pushed,
        task["spec"],
        task["n_steps"],
        task["stepping"],
        task["angle"],
        task["start"],
        task["duration"],
    )
    found = bisect(run, task["first"], task["resolution"], task["ceiling"])
    lo, hi, d = found["lo"], found["hi"], task["duration"]
    fallen = next((w for w in found["walks"] if w["x"] == hi), None)
    row = {
        k: task[k]
        for k in (
            "robot",
            "stepping",
            "phase",
            "direction",
            "angle",
            "start",
            "duration",
            "stance",
            "d_m",
            "limit_ns",
            "binding",
        )
    }
    row.update(
        {
            "largest_survived_ns": lo,
            "largest_survived_n": lo / d,
            "smallest_fallen_ns": hi,
            "share": lo / task["limit_ns"],
            "fall": fallen["reason"] if fallen else None,
            "walks": [
                {
                    "impulse_ns": w["x"],
                    "force_n": w["x"] / d,
                    "survived": w["survived"],
                    "reason": w["reason"],
                    "replans": w["replans"],
                    "wall_s": w["wall_s"],
                }
                for w in found["walks"]
            ],
            "seconds": time.perf_counter() - t0,
        }
    )
    return row


def _baseline_task(task: dict[str, Any]) -> dict[str, Any]:
    r = _pushed(task["spec"], task["n_steps"], task["stepping"], 0.0, 0.0, 1.0, 0.0)
    return {"stepping": task["stepping"], **r}


def robot_map(args: argparse.Namespace) -> dict[str, Any]:
    """The push map of ``args.robot`` (see the module's docstring); returns ``map.json``'s
    content and writes the files."""
    cfg = robot_config(args.robot, args.n_steps)
    plan = cfg.planned()
    name = cfg.name
    start, duration = PROTOCOLS.get(name, (None, DEFAULT_DURATION))
    start = args.start if args.start is not None else start
    duration = args.duration if args.duration is not None else duration
    try:
        windows = push_windows(plan, start, duration)
    except ValueError as e:
        raise SystemExit(f"{args.robot}: {e} (--start)") from None
    out = pathlib.Path(args.out or f"results/robustness_{name}")
    out.mkdir(parents=True, exist_ok=True)
    modes = {"off": False, "on": True}
    stepping = [modes[s.strip()] for s in args.stepping.split(",")]
    directions = [d.strip() for d in args.directions.split(",")]
    phases = [p.strip() for p in args.phases.split(",")]
    earlier = json.loads(pathlib.Path(args.reuse).read_text()) if args.reuse else {}
    key = ("stepping", "phase", "direction", "start", "duration")
    cases: list[dict[str, Any]] = []
    for s in stepping:
        for phase in phases:
            for direction in directions:
                angle = ROBOT_DIRECTIONS[direction]
                limit = ankle_limit(cfg, plan, windows[phase] + 0.5 * duration, angle)
                cases.append(
                    {
                        "robot": name,
                        "spec": args.robot,
                        "n_steps": args.n_steps,
                        "stepping": s,
                        "phase": phase,
                        "direction": direction,
                        "angle": angle,
                        "start": windows[phase],
                        "duration": duration,
                        **limit,
                        "first": min(
                            max(args.first * limit["limit_ns"], 2 * args.resolution), args.ceiling
                        ),
                        "resolution": args.resolution,
                        "ceiling": args.ceiling,
                    }
                )
    # an earlier map's rows of the same pushes are kept (any stepping mode), not walked again
    kept = [
        r
        for r in earlier.get("rows", [])
        if r["start"] == windows[r["phase"]] and r["duration"] == duration
    ]
    todo = [c for c in cases if not any(all(r[k] == c[k] for k in key) for r in kept)]
    t0 = time.perf_counter()
    rows = list(kept)
    walked = sorted({c["stepping"] for c in todo})
    base = [b for b in earlier.get("baseline", []) if b["stepping"] not in walked]
    with multiprocessing.Pool(args.workers) as pool:
        new = pool.map(
            _baseline_task,
            [{"spec": args.robot, "n_steps": args.n_steps, "stepping": s} for s in walked],
        )
        base += new
        for b in new:
            if not b["survived"]:
                raise SystemExit(
                    f"{name}: the walk without a push does not survive "
                    f"(stepping {b['stepping']}): {b['reason']}"
                )
        for row in pool.imap_unordered(_map_task, todo):
            rows.append(row)
            print(
                f"  {row['phase']:6s} {row['direction']:14s} stepping {row['stepping']!s:5s} "
                f"{row['largest_survived_ns']:6.2f} N·s ({100 * row['share']:.0f} % of "
                f"{row['limit_ns']:.2f}), {len(row['walks'])} walks, {row['seconds']:.0f} s",
                file=sys.stderr,
                flush=True,
            )
    order = {(c["stepping"], c["phase"], c["direction"]): i for i, c in enumerate(cases)}
    rows.sort(key=lambda r: order.get((r["stepping"], r["phase"], r["direction"]), len(order)))
    model = cfg.built_robot().model
    result = {
        "robot": name,
        "config": args.robot,
        "n_steps": plan.n_steps,
        "mass_kg": model.mass,
        "com_height_m": cfg.generator.com_height,
        "omega": math.sqrt(float(-model.gravity_vector[2]) / cfg.generator.com_height),
        "push": {"duration_s": duration, "start_s": windows},
        "resolution_ns": args.resolution,
        "baseline": base,
        "rows": rows,
        "runs": [*earlier.get("runs", []), {
            "command": " ".join(["python", *sys.argv]), "walked": len(todo),
            "seconds": time.perf_counter() - t0, "workers": args.workers,
        }],
    }  # fmt: skip
    (out / "map.json").write_text(json.dumps(result, indent=2) + "\n")
    md = map_table(result)
    (out / "map.md").write_text(md + "\n")
    map_figure(result, out / "map.png")
    print(md)
    print(f"{result['runs'][-1]['seconds']:.0f} s on {args.workers} workers; {out}")
    return result


def map_table(result: dict[str, Any]) -> str:
    """The README's table of a push map: per direction and phase the ankle limit and the
    largest survived impulse without and with stepping (N·s, share of the limit)."""
    rows = result["rows"]
    phases = [p for p in PHASES if any(r["phase"] == p for r in rows)]
    modes = [s for s in (False, True) if any(r["stepping"] == s for r in rows)]
    directions = [d for d in ROBOT_DIRECTIONS if any(r["direction"] == d for r in rows)]
    head, rule = ["push"], ["---"]
    for p in phases:
        at = result["push"]["start_s"][p]
        head.append(f"{p} support ({at:g} s): limit M ω d")
        head += [("with" if s else "without") + " stepping" for s in modes]
        rule += ["---"] * (1 + len(modes))
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(rule) + "|"]
    for d in directions:
        cells = [LABELS.get(d, d.replace("_", "-"))]
        for p in phases:
            mine = {r["stepping"]: r for r in rows if r["phase"] == p and r["direction"] == d}
            first = next(iter(mine.values()), None)
            cells.append(
                f"{first['limit_ns']:.2f} N·s ({1e3 * first['d_m']:.0f} mm, {first['binding']})"
                if first
                else ""
            )
            for s in modes:
                r = mine.get(s)
                if r is None:
                    cells.append("")
                    continue
                ge = "≥ " if r["smallest_fallen_ns"] is None else ""
                cells.append(f"{ge}{r['largest_survived_ns']:.2f} N·s ({100 * r['share']:.0f} %)")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def map_figure(result: dict[str, Any], path: pathlib.Path) -> None:
    """A polar plot per phase: the largest survived impulse per direction, with and without
    stepping, and the ankle limit."""
    from matplotlib.figure import Figure

    rows = result["rows"]
    phases = [p for p in PHASES if any(r["phase"] == p for r in rows)]
    fig = Figure(figsize=(5.2 * len(phases), 5.6), layout="constrained")
    axes = [fig.add_subplot(1, len(phases), i + 1, projection="polar") for i in range(len(phases))]
    top = max(max(r["largest_survived_ns"], r["limit_ns"]) for r in rows)
    for ax, p in zip(axes, phases, strict=True):
        mine = sorted(
            (r for r in rows if r["phase"] == p), key=lambda r: r["angle"] % (2 * math.pi)
        )
        for s, style in ((False, "o-"), (True, "s-")):
            rs = [r for r in mine if r["stepping"] == s]
            if rs:
                a = [r["angle"] % (2 * math.pi) for r in rs] + [rs[0]["angle"]]
                v = [r["largest_survived_ns"] for r in rs] + [rs[0]["largest_survived_ns"]]
                ax.plot(a, v, style, label="stepping" if s else "no stepping")
        rs = list({r["direction"]: r for r in mine}.values())
        if rs:
            a = [r["angle"] % (2 * math.pi) for r in rs] + [rs[0]["angle"]]
            v = [r["limit_ns"] for r in rs] + [rs[0]["limit_ns"]]
            ax.plot(a, v, "k--", linewidth=1.0, label="limit M ω d")
        at = result["push"]["start_s"][p]
        ax.set_title(f"{p} support: push at {at:g} s for {result['push']['duration_s']} s", pad=18)
        ax.set_theta_zero_location("N")  # forward up, +y (left) to the left
        ax.set_xticks(
            [a % (2 * math.pi) for a in ROBOT_DIRECTIONS.values()],
            [LABELS.get(d, d.replace("_", "-")) for d in ROBOT_DIRECTIONS],
        )
        ax.set_thetalim(0.0, 2 * math.pi)
        ax.set_rlim(0.0, 1.05 * top)  # one scale for both phases
        ax.set_rlabel_position(200)
        ax.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3)
    fig.suptitle(f"{result['robot']}: largest survived impulse at the base [N·s]")
    fig.savefig(path, dpi=110)


# ---------------------------------------------------------------------- biped12's maps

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
    return bool(walk_survives(experiments.configuration(name, **overrides))["survived"])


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
    found = bisect(
        lambda force: {"survived": survives(name, {**common, "push": force})},
        20.0,
        resolution,
        1000.0,
    )
    lo = found["lo"]
    return {
        "controller": label,
        "direction": direction,
        "duration_s": duration,
        "largest_survived_n": lo,
        "smallest_failed_n": found["hi"],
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


def biped12_maps(args: argparse.Namespace) -> None:
    controllers = [c.strip() for c in args.controllers.split(",")]
    unknown = [c for c in controllers if c not in CONTROLLERS]
    if unknown:
        raise SystemExit(f"unknown controller {unknown[0]!r}; known: {', '.join(CONTROLLERS)}")
    levels = tuple(float(x) for x in args.levels.split(","))
    out = pathlib.Path(args.out or "results/robustness")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    reused = json.loads(pathlib.Path(args.reuse).read_text()) if args.reuse else []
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


# ---------------------------------------------------------------------- command line


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--robot",
        default=None,
        metavar="NAME_OR_FILE",
        help="a robot's push map: a configuration file or a packaged robot (default: "
        "biped12's maps)",
    )
    p.add_argument(
        "--out",
        default=None,
        help="output folder (default: results/robustness, results/robustness_NAME with --robot)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--nice", type=int, default=10, help="niceness added (default 10)")
    p.add_argument(
        "--resolution",
        type=_positive,
        default=None,
        help="bisection bracket: [N·s] of impulse with --robot (default 0.25), [N] "
        "of force in biped12's maps (default 0.5)",
    )
    p.add_argument(
        "--reuse",
        "--reuse-pushes",
        default=None,
        dest="reuse",
        help="an earlier map.json (--robot) or pushes.json: its rows are kept",
    )
    g = p.add_argument_group("a robot's push map (--robot)")
    g.add_argument("--stepping", default="off,on", help="off, on or off,on (default)")
    g.add_argument(
        "--directions",
        default=",".join(ROBOT_DIRECTIONS),
        help=f"comma-separated, of {', '.join(ROBOT_DIRECTIONS)}",
    )
    g.add_argument("--phases", default=",".join(PHASES), help="single, double or both")
    g.add_argument("--start", type=float, default=None, help="[s] of the single-support push")
    g.add_argument("--duration", type=_positive, default=None, help="[s] of every push")
    g.add_argument("--n-steps", type=int, default=5, help="steps of the walk (default 5)")
    g.add_argument(
        "--first",
        type=_positive,
        default=1.25,
        help="the bisection's first probe, × the ankle limit (default 1.25)",
    )
    g.add_argument("--ceiling", type=_positive, default=150.0, help="[N·s] largest tried")
    b = p.add_argument_group("biped12's maps")
    b.add_argument("--seeds", type=int, default=100)
    b.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated")
    b.add_argument("--levels", default=",".join(f"{lv:g}" for lv in LEVELS))
    args = p.parse_args(argv)
    if args.workers < 1:
        p.error(f"--workers must be >= 1, got {args.workers}")
    if args.robot is not None:
        for option, given, known in (
            ("--stepping", args.stepping, ("off", "on")),
            ("--directions", args.directions, tuple(ROBOT_DIRECTIONS)),
            ("--phases", args.phases, PHASES),
        ):
            bad = [x for x in given.split(",") if x.strip() not in known]
            if bad:
                p.error(f"{option}: unknown {bad[0]!r}; known: {', '.join(known)}")
    if args.nice:
        os.nice(args.nice)
    if args.robot is not None:
        args.resolution = args.resolution or 0.25
        robot_map(args)
    else:
        args.resolution = args.resolution or 0.5
        biped12_maps(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
