"""The legs' angular momentum predicted from the plan, and its iteration with the generator."""

from __future__ import annotations

import numpy as np
import pytest

import gzmp
from gzmp.prediction import plan_with_predicted_momentum

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass

DT = 0.005
Z_C = 0.27  # biped12's legs (0.16 + 0.16 m) reach the paper's 0.15 m strides at this height


@pytest.fixture(scope="module")
def robot() -> gzmp.Robot:
    return gzmp.robots.biped12()


@pytest.fixture(scope="module")
def model(robot: gzmp.Robot) -> gzmp.Model:
    return robot.model


@pytest.fixture(scope="module")
def walk() -> tuple[gzmp.FootstepPlan, np.ndarray, object]:
    plan = gzmp.FootstepPlan()
    pattern = gzmp.Generator("general", dt=DT, com_height=Z_C, mass=M).run(plan.zmp_reference(DT))
    com = np.column_stack([pattern.com, np.full(len(pattern), Z_C)])
    return plan, com, plan.swing_trajectories(DT)


@pytest.fixture(scope="module")
def prediction(robot: gzmp.Robot, walk: tuple) -> dict:
    _, com, feet = walk
    return gzmp.predict_momentum(
        robot, com, feet.left.position, feet.left.yaw, feet.right.position, feet.right.yaw, DT
    )


def yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_solved_configurations_meet_every_task(
    model: gzmp.Model, walk: tuple, prediction: dict
) -> None:
    _, com, feet = walk
    q = prediction["q"]
    assert prediction["max_residual"] < 1e-9
    for k in range(0, len(q), 97):
        for frame, foot in (("l_sole", feet.left), ("r_sole", feet.right)):
            x = model.frame_placement(q[k], frame)
            np.testing.assert_allclose(x[:3, 3], foot.position[k], atol=1e-9)
            np.testing.assert_allclose(x[:3, :3], yaw_matrix(foot.yaw[k]), atol=1e-9)
        np.testing.assert_allclose(model.center_of_mass(q[k]), com[k], atol=1e-9)
        pelvis = model.frame_placement(q[k], "pelvis")
        np.testing.assert_allclose(pelvis[:3, :3], np.eye(3), atol=1e-9)
    lower, upper = model.lower_limits, model.upper_limits
    assert np.all(q[:, 7:] >= lower - 1e-9) and np.all(q[:, 7:] <= upper + 1e-9)


def test_velocity_and_momentum_are_consistent(model: gzmp.Model, prediction: dict) -> None:
    q, v, h = prediction["q"], prediction["v"], prediction["h"]
    np.testing.assert_allclose(model.centroidal_momentum(q, v), h, atol=1e-12)
    # v is the central difference of q on the manifold.
    k = 500
    mid = model.difference(q[k - 1], q[k + 1]) / (2 * DT)
    np.testing.assert_allclose(v[k], mid, atol=1e-12)
    np.testing.assert_array_equal(prediction["ham"], h[:, 3:5])
    rate = (h[k + 1, 3:5] - h[k - 1, 3:5]) / (2 * DT)
    np.testing.assert_allclose(prediction["ham_rate"][k], rate, atol=1e-12)
    # d = S Ḣ / (M g), S = [[0, -1], [1, 0]]
    hr = prediction["ham_rate"]
    expected = np.column_stack([-hr[:, 1], hr[:, 0]]) / (model.mass * 9.81)
    np.testing.assert_allclose(prediction["zmp_offset"], expected, atol=1e-15)


def test_the_legs_carry_the_momentum_the_cart_model_ignores(prediction: dict) -> None:
    """walking.md: swinging legs carry HAM of order 0.5 kg·m²/s, worth centimetres of ZMP."""
    ham = np.abs(prediction["ham"]).max(axis=0)
    offset = np.abs(prediction["zmp_offset"]).max(axis=0)
    assert 0.1 < ham.max() < 2.0, ham
    assert 0.005 < offset.max() < 0.05, offset


def test_iterating_with_the_generator_settles(robot: gzmp.Robot) -> None:
    gen = gzmp.Generator("general", dt=DT, com_height=Z_C, mass=M)
    result = plan_with_predicted_momentum(robot, gen, gzmp.FootstepPlan(), tolerance=1e-4)
    assert 2 <= result.passes <= 8, result.passes
    assert result.changes[-1] < 1e-4
    assert all(b < a for a, b in zip(result.changes, result.changes[1:], strict=False))
    # The pattern tracks p_d with p = C X + d, d the predicted leg momentum.
    p = result.pattern
    np.testing.assert_array_equal(p.zmp_offset, result.zmp_offset)
    assert np.abs(p.zmp - p.zmp_ref).max() < 0.01


def test_an_unreachable_plan_is_refused_naming_the_sample(robot: gzmp.Robot, walk: tuple) -> None:
    _, com, feet = walk
    high = com.copy()
    high[:, 2] = 0.31  # straight legs reach 0.315 m standing, not in mid-stride
    with pytest.raises(
        gzmp.InvalidArgumentError, match=r"not reachable at t = [\d.]+ s \(sample \d+"
    ):
        gzmp.predict_momentum(
            robot, high, feet.left.position, feet.left.yaw, feet.right.position, feet.right.yaw, DT
        )


def test_bad_arguments(robot: gzmp.Robot, model: gzmp.Model, walk: tuple) -> None:
    _, com, feet = walk
    args = (feet.left.position, feet.left.yaw, feet.right.position, feet.right.yaw)
    with pytest.raises(gzmp.InvalidArgumentError, match="left_position"):
        gzmp.predict_momentum(robot, com, feet.left.position[:-1], *args[1:], DT)
    with pytest.raises(gzmp.InvalidArgumentError, match="com"):
        gzmp.predict_momentum(robot, com[:, :2], *args, DT)
    with pytest.raises(gzmp.InvalidArgumentError, match="frame"):
        gzmp.Robot(model, left_foot="nose", right_foot="r_sole", sole_size=(0.14, 0.08))
    with pytest.raises(gzmp.InvalidArgumentError, match="dt"):
        gzmp.predict_momentum(robot, com, *args, -1.0)
    fixed = gzmp.Model.from_urdf(gzmp.robots.urdf_path("biped12"), floating_base=False)
    with pytest.raises(gzmp.InvalidArgumentError, match="floating"):
        gzmp.Robot(fixed, left_foot="l_sole", right_foot="r_sole", sole_size=(0.14, 0.08))


def test_the_passes_on_several_threads_give_the_same_prediction_bit_for_bit(
    robot: gzmp.Robot,
) -> None:
    """The solves of a pass after the first are independent (each sample from its own last
    solution): split over threads they give the same numbers; a bad thread count is refused."""
    plan = gzmp.FootstepPlan()
    zmp_ref, feet = plan.zmp_reference(DT), plan.swing_trajectories(DT)
    known = {}
    for threads in (1, 2, 3):
        gen = gzmp.Generator("general", dt=DT, com_height=Z_C, mass=M)
        walker = gzmp.Walker.from_arrays(
            robot, gen, zmp_ref, feet.left, feet.right, Z_C, dt=DT,
            settings={"predicted": True, "prediction_threads": threads},
        )  # fmt: skip
        assert walker.prediction["passes"] >= 2
        known[threads] = walker.known_momentum
    for threads in (2, 3):
        for key in known[1]:
            np.testing.assert_array_equal(known[threads][key], known[1][key], err_msg=key)
    gen = gzmp.Generator("general", dt=DT, com_height=Z_C, mass=M)
    for bad in (-1, 1.5, "two"):
        with pytest.raises(gzmp.InvalidArgumentError, match="prediction_threads"):
            gzmp.Walker.from_arrays(
                robot, gen, zmp_ref, feet.left, feet.right, Z_C, dt=DT,
                settings={"predicted": True, "prediction_threads": bad},
            )  # fmt: skip
    with pytest.raises(ValueError, match="prediction_threads"):
        gzmp.config.from_dict({"walk": {"prediction_threads": -2}})
