"""Drawing the robot from Model kinematics, the walk animation, and the progress bar."""

from __future__ import annotations

import io
import pathlib

import numpy as np
import pytest
from PIL import Image

import gzmp
from gzmp import animation
from gzmp.errors import InvalidArgumentError
from gzmp.progress import ProgressBar, progress_default


@pytest.fixture(scope="module")
def robot() -> gzmp.Robot:
    return gzmp.robots.biped12()


@pytest.fixture(scope="module")
def model(robot: gzmp.Robot) -> gzmp.Model:
    return robot.model


@pytest.fixture(scope="module")
def short_walk() -> dict:
    log = gzmp.run(gzmp.experiments.configuration("general_predicted", n_steps=1))
    return log


def test_skeleton_links_are_rigid_over_random_configurations(
    robot: gzmp.Robot, model: gzmp.Model
) -> None:
    qs = np.array([model.random_configuration(seed) for seed in range(20)])
    skel = animation.skeleton(robot, qs)
    n_bodies = len(model.body_names)
    assert skel.points.shape == (20, n_bodies + 2, 3)  # + the two sole frames
    assert skel.segments.shape == (n_bodies - 1 + 2, 2)
    lengths = np.linalg.norm(
        skel.points[:, skel.segments[:, 0]] - skel.points[:, skel.segments[:, 1]], axis=2
    )
    np.testing.assert_allclose(lengths, lengths[:1].repeat(20, axis=0), atol=1e-12)
    assert set(skel.sides.tolist()) == {1, -1}  # both legs coloured by side


def test_sole_rectangles_match_the_frame_placement(model: gzmp.Model) -> None:
    q = model.random_configuration(seed=3)
    wide = gzmp.Robot(model, left_foot="l_sole", right_foot="r_sole", sole_size=(0.2, 0.1))
    skel = animation.skeleton(wide, q)
    placement = model.frame_placement(q, "l_sole")
    corners = skel.soles[0, 0]
    np.testing.assert_allclose(corners.mean(axis=0), placement[:3, 3], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(corners[0] - corners[1]), 0.1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(corners[1] - corners[2]), 0.2, atol=1e-12)
    with pytest.raises(InvalidArgumentError, match='no link or frame "toe"'):
        gzmp.Robot(model, left_foot="toe", right_foot="r_sole", sole_size=(0.2, 0.1))


def test_plot_robot_writes_a_png(
    robot: gzmp.Robot, model: gzmp.Model, tmp_path: pathlib.Path
) -> None:
    path = animation.plot_robot(robot, model.neutral(), tmp_path / "robot.png")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_animation_has_one_frame_per_period(
    robot: gzmp.Robot, short_walk: dict, tmp_path: pathlib.Path
) -> None:
    calls: list[tuple[int, int]] = []
    path = animation.animate_walk(
        robot,
        short_walk,
        tmp_path / "w.gif",
        fps=5.0,
        progress=lambda done, total: calls.append((done, total)),
    )
    n = len(short_walk["t"])
    expected = len(range(0, n, round(1.0 / (5.0 * 1e-3))))
    with Image.open(path) as gif:
        assert gif.n_frames == expected and gif.size[0] >= 1000
    assert calls[-1] == (expected, expected)


def test_side_and_front_views_turn_with_the_robot(robot: gzmp.Robot, model: gzmp.Model) -> None:
    """The same posture, turned by 0.7 rad and moved: the same picture in the robot's side
    and front views (they follow its heading), a rotated one in the top view."""
    q = np.array(robot.posture, dtype=float)
    turned = q.copy()
    yaw = 0.7
    turned[:3] += [1.5, -0.4, 0.0]
    turned[3:7] = [0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]
    skel = animation.skeleton(robot, np.stack([q, turned]))
    headings = animation._headings(np.stack([q, turned]))
    np.testing.assert_allclose(headings, [0.0, yaw], atol=1e-12)
    for view in ("side", "front"):
        a = animation.project(skel.points[0], view, q[:3], headings[0])
        b = animation.project(skel.points[1], view, turned[:3], headings[1])
        np.testing.assert_allclose(a, b, atol=1e-12)
    top = animation.project(skel.points[1], "top") - turned[:2]
    c, s = np.cos(yaw), np.sin(yaw)
    expected = (animation.project(skel.points[0], "top") - q[:2]) @ np.array([[c, s], [-s, c]])
    np.testing.assert_allclose(top, expected, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"path": "w.mp4"}, r"\.gif"), ({"fps": 0.0}, "fps"), ({"speed": -1.0}, "speed")],
)
def test_animation_refuses_bad_arguments(
    robot: gzmp.Robot, short_walk: dict, tmp_path: pathlib.Path, kwargs: dict, match: str
) -> None:
    path = tmp_path / kwargs.pop("path", "w.gif")
    with pytest.raises(InvalidArgumentError, match=match):
        animation.animate_walk(robot, short_walk, path, **kwargs)


def test_animation_refuses_a_one_sample_log(
    robot: gzmp.Robot, model: gzmp.Model, tmp_path: pathlib.Path
) -> None:
    log = {"t": np.zeros(1), "q": model.neutral()[None]}
    with pytest.raises(InvalidArgumentError, match="at least 2"):
        animation.animate_walk(robot, log, tmp_path / "w.gif")


def test_progress_bar_draws_only_when_enabled(monkeypatch: pytest.MonkeyPatch) -> None:
    shown = io.StringIO()
    bar = ProgressBar("job", enabled=True, stream=shown)
    bar.update(1, 4)
    bar.update(4, 4)
    bar.close()
    text = shown.getvalue()
    assert "job [" in text and "100%" in text and text.endswith("\n")
    hidden = io.StringIO()
    bar = ProgressBar("job", enabled=False, stream=hidden)
    bar.update(4, 4)
    bar.close()
    assert hidden.getvalue() == ""
    assert not progress_default(io.StringIO())  # not a terminal: off by default
    monkeypatch.setenv("GZMP_NO_PROGRESS", "1")

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    assert not progress_default(Tty())
    monkeypatch.setenv("GZMP_NO_PROGRESS", "0")
    assert progress_default(Tty())
