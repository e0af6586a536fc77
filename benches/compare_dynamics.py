"""Speed of gzmp's rigid-body dynamics against Pinocchio's Python binding, same run, same states.

Run: ``python benches/compare_dynamics.py [--calls 2000] [--runs 7] [--batch 10000]
[--out results/bench_dynamics.md]`` (needs ``pip install pin``).

Model: the paper's biped, ``gzmp.robots.biped12().model`` (free-flyer, nq = 19, nv = 18) and
the same URDF loaded by ``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())``. Joint order may
differ, so q/v are permuted by joint name (``idx_q``/``idx_v``) and results are compared in
Pinocchio's order; every function must agree to max |Δ| ≤ 1e-9 before anything is timed.

1. Per call from Python, one state: ``runs`` × ``calls`` calls, µs per call (min and median of
   the runs), gzmp with and without ``out=``; ratio = Pinocchio / gzmp.
2. Batched: one gzmp call on ``batch`` random states (GIL released, split across the cores)
   against a Python loop of Pinocchio calls over the same states; ``runs`` repeats.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import os
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

import gzmp

F64 = NDArray[np.float64]
TOL = 1e-9
FRAME = "l_sole"
Spec = tuple[Callable[..., Any], tuple[Any, ...], Callable[..., Any], tuple[Any, ...], str, str]


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


Case = tuple[Callable[..., object], Sequence[Any], dict[str, Any]]


def bench(cases: Sequence[Case], n: int, runs: int, unit: float = 1e3) -> list[tuple[float, float]]:
    """Min and median time per call [ns/unit, default µs] of each ``fn(*args, **kw)``: runs × n
    calls, the cases interleaved run by run so that drift of the machine hits all alike."""
    ts: list[list[float]] = [[] for _ in cases]
    for fn, args, kw in cases:
        fn(*args, **kw)
    for _ in range(runs):
        for t, (fn, args, kw) in zip(ts, cases, strict=True):
            t0 = time.perf_counter_ns()
            for _ in range(n):
                fn(*args, **kw)
            t.append((time.perf_counter_ns() - t0) / n / unit)
    return [(min(t), float(np.median(t))) for t in ts]


class Pair:
    """gzmp and Pinocchio models of the biped with index maps: x_pin = x_gz[perm]."""

    def __init__(self) -> None:
        self.gz = gzmp.robots.biped12().model
        self.pm = pin.buildModelFromUrdf(
            str(gzmp.robots.urdf_path("biped12")), pin.JointModelFreeFlyer()
        )
        self.pd = self.pm.createData()
        pm, gz = self.pm, self.gz
        assert (pm.nq, pm.nv) == (gz.nq, gz.nv) == (19, 18), (pm.nq, pm.nv, gz.nq, gz.nv)
        assert sorted(pm.names[2:]) == sorted(gz.joint_names)
        self.pq = np.full(pm.nq, -1)
        self.pv = np.full(pm.nv, -1)
        self.pq[:7], self.pv[:6] = np.arange(7), np.arange(6)
        for k, name in enumerate(gz.joint_names):
            j = pm.joints[pm.getJointId(name)]
            assert j.nq == j.nv == 1, name
            self.pq[j.idx_q], self.pv[j.idx_v] = 7 + k, 6 + k
        assert (self.pq >= 0).all() and (self.pv >= 0).all()
        self.fid = pm.getFrameId(FRAME)
        self.same_order = bool((self.pv == np.arange(pm.nv)).all())

    def funcs(self) -> dict[str, Spec]:
        """name → (gzmp fn, gzmp trailing args, Pinocchio fn, its trailing args, inputs, kind)."""
        gz, lwa, ccm = self.gz, pin.LOCAL_WORLD_ALIGNED, pin.computeCentroidalMomentum
        return {
            "rnea": (gz.rnea, (), pin.rnea, (), "qva", "v"),
            "aba": (gz.aba, (), pin.aba, (), "qvt", "v"),
            "crba": (gz.crba, (), pin.crba, (), "q", "vv"),
            "nonlinear_effects": (gz.nonlinear_effects, (), pin.nonLinearEffects, (), "qv", "v"),
            "centroidal_map": (gz.centroidal_map, (), pin.computeCentroidalMap, (), "q", "6v"),
            "centroidal_momentum": (gz.centroidal_momentum, (), ccm, (), "qv", "6"),
            "center_of_mass": (gz.center_of_mass, (), pin.centerOfMass, (), "q", "3"),
            f"frame_jacobian({FRAME}, LWA)": (
                gz.frame_jacobian,
                (FRAME, "local_world_aligned"),
                pin.computeFrameJacobian,
                (self.fid, lwa),
                "q",
                "6v",
            ),
        }

    def to_pin(self, x: F64, kind: str) -> F64:
        """A gzmp result (one state) permuted into Pinocchio's order."""
        if kind == "v":
            return x[self.pv]
        if kind == "vv":
            return x[np.ix_(self.pv, self.pv)]
        if kind == "6v":
            return x[:, self.pv]
        return x


def pin_ref(fn: Callable[..., Any], args: Sequence[Any], kind: str) -> F64:
    """A copy of Pinocchio's result (Force → its 6-vector; crba symmetrized)."""
    res = fn(*args)
    out = np.array(getattr(res, "vector", res), dtype=float, copy=True)
    return np.triu(out) + np.triu(out, 1).T if kind == "vv" else out


def diff(x: F64, y: F64) -> float:
    return float(np.abs(x - y).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--out", type=Path, default=Path("results/bench_dynamics.md"))
    o = ap.parse_args()
    p = Pair()
    gz, fs = p.gz, p.funcs()
    rng = np.random.default_rng(0)
    nb = o.batch
    g = {"q": np.ascontiguousarray([gz.random_configuration(s) for s in range(nb)])}
    g |= {c: rng.standard_normal((nb, gz.nv)) for c in "vat"}  # gzmp order; v, a, τ
    pn = {c: np.ascontiguousarray(x[:, p.pq if c == "q" else p.pv]) for c, x in g.items()}
    notes: list[str] = []
    # --- correctness on 50 states, single and batched
    err: dict[str, float] = {}
    pmd = (p.pm, p.pd)
    for name, (gf, gs, pf, ps, sig, kind) in fs.items():
        e = 0.0
        for i in range(50):
            ref = pin_ref(pf, [*pmd, *[pn[c][i] for c in sig], *ps], kind)
            e = max(e, diff(p.to_pin(gf(*[g[c][i] for c in sig], *gs), kind), ref))
        batched = gf(*[g[c][:50] for c in sig], *gs)
        for i in range(50):
            ref = pin_ref(pf, [*pmd, *[pn[c][i] for c in sig], *ps], kind)
            e = max(e, diff(p.to_pin(batched[i], kind), ref))
        err[name] = e
    m_raw = np.array(pin.crba(p.pm, p.pd, pn["q"][0]))
    if not np.allclose(m_raw, m_raw.T):
        notes.append("Pinocchio's crba fills the upper triangle only (symmetrized for the check).")
    else:
        notes.append("Pinocchio's crba returns the full symmetric M here.")
    bad = {k: v for k, v in err.items() if not v <= TOL}
    if bad:
        raise SystemExit(f"gzmp and Pinocchio disagree (max |Δ| > {TOL}): {bad}")
    # --- 1. per call, one state
    rows1 = []
    for name, (gf, gs, pf, ps, sig, _) in fs.items():
        ga, pa = [*[g[c][0] for c in sig], *gs], [*pmd, *[pn[c][0] for c in sig], *ps]
        buf = np.empty_like(gf(*ga))
        cases: list[Case] = [(gf, ga, {}), (gf, ga, {"out": buf}), (pf, pa, {})]
        t_g, t_o, t_p = bench(cases, o.calls, o.runs)
        rows1.append(
            f"| {name} | {t_g[1]:.2f} ({t_g[0]:.2f}) | {t_o[1]:.2f} ({t_o[0]:.2f}) | "
            f"{t_p[1]:.2f} ({t_p[0]:.2f}) | {t_p[1] / t_g[1]:.2f}× | {t_p[1] / t_o[1]:.2f}× | "
            f"{err[name]:.1e} |"
        )
    # --- 2. batched over nb states
    rows2 = []
    for name in ("rnea", "aba", "crba", "centroidal_map"):
        gf, _, pf, _, sig, kind = fs[name]
        ga = [g[c] for c in sig]
        buf = np.empty_like(gf(*ga))
        cols = [list(pn[c]) for c in sig]

        def pin_loop(pf: Callable[..., Any] = pf, cols: list[list[F64]] = cols) -> None:
            pm, pd = pmd
            for args in zip(*cols, strict=True):
                pf(pm, pd, *args)

        cases = [(gf, ga, {}), (gf, ga, {"out": buf}), (pin_loop, (), {})]
        t_g, t_o, t_p = bench(cases, 1, o.runs, unit=1e6)  # [ms]
        e = max(
            diff(p.to_pin(buf[i], kind), pin_ref(pf, [*pmd, *[c[i] for c in cols]], kind))
            for i in range(0, nb, max(1, nb // 200))
        )
        us = 1e3 / nb
        rows2.append(
            f"| {name} | {t_g[1]:.2f} ({t_g[0]:.2f}) | {t_o[1]:.2f} ({t_o[0]:.2f}) | "
            f"{t_p[1]:.2f} ({t_p[0]:.2f}) | {t_g[1] * us:.3f} | {t_o[1] * us:.3f} | "
            f"{t_p[1] * us:.3f} | {t_p[1] / t_g[1]:.1f}× | {t_p[1] / t_o[1]:.1f}× | {e:.1e} |"
        )
    ver = {k: md.version(d) for k, d in (("gzmp", "gzmp"), ("numpy", "numpy"))}
    ver["pinocchio"] = pin.__version__
    lines = [
        "# gzmp vs Pinocchio: dynamics of the biped (nq = 19, nv = 18)",
        "",
        f"## 1. Per call from Python, one state — µs per call, median (min) of {o.runs} runs × "
        f"{o.calls} calls",
        "",
        "| function | gzmp | gzmp `out=` | Pinocchio | Pin / gzmp | Pin / gzmp `out=` "
        "| max \\|Δ\\| |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: |",
        *rows1,
        "",
        f"## 2. Batched over {nb} random states — one gzmp call vs a Python loop of Pinocchio "
        f"calls; total ms, median (min) of {o.runs} runs",
        "",
        "| function | gzmp batch [ms] | gzmp batch `out=` [ms] | Pinocchio loop [ms] "
        "| gzmp µs/state | gzmp `out=` µs/state | Pin µs/state | throughput ratio "
        "| ratio `out=` | max \\|Δ\\| |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        *rows2,
        "",
        f"- Check: max |Δ| vs Pinocchio (its order, crba symmetrized) over 50 states, single "
        f"and batched, ≤ {TOL:g} for all functions before timing; batched rows re-checked on "
        f"200 of the {nb} states. Joint order identical: {p.same_order}.",
        "- Timings interleaved run by run; ratios use medians. gzmp's batched call is "
        "split across the cores (batches ≥ 4096 items); without `out=` it includes "
        "allocating the (B, …) result. Per-call "
        "times include the Python call overhead on both sides (same `f(*args)` loop).",
        *[f"- {n}" for n in notes],
        f"- Machine: {cpu_model()}, {os.cpu_count()} cores, {platform.system()} "
        f"{platform.release()}; Python {platform.python_version()}.",
        "- Versions: " + ", ".join(f"{k} {v}" for k, v in ver.items()) + ".",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    o.out.parent.mkdir(parents=True, exist_ok=True)
    o.out.write_text(text)


if __name__ == "__main__":
    main()
