"""Threads and determinism: generators, models, simulators and whole walks used from several
Python threads at once give bit-identical results to serial use; batches give the same bits
whatever the worker-thread count (GZMP_NUM_THREADS); the same seed gives the same log."""

from __future__ import annotations

import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import gzmp

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass

THREADS = 4


def in_threads(fn, args: list) -> list:  # type: ignore[no-untyped-def]
    with ThreadPoolExecutor(THREADS) as pool:
        return list(pool.map(fn, args))


def test_generators_in_threads_equal_serial() -> None:
    plans = [gzmp.FootstepPlan(n_steps=n, stride=0.05 * n) for n in range(1, 9)]
    refs = [p.zmp_reference(0.005) for p in plans]

    def run(ref: np.ndarray) -> np.ndarray:
        gen = gzmp.Generator("general", dt=0.005, lambda_h=10.0, mass=M)
        return gen.run(ref).state

    serial = [run(r) for r in refs]
    for got, want in zip(in_threads(run, refs), serial, strict=True):
        np.testing.assert_array_equal(got, want)


def test_one_shared_generator_stepped_online_in_threads() -> None:
    """Each thread steps its own copy of one generator: copies share gains, not state."""
    base = gzmp.Generator("table_cart", dt=0.005)
    ref = gzmp.FootstepPlan(n_steps=3).zmp_reference(0.005)

    def online(offset: float) -> np.ndarray:
        gen = base.copy()
        gen.reset(com=ref[0] + offset)
        gen.push(ref + offset)
        return np.array([gen.step().com for _ in range(len(ref))])

    offsets = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    serial = [online(o) for o in offsets]
    for got, want in zip(in_threads(online, offsets), serial, strict=True):
        np.testing.assert_array_equal(got, want)


def test_models_in_threads_equal_serial() -> None:
    model = gzmp.models.biped12()
    qs = [np.array([model.random_configuration(s + 100 * k) for s in range(50)]) for k in range(8)]
    v = np.full((50, model.nv), 0.3)

    def dyn(q: np.ndarray) -> np.ndarray:
        return np.concatenate(
            [
                model.rnea(q, v, v).ravel(),
                model.aba(q, v, v).ravel(),
                model.centroidal_map(q).ravel(),
            ]
        )

    serial = [dyn(q) for q in qs]
    for got, want in zip(in_threads(dyn, qs), serial, strict=True):
        np.testing.assert_array_equal(got, want)


def test_walks_in_threads_equal_serial_and_repeat_bit_for_bit() -> None:
    cases = [("general_predicted_random", {"seed": s, "n_steps": 2}) for s in range(3)]
    cases.append(("table_cart", {"n_steps": 2, "push": 5.0}))

    def walk(case: tuple[str, dict]) -> dict:
        return gzmp.run(gzmp.experiments.configuration(case[0], **case[1]))

    serial = [walk(c) for c in cases]
    for got, want in zip(in_threads(walk, cases), serial, strict=True):
        for key in ("q", "v", "zmp", "tau", "external_force"):
            np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    assert not np.array_equal(serial[0]["external_force"], serial[1]["external_force"])


def test_long_calls_release_the_gil() -> None:
    """A walk in one thread does not stop another Python thread from running."""
    import threading
    import time

    ticks = 0
    done = threading.Event()

    def counter() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=counter)
    t.start()
    t0 = time.perf_counter()
    gzmp.run(gzmp.experiments.configuration("table_cart", n_steps=2))
    elapsed = time.perf_counter() - t0
    done.set()
    t.join()
    # a held GIL would leave the counter at ~0 ticks for the whole walk
    assert ticks > 0.1 * elapsed / 0.001, (ticks, elapsed)


BATCH_SCRIPT = """
import numpy as np, gzmp, sys
m = gzmp.models.biped12()
q = np.array([m.random_configuration(s) for s in range(9000)])
v = np.linspace(-1, 1, 9000 * m.nv).reshape(9000, m.nv)
out = np.concatenate([m.rnea(q, v, v).ravel(), m.aba(q, v, v).ravel(), m.crba(q).ravel()])
sys.stdout.buffer.write(out.tobytes())
"""


@pytest.mark.parametrize("threads", ["2", "3"])
def test_batches_are_bit_identical_across_thread_counts(threads: str) -> None:
    def run(n: str) -> bytes:
        env = {**os.environ, "GZMP_NUM_THREADS": n}
        return subprocess.run(
            [sys.executable, "-c", BATCH_SCRIPT], env=env, capture_output=True, check=True
        ).stdout

    one = run("1")
    assert len(one) > 0 and run(threads) == one
