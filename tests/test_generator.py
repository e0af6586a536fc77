"""Generator behaviour: tracking on the paper's walk, λ_H trade-off, online = batch,
the batch preview recursion = the direct preview sum, infinite preview, replanning,
measured-ZMP feedback, known offsets, threads."""

from __future__ import annotations

import itertools
import math
import pathlib
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import gzmp
from gil import ticks_during
from reference_servo import general, run, solve, table_cart

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass


@pytest.fixture(scope="module")
def walk() -> np.ndarray:
    return gzmp.FootstepPlan().zmp_reference(0.005)


# Online `step` sums the preview window directly, batch `run` by a backward recursion (and,
# on AVX2 CPUs, in SIMD lanes): the same numbers added in another order. The servo then
# cancels terms ~10⁵ times larger than the jerk it outputs (K_x X against the preview sum),
# which turns those last-bit differences into these state differences, per component and
# relative to that component's peak over the walk: ≤ 1e-9 (worst seen 3e-10, the small
# x-axis HAM H_y, i.e. 1e-13 kg·m²/s), the COM position and the ZMP ≤ 1e-12.
STATE_RTOL = 1e-9
COM_RTOL = 1e-12


def assert_round_off(actual: np.ndarray, desired: np.ndarray, rtol: float) -> None:
    """Every column of ``actual`` within ``rtol`` of the peak of that column of ``desired``."""
    actual, desired = np.asarray(actual), np.asarray(desired)
    assert actual.shape == desired.shape
    scale = np.abs(desired).reshape(len(desired), -1).max(axis=0)
    err = np.abs(actual - desired).reshape(len(desired), -1).max(axis=0)
    assert np.all(err <= rtol * scale + 1e-300), (err / np.maximum(scale, 1e-300)).max()


def direct_preview_sums(gen: gzmp.Generator, ref: np.ndarray) -> np.ndarray:
    """f(k) = Σ_j G(j) p̃(k+j) summed directly with numpy, p̃ held past its end, (N, nu)."""
    g = gen.gains.preview  # (N_L, nu, 2)
    nl = len(g)
    padded = np.concatenate([ref, np.repeat(ref[-1:], nl, axis=0)])
    win = np.lib.stride_tricks.sliding_window_view(padded[1:], nl, axis=0)[: len(ref)]
    out: np.ndarray = np.einsum("jua,kaj->ku", g, win, optimize=True)
    return out


def run_preview_sums(gen: gzmp.Generator, traj: gzmp.Trajectory) -> np.ndarray:
    """The preview sums a run used, from its outputs: u = −f − K_e e − K_x X, (N, nu).

    Exact to the last bits of f: f is as large as K_x X, the largest term."""
    g = gen.gains
    out: np.ndarray = -(traj.input + traj.error_sum @ g.k_e.T + traj.state @ g.k_x.T)
    return out


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_paper_walk_tracks_the_reference(walk: np.ndarray) -> None:
    for model in ("table_cart", "general"):
        traj = gzmp.Generator(model, mass=M).run(walk)
        assert len(traj) == len(walk) == 2200
        err = np.abs(traj.zmp - traj.zmp_ref)
        # The reference jumps between feet in 0.15 s; the pattern ZMP follows within 1 cm
        # and is back on the reference at the end.
        assert err.max() < 0.01, (model, err.max())
        assert np.abs(traj.zmp[-1] - walk[-1]).max() < 1e-3
        np.testing.assert_allclose(traj.com[-1], walk[-1], atol=2e-3)


def test_batch_run_matches_an_independent_numpy_servo(walk: np.ndarray) -> None:
    ref = walk[::4][:300]
    for model in ("table_cart", "general"):
        dt = 0.02
        gen = gzmp.Generator(model, dt=dt, preview_steps=100, mass=M)
        if model == "table_cart":
            a, b, c = table_cart(dt, 0.3, 9.81)
            q_x = np.zeros((6, 6))
        else:
            a, b, c = general(dt, 0.3, 9.81, 16.424)
            q_x = np.diag([0, 0, 0, 0, 10, 10, 0, 0, 0, 0.0])
        g = solve(a, b, c, np.eye(2), q_x, 1e-6 * np.eye(gen.nu), 100)
        xs, ps = run(a, b, c, g, ref)
        traj = gen.run(ref)
        np.testing.assert_allclose(traj.state, xs, rtol=0, atol=1e-9)
        np.testing.assert_allclose(traj.zmp, ps, rtol=0, atol=1e-9)


def test_larger_lambda_uses_less_momentum_and_approaches_table_cart(walk: np.ndarray) -> None:
    peaks = [np.abs(gzmp.Generator("general", lambda_h=lam, mass=M).run(walk).ham).max()
             for lam in (1.0, 10.0, 100.0, 1000.0)]  # fmt: skip
    assert all(x > y for x, y in itertools.pairwise(peaks)), peaks
    stiff = gzmp.Generator("general", lambda_h=1e6, mass=M).run(walk)
    cart = gzmp.Generator("table_cart").run(walk)
    assert np.abs(stiff.com - cart.com).max() < 1e-3
    assert np.abs(stiff.ham).max() < 1e-3


def test_online_step_equals_batch_run(walk: np.ndarray) -> None:
    offset = np.zeros_like(walk)
    offset[400:, 0] = 0.004 * np.sin(np.arange(len(walk) - 400) * 0.01)
    for model, steps in itertools.product(("table_cart", "general"), (400, None)):
        gen = gzmp.Generator(model, preview_steps=steps, mass=M)
        traj = gen.run(walk, zmp_offset=offset)
        gen.reset(com=walk[0])
        # Feed the queue in chunks, as a planner would.
        for start in range(0, len(walk), 500):
            gen.push(walk[start : start + 500], offset[start : start + 500])
        samples = [gen.step() for _ in range(len(walk))]
        assert_round_off([s.state for s in samples], traj.state, STATE_RTOL)
        assert_round_off([s.zmp for s in samples], traj.zmp, COM_RTOL)
        assert_round_off([s.com for s in samples], traj.com, COM_RTOL)
        assert_round_off([s.error_sum for s in samples], traj.error_sum, STATE_RTOL)
        assert gen.pending == 0 and gen.index == len(walk)
        with pytest.raises(gzmp.EmptyQueueError):
            gen.step()


@pytest.mark.parametrize("model", ["table_cart", "general"])
@pytest.mark.parametrize("steps", [100, 400, 1600])
def test_run_equals_the_direct_preview_sum(walk: np.ndarray, model: str, steps: int) -> None:
    """`run`'s backward recursion gives the direct window sums to ≤ 1e-12 relative."""
    gen = gzmp.Generator(model, preview_steps=steps, mass=M)
    offset = np.zeros_like(walk)
    offset[600:] = 0.003 * np.cos(np.arange(len(walk) - 600)[:, None] * [0.02, 0.013])
    for d in (None, offset):
        traj = gen.run(walk, zmp_offset=d)
        reference = walk if d is None else walk - d
        assert rel(run_preview_sums(gen, traj), direct_preview_sums(gen, reference)) <= 1e-12


def test_infinite_preview_equals_twenty_seconds_of_preview(walk: np.ndarray) -> None:
    for model in ("table_cart", "general"):
        infinite = gzmp.Generator(model, preview_steps=None, mass=M)
        finite = gzmp.Generator(model, preview_steps=4000, mass=M)  # 20 s at 5 ms
        assert infinite.preview_steps is None and "preview_steps=None" in repr(infinite)
        a, b = infinite.run(walk), finite.run(walk)
        assert rel(run_preview_sums(infinite, a), run_preview_sums(finite, b)) <= 1e-12
        assert_round_off(a.com, b.com, COM_RTOL)
        assert_round_off(a.state, b.state, STATE_RTOL)
        # The online step previews the whole queue: its gains fold the decayed tail into
        # the last one, so a constant reference sums to the infinite total exactly.
        g = infinite.gains.preview
        assert 300 < len(g) < 4000
        total = g.sum(axis=0)
        np.testing.assert_allclose(total, finite.gains.preview.sum(axis=0), rtol=1e-12)


def test_infinite_preview_from_a_configuration_file(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "walk.toml"
    path.write_text("[generator]\nmodel = 'table_cart'\npreview_time = inf\n")
    cfg = gzmp.config.load(path)
    assert math.isinf(cfg.generator.preview_time) and cfg.generator.preview_steps is None
    gen = cfg.generator.build()
    assert gen.preview_steps is None
    walk = gzmp.FootstepPlan(n_steps=2).zmp_reference(gen.dt)
    np.testing.assert_array_equal(
        gen.run(walk).com, gzmp.Generator("table_cart", **_settings(cfg)).run(walk).com
    )


def _settings(cfg: gzmp.config.Config) -> dict[str, object]:
    g = cfg.generator
    keys = ("dt", "com_height", "mass", "gravity", "q_e", "r", "lambda_h")
    return {k: getattr(g, k) for k in keys} | {"preview_steps": None}


def test_a_ten_minute_walk_runs_in_one_call() -> None:
    """120,000 samples: the recursion's cost and memory do not depend on N_L."""
    plan = gzmp.FootstepPlan(n_steps=599)
    ref = plan.zmp_reference(0.005)
    assert len(ref) >= 120_000
    for steps in (400, None):
        traj = gzmp.Generator("general", preview_steps=steps, mass=M).run(ref)
        assert len(traj) == len(ref)
        assert np.abs(traj.zmp - traj.zmp_ref).max() < 0.01
        np.testing.assert_allclose(traj.com[-1], ref[-1], atol=2e-3)


def test_known_offset_shifts_what_the_pattern_tracks(walk: np.ndarray) -> None:
    offset = np.zeros_like(walk)
    offset[300:] = [0.01, -0.005]
    gen = gzmp.Generator("general", mass=M)
    with_offset = gen.run(walk, zmp_offset=offset)
    shifted = gen.run(walk - offset)
    np.testing.assert_allclose(with_offset.state, shifted.state, atol=1e-10)
    np.testing.assert_allclose(with_offset.zmp, shifted.zmp + offset, atol=1e-10)
    np.testing.assert_array_equal(with_offset.zmp_offset, offset)


def test_replanning_ahead_changes_only_the_future(walk: np.ndarray) -> None:
    gen = gzmp.Generator("general", mass=M)
    base = gen.run(walk)
    gen.reset(com=walk[0])
    gen.push(walk)
    k0, ahead = 500, 100
    before = [gen.step() for _ in range(k0)]
    assert_round_off([s.state for s in before], base.state[:k0], STATE_RTOL)
    new_future = walk[k0 + ahead :] + np.array([0.0, 0.02])
    gen.replace(ahead, new_future)
    assert gen.pending == len(walk) - k0  # overwritten, not appended twice
    np.testing.assert_array_equal(gen.queued_zmp_ref[:ahead], walk[k0 : k0 + ahead])
    # A fresh generator at the same state with the replanned queue gives the same future.
    twin = gzmp.Generator("general", mass=M)
    twin.reset(gen.state, error_sum=gen.error_sum)
    twin.push(np.vstack([walk[k0 : k0 + ahead], new_future]))
    after = [gen.step() for _ in range(len(walk) - k0)]
    twin_after = [twin.step() for _ in range(len(walk) - k0)]
    np.testing.assert_array_equal([s.state for s in after], [s.state for s in twin_after])
    assert np.abs(after[-1].com - base.com[-1]).max() > 0.01


def test_truncate_then_push_replaces_the_tail(walk: np.ndarray) -> None:
    gen = gzmp.Generator("table_cart")
    gen.push(walk[:100])
    gen.truncate(10)
    assert gen.pending == 10
    gen.push(walk[200:210])
    np.testing.assert_array_equal(gen.queued_zmp_ref, np.vstack([walk[:10], walk[200:210]]))


def test_measured_zmp_feeds_the_integral_and_nan_is_refused(walk: np.ndarray) -> None:
    gen = gzmp.Generator("general", mass=M)
    twin = gen.copy()
    for g in (gen, twin):
        g.reset(com=walk[0])
        g.push(walk[:200])
    for _ in range(50):
        gen.step()
        twin.step()
    e0 = gen.error_sum.copy()
    measured = np.array([0.01, -0.02])
    s = gen.step(measured)
    np.testing.assert_array_equal(s.zmp_feedback, measured)
    np.testing.assert_allclose(gen.error_sum, e0 + measured - s.zmp_ref, atol=1e-15)
    twin.step(measured)
    state = gen.state.copy()
    with pytest.raises(gzmp.InvalidArgumentError, match="measured_zmp"):
        gen.step([np.nan, 0.0])
    np.testing.assert_array_equal(gen.state, state)
    assert gen.index == twin.index
    np.testing.assert_array_equal(gen.step().state, twin.step().state)


def test_threads_give_serial_results(walk: np.ndarray) -> None:
    gens = [
        gzmp.Generator(m, lambda_h=lam, mass=M)
        for m in ("table_cart", "general")
        for lam in (3.0, 30.0)
    ]
    serial = [g.run(walk).com for g in gens]
    with ThreadPoolExecutor(max_workers=4) as pool:
        parallel = list(pool.map(lambda g: g.run(walk).com, gens * 3))
    for i, com in enumerate(parallel):
        np.testing.assert_array_equal(com, serial[i % len(gens)])
    # One generator stepped from several threads: every sample consumed exactly once.
    gen = gzmp.Generator("table_cart")
    gen.push(walk)
    with ThreadPoolExecutor(max_workers=4) as pool:
        indices = list(pool.map(lambda _: gen.step().index, range(len(walk))))
    assert sorted(indices) == list(range(len(walk)))


def test_run_releases_the_gil() -> None:
    """A Python thread keeps running while a long `run` computes in another thread."""
    gen = gzmp.Generator("general", mass=M)
    ref = np.zeros((200_000, 2))
    ticks, seconds = ticks_during(lambda: gen.run(ref))
    # Held GIL would freeze the counter for the whole run (tens of ms); released, it ticks on.
    assert ticks >= 5, (ticks, seconds)
