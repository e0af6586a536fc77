"""gzmp.Plan, the one plan type, whose curves are computed in Rust: equal to the numpy plans it
replaced (a frozen copy in reference_plans.py) on straight, turning, backward, stop-and-go,
retargeted and replanned walks, sampled from any sample on; clear errors for bad input;
pickle, copy and to_dict/from_dict round trips."""

from __future__ import annotations

import copy
import json
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gzmp
from conftest import count_input
from gzmp import FootstepPlan, Plan, robots
from gzmp.errors import InvalidArgumentError, ReplanError
from gzmp.footsteps import Retarget
from gzmp.planning import footholds_from, plan_to_target
from reference_plans import RefFootstepPlan, RefStepPlan

TOL = 1e-12
BIPED12 = robots.packaged("biped12")[0].step_limits.resolved(robots.biped12())
PARAMETRIC = {
    "straight": FootstepPlan(),
    "turning_left": FootstepPlan(turn=math.radians(10.0), n_steps=9, first_swing="left"),
    "turning_right": FootstepPlan(turn=-0.2, stride=0.1, n_steps=6),
    "backward": FootstepPlan(stride=-0.1, n_steps=3),
    "in_place": FootstepPlan(stride=0.0, n_steps=3),
    "one_step": FootstepPlan(n_steps=1),
    "short_start": FootstepPlan(start_duration=0.1, end_duration=0.05, n_steps=3),
}
FOOT_FIELDS = ("position", "velocity", "acceleration", "yaw", "yaw_rate", "yaw_acc")


def _ref(plan: Plan) -> RefStepPlan:
    """The old StepPlan of the same footholds, timing and retargets."""
    from reference_plans import Footsteps as RefFootsteps
    from reference_plans import Retarget as RefRetarget

    s = plan.footsteps()
    fields = ("single_support", "double_support", "start_duration", "end_duration")
    fields += ("swing_height", "foot_length", "foot_width", "step_width", "stride")
    return RefStepPlan(
        steps=RefFootsteps(s.position, s.yaw, s.side, s.time, s.liftoff),
        retargets=tuple(RefRetarget(**vars(r)) for r in plan.retargets),
        **{name: getattr(plan, name) for name in fields},
    )


def assert_same_curves(plan: Plan, ref: RefStepPlan, dt: float, start: int = 0) -> None:
    """ZMP reference and both soles of ``plan`` equal ``ref``'s to TOL, contact exactly."""
    assert plan.samples(dt) == ref.samples(dt)
    np.testing.assert_allclose(
        plan.zmp_reference(dt, start), ref.zmp_reference(dt, start), atol=TOL
    )
    new, old = plan.swing_trajectories(dt, start), ref.swing_trajectories(dt, start)
    np.testing.assert_array_equal(new.time, old.time)
    for side in ("left", "right"):
        a, b = new.foot(side), old.foot(side)
        for name in FOOT_FIELDS:
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=TOL, err_msg=name)
        np.testing.assert_array_equal(a.contact, b.contact)


def assert_same_phases(plan: Plan, ref: RefStepPlan, times: np.ndarray) -> None:
    for t in times:
        assert plan.phase_at(t) == ref.phase_at(t), t
        for left in (0.0, 0.2):
            assert plan.stance_at(t, left) == pytest.approx(ref.stance_at(t, left)), (t, left)
        np.testing.assert_array_equal(plan.support_polygon(t), ref.support_polygon(t))


@pytest.mark.parametrize("name", sorted(PARAMETRIC))
def test_the_parametric_walks_equal_the_numpy_footstep_plan(name: str) -> None:
    plan = PARAMETRIC[name]
    ref = RefFootstepPlan.of(plan)
    steps, old = plan.footsteps(), ref.footsteps()
    for field in ("position", "yaw", "side", "time", "liftoff"):
        np.testing.assert_array_equal(getattr(steps, field), getattr(old, field), err_msg=field)
    assert plan.duration == pytest.approx(ref.duration, abs=1e-12)
    for dt in (0.005, 0.001):
        assert plan.samples(dt) == ref.samples(dt)
        np.testing.assert_allclose(plan.zmp_reference(dt), ref.zmp_reference(dt), atol=TOL)
        new, old_feet = plan.swing_trajectories(dt), ref.swing_trajectories(dt)
        for side in ("left", "right"):
            for field in FOOT_FIELDS:
                np.testing.assert_allclose(
                    getattr(new.foot(side), field), getattr(old_feet.foot(side), field), atol=TOL
                )
            np.testing.assert_array_equal(new.foot(side).contact, old_feet.foot(side).contact)
        np.testing.assert_array_equal(plan.phases(dt), ref.phases(dt))
        assert_same_curves(plan.plan(), RefStepPlan.from_plan(ref), dt)
    for t in np.arange(-0.5, plan.duration + 0.5, 0.0123):
        np.testing.assert_array_equal(plan.support_polygon(t), ref.support_polygon(t))


def _stop_and_go() -> Plan:
    """The paper's walk with a 1.2 s stop after the third step and a 0.4 s pause after the
    fifth (the ZMP to the feet's midpoint and back)."""
    paper = FootstepPlan().footsteps()
    time, liftoff = paper.time.copy(), paper.liftoff.copy()
    for k, pause in ((5, 1.2), (7, 0.4)):
        time[k:] += pause
        liftoff[k:] += pause
    return Plan(paper.position, paper.yaw, paper.side, time, liftoff, **FootstepPlan().params())


def test_a_stop_and_go_walk_equals_the_numpy_step_plan() -> None:
    plan = _stop_and_go()
    ref = _ref(plan)
    for dt in (0.005, 0.001):
        assert_same_curves(plan, ref, dt)
    assert_same_phases(plan, ref, np.arange(0.0, plan.duration, 0.05))
    # the stop: the ZMP rests at the midpoint of the feet
    s = plan.footsteps()
    zmp = plan.zmp_reference(0.005)
    rest = round((s.time[4] + plan.double_support + 0.3) / 0.005)
    np.testing.assert_allclose(zmp[rest], 0.5 * (s.position[3] + s.position[4]), atol=1e-15)


def _retargeted() -> list[tuple[str, Plan]]:
    """Swings changed in the air: once, sooner, later, twice; and replans after them."""
    paper = FootstepPlan().plan()
    t = 2.4  # footstep 3 (the left foot) in the air, 2.0 - 2.85 s
    poses = footholds_from(paper, t, (0.6, 0.3, 0.4), BIPED12)
    once = paper.replanned(t, poses)
    sooner = paper.replanned(t, poses, touchdown=2.7)
    later = paper.replanned(t, poses, touchdown=3.0)
    twice = sooner.replanned(2.55, poses + np.array([0.02, -0.01, 0.05]), touchdown=2.75)
    landed = twice.replanned(3.3, [[0.6, -0.1, 0.2], [0.7, 0.05, 0.3]])
    resting = landed.replanned(landed.duration - 0.5, [[0.9, 0.0, 0.3]])
    return [
        ("once", once), ("sooner", sooner), ("later", later), ("twice", twice),
        ("landed", landed), ("resting", resting),
    ]  # fmt: skip


@pytest.mark.parametrize(("name", "plan"), _retargeted())
def test_retargeted_and_replanned_walks_equal_the_numpy_step_plan(name: str, plan: Plan) -> None:
    ref = _ref(plan)
    assert len(plan.retargets) == len(ref.retargets)
    last = plan.samples(0.005)
    for dt, start in ((0.005, 0), (0.001, 0), (0.001, 2400), (0.005, 481), (0.005, last)):
        assert_same_curves(plan, ref, dt, start)
    assert_same_phases(plan, ref, np.arange(0.0, plan.duration, 0.037))


def test_replanned_equals_the_numpy_step_plan_replanned() -> None:
    """The same replans made by both: footholds, times and retargets agree exactly."""
    new, old = FootstepPlan().plan(), RefStepPlan.from_plan(RefFootstepPlan.of(FootstepPlan()))
    for t, poses, kwargs in (
        (2.4, [[0.35, 0.08, 0.1], [0.45, -0.05, 0.1]], {}),
        (2.5, [[0.3, 0.1, 0.2], [0.42, -0.02, 0.2]], {"touchdown": 2.72}),
        (2.8, [[0.55, 0.0, 0.3]], {"min_swing_left": 0.2}),  # too late: lands as planned
        (3.05, [[0.6, 0.1, 0.3], [0.7, -0.02, 0.3]], {}),
        (-0.2, [[0.8, 0.1, 0.3]], {}),  # at rest at the end (0.2 s before it)
    ):
        t = t if t >= 0 else new.duration + t
        new = new.replanned(t, poses, **kwargs)
        old = old.replanned(t, poses, **kwargs)
        s, r = new.footsteps(), old.steps
        for field in ("position", "yaw", "side", "time", "liftoff"):
            np.testing.assert_array_equal(getattr(s, field), getattr(r, field), err_msg=field)
        assert [vars(x) for x in new.retargets] == [
            {**vars(x), "position": tuple(x.position)} for x in old.retargets
        ]
    assert_same_curves(new, old, 0.001)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(0, 6),
    replans=st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0)), max_size=3),
)
def test_random_walks_and_replans_equal_the_numpy_step_plan(seed, n, replans) -> None:
    """Random footholds and timing (stops included), replanned at random times, sampled at
    random periods from random samples on."""
    count_input("Plan")
    rng = np.random.default_rng(seed)
    params = {
        "single_support": rng.uniform(0.3, 1.0), "double_support": rng.uniform(0.05, 0.3),
        "start_duration": rng.uniform(0.3, 1.5), "end_duration": rng.uniform(0.3, 1.0),
        "swing_height": 0.04, "foot_length": 0.14, "foot_width": 0.08, "step_width": 0.12,
        "stride": 0.1,
    }  # fmt: skip
    k = n + 2
    side = (1 if rng.random() < 0.5 else -1) * (-1) ** np.arange(k)
    position = np.cumsum(rng.uniform(-0.1, 0.2, (k, 2)), axis=0)
    yaw = np.cumsum(rng.uniform(-0.3, 0.3, k))
    liftoff, time = np.full(k, np.nan), np.zeros(k)
    t = params["start_duration"]
    for i in range(2, k):
        liftoff[i] = t
        time[i] = t + rng.uniform(0.3, 1.0)
        t = time[i] + params["double_support"] * rng.choice([1.0, 1.0, 3.0, 6.0])
    plan = Plan(position, yaw, side, time, liftoff, **params)
    at = 0.0
    for u, v in replans:
        at = min(max(at, u * plan.duration), plan.duration)  # forward in time
        m = int(1 + 3 * v)
        poses = np.column_stack([np.cumsum(rng.uniform(0, 0.2, (m, 2)), axis=0), np.zeros(m)])
        stance = plan.stance_at(at, 0.1)
        touchdown = None
        if stance["swinging"] >= 0 and v > 0.5:
            left = plan.footsteps().time[stance["swinging"]] - at
            touchdown = at + max(1e-3, (0.5 + v) * left)
        plan = plan.replanned(at, poses, touchdown=touchdown, min_swing_left=0.1)
    ref = _ref(plan)
    dt = float(rng.choice([0.001, 0.005, 0.01, 0.02]))
    dt = min(dt, params["double_support"])
    n_samples = plan.samples(dt)
    start = int(rng.integers(0, n_samples + 1))
    assert_same_curves(plan, ref, dt, start)
    assert_same_phases(plan, ref, rng.uniform(-0.1, plan.duration + 0.1, 20))


def test_the_target_planner_builds_a_plan() -> None:
    plan = plan_to_target(FootstepPlan(), (1.5, 0.5, math.pi / 2), BIPED12)
    assert isinstance(plan, Plan)
    s = plan.footsteps()
    left, right = FootstepPlan().initial_stance()
    first = left if s.side[2] == 1 else right  # footstep 0: the foot of the first swing
    np.testing.assert_array_equal([*s.position[0], s.yaw[0]], first)
    np.testing.assert_allclose(s.liftoff[2:], 1.0 + np.arange(plan.n_steps))
    assert_same_curves(plan, _ref(plan), 0.005)
    # the feet together at the target already: no step, standing
    still = plan_to_target(FootstepPlan(), (0.0, 0.0, 0.0), BIPED12)
    assert still.n_steps == 0 and still.duration == pytest.approx(0.15 + 1.0)
    np.testing.assert_allclose(still.zmp_reference(0.005), 0.0, atol=1e-15)


# ---------------------------------------------------------------------------- bad input


def test_bad_input_is_a_clear_error_naming_the_argument() -> None:
    plan = FootstepPlan().plan()
    with pytest.raises(InvalidArgumentError, match=r"dt must not exceed the shortest phase"):
        plan.zmp_reference(0.2)
    with pytest.raises(InvalidArgumentError, match="dt must be positive"):
        plan.swing_trajectories(float("nan"))
    with pytest.raises(InvalidArgumentError, match="at most 50000000 samples"):
        plan.samples(1e-7)
    with pytest.raises(InvalidArgumentError, match=r"start must be a sample index in \[0, 2200\]"):
        plan.zmp_reference(0.005, start=2201)
    with pytest.raises(InvalidArgumentError, match="start must be a sample index >= 0"):
        plan.swing_trajectories(0.005, start=-1)
    with pytest.raises(InvalidArgumentError, match="t must be finite"):
        plan.support_polygon(float("nan"))
    with pytest.raises(InvalidArgumentError, match="t contains a non-finite value"):
        plan.support_polygons(np.array([0.0, np.inf]))
    with pytest.raises(InvalidArgumentError, match="min_swing_left"):
        plan.stance_at(1.0, -0.1)
    # replans
    with pytest.raises(ReplanError, match=r"outside the plan \[0, 11\.0\] s"):
        plan.replanned(-0.1, np.zeros((0, 3)))
    with pytest.raises(ReplanError, match="outside the plan"):
        plan.replanned(11.5, [[0.1, 0.06, 0.0]])
    with pytest.raises(ReplanError, match=r"poses .* must be finite"):
        plan.replanned(1.2, [[0.1, np.nan, 0.0]])
    with pytest.raises(InvalidArgumentError, match=r"poses must be footholds \(M, 3\)"):
        plan.replanned(1.2, [[0.1, 0.0]])
    with pytest.raises(ReplanError, match="alternate from the left foot"):
        plan.replanned(2.2, [[0.3, 0.06, 0.0]], sides=[-1])
    with pytest.raises(ReplanError, match="touchdown of footstep 3 can move"):
        plan.replanned(2.4, [[0.3, 0.06, 0.0]], touchdown=5.0)
    with pytest.raises(ReplanError, match="no swing to move the touchdown"):
        plan.replanned(1.95, [[0.3, 0.06, 0.0]], touchdown=2.5)
    with pytest.raises(ReplanError, match="needs a foothold"):
        plan.replanned(2.4, np.zeros((0, 3)))
    moved = plan.replanned(2.4, [[0.3, 0.06, 0.0]])
    with pytest.raises(ReplanError, match=r"before this plan.s retarget of footstep 3 at 2\.4 s"):
        moved.replanned(2.3, [[0.3, 0.06, 0.0]])
    assert issubclass(ReplanError, InvalidArgumentError)


def test_a_malformed_plan_is_refused() -> None:
    s = FootstepPlan(n_steps=2).footsteps()
    params = FootstepPlan().params()
    good = (s.position, s.yaw, s.side, s.time, s.liftoff)
    Plan(*good, **params)
    bad_side = s.side.copy()
    bad_side[3] = bad_side[2]
    late = s.liftoff.copy()
    late[3] = s.time[3] + 0.1
    early = s.liftoff.copy()
    early[3] = s.time[2] - 0.1
    nan_pos = s.position.copy()
    nan_pos[2, 0] = np.nan
    for args, match in (
        ((s.position, s.yaw, bad_side, s.time, s.liftoff), "sides must alternate"),
        ((s.position, s.yaw, s.side, s.time, late), "lift off before it touches down"),
        ((s.position, s.yaw, s.side, s.time, early), "after the previous touchdown"),
        ((nan_pos, s.yaw, s.side, s.time, s.liftoff), "position contains a non-finite"),
        ((s.position[:1], s.yaw[:1], s.side[:1], s.time[:1], s.liftoff[:1]), "two initial feet"),
        ((s.position, s.yaw[:3], s.side, s.time, s.liftoff), r"yaw must have shape \(4,\)"),
        ((s.position, s.yaw, s.side * 2, s.time, s.liftoff), r"side must be \+1"),
        ((s.position, s.yaw, s.side, s.time, np.zeros(4)), "initial foot"),
    ):
        with pytest.raises(InvalidArgumentError, match=match):
            Plan(*args, **params)
    with pytest.raises(InvalidArgumentError, match="double_support must be positive"):
        Plan(*good, **{**params, "double_support": 0.0})
    with pytest.raises(InvalidArgumentError, match="stride must be finite and >= 0"):
        Plan(*good, **{**params, "stride": -0.1})
    with pytest.raises(InvalidArgumentError, match="unknown plan parameter 'width'"):
        Plan(*good, width=0.1, **params)
    with pytest.raises(InvalidArgumentError, match="missing"):
        Plan(*good, single_support=0.85)
    bad = Retarget(footstep=3, at=0.5, position=(0.0, 0.0), yaw=0.0, touchdown=2.85)
    with pytest.raises(InvalidArgumentError, match="must happen in the air"):
        Plan(*good, retargets=[bad], **params)
    with pytest.raises(InvalidArgumentError, match="footstep must be a step of the plan"):
        Plan(*good, retargets=[{**vars(bad), "footstep": 7}], **params)


# ------------------------------------------------------------------------ persistence


def test_pickle_copy_and_dict_round_trips_are_exact() -> None:
    for plan in (FootstepPlan().plan(), _retargeted()[3][1], _stop_and_go()):
        for back in (
            pickle.loads(pickle.dumps(plan)),
            copy.copy(plan),
            copy.deepcopy(plan),
            Plan.from_dict(json.loads(json.dumps(plan.to_dict()))),
        ):
            assert back == plan and back is not plan
            np.testing.assert_array_equal(back.zmp_reference(0.005), plan.zmp_reference(0.005))
        assert plan.to_dict()["footsteps"]["liftoff"][:2] == [None, None]
    assert FootstepPlan().plan() != FootstepPlan(n_steps=3).plan()
    with pytest.raises(InvalidArgumentError, match="unknown key 'steps'"):
        Plan.from_dict({**FootstepPlan().plan().to_dict(), "steps": []})
    # the parametric walk pickles with its plan (the studies run walks in worker processes)
    walk = pickle.loads(pickle.dumps(FootstepPlan(n_steps=2)))
    assert walk == FootstepPlan(n_steps=2) and walk.plan() == FootstepPlan(n_steps=2).plan()


def test_replace_changes_timing_but_keeps_the_footholds() -> None:
    plan = FootstepPlan().plan()
    longer = plan.replace(end_duration=2.0)
    assert longer.duration == pytest.approx(12.0) and longer.end_duration == 2.0
    np.testing.assert_array_equal(longer.footsteps().time, plan.footsteps().time)
    np.testing.assert_array_equal(longer.zmp_reference(0.005)[:2200], plan.zmp_reference(0.005))
    with pytest.raises(InvalidArgumentError, match="end_duration must be positive"):
        plan.replace(end_duration=-1.0)


def test_min_jerk_is_the_quintic_the_plans_use() -> None:
    tau = np.linspace(-0.5, 1.5, 41)
    s, ds, dds = gzmp._gzmp.min_jerk(tau)
    x = np.clip(tau, 0.0, 1.0)
    np.testing.assert_allclose(s, x**3 * (10 - 15 * x + 6 * x**2), atol=1e-15)
    np.testing.assert_allclose(ds, 30 * x**2 * (1 - x) ** 2, atol=1e-14)
    np.testing.assert_allclose(dds, 60 * x * (1 - x) * (1 - 2 * x), atol=1e-13)
    assert s.shape == tau.shape
    # a swing's x is it: the first step of the paper's walk, 0.15 m in 0.85 s
    plan = FootstepPlan().plan()
    feet = plan.swing_trajectories(0.005)
    lo, td = round(1.0 / 0.005), round(1.85 / 0.005)
    start = plan.footsteps().position[0, 0]
    swing = feet.right.position[lo:td, 0]
    shape, _, _ = gzmp._gzmp.min_jerk((feet.time[lo:td] - 1.0) / 0.85)
    np.testing.assert_allclose(swing, start + 0.15 * shape, atol=1e-15)
