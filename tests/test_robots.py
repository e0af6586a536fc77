"""The robot as data: descriptions round-trip through TOML, defaults follow the robot, mistakes
are refused before simulating (naming the frame, sample or joint), the same walk from Python
and from the CLI, and real humanoids (Talos, G1 from example-robot-data) walking full-body."""

from __future__ import annotations

import pathlib
import subprocess
import sys
import warnings

import numpy as np
import pytest

import gzmp
from gzmp import config, experiments, robots
from gzmp.errors import ConfigError, ConfigWarning, InvalidArgumentError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

tomli_w = pytest.importorskip("tomli_w")

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
HUMANOIDS = ["talos", "g1"]
# fails when example-robot-data is missing (skips with GZMP_ALLOW_MISSING_ROBOTS=1)
needs_erd = pytest.mark.usefixtures("example_robot_data_required")


def humanoid(name: str) -> config.Config:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)  # the URDFs' point masses
        return config.load(EXAMPLES / f"{name}.toml")


def test_biped12_is_one_packaged_robot_among_others() -> None:
    assert "biped12" in robots.names()
    robot = robots.biped12()
    assert robot.sole_frames == ("l_sole", "r_sole") and robot.base == "pelvis"
    assert robot.step_width == pytest.approx(0.12) and robot.com_height == 0.27
    # the plan and the generator take their robot-dependent values from the description
    cfg = config.from_dict({})
    assert cfg.generator.mass == robot.mass and cfg.generator.gravity == robot.gravity
    assert (cfg.plan.foot_length, cfg.plan.foot_width) == robot.sole_size


@pytest.mark.parametrize("name", ["biped12", *HUMANOIDS])
def test_a_description_round_trips_through_toml(name: str, tmp_path: pathlib.Path) -> None:
    if name in HUMANOIDS:
        if robots.example_robot_data() is None:
            from conftest import robots_missing

            robots_missing()
        cfg = humanoid(name)
    else:
        cfg = config.from_dict({"robot": {"urdf": name}})
    path = tmp_path / "again.toml"
    path.write_text(tomli_w.dumps(cfg.to_dict()))
    again = config.from_dict(tomllib.loads(path.read_text()), source=cfg.source)
    assert again == cfg
    assert again.built_robot().mass == cfg.built_robot().mass


def test_a_mass_other_than_the_robots_is_a_warning() -> None:
    with pytest.warns(ConfigWarning, match=r"mass = 33\.341 kg differs .*biped12"):
        cfg = config.from_dict({"generator": {"mass": 33.341}})
    assert cfg.generator.mass == 33.341  # kept, not silently replaced
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConfigWarning)
        config.from_dict({"generator": {"mass": robots.biped12().mass}})  # the same: silent


def test_a_frame_the_robot_does_not_have_is_refused_naming_it() -> None:
    with pytest.raises(ConfigError, match=r'\[robot\] left_foot: .*no link or frame "heel"'):
        config.from_dict({"robot": {"urdf": "biped12", "left_foot": "heel"}})
    with pytest.raises(ConfigError, match=r"\[robot\] base: .*no link or frame"):
        config.from_dict({"robot": {"base": "chest"}})
    with pytest.raises(ConfigError, match=r"\[robot\] posture: .*no joint \"elbow\""):
        config.from_dict({"robot": {"posture": {"elbow": 0.3}}})


def test_an_unreachable_com_height_is_refused_before_simulating() -> None:
    cfg = experiments.configuration("table_cart", n_steps=2, com_height=0.45)
    with pytest.raises(InvalidArgumentError, match=r"not reachable.*COM"):
        gzmp.run(cfg)


def test_a_stride_the_legs_cannot_make_is_refused_naming_the_sample() -> None:
    cfg = experiments.configuration("table_cart", n_steps=2, stride=0.4)
    with pytest.raises(InvalidArgumentError, match=r"not reachable at t = \d+\.\d+ s"):
        gzmp.run(cfg)


def test_the_same_walk_from_python_and_from_the_cli(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "short.toml"
    path.write_text('name = "short"\n[plan]\nn_steps = 1\n[walk]\npredicted = false\n')
    out = tmp_path / "sim"
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", "simulate", str(path), "--out", str(out),
         "--no-progress", "--no-animation"],
        capture_output=True, text=True, check=True, timeout=300,
    )  # fmt: skip
    assert "no fall" in proc.stdout
    log = gzmp.run(config.load(path))
    with np.load(out / "short.npz") as cli:
        for key in ("q", "v", "tau", "zmp", "com", "ham", "support_polygon_distance"):
            np.testing.assert_array_equal(cli[key], log[key], err_msg=key)


@needs_erd
@pytest.mark.parametrize("name", HUMANOIDS)
def test_humanoids_load_with_their_whole_body(name: str) -> None:
    robot = humanoid(name).built_robot()
    joints = {"talos": 32, "g1": 29}[name]
    assert robot.model.nv == 6 + joints  # nothing locked: arms, torso (and head) free
    assert robot.step_width > 0.1 and robot.leg_length > 0.5
    assert np.all(robot.model.armature > 0)


@needs_erd
def test_locked_joints_give_the_reduced_robot() -> None:
    cfg = humanoid("g1")
    wrists = [f"{s}_wrist_{a}_joint" for s in ("left", "right") for a in ("roll", "pitch", "yaw")]
    locked = cfg.with_overrides({"robot.locked_joints": wrists})
    robot = locked.built_robot()
    assert robot.model.nv == cfg.built_robot().model.nv - 6
    assert set(robot.locked_joints) == set(wrists)
    assert not set(wrists) & set(robot.model.joint_names)


@pytest.mark.slow
@needs_erd
@pytest.mark.parametrize("name", HUMANOIDS)
@pytest.mark.parametrize("experiment", ["table_cart", "general_predicted"])
def test_humanoids_walk_full_body(name: str, experiment: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        cfg = experiments.configuration(experiment, humanoid(name), n_steps=2, push=0.0)
        m = gzmp.run(cfg).metrics
    assert not m["fell"], m["stop_reason"]
    assert m["support_margin_min_m"] > 0.0 and m["base_tilt_max_deg"] < 3.0
    assert m["max_base_residual"] < 1e-6
    assert not m["joint_limit_excess_rad"] or max(m["joint_limit_excess_rad"].values()) < 0.05
    if experiment == "general_predicted":
        assert m["zmp_error_rms_m"] < 0.005
