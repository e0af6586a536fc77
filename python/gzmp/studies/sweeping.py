"""``gzmp.sweep``: many closed-loop walks over configuration overrides, one row per run, journaled
so that a killed or interrupted sweep resumes where it stopped (see :mod:`gzmp.studies`)."""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
from collections.abc import Iterable, Mapping
from typing import Any

from gzmp import config
from gzmp.errors import InvalidArgumentError
from gzmp.studies.backends import Backend, check_backend
from gzmp.studies.interrupts import deferred, interrupted, stop_on_sigterm
from gzmp.studies.journal import FolderLock, Journal, claim_folder, write_parquet
from gzmp.studies.rows import METRICS, TIMING
from gzmp.studies.runs import config_hash, plain, plan_runs, run_id
from gzmp.studies.spec import base_mapping

__all__ = ["sweep"]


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
    """Runs every walk of the sweep and returns the rows in run order.

    ``base``: a configuration file, mapping or :class:`gzmp.config.Config`; ``grid``: dotted
    key → values, every combination; ``random``/``samples``/``seed``: seeded random draws
    (:func:`gzmp.studies.plan_runs`). ``out``: a folder journaling each finished row to
    ``rows.csv`` at once (a rerun skips them), then ``rows.parquet`` and ``sweep.json``.
    ``backend``: ``"local"`` worker processes or ``"ray"``; ``workers``: local processes
    (default: the cores) or Ray's concurrency cap. ``progress``: a bar on stderr (None: when
    stderr is a terminal). Ctrl-C or SIGTERM stop it with :class:`StudyInterrupted`, every
    finished row kept."""
    from gzmp.progress import ProgressBar

    check_backend(backend, workers)
    data = base_mapping(base)
    config.from_dict(data, source="sweep base")  # the base itself must be valid
    grid = {k: [plain(v) for v in vs] for k, vs in (grid or {}).items()}
    runs = plan_runs(grid, random, samples, seed)
    if not runs:
        raise InvalidArgumentError("the sweep is empty: give grid values or random samples")
    keys = list(dict.fromkeys(k for r in runs for k in r))
    columns = ["run_id", *keys, *METRICS, *TIMING]
    folder = pathlib.Path(out) if out is not None else None
    with contextlib.ExitStack() as stack:
        journal = None
        if folder is not None:
            stack.enter_context(FolderLock(folder))
            claim_folder(folder, data)
            journal = stack.enter_context(Journal(folder, columns))
        rows = dict(journal.done) if journal is not None else {}
        todo = [r for r in runs if run_id(r) not in rows]
        finished = len(runs) - len(todo)
        bar = ProgressBar(f"sweep ({finished} of {len(runs)} done before)", enabled=progress)
        stack.callback(bar.close)
        try:
            with stop_on_sigterm():
                if todo:
                    with Backend(backend, workers, ray_address) as pool:
                        for row in pool.unordered(data, todo):
                            with deferred():  # the row, on disk and counted, or not at all
                                rows[row["run_id"]] = row
                                if journal is not None:
                                    journal.append(row)
                                finished += 1
                            bar.update(finished, len(runs))
        except KeyboardInterrupt as e:
            kept = (
                f"kept in {folder / 'rows.csv'}; run the same sweep again (same out folder) "
                f"to run the {len(runs) - finished} missing"
                if folder is not None
                else "not saved (no out folder)"
            )
            raise interrupted(
                e, f"sweep interrupted: {finished} of {len(runs)} runs finished, {kept}"
            ) from None
        ordered = [rows[run_id(r)] for r in runs]
        if folder is not None:
            write_parquet(ordered, columns, folder / "rows.parquet")
            spec = {
                "base": data,
                "base_hash": config_hash(data),
                "grid": grid,
                "random": random or {},
                "samples": samples,
                "seed": seed,
                "runs": len(runs),
            }
            (folder / "sweep.json").write_text(json.dumps(spec, indent=2, default=str))
    return ordered
