"""The viewer's parts without a browser: one loader for every form of a walk log, the robot's
looks from its URDF (STL, OBJ, COLLADA, primitives, collision fallback, colours), the
placements it sends, and the server from Python (``gzmp.view``)."""

from __future__ import annotations

import json
import pathlib
import socket
import subprocess
import sys
import urllib.request

import numpy as np
import pytest

import gzmp
from gzmp.errors import InvalidArgumentError
from gzmp.viewer import meshes, source

trimesh = pytest.importorskip("trimesh", reason="the viewer extra: pip install 'gzmp[viewer]'")


@pytest.fixture(scope="module")
def walk() -> gzmp.Walk:
    cfg = gzmp.config.from_dict(
        {"plan": {"n_steps": 2}, "walk": {"push": {"force": 6.0, "start": 1.6, "end": 1.8}}}
    )
    return gzmp.run(cfg)


_TYPED = ("walk_json", "config_json", "robot_json", "robot_urdf", "plan_json")


@pytest.fixture(scope="module")
def saved(walk: gzmp.Walk, tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    return walk.save(tmp_path_factory.mktemp("logs") / "walk.npz")


@pytest.fixture(scope="module")
def today_npz(saved: pathlib.Path) -> pathlib.Path:
    """A log as gzmp 0.1 wrote it: the channels, settings_json, footstep_*, fell_at."""
    with np.load(saved) as z:
        arrays = {k: z[k] for k in z.files if k not in _TYPED and k != "foot_target"}
    path = saved.with_name("today.npz")
    np.savez_compressed(path, **arrays)
    return path


def test_every_form_of_a_walk_reads_the_same(
    walk: gzmp.Walk, saved: pathlib.Path, today_npz: pathlib.Path, tmp_path: pathlib.Path
) -> None:
    with np.load(saved) as z:
        moved = {k: z[k] for k in z.files}
    robot = json.loads(str(moved["robot_json"]))
    robot["description"] = {**robot["description"], "urdf": str(tmp_path / "gone.urdf")}
    moved["robot_json"] = np.asarray(json.dumps(robot))
    np.savez_compressed(tmp_path / "moved.npz", **moved)  # the log replays without its URDF
    with np.load(today_npz) as z:
        mapping = {k: z[k] for k in z.files}
    forms = {
        "Walk": source.load(walk),
        "Walk.save": source.load(saved),
        "Walk.load": source.load(gzmp.Walk.load(saved)),
        "URDF file gone": source.load(tmp_path / "moved.npz"),
        "gzmp 0.1 npz": source.load(today_npz),
        "mapping": source.load(mapping),
    }
    ref = forms["Walk"]
    for name, rec in forms.items():
        assert len(rec) == len(walk), name
        for key in ("q", "zmp", "com", "foot_wrench", "contact"):
            np.testing.assert_array_equal(rec[key], walk[key], err_msg=f"{name}: {key}")
        assert rec.robot().model.nq == walk.q.shape[1], name
        np.testing.assert_allclose(rec.footholds.position, ref.footholds.position, err_msg=name)
        np.testing.assert_array_equal(rec.footholds.side, ref.footholds.side, err_msg=name)
        # the planned soles: the log's channel, or rebuilt from footholds + timing (gzmp 0.1)
        np.testing.assert_allclose(rec.foot_target(), walk.foot_target, atol=1e-6, err_msg=name)
        assert [p.start for p in rec.pushes()] == pytest.approx([1.6], abs=2e-3), name
    gone = forms["URDF file gone"]
    assert gone.urdf_text and pathlib.Path(gone.robot_config().urdf).exists()  # from the text


def test_the_measured_soles_follow_the_plan(walk: gzmp.Walk) -> None:
    """A physical check of the two sides the figures compare: the soles placed by the walk's
    forward kinematics are where the plan puts them, within millimetres, and the stance feet
    rest flat at z = 0 (contact penetration aside)."""
    rec = source.load(walk)
    err = rec.sole_centres() - rec.foot_target()
    assert np.abs(err[..., :3]).max() < 5e-3
    assert np.abs(err[..., 3]).max() < np.radians(2.0)
    stance = rec.stance()
    assert np.abs(rec.sole_centres()[..., 2][stance]).max() < 3e-3
    joints = rec.joint_positions()
    np.testing.assert_allclose(joints, walk.q[:, 7:], atol=1e-12)  # one coordinate each


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ({"q": np.zeros((3, 19))}, "needs 't'|no 't'"),
        ({"t": np.arange(3.0), "q": np.zeros((4, 19))}, "4 samples, t has 3"),
        ({"t": np.array([0.0, 0.0, 1.0]), "q": np.zeros((3, 19))}, "increasing"),
        (42, "expected a walk"),
    ],
)
def test_a_bad_log_is_refused_saying_what(bad: object, match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        source.load(bad)


def test_a_file_that_is_no_log_is_refused(tmp_path: pathlib.Path) -> None:
    with pytest.raises(InvalidArgumentError, match="no such walk log"):
        source.load(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(InvalidArgumentError, match="not a walk log"):
        source.load(junk)


def test_a_log_of_another_robot_is_refused(walk: gzmp.Walk) -> None:
    log = {**walk.channels, "q": walk.q[:, :10], "config_json": walk.config_dict}
    with pytest.raises(InvalidArgumentError, match="not of this robot"):
        source.load(log).robot()


def test_rpy_and_quaternions_match_scipy() -> None:
    from scipy.spatial.transform import Rotation

    from gzmp.viewer.app import quaternions_wxyz

    rng = np.random.default_rng(0)
    rpy = rng.uniform(-np.pi, np.pi, (50, 3))
    for a in rpy:
        np.testing.assert_allclose(
            meshes.rpy_matrix(a), Rotation.from_euler("xyz", a).as_matrix(), atol=1e-12
        )
    r = Rotation.from_euler("xyz", rpy)
    q = quaternions_wxyz(r.as_matrix())
    xyzw = r.as_quat()
    expected = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    sign = np.sign(np.sum(q * expected, axis=1))[:, None]  # q and -q are one rotation
    np.testing.assert_allclose(q, sign * expected, atol=1e-12)


def _urdf(tmp: pathlib.Path) -> str:
    box = trimesh.creation.box(extents=(0.1, 0.2, 0.3))
    box.export(tmp / "part.stl")
    trimesh.creation.icosphere(subdivisions=1).export(tmp / "part.obj")
    coloured = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    coloured.visual.face_colors = [200, 10, 10, 255]
    coloured.export(tmp / "part.dae")
    return f"""<robot name="r">
  <material name="blue"><color rgba="0 0 1 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 0.1" rpy="0 0 1.5708"/>
      <geometry><mesh filename="part.stl" scale="2 2 2"/></geometry>
      <material name="blue"/></visual>
    <visual><geometry><mesh filename="file://{tmp}/part.obj"/></geometry></visual>
  </link>
  <link name="a"><visual><geometry><box size="0.1 0.1 0.1"/></geometry>
    <material name="m"><color rgba="0 1 0 0.5"/></material></visual></link>
  <link name="b"><collision>
    <geometry><cylinder radius="0.05" length="0.2"/></geometry></collision></link>
  <link name="c"><visual><geometry><mesh filename="part.dae"/></geometry></visual>
    <collision><geometry><sphere radius="1"/></geometry></collision></link>
  <link name="d"><visual><geometry><mesh filename="gone.stl"/></geometry></visual></link>
  <link name="e"/>
</robot>"""


def test_link_shapes_read_visuals_collisions_and_colours(tmp_path: pathlib.Path) -> None:
    shapes = meshes.link_shapes(_urdf(tmp_path))
    assert set(shapes) == {"base", "a", "b", "c", "d"}  # "e" has nothing to draw
    base = shapes["base"]
    assert [s.kind for s in base] == ["mesh", "mesh"] and base[0].scale == (2.0, 2.0, 2.0)
    assert base[0].rgba == (0.0, 0.0, 1.0, 1.0)  # a named material of the robot
    np.testing.assert_allclose(base[0].origin[:3, 3], [0, 0, 0.1])
    assert shapes["a"][0].rgba == (0.0, 1.0, 0.0, 0.5)
    assert shapes["b"][0].collision and shapes["b"][0].kind == "cylinder"  # no visual
    assert not shapes["c"][0].collision  # visuals win over collisions
    with pytest.raises(InvalidArgumentError, match="not valid XML"):
        meshes.link_shapes("<robot>")
    with pytest.raises(InvalidArgumentError, match="origin xyz"):
        meshes.link_shapes(
            '<robot><link name="x"><visual><origin xyz="0 nan"/>'
            '<geometry><box size="1 1 1"/></geometry></visual></link></robot>'
        )


def test_link_scenes_place_scale_and_colour_their_meshes(tmp_path: pathlib.Path) -> None:
    shapes = meshes.link_shapes(_urdf(tmp_path))
    scene, problems = meshes.link_scene(shapes["base"], tmp_path, [])
    assert problems == []
    stl = next(g for n, g in scene.geometry.items() if n.startswith("0_"))
    node = next(n for n in scene.graph.nodes_geometry if scene.graph[n][1].startswith("0_"))
    placed = trimesh.transform_points(stl.vertices, scene.graph[node][0])
    # scaled 2x, turned 90° about z (x ↔ y extents), raised 0.1 m
    np.testing.assert_allclose(np.ptp(placed, axis=0), [0.4, 0.2, 0.6], atol=1e-3)
    np.testing.assert_allclose(placed.mean(axis=0), [0, 0, 0.1], atol=1e-9)
    np.testing.assert_array_equal(stl.visual.face_colors[0], [0, 0, 255, 255])  # URDF colour
    dae, problems = meshes.link_scene(shapes["c"], tmp_path, [])
    assert problems == []
    colours = np.concatenate([_colours(g) for g in dae.geometry.values()])
    assert np.all(np.abs(colours[:, :3].astype(int) - [200, 10, 10]).max(axis=1) <= 2)  # its own
    glb, problems = meshes.link_glb(shapes["d"], tmp_path, [])
    assert glb is None and "gone.stl" in problems[0]
    glb, _ = meshes.link_glb(shapes["a"], tmp_path, [])
    assert glb is not None and glb[:4] == b"glTF"


def _colours(geometry: object) -> np.ndarray:
    visual = geometry.visual  # type: ignore[attr-defined]
    if visual.kind == "texture":
        return np.atleast_2d(visual.material.to_color(np.zeros((1, 2))))
    return np.asarray(visual.face_colors)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("urdf", "extension", "links"),
    [
        ("talos_data/robots/talos_reduced.urdf", ".stl", 40),
        ("icub_description/robots/icub_reduced.urdf", ".dae", 25),
        ("romeo_description/urdf/romeo.urdf", ".dae", 30),
    ],
)
def test_real_robots_meshes_load(urdf: str, extension: str, links: int) -> None:
    """Talos' STL and iCub's and Romeo's COLLADA visuals, from example-robot-data."""
    pytest.importorskip("collada", reason="COLLADA needs pycollada (the viewer extra)")
    share = gzmp.robots.example_robot_data()
    if share is None:
        pytest.skip("pip install example-robot-data")
    path = share / "example-robot-data" / "robots" / urdf
    shapes = meshes.link_shapes(path.read_text())
    files = {s.filename.lower()[-4:] for v in shapes.values() for s in v if s.kind == "mesh"}
    assert extension in files
    drawn = 0
    for link_shapes in shapes.values():
        glb, problems = meshes.link_glb(link_shapes, path.parent, gzmp.robots.package_dirs())
        assert problems == []
        drawn += glb is not None
    assert drawn >= links


def test_view_from_python_serves_seeks_plays_and_stops(walk: gzmp.Walk) -> None:
    pytest.importorskip("viser", reason="the viewer extra: pip install 'gzmp[viewer]'")
    viewer = gzmp.view(walk, port=0, block=False, announce=False)
    try:
        assert viewer.wait_ready(60)
        port = int(viewer.url.rsplit(":", 1)[1])
        with urllib.request.urlopen(viewer.url, timeout=10) as r:
            assert b"<html" in r.read(2000).lower()
        assert viewer.time == 0.0
        viewer.seek(1.2345)
        assert viewer.time == pytest.approx(1.2345, abs=1e-3)
        viewer.play(speed=4.0)
        import time

        time.sleep(0.6)
        viewer.pause()
        assert viewer.time > 1.5 and not viewer.playing
        with pytest.raises(InvalidArgumentError, match="speed"):
            viewer.play(speed=-1.0)
    finally:
        viewer.stop()
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0


def test_view_without_viser_names_the_pip_command(
    today_npz: pathlib.Path, tmp_path: pathlib.Path
) -> None:
    blocker = tmp_path / "viser.py"
    blocker.write_text("raise ImportError('no viser here')\n")
    env = {"PYTHONPATH": str(tmp_path)}
    import os

    r = subprocess.run(
        [sys.executable, "-m", "gzmp", "view", str(today_npz)],
        capture_output=True, text=True, timeout=60, env={**os.environ, **env},
    )  # fmt: skip
    assert r.returncode != 0
    assert "pip install 'gzmp[viewer]'" in r.stderr
