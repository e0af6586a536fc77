"""The paper's walking experiments (section III, Figs. 5–10) on any robot.

An experiment is a set of overrides of a :class:`gzmp.config.Config` (:data:`EXPERIMENTS`):
which generator, whether the legs' angular momentum is predicted from the plan
(:mod:`gzmp.prediction`) and previewed as the known ZMP offset, whether the HAM is tracked, the
measured-ZMP feedback, and the disturbance. The closed loop (generator → pattern controller →
rapier simulator) runs in Rust (``gzmp._gzmp.walk``); this module builds the plan, calls it,
and summarizes the log.

On the packaged defaults (the paper's robot, biped12) the settings are the paper's — 0.85 s
single + 0.15 s double support, 0.15 m stride, two steps of preview, Q_e = I, R = 10⁻⁶ I,
λ_H = 10 — except the COM height: biped12's legs cannot reach 0.15 m strides at the paper's
0.30 m, so its description walks at 0.27 m (``docs/biped12.md``). Another robot brings its own
(``gzmp reproduce --robot FILE``).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp import config as configuration
from gzmp._gzmp import Simulator, controller_defaults, walk
from gzmp.config import Config
from gzmp.errors import InvalidArgumentError, RobotFellError
from gzmp.prediction import plan_with_predicted_momentum
from gzmp.progress import ProgressBar

__all__ = [
    "EXPERIMENTS",
    "experiment",
    "metrics",
    "run",
    "run_experiment",
    "save_log",
    "simulated_feet",
]

FloatArray = NDArray[np.float64]

_TABLE_CART = {"generator.model": "table_cart", "walk.track_ham": False}
_GENERAL = {"generator.model": "general", "walk.track_ham": True}
_OFF = {"walk.predicted": False, "walk.feedback": "off"}
_QUIET = {"walk.push.force": 0.0, "walk.disturbance.amplitude": 0.0}

EXPERIMENTS: dict[str, dict[str, Any]] = {
    "table_cart": {**_TABLE_CART, **_OFF, **_QUIET},
    "general": {**_GENERAL, **_OFF, **_QUIET, "walk.feedback": "raw", "walk.push.force": 5.0},
    "general_random": {
        **_GENERAL, **_OFF, **_QUIET, "walk.feedback": "raw", "walk.disturbance.amplitude": 8.0
    },
    "table_cart_predicted": {**_TABLE_CART, **_OFF, **_QUIET, "walk.predicted": True},
    "general_predicted": {**_GENERAL, **_OFF, **_QUIET, "walk.predicted": True,
                          "walk.push.force": 5.0},
    "general_predicted_random": {
        **_GENERAL, **_OFF, **_QUIET, "walk.predicted": True, "walk.disturbance.amplitude": 8.0
    },
    "table_cart_feedback": {**_TABLE_CART, **_OFF, **_QUIET, "walk.feedback": "raw"},
}  # fmt: skip
"""The experiments of ``gzmp reproduce`` as overrides of a base configuration; paper Figs. 5–6
(``table_cart``), 7–8 (``general``), 9–10 (``general_random``); the others separate what the
momentum prediction and the feedback contribute (``shared/notes/walking.md``)."""


def experiment(name: str, base: Config | None = None, **overrides: Any) -> Config:
    """Experiment ``name`` on ``base`` (default: the packaged defaults), with ``overrides``
    ({dotted key, alias or unique field name: value}, :func:`gzmp.config.resolve_key`),
    checked as a walk."""
    if name not in EXPERIMENTS:
        raise InvalidArgumentError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    base = base if base is not None else configuration.from_dict({})
    try:
        keys = {configuration.resolve_key(k): v for k, v in overrides.items()}
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"{e} (experiment {name!r})") from None
    cfg = base.with_overrides({**EXPERIMENTS[name], **keys, "name": name})
    return cfg.experiment()


def simulated_feet(robot: Any, contact: str = "sole") -> list[Any]:
    """The feet of ``robot`` for :class:`gzmp.Simulator`: its sole boxes (``"sole"``, under
    its sole frames) or its foot links' own URDF collision shapes (``"urdf"``)."""
    if contact == "urdf":
        return list(robot.foot_links)
    return [{"frame": frame, "size": list(robot.sole_size)} for frame in robot.sole_frames]


def _progress(bar: ProgressBar) -> Callable[[int, int], bool] | None:
    if not bar.enabled:
        return None

    def report(done: int, total: int) -> bool:
        bar.update(done, total)
        return True

    return report


def run(
    name: str,
    *,
    progress: bool | None = False,
    base: Config | None = None,
    replan: Callable[..., Any] | None = None,
    **overrides: Any,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs experiment ``name`` (a key of :data:`EXPERIMENTS`) on ``base`` with ``overrides``
    (see :func:`experiment`); returns the log (arrays at the simulator's period, see
    ``gzmp._gzmp.walk``, plus the settings) and the metrics (:func:`metrics`).
    ``progress``: a progress bar on stderr (None: only when stderr is a terminal); ``replan``:
    see :func:`run_experiment`."""
    return run_experiment(experiment(name, base, **overrides), progress=progress, replan=replan)


def _replanning_plan(plan: Any, schedule: tuple[dict[str, Any], ...], dt: float) -> Any:
    """``plan`` as a :class:`gzmp.planning.StepPlan`, standing at the end at least until one
    generator period after the last scheduled replan (so that it can take place)."""
    import dataclasses
    import math

    from gzmp.planning import StepPlan

    steps = plan if isinstance(plan, StepPlan) else StepPlan.from_plan(plan)
    last = max((e["at"] for e in schedule), default=-math.inf)
    if last > steps.duration - 2 * dt:
        extra = math.ceil((last - steps.duration) / dt + 2) * dt
        steps = dataclasses.replace(steps, end_duration=steps.end_duration + extra)
    return steps


def run_experiment(
    config: Config,
    *,
    progress: bool | None = False,
    raise_on_fall: bool = False,
    replan: Callable[..., Any] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Runs the closed-loop walk of ``config`` (e.g. :func:`experiment`, or a configuration
    file's, :func:`gzmp.config.load`); returns ``(log, metrics)`` as :func:`run` does. A fall
    ends the walk and is reported in the metrics (``fell``, ``fell_at_s``, ``stop_reason``),
    or raised as :class:`gzmp.errors.RobotFellError` with ``raise_on_fall``.

    The walk follows ``config.planned()`` (the footsteps to ``[plan] target`` when set). It
    replans (:class:`gzmp.replanning.Replanner`) at the times of ``[plan] replan``, whenever
    ``replan(state, replanner)`` returns a target ``(x, y, yaw)`` or footholds ``(M, 3)``, and
    with ``[walk] stepping`` to catch pushes; the log then holds ``plan`` (the plan walked, a
    :class:`gzmp.planning.StepPlan`) and ``replans`` (time, reason, target, footholds)."""
    from gzmp.replanning import Replanner, Stepping

    cfg = config.experiment()
    robot = cfg.built_robot()
    plan, w, g = cfg.planned(), cfg.walk, cfg.generator
    replanning = bool(cfg.plan.replan) or w.stepping or replan is not None
    if replanning:
        plan = _replanning_plan(plan, cfg.plan.replan, g.dt)
    gen = g.build()
    zmp_ref = plan.zmp_reference(g.dt)
    kwargs: dict[str, Any] = {}
    prediction_info: dict[str, Any] = {}
    if w.predicted:
        t0 = time.perf_counter()
        planned = plan_with_predicted_momentum(
            robot, gen, plan, tolerance=w.prediction_tolerance, max_passes=w.prediction_max_passes
        )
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
    controller = dict(cfg.controller)
    if not w.track_ham:
        controller.setdefault("ham_weight", 0.0)
    sim = Simulator(
        robot.model,
        dt=w.sim_dt,
        iterations=w.sim_iterations,
        feet=simulated_feet(robot, w.foot_contact),
        collisions=w.collisions,
        armature=robot.model.armature,
        effort_limit=w.effort_limit,
    )
    if w.push.force:
        force = [w.push.force * np.cos(w.push.angle), w.push.force * np.sin(w.push.angle), 0.0]
        sim.apply_force(
            robot.base_link, force, start=w.push.start, duration=w.push.end - w.push.start
        )
    d = w.disturbance
    if d.amplitude:
        sim.set_random_disturbance(
            amplitude=d.amplitude,
            period=d.period,
            probability=d.probability,
            seed=d.seed,
            link=robot.base_link,
        )
    feet = plan.swing_trajectories(w.sim_dt)
    replanner = None
    if replanning:
        replanner = Replanner(
            robot, plan, gen, w.sim_dt, cfg.step_limits(),
            schedule=[(e["at"], e["target"]) for e in cfg.plan.replan], callback=replan,
            stepping=Stepping() if w.stepping else None,
            prediction={**pred, "com": planned.pattern.com} if w.predicted else None,
        )  # fmt: skip
    bar = ProgressBar(cfg.name, enabled=progress)
    try:
        log = walk(
            robot, gen, sim, zmp_ref, feet.left, feet.right, g.com_height,
            feedback=w.feedback, cutoff=w.cutoff, single_support_only=w.single_support_only,
            controller=controller, progress=_progress(bar),
            support_limit=w.outside_support_limit, replan=replanner, **kwargs,
        )  # fmt: skip
    finally:
        bar.close()
    log["plan"] = replanner.plan if replanner is not None else plan
    if replanner is not None:
        for event, made in zip(log["replans"], replanner.events, strict=True):
            event["target"], event["footholds"] = made["target"], made["footholds"]
    settings = cfg.to_dict()
    settings["controller"] = {**controller_defaults(), **controller}
    log["settings"] = settings
    m = metrics(log, cfg)
    if not w.predicted:  # the generator's open-loop pattern (what it plans before feedback)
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
    if "plan" in log:  # the footholds walked (replans included) and the replans
        steps = log["plan"].footsteps()
        arrays["footstep_position"] = steps.position
        arrays["footstep_yaw"] = steps.yaw
        arrays["footstep_side"] = steps.side
        arrays["footstep_time"] = steps.time
        arrays["replan_time"] = np.array([r["time"] for r in log.get("replans", [])], dtype=float)
        arrays["replans_json"] = np.asarray(json.dumps(log.get("replans", [])))
    np.savez_compressed(path, **arrays)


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


def metrics(log: Mapping[str, Any], config: Config) -> dict[str, Any]:
    """The numbers of ``results.json`` for one walk (errors in m, angles in degrees)."""
    t = log["t"]
    zmp, ref = log["zmp"], log["zmp_ref"]
    ok = np.isfinite(zmp[:, 0])
    err = zmp[ok] - ref[ok]
    abs_err = np.abs(err)
    com_err = log["com"][:, :2] - log["com_ref"][:, :2]
    simulated = float(t[-1] + log["dt"]) if len(t) else 0.0
    w = config.walk

    def rms_between(a: float, b: float) -> float:
        sel = ok & (t >= a) & (t < b)
        e = zmp[sel] - ref[sel]
        return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if sel.any() else float("nan")

    outside_s = _longest_outside(t, log["support_polygon_distance"])
    robot = config.built_robot()
    joints = robot.model.joint_names
    out: dict[str, Any] = {
        "robot": robot.name,
        "zmp_error_rms_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "zmp_error_p99_m": [float(x) for x in np.percentile(abs_err, 99, axis=0)],
        "zmp_error_max_m": [float(x) for x in abs_err.max(axis=0)],
        "support_margin_min_m": float(np.nanmin(log["support_polygon_distance"])),
        "com_error_rms_m": float(np.sqrt(np.mean(np.sum(com_err**2, axis=1)))),
        "com_error_max_m": float(np.abs(com_err).max()),
        "base_tilt_max_deg": float(np.degrees(np.max(log["tilt"]))),
        "ham_max": float(np.abs(log["ham"]).max()),
        "fell": log["fell_at"] is not None,
        "fell_at_s": log["fell_at"],
        "stop_reason": log["stop_reason"],
        "outside_support_max_s": outside_s,
        "simulated_s": simulated,
        "planned_s": log["plan"].duration if "plan" in log else config.planned().duration,
        "wall_s": log["wall_seconds"],
        "real_time_factor": simulated / log["wall_seconds"] if log["wall_seconds"] > 0 else None,
        "max_base_residual": log["max_base_residual"],
        "effort_clamped_steps": {
            j: int(c) for j, c in zip(joints, log["effort_clamped"], strict=True) if c > 0
        },
        "joint_limit_excess_rad": {
            j: float(x) for j, x in zip(joints, log["limit_excess"], strict=True) if x > 1e-3
        },
        "seed": w.disturbance.seed,
        "disturbance_period_s": w.disturbance.period if w.disturbance.amplitude else None,
    }
    if log.get("replans"):
        out["replans"] = [{"time_s": r["time"], "reason": r["reason"]} for r in log["replans"]]
    if w.push.force:
        p = w.push
        out["push"] = {
            "force_n": p.force,
            "window_s": [p.start, p.end],
            "zmp_error_rms_before_m": rms_between(p.start - 0.5, p.start),
            "zmp_error_rms_during_m": rms_between(p.start, p.end),
            "zmp_error_rms_after_m": rms_between(p.end + 0.5, p.end + 1.5),
        }
    return out
