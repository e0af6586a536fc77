"""Command line ``gzmp`` (also ``python -m gzmp``):

* ``gzmp reproduce [--robot NAME_OR_FILE]`` — the paper's experiments on the packaged
  defaults, or on another robot;
* ``gzmp plan FILE.toml --out traj.npz`` — the pattern of a walk of your own;
* ``gzmp simulate FILE.toml --out DIR`` — the same walk, closed loop on its robot;
* ``gzmp view LOG.npz`` — its 3D replay in the browser;
* ``gzmp bench`` — the headline latencies on this machine;
* ``gzmp sweep FILE.toml --out DIR`` — many walks over configuration overrides (local or Ray);
* ``gzmp tune FILE.toml --out DIR`` — weight tuning with Optuna, the Pareto front.

Configuration files: :mod:`gzmp.config`; examples under ``examples/``.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Sequence
from typing import Any

from gzmp._gzmp import __version__


def _base(spec: str | None) -> Any:
    """The base configuration of ``--robot``: a packaged robot's name or a TOML file."""
    from gzmp import config, robots

    if spec is None:
        return None
    if spec in robots.names():
        return config.from_dict({"robot": {"urdf": spec}}, source=f"<robot {spec}>")
    return config.load(spec)


def _reproduce(args: argparse.Namespace) -> int:
    from gzmp.experiments import reproduce

    results = reproduce(
        args.out,
        only=args.only,
        seed=args.seed,
        progress=args.progress,
        animate=args.animate,
        base=_base(args.robot),
    )
    if args.only is None:
        _print_patterns(results)
    for name, m in results["walking"].items():
        fell = f"FELL at {m['fell_at_s']:.2f} s" if m["fell"] else "no fall"
        print(
            f"  walk {name:25s} ZMP error RMS {1e3 * m['zmp_error_rms_m']:5.2f} mm, p99 "
            f"{1e3 * max(m['zmp_error_p99_m']):5.1f} mm, COM error RMS "
            f"{1e3 * m['com_error_rms_m']:.3f} mm, {fell}, {m['real_time_factor']:.1f}x real time"
        )
    for fig in results["figures"]:
        print(f"  wrote {fig}")
    print(f"  wrote {args.out}/results.json and {args.out}/summary.md")
    return 0


def _print_patterns(results: dict[str, Any]) -> None:
    print(f"gzmp {__version__}: {results['robot']['name']}, {results['samples']} samples")
    for model, m in results["patterns"].items():
        print(
            f"  {model:10s}  max |p - p_d| = {1e3 * m['zmp_error_max_m']:.2f} mm, "
            f"RMS = {1e3 * m['zmp_error_rms_m']:.2f} mm, max |H| = {m['ham_max']:.2e} kg·m²/s, "
            f"run {1e3 * m['run_seconds']:.2f} ms"
        )
    print(
        "  λ_H sweep (general): "
        + ", ".join(
            f"λ_H={row['lambda_h']:g}: max|H|={row['ham_max']:.2e}"
            for row in results["lambda_sweep"]
        )
    )
    mp = results["momentum_prediction"]
    print(
        f"  momentum predicted on {results['robot']['name']} (z_c = {mp['com_height_m']} m): "
        f"max |H| = {max(mp['predicted_ham_max']):.2f} kg·m²/s, max ZMP shift = "
        f"{1e3 * max(mp['zmp_offset_max_m']):.1f} mm, settled in {mp['passes']} passes"
    )


def _plan(args: argparse.Namespace) -> int:
    from gzmp import config, scenario

    summary = scenario.plan(config.load(args.file), args.out, plot=args.plot)
    print(
        f"{summary['name']}: {summary['samples']} samples ({summary['duration_s']:.2f} s), "
        f"max |p - p_d| = {1e3 * summary['zmp_error_max_m']:.2f} mm, "
        f"max |H| = {summary['ham_max']:.2e} kg·m²/s"
    )
    for f in summary["files"]:
        print(f"  wrote {f}")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from gzmp import config, scenario

    if args.view:
        _require_viewer()
    cfg = config.load(args.file)
    m = scenario.simulate(
        cfg, args.out, progress=args.progress, animate=args.animate, figures=args.figures
    )
    fell = f"FELL at {m['fell_at_s']:.2f} s ({m['stop_reason']})" if m["fell"] else "no fall"
    print(
        f"{m['config']['name']}: ZMP error RMS {1e3 * m['zmp_error_rms_m']:.2f} mm, p99 "
        f"{1e3 * max(m['zmp_error_p99_m']):.1f} mm, support margin min "
        f"{1e3 * m['support_margin_min_m']:.1f} mm, {fell}, {m['real_time_factor']:.1f}x real time"
    )
    for f in m["files"]:
        print(f"  wrote {f}")
    print(f"  wrote {args.out}/metrics.json")
    status = 0 if not m["fell"] else 3
    if args.view:
        import pathlib

        _serve(pathlib.Path(args.out) / f"{cfg.name}.npz", args.port)
    return status


def _require_viewer() -> None:
    from gzmp import viewer

    try:
        viewer.require()
    except ImportError as e:
        raise SystemExit(f"gzmp: error: {e}") from None


def _serve(log: Any, port: int, at: float | None = None) -> int:
    """Serves the replay of ``log`` until Ctrl-C or SIGTERM: its URL first, flushed."""
    from gzmp import viewer
    from gzmp.viewer.app import Viewer

    record = viewer.load(log)
    replay = Viewer(record, host="127.0.0.1", port=port)
    print(replay.url, flush=True)
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        replay.start()
        if at is not None:
            replay.seek(at)
        print(
            f"  replaying {record.name} ({len(record)} samples); Ctrl-C to stop",
            file=sys.stderr,
            flush=True,
        )
        replay.wait()
    except KeyboardInterrupt:
        pass
    finally:
        replay.stop()
        signal.signal(signal.SIGTERM, previous)
    print("  stopped", file=sys.stderr, flush=True)
    return 0


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _view(args: argparse.Namespace) -> int:
    _require_viewer()
    return _serve(args.log, args.port, args.at)


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in value) + "]"
    return repr(value)


def _defaults(args: argparse.Namespace) -> int:
    from gzmp._gzmp import defaults
    from gzmp.errors import InvalidArgumentError

    tables = defaults()
    if args.table is not None:
        if args.table not in tables:
            raise InvalidArgumentError(f"unknown table {args.table!r}; known: {', '.join(tables)}")
        tables = {args.table: tables[args.table]}
    for name, table in tables.items():
        print(f"[{name}]")
        for key, value in table.items():
            print(f"{key} = {_toml_value(value)}" if value is not None else f"# {key}: unset")
        print()
    return 0


def _bench(args: argparse.Namespace) -> int:
    import json

    from gzmp import bench
    from gzmp.progress import ProgressBar

    bar = ProgressBar("benchmarking", enabled=args.progress)
    measurements = bench.run_benchmarks(quick=args.quick, progress=bar.update)
    bar.close()
    print(f"gzmp {__version__}, measured from Python (cargo bench: the Rust cores alone)")
    print(bench.format_table(measurements))
    if args.json:
        import pathlib

        path = pathlib.Path(args.json)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps([m.as_dict() for m in measurements], indent=2) + "\n")
        print(f"  wrote {path}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    import pathlib

    from gzmp import plotting, studies

    spec = studies.load_spec(args.file)
    rows = studies.sweep(
        spec["base"],
        spec["grid"],
        random=spec["random"],
        samples=spec["samples"],
        seed=spec["seed"],
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        ray_address=args.ray_address,
        progress=args.progress,
    )
    failed = [r for r in rows if r["error"]]
    fell = [r for r in rows if r["fell"]]
    wall = sum(r["wall_s"] for r in rows)
    print(f"{len(rows)} runs ({len(fell)} fell, {len(failed)} invalid), {wall:.1f} s of walks")
    print(
        f"  wrote {args.out}/rows.csv"
        + (" and rows.parquet" if (pathlib.Path(args.out) / "rows.parquet").exists() else "")
    )
    numeric = [k for k in spec["grid"] if all(isinstance(v, int | float) for v in spec["grid"][k])]
    if numeric and len(failed) < len(rows):
        key = numeric[0]
        png = plotting.plot_sweep(rows, key, pathlib.Path(args.out) / "sweep.png")
        print(f"  wrote {png}")
    return 0


def _tune(args: argparse.Namespace) -> int:
    from gzmp import config, studies

    spec = studies.load_spec(args.file)
    t = dict(spec["tune"])
    config.refuse_unknown(t, set(studies.TUNE_KEYS), args.file, "tune")
    for key in ("seeds", "trials", "ham_bound"):
        if getattr(args, key) is not None:
            t[key] = getattr(args, key)
    result = studies.tune(
        spec["base"],
        out=args.out,
        backend=args.backend,
        workers=args.workers,
        ray_address=args.ray_address,
        progress=args.progress,
        **t,
    )
    print(
        f"{len(result.trials)} trials, {sum(x['feasible'] for x in result.trials)} feasible, "
        f"{len(result.pareto)} on the Pareto front"
    )
    if result.best is not None:
        b = result.best
        params = ", ".join(f"{k} = {v:.4g}" for k, v in b["params"].items())
        print(
            f"  best: {params}: worst ZMP error {1e3 * b['zmp_error_max_m']:.2f} mm, "
            f"pattern max |H| {b['pattern_ham_max']:.2e} kg·m²/s"
        )
    print(f"  wrote {args.out}/trials.json, {args.out}/pareto.png, {args.out}/study.db")
    return 0


def _add_backend(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE.toml", help="configuration with a [sweep] table")
    p.add_argument("--out", required=True, help="output folder (a rerun resumes it)")
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local process pool (default) or a Ray cluster",
    )
    p.add_argument("--workers", type=int, default=None, help="parallel runs (default: cores)")
    p.add_argument(
        "--ray-address",
        default=None,
        help="address of a running Ray cluster (default: start one locally)",
    )
    _add_progress(p)


def _add_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        dest="progress",
        action="store_const",
        const=True,
        default=None,
        help="always show progress bars on stderr (default: only on a terminal)",
    )
    p.add_argument(
        "--no-progress",
        dest="progress",
        action="store_const",
        const=False,
        help="never show progress bars",
    )


def _add_animation(p: argparse.ArgumentParser, *, default: bool = True) -> None:
    p.add_argument(
        "--animation",
        dest="animate",
        action="store_true",
        default=default,
        help="write the walking animation (GIF)" + ("" if default else " (default: no)"),
    )
    p.add_argument(
        "--no-animation",
        dest="animate",
        action="store_false",
        help="skip the walking animation (GIF)" + (" (the default)" if not default else ""),
    )


def _add_port(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--port",
        type=int,
        default=8080,
        help="port of the replay on 127.0.0.1 (default 8080; 0: any free one; a busy one: the "
        "next free); the URL is the first line printed",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gzmp`` command."""
    parser = argparse.ArgumentParser(
        prog="gzmp",
        description="General ZMP preview control for bipedal walking (Park & Youm): "
        "pattern generation, closed-loop walks of your robot in rapier, benchmarks.",
        epilog="Configuration files are TOML; see examples/*.toml and `pydoc gzmp.config`.",
    )
    parser.add_argument("--version", action="version", version=f"gzmp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's experiments on the packaged defaults (or on --robot)",
        description="Generate the paper's Fig. 2 (table-cart) and Fig. 3 (general, λ_H = 10) "
        "patterns for its walk, sweep λ_H, draw the robot (Fig. 4), run the closed-loop walks "
        "of Figs. 5–10 in the rapier simulator, and write logs (NAME.npz), PNGs, an "
        "animation (GIF), results.json and summary.md. The robot is the paper's 12-dof biped "
        "unless --robot names another: a packaged robot or a TOML file whose [robot], [plan] "
        "and [generator] tables the experiments start from.",
    )
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--only", default=None, metavar="NAME", help="run only this walk")
    rep.add_argument(
        "--robot",
        default=None,
        metavar="NAME_OR_FILE",
        help="a packaged robot or a configuration file (default: the paper's biped12)",
    )
    rep.add_argument(
        "--seed", default=None, type=int, help="seed of the random disturbance (default: 0)"
    )
    _add_progress(rep)
    _add_animation(rep)
    rep.set_defaults(func=_reproduce)

    plan = sub.add_parser(
        "plan",
        help="generate the pattern of a walk described in a TOML file",
        description="Read FILE.toml ([plan] footsteps, [generator] settings), generate the "
        "COM/HAM pattern, and write it as .npz (plain numpy arrays) with a plot of the pattern "
        "and of the footprints next to it.",
    )
    plan.add_argument("file", metavar="FILE.toml", help="configuration file")
    plan.add_argument("--out", default="traj.npz", help="output .npz (default: traj.npz)")
    plan.add_argument("--no-plot", dest="plot", action="store_false", help="skip the PNGs")
    plan.set_defaults(func=_plan)

    sim = sub.add_parser(
        "simulate",
        help="walk the TOML file's plan in closed loop on its robot",
        description="Read FILE.toml, run generator → pattern controller → rapier on its robot "
        "([walk] and [controller] settings), and write the 1 kHz log (.npz), metrics.json, "
        "the walk's figures (and, with --animation, a GIF) into a folder. Exit status 3 if the "
        "robot fell.",
    )
    sim.add_argument("file", metavar="FILE.toml", help="configuration file")
    sim.add_argument("--out", default="walk", help="output folder (default: walk)")
    sim.add_argument(
        "--figures",
        default="default",
        metavar="LIST",
        help="the PNGs to draw: 'default' (walk, footprints, overview), 'all' (also contacts, "
        "joints, swing), 'none', or names separated by commas",
    )
    sim.add_argument(
        "--view",
        action="store_true",
        help="then serve the 3D replay in the browser (as `gzmp view`) until Ctrl-C",
    )
    _add_port(sim)
    _add_progress(sim)
    _add_animation(sim, default=False)
    sim.set_defaults(func=_simulate)

    view = sub.add_parser(
        "view",
        help="replay a walk log in 3D in the browser (robot meshes, timeline, forces)",
        description="Serve an interactive 3D replay of LOG.npz (written by `gzmp simulate` or "
        "`gzmp reproduce`) on http://127.0.0.1:PORT: the robot from the log's description with "
        "its URDF meshes, a timeline (play, pause, speed, scrubbing), the desired and measured "
        "ZMP and the COM on the ground, footprints planned and walked, each foot's contact "
        "force at its CoP, pushes and replans. The URL is the first line printed; Ctrl-C "
        "stops. Needs the viewer extra: pip install 'gzmp[viewer]'.",
    )
    view.add_argument("log", metavar="LOG.npz", help="a walk log")
    _add_port(view)
    view.add_argument("--at", type=float, default=None, metavar="T", help="start at T [s]")
    view.set_defaults(func=_view)

    dfl = sub.add_parser(
        "defaults",
        help="print gzmp's defaults (generator, simulator, walk, controller)",
        description="Print every default of gzmp as TOML tables — the values a configuration "
        "file's unset keys take (the [generator], [walk] and [controller] tables; [simulator] "
        "is gzmp.Simulator's own). They are owned once, in Rust (gzmp.defaults()).",
    )
    dfl.add_argument("table", nargs="?", default=None, help="one table only")
    dfl.set_defaults(func=_defaults)

    ben = sub.add_parser(
        "bench",
        help="measure the headline latencies on this machine",
        description="Time the generator (step, run, gains), the dynamics (RNEA, ABA, batched "
        "centroidal map), the simulator step and a closed-loop walk, from Python; prints a "
        "table. `cargo bench` measures the Rust cores alone.",
    )
    ben.add_argument("--quick", action="store_true", help="fewer repetitions (noisier)")
    ben.add_argument("--json", default=None, metavar="FILE", help="also write the numbers here")
    _add_progress(ben)
    ben.set_defaults(func=_bench)

    swp = sub.add_parser(
        "sweep",
        help="run many walks over configuration overrides (local pool or Ray)",
        description="Read FILE.toml: a configuration plus a [sweep] table with grid "
        '("dotted.key" = [values] or {range = [a, b]}), optional random ({uniform | '
        "log_uniform | integers = [a, b]} or {choice = [...]}), samples and seed. Runs every "
        "walk, one row of metrics each, into DIR/rows.csv (appended as runs finish; a rerun "
        "skips finished rows), rows.parquet (with pyarrow) and sweep.png.",
    )
    _add_backend(swp)
    swp.set_defaults(func=_sweep)

    tun = sub.add_parser(
        "tune",
        help="search the weights (λ_H, R, Q_e …) with Optuna; Pareto front of ZMP vs HAM",
        description="Read FILE.toml: a configuration plus an optional [tune] table (space, "
        "seeds, trials, ham_bound, study_name, sampler_seed). Minimizes the worst measured ZMP "
        "error under the random disturbance over the seeds and the pattern's max |H|, subject "
        "to no fall (and |H| <= ham_bound); writes DIR/study.db (resumable), trials.json and "
        "pareto.png.",
    )
    _add_backend(tun)
    tun.add_argument("--trials", type=int, default=None, help="trials in all (default 20)")
    tun.add_argument("--seeds", type=int, default=None, help="disturbance seeds per trial")
    tun.add_argument(
        "--ham-bound",
        dest="ham_bound",
        type=float,
        default=None,
        help="largest pattern max |H| allowed [kg·m²/s]",
    )
    tun.set_defaults(func=_tune)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gzmp`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from gzmp.errors import GzmpError

    try:
        return int(args.func(args))
    except GzmpError as e:
        # the caller's mistakes (ValueError subclasses) exit 2, like argparse's; others 1
        parser.exit(2 if isinstance(e, ValueError) else 1, f"gzmp: error: {e}\n")
    except KeyboardInterrupt as e:
        # Ctrl-C or SIGTERM (sweep, tune: the message says what was kept and how to resume);
        # 128 + the signal, as a shell reports a process the signal ended
        signum = getattr(e, "signum", signal.SIGINT)
        parser.exit(128 + signum, f"gzmp: {str(e) or 'interrupted'}\n")


if __name__ == "__main__":
    sys.exit(main())
