"""Sweeps (gzmp.sweep) and weight tuning (gzmp.tune): run lists, rows, resuming after a kill,
local pool vs Ray, the CLI."""

from __future__ import annotations

import csv
import itertools
import json
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import gzmp
from gzmp import studies
from gzmp.errors import ConfigError, InvalidArgumentError

ROOT = pathlib.Path(__file__).resolve().parents[1]
SHORT = {"plan": {"n_steps": 1}, "walk": {"disturbance": {"amplitude": 8.0}}}


def deterministic(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in studies.TIMING}


def csv_rows(path: pathlib.Path) -> list[dict]:
    with path.open(newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        return [dict(zip(header, map(json.loads, cells), strict=True)) for cells in reader]


def test_plan_runs_grid_order_and_seeded_random() -> None:
    runs = studies.plan_runs({"a": [1, 2], "b": ["x", "y", "z"]})
    assert runs[:4] == [
        {"a": 1, "b": "x"},
        {"a": 1, "b": "y"},
        {"a": 1, "b": "z"},
        {"a": 2, "b": "x"},
    ]
    assert len(runs) == 6
    rnd = studies.plan_runs(
        {"a": [1]},
        {"r": {"log_uniform": [1e-8, 1e-4]}, "s": {"integers": [0, 3]}},
        samples=5,
        seed=4,
    )
    assert rnd == studies.plan_runs(
        {"a": [1]},
        {"r": {"log_uniform": [1e-8, 1e-4]}, "s": {"integers": [0, 3]}},
        samples=5,
        seed=4,
    )
    assert all(1e-8 <= r["r"] <= 1e-4 and r["s"] in range(4) for r in rnd) and len(rnd) == 5
    for bad, match in (
        ({"grid": {"a": []}}, "empty"),
        ({"random": {"r": {"normal": [0, 1]}}, "samples": 2}, "kind"),
        ({"random": {"r": {"uniform": [0, 1]}}}, "samples"),
    ):
        with pytest.raises(InvalidArgumentError, match=match):
            studies.plan_runs(bad.get("grid"), bad.get("random"), bad.get("samples", 0))


def test_sweep_rows_carry_overrides_and_metrics(tmp_path: pathlib.Path) -> None:
    grid = {"generator.lambda_h": [1.0, 100.0], "walk.disturbance.seed": [0, 1]}
    rows = gzmp.sweep(SHORT, grid, out=tmp_path, workers=2, progress=False)
    assert [(r["generator.lambda_h"], r["walk.disturbance.seed"]) for r in rows] == [
        (1.0, 0),
        (1.0, 1),
        (100.0, 0),
        (100.0, 1),
    ]
    assert all(r["error"] == "" and r["fell"] is False for r in rows)
    # λ_H buys less angular momentum in the pattern: the paper's trade-off
    assert rows[0]["pattern_ham_max"] > 10 * rows[2]["pattern_ham_max"]
    assert rows[0]["zmp_error_rms_m"] != rows[1]["zmp_error_rms_m"]  # seeds differ
    on_disk = {r["run_id"]: r for r in csv_rows(tmp_path / "rows.csv")}  # in finishing order
    assert [deterministic(on_disk[r["run_id"]]) for r in rows] == [deterministic(r) for r in rows]
    arr = studies.to_structured(rows)
    assert arr["zmp_error_rms_m"].dtype == np.float64 and arr["fell"].dtype == np.bool_
    pq = pytest.importorskip("pyarrow.parquet")
    assert pq.read_table(tmp_path / "rows.parquet").num_rows == 4
    # a rerun of the finished sweep runs nothing and returns the same rows
    again = gzmp.sweep(SHORT, grid, out=tmp_path, workers=2, progress=False)
    assert again == rows


def test_invalid_points_are_rows_with_an_error_not_a_crash() -> None:
    rows = gzmp.sweep(SHORT, {"generator.lambda_h": [0.0, -1.0], "plan.stride": [0.1]}, workers=1)
    assert "NoStabilizingSolutionError" in rows[0]["error"]
    assert "lambda_h" in rows[1]["error"] and np.isnan(rows[1]["zmp_error_rms_m"])
    with pytest.raises(ConfigError, match="typo"):
        gzmp.sweep({"plan": {"typo": 1}}, {"generator.lambda_h": [1.0]})
    with pytest.raises(InvalidArgumentError, match="backend"):
        gzmp.sweep(SHORT, {"generator.lambda_h": [1.0]}, backend="slurm")


KILLABLE = """
import sys, gzmp
gzmp.sweep({base!r}, {{"walk.disturbance.seed": list(range(8))}}, out=sys.argv[1], workers=1,
           progress=False)
"""


def test_killed_sweep_resumes_with_only_the_missing_rows(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "sweep"
    base = {"plan": {"n_steps": 2}, "walk": {"disturbance": {"amplitude": 8.0}}}
    proc = subprocess.Popen([sys.executable, "-c", KILLABLE.format(base=base), str(out)])
    journal = out / "rows.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if journal.exists() and len(journal.read_text().splitlines()) >= 1 + 3:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = csv_rows(journal)
    assert 3 <= len(before) < 8, len(before)
    rows = gzmp.sweep(base, {"walk.disturbance.seed": list(range(8))}, out=out, workers=1)
    after = csv_rows(journal)
    assert len(after) == 8 and len({r["run_id"] for r in after}) == 8  # nothing twice
    assert after[: len(before)] == before  # finished rows kept as they were (timing too)
    assert [r["walk.disturbance.seed"] for r in rows] == list(range(8))


def test_ray_gives_the_same_rows_as_the_local_pool(tmp_path: pathlib.Path) -> None:
    ray = pytest.importorskip("ray")
    grid = {"generator.lambda_h": [3.0, 30.0], "walk.disturbance.seed": [5]}
    local = gzmp.sweep(SHORT, grid, workers=2)
    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        runtime_env={"env_vars": {"GZMP_NO_PROGRESS": "1"}},
    )
    try:
        remote = gzmp.sweep(SHORT, grid, backend="ray", out=tmp_path)
    finally:
        ray.shutdown()
    assert [deterministic(r) for r in remote] == [deterministic(r) for r in local]


def test_sweep_and_tune_files_load() -> None:
    spec = studies.load_spec(ROOT / "examples" / "lambda_sweep.toml")
    assert spec["grid"]["generator.lambda_h"] == [1.0, 3.0, 10.0, 30.0, 100.0]
    assert spec["grid"]["walk.disturbance.seed"] == list(range(20))
    tune = studies.load_spec(ROOT / "examples" / "tune_weights.toml")["tune"]
    assert set(tune["space"]) == {"generator.lambda_h", "generator.r", "generator.q_e"}


def test_sweep_file_mistakes_are_named(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text("[sweep]\ngird = 1\n")
    with pytest.raises(ConfigError, match=r"\[sweep\]: unknown key 'gird'"):
        studies.load_spec(path)
    path.write_text('[sweep.grid]\n"generator.lambda_h" = 3\n')
    with pytest.raises(ConfigError, match=r"\[sweep.grid\] generator.lambda_h"):
        studies.load_spec(path)


def test_cli_sweep_writes_rows_and_figure(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        "[plan]\nn_steps = 1\n[walk]\ndisturbance = { amplitude = 8.0 }\n"
        '[sweep.grid]\n"generator.lambda_h" = [1.0, 10.0]\n'
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gzmp",
            "sweep",
            str(path),
            "--out",
            str(tmp_path / "o"),
            "--workers",
            "2",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "2 runs (0 fell, 0 invalid)" in proc.stdout
    assert len(csv_rows(tmp_path / "o" / "rows.csv")) == 2
    assert (tmp_path / "o" / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def test_tune_finds_feasible_weights_and_resumes(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("optuna")
    base = {"plan": {"n_steps": 1}}
    result = gzmp.tune(base, trials=4, seeds=2, out=tmp_path, workers=2, ham_bound=0.01)
    assert len(result.trials) == 4 and result.best is not None and result.pareto
    assert result.best["feasible"] and result.best["pattern_ham_max"] <= 0.01
    for t in result.trials:  # the objective is the worst seed's max ZMP error
        assert t["zmp_error_max_m"] == max(r["zmp_error_max_m"] for r in t["rows"])
        assert {r["walk.disturbance.seed"] for r in t["rows"]} == {0, 1}
    front = sorted((t["pattern_ham_max"], t["zmp_error_max_m"]) for t in result.pareto)
    assert all(a[1] > b[1] for a, b in itertools.pairwise(front))  # non-dominated
    assert (tmp_path / "pareto.png").read_bytes()[:4] == b"\x89PNG"
    more = gzmp.tune(base, trials=6, seeds=2, out=tmp_path, workers=2, ham_bound=0.01)
    assert len(more.trials) == 6  # continued the stored study: 2 new trials
    assert [t["params"] for t in more.trials[:4]] == [t["params"] for t in result.trials]


def test_cli_tune_writes_trials_pareto_and_study(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("optuna")
    path = tmp_path / "t.toml"
    path.write_text(
        "[plan]\nn_steps = 1\n[tune]\nseeds = 1\n[tune.space]\n"
        '"generator.lambda_h" = { log_uniform = [1.0, 100.0] }\n'
    )
    out = tmp_path / "o"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "gzmp",
            "tune",
            str(path),
            "--out",
            str(out),
            "--trials",
            "2",
            "--workers",
            "1",
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "2 trials" in proc.stdout and "best: generator.lambda_h" in proc.stdout
    trials = json.loads((out / "trials.json").read_text())
    assert len(trials["trials"]) == 2 and trials["seeds"] == 1
    assert (out / "pareto.png").read_bytes()[:4] == b"\x89PNG" and (out / "study.db").exists()
    path.write_text("[tune]\ntrails = 3\n")
    bad = subprocess.run(
        [sys.executable, "-m", "gzmp", "tune", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and "[tune]: unknown key 'trails'" in bad.stderr


def test_an_out_folder_of_another_base_is_refused(tmp_path: pathlib.Path) -> None:
    grid = {"generator.lambda_h": [0.0]}  # invalid: a fast row with an error
    rows = gzmp.sweep(SHORT, grid, out=tmp_path, workers=1)
    again = gzmp.sweep(SHORT, grid, out=tmp_path, workers=1)  # resumed from the journal
    assert np.isnan(again[0]["zmp_error_rms_m"]) and again[0]["error"] == rows[0]["error"]
    other = {**SHORT, "plan": {"n_steps": 2}}
    with pytest.raises(InvalidArgumentError, match="another base configuration"):
        gzmp.sweep(other, grid, out=tmp_path, workers=1)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("sweep = 3\n", r"\[sweep\] must be a table"),
        ("[sweep]\ngrid = [1]\n", r"\[sweep.grid\] must be a table"),
        ('[sweep.grid]\n"walk.disturbance.seed" = { range = [0, 2.5] }\n', "range needs"),
        ('[sweep]\nsamples = 2\n[sweep.random]\n"generator.r" = { uniform = [1] }\n', "bounds"),
        ('[sweep]\nsamples = 2\n[sweep.random]\n"generator.r" = { choice = [] }\n', "choice"),
        ("[sweep]\nsamples = -1\n", "samples"),
        ("[sweep\n", "not valid TOML"),
    ],
)
def test_malformed_sweep_files_are_config_errors(
    tmp_path: pathlib.Path, text: str, match: str
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match):
        studies.load_spec(path)


def test_tune_refuses_a_study_of_other_settings(tmp_path: pathlib.Path) -> None:
    pytest.importorskip("optuna")
    base = {"plan": {"n_steps": 1}}
    space = {"generator.lambda_h": {"log_uniform": [1.0, 100.0]}}
    gzmp.tune(base, space=space, trials=1, seeds=1, out=tmp_path, workers=1)
    with pytest.raises(InvalidArgumentError, match="other settings"):
        gzmp.tune(base, space=space, trials=2, seeds=2, out=tmp_path, workers=1)
    with pytest.raises(InvalidArgumentError, match="bounds"):
        gzmp.tune(base, space={"generator.r": {"log_uniform": [1e-4, 1e-8]}}, trials=1)
