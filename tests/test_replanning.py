"""Replanning in closed loop (gzmp.replanning, rust/src/walk/replan.rs): a walk to a target and
a walk whose target changes twice reach their targets without a fall, COM and ZMP reference
stay continuous at each replan, the log marks the replans; replans into the past, malformed
tails and failing callbacks are clear errors; stepping is off unless asked for."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gzmp
from gzmp import experiments, walking
from gzmp._gzmp import Walker, run_walk
from gzmp.errors import InvalidArgumentError, ReplanError
from gzmp.footsteps import FootstepPlan
from gzmp.replanning import Replanner
from gzmp.robots import biped12

TARGET = [1.5, 0.5, math.pi / 2]
CHANGES = {
    "plan.target": [1.5, 0.0, 0.0],
    "plan.replan": [
        {"at": 3.0, "target": [0.6, 0.4, 0.8]},
        {"at": 6.0, "target": [1.0, -0.3, -0.5]},
    ],
}


def run(name: str, **overrides):
    walk = gzmp.run(experiments.configuration(name, **overrides))
    return walk, walk.metrics


@pytest.fixture(scope="module")
def to_target():
    return run("general_predicted", push=0.0, **{"plan.target": TARGET})


@pytest.fixture(scope="module")
def changing():
    return run("general_predicted", push=0.0, **CHANGES)


def _end_centre(log):
    s = log["plan"].footsteps()
    return np.array([*(0.5 * (s.position[-1] + s.position[-2])), s.yaw[-1]])


def test_the_walk_to_a_target_gets_there(to_target):
    log, m = to_target
    assert not m["fell"], m["stop_reason"]
    assert m["zmp_error_rms_m"] < 5e-3
    assert m["support_margin_min_m"] > 0
    assert _end_centre(log) == pytest.approx(TARGET, abs=1e-6)
    assert log["com"][-1, :2] == pytest.approx(TARGET[:2], abs=0.01)  # at rest over the feet
    assert log["replans"] == []


def _steps_at(series, n):
    """|change| of ``series`` over the simulator step into sample n, and the largest elsewhere."""
    d = np.linalg.norm(np.diff(series, axis=0), axis=1)
    return d[n - 1], np.delete(d, np.s_[n - 3 : n + 3]).max()


def test_a_target_changed_twice_mid_walk(changing):
    log, m = changing
    assert not m["fell"], m["stop_reason"]
    assert m["zmp_error_rms_m"] < 5e-3
    times = [r["time"] for r in log["replans"]]
    assert times == pytest.approx([3.0, 6.0], abs=1e-9)
    assert [r["target"] for r in log["replans"]] == [[0.6, 0.4, 0.8], [1.0, -0.3, -0.5]]
    assert all("scheduled" in r["reason"] for r in log["replans"])
    assert _end_centre(log) == pytest.approx([1.0, -0.3, -0.5], abs=1e-6)
    assert log["com"][-1, :2] == pytest.approx([1.0, -0.3], abs=0.01)
    t = log["t"]
    for at in times:
        n = int(np.searchsorted(t, at - 1e-9))
        for name in ("com_ref", "zmp_ref"):
            jump, elsewhere = _steps_at(log[name][:, :2], n)
            assert jump <= elsewhere + 1e-9, (name, at, jump, elsewhere)
    # and the metrics say when and why
    assert [r["time_s"] for r in m["replans"]] == pytest.approx([3.0, 6.0])


def test_stepping_is_off_by_default_and_marks_its_replans():
    _, quiet = run("table_cart", n_steps=2)
    assert "replans" not in quiet
    log, m = run(
        "table_cart", n_steps=5, push=70.0, push_start=2.5, push_end=2.6,
        **{"walk.stepping": True},
    )  # fmt: skip
    stepping = [r for r in log["replans"] if r["reason"].startswith("step adaptation")]
    assert stepping, "a 70 N push moves the next foothold"
    assert stepping[0]["time"] >= 2.5
    assert not m["fell"], m["stop_reason"]


def _raw_walk(replan):
    cfg = experiments.configuration("table_cart", n_steps=1)
    parts = walking.walker_parts(cfg)
    walker = Walker.from_arrays(
        biped12(), parts["generator"], parts["zmp_ref"], parts["left"], parts["right"], 0.27,
        settings={"predicted": False},
    )  # fmt: skip
    log = run_walk(walker, walking.simulator(cfg), replan=replan)
    return {**log["channels"], **{k: v for k, v in log.items() if k != "channels"}}


def test_a_replan_into_the_past_malformed_or_failing_is_a_clear_error():
    plan = FootstepPlan(n_steps=1).plan()
    ref = plan.zmp_reference(0.005)
    feet = plan.swing_trajectories(0.001)

    def past(state):
        if state["sample"] == 10:
            return {"start": 5, "zmp_ref": ref[5:], "left": feet.left, "right": feet.right}
        return None

    with pytest.raises(InvalidArgumentError, match="into the past"):
        _raw_walk(past)

    def short(state):
        if state["sample"] == 10:
            return {"start": 10, "zmp_ref": ref[10:], "left": feet.left, "right": feet.right}
        return None

    with pytest.raises(InvalidArgumentError, match="samples"):
        _raw_walk(short)  # the feet do not start at the tail's first step
    with pytest.raises(InvalidArgumentError, match="zmp_ref"):
        _raw_walk(lambda s: {"start": 3})

    def boom(state):
        raise ZeroDivisionError("the planner failed")

    with pytest.raises(ZeroDivisionError, match="planner failed"):
        _raw_walk(boom)


def test_a_raw_replan_takes_effect_from_the_next_sample():
    plan = FootstepPlan(n_steps=1).plan()
    seen = []

    def late(state):
        seen.append((state["sample"], state["time"], state["pattern"].shape, state["ratio"]))
        if state["sample"] == 100:
            new = plan.replanned(state["time"], [[0.1, -0.06, 0.0], [0.1, 0.06, 0.0]])
            return {
                "start": 100,
                "zmp_ref": new.zmp_reference(0.005, start=100),
                "left": new.swing_trajectories(0.001, start=500).left,
                "right": new.swing_trajectories(0.001, start=500).right,
                "reason": "test",
            }
        return None

    log = _raw_walk(late)
    assert seen[0] == (0, 0.0, (6,), 5)
    assert [r["reason"] for r in log["replans"]] == ["test"]
    assert log["replans"][0]["time"] == pytest.approx(0.5)
    assert log["fell_at"] is None
    assert log["com"][-1, 0] == pytest.approx(0.1, abs=0.01)


def test_the_python_schedule_refuses_the_past():
    plan = FootstepPlan(n_steps=1).plan()
    cfg = experiments.configuration("table_cart")
    gen = cfg.generator.build()
    r = Replanner(cfg.built_robot(), plan, gen, 0.001, cfg.step_limits())
    r({"time": 1.0, "sample": 200, "pattern": np.zeros(6)})
    with pytest.raises(ReplanError, match="in the past"):
        r.at(0.5, (1.0, 0.0, 0.0))
    with pytest.raises(ReplanError, match="target"):
        r._replan({"time": 1.0, "sample": 200}, np.zeros(4), "test")
