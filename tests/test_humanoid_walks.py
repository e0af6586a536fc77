"""Any humanoid walks from a minimal ``[robot]`` table (issue 23): iCub, Romeo, Talos and G1 of
example-robot-data, each described by its URDF, its two feet and their sole box only
(``examples/NAME.toml``, ``[plan] n_steps = 6``, every other setting by default: the general
preview with the predicted momentum), walk with ``gzmp simulate``: no fall, ZMP error ≤ 5 mm
RMS, every joint free (nothing locked, the log holds the full q), and the measured ZMP (from
rapier's contact forces) equal to the Newton–Euler ZMP of the logged motion — the total ground
reaction from Pinocchio's centroidal momentum of the logged q, v, by differences — within 3 mm
RMS away from touchdowns. The ``slow`` tier (CI runs it)."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys
import warnings
from typing import Any

import numpy as np
import pytest

import gzmp
from gzmp import config, robots

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

pin: Any = pytest.importorskip("pinocchio")
if robots.example_robot_data() is None:
    pytest.skip("example-robot-data is not installed", allow_module_level=True)

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
HUMANOIDS = ["icub", "romeo", "talos", "g1"]
MINIMAL = {"urdf", "package_dirs", "left_foot", "right_foot", "sole_size", "sole_offset"}
TOUCHDOWN_WINDOW = 0.03  # [s] either side of a change of contact


def newton_euler_zmp(cfg: config.Config, log: Any) -> np.ndarray:
    """The ZMP of the logged motion: f = ḣ_lin + M g ẑ and ḣ_ang from Pinocchio's centroidal
    momentum of (q, v) by differences over each step; its centre of pressure on z = 0. Row n is
    the step n → n+1, whose contact forces gave the measured zmp[n]."""
    robot = cfg.built_robot()
    pm = pin.buildModelFromUrdf(str(cfg.robot.urdf_path()), pin.JointModelFreeFlyer())
    pd = pm.createData()
    ours = {n: i for i, n in enumerate(robot.model.joint_names)}
    iq, iv = np.arange(pm.nq), np.arange(pm.nv)
    for j in range(2, pm.njoints):  # joints matched by name (all one-DoF here)
        iq[pm.joints[j].idx_q] = 7 + ours[pm.names[j]]
        iv[pm.joints[j].idx_v] = 6 + ours[pm.names[j]]
    q, v = log["q"], log["v"]
    h = np.empty((len(q), 6))
    com = np.empty((len(q), 3))
    for n in range(len(q)):
        pin.computeCentroidalMomentum(pm, pd, q[n, iq], v[n, iv])
        h[n] = np.concatenate([pd.hg.linear, pd.hg.angular])
        com[n] = pd.com[0]
    dt = float(log["t"][1] - log["t"][0])
    hdot = np.diff(h, axis=0) / dt
    c = 0.5 * (com[1:] + com[:-1])
    mass = sum(pm.inertias[i].mass for i in range(pm.njoints))
    force = hdot[:, :3] + mass * robot.gravity * np.array([0.0, 0.0, 1.0])
    moment = hdot[:, 3:]
    px = c[:, 0] - (c[:, 2] * force[:, 0] + moment[:, 1]) / force[:, 2]
    py = c[:, 1] + (moment[:, 0] - c[:, 2] * force[:, 1]) / force[:, 2]
    return np.column_stack([px, py])


@pytest.mark.slow
@pytest.mark.parametrize("name", HUMANOIDS)
def test_a_minimal_table_walks(name: str, tmp_path: pathlib.Path) -> None:
    path = EXAMPLES / f"{name}.toml"
    tables = tomllib.loads(path.read_text())
    assert set(tables) == {"name", "robot", "plan"} and tables["plan"] == {"n_steps": 6}
    assert set(tables["robot"]) <= MINIMAL, set(tables["robot"]) - MINIMAL
    out = tmp_path / name
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", "simulate", str(path), "--out", str(out), "--no-progress",
         "--no-animation"],
        capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout + proc.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert not metrics["fell"], metrics["stop_reason"]
    assert metrics["zmp_error_rms_m"] <= 0.005
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        cfg = config.load(path)
        full = gzmp.Model.from_urdf(cfg.robot.urdf_path(), package_dirs=robots.package_dirs())
    robot = cfg.built_robot()
    assert robot.model.nv == full.nv and not robot.locked_joints  # every joint free
    assert robot.posture_source == ("crouch" if name == "g1" else "reference")  # G1: no SRDF
    with np.load(out / f"{name}.npz") as npz:
        log = {k: npz[k] for k in ("t", "q", "v", "zmp", "contact")}
    assert log["q"].shape[1] == full.nq
    # The measured ZMP is the Newton–Euler ZMP of the logged motion, away from touchdowns.
    ne = newton_euler_zmp(cfg, log)
    measured, t = log["zmp"][:-1], log["t"][:-1]
    contact = log["contact"]
    switches = log["t"][1:][np.any(contact[1:] != contact[:-1], axis=1)]
    away = np.isfinite(measured[:, 0]) & (t > 0.05)
    for ts in switches:
        away &= np.abs(t - ts) > TOUCHDOWN_WINDOW
    assert away.mean() > 0.8
    err = ne[away] - measured[away]
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    assert rms <= 0.003, rms
    assert np.ptp(measured[away][:, 1]) > 0.05  # not vacuous: the ZMP moved foot to foot
