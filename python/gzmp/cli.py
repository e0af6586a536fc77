"""Command line: ``gzmp reproduce`` (also ``python -m gzmp reproduce``)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from gzmp._gzmp import __version__


def _reproduce(args: argparse.Namespace) -> int:
    from gzmp.experiments import reproduce

    results = reproduce(args.out, only=args.only, seed=args.seed, progress=True)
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
    print(f"gzmp {__version__}: the paper's walk, {results['samples']} samples")
    for model, m in results["patterns"].items():
        print(
            f"  {model:10s}  max |p - p_d| = {1e3 * m['zmp_error_max_m']:.2f} mm, "
            f"RMS = {1e3 * m['zmp_error_rms_m']:.2f} mm, max |H| = {m['ham_max']:.2e} kg·m²/s, "
            f"run {1e3 * m['run_seconds']:.2f} ms"
        )
    print("  λ_H sweep (general): " + ", ".join(
        f"λ_H={row['lambda_h']:g}: max|H|={row['ham_max']:.2e}" for row in results["lambda_sweep"]
    ))  # fmt: skip
    mp = results["momentum_prediction"]
    print(
        f"  legs' momentum predicted on biped12 (z_c = {mp['com_height_m']} m): "
        f"max |H| = {max(mp['predicted_ham_max']):.2f} kg·m²/s, max ZMP shift = "
        f"{1e3 * max(mp['zmp_offset_max_m']):.1f} mm, settled in {mp['passes']} passes"
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gzmp`` command."""
    parser = argparse.ArgumentParser(
        prog="gzmp", description="General ZMP preview control for bipedal walking."
    )
    parser.add_argument("--version", action="version", version=f"gzmp {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's experiments on the packaged defaults",
        description="Generate the paper's Fig. 2 (table-cart) and Fig. 3 (general, λ_H = 10) "
        "patterns for its walk, sweep λ_H, run the closed-loop walks of Figs. 5–10 on the "
        "12-dof biped in the rapier simulator, and write logs (NAME.npz), PNGs, results.json "
        "and summary.md.",
    )
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--only", default=None, metavar="NAME", help="run only this walk")
    rep.add_argument(
        "--seed", default=None, type=int, help="seed of the random disturbance (default: 0)"
    )
    rep.set_defaults(func=_reproduce)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gzmp`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from gzmp.errors import InvalidArgumentError

    try:
        return int(args.func(args))
    except InvalidArgumentError as e:
        parser.exit(2, f"gzmp: error: {e}\n")


if __name__ == "__main__":
    sys.exit(main())
