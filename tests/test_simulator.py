"""gzmp.Simulator (issue 4): what the rapier simulation of the biped must show.

* Standing on a joint PD: settles, Σ F_z = M g, the measured ZMP under the COM, both feet down;
  reset/readback of q, v in gzmp's (Pinocchio's) convention.
* Torque application: in the air without gravity, Δv/dt after one step matches ``Model.aba``
  and the difference shrinks with dt (first order; Richardson extrapolation removes it).
* Physical consistency over a swaying motion with both feet down: the measured ZMP and ground
  force equal those of Newton–Euler applied to the COM and centroidal momentum from ``Model``,
  with and without pushes and the random disturbance.
* Pushes act where (point on the link) and when (time window) asked; the random disturbance is
  reproducible from its seed, bounded and held between resampling instants.
* Bad input, missing feet and blow-ups give clear gzmp errors.

Alignment used for the finite differences: a log row j is the state after step j, and its
contact force is the solver impulse of step j divided by dt, so it pairs with the momentum
change (h_j − h_{j−1}) / dt. A central difference at row j spans steps j and j + 1 and pairs with
the mean of those two measurements.
"""

from __future__ import annotations

import numpy as np
import pytest

import gzmp
from gzmp.robots import urdf_path

DT = 1e-3
G = 9.81
GRAVITY = np.array([0.0, 0.0, -G])
KP, KD = 200.0, 5.0
FEET = ["l_foot", "r_foot"]  # the links whose URDF collision boxes are the feet
STAND_Z = 0.4355992681111613 - 1e-4  # soles 0.1 mm above the ground
HIP_ROLL = (1, 7)  # tau / joint indices (q index − 7)
ANKLE_ROLL = (5, 11)


# ---------------------------------------------------------------------------------------------
# helpers and fixtures


@pytest.fixture(scope="module")
def model() -> gzmp.Model:
    return gzmp.robots.biped12().model


@pytest.fixture(scope="module")
def model0() -> gzmp.Model:
    """The biped without gravity (for the in-air torque checks)."""
    return gzmp.Model.from_urdf(urdf_path("biped12"), gravity=[0.0, 0.0, 0.0])


def standing_q(model: gzmp.Model) -> np.ndarray:
    q = model.neutral()
    q[2] = STAND_Z
    for i in (9, 15):
        q[i] = -0.35
    for i in (10, 16):
        q[i] = 0.7
    for i in (11, 17):
        q[i] = -0.35
    return q


def pd(q_ref: np.ndarray):
    def controller(t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return KP * (q_ref[7:] - q[7:]) - KD * v[6:]

    return controller


def standing_sim(model: gzmp.Model, **kwargs) -> gzmp.Simulator:
    kwargs.setdefault("feet", FEET)
    sim = gzmp.Simulator(model, dt=DT, **kwargs)
    sim.reset(standing_q(model))
    return sim


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def assert_logs_identical(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=f"log[{key!r}] differs")


def newton_euler(model: gzmp.Model, log: dict) -> dict:
    """Ground force and ZMP from the motion alone (flat ground at z = 0).

    With F the ground force, F_e the external force at r_e and K the angular momentum about the
    COM c: M c̈ = F + F_e + M g and K̇ = (p − c) × F + τ_n ẑ + (r_e − c) × F_e, p the ZMP
    (p_z = 0, no horizontal moment about it). Solving the x and y rows for p:
        p_x = c_x − (c_z F_x + K̇_y') / F_z,  p_y = c_y − (c_z F_y − K̇_x') / F_z,
    K̇' = K̇ − (r_e − c) × F_e. Pushes act at the pelvis origin q[0:3] of the state before the
    step (the point every test here uses).
    """
    q, v = log["q"], log["v"]
    m = model.mass
    c = model.center_of_mass(q)
    h = model.centroidal_momentum(q, v)
    ext = log["external_force"]
    out: dict = {}
    # Step-aligned: rows j = 1..N−1 (momentum change over step j).
    hd = np.diff(h, axis=0) / DT
    fe = ext[1:]
    cm = 0.5 * (c[1:] + c[:-1])
    force = hd[:, :3] - m * GRAVITY - fe
    kd = hd[:, 3:] - np.cross(q[:-1, :3] - cm, fe)
    out["force"] = force
    out["force_no_ext"] = hd[:, :3] - m * GRAVITY
    out["zmp"] = np.column_stack(
        [
            cm[:, 0] - (cm[:, 2] * force[:, 0] + kd[:, 1]) / force[:, 2],
            cm[:, 1] - (cm[:, 2] * force[:, 1] - kd[:, 0]) / force[:, 2],
        ]
    )
    out["measured_force"] = log["total_force"][1:]
    out["measured_zmp"] = log["zmp"][1:, :2]
    # Central differences at rows j = 1..N−2, against the mean of steps j and j + 1.
    hc = (h[2:] - h[:-2]) / (2 * DT)
    fe2 = 0.5 * (ext[1:-1] + ext[2:])
    cc = c[1:-1]
    fc = hc[:, :3] - m * GRAVITY - fe2
    kc = hc[:, 3:] - 0.5 * (
        np.cross(q[:-2, :3] - cc, ext[1:-1]) + np.cross(q[1:-1, :3] - cc, ext[2:])
    )
    out["force_central"] = fc
    out["zmp_central"] = np.column_stack(
        [
            cc[:, 0] - (cc[:, 2] * fc[:, 0] + kc[:, 1]) / fc[:, 2],
            cc[:, 1] - (cc[:, 2] * fc[:, 1] - kc[:, 0]) / fc[:, 2],
        ]
    )
    f1, f2 = log["total_force"][1:-1], log["total_force"][2:]
    p1, p2 = log["zmp"][1:-1, :2], log["zmp"][2:, :2]
    out["measured_force_central"] = 0.5 * (f1 + f2)
    w1, w2 = f1[:, 2:3], f2[:, 2:3]
    out["measured_zmp_central"] = (p1 * w1 + p2 * w2) / (w1 + w2)
    return out


@pytest.fixture(scope="module")
def standing(model):
    """A standing run of 1.5 s (read only)."""
    sim = standing_sim(model)
    log = sim.run(pd(standing_q(model)), 1.5)
    return sim, log


# ---------------------------------------------------------------------------------------------
# 1. standing, reset and readback


def test_reset_reads_back_the_standing_state(model):
    q0 = standing_q(model)
    sim = gzmp.Simulator(model, dt=DT, feet=FEET)
    sim.reset(q0)
    np.testing.assert_allclose(sim.q, q0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.v, np.zeros(model.nv), rtol=0, atol=1e-12)
    assert sim.time == 0.0
    assert sim.steps == 0
    assert sim.dt == DT
    assert sim.feet == ["l_foot", "r_foot"]
    assert sim.joint_names == model.joint_names
    assert np.isnan(sim.zmp).all()  # nothing measured before the first step
    np.testing.assert_array_equal(sim.external_force, np.zeros(3))


@pytest.mark.parametrize("seed", range(6))
def test_reset_reads_back_same_configuration_and_velocity(model, seed):
    """Random base pose (anywhere, any orientation), random joints and velocities: q names the
    same configuration (Model.difference = 0) and v comes back exactly."""
    rng = np.random.default_rng(seed)
    q = model.random_configuration(seed)
    q[:3] = rng.uniform(-3.0, 3.0, 3)
    v = rng.uniform(-2.0, 2.0, model.nv)
    sim = gzmp.Simulator(model, dt=DT)
    sim.reset(q, v)
    np.testing.assert_allclose(model.difference(q, sim.q), 0.0, atol=1e-12)
    np.testing.assert_allclose(sim.v, v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.q[:3], q[:3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.q[7:], q[7:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_reset_reads_back_q_exactly(model, seed):
    """The readback is the very q that was set, quaternion sign included (q and −q are the same
    rotation, but a user comparing or differencing q arrays sees a jump)."""
    rng = np.random.default_rng(seed)
    q = model.random_configuration(seed)
    q[:3] = rng.uniform(-3.0, 3.0, 3)
    sim = gzmp.Simulator(model, dt=DT)
    sim.reset(q)
    np.testing.assert_allclose(
        sim.q, q, rtol=0, atol=1e-12, err_msg=f"set quaternion {q[3:7]}, read {sim.q[3:7]}"
    )


def test_standing_settles_with_weight_on_both_feet(model, standing):
    sim, log = standing
    m = model.mass
    last = slice(-200, None)
    fz = log["total_force"][last, 2]
    force_error = (fz.mean() - m * G) / (m * G)
    c = model.center_of_mass(log["q"][last])
    offset = log["zmp"][last, :2] - c[:, :2]
    vmax = np.abs(log["v"][last]).max()
    print(
        f"\nstanding: ΣFz = {fz.mean():.4f} N vs Mg = {m * G:.4f} N ({force_error:+.2e}); "
        f"ZMP − COM (mean) = {offset.mean(0) * 1e3} mm, max |.| = {np.abs(offset).max(0) * 1e3} mm;"
        f" max |v| over the last 0.2 s = {vmax:.2e}"
    )
    assert abs(force_error) < 5e-3
    assert np.abs(offset).max() < 2e-3
    assert vmax < 5e-3, "not settled"
    assert np.ptp(fz) < 1e-2 * m * G
    assert log["in_contact"].shape == (1500, 2)
    assert log["in_contact"][100:].all()
    for foot in sim.feet:
        d = sim.contacts[foot]
        assert d["in_contact"]
        assert d["points"] >= 3, f"{foot}: {d['points']} contact points"
        # the foot's CoP lies on its sole, inside the 0.14 × 0.08 m box footprint
        sole = model.frame_placement(sim.q, foot.replace("foot", "sole"))
        local = sole[:3, :3].T @ (d["cop"] - sole[:3, 3])
        assert abs(local[0]) <= 0.07 and abs(local[1]) <= 0.04 and abs(local[2]) < 1e-9
        assert abs(d["force"][2] - m * G / 2) < 0.05 * m * G  # symmetric stance: half each
    total = sim.total_contact
    assert total["points"] == sum(sim.contacts[f]["points"] for f in sim.feet)
    np.testing.assert_allclose(
        total["force"], sum(sim.contacts[f]["force"] for f in sim.feet), atol=1e-9
    )
    np.testing.assert_array_equal(sim.zmp, total["cop"])
    # on flat ground the moment about the CoP is vertical: horizontal part ≪ Fz · 1 mm
    moment_xy = np.linalg.norm(total["moment"][:2])
    print(f"horizontal moment about the CoP: {moment_xy:.2e} N·m ({moment_xy / fz[-1]:.2e} m)")
    assert moment_xy < 5e-4 * fz[-1]


def test_run_log_shapes_and_time(model, standing):
    sim, log = standing
    n = 1500
    assert sim.steps == n
    assert sim.time == pytest.approx(n * DT, abs=1e-9)
    np.testing.assert_allclose(log["time"], DT * np.arange(1, n + 1), atol=1e-9)
    shapes = {
        "q": (n, 19),
        "v": (n, 18),
        "tau": (n, 12),
        "zmp": (n, 3),
        "total_force": (n, 3),
        "foot_force": (n, 2, 3),
        "foot_cop": (n, 2, 3),
        "in_contact": (n, 2),
        "external_force": (n, 3),
    }
    for key, shape in shapes.items():
        assert log[key].shape == shape, key
    # the logged torque is what the controller returned for the state before the step
    q_before = np.vstack([standing_q(model), log["q"][:-1]])
    v_before = np.vstack([np.zeros(18), log["v"][:-1]])
    expected = KP * (standing_q(model)[7:] - q_before[:, 7:]) - KD * v_before[:, 6:]
    np.testing.assert_allclose(log["tau"], expected, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log["q"][-1], sim.q)


# ---------------------------------------------------------------------------------------------
# 2. torque application: Δv/dt in the air against Model.aba


def one_step_acceleration(model0, q, v, tau, dt, iterations, point_forces=()):
    sim = gzmp.Simulator(model0, dt=dt, iterations=iterations, gravity=[0, 0, 0], ground=False)
    sim.reset(q, v)
    for link, force, point in point_forces:
        sim.apply_force(link, force, point, duration=1.0)
    v0 = sim.v
    sim.step(tau)
    return (sim.v - v0) / dt, sim


def random_air_state(model0, seed, v_scale=1.0, tau_scale=2.0):
    rng = np.random.default_rng(100 + seed)
    q = model0.random_configuration(seed)
    q[:3] = rng.uniform(-2.0, 2.0, 3) + np.array([0.0, 0.0, 10.0])
    v = v_scale * rng.uniform(-1.0, 1.0, model0.nv)
    tau = tau_scale * rng.uniform(-1.0, 1.0, 12)
    return q, v, tau


@pytest.mark.parametrize("iterations", [1, 4])
def test_torques_match_aba_and_converge_with_dt(model0, iterations):
    """Random q (base anywhere), v ∈ U[−1, 1]^18, τ ∈ U[−2, 2]^12 N·m, no gravity, no ground.

    Both sides use the same v convention (base twist in the base frame), whose time derivative
    is exactly what ABA returns, so (v₁ − v₀)/dt → aba(q₀, v₀, τ) with an O(dt) error: rapier
    integrates its own coordinates (world COM velocity, world ω) with symplectic Euler, keeps
    the world-frame torque pairs fixed over the substeps and we read v back in the rotated base
    frame. That error is ∝ dt (≈ 1e-3 relative at dt = 1 ms for |v| ~ 1); Richardson
    extrapolation 2 a(dt/2) − a(dt) cancels it and leaves O(dt²), which proves the limit is ABA.
    """
    dts = (1e-3, 5e-4, 2.5e-4)
    errors = {dt: [] for dt in dts}
    rich_coarse, rich_fine = [], []
    for seed in range(3):
        q, v, tau = random_air_state(model0, seed)
        a = model0.aba(q, v, np.r_[np.zeros(6), tau])
        est = {dt: one_step_acceleration(model0, q, v, tau, dt, iterations)[0] for dt in dts}
        for dt in dts:
            errors[dt].append(rel(est[dt], a))
        rich_coarse.append(rel(2 * est[5e-4] - est[1e-3], a))
        rich_fine.append(rel(2 * est[2.5e-4] - est[5e-4], a))
    worst = {dt: max(e) for dt, e in errors.items()}
    print(
        f"\niterations={iterations}: max relative |Δv/dt − aba| / |aba| "
        + ", ".join(f"dt={dt:g}: {e:.3e}" for dt, e in worst.items())
        + f"; Richardson (1e-3, 5e-4): {max(rich_coarse):.2e}, (5e-4, 2.5e-4): {max(rich_fine):.2e}"
    )
    assert worst[5e-4] < 0.6 * worst[1e-3]
    assert worst[2.5e-4] < 0.6 * worst[5e-4]
    assert worst[1e-3] < 3e-3
    assert worst[2.5e-4] < 1e-3
    # the residual is first order: extrapolation removes it and what is left is O(dt²)
    assert max(rich_fine) < 0.35 * max(rich_coarse)
    assert max(rich_fine) < 0.5 * worst[2.5e-4]
    if iterations == 1:
        assert max(rich_fine) < 1e-5


def test_torques_from_rest_are_exact_to_second_order(model0):
    """At v = 0 with one substep the only error left is the O(dt²) motion within the step."""
    for seed in range(3):
        q, _, tau = random_air_state(model0, seed)
        v = np.zeros(model0.nv)
        a = model0.aba(q, v, np.r_[np.zeros(6), tau])
        e1 = rel(one_step_acceleration(model0, q, v, tau, 1e-3, 1)[0], a)
        e2 = rel(one_step_acceleration(model0, q, v, tau, 5e-4, 1)[0], a)
        print(f"\nseed {seed}, v = 0: dt=1e-3 {e1:.2e}, dt=5e-4 {e2:.2e}")
        assert e1 < 1e-5
        assert e2 < 0.35 * e1


def test_each_joint_torque_drives_its_own_joint(model0):
    q, _, _ = random_air_state(model0, 7)
    v = np.zeros(model0.nv)
    for j in range(12):
        tau = np.zeros(12)
        tau[j] = 0.5
        a = model0.aba(q, v, np.r_[np.zeros(6), tau])
        a_sim, _ = one_step_acceleration(model0, q, v, tau, 1e-4, 1)
        assert rel(a_sim, a) < 1e-5, model0.joint_names[j]


def test_push_acts_at_the_point_asked(model0):
    """A force at a body point (body frame) equals the body wrench f_ext = (Rᵀ F, p × Rᵀ F)
    of Model.aba; ignoring the point's moment would be off by ~100 %."""
    q, _, _ = random_air_state(model0, 3)
    v = np.zeros(model0.nv)
    names = model0.body_names
    force = np.array([3.0, -2.0, 4.0])
    for link, point in (
        ("pelvis", [0.05, -0.08, 0.03]),
        ("l_foot", [0.06, 0.03, -0.04]),
        ("r_shank", [0.0, 0.02, -0.1]),
    ):
        point = np.array(point)
        a_sim, sim = one_step_acceleration(
            model0, q, v, np.zeros(12), 1e-4, 1, [(link, force, point)]
        )
        np.testing.assert_array_equal(sim.external_force, force)
        rot = model0.frame_placement(q, link)[:3, :3]
        f_ext = np.zeros((len(names), 6))
        k = names.index(link)
        f_ext[k, :3] = rot.T @ force
        f_ext[k, 3:] = np.cross(point, rot.T @ force)
        a = model0.aba(q, v, np.zeros(18), f_ext)
        f_ext[k, 3:] = 0.0
        a_no_moment = model0.aba(q, v, np.zeros(18), f_ext)
        assert rel(a_sim, a) < 1e-6, link
        assert rel(a_sim, a_no_moment) > 0.1, link


# ---------------------------------------------------------------------------------------------
# 3. physical consistency: measured ZMP and force against Newton–Euler of the motion


def sway_log(model, disturbance: str) -> dict:
    """0.5 s of standing, then 2 s of lateral sway: hip roll +θ, ankle roll −θ on both legs,
    θ = 0.05 sin(2π t) rad (ramped in over 0.5 s), both feet staying flat on the ground."""
    q0 = standing_q(model)
    sim = standing_sim(model)
    sim.run(pd(q0), 0.5)
    t0 = sim.time
    if disturbance == "push_x":
        sim.apply_force("pelvis", [5.0, 0.0, 0.0], start=t0 + 0.6, duration=0.3)
    elif disturbance == "push_y":
        sim.apply_force("pelvis", [0.0, 5.0, 0.0], start=t0 + 0.6, duration=0.3)
    elif disturbance == "random":
        sim.set_random_disturbance(seed=3)

    def controller(t, q, v):
        s = t - t0
        theta = 0.05 * np.sin(2 * np.pi * s) * min(1.0, s / 0.5)
        target = q0[7:].copy()
        target[list(HIP_ROLL)] += theta
        target[list(ANKLE_ROLL)] -= theta
        return KP * (target - q[7:]) - KD * v[6:]

    return sim.run(controller, 2.0)


@pytest.mark.parametrize("disturbance", ["none", "push_x", "push_y", "random"])
def test_measured_zmp_and_force_match_newton_euler(model, disturbance):
    log = sway_log(model, disturbance)
    assert log["in_contact"].all(), "a foot left the ground: there would be impacts"
    ne = newton_euler(model, log)
    mg = model.mass * G
    zmp_rms = [rms(ne["zmp"][:, i] - ne["measured_zmp"][:, i]) for i in range(2)]
    zmp_max = np.abs(ne["zmp"] - ne["measured_zmp"]).max(0)
    force_rms = rms(np.linalg.norm(ne["force"] - ne["measured_force"], axis=1))
    zmp_c = [rms(ne["zmp_central"][:, i] - ne["measured_zmp_central"][:, i]) for i in range(2)]
    force_c = rms(np.linalg.norm(ne["force_central"] - ne["measured_force_central"], axis=1))
    sway = np.ptp(log["zmp"][:, 1])
    print(
        f"\n{disturbance}: ZMP sway {sway * 1e3:.1f} mm; step-aligned ZMP RMS (x, y) = "
        f"({zmp_rms[0] * 1e3:.4f}, {zmp_rms[1] * 1e3:.4f}) mm, max ({zmp_max[0] * 1e3:.3f}, "
        f"{zmp_max[1] * 1e3:.3f}) mm; force RMS {force_rms:.4f} N = {force_rms / mg:.2e} Mg | "
        f"central: ZMP RMS ({zmp_c[0] * 1e3:.4f}, {zmp_c[1] * 1e3:.4f}) mm, "
        f"force RMS {force_c / mg:.2e} Mg"
    )
    assert sway > 0.05, "the motion should move the ZMP by several centimetres"
    assert max(zmp_rms) <= 5e-3
    assert max(zmp_c) <= 5e-3
    assert force_rms <= 1e-2 * mg
    assert force_c <= 1e-2 * mg
    ext = log["external_force"][1:]
    if disturbance != "none":
        pushed = np.any(ext != 0, axis=1)
        assert pushed.sum() > 100
        # the external force is really in the balance: dropping it leaves a residual ≈ |F_e|
        miss = np.linalg.norm(ne["force_no_ext"] - ne["measured_force"], axis=1)[pushed]
        assert rms(miss) > 10 * force_rms
        assert rms(miss) == pytest.approx(rms(np.linalg.norm(ext[pushed], axis=1)), rel=0.05)


# ---------------------------------------------------------------------------------------------
# 4. pushes: when and where; the random disturbance


def test_push_is_on_exactly_inside_its_window(model):
    sim = standing_sim(model)
    force = np.array([5.0, -1.0, 0.5])
    sim.apply_force("pelvis", force, start=0.2, duration=0.3)
    log = sim.run(pd(standing_q(model)), 0.7)
    ext = log["external_force"]
    step_start = log["time"] - DT  # a row's force acted during the step starting then
    on = np.any(ext != 0, axis=1)
    print(f"\npush rows: {on.sum()} (first at step start {step_start[on][0]:.6f} s)")
    np.testing.assert_array_equal(np.flatnonzero(on), np.arange(200, 500))
    np.testing.assert_array_equal(ext[on], np.broadcast_to(force, (300, 3)))
    assert sim.external_force.tolist() == [0.0, 0.0, 0.0]


def test_push_start_defaults_to_now(model):
    sim = standing_sim(model)
    controller = pd(standing_q(model))
    sim.run(controller, 0.1)
    sim.apply_force("pelvis", [0.0, 3.0, 0.0], duration=0.05)
    log = sim.run(controller, 0.1)
    on = np.any(log["external_force"] != 0, axis=1)
    np.testing.assert_array_equal(np.flatnonzero(on), np.arange(50))


def test_push_default_duration_is_forever(model):
    """The stubs: ``duration`` defaults to forever."""
    sim = standing_sim(model)
    sim.apply_force("pelvis", [2.0, 0.0, 0.0])
    log = sim.run(pd(standing_q(model)), 0.05)
    assert np.all(log["external_force"][:, 0] == 2.0)


@pytest.mark.parametrize("axis", [0, 1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sustained_push_shifts_cop_by_f_h_over_mg(model, axis, sign):
    """Static balance with a horizontal push F at height h: p − c = F h / (M g) (in the direction
    of the push). 5 N at the pelvis (h ≈ 0.434 m) gives ≈ 13.5 mm."""
    sim = standing_sim(model)
    force = np.zeros(3)
    force[axis] = 5.0 * sign
    sim.apply_force("pelvis", force, start=0.5, duration=1.0)
    log = sim.run(pd(standing_q(model)), 1.5)
    zmp = log["zmp"][:, axis]
    c = model.center_of_mass(log["q"])[:, axis]
    before, during = slice(400, 500), slice(1100, 1500)
    shift = (zmp[during] - c[during]).mean() - (zmp[before] - c[before]).mean()
    h = log["q"][during, 2].mean()
    predicted = force[axis] * h / (model.mass * G)
    peak = np.abs(zmp[500:800] - zmp[before].mean()).max()
    moved = zmp[during].mean() - zmp[before].mean()
    print(
        f"\npush {force}: CoP − COM shift {shift * 1e3:+.2f} mm vs F h/(M g) = "
        f"{predicted * 1e3:+.2f} mm; CoP itself moved {moved * 1e3:+.2f} mm, "
        f"transient peak {peak * 1e3:.1f} mm"
    )
    assert np.sign(shift) == np.sign(force[axis])
    assert shift == pytest.approx(predicted, rel=0.25)
    # the push acts during the steps starting in [0.5, 1.5) s and only then
    on = np.any(log["external_force"] != 0, axis=1)
    np.testing.assert_array_equal(np.flatnonzero(on), np.arange(500, 1500))


def disturbance_log(model, seed, duration=1.0, **kwargs):
    sim = standing_sim(model)
    sim.set_random_disturbance(seed=seed, **kwargs)
    return sim, sim.run(pd(standing_q(model)), duration)


def test_random_disturbance_reproducible_from_seed(model):
    _, a = disturbance_log(model, 7)
    _, b = disturbance_log(model, 7)
    _, c = disturbance_log(model, 8)
    assert_logs_identical(a, b)  # bitwise
    assert not np.array_equal(a["external_force"], c["external_force"])
    assert not np.array_equal(a["q"], c["q"])


def test_random_disturbance_values_and_holding(model):
    amplitude, period, probability = 8.0, 0.005, 0.5
    sim, log = disturbance_log(
        model, 11, amplitude=amplitude, period=period, probability=probability
    )
    ext = log["external_force"]
    n = len(ext)
    assert np.all(np.abs(ext[:, :2]) <= amplitude)
    assert np.all(ext[:, 2] == 0.0)
    assert np.abs(ext[:, :2]).max() > 0.8 * amplitude  # it uses the range
    # values change only at the steps that start on a multiple of the period (row j's step
    # starts at j·dt), and there a new one is drawn with probability 0.5
    changed = np.flatnonzero(np.any(np.diff(ext, axis=0) != 0, axis=1)) + 1
    per = round(period / DT)
    assert set((changed % per).tolist()) <= {0}
    instants = n // per - 1
    print(f"\ndisturbance: {len(changed)} changes at {instants} resampling instants")
    assert (probability - 0.15) * instants < len(changed) < (probability + 0.15) * instants
    # fx and fy are drawn independently: both change together, and cover both signs
    d = np.diff(ext, axis=0)[changed - 1]
    assert np.all(d[:, 0] != 0) and np.all(d[:, 1] != 0)
    assert (ext[:, 0] > 0).any() and (ext[:, 0] < 0).any()
    assert (ext[:, 1] > 0).any() and (ext[:, 1] < 0).any()
    # reset restarts the sequence from its seed
    sim.reset(standing_q(model))
    again = sim.run(pd(standing_q(model)), 1.0)
    np.testing.assert_array_equal(again["external_force"], ext)


def test_random_disturbance_period_not_a_multiple_of_dt(model):
    """period 3.5 ms with dt = 1 ms: a value changes only on the first step starting at or after
    a multiple of the period."""
    period = 0.0035
    _, log = disturbance_log(model, 5, duration=0.3, period=period, probability=1.0)
    ext = log["external_force"]
    changed = np.flatnonzero(np.any(np.diff(ext, axis=0) != 0, axis=1)) + 1
    starts = changed * DT
    k = np.floor(starts / period + 1e-9)  # the last resampling instant at or before the step
    assert np.all(k * period > starts - DT + 1e-12)  # ... falls after the previous step start
    # with probability 1 every instant draws: one change per instant in the run
    assert len(changed) == len(np.unique(k)) == int(np.floor((0.3 - DT) / period - 1e-9))


# ---------------------------------------------------------------------------------------------
# 5. bad input, missing feet, blow-ups


NO_FEET_URDF = """<robot name="blob">
  <link name="body">
    <inertial><origin xyz="0 0 0"/><mass value="2"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
  </link>
  <link name="paw">
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><box size="0.1 0.05 0.02"/></geometry></collision>
  </link>
  <joint name="j" type="revolute">
    <parent link="body"/><child link="paw"/><origin xyz="0 0 -0.05"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
  </joint>
</robot>"""


def _bad_q(model, what):
    q = standing_q(model)
    if what == "short":
        return q[:-1]
    if what == "unnormalized":
        q[3:7] = [0.1, 0.0, 0.0, 1.2]
        return q
    q[0] = np.nan
    return q


BAD_CALLS = {
    "tau too short": (lambda s, m: s.step(np.zeros(11)), "tau"),
    "tau too long": (lambda s, m: s.step(np.zeros(13)), "tau"),
    "tau 2-D": (lambda s, m: s.step(np.zeros((12, 1))), "tau"),
    "tau NaN": (lambda s, m: s.step(np.r_[np.zeros(3), np.nan, np.zeros(8)]), "tau"),
    "tau inf": (lambda s, m: s.step(np.r_[np.inf, np.zeros(11)]), "tau"),
    "q wrong length": (lambda s, m: s.reset(_bad_q(m, "short")), "q"),
    "q unnormalized quaternion": (lambda s, m: s.reset(_bad_q(m, "unnormalized")), "quaternion"),
    "q NaN": (lambda s, m: s.reset(_bad_q(m, "nan")), "q"),
    "v wrong length": (lambda s, m: s.reset(standing_q(m), np.zeros(17)), "v"),
    "v NaN": (lambda s, m: s.reset(standing_q(m), np.r_[np.nan, np.zeros(17)]), "v"),
    "unknown link": (lambda s, m: s.apply_force("nose", [1.0, 0.0, 0.0]), "nose"),
    "negative duration": (
        lambda s, m: s.apply_force("pelvis", [1.0, 0.0, 0.0], duration=-1.0),
        "duration",
    ),
    "force wrong shape": (lambda s, m: s.apply_force("pelvis", [1.0, 0.0]), "force"),
    "force NaN": (lambda s, m: s.apply_force("pelvis", [np.nan, 0.0, 0.0], duration=1), "force"),
    "disturbance unknown link": (lambda s, m: s.set_random_disturbance(link="nose"), "nose"),
    "disturbance period": (lambda s, m: s.set_random_disturbance(period=0.0), "period"),
    "disturbance probability": (
        lambda s, m: s.set_random_disturbance(probability=1.5),
        "probability",
    ),
    "controller tau length": (lambda s, m: s.run(lambda t, q, v: np.zeros(3), 0.01), "tau"),
    "controller tau NaN": (lambda s, m: s.run(lambda t, q, v: np.full(12, np.nan), 0.01), "tau"),
    "run negative duration": (lambda s, m: s.run(lambda t, q, v: np.zeros(12), -1.0), "duration"),
}


@pytest.mark.parametrize("case", list(BAD_CALLS))
def test_bad_input_raises_invalid_argument_naming_it(model, case):
    call, needle = BAD_CALLS[case]
    sim = standing_sim(model)
    q_before, steps_before = sim.q, sim.steps
    with pytest.raises(gzmp.InvalidArgumentError, match=needle) as info:
        call(sim, model)
    assert isinstance(info.value, gzmp.GzmpError)
    if case.startswith(("tau", "q ", "v ")):
        # a refused call changes nothing
        np.testing.assert_array_equal(sim.q, q_before)
        assert sim.steps == steps_before


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"dt": -1.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"iterations": 0}, "iterations"),
        ({"friction": -0.1}, "friction"),
        ({"gravity": [0.0, 0.0]}, "gravity"),
        ({"feet": ["nose"]}, "nose"),
        ({"armature": -1.0}, "armature"),
    ],
)
def test_bad_settings_raise(model, kwargs, needle):
    with pytest.raises(gzmp.GzmpError, match=needle):
        gzmp.Simulator(model, **kwargs)


def test_fixed_base_model_is_refused():
    fixed = gzmp.Model.from_urdf(urdf_path("biped12"), floating_base=False)
    with pytest.raises((gzmp.InvalidArgumentError, gzmp.InvalidModelError), match="floating"):
        gzmp.Simulator(fixed)


def test_feet_are_only_what_is_given():
    """No foot is guessed from link names: without ``feet`` there is no per-foot report (the
    total contact and the ZMP are still measured); a named foot without a usable shape, or an
    unknown sole frame, is refused naming it."""
    blob = gzmp.Model.from_urdf_string(NO_FEET_URDF)
    sim = gzmp.Simulator(blob)
    assert sim.feet == [] and sim.contacts == {}
    assert gzmp.Simulator(gzmp.robots.biped12().model).feet == []
    sim = gzmp.Simulator(blob, feet=["paw"])
    assert sim.feet == ["paw"]
    with pytest.raises(gzmp.InvalidArgumentError, match="body"):
        gzmp.Simulator(blob, feet=["body", "paw", "body"])
    no_shape = NO_FEET_URDF.replace(
        '<collision><origin xyz="0 0 -0.2"/><geometry><box size="0.1 0.05 0.02"/></geometry>'
        "</collision>",
        "",
    )
    with pytest.raises(gzmp.InvalidArgumentError, match=r"paw.*sole"):
        gzmp.Simulator(gzmp.Model.from_urdf_string(no_shape), feet=["paw"])
    with pytest.raises(gzmp.InvalidArgumentError, match="nose"):
        gzmp.Simulator(blob, feet=[{"frame": "nose", "size": [0.1, 0.05]}])


def test_blow_up_stops_with_an_error_naming_the_step(model):
    sim = standing_sim(model)
    sim.apply_force("pelvis", [1e12, 0.0, 0.0], duration=1.0)
    with pytest.raises(gzmp.GzmpError, match="step") as info:
        for _ in range(1000):
            sim.step(np.zeros(12))
            # every step that returns normally returns a finite state
            assert np.isfinite(sim.q).all() and np.isfinite(sim.v).all()
    print(f"\nblow-up: {type(info.value).__name__}: {info.value}")
    assert f"step {sim.steps}" in str(info.value)
    for _ in range(3):
        with pytest.raises(gzmp.GzmpError, match="reset"):
            sim.step(np.zeros(12))
    with pytest.raises(gzmp.GzmpError):
        sim.run(pd(standing_q(model)), 0.01)


def test_reset_after_a_blow_up_gives_a_working_simulation(model):
    """Further steps must raise *until reset*: after reset (and clearing the push) it must
    behave like a fresh simulator."""
    q0 = standing_q(model)
    fresh = standing_sim(model).run(pd(q0), 0.1)
    sim = standing_sim(model)
    sim.apply_force("pelvis", [1e12, 0.0, 0.0], duration=0.01)
    with pytest.raises(gzmp.GzmpError, match="step"):
        for _ in range(10):
            sim.step(np.zeros(12))
    sim.clear_disturbances()
    sim.reset(q0)
    log = sim.run(pd(q0), 0.1)  # raises if it blows up again
    np.testing.assert_allclose(log["q"], fresh["q"], atol=1e-9)


def test_reset_after_a_run_is_like_a_fresh_simulator(model):
    """reset(q) must forget the previous run: the same run again is bitwise the same."""
    q0 = standing_q(model)
    fresh = standing_sim(model).run(pd(q0), 0.2)
    sim = standing_sim(model)
    sim.run(pd(q0), 0.2)
    sim.reset(q0)
    again = sim.run(pd(q0), 0.2)
    diff = np.abs(again["total_force"] - fresh["total_force"]).max()
    print(f"\nreset after a run: max |ΔF| vs a fresh simulator = {diff:.3g} N")
    assert_logs_identical(again, fresh)


def test_reset_into_the_air_has_no_contact_from_the_old_pose(model):
    """After standing, reset 0.5 m up: the first step must be a free fall (no ground contact)."""
    q0 = standing_q(model)
    sim = standing_sim(model)
    sim.run(pd(q0), 0.2)
    q_air = q0.copy()
    q_air[2] += 0.5
    sim.reset(q_air)
    sim.step(np.zeros(12))
    total = sim.total_contact
    print(
        f"\nreset into the air: {total['points']} contact points, force {total['force']} N, "
        f"ZMP {sim.zmp}, base v {sim.v[:6]}"
    )
    assert total["points"] == 0
    assert np.isnan(sim.zmp).all()
    np.testing.assert_allclose(sim.v[:6], [0, 0, -G * DT, 0, 0, 0], atol=1e-9)
