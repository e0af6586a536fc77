"""The Riccati solution, gains and preview gains against scipy and the published values."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.linalg

import gzmp
from reference_servo import augment, general, riccati_residual, solve, table_cart

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass

GRID_DT = [0.002, 0.005, 0.01]
GRID_ZC = [0.3, 0.814]
GRID_R = [1e-8, 1e-6, 1e-4]
GRID_LAMBDA = [1.0, 10.0, 100.0]


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(("dt", "zc", "r"), list(itertools.product(GRID_DT, GRID_ZC, GRID_R)))
def test_table_cart_matches_scipy(dt: float, zc: float, r: float) -> None:
    gen = gzmp.Generator("table_cart", dt=dt, com_height=zc, r=r, preview_steps=50)
    a, b, c = table_cart(dt, zc, 9.81)
    np.testing.assert_allclose(gen.gains.a, a, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gen.gains.b, b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gen.gains.c, c, rtol=0, atol=1e-15)
    ref = solve(a, b, c, np.eye(2), np.zeros((6, 6)), r * np.eye(2), 50)
    assert gen.gains.residual <= 1e-10
    aa, bb = augment(a, b, c)
    q = scipy.linalg.block_diag(np.eye(2), np.zeros((6, 6)))
    assert riccati_residual(aa, bb, q, r * np.eye(2), gen.gains.riccati) <= 1e-10
    assert rel(gen.gains.riccati, ref.p) <= 1e-8
    assert rel(gen.gains.k_e, ref.k_e) <= 1e-8
    assert rel(gen.gains.k_x, ref.k_x) <= 1e-8
    assert rel(gen.gains.preview, ref.preview) <= 1e-8
    assert gen.gains.spectral_radius == pytest.approx(ref.spectral_radius, abs=1e-9)
    assert gen.gains.spectral_radius < 1.0


@pytest.mark.parametrize(
    ("dt", "zc", "r", "lam"), list(itertools.product(GRID_DT, GRID_ZC, GRID_R, GRID_LAMBDA))
)
def test_general_matches_scipy(dt: float, zc: float, r: float, lam: float) -> None:
    m = 16.424
    gen = gzmp.Generator(
        "general", dt=dt, com_height=zc, r=r, lambda_h=lam, mass=m, preview_steps=50
    )
    a, b, c = general(dt, zc, 9.81, m)
    np.testing.assert_allclose(gen.gains.a, a, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gen.gains.b, b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(gen.gains.c, c, rtol=0, atol=1e-15)
    q_x = np.zeros((10, 10))
    q_x[4:6, 4:6] = lam * np.eye(2)
    np.testing.assert_array_equal(gen.q_x, q_x)
    ref = solve(a, b, c, np.eye(2), q_x, r * np.eye(4), 50)
    aa, bb = augment(a, b, c)
    q = scipy.linalg.block_diag(np.eye(2), q_x)
    assert gen.gains.residual <= 1e-10
    assert riccati_residual(aa, bb, q, r * np.eye(4), gen.gains.riccati) <= 1e-10
    assert rel(gen.gains.riccati, ref.p) <= 1e-8
    assert rel(gen.gains.k_e, ref.k_e) <= 1e-8
    assert rel(gen.gains.k_x, ref.k_x) <= 1e-8
    assert rel(gen.gains.preview, ref.preview) <= 1e-8
    assert gen.gains.spectral_radius == pytest.approx(ref.spectral_radius, abs=1e-9)


def test_coupled_weights_take_the_full_path_and_match_scipy() -> None:
    """Weights that couple x and y defeat the per-axis split; the 12×12 solve must agree."""
    rng = np.random.default_rng(7)
    lq = rng.normal(size=(10, 10)) * 0.1
    q_x = lq @ lq.T
    q_x[4:6, 4:6] += 5.0 * np.eye(2)
    q_e = np.array([[1.0, 0.3], [0.3, 2.0]])
    r = np.diag([1e-6, 2e-6, 1e-6, 3e-6]) + 1e-7
    gen = gzmp.Generator("general", q_x=q_x, q_e=q_e, r=r, preview_steps=30, mass=M)
    a, b, c = general(0.005, 0.3, 9.81, 16.424)
    ref = solve(a, b, c, q_e, q_x, r, 30)
    assert gen.gains.residual <= 1e-10
    assert rel(gen.gains.riccati, ref.p) <= 1e-8
    assert rel(gen.gains.preview, ref.preview) <= 1e-8


def test_lambda_shorthand_equals_full_q_x() -> None:
    q_x = np.zeros((10, 10))
    q_x[4:6, 4:6] = 10.0 * np.eye(2)
    a = gzmp.Generator("general", lambda_h=10.0, mass=M)
    b = gzmp.Generator("general", q_x=q_x, lambda_h=123.0, mass=M)
    np.testing.assert_array_equal(a.gains.preview, b.gains.preview)


def test_kajita_classic_setting_gives_published_gains() -> None:
    """z_c = 0.814 m, Δt = 5 ms, 1.6 s preview, Q = 1, R = 1e-6 (Kajita et al., ICRA 2003).

    Published values as printed in ``src/data/PreviewControlParameters.ini`` of JRL-Japan's
    jrl-walkgen (the walking pattern generator of the HRP-2 team): Kx = 72719 21550 177.01,
    Ks = 618.7, and the preview weights F(1..320) = 618.7 777.51 952.26 1082.3 1155.3 1181.4
    1177 1156.5 1130.1 1103.3 … 5.1163 5.0282, where F(j) = −G(j) in our sign convention.
    """
    gen = gzmp.Generator("table_cart", dt=0.005, com_height=0.814, preview_steps=320)
    g = gen.gains

    def printed(value: float, published: float, digits: int = 5) -> bool:
        scale = 10.0 ** (np.floor(np.log10(abs(published))) - digits + 1)
        return abs(value - published) <= 0.5 * scale

    kx = g.k_x[0, [0, 2, 4]]  # x-axis r, ṙ, r̈
    assert printed(kx[0], 72719) and printed(kx[1], 21550) and printed(kx[2], 177.01)
    assert printed(g.k_e[0, 0], 618.7, 4)
    published = {
        1: 618.7, 2: 777.51, 3: 952.26, 4: 1082.3, 5: 1155.3, 6: 1181.4,
        7: 1177.0, 8: 1156.5, 9: 1130.1, 10: 1103.3, 319: 5.1163, 320: 5.0282,
    }  # fmt: skip
    for j, f in published.items():
        assert printed(-g.preview[j - 1, 0, 0], f), (j, -g.preview[j - 1, 0, 0], f)
    # The axes decouple: no gain from p_y to the x input.
    assert np.all(g.preview[:, 0, 1] == 0.0)


def test_zero_lambda_is_refused_where_scipy_is_silent() -> None:
    with pytest.raises(gzmp.NoStabilizingSolutionError) as info:
        gzmp.Generator("general", lambda_h=0.0, mass=M)
    message = str(info.value)
    assert "lambda_h" in message and "ΔH" in message and "detectable" in message
    assert isinstance(info.value, ValueError)
    # scipy returns an answer here, but its closed loop is not stable.
    a, b, c = general(0.005, 0.3, 9.81, 16.424)
    aa, bb = augment(a, b, c)
    q = scipy.linalg.block_diag(np.eye(2), np.zeros((10, 10)))
    r = 1e-6 * np.eye(4)
    try:
        p = scipy.linalg.solve_discrete_are(aa, bb, q, r)
    except (ValueError, np.linalg.LinAlgError):
        return  # a scipy that refuses is fine too
    k = np.linalg.solve(r + bb.T @ p @ bb, bb.T @ p @ aa)
    assert np.max(np.abs(np.linalg.eigvals(aa - bb @ k))) >= 1.0 - 1e-6


def test_gains_are_cached_per_configuration() -> None:
    a = gzmp.Generator("general", lambda_h=3.0, mass=M)
    b = gzmp.Generator("general", lambda_h=3.0, mass=M)
    np.testing.assert_array_equal(a.gains.riccati, b.gains.riccati)
    assert a.gains.iterations == b.gains.iterations
