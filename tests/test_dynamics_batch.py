"""Batched calls, ``out=`` buffers, threads and the GIL for ``gzmp.Model``."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import gzmp
from gil import ticks_during


@pytest.fixture(scope="module")
def model() -> gzmp.Model:
    return gzmp.robots.biped12().model


def states(model: gzmp.Model, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = np.array([model.random_configuration(seed + i) for i in range(n)])
    return q, rng.normal(size=(n, model.nv)), rng.normal(size=(n, model.nv))


def test_batch_equals_loop_for_every_method(model: gzmp.Model) -> None:
    q, v, a = states(model, 7)
    cases = {
        "rnea": (q, v, a),
        "aba": (q, v, a),
        "crba": (q,),
        "nonlinear_effects": (q, v),
        "gravity": (q,),
        "center_of_mass": (q,),
        "com_velocity": (q, v),
        "com_jacobian": (q,),
        "centroidal_momentum": (q, v),
        "centroidal_map": (q,),
        "centroidal_map_dot_v": (q, v),
        "integrate": (q, v),
        "difference": (q, q[::-1].copy()),
    }
    for name, args in cases.items():
        batched = getattr(model, name)(*args)
        looped = np.array([getattr(model, name)(*(x[i] for x in args)) for i in range(len(q))])
        np.testing.assert_array_equal(batched, looped, err_msg=name)
    for name, extra in [("frame_placement", ()), ("frame_jacobian", ("world",))]:
        batched = getattr(model, name)(q, "l_sole", *extra)
        looped = np.array([getattr(model, name)(qi, "l_sole", *extra) for qi in q])
        np.testing.assert_array_equal(batched, looped, err_msg=name)


def test_out_buffers_are_filled_in_place(model: gzmp.Model) -> None:
    q, v, a = states(model, 5)
    out = np.empty((5, model.nv))
    result = model.rnea(q, v, a, out=out)
    assert result is out
    np.testing.assert_array_equal(out, model.rnea(q, v, a))
    mass = np.empty((model.nv, model.nv))
    assert model.crba(q[0], out=mass) is mass
    np.testing.assert_array_equal(mass, model.crba(q[0]))
    with pytest.raises(gzmp.InvalidArgumentError, match="out"):
        model.rnea(q, v, a, out=np.empty((4, model.nv)))
    with pytest.raises(gzmp.InvalidArgumentError, match="out"):
        model.rnea(q, v, a, out=np.empty((model.nv, 5)).T)
    with pytest.raises(gzmp.InvalidArgumentError, match="out"):
        model.rnea(q, v, a, out=np.empty((5, model.nv), dtype=np.float32))


def test_batched_f_ext(model: gzmp.Model) -> None:
    q, v, a = states(model, 3)
    f_ext = np.random.default_rng(1).normal(size=(3, len(model.body_names), 6))
    batched = model.rnea(q, v, a, f_ext)
    looped = np.array([model.rnea(q[i], v[i], a[i], f_ext[i]) for i in range(3)])
    np.testing.assert_array_equal(batched, looped)


def test_threads_give_serial_results(model: gzmp.Model) -> None:
    q, v, a = states(model, 64)
    serial = [model.aba(q[i], v[i], a[i]) for i in range(64)]
    with ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(lambda i: model.aba(q[i], v[i], a[i]), range(64)))
    np.testing.assert_array_equal(np.array(parallel), np.array(serial))


def test_batches_release_the_gil(model: gzmp.Model) -> None:
    q, v, a = states(model, 1)
    n = 60_000
    qb, vb, ab = np.repeat(q, n, axis=0), np.repeat(v, n, axis=0), np.repeat(a, n, axis=0)
    ticks, seconds = ticks_during(lambda: model.aba(qb, vb, ab))
    assert ticks >= 5, (ticks, seconds)
