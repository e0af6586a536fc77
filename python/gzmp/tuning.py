"""Former home of weight tuning, kept so that ``gzmp.tuning.X`` keeps working: it now lives in
:mod:`gzmp.studies` (:func:`~gzmp.studies.tune`)."""

from __future__ import annotations

from gzmp.studies import DEFAULT_SPACE, TUNE_KEYS, TuneResult, plot_pareto, tune

__all__ = ["DEFAULT_SPACE", "TUNE_KEYS", "TuneResult", "plot_pareto", "tune"]
