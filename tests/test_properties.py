"""Property-based tests (hypothesis): every public entry point, fed random shapes, dtypes,
layouts, NaN/Inf, huge and negative sizes, either succeeds with finite results or raises a
gzmp error — no crash, no hang, no other exception type.

Each test counts the inputs it tried; the counts are printed at the end of the run
(``tests/conftest.py``). Budgets are bounded (``max_examples``) so CI time stays fixed; the
database is off so every run draws the same examples from the same seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import gzmp
from conftest import count_input, count_refused
from gzmp import config
from gzmp.errors import GzmpError

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass

FAST = settings(
    max_examples=150,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

SPECIAL = st.sampled_from(
    [0.0, -0.0, 1.0, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 0.27, 0.005]
)
FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), SPECIAL)
DTYPES = st.sampled_from(
    [
        np.float64,
        np.float64,
        np.float64,
        np.float32,
        np.int64,
        np.int8,
        np.bool_,
        np.complex128,
        object,
    ]
)
PLAUSIBLE = st.floats(1e-3, 1.0)
SETTING = st.one_of(PLAUSIBLE, PLAUSIBLE, PLAUSIBLE, SPECIAL)  # mostly plausible, some extreme


def arrays(shape: st.SearchStrategy) -> st.SearchStrategy[np.ndarray]:
    """Arrays of any dtype among DTYPES, in C, Fortran or strided layout."""

    @st.composite
    def build(draw: st.DrawFn) -> np.ndarray:
        dtype = np.dtype(draw(DTYPES))
        shp = draw(shape)
        if dtype.kind == "O":
            base = np.empty(shp, dtype=object)
            items = st.one_of(FLOATS, st.text(max_size=2), st.none())
            base.flat[:] = draw(st.lists(items, min_size=base.size, max_size=base.size))
        elif dtype.kind in "fc":
            base = draw(hnp.arrays(np.float64, shp, elements=st.floats(-1.0, 1.0)))
            poison = draw(st.sampled_from([None, None, None, math.nan, math.inf, -1e300]))
            if poison is not None and base.size:
                base.flat[draw(st.integers(0, base.size - 1))] = poison
            with np.errstate(over="ignore", invalid="ignore"):
                base = base.astype(dtype)
        elif dtype.kind == "b":
            base = draw(hnp.arrays(dtype, shp))
        else:
            base = draw(hnp.arrays(dtype, shp, elements=st.integers(-3, 3)))
        layout = draw(st.sampled_from(["c", "f", "strided"]))
        if layout == "f":
            return np.asfortranarray(base)
        if layout == "strided" and base.ndim >= 1 and base.shape[-1] > 0:
            wide = np.empty((*base.shape[:-1], 2 * base.shape[-1]), dtype=base.dtype)
            wide[..., ::2] = base
            return wide[..., ::2]
        return base

    return build()


def shapes(*expected: tuple[int, ...]) -> st.SearchStrategy[tuple[int, ...]]:
    """The ``expected`` shapes half of the time, arbitrary small ones (rank 0-3) otherwise."""
    arbitrary = st.lists(st.integers(0, 5), min_size=0, max_size=3).map(tuple)
    return st.one_of(st.sampled_from(expected), arbitrary) if expected else arbitrary


def finite(*values: object) -> bool:
    return all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in values)


BIPED = gzmp.models.biped12()
VALID_Q = st.integers(0, 10**6).map(BIPED.random_configuration)  # unit quaternion, in limits
VALID_V = hnp.arrays(np.float64, (BIPED.nv,), elements=st.floats(-10.0, 10.0))


@pytest.fixture(scope="module")
def model() -> gzmp.Model:
    return BIPED


@pytest.fixture(scope="module")
def generator() -> gzmp.Generator:
    return gzmp.Generator("general", dt=0.005, preview_steps=40, mass=M)


# ------------------------------------------------------------------ Generator


@FAST
@given(zmp_ref=arrays(shapes((50, 2), (1, 2), (2,))))
def test_generator_run_any_array(generator: gzmp.Generator, zmp_ref: np.ndarray) -> None:
    count_input("Generator.run")
    try:
        traj = generator.run(zmp_ref)
    except GzmpError:
        count_refused("Generator.run")
        return
    assert finite(traj.com, traj.zmp, traj.ham) and len(traj) >= 1


@settings(FAST, max_examples=60)
@given(
    model_name=st.sampled_from(["general", "table_cart", "cart", ""]),
    dt=SETTING,
    com_height=SETTING,
    r=SETTING,
    q_e=SETTING,
    lambda_h=SETTING,
    preview_steps=st.one_of(st.none(), st.integers(1, 300), st.integers(-5, 10**12)),
)
def test_generator_construction_any_settings(
    model_name: str,
    dt: float,
    com_height: float,
    r: float,
    q_e: float,
    lambda_h: float,
    preview_steps: int | None,
) -> None:
    count_input("Generator()")
    try:
        gen = gzmp.Generator(
            model_name,
            dt=dt,
            com_height=com_height,
            r=r,
            q_e=q_e,
            lambda_h=lambda_h,
            preview_steps=preview_steps,
            mass=M,
        )
    except GzmpError:
        count_refused("Generator()")
        return
    assert finite(gen.gains.k_x, gen.gains.preview) and gen.gains.spectral_radius < 1.0


@FAST
@given(measured=arrays(shapes((2,))), ref=arrays(shapes((3, 2), (2,))))
def test_generator_online_any_input_leaves_a_valid_state(
    generator: gzmp.Generator, measured: np.ndarray, ref: np.ndarray
) -> None:
    count_input("Generator.push/step")
    gen = generator.copy()
    gen.reset(com=[0.0, 0.0])
    gen.push(np.zeros((3, 2)))
    try:
        gen.push(ref)
    except GzmpError:
        pass
    before = gen.state.copy()
    try:
        sample = gen.step(measured_zmp=measured)
        assert finite(sample.com, sample.zmp)
    except GzmpError:
        count_refused("Generator.push/step")
        np.testing.assert_array_equal(gen.state, before)  # refused: state untouched
    assert finite(gen.state)
    assert finite(gen.step().com)  # the next valid step continues


# ------------------------------------------------------------------ Model


def unit_quaternion(q: np.ndarray) -> np.ndarray:
    """``q`` with its base quaternion normalized, when it has one that can be."""
    if q.dtype.kind != "f" or q.ndim == 0 or q.shape[-1] != 19:
        return q
    q = np.array(q)
    quat = q[..., 3:7]
    norm = np.linalg.norm(quat, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        q[..., 3:7] = np.where(norm > 1e-3, quat / norm, [0.0, 0.0, 0.0, 1.0])
    return q


@FAST
@given(
    q=st.one_of(VALID_Q, arrays(shapes((19,), (2, 19)))),
    v=st.one_of(VALID_V, arrays(shapes((18,), (2, 18)))),
    unit=st.booleans(),
)
def test_model_rnea_and_aba_any_arrays(
    model: gzmp.Model, q: np.ndarray, v: np.ndarray, unit: bool
) -> None:
    count_input("Model.rnea/aba")
    q = unit_quaternion(q) if unit else q
    refused = False
    for fn in (model.rnea, model.aba):
        try:
            out = fn(q, v, v)
        except GzmpError:
            refused = True
            continue
        assert finite(out)
    if refused:
        count_refused("Model.rnea/aba")


@FAST
@given(
    q=st.one_of(VALID_Q, arrays(shapes((19,), (2, 19)))),
    name=st.sampled_from(["l_sole", "pelvis", "", "nope", "é"]),
    unit=st.booleans(),
)
def test_model_kinematics_any_arrays(
    model: gzmp.Model, q: np.ndarray, name: str, unit: bool
) -> None:
    count_input("Model.frame_placement/com")
    q = unit_quaternion(q) if unit else q
    refused = False
    for fn in (
        lambda: model.frame_placement(q, name),
        lambda: model.center_of_mass(q),
        lambda: model.centroidal_map(q),
        lambda: model.crba(q),
    ):
        try:
            out = fn()
        except GzmpError:
            refused = True
            continue
        assert finite(out)
    if refused:
        count_refused("Model.frame_placement/com")


# ------------------------------------------------------------------ Simulator


@settings(FAST, max_examples=40)
@given(q=arrays(shapes((19,))), tau=arrays(shapes((12,))), scale=st.sampled_from([1.0, 1e3, 1e8]))
def test_simulator_any_state_and_torque(
    model: gzmp.Model, q: np.ndarray, tau: np.ndarray, scale: float
) -> None:
    count_input("Simulator.reset/step")
    q = unit_quaternion(q)
    if q.dtype.kind == "f" and q.shape == (19,) and np.all(np.isfinite(q)):
        q[2] = abs(q[2]) + 0.5  # above the ground, so the step itself is exercised
    sim = gzmp.Simulator(model, iterations=1)
    try:
        sim.reset(q)
    except GzmpError:
        count_refused("Simulator.reset/step")
        return
    for _ in range(5):
        try:
            t = tau * scale if tau.dtype.kind in "fi" else tau
            sim.step(t)
        except GzmpError:
            count_refused("Simulator.reset/step")
            return
        assert finite(sim.q, sim.v)


# ------------------------------------------------------------------ footsteps and configs

PLAN_FIELDS = {
    "n_steps": st.one_of(st.integers(1, 12), st.integers(-3, 40), FLOATS, st.text(max_size=2)),
    "stride": SETTING,
    "step_width": SETTING,
    "single_support": SETTING,
    "double_support": SETTING,
    "turn": SETTING,
    "first_swing": st.sampled_from(["left", "right", "up", 3]),
}


@FAST
@given(fields=st.fixed_dictionaries({}, optional=PLAN_FIELDS), dt=SETTING)
def test_footstep_plan_any_fields(fields: dict, dt: float) -> None:
    count_input("FootstepPlan")
    try:
        plan = gzmp.FootstepPlan(**fields)
        if plan.duration > 1e4:
            return  # valid but enormous: sampling it is the caller's choice
        ref = plan.zmp_reference(dt)
    except GzmpError:
        count_refused("FootstepPlan")
        return
    assert finite(ref) and ref.shape[1] == 2


VALUES = st.one_of(
    FLOATS,
    st.integers(-10, 10),
    st.booleans(),
    st.text(max_size=3),
    st.lists(st.floats(allow_nan=False), max_size=3),
)
SECTION = st.dictionaries(
    st.sampled_from(
        [
            "n_steps",
            "stride",
            "model",
            "dt",
            "com_height",
            "lambda_h",
            "feedback",
            "push",
            "seed",
            "com",
            "swing_weight",
            "typo",
            "turn",
            "backward",
        ]
    ),
    st.one_of(
        VALUES,
        st.dictionaries(st.sampled_from(["force", "angle", "start", "x"]), VALUES, max_size=3),
    ),
    max_size=4,
)


@FAST
@given(
    data=st.dictionaries(
        st.sampled_from(["plan", "generator", "walk", "controller", "name", "other"]),
        st.one_of(SECTION, VALUES),
        max_size=4,
    )
)
def test_config_from_any_mapping(data: dict) -> None:
    count_input("config.from_dict")
    try:
        cfg = config.from_dict(data)
        cfg.experiment()
    except GzmpError as e:
        count_refused("config.from_dict")
        assert "\n" not in str(e)
        return
    assert isinstance(cfg, config.Config)


@seed(12345)
@settings(FAST, max_examples=25)
@given(n_steps=st.integers(1, 2), push=st.floats(0, 400), angle=st.floats(-4, 4))
def test_walk_never_returns_nan(n_steps: int, push: float, angle: float) -> None:
    """Closed loop with pushes up to 400 N: a fall is reported, never a NaN result."""
    count_input("walking.run")
    log = gzmp.run(
        gzmp.experiments.configuration(
            "general_predicted",
            n_steps=n_steps,
            push=push,
            push_angle=angle,
            push_start=0.6,
            push_end=0.9,
        )
    )
    m = log.metrics
    assert isinstance(m["fell"], bool)
    if m["fell"]:
        assert m["fell_at_s"] is not None and m["stop_reason"]
    ok = np.isfinite(log["zmp"][:, 0])
    assert finite(log["q"], log["com"]) and math.isfinite(m["zmp_error_rms_m"]) and ok.any()
