"""Arrays in any numpy layout are accepted (or refused by name); arrays out are C-contiguous
float64; logs load with plain numpy and JSON."""

from __future__ import annotations

import json
import pathlib

import numpy as np
import pytest

import gzmp
from gzmp.errors import InvalidArgumentError

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass


@pytest.fixture(scope="module")
def model() -> gzmp.Model:
    return gzmp.models.biped12()


def layouts(x: np.ndarray) -> dict[str, object]:
    """The same values as a list, float32, Fortran order, a strided view and a reversed view."""
    wide = np.zeros((*x.shape[:-1], 2 * x.shape[-1]))
    wide[..., ::2] = x
    return {
        "list": x.tolist(),
        "float32": x.astype(np.float32),
        "fortran": np.asfortranarray(x),
        "strided": wide[..., ::2],
        "reversed": x[..., ::-1].copy()[..., ::-1],
    }


def assert_c_float64(a: np.ndarray) -> None:
    assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous


@pytest.mark.parametrize("layout", ["list", "float32", "fortran", "strided", "reversed"])
def test_model_accepts_layouts_and_returns_c_float64(model: gzmp.Model, layout: str) -> None:
    qs = np.array([model.random_configuration(s) for s in range(4)])
    vs = np.linspace(-1, 1, 4 * model.nv).reshape(4, model.nv)
    ref_tau = model.rnea(qs, vs, vs)
    ref_m = model.crba(qs[0])
    q_in, v_in = layouts(qs)[layout], layouts(vs)[layout]
    tol = 1e-5 if layout == "float32" else 1e-12
    if layout == "float32":  # the quaternion rounded to float32 is still unit to 1e-6
        ref_tau = model.rnea(qs.astype(np.float32), vs.astype(np.float32), vs.astype(np.float32))
    tau = model.rnea(q_in, v_in, v_in)
    assert_c_float64(tau)
    np.testing.assert_allclose(tau, ref_tau, rtol=tol, atol=tol)
    m = model.crba(layouts(qs[:1])[layout][0] if layout != "list" else qs[0].tolist())
    assert_c_float64(m)
    np.testing.assert_allclose(m, ref_m, rtol=1e-5, atol=1e-5)


def test_model_integer_velocity_is_read_as_float(model: gzmp.Model) -> None:
    q = model.neutral()
    v = np.arange(model.nv)
    np.testing.assert_array_equal(model.rnea(q, v, v), model.rnea(q, v.astype(float), v * 1.0))


@pytest.mark.parametrize(
    "bad",
    [np.array(["a"] * 19, dtype=object), np.zeros((19, 0)), np.zeros(18), np.full(19, np.nan)],
    ids=["object", "zero-size", "short", "nan"],
)
def test_model_refuses_unreadable_arrays_by_name(model: gzmp.Model, bad: np.ndarray) -> None:
    with pytest.raises(InvalidArgumentError, match="q"):
        model.rnea(bad, np.zeros(model.nv), np.zeros(model.nv))


def test_simulator_accepts_layouts(model: gzmp.Model) -> None:
    q0 = gzmp.run(gzmp.experiments.configuration("table_cart", n_steps=1)).q[0]
    sim = gzmp.Simulator(model)
    for name, q in layouts(q0[None]).items():
        sim.reset(q[0])
        assert_c_float64(sim.q)
        np.testing.assert_allclose(sim.q, q0, atol=1e-6 if name == "float32" else 1e-12)
        sim.step(np.zeros(model.nv - 6).astype(np.float32))
        assert_c_float64(sim.v)


def test_generator_outputs_are_c_float64() -> None:
    gen = gzmp.Generator("general", dt=0.005, mass=M)
    ref = gzmp.FootstepPlan(n_steps=2).zmp_reference(0.005)
    traj = gen.run(np.asfortranarray(ref))
    for name in ("com", "zmp", "ham", "state", "input"):
        assert_c_float64(getattr(traj, name))
    gen.reset(com=ref[0])
    gen.push(ref[::-1][::-1])
    sample = gen.step()
    assert_c_float64(sample.com)


def test_walk_log_loads_without_gzmp(tmp_path: pathlib.Path) -> None:
    log = gzmp.run(gzmp.experiments.configuration("table_cart", n_steps=1))
    for key in ("t", "q", "v", "zmp", "zmp_ref", "com", "tau"):
        if key in log:
            assert_c_float64(log[key])
    path = tmp_path / "walk.npz"
    log.save(path)
    with np.load(path, allow_pickle=False) as data:  # plain numpy, no pickled objects
        np.testing.assert_array_equal(data["zmp"], log["zmp"])
        settings = json.loads(str(data["settings_json"]))
        assert np.isnan(data["fell_at"])
    assert settings["generator"]["model"] == "table_cart" and settings["plan"]["n_steps"] == 1
