"""Footsteps to a target (gzmp.planning): the step limits hold for random targets, the walk
ends with the feet together at the target, lateral steps and turning on the spot, clear errors;
a replan of the walk (gzmp.Plan.replanned) keeps the past and the swing continuous."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from conftest import count_input, count_refused
from gzmp import Plan, config, robots
from gzmp.errors import InvalidArgumentError, ReplanError, UnreachableTargetError
from gzmp.footsteps import FootstepPlan
from gzmp.planning import (
    StepRegion,
    footholds_from,
    plan_to_target,
    soles_overlap,
    to_step,
)
from gzmp.robots import StepLimits

PAPER = FootstepPlan()
BIPED12 = robots.packaged("biped12")[0].step_limits.resolved(robots.biped12())


def _check_walk(plan: Plan, target, limits: StepLimits) -> None:
    """Every step inside the region, soles apart, sides alternating, feet together at the end."""
    s = plan.steps
    region = StepRegion.of(limits).for_walk(plan.stride)
    size = (plan.foot_length, plan.foot_width)
    assert np.all(s.side[1:] != s.side[:-1])
    for k in range(2, len(s)):
        support = np.array([*s.position[k - 1], s.yaw[k - 1]])
        landing = np.array([*s.position[k], s.yaw[k]])
        step = to_step(support, int(s.side[k]), landing)
        assert region.violation(*step, tol=1e-7) is None, (k, step)
        assert not soles_overlap(support, landing, size), k
    centre = 0.5 * (s.position[-1] + s.position[-2])
    assert centre == pytest.approx(np.asarray(target[:2]), abs=1e-6)
    assert s.yaw[-1] == pytest.approx(target[2], abs=1e-6)
    assert s.yaw[-2] == pytest.approx(target[2], abs=1e-6)
    assert np.hypot(*(s.position[-1] - s.position[-2])) == pytest.approx(
        min(max(plan.step_width, region.inward), region.outward), abs=1e-6
    )


def test_the_walk_to_the_issue_target_respects_biped12s_limits():
    target = (1.5, 0.5, math.pi / 2)
    plan = plan_to_target(PAPER, target, BIPED12)
    _check_walk(plan, target, BIPED12)
    assert 8 <= plan.n_steps <= 30
    assert plan.duration == pytest.approx(
        PAPER.start_duration + plan.n_steps * PAPER.step_duration + PAPER.end_duration
    )


def test_lateral_steps_and_turning_on_the_spot():
    side = plan_to_target(PAPER, (0.0, 0.3, 0.0), BIPED12)
    _check_walk(side, (0.0, 0.3, 0.0), BIPED12)
    assert np.abs(side.steps.position[:, 0]).max() < 1e-9  # no forward motion
    assert side.steps.side[2] == 1  # the left foot leads to the left
    turn = plan_to_target(PAPER, (0.0, 0.0, math.pi), BIPED12)
    _check_walk(turn, (0.0, 0.0, math.pi), BIPED12)
    centres = 0.5 * (turn.steps.position[1:] + turn.steps.position[:-1])
    assert np.abs(centres).max() < 0.06  # on the spot
    back = plan_to_target(PAPER, (-0.3, 0.0, 0.0), BIPED12)
    _check_walk(back, (-0.3, 0.0, 0.0), BIPED12)
    assert np.all(np.diff(back.steps.position[:, 0]) <= 1e-9)  # backwards, never turning round
    assert np.abs(back.steps.yaw).max() < 1e-9


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(
    x=0.0, y=0.125, yaw=0.0001971335397162065, forward=0.25, outward=0.125, turn=0.125, box=False
)
@given(
    x=st.floats(-1.0, 2.0),
    y=st.floats(-1.0, 1.0),
    yaw=st.floats(-math.pi, math.pi),
    forward=st.floats(0.05, 0.4),
    outward=st.floats(0.02, 0.2),
    turn=st.floats(0.1, 0.6),
    box=st.booleans(),
)
def test_random_targets_respect_random_limits(x, y, yaw, forward, outward, turn, box):
    count_input("plan_to_target")
    limits = StepLimits(
        forward=forward,
        backward=0.6 * forward,
        inward=0.09,
        width=0.12,
        outward=0.12 + outward,
        turn=turn,
        shape="box" if box else "ellipse",
    )
    try:
        plan = plan_to_target(PAPER, (x, y, yaw), limits, max_steps=400)
    except UnreachableTargetError:
        count_refused("plan_to_target")
        pytest.fail(f"an open floor target ({x}, {y}, {yaw}) was declared unreachable")
    _check_walk(plan, (x, y, yaw), limits)


def test_unreachable_targets_and_bad_limits_are_clear_errors():
    with pytest.raises(UnreachableTargetError, match="max_steps = 3"):
        plan_to_target(PAPER, (2.0, 0.0, 0.0), BIPED12, max_steps=3)
    with pytest.raises(UnreachableTargetError):  # a ValueError
        plan_to_target(PAPER, (1.0, 0.0, 0.0), BIPED12, max_steps=2)
    assert issubclass(UnreachableTargetError, ValueError)
    with pytest.raises(InvalidArgumentError, match="target"):
        plan_to_target(PAPER, (1.0, float("nan"), 0.0), BIPED12)
    with pytest.raises(InvalidArgumentError, match="unset"):
        plan_to_target(PAPER, (1.0, 0.0, 0.0), StepLimits())
    with pytest.raises(InvalidArgumentError, match=r"step_limits\.inward"):
        StepLimits(inward=0.3, outward=0.2)
    with pytest.raises(InvalidArgumentError, match=r"step_limits\.shape"):
        StepLimits(shape="circle")


def test_step_limits_are_robot_data():
    cfg = config.from_dict({"robot": {"step_limits": {"turn": 0.2}}})
    limits = cfg.step_limits()
    assert limits.turn == 0.2 and limits.forward == BIPED12.forward  # merged with biped12's
    assert config.from_dict(cfg.to_dict()).step_limits() == limits
    derived = StepLimits().resolved(robots.biped12())
    leg = robots.biped12().leg_length
    assert derived.forward == pytest.approx(robots.FORWARD_PER_LEG * leg, abs=1e-3)
    with pytest.raises(config.ConfigError, match="step_limits"):
        config.from_dict({"robot": {"step_limits": {"forward": "far"}}})


def test_a_target_in_the_configuration():
    cfg = config.from_dict({"plan": {"target": [1.5, 0.5, 1.5708], "stride": 0.12}})
    plan = cfg.planned()
    _check_walk(plan, (1.5, 0.5, 1.5708), cfg.step_limits())
    assert plan.stride == 0.12
    with pytest.raises(InvalidArgumentError, match="step limits"):
        cfg.plan.footsteps()  # the parametric walk is not the one to the target
    with pytest.raises(config.ConfigError, match=r"\[plan\] target"):
        config.from_dict({"plan": {"target": [1.0, 2.0]}})
    with pytest.raises(config.ConfigError, match="unreachable"):
        config.from_dict(
            {
                "robot": {"step_limits": {"forward": 0.001, "backward": 0.001}},
                "plan": {"target": [1.5, 0.0, 0.0]},
            }
        )
    with pytest.raises(config.ConfigError, match=r"replan\[1\].at"):
        config.from_dict(
            {
                "plan": {
                    "replan": [{"at": 3.0, "target": [1, 0, 0]}, {"at": 2.0, "target": [0, 0, 0]}]
                }
            }
        )


def test_a_replan_mid_swing_keeps_the_past_and_the_swing_continuous():
    plan = PAPER.plan()
    t = 2.4  # the left foot in the air (2.0 - 2.85 s)
    poses = footholds_from(plan, t, (0.6, 0.3, 0.4), BIPED12)
    new = plan.replanned(t, poses)
    assert new.retargets and new.retargets[0].footstep == 3
    np.testing.assert_array_equal(new.steps.position[:3], plan.steps.position[:3])
    dt = 0.001
    k = round(t / dt)
    old_f, new_f = plan.swing_trajectories(dt), new.swing_trajectories(dt)
    for side in ("left", "right"):
        a, b = old_f.foot(side), new_f.foot(side)
        for name in ("position", "velocity", "acceleration", "yaw", "yaw_rate"):
            np.testing.assert_allclose(getattr(b, name)[: k + 1], getattr(a, name)[: k + 1])
            # continuous across t: one step changes a value by O(dt), as before the replan
            jump = np.abs(np.diff(getattr(b, name)[k - 5 : k + 5], axis=0)).max()
            before = np.abs(np.diff(getattr(a, name)[k - 5 : k + 5], axis=0)).max()
            assert jump < 5 * before + 1e-3, (side, name, jump, before)
    left = new_f.left
    td = round(new.steps.time[3] / dt)
    assert left.position[td, :2] == pytest.approx(new.steps.position[3], abs=1e-12)
    assert np.abs(left.velocity[td - 1]).max() < 1e-3 and left.contact[td]
    zmp_old, zmp_new = plan.zmp_reference(0.005), new.zmp_reference(0.005)
    kg = round(t / 0.005)
    np.testing.assert_allclose(zmp_new[: kg + 1], zmp_old[: kg + 1])
    _check_walk(new, (0.6, 0.3, 0.4), BIPED12)
    # a retarget of the touchdown: continuous too, and landing at the new time
    sooner = plan.replanned(t, poses, touchdown=2.7)
    assert sooner.steps.time[3] == pytest.approx(2.7)
    f = sooner.swing_trajectories(dt).left
    old_jump = np.abs(np.diff(old_f.left.velocity[k - 3 : k + 3], axis=0)).max()
    assert np.abs(np.diff(f.velocity[k - 3 : k + 3], axis=0)).max() < 5 * old_jump
    assert f.position[round(2.7 / dt), 2] == pytest.approx(0.0, abs=1e-12)


def test_replans_into_the_past_or_of_bad_shape_are_clear_errors():
    plan = PAPER.plan()
    with pytest.raises(ReplanError, match="outside the plan"):
        plan.replanned(-0.1, np.zeros((0, 3)))
    with pytest.raises(ReplanError, match="alternate"):
        plan.replanned(1.2, [[0.1, 0.06, 0.0]], sides=[1])
    with pytest.raises(ReplanError, match="touchdown"):
        plan.replanned(2.4, [[0.3, 0.06, 0.0]], touchdown=5.0)
    with pytest.raises(ReplanError, match="needs a foothold"):
        plan.replanned(2.4, np.zeros((0, 3)))
    assert issubclass(ReplanError, ValueError)
