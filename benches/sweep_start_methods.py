"""How sweep workers can be started, compared for safety and speed: ``multiprocessing``'s fork,
forkserver and spawn (each behind a ``ProcessPoolExecutor``, fork being what gzmp used before)
and gzmp's own workers (``subprocess``, fork + exec of a fixed entry point).

    python benches/sweep_start_methods.py [--runs 8] [--steps 1] [--repeat 2]

For each: whether a worker deadlocks on a lock that another thread of the parent held when the
worker was started (a thread holds it for 1.5 s; the worker waits up to 3 s), the threads the
parent already has (numpy's OpenBLAS pool starts one at import: "fork before any thread" is not
available to a process that imported numpy), the start-up cost alone (pool creation to the row
of an invalid run, which needs no walk; best of ``--startups``), and with walks the time to the
first row and runs/s.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from gzmp.studies import Backend, evaluate, plan_runs

_PROBE = threading.Lock()


def _probe() -> bool:
    """In a worker: can it take the lock? (False: it would have deadlocked.)"""
    got = _PROBE.acquire(timeout=3.0)
    if got:
        _PROBE.release()
    return got


def _lock_probe(method: str) -> str:
    hold = threading.Event()

    def holder() -> None:
        with _PROBE:
            hold.set()
            time.sleep(1.5)

    t = threading.Thread(target=holder)
    t.start()
    hold.wait()
    ctx = multiprocessing.get_context(method)
    with ProcessPoolExecutor(1, mp_context=ctx) as pool:
        ok = pool.submit(_probe).result()
    t.join()
    return "no deadlock" if ok else "DEADLOCK (lock held at fork, never released)"


def _pool_rows(method: str, workers: int, base: dict, runs: list[dict]) -> tuple[float, float]:
    t0 = time.perf_counter()
    first = None
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(["gzmp.studies"])
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        for f in as_completed([pool.submit(evaluate, base, r) for r in runs]):
            assert not f.result()["error"]
            first = first or time.perf_counter() - t0
    return first or 0.0, time.perf_counter() - t0


INVALID = {"plan.n_steps": 0}  # a row with an error at once: no walk


def _startup(method: str) -> float:
    """Seconds from creating a 1-worker pool to the row of an invalid run."""
    t0 = time.perf_counter()
    if method == "gzmp":
        with Backend("local", 1) as pool:
            assert next(iter(pool.unordered({}, [INVALID])))["error"]
            return time.perf_counter() - t0
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload(["gzmp.studies"])
    with ProcessPoolExecutor(1, mp_context=ctx) as pool:
        assert pool.submit(evaluate, {}, INVALID).result()["error"]
        return time.perf_counter() - t0


def _gzmp_rows(workers: int, base: dict, runs: list[dict]) -> tuple[float, float]:
    t0 = time.perf_counter()
    first = None
    with Backend("local", workers) as pool:
        for row in pool.unordered(base, runs):
            assert not row["error"]
            first = first or time.perf_counter() - t0
    return first or 0.0, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=1)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--startups", type=int, default=10)
    args = parser.parse_args()
    base = {"plan": {"n_steps": args.steps}, "walk": {"disturbance": {"amplitude": 8.0}}}
    runs = plan_runs({"walk.disturbance.seed": list(range(args.runs))})
    print(f"parent threads before any pool: {len(os.listdir('/proc/self/task'))}")
    print(
        f"{args.runs} walks of {args.steps} step(s); best of {args.repeat}; load {os.getloadavg()}"
    )
    for method in ("fork", "forkserver", "spawn", "gzmp"):
        probe = "no deadlock (fork + exec)" if method == "gzmp" else _lock_probe(method)
        cells = [f"start-up {min(_startup(method) for _ in range(args.startups)):.3f} s"]
        for workers in (1, 2):
            if method == "gzmp":
                times = [_gzmp_rows(workers, base, runs) for _ in range(args.repeat)]
            else:
                times = [_pool_rows(method, workers, base, runs) for _ in range(args.repeat)]
            first, total = min(t[0] for t in times), min(t[1] for t in times)
            cells.append(
                f"{workers} worker(s) {len(runs) / total:5.2f} runs/s, first row {first:.2f} s"
            )
        print(f"{method:10s} {probe:45s} " + " | ".join(cells))


if __name__ == "__main__":
    main()
