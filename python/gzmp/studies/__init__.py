"""Studies: many closed-loop walks over configuration overrides — sweeps and weight tuning.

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
order) is written too when pyarrow is installed. Backends: ``"local"`` (worker processes over
the cores, the default) or ``"ray"`` (``pip install gzmp[ray]``; a running cluster via
``ray_address``, else a local instance). :func:`tune` searches weights with Optuna on the same
backends.

Under faults: workers never outlive the study (they die with it, and hold no descriptor of the
journal); a walk that crashes its worker (abort, segfault, the out-of-memory killer) is a row
with its ``error`` and the sweep goes on on a fresh worker; Ctrl-C and SIGTERM stop a study
with :class:`StudyInterrupted` (finished rows kept, the message says how to resume).

Modules, imports going down only (the studies use config and walking, never the reverse):
``runs`` (the run list), ``rows`` (one walk → one row), ``spec`` (base configurations, sweep
files), ``journal`` (the out folder), ``_worker`` (the worker process), ``backends`` (local
workers, Ray), ``interrupts`` (SIGINT/SIGTERM), ``sweeping`` (:func:`sweep`), ``tuning``
(:func:`tune`).
"""

from __future__ import annotations

from gzmp.studies.backends import BACKENDS, Backend
from gzmp.studies.interrupts import StudyInterrupted
from gzmp.studies.rows import METRICS, TIMING, evaluate, to_structured
from gzmp.studies.runs import RANDOM_KINDS, plan_runs, run_id
from gzmp.studies.spec import load_spec
from gzmp.studies.sweeping import sweep
from gzmp.studies.tuning import DEFAULT_SPACE, TUNE_KEYS, TuneResult, plot_pareto, tune

__all__ = [
    "BACKENDS",
    "DEFAULT_SPACE",
    "METRICS",
    "RANDOM_KINDS",
    "TIMING",
    "TUNE_KEYS",
    "Backend",
    "StudyInterrupted",
    "TuneResult",
    "evaluate",
    "load_spec",
    "plan_runs",
    "plot_pareto",
    "run_id",
    "sweep",
    "to_structured",
    "tune",
]
