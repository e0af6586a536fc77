"""The humanoids of example-robot-data from their minimal ``[robot]`` tables (``examples/``):
what gzmp derives for each (posture source, COM height, stride, step width, swing height) and
how its default walk goes (``gzmp simulate``'s walk: the general preview with the predicted
momentum) — ZMP error, the measured ZMP against the Newton–Euler ZMP of the logged motion
(Pinocchio), the real-time factor. Prints the README's table.

    python scripts/minimal_humanoids.py [icub romeo talos g1]
"""

from __future__ import annotations

import pathlib
import sys
import warnings
from typing import Any

import numpy as np
import pinocchio as pin

import gzmp
from gzmp import config

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def newton_euler_zmp(cfg: config.Config, log: Any) -> np.ndarray:
    """The ZMP of the logged motion from Pinocchio's centroidal momentum (by differences)."""
    robot = cfg.built_robot()
    pm = pin.buildModelFromUrdf(str(cfg.robot.urdf_path()), pin.JointModelFreeFlyer())
    pd = pm.createData()
    ours = {n: i for i, n in enumerate(robot.model.joint_names)}
    iq, iv = np.arange(pm.nq), np.arange(pm.nv)
    for j in range(2, pm.njoints):
        iq[pm.joints[j].idx_q] = 7 + ours[pm.names[j]]
        iv[pm.joints[j].idx_v] = 6 + ours[pm.names[j]]
    h = np.empty((len(log["q"]), 6))
    com = np.empty((len(log["q"]), 3))
    for n, (q, v) in enumerate(zip(log["q"], log["v"], strict=True)):
        pin.computeCentroidalMomentum(pm, pd, q[iq], v[iv])
        h[n] = np.concatenate([pd.hg.linear, pd.hg.angular])
        com[n] = pd.com[0]
    hdot = np.diff(h, axis=0) / log["dt"]
    c = 0.5 * (com[1:] + com[:-1])
    mass = sum(pm.inertias[i].mass for i in range(pm.njoints))
    force = hdot[:, :3] + mass * robot.gravity * np.array([0.0, 0.0, 1.0])
    px = c[:, 0] - (c[:, 2] * force[:, 0] + hdot[:, 4]) / force[:, 2]
    py = c[:, 1] + (hdot[:, 3] - c[:, 2] * force[:, 1]) / force[:, 2]
    return np.column_stack([px, py])


def row(name: str) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        cfg = config.load(EXAMPLES / f"{name}.toml")
        log = gzmp.run(cfg)
        m = log.metrics
    robot, plan = cfg.built_robot(), cfg.plan
    ne = newton_euler_zmp(cfg, log)
    t, measured = log["t"][:-1], log["zmp"][:-1]
    contact = log["contact"]
    away = np.isfinite(measured[:, 0]) & (t > 0.05)
    for ts in log["t"][1:][np.any(contact[1:] != contact[:-1], axis=1)]:
        away &= np.abs(t - ts) > 0.03
    err = ne[away] - measured[away]
    ne_rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    fell = f"at {m['fell_at_s']:.2f} s" if m["fell"] else "no"
    return (
        f"| {name} | {robot.mass:.1f} | {robot.model.nv - 6} | {robot.posture_source} | "
        f"{robot.com_height:.3f} | {plan.stride:.2f} / {plan.step_width:.3f} / "
        f"{plan.swing_height:.3f} | {1e3 * m['zmp_error_rms_m']:.2f} | {1e3 * ne_rms:.2f} | "
        f"{fell} | {m['real_time_factor']:.1f} |"
    )


def main(names: list[str]) -> None:
    print(
        "| robot | mass [kg] | joints | posture | z_c [m] | stride / width / swing [m] | "
        "ZMP err RMS [mm] | measured − Newton–Euler ZMP RMS [mm] | fell | real-time × |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        print(row(name), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["icub", "romeo", "talos", "g1"])
