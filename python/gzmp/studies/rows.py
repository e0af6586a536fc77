"""One run, one row: a walk of the base configuration with a run's overrides, summarised by
:data:`METRICS`; and the rows of a study as a structured numpy array.

A row is a plain dict: ``run_id``, the overrides, then :data:`METRICS` and :data:`TIMING`.
Whatever goes wrong with a run — invalid settings, a failed walk, a worker process that died
under it — is that row's ``error`` (metrics NaN), never an exception of the study.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from gzmp import config
from gzmp.errors import GzmpError
from gzmp.studies.runs import run_id, with_overrides

__all__ = ["FLOAT_METRICS", "METRICS", "TIMING", "error_row", "evaluate", "to_structured"]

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

FLOAT_METRICS = tuple(m for m in METRICS if m not in ("fell", "fell_at_s", "error"))
"""The metrics that are floats (NaN when the run has an error)."""


def error_row(overrides: Mapping[str, Any], error: str, wall_s: float = math.nan) -> dict[str, Any]:
    """The row of a run that gave no walk: metrics NaN, ``fell`` unknown, ``error`` says why."""
    row: dict[str, Any] = {"run_id": run_id(overrides), **overrides}
    row.update({k: math.nan for k in METRICS})
    row.update({"fell": None, "fell_at_s": None, "error": error, "wall_s": wall_s})
    return row


def evaluate(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Runs one walk: ``base`` with ``overrides`` applied; returns its row. Invalid settings
    or a failed run give a row whose ``error`` says why (metrics NaN), never an exception."""
    from gzmp import walking

    t0 = time.perf_counter()
    rid = run_id(overrides)
    try:
        cfg = config.from_dict(with_overrides(base, overrides), source=f"sweep run {rid}")
        m = walking.run(cfg.experiment()).metrics  # the log is dropped here
    except GzmpError as e:
        return error_row(overrides, f"{type(e).__name__}: {e}", time.perf_counter() - t0)
    return {
        "run_id": rid,
        **overrides,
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
        "wall_s": time.perf_counter() - t0,
    }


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
