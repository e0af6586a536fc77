"""Speed of ``gzmp.Generator.run`` against plain numpy and Drake's ``ZmpPlanner.Plan``.

Run: ``python benches/compare_generators.py [--repeats 30] [--out results/bench_generators.md]``

The workload is the paper's 11 s walk (``gzmp.FootstepPlan()``) at dt = 5 ms (2200 samples),
general model, N_L = 400, Q_e = I, R = 1e-6 I, λ_H = 10. Rows:

* gzmp: ``Generator.run`` with gains already solved (also with ``preview_steps=None``, the
  infinite preview); gains alone timed with the cache busted (λ_H perturbed by 1e-12 relative
  per call); and end to end, a fresh cache-missed generator plus its run — what Drake's
  ``Plan`` is compared with, since it solves its LQR and builds its trajectory on every call.
* numpy: the same servo with gzmp's gains. The preview feed-forward Σ_j G(j) p_d(k+j) does not
  depend on the state, so it is computed for all k at once (sliding windows of the padded
  reference contracted with G by one einsum/BLAS call); the state recursion then runs either
  literally (p = C X, e_sum += p − p_d, u = …, X = A X + B u) or in closed-loop form
  z(k+1) = M z(k) + w(k) with z = [e_sum(k−1); X(k)] (one 12×12 mat-vec per step).
* numpy+scipy gains: Riccati via ``scipy.linalg.solve_discrete_are`` on the augmented system
  (A, B, C taken from gzmp) plus the preview recursion; its COM is checked with the literal loop.
* Drake (optional, ``pip install drake``): ``ZmpPlanner.Plan`` — Tedrake et al. 2015,
  continuous-time LQR on the LIPM (ZMP error Q_y = I, COM acceleration R = 1e-6 I) with a
  closed-form time-varying term for a piecewise-linear ZMP; not the discrete preview servo.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata as md
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy
import scipy.linalg as sla
from numpy.typing import NDArray

import gzmp

F64 = NDArray[np.float64]
DT, NL = 0.005, 400
KW: dict[str, Any] = dict(
    dt=DT, com_height=0.3, mass=16.424, preview_steps=NL, gravity=9.81, q_e=np.eye(2)
)
R_U = 1e-6  # input weight R_U·I; weights go in as matrices (gzmp 0.1.0 rejects 0-d arrays)


def timeit(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Median and min wall time of ``fn()`` [ms] after one warm-up call."""
    fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts)), 1e3 * min(ts)


def feedforward(preview: F64, ref: F64) -> F64:
    """f(k) = Σ_{j=1..N_L} G(j) p_d(k+j), (N, nu), p_d held at its last value past N."""
    n, nl = len(ref), len(preview)
    padded = np.concatenate([ref, np.repeat(ref[-1:], nl, axis=0)])
    win = np.lib.stride_tricks.sliding_window_view(padded[1:], nl, axis=0)[:n]  # (N, 2, N_L)
    out: F64 = np.einsum("jua,kaj->ku", preview, win, optimize=True)
    return out


def run_literal(k_e: F64, k_x: F64, preview: F64, a: F64, b: F64, c: F64, ref: F64) -> F64:
    """The servo as written; returns the COM (N, 2)."""
    f = feedforward(preview, ref)
    x = np.zeros(a.shape[0])
    x[:2] = ref[0]
    e_sum = np.zeros(2)
    com = np.empty_like(ref)
    for k in range(len(ref)):
        com[k] = x[:2]
        e_sum += c @ x - ref[k]
        u = -k_e @ e_sum - k_x @ x - f[k]
        x = a @ x + b @ u
    return com


def run_closed_loop(k_e: F64, k_x: F64, preview: F64, a: F64, b: F64, c: F64, ref: F64) -> F64:
    """Same servo, z(k+1) = M z(k) + w(k) with z = [e_sum(k−1); X(k)]; returns the COM."""
    nx = a.shape[0]
    m = np.block([[np.eye(2), c], [-b @ k_e, a - b @ (k_e @ c + k_x)]])
    w = np.hstack([-ref, (ref @ k_e.T - feedforward(preview, ref)) @ b.T])
    z = np.zeros(2 + nx)
    z[2:4] = ref[0]
    zs = np.empty((len(ref), 2 + nx))
    for k in range(len(ref)):
        zs[k] = z
        z = m @ z + w[k]
    return zs[:, 2:4]


def scipy_gains(a: F64, b: F64, c: F64, q_x: F64, r: F64, nl: int) -> tuple[F64, F64, F64]:
    """K_e, K_x and G(1..N_L) of the augmented system, via solve_discrete_are."""
    nx, nu = b.shape
    at = np.block([[np.eye(2), c @ a], [np.zeros((nx, 2)), a]])
    bt = np.vstack([c @ b, b])
    qt = sla.block_diag(np.eye(2), q_x)
    p = sla.solve_discrete_are(at, bt, qt, r)
    lhs = r + bt.T @ p @ bt
    kt = np.linalg.solve(lhs, bt.T @ p @ at)
    act_t = (at - bt @ kt).T
    proj = np.linalg.solve(lhs, bt.T)  # (R + B̃ᵀP̃B̃)⁻¹ B̃ᵀ
    g = np.empty((nl, nu, 2))
    g[0] = -kt[:, :2]
    xt = -act_t @ p[:, :2]
    for i in range(1, nl):
        g[i] = proj @ xt
        xt = act_t @ xt
    return kt[:, :2], kt[:, 2:], g


def drake_rows(ref: F64, repeats: int, com_ref: F64) -> tuple[list[list[Any]], str]:
    """Rows for ZmpPlanner.Plan, or a 'not available' row; plus an info line."""
    try:
        from pydrake.trajectories import PiecewisePolynomial

        try:  # Drake 1.51 has it in pydrake.planning, older ones in systems.controllers
            zmp_planner: Any = importlib.import_module("pydrake.planning").ZmpPlanner
        except (ImportError, AttributeError):
            zmp_planner = importlib.import_module("pydrake.systems.controllers").ZmpPlanner
    except (ImportError, AttributeError) as exc:
        row = ["Drake ZmpPlanner.Plan", f"not available: {exc}", "—", "—", "—", "—"]
        return [row], f"Drake: not available ({exc})"
    t = np.arange(len(ref)) * DT
    kinks = np.flatnonzero(np.abs(np.diff(ref, 2, axis=0)).max(axis=1) > 1e-12) + 1
    knots = np.unique(np.concatenate([[0], kinks, [len(ref) - 1]]))
    x0 = np.array([*ref[0], 0.0, 0.0])
    rows, info = [], []
    what = "continuous LQR on LIPM + closed-form time-varying term, FOH ZMP with"
    for label, idx in (("knots", knots), ("every sample", np.arange(len(ref)))):
        zmp = PiecewisePolynomial.FirstOrderHold(t[idx], ref[idx].T)
        planner = zmp_planner()

        def plan(zmp: Any = zmp, planner: Any = planner) -> None:
            planner.Plan(zmp, x0, KW["com_height"], 9.81, np.eye(2), R_U * np.eye(2))

        def plan_com(plan: Callable[[], None] = plan, planner: Any = planner) -> F64:
            plan()
            return np.asarray(planner.get_nominal_com().vector_values(t)).T

        com = plan_com()
        info.append(f"{label}: max |COM_drake − COM_gzmp| = {np.abs(com - com_ref).max():.3e} m")
        seg = f"{what} {len(idx) - 1} segments"
        rows.append([f"Drake Plan ({label})", seg, *timeit(plan, repeats), "e2e", "n/a"])
        rows.append(
            [f"Drake Plan + COM at {len(t)} t ({label})", seg + ", then vector_values",
             *timeit(plan_com, repeats), "e2e", "n/a"]
        )  # fmt: skip
    return rows, "Drake (different formulation, for information): " + "; ".join(info)


def version(name: str) -> str:
    """Installed version of a distribution, or 'not installed'."""
    try:
        return md.version(name)
    except md.PackageNotFoundError:
        return "not installed"


def cpu_model() -> str:
    """platform.processor(), else the model name in /proc/cpuinfo, else the machine type."""
    info = Path("/proc/cpuinfo")
    names = [ln.split(":", 1)[1].strip() for ln in info.read_text().splitlines()
             if ln.startswith("model name")] if info.exists() else []  # fmt: skip
    return platform.processor() or (names[0] if names else platform.machine())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--out", type=Path, default=Path("results/bench_generators.md"))
    args = ap.parse_args()
    n = args.repeats

    gen = gzmp.Generator("general", lambda_h=10.0, r=R_U * np.eye(4), **KW)
    ref = gzmp.FootstepPlan().zmp_reference(gen.dt)
    g = gen.gains
    mats = (g.k_e, g.k_x, g.preview, g.a, g.b, g.c)
    com_gz = gen.run(ref).com
    com_lit = run_literal(*mats, ref)
    com_cl = run_closed_loop(*mats, ref)
    q_x, r = gen.q_x, gen.r
    k_e, k_x, prev = scipy_gains(g.a, g.b, g.c, q_x, r, NL)
    com_sp = run_literal(k_e, k_x, prev, g.a, g.b, g.c, ref)
    d_gain = np.abs(np.hstack([k_e, k_x]) - np.hstack([g.k_e, g.k_x])).max()
    d_gain /= np.abs(np.hstack([g.k_e, g.k_x])).max()
    d_prev = np.abs(prev - g.preview).max() / np.abs(g.preview).max()
    worst = max(np.abs(c - com_gz).max() for c in (com_lit, com_cl, com_sp))

    bust = iter(range(1, 10**9))

    def gz_gains() -> None:
        lam = 10.0 * (1.0 + next(bust) * 1e-12)  # new key: the gain cache misses
        _ = gzmp.Generator("general", lambda_h=lam, r=R_U * np.eye(4), **KW).gains

    def gz_e2e() -> None:
        lam = 10.0 * (1.0 + next(bust) * 1e-12)
        gzmp.Generator("general", lambda_h=lam, r=R_U * np.eye(4), **KW).run(ref)

    gen_inf = gzmp.Generator(
        "general", lambda_h=10.0, r=R_U * np.eye(4), **(KW | {"preview_steps": None})
    )
    t_run = timeit(lambda: gen.run(ref), n)
    t_inf = timeit(lambda: gen_inf.run(ref), n)
    t_gains = timeit(gz_gains, n)
    t_e2e = timeit(gz_e2e, n)

    def dev(com: F64) -> str:
        return f"{np.abs(com - com_gz).max():.1e} m"

    rows: list[list[Any]] = [
        ["gzmp Generator.run", "discrete preview servo (Rust), cached gains", *t_run, "run", "0"],
        ["gzmp Generator.run, N_L = ∞", "the same, infinite preview", *t_inf, "run",
         dev(gen_inf.run(ref).com)],
        ["numpy, literal loop", "same servo, gzmp gains; vectorized preview sum", *timeit(
            lambda: run_literal(*mats, ref), n), "run", dev(com_lit)],
        ["numpy, closed-loop form", "same servo, gzmp gains; z ← M z + w", *timeit(
            lambda: run_closed_loop(*mats, ref), n), "run", dev(com_cl)],
        ["gzmp gains (cache missed)", "Riccati (SDA) + geometric preview form (Rust)", *t_gains,
         "gains", "—"],
        ["numpy+scipy gains", "solve_discrete_are + preview recursion", *timeit(
            lambda: scipy_gains(g.a, g.b, g.c, q_x, r, NL), n), "gains", dev(com_sp)],
        ["gzmp end to end", "new generator (gains, cache missed) + run", *t_e2e, "e2e", "0"],
    ]  # fmt: skip
    d_rows, d_info = drake_rows(ref, n, com_gz)
    rows += d_rows
    e2e = t_e2e[0]
    base = {"run": t_run[0], "gains": t_gains[0], "e2e": e2e}

    lines = [
        "| implementation | computes | median [ms] | min [ms] | ratio to gzmp "
        "| max \\|ΔCOM\\| vs gzmp |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    for name, what, med, best, kind, delta in rows:
        if isinstance(med, str):
            lines.append(f"| {name} | {what} | — | — | — | — |")
            continue
        ref_ms = base[kind]
        lines.append(
            f"| {name} | {what} | {med:.3f} | {best:.3f} | {med / ref_ms:.1f}× | {delta} |"
        )
    notes = [
        f"Walk: {len(ref)} samples, dt = {DT} s, general model, N_L = {NL}; {n} repeats "
        "after one warm-up; ratio = median / median of gzmp's row of the same kind "
        "(run rows vs Generator.run, gains rows vs gzmp gains, Drake vs gzmp end to end "
        f"= {e2e:.3f} ms, since Plan solves its LQR and builds the trajectory).",
        f"numpy vs gzmp COM: literal {np.abs(com_lit - com_gz).max():.2e} m, closed-loop "
        f"{np.abs(com_cl - com_gz).max():.2e} m, scipy gains {np.abs(com_sp - com_gz).max():.2e}"
        f" m (all ≤ 1e-9 m: {worst <= 1e-9}); scipy gains vs gzmp: "
        f"max |ΔK|/max |K| {d_gain:.1e}, max |ΔG|/max |G| {d_prev:.1e}.",
        d_info,
        f"Machine: {cpu_model()}, {os.cpu_count()} CPUs, "
        f"{platform.system()} {platform.release()}; Python {platform.python_version()}.",
        f"Versions: gzmp {gzmp.__version__}, numpy {np.__version__}, scipy {scipy.__version__}"
        f", drake {version('drake')}.",
    ]
    text = "\n".join(lines) + "\n\n" + "\n".join(f"- {s}" for s in notes) + "\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    if worst > 1e-9:
        raise SystemExit(f"numpy COM differs from gzmp by {worst:.2e} m > 1e-9 m")


if __name__ == "__main__":
    main()
