"""Weight tuning, the paper's open problem ("it is not a simple matter to determine the
appropriate weight matrices such as R, Q_e and Q_x"), as a constrained two-objective search.

Each trial sets the searched keys (default: λ_H, R and Q_e, log-uniform) and walks the base
configuration under the random disturbance for ``seeds`` seeds. The objectives are the worst
measured ZMP error over the seeds (``zmp_error_max_m``, the max over x and y) and the angular
momentum the generator plans (``pattern_ham_max``, max |H| of the pattern); a trial is
infeasible when any seed falls, or when its pattern HAM exceeds ``ham_bound``. The optimizer is
Optuna's TPE sampler (multi-objective, with constraints), its study kept in SQLite
(``out/study.db``) so a rerun continues it; the seeds of a trial run on the chosen backend (a
local worker processes or Ray, :class:`gzmp.studies.Backend`). The result holds every trial,
the Pareto front (ZMP error vs HAM use) and the best feasible trial (least ZMP error); with
``out`` a figure ``pareto.png`` and ``trials.json`` are written.

Faults: a walk that crashes its worker is an error row, which makes its trial infeasible.
Ctrl-C or SIGTERM stop the study with :class:`~gzmp.studies.StudyInterrupted` (the running
trial marked failed, every finished trial kept in ``study.db``); a study killed outright leaves
its running trial RUNNING in the database, and the rerun marks it failed. Either way the rerun
runs exactly the trials still missing from ``trials``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gzmp import config
from gzmp.errors import InvalidArgumentError
from gzmp.studies.backends import Backend, check_backend
from gzmp.studies.interrupts import deferred, interrupted, stop_on_sigterm
from gzmp.studies.journal import FolderLock
from gzmp.studies.runs import check_distribution, config_hash
from gzmp.studies.spec import base_mapping

__all__ = ["DEFAULT_SPACE", "TUNE_KEYS", "TuneResult", "plot_pareto", "tune"]

DEFAULT_SPACE: dict[str, dict[str, list[float]]] = {
    "generator.lambda_h": {"log_uniform": [0.3, 300.0]},
    "generator.r": {"log_uniform": [1e-8, 1e-4]},
    "generator.q_e": {"log_uniform": [0.1, 10.0]},
}
"""The weights searched by default (dotted configuration keys, as in a sweep)."""

TUNE_KEYS = frozenset({"space", "seeds", "trials", "ham_bound", "study_name", "sampler_seed"})
"""The keys of a file's ``[tune]`` table (:func:`tune`'s keyword arguments)."""

PAPER_DISTURBANCE = 8.0  # [N], footnote 4, used when the base has none


@dataclass(frozen=True)
class TuneResult:
    """Every trial (``params``, ``zmp_error_max_m``, ``pattern_ham_max``, ``feasible``,
    ``fell``, per-seed rows), the Pareto-optimal feasible trials, and the best feasible one
    (least ZMP error; None when no trial was feasible)."""

    trials: list[dict[str, Any]]
    pareto: list[dict[str, Any]]
    best: dict[str, Any] | None


def _suggest(trial: Any, key: str, dist: Mapping[str, Any]) -> Any:
    kind, args = next(iter(dist.items()))
    if kind == "uniform":
        return trial.suggest_float(key, float(args[0]), float(args[1]))
    if kind == "log_uniform":
        return trial.suggest_float(key, float(args[0]), float(args[1]), log=True)
    if kind == "integers":
        return trial.suggest_int(key, int(args[0]), int(args[1]))
    return trial.suggest_categorical(key, list(args))


def tune(
    base: Any,
    *,
    space: Mapping[str, Mapping[str, Any]] | None = None,
    seeds: int = 3,
    trials: int = 20,
    ham_bound: float | None = None,
    out: str | os.PathLike[str] | None = None,
    study_name: str = "gzmp",
    backend: str = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    sampler_seed: int = 0,
    progress: bool | None = None,
) -> TuneResult:
    """Searches ``space`` (dotted key → ``{"log_uniform" | "uniform" | "integers": [a, b]}`` or
    ``{"choice": [...]}``) for ``trials`` trials over ``seeds`` disturbance seeds each; see the
    module docstring. Needs Optuna (``pip install optuna``)."""
    try:
        import optuna
    except ImportError:
        raise InvalidArgumentError("gzmp.tune needs Optuna: pip install optuna") from None
    from gzmp.progress import ProgressBar

    check_backend(backend, workers)
    space = dict(space or DEFAULT_SPACE)
    if not space:
        raise InvalidArgumentError("space is empty: name at least one key to search")
    for key, dist in space.items():
        check_distribution(key, dist)
    for name, value in (("seeds", seeds), ("trials", trials)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidArgumentError(f"{name} must be an integer >= 1, got {value!r}")
    if ham_bound is not None and not (isinstance(ham_bound, int | float) and ham_bound > 0):
        raise InvalidArgumentError(f"ham_bound must be positive [kg·m²/s], got {ham_bound!r}")
    data = base_mapping(base)
    walk = data.setdefault("walk", {})
    disturbance = walk.setdefault("disturbance", {})
    disturbance.setdefault("amplitude", PAPER_DISTURBANCE)
    config.from_dict(data, source="tune base")
    settings = {
        "base_hash": config_hash(data),
        "space": space,
        "seeds": seeds,
        "ham_bound": ham_bound,
    }
    folder = pathlib.Path(out) if out is not None else None
    with contextlib.ExitStack() as stack:
        if folder is not None:
            stack.enter_context(FolderLock(folder))
        study, modern = _open_study(optuna, folder, study_name, sampler_seed, settings)
        complete = optuna.trial.TrialState.COMPLETE
        finished = len(study.get_trials(deepcopy=False, states=(complete,)))
        remaining = max(0, trials - finished)
        bar = ProgressBar(f"tune ({finished} trials before)", enabled=progress)
        stack.callback(bar.close)
        try:
            with stop_on_sigterm(), Backend(backend, workers, ray_address) as pool:
                for done in range(remaining):
                    _run_trial(study, space, seeds, data, pool, ham_bound, modern)
                    finished += 1
                    bar.update(done + 1, remaining)
        except KeyboardInterrupt as e:
            kept = (
                f"kept in {folder / 'study.db'}; run the same study again (same out folder) to "
                f"run the {trials - finished} missing"
                if folder is not None
                else "not saved (no out folder)"
            )
            raise interrupted(
                e, f"tuning interrupted: {finished} of {trials} trials finished, {kept}"
            ) from None
        result = _result(study)
        if folder is not None:
            _write_outputs(folder, result, space, seeds, ham_bound)
    return result


def _open_study(
    optuna: Any,
    folder: pathlib.Path | None,
    study_name: str,
    sampler_seed: int,
    settings: Mapping[str, Any],
) -> tuple[Any, bool]:
    """The study (stored in ``folder/study.db`` when given, continued if it exists; refused if
    it was run with other ``settings``), and whether this Optuna has ``set_constraint``. Trials
    a killed run left RUNNING are marked failed (the folder lock says no one else runs it)."""
    storage = None
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        storage = f"sqlite:///{folder / 'study.db'}"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    modern = hasattr(optuna.trial.Trial, "set_constraint")  # Optuna >= 5

    def constraints(trial: Any) -> list[float]:
        return list(trial.user_attrs["constraints"])

    sampler = (
        optuna.samplers.TPESampler(seed=sampler_seed)
        if modern
        else optuna.samplers.TPESampler(seed=sampler_seed, constraints_func=constraints)
    )
    study = optuna.create_study(
        study_name=study_name,
        storage=storage,
        load_if_exists=True,
        sampler=sampler,
        directions=["minimize", "minimize"],
    )
    plain = json.loads(json.dumps(settings))
    stored = study.user_attrs.get("settings")
    if stored is None:
        study.set_user_attr("settings", plain)
    elif stored != plain:
        raise InvalidArgumentError(
            f"the stored study {study_name!r} in {folder} was run with other settings "
            f"(base, space, seeds or ham_bound); use another out folder or study_name"
        )
    running = optuna.trial.TrialState.RUNNING
    for t in study.get_trials(deepcopy=False, states=(running,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
    return study, modern


def _write_outputs(
    folder: pathlib.Path,
    result: TuneResult,
    space: Mapping[str, Any],
    seeds: int,
    ham_bound: float | None,
) -> None:
    """``trials.json`` and ``pareto.png``."""
    (folder / "trials.json").write_text(
        json.dumps(
            {
                "trials": result.trials,
                "pareto": [t["number"] for t in result.pareto],
                "best": result.best,
                "space": space,
                "seeds": seeds,
                "ham_bound": ham_bound,
            },
            indent=2,
            default=str,
        )
    )
    plot_pareto(result, folder / "pareto.png", ham_bound)


def _run_trial(
    study: Any,
    space: Mapping[str, Any],
    seeds: int,
    data: Mapping[str, Any],
    pool: Backend,
    ham_bound: float | None,
    modern: bool,
) -> None:
    """One trial: its weights asked for, walked over the seeds, its objectives told. Only the
    walks can be interrupted (Ctrl-C, SIGTERM): a signal during Optuna's database work waits
    for it to end, so a trial cut short is told failed, never left RUNNING."""
    import optuna

    trial = None
    try:
        with deferred():
            trial = study.ask()
            params = {k: _suggest(trial, k, d) for k, d in space.items()}
        rows = pool.map(data, [{**params, "walk.disturbance.seed": s} for s in range(seeds)])
        with deferred():
            study.tell(trial, _objectives(trial, rows, ham_bound, modern))
            trial = None
    except BaseException:
        if trial is not None:
            with deferred():
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
        raise


def _objectives(
    trial: Any, rows: list[dict[str, Any]], ham_bound: float | None, modern: bool
) -> list[float]:
    """Records a trial's rows and constraints (it fell or a run failed; HAM over the bound);
    returns its objectives (worst ZMP error, max pattern HAM; 1e9 when a run failed)."""
    bad = [r["error"] for r in rows if r["error"]]
    fell = any(bool(r["fell"]) for r in rows)
    zmp = max(r["zmp_error_max_m"] for r in rows) if not bad else math.inf
    ham = max(r["pattern_ham_max"] for r in rows) if not bad else math.inf
    over = (ham - ham_bound) if ham_bound is not None and math.isfinite(ham) else 0.0
    constraints = [1.0 if fell or bad else 0.0, over]
    trial.set_user_attr("constraints", constraints)
    trial.set_user_attr("rows", rows)
    if modern:
        trial.set_constraint("fell", constraints[0])
        trial.set_constraint("ham_over_bound", constraints[1])
    return [zmp if math.isfinite(zmp) else 1e9, ham if math.isfinite(ham) else 1e9]


def _result(study: Any) -> TuneResult:
    trials = []
    for t in study.trials:
        if t.values is None:
            continue
        cons = t.user_attrs.get("constraints", [1.0])
        trials.append(
            {
                "number": t.number,
                "params": dict(t.params),
                "zmp_error_max_m": t.values[0],
                "pattern_ham_max": t.values[1],
                "feasible": all(c <= 0 for c in cons),
                "fell": cons[0] > 0,
                "rows": t.user_attrs.get("rows", []),
            }
        )
    feasible = [t for t in trials if t["feasible"]]
    pareto = [
        t
        for t in feasible
        if not any(
            o["zmp_error_max_m"] <= t["zmp_error_max_m"]
            and o["pattern_ham_max"] <= t["pattern_ham_max"]
            and (o["zmp_error_max_m"], o["pattern_ham_max"])
            != (t["zmp_error_max_m"], t["pattern_ham_max"])
            for o in feasible
        )
    ]
    pareto.sort(key=lambda t: t["pattern_ham_max"])
    best = min(feasible, key=lambda t: t["zmp_error_max_m"]) if feasible else None
    return TuneResult(trials=trials, pareto=pareto, best=best)


def plot_pareto(
    result: TuneResult, path: str | os.PathLike[str], ham_bound: float | None = None
) -> pathlib.Path:
    """ZMP error vs the pattern's angular momentum of every trial, the Pareto front joined."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.subplots()
    ok = [t for t in result.trials if t["feasible"]]
    bad = [t for t in result.trials if not t["feasible"] and t["zmp_error_max_m"] < 1e8]
    ax.scatter(
        [t["pattern_ham_max"] for t in ok],
        [1e3 * t["zmp_error_max_m"] for t in ok],
        color="tab:blue",
        s=18,
        label="feasible trials",
    )
    if bad:
        ax.scatter(
            [t["pattern_ham_max"] for t in bad],
            [1e3 * t["zmp_error_max_m"] for t in bad],
            marker="x",
            color="tab:red",
            s=22,
            label="fell or over the HAM bound",
        )
    if result.pareto:
        ax.plot(
            [t["pattern_ham_max"] for t in result.pareto],
            [1e3 * t["zmp_error_max_m"] for t in result.pareto],
            "o-",
            color="black",
            markerfacecolor="none",
            label="Pareto front",
        )
    if ham_bound is not None:
        ax.axvline(ham_bound, color="gray", linestyle=":", label="HAM bound")
    ax.set_xscale("log")
    ax.set_xlabel("max |H| of the pattern [kg·m²/s]")
    ax.set_ylabel("worst measured ZMP error over the seeds [mm]")
    ax.set_title("Weight tuning: ZMP error vs angular-momentum use")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(fontsize="small")
    out = pathlib.Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png", dpi=110)
    return out
