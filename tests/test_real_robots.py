"""Real robot descriptions — PyPI's ``example-robot-data``, which nobody here wrote — loaded by
gzmp and by Pinocchio (an independent implementation), floating base.

Every URDF of the package that Pinocchio reads is compared at random states: RNEA, CRBA, the COM
and the centroidal momentum, and ABA wherever the mass matrix is regular (condition number ≤
``ABA_MAX_CONDITION``), to 1e-8 relative (``assert_close``: max error ≤ 1e-8 · max(1, ‖ref‖)),
joints matched by name through the index maps of ``test_dynamics_pinocchio.Pair``. The whole
package is the ``slow`` tier (it prints loaded / warned / refused with each refusal's reason); a
few robots run in the normal tier. Then: the loader's warnings and ``strict``, collision meshes
as the simulator's convex hulls (Talos, G1 and Bolt find their feet; a Talos dropped 1 cm comes
to rest on its soles with Σ F_z = M g), locked joints against Pinocchio's
``buildReducedModel``, and the load time of Talos with its meshes.
"""

from __future__ import annotations

import functools
import importlib.metadata
import math
import pathlib
import subprocess
import sys
import time
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

import gzmp
from dynamics_cases import Case, assert_close

pin: Any = pytest.importorskip("pinocchio")
from test_dynamics_pinocchio import Pair  # noqa: E402  (needs pinocchio)


def _robots() -> pathlib.Path | None:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = pathlib.Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    return path if path.is_dir() else None


ROBOTS = _robots()
if ROBOTS is None:
    from conftest import robots_missing

    robots_missing(module=True)
assert ROBOTS is not None
# Its mesh filenames are package://example-robot-data/robots/...: the package dir is share/.
SHARE = ROBOTS.parent.parent
ALL = sorted(ROBOTS.rglob("*.urdf"))

TALOS = ROBOTS / "talos_data" / "robots" / "talos_reduced.urdf"
G1 = ROBOTS / "g1_description" / "urdf" / "g1_29dof_rev_1_0.urdf"
BOLT = ROBOTS / "bolt_description" / "robots" / "bolt.urdf"
# The normal tier: humanoids with meshes, point masses (Talos), round-off and massless links
# (ANYmal, Bolt), iCub's zero tensors and textures, Tiago's indefinite antennas (merged into
# the base), Allegro's triangle-inequality violations, continuous joints (PR2).
QUICK = [
    TALOS,
    G1,
    BOLT,
    ROBOTS / "icub_description" / "robots" / "icub_reduced.urdf",
    ROBOTS / "anymal_b_simple_description" / "robots" / "anymal.urdf",
    ROBOTS / "tiago_description" / "robots" / "tiago_no_hand.urdf",
    ROBOTS / "allegro_hand_description" / "urdf" / "allegro_left_hand.urdf",
    ROBOTS / "pr2_description" / "urdf" / "pr2.urdf",
]

TOL = 1e-8
N_STATES = 3
# ABA is compared where cond(M) is at most this; above it, a 1e-8 agreement is not a property
# of either implementation (and where M is singular gzmp refuses with a clear error).
ABA_MAX_CONDITION = 1e6
# What the loader warns about (docs/loading.md), to count the warnings by kind.
WARNING_KINDS = (
    "point mass",
    "negative by round-off",
    "semi-definite",
    "triangle inequality",
    "massless link",
    "indefinite on its own",
    "collision mesh",
    "elements; the first is used",
    "never declared",
)
# The refusals the README states (what is still refused, and why).
STATED_REFUSALS = ("has no <link>", "rotational inertia is indefinite")


def rel(path: pathlib.Path) -> str:
    assert ROBOTS is not None
    return path.relative_to(ROBOTS).as_posix()


class RobotPair(Pair):
    """A real robot in gzmp and Pinocchio. Random joint values stay within the limits and
    within ±π (±0.5 m for prismatic joints) where the limits are wider."""

    def random_q_pin(self, rng: np.random.Generator) -> np.ndarray:
        pm = self.pm
        q = super().random_q_pin(np.random.default_rng(rng.integers(1 << 62)))
        for joint in pm.joints[1:]:
            if joint.nq == 1:
                i = joint.idx_q
                lo, hi = pm.lowerPositionLimit[i], pm.upperPositionLimit[i]
                span = 0.5 if "Prismatic" in joint.shortname() else math.pi
                lo, hi = max(lo, -span), min(hi, span)
                q[i] = rng.uniform(lo, hi) if lo < hi else lo
        return q


@dataclass
class Outcome:
    """What happened to one URDF."""

    path: str
    status: str = ""  # loaded | warned | refused | pinocchio refuses
    reason: str = ""
    warnings: list[str] = field(default_factory=list)
    aba: str = ""
    aba_compared: int = 0
    states: int = 0
    seconds: float = 0.0
    failures: list[str] = field(default_factory=list)


def load(path: pathlib.Path, **kwargs: Any) -> tuple[Any, list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = gzmp.Model.from_urdf(path, package_dirs=[SHARE], **kwargs)
    return model, caught


def check(condition: bool, message: str, failures: list[str]) -> None:
    if not condition:
        failures.append(message)


def compare(path: pathlib.Path) -> Outcome:
    """Loads `path` in both libraries and compares them; failures are collected, not raised."""
    out = Outcome(rel(path))
    try:
        pm = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except Exception as e:  # Pinocchio's own refusal (ur3.urdf has no robot name, no link)
        first_line = str(e).splitlines()[0].replace(str(path), rel(path))
        out.status, out.reason = "pinocchio refuses", first_line[:100]
        try:
            load(path)
        except gzmp.InvalidModelError as gz_refusal:
            out.reason += f"; gzmp too: {str(gz_refusal).split(': ', 1)[1]}"
        return out
    t0 = time.perf_counter()
    try:
        gz, caught = load(path)
    except gzmp.InvalidModelError as e:
        out.status, out.reason = "refused", str(e).split(": ", 1)[1]
        check(
            any(r in out.reason for r in STATED_REFUSALS),
            f"refused for a reason the README does not state: {out.reason}",
            out.failures,
        )
        return out
    out.seconds = time.perf_counter() - t0
    out.warnings = list(gz.warnings)
    out.status = "warned" if out.warnings else "loaded"
    issued = [w for w in caught if issubclass(w.category, gzmp.ModelWarning)]
    check(
        len(issued) == (1 if out.warnings else 0)
        and all(out.warnings[0] in str(w.message) for w in issued),
        f"expected one ModelWarning listing the warnings, got {[str(w.message) for w in caught]}",
        out.failures,
    )
    try:
        compare_dynamics(RobotPair(Case(floating=True), (gz, pm)), out)
    except AssertionError as e:
        out.failures.append(str(e).splitlines()[0])
    return out


def compare_dynamics(p: RobotPair, out: Outcome) -> None:
    gz, pm, pd = p.gz, p.pm, p.pd
    f = out.failures
    check(
        gz.mass == pytest.approx(pin.computeTotalMass(pm), rel=1e-12),
        f"mass {gz.mass} vs {pin.computeTotalMass(pm)}",
        f,
    )
    bodies = {fr.name for fr in pm.frames if fr.type == pin.FrameType.BODY}
    check(sorted(gz.frame_names) == sorted(bodies), "frame names differ", f)
    regular, undefined = 0, 0
    for q, v, a, tau in p.states(7):
        qg, vg = p.q_to_gz(q), p.v_to_gz(v)
        assert_close(
            gz.rnea(qg, vg, p.v_to_gz(a)), p.v_to_gz(pin.rnea(pm, pd, q, v, a)), TOL, "rnea"
        )
        upper = pin.crba(pm, pd, q).reshape(pm.nv, pm.nv)
        mass_matrix = np.triu(upper) + np.triu(upper, 1).T
        assert_close(gz.crba(qg), p.m_to_gz(mass_matrix), TOL, "crba")
        ref = p.whole_body(q, v)
        assert_close(gz.center_of_mass(qg), ref["com"], TOL, "com")
        assert_close(gz.centroidal_momentum(qg, vg), ref["hg"], TOL, "centroidal momentum")
        cond = float(np.linalg.cond(mass_matrix))
        if cond <= ABA_MAX_CONDITION:
            expected = pin.aba(pm, pd, q, v, tau).copy()
            assert_close(gz.aba(qg, vg, p.v_to_gz(tau)), p.v_to_gz(expected), TOL, "aba")
            regular += 1
        else:
            try:
                gz.aba(qg, vg, p.v_to_gz(tau))
            except gzmp.InvalidArgumentError as e:
                assert "forward dynamics is undefined" in str(e), str(e)
                undefined += 1
    out.aba_compared, out.states = regular, N_STATES
    out.aba = f"compared at {regular}/{N_STATES}" + (
        f", refused as undefined at {undefined} (M singular)" if undefined else ""
    )
    if regular < N_STATES and not undefined:
        out.aba += f" (cond(M) > {ABA_MAX_CONDITION:.0e} elsewhere)"


@functools.cache
def outcome(path: pathlib.Path) -> Outcome:
    return compare(path)


# -------------------------------------------------------------------------------- the corpus


@pytest.mark.parametrize("path", QUICK, ids=lambda p: p.stem)
def test_robot_against_pinocchio(path: pathlib.Path) -> None:
    out = outcome(path)
    assert out.status in ("loaded", "warned"), out.reason
    assert not out.failures, out.failures


@pytest.mark.slow
def test_every_example_robot_data_urdf_against_pinocchio(
    capsys: pytest.CaptureFixture[str],
) -> None:
    outcomes = [outcome(p) for p in ALL]
    read_by_pinocchio = [o for o in outcomes if o.status != "pinocchio refuses"]
    counts = {s: sum(o.status == s for o in outcomes) for s in ("loaded", "warned", "refused")}
    with capsys.disabled():
        print(
            f"\n  example-robot-data {importlib.metadata.version('example-robot-data')}: "
            f"{len(outcomes)} URDFs, {len(read_by_pinocchio)} read by Pinocchio: "
            f"{counts['loaded']} loaded, {counts['warned']} loaded with warnings, "
            f"{counts['refused']} refused"
        )
        for o in outcomes:
            if o.status in ("refused", "pinocchio refuses"):
                print(f"    {o.status:18s} {o.path}: {o.reason}")
        kinds: dict[str, int] = {}
        for o in outcomes:
            for w in o.warnings:
                kind = next((k for k in WARNING_KINDS if k in w), "other")
                kinds[kind] = kinds.get(kind, 0) + 1
        print("    warnings by kind: " + "; ".join(f"{k} ×{n}" for k, n in sorted(kinds.items())))
        undefined = [o.path for o in outcomes if "undefined" in o.aba]
        states = sum(o.states for o in outcomes)
        print(
            f"    RNEA, CRBA, COM, h_G compared at {states} states; ABA at "
            f"{sum(o.aba_compared for o in outcomes)} (cond(M) ≤ {ABA_MAX_CONDITION:.0e}); "
            f"refused as undefined (M singular) at some state: {undefined}"
        )
    failures = [f"{o.path}: {f}" for o in outcomes for f in o.failures]
    assert not failures, "\n".join(failures)
    # Pinocchio reads every file but one; gzmp computes with all but the genuinely unusable.
    assert len(read_by_pinocchio) >= 60
    assert counts["refused"] <= 2, [o.path for o in outcomes if o.status == "refused"]


# -------------------------------------------------------------------------------- policy


def test_talos_warns_about_its_point_masses_and_strict_refuses_them() -> None:
    talos, caught = load(TALOS)
    assert any('link "rgbd_optical_frame": point mass: 0.01 kg' in w for w in talos.warnings)
    (warning,) = [w for w in caught if issubclass(w.category, gzmp.ModelWarning)]
    assert issubclass(gzmp.ModelWarning, UserWarning)
    assert gzmp.errors.ModelWarning is gzmp.ModelWarning
    assert "rgbd_optical_frame" in str(warning.message)
    assert warning.filename == __file__  # points at the caller's line
    with pytest.raises(gzmp.InvalidModelError, match=r"rgbd_optical_frame.*positive definite"):
        gzmp.Model.from_urdf(TALOS, strict=True, package_dirs=[SHARE])


def test_a_warning_can_be_silenced_or_made_an_error() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", gzmp.ModelWarning)
        with pytest.raises(gzmp.ModelWarning, match="point mass"):
            gzmp.Model.from_urdf(TALOS, package_dirs=[SHARE])
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        assert len(gzmp.Model.from_urdf(TALOS, package_dirs=[SHARE]).warnings) == 5


def test_missing_meshes_are_warnings_naming_the_file(tmp_path: pathlib.Path) -> None:
    """The URDF copied out of its package: its meshes cannot be found, the dynamics loads."""
    copy = tmp_path / "talos.urdf"
    copy.write_text(TALOS.read_text())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = gzmp.Model.from_urdf(copy)
    missing = [w for w in model.warnings if "collision mesh" in w]
    meshes = ET.parse(TALOS).getroot().findall("link/collision/geometry/mesh")
    assert len(missing) == len(meshes) == 47
    assert "ankle_X_collision.stl" in "".join(missing)
    assert "package_dirs" in missing[0]
    assert model.mass == pytest.approx(90.2722, abs=1e-4)
    assert "more" in str(caught[0].message)  # the first dozen are listed, Model.warnings has all
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        with_dirs = gzmp.Model.from_urdf(copy, package_dirs=[str(SHARE)])
    assert not [w for w in with_dirs.warnings if "collision mesh" in w]


def test_ros_package_path_is_searched(
    tmp_path: pathlib.Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = tmp_path / "talos.urdf"
    copy.write_text(TALOS.read_text())
    monkeypatch.setenv("ROS_PACKAGE_PATH", f"{tmp_path / 'nothing'}:{SHARE}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        model = gzmp.Model.from_urdf(copy)
    assert not [w for w in model.warnings if "collision mesh" in w]
    assert len(model.warnings) == 5  # the point masses only


# -------------------------------------------------------------------------------- meshes, sim


@pytest.mark.parametrize(
    ("path", "feet"),
    [
        (TALOS, ["leg_left_6_link", "leg_right_6_link"]),  # STL meshes
        (G1, ["left_ankle_roll_link", "right_ankle_roll_link"]),  # four spheres each
        (BOLT, ["FL_FOOT", "FR_FOOT"]),  # binary STL headed "solid"
    ],
    ids=["talos", "g1", "bolt"],
)
def test_the_simulator_finds_the_feet(path: pathlib.Path, feet: list[str]) -> None:
    model, _ = load(path)
    assert not [w for w in model.warnings if "collision mesh" in w]
    sim = gzmp.Simulator(model, feet=feet)
    assert sim.feet == feet


def test_a_talos_dropped_1cm_rests_on_its_soles_with_its_weight() -> None:
    """Every joint locked but the head's yaw (PD-held): one rigid body with mesh feet."""
    full, _ = load(TALOS)
    model = full.reduced([j for j in full.joint_names if j != "head_1_joint"])
    assert (model.nv, model.mass) == (7, pytest.approx(full.mass, rel=1e-12))
    feet = ["leg_left_6_link", "leg_right_6_link"]
    sim = gzmp.Simulator(model, feet=feet)
    q = model.neutral()
    q[2] = 0.01 - model.frame_placement(q, "left_sole_link")[2, 3]  # soles 1 cm up
    sim.reset(q)
    log = sim.run(lambda t, q, v: -50.0 * q[7:] - 5.0 * v[6:], 1.5)
    weight = model.mass * 9.81
    fz = log["total_force"][-100:, 2]
    assert np.all(np.abs(fz - weight) <= 0.005 * weight), (fz.min(), fz.max(), weight)
    for foot in feet:
        assert sim.contacts[foot]["in_contact"]
        assert sim.contacts[foot]["force"][2] > 0.3 * weight  # on both soles
    sole = model.frame_placement(sim.q, "left_sole_link")[2, 3]
    assert abs(sole) < 2e-3  # resting on the ground (contact softness)
    assert abs(log["v"][-1]).max() < 1e-2


def test_load_time_of_talos_with_its_meshes(capsys: pytest.CaptureFixture[str]) -> None:
    """Cold (a fresh process: every mesh read and hulled) and warm (hulls cached) loads."""
    code = (
        "import time, warnings, gzmp\n"
        "warnings.simplefilter('ignore')\n"
        f"path, share = {str(TALOS)!r}, {str(SHARE)!r}\n"
        "t = time.perf_counter(); gzmp.Model.from_urdf(path, package_dirs=[share])\n"
        "cold = time.perf_counter() - t\n"
        "t = time.perf_counter(); m = gzmp.Model.from_urdf(path, package_dirs=[share])\n"
        "print(cold, time.perf_counter() - t, len(m.frame_names))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    cold, warm, links = result.stdout.split()
    with capsys.disabled():
        print(
            f"\n  Talos ({links} links, 47 collision meshes): first load {float(cold) * 1e3:.0f} ms"
            f" (meshes read and hulled), again {float(warm) * 1e3:.1f} ms (hulls cached)"
        )
    assert float(warm) < float(cold)


# -------------------------------------------------------------------------------- locked joints


def test_locked_arms_against_pinocchio_build_reduced_model() -> None:
    full, _ = load(TALOS)
    pm_full = pin.buildModelFromUrdf(str(TALOS), pin.JointModelFreeFlyer())
    rng = np.random.default_rng(3)
    # a random reference configuration, drawn in Pinocchio's order
    q_pin = RobotPair(Case(floating=True), (full, pm_full)).random_q_pin(rng)
    arms = [j for j in full.joint_names if j.startswith(("arm_", "gripper_"))]
    assert len(arms) == 16
    full_pair = RobotPair(Case(floating=True), (full, pm_full))
    reduced = full.reduced(arms, full_pair.q_to_gz(q_pin))
    pm_red = pin.buildReducedModel(pm_full, [pm_full.getJointId(j) for j in arms], q_pin)
    p = RobotPair(Case(floating=True), (reduced, pm_red))
    assert (reduced.nq, reduced.nv) == (pm_red.nq, pm_red.nv) == (23, 22)
    assert reduced.mass == pytest.approx(pin.computeTotalMass(pm_red), rel=1e-12)
    out = Outcome("talos, arms locked")
    compare_dynamics(p, out)
    assert not out.failures, out.failures
    for q, _, _, _ in p.states(11):
        pin.framesForwardKinematics(pm_red, p.pd, q)
        for name in ("arm_left_7_link", "gripper_right_base_link", "left_sole_link"):
            expected = p.pd.oMf[pm_red.getFrameId(name, pin.FrameType.BODY)].homogeneous
            assert_close(reduced.frame_placement(p.q_to_gz(q), name), expected, TOL, name)
    # the hands' collision meshes moved with their links to the torso's body
    sim = gzmp.Simulator(reduced, feet=["leg_left_6_link", "leg_right_6_link"])
    assert sim.joint_names == reduced.joint_names


def test_locked_joints_by_value_and_from_urdf() -> None:
    full, _ = load(TALOS)
    by_value = full.reduced({"arm_left_4_joint": -0.5, "head_1_joint": 0.2})
    q = full.neutral()
    names = full.joint_names
    q[7 + names.index("arm_left_4_joint")] = -0.5
    q[7 + names.index("head_1_joint")] = 0.2
    by_q = full.reduced(["arm_left_4_joint", "head_1_joint"], q)
    qr = by_q.random_configuration(1)
    assert_close(by_value.center_of_mass(qr), by_q.center_of_mass(qr), 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", gzmp.ModelWarning)
        loaded = gzmp.Model.from_urdf(
            TALOS, package_dirs=[SHARE], locked_joints=["arm_left_4_joint", "head_1_joint"],
            reference=q,
        )  # fmt: skip
    assert loaded.joint_names == by_q.joint_names
    zero = np.zeros(by_q.nv)
    assert_close(loaded.rnea(qr, zero, zero), by_q.rnea(qr, zero, zero), 0.0)
    with pytest.raises(gzmp.InvalidArgumentError, match="no_such_joint"):
        full.reduced(["no_such_joint"])
    with pytest.raises(gzmp.InvalidArgumentError, match="twice"):
        full.reduced(["head_1_joint", "head_1_joint"])
    with pytest.raises(gzmp.InvalidArgumentError, match="not a string"):
        full.reduced("head_1_joint")  # type: ignore[arg-type]
    with pytest.raises(gzmp.InvalidArgumentError, match="q_reference"):
        full.reduced(["head_1_joint"], np.zeros(3))
