"""Former home of the sweeps, kept so that ``gzmp.sweeps.X`` keeps working: everything now
lives in :mod:`gzmp.studies` (run list, rows, journal, backends, :func:`~gzmp.studies.sweep`)."""

from __future__ import annotations

from gzmp.studies import (
    BACKENDS,
    METRICS,
    RANDOM_KINDS,
    TIMING,
    Backend,
    StudyInterrupted,
    evaluate,
    load_spec,
    plan_runs,
    run_id,
    sweep,
    to_structured,
)

__all__ = [
    "BACKENDS",
    "METRICS",
    "RANDOM_KINDS",
    "TIMING",
    "Backend",
    "StudyInterrupted",
    "evaluate",
    "load_spec",
    "plan_runs",
    "run_id",
    "sweep",
    "to_structured",
]
