"""The pattern controller's balance on a humanoid (G1 from example-robot-data): the contact
wrench cones and effort limits hold a push that the least-squares controller fell from, and a
stance leg working near a joint limit keeps smooth foot forces."""

from __future__ import annotations

import pathlib
import re
import warnings

import numpy as np
import pytest

import gzmp
from gzmp import config, robots
from gzmp.walking import Walk, run

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"
ERD = robots.example_robot_data()
needs_erd = pytest.mark.skipif(ERD is None, reason="example-robot-data is not installed")
G1_URDF = "example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"


def g1(**overrides: object) -> config.Config:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        return config.load(EXAMPLES / "g1.toml").with_overrides({"plan.n_steps": 5, **overrides})


def foot_force_jump(cfg: config.Config, walk: Walk, window: float = 0.05) -> float:
    """The largest change of a foot's normal force within 10 ms, away (± ``window``) from the
    stance changes — the soles' first touchdown at t = 0 among them —, as a share of M g."""
    t = np.asarray(walk.t)
    n = len(t)
    fz = np.asarray(walk.foot_wrench).reshape(n, 2, 6)[:, :, 2]
    contact = np.asarray(walk.contact).reshape(n, 2)
    dt = t[1] - t[0]
    lag, half = round(0.01 / dt), round(window / dt)
    near = np.zeros(n, bool)
    near[:half] = True  # the soles settle onto the ground
    for i in range(2):
        for k in np.flatnonzero(np.diff(contact[:, i].astype(int))):
            near[max(0, k - half) : k + half] = True
    quiet = ~(near[lag:] | near[:-lag])
    jump = np.abs(fz[lag:] - fz[:-lag]).max(axis=1)
    return float(jump[quiet].max() / (cfg.built_robot().mass * 9.81))


@needs_erd
@pytest.mark.slow
def test_g1_holds_a_forward_push_the_least_squares_controller_fell_from() -> None:
    # 150 N for 50 ms (7.5 N·s, 81 % of the sole's and ankle's capture limit ω·d ≈ 9.2 N·s) in
    # the first single support, no stepping: the equality-constrained controller fell from
    # 62.5 N (README, "Balance").
    cfg = g1(**{"walk.push.force": 150.0, "walk.push.start": 2.0, "walk.push.end": 2.05})
    walk = run(cfg)
    assert not walk.fell, walk.stop_reason


@needs_erd
@pytest.mark.slow
def test_a_stance_hip_near_its_limit_does_not_chatter(tmp_path: pathlib.Path) -> None:
    # G1's hip roll range narrowed to ±0.17 rad (its walk reaches about ±0.15–0.16): the stance
    # hip works 8 mm inside its limit, deep in the joint-limit task's 0.05 rad band. The
    # table-cart walk keeps its foot forces smooth; the limit task as a spring back to the
    # band's edge made the foot roll (0 ↔ 1400 N within 10 ms) and fell at 1.67 s.
    assert ERD is not None
    text = (ERD / G1_URDF).read_text()
    for joint, side in (("left_hip_roll_joint", "lower"), ("right_hip_roll_joint", "upper")):
        pattern = re.compile(
            rf'(<joint name="{joint}" type="revolute">.*?<limit lower=")([-0-9.]+)'
            rf'(" upper=")([-0-9.]+)',
            re.S,
        )
        m = pattern.search(text)
        assert m is not None
        lower, upper = ("-0.17", m.group(4)) if side == "lower" else (m.group(2), "0.17")
        text = text[: m.start()] + m.group(1) + lower + m.group(3) + upper + text[m.end() :]
    urdf = tmp_path / "g1_narrow_hips.urdf"
    urdf.write_text(text)
    data = g1(
        **{"generator.model": "table_cart", "walk.predicted": False, "walk.track_ham": False}
    ).to_dict()
    data["robot"]["urdf"] = str(urdf)
    data["robot"]["package_dirs"] = [str(ERD)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        cfg = config.from_dict(data, source=str(urdf))
        walk = run(cfg)
    assert not walk.fell, walk.stop_reason
    names = cfg.built_robot().model.joint_names
    q = np.asarray(walk.q).reshape(len(walk.t), -1)
    hip = q[:, 7 + names.index("left_hip_roll_joint")]
    assert hip.min() < -0.17 + 0.05  # inside the limit task's band
    assert foot_force_jump(cfg, walk) <= 0.10
