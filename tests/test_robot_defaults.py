"""Defaults from the robot and diagnostics that point at the fix (issue 23).

* SRDF reference configurations and rotor parameters read as Pinocchio reads them (cross-checked
  on the SRDFs of example-robot-data), and found the way robot packages lay them out.
* The walking frame from the soles: iCub (root_link x backward) loads as it is; soles whose x
  axis points backward are refused naming ``sole_forward``, which fixes them.
* A robot without a posture is crouched; the sole box comes from the feet's collision geometry.
* A refused plan names the time, the step, the feet's phases, the binding joint (its role, which
  limit and its value) and a setting to try; following it makes the plan reachable — for an
  ankle-, a hip-roll- and a knee-limited biped12 and a stride too long; the walk's reach check
  words it as the prediction does.
"""

from __future__ import annotations

import hashlib
import math
import pathlib
import re
import warnings
from typing import Any

import numpy as np
import pytest

import gzmp
from gzmp import config, robots
from gzmp.errors import ConfigError, InvalidArgumentError

SHARE = robots.example_robot_data()
needs_erd = pytest.mark.skipif(SHARE is None, reason="example-robot-data is not installed")
ERD = (SHARE / "example-robot-data" / "robots") if SHARE is not None else pathlib.Path()
BIPED = robots.urdf_path("biped12").read_text()

TALOS = "talos_data/robots/talos_reduced.urdf"
ICUB = "icub_description/robots/icub.urdf"
ROMEO = "romeo_description/urdf/romeo_small.urdf"
G1 = "g1_description/urdf/g1_29dof_rev_1_0.urdf"
SRDFS = {
    TALOS: "talos_data/srdf/talos.srdf",
    ICUB: "icub_description/srdf/icub.srdf",
    ROMEO: "romeo_description/srdf/romeo_small.srdf",
}


def model_of(urdf: str) -> gzmp.Model:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        return gzmp.Model.from_urdf(ERD / urdf, package_dirs=[SHARE])


def own(urdf: str, **fields: Any) -> robots.RobotConfig:
    return robots.RobotConfig(urdf=f"package://example-robot-data/robots/{urdf}", **fields)


def built(description: robots.RobotConfig) -> gzmp.Robot:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        return description.build()


# --------------------------------------------------------------------------------- the SRDF


@needs_erd
@pytest.mark.parametrize("urdf", list(SRDFS))
def test_reference_configurations_as_pinocchio_reads_them(urdf: str) -> None:
    pin = pytest.importorskip("pinocchio")
    srdf = ERD / SRDFS[urdf]
    ours = model_of(urdf).read_srdf(srdf)
    pm = pin.buildModelFromUrdf(str(ERD / urdf), pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(pm, str(srdf), False)
    theirs = {e.key(): np.array(e.data()) for e in pm.referenceConfigurations}
    assert set(ours["configurations"]) == set(theirs) and "half_sitting" in theirs
    model = model_of(urdf)
    index = {n: 7 + i for i, n in enumerate(model.joint_names)}  # all one-DoF joints here
    for name, q_pin in theirs.items():
        q = ours["configurations"][name]
        assert q.shape == (model.nq,)
        for j in range(2, pm.njoints):
            k = pm.joints[j].idx_q
            assert q[index[pm.names[j]]] == pytest.approx(q_pin[k], abs=1e-15), pm.names[j]
        np.testing.assert_allclose(q[:3], q_pin[:3])
        quat = q_pin[3:7] / np.linalg.norm(q_pin[3:7])  # Pinocchio keeps it as written
        np.testing.assert_allclose(q[3:7], quat, atol=1e-15)


@needs_erd
def test_rotor_parameters_as_pinocchio_reads_them() -> None:
    pin = pytest.importorskip("pinocchio")
    srdf = ERD / SRDFS[TALOS]
    armature = model_of(TALOS).read_srdf(srdf)["armature"]
    pm = pin.buildModelFromUrdf(str(ERD / TALOS), pin.JointModelFreeFlyer())
    assert pin.loadRotorParameters(pm, str(srdf), False)
    expected = {
        pm.names[j]: pm.rotorInertia[pm.joints[j].idx_v]
        * pm.rotorGearRatio[pm.joints[j].idx_v] ** 2
        for j in range(2, pm.njoints)
        if pm.rotorInertia[pm.joints[j].idx_v] > 0
    }
    assert armature == pytest.approx(expected) and len(armature) >= 20
    assert np.allclose(list(armature.values()), 0.1)


@needs_erd
def test_the_srdf_is_found_where_robot_packages_keep_it(tmp_path: pathlib.Path) -> None:
    assert robots.find_srdf(ERD / TALOS, "talos").name == "talos.srdf"  # by the robot's name
    assert robots.find_srdf(ERD / TALOS).name == "talos.srdf"  # talos_reduced → talos
    assert robots.find_srdf(ERD / ICUB).name == "icub.srdf"  # ../srdf/ beside robots/
    assert robots.find_srdf(ERD / ROMEO).name == "romeo_small.srdf"  # beside urdf/, by stem
    assert robots.find_srdf(ERD / G1) is None
    (tmp_path / "urdf").mkdir()
    (tmp_path / "srdf").mkdir()
    (tmp_path / "srdf" / "walker.srdf").write_text("<robot name='walker'/>")
    assert robots.find_srdf(tmp_path / "urdf" / "walker_v2_fixed.urdf").name == "walker.srdf"


@needs_erd
def test_the_posture_is_the_srdfs_half_sitting_and_its_rotors_the_armature() -> None:
    robot = built(own(TALOS, left_foot="left_sole_link", right_foot="right_sole_link"))
    assert robot.posture_source == "reference"
    half = model_of(TALOS).read_srdf(ERD / SRDFS[TALOS])["configurations"]["half_sitting"]
    np.testing.assert_allclose(robot.posture[7:], half[7:])  # the root is the walking frame's
    assert robot.nominal_com_height == pytest.approx(0.877, abs=1e-3)
    assert robot.com_height == robot.nominal_com_height  # within 0.06 leg of straight
    armature = dict(zip(robot.model.joint_names, robot.model.armature, strict=True))
    rotors = model_of(TALOS).read_srdf(ERD / SRDFS[TALOS])["armature"]
    assert {j: armature[j] for j in rotors} == pytest.approx(rotors)
    # given joint values win over the reference; no SRDF at all: srdf = ""
    bent = built(
        own(TALOS, left_foot="left_sole_link", right_foot="right_sole_link",
            posture={"arm_left_4_joint": -1.0})
    )  # fmt: skip
    assert bent.posture_source == "given"
    assert bent.posture[7 + bent.model.joint_names.index("arm_left_4_joint")] == -1.0
    none = built(own(TALOS, left_foot="left_sole_link", right_foot="right_sole_link", srdf=""))
    assert none.posture_source == "crouch" and np.all(none.model.armature == 0.0)
    with pytest.raises(InvalidArgumentError, match=r"reference 'standing' is not .*half_sitting"):
        built(
            own(TALOS, left_foot="left_sole_link", right_foot="right_sole_link",
                srdf=str(ERD / SRDFS[TALOS]), reference="standing")
        )  # fmt: skip


# ------------------------------------------------------------------------- the walking frame


def yaw_of(quaternion: np.ndarray) -> float:
    x, y, z, w = quaternion
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@needs_erd
def test_forward_follows_from_the_soles_whatever_the_base_links_axes() -> None:
    robot = built(own(ICUB, left_foot="l_sole", right_foot="r_sole", sole_size=(0.12, 0.06)))
    # iCub's root_link has x backward: the root is turned by π, the soles point along +x
    assert abs(abs(yaw_of(robot.posture[3:7])) - math.pi) < 1e-4
    q = robot.posture
    axes = [robot.model.frame_placement(q, f)[:3, :3] for f in robot.sole_frames]
    np.testing.assert_allclose(axes[0][:, 0] + axes[1][:, 0], [2.0, 0.0, 0.0], atol=1e-3)
    for x in axes:  # each toes out by 0.7° in the half-sitting posture, flat
        np.testing.assert_allclose(x[:, 0], [1.0, 0.0, 0.0], atol=0.02)
        np.testing.assert_allclose(x[:, 2], [0.0, 0.0, 1.0], atol=1e-3)
    left, right = (robot.model.frame_placement(q, f)[1, 3] for f in robot.sole_frames)
    assert left - right == pytest.approx(robot.step_width) and robot.step_width > 0.1


def turned_soles(tmp_path: pathlib.Path) -> pathlib.Path:
    """biped12 with its sole frames turned by π about z (x backward)."""
    text = re.sub(
        r'(<joint name="[lr]_sole_joint" type="fixed">.*?<origin xyz="[^"]*") rpy="0 0 0"',
        r'\1 rpy="0 0 3.141592653589793"',
        BIPED,
        flags=re.S,
    )
    assert text.count("3.141592653589793") == 2
    path = tmp_path / "biped12_backward_soles.urdf"
    path.write_text(text)
    return path


def test_soles_whose_x_is_not_forward_are_refused_naming_sole_forward(
    tmp_path: pathlib.Path,
) -> None:
    path = turned_soles(tmp_path)
    packaged, _ = robots.packaged("biped12")
    description = dict(packaged.to_dict(), urdf=str(path))
    description.pop("step_limits")
    with pytest.raises(ConfigError, match=r"not to the left .* set sole_forward"):
        config.from_dict({"robot": description})
    fixed = config.from_dict({"robot": {**description, "sole_forward": "-x"}}).built_robot()
    reference = robots.biped12()
    assert fixed.step_width == pytest.approx(reference.step_width)
    assert fixed.nominal_com_height == pytest.approx(reference.nominal_com_height)
    np.testing.assert_allclose(fixed.posture[3:7], reference.posture[3:7], atol=1e-12)
    with pytest.raises(ConfigError, match="sole_forward"):
        config.from_dict({"robot": {**description, "sole_forward": "z"}})


# -------------------------------------------------------------- crouch and sole from geometry


@needs_erd
def test_a_robot_without_a_posture_is_crouched_within_its_limits() -> None:
    robot = built(own(G1, left_foot="left_ankle_roll_link", right_foot="right_ankle_roll_link"))
    assert robot.posture_source == "crouch"
    assert robot.com_height == pytest.approx(
        robot.straight_com_height - 0.06 * robot.leg_length, abs=1e-6
    )
    assert robot.nominal_com_height == pytest.approx(robot.com_height, abs=1e-6)
    q = robot.posture[7:]
    model = robot.model
    assert np.all(q >= model.lower_limits - 1e-9) and np.all(q <= model.upper_limits + 1e-9)
    knees = [model.joint_names.index(f"{s}_knee_joint") for s in ("left", "right")]
    assert np.all(q[knees] > 0.2)  # bent
    for frame in robot.sole_frames:  # flat, level with each other
        np.testing.assert_allclose(
            model.frame_placement(robot.posture, frame)[:3, 2], [0, 0, 1], atol=1e-8
        )
    assert any("crouched" in n for n in robot.notes)


@needs_erd
def test_the_sole_box_comes_from_the_feet_collision_geometry() -> None:
    g1 = built(own(G1, left_foot="left_ankle_roll_link", right_foot="right_ankle_roll_link"))
    # four spheres of 5 mm radius, centres x ∈ [-0.05, 0.12], y ±0.03, z = -0.03
    assert g1.sole_size == pytest.approx((0.17, 0.06), abs=1e-9)
    for offset in g1.sole_offset:
        assert offset == pytest.approx([0.035, 0.0, -0.035], abs=1e-9)
    talos = built(own(TALOS, left_foot="left_sole_link", right_foot="right_sole_link"))
    assert talos.sole_size == pytest.approx(
        (0.208, 0.124), abs=2e-3
    )  # the box variant's 0.21, 0.13
    assert talos.sole_offset[0][2] == pytest.approx(0.0, abs=1e-3)  # bottom face on the frame


def test_no_sole_size_and_no_foot_geometry_is_refused_naming_sole_size(
    tmp_path: pathlib.Path,
) -> None:
    bare = tmp_path / "biped12_bare.urdf"
    bare.write_text(re.sub(r"<collision>.*?</collision>", "", BIPED, flags=re.S))
    description = {"urdf": str(bare), "left_foot": "l_sole", "right_foot": "r_sole"}
    with pytest.raises(ConfigError, match=r"sole_size is not given .* give sole_size"):
        config.from_dict({"robot": description})
    boxes = {**description, "urdf": str(robots.urdf_path("biped12"))}
    derived = config.from_dict({"robot": boxes}).built_robot()
    assert derived.sole_size == pytest.approx((0.14, 0.08))  # its box feet, under the frames
    for offset in derived.sole_offset:
        assert offset == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


@needs_erd
def test_the_default_plan_is_checked_against_the_legs() -> None:
    robot = built(own(G1, left_foot="left_ankle_roll_link", right_foot="right_ankle_roll_link"))
    gait = robot.default_gait()
    assert set(gait) == {"stride", "step_width", "swing_height"}
    assert gait["stride"] == pytest.approx(math.floor(25 * robot.leg_length) / 100)  # 0.25 leg
    plan = config.from_dict(
        {
            "robot": own(
                G1, left_foot="left_ankle_roll_link", right_foot="right_ankle_roll_link"
            ).to_dict()
        }
    ).plan
    assert (plan.stride, plan.step_width, plan.swing_height) == (
        gait["stride"], gait["step_width"], gait["swing_height"]
    )  # fmt: skip
    # iCub's half-sitting stands 0.21 m wide: its hip roll cannot carry the COM over a foot
    # there, the default step width is narrower
    icub = built(own(ICUB, left_foot="l_sole", right_foot="r_sole", sole_size=(0.12, 0.06)))
    assert icub.default_gait()["step_width"] < icub.step_width - 0.02


# ---------------------------------------------------------------------------- diagnostics

PLAN = {"n_steps": 3, "stride": 0.15, "step_width": 0.12, "swing_height": 0.03}


def limited(tmp_path: pathlib.Path, limits: dict[str, tuple[float, float]]) -> pathlib.Path:
    """biped12 with joint limits changed (a file per variant: loads are cached by path)."""
    text = BIPED
    for joint, (lo, hi) in limits.items():
        text = re.sub(
            rf'(<joint name="{joint}".*?<limit lower=")[^"]*(" upper=")[^"]*',
            rf"\g<1>{lo}\g<2>{hi}",
            text,
            count=1,
            flags=re.S,
        )
    digest = hashlib.sha1(text.encode()).hexdigest()[:10]
    path = tmp_path / f"biped12_{digest}.urdf"
    path.write_text(text)
    return path


def walk_of(urdf: pathlib.Path, plan: dict[str, Any], generator: dict[str, Any]) -> config.Config:
    description = robots.packaged("biped12")[0].to_dict()
    description.pop("step_limits")
    return config.from_dict(
        {"robot": {**description, "urdf": str(urdf)}, "plan": {**PLAN, **plan},
         "generator": generator}
    )  # fmt: skip


def refusal(cfg: config.Config) -> str | None:
    """The prediction's first pass (the stance kinematics along the plan): its refusal."""
    gen = cfg.generator.build()
    plan = cfg.planned()
    zmp = plan.zmp_reference(gen.dt)
    com = np.column_stack([gen.run(zmp).com, np.full(len(zmp), gen.com_height)])
    feet = plan.swing_trajectories(gen.dt)
    try:
        gzmp.predict_momentum(
            cfg.built_robot(), com, feet.left.position, feet.left.yaw, feet.right.position,
            feet.right.yaw, gen.dt,
        )  # fmt: skip
    except InvalidArgumentError as e:
        return str(e)
    return None


HINT = re.compile(r"try \[(plan|generator)\] (\w+) = ([\d.]+) \(now ([\d.]+) (m|s)\)")
LIMITED = {
    "ankle pitch": ({"l_ankle_pitch": (-0.8, 1.0), "r_ankle_pitch": (-0.8, 1.0)}, {}),
    "hip roll": ({"l_hip_roll": (-0.25, 0.25), "r_hip_roll": (-0.25, 0.25)}, {}),
    "knee": ({"l_knee": (0.0, 1.4), "r_knee": (0.0, 1.4)}, {}),
    "leg length": ({}, {"stride": 0.2}),
}
FITS = {  # the settings that relieve each constraint (issue 23)
    "ankle pitch": {"stride", "swing_height", "com_height"},
    "hip roll": {"step_width", "single_support", "stride"},
    "knee": {"com_height", "swing_height", "stride"},
    "leg length": {"com_height", "stride", "step_width"},
}


@pytest.mark.parametrize("constraint", list(LIMITED))
def test_a_refusal_names_the_binding_constraint_and_a_hint_that_works(
    constraint: str, tmp_path: pathlib.Path
) -> None:
    limits, plan = LIMITED[constraint]
    urdf = limited(tmp_path, limits) if limits else robots.urdf_path("biped12")
    assert refusal(walk_of(robots.urdf_path("biped12"), {}, {})) is None  # the paper's walk
    message = refusal(walk_of(urdf, plan, {}))
    assert message is not None
    assert re.search(r"not reachable at t = \d+\.\d{3} s \(sample \d+, (step \d+|before)", message)
    assert re.search(r"(left|right) foot (standing|swinging)|both feet standing", message)
    if constraint == "leg length":
        assert "no joint limit binds: the soles and the COM are beyond the legs' length" in message
    else:
        joint = next(j for j in limits if j in message)
        lo, hi = limits[joint]
        side = re.search(rf'the (left|right) {constraint} joint "{joint}" \((standing|swinging) '
                         rf'leg\) is at its (lower|upper) limit (-?[\d.]+)', message)  # fmt: skip
        assert side is not None, message
        assert float(side.group(4)) == pytest.approx(lo if side.group(3) == "lower" else hi)
    hint = HINT.search(message)
    assert hint is not None, message
    table, key, value, now = hint.group(1), hint.group(2), float(hint.group(3)), hint.group(4)
    assert key in FITS[constraint], message
    assert float(now) > 0 and value != float(now)
    followed = {key: value}
    fixed = walk_of(urdf, {**plan, **followed} if table == "plan" else plan,
                    followed if table == "generator" else {})  # fmt: skip
    assert refusal(fixed) is None, f"{message}\n-> followed: {refusal(fixed)}"


def test_the_reach_check_words_it_as_the_prediction(tmp_path: pathlib.Path) -> None:
    limits, plan = LIMITED["ankle pitch"]
    cfg = walk_of(limited(tmp_path, limits), plan, {}).with_overrides({"walk.predicted": False})
    with pytest.raises(InvalidArgumentError) as info:
        gzmp.run(cfg)
    message = str(info.value)
    predicted = refusal(cfg)
    assert predicted is not None
    cause = re.compile(
        r'the (left|right) ankle pitch joint "\w+" \((standing|swinging) leg\) is at its lower '
        r"limit -0\.800"
    )
    assert cause.search(message) and cause.search(predicted)
    assert HINT.search(message) and HINT.search(predicted)
    # the same wording: the sentence up to the residual's numbers
    head = re.compile(r"the plan is not reachable at t = [\d.]+ s \(sample \d+, [^)]*\): .*? leave")
    assert head.search(message) and head.search(predicted)
