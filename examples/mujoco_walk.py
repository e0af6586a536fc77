"""A humanoid walked in MuJoCo by gzmp.Walker: gzmp plans and controls, MuJoCo simulates.

    pip install 'gzmp[mujoco,robots]'
    python examples/mujoco_walk.py examples/g1.toml               # G1, 6 steps, in MuJoCo
    python examples/mujoco_walk.py examples/talos.toml            # Talos
    python examples/mujoco_compare.py                             # beside gzmp.run (rapier)

The walk is the configuration's (here the general preview with the legs' predicted momentum,
``experiments.configuration("general_predicted", …)``, 6 steps, no push): the plan, the
generator and the whole-body pattern controller all live in :class:`gzmp.Walker`; MuJoCo gets
the same URDF with a free joint, the robot's sole boxes as the only colliding geoms, its
armature and one torque motor per joint. Each millisecond: MuJoCo's state → gzmp's convention
→ ``walker.tick`` → torques → ``mj_step`` → the ZMP measured from the soles' contact forces.
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

import gzmp
from gzmp import experiments

SOLE_HEIGHT = 0.02
"""[m] Thickness of the sole boxes (gzmp's simulator's, ``feet`` without a height)."""


@dataclass
class Scene:
    """The robot in MuJoCo, and where gzmp's joints are in MuJoCo's arrays."""

    model: mujoco.MjModel
    qpos: np.ndarray  # (n_joints,) MuJoCo qpos index of each of gzmp's joints
    qvel: np.ndarray  # (n_joints,) MuJoCo qvel (dof) index of each
    soles: np.ndarray  # (2,) geom ids of the left and right sole boxes


def scene(config: gzmp.config.Config) -> Scene:
    """MuJoCo's model of ``config``'s robot: its URDF without visuals and collision shapes, a
    free joint at the root, a sole box under each sole frame (the only colliding geoms, as gzmp's
    simulator with ``foot_contact = "sole"``; gzmp's friction coefficient), the robot's armature,
    no joint damping or friction loss (gzmp's model has none; Talos' URDF has both), a torque
    motor per joint (gear 1, clamped at the URDF effort limit unless ``effort_limit =
    "ignore"``). MuJoCo's contact model and integrator are its defaults."""
    robot = config.built_robot()
    model = robot.model
    if robot.locked_joints or config.walk.foot_contact != "sole":
        raise ValueError("this example models sole boxes and no locked joints")
    urdf = ET.parse(config.robot.urdf_path()).getroot()
    for link in urdf.findall("link"):
        for el in link.findall("visual") + link.findall("collision"):
            link.remove(el)
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "robot.urdf"
        path.write_text(ET.tostring(urdf, encoding="unicode"))
        spec = mujoco.MjSpec.from_file(str(path))
    spec.body(model.body_names[0]).add_freejoint()
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1])
    q = robot.posture
    half = [robot.sole_size[0] / 2, robot.sole_size[1] / 2, SOLE_HEIGHT / 2]
    for frame in robot.sole_frames:  # the box's bottom face is the sole
        body = model.body_names[model.frame_bodies[model.frame_names.index(frame)]]
        rel = np.linalg.solve(model.frame_placement(q, body), model.frame_placement(q, frame))
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rel[:3, :3].flatten())
        centre = rel[:3, 3] + rel[:3, :3] @ [0, 0, SOLE_HEIGHT / 2]
        spec.body(body).add_geom(
            name=frame, type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=centre, quat=quat
        )
    for name, effort in zip(model.joint_names, model.effort_limits, strict=True):
        limited = config.walk.effort_limit != "ignore" and bool(np.isfinite(effort) and effort)
        spec.add_actuator(
            name=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=name,
            ctrllimited=mujoco.mjtLimited(int(limited)),
            ctrlrange=[-effort, effort] if limited else [0, 0],
        )
    m = spec.compile()
    m.opt.timestep = config.walk.sim_dt
    m.opt.gravity = [0, 0, -robot.gravity]
    joints = [m.joint(name).id for name in model.joint_names]
    m.dof_damping[:] = 0
    m.dof_frictionloss[:] = 0
    m.dof_armature[m.jnt_dofadr[joints]] = model.armature
    soles = np.array([m.geom(frame).id for frame in robot.sole_frames])
    m.geom_contype[:] = m.geom_conaffinity[:] = 0  # only the soles touch the ground
    m.geom_contype[soles] = 1
    m.geom_conaffinity[m.geom("ground").id] = 1
    m.geom_friction[:, 0] = gzmp.defaults()["simulator"]["friction"]  # Coulomb, as gzmp's
    return Scene(m, m.jnt_qposadr[joints], m.jnt_dofadr[joints], soles)


def state(s: Scene, d: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's state in gzmp's (Pinocchio's) convention. MuJoCo's free joint: qpos = [x, y, z,
    qw, qx, qy, qz], qvel = [linear velocity in the world frame, angular in the body frame];
    gzmp's: q = [x, y, z, qx, qy, qz, qw, joints], v = [both velocities in the base frame, joint
    rates], joints in ``Model.joint_names`` order."""
    rot = np.zeros(9)  # world ← base, from qpos (after mj_step, d.xmat is the last step's)
    mujoco.mju_quat2Mat(rot, d.qpos[3:7])
    q = np.concatenate([d.qpos[:3], d.qpos[4:7], d.qpos[3:4], d.qpos[s.qpos]])
    v = np.concatenate([rot.reshape(3, 3).T @ d.qvel[:3], d.qvel[3:6], d.qvel[s.qvel]])
    return q, v


def set_state(s: Scene, d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
    """The inverse of :func:`state` (then ``mj_forward``)."""
    d.qpos[:3], d.qpos[3], d.qpos[4:7], d.qpos[s.qpos] = q[:3], q[6], q[3:6], q[7:]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, d.qpos[3:7])
    d.qvel[:3], d.qvel[3:6], d.qvel[s.qvel] = rot.reshape(3, 3) @ v[:3], v[3:6], v[6:]
    mujoco.mj_forward(s.model, d)


def measured_zmp(s: Scene, d: mujoco.MjData) -> np.ndarray | None:
    """The ZMP of the last step: the CoP Σ p f_z / Σ f_z of the contact forces between the soles
    and the ground (world x, y [m]); None without contact."""
    c, f = d.contact, np.zeros((d.ncon, 6))
    for i in range(d.ncon):
        mujoco.mj_contactForce(s.model, d, i, f[i])  # the force geom1 exerts on geom2, in the
    frame = c.frame.reshape(-1, 3, 3)  # contact frame, whose rows are its axes in world
    fz = np.einsum("ki,ki->k", f[:, :3], frame[:, :, 2])  # world z of that force
    on = (c.geom[:, :, None] == s.soles).any(axis=2)  # (ncon, 2): geom1, geom2 is a sole
    fz *= on[:, 1] * 1.0 - on[:, 0]  # the force on the sole, zero for other contacts
    total = fz.sum()
    return (fz @ c.pos[:, :2]) / total if total > 1e-6 else None


def walk(config: gzmp.config.Config, s: Scene | None = None) -> dict[str, Any]:
    """Walks ``config`` in MuJoCo (in ``s``, default ``scene(config)``). Returns the log, one row
    per millisecond: t, q, zmp (NaN without contact), zmp_ref, com, com_ref, sink (the soles'
    deepest penetration [m]); and the summary: fell_at (None, or when the COM fell below or the
    base tilted beyond gzmp.run's limits), zmp_error_rms_m, com_error_rms_m, plan (walked)."""
    walker = gzmp.Walker(config)
    s = s or scene(config)
    d = mujoco.MjData(s.model)
    q = walker.initial_configuration()
    set_state(s, d, q, np.zeros(walker.robot.model.nv))
    walker.start(q)
    w = config.walk  # gzmp.run's fall criteria: the COM low, the base tilted
    low, tilt = w.fall_height_ratio * config.generator.com_height, w.fall_tilt
    log: dict[str, list[Any]] = {k: [] for k in ("t", "q", "zmp", "zmp_ref", "com", "com_ref")}
    log["sink"], zmp, fell_at = [], None, None
    while not walker.done:
        q, v = state(s, d)
        d.ctrl[:] = walker.tick(q, v, measured_zmp=zmp)  # zmp: used when feedback is on
        com = walker.output.com  # gzmp's model on MuJoCo's state (gzmp.run logs the same)
        row = {"t": d.time, "q": q, "com": com, "com_ref": walker.targets.com}
        for key, value in {**row, "zmp_ref": walker.pattern.zmp_ref}.items():
            log[key].append(value)
        upright = 1 - 2 * (q[3] ** 2 + q[4] ** 2)  # z·z of the base, from its quaternion
        if com[2] < low or np.arccos(min(1.0, upright)) > tilt:
            fell_at = float(d.time)
            break
        mujoco.mj_step(s.model, d)
        zmp = measured_zmp(s, d)
        log["zmp"].append(zmp if zmp is not None else [np.nan, np.nan])
        log["sink"].append(-min(d.contact.dist, default=0.0))
    n = len(log["zmp"])
    out = {k: np.array(x[:n]) for k, x in log.items()}
    err, com_err = out["zmp"] - out["zmp_ref"], out["com"][:, :2] - out["com_ref"][:, :2]
    ok = np.isfinite(err[:, 0])
    return {
        **out,
        "fell_at": fell_at,
        "zmp_error_rms_m": float(np.sqrt(np.mean(np.sum(err[ok] ** 2, axis=1)))),
        "com_error_rms_m": float(np.sqrt(np.mean(np.sum(com_err**2, axis=1)))),
        "plan": walker.plan,
    }


def configuration(path: str | None, n_steps: int = 6) -> gzmp.config.Config:
    """The walk this example shows: the general preview with the legs' predicted momentum on
    the robot of the file ``path`` (None: the packaged biped), ``n_steps`` steps, no push, no
    disturbance."""
    base = None if path is None else gzmp.config.load(path)
    return experiments.configuration("general_predicted", base, n_steps=n_steps, push=0.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", nargs="?", default="examples/g1.toml")
    parser.add_argument("--steps", type=int, default=6)
    args = parser.parse_args()
    config = configuration(args.robot, args.steps)
    mj = walk(config)
    fell = "no fall" if mj["fell_at"] is None else f"fell at {mj['fell_at']:.2f} s"
    rms = mj["zmp_error_rms_m"] * 1e3
    print(f"MuJoCo {mujoco.__version__}, {args.robot}: {fell}, ZMP error RMS {rms:.2f} mm")


if __name__ == "__main__":
    main()
