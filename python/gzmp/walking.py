"""The paper's walking experiments (section III, Figs. 5–10) on the 12-dof biped.

Each experiment is a :class:`WalkExperiment`: which generator, whether the legs' angular
momentum is predicted from the plan (:mod:`gzmp.prediction`) and previewed as the known ZMP
offset, whether the HAM is tracked, the measured-ZMP feedback, and the disturbance. The closed
loop (generator → pattern controller → rapier simulator) runs in Rust (``gzmp._gzmp.walk``);
this module builds the plan, calls it, and summarizes the log.

Settings are the paper's — 0.85 s single + 0.15 s double support, 0.15 m stride, two steps of
preview, Q_e = I, R = 10⁻⁶ I, λ_H = 10 — except the COM height: biped12's legs (0.16 m thigh and
shank) cannot reach 0.15 m strides at the paper's 0.30 m, so every walk uses 0.27 m
(``docs/biped12.md``).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Model, Simulator, controller_defaults, walk
from gzmp.errors import InvalidArgumentError, RobotFellError
from gzmp.footsteps import FootstepPlan
from gzmp.progress import ProgressBar

__all__ = [
    "EXPERIMENTS",
    "WalkExperiment",
    "metrics",
    "run",
    "run_experiment",
    "save_log",
    "validate_experiment",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WalkExperiment:
    """One closed-loop walk. Every field can be overridden in :func:`run`."""

    name: str
    generator: str = "table_cart"  # "table_cart" or "general"
    predicted: bool = False  # preview the legs' predicted momentum as the ZMP offset
    track_ham: bool = False  # HAM task on (target: generated HAM + predicted HAM)
    feedback: str = "off"  # measured-ZMP feedback: "off", "raw" (the paper), "filtered"
    cutoff: float = 20.0  # [Hz] low-pass of the "filtered" feedback
    single_support_only: bool = True  # "filtered": feed back in single support only
    push: float = 0.0  # [N] horizontal push at the hip ...
    push_angle: float = 0.0  # [rad] ... in the direction (cos, sin, 0): 0 forward, π/2 left ...
    push_start: float = 2.5  # [s] ... from
    push_end: float = 2.8  # [s] ... to
    random_amplitude: float = 0.0  # [N] footnote 4's random disturbance (0: none)
    disturbance_period: float = 0.005  # [s] its resampling period (the generator's)
    disturbance_probability: float = 0.5
    seed: int = 0
    n_steps: int = 9
    com_height: float = 0.27  # [m]
    dt: float = 0.005  # [s] generator period
    q_e: float = 1.0
    r: float = 1e-6
    lambda_h: float = 10.0
    preview_time: float = 2.0  # [s]
    sim_dt: float = 1e-3  # [s] simulator and controller period
    sim_iterations: int = 1  # rapier solver iterations (4 gives the same ZMP to 0.1 mm)
    controller: dict[str, Any] = field(default_factory=dict)  # overrides of controller_defaults()
    footsteps: FootstepPlan | None = None  # the walk; None: the paper's, with n_steps steps
    mass: float | None = None  # [kg] the generator's; None: the robot's (a mismatch if not)
    outside_support_limit: float = 0.1  # [s] ZMP off the planned support (or no contact): a fall

    def plan(self) -> FootstepPlan:
        """The footstep plan: ``footsteps``, or the paper's walk of ``n_steps`` steps."""
        return self.footsteps if self.footsteps is not None else FootstepPlan(n_steps=self.n_steps)


EXPERIMENTS: dict[str, WalkExperiment] = {
    e.name: e
    for e in (
        WalkExperiment("table_cart"),
        WalkExperiment("general", generator="general", track_ham=True, feedback="raw", push=5.0),
        WalkExperiment(
            "general_random",
            generator="general",
            track_ham=True,
            feedback="raw",
            random_amplitude=8.0,
        ),
        WalkExperiment("table_cart_predicted", predicted=True),
        WalkExperiment(
            "general_predicted", generator="general", predicted=True, track_ham=True, push=5.0
        ),
        WalkExperiment(
            "general_predicted_random",
            generator="general",
            predicted=True,
            track_ham=True,
            random_amplitude=8.0,
        ),
        WalkExperiment("table_cart_feedback", feedback="raw"),
    )
}
"""The experiments of ``gzmp reproduce``; paper Figs. 5–6 (``table_cart``), 7–8 (``general``),
9–10 (``general_random``); the others separate what the momentum prediction and the feedback
contribute (``shared/notes/walking.md``)."""


def _experiment(name: str, overrides: dict[str, Any]) -> WalkExperiment:
    if name not in EXPERIMENTS:
        raise InvalidArgumentError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    known = {f.name for f in dataclasses.fields(WalkExperiment)} - {"name"}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise InvalidArgumentError(
            f"unknown override(s) {unknown} for experiment {name!r}; known: {sorted(known)}"
        )
    return dataclasses.replace(EXPERIMENTS[name], **overrides)


def validate_experiment(exp: WalkExperiment) -> None:
    """Checks what one field alone cannot: the HAM target, the plan's type, the fall limit."""
    if exp.generator not in ("table_cart", "general"):
        raise InvalidArgumentError(
            f"generator must be 'table_cart' or 'general', got {exp.generator!r}"
        )
    if exp.track_ham and exp.generator != "general" and not exp.predicted:
        raise InvalidArgumentError(
            "track_ham needs a HAM target: the general generator or the predicted momentum"
        )
    if not exp.outside_support_limit > 0.0:
        raise InvalidArgumentError(
            f"outside_support_limit must be positive [s], got {exp.outside_support_limit}"
        )
    if exp.footsteps is not None and not isinstance(exp.footsteps, FootstepPlan):
        raise InvalidArgumentError(
            f"footsteps must be a gzmp.FootstepPlan, got {type(exp.footsteps).__name__}"
        )


def _progress(bar: ProgressBar) -> Callable[[int, int], bool] | None:
    if not bar.enabled:
        return None

    def report(done: int, total: int) -> bool:
        bar.update(done, total)
        return True

    return report


def run(
    name: str, *, progress: bool | None = False, **overrides: Any
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs experiment ``name`` (a key of :data:`EXPERIMENTS`) with ``overrides`` of its
    fields; returns the log (arrays at the simulator's period, see ``gzmp._gzmp.walk``, plus
    ``support_polygon_distance`` and the settings) and the metrics (:func:`metrics`).
    ``progress``: a progress bar on stderr (None: only when stderr is a terminal)."""
    return run_experiment(_experiment(name, overrides), progress=progress)


def run_experiment(
    exp: WalkExperiment, *, progress: bool | None = False, raise_on_fall: bool = False
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs one closed-loop walk on biped12 (any :class:`WalkExperiment`, e.g. from a
    configuration file, :meth:`gzmp.config.Config.experiment`); returns ``(log, metrics)`` as
    :func:`run` does. A fall ends the walk and is reported in the metrics (``fell``,
    ``fell_at_s``, ``stop_reason``), or raised as :class:`gzmp.errors.RobotFellError` with
    ``raise_on_fall``."""
    from gzmp.config import GeneratorConfig
    from gzmp.models import biped12
    from gzmp.prediction import plan_with_predicted_momentum

    validate_experiment(exp)
    model: Model = biped12()
    plan = exp.plan()
    gen = GeneratorConfig(
        model=exp.generator,
        dt=exp.dt,
        com_height=exp.com_height,
        mass=model.mass if exp.mass is None else exp.mass,
        q_e=exp.q_e,
        r=exp.r,
        lambda_h=exp.lambda_h,
        preview_time=exp.preview_time,
    ).build()
    zmp_ref = plan.zmp_reference(exp.dt)
    kwargs: dict[str, Any] = {}
    prediction_info: dict[str, Any] = {}
    if exp.predicted:
        t0 = time.perf_counter()
        planned = plan_with_predicted_momentum(model, gen, plan)
        prediction_info = {
            "passes": planned.passes,
            "offset_changes_m": planned.changes,
            "seconds": time.perf_counter() - t0,
        }
        pred = planned.prediction
        pattern_ham = planned.pattern.ham
        kwargs["zmp_offset"] = pred["zmp_offset"]
        kwargs["ham_known"] = pred["ham"]
        kwargs["ham_known_rate"] = pred["ham_rate"]
    controller = dict(exp.controller)
    if not exp.track_ham:
        controller.setdefault("ham_weight", 0.0)
    sim = Simulator(
        model,
        dt=exp.sim_dt,
        iterations=exp.sim_iterations,
        feet=["l_foot", "r_foot"],
        collisions="none",
    )
    if exp.push:
        sim.apply_force(
            "pelvis", [exp.push * np.cos(exp.push_angle), exp.push * np.sin(exp.push_angle), 0.0],
            start=exp.push_start,
            duration=exp.push_end - exp.push_start,
        )  # fmt: skip
    if exp.random_amplitude:
        sim.set_random_disturbance(
            amplitude=exp.random_amplitude,
            period=exp.disturbance_period,
            probability=exp.disturbance_probability,
            seed=exp.seed,
        )
    feet = plan.swing_trajectories(exp.sim_dt)
    bar = ProgressBar(exp.name, enabled=progress)
    try:
        log = walk(
            model, gen, sim, zmp_ref, feet.left, feet.right, exp.com_height,
            feedback=exp.feedback, cutoff=exp.cutoff, single_support_only=exp.single_support_only,
            controller=controller, progress=_progress(bar),
            support_limit=exp.outside_support_limit,
            sole_size=(plan.foot_length, plan.foot_width), **kwargs,
        )  # fmt: skip
    finally:
        bar.close()
    log["support_polygon"], log["support_polygon_distance"] = support_distance(
        plan, log["t"], log["zmp"]
    )
    settings = dataclasses.asdict(exp)
    settings["controller"] = {**controller_defaults(), **controller}
    log["settings"] = settings
    m = metrics(log, exp)
    if not exp.predicted:  # the generator's open-loop pattern (what it plans before feedback)
        pattern_ham = gen.run(zmp_ref).ham
    m["pattern_ham_max"] = float(np.abs(pattern_ham).max())
    if prediction_info:
        m["prediction"] = prediction_info
    if raise_on_fall and m["fell"]:
        raise RobotFellError(m["fell_at_s"], m["stop_reason"], log, m)
    return log, m


def save_log(log: dict[str, Any], path: str | os.PathLike[str]) -> None:
    """Writes a walk log as ``.npz``: its arrays, ``fell_at`` (NaN: no fall) and
    ``settings_json`` (the experiment's settings), loadable with plain numpy."""
    arrays = {k: np.asarray(v) for k, v in log.items() if isinstance(v, np.ndarray)}
    arrays["fell_at"] = np.asarray(np.nan if log["fell_at"] is None else log["fell_at"])
    arrays["settings_json"] = np.asarray(json.dumps(log["settings"]))
    np.savez_compressed(path, **arrays)


def _edge_distances(polygon: FloatArray, points: FloatArray) -> FloatArray:
    """Signed distances ``(M,)`` of ``points`` ``(M, 2)`` to a counter-clockwise convex
    polygon's boundary: positive inside."""
    a = polygon
    edge = np.roll(polygon, -1, axis=0) - a
    normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.linalg.norm(edge, axis=1)[:, None]
    outside = np.einsum("mvk,vk->mv", points[:, None, :] - a[None], normal)  # (M, V)
    return -np.max(outside, axis=1)


MAX_POLYGON_VERTICES = 8
"""Vertices of the logged support polygon, NaN-padded (two sole boxes: at most 8)."""


def support_distance(
    plan: FootstepPlan, t: FloatArray, zmp: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The planned support polygon at each sample, ``(N, 8, 2)`` [m] counter-clockwise and
    NaN-padded, and the signed distance of the measured ZMP to its edge, ``(N,)`` [m]
    (positive inside; NaN without contact)."""
    table, index = plan.support_polygons(np.asarray(t), MAX_POLYGON_VERTICES)
    zmp = np.asarray(zmp)[:, :2]
    distance = np.full(len(index), np.nan)
    measured = np.isfinite(zmp[:, 0])
    for j, polygon in enumerate(table):
        sel = (index == j) & measured
        if sel.any():
            vertices = polygon[np.isfinite(polygon[:, 0])]
            distance[sel] = _edge_distances(vertices, zmp[sel])
    return table[index], distance


def _longest_outside(t: FloatArray, distance: FloatArray) -> float:
    """Length [s] of the longest stretch with the measured ZMP outside the planned support
    polygon or without ground contact (distance <= 0 or NaN)."""
    outside = ~(np.asarray(distance) > 0.0)
    if not outside.any():
        return 0.0
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    edges = np.diff(np.concatenate([[0], outside.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return float((ends - starts).max() * dt)


def metrics(log: dict[str, Any], exp: WalkExperiment) -> dict[str, Any]:
    """The numbers of ``results.json`` for one walk (errors in m, angles in degrees)."""
    t = log["t"]
    zmp, ref = log["zmp"], log["zmp_ref"]
    ok = np.isfinite(zmp[:, 0])
    err = zmp[ok] - ref[ok]
    abs_err = np.abs(err)
    com_err = log["com"][:, :2] - log["com_ref"][:, :2]
    q = log["q"]
    tilt = np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 3] ** 2 + q[:, 4] ** 2), -1.0, 1.0)))
    duration = exp.plan().duration
    simulated = float(t[-1] + log["dt"]) if len(t) else 0.0

    def rms_between(a: float, b: float) -> float:
        sel = ok & (t >= a) & (t < b)
        e = zmp[sel] - ref[sel]
        return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if sel.any() else float("nan")

    outside_s = _longest_outside(t, log["support_polygon_distance"])
    out: dict[str, Any] = {
        "zmp_error_rms_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "zmp_error_p99_m": [float(x) for x in np.percentile(abs_err, 99, axis=0)],
        "zmp_error_max_m": [float(x) for x in abs_err.max(axis=0)],
        "support_margin_min_m": float(np.nanmin(log["support_polygon_distance"])),
        "com_error_rms_m": float(np.sqrt(np.mean(np.sum(com_err**2, axis=1)))),
        "com_error_max_m": float(np.abs(com_err).max()),
        "pelvis_tilt_max_deg": float(tilt.max()),
        "ham_max": float(np.abs(log["ham"]).max()),
        "fell": log["fell_at"] is not None,
        "fell_at_s": log["fell_at"],
        "stop_reason": log["stop_reason"],
        "outside_support_max_s": outside_s,
        "simulated_s": simulated,
        "planned_s": duration,
        "wall_s": log["wall_seconds"],
        "real_time_factor": simulated / log["wall_seconds"] if log["wall_seconds"] > 0 else None,
        "max_base_residual": log["max_base_residual"],
        "seed": exp.seed,
        "disturbance_period_s": exp.disturbance_period if exp.random_amplitude else None,
    }
    if exp.push:
        out["push"] = {
            "force_n": exp.push,
            "window_s": [exp.push_start, exp.push_end],
            "zmp_error_rms_before_m": rms_between(exp.push_start - 0.5, exp.push_start),
            "zmp_error_rms_during_m": rms_between(exp.push_start, exp.push_end),
            "zmp_error_rms_after_m": rms_between(exp.push_end + 0.5, exp.push_end + 1.5),
        }
    return out
