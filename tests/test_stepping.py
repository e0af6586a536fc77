"""Step adaptation in place and time (``[walk] stepping``, ``rust/src/walk/stepping.rs``): the
Walker moves the swing's foothold and touchdown to the measured DCM, the adapted plan is the
walker's, nothing is adapted without a push, bad settings are named, and on G1 a 150 N × 0.05 s
sideways push that the walk without stepping does not survive is caught by stepping (slow)."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import gzmp
from gzmp import config, experiments, walking
from gzmp.errors import InvalidArgumentError

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def _biped(**overrides):
    return experiments.configuration(
        "table_cart", **{"n_steps": 5, "walk.stepping": True, **overrides}
    )


def test_no_push_adapts_no_step():
    walk = walking.run(_biped())
    assert not walk.fell
    assert walk.replans == []


def test_a_push_adapts_the_swing_and_the_walker_holds_the_adapted_plan():
    cfg = _biped(push=70.0, push_start=2.5, push_end=2.6)
    walker = gzmp.Walker(cfg)
    nominal = walker.plan
    sim = walking.simulator(cfg)
    q = walker.initial_configuration()
    v = np.zeros(len(q) - 1)
    walker.start(q, v)
    sim.reset(q, v)
    while not walker.done:
        tau = walker.tick(sim.q, sim.v)
        sim.step(tau)
    events = walker.replans
    assert events and all(e["reason"].startswith("step adaptation") for e in events)
    assert all(e["time"] >= 2.5 for e in events)
    adapted = walker.plan
    assert isinstance(adapted, gzmp.Plan) and adapted != nominal
    moved = np.abs(adapted.steps.position - nominal.steps.position).max(axis=1)
    k = int(np.argmax(moved))
    assert moved[k] > 0.01, "the adapted footstep moved"
    # only the adapted step moved: the later footholds are the plan's
    np.testing.assert_allclose(adapted.steps.position[k + 1 :], nominal.steps.position[k + 1 :])
    # the walk's soles follow the adapted plan
    np.testing.assert_allclose(
        walker.plan.swing_trajectories(cfg.walk.sim_dt).left.position[-1],
        [*adapted.steps.position[-2 if adapted.steps.side[-1] < 0 else -1], 0.0],
        atol=1e-9,
    )


def test_the_python_loop_equals_run_with_stepping():
    cfg = _biped(n_steps=3, push=70.0, push_start=2.5, push_end=2.6)
    walk = walking.run(cfg)
    walker = gzmp.Walker(cfg)
    sim = walking.simulator(cfg)
    q = walker.initial_configuration()
    v = np.zeros(len(q) - 1)
    walker.start(q, v)
    sim.reset(q, v)
    qs = []
    while not walker.done:
        q = sim.q
        sim.step(walker.tick(q, sim.v))
        qs.append(q)
    assert walk.replans and len(walk.replans) == len(walker.replans)
    np.testing.assert_allclose(np.array(qs), walk.q, rtol=0, atol=1e-12)


def test_stepping_needs_the_footstep_plan_and_checks_its_settings():
    cfg = _biped(n_steps=1)
    parts = walking.walker_parts(cfg)
    args = (parts["robot"], parts["generator"], parts["zmp_ref"], parts["left"], parts["right"])
    walker = gzmp.Walker.from_arrays(*args, parts["com_height"], settings=parts["settings"])
    q = walker.initial_configuration()
    with pytest.raises(InvalidArgumentError, match="footstep plan"):
        walker.start(q, np.zeros(len(q) - 1))
    for bad, match in (
        ({"threshold": -1.0}, "threshold"),
        ({"inward": 0.5, "outward": 0.4}, "inward"),
        ({"max_delay": 0.9}, "max_delay"),
        ({"sideways": 1.0}, "unknown stepping setting"),
        ({"rebase": 1.5}, "rebase"),
    ):
        settings = {**parts["settings"], "stepping": {**parts["settings"]["stepping"], **bad}}
        with pytest.raises(InvalidArgumentError, match=match):
            gzmp.Walker.from_arrays(
                *args, parts["com_height"], settings=settings, plan=parts["plan"]
            )


def test_defaults_expose_the_stepping_settings():
    d = gzmp.defaults()["stepping"]
    assert {"dead_band", "threshold", "min_swing", "rebase", "weight_offset"} <= set(d)
    region = walking.walker_parts(_biped(n_steps=1))["settings"]["stepping"]
    limits = _biped(n_steps=1).step_limits()
    assert region["forward"] == limits.forward and region["inward"] == limits.inward


@pytest.mark.slow
def test_g1_catches_a_150_n_sideways_push_by_stepping(example_robot_data_required):
    # pushed away from the stance foot (to the right, the right foot swinging) in the first
    # single support: 7.5 N·s, twice what its sole and ankles hold
    base = config.load(EXAMPLES / "g1.toml").with_overrides(
        {
            "plan.n_steps": 5,
            "walk.push.force": 150.0,
            "walk.push.angle": -np.pi / 2,
            "walk.push.start": 2.0,
            "walk.push.end": 2.05,
        }
    )
    fixed = walking.run(base)
    assert fixed.fell, "without stepping the 7.5 N·s push fells G1"
    walk = walking.run(base.with_overrides({"walk.stepping": True}))
    assert not walk.fell, walk.stop_reason
    assert walk.replans
    # it walks on to its goal: the final COM over the plan's final stance
    final = walk.plan.steps.position[-2:].mean(axis=0)
    assert np.hypot(*(walk.com[-1, :2] - final)) < 0.05
