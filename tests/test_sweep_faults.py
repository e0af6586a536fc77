"""Sweeps and tuning studies under faults (issue 18): a killed or interrupted study leaves no
process behind and resumes exactly where it stopped; a walk that crashes its worker is a row.

Every case runs ``gzmp sweep`` / ``gzmp tune`` (or a small script) in its own session, so the
study and all its workers share one process group that the test can list (``/proc``) and
always kills at the end (the ``launch`` fixture), whatever happens; every wait has a timeout.

The crash hook: a worker runs each walk through ``gzmp.studies._worker.run_one``, which reads
the environment variable ``GZMP_TEST_CRASH`` — unset in normal use, set only by these tests —
as ``{"on": {dotted key: value}, "how": "abort" | "segfault" | "sigkill", "once": PATH}``: a
walk whose overrides contain the ``on`` items kills its own process the hard way (``os.abort()``,
a segfault, or SIGKILL as the out-of-memory killer sends) instead of walking; with ``once``,
only the first such walk (it creates PATH).

A zombie (a dead process its new parent has not reaped yet) counts as gone: it holds no memory
and no descriptor.
"""

from __future__ import annotations

import csv
import io
import json
import os
import pathlib
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from gzmp import studies
from gzmp.errors import InvalidArgumentError

N_RUNS = 8
SWEEP = """\
[plan]
n_steps = 1
[walk]
disturbance = {{ amplitude = 8.0 }}
[sweep.grid]
"walk.disturbance.seed" = {{ range = [0, {n}] }}
"""
TUNE = """\
[plan]
n_steps = 1
[tune]
seeds = 2
trials = {trials}
[tune.space]
"generator.lambda_h" = {{ log_uniform = [1.0, 100.0] }}
"""


# ---------------------------------------------------------------------- processes


def _stat(pid: str) -> tuple[str, int, int] | None:
    """(state, ppid, process group) of a process, None if it is gone."""
    try:
        text = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()
    return fields[0], int(fields[1]), int(fields[2])


def group_members(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group ``pgid``."""
    out = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            st = _stat(pid)
            if st is not None and st[2] == pgid and st[0] != "Z":
                out.append(int(pid))
    return out


def children(pid: int) -> list[int]:
    """Live child processes of ``pid``."""
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            st = _stat(p)
            if st is not None and st[1] == pid and st[0] != "Z":
                out.append(int(p))
    return out


def open_files(pid: int) -> list[str]:
    paths = []
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            paths.append(os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            pass
    return paths


def wait_for(what: Callable[[], Any], timeout: float, interval: float = 0.05) -> Any:
    """``what()`` once it is truthy; fails after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while True:
        value = what()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(interval)


class Launched:
    """A command started in its own session; its output goes to files (never a pipe a
    leftover worker could keep open)."""

    def __init__(self, argv: list[str], folder: pathlib.Path, env: dict[str, str]) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self._out = (folder / "stdout.txt").open("w+")
        self._err = (folder / "stderr.txt").open("w+")
        self.proc = subprocess.Popen(
            argv, stdout=self._out, stderr=self._err, env=env, start_new_session=True
        )
        self.pgid = self.proc.pid

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    @property
    def stderr(self) -> str:
        self._err.seek(0)
        return self._err.read()

    def kill_all(self) -> None:
        for pid in [self.proc.pid, *group_members(self.pgid)]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        self._out.close()
        self._err.close()


@pytest.fixture
def launch(tmp_path: pathlib.Path) -> Iterator[Callable[..., Launched]]:
    """Starts ``python -m gzmp ARGS`` (or ``python SCRIPT``) in its own session; kills its
    whole process group at the end of the test, passed or failed."""
    started: list[Launched] = []

    def start(*args: str, env: dict[str, str] | None = None, script: bool = False) -> Launched:
        argv = [sys.executable, *args] if script else [sys.executable, "-m", "gzmp", *args]
        full_env = {**os.environ, "GZMP_NO_PROGRESS": "1", **(env or {})}
        p = Launched(argv, tmp_path / f"proc{len(started)}", full_env)
        started.append(p)
        return p

    try:
        yield start
    finally:
        for p in started:
            p.kill_all()


def run_gzmp(*args: str, env: dict[str, str] | None = None, timeout: float = 300) -> str:
    """``python -m gzmp ARGS`` to completion (bounded); its stdout."""
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", *args],
        env={**os.environ, "GZMP_NO_PROGRESS": "1", **(env or {})},
        capture_output=True,
        text=True,
        timeout=timeout,
        start_new_session=True,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


# ---------------------------------------------------------------------- journals


def journal(out: pathlib.Path) -> list[dict[str, Any]]:
    """The complete rows of ``out/rows.csv`` (a line being written is not one yet)."""
    path = out / "rows.csv"
    if not path.exists():
        return []
    text = path.read_text()
    text = text[: text.rfind("\n") + 1]
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    return [dict(zip(header, map(json.loads, cells), strict=True)) for cells in reader]


def deterministic(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if k not in studies.TIMING}


def sweep_file(folder: pathlib.Path, n: int = N_RUNS) -> str:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "sweep.toml"
    path.write_text(SWEEP.format(n=n))
    return str(path)


@pytest.fixture(scope="module")
def clean(tmp_path_factory: pytest.TempPathFactory) -> dict[int, dict[str, Any]]:
    """The rows of a sweep nothing disturbed, by seed."""
    folder = tmp_path_factory.mktemp("clean")
    run_gzmp("sweep", sweep_file(folder), "--out", str(folder / "o"), "--workers", "2")
    rows = journal(folder / "o")
    assert len(rows) == N_RUNS and not any(r["error"] for r in rows)
    return {r["walk.disturbance.seed"]: deterministic(r) for r in rows}


# ---------------------------------------------------------------------- sweeps


def test_killed_sweep_leaves_no_process_and_the_rerun_runs_only_the_missing(
    tmp_path: pathlib.Path, launch: Callable[..., Launched], clean: dict[int, dict[str, Any]]
) -> None:
    out = tmp_path / "o"
    spec = sweep_file(tmp_path)
    study = launch("sweep", spec, "--out", str(out), "--workers", "2")
    wait_for(lambda: len(journal(out)) >= 2 and len(children(study.proc.pid)) == 2, 120)
    workers = children(study.proc.pid)
    journal_path = str((out / "rows.csv").resolve())
    assert journal_path in open_files(study.proc.pid)  # the parent writes it …
    for pid in workers:  # … and no worker holds it
        assert journal_path not in open_files(pid), f"worker {pid} holds the journal"
    os.kill(study.proc.pid, signal.SIGKILL)
    study.wait(timeout=10)
    t0 = time.monotonic()
    wait_for(lambda: not group_members(study.pgid), timeout=5)
    print(f"\nworkers {workers} gone {time.monotonic() - t0:.2f} s after the SIGKILL")
    before = journal(out)
    assert 2 <= len(before) < N_RUNS, len(before)
    run_gzmp("sweep", spec, "--out", str(out), "--workers", "2")
    after = journal(out)
    assert len(after) == N_RUNS and len({r["run_id"] for r in after}) == N_RUNS  # nothing twice
    assert after[: len(before)] == before  # finished rows kept as they were
    assert {r["walk.disturbance.seed"]: deterministic(r) for r in after} == clean


@pytest.mark.parametrize(
    ("sig", "target", "status"),
    [
        (signal.SIGINT, "group", 130),  # Ctrl-C in a terminal: the whole foreground group
        (signal.SIGTERM, "parent", 143),  # a scheduler stopping the job
        (signal.SIGTERM, "group", 143),  # `kill -TERM -PGID`, a container stop: every process
    ],
)
def test_interrupted_sweep_exits_cleanly_and_keeps_its_rows(
    tmp_path: pathlib.Path,
    launch: Callable[..., Launched],
    clean: dict[int, dict[str, Any]],
    sig: int,
    target: str,
    status: int,
) -> None:
    out = tmp_path / "o"
    study = launch("sweep", sweep_file(tmp_path), "--out", str(out), "--workers", "2")
    wait_for(lambda: len(journal(out)) >= 2, 120)
    (os.killpg if target == "group" else os.kill)(study.pgid, sig)
    assert study.wait(timeout=30) == status, study.stderr
    assert "sweep interrupted" in study.stderr and "run the same sweep again" in study.stderr
    wait_for(lambda: not group_members(study.pgid), timeout=5)
    rows = journal(out)
    assert 2 <= len(rows) < N_RUNS and len({r["run_id"] for r in rows}) == len(rows)
    assert (out / "rows.csv").read_text().endswith("\n")  # no half-written line
    # no row of a walk that was abandoned (workers killed by the signal are not crashes)
    assert [deterministic(r) for r in rows] == [clean[r["walk.disturbance.seed"]] for r in rows]


@pytest.mark.parametrize(
    ("how", "signame"), [("abort", "SIGABRT"), ("segfault", "SIGSEGV"), ("sigkill", "SIGKILL")]
)
def test_a_walk_that_crashes_its_worker_is_one_error_row(
    tmp_path: pathlib.Path, clean: dict[int, dict[str, Any]], how: str, signame: str
) -> None:
    out = tmp_path / "o"
    hook = {"on": {"walk.disturbance.seed": 3}, "how": how}
    env = {"GZMP_TEST_CRASH": json.dumps(hook)}
    # one worker: the walks after the crash can only run on a fresh one
    stdout = run_gzmp("sweep", sweep_file(tmp_path), "--out", str(out), "--workers", "1", env=env)
    assert f"{N_RUNS} runs (0 fell, 1 invalid)" in stdout
    rows = {r["walk.disturbance.seed"]: deterministic(r) for r in journal(out)}
    crashed = rows.pop(3)
    assert crashed["error"].startswith("WorkerDied:") and signame in crashed["error"]
    assert crashed["fell"] is None and crashed["zmp_error_rms_m"] is None  # NaN in the CSV
    assert rows == {seed: row for seed, row in clean.items() if seed != 3}


def test_a_script_without_a_main_guard_is_not_rerun_by_the_workers(
    tmp_path: pathlib.Path, launch: Callable[..., Launched]
) -> None:
    script = tmp_path / "unguarded.py"
    script.write_text(
        textwrap.dedent(
            """
            import gzmp
            print("the script ran", flush=True)
            rows = gzmp.sweep({"plan": {"n_steps": 1}}, {"generator.lambda_h": [0.0, -1.0]},
                              workers=2)
            print(len(rows), "rows", flush=True)
            """
        )
    )
    p = launch(str(script), script=True)
    assert p.wait(timeout=120) == 0, p.stderr
    text = (tmp_path / "proc0" / "stdout.txt").read_text()
    assert text.count("the script ran") == 1 and "2 rows" in text


def test_a_bug_in_a_worker_is_raised_with_its_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    # the hook with an unknown "how" raises a ValueError in the worker: not a gzmp error, so
    # not a row but the caller's exception (as an exception in the parent would be)
    monkeypatch.setenv("GZMP_TEST_CRASH", json.dumps({"on": {}, "how": "nonsense"}))
    with pytest.raises(ValueError, match="unknown how") as info:
        studies.sweep({"plan": {"n_steps": 1}}, {"generator.lambda_h": [1.0]}, workers=1)
    assert "in the worker process" in str(info.value.__cause__)
    assert "_crash_if_asked" in str(info.value.__cause__)


def test_a_folder_in_use_is_refused(tmp_path: pathlib.Path) -> None:
    from gzmp.studies.journal import FolderLock

    with FolderLock(tmp_path), pytest.raises(InvalidArgumentError, match="in use"):
        studies.sweep({"plan": {"n_steps": 1}}, {"generator.lambda_h": [0.0]}, out=tmp_path)
    rows = studies.sweep({"plan": {"n_steps": 1}}, {"generator.lambda_h": [0.0]}, out=tmp_path)
    assert "NoStabilizingSolutionError" in rows[0]["error"]  # free again once released


def test_study_interrupted_carries_its_signal() -> None:
    import pickle

    e = studies.StudyInterrupted("sweep interrupted", signal.SIGTERM)
    assert isinstance(e, KeyboardInterrupt) and e.exit_status == 143
    again = pickle.loads(pickle.dumps(e))
    assert again.signum == signal.SIGTERM and str(again) == "sweep interrupted"


def test_signals_wait_for_the_bookkeeping() -> None:
    from gzmp.studies.interrupts import deferred

    reached = False
    with pytest.raises(KeyboardInterrupt):
        with deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # a SIGINT would have been raised by now
            reached = True
    assert reached and signal.getsignal(signal.SIGINT) is signal.default_int_handler


# ---------------------------------------------------------------------- tuning


def study_states(db: pathlib.Path) -> dict[str, int]:
    """Trial counts by state in an Optuna SQLite study ({} while it is being created)."""
    if not db.exists():
        return {}
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1) as con:
            return dict(con.execute("SELECT state, count(*) FROM trials GROUP BY state"))
    except sqlite3.Error:
        return {}


def tune_file(folder: pathlib.Path, trials: int) -> str:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "tune.toml"
    path.write_text(TUNE.format(trials=trials))
    return str(path)


def load_trials(out: pathlib.Path) -> list[Any]:
    optuna = pytest.importorskip("optuna")
    study = optuna.load_study(study_name="gzmp", storage=f"sqlite:///{out / 'study.db'}")
    return study.get_trials()


def test_killed_tuning_leaves_no_process_and_the_rerun_runs_only_the_missing(
    tmp_path: pathlib.Path, launch: Callable[..., Launched]
) -> None:
    pytest.importorskip("optuna")
    out, trials = tmp_path / "o", 5
    spec = tune_file(tmp_path, trials)
    study = launch("tune", spec, "--out", str(out), "--workers", "2")
    wait_for(lambda: study_states(out / "study.db").get("COMPLETE", 0) >= 1, 120)
    os.kill(study.proc.pid, signal.SIGKILL)
    study.wait(timeout=10)
    wait_for(lambda: not group_members(study.pgid), timeout=5)
    before = [t for t in load_trials(out) if t.state.name == "COMPLETE"]
    states = study_states(out / "study.db")
    assert 1 <= len(before) < trials and states.get("RUNNING", 0) <= 1, states
    run_gzmp("tune", spec, "--out", str(out), "--workers", "2")
    after = load_trials(out)
    complete = [t for t in after if t.state.name == "COMPLETE"]
    assert len(complete) == trials  # exactly the missing trials ran
    assert [t.params for t in complete[: len(before)]] == [t.params for t in before]
    assert not [t for t in after if t.state.name == "RUNNING"]  # the killed one: FAIL
    assert len(after) == trials + states.get("RUNNING", 0)


@pytest.mark.parametrize(
    ("sig", "target", "status"),
    [(signal.SIGINT, "group", 130), (signal.SIGTERM, "parent", 143)],
)
def test_interrupted_tuning_exits_cleanly_and_keeps_its_trials(
    tmp_path: pathlib.Path, launch: Callable[..., Launched], sig: int, target: str, status: int
) -> None:
    pytest.importorskip("optuna")
    out = tmp_path / "o"
    study = launch("tune", tune_file(tmp_path, 6), "--out", str(out), "--workers", "2")
    wait_for(lambda: study_states(out / "study.db").get("COMPLETE", 0) >= 1, 120)
    (os.killpg if target == "group" else os.kill)(study.pgid, sig)
    assert study.wait(timeout=30) == status, study.stderr
    assert "tuning interrupted" in study.stderr and "run the same study again" in study.stderr
    wait_for(lambda: not group_members(study.pgid), timeout=5)
    states = study_states(out / "study.db")
    assert 1 <= states.get("COMPLETE", 0) < 6 and "RUNNING" not in states, states


def test_a_crashing_walk_in_tuning_is_one_error_row(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("optuna")
    spec = tune_file(tmp_path, 3)
    run_gzmp("tune", spec, "--out", str(tmp_path / "clean"), "--workers", "2")
    hook = {"on": {"walk.disturbance.seed": 1}, "how": "abort", "once": str(tmp_path / "once")}
    env = {"GZMP_TEST_CRASH": json.dumps(hook)}
    run_gzmp("tune", spec, "--out", str(tmp_path / "crash"), "--workers", "2", env=env)
    clean = json.loads((tmp_path / "clean" / "trials.json").read_text())["trials"]
    crash = json.loads((tmp_path / "crash" / "trials.json").read_text())["trials"]
    assert [t["params"] for t in crash] == [t["params"] for t in clean]  # TPE's random start
    errors = [(t["number"], r) for t in crash for r in t["rows"] if r["error"]]
    assert len(errors) == 1, errors
    number, row = errors[0]
    assert "WorkerDied" in row["error"] and "SIGABRT" in row["error"]
    assert not next(t for t in crash if t["number"] == number)["feasible"]
    for c, k in zip(clean, crash, strict=True):
        expected = [deterministic(r) for r in c["rows"]]
        got = [deterministic(r) for r in k["rows"]]
        if k["number"] == number:
            expected = [r for r in expected if r["run_id"] != row["run_id"]]
            got = [r for r in got if r["run_id"] != row["run_id"]]
        assert got == expected


# ---------------------------------------------------------------------- Ray


RAY_SCRIPT = """
import json, sys
import ray
import gzmp

base = {"plan": {"n_steps": 1}, "walk": {"disturbance": {"amplitude": 8.0}}}
grid = {"walk.disturbance.seed": [0, 1, 2, 3]}
try:
    out = {}
    for case, hook in (
        ("once", {"on": {"walk.disturbance.seed": 2}, "how": "abort", "once": sys.argv[1]}),
        ("always", {"on": {"walk.disturbance.seed": 2}, "how": "abort"}),
    ):
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"GZMP_NO_PROGRESS": "1",
                                           "GZMP_TEST_CRASH": json.dumps(hook)}})
        out[case] = gzmp.sweep(base, grid, backend="ray")
        ray.shutdown()
finally:
    ray.shutdown()
print("ROWS", json.dumps(out))
"""


def test_a_ray_task_whose_worker_dies_is_retried_then_a_row(
    tmp_path: pathlib.Path, launch: Callable[..., Launched], clean: dict[int, dict[str, Any]]
) -> None:
    pytest.importorskip("ray")
    script = tmp_path / "ray_crash.py"
    script.write_text(RAY_SCRIPT)
    p = launch(str(script), str(tmp_path / "once"), script=True)
    assert p.wait(timeout=600) == 0, p.stderr
    text = (tmp_path / "proc0" / "stdout.txt").read_text()
    out = json.loads(text.split("ROWS", 1)[1])
    # a worker that died once: Ray ran the task again, the row is the clean one
    assert (tmp_path / "once").exists()
    assert {r["walk.disturbance.seed"]: deterministic(r) for r in out["once"]} == {
        s: clean[s] for s in range(4)
    }
    # a walk that kills every worker it runs on: Ray's retries, then an error row
    by_seed = {r["walk.disturbance.seed"]: deterministic(r) for r in out["always"]}
    crashed = by_seed.pop(2)
    assert crashed["error"].startswith("WorkerCrashedError"), crashed["error"]
    assert f"tried {1 + studies.backends.RAY_MAX_RETRIES} times" in crashed["error"]
    assert by_seed == {s: clean[s] for s in (0, 1, 3)}
