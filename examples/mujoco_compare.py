"""The same walk in two physics engines: gzmp.run (rapier) and examples/mujoco_walk.py (MuJoCo),
the same gzmp.Walker, a table and a figure per robot.

    pip install 'gzmp[mujoco,robots]'
    python examples/mujoco_compare.py examples/g1.toml examples/talos.toml --out docs/figures
    python examples/mujoco_compare.py --variants   # + other MuJoCo settings, model mismatches

Prints the table of the README's "The same walk in MuJoCo" (Markdown) and writes
``OUT/mujoco_walk_NAME.png``: the ZMP (reference, measured in rapier, measured in MuJoCo) and
the COM (target, rapier, MuJoCo), x and y, and the ZMP error of both engines.
"""

from __future__ import annotations

import argparse
import pathlib
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from matplotlib.figure import Figure
from mujoco_walk import Scene, configuration, scene, walk

import gzmp


def support_margin(plan: Any, t: np.ndarray, zmp: np.ndarray) -> float:
    """The smallest signed distance [m] of ``zmp`` (N, 2) to the edges of the plan's support
    polygon at ``t`` (N,) (positive inside; NaN rows skipped), as gzmp.run's
    ``support_margin_min_m``."""
    table, index = plan.support_polygons(t)
    worst = np.inf
    for k in np.flatnonzero(np.isfinite(zmp[:, 0])):
        poly = table[index[k]]
        poly = poly[np.isfinite(poly[:, 0])]
        edge = np.roll(poly, -1, axis=0) - poly  # counter-clockwise: inside is on the left
        rel = zmp[k] - poly
        dist = (edge[:, 0] * rel[:, 1] - edge[:, 1] * rel[:, 0]) / np.linalg.norm(edge, axis=1)
        worst = min(worst, float(dist.min()))
    return worst


def numbers(t: np.ndarray, zmp: np.ndarray, zmp_ref: np.ndarray, plan: Any) -> dict[str, Any]:
    """ZMP error RMS, p99 and max (x, y) [m], support margin min [m] — gzmp.Walk.metrics'
    definitions."""
    ok = np.isfinite(zmp[:, 0])
    err = zmp[ok] - zmp_ref[ok]
    return {
        "rms": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "p99": np.percentile(np.abs(err), 99, axis=0),
        "max": np.abs(err).max(axis=0),
        "margin": support_margin(plan, t, zmp),
    }


def row(engine: str, n: dict[str, Any], fell: Any, com_rms: float, extra: str) -> str:
    mm = 1e3
    return (
        f"| {engine} | {'no' if fell is None else f'at {fell:.2f} s'} | {n['rms'] * mm:.2f} |"
        f" {n['p99'][0] * mm:.1f} / {n['p99'][1] * mm:.1f} |"
        f" {n['max'][0] * mm:.1f} / {n['max'][1] * mm:.1f} | {n['margin'] * mm:.1f} |"
        f" {com_rms * mm:.3f} | {extra} |"
    )


def figure(name: str, rapier: gzmp.Walk, mj: dict[str, Any], path: pathlib.Path) -> None:
    """ZMP and COM, x and y, in both engines; the ZMP error of both."""
    fig = Figure(figsize=(12.0, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for j, axis in enumerate("xy"):
        ax = axes[0, j]
        ax.plot(rapier.t, rapier.zmp_ref[:, j], "k--", lw=1.2, label="ZMP reference")
        ax.plot(rapier.t, rapier.zmp[:, j], color="tab:red", lw=0.8, label="ZMP rapier")
        ax.plot(mj["t"], mj["zmp"][:, j], color="tab:orange", lw=0.8, label="ZMP MuJoCo")
        ax.plot(rapier.t, rapier.com_ref[:, j], "k:", lw=1.0, label="COM target")
        ax.plot(rapier.t, rapier.com[:, j], color="tab:blue", lw=1.2, label="COM rapier")
        ax.plot(mj["t"], mj["com"][:, j], color="tab:cyan", lw=1.2, ls="--", label="COM MuJoCo")
        ax.set_ylabel(f"{axis} [m]")
        ax.set_title(f"ZMP and COM, {axis}")
        ax = axes[1, j]
        for t, zmp, ref, color, engine in (
            (rapier.t, rapier.zmp, rapier.zmp_ref, "tab:red", "rapier"),
            (mj["t"], mj["zmp"], mj["zmp_ref"], "tab:orange", "MuJoCo"),
        ):
            ax.plot(t, 1e3 * (zmp[:, j] - ref[:, j]), color=color, lw=0.6, alpha=0.75, label=engine)
        ax.axhline(0.0, color="gray", lw=0.6)
        ax.set_ylabel(f"ZMP error {axis} [mm]")
        ax.set_title(f"measured − reference ZMP, {axis}")
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.legend(loc="best", fontsize="small")
    fig.suptitle(f"{name}: the same gzmp.Walker in rapier (gzmp.run) and in MuJoCo")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)


def compare(name: str, config: gzmp.config.Config, out: pathlib.Path) -> list[str]:
    """Walks ``config`` in both engines; writes the figure; returns the table's rows."""
    start = time.process_time()  # CPU time: this machine is shared
    mj = walk(config)
    mj_cpu, start = time.process_time() - start, time.process_time()
    rapier = gzmp.run(config)
    rapier_cpu = time.process_time() - start
    m, plan = rapier.metrics, mj["plan"]
    figure(name, rapier, mj, out / f"mujoco_walk_{name}.png")
    n = len(mj["t"])
    apart = mj["zmp"] - rapier.zmp[:n]
    ok = np.isfinite(apart[:, 0])
    com_apart = np.abs(mj["com"] - rapier.com[:n]).max()
    rt = f"{m['simulated_s'] / rapier_cpu:.1f}×"
    mj_rt = f"{(mj['t'][-1] + config.walk.sim_dt) / mj_cpu:.1f}×"
    return [
        row(f"{name}, rapier", numbers(rapier.t, rapier.zmp, rapier.zmp_ref, plan),
            m["fell_at_s"], m["com_error_rms_m"], f"— | {rt}"),
        row(f"{name}, MuJoCo", numbers(mj["t"], mj["zmp"], mj["zmp_ref"], plan),
            mj["fell_at"], mj["com_error_rms_m"], f"{mj['sink'].max() * 1e3:.2f} | {mj_rt}"),
        f"| {name}, MuJoCo − rapier | | {np.sqrt(np.mean(np.sum(apart[ok] ** 2, 1))) * 1e3:.2f}"
        f" (ZMP apart, RMS) | | | | {com_apart * 1e3:.2f} (COM apart, max) | | |",
    ]  # fmt: skip


def _elliptic(config: gzmp.config.Config, s: Scene) -> None:
    s.model.opt.cone, s.model.opt.impratio = mujoco.mjtCone.mjCONE_ELLIPTIC, 10.0


def _stiff(config: gzmp.config.Config, s: Scene) -> None:
    s.model.geom_solref[:, 0] = 0.005  # [s] contact time constant (default 0.02), ≥ 2 dt


def _no_limits(config: gzmp.config.Config, s: Scene) -> None:
    s.model.jnt_limited[:] = 0  # as in gzmp's simulator


def _urdf_dynamics(config: gzmp.config.Config, s: Scene) -> None:
    """The URDF's joint damping and friction loss, which the controller's model does not have."""
    urdf = ET.parse(config.robot.urdf_path()).getroot()
    joints = urdf.findall("joint")  # the robot's, not those its <transmission>s name
    dynamics = {j.get("name"): j.find("dynamics") for j in joints}
    for k, name in enumerate(config.built_robot().model.joint_names):
        if dynamics.get(name) is not None:
            s.model.dof_damping[s.qvel[k]] = float(dynamics[name].get("damping", 0.0))
            s.model.dof_frictionloss[s.qvel[k]] = float(dynamics[name].get("friction", 0.0))


def _no_armature(config: gzmp.config.Config, s: Scene) -> None:
    s.model.dof_armature[:] = 0.0  # the controller still models the robot's


VARIANTS: dict[str, Callable[[gzmp.config.Config, Scene], None]] = {
    "MuJoCo's defaults (pyramidal cone, solref 0.02 s)": lambda config, s: None,
    "elliptic cone, impratio 10": _elliptic,
    "stiffer contact, solref 0.005 s": _stiff,
    "no joint limits": _no_limits,
    "the URDF's joint damping and friction loss": _urdf_dynamics,
    "no armature (the controller's model has it)": _no_armature,
}
"""MuJoCo models the walk is also tried in (``--variants``): other contact settings, and
physics the controller's model does not match."""


def variants(name: str, config: gzmp.config.Config) -> list[str]:
    """The MuJoCo walk of ``config`` in each of :data:`VARIANTS`: the table's rows."""
    rows = []
    for label, change in VARIANTS.items():
        s = scene(config)
        change(config, s)
        mj = walk(config, s)
        fell = "no" if mj["fell_at"] is None else f"at {mj['fell_at']:.2f} s"
        rows.append(
            f"| {name}, {label} | {fell} | {mj['zmp_error_rms_m'] * 1e3:.2f} |"
            f" {mj['sink'].max() * 1e3:.2f} |"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robots", nargs="*", default=["examples/g1.toml", "examples/talos.toml"])
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--out", default="docs/figures", help="the figures' folder")
    parser.add_argument("--variants", action="store_true", help="also other MuJoCo models")
    args = parser.parse_args()
    variant_rows: list[str] = []
    lines = [
        f"gzmp {gzmp.__version__}, MuJoCo {mujoco.__version__}; general preview with the legs'"
        f" predicted momentum, {args.steps} steps, no push, no disturbance, dt = 1 ms.",
        "",
        "| robot, engine | fell | ZMP err RMS [mm] | p99 x / y [mm] | max x / y [mm]"
        " | support margin min [mm] | COM err RMS [mm] | sole sink max [mm] | real-time × (CPU) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for path in args.robots:
        config = configuration(path, args.steps)
        name = pathlib.Path(path).stem
        lines += compare(name, config, pathlib.Path(args.out))
        print(*lines[-3:], sep="\n", flush=True)
        if args.variants:
            variant_rows += variants(name, config)
            print(*variant_rows[-len(VARIANTS) :], sep="\n", flush=True)
    print("\n".join(lines))
    if variant_rows:
        print(
            "\n| robot, MuJoCo model | fell | ZMP err RMS [mm] | sole sink max [mm] |",
            "|---|---|---|---|",
            *variant_rows,
            sep="\n",
        )


if __name__ == "__main__":
    main()
