"""Walking a configuration: the online walk (:class:`gzmp.Walker`) in gzmp's closed loop
(:func:`run`), and its typed result (:class:`Walk`).

One path for every walk: ``gzmp.run(config)`` makes the configuration's :class:`gzmp.Walker`
(the plan, the generator, the legs' predicted momentum, the pattern controller — all in Rust)
and its :class:`gzmp.Simulator` (rapier, the robot's soles, the push and the random
disturbance), runs the Walker in the simulator in the Rust loop and returns a :class:`Walk`:
the log's channels as attributes (named, shaped and documented by the Rust log,
``gzmp._gzmp.walk_channels()``), the metrics (:attr:`Walk.metrics`, computed once, here), the
plan walked and the configuration. ``gzmp reproduce``/``simulate``/``sweep``/``tune``, the
paper's experiments (:mod:`gzmp.experiments`, configurations) and the scripts all go through it.
The same :class:`gzmp.Walker` ticks in any other loop (``examples/mujoco_walk.py``).
"""

from __future__ import annotations

import json
import math
import os
import pathlib
from collections.abc import Callable, Iterator, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp._gzmp import Simulator, Walker, controller_defaults, run_walk, walk_channels
from gzmp.config import Config
from gzmp.errors import InvalidArgumentError, RobotFellError

__all__ = ["CHANNELS", "Walk", "run", "simulator", "walker_parts"]

FloatArray = NDArray[np.float64]

CHANNELS: dict[str, dict[str, Any]] = {c["name"]: c for c in walk_channels()}
"""Every channel of a walk's log, from the Rust log (``walk/log.rs``): name → ``shape`` (per
step, ``nq``/``nv``/``n_joints`` or a number), ``unit``, ``doc``, ``dtype``."""

FORMAT_VERSION = 2
"""Of a walk's ``.npz`` (1: the arrays and ``settings_json`` of gzmp before the typed Walk)."""


# ---------------------------------------------------------------------- the walker


def _replans(config: Config) -> bool:
    return bool(config.plan is not None and config.plan.replan)


def _replannable(plan: Any, config: Config) -> Any:
    """``plan`` (a :class:`gzmp.Plan`) standing at the end at least until one generator period
    after the last scheduled replan (so that it can take place)."""
    dt = config.generator.dt
    last = max((e["at"] for e in config.plan.replan), default=-math.inf)
    if last > plan.duration - 2 * dt:
        extra = math.ceil((last - plan.duration) / dt + 2) * dt
        plan = plan.replace(end_duration=plan.end_duration + extra)
    return plan


def controller_overrides(config: Config) -> dict[str, Any]:
    """The ``[controller]`` overrides a walk of ``config`` uses: the file's, with the HAM task
    off (weight 0) when ``[walk] track_ham = false``."""
    controller = dict(config.controller)
    if not config.walk.track_ham:
        controller.setdefault("ham_weight", 0.0)
    return controller


def walker_parts(config: Config, *, replannable: bool | None = None) -> dict[str, Any]:
    """What :class:`gzmp.Walker` (``Walker(config)``) is made of: the robot, the generator, the
    plan (``config.planned()``, a :class:`gzmp.Plan`; standing at the end until after the last
    scheduled replan when the walk can replan — ``replannable``, default: when the
    configuration replans) sampled — ZMP reference at the
    generator's period, the soles at the control period —, the controller's overrides and the
    walk's settings."""
    cfg = config.experiment()
    g, w = cfg.generator, cfg.walk
    plan = cfg.planned()
    if replannable is None:
        replannable = _replans(cfg)
    if replannable:
        plan = _replannable(plan, cfg)
    feet = plan.swing_trajectories(w.sim_dt)
    return {
        "robot": cfg.built_robot(),
        "generator": g.build(),
        "zmp_ref": plan.zmp_reference(g.dt),
        "left": feet.left,
        "right": feet.right,
        "com_height": g.com_height,
        "dt": w.sim_dt,
        "controller": controller_overrides(cfg),
        "settings": _walker_settings(cfg),
        "plan": plan,
    }


def _walker_settings(cfg: Config) -> dict[str, Any]:
    """The Walker's settings of ``cfg``: its ``[walk]`` ones, and with ``stepping`` the step
    adaptation's region — the robot's step limits as a box in the stance foot's frame (the
    ellipse's corners are not cut here) — over ``gzmp.defaults()["stepping"]``."""
    settings = cfg.walk.walker_settings()
    if cfg.walk.stepping:
        limits = cfg.step_limits()
        region = {k: getattr(limits, k) for k in ("forward", "backward", "outward", "inward")}
        settings["stepping"] = {**cfg.walk.stepping_settings, **region}
    return settings


def simulator(config: Config) -> Simulator:
    """The :class:`gzmp.Simulator` of ``config``'s walk: its robot, the ``[walk]`` simulator
    settings (period, solver iterations, the feet — sole boxes or the foot links' URDF shapes —,
    collisions, effort limits), the robot's armature, the push and the random disturbance."""
    cfg = config.experiment()
    robot, w = cfg.built_robot(), cfg.walk
    if w.foot_contact == "urdf":
        feet: list[Any] = list(robot.foot_links)
    else:
        feet = [{"frame": frame, "size": list(robot.sole_size)} for frame in robot.sole_frames]
    sim = Simulator(
        robot.model,
        dt=w.sim_dt,
        iterations=w.sim_iterations,
        feet=feet,
        collisions=w.collisions,
        armature=robot.model.armature,
        effort_limit=w.effort_limit,
    )
    if w.push.force:
        p = w.push
        force = [p.force * math.cos(p.angle), p.force * math.sin(p.angle), 0.0]
        sim.apply_force(robot.base_link, force, start=p.start, duration=p.end - p.start)
    d = w.disturbance
    if d.amplitude:
        sim.set_random_disturbance(
            amplitude=d.amplitude,
            period=d.period,
            probability=d.probability,
            seed=d.seed,
            link=robot.base_link,
        )
    return sim


# ---------------------------------------------------------------------- the result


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


def _footsteps(plan: Any) -> dict[str, Any]:
    """The plan walked as plain data: its footholds and timing."""
    steps = plan.footsteps()
    out: dict[str, Any] = {
        "position": np.asarray(steps.position).tolist(),
        "yaw": np.asarray(steps.yaw).tolist(),
        "side": np.asarray(steps.side).tolist(),
        "time": np.asarray(steps.time).tolist(),
        "liftoff": [None if not math.isfinite(x) else x for x in np.asarray(steps.liftoff)],
        "duration": float(plan.duration),
    }
    for key in ("double_support", "single_support", "end_duration", "start_duration",
                "swing_height", "foot_length", "foot_width"):  # fmt: skip
        if hasattr(plan, key):
            out[key] = float(getattr(plan, key))
    return out


class Walk:
    """The result of a walk (:func:`run`): the log at the control period, the metrics, the plan
    walked and the configuration.

    Every channel of the log is an attribute, an array ``(N, *shape)`` named, shaped and
    documented by :data:`CHANNELS` (the Rust log, ``walk/log.rs``): ``t (N,) [s]``,
    ``q (N, nq)``, ``v (N, nv)``, ``tau (N, n_joints) [N·m]`` (applied), ``tau_commanded``,
    ``zmp``, ``zmp_ref``, ``zmp_pattern``, ``zmp_planned (N, 2) [m]``, ``com``, ``com_ref
    (N, 3) [m]``, ``ham``, ``ham_ref (N, 2)``, ``foot_wrench (N, 2, 6)``, ``foot_cop (N, 2, 3)``,
    ``foot_wrench_planned``, ``foot_target (N, 2, 4)``, ``contact (N, 2)`` (bool),
    ``external_force (N, 3) [N]``, ``support_polygon (N, V, 2)``, ``support_polygon_distance
    (N,)``, ``tilt (N,) [rad]`` — ``Walk.describe()`` lists them. ``walk["zmp"]`` reads the
    same (and the summary's keys). The summary: :attr:`dt`, :attr:`fell_at`,
    :attr:`stop_reason`, :attr:`replans`, :attr:`timing`, ``effort_clamped`` and
    ``limit_excess`` (n_joints,), ``max_base_residual``.
    """

    def __init__(
        self,
        channels: Mapping[str, Any],
        summary: Mapping[str, Any],
        *,
        config: Config | None = None,
        config_dict: Mapping[str, Any] | None = None,
        plan: Any = None,
        plan_dict: Mapping[str, Any] | None = None,
        robot: Mapping[str, Any] | None = None,
        extra: Mapping[str, Any] | None = None,
        metrics: Mapping[str, Any] | None = None,
    ) -> None:
        self._channels = dict(channels)
        self._summary = dict(summary)
        self._config = config
        self.config_dict: dict[str, Any] = dict(
            config_dict
            if config_dict is not None
            else ({**config.to_dict(), "source": config.source} if config else {})
        )
        """The configuration as plain data (``Config.to_dict()`` and its ``source``)."""
        self.plan = plan
        """The plan walked (replans included; None for a walk loaded from a file, whose
        footholds are :attr:`plan_dict`)."""
        self.plan_dict: dict[str, Any] = dict(
            plan_dict if plan_dict is not None else (_footsteps(plan) if plan is not None else {})
        )
        """The plan walked as plain data: footholds ``position (K, 2)``, ``yaw``, ``side``,
        ``time``, ``liftoff`` and the timing."""
        self.robot: dict[str, Any] = dict(robot or {})
        """The robot's description: ``description`` (the resolved ``[robot]`` table),
        ``urdf`` (the URDF's text), ``joint_names``, ``lower``/``upper``/``effort`` (n_joints,)."""
        self.extra: dict[str, Any] = dict(extra or {})
        """What the runner adds: ``prediction`` (passes, changes), ``pattern_ham_max``."""
        self.metrics: dict[str, Any] = dict(metrics) if metrics is not None else self._metrics()
        """The numbers of ``results.json`` (errors in m, angles in degrees; :meth:`_metrics`)."""

    # -------------------------------------------------------------- access

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        if name in self._channels:
            return self._channels[name]
        if name in self._summary:
            return self._summary[name]
        raise AttributeError(f"a Walk has no channel or summary {name!r}; channels: "
                             f"{', '.join(self._channels)}")  # fmt: skip

    def __getitem__(self, key: str) -> Any:
        if key in self._channels:
            return self._channels[key]
        if key in self._summary:
            return self._summary[key]
        if key == "plan" and self.plan is not None:
            return self.plan
        if key == "settings":
            return self.settings
        raise KeyError(key)

    def get(self, key: str, default: Any = None) -> Any:
        """``self[key]``, or ``default`` when there is no such channel or summary."""
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key: object) -> bool:
        return key in self._channels or key in self._summary or key in ("plan", "settings")

    def keys(self) -> Iterator[str]:
        """The channels' names, then the summary's."""
        yield from self._channels
        yield from self._summary

    def __len__(self) -> int:
        return len(self._channels["t"])

    def __repr__(self) -> str:
        fell = f"fell at {self.fell_at:.3f} s" if self.fell_at is not None else "no fall"
        return (
            f"Walk({self.metrics.get('robot', '?')!r}, {len(self)} steps, "
            f"{1e3 * self.metrics.get('zmp_error_rms_m', math.nan):.2f} mm ZMP RMS, {fell})"
        )

    @property
    def channels(self) -> dict[str, Any]:
        """The log's channels: name → array (N, *shape)."""
        return self._channels

    @property
    def config(self) -> Config:
        """The configuration walked (rebuilt from :attr:`config_dict` for a loaded walk: its
        robot's files must then exist)."""
        if self._config is None:
            from gzmp import config as configuration

            data = {k: v for k, v in self.config_dict.items() if k != "source"}
            self._config = configuration.from_dict(
                data, source=self.config_dict.get("source", "<walk>")
            )
        return self._config

    @property
    def fell(self) -> bool:
        """True when the walk ended in a fall."""
        return self._summary.get("fell_at") is not None

    @property
    def settings(self) -> dict[str, Any]:
        """The configuration with the controller's settings in full (JSON-ready)."""
        out = {k: v for k, v in self.config_dict.items() if k != "source"}
        out["controller"] = {**controller_defaults(), **dict(out.get("controller", {}))}
        return out

    @staticmethod
    def describe() -> str:
        """The channels as a table: name, shape per step, unit, meaning."""
        rows = [f"{'channel':<26} {'shape':<14} {'unit':<9} meaning"]
        for name, c in CHANNELS.items():
            shape = "(N" + "".join(f", {d}" for d in c["shape"]) + ")"
            rows.append(f"{name:<26} {shape:<14} {c['unit']:<9} {c['doc']}")
        return "\n".join(rows)

    # -------------------------------------------------------------- metrics

    def _metrics(self) -> dict[str, Any]:
        """The numbers of one walk (errors in m, angles in degrees), computed once."""
        c, s = self._channels, self._summary
        t, zmp, ref = c["t"], c["zmp"], c["zmp_ref"]
        ok = np.isfinite(zmp[:, 0])
        err = zmp[ok] - ref[ok]
        abs_err = np.abs(err)
        com_err = c["com"][:, :2] - c["com_ref"][:, :2]
        simulated = float(t[-1] + s["dt"]) if len(t) else 0.0
        cfg = self.config_dict
        walk = cfg.get("walk", {})
        push, disturbance = walk.get("push", {}), walk.get("disturbance", {})

        def rms_between(a: float, b: float) -> float:
            sel = ok & (t >= a) & (t < b)
            e = zmp[sel] - ref[sel]
            return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if sel.any() else math.nan

        joints = self.robot.get("joint_names") or [
            f"joint {i}" for i in range(len(s["effort_clamped"]))
        ]
        timing = dict(s.get("timing", {}))
        wall = timing.get("total_s", math.nan)
        if ok.any():
            rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
            p99 = [float(x) for x in np.percentile(abs_err, 99, axis=0)]
            peak = [float(x) for x in abs_err.max(axis=0)]
            margin = float(np.nanmin(c["support_polygon_distance"]))
        else:  # never in contact: nothing measured
            rms, p99, peak, margin = math.nan, [math.nan] * 2, [math.nan] * 2, math.nan
        period = disturbance.get("period") if disturbance.get("amplitude") else None
        out: dict[str, Any] = {
            "robot": self.robot.get("name", cfg.get("robot", {}).get("urdf")),
            "zmp_error_rms_m": rms,
            "zmp_error_p99_m": p99,
            "zmp_error_max_m": peak,
            "support_margin_min_m": margin,
            "com_error_rms_m": float(np.sqrt(np.mean(np.sum(com_err**2, axis=1)))),
            "com_error_max_m": float(np.abs(com_err).max()),
            "base_tilt_max_deg": float(np.degrees(np.max(c["tilt"]))),
            "ham_max": float(np.abs(c["ham"]).max()),
            "fell": s["fell_at"] is not None,
            "fell_at_s": s["fell_at"],
            "stop_reason": s["stop_reason"],
            "outside_support_max_s": _longest_outside(t, c["support_polygon_distance"]),
            "simulated_s": simulated,
            "planned_s": self.plan_dict.get("duration", math.nan),
            "wall_s": wall,
            "real_time_factor": simulated / wall if wall and wall > 0 else None,
            "timing": timing,
            "max_base_residual": s["max_base_residual"],
            "effort_clamped_steps": {
                j: int(n) for j, n in zip(joints, s["effort_clamped"], strict=True) if n > 0
            },
            "joint_limit_excess_rad": {
                j: float(x) for j, x in zip(joints, s["limit_excess"], strict=True) if x > 1e-3
            },
            "seed": disturbance.get("seed"),
            "disturbance_period_s": period,
        }
        if "pattern_ham_max" in self.extra:
            out["pattern_ham_max"] = self.extra["pattern_ham_max"]
        if self.extra.get("prediction"):
            out["prediction"] = self.extra["prediction"]
        if s.get("replans"):
            out["replans"] = [{"time_s": r["time"], "reason": r["reason"]} for r in s["replans"]]
        if push.get("force"):
            a, b = push["start"], push["end"]
            out["push"] = {
                "force_n": push["force"],
                "window_s": [a, b],
                "zmp_error_rms_before_m": rms_between(a - 0.5, a),
                "zmp_error_rms_during_m": rms_between(a, b),
                "zmp_error_rms_after_m": rms_between(b + 0.5, b + 1.5),
            }
        return out

    # -------------------------------------------------------------- files

    def save(self, path: str | os.PathLike[str]) -> pathlib.Path:
        """Writes the walk as ``.npz``, loadable with plain numpy: every channel by name, the
        summary (``walk_json``: dt, fell_at, stop_reason, replans, timing, metrics, effort clamps,
        limit excess), ``config_json`` (the configuration), ``robot_json`` (the robot's
        description, its joints' names and limits) and ``robot_urdf`` (the URDF's text, so the
        log replays alone), ``plan_json`` (the footholds walked); and, as gzmp 0.1 wrote them,
        ``footstep_position``/``_yaw``/``_side``/``_time``, ``replan_time``, ``fell_at``,
        ``settings_json``. Returns the path written."""
        path = pathlib.Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays: dict[str, Any] = {k: np.asarray(v) for k, v in self._channels.items()}
        summary = {
            k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
            for k, v in self._summary.items()
        }
        arrays["walk_json"] = np.asarray(json.dumps(
            {"format": FORMAT_VERSION, **summary, "metrics": self.metrics, "extra": self.extra}
        ))  # fmt: skip
        arrays["config_json"] = np.asarray(json.dumps(self.config_dict))
        robot = {k: v for k, v in self.robot.items() if k != "urdf"}
        arrays["robot_json"] = np.asarray(json.dumps(robot))
        arrays["robot_urdf"] = np.asarray(self.robot.get("urdf", ""))
        arrays["plan_json"] = np.asarray(json.dumps(self.plan_dict))
        arrays["settings_json"] = np.asarray(json.dumps(self.settings))
        fell_at = self._summary.get("fell_at")
        arrays["fell_at"] = np.asarray(np.nan if fell_at is None else fell_at)
        p = self.plan_dict
        if p:
            arrays["footstep_position"] = np.asarray(p["position"], dtype=float).reshape(-1, 2)
            arrays["footstep_yaw"] = np.asarray(p["yaw"], dtype=float)
            arrays["footstep_side"] = np.asarray(p["side"], dtype=np.int64)
            arrays["footstep_time"] = np.asarray(p["time"], dtype=float)
        arrays["replan_time"] = np.array([r["time"] for r in self._summary.get("replans", [])],
                                         dtype=float)  # fmt: skip
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, **arrays)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Walk:
        """A walk written by :meth:`save` (no simulation, no robot files needed)."""
        path = pathlib.Path(path)
        try:
            with np.load(path, allow_pickle=False) as d:
                files = dict(d.items())
        except (OSError, ValueError) as e:
            raise InvalidArgumentError(f"{path}: not a walk log (.npz): {e}") from None
        if "walk_json" not in files:
            raise InvalidArgumentError(
                f"{path}: a log of gzmp 0.1 (no walk_json): re-run the walk to write a Walk"
            )
        summary = json.loads(str(files["walk_json"]))
        metrics, extra = summary.pop("metrics", None), summary.pop("extra", {})
        summary.pop("format", None)
        for key in ("effort_clamped", "limit_excess"):
            summary[key] = np.asarray(summary.get(key, []), dtype=float)
        channels = {name: files[name] for name in CHANNELS if name in files}
        robot = json.loads(str(files.get("robot_json", "{}")))
        robot["urdf"] = str(files.get("robot_urdf", ""))
        return cls(
            channels,
            summary,
            config_dict=json.loads(str(files.get("config_json", "{}"))),
            plan_dict=json.loads(str(files.get("plan_json", "{}"))),
            robot=robot,
            extra=extra,
            metrics=metrics,
        )


def _robot_info(config: Config) -> dict[str, Any]:
    """The robot's description for a walk's file: the resolved ``[robot]`` table, its URDF's
    text, the joints' names and limits."""
    robot = config.built_robot()
    model = robot.model
    info: dict[str, Any] = {
        "name": robot.name,
        "description": config.robot.to_dict(),
        "joint_names": list(model.joint_names),
        "sole_frames": list(robot.sole_frames),
        "sole_size": list(robot.sole_size),
        "base": robot.base_link,
        "mass": robot.mass,
    }
    for key in ("lower", "upper", "effort"):
        values = getattr(model, f"joint_{key}", None)
        if values is not None:
            info[key] = [float(x) for x in np.asarray(values)]
    try:
        info["urdf_path"] = str(config.robot.urdf_path())
        info["urdf"] = pathlib.Path(info["urdf_path"]).read_text(encoding="utf-8")
    except (OSError, InvalidArgumentError):
        info["urdf"] = ""
    return info


# ---------------------------------------------------------------------- the one runner


def _progress(enabled: bool | None, name: str) -> tuple[Any, Callable[[int, int], bool] | None]:
    from gzmp.progress import ProgressBar

    bar = ProgressBar(name, enabled=enabled)
    if not bar.enabled:
        return bar, None

    def report(done: int, total: int) -> bool:
        bar.update(done, total)
        return True

    return bar, report


def run(
    config: Config,
    *,
    progress: bool | None = False,
    replan: Callable[..., Any] | None = None,
    raise_on_fall: bool = False,
) -> Walk:
    """Walks ``config`` (:func:`gzmp.config.load`, :func:`gzmp.experiments.configuration`) in
    closed loop in gzmp's simulator: its :class:`gzmp.Walker` (:func:`walker_parts`) and
    :func:`simulator`, the Rust loop (``gzmp._gzmp.run_walk``); returns the :class:`Walk`.

    A fall ends the walk (``walk.fell``, ``walk.metrics["fell_at_s"]``, ``["stop_reason"]``), or
    is raised as :class:`gzmp.errors.RobotFellError` with ``raise_on_fall``. The walk replans
    (:class:`gzmp.replanning.Replanner`: footstep placement in Python, the new tail's momentum
    predicted by the Walker in Rust) at the times of ``[plan] replan`` and whenever
    ``replan(state, replanner)`` returns a target ``(x, y, yaw)`` or footholds ``(M, 3)``; with
    ``[walk] stepping`` the Walker adapts its next step to the measured DCM (in Rust).
    ``progress``: a bar on stderr (None: when stderr is
    a terminal)."""
    from gzmp.replanning import Replanner

    cfg = config.experiment()
    replanning = _replans(cfg) or replan is not None
    parts = walker_parts(cfg, replannable=replanning)
    walker = Walker.from_arrays(
        parts["robot"], parts["generator"], parts["zmp_ref"], parts["left"], parts["right"],
        parts["com_height"], dt=parts["dt"], controller=parts["controller"],
        settings=parts["settings"], plan=parts["plan"],
    )  # fmt: skip
    sim = simulator(cfg)
    replanner = None
    if replanning:
        replanner = Replanner(
            parts["robot"], parts["plan"], parts["generator"], cfg.walk.sim_dt,
            cfg.step_limits(), schedule=[(e["at"], e["target"]) for e in cfg.plan.replan],
            callback=replan,
        )  # fmt: skip
    bar, report = _progress(progress, cfg.name)
    try:
        log = run_walk(walker, sim, progress=report, replan=replanner)
    finally:
        bar.close()
    plan = walker.plan  # the plan walked: replanned from Python or adapted by the Walker
    summary = {k: v for k, v in log.items() if k != "channels"}
    if replanner is not None:
        for event, made in zip(summary["replans"], replanner.events, strict=True):
            event["target"], event["footholds"] = made["target"], made["footholds"]
    known = walker.known_momentum
    gen = parts["generator"]
    offset = None if known is None else known["zmp_offset"]
    pattern = gen.run(walker.zmp_reference, zmp_offset=offset)  # the plan's open-loop pattern
    extra: dict[str, Any] = {"pattern_ham_max": float(np.abs(pattern.ham).max())}
    prediction = walker.prediction
    if prediction["passes"]:
        extra["prediction"] = {
            "passes": prediction["passes"],
            "offset_changes_m": prediction["changes"][1:],
            "seconds": walker.timing["prediction_s"],
        }
    walk = Walk(
        log["channels"], summary, config=cfg, plan=plan, robot=_robot_info(cfg), extra=extra
    )
    if raise_on_fall and walk.fell:
        raise RobotFellError(walk.metrics["fell_at_s"], walk.metrics["stop_reason"], walk,
                             walk.metrics)  # fmt: skip
    return walk
