"""The main job: ``gzmp reproduce`` writes the paper's Fig. 2/3 patterns and results."""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import gzmp.cli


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
         "general_predicted_random", "--seed", "7"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "general_predicted_random" in proc.stdout and "%" in proc.stderr  # progress shown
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
