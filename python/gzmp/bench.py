"""``gzmp bench``: the headline latencies on this machine, measured from Python.

These are the costs a Python user sees (the call overhead included); ``cargo bench`` measures
the Rust cores alone. Each figure is the median of ``repeats`` timed batches, so one noisy
batch does not move it. The targets are the issues' (for the Rust cores).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Measurement", "run_benchmarks"]


@dataclass(frozen=True)
class Measurement:
    """One benchmark: ``value`` in ``unit``, and the target it is held to (if any)."""

    name: str
    value: float
    unit: str
    target: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "value": self.value, "unit": self.unit, "target": self.target}


def _per_call(fn: Callable[[], Any], calls: int, repeats: int) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` batches of ``calls`` calls."""
    fn()  # warm up (caches, lazy allocations)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def run_benchmarks(
    quick: bool = False, progress: Callable[[int, int], Any] | None = None
) -> list[Measurement]:
    """Measures the generator, the dynamics, the simulator and a closed-loop walk.

    ``quick``: fewer repetitions and a shorter walk (for tests; noisier numbers).
    """
    import gzmp
    from gzmp import experiments, walking

    scale = 0.1 if quick else 1.0
    repeats = 3 if quick else 7
    calls = max(10, int(2000 * scale))
    out: list[Measurement] = []
    steps = 8

    def done(m: Measurement) -> None:
        out.append(m)
        if progress is not None:
            progress(len(out), steps)

    plan = gzmp.FootstepPlan()
    mass = gzmp.robots.biped12().mass
    gen = gzmp.Generator(
        "general", dt=0.005, com_height=0.3, lambda_h=10.0, preview_steps=400, mass=mass
    )
    zmp_ref = plan.zmp_reference(gen.dt)
    gen.reset(com=zmp_ref[0])
    gen.push(np.repeat(zmp_ref, 1 + (calls * repeats * 10) // len(zmp_ref), axis=0))
    done(
        Measurement(
            "Generator.step (general, N_L = 400)",
            1e6 * _per_call(gen.step, calls * 10, repeats),
            "µs",
            "≤ 1 µs (Rust)",
        )
    )
    done(
        Measurement(
            "Generator.run (11 s walk, 2200 samples)",
            1e3 * _per_call(lambda: gen.run(zmp_ref), max(3, calls // 100), repeats),
            "ms",
            "≤ 1 ms",
        )
    )
    counter = iter(range(1, 1 << 30))

    def fresh_gains() -> None:  # distinct weights each call, so the gain cache is missed
        gzmp.Generator(
            "general",
            dt=0.005,
            com_height=0.3,
            lambda_h=10.0 + 1e-9 * next(counter),
            preview_steps=400,
            mass=mass,
        )

    done(
        Measurement(
            "gains: DARE + preview gains (general, N_L = 400)",
            1e6 * _per_call(fresh_gains, max(3, calls // 50), repeats),
            "µs",
            "≤ 100 µs (Rust)",
        )
    )
    model = gzmp.models.biped12()
    q = model.random_configuration(seed=1)
    v = np.linspace(-1.0, 1.0, model.nv)
    a = np.linspace(1.0, -1.0, model.nv)
    done(
        Measurement(
            "Model.rnea (biped12)",
            1e6 * _per_call(lambda: model.rnea(q, v, a), calls * 5, repeats),
            "µs",
            "≤ 0.8 µs (Rust)",
        )
    )
    done(
        Measurement(
            "Model.aba (biped12)",
            1e6 * _per_call(lambda: model.aba(q, v, a), calls * 5, repeats),
            "µs",
            "≤ 1.6 µs (Rust)",
        )
    )
    qs = np.tile(q, (1000, 1))
    done(
        Measurement(
            "Model.centroidal_map, batch of 1000 (per state)",
            1e6 * _per_call(lambda: model.centroidal_map(qs), max(3, calls // 100), repeats) / 1000,
            "µs",
        )
    )
    cfg = experiments.configuration("general_predicted", n_steps=1 if quick else 3)
    log = walking.run(cfg)
    metrics = log.metrics
    q0 = log["q"][0]  # the walk's start pose: standing on both soles
    tau = model.rnea(q0, np.zeros(model.nv), np.zeros(model.nv))[6:]
    sim = gzmp.Simulator(model, dt=1e-3, iterations=1)
    batch = 200  # 0.2 s from the start pose per batch, so the robot stays on its feet
    times = []
    for _ in range(repeats):
        sim.reset(q0)
        t0 = time.perf_counter()
        for _ in range(batch):
            sim.step(tau)
        times.append((time.perf_counter() - t0) / batch)
    done(
        Measurement(
            "Simulator.step (biped12 standing, 1 iteration)",
            1e6 * statistics.median(times),
            "µs",
            "≤ 100 µs (Rust)",
        )
    )
    walker = gzmp.Walker(cfg)
    walker.start(q0)
    v0 = np.zeros(model.nv)
    ticks = max(50, calls // 20)
    done(
        Measurement(
            "Walker.tick (biped12 standing start)",
            1e6 * _per_call(lambda: walker.tick(q0, v0), ticks, repeats),
            "µs",
            "≤ 60 µs on G1 (benches/walker_tick.py)",
        )
    )
    done(
        Measurement(
            "closed-loop walk (general_predicted), real-time factor",
            metrics["real_time_factor"],
            "× real time",
            "≥ 10×",
        )
    )
    return out


def format_table(measurements: list[Measurement]) -> str:
    """A plain-text table of the measurements."""
    width = max(len(m.name) for m in measurements)
    lines = [f"{'benchmark':{width}s}  {'value':>10s}  unit         target"]
    for m in measurements:
        lines.append(f"{m.name:{width}s}  {m.value:10.3f}  {m.unit:11s}  {m.target}")
    return "\n".join(lines)
