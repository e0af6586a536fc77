"""Bad input gets a clear gzmp exception naming the argument — never a crash."""

from __future__ import annotations

import time

import numpy as np
import pytest

import gzmp

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.005}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"dt": float("inf")}, "dt"),
        ({"com_height": 0.0}, "com_height"),
        ({"com_height": -1.0}, "com_height"),
        ({"mass": 0.0}, "mass"),
        ({"mass": -16.0}, "mass"),
        ({"mass": float("nan")}, "mass"),
        ({"gravity": 0.0}, "gravity"),
        ({"preview_steps": 0}, "preview_steps"),
        ({"preview_steps": -5}, "preview_steps"),
        ({"preview_steps": 10**9}, "preview_steps"),
        ({"preview_steps": 10**30}, "preview_steps"),
        ({"preview_steps": 2.5}, "preview_steps"),
        ({"preview_steps": True}, "preview_steps"),
        ({"lambda_h": -1.0}, "lambda_h"),
        ({"lambda_h": float("nan")}, "lambda_h"),
        ({"r": 0.0}, "R"),
        ({"r": -1e-6}, "R"),
        ({"r": np.diag([1e-6, 1e-6, 1e-6, -1e-6])}, "R"),
        ({"r": np.array([[1.0, 2.0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])}, "r"),
        ({"r": np.eye(3)}, "r"),
        ({"r": float("nan")}, "r"),
        ({"q_e": np.eye(3)}, "q_e"),
        ({"q_e": -1.0}, "Q"),
        ({"q_e": [[1.0, np.inf], [np.inf, 1.0]]}, "q_e"),
        ({"q_x": np.eye(6)}, "q_x"),
        ({"q_x": -np.eye(10)}, "Q"),
        ({"q_x": "abc"}, "q_x"),
        ({"q_e": 1 + 2j}, "q_e"),
    ],
)
def test_bad_settings_raise_invalid_argument(kwargs: dict[str, object], name: str) -> None:
    start = time.perf_counter()
    with pytest.raises(gzmp.InvalidArgumentError) as info:
        gzmp.Generator("general", **{"mass": M, **kwargs})  # type: ignore[arg-type]
    assert name in str(info.value), str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, gzmp.GzmpError)
    assert time.perf_counter() - start < 1.0  # refused, not attempted (e.g. 10⁹ previews)


def test_unknown_model_is_named() -> None:
    with pytest.raises(gzmp.InvalidArgumentError, match="table_cart"):
        gzmp.Generator("cart_table", mass=M)


def test_wrong_python_types_raise_type_errors_naming_the_argument() -> None:
    with pytest.raises(TypeError, match="dt"):
        gzmp.Generator("general", dt="fast", mass=M)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def gen() -> gzmp.Generator:
    return gzmp.Generator("table_cart", preview_steps=50)


@pytest.mark.parametrize(
    ("zmp_ref", "fragment"),
    [
        (np.zeros((10, 3)), "(N, 2)"),
        (np.zeros(10), "(N, 2)"),
        (np.zeros((2, 5, 2)), "(N, 2)"),
        (np.zeros((0, 2)), "at least one"),
        (np.array([[0.0, np.nan]] * 5), "non-finite"),
        (np.array([[np.inf, 0.0]] * 5), "non-finite"),
        (np.zeros((5, 2), dtype=complex), "real"),
        (np.array([["a", "b"]] * 5, dtype=object), "zmp_ref"),
        ("not an array", "zmp_ref"),
    ],
)
def test_bad_references_are_refused(gen: gzmp.Generator, zmp_ref: object, fragment: str) -> None:
    with pytest.raises(gzmp.InvalidArgumentError) as info:
        gen.run(zmp_ref)  # type: ignore[arg-type]
    assert fragment in str(info.value)
    assert "zmp_ref" in str(info.value) or fragment == "at least one"


def test_other_layouts_and_dtypes_are_accepted_and_agree(gen: gzmp.Generator) -> None:
    ref = gzmp.FootstepPlan().zmp_reference(0.005)[:400]
    base = gen.run(ref).com
    big = np.zeros((400, 4))
    big[:, ::2] = ref
    variants = [
        np.asfortranarray(ref),
        big[:, ::2],  # non-contiguous view
        ref.tolist(),
    ]
    for v in variants:
        np.testing.assert_array_equal(gen.run(v).com, base)
    np.testing.assert_allclose(gen.run(ref.astype(np.float32)).com, base, atol=1e-6)
    ints = np.zeros((50, 2), dtype=np.int64)
    np.testing.assert_array_equal(gen.run(ints).com, gen.run(ints.astype(float)).com)
    out = gen.run(ref).com
    assert out.dtype == np.float64 and out.flags.c_contiguous


def test_offset_shape_must_match(gen: gzmp.Generator) -> None:
    with pytest.raises(gzmp.InvalidArgumentError, match="zmp_offset"):
        gen.run(np.zeros((10, 2)), zmp_offset=np.zeros((9, 2)))
    with pytest.raises(gzmp.InvalidArgumentError, match="zmp_offset"):
        gen.run(np.zeros((10, 2)), zmp_offset=np.full((10, 2), np.nan))


def test_online_misuse_is_refused_and_leaves_state_alone() -> None:
    g = gzmp.Generator("general", preview_steps=20, mass=M)
    with pytest.raises(gzmp.EmptyQueueError, match="push"):
        g.step()
    with pytest.raises(gzmp.InvalidArgumentError, match="state"):
        g.reset(np.zeros(6))
    with pytest.raises(gzmp.InvalidArgumentError, match="state"):
        g.reset(np.full(10, np.nan))
    with pytest.raises(gzmp.InvalidArgumentError, match="not both"):
        g.reset(np.zeros(10), com=[0.0, 0.0])
    with pytest.raises(gzmp.InvalidArgumentError, match="com"):
        g.reset(com=[0.0, 0.0, 0.0])
    g.push([0.1, 0.0])
    with pytest.raises(gzmp.InvalidArgumentError, match="ahead"):
        g.replace(5, [[0.0, 0.0]])
    with pytest.raises(gzmp.InvalidArgumentError, match="ahead"):
        g.replace(-1, [[0.0, 0.0]])
    with pytest.raises(gzmp.InvalidArgumentError, match="zmp_ref"):
        g.push([[np.nan, 0.0]])
    with pytest.raises(gzmp.InvalidArgumentError, match="measured_zmp"):
        g.step(measured_zmp=[0.0, 0.0, 0.0])
    with pytest.raises(gzmp.InvalidArgumentError, match="keep"):
        g.truncate(-1)
    assert g.pending == 1 and g.index == 0
    s = g.step()
    assert s.index == 0 and np.isfinite(s.state).all()


def test_errors_module_exposes_the_hierarchy() -> None:
    from gzmp import errors

    for cls in (
        errors.InvalidArgumentError,
        errors.NoStabilizingSolutionError,
        errors.NotConvergedError,
        errors.EmptyQueueError,
        errors.InternalError,
    ):
        assert issubclass(cls, errors.GzmpError)
    assert issubclass(errors.InvalidArgumentError, ValueError)
    assert issubclass(errors.NoStabilizingSolutionError, ValueError)
