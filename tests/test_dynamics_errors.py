"""gzmp.Model refuses malformed robots and bad states with a gzmp error naming the culprit."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import gzmp
from dynamics_cases import biped12_path
from urdf_factory import malformed_urdfs, questionable_urdfs, random_urdf

if not hasattr(gzmp, "Model"):
    pytest.skip("gzmp.Model is not built yet", allow_module_level=True)

MALFORMED = malformed_urdfs()
QUESTIONABLE = questionable_urdfs()


def invalid_model_error() -> type[Exception]:
    error = getattr(gzmp, "InvalidModelError", None)
    assert error is not None, "gzmp.InvalidModelError is missing"
    assert error is gzmp.errors.InvalidModelError
    assert issubclass(error, gzmp.GzmpError)
    assert issubclass(error, ValueError)
    return error  # type: ignore[no-any-return]


@pytest.mark.parametrize("name", sorted(MALFORMED))
@pytest.mark.parametrize("floating", [True, False])
def test_malformed_urdf_refused(name: str, floating: bool) -> None:
    text, fragment = MALFORMED[name]
    with pytest.raises(invalid_model_error()) as info:
        gzmp.Model.from_urdf_string(text, floating_base=floating)
    assert fragment in str(info.value), f"{name}: {info.value!s} does not name {fragment!r}"


@pytest.mark.parametrize("name", sorted(QUESTIONABLE))
@pytest.mark.parametrize("floating", [True, False])
def test_questionable_inertia_warns_and_strict_refuses(name: str, floating: bool) -> None:
    """Inertias that were refused before the loading policy (issue 13): now computed with a
    ``ModelWarning`` naming the link (``Model.warnings`` too); ``strict=True`` refuses them."""
    text, link, what = QUESTIONABLE[name]
    with pytest.warns(gzmp.ModelWarning, match=link) as caught:
        model = gzmp.Model.from_urdf_string(text, floating_base=floating)
    assert len(caught) == 1
    assert [w for w in model.warnings if w.startswith(f'link "{link}"') and what in w]
    with pytest.raises(invalid_model_error()) as info:
        gzmp.Model.from_urdf_string(text, floating_base=floating, strict=True)
    assert link in str(info.value)


@pytest.mark.parametrize("name", ["negative_mass", "zero_axis", "not_xml"])
def test_malformed_urdf_file_refused(name: str, tmp_path: Any) -> None:
    text, fragment = MALFORMED[name]
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    with pytest.raises(invalid_model_error()) as info:
        gzmp.Model.from_urdf(path)
    assert fragment in str(info.value)


def test_massless_fixed_child_and_zero_mass_are_legal() -> None:
    """A frame link (no <inertial>) on a fixed joint is fine: the biped's soles are such links."""
    model = gzmp.Model.from_urdf(biped12_path())
    assert {"l_sole", "r_sole"} <= set(model.frame_names)
    text = (
        '<robot name="ok"><link name="base"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        '<link name="tip"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
        '<joint name="weld" type="fixed"><parent link="base"/><child link="tip"/></joint>'
        "</robot>"
    )
    zero = gzmp.Model.from_urdf_string(text)
    assert zero.mass == pytest.approx(1.0)
    assert zero.frame_names == ["base", "tip"]


def test_missing_file() -> None:
    path = biped12_path().with_name("no_such_robot.urdf")
    with pytest.raises((FileNotFoundError, invalid_model_error())) as info:
        gzmp.Model.from_urdf(path)
    if not isinstance(info.value, FileNotFoundError):
        assert "no_such_robot.urdf" in str(info.value)


# -------------------------------------------------------------------------------- bad states


@pytest.fixture(scope="module")
def model() -> Any:
    return gzmp.Model.from_urdf(biped12_path(), floating_base=True)


@pytest.fixture(scope="module")
def fixed_model() -> Any:
    xml = random_urdf(3, 5, branching=True, fixed_joints=True, prismatic=True, continuous=True)
    return gzmp.Model.from_urdf_string(xml, floating_base=False)


def calls(m: Any) -> dict[str, tuple[Callable[..., Any], list[str]]]:
    """Method → (call taking the arguments by name, the names of its state arguments)."""
    frame = m.frame_names[-1]
    return {
        "rnea": (lambda q, v, a: m.rnea(q, v, a), ["q", "v", "a"]),
        "aba": (lambda q, v, tau: m.aba(q, v, tau), ["q", "v", "tau"]),
        "crba": (lambda q: m.crba(q), ["q"]),
        "nonlinear_effects": (lambda q, v: m.nonlinear_effects(q, v), ["q", "v"]),
        "gravity": (lambda q: m.gravity(q), ["q"]),
        "center_of_mass": (lambda q: m.center_of_mass(q), ["q"]),
        "com_velocity": (lambda q, v: m.com_velocity(q, v), ["q", "v"]),
        "com_jacobian": (lambda q: m.com_jacobian(q), ["q"]),
        "centroidal_momentum": (lambda q, v: m.centroidal_momentum(q, v), ["q", "v"]),
        "centroidal_map": (lambda q: m.centroidal_map(q), ["q"]),
        "centroidal_map_dot_v": (lambda q, v: m.centroidal_map_dot_v(q, v), ["q", "v"]),
        "frame_placement": (lambda q: m.frame_placement(q, frame), ["q"]),
        "frame_velocity": (lambda q, v: m.frame_velocity(q, v, frame), ["q", "v"]),
        "frame_jacobian": (lambda q: m.frame_jacobian(q, frame), ["q"]),
        "frame_classical_acceleration": (
            lambda q, v, a: m.frame_classical_acceleration(q, v, a, frame),
            ["q", "v", "a"],
        ),
        "integrate": (lambda q, v: m.integrate(q, v), ["q", "v"]),
        "difference": (lambda q0, q1: m.difference(q0, q1), ["q0", "q1"]),
    }


def good_args(m: Any, names: list[str]) -> dict[str, np.ndarray]:
    q = np.asarray(m.random_configuration(seed=0), dtype=float)
    rng = np.random.default_rng(0)
    return {n: (q.copy() if n.startswith("q") else rng.normal(size=m.nv)) for n in names}


METHODS = sorted(
    [
        "rnea", "aba", "crba", "nonlinear_effects", "gravity", "center_of_mass", "com_velocity",
        "com_jacobian", "centroidal_momentum", "centroidal_map", "centroidal_map_dot_v",
        "frame_placement", "frame_velocity", "frame_jacobian", "frame_classical_acceleration",
        "integrate", "difference",
    ]
)  # fmt: skip


def test_method_list_complete(model: Any) -> None:
    assert sorted(calls(model)) == METHODS


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("which", ["floating", "fixed"])
def test_bad_state_arguments(method: str, which: str, model: Any, fixed_model: Any) -> None:
    m = model if which == "floating" else fixed_model
    call, names = calls(m)[method]
    args = good_args(m, names)
    call(**args)  # the good call works
    for name in names:
        good = args[name]
        bad_values = {
            "too short": good[:-1],
            "too long": np.append(good, 0.0),
            "empty": np.zeros(0),
            "nan": np.where(np.arange(good.size) == good.size - 1, math.nan, good),
            "inf": np.where(np.arange(good.size) == good.size - 1, math.inf, good),
            "3-d": good.reshape(1, 1, -1),
            "strings": np.array(["x"] * good.size),
        }
        for label, bad in bad_values.items():
            with pytest.raises(gzmp.InvalidArgumentError) as info:
                call(**{**args, name: bad})
            assert name in str(info.value), f"{method}({name} {label}): {info.value!s}"


SINGLE_ARGUMENT = {"crba", "gravity", "center_of_mass", "com_jacobian", "centroidal_map"}
SINGLE_ARGUMENT |= {"frame_placement", "frame_jacobian"}


@pytest.mark.parametrize("method", [m for m in METHODS if m not in SINGLE_ARGUMENT])
def test_batch_size_mismatch(method: str, model: Any) -> None:
    call, names = calls(model)[method]
    assert len(names) >= 2
    args = {n: np.stack([x, x, x]) for n, x in good_args(model, names).items()}
    call(**args)
    args[names[-1]] = args[names[-1]][:2]
    with pytest.raises(gzmp.InvalidArgumentError):
        call(**args)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scale", [0.5, 1.01, 1.0 + 2e-6, 1.0 - 2e-6, 0.0])
def test_unnormalized_quaternion_refused(method: str, scale: float, model: Any) -> None:
    call, names = calls(model)[method]
    args = good_args(model, names)
    for name in (n for n in names if n.startswith("q")):
        q = args[name].copy()
        q[3:7] *= scale
        with pytest.raises(gzmp.InvalidArgumentError) as info:
            call(**{**args, name: q})
        assert "quaternion" in str(info.value)


@pytest.mark.parametrize("scale", [1.0 + 5e-7, 1.0 - 5e-7, 1.0 + 1e-12])
def test_nearly_normalized_quaternion_accepted(scale: float, model: Any) -> None:
    q = np.asarray(model.random_configuration(seed=1), dtype=float)
    q[3:7] *= scale
    v = np.zeros(model.nv)
    model.rnea(q, v, v)
    model.frame_placement(q, "l_sole")
    model.integrate(q, v)


def test_bad_f_ext(model: Any) -> None:
    q = np.asarray(model.random_configuration(seed=2), dtype=float)
    v = np.zeros(model.nv)
    n = len(model.body_names)
    model.rnea(q, v, v, f_ext=np.zeros((n, 6)))
    model.aba(q, v, v, f_ext=np.zeros((n, 6)))
    for bad in (
        np.zeros((n - 1, 6)),
        np.zeros((n + 1, 6)),
        np.zeros((n, 3)),
        np.zeros(6 * n),
        np.full((n, 6), math.nan),
    ):
        for fn in (model.rnea, model.aba):
            with pytest.raises(gzmp.InvalidArgumentError) as info:
                fn(q, v, v, f_ext=bad)
            assert "f_ext" in str(info.value)


def test_unknown_frame_and_reference(model: Any) -> None:
    q = np.asarray(model.neutral())
    v = np.zeros(model.nv)
    for fn in (
        lambda name: model.frame_placement(q, name),
        lambda name: model.frame_velocity(q, v, name),
        lambda name: model.frame_jacobian(q, name),
        lambda name: model.frame_classical_acceleration(q, v, v, name),
    ):
        with pytest.raises(gzmp.InvalidArgumentError) as info:
            fn("no_such_link")
        assert "no_such_link" in str(info.value)
    for bad in ("LOCAL_world", "global", ""):
        with pytest.raises(gzmp.InvalidArgumentError) as info:
            model.frame_jacobian(q, "l_sole", reference=bad)
        assert "reference" in str(info.value)
        with pytest.raises(gzmp.InvalidArgumentError) as info:
            model.frame_velocity(q, v, "l_sole", reference=bad)
        assert "reference" in str(info.value)


def test_bad_gravity() -> None:
    for bad in ((0.0, 0.0), (0.0, math.nan, -9.81), (math.inf, 0.0, 0.0)):
        with pytest.raises(gzmp.InvalidArgumentError) as info:
            gzmp.Model.from_urdf(biped12_path(), gravity=bad)
        assert "gravity" in str(info.value)
