"""Sweeps: many closed-loop walks over configuration overrides, one row of metrics per run.

A sweep starts from a base configuration (a :mod:`gzmp.config` mapping, file or
:class:`~gzmp.config.Config`) and overrides any of its keys, named by their dotted path in the
file — ``"generator.lambda_h"``, ``"generator.r"``, ``"walk.push.force"``,
``"walk.disturbance.seed"``, ``"plan.stride"``, ``"controller.com_weight"`` … — over a grid
(every combination) and/or random samples (seeded, so the run list is reproducible)::

    rows = gzmp.sweep(
        "examples/general_predicted_random.toml",
        grid={"generator.lambda_h": [1, 3, 10, 30, 100], "walk.disturbance.seed": range(20)},
        out="results/lambda_sweep",
    )

Every run is validated like a file (a bad value is that row's ``error``, the sweep goes on).
Rows are plain dicts (``run_id``, the overrides, then :data:`METRICS`); :func:`to_structured`
makes a structured numpy array. With ``out``, each finished row is appended to
``out/rows.csv`` at once, in finishing order (flushed and synced: a crash loses no finished
row), and a rerun of the same sweep skips the rows already there; ``rows.parquet`` (in run
order) is written too when pyarrow is installed. Backends: ``"local"`` (a process pool over
the cores, the default) or ``"ray"`` (``pip install gzmp[ray]``; a running cluster via
``ray_address``, else a local instance).
"""

from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import math
import os
import pathlib
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from gzmp import config
from gzmp.errors import ConfigError, GzmpError, InvalidArgumentError

__all__ = [
    "METRICS",
    "TIMING",
    "Backend",
    "evaluate",
    "load_spec",
    "plan_runs",
    "run_id",
    "sweep",
    "to_structured",
]

METRICS = (
    "fell",
    "fell_at_s",
    "zmp_error_rms_m",
    "zmp_error_p99_m",
    "zmp_error_max_m",
    "support_margin_min_m",
    "com_error_rms_m",
    "ham_max",
    "pattern_ham_max",
    "base_tilt_max_deg",
    "error",
)
"""Columns of every row after the overrides (errors in m, the p99 and max over x and y)."""

TIMING = ("wall_s",)
"""Columns that depend on the machine, not on the run (left out when comparing rows)."""

BACKENDS = ("local", "ray")
_FLOAT_METRICS = tuple(m for m in METRICS if m not in ("fell", "fell_at_s", "error"))
RANDOM_KINDS = ("uniform", "log_uniform", "integers", "choice")


# ------------------------------------------------------------------ the run list


def _base_mapping(base: Any) -> dict[str, Any]:
    if isinstance(base, config.Config):
        return base.to_dict()
    if isinstance(base, str | os.PathLike):
        spec = load_spec(base)
        return spec["base"]
    if isinstance(base, Mapping):
        return copy.deepcopy(dict(base))
    raise InvalidArgumentError(
        f"base must be a configuration file, mapping or gzmp.config.Config, got "
        f"{type(base).__name__}"
    )


def _set(data: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = data
    for key in keys[:-1]:
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise InvalidArgumentError(f"override {dotted!r}: {key!r} is not a table")
        node = child
    node[keys[-1]] = value


def _plain(value: Any) -> Any:
    """numpy scalars to Python ones (for TOML-like validation and JSON)."""
    return value.item() if isinstance(value, np.generic) else value


def plan_runs(
    grid: Mapping[str, Iterable[Any]] | None = None,
    random: Mapping[str, Mapping[str, Any]] | None = None,
    samples: int = 0,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """The override dicts of a sweep, in order: every combination of ``grid`` (keys in the
    given order, the last varying fastest), each combined with ``samples`` random draws of
    ``random`` (``{"uniform": [a, b]}``, ``{"log_uniform": [a, b]}``, ``{"integers": [a, b]}``
    inclusive, ``{"choice": [...]}``) from a generator seeded by ``seed``."""
    grid = {k: [_plain(v) for v in vs] for k, vs in (grid or {}).items()}
    for key, values in grid.items():
        if not values:
            raise InvalidArgumentError(f"grid[{key!r}] is empty")
    random = dict(random or {})
    if random and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise InvalidArgumentError(f"samples must be an integer >= 1 with random, got {samples!r}")
    draws: list[dict[str, Any]] = [{}]
    if random:
        rng = np.random.default_rng(seed)
        draws = []
        for _ in range(samples):
            draws.append({key: _draw(rng, key, dist) for key, dist in random.items()})
    combos = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    return [{**c, **d} for c in combos for d in draws]


def _draw(rng: np.random.Generator, key: str, dist: Mapping[str, Any]) -> Any:
    where = f"random[{key!r}]"
    if not isinstance(dist, Mapping) or len(dist) != 1 or next(iter(dist)) not in RANDOM_KINDS:
        raise InvalidArgumentError(
            f"{where} must be {{kind: args}} with kind in {RANDOM_KINDS}, got {dist!r}"
        )
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        if not isinstance(args, list | tuple) or not args:
            raise InvalidArgumentError(f"{where}: choice needs a non-empty list, got {args!r}")
        return _plain(args[int(rng.integers(len(args)))])
    numeric = (
        isinstance(args, list | tuple)
        and len(args) == 2
        and all(
            isinstance(a, int | float) and not isinstance(a, bool) and math.isfinite(a)
            for a in args
        )
    )
    if not numeric or args[0] > args[1]:
        raise InvalidArgumentError(f"{where}: {kind} needs finite bounds [low, high], got {args!r}")
    lo, hi = args
    if kind == "uniform":
        return float(rng.uniform(lo, hi))
    if kind == "log_uniform":
        if not lo > 0:
            raise InvalidArgumentError(f"{where}: log_uniform bounds must be positive, got {args}")
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    if not all(float(a).is_integer() for a in args):
        raise InvalidArgumentError(f"{where}: integers needs integer bounds, got {args!r}")
    return int(rng.integers(int(lo), int(hi) + 1))


def _hash(data: Any) -> str:
    return hashlib.sha1(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _claim(folder: pathlib.Path, base: Mapping[str, Any]) -> None:
    """Refuses to resume ``folder`` if it holds a sweep of another base configuration (its
    rows would be returned as this one's); records this base otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / "base.json"
    if marker.exists():
        try:
            stored = json.loads(marker.read_text()).get("base_hash")
        except (json.JSONDecodeError, AttributeError):
            stored = None
        if stored != _hash(base):
            raise InvalidArgumentError(
                f"{folder} holds a sweep of another base configuration ({marker}); use another "
                f"out folder or remove it"
            )
    else:
        marker.write_text(json.dumps({"base_hash": _hash(base), "base": base}, indent=2))


def run_id(overrides: Mapping[str, Any]) -> str:
    """A stable id of one run: a hash of its overrides (the key a rerun skips by)."""
    text = json.dumps({k: _plain(v) for k, v in sorted(overrides.items())}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


# ------------------------------------------------------------------ one run


def evaluate(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one walk: ``base`` with ``overrides`` applied; returns its row. Invalid settings
    or a failed run give a row whose ``error`` says why (metrics NaN), never an exception."""
    import time

    from gzmp import walking

    data = copy.deepcopy(dict(base))
    row: dict[str, Any] = {"run_id": run_id(overrides), **overrides}
    t0 = time.perf_counter()
    try:
        for key, value in overrides.items():
            _set(data, key, _plain(value))
        cfg = config.from_dict(data, source=f"sweep run {row['run_id']}")
        _, m = walking.run_experiment(cfg.experiment())
    except GzmpError as e:
        row.update({k: math.nan for k in METRICS})
        row.update({"fell": None, "fell_at_s": None, "error": f"{type(e).__name__}: {e}"})
    else:
        row.update(
            {
                "fell": m["fell"],
                "fell_at_s": m["fell_at_s"],
                "zmp_error_rms_m": m["zmp_error_rms_m"],
                "zmp_error_p99_m": max(m["zmp_error_p99_m"]),
                "zmp_error_max_m": max(m["zmp_error_max_m"]),
                "support_margin_min_m": m["support_margin_min_m"],
                "com_error_rms_m": m["com_error_rms_m"],
                "ham_max": m["ham_max"],
                "pattern_ham_max": m["pattern_ham_max"],
                "base_tilt_max_deg": m["base_tilt_max_deg"],
                "error": "",
            }
        )
    row["wall_s"] = time.perf_counter() - t0
    return row


def _evaluate_quietly(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`evaluate` in a worker (walks never draw progress bars)."""
    return evaluate(base, overrides)


# ------------------------------------------------------------------ the journal


class _Journal:
    """``rows.csv``: one JSON-encoded cell per column, appended and synced row by row."""

    def __init__(self, folder: pathlib.Path, columns: list[str]) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "rows.csv"
        self.columns = columns
        self.done: dict[str, dict[str, Any]] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            with self.path.open(newline="") as f:
                reader = csv.reader(f)
                header = next(reader, None)
                if header != columns:
                    raise InvalidArgumentError(
                        f"{self.path} holds another sweep (columns {header}); use another out "
                        f"folder or remove it"
                    )
                for cells in reader:
                    if len(cells) != len(columns):
                        continue  # a row cut short by a crash: run it again
                    try:
                        row = {c: json.loads(v) for c, v in zip(columns, cells, strict=True)}
                    except json.JSONDecodeError:
                        continue
                    for c in _FLOAT_METRICS:
                        if c in row and row[c] is None:
                            row[c] = math.nan  # JSON has no NaN
                    self.done[row["run_id"]] = row
        self._drop_partial_line()
        self._file = self.path.open("a", newline="")
        self._writer = csv.writer(self._file)
        if self.path.stat().st_size == 0:
            self._write(columns)

    def _drop_partial_line(self) -> None:
        """Cuts a last line a crash left unfinished (its run is simply run again)."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            os.truncate(self.path, data.rfind(b"\n") + 1)

    def _write(self, cells: list[str]) -> None:
        self._writer.writerow(cells)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: Mapping[str, Any]) -> None:
        self._write([json.dumps(_jsonable(row.get(c))) for c in self.columns])
        self.done[row["run_id"]] = dict(row)

    def close(self) -> None:
        self._file.close()


def _jsonable(value: Any) -> Any:
    value = _plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no NaN; read back as None
    return value


# ------------------------------------------------------------------ the sweep


def sweep(
    base: Any,
    grid: Mapping[str, Iterable[Any]] | None = None,
    *,
    random: Mapping[str, Mapping[str, Any]] | None = None,
    samples: int = 0,
    seed: int = 0,
    out: str | os.PathLike[str] | None = None,
    backend: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool | None = None,
) -> list[dict[str, Any]]:
    """Runs every walk of the sweep (see the module docstring) and returns the rows in run
    order. ``workers``: local processes (default: the cores) or Ray's concurrency cap.
    ``progress``: a bar on stderr (None: when stderr is a terminal)."""
    from gzmp.progress import ProgressBar

    _check_backend(backend, workers)
    data = _base_mapping(base)
    config.from_dict(data, source="sweep base")  # the base itself must be valid
    grid = {k: [_plain(v) for v in vs] for k, vs in (grid or {}).items()}
    runs = plan_runs(grid, random, samples, seed)
    if not runs:
        raise InvalidArgumentError("the sweep is empty: give grid values or random samples")
    keys = list(dict.fromkeys(k for r in runs for k in r))
    columns = ["run_id", *keys, *METRICS, *TIMING]
    journal = None
    if out is not None:
        folder = pathlib.Path(out)
        _claim(folder, data)
        journal = _Journal(folder, columns)
    done = journal.done if journal is not None else {}
    todo = [r for r in runs if run_id(r) not in done]
    bar = ProgressBar(
        f"sweep ({len(runs) - len(todo)} of {len(runs)} done before)", enabled=progress
    )
    rows = dict(done)
    finished = len(runs) - len(todo)

    def record(row: dict[str, Any]) -> None:
        nonlocal finished
        rows[row["run_id"]] = row
        if journal is not None:
            journal.append(row)
        finished += 1
        bar.update(finished, len(runs))

    try:
        if todo:
            with Backend(backend, workers, ray_address) as pool:
                for row in pool.unordered(data, todo):
                    record(row)
    finally:
        bar.close()
        if journal is not None:
            journal.close()
    ordered = [rows[run_id(r)] for r in runs]
    if out is not None:
        _write_parquet(ordered, columns, pathlib.Path(out) / "rows.parquet")
        spec = {
            "base": data,
            "base_hash": _hash(data),
            "grid": grid,
            "random": random or {},
            "samples": samples,
            "seed": seed,
            "runs": len(runs),
        }
        (pathlib.Path(out) / "sweep.json").write_text(json.dumps(spec, indent=2, default=str))
    return ordered


def _check_backend(kind: str, workers: int | None) -> None:
    if kind not in BACKENDS:
        raise InvalidArgumentError(f"backend must be one of {BACKENDS}, got {kind!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidArgumentError(f"workers must be an integer >= 1, got {workers!r}")


class Backend:
    """Where runs execute: ``"local"`` (a process pool, or in-process for one worker) or
    ``"ray"`` (remote tasks on a Ray cluster). ``unordered(base, runs)`` yields rows as they
    finish; ``map`` returns them in order. Use as a context manager."""

    def __init__(
        self, kind: str = "local", workers: int | None = None, ray_address: str | None = None
    ) -> None:
        _check_backend(kind, workers)
        self.kind = kind
        self.workers = workers
        self._pool: Any = None
        self._ray: Any = None
        if kind == "ray":
            try:
                import ray
            except ImportError:
                raise InvalidArgumentError(
                    "backend='ray' needs Ray: pip install 'gzmp[ray]' (or pip install ray)"
                ) from None
            self._started_ray = not ray.is_initialized()
            if self._started_ray:
                ray.init(
                    address=ray_address,
                    include_dashboard=False,
                    log_to_driver=False,
                    runtime_env={"env_vars": {"GZMP_NO_PROGRESS": "1"}},
                )
            self._ray = ray
            self._remote = ray.remote(num_cpus=1)(_evaluate_quietly)
            self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        else:
            self.workers = workers or os.cpu_count() or 1
            if self.workers > 1:
                import multiprocessing
                from concurrent.futures import ProcessPoolExecutor

                # fork on Linux: spawned workers re-run the caller's script unless it has an
                # `if __name__ == "__main__":` guard. gzmp holds no threads between calls, so a
                # fork copies no half-finished Rust work. Elsewhere (macOS: forking is unsafe
                # with its system libraries) spawn, which needs that guard.
                method = "fork" if sys.platform.startswith("linux") else "spawn"
                context = multiprocessing.get_context(method)
                self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=context)

    def unordered(
        self, base: Mapping[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> Iterator[dict[str, Any]]:
        """The rows of ``runs`` on ``base``, as they finish."""
        if self._ray is not None:
            ray = self._ray
            base_ref = ray.put(dict(base))
            queue, pending = list(runs), []
            while queue or pending:
                while queue and len(pending) < self.workers:
                    pending.append(self._remote.remote(base_ref, queue.pop(0)))
                ready, pending = ray.wait(pending, num_returns=1)
                yield ray.get(ready[0])
        elif self._pool is not None:
            from concurrent.futures import as_completed

            futures = [self._pool.submit(_evaluate_quietly, base, r) for r in runs]
            try:
                for future in as_completed(futures):
                    yield future.result()
            finally:
                for future in futures:
                    future.cancel()
        else:
            for r in runs:
                yield _evaluate_quietly(base, r)

    def map(
        self, base: Mapping[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> list[dict[str, Any]]:
        """The rows of ``runs`` on ``base``, in order."""
        rows = {row["run_id"]: row for row in self.unordered(base, runs)}
        return [rows[run_id(r)] for r in runs]

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(cancel_futures=True)
            self._pool = None
        if self._ray is not None and self._started_ray:
            self._ray.shutdown()  # a Ray instance this backend started itself
        self._ray = None

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _write_parquet(rows: list[dict[str, Any]], columns: list[str], path: pathlib.Path) -> None:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    table = pa.table({c: [_jsonable(r.get(c)) for r in rows] for c in columns})
    pq.write_table(table, path)


def to_structured(rows: Sequence[Mapping[str, Any]]) -> np.ndarray:
    """The rows as a structured numpy array: booleans as bool when every row has one (else
    float64 1/0 with NaN for "unknown", e.g. an invalid run's ``fell``), numbers as float64
    (NaN for missing), text as str."""
    columns = list(rows[0]) if rows else ["run_id", *METRICS, *TIMING]
    fields: list[tuple[str, Any]] = []
    for c in columns:
        every = [r.get(c) for r in rows]
        values = [v for v in every if v is not None]
        if values and all(isinstance(v, bool) for v in values):
            fields.append((c, np.bool_ if len(values) == len(every) else np.float64))
        elif all(isinstance(v, int | float) for v in values):
            fields.append((c, np.float64))
        else:
            fields.append((c, f"U{max([len(str(v)) for v in values] + [1])}"))
    out = np.zeros(len(rows), dtype=fields)
    for c, kind in fields:
        missing = math.nan if kind is np.float64 else ""
        out[c] = [missing if r.get(c) is None else r.get(c) for r in rows]
    return out


# ------------------------------------------------------------------ files


def load_spec(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads a sweep file: a configuration (``[plan]``, ``[generator]``, ``[walk]``,
    ``[controller]``) plus ``[sweep]`` with ``grid`` (``{"dotted.key" = [values]}`` or
    ``{range = [start, stop]}``), optional ``random`` (``{"dotted.key" = {uniform = [a, b]}}``),
    ``samples`` and ``seed``; and an optional ``[tune]`` table (:mod:`gzmp.tuning`).
    Returns ``{"base", "grid", "random", "samples", "seed", "tune"}``; mistakes are
    :class:`ConfigError` naming the file, table and key."""
    data = config.read_toml(path)
    section = data.pop("sweep", {})
    tune = data.pop("tune", {})
    for name, table in (("sweep", section), ("tune", tune)):
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: [{name}] must be a table, got {table!r}")
    config.from_dict(data, source=str(path))  # the base must be valid on its own
    config.refuse_unknown(section, {"grid", "random", "samples", "seed"}, str(path), "sweep")
    grid_table = section.get("grid", {})
    random = section.get("random", {})
    for name, table in (("sweep.grid", grid_table), ("sweep.random", random)):
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: [{name}] must be a table, got {table!r}")
    grid = {}
    for key, values in grid_table.items():
        if isinstance(values, Mapping) and set(values) == {"range"}:
            bounds = values["range"]
            if not (
                isinstance(bounds, list)
                and 1 <= len(bounds) <= 3
                and all(isinstance(b, int) and not isinstance(b, bool) for b in bounds)
            ):
                raise ConfigError(
                    f"{path}: [sweep.grid] {key}: range needs integers [start, stop], "
                    f"got {bounds!r}"
                )
            values = list(range(*bounds))
        if not isinstance(values, list) or not values:
            raise ConfigError(
                f"{path}: [sweep.grid] {key}: expected a non-empty list or {{range = [a, b]}}, "
                f"got {values!r}"
            )
        grid[key] = values
    samples, seed = section.get("samples", 0), section.get("seed", 0)
    for name, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"{path}: [sweep] {name}: expected an integer >= 0, got {value!r}")
    try:
        plan_runs(grid, random, samples, seed)[:0]  # the random specs, checked now
    except InvalidArgumentError as e:
        raise ConfigError(f"{path}: [sweep] {e}") from None
    return {
        "base": data,
        "grid": grid,
        "random": random,
        "samples": samples,
        "seed": seed,
        "tune": tune,
    }
