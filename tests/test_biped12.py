"""The bundled 12-dof biped (paper Fig. 4): its numbers, and that Pinocchio and MuJoCo load it."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import pytest

from dynamics_cases import BIPED12_JOINTS, biped12_path

TOTAL_MASS = 16.424
AXES = {
    "hip_yaw": (0, 0, 1),
    "hip_roll": (1, 0, 0),
    "hip_pitch": (0, 1, 0),
    "knee": (0, 1, 0),
    "ankle_pitch": (0, 1, 0),
    "ankle_roll": (1, 0, 0),
}
LINKS_PER_LEG = ["hip_yaw_link", "hip_roll_link", "thigh", "shank", "ankle_link", "foot", "sole"]
# The documented standing pose (docs/biped12.md): knees bent by 2·BEND, feet flat, soles on z = 0.
BEND = 0.35
PELVIS_HEIGHT = 0.095 + 0.32 * math.cos(BEND) + 0.04


def tree() -> ET.Element:
    return ET.parse(biped12_path()).getroot()


def floats(text: str | None) -> np.ndarray:
    assert text is not None
    return np.array([float(x) for x in text.split()])


def get(element: ET.Element, path: str, key: str) -> str:
    """Attribute ``key`` of the sub-element at ``path``, which must exist."""
    node = element.find(path)
    assert node is not None, path
    value = node.get(key)
    assert value is not None, (path, key)
    return value


def links() -> dict[str, ET.Element]:
    return {link.get("name", ""): link for link in tree().iter("link")}


def joints() -> list[ET.Element]:
    return list(tree().iter("joint"))


def primitive_inertia(mass: float, geometry: ET.Element) -> np.ndarray:
    box, cyl = geometry.find("box"), geometry.find("cylinder")
    if box is not None:
        x, y, z = floats(box.get("size"))
        return mass / 12.0 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])
    assert cyl is not None
    r, h = float(cyl.get("radius", "nan")), float(cyl.get("length", "nan"))
    side = mass / 12.0 * (3 * r * r + h * h)
    return np.array([side, side, mass * r * r / 2.0])


def test_total_mass_is_exactly_the_papers() -> None:
    masses = [float(m.get("value", "nan")) for m in tree().iter("mass")]
    assert len(masses) == 13
    assert abs(math.fsum(masses) - TOTAL_MASS) <= 1e-12
    assert abs(sum(masses) - TOTAL_MASS) <= 1e-12
    assert 6.0 <= float(get(links()["pelvis"], "inertial/mass", "value")) <= 8.0


def test_links_and_joints() -> None:
    names = list(links())
    assert names[0] == "pelvis"
    expected = {"pelvis"} | {f"{s}_{n}" for s in "lr" for n in LINKS_PER_LEG}
    assert set(names) == expected
    moving = [j for j in joints() if j.get("type") != "fixed"]
    assert [j.get("name") for j in moving] == BIPED12_JOINTS
    assert all(j.get("type") == "revolute" for j in moving)
    # depth-first file order: every joint's parent link is the root or an earlier child
    seen = {"pelvis"}
    for j in joints():
        assert get(j, "parent", "link") in seen
        seen.add(get(j, "child", "link"))
    for j in moving:
        _, kind = j.get("name", "").split("_", 1)
        assert tuple(floats(get(j, "axis", "xyz"))) == AXES[kind]
        limit = j.find("limit")
        assert limit is not None
        lower, upper = float(limit.get("lower", "nan")), float(limit.get("upper", "nan"))
        assert lower < upper
        assert float(limit.get("effort", "0")) > 0
        assert float(limit.get("velocity", "0")) > 0
        if kind == "knee":
            assert (lower, upper) == (0.0, 2.4)
        assert floats(get(j, "origin", "rpy")).tolist() == [0, 0, 0]


def test_left_and_right_are_mirror_images() -> None:
    by_name = {j.get("name"): j for j in joints()}
    mirror = np.array([1.0, -1.0, 1.0])
    for name in BIPED12_JOINTS[:6]:
        left, right = by_name[name], by_name["r_" + name[2:]]
        xyz_l = floats(get(left, "origin", "xyz"))
        xyz_r = floats(get(right, "origin", "xyz"))
        assert np.array_equal(xyz_r, xyz_l * mirror)
        lim_l, lim_r = left.find("limit"), right.find("limit")
        assert lim_l is not None
        assert lim_r is not None
        lo_l, hi_l = float(lim_l.get("lower", "nan")), float(lim_l.get("upper", "nan"))
        lo_r, hi_r = float(lim_r.get("lower", "nan")), float(lim_r.get("upper", "nan"))
        if name.endswith(("roll", "yaw")):  # mirrored about the sagittal plane
            assert (lo_r, hi_r) == (-hi_l, -lo_l)
        else:
            assert (lo_r, hi_r) == (lo_l, hi_l)
    hips = [floats(get(by_name[f"{s}_hip_yaw"], "origin", "xyz")) for s in "lr"]
    assert hips[0][1] - hips[1][1] == pytest.approx(0.12)


@pytest.mark.parametrize("name", [n for n in links() if not n.endswith("sole")])
def test_inertia_is_that_of_the_collision_primitive(name: str) -> None:
    link = links()[name]
    inertial, collision, visual = link.find("inertial"), link.find("collision"), link.find("visual")
    assert inertial is not None
    assert collision is not None
    assert visual is not None
    geometry, visual_geometry = collision.find("geometry"), visual.find("geometry")
    assert geometry is not None
    assert visual_geometry is not None
    assert ET.tostring(geometry) == ET.tostring(visual_geometry)
    for part in (collision, visual):
        for key in ("xyz", "rpy"):
            assert get(part, "origin", key) == get(inertial, "origin", key)
    mass = float(get(inertial, "mass", "value"))
    inertia = inertial.find("inertia")
    assert inertia is not None
    assert all(float(inertia.get(k, "nan")) == 0.0 for k in ("ixy", "ixz", "iyz"))
    diag = np.array([float(inertia.get(k, "nan")) for k in ("ixx", "iyy", "izz")])
    expected = primitive_inertia(mass, geometry)
    np.testing.assert_allclose(diag, expected, rtol=1e-10, atol=0)
    assert np.all(diag > 0)
    assert diag[0] < diag[1] + diag[2]
    assert diag[1] < diag[0] + diag[2]
    assert diag[2] < diag[0] + diag[1]


@pytest.mark.parametrize("side", ["l", "r"])
def test_sole_frames(side: str) -> None:
    sole = links()[f"{side}_sole"]
    assert list(sole) == []  # massless frame, no geometry
    joint = next(j for j in joints() if get(j, "child", "link") == f"{side}_sole")
    assert joint.get("type") == "fixed"
    assert get(joint, "parent", "link") == f"{side}_foot"
    foot = links()[f"{side}_foot"].find("collision")
    assert foot is not None
    centre = floats(get(foot, "origin", "xyz"))
    size = floats(get(foot, "geometry/box", "size"))
    assert size.tolist() == [0.14, 0.08, 0.02]
    bottom_centre = centre - np.array([0.0, 0.0, size[2] / 2])
    np.testing.assert_allclose(floats(get(joint, "origin", "xyz")), bottom_centre, atol=1e-15)
    assert floats(get(joint, "origin", "rpy")).tolist() == [0, 0, 0]


# -------------------------------------------------------------------------------- Pinocchio


def standing_q(model: Any, pin: Any) -> np.ndarray:
    q = pin.neutral(model)
    q[2] = PELVIS_HEIGHT
    for side in "lr":
        for joint, angle in (("hip_pitch", -BEND), ("knee", 2 * BEND), ("ankle_pitch", -BEND)):
            q[model.joints[model.getJointId(f"{side}_{joint}")].idx_q] = angle
    return q


def test_pinocchio_loads_it_and_the_standing_pose() -> None:
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(str(biped12_path()), pin.JointModelFreeFlyer())
    assert (model.nq, model.nv) == (19, 18)
    assert list(model.names[2:]) == BIPED12_JOINTS
    assert pin.computeTotalMass(model) == pytest.approx(TOTAL_MASS, abs=1e-12)
    data = model.createData()
    q = standing_q(model, pin)
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    for side, y in (("l", 0.06), ("r", -0.06)):
        sole = data.oMf[model.getFrameId(f"{side}_sole")]
        np.testing.assert_allclose(sole.translation, [0.0, y, 0.0], atol=1e-15)
        np.testing.assert_allclose(sole.rotation, np.eye(3), atol=1e-15)  # flat
    # the pattern generator's z_c = 0.30 m, with the COM over the feet
    assert com[2] == pytest.approx(0.3009, abs=5e-4)
    assert 0.0 < com[0] < 0.02
    assert abs(com[1]) < 1e-15
    # straight legs: the COM is 0.315 m up
    q[7:] = 0.0
    q[2] = 0.095 + 0.32 + 0.04
    assert pin.centerOfMass(model, data, q)[2] == pytest.approx(0.31508, abs=1e-5)


# -------------------------------------------------------------------------------- MuJoCo


def test_mujoco_loads_it() -> None:
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_path(str(biped12_path()))
    bodies = {model.body(i).name for i in range(model.nbody)}
    assert bodies == set(links()) | {"world"}  # the massless soles are kept (fusestatic="false")
    assert model.body_mass.sum() == pytest.approx(TOTAL_MASS, abs=1e-12)
    assert model.body_mass[model.body("l_sole").id] == 0.0
    assert [model.jnt(i).name for i in range(model.njnt)] == BIPED12_JOINTS
    assert model.ngeom == 13  # collision geometry only (the identical visuals are discarded)
    # collision shapes of non-adjacent links do not touch, straight or bent
    data = mujoco.MjData(model)
    for q in (np.zeros(12), np.array([0, 0, -BEND, 2 * BEND, -BEND, 0] * 2)):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        assert data.ncon == 0
    # URDF import welds the root to the world; a floating base is one free joint away
    spec = mujoco.MjSpec.from_file(str(biped12_path()))
    spec.body("pelvis").add_freejoint()
    floating = spec.compile()
    assert (floating.nq, floating.nv) == (19, 18)
    assert floating.body_mass.sum() == pytest.approx(TOTAL_MASS, abs=1e-12)


def test_mujoco_and_pinocchio_read_the_same_robot() -> None:
    """Same joint angles → same sole placements, COM and joint-space mass matrix (fixed base)."""
    mujoco = pytest.importorskip("mujoco")
    pin = pytest.importorskip("pinocchio")
    mj = mujoco.MjModel.from_xml_path(str(biped12_path()))
    md = mujoco.MjData(mj)
    pm = pin.buildModelFromUrdf(str(biped12_path()))
    pd = pm.createData()
    assert list(pm.names[1:]) == [mj.jnt(i).name for i in range(mj.njnt)]
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rng.uniform(pm.lowerPositionLimit, pm.upperPositionLimit)
        md.qpos[:] = q
        mujoco.mj_forward(mj, md)
        pin.framesForwardKinematics(pm, pd, q)
        for name in ("l_sole", "r_sole", "l_thigh", "r_shank"):
            b = mj.body(name).id
            placement = pd.oMf[pm.getFrameId(name)]
            np.testing.assert_allclose(md.xpos[b], placement.translation, atol=1e-12)
            np.testing.assert_allclose(md.xmat[b].reshape(3, 3), placement.rotation, atol=1e-12)
        # MuJoCo's COM counts the welded pelvis (its COM at the origin), Pinocchio's does not
        np.testing.assert_allclose(
            md.subtree_com[0], pin.centerOfMass(pm, pd, q) * 9.2 / TOTAL_MASS, atol=1e-12
        )
        full = np.zeros((mj.nv, mj.nv))
        if hasattr(md, "qM"):  # MuJoCo < 3.3
            mujoco.mj_fullM(mj, full, md.qM)
        else:
            mujoco.mj_fullM(mj, md, full)
        upper = pin.crba(pm, pd, q)
        np.testing.assert_allclose(full, np.triu(upper) + np.triu(upper, 1).T, atol=1e-12)


# ------------------------------------------------------------------------------- gzmp.robots


def test_the_packaged_robot() -> None:
    import gzmp

    path = gzmp.robots.urdf_path("biped12")
    assert path.name == "biped12.urdf"
    assert path.is_file()  # shipped in the wheel (pyproject's maturin include)
    assert ET.parse(path).getroot().get("name") == "biped12"
    assert not hasattr(gzmp, "models")  # gave way to gzmp.robots
    robot = gzmp.robots.biped12()
    floating = robot.model
    fixed = gzmp.Model.from_urdf(path, floating_base=False)
    assert floating.mass == pytest.approx(TOTAL_MASS, abs=1e-12)
    assert robot.mass == pytest.approx(TOTAL_MASS, abs=1e-12)
    assert fixed.mass == pytest.approx(TOTAL_MASS - 7.224, abs=1e-12)  # pelvis welded to the world
    assert floating.joint_names == fixed.joint_names == BIPED12_JOINTS
    assert (floating.nq, floating.nv, fixed.nq, fixed.nv) == (19, 18, 12, 12)
    assert "l_sole" in floating.frame_names
