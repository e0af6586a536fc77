"""The walk as public parts: gzmp.Walker ticking in a loop written in Python gives gzmp.run's
states; gzmp.Controller gives the walk's commanded torques; bad input is refused and changes
nothing; one Walker, one thread."""

from __future__ import annotations

import json
import sys
import threading

import numpy as np
import pytest

import gzmp
from gil import ticks_during
from gzmp import experiments
from gzmp.errors import ConcurrentUseError, InvalidArgumentError

STEPS = 1


@pytest.fixture(scope="module")
def config() -> gzmp.config.Config:
    # the predicted momentum and the raw feedback: every part of the walker is exercised
    return experiments.configuration(
        "general_predicted", n_steps=STEPS, push=5.0, **{"walk.feedback": "raw"}
    )


@pytest.fixture(scope="module")
def walked(config) -> gzmp.Walk:
    return gzmp.run(config)


def measured_zmp(sim: gzmp.Simulator) -> np.ndarray | None:
    """The ZMP gzmp's loop feeds back: the CoP of all contacts when they carry weight."""
    total = sim.total_contact
    if total["in_contact"] and total["force"][2] > 1e-6:
        return np.asarray(total["cop"])[:2]
    return None


def python_loop(config, *, controller: gzmp.Controller | None = None):
    """The walk of ``config`` as a user writes it: Walker.tick and Simulator.step in Python."""
    walker = gzmp.Walker(config)
    sim = gzmp.walking.simulator(config)
    q0 = walker.initial_configuration()
    sim.reset(q0)
    walker.start(q0, np.zeros(walker.robot.model.nv))
    if controller is not None:
        controller.reset(q0)
    qs, taus, commanded = [], [], []
    zmp = None
    while not walker.done:
        q, v = sim.q, sim.v
        tau = walker.tick(q, v, measured_zmp=zmp)
        if controller is not None:
            commanded.append(controller.torques(q, v, walker.targets))
        sim.step(tau)
        zmp = measured_zmp(sim)
        qs.append(q)
        taus.append(tau)
    return walker, np.array(qs), np.array(taus), commanded


def test_a_python_loop_gives_the_states_of_gzmp_run(config, walked):
    walker, qs, taus, _ = python_loop(config)
    assert not walked.fell
    assert qs.shape == walked.q.shape
    np.testing.assert_allclose(qs, walked.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(taus, walked.tau_commanded, rtol=0, atol=1e-9)
    assert walker.done and walker.step_index == walker.n_steps


def test_controller_torques_are_the_walks_commanded_torques(config, walked):
    robot = config.built_robot()
    controller = gzmp.Controller(robot, gzmp.walking.controller_overrides(config))
    _, _, taus, commanded = python_loop(config, controller=controller)
    np.testing.assert_array_equal(np.array(commanded), taus)  # bit for bit
    out = controller.output
    assert out.tau.shape == (robot.model.nv - 6,)
    assert out.wrenches.shape == (2, 6) and out.foot_errors.shape == (2, 6)
    assert out.base_residual < 1e-8
    assert controller.joint_names == robot.model.joint_names


def test_tick_after_done_holds_the_final_stance(config):
    walker = gzmp.Walker(config)
    sim = gzmp.walking.simulator(config)
    q0 = walker.initial_configuration()
    sim.reset(q0)
    walker.start(q0)
    for _ in range(walker.n_steps):
        sim.step(walker.tick(sim.q, sim.v))
    assert walker.done
    final = walker.targets
    for _ in range(300):
        sim.step(walker.tick(sim.q, sim.v))
    assert walker.done and walker.step_index == walker.n_steps
    np.testing.assert_array_equal(walker.targets.com, final.com)
    assert walker.time == pytest.approx((walker.n_steps + 300) * walker.dt)
    # standing still where the plan ends
    assert np.abs(sim.v).max() < 0.05


def test_the_pattern_before_the_first_tick_is_the_start_sample(config):
    walker = gzmp.Walker(config)
    before = walker.pattern
    q0 = walker.initial_configuration()
    walker.start(q0)
    assert walker.pattern.index == 0
    walker.tick(q0, np.zeros(walker.robot.model.nv))
    np.testing.assert_array_equal(walker.pattern.com, before.com)
    np.testing.assert_array_equal(walker.pattern.zmp_ref, before.zmp_ref)


def _state_after(walker: gzmp.Walker, q, v, n: int = 20) -> np.ndarray:
    return np.array([walker.tick(q, v) for _ in range(n)])


def test_bad_input_is_refused_and_changes_nothing(config):
    walker = gzmp.Walker(config)
    _nq, nv = walker.robot.model.nq, walker.robot.model.nv
    q0 = walker.initial_configuration()
    v0 = np.zeros(nv)
    with pytest.raises(InvalidArgumentError, match="start"):
        walker.tick(q0, v0)
    walker.start(q0, v0)
    reference = walker.copy()
    bad_quaternion = q0.copy()
    bad_quaternion[3:7] *= 1.1
    nan_q = q0.copy()
    nan_q[9] = np.nan
    cases = [
        ((q0[:-1], v0), {}, "q must have shape"),
        ((q0, v0[:-2]), {}, "v must have shape"),
        ((nan_q, v0), {}, "non-finite"),
        ((bad_quaternion, v0), {}, "quaternion"),
        ((q0, v0), {"measured_zmp": [np.nan, 0.0]}, "measured_zmp"),
        ((q0, v0), {"measured_zmp": [0.0, 0.0, 0.0]}, "measured_zmp"),
        ((q0, v0), {"contact": (False, False)}, "stance foot"),
    ]
    for args, kwargs, message in cases:
        with pytest.raises(InvalidArgumentError, match=message):
            walker.tick(*args, **kwargs)
    with pytest.raises(InvalidArgumentError, match="quaternion"):
        walker.start(bad_quaternion, v0)
    with pytest.raises(InvalidArgumentError, match="v must have shape"):
        walker.start(q0, np.zeros(nv + 1))
    # nothing changed: the next ticks are those of the untouched copy
    np.testing.assert_array_equal(_state_after(walker, q0, v0), _state_after(reference, q0, v0))
    assert walker.time == reference.time


def test_replans_into_the_past_or_out_of_reach_are_refused_and_change_nothing():
    cfg = experiments.configuration("table_cart", n_steps=3, **{"plan.target": [0.3, 0.0, 0.0]})
    walker = gzmp.Walker(cfg)
    q0 = walker.initial_configuration()
    v0 = np.zeros(walker.robot.model.nv)
    walker.start(q0, v0)
    for _ in range(1000):
        walker.tick(q0, v0)
    reference = walker.copy()
    plan = walker.plan
    feet = plan.swing_trajectories(walker.dt)
    past = {"start": 0, "zmp_ref": plan.zmp_reference(walker.generator_dt),
            "left": feet.left, "right": feet.right}  # fmt: skip
    with pytest.raises(InvalidArgumentError, match="into the past"):
        walker.replan(past)
    far = plan.replanned(1.0, np.array([[2.0, 0.5, 0.0], [2.0, -0.5, 0.0]]))
    with pytest.raises(InvalidArgumentError, match="out of reach"):
        walker.replan(far, reason="too far")
    with pytest.raises(InvalidArgumentError, match="zmp_reference"):
        walker.replan(object())
    assert walker.replans == [] and walker.plan is plan
    np.testing.assert_array_equal(_state_after(walker, q0, v0), _state_after(reference, q0, v0))
    # a reachable replan is taken from the next generator sample on
    poses = gzmp.planning.footholds_from(plan, 1.0, [0.2, 0.0, 0.0], cfg.step_limits())
    near = plan.replanned(1.0, poses)
    next_sample = -(-walker.step_index // 5)  # the next 5 ms sample not yet consumed
    event = walker.replan(near, reason="closer")
    assert event["reason"] == "closer" and event["start"] == next_sample
    assert walker.plan is near and len(walker.replans) == 1


def test_one_walker_one_thread(config):
    walker = gzmp.Walker(config)
    q0 = walker.initial_configuration()
    v0 = np.zeros(walker.robot.model.nv)
    walker.start(q0, v0)
    errors: list[BaseException] = []
    stop = threading.Event()

    def hammer() -> None:
        while not stop.is_set():
            try:
                walker.tick(q0, v0)
            except ConcurrentUseError as e:
                errors.append(e)
            except Exception as e:
                errors.append(e)
                return

    threads = [threading.Thread(target=hammer) for _ in range(3)]
    for t in threads:
        t.start()
    threading.Event().wait(0.5)
    stop.set()
    for t in threads:
        t.join()
    assert errors, "three threads ticking one walker never collided"
    assert all(isinstance(e, ConcurrentUseError) for e in errors), errors[:3]
    assert "another thread" in str(errors[0])
    # copies are independent and may tick side by side
    copy = walker.copy()
    assert copy.step_index == walker.step_index


def test_tick_releases_the_gil(config):
    walker = gzmp.Walker(config)
    q0 = walker.initial_configuration()
    v0 = np.zeros(walker.robot.model.nv)
    walker.start(q0, v0)

    def ticks() -> None:
        for _ in range(3000):
            walker.tick(q0, v0)

    # With a 1 s switch interval the loop's own bytecode never hands the GIL over: the counter
    # runs only while tick releases it.
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    try:
        counted, seconds = ticks_during(ticks)
    finally:
        sys.setswitchinterval(interval)
    assert counted >= 5, (counted, seconds)


def test_the_log_round_trips_through_its_file(walked, tmp_path):
    path = walked.save(tmp_path / "walk")
    assert path.suffix == ".npz"
    loaded = gzmp.Walk.load(path)
    for name in gzmp.walking.CHANNELS:
        np.testing.assert_array_equal(loaded[name], walked[name])
    assert json.dumps(loaded.metrics, sort_keys=True) == json.dumps(walked.metrics, sort_keys=True)
    assert json.dumps(loaded.config_dict) == json.dumps(walked.config_dict)
    assert "<robot" in loaded.robot["urdf"]
    assert loaded.robot["joint_names"] == walked.robot["joint_names"]
    with np.load(path) as raw:  # plain numpy, as gzmp 0.1 wrote it
        assert {"footstep_position", "settings_json", "fell_at"} <= set(raw.files)
    bad = tmp_path / "bad.npz"
    bad.write_text("no")
    with pytest.raises(InvalidArgumentError, match="not a walk log"):
        gzmp.Walk.load(bad)
