"""Regression tests for hostile inputs found by an adversarial review: each once crashed,
hung, panicked or returned garbage; each must now raise a gzmp error quickly."""

from __future__ import annotations

import numpy as np
import pytest

import gzmp

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass

BOX_LINK = (
    '<link name="a"><inertial><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>{collision}</link>'
)


def robot(collision: str = "") -> str:
    return f'<robot name="r">{BOX_LINK.format(collision=collision)}</robot>'


def test_deep_xml_is_refused_before_parsing() -> None:
    text = '<robot name="r"><link name="a"/>' + "<a>" * 30000 + "</a>" * 30000 + "</robot>"
    with pytest.raises(gzmp.InvalidModelError, match="deep"):
        gzmp.Model.from_urdf_string(text)


def test_special_files_are_refused() -> None:
    with pytest.raises(gzmp.InvalidModelError, match="regular file"):
        gzmp.Model.from_urdf("/dev/zero")


@pytest.mark.parametrize(
    ("collision", "fragment"),
    [
        (
            '<collision><geometry><cylinder radius="-1" length="-1"/></geometry></collision>',
            "sizes",
        ),
        ('<collision><geometry><box size="nan 1 1"/></geometry></collision>', "sizes"),
        (
            '<collision><origin rpy="inf 0 0"/>'
            '<geometry><box size="1 1 1"/></geometry></collision>',
            "origin",
        ),
    ],
)
def test_bad_collision_geometry_is_refused_at_load(collision: str, fragment: str) -> None:
    with pytest.raises(gzmp.InvalidModelError, match=fragment):
        gzmp.Model.from_urdf_string(robot(collision))


def test_simulator_refuses_runaway_runs_and_periods() -> None:
    sim = gzmp.Simulator(gzmp.robots.biped12().model)
    with pytest.raises(gzmp.InvalidArgumentError, match="at most"):
        sim.run(lambda t, q, v: np.zeros(12), 1e9)
    with pytest.raises(gzmp.InvalidArgumentError, match="period"):
        sim.set_random_disturbance(period=1e-15)
    with pytest.raises(gzmp.InvalidArgumentError, match="twice"):
        gzmp.Simulator(gzmp.robots.biped12().model, feet=["l_foot", "l_foot"])
    with pytest.raises(gzmp.InvalidArgumentError, match=r"shape \(12,\)"):
        sim.run(lambda t, q, v: np.zeros((12, 1)), 0.01)


def test_generator_queue_survives_huge_counts() -> None:
    g = gzmp.Generator("table_cart")
    g.push(np.zeros((5, 2)))
    g.step()
    g.truncate(2**64 - 1)
    assert g.pending == 4 and g.queued_zmp_ref.shape == (4, 2)
    with pytest.raises(gzmp.InvalidArgumentError, match="too large"):
        g.truncate(2**70)
    with pytest.raises(gzmp.InvalidArgumentError, match="preview_steps"):
        gzmp.Generator(dt=1e-300, mass=M)


def test_model_results_that_overflow_are_refused() -> None:
    m = gzmp.robots.biped12().model
    q = m.neutral()
    with pytest.raises(gzmp.InvalidArgumentError, match="non-finite"):
        m.rnea(q, np.full(m.nv, 1e200), np.zeros(m.nv))
    with pytest.raises(gzmp.InvalidArgumentError, match="writeable"):
        out = np.empty(m.nv)
        out.setflags(write=False)
        m.gravity(q, out=out)
    massless = gzmp.Model.from_urdf_string(
        '<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
        '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    with pytest.raises(gzmp.InvalidArgumentError, match="massless"):
        massless.com_jacobian(massless.neutral())


def test_zero_dof_batches_and_huge_limits() -> None:
    fixed = gzmp.Model.from_urdf_string(robot(), floating_base=False)
    assert fixed.crba(np.zeros((5000, 0))).shape == (5000, 0, 0)
    wide = gzmp.Model.from_urdf_string(
        '<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
        '<joint name="j" type="prismatic"><parent link="a"/><child link="b"/>'
        '<axis xyz="1 0 0"/><limit lower="-1e308" upper="1e308" effort="1" velocity="1"/>'
        "</joint></robot>",
        floating_base=False,
    )
    assert np.isfinite(wide.random_configuration(3)).all()


def test_prediction_needs_vertical_gravity() -> None:
    m = gzmp.Model.from_urdf(gzmp.robots.urdf_path("biped12"), gravity=[0.0, 0.0, 0.0])
    robot = gzmp.Robot(m, left_foot="l_sole", right_foot="r_sole", sole_size=(0.14, 0.08))
    plan = gzmp.FootstepPlan()
    feet = plan.swing_trajectories(0.005)
    com = np.column_stack([np.zeros((5, 2)), np.full(5, 0.27)])
    with pytest.raises(gzmp.InvalidArgumentError, match="gravity"):
        gzmp.predict_momentum(
            robot, com, feet.left.position[:5], feet.left.yaw[:5], feet.right.position[:5],
            feet.right.yaw[:5], 0.005,
        )  # fmt: skip
