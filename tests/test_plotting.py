"""Plotting: every figure is written as a non-empty PNG from fake trajectory objects."""

from __future__ import annotations

import pathlib
from types import SimpleNamespace

import numpy as np
import pytest

import gzmp
from gzmp import plotting
from gzmp.footsteps import FootstepPlan, paper_walk
from gzmp.plotting import plot_footprints, plot_general_pattern, plot_table_cart_pattern

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
DT = 0.005


def fake_trajectory(plan: FootstepPlan, model: str) -> SimpleNamespace:
    """A trajectory-like object: the plan's ZMP reference, a smoothed COM, small errors."""
    zmp_ref = plan.zmp_reference(DT)
    n = zmp_ref.shape[0]
    time = np.arange(n) * DT
    kernel = np.ones(101) / 101
    padded = np.pad(zmp_ref, ((50, 50), (0, 0)), mode="edge")
    com = np.column_stack([np.convolve(padded[:, j], kernel, mode="valid") for j in range(2)])
    wobble = np.column_stack((np.sin(3 * time), np.cos(2 * time)))
    general = model == "general"
    return SimpleNamespace(
        time=time,
        com=com,
        com_vel=np.gradient(com, DT, axis=0),
        com_acc=np.zeros((n, 2)),
        ham=0.1 * wobble if general else np.zeros((n, 2)),
        ham_rate=0.3 * wobble if general else np.zeros((n, 2)),
        zmp=zmp_ref + 2e-3 * wobble,
        zmp_ref=zmp_ref,
        model=model,
    )


def assert_png(path: pathlib.Path) -> None:
    assert path.is_file()
    data = path.read_bytes()
    assert data.startswith(PNG_MAGIC)
    assert len(data) > 5_000


def test_table_cart_pattern(tmp_path: pathlib.Path) -> None:
    out = plot_table_cart_pattern(fake_trajectory(paper_walk(), "table_cart"), tmp_path / "f2.png")
    assert out == tmp_path / "f2.png"
    assert_png(out)


def test_general_pattern(tmp_path: pathlib.Path) -> None:
    traj = fake_trajectory(paper_walk(), "general")
    out = plot_general_pattern(traj, str(tmp_path / "f3.png"), title="lambda_H = 10")
    assert isinstance(out, pathlib.Path)
    assert_png(out)


def test_general_pattern_without_ham_rate(tmp_path: pathlib.Path) -> None:
    traj = fake_trajectory(paper_walk(), "general")
    del traj.ham_rate
    assert_png(plot_general_pattern(traj, tmp_path / "f3b.png"))


def test_footprints(tmp_path: pathlib.Path) -> None:
    plan = FootstepPlan(turn=0.15)
    out = plot_footprints(plan, fake_trajectory(plan, "general"), tmp_path / "sub" / "f6.png")
    assert_png(out)


def test_footprints_without_trajectory(tmp_path: pathlib.Path) -> None:
    assert_png(plot_footprints(paper_walk(), None, tmp_path / "plan.png"))


def test_mapping_of_plain_arrays_is_accepted(tmp_path: pathlib.Path) -> None:
    traj = vars(fake_trajectory(paper_walk(), "table_cart"))
    assert_png(plot_table_cart_pattern(traj, tmp_path / "dict.png"))


def test_bad_shapes_raise(tmp_path: pathlib.Path) -> None:
    traj = fake_trajectory(paper_walk(), "table_cart")
    traj.zmp = traj.zmp[:-1]
    with pytest.raises(ValueError, match="zmp"):
        plot_table_cart_pattern(traj, tmp_path / "bad.png")
    del traj.com
    with pytest.raises(ValueError, match="com"):
        plot_footprints(paper_walk(), traj, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


# -- the figures of one walk (gzmp.walk_figures) ---------------------------------------------


@pytest.fixture(scope="module")
def pushed_walk() -> object:
    import gzmp

    cfg = gzmp.config.from_dict(
        {
            "plan": {"n_steps": 2, "turn": 0.2},
            "walk": {"push": {"force": 6.0, "start": 1.6, "end": 1.8}},
        }
    )
    return gzmp.run(cfg)


@pytest.mark.parametrize("figure", ["overview", "contacts", "joints", "swing", "walk"])
def test_walk_figures_are_readable_pngs(
    pushed_walk: gzmp.Walk, tmp_path: pathlib.Path, figure: str
) -> None:
    from PIL import Image

    from gzmp import scenario

    [path] = scenario.write_figures(pushed_walk, tmp_path, "w", [figure])
    assert_png(path)
    with Image.open(path) as im:
        assert im.size[0] >= 1000  # text at 10 pt stays >= 12 px at these sizes


def test_push_spans_merge_a_disturbance_into_one_stretch() -> None:
    t = np.arange(0.0, 1.0, 0.001)
    f = np.zeros((len(t), 3))
    f[100:200:2, 0] = 5.0  # flickering, as a random disturbance resampled every 2 ms
    f[600:650, 1] = -3.0
    assert plotting.push_spans(t, f) == [(0.1, pytest.approx(0.199)), (0.6, pytest.approx(0.65))]
    assert plotting.push_spans(t, np.zeros_like(f)) == []


def test_limit_usage_is_zero_mid_range_and_one_at_the_limits() -> None:
    from gzmp.walk_figures import limit_usage

    lower, upper = np.array([-1.0, 0.0, -np.inf]), np.array([1.0, 2.0, np.inf])
    values = np.array([[0.0, 1.0, 5.0], [1.0, 0.0, 0.0], [-1.5, 2.0, 0.0]])
    usage = limit_usage(values, lower, upper)
    np.testing.assert_allclose(usage[:, :2], [[0, 0], [1, -1], [-1.5, 1]])
    assert np.isnan(usage[:, 2]).all()  # no limits: no usage


def test_the_cop_in_sole_coordinates_matches_the_frame_by_hand(pushed_walk: gzmp.Walk) -> None:
    """The contacts figure's CoP: the world CoP brought into the sole frame, checked at one
    sample against Model.frame_placement directly; it lies inside the sole while loaded."""
    from gzmp.viewer import load
    from gzmp.walk_figures import _sole_frame_cop

    rec = load(pushed_walk)
    local = _sole_frame_cop(rec)
    robot = rec.robot()
    k = len(rec) // 2
    for j, frame in enumerate(robot.sole_frames):
        if not rec.stance()[k, j]:
            continue
        m = robot.model.frame_placement(pushed_walk.q[k], frame)
        by_hand = m[:3, :3].T @ (pushed_walk.foot_cop[k, j] - m[:3, 3])
        np.testing.assert_allclose(local[k, j], by_hand[:2], atol=1e-12)
    length, width = robot.sole_size
    ok = np.isfinite(local).all(axis=2)
    assert np.all(np.abs(local[ok][:, 0]) <= length / 2 + 1e-4)  # at most on its edge
    assert np.all(np.abs(local[ok][:, 1]) <= width / 2 + 1e-4)
