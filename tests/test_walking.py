"""Closed-loop walks (generator → pattern controller → rapier) at reduced length: no fall, the
measured ZMP physically consistent with the logged motion, and the ordering of the errors."""

from __future__ import annotations

import numpy as np
import pytest

import gzmp
from gzmp import experiments
from gzmp._gzmp import controller_defaults
from gzmp.errors import InvalidArgumentError
from gzmp.models import biped12

STEPS = 3  # a few steps: 5 s of walking


def run(name: str, **overrides) -> tuple[gzmp.Walk, dict]:
    """Experiment ``name`` walked by ``gzmp.run``: the walk and its metrics."""
    walk = gzmp.run(experiments.configuration(name, **overrides))
    return walk, walk.metrics


@pytest.fixture(scope="module")
def walks() -> dict[str, tuple[gzmp.Walk, dict]]:
    names = ("table_cart", "table_cart_predicted", "general_predicted", "general")
    runs = {name: run(name, n_steps=STEPS) for name in names}
    runs["general_predicted_no_push"] = run("general_predicted", n_steps=STEPS, push=0.0)
    return runs


@pytest.mark.parametrize("name", ["table_cart", "table_cart_predicted", "general_predicted"])
def test_short_walk_does_not_fall(walks, name):
    _, m = walks[name]
    assert not m["fell"], m["stop_reason"]
    assert m["simulated_s"] == pytest.approx(m["planned_s"], abs=1e-9)
    assert m["support_margin_min_m"] > 0.0  # the measured ZMP stayed inside the polygon
    assert m["base_tilt_max_deg"] < 5.0
    # The controller's inverse dynamics balances the motion exactly (base rows of RNEA).
    assert m["max_base_residual"] < 1e-8


def test_table_cart_tracks_the_com_closely_but_not_the_zmp(walks):
    _, m = walks["table_cart"]
    assert m["com_error_rms_m"] < 5e-4
    assert m["zmp_error_rms_m"] > 10 * m["com_error_rms_m"]


def test_predicted_momentum_cuts_the_zmp_error_several_times(walks):
    base = walks["table_cart"][1]["zmp_error_rms_m"]
    for name in ("table_cart_predicted", "general_predicted_no_push"):
        assert walks[name][1]["zmp_error_rms_m"] < base / 3.0, name


def test_the_push_raises_the_error_which_is_removed_afterwards(walks):
    push = walks["general_predicted"][1]["push"]
    assert push["zmp_error_rms_during_m"] > 3 * push["zmp_error_rms_before_m"]
    assert push["zmp_error_rms_after_m"] < push["zmp_error_rms_during_m"] / 2


def _eq8_zmp(log: dict) -> tuple[np.ndarray, np.ndarray]:
    """ZMP from the logged motion: the total ground reaction from ḣ = f + M g (centroidal
    momentum of the Model, by differences over each step), its CoP on z = 0. Row n uses the
    step n → n+1, whose contact forces gave the measured zmp[n]."""
    model = biped12()
    q, v, dt = log["q"], log["v"], log["dt"]
    h = model.centroidal_momentum(q, v)
    com = model.center_of_mass(q)
    hdot = np.diff(h, axis=0) / dt
    c = 0.5 * (com[1:] + com[:-1])
    force = hdot[:, :3] - model.mass * model.gravity_vector
    moment = hdot[:, 3:]
    px = c[:, 0] - (moment[:, 1] + c[:, 2] * force[:, 0]) / force[:, 2]
    py = c[:, 1] + (moment[:, 0] - c[:, 2] * force[:, 1]) / force[:, 2]
    return np.column_stack([px, py]), log["zmp"][:-1]


@pytest.mark.parametrize("name", ["table_cart", "general_predicted"])
def test_measured_zmp_equals_eq8_on_the_logged_motion(walks, name):
    log, _ = walks[name]
    eq8, measured = _eq8_zmp(log)
    t = log["t"][:-1]
    contact = log["contact"]
    switches = log["t"][1:][np.any(contact[1:] != contact[:-1], axis=1)]
    away = np.ones(len(t), dtype=bool)
    for ts in switches:
        away &= np.abs(t - ts) > 0.03
    away &= np.all(log["external_force"][:-1] == 0.0, axis=1)
    away &= np.isfinite(measured[:, 0])
    away &= t > 0.05  # initial settling of the contact
    err = eq8[away] - measured[away]
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    assert rms < 2e-3, rms
    # and the comparison is not vacuous: the ZMP moved by centimetres
    assert np.ptp(measured[away][:, 1]) > 0.05


def test_literal_general_is_reported_whatever_happens(walks):
    _, m = walks["general"]
    for key in ("zmp_error_rms_m", "fell", "fell_at_s", "real_time_factor", "push"):
        assert key in m


def test_log_has_the_documented_fields(walks):
    log, m = walks["table_cart"]
    n = len(log["t"])
    model = biped12()
    shapes = {
        "q": (n, model.nq),
        "v": (n, model.nv),
        "tau": (n, model.nv - 6),
        "zmp": (n, 2),
        "zmp_ref": (n, 2),
        "com": (n, 3),
        "com_ref": (n, 3),
        "ham": (n, 2),
        "ham_ref": (n, 2),
        "foot_wrench": (n, 2, 6),
        "foot_cop": (n, 2, 3),
        "contact": (n, 2),
        "external_force": (n, 3),
        "support_polygon_distance": (n,),
        "support_polygon": (n, 8, 2),
        "tau_commanded": (n, model.nv - 6),
        "foot_target": (n, 2, 4),
        "foot_wrench_planned": (n, 2, 6),
    }
    for key, shape in shapes.items():
        assert log[key].shape == shape, key
        assert getattr(log, key) is log[key]
    # every channel of the Rust log is an attribute with the documented shape and dtype
    sizes = {"nq": model.nq, "nv": model.nv, "n_joints": model.nv - 6}
    for name, info in gzmp.walking.CHANNELS.items():
        shape = (n, *(sizes.get(d) or int(d) for d in info["shape"]))
        assert log[name].shape == shape, name
        assert log[name].dtype == np.dtype(info["dtype"]), name
        assert info["doc"] and name in gzmp.Walk.describe()
    # the simulator clamps nothing here: what acted is what was commanded
    np.testing.assert_array_equal(log.tau, log.tau_commanded)
    # the feet carry the weight: Σ Fz ≈ M g on average
    fz = log["foot_wrench"][:, :, 2].sum(axis=1)
    assert fz.mean() == pytest.approx(model.mass * 9.81, rel=0.02)
    assert m["real_time_factor"] > 0


def test_random_disturbance_is_seeded_and_recorded():
    a = run("general_predicted_random", n_steps=1, seed=3)
    b = run("general_predicted_random", n_steps=1, seed=3)
    c = run("general_predicted_random", n_steps=1, seed=4)
    np.testing.assert_array_equal(a[0]["external_force"], b[0]["external_force"])
    assert not np.array_equal(a[0]["external_force"], c[0]["external_force"])
    assert a[1]["seed"] == 3 and a[1]["disturbance_period_s"] == 0.005
    assert np.abs(a[0]["external_force"][:, :2]).max() <= 8.0


def test_unknown_experiment_and_override_are_refused(tmp_path):
    with pytest.raises(InvalidArgumentError, match="unknown experiment"):
        experiments.configuration("moonwalk")
    with pytest.raises(InvalidArgumentError, match="unknown override"):
        experiments.configuration("table_cart", stride_length=0.2)
    with pytest.raises(InvalidArgumentError, match="generator"):
        experiments.configuration("table_cart", generator="cart")
    with pytest.raises(InvalidArgumentError, match="unknown experiment"):
        experiments.reproduce(tmp_path / "out", only="moonwalk")
    assert not (tmp_path / "out").exists()


def _inputs(n_steps: int = 1):
    robot = gzmp.robots.biped12()
    plan = gzmp.FootstepPlan(n_steps=n_steps)
    gen = gzmp.Generator("table_cart", dt=0.005, com_height=0.27, preview_steps=400)
    sim = gzmp.Simulator(robot.model, dt=1e-3, iterations=1, feet=list(robot.foot_links))
    feet = plan.swing_trajectories(1e-3)
    return robot, gen, sim, plan.zmp_reference(0.005), feet


def _walker(robot, gen, zref, feet, com_height=0.27, **kw):
    kw.setdefault("settings", {"predicted": False})
    return gzmp.Walker.from_arrays(robot, gen, zref, feet.left, feet.right, com_height, **kw)


def test_walker_refuses_bad_input():
    robot, gen, _sim, zref, feet = _inputs()
    with pytest.raises(InvalidArgumentError, match="zmp_ref must have shape"):
        _walker(robot, gen, zref[:, :1], feet)
    with pytest.raises(InvalidArgumentError, match="samples"):
        _walker(robot, gen, zref[:-1], feet)
    with pytest.raises(InvalidArgumentError, match="feedback"):
        _walker(robot, gen, zref, feet, settings={"predicted": False, "feedback": "loud"})
    with pytest.raises(InvalidArgumentError, match="unknown walk setting"):
        _walker(robot, gen, zref, feet, settings={"predictd": False})
    with pytest.raises(InvalidArgumentError, match="unknown controller setting"):
        _walker(robot, gen, zref, feet, controller={"foo": 1.0})
    with pytest.raises(InvalidArgumentError, match="com_weight"):
        _walker(robot, gen, zref, feet, controller={"com_weight": -1})
    with pytest.raises(InvalidArgumentError, match=r"com.*\(kp, kv, ki\)"):
        _walker(robot, gen, zref, feet, controller={"com": (1.0, 2.0)})
    with pytest.raises(InvalidArgumentError, match="com_height"):
        _walker(robot, gen, zref, feet, com_height=-0.27)
    with pytest.raises(InvalidArgumentError, match="FootTrajectory"):
        gzmp.Walker.from_arrays(robot, gen, zref, object(), feet.right, 0.27)
    bad = np.array(zref)
    bad[5, 0] = np.nan
    with pytest.raises(InvalidArgumentError, match="non-finite"):
        _walker(robot, gen, bad, feet)
    with pytest.raises(InvalidArgumentError, match='unknown controller setting "left_foot"'):
        _walker(robot, gen, zref, feet, controller={"left_foot": "nose"})
    with pytest.raises(InvalidArgumentError, match="not reachable"):
        _walker(robot, gen, zref, feet, com_height=0.6)
    gen10 = gzmp.Generator("table_cart", dt=0.0025, com_height=0.27, preview_steps=400)
    with pytest.raises(InvalidArgumentError, match=r"samples|multiple"):
        _walker(robot, gen10, zref, feet)
    walker = _walker(robot, gen, zref, feet)
    with pytest.raises(InvalidArgumentError, match="the walker ticks every"):
        gzmp._gzmp.run_walk(walker, gzmp.Simulator(robot.model, dt=2e-3))


def test_progress_callback_can_stop_and_its_errors_propagate():
    robot, gen, sim, zref, feet = _inputs()
    seen: list[tuple[int, int]] = []

    def stop_after_one(done: int, total: int) -> bool:
        seen.append((done, total))
        return False

    log = gzmp._gzmp.run_walk(_walker(robot, gen, zref, feet), sim, progress=stop_after_one)
    assert seen == [(1000, len(feet.time))]
    assert len(log["channels"]["t"]) == 1000 and "stopped" in log["stop_reason"]

    def boom(done: int, total: int) -> bool:
        raise RuntimeError("from the callback")

    with pytest.raises(RuntimeError, match="from the callback"):
        gzmp._gzmp.run_walk(_walker(robot, gen, zref, feet), sim, progress=boom)


def test_controller_defaults_round_trip():
    d = controller_defaults()
    assert "left_foot" not in d and len(d["com"]) == 3  # the soles are the robot's
    robot, gen, sim, zref, feet = _inputs()
    walker = _walker(robot, gen, zref, feet, controller=d)
    log = gzmp._gzmp.run_walk(walker, sim, progress=lambda done, total: done < 1000)
    assert log["fell_at"] is None


def test_zmp_off_the_support_too_long_stops_the_walk_there() -> None:
    """The support criterion runs inside the loop: the walk ends at its detection time."""
    common = {"n_steps": 4, "push_angle": 1.5708, "push_start": 2.5, "push_end": 2.6,
              "outside_support_limit": 0.002}  # fmt: skip
    log, m = run("general_predicted", push=15.3, **common)
    assert m["fell"] and "support polygon" in m["stop_reason"]
    dt = log["dt"]
    assert m["fell_at_s"] == pytest.approx(log["t"][-1], abs=2 * dt)
    assert log["t"][-1] < 2.7 and m["outside_support_max_s"] >= 0.002
    kept, m_kept = run("general_predicted", push=12.0, **common)
    assert not m_kept["fell"] and kept["t"].shape == (6000,)
