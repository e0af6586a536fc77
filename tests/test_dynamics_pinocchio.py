"""gzmp.Model against Pinocchio (an independent implementation) on the biped and random trees.

With a fixed base, the root link is welded to the world and, as in Pinocchio, is left out of
``mass``, the COM and the centroidal quantities (they describe the moving bodies).

Pinocchio orders joints its own way (depth-first, siblings by name), gzmp in URDF depth-first
order, so every comparison goes through index maps built from the joint names: a configuration is
drawn in Pinocchio's order, permuted into gzmp's, and results are permuted back. Tolerance: max-abs
error ≤ 1e-10 · max(1, ‖reference‖).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
import pytest

import gzmp
from dynamics_cases import (
    BIPED12_JOINTS,
    CASES,
    Case,
    assert_close,
    biped12_path,
    random_unit_quaternion,
)

pin: Any = pytest.importorskip("pinocchio")
if not hasattr(gzmp, "Model"):
    pytest.skip("gzmp.Model is not built yet", allow_module_level=True)

N_STATES = 3
REFERENCES = ("local", "local_world_aligned", "world")


class Pair:
    """The same robot loaded by gzmp and by Pinocchio, with the index maps between them."""

    def __init__(self, case: Case, models: tuple[Any, Any] | None = None) -> None:
        """``models``: an already loaded (gzmp, Pinocchio) pair of floating-base models (real
        robots) instead of the case's URDF."""
        self.case = case
        if models is not None:
            assert case.floating
            self.gz, self.pm = models
        else:
            xml = case.urdf()
            if case.seed is None:
                self.gz = gzmp.Model.from_urdf(biped12_path(), floating_base=case.floating)
            else:
                self.gz = gzmp.Model.from_urdf_string(xml, floating_base=case.floating)
            if case.floating:
                self.pm = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
            else:
                self.pm = pin.buildModelFromXML(xml)
        self.pd = self.pm.createData()
        # Pinocchio leaves a fixed base's root link (model.inertias[0]) out of the COM, the total
        # mass and the centroidal quantities; gzmp counts every link. The reference for those is
        # the free-flyer model with its base held at the identity, at rest.
        self.pm_ff = (
            self.pm if case.floating else pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
        )
        self.pd_ff = self.pm_ff.createData()
        if not case.floating:
            assert list(self.pm_ff.names[2:]) == list(self.pm.names[1:])
        self.ref = {
            "local": pin.ReferenceFrame.LOCAL,
            "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            "world": pin.ReferenceFrame.WORLD,
        }
        pm = self.pm
        # q_pin = q_gz[pq], v_pin = v_gz[pv]
        self.pq = np.full(pm.nq, -1)
        self.pv = np.full(pm.nv, -1)
        iq = iv = 0
        if case.floating:
            self.pq[:7] = np.arange(7)
            self.pv[:6] = np.arange(6)
            iq, iv = 7, 6
        for name in self.gz.joint_names:
            assert pm.existJointName(name), f"gzmp joint {name!r} unknown to Pinocchio"
            joint = pm.joints[pm.getJointId(name)]
            self.pq[joint.idx_q : joint.idx_q + joint.nq] = np.arange(iq, iq + joint.nq)
            self.pv[joint.idx_v : joint.idx_v + joint.nv] = np.arange(iv, iv + joint.nv)
            iq += joint.nq
            iv += joint.nv
        assert (iq, iv) == (pm.nq, pm.nv), "gzmp joints do not cover Pinocchio's"
        assert sorted(self.pq) == list(range(pm.nq))
        assert sorted(self.pv) == list(range(pm.nv))

    # ---- index maps
    def q_to_gz(self, q_pin: np.ndarray) -> np.ndarray:
        out = np.empty_like(q_pin)
        out[..., self.pq] = q_pin
        return out

    def q_to_pin(self, q_gz: np.ndarray) -> np.ndarray:
        return q_gz[..., self.pq]

    def v_to_gz(self, x_pin: np.ndarray) -> np.ndarray:
        """Permute the last axis (a velocity/force index) from Pinocchio's order to gzmp's."""
        out = np.empty_like(x_pin)
        out[..., self.pv] = x_pin
        return out

    def v_to_pin(self, x_gz: np.ndarray) -> np.ndarray:
        return x_gz[..., self.pv]

    def m_to_gz(self, m_pin: np.ndarray) -> np.ndarray:
        out = np.empty_like(m_pin)
        out[np.ix_(self.pv, self.pv)] = m_pin
        return out

    def whole_body(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """COM, its velocity and Jacobian, h_g, A_g and Ȧ_g v (Pinocchio's order)."""
        model, data, nv = self.pm, self.pd, self.pm.nv
        pin.centerOfMass(model, data, q, v)
        out = {"com": data.com[0].copy(), "vcom": data.vcom[0].copy()}
        out["jcom"] = pin.jacobianCenterOfMass(model, data, q).reshape(3, nv)
        out["hg"] = pin.computeCentroidalMomentum(model, data, q, v).vector.copy()
        out["ag"] = pin.computeCentroidalMap(model, data, q).reshape(6, nv)
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, np.zeros(nv))
        out["dhg"] = data.dhg.vector.copy()
        return out

    def frame_id(self, name: str) -> int:
        fid = self.pm.getFrameId(name, pin.FrameType.BODY)
        assert fid < len(self.pm.frames), f"no Pinocchio body frame {name!r}"
        return int(fid)

    # ---- random states, drawn in Pinocchio's order
    def random_q_pin(self, rng: np.random.Generator) -> np.ndarray:
        pm = self.pm
        q = np.zeros(pm.nq)
        for joint in pm.joints[1:]:
            i = joint.idx_q
            if joint.nq == 7:
                q[i : i + 3] = rng.uniform(-1.0, 1.0, size=3)
                q[i + 3 : i + 7] = random_unit_quaternion(rng)
            elif joint.nq == 2:
                angle = rng.uniform(-math.pi, math.pi)
                q[i : i + 2] = (math.cos(angle), math.sin(angle))
            elif joint.nq == 1:
                q[i] = rng.uniform(pm.lowerPositionLimit[i], pm.upperPositionLimit[i])
        return q

    def states(self, seed: int) -> list[tuple[np.ndarray, ...]]:
        """(q_pin, v_pin, a_pin, tau_pin) × N_STATES, deterministic."""
        rng = np.random.default_rng(seed)
        nv = self.pm.nv
        return [
            (
                self.random_q_pin(rng),
                rng.normal(size=nv),
                rng.normal(size=nv),
                rng.normal(size=nv) * 5.0,
            )
            for _ in range(N_STATES)
        ]

    def random_wrenches(self, rng: np.random.Generator) -> tuple[np.ndarray, Any]:
        """A random wrench per gzmp body and the same as a Pinocchio ``fext`` vector."""
        f_gz = rng.normal(size=(len(self.gz.body_names), 6)) * 3.0
        fext = pin.StdVec_Force()
        for _ in range(self.pm.njoints):
            fext.append(pin.Force.Zero())
        for k, body in enumerate(self.gz.body_names):
            frame = self.pm.frames[self.frame_id(body)]
            # a body's link frame is its joint frame, so Pinocchio's joint-local fext applies
            assert frame.placement.isIdentity(1e-14)
            fext[frame.parentJoint] = pin.Force(f_gz[k])
        return f_gz, fext


@functools.cache
def pair(case: Case) -> Pair:
    return Pair(case)


def case_params() -> list[Any]:
    return [pytest.param(c, id=c.id) for c in CASES]


@pytest.fixture(params=case_params())
def p(request: pytest.FixtureRequest) -> Pair:
    return pair(request.param)


# -------------------------------------------------------------------------------- metadata


def test_metadata(p: Pair) -> None:
    gz, pm = p.gz, p.pm
    assert (gz.nq, gz.nv) == (pm.nq, pm.nv)
    # mass of the moving bodies: a fixed base's root link (Pinocchio's inertias[0]) is left out
    assert gz.mass == pytest.approx(pin.computeTotalMass(pm), rel=1e-12)
    pin_joints = list(pm.names[2:] if p.case.floating else pm.names[1:])
    assert sorted(gz.joint_names) == sorted(pin_joints)
    assert len(set(gz.joint_names)) == len(gz.joint_names)
    bodies = {f.name for f in pm.frames if f.type == pin.FrameType.BODY}
    assert sorted(gz.frame_names) == sorted(bodies)
    assert_close(gz.gravity_vector, [0.0, 0.0, -9.81], tol=0.0, what="gravity_vector")
    # body_names: the root body first when floating, then each moving joint's child link in
    # joint_names order; f_ext rows are indexed the same way
    jids = [p.pm.frames[p.frame_id(b)].parentJoint for b in gz.body_names]
    expected = [pm.getJointId(n) for n in gz.joint_names]
    if p.case.floating:
        expected = [pm.getJointId("root_joint"), *expected]
    assert jids == expected
    # joint_names is a depth-first (topological) order: a joint's parent joint comes first
    position = {name: k for k, name in enumerate(gz.joint_names)}
    for name in gz.joint_names:
        parent = pm.parents[pm.getJointId(name)]
        if pm.names[parent] in position:
            assert position[pm.names[parent]] < position[name]


def test_biped_joint_order() -> None:
    gz = pair(Case(floating=True)).gz
    assert gz.joint_names == BIPED12_JOINTS
    assert gz.nq == 19
    assert gz.nv == 18
    assert gz.mass == pytest.approx(16.424, abs=1e-12)
    fixed = pair(Case(floating=False)).gz
    assert fixed.joint_names == BIPED12_JOINTS
    assert (fixed.nq, fixed.nv) == (12, 12)
    assert fixed.mass == pytest.approx(16.424 - 7.224, abs=1e-12)  # the pelvis is welded
    assert gz.body_names[0] == "pelvis"
    assert {"l_sole", "r_sole", "pelvis", "l_foot", "r_foot"} <= set(gz.frame_names)


def test_neutral_and_random_configuration(p: Pair) -> None:
    assert_close(p.gz.neutral(), p.q_to_gz(pin.neutral(p.pm)), tol=0.0, what="neutral")
    q = np.asarray(p.gz.random_configuration(seed=7))
    assert q.shape == (p.gz.nq,)
    assert np.array_equal(q, p.gz.random_configuration(seed=7))
    q_pin = p.q_to_pin(q)
    for joint in p.pm.joints[1:]:
        i = joint.idx_q
        if joint.nq == 7:
            assert np.linalg.norm(q_pin[i + 3 : i + 7]) == pytest.approx(1.0, abs=1e-12)
        elif joint.nq == 2:
            assert np.linalg.norm(q_pin[i : i + 2]) == pytest.approx(1.0, abs=1e-12)
        elif joint.nq == 1:
            assert p.pm.lowerPositionLimit[i] <= q_pin[i] <= p.pm.upperPositionLimit[i]
    assert np.asarray(p.gz.random_configuration()).shape == (p.gz.nq,)


# -------------------------------------------------------------------------------- dynamics


def test_rnea(p: Pair) -> None:
    for q, v, a, _ in p.states(1):
        expected = pin.rnea(p.pm, p.pd, q, v, a)
        got = p.gz.rnea(p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(a))
        assert_close(got, p.v_to_gz(expected), what="rnea")


def test_rnea_with_external_forces(p: Pair) -> None:
    rng = np.random.default_rng(2)
    for q, v, a, _ in p.states(2):
        f_gz, fext = p.random_wrenches(rng)
        expected = pin.rnea(p.pm, p.pd, q, v, a, fext)
        got = p.gz.rnea(p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(a), f_ext=f_gz)
        assert_close(got, p.v_to_gz(expected), what="rnea f_ext")
        got_none = p.gz.rnea(p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(a), f_ext=None)
        assert_close(got_none, p.v_to_gz(pin.rnea(p.pm, p.pd, q, v, a)), what="rnea f_ext=None")


def test_aba(p: Pair) -> None:
    for q, v, _, tau in p.states(3):
        expected = pin.aba(p.pm, p.pd, q, v, tau).copy()
        got = p.gz.aba(p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(tau))
        assert_close(got, p.v_to_gz(expected), what="aba")


def test_aba_with_external_forces(p: Pair) -> None:
    rng = np.random.default_rng(4)
    for q, v, _, tau in p.states(4):
        f_gz, fext = p.random_wrenches(rng)
        expected = pin.aba(p.pm, p.pd, q, v, tau, fext).copy()
        # Pinocchio's own consistency: the reference really is the forward dynamics with fext
        assert_close(pin.rnea(p.pm, p.pd, q, v, expected, fext), tau, tol=1e-9, what="pin")
        got = p.gz.aba(p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(tau), f_ext=f_gz)
        assert_close(got, p.v_to_gz(expected), what="aba f_ext")


def test_crba(p: Pair) -> None:
    for q, _, _, _ in p.states(5):
        upper = pin.crba(p.pm, p.pd, q).reshape(p.pm.nv, p.pm.nv)
        expected = np.triu(upper) + np.triu(upper, 1).T
        got = np.asarray(p.gz.crba(p.q_to_gz(q)))
        assert_close(got, p.m_to_gz(expected), what="crba")
        assert_close(got, got.T, tol=1e-15, what="crba symmetric")


def test_nonlinear_effects_and_gravity(p: Pair) -> None:
    for q, v, _, _ in p.states(6):
        nle = pin.nonLinearEffects(p.pm, p.pd, q, v).copy()
        grav = pin.computeGeneralizedGravity(p.pm, p.pd, q).copy()
        qg, vg = p.q_to_gz(q), p.v_to_gz(v)
        assert_close(p.gz.nonlinear_effects(qg, vg), p.v_to_gz(nle), what="nle")
        assert_close(p.gz.gravity(qg), p.v_to_gz(grav), what="gravity")


# -------------------------------------------------------------------------------- COM, centroidal


def test_center_of_mass(p: Pair) -> None:
    for q, v, _, _ in p.states(7):
        ref = p.whole_body(q, v)
        qg, vg = p.q_to_gz(q), p.v_to_gz(v)
        assert_close(p.gz.center_of_mass(qg), ref["com"], what="com")
        assert_close(p.gz.com_velocity(qg, vg), ref["vcom"], what="com velocity")
        assert_close(p.gz.com_jacobian(qg), p.v_to_gz(ref["jcom"]), what="com jacobian")


def test_centroidal(p: Pair) -> None:
    for q, v, _, _ in p.states(8):
        ref = p.whole_body(q, v)
        qg, vg = p.q_to_gz(q), p.v_to_gz(v)
        assert_close(p.gz.centroidal_momentum(qg, vg), ref["hg"], what="centroidal momentum")
        assert_close(p.gz.centroidal_map(qg), p.v_to_gz(ref["ag"]), what="centroidal map")
        assert_close(p.gz.centroidal_map_dot_v(qg, vg), ref["dhg"], what="centroidal map dot v")


# -------------------------------------------------------------------------------- frames


def test_frame_placement(p: Pair) -> None:
    for q, _, _, _ in p.states(9):
        pin.framesForwardKinematics(p.pm, p.pd, q)
        qg = p.q_to_gz(q)
        for name in p.gz.frame_names:
            expected = p.pd.oMf[p.frame_id(name)].homogeneous
            got = np.asarray(p.gz.frame_placement(qg, name))
            assert_close(got, expected, what=f"placement {name}")
            assert np.array_equal(got[3], [0.0, 0.0, 0.0, 1.0])


@pytest.mark.parametrize("reference", REFERENCES)
def test_frame_velocity_and_jacobian(p: Pair, reference: str) -> None:
    ref = p.ref[reference]
    for q, v, _, _ in p.states(10):
        pin.forwardKinematics(p.pm, p.pd, q, v)
        pin.updateFramePlacements(p.pm, p.pd)
        qg, vg = p.q_to_gz(q), p.v_to_gz(v)
        for name in p.gz.frame_names:
            fid = p.frame_id(name)
            vel = pin.getFrameVelocity(p.pm, p.pd, fid, ref).vector.copy()
            assert_close(
                p.gz.frame_velocity(qg, vg, name, reference=reference), vel, what=f"vel {name}"
            )
            jac = pin.computeFrameJacobian(p.pm, p.pd, q, fid, ref).reshape(6, p.pm.nv)
            assert_close(
                p.gz.frame_jacobian(qg, name, reference=reference),
                p.v_to_gz(jac),
                what=f"jacobian {name}",
            )


@pytest.mark.parametrize("reference", REFERENCES)
def test_frame_classical_acceleration(p: Pair, reference: str) -> None:
    ref = p.ref[reference]
    for q, v, a, _ in p.states(11):
        qg, vg, ag = p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(a)
        for acc, acc_gz in ((a, ag), (np.zeros_like(a), np.zeros_like(ag))):
            pin.forwardKinematics(p.pm, p.pd, q, v, acc)
            pin.updateFramePlacements(p.pm, p.pd)
            for name in p.gz.frame_names:
                expected = pin.getFrameClassicalAcceleration(
                    p.pm, p.pd, p.frame_id(name), ref
                ).vector.copy()
                got = p.gz.frame_classical_acceleration(qg, vg, acc_gz, name, reference=reference)
                assert_close(got, expected, what=f"classical acceleration {name}")


def test_frame_default_reference_is_local_world_aligned(p: Pair) -> None:
    q, v, a, _ = p.states(12)[0]
    qg, vg, ag = p.q_to_gz(q), p.v_to_gz(v), p.v_to_gz(a)
    name = p.gz.frame_names[-1]
    lwa = "local_world_aligned"
    assert_close(p.gz.frame_velocity(qg, vg, name), p.gz.frame_velocity(qg, vg, name, lwa))
    assert_close(p.gz.frame_jacobian(qg, name), p.gz.frame_jacobian(qg, name, lwa))
    assert_close(
        p.gz.frame_classical_acceleration(qg, vg, ag, name),
        p.gz.frame_classical_acceleration(qg, vg, ag, name, lwa),
    )


# -------------------------------------------------------------------------------- configuration


def _same_configuration(p: Pair, got: np.ndarray, expected: np.ndarray, what: str) -> None:
    """Equal configurations; the base quaternion may come back with either sign."""
    got = np.array(got, dtype=float)
    if p.case.floating and np.dot(got[3:7], expected[3:7]) < 0:
        got[3:7] *= -1.0
    assert_close(got, expected, what=what)


def test_integrate_and_difference(p: Pair) -> None:
    rng = np.random.default_rng(13)
    for q0, v, _, _ in p.states(13):
        q1 = p.random_q_pin(rng)
        for dt in (1.0, 0.37):
            expected = p.q_to_gz(pin.integrate(p.pm, q0, v * dt))
            _same_configuration(
                p, p.gz.integrate(p.q_to_gz(q0), p.v_to_gz(v), dt=dt), expected, "integrate"
            )
        default = p.gz.integrate(p.q_to_gz(q0), p.v_to_gz(v))
        _same_configuration(p, default, p.q_to_gz(pin.integrate(p.pm, q0, v)), "default dt")
        expected_d = p.v_to_gz(pin.difference(p.pm, q0, q1))
        assert_close(p.gz.difference(p.q_to_gz(q0), p.q_to_gz(q1)), expected_d, what="difference")
