"""Footstep plans: timing, ZMP reference, support polygons, swing trajectories, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from gzmp.footsteps import FootstepPlan, paper_walk

DT = 0.005

PLANS = {
    "paper": FootstepPlan(),
    "left_first": FootstepPlan(first_swing="left", n_steps=4),
    "turning": FootstepPlan(turn=math.radians(10.0), n_steps=9),
    "turning_right": FootstepPlan(turn=-0.2, stride=0.1, n_steps=6),
    "backwards": FootstepPlan(stride=-0.1, n_steps=3),
    "in_place": FootstepPlan(stride=0.0, n_steps=3),
    "one_step": FootstepPlan(n_steps=1),
    "short_start": FootstepPlan(start_duration=0.1, end_duration=0.05, n_steps=3),
}


def inside_convex(point: NDArray[np.float64], poly: NDArray[np.float64], tol: float) -> bool:
    """Point-in-convex-polygon for counter-clockwise vertices (boundary included)."""
    edge = np.roll(poly, -1, axis=0) - poly
    rel = point - poly
    cross = edge[:, 0] * rel[:, 1] - edge[:, 1] * rel[:, 0]
    return bool(np.all(cross >= -tol))


def polygon_area(poly: NDArray[np.float64]) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def test_paper_walk_is_the_default() -> None:
    plan = paper_walk()
    assert plan == FootstepPlan()
    assert (plan.n_steps, plan.stride, plan.single_support, plan.double_support) == (
        9,
        0.15,
        0.85,
        0.15,
    )


def test_default_duration_and_sample_counts() -> None:
    plan = paper_walk()
    assert plan.duration == pytest.approx(11.0)
    assert plan.samples(DT) == 2200
    assert plan.samples(0.01) == 1100
    assert plan.zmp_reference(DT).shape == (2200, 2)
    assert plan.phases(DT).shape == (2200,)
    t = plan.sample_times(DT)
    assert t.shape == (2200,) and t[0] == 0.0 and t[-1] == pytest.approx(11.0 - DT)
    feet = plan.swing_trajectories(DT)
    assert feet.time.shape == (2200,)
    for foot in (feet.left, feet.right):
        assert foot.position.shape == foot.velocity.shape == foot.acceleration.shape
        assert foot.position.shape == (2200, 3) and foot.yaw.shape == (2200,)


def test_phase_counts() -> None:
    plan = paper_walk()
    phases = plan.phases(DT)
    assert set(phases.tolist()) == {"double", "left", "right"}
    single = round(plan.single_support / DT)
    # right foot swings first: steps 1, 3, 5, 7, 9 are left-support
    assert np.count_nonzero(phases == "left") == 5 * single
    assert np.count_nonzero(phases == "right") == 4 * single
    assert phases[0] == "double" and phases[-1] == "double"
    assert phases[round(plan.start_duration / DT)] == "left"


@pytest.mark.parametrize("name", sorted(PLANS))
def test_zmp_reference_inside_support_polygon(name: str) -> None:
    plan = PLANS[name]
    zmp = plan.zmp_reference(DT)
    for t, p in zip(plan.sample_times(DT), zmp, strict=True):
        assert inside_convex(p, plan.support_polygon(float(t)), 1e-12), (t, p)


@pytest.mark.parametrize("name", sorted(PLANS))
def test_zmp_reference_starts_and_ends_between_feet_and_is_continuous(
    name: str,
) -> None:
    plan = PLANS[name]
    steps = plan.footsteps()
    zmp = plan.zmp_reference(DT)
    np.testing.assert_allclose(zmp[0], steps.position[:2].mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(zmp[-1], steps.position[-2:].mean(axis=0), atol=1e-12)
    # every move is linear between consecutive footholds over at least min(ds, start) seconds
    hop = float(np.max(np.linalg.norm(np.diff(steps.position, axis=0), axis=1)))
    shortest_move = min(plan.double_support, plan.start_duration)
    jumps = np.linalg.norm(np.diff(zmp, axis=0), axis=1)
    assert jumps.max() <= hop * DT / shortest_move * (1 + 1e-9)


def test_zmp_reference_sits_on_the_support_foot_in_single_support() -> None:
    plan = paper_walk()
    steps = plan.footsteps()
    zmp = plan.zmp_reference(DT)
    t = plan.sample_times(DT)
    for k in range(2, len(steps)):
        swing = (t >= steps.liftoff[k] - 1e-9) & (t < steps.time[k] - 1e-9)
        assert np.count_nonzero(swing) == round(plan.single_support / DT)
        np.testing.assert_allclose(zmp[swing], np.broadcast_to(steps.position[k - 1], (170, 2)))


@pytest.mark.parametrize("name", sorted(PLANS))
def test_feet_alternate_sides(name: str) -> None:
    plan = PLANS[name]
    steps = plan.footsteps()
    assert len(steps) == plan.n_steps + 2
    assert np.all(steps.side[1:] == -steps.side[:-1])
    assert steps.side[2] == (1 if plan.first_swing == "left" else -1)
    for k in range(1, len(steps)):
        c, s = math.cos(steps.yaw[k - 1]), math.sin(steps.yaw[k - 1])
        rel = steps.position[k] - steps.position[k - 1]
        lateral = -s * rel[0] + c * rel[1]  # in the previous foot's frame; left is +
        assert np.sign(lateral) == steps.side[k]


def test_straight_walk_geometry_and_timing() -> None:
    plan = paper_walk()
    steps = plan.footsteps()
    np.testing.assert_allclose(steps.position[2:, 0], plan.stride * np.arange(1, 10))
    np.testing.assert_allclose(np.abs(steps.position[:, 1]), plan.step_width / 2)
    np.testing.assert_allclose(steps.yaw, 0.0)
    np.testing.assert_allclose(steps.time[:2], 0.0)
    np.testing.assert_allclose(steps.time[2:], 1.85 + np.arange(9))
    np.testing.assert_allclose(steps.liftoff[2:], 1.0 + np.arange(9))


@pytest.mark.parametrize("turn", [math.radians(10.0), -0.3])
def test_turning_walk_turns_by_n_steps_times_turn(turn: float) -> None:
    plan = FootstepPlan(turn=turn, n_steps=9)
    steps = plan.footsteps()
    assert steps.yaw[-1] == pytest.approx(9 * turn)
    np.testing.assert_allclose(np.diff(steps.yaw[1:]), turn)
    # the centre line (midpoint of the two feet of a step's pose pair) advances one stride a step
    normal = np.column_stack((-np.sin(steps.yaw), np.cos(steps.yaw)))
    centre = steps.position - (0.5 * plan.step_width * steps.side)[:, None] * normal
    np.testing.assert_allclose(np.linalg.norm(np.diff(centre[1:], axis=0), axis=1), plan.stride)
    # it curves towards the turn
    assert np.sign(centre[-1, 1]) == np.sign(turn)


def test_support_polygon_shapes() -> None:
    plan = paper_walk()
    single = plan.support_polygon(1.5)
    assert single.shape == (4, 2)
    assert polygon_area(single) == pytest.approx(plan.foot_length * plan.foot_width)
    double = plan.support_polygon(0.5)
    assert polygon_area(double) == pytest.approx(
        plan.foot_length * (plan.step_width + plan.foot_width)
    )
    # after the first touchdown, the feet are one stride apart
    stagger = plan.support_polygon(1.9)
    assert polygon_area(stagger) > 2 * plan.foot_length * plan.foot_width
    # before the start and after the end: the initial and final stances
    np.testing.assert_allclose(plan.support_polygon(-1.0), double)
    assert polygon_area(plan.support_polygon(100.0)) == pytest.approx(polygon_area(stagger))


@pytest.mark.parametrize("name", ["paper", "turning", "left_first"])
def test_swing_trajectories(name: str) -> None:
    plan = PLANS[name]
    steps = plan.footsteps()
    feet = plan.swing_trajectories(DT)
    t = feet.time
    phases = plan.phases(DT)
    for label, code, foot in (("left", 1, feet.left), ("right", -1, feet.right)):
        other = "right" if label == "left" else "left"
        np.testing.assert_array_equal(foot.contact, phases != other)
        # on the ground: stationary, z = 0
        for arr in (foot.velocity, foot.acceleration):
            np.testing.assert_array_equal(arr[foot.contact], 0.0)
        np.testing.assert_array_equal(foot.position[foot.contact, 2], 0.0)
        np.testing.assert_array_equal(foot.yaw_rate[foot.contact], 0.0)
        # velocity and acceleration are the derivatives of position (central differences)
        np.testing.assert_allclose(
            np.gradient(foot.position, DT, axis=0)[1:-1], foot.velocity[1:-1], atol=2e-3
        )
        np.testing.assert_allclose(
            np.gradient(foot.velocity, DT, axis=0)[1:-1],
            foot.acceleration[1:-1],
            atol=5e-2,
        )
        np.testing.assert_allclose(np.gradient(foot.yaw, DT)[1:-1], foot.yaw_rate[1:-1], atol=2e-3)
        for k in np.flatnonzero(steps.side == code):
            if k < 2:
                continue
            lift = round(steps.liftoff[k] / DT)
            land = round(steps.time[k] / DT)
            swing = slice(lift, land)
            assert not foot.contact[swing].any() and foot.contact[land]
            # starts and ends at rest, at the old and new footholds
            np.testing.assert_allclose(foot.position[lift, :2], steps.position[k - 2], atol=1e-12)
            np.testing.assert_allclose(foot.position[land, :2], steps.position[k], atol=1e-12)
            assert foot.yaw[land] == pytest.approx(steps.yaw[k])
            np.testing.assert_allclose(foot.velocity[lift], 0.0, atol=1e-12)
            np.testing.assert_allclose(foot.acceleration[lift], 0.0, atol=1e-12)
            np.testing.assert_allclose(foot.velocity[land - 1], 0.0, atol=2e-3)
            # the apex
            z = foot.position[swing, 2]
            assert z.max() == pytest.approx(plan.swing_height, rel=1e-9)
            assert np.argmax(z) == round(0.5 * plan.single_support / DT)
            # the other foot supports and does not move
            other_foot = feet.right if label == "left" else feet.left
            np.testing.assert_allclose(
                other_foot.position[swing, :2],
                np.broadcast_to(steps.position[k - 1], (land - lift, 2)),
            )
            assert np.all(other_foot.contact[swing])
    assert t[-1] < plan.duration


def test_swing_keeps_zero_rate_at_touchdown_exactly() -> None:
    plan = FootstepPlan(n_steps=2, single_support=0.8, double_support=0.2)
    feet = plan.swing_trajectories(0.01)
    land = round(plan.footsteps().time[2] / 0.01)
    np.testing.assert_allclose(feet.right.velocity[land - 1 : land + 1, 2], 0.0, atol=1e-2)
    np.testing.assert_array_equal(feet.right.velocity[land], 0.0)


INVALID = [
    ("n_steps", 0),
    ("n_steps", 2.0),
    ("n_steps", True),
    ("stride", math.nan),
    ("stride", math.inf),
    ("stride", "0.1"),
    ("step_width", 0.0),
    ("step_width", 0.05),  # narrower than the sole: the feet would overlap
    ("single_support", 0.0),
    ("single_support", -0.85),
    ("double_support", 0.0),
    ("double_support", math.nan),
    ("start_duration", 0.0),
    ("end_duration", -1.0),
    ("turn", math.nan),
    ("turn", 2.0),
    ("first_swing", "both"),
    ("swing_height", 0.0),
    ("foot_length", -0.1),
    ("foot_width", math.inf),
]


@pytest.mark.parametrize(("field", "value"), INVALID)
def test_invalid_field_raises_value_error_naming_it(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        FootstepPlan(**{field: value})  # type: ignore[arg-type]


def test_error_message_names_value() -> None:
    with pytest.raises(ValueError, match="stride must be finite, got nan"):
        FootstepPlan(stride=math.nan)


@pytest.mark.parametrize("dt", [0.0, -0.005, math.nan, math.inf, 0.2])
def test_invalid_dt(dt: float) -> None:
    plan = paper_walk()
    for method in (
        plan.samples,
        plan.zmp_reference,
        plan.phases,
        plan.swing_trajectories,
    ):
        with pytest.raises(ValueError, match="dt"):
            method(dt)


def test_numpy_scalars_are_accepted_and_normalised() -> None:
    plan = FootstepPlan(n_steps=np.int64(3), stride=np.float64(0.2))  # type: ignore[arg-type]
    assert type(plan.n_steps) is int and type(plan.stride) is float
    assert plan.samples(DT) == round((2.0 + 3.0) / DT)


@pytest.mark.parametrize("turn", [0.0, 0.3, -0.2])
def test_support_polygons_at_once_equal_one_at_a_time(turn: float) -> None:
    plan = FootstepPlan(n_steps=4, turn=turn, stride=0.1)
    t = np.arange(-0.5, plan.duration + 0.5, 0.003)
    table, index = plan.support_polygons(t)
    assert table.shape[1:] == (8, 2) and index.shape == t.shape
    assert len(table) <= 2 * plan.n_steps + 3  # one polygon per phase, not per sample
    for k in range(len(t)):
        ref = plan.support_polygon(float(t[k]))
        np.testing.assert_array_equal(table[index[k], : len(ref)], ref)
        assert np.isnan(table[index[k], len(ref) :]).all()
