"""The ``gzmp`` command: ``reproduce`` (the main job), ``plan``, ``simulate``, ``bench``."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import gzmp.cli

SHORT_WALK = """
name = "short"
[plan]
n_steps = 2
stride = 0.1
turn = 0.15
[generator]
model = "general"
com_height = 0.27
[walk]
predicted = true
push = { force = 3.0, angle = 1.5708, start = 1.2, end = 1.4 }
[controller]
com = [400.0, 40.0, 0.0]
"""


def gzmp_cmd(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gzmp", *args], capture_output=True, text=True, check=check
    )


def test_reproduce_writes_figures_and_results(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "results"
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", "reproduce", "--out", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "table_cart" in proc.stdout and "general" in proc.stdout
    for name in (
        "fig2_table_cart_pattern.png",
        "fig3_general_pattern.png",
        "footprints_general_pattern.png",
        "predicted_leg_momentum.png",
    ):
        png = out / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    results = json.loads((out / "results.json").read_text())
    assert results["samples"] == 2200
    for model in ("table_cart", "general"):
        assert results["patterns"][model]["zmp_error_max_m"] < 0.01
        assert results["patterns"][model]["riccati_residual"] < 1e-10
    ham = [row["ham_max"] for row in results["lambda_sweep"]]
    assert ham == sorted(ham, reverse=True)
    assert results["patterns"]["table_cart"]["ham_max"] == 0.0
    mp = results["momentum_prediction"]
    assert 2 <= mp["passes"] <= 8
    # The legs carry far more angular momentum than the general pattern asks for.
    assert max(mp["predicted_ham_max"]) > 50 * mp["pattern_ham_max"]
    # The closed-loop walks of section III, full length.
    walks = results["walking"]
    assert set(walks) == {
        "table_cart", "general", "general_random", "table_cart_predicted",
        "general_predicted", "general_predicted_random", "table_cart_feedback",
    }  # fmt: skip
    for name in walks:
        assert (out / f"{name}.npz").stat().st_size > 0
        assert (out / f"walk_{name}.png").read_bytes()[:4] == b"\x89PNG"
        assert name in (out / "summary.md").read_text()
    for name in ("table_cart", "table_cart_predicted", "general_predicted",
                 "general_predicted_random", "table_cart_feedback"):  # fmt: skip
        assert not walks[name]["fell"], name
    assert walks["general_predicted"]["zmp_error_rms_m"] < walks["table_cart"]["zmp_error_rms_m"]
    rnd = walks["general_predicted_random"]
    assert max(rnd["zmp_error_p99_m"]) < 0.03 and rnd["support_margin_min_m"] > 0
    assert rnd["seed"] == 0 and rnd["disturbance_period_s"] == 0.005


def test_reproduce_only_one_walk_with_a_seed(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "one"
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", "reproduce", "--out", str(out), "--only",
         "general_predicted_random", "--seed", "7", "--progress"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "general_predicted_random" in proc.stdout and "%" in proc.stderr  # progress shown
    gif = out / "walk_general_predicted_random.gif"
    assert gif.read_bytes()[:6] == b"GIF89a"
    assert (out / "fig4_biped12.png").read_bytes()[:4] == b"\x89PNG"
    results = json.loads((out / "results.json").read_text())
    assert list(results["walking"]) == ["general_predicted_random"]
    assert results["walking"]["general_predicted_random"]["seed"] == 7
    bad = subprocess.run(
        [sys.executable, "-m", "gzmp", "reproduce", "--out", str(out), "--only", "moonwalk"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode != 0 and "moonwalk" in bad.stderr


def test_help_and_version(capsys: object) -> None:
    parser = gzmp.cli.build_parser()
    assert "reproduce" in parser.format_help()
    proc = subprocess.run(
        [sys.executable, "-m", "gzmp", "--version"], capture_output=True, text=True, check=True
    )
    assert proc.stdout.startswith("gzmp ")


@pytest.mark.parametrize("command", ["reproduce", "plan", "simulate", "bench", "sweep", "tune"])
def test_every_command_has_help(command: str) -> None:
    proc = gzmp_cmd(command, "--help")
    assert "usage: gzmp " + command in proc.stdout
    assert "--out" in proc.stdout or command == "bench"


def test_plan_writes_the_pattern_and_plots(tmp_path: pathlib.Path) -> None:
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT_WALK)
    proc = gzmp_cmd("plan", str(cfg), "--out", str(tmp_path / "out" / "traj.npz"))
    assert "short:" in proc.stdout and "max |p - p_d|" in proc.stdout
    with np.load(tmp_path / "out" / "traj.npz") as data:  # plain numpy, no gzmp needed
        n = len(data["time"])
        assert data["com"].shape == (n, 2) and data["zmp_ref"].shape == (n, 2)
        assert data["predicted_zmp_offset"].shape == (n, 2)  # [walk] predicted = true
        assert data["footstep_position"].shape == (4, 2)
        config = json.loads(str(data["config_json"]))
    assert config["plan"]["n_steps"] == 2 and config["generator"]["model"] == "general"
    for png in ("traj.png", "traj_footprints.png"):
        assert (tmp_path / "out" / png).read_bytes()[:4] == b"\x89PNG"


def test_simulate_writes_log_metrics_figures_and_animation(tmp_path: pathlib.Path) -> None:
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT_WALK)
    out = tmp_path / "sim"
    proc = gzmp_cmd(
        "simulate", str(cfg), "--out", str(out), "--no-progress", "--animation",
        "--figures", "all",
    )  # fmt: skip
    assert "no fall" in proc.stdout and proc.stderr == ""
    metrics = json.loads((out / "metrics.json").read_text())
    assert not metrics["fell"] and metrics["zmp_error_rms_m"] < 0.01
    assert metrics["config"]["walk"]["push"]["force"] == 3.0
    with np.load(out / "short.npz") as log:
        assert log["q"].shape[1] == 19 and np.isnan(log["fell_at"])
        assert np.abs(log["external_force"][:, 1]).max() == pytest.approx(3.0)
        settings = json.loads(str(log["settings_json"]))
        config = json.loads(str(log["config_json"]))
    assert settings["name"] == config["name"] == "short"
    assert config["walk"]["push"]["force"] == 3.0 and "com_weight" in settings["controller"]
    assert (out / "walk_short.gif").read_bytes()[:6] == b"GIF89a"
    for figure in gzmp.scenario.FIGURES:
        assert (out / f"{figure}_short.png").read_bytes()[:4] == b"\x89PNG"


def test_simulate_by_default_writes_three_figures_and_no_animation(tmp_path: pathlib.Path) -> None:
    cfg = tmp_path / "short.toml"
    cfg.write_text(SHORT_WALK.replace("n_steps = 2", "n_steps = 1"))
    out = tmp_path / "sim"
    proc = gzmp_cmd("simulate", str(cfg), "--out", str(out), "--no-progress", "--no-animation")
    written = sorted(p.name for p in out.iterdir())
    assert written == [
        "footprints_short.png", "metrics.json", "overview_short.png", "short.npz",
        "walk_short.png",
    ], proc.stdout  # fmt: skip
    bad = gzmp_cmd("simulate", str(cfg), "--out", str(out), "--figures", "walk,feet", check=False)
    assert bad.returncode == 2 and "unknown figure 'feet'" in bad.stderr


def test_bench_prints_and_writes_the_numbers(tmp_path: pathlib.Path) -> None:
    proc = gzmp_cmd("bench", "--quick", "--json", str(tmp_path / "bench.json"))
    assert "Generator.step" in proc.stdout and "real-time factor" in proc.stdout
    rows = json.loads((tmp_path / "bench.json").read_text())
    assert len(rows) == 9 and all(r["value"] > 0 for r in rows)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[plan]\nstrid = 0.1\n", "'strid'"),
        ("[plan]\nstride = -0.1\n", "stride"),
        ('[generator]\ncom_height = "high"\n', "com_height"),
    ],
)
def test_config_mistakes_exit_2_with_one_line_naming_the_key(
    tmp_path: pathlib.Path, text: str, key: str
) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    for command in ("plan", "simulate"):
        proc = gzmp_cmd(command, str(cfg), "--out", str(tmp_path / "x"), check=False)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and key in lines[0] and "bad.toml" in lines[0], proc.stderr


def test_missing_config_file_exits_2(tmp_path: pathlib.Path) -> None:
    proc = gzmp_cmd("plan", str(tmp_path / "none.toml"), check=False)
    assert proc.returncode == 2 and "none.toml: no such configuration file" in proc.stderr
