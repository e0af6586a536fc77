"""One physics step of a robot standing in double support: gzmp (rapier) vs MuJoCo, and the
robustness grid of joint-PD gains for both.

Run: ``python benches/compare_simulators.py [--robots biped12,g1,talos] [--seconds 1.0]
[--grid] [--out results/bench_simulators.md]``

**Speed.** Both simulators load the same URDF at dt = 1 ms and stand the robot on both feet
under the same joint PD, holding the standing pose, and the time per step is measured from
Python (median of 5 runs of ``--seconds``, after 0.3 s of settling):

* *implicit PD*: gzmp ``Simulator.step(q_target=q0, kp=kp, kd=kd)`` (spring and damper solved
  inside rapier's step) against MuJoCo position actuators (kp, kv = kd) with the
  ``implicitfast`` integrator — the controller users write first, stable at any gain;
* *explicit PD* (biped12 only, with the test suite's kp = 200, kd = 5): τ = kp (q0 − q) − kd v
  computed in Python from the state read back, applied as gzmp's ``tau`` / MuJoCo's
  ``qfrc_applied`` (Euler integrator) — the comparison of earlier versions. (With the rule's
  gains below, explicit torques diverge on G1's light wrists in both simulators.)

The implicit PD's gains follow one rule for every robot: kp = 10 rad⁻¹ × the joint's URDF
effort limit (the limit is reached at a 0.1 rad error), kd = 0.025 s × kp. The robots:

* ``biped12``: the packaged biped, knees bent (COM at 0.30 m), feet = the URDF boxes of
  ``l_foot``/``r_foot``;
* ``g1``: Unitree G1, ``g1_description/urdf/g1_29dof_rev_1_0.urdf`` of PyPI
  ``example-robot-data`` (29 joints, nv 35), neutral pose, feet = the four URDF collision
  spheres of each ``*_ankle_roll_link``;
* ``talos``: PAL Talos, ``talos_data/robots/talos_reduced.urdf`` (32 joints, nv 38), neutral
  pose, feet = 0.21 × 0.13 × 0.02 m sole boxes under ``left/right_sole_link`` (its collision
  shapes are meshes).

Only the feet collide (gzmp ``collisions="none"``; in MuJoCo every other geom has contype =
conaffinity = 0), self-contacts off, no joint limits, damping or friction loss in either (gzmp
has none; MuJoCo's are switched off), effort limits clamp the actuators in both (gzmp's
``effort_limit="clamp"``, MuJoCo's ``actuatorfrcrange`` imported from the URDF). G1 and Talos are
loaded from a temporary copy of their URDF that this script writes, the same for both
simulators: the links with a mass and a zero inertia tensor (Talos' ``rgbd_optical_frame`` and
four gripper links, 0.41 kg together; gzmp computes with such point masses and warns) lose
their ``<inertial>`` in the copy; MuJoCo gets the same copy with ``<visual>`` and mesh
``<collision>`` elements removed (it cannot resolve ``package://`` meshes, and only the feet
collide anyway).

**Robustness grid** (``--grid``): biped12 standing at the neutral pose and at the bent-knee
pose, held for 2 s by kp (q0 − q) − kd v plus the stance's gravity compensation, for
kp ∈ {30, 100, 300, 1000, 3000} × kd ∈ {0.3, 1, 3, 10, 30}, with explicit torques and with the
implicit PD, in gzmp (1 solver iteration, the walks' setting) and in MuJoCo (explicit:
``qfrc_applied``, Euler; implicit: position actuators, ``implicitfast``), effort limits off in
both. A cell *holds* when the run stays finite and the pelvis ends within 1 cm of its start
height and 0.05 rad of upright; it *tips over* when it stays finite but does not (a weak PD on
an unstable stance); it *diverged* when the simulation blew up (gzmp's error, MuJoCo's bad-qacc
warning or a non-finite state).

**Instructions per step** (``--callgrind``, repeatable on a loaded machine, unlike times): the
same implicit-PD set-up at 1 solver iteration, 300 settling steps then ``--callgrind-steps``
(200), everything counted by ``valgrind --tool=callgrind``: gzmp's ``Simulator::step_pd``
inclusive in the Rust profiling bench ``benches/sim_profile.rs`` (build it first with ``cargo
bench --bench sim_profile --no-run``; found in ``$CARGO_TARGET_DIR``, else ``target/``; its
robots are those above, from ``benches/common``), MuJoCo's ``mj_step`` inclusive in this
script's own loop (``--mujoco-loop``, run under valgrind), both divided by the 500 steps.
``--upstream`` adds rapier's unpatched multibody.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import gzmp

DT = 1e-3
G = 9.81
KP_PER_EFFORT = 10.0  # kp = 10 rad⁻¹ × effort limit
KD_PER_KP = 0.025  # kd = 0.025 s × kp
GRID_KP = (30.0, 100.0, 300.0, 1000.0, 3000.0)
GRID_KD = (0.3, 1.0, 3.0, 10.0, 30.0)
GRID_SECONDS = 2.0


@dataclass
class Robot:
    """A robot as both simulators get it."""

    name: str
    urdf: str  # the URDF text both load
    model: gzmp.Model
    feet: list[Any]  # gzmp's ``feet``
    q0: np.ndarray  # the standing pose, soles 0.1 mm above the ground
    foot_bodies: list[str] = field(default_factory=list)  # MuJoCo bodies whose geoms collide
    soles: list[tuple[str, np.ndarray, np.ndarray]] = field(default_factory=list)
    # MuJoCo sole boxes: (body link, box centre in that body, half sizes)

    @property
    def kp(self) -> np.ndarray:
        return KP_PER_EFFORT * self.model.effort_limits

    @property
    def kd(self) -> np.ndarray:
        return KD_PER_KP * self.kp


def strip_zero_inertia(text: str) -> str:
    """Removes every ``<inertial>`` whose inertia tensor is all zero (see the module doc)."""

    def fix(m: re.Match[str]) -> str:
        tensor = re.search(r"<inertia\s+([^>]*)/>", m.group(0))
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', tensor.group(1) if tensor else ""))
        keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        return "" if all(float(attrs.get(k, "0")) == 0.0 for k in keys) else m.group(0)

    return re.sub(r"<inertial>.*?</inertial>", fix, text, flags=re.S)


def example_robot_data() -> pathlib.Path:
    """The robots folder of PyPI ``example-robot-data`` (``pip install example-robot-data``)."""
    from importlib.metadata import distribution

    path = distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots"
    )
    return pathlib.Path(str(path))


def biped12() -> Robot:
    model = gzmp.robots.biped12().model
    q = model.neutral()
    q[2] = 0.4355992681111613 - 1e-4
    for k, value in [(9, -0.35), (10, 0.7), (11, -0.35), (15, -0.35), (16, 0.7), (17, -0.35)]:
        q[k] = value
    text = gzmp.robots.urdf_path("biped12").read_text()
    return Robot("biped12", text, model, ["l_foot", "r_foot"], q, ["l_foot", "r_foot"])


def g1() -> Robot:
    path = example_robot_data() / "g1_description/urdf/g1_29dof_rev_1_0.urdf"
    text = strip_zero_inertia(path.read_text())
    model = gzmp.Model.from_urdf_string(text)
    feet = ["left_ankle_roll_link", "right_ankle_roll_link"]
    q = model.neutral()
    lowest = np.inf  # the lowest point of the foot spheres
    for link in ET.fromstring(text).iter("link"):
        if link.get("name") not in feet:
            continue
        placement = model.frame_placement(q, link.get("name"))
        for c in link.iter("collision"):
            sphere = c.find("geometry/sphere")
            origin = c.find("origin")
            if sphere is None or origin is None:
                continue
            xyz = np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])
            z = (placement[:3, :3] @ xyz + placement[:3, 3])[2] - float(sphere.get("radius", 0))
            lowest = min(lowest, z)
    q[2] = -lowest - 1e-4
    return Robot("g1", text, model, feet, q, feet)


def talos() -> Robot:
    path = example_robot_data() / "talos_data/robots/talos_reduced.urdf"
    text = strip_zero_inertia(path.read_text())
    model = gzmp.Model.from_urdf_string(text)
    size = np.array([0.21, 0.13, 0.02])
    frames = ["left_sole_link", "right_sole_link"]
    feet = [{"frame": f, "size": size.tolist()} for f in frames]
    q = model.neutral()
    q[2] = -min(model.frame_placement(q, f)[2, 3] for f in frames) - 1e-4
    soles = []
    for f in frames:
        body = model.body_names[model.frame_bodies[model.frame_names.index(f)]]
        rel = np.linalg.solve(model.frame_placement(q, body), model.frame_placement(q, f))
        centre = rel[:3, :3] @ np.array([0.0, 0.0, size[2] / 2]) + rel[:3, 3]
        if not np.allclose(rel[:3, :3], np.eye(3), atol=1e-9):
            raise ValueError(f"{f}: a rotated sole frame is not handled here")
        soles.append((body, centre, size / 2))
    return Robot("talos", text, model, feet, q, soles=soles)


ROBOTS = {"biped12": biped12, "g1": g1, "talos": talos}


# ---------------------------------------------------------------------------------------------
# gzmp


def gzmp_sim(robot: Robot, iterations: int, effort_limit: str = "clamp") -> gzmp.Simulator:
    sim = gzmp.Simulator(
        robot.model,
        dt=DT,
        iterations=iterations,
        feet=robot.feet,
        collisions="none",
        effort_limit=effort_limit,
    )
    sim.reset(robot.q0)
    return sim


def time_gzmp(
    robot: Robot, iterations: int, implicit: bool, steps: int, kp: Any, kd: Any
) -> tuple[float, float]:
    sim = gzmp_sim(robot, iterations)
    q0 = robot.q0[7:]

    def step() -> None:
        if implicit:
            sim.step(None, q_target=q0, kp=kp, kd=kd)
        else:
            q, v = sim.q, sim.v
            sim.step(kp * (q0 - q[7:]) - kd * v[6:])

    for _ in range(300):
        step()
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(steps):
            step()
        runs.append((time.perf_counter() - t) / steps)
    return statistics.median(runs), float(sim.total_contact["force"][2])


# ---------------------------------------------------------------------------------------------
# MuJoCo


def mujoco_model(robot: Robot, implicit: bool, kp: Any, kd: Any, limits: bool = True) -> Any:
    import mujoco

    root = ET.fromstring(robot.urdf)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in list(link.iter(tag)):
                if tag == "visual" or el.find("geometry/mesh") is not None:
                    link.remove(el)
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / f"{robot.name}.urdf"
        path.write_text(ET.tostring(root, encoding="unicode"))
        spec = mujoco.MjSpec.from_file(str(path))
    spec.body(robot.model.body_names[0]).add_freejoint()
    for g in spec.geoms:
        g.contype = g.conaffinity = 0
    for name in robot.foot_bodies:
        for g in spec.body(name).geoms:
            g.contype = g.conaffinity = 1
    for body, centre, half in robot.soles:
        spec.body(body).add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX, size=half, pos=centre, contype=1, conaffinity=1
        )
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1])
    kp = np.broadcast_to(kp, len(robot.model.joint_names))
    kd = np.broadcast_to(kd, len(robot.model.joint_names))
    if implicit:
        for j, name in enumerate(robot.model.joint_names):
            a = spec.add_actuator()
            a.set_to_position(kp=float(kp[j]), kv=float(kd[j]))
            a.trntype = mujoco.mjtTrn.mjTRN_JOINT
            a.target = name
    model = spec.compile()
    model.opt.timestep = DT
    model.opt.integrator = (
        mujoco.mjtIntegrator.mjINT_IMPLICITFAST if implicit else mujoco.mjtIntegrator.mjINT_EULER
    )
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    model.dof_armature[:] = 0.0
    model.jnt_limited[:] = 0
    if not limits:
        model.jnt_actfrclimited[:] = 0
    joints = [model.joint(n) for n in robot.model.joint_names]
    if [model.jnt_qposadr[j.id] for j in joints] != list(range(7, 7 + len(joints))):
        raise ValueError("MuJoCo orders the joints differently from gzmp")
    return model


def mujoco_data(model: Any, q0: np.ndarray) -> Any:
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:3] = q0[:3]
    data.qpos[3:7] = [q0[6], q0[3], q0[4], q0[5]]  # MuJoCo's free joint: w first
    data.qpos[7:] = q0[7:]
    data.ctrl[:] = q0[7:] if model.nu else 0.0
    mujoco.mj_forward(model, data)
    return data


def mujoco_fz(model: Any, data: Any) -> float:
    import mujoco

    force = np.zeros(6)
    total = 0.0
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, force)
        total += force[0]
    return total


def time_mujoco(robot: Robot, implicit: bool, steps: int, kp: Any, kd: Any) -> tuple[float, float]:
    import mujoco

    model = mujoco_model(robot, implicit, kp, kd)
    data = mujoco_data(model, robot.q0)
    q0 = robot.q0[7:]

    def step() -> None:
        if not implicit:
            data.qfrc_applied[6:] = kp * (q0 - data.qpos[7:]) - kd * data.qvel[6:]
        mujoco.mj_step(model, data)

    for _ in range(300):
        step()
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(steps):
            step()
        runs.append((time.perf_counter() - t) / steps)
    return statistics.median(runs), mujoco_fz(model, data)


# ---------------------------------------------------------------------------------------------
# instructions per step (callgrind)

SETTLE = 300


def mujoco_loop(name: str, steps: int) -> None:
    """The implicit-PD MuJoCo loop that ``--callgrind`` runs under valgrind."""
    import mujoco

    robot = ROBOTS[name]()
    model = mujoco_model(robot, True, robot.kp, robot.kd)
    data = mujoco_data(model, robot.q0)
    for _ in range(SETTLE + steps):
        mujoco.mj_step(model, data)
    print(f"{name}: Σ F_z = {mujoco_fz(model, data):.1f} N")


def sim_profile_binary() -> pathlib.Path:
    root = pathlib.Path(__file__).resolve().parent.parent
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", root / "target"))
    found = sorted(
        (p for p in (target / "release/deps").glob("sim_profile-*") if p.suffix == ""),
        key=lambda p: p.stat().st_mtime,
    )
    if not found:
        raise SystemExit("first: cargo bench --bench sim_profile --no-run")
    return found[-1]


def callgrind(command: list[str], function: str) -> int:
    """Instructions executed inside ``function`` (inclusive) by ``command`` under callgrind."""
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={tmp}/callgrind.out",
                f"--toggle-collect={function}",
                *command,
            ],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "EXAMPLE_ROBOT_DATA": str(example_robot_data())},
        )
    match = re.search(r"Collected : (\d+)", out.stderr)
    if match is None:
        raise RuntimeError(f"no callgrind total in:\n{out.stderr[-2000:]}")
    return int(match.group(1))


def instructions(names: list[str], steps: int, upstream: bool) -> list[str]:
    import mujoco

    binary = sim_profile_binary()
    total = SETTLE + steps
    lines = [
        f"Instructions per step (callgrind, {total} steps, implicit PD, 1 iteration; gzmp"
        f" `Simulator::step_pd` in `{binary.name}`, MuJoCo {mujoco.__version__} `mj_step`):",
        "",
        "| robot | gzmp |" + (" upstream rapier |" if upstream else "") + " MuJoCo | ratio |",
        "| --- | ---: |" + (" ---: |" if upstream else "") + " ---: | ---: |",
    ]
    step_pd = "gzmp::sim::simulator::Simulator::step_pd"
    for name in names:
        run = [str(binary), name, "1", str(steps)]
        ours = callgrind([*run, "tree"], step_pd) / total
        theirs = callgrind([*run, "upstream"], step_pd) / total if upstream else None
        loop = [sys.executable, __file__, "--mujoco-loop", name, "--callgrind-steps", str(steps)]
        mj = callgrind(loop, "mj_step") / total
        cells = f" {ours / 1e3:.0f} k |" + (f" {theirs / 1e3:.0f} k |" if theirs else "")
        lines.append(f"| {name} |{cells} {mj / 1e3:.0f} k | {ours / mj:.2f}× |")
        print(lines[-1], flush=True)
    return lines


# ---------------------------------------------------------------------------------------------
# the robustness grid


def neutral_stance(robot: Robot) -> np.ndarray:
    """biped12 at its neutral (straight-leg) pose, soles 0.1 mm above the ground."""
    q = robot.model.neutral()
    q[2] = -robot.model.frame_placement(q, "l_sole")[2, 3] - 1e-4
    return q


def stance_torques(model: gzmp.Model, q: np.ndarray, soles: list[str]) -> np.ndarray:
    """Gravity compensation of a static stance: joint torques g(q) − Σ Jᵀ f with the least-norm
    sole wrenches f that balance the floating base."""
    g = model.gravity(q)
    jac = np.vstack([model.frame_jacobian(q, s, "local_world_aligned") for s in soles])
    f = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    return g[6:] - jac[:, 6:].T @ f


def holds(q: np.ndarray, q_start: np.ndarray) -> bool:
    if not np.all(np.isfinite(q)):
        return False
    tilt = 2.0 * np.arcsin(min(1.0, float(np.linalg.norm(q[3:5]))))
    return abs(q[2] - q_start[2]) < 0.01 and tilt < 0.05


def grid_gzmp(robot: Robot, q0: np.ndarray, kp: float, kd: float, implicit: bool) -> str:
    sim = gzmp.Simulator(
        robot.model, dt=DT, iterations=1, feet=robot.feet, collisions="none", effort_limit="ignore"
    )
    sim.reset(q0)
    ff = stance_torques(robot.model, q0, ["l_sole", "r_sole"])
    n = round(GRID_SECONDS / DT)
    try:
        for _ in range(n):
            if implicit:
                sim.step(ff, q_target=q0[7:], kp=kp, kd=kd)
            else:
                q, v = sim.q, sim.v
                sim.step(ff + kp * (q0[7:] - q[7:]) - kd * v[6:])
    except gzmp.SimulationDivergedError:
        return f"diverged (step {sim.steps})"
    return "holds" if holds(sim.q, q0) else "tips over"


def grid_mujoco(robot: Robot, q0: np.ndarray, kp: float, kd: float, implicit: bool) -> str:
    import mujoco

    model = mujoco_model(robot, implicit, kp, kd, limits=False)
    data = mujoco_data(model, q0)
    ff = stance_torques(robot.model, q0, ["l_sole", "r_sole"])
    n = round(GRID_SECONDS / DT)
    for i in range(n):
        data.qfrc_applied[6:] = ff
        if not implicit:
            data.qfrc_applied[6:] += kp * (q0[7:] - data.qpos[7:]) - kd * data.qvel[6:]
        mujoco.mj_step(model, data)
        if (
            not np.all(np.isfinite(data.qpos))
            or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        ):
            return f"diverged (step {i + 1})"
    q = np.r_[data.qpos[:3], data.qpos[4:7], data.qpos[3], data.qpos[7:]]
    return "holds" if holds(q, q0) else "tips over"


def grid(robot: Robot) -> list[str]:
    lines = []
    for pose, q0 in (("neutral", neutral_stance(robot)), ("bent knees", robot.q0)):
        lines += [
            "",
            f"**{pose}** (gzmp explicit / MuJoCo explicit · gzmp implicit / MuJoCo implicit)",
            "",
            "| kp \\ kd | " + " | ".join(f"{kd:g}" for kd in GRID_KD) + " |",
            "| --- |" + " --- |" * len(GRID_KD),
        ]
        for kp in GRID_KP:
            cells = []
            for kd in GRID_KD:
                r = [
                    grid_gzmp(robot, q0, kp, kd, False),
                    grid_mujoco(robot, q0, kp, kd, False),
                    grid_gzmp(robot, q0, kp, kd, True),
                    grid_mujoco(robot, q0, kp, kd, True),
                ]
                cells.append(f"{r[0]} / {r[1]} · {r[2]} / {r[3]}")
                print(f"{pose}, kp {kp:g}, kd {kd:g}: {cells[-1]}", flush=True)
            lines.append(f"| {kp:g} | " + " | ".join(cells) + " |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="biped12,g1,talos")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated time per run")
    parser.add_argument("--grid", action="store_true", help="also run the robustness grid")
    parser.add_argument("--out", default="results/bench_simulators.md")
    parser.add_argument(
        "--callgrind", action="store_true", help="instructions per step instead of times"
    )
    parser.add_argument("--callgrind-steps", type=int, default=200)
    parser.add_argument("--upstream", action="store_true", help="--callgrind: unpatched rapier too")
    parser.add_argument("--mujoco-loop", metavar="ROBOT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.mujoco_loop:
        mujoco_loop(args.mujoco_loop, args.callgrind_steps)
        return
    if args.callgrind:
        lines = instructions(args.robots.split(","), args.callgrind_steps, args.upstream)
        text = "\n".join(lines)
        print(text)
        out = pathlib.Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
        return
    import mujoco

    steps = round(args.seconds / DT)
    lines = [
        f"gzmp.Simulator (rapier3d-f64 0.36.1, 1 thread) vs MuJoCo {mujoco.__version__}, dt = 1 ms,"
        " µs per step from Python (median of 5); ratio = gzmp / MuJoCo at 1 solver iteration.",
        "",
        "| robot (nv) | PD | gzmp 1 it. | gzmp 4 it. | MuJoCo | ratio"
        " | Σ F_z gzmp / MuJoCo / M g [N] |",
        "| --- | --- | ---: | ---: | ---: | ---: | --- |",
    ]
    robots = [ROBOTS[name]() for name in args.robots.split(",")]
    cases = [(r, True, r.kp, r.kd) for r in robots]
    cases += [(r, False, 200.0, 5.0) for r in robots if r.name == "biped12"]
    for robot, implicit, kp, kd in cases:
        mg = robot.model.mass * G
        t1, fz = time_gzmp(robot, 1, implicit, steps, kp, kd)
        t4, _ = time_gzmp(robot, 4, implicit, steps, kp, kd)
        tm, fzm = time_mujoco(robot, implicit, steps, kp, kd)
        kind = "implicit" if implicit else "explicit (200, 5)"
        lines.append(
            f"| {robot.name} ({robot.model.nv}) | {kind} | {t1 * 1e6:.1f} | {t4 * 1e6:.1f} |"
            f" {tm * 1e6:.1f} | {t1 / tm:.2f}× | {fz:.1f} / {fzm:.1f} / {mg:.1f} |"
        )
        print(lines[-1], flush=True)
    lines += [
        "",
        f"- Implicit gains: kp = {KP_PER_EFFORT:g} rad⁻¹ × effort limit, kd = {KD_PER_KP:g} s × kp;"
        " explicit: kp = 200, kd = 5 (biped12, the test suite's PD).",
        "- implicit: gzmp `step(q_target, kp, kd)` vs MuJoCo position actuators (implicitfast);"
        " explicit: PD computed in Python from q, v read back (gzmp `tau`, MuJoCo"
        " `qfrc_applied`, Euler).",
        f"- Machine: {platform.platform()}, Python {platform.python_version()}.",
    ]
    if args.grid:
        lines += ["", "Robustness grid (biped12, 2 s, 1 solver iteration):", *grid(biped12())]
    text = "\n".join(lines)
    print(text)
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")


if __name__ == "__main__":
    main()
