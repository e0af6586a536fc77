"""``scripts/pushes.py`` (the bisection, the ankle limit) and ``scripts/robustness.py`` (a
robot's push map, run here on biped12 at a coarse resolution in two directions; the G1 and Talos
maps are the README's)."""

from __future__ import annotations

import json
import math
import pathlib
import sys
from typing import Any

import numpy as np
import pytest

import gzmp
from gzmp import config

ROOT = pathlib.Path(__file__).resolve().parents[1]


sys.path.insert(0, str(ROOT / "scripts"))
import pushes  # noqa: E402  (scripts/pushes.py: the bisection, the ankle limit)
import robustness  # noqa: E402  (scripts/robustness.py: the maps)


@pytest.mark.parametrize("threshold", [0.3, 2.0, 7.77, 19.0])
def test_bisect_brackets_a_threshold_to_the_resolution(threshold: float) -> None:
    calls: list[float] = []

    def survives(x: float) -> dict[str, Any]:
        calls.append(x)
        return {"survived": x < threshold, "reason": None if x < threshold else "fell"}

    found = pushes.bisect(survives, first=1.0, resolution=0.1, ceiling=100.0)
    assert found["lo"] < threshold <= found["hi"]
    assert found["hi"] - found["lo"] <= 0.1
    assert [w["x"] for w in found["walks"]] == calls
    assert all(w["survived"] == (w["x"] < threshold) for w in found["walks"])


def test_bisect_stops_at_the_ceiling_and_refuses_a_bad_bracket() -> None:
    found = pushes.bisect(lambda x: {"survived": True}, first=3.0, resolution=0.5, ceiling=10.0)
    assert found["lo"] == 10.0 and found["hi"] is None
    assert [w["x"] for w in found["walks"]] == [3.0, 6.0, 10.0]
    with pytest.raises(ValueError, match="first"):
        pushes.bisect(lambda x: {"survived": True}, first=0.0, resolution=0.5, ceiling=1.0)


def test_polygon_reach_of_a_box_and_a_hull() -> None:
    length, width = 0.2, 0.1
    box = np.array([[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]])
    for angle in np.linspace(-math.pi, math.pi, 37):
        c, s = abs(math.cos(angle)), abs(math.sin(angle))
        expected = min(
            0.5 * length / c if c > 1e-12 else math.inf, 0.5 * width / s if s > 1e-12 else math.inf
        )
        assert pushes.polygon_reach(box, [0.0, 0.0], angle) == pytest.approx(expected)
    # from an off-centre point: to the edge ahead
    assert pushes.polygon_reach(box, [0.05, 0.0], 0.0) == pytest.approx(0.05)
    assert pushes.polygon_reach(box, [0.05, 0.0], math.pi) == pytest.approx(0.15)


@pytest.mark.usefixtures("example_robot_data_required")
def test_g1_ankle_limit_is_the_issues() -> None:
    # issue 24: forward the ankle pitch's 35 N·m over the weight, 0.072 m ahead of the sole
    # centre (≈ 9 N·s); sideways the sole's half width, 0.03 m (≈ 3.8 N·s)
    cfg = robustness.robot_config(str(ROOT / "examples" / "g1.toml"), 5)
    plan = cfg.planned()
    forward = pushes.ankle_limit(cfg, plan, 2.025, 0.0)
    assert forward["stance"] == "left" and forward["binding"] == "effort"
    assert forward["d_m"] == pytest.approx(0.072, abs=1e-3)
    assert 8.8 < forward["limit_ns"] < 9.6
    left = pushes.ankle_limit(cfg, plan, 2.025, math.pi / 2)
    assert left["binding"] == "sole" and left["d_m"] == pytest.approx(0.03, abs=1e-9)
    backward = pushes.ankle_limit(cfg, plan, 2.025, math.pi)
    assert backward["d_m"] == pytest.approx(0.085, abs=1e-9)  # the heel: half the 0.17 m sole


def _walk(cfg: config.Config, row: dict[str, Any], impulse: float) -> gzmp.Walk:
    """The row's walk at ``impulse``, configured here, not by the script."""
    start, duration = row["start"], row["duration"]
    return gzmp.run(
        cfg.with_overrides(
            {
                "walk.push.force": impulse / duration,
                "walk.push.angle": row["angle"],
                "walk.push.start": start,
                "walk.push.end": start + duration,
            }
        )
    )


def test_a_push_map_on_biped12_brackets_the_largest_survived_push(tmp_path: pathlib.Path) -> None:
    out = tmp_path / "map"
    argv = [
        "--robot",
        "biped12",
        "--stepping",
        "off",
        "--directions",
        "forward,left",
        "--resolution",
        "1.0",
        "--workers",
        "2",
        "--nice",
        "0",
        "--out",
        str(out),
    ]
    assert robustness.main(argv) == 0
    result = json.loads((out / "map.json").read_text())
    assert (out / "map.png").stat().st_size > 10_000
    table = (out / "map.md").read_text()
    assert table.startswith("| push | single support") and "| forward |" in table
    assert "| left (+y) |" in table and "without stepping" in table
    rows = result["rows"]
    assert {(r["phase"], r["direction"]) for r in rows} == {
        (p, d) for p in ("single", "double") for d in ("forward", "left")
    }
    assert all(b["survived"] for b in result["baseline"])
    cfg = config.from_dict({"robot": {"urdf": "biped12"}}).with_overrides({"plan.n_steps": 5})
    plan = cfg.planned()
    phases = plan.phases(cfg.generator.dt)
    dt = cfg.generator.dt
    omega = math.sqrt(9.81 / cfg.generator.com_height)
    for r in rows:
        # the push lies in the phase it is named for (all of it: 0.1 s fits either)
        inside = phases[round(r["start"] / dt) : round((r["start"] + r["duration"]) / dt)]
        want = r["stance"] if r["phase"] == "single" else "double"
        assert r["stance"] == want and set(inside) == {want}, (r["phase"], set(inside))
        assert r["limit_ns"] == pytest.approx(cfg.built_robot().mass * omega * r["d_m"], rel=1e-3)
        assert r["share"] == pytest.approx(r["largest_survived_ns"] / r["limit_ns"])
        lo, hi = r["largest_survived_ns"], r["smallest_fallen_ns"]
        assert hi is not None and 0.0 < lo < hi <= lo + 1.0
        assert r["largest_survived_n"] == pytest.approx(lo / r["duration"])
        probes = {w["impulse_ns"]: w for w in r["walks"]}
        assert probes[lo]["survived"] and not probes[hi]["survived"] and probes[hi]["reason"]
        # the bracket, walked again outside the script: the lower bound survives to the end of
        # the plan, the upper one falls
        kept, fell = _walk(cfg, r, lo), _walk(cfg, r, hi)
        assert not kept.fell and kept.metrics["simulated_s"] >= plan.duration - 2 * dt
        assert fell.fell, (r["phase"], r["direction"], hi)
    # --reuse keeps the rows: nothing is walked again, the table is the same
    again = tmp_path / "again"
    assert robustness.main([*argv[:-1], str(again), "--reuse", str(out / "map.json")]) == 0
    rerun = json.loads((again / "map.json").read_text())
    assert rerun["rows"] == rows and [r["walked"] for r in rerun["runs"]] == [4, 0]
    assert (again / "map.md").read_text() == table
