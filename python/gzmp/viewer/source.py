"""One reader for every form a walk comes in: :func:`load` takes a ``.npz`` path, a
:class:`gzmp.Walk` (what :func:`gzmp.run` returns), a mapping of the log's arrays or a
:class:`WalkRecord`, and gives a :class:`WalkRecord`: the log's channels at the simulator
period, the robot's description (and the URDF text when the log carries it), the footholds, the
replans, the fall.

Two ``.npz`` layouts are read: today's (the channels, ``settings_json`` with the configuration,
``footstep_*``, ``replans_json``, ``fell_at``) and the typed walk's (the channels,
``config_json``, ``robot_json``, ``robot_urdf``, ``plan_json``, ``walk_json``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pathlib
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp.errors import InvalidArgumentError

__all__ = ["CHANNELS", "Footholds", "Push", "WalkRecord", "load"]

FloatArray = NDArray[np.float64]

CHANNELS = (
    "t", "q", "v", "tau", "tau_commanded", "zmp", "zmp_ref", "zmp_pattern", "zmp_planned",
    "com", "com_ref", "ham", "ham_ref", "foot_wrench", "foot_cop", "contact", "external_force",
    "support_polygon", "support_polygon_distance", "tilt", "foot_target",
)  # fmt: skip
"""The per-sample channels of a walk log, shapes ``(N, …)`` at the simulator period."""

_REQUIRED = ("t", "q")
_PER_JOINT = ("effort_clamped", "limit_excess")
_JSON_KEYS = (
    "settings_json",
    "config_json",
    "robot_json",
    "plan_json",
    "walk_json",
    "replans_json",
)


@dataclass(frozen=True, eq=False)
class Footholds:
    """The footholds walked, initial feet first: ``position (K, 2) [m]`` sole centres,
    ``yaw (K,) [rad]``, ``side (K,)`` (+1 left, -1 right), ``time (K,) [s]`` touchdowns,
    ``liftoff (K,) [s]`` (NaN where unknown)."""

    position: FloatArray
    yaw: FloatArray
    side: NDArray[np.int64]
    time: FloatArray
    liftoff: FloatArray

    def __len__(self) -> int:
        return int(self.yaw.shape[0])


@dataclass(frozen=True)
class Push:
    """An external force on the robot: ``start``, ``end`` [s], the largest force ``peak (3,)``
    [N] and its sample index ``at``."""

    start: float
    end: float
    peak: tuple[float, float, float]
    at: int


@dataclass(eq=False)
class WalkRecord:
    """A walk as the viewer and the figures read it.

    Attributes:
        name: the walk's label.
        channels: ``{name: (N, …) array}`` at the simulator period (:data:`CHANNELS`).
        robot_description: the ``[robot]`` table (:class:`gzmp.robots.RobotConfig` fields).
        urdf_text: the URDF itself when the log carries it (so that it replays alone).
        footholds: the footholds walked (:class:`Footholds`), or None.
        replans: ``[{time, reason, …}]``.
        fell_at: [s] the fall, or None; ``stop_reason`` why the walk ended.
        config: the whole configuration (``Config.to_dict()``), or None.
        metrics: the walk's numbers when the log has them.
        plan: the plan object walked (``swing_trajectories(dt)``), when known.
        extras: the other arrays of the log (``effort_clamped``, ``limit_excess`` …).
        source: where it was read from.
    """

    name: str
    channels: dict[str, np.ndarray]
    robot_description: dict[str, Any]
    urdf_text: str | None = None
    footholds: Footholds | None = None
    replans: list[dict[str, Any]] = field(default_factory=list)
    fell_at: float | None = None
    stop_reason: str | None = None
    config: dict[str, Any] | None = None
    metrics: dict[str, Any] | None = None
    plan: Any = None
    extras: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "<log>"
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        for key in _REQUIRED:
            if key not in self.channels:
                raise InvalidArgumentError(
                    f"{self.source}: a walk log needs {key!r}; has {sorted(self.channels)}"
                )
        n = len(self.channels["t"])
        if n < 1:
            raise InvalidArgumentError(f"{self.source}: the log has no samples")
        for key, value in self.channels.items():
            if value.shape[0] != n:
                raise InvalidArgumentError(
                    f"{self.source}: channel {key!r} has {value.shape[0]} samples, t has {n}"
                )
        t = self.channels["t"]
        if not np.all(np.isfinite(t)) or (n > 1 and not np.all(np.diff(t) > 0)):
            raise InvalidArgumentError(f"{self.source}: t must be finite and increasing")

    # -- channels ---------------------------------------------------------------------------

    def __getitem__(self, key: str) -> np.ndarray:
        if key == "foot_target" and key not in self.channels:
            return self.foot_target()
        try:
            return self.channels[key]
        except KeyError:
            raise KeyError(f"{self.source}: the log has no channel {key!r}") from None

    def __contains__(self, key: object) -> bool:
        return key in self.channels

    def get(self, key: str, default: Any = None) -> Any:
        return self.channels.get(key, default)

    @property
    def t(self) -> FloatArray:
        """``(N,) [s]`` sample times."""
        return self.channels["t"]

    @property
    def dt(self) -> float:
        """[s] the simulator period."""
        t = self.t
        return float(t[1] - t[0]) if len(t) > 1 else float(self._cache.get("dt", 0.001))

    def __len__(self) -> int:
        return len(self.t)

    def index(self, time: float) -> int:
        """The sample nearest to ``time`` [s], clipped to the log."""
        k = int(np.searchsorted(self.t, time))
        if k > 0 and (k == len(self.t) or time - self.t[k - 1] <= self.t[k] - time):
            k -= 1
        return min(max(k, 0), len(self.t) - 1)

    # -- the robot --------------------------------------------------------------------------

    def robot_config(self) -> Any:
        """The :class:`gzmp.robots.RobotConfig` of the walk's robot (its URDF written to a
        temporary file from :attr:`urdf_text` when the original file is gone)."""
        cached = self._cache.get("robot_config")
        if cached is not None:
            return cached
        from gzmp.robots import RobotConfig

        names = {f.name for f in dataclasses.fields(RobotConfig)}
        desc = {k: v for k, v in self.robot_description.items() if k in names}
        feet = self.robot_description.get("feet")
        if isinstance(feet, list | tuple) and len(feet) == 2 and "left_foot" not in desc:
            desc["left_foot"], desc["right_foot"] = (str(f) for f in feet)
        cfg = RobotConfig(**desc)
        base = self._base_dir()
        if not self._urdf_exists(cfg, base) and self.urdf_text:
            folder = pathlib.Path(tempfile.mkdtemp(prefix="gzmp-urdf-"))
            self._cache["tmp"] = folder
            path = folder / "robot.urdf"
            path.write_text(self.urdf_text, encoding="utf-8")
            resolved = cfg.resolved(base) if cfg.packaged_name is None else cfg
            cfg = dataclasses.replace(resolved, urdf=str(path))
        self._cache["robot_config"] = cfg
        return cfg

    def _base_dir(self) -> pathlib.Path | None:
        src = (self.config or {}).get("source")
        if isinstance(src, str) and not (src.startswith("<") and src.endswith(">")):
            return pathlib.Path(src).parent
        return None

    @staticmethod
    def _urdf_exists(cfg: Any, base: pathlib.Path | None) -> bool:
        try:
            return bool(cfg.resolved(base).urdf_path().is_file())
        except (InvalidArgumentError, ValueError, OSError):
            return False

    def robot(self) -> Any:
        """The :class:`gzmp.Robot` walked (its model's joints in the order of ``q``)."""
        cached = self._cache.get("robot")
        if cached is None:
            cfg = self.robot_config()
            cached = cfg.build(self._base_dir())
            nq = cached.model.nq
            if self.channels["q"].shape[1] != nq:
                raise InvalidArgumentError(
                    f"{self.source}: q has {self.channels['q'].shape[1]} coordinates, the robot "
                    f"{cached.name!r} {nq}: the log is not of this robot"
                )
            self._cache["robot"] = cached
        return cached

    def urdf_path(self) -> pathlib.Path:
        """The URDF file of the robot (meshes resolve from its folder)."""
        cfg = self.robot_config()
        return pathlib.Path(cfg.resolved(self._base_dir()).urdf_path())

    def urdf_xml(self) -> str:
        """The URDF text: the log's own copy, else the file."""
        if self.urdf_text:
            return self.urdf_text
        return self.urdf_path().read_text(encoding="utf-8")

    def package_dirs(self) -> list[str]:
        """Where ``package://`` meshes resolve (:func:`gzmp.robots.package_dirs`)."""
        from gzmp import robots

        cfg = self.robot_config().resolved(self._base_dir())
        return robots.package_dirs(list(cfg.package_dirs))

    def sole_offsets(self) -> FloatArray:
        """``(2, 3) [m]`` the sole centres in their sole frames (left, right)."""
        off = self.robot_config().resolved(self._base_dir()).sole_offset
        if off is None:
            return np.zeros((2, 3))
        off = np.asarray(off, dtype=float)
        return np.vstack([off[:3], off[3:]]) if off.shape == (6,) else np.vstack([off, off])

    # -- derived ----------------------------------------------------------------------------

    def sole_poses(self) -> FloatArray:
        """``(N, 2, 4 ,4)`` world placements of the sole centres (left, right) along the walk."""
        cached = self._cache.get("sole_poses")
        if cached is None:
            robot = self.robot()
            q = np.ascontiguousarray(self.channels["q"], dtype=np.float64)
            offsets = self.sole_offsets()
            poses = []
            for frame, off in zip(robot.sole_frames, offsets, strict=True):
                m = np.asarray(robot.model.frame_placement(q, frame)).reshape(len(q), 4, 4)
                m = m.copy()
                m[:, :3, 3] += m[:, :3, :3] @ off
                poses.append(m)
            cached = np.stack(poses, axis=1)
            self._cache["sole_poses"] = cached
        return cached

    def sole_centres(self) -> FloatArray:
        """``(N, 2, 4)`` the measured sole centres x, y, z [m] and yaw [rad] (left, right),
        as :meth:`foot_target` gives the planned ones."""
        p = self.sole_poses()
        yaw = np.unwrap(np.arctan2(p[..., 1, 0], p[..., 0, 0]), axis=0)
        return np.concatenate([p[..., :3, 3], yaw[..., None]], axis=-1)

    def joint_positions(self) -> FloatArray:
        """``(N, n_joints)`` [rad or m] the joints' positions, in ``Model.joint_names`` order
        (a continuous joint's angle from its cos/sin pair)."""
        cached = self._cache.get("joint_positions")
        if cached is None:
            model = self.robot().model
            q = np.ascontiguousarray(self.channels["q"], dtype=np.float64)
            neutral = np.ascontiguousarray(np.broadcast_to(model.neutral(), q.shape))
            d = np.asarray(model.difference(neutral, q))
            cached = d[:, model.nv - len(model.joint_names) :]
            self._cache["joint_positions"] = cached
        return cached

    def stance(self, threshold: float = 0.02) -> NDArray[np.bool_]:
        """``(N, 2)`` whether each foot bears weight: its normal force above ``threshold`` of
        the robot's weight (the planned ``contact`` when the log has no wrenches)."""
        wrench = self.channels.get("foot_wrench")
        if wrench is None:
            return np.asarray(self.channels["contact"], dtype=bool)
        robot = self.robot()
        return np.asarray(wrench[:, :, 2] > threshold * robot.mass * robot.gravity)

    def foot_target(self) -> FloatArray:
        """``(N, 2, 4)`` the planned sole centres x, y, z [m] and yaw [rad] (left, right): the
        log's ``foot_target`` channel, else sampled from the plan (NaN where unknown)."""
        if "foot_target" in self.channels:
            return self.channels["foot_target"]
        cached = self._cache.get("foot_target")
        if cached is None:
            cached = _plan_targets(self)
            self._cache["foot_target"] = cached
        return cached

    def pushes(self, threshold: float = 1e-9) -> list[Push]:
        """The stretches of non-zero ``external_force`` (pushes and disturbances; a random
        disturbance resampled every few ms is one stretch while it keeps acting)."""
        f = self.channels.get("external_force")
        if f is None:
            return []
        on = np.linalg.norm(f, axis=1) > threshold
        if not on.any():
            return []
        edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        t, dt = self.t, self.dt
        out = []
        for a, b in zip(starts, ends, strict=True):
            k = a + int(np.argmax(np.linalg.norm(f[a:b], axis=1)))
            out.append(Push(float(t[a]), float(t[b - 1] + dt), tuple(map(float, f[k])), int(k)))
        return out

    @property
    def sole_size(self) -> tuple[float, float]:
        """[m] the soles' length and width."""
        return tuple(self.robot().sole_size)  # type: ignore[return-value]


def load(x: Any) -> WalkRecord:
    """A :class:`WalkRecord` of ``x``: a ``.npz`` path (either layout, see the module), a
    :class:`gzmp.Walk`-like object (attributes named as the channels, ``.config``, ``.plan``,
    ``.metrics``), a mapping of the log's arrays (a loaded ``.npz``), or a record."""
    if isinstance(x, WalkRecord):
        return x
    if isinstance(x, str | os.PathLike):
        return _from_npz(pathlib.Path(x))
    if isinstance(x, Mapping):
        return _from_mapping(x, "<log>")
    if hasattr(x, "t") and hasattr(x, "q"):
        return _from_walk(x)
    raise InvalidArgumentError(
        f"expected a walk: a .npz path, a gzmp.Walk or a log mapping, got {type(x).__name__}"
    )


def _from_npz(path: pathlib.Path) -> WalkRecord:
    if not path.is_file():
        raise InvalidArgumentError(f"{path}: no such walk log")
    try:
        with np.load(path, allow_pickle=False) as z:
            data: dict[str, Any] = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise InvalidArgumentError(f"{path}: not a walk log (.npz): {e}") from None
    record = _from_mapping(data, str(path))
    if record.name == "walk" and path.stem:
        record.name = path.stem
    return record


def _from_walk(w: Any) -> WalkRecord:
    if hasattr(w, "channels") and hasattr(w, "config_dict"):  # gzmp.Walk
        data = {
            **dict(w.channels),
            "config_json": dict(w.config_dict),
            "robot_json": dict(getattr(w, "robot", {}) or {}),
            "plan_json": dict(getattr(w, "plan_dict", {}) or {}),
            "walk_json": {
                key: getattr(w, key, None) for key in ("dt", "fell_at", "stop_reason", "replans")
            },
            "metrics": getattr(w, "metrics", None),
        }
        if getattr(w, "plan", None) is not None:
            data["plan"] = w.plan
        for key in _PER_JOINT:
            value = w.get(key) if hasattr(w, "get") else None
            if value is not None:
                data[key] = np.asarray(value)
        data["walk_json"] = {k: v for k, v in data["walk_json"].items() if v is not None}
        return _from_mapping(data, f"<{type(w).__name__}>")
    data: dict[str, Any] = {}
    for key in CHANNELS:
        value = getattr(w, key, None)
        if value is not None:
            data[key] = value
    cfg = getattr(w, "config", None)
    if cfg is not None:
        data["config_json"] = (
            {**cfg.to_dict(), "source": getattr(cfg, "source", "<walk>")}
            if hasattr(cfg, "to_dict")
            else dict(cfg)
        )
        robot_cfg = getattr(cfg, "robot", None)
        if hasattr(robot_cfg, "resolved"):
            data["robot_json"] = robot_cfg.resolved(
                _source_dir(getattr(cfg, "source", None))
            ).to_dict()
    for key in ("plan", "metrics", "replans", "fell_at", "stop_reason", "dt", "name"):
        value = getattr(w, key, None)
        if value is not None:
            data[key] = value
    for key in ("robot_urdf", "effort_clamped", "limit_excess"):
        value = getattr(w, key, None)
        if value is not None:
            data[key] = value
    return _from_mapping(data, f"<{type(w).__name__}>")


def _source_dir(source: Any) -> pathlib.Path | None:
    if isinstance(source, str) and not (source.startswith("<") and source.endswith(">")):
        return pathlib.Path(source).parent
    return None


def _from_mapping(m: Mapping[str, Any], source: str) -> WalkRecord:
    m = dict(m)
    for key in _JSON_KEYS:  # as an .npz holds them: JSON text in 0-d string arrays
        if isinstance(m.get(key), str | np.ndarray):
            try:
                m[key] = json.loads(str(m[key]))
            except json.JSONDecodeError as e:
                raise InvalidArgumentError(f"{source}: {key} is not JSON: {e}") from None
    if isinstance(m.get("robot_urdf"), np.ndarray):
        m["robot_urdf"] = str(m["robot_urdf"])
    if "t" not in m:
        raise InvalidArgumentError(f"{source}: not a walk log: no 't' (has {sorted(m)[:12]})")
    t = np.asarray(m["t"], dtype=np.float64)
    n = len(t)
    channels: dict[str, np.ndarray] = {}
    extras: dict[str, np.ndarray] = {}
    for key, value in m.items():
        if key in _JSON_KEYS or key.startswith("footstep_") or key == "replan_time":
            continue
        if isinstance(value, np.ndarray) and value.ndim >= 1:
            if key in CHANNELS or (value.shape[0] == n and key not in _PER_JOINT):
                channels[key] = value
            else:
                extras[key] = value
    channels["t"] = t
    walk = _mapping(m.get("walk_json"))
    settings = _mapping(m.get("settings_json")) or _mapping(m.get("settings"))
    config = _mapping(m.get("config_json")) or _mapping(settings.get("config")) or None
    if config is None and settings.get("robot") is not None:
        config = {k: v for k, v in settings.items() if k != "config"}
    robot_json = _mapping(m.get("robot_json"))
    robot = _mapping(robot_json.get("description")) or robot_json  # gzmp.Walk: "description"
    robot = robot or _mapping((config or {}).get("robot")) or _mapping(settings.get("robot"))
    if not robot:
        robot = {"urdf": "biped12"}  # a log without a description: the paper's robot
    plan_obj = m.get("plan")
    plan_obj = plan_obj if hasattr(plan_obj, "footsteps") else None
    footholds = _footholds(m, plan_obj)
    replans = walk.get("replans", m.get("replans", m.get("replans_json", [])))
    fell = walk.get("fell_at", m.get("fell_at"))
    fell_at = None if fell is None or not math.isfinite(float(np.asarray(fell))) else float(fell)
    name = str((config or {}).get("name") or m.get("name") or "walk")
    record = WalkRecord(
        name=name,
        channels=channels,
        robot_description=dict(robot),
        urdf_text=str(m.get("robot_urdf") or robot_json.get("urdf") or "") or None,
        footholds=footholds,
        replans=[dict(r) for r in (replans or [])],
        fell_at=fell_at,
        stop_reason=walk.get("stop_reason", m.get("stop_reason")),
        config=config,
        metrics=_mapping(walk.get("metrics")) or _mapping(m.get("metrics")) or None,
        plan=plan_obj,
        extras=extras,
        source=source,
    )
    for key in _PER_JOINT:  # gzmp.Walk keeps them in its summary
        if key not in extras and walk.get(key) is not None:
            extras[key] = np.asarray(walk[key], dtype=float)
    record._cache["plan_timing"] = {
        k: v for k, v in _mapping(m.get("plan_json")).items() if isinstance(v, int | float)
    }
    if "dt" in walk or "dt" in m:
        record._cache["dt"] = float(walk.get("dt", m.get("dt")))
    return record


def _mapping(x: Any) -> dict[str, Any]:
    return dict(x) if isinstance(x, Mapping) else {}


def _footholds(m: Mapping[str, Any], plan: Any) -> Footholds | None:
    plan_json = _mapping(m.get("plan_json"))
    holds = plan_json.get("footholds", plan_json if "position" in plan_json else None)
    if holds:
        if isinstance(holds, Mapping):
            keys = ("position", "yaw", "side", "time", "liftoff")
            cols = {k: holds[k] for k in keys if k in holds}
        else:
            cols = {k: [h.get(k) for h in holds] for k in holds[0]}
        k = len(cols["yaw"])
        lift = cols.get("liftoff")
        return Footholds(
            position=np.asarray(cols["position"], dtype=float).reshape(k, -1)[:, :2],
            yaw=np.asarray(cols["yaw"], dtype=float),
            side=np.asarray([_side(s) for s in cols["side"]], dtype=np.int64),
            time=np.asarray(cols["time"], dtype=float),
            liftoff=np.asarray(
                [np.nan if x is None else x for x in lift] if lift is not None else [np.nan] * k,
                dtype=float,
            ),
        )
    if "footstep_position" in m:
        k = len(m["footstep_yaw"])
        lift = m.get("footstep_liftoff")
        return Footholds(
            position=np.asarray(m["footstep_position"], dtype=float),
            yaw=np.asarray(m["footstep_yaw"], dtype=float),
            side=np.asarray(m["footstep_side"], dtype=np.int64),
            time=np.asarray(m["footstep_time"], dtype=float),
            liftoff=np.asarray(lift, dtype=float) if lift is not None else np.full(k, np.nan),
        )
    if plan is not None:
        s = plan.footsteps()
        return Footholds(s.position, s.yaw, s.side, s.time, s.liftoff)
    return None


def _side(s: Any) -> int:
    if isinstance(s, str):
        return 1 if s.lower().startswith("l") else -1
    return 1 if int(s) > 0 else -1


def _plan_targets(record: WalkRecord) -> FloatArray:
    """``(N, 2, 4)`` planned sole centres from the plan object, else from a plan rebuilt from
    the footholds and the configuration's timing (NaN where neither is known)."""
    n = len(record)
    out = np.full((n, 2, 4), np.nan)
    plan = record.plan if record.plan is not None else _rebuilt_plan(record)
    if plan is None:
        return out
    dt = record.dt
    try:
        feet = plan.swing_trajectories(dt)
    except (InvalidArgumentError, ValueError, AttributeError):
        return out
    k = np.clip(np.rint((record.t - record.t[0]) / dt).astype(np.int64), 0, None)
    for j, foot in enumerate((feet.left, feet.right)):
        m = len(foot.yaw)
        kk = np.minimum(k, m - 1)
        out[:, j, :3] = np.asarray(foot.position)[kk]
        out[:, j, 3] = np.asarray(foot.yaw)[kk]
    return out


def _rebuilt_plan(record: WalkRecord) -> Any:
    """A :class:`gzmp.Plan` of the footholds walked with the configuration's timing (lift-offs,
    where the log lacks them, a single support before each touchdown)."""
    holds, cfg = record.footholds, record.config
    if holds is None or cfg is None or len(holds) < 2:
        return None
    p = {**_mapping(cfg.get("plan")), **record._cache.get("plan_timing", {})}
    try:
        from gzmp._gzmp import Plan

        single = float(p.get("single_support", 0.85))
        lift = holds.liftoff.copy()
        guess = holds.time - single
        lift[2:] = np.where(np.isfinite(lift[2:]), lift[2:], guess[2:])
        size = record.robot().sole_size
        lift[:2] = np.nan
        return Plan(
            holds.position,
            holds.yaw,
            holds.side,
            holds.time,
            lift,
            single_support=single,
            double_support=float(p.get("double_support", 0.15)),
            start_duration=float(p.get("start_duration", 1.0)),
            end_duration=float(p.get("end_duration", 1.0)),
            swing_height=float(p.get("swing_height", 0.03)),
            foot_length=float(p.get("foot_length", size[0])),
            foot_width=float(p.get("foot_width", size[1])),
            step_width=float(p.get("step_width", abs(holds.position[0, 1] - holds.position[1, 1]))),
            stride=float(p.get("stride", 0.1)),
        )
    except (InvalidArgumentError, ValueError, TypeError, KeyError):
        return None  # a plan that cannot be rebuilt leaves the targets unknown
