"""examples/mujoco_walk.py: gzmp.Walker walking robots in MuJoCo. The conversion between
MuJoCo's state and gzmp's is checked against MuJoCo's own COM and momentum, the sole boxes
against gzmp's sole frames, the contact forces against the weight; then the walks themselves
(G1 and Talos, 6 steps of the general preview with the predicted momentum): no fall, the ZMP
measured from MuJoCo's contact forces within 6 mm RMS of the reference."""

from __future__ import annotations

import pathlib
import sys
import warnings

import numpy as np
import pytest

import gzmp

mujoco = pytest.importorskip("mujoco")
needs_robots = pytest.mark.skipif(
    gzmp.robots.example_robot_data() is None, reason="example-robot-data is not installed"
)

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
import mujoco_compare  # noqa: E402
import mujoco_walk  # noqa: E402

ZMP_RMS_BOUND = 6e-3  # [m] the bound


def robot_file(name: str) -> str:
    return str(ROOT / "examples" / f"{name}.toml")


@pytest.fixture(scope="module")
def g1() -> gzmp.config.Config:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.errors.ModelWarning)
        return mujoco_walk.configuration(robot_file("g1"))


@needs_robots
@pytest.mark.parametrize("name", ["g1", "talos"])
def test_the_state_conversion_gives_mujocos_com_and_momentum(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.errors.ModelWarning)  # Talos' point masses
        config = mujoco_walk.configuration(robot_file(name))
    robot = config.built_robot()
    model = robot.model
    s = mujoco_walk.scene(config)
    d = mujoco.MjData(s.model)
    rng = np.random.default_rng(7)
    q = robot.posture
    q[7:] += rng.normal(0.0, 0.3, model.nq - 7)
    quaternion = rng.normal(size=4)
    q[3:7] = quaternion / np.linalg.norm(quaternion)  # a base far from upright
    v = rng.normal(size=model.nv)
    mujoco_walk.set_state(s, d, q, v)
    q_back, v_back = mujoco_walk.state(s, d)
    np.testing.assert_allclose(q_back, q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(v_back, v, rtol=0, atol=1e-13)
    # MuJoCo's own COM and momentum of its state equal gzmp's of the converted state: the free
    # joint's velocities (linear in world, angular in the body frame) are read right
    mujoco.mj_subtreeVel(s.model, d)
    h = model.centroidal_momentum(q, v)
    assert s.model.body_subtreemass[0] == pytest.approx(robot.mass, rel=1e-12)
    np.testing.assert_allclose(d.subtree_com[0], model.center_of_mass(q), rtol=0, atol=1e-12)
    np.testing.assert_allclose(robot.mass * d.subtree_linvel[0], h[:3], rtol=0, atol=1e-11)
    np.testing.assert_allclose(d.subtree_angmom[0], h[3:], rtol=0, atol=1e-11)
    assert np.abs(h[3:]).max() > 1.0  # not a trivial zero
    # the sole boxes: bottom face on gzmp's sole frame, its axes the frame's
    for frame, geom in zip(robot.sole_frames, s.soles, strict=True):
        placement = model.frame_placement(q, frame)
        rot = d.geom_xmat[geom].reshape(3, 3)
        np.testing.assert_allclose(rot, placement[:3, :3], rtol=0, atol=1e-12)
        bottom = d.geom_xpos[geom] - rot[:, 2] * s.model.geom_size[geom][2]
        np.testing.assert_allclose(bottom, placement[:3, 3], rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            2 * s.model.geom_size[geom][:2], robot.sole_size, rtol=0, atol=1e-15
        )
    # actuators in joint_names order, on those joints, with the robot's armature
    joints = [s.model.joint(n).id for n in model.joint_names]
    np.testing.assert_array_equal(s.model.actuator_trnid[:, 0], joints)
    np.testing.assert_array_equal(s.model.dof_armature[s.qvel], model.armature)
    np.testing.assert_array_equal(s.model.actuator_ctrlrange[:, 1], model.effort_limits)


@needs_robots
def test_standing_the_soles_carry_the_weight_at_the_com(g1):
    """The ZMP measurement on a robot standing still (the walker holding the start of the plan
    for 0.2 s, while the COM has barely moved): the contact forces sum to m g and their CoP is
    under the COM."""
    walker = gzmp.Walker(g1)
    s = mujoco_walk.scene(g1)
    d = mujoco.MjData(s.model)
    q = walker.initial_configuration()
    mujoco_walk.set_state(s, d, q, np.zeros(walker.robot.model.nv))
    walker.start(q)
    for _ in range(200):
        d.ctrl[:] = walker.tick(*mujoco_walk.state(s, d))
        mujoco.mj_step(s.model, d)
    zmp = mujoco_walk.measured_zmp(s, d)
    f = np.zeros(6)
    normal = 0.0
    for i in range(d.ncon):
        mujoco.mj_contactForce(s.model, d, i, f)
        normal += f[0]
    assert d.ncon == 8  # four corners of each sole box
    assert normal == pytest.approx(walker.robot.mass * walker.robot.gravity, rel=2e-3)
    assert zmp is not None
    np.testing.assert_allclose(zmp, walker.output.com[:2], rtol=0, atol=2e-3)
    np.testing.assert_allclose(zmp, walker.pattern.zmp_ref, rtol=0, atol=2e-3)


@needs_robots
def test_no_contact_measures_no_zmp(g1):
    s = mujoco_walk.scene(g1)
    d = mujoco.MjData(s.model)
    q = g1.built_robot().posture
    q[2] = 1.5  # [m] the base; G1's legs are 0.7 m long: in the air
    mujoco_walk.set_state(s, d, q, np.zeros(s.model.nv))
    mujoco.mj_step(s.model, d)
    assert d.ncon == 0 and mujoco_walk.measured_zmp(s, d) is None


def check_walk(config: gzmp.config.Config) -> dict:
    walked = mujoco_walk.walk(config)
    assert walked["fell_at"] is None
    assert len(walked["t"]) == gzmp.Walker(config).n_steps  # to the end of the plan
    assert walked["zmp_error_rms_m"] < ZMP_RMS_BOUND
    assert np.isfinite(walked["zmp"][:, 0]).all()  # always in contact
    margin = mujoco_compare.support_margin(walked["plan"], walked["t"], walked["zmp"])
    assert margin > 0.0  # the measured ZMP never left the planned support polygon
    assert walked["com_error_rms_m"] < 1e-3
    return walked


def test_the_biped_walks_in_mujoco():
    """The packaged biped, one step: the quick tier's walk through the whole loop."""
    walked = check_walk(mujoco_walk.configuration(None, n_steps=1))
    assert walked["sink"].max() < 2e-3  # MuJoCo's soft contact: the soles sink ~1 mm


@needs_robots
@pytest.mark.slow
def test_g1_walks_in_mujoco(g1):
    check_walk(g1)


@needs_robots
@pytest.mark.slow
def test_talos_walks_in_mujoco():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.errors.ModelWarning)
        check_walk(mujoco_walk.configuration(robot_file("talos")))
