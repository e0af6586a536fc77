"""gzmp.Simulator's actuators and feet (issue 15): what the implicit joint PD, the armature, the
effort limits, the applied torque and the feet given as data must show.

* Implicit PD: the torque that acted (``applied_torque``) replayed as explicit torques gives the
  same motion (in the air, where no contact couples to the PD); at small gains it agrees with
  the explicit PD to O(dt); it holds every cell of the robustness grid, where explicit torques
  diverge (the grid of the README).
* Armature: the simulated acceleration is that of the mass matrix plus the armature diagonal.
* Effort limits: clamped (flagged, counted), refused, or ignored, as asked.
* Feet as data: a sole box under the sole frame reproduces the URDF box feet; report order is the
  order given; only the feet collide with ``collisions="none"``.
"""

from __future__ import annotations

import numpy as np
import pytest

import gzmp
from gzmp.robots import urdf_path

DT = 1e-3
FEET = ["l_foot", "r_foot"]
SOLES = [{"frame": f, "size": [0.14, 0.08, 0.02]} for f in ("l_sole", "r_sole")]
GRID_KP = (30.0, 100.0, 300.0, 1000.0, 3000.0)
GRID_KD = (0.3, 1.0, 3.0, 10.0, 30.0)


@pytest.fixture(scope="module")
def model() -> gzmp.Model:
    return gzmp.robots.biped12().model


@pytest.fixture(scope="module")
def model0() -> gzmp.Model:
    return gzmp.Model.from_urdf(urdf_path("biped12"), gravity=[0.0, 0.0, 0.0])


def bent_knees(model: gzmp.Model) -> np.ndarray:
    q = model.neutral()
    q[2] = 0.4355992681111613 - 1e-4
    q[[9, 10, 11, 15, 16, 17]] = [-0.35, 0.7, -0.35, -0.35, 0.7, -0.35]
    return q


def neutral_stance(model: gzmp.Model) -> np.ndarray:
    q = model.neutral()
    q[2] = -model.frame_placement(q, "l_sole")[2, 3] - 1e-4
    return q


def stance_torques(model: gzmp.Model, q: np.ndarray) -> np.ndarray:
    """Joint torques of the static stance: g(q) − Σ Jᵀ f with the least-norm sole wrenches f
    that balance the floating base."""
    g = model.gravity(q)
    jac = np.vstack([model.frame_jacobian(q, s) for s in ("l_sole", "r_sole")])
    f = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    return g[6:] - jac[:, 6:].T @ f


def air_state(model0: gzmp.Model, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = model0.random_configuration(seed)
    q[2] += 10.0
    return q, rng.uniform(-1.0, 1.0, model0.nv)


def air_sim(model0: gzmp.Model, **kwargs) -> gzmp.Simulator:
    kwargs.setdefault("iterations", 1)
    return gzmp.Simulator(model0, dt=DT, gravity=[0, 0, 0], ground=False, **kwargs)


# ---------------------------------------------------------------------------------------------
# implicit PD and the applied torque


@pytest.mark.parametrize("kp, kd", [(50.0, 1.0), (3000.0, 30.0), (0.0, 30.0), (1e5, 1e3)])
def test_applied_torque_replayed_explicitly_gives_the_same_step(model0, kp, kd):
    """In the air with one solver iteration the implicit PD's force is exactly
    kp (q* − q − dt v⁺) + kd (v* − v⁺): from the same state, ``applied_torque`` applied as an
    explicit torque gives the same step to round-off, at every step of a run. (The motion is kept
    below 1 rad/s: above, rapier's Coriolis energy guard may choose differently for the two
    runs, a difference of rapier's Coriolis treatment, not of the torque.)"""
    q, v = air_state(model0, 1)
    v *= 0.1
    rng = np.random.default_rng(2)
    target = q[7:] + rng.uniform(-0.01, 0.01, 12)
    v_target = rng.uniform(-0.1, 0.1, 12)
    tau = rng.uniform(-1.0, 1.0, 12)
    implicit = air_sim(model0, effort_limit="ignore")
    explicit = air_sim(model0, effort_limit="ignore")
    implicit.reset(q, v)
    worst, fastest = 0.0, 0.0
    for _ in range(100):
        q0, v0 = implicit.q, implicit.v
        implicit.step(tau, q_target=target, v_target=v_target, kp=kp, kd=kd)
        explicit.reset(q0, v0)
        explicit.step(implicit.applied_torque)
        worst = max(worst, np.abs(implicit.v - explicit.v).max())
        fastest = max(fastest, np.abs(implicit.v).max())
    print(f"\nkp {kp:g}, kd {kd:g}: max |Δv| of the replay {worst:.2e} (max |v| {fastest:.2f})")
    assert fastest < 1.0
    assert worst < 1e-12
    # the PD acted: the applied torque is not the feed-forward
    assert np.abs(implicit.applied_torque - tau).max() > 1e-3


def test_applied_torque_is_the_momentum_change_at_any_speed(model0):
    """Stiff and fast (3000, 30 at ±0.3 rad from the target): Δv/dt of a step matches
    ``Model.aba`` with the applied torque to O(dt), as for explicit torques."""
    q, v = air_state(model0, 1)
    target = q[7:] + np.random.default_rng(2).uniform(-0.3, 0.3, 12)
    sim = air_sim(model0, effort_limit="ignore")
    sim.reset(q, v)
    worst = 0.0
    for _ in range(20):
        q0, v0 = sim.q, sim.v
        sim.step(None, q_target=target, kp=3000.0, kd=30.0)
        a = model0.aba(q0, v0, np.r_[np.zeros(6), sim.applied_torque])
        worst = max(worst, np.linalg.norm((sim.v - v0) / DT - a) / np.linalg.norm(a))
    print(f"\nstiff PD: max relative |Δv/dt − aba(τ_applied)| {worst:.2e}")
    assert worst < 5e-2


def test_implicit_pd_agrees_with_explicit_at_small_gains(model0):
    """At gains an explicit PD handles, the two differ by the implicit terms dt kp, dt kd: O(dt)."""
    q, v = air_state(model0, 3)
    target = q[7:] + 0.2
    errors = []
    for dt in (1e-3, 5e-4):
        a = gzmp.Simulator(model0, dt=dt, iterations=1, gravity=[0, 0, 0], ground=False)
        b = gzmp.Simulator(model0, dt=dt, iterations=1, gravity=[0, 0, 0], ground=False)
        a.reset(q, v)
        b.reset(q, v)
        for _ in range(round(0.2 / dt)):
            a.step(None, q_target=target, kp=5.0, kd=0.05)
            b.step(5.0 * (target - b.q[7:]) - 0.05 * b.v[6:])
        errors.append(np.abs(a.v - b.v).max() / np.abs(b.v).max())
    print(
        f"\nimplicit − explicit PD after 0.2 s (relative): dt 1 ms {errors[0]:.2e}, "
        f"0.5 ms {errors[1]:.2e}"
    )
    assert errors[0] < 0.1
    assert 0.4 * errors[0] < errors[1] < 0.6 * errors[0]  # first order in dt


def test_implicit_pd_holds_a_stiff_stance_where_explicit_diverges(model):
    """The issue's case: neutral pose, kp 300, kd 5 with gravity compensation — explicit torques
    diverge within 0.1 s, the implicit PD stands for 2 s with the feet loaded."""
    q0 = neutral_stance(model)
    ff = stance_torques(model, q0)
    # (effort limits off: clamped torques are bounded and cannot blow up)
    explicit = gzmp.Simulator(model, dt=DT, iterations=1, feet=FEET, effort_limit="ignore")
    explicit.reset(q0)
    with pytest.raises(gzmp.SimulationDivergedError):
        for _ in range(100):
            q, v = explicit.q, explicit.v
            explicit.step(ff + 300.0 * (q0[7:] - q[7:]) - 5.0 * v[6:])
    implicit = gzmp.Simulator(model, dt=DT, iterations=1, feet=FEET)
    implicit.reset(q0)
    log = implicit.run(lambda t, q, v: {"tau": ff, "q_target": q0[7:], "kp": 300.0, "kd": 5.0}, 2.0)
    fz = log["total_force"][-200:, 2].mean()
    print(f"\nimplicit kp 300, kd 5: ΣFz {fz:.3f} N vs Mg {model.mass * 9.81:.3f} N")
    assert abs(fz - model.mass * 9.81) < 5e-3 * model.mass * 9.81
    assert np.abs(log["q"][-1, 7:] - q0[7:]).max() < 1e-2
    # the log's tau is what acted: PD included, not the feed-forward alone
    np.testing.assert_array_equal(log["tau"][-1], implicit.applied_torque)
    assert np.abs(log["tau"] - ff).max() > 1e-3


def _stands(sim: gzmp.Simulator, q0: np.ndarray) -> bool:
    q = sim.q
    tilt = 2.0 * np.arcsin(min(1.0, float(np.linalg.norm(q[3:5]))))
    return bool(np.isfinite(q).all() and abs(q[2] - q0[2]) < 0.01 and tilt < 0.05)


# The one cell where the stance itself is unstable: at the bent-knee pose kp = 30 N·m/rad is
# below the gravitational stiffness of the upper body over the ankles, and the biped tips over
# slowly whatever the integrator (explicit torques too; MuJoCo tips the same way, more slowly:
# 0.24 rad after 6 s). A stable integrator must not blow up there, but cannot make it stand.
TIPS_OVER = {("bent knees", 30.0, 0.3)}


def test_robustness_grid(model):
    """Standing at the neutral and at the bent-knee pose under kp (q0 − q) − kd v plus the
    stance's gravity compensation for 2 s (dt 1 ms, 1 solver iteration, effort limits off):
    the implicit PD never diverges and stands in every cell of kp ∈ {30 … 3000} ×
    kd ∈ {0.3 … 30} but the physically unstable one (``TIPS_OVER``). Explicit torques diverge
    in many cells (the README lists them beside MuJoCo's result for the same cell, printed by
    ``benches/compare_simulators.py --grid``)."""
    n = round(2.0 / DT)
    falls, diverged = set(), []
    for pose, q0 in (("neutral", neutral_stance(model)), ("bent knees", bent_knees(model))):
        ff = stance_torques(model, q0)
        for kp in GRID_KP:
            for kd in GRID_KD:
                sim = gzmp.Simulator(
                    model, dt=DT, iterations=1, feet=FEET, collisions="none", effort_limit="ignore"
                )
                sim.reset(q0)
                for _ in range(n):  # a divergence raises: the test fails
                    sim.step(ff, q_target=q0[7:], kp=kp, kd=kd)
                if not _stands(sim, q0):
                    falls.add((pose, kp, kd))
                explicit = gzmp.Simulator(
                    model, dt=DT, iterations=1, feet=FEET, collisions="none", effort_limit="ignore"
                )
                explicit.reset(q0)
                try:
                    for _ in range(n):
                        q, v = explicit.q, explicit.v
                        explicit.step(ff + kp * (q0[7:] - q[7:]) - kd * v[6:])
                except gzmp.SimulationDivergedError:
                    diverged.append((pose, kp, kd, explicit.steps))
    print(f"\nimplicit PD: never diverges; tips over in {sorted(falls)}")
    print(f"explicit torques diverge in {len(diverged)} of 50 cells:")
    for cell in diverged:
        print("  {} kp {:g} kd {:g} at step {}".format(*cell))
    assert falls <= TIPS_OVER
    assert len(diverged) >= 10, "the grid should contain cells explicit torques cannot hold"


# ---------------------------------------------------------------------------------------------
# armature


def test_armature_adds_to_the_mass_matrix_diagonal(model0):
    """From rest with one substep the step's Δv/dt is (M + diag(0, armature))⁻¹ (τ − g) to
    O(dt²); per-joint values land on their joints."""
    q, _ = air_state(model0, 5)
    v = np.zeros(model0.nv)
    armature = np.linspace(0.001, 0.012, 12)
    tau = np.random.default_rng(6).uniform(-0.5, 0.5, 12)
    m = model0.crba(q) + np.diag(np.r_[np.zeros(6), armature])
    expected = np.linalg.solve(m, np.r_[np.zeros(6), tau] - model0.nonlinear_effects(q, v))
    without = np.linalg.solve(model0.crba(q), np.r_[np.zeros(6), tau])
    dt = 1e-4
    sim = gzmp.Simulator(
        model0, dt=dt, iterations=1, gravity=[0, 0, 0], ground=False, armature=armature
    )
    sim.reset(q, v)
    sim.step(tau)
    a = (sim.v - v) / dt
    err = np.linalg.norm(a - expected) / np.linalg.norm(expected)
    print(
        f"\narmature: relative error {err:.2e} (without armature it would be "
        f"{np.linalg.norm(without - expected) / np.linalg.norm(expected):.2e})"
    )
    assert err < 1e-5
    assert np.linalg.norm(without - expected) / np.linalg.norm(expected) > 0.01
    # a scalar is every joint's
    one = gzmp.Simulator(
        model0, dt=dt, iterations=1, gravity=[0, 0, 0], ground=False, armature=0.005
    )
    every = gzmp.Simulator(
        model0, dt=dt, iterations=1, gravity=[0, 0, 0], ground=False, armature=np.full(12, 0.005)
    )
    for s in (one, every):
        s.reset(q, v)
        s.step(tau)
    np.testing.assert_array_equal(one.v, every.v)


# ---------------------------------------------------------------------------------------------
# effort limits


def test_effort_limits_clamp_count_refuse_or_ignore(model):
    limits = model.effort_limits
    assert np.all(np.isfinite(limits))
    q0 = bent_knees(model)
    tau = np.zeros(12)
    tau[3] = 2.5 * limits[3]  # the left knee, beyond its limit
    tau[0] = -3.0 * limits[0]
    clamp = gzmp.Simulator(model, dt=DT, feet=FEET)
    clamp.reset(q0)
    clamp.step(tau)
    expected = tau.copy()
    expected[3], expected[0] = limits[3], -limits[0]
    np.testing.assert_array_equal(clamp.applied_torque, expected)
    np.testing.assert_array_equal(clamp.clamped, tau != 0)
    clamp.step(tau)
    assert clamp.clamp_counts.tolist() == [2, 0, 0, 2] + [0] * 8
    # the implicit PD is clamped too: a far target saturates the joint for the step
    target = q0[7:].copy()
    target[3] += 1.0
    clamp.step(None, q_target=target, kp=1000.0)
    assert clamp.clamped[3] and clamp.applied_torque[3] == limits[3]
    assert abs(clamp.applied_torque[0]) < limits[0]
    log = clamp.run(lambda t, q, v: tau, 0.005)
    assert log["clamped"].shape == (5, 12) and log["clamped"][:, 3].all()
    np.testing.assert_array_equal(log["tau"][:, 3], limits[3])
    clamp.reset(q0)
    assert clamp.clamp_counts.sum() == 0

    error = gzmp.Simulator(model, dt=DT, feet=FEET, effort_limit="error")
    error.reset(q0)
    name = model.joint_names[0]
    with pytest.raises(gzmp.InvalidArgumentError, match=f"{name}.*effort limit"):
        error.step(tau)
    assert error.steps == 0  # a refused step changes nothing
    np.testing.assert_array_equal(error.q, q0)
    error.step(np.clip(tau, -limits, limits))  # at the limit is fine

    ignore = gzmp.Simulator(model, dt=DT, feet=FEET, effort_limit="ignore")
    ignore.reset(q0)
    ignore.step(tau)
    np.testing.assert_array_equal(ignore.applied_torque, tau)
    assert not ignore.clamped.any()


# ---------------------------------------------------------------------------------------------
# feet as data, collisions


def _stand(model, **kwargs) -> tuple[gzmp.Simulator, dict]:
    q0 = bent_knees(model)
    sim = gzmp.Simulator(model, dt=DT, **kwargs)
    sim.reset(q0)
    log = sim.run(lambda t, q, v: 200.0 * (q0[7:] - q[7:]) - 5.0 * v[6:], 1.0)
    return sim, log


def test_sole_boxes_reproduce_the_urdf_feet(model):
    """biped12's feet are 0.14 × 0.08 × 0.02 m URDF boxes whose bottom face is centred on
    l_sole / r_sole: sole boxes given as data at those frames are the same geometry."""
    urdf, log_urdf = _stand(model, feet=FEET)
    sole, log_sole = _stand(model, feet=SOLES)
    assert sole.feet == ["l_sole", "r_sole"]
    diff = np.abs(log_urdf["q"] - log_sole["q"]).max()
    print(f"\nsole boxes vs URDF boxes: max |Δq| over 1 s {diff:.2e}")
    assert diff < 1e-9
    np.testing.assert_allclose(log_sole["foot_force"], log_urdf["foot_force"], atol=1e-6)
    for f, g in zip(sole.feet, urdf.feet, strict=True):
        assert sole.contacts[f]["points"] == urdf.contacts[g]["points"] == 4
    # a sole replaces the URDF shapes of its body: not 8 points per foot with "all"
    both, _ = _stand(model, feet=SOLES, collisions="all")
    assert both.total_contact["points"] == 8


def test_report_order_is_the_order_given_and_mixed_feet(model):
    sim, log = _stand(model, feet=["r_foot", {"frame": "l_sole", "size": [0.14, 0.08]}])
    assert sim.feet == ["r_foot", "l_sole"]
    assert list(sim.contacts) == ["r_foot", "l_sole"]
    right = model.frame_placement(sim.q, "r_sole")[:3, 3]
    assert np.linalg.norm(sim.contacts["r_foot"]["cop"][:2] - right[:2]) < 0.05
    assert log["foot_force"].shape == (1000, 2, 3)


def test_only_the_feet_collide_with_collisions_none(model):
    """Upside down with the pelvis box in the ground and the feet in the air: a contact with
    "all", none with "none" (only the feet collide)."""
    q = model.neutral()
    q[2] = 0.03
    q[3:7] = [1.0, 0.0, 0.0, 0.0]  # turned 180° about x
    counts = {}
    for mode in ("all", "none"):
        sim = gzmp.Simulator(model, dt=DT, feet=FEET, collisions=mode)
        sim.reset(q)
        sim.step()
        counts[mode] = sim.total_contact["points"]
    print(f"\ncontact points lying down: {counts}")
    assert counts["all"] > 0 and counts["none"] == 0
    # standing, both give the same (bitwise): the other links never touch the ground
    _, a = _stand(model, feet=FEET, collisions="all")
    _, b = _stand(model, feet=FEET, collisions="none")
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"feet": "l_foot"}, "list"),
        ({"feet": [3]}, r"feet\[0\]"),
        ({"feet": [{"frame": "l_sole"}]}, "size"),
        ({"feet": [{"size": [0.1, 0.1]}]}, "frame"),
        ({"feet": [{"frame": "l_sole", "size": [0.1]}]}, "size"),
        ({"feet": [{"frame": "l_sole", "size": [0.1, -0.1]}]}, "size"),
        ({"feet": [{"frame": "l_sole", "size": [0.1, 0.1], "offset": [0, 0]}]}, "offset"),
        ({"feet": [{"frame": "l_sole", "size": [0.1, 0.1], "colour": 1}]}, "colour"),
        ({"feet": [{"frame": "nose", "size": [0.1, 0.1]}]}, "nose"),
        ({"feet": ["l_sole", {"frame": "l_sole", "size": [0.1, 0.1]}]}, "twice"),
        ({"collisions": "some"}, "collisions"),
        ({"effort_limit": "soft"}, "effort_limit"),
        ({"armature": np.ones(3)}, "armature"),
        ({"armature": [-1.0] * 12}, "armature"),
    ],
)
def test_bad_feet_and_actuator_settings_are_refused(model, kwargs, needle):
    with pytest.raises(gzmp.InvalidArgumentError, match=needle):
        gzmp.Simulator(model, **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"kp": 100.0}, "q_target"),
        ({"q_target": np.zeros(11), "kp": 1.0}, "q_target"),
        ({"q_target": np.zeros(12), "kp": -1.0}, "kp"),
        ({"q_target": np.zeros(12), "kp": np.ones(3)}, "kp"),
        ({"kd": np.nan}, "kd"),
        ({"v_target": np.zeros(13)}, "v_target"),
        ({"q_target": np.full(12, np.inf), "kp": 1.0}, "q_target"),
    ],
)
def test_bad_pd_arguments_are_refused_and_change_nothing(model, kwargs, needle):
    sim = gzmp.Simulator(model, dt=DT, feet=FEET)
    q0 = bent_knees(model)
    sim.reset(q0)
    with pytest.raises(gzmp.InvalidArgumentError, match=needle):
        sim.step(None, **kwargs)
    assert sim.steps == 0
    np.testing.assert_array_equal(sim.q, q0)


def test_controller_dict_is_checked(model):
    sim = gzmp.Simulator(model, dt=DT, feet=FEET)
    sim.reset(bent_knees(model))
    with pytest.raises(gzmp.InvalidArgumentError, match="speed"):
        sim.run(lambda t, q, v: {"speed": 1.0}, 0.01)
    with pytest.raises(gzmp.InvalidArgumentError, match="q_target"):
        sim.run(lambda t, q, v: {"kp": 1.0}, 0.01)
