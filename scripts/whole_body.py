"""Does the literal general method beat table-cart on a robot with arms and a torso?

Run: ``python scripts/whole_body.py CONFIG.toml [...] --out results/whole_body``
(e.g. ``examples/talos.toml examples/g1.toml``; no file: the packaged biped12).

For each robot, the same walk (its configuration's plan, no push, no disturbance, no
measured-ZMP feedback) with five controllers:

* ``table_cart``: Kajita's pattern, HAM free;
* ``literal_general``: the paper's general pattern, its HAM tracked by the whole body (no
  prediction), joint limits enforced (the controller's joint-limit task);
* ``literal_general_no_limits``: the same with the joint-limit task off — what the literal
  method asks of the joints (the excursions beyond the URDF limits are reported);
* ``predicted``: table-cart with the legs' momentum predicted from the plan and previewed as
  the known ZMP offset, HAM free;
* ``combined``: the general pattern with the prediction, the HAM target = generated + predicted.

Writes ``ROBOT.json`` (metrics of every run, the joints beyond their limits) and
``ROBOT_momentum.png`` (the horizontal angular momentum by limb — base, legs, torso, arms,
head — for table-cart and the literal method without limits, and the ZMP errors).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import warnings
from typing import Any

import numpy as np

from gzmp import analysis, config, experiments, walking

CONTROLLERS: dict[str, tuple[str, dict[str, Any]]] = {
    "table_cart": ("table_cart", {}),
    "literal_general": ("general", {"walk.feedback": "off"}),
    "literal_general_no_limits": (
        "general",
        {"walk.feedback": "off", "controller": {"limit_weight": 0.0}},
    ),
    "predicted": ("table_cart_predicted", {}),
    "combined": ("general_predicted", {}),
}
"""label: (experiment of gzmp.walking, overrides); every run without push or disturbance."""

QUIET = {"walk.push.force": 0.0, "walk.disturbance.amplitude": 0.0}


def study(base: config.Config) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs the five controllers on ``base``; returns their metrics and logs."""
    metrics, logs = {}, {}
    for label, (name, extra) in CONTROLLERS.items():
        log = walking.run(experiments.configuration(name, base, **QUIET, **extra))
        m = log.metrics
        metrics[label], logs[label] = m, log
        fell = f"FELL at {m['fell_at_s']:.2f} s" if m["fell"] else "no fall"
        print(
            f"  {label:27s} ZMP RMS {1e3 * m['zmp_error_rms_m']:6.2f} mm, p99 "
            f"{1e3 * max(m['zmp_error_p99_m']):6.1f} mm, |H| max {m['ham_max']:.3f}, "
            f"tilt {m['base_tilt_max_deg']:.2f}°, {fell}",
            flush=True,
        )
    return metrics, logs


def plot(robot: Any, logs: dict[str, Any], path: pathlib.Path) -> pathlib.Path:
    """H by limb for table-cart and the literal method without limits, and the ZMP errors."""
    from matplotlib.figure import Figure

    from gzmp.plotting import _save

    shown = ["table_cart", "literal_general_no_limits"]
    fig = Figure(figsize=(12.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    for col, label in enumerate(shown):
        log = logs[label]
        index, parts = analysis.momentum_by_limb(robot, log["q"], log["v"])
        t = log["t"][index]
        for row, axis in enumerate("xy"):
            ax = axes[row, col]
            for name, h in parts.items():
                ax.plot(t, h[:, row], label=name, linewidth=1.0)
            ax.plot(t, sum(parts.values())[:, row], "k", linewidth=1.6, label="total")
            ax.set_ylabel(f"H_{axis} [kg·m²/s]")
            ax.set_title(f"{label}: H_{axis} by limb")
            ax.grid(alpha=0.3)
        ax = axes[2, col]
        err = np.linalg.norm(log["zmp"] - log["zmp_ref"], axis=1)
        ax.plot(log["t"], 1e3 * err, linewidth=0.8)
        ax.set_ylabel("|ZMP − ref| [mm]")
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axes[0, 1].legend(fontsize="small", loc="upper right")
    fig.suptitle(f"{robot.name}: where the horizontal angular momentum comes from")
    return _save(fig, path, 110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", help="configuration files (default: biped12)")
    parser.add_argument("--out", default="results/whole_body")
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    warnings.simplefilter("ignore")  # the real URDFs' point masses are reported once per load
    bases = [config.load(c) for c in args.configs] or [config.from_dict({})]
    for base in bases:
        robot = base.built_robot()
        print(f"{robot.name} ({robot.model.nv - 6} joints, {robot.mass:.1f} kg):", flush=True)
        metrics, logs = study(base)
        fig = plot(robot, logs, out / f"{robot.name}_momentum.png")
        summary = {
            label: {
                k: m[k]
                for k in (
                    "zmp_error_rms_m",
                    "zmp_error_p99_m",
                    "zmp_error_max_m",
                    "support_margin_min_m",
                    "com_error_rms_m",
                    "base_tilt_max_deg",
                    "ham_max",
                    "fell",
                    "fell_at_s",
                    "stop_reason",
                    "joint_limit_excess_rad",
                    "effort_clamped_steps",
                    "real_time_factor",
                )
            }
            for label, m in metrics.items()
        }
        _, parts = analysis.momentum_by_limb(
            robot, logs["literal_general_no_limits"]["q"], logs["literal_general_no_limits"]["v"]
        )
        summary["literal_general_no_limits"]["ham_by_limb_max"] = {
            k: float(np.abs(v).max()) for k, v in parts.items()
        }
        _, parts = analysis.momentum_by_limb(
            robot, logs["table_cart"]["q"], logs["table_cart"]["v"]
        )
        summary["table_cart"]["ham_by_limb_max"] = {
            k: float(np.abs(v).max()) for k, v in parts.items()
        }
        (out / f"{robot.name}.json").write_text(
            json.dumps({"robot": robot.name, "config": base.to_dict(), "runs": summary}, indent=2)
        )
        print(f"  wrote {fig} and {out / (robot.name + '.json')}")


if __name__ == "__main__":
    main()
