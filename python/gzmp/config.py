"""Configuration files: one TOML schema for ``gzmp plan``, ``gzmp simulate`` and Python.

A file has up to five tables, every key optional (defaults: the paper's walk on the paper's
robot, biped12, at its reachable COM height, the general generator with the legs' momentum
predicted)::

    name = "my_walk"                 # a label for outputs

    [robot]                          # the robot walked (gzmp.robots.RobotConfig)
    urdf = "biped12"                 # a packaged robot, a URDF path or package://…
    # left_foot, right_foot, sole_size, base, posture, locked_joints, com_height, …

    [plan]                           # gzmp.FootstepPlan's fields (defaults: the robot's)
    n_steps = 9
    stride = 0.15                    # [m] >= 0; set backward = true to walk backwards
    turn = 0.0                       # [rad] heading change per step
    # target = [1.5, 0.5, 1.5708]    # walk to this stance centre instead (gzmp.planning)
    # replan = [{ at = 3.0, target = [1.0, -0.5, 0.0] }]   # new targets mid-walk

    [generator]                      # the pattern generator
    model = "general"                # or "table_cart"
    dt = 0.005                       # [s]
    com_height = 0.27                # [m] (default: the robot's)
    lambda_h = 10.0                  # (mass and gravity: the robot's)

    [walk]                           # the closed loop (gzmp simulate)
    predicted = true                 # preview the legs' predicted momentum
    track_ham = true
    feedback = "off"                 # "off", "raw" (the paper) or "filtered"
    push = { force = 5.0, angle = 0.0, start = 2.5, end = 2.8 }
    disturbance = { amplitude = 8.0, period = 0.005, probability = 0.5, seed = 0 }
    stepping = false                 # step adaptation from the measured DCM (gzmp.Walker)

    [controller]                     # overrides of gzmp.controller_defaults()
    com_weight = 10.0

:func:`load` reads a file, :func:`from_dict` a mapping; both return a frozen :class:`Config`
whose robot-dependent values (plan geometry, generator mass, COM height, gravity) are resolved
against its robot. Unknown keys, values of the wrong type and values out of range raise
:class:`gzmp.errors.ConfigError` naming the file, the table and the key; a generator mass that
differs from the robot's is a :class:`gzmp.errors.ConfigWarning`.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pathlib
import re
import sys
import types
import typing
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from gzmp import robots
from gzmp._gzmp import defaults
from gzmp.errors import ConfigError, ConfigWarning, InvalidArgumentError, InvalidModelError
from gzmp.footsteps import FootstepPlan
from gzmp.robots import RobotConfig

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "Config",
    "DisturbanceConfig",
    "GeneratorConfig",
    "PushConfig",
    "RobotConfig",
    "WalkConfig",
    "from_dict",
    "load",
    "resolve_key",
]

GENERATOR_MODELS = ("table_cart", "general")
_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}")  # names output files
FEEDBACK_MODES = ("off", "raw", "filtered")
FOOT_CONTACTS = ("sole", "urdf")
COLLISIONS = ("none", "all")
EFFORT_LIMITS = ("clamp", "error", "ignore")


_DEFAULTS = defaults()
_GENERATOR, _WALK = _DEFAULTS["generator"], _DEFAULTS["walk"]
"""gzmp's defaults, owned once in Rust (``gzmp.defaults()``): the schema below reads them."""


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise InvalidArgumentError(f"{key} {message}")


@dataclass(frozen=True)
class GeneratorConfig:
    """``[generator]``: the pattern generator (:class:`gzmp.Generator`). ``com_height``,
    ``mass`` and ``gravity`` left unset (None) are the robot's (:meth:`resolved`)."""

    model: str = _GENERATOR["model"]  # "table_cart" or "general"
    dt: float = _GENERATOR["dt"]  # [s] sampling period
    com_height: float | None = None  # [m] constant COM height z_c (default: the robot's)
    mass: float | None = None  # [kg] (default: the robot's; another value is a warning)
    gravity: float | None = None  # [m/s²] (default: the robot's; walks require it)
    q_e: float = _GENERATOR["q_e"]  # weight of the ZMP error sum
    r: float = _GENERATOR["r"]  # weight of the inputs
    lambda_h: float = _GENERATOR["lambda_h"]  # weight of the HAM (general model)
    preview_time: float = _GENERATOR["preview_time"]  # [s] preview; inf: to the plan's end

    def __post_init__(self) -> None:
        _require(
            self.model in GENERATOR_MODELS,
            "model",
            f"must be one of {', '.join(map(repr, GENERATOR_MODELS))}, got {self.model!r}",
        )
        for key in ("dt", "com_height", "mass", "gravity", "q_e", "r", "preview_time"):
            value = getattr(self, key)
            _require(value is None or value > 0.0, key, f"must be positive, got {value}")
        _require(self.lambda_h >= 0.0, "lambda_h", f"must be >= 0, got {self.lambda_h}")
        _require(
            self.preview_time >= self.dt,
            "preview_time",
            f"must be at least one period dt = {self.dt} s, got {self.preview_time}",
        )

    @property
    def preview_steps(self) -> int | None:
        """Preview samples N_L = round(preview_time / dt); None (infinite) for inf."""
        if math.isinf(self.preview_time):
            return None
        return round(self.preview_time / self.dt)

    def resolved(self, robot: Any) -> GeneratorConfig:
        """Unset values from ``robot`` (a :class:`gzmp.Robot`); a ``mass`` that differs from
        the robot's is kept with a :class:`~gzmp.errors.ConfigWarning`."""
        if self.mass is not None and not math.isclose(self.mass, robot.mass, rel_tol=1e-9):
            warnings.warn(
                f"[generator] mass = {self.mass} kg differs from the mass of the robot "
                f"{robot.name!r} ({robot.mass:.6g} kg): the pattern is generated for "
                f"{self.mass} kg",
                ConfigWarning,
                stacklevel=3,
            )
        return dataclasses.replace(
            self,
            com_height=robot.com_height if self.com_height is None else self.com_height,
            mass=robot.mass if self.mass is None else self.mass,
            gravity=robot.gravity if self.gravity is None else self.gravity,
        )

    def build(self) -> Any:
        """A :class:`gzmp.Generator` with these settings (resolved: every value set)."""
        from gzmp._gzmp import Generator

        unset = [k for k in ("com_height", "mass", "gravity") if getattr(self, k) is None]
        if unset:
            raise InvalidArgumentError(
                f"{', '.join(unset)} unset: resolve the generator against a robot "
                f"(GeneratorConfig.resolved(robot), as a Config does) or give them"
            )
        return Generator(
            self.model,
            dt=self.dt,
            com_height=self.com_height,
            mass=self.mass,
            gravity=self.gravity,
            q_e=self.q_e,
            r=self.r,
            lambda_h=self.lambda_h,
            preview_steps=self.preview_steps,
        )


@dataclass(frozen=True)
class PushConfig:
    """``[walk.push]``: a constant horizontal push at the pelvis."""

    force: float = 0.0  # [N] magnitude (0: no push)
    angle: float = 0.0  # [rad] direction in the ground plane: 0 forward (+x), π/2 left (+y)
    start: float = 2.5  # [s]
    end: float = 2.8  # [s]

    def __post_init__(self) -> None:
        _require(
            self.force >= 0.0,
            "force",
            f"must be >= 0 (use angle for the direction), got {self.force}",
        )
        _require(self.start >= 0.0, "start", f"must be >= 0, got {self.start}")
        _require(
            self.end > self.start, "end", f"must be after start = {self.start}, got {self.end}"
        )


@dataclass(frozen=True)
class DisturbanceConfig:
    """``[walk.disturbance]``: the paper's footnote-4 random force at the pelvis."""

    amplitude: float = 0.0  # [N] per axis (0: none)
    period: float = 0.005  # [s] resampling period
    probability: float = 0.5  # of a nonzero force in each period
    seed: int = 0

    def __post_init__(self) -> None:
        _require(self.amplitude >= 0.0, "amplitude", f"must be >= 0, got {self.amplitude}")
        _require(self.period > 0.0, "period", f"must be positive, got {self.period}")
        _require(
            0.0 <= self.probability <= 1.0,
            "probability",
            f"must lie in [0, 1], got {self.probability}",
        )
        _require(self.seed >= 0, "seed", f"must be >= 0, got {self.seed}")


@dataclass(frozen=True)
class WalkConfig:
    """``[walk]``: the closed loop generator → pattern controller → rapier simulator."""

    predicted: bool = _WALK["predicted"]  # preview the legs' predicted momentum (known offset)
    track_ham: bool = True  # HAM task on (needs the general model or the prediction)
    feedback: str = _WALK["feedback"]  # measured-ZMP feedback: "off", "raw" or "filtered"
    cutoff: float = _WALK["cutoff"]  # [Hz] low-pass of the "filtered" feedback
    single_support_only: bool = _WALK["single_support_only"]  # "filtered": single support only
    sim_dt: float = _WALK["sim_dt"]  # [s] simulator and controller period
    sim_iterations: int = _WALK["sim_iterations"]  # rapier solver iterations
    push: PushConfig = field(default_factory=PushConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    outside_support_limit: float = _WALK["outside_support_limit"]  # [s] ZMP off the support: fall
    foot_contact: str = "sole"  # "sole": boxes of the robot's sole size; "urdf": its foot shapes
    collisions: str = _WALK["collisions"]  # the rest of the robot vs the ground: "none", "all"
    effort_limit: str = _WALK["effort_limit"]  # torque beyond the effort: clamp, error, ignore
    stepping: bool = False  # adapt the next step (place, time) to the measured DCM after a push
    # overrides of gzmp.defaults()["stepping"] (dead_band, threshold, min_swing, rebase, ...)
    stepping_settings: dict[str, Any] = field(default_factory=dict)
    prediction_passes: int = _WALK["prediction_passes"]  # most predictions of the fixed point
    prediction_tolerance: float = _WALK["prediction_tolerance"]  # [m] it settles below this
    prediction_lead_in: float = _WALK["prediction_lead_in"]  # [s] a replan's on the path walked
    prediction_blend: float = _WALK["prediction_blend"]  # [s] a replan's momentum blended in
    # threads of the prediction's passes after the first (0: one per core; the same result)
    prediction_threads: int = _WALK["prediction_threads"]
    initial_penetration: float = _WALK["initial_penetration"]  # [m] soles sunk at the start
    fall_height_ratio: float = _WALK["fall_height_ratio"]  # fell: COM below this × com_height
    fall_tilt: float = _WALK["fall_tilt"]  # [rad] fell: the base tilted further

    def __post_init__(self) -> None:
        _require(
            self.foot_contact in FOOT_CONTACTS,
            "foot_contact",
            f"must be one of {', '.join(map(repr, FOOT_CONTACTS))}, got {self.foot_contact!r}",
        )
        _require(
            self.effort_limit in EFFORT_LIMITS,
            "effort_limit",
            f"must be one of {', '.join(map(repr, EFFORT_LIMITS))}, got {self.effort_limit!r}",
        )
        _require(
            self.collisions in COLLISIONS,
            "collisions",
            f"must be one of {', '.join(map(repr, COLLISIONS))}, got {self.collisions!r}",
        )
        _require(
            self.outside_support_limit > 0.0,
            "outside_support_limit",
            f"must be positive [s], got {self.outside_support_limit}",
        )
        _require(
            self.feedback in FEEDBACK_MODES,
            "feedback",
            f"must be one of {', '.join(map(repr, FEEDBACK_MODES))}, got {self.feedback!r}",
        )
        _require(self.cutoff > 0.0, "cutoff", f"must be positive, got {self.cutoff}")

        _require(self.sim_dt > 0.0, "sim_dt", f"must be positive, got {self.sim_dt}")
        _require(
            self.sim_iterations >= 1, "sim_iterations", f"must be >= 1, got {self.sim_iterations}"
        )
        _require(
            self.prediction_passes >= 1,
            "prediction_passes",
            f"must be >= 1, got {self.prediction_passes}",
        )
        _require(
            self.prediction_tolerance > 0.0,
            "prediction_tolerance",
            f"must be positive [m], got {self.prediction_tolerance}",
        )
        _require(
            isinstance(self.prediction_threads, int) and self.prediction_threads >= 0,
            "prediction_threads",
            f"must be an integer >= 0 (0: one per core), got {self.prediction_threads!r}",
        )
        for key in ("prediction_lead_in", "prediction_blend", "initial_penetration"):
            value = getattr(self, key)
            _require(value >= 0.0, key, f"must be >= 0, got {value}")
        for key in ("fall_height_ratio", "fall_tilt"):
            value = getattr(self, key)
            _require(value > 0.0, key, f"must be positive, got {value}")

    def walker_settings(self) -> dict[str, Any]:
        """The settings of :class:`gzmp.Walker` (``defaults()["walk"]``'s walker keys)."""
        return {
            "predicted": self.predicted,
            "feedback": self.feedback,
            "cutoff": self.cutoff,
            "single_support_only": self.single_support_only,
            "prediction_passes": self.prediction_passes,
            "prediction_tolerance": self.prediction_tolerance,
            "prediction_lead_in": self.prediction_lead_in,
            "prediction_blend": self.prediction_blend,
            "prediction_threads": self.prediction_threads,
            "initial_penetration": self.initial_penetration,
            "fall_height_ratio": self.fall_height_ratio,
            "fall_tilt": self.fall_tilt,
            # a walk that steps away from its plan falls when a link other than the feet
            # touches the ground; one that follows it when its ZMP leaves the planned support
            "outside_support_limit": None if self.stepping else self.outside_support_limit,
            "fall_links": self.stepping,
        }


@dataclass(frozen=True)
class Config:
    """A whole configuration — the robot, the plan, the generator, the closed loop and
    controller overrides — and the one description of a walk: ``gzmp plan``, ``gzmp simulate``,
    the experiments of ``gzmp reproduce``, sweeps and tuning all run a Config. Unset
    robot-dependent values are resolved against the robot on construction."""

    name: str = "walk"
    robot: RobotConfig = field(default_factory=RobotConfig)
    plan: FootstepPlan | None = None  # None: the robot's default walk
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    walk: WalkConfig = field(default_factory=WalkConfig)
    controller: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<defaults>"  # the file (or "<dict>") it was read from

    def __post_init__(self) -> None:
        base_dir = pathlib.Path(self.source).parent if _is_file(self.source) else None
        try:
            description = self.robot.resolved(base_dir)
            robot = description.build()
        except (InvalidArgumentError, InvalidModelError) as e:
            raise ConfigError(f"{self.source}: [robot] {e}") from None
        object.__setattr__(self, "robot", description)
        if self.plan is None:
            plan = FootstepPlan.for_robot(robot, robots.plan_defaults(description))
            object.__setattr__(self, "plan", plan)
        object.__setattr__(self, "generator", self.generator.resolved(robot))
        object.__setattr__(self, "controller", dict(self.controller))
        try:
            self.planned()
        except InvalidArgumentError as e:
            raise ConfigError(f"{self.source}: [plan] {e}") from None

    def built_robot(self) -> Any:
        """The :class:`gzmp.Robot` walked (cached)."""
        return self.robot.build()

    def step_limits(self) -> Any:
        """The robot's step limits, resolved (:class:`gzmp.robots.StepLimits`)."""
        return self.robot.step_limits.resolved(self.built_robot())

    def planned(self) -> Any:
        """The plan the walk follows, a :class:`gzmp.Plan` (cached): :attr:`plan`'s footholds
        (:meth:`gzmp.FootstepPlan.plan`), or with ``[plan] target`` the footsteps planned to it
        within the robot's step limits."""
        if self.plan.target is None:
            return self.plan.plan()
        cached = self.__dict__.get("_planned")
        if cached is None:
            from gzmp.planning import plan_to_target

            cached = plan_to_target(self.plan.parametric, self.plan.target, self.step_limits())
            object.__setattr__(self, "_planned", cached)
        return cached

    def experiment(self) -> Config:
        """This configuration, checked as a closed-loop walk (what one field alone cannot
        check: the HAM target, the robot's gravity); raises :class:`ConfigError` naming the
        file."""
        g, w = self.generator, self.walk
        robot = self.built_robot()
        if g.gravity is not None and not math.isclose(g.gravity, robot.gravity):
            raise ConfigError(
                f"{self.source}: [generator] gravity: the simulated robot falls at "
                f"{robot.gravity} m/s², got {g.gravity}"
            )
        if w.track_ham and g.model != "general" and not w.predicted:
            raise ConfigError(
                f"{self.source}: track_ham needs a HAM target: the general generator or the "
                f"predicted momentum"
            )
        return self

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A copy with ``overrides`` ({dotted key or unique field name: value}, see
        :func:`resolve_key`) applied and validated like a file."""
        data = self.to_dict()
        for key, value in overrides.items():
            set_dotted(data, resolve_key(key), value)
        return from_dict(data, source=self.source)

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain data (JSON-ready), the inverse of :func:`from_dict`."""
        out = {
            "name": self.name,
            "robot": self.robot.to_dict(),
            "plan": dataclasses.asdict(self.plan) if self.plan is not None else {},
            "generator": dataclasses.asdict(self.generator),
            "walk": dataclasses.asdict(self.walk),
            "controller": dict(self.controller),
        }
        if out["plan"].get("stride", 0) < 0:  # files give a step length and a direction
            out["plan"]["stride"], out["plan"]["backward"] = -out["plan"]["stride"], True
        if out["plan"].get("target", 0) is None:  # TOML has no null: unset
            del out["plan"]["target"]
        return out


def _is_file(source: str) -> bool:
    return not (source.startswith("<") and source.endswith(">"))


#: Short names of keys whose field name is not unique or not the name users know.
ALIASES = {
    "generator": "generator.model",
    "com_height": "generator.com_height",
    "push": "walk.push.force",
    "push_angle": "walk.push.angle",
    "push_start": "walk.push.start",
    "push_end": "walk.push.end",
    "random_amplitude": "walk.disturbance.amplitude",
    "disturbance_period": "walk.disturbance.period",
    "disturbance_probability": "walk.disturbance.probability",
    "seed": "walk.disturbance.seed",
    "footsteps": "plan",
}


def _leaves(cls: type[Any], prefix: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        kind = hints[f.name]
        if dataclasses.is_dataclass(kind):
            for leaf, paths in _leaves(kind, f"{prefix}{f.name}.").items():
                out.setdefault(leaf, []).extend(paths)
        else:
            out.setdefault(f.name, []).append(f"{prefix}{f.name}")
    return out


def resolve_key(key: str) -> str:
    """The dotted path of a configuration key: a dotted path as given (``walk.push.force``), an
    alias of :data:`ALIASES` (``push``), or a field name found in one table only
    (``n_steps`` → ``plan.n_steps``). Unknown or ambiguous names raise
    :class:`InvalidArgumentError`."""
    if "." in key or key in ("name", "controller", "plan", "robot"):
        return key
    if key in ALIASES:
        return ALIASES[key]
    found: list[str] = []
    for table, cls in _TABLES.items():
        found += _leaves(cls, f"{table}.").get(key, [])
    if len(found) == 1:
        return found[0]
    if not found:
        raise InvalidArgumentError(
            f"unknown override {key!r}: not a field of {', '.join(_TABLES)} (use a dotted key "
            f"such as 'walk.push.force')"
        )
    raise InvalidArgumentError(f"override {key!r} is ambiguous: {', '.join(found)}")


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """``data[a][b][c] = value`` for ``dotted = "a.b.c"`` (tables made as needed); a whole
    :class:`FootstepPlan` for ``plan`` becomes its fields."""
    if dotted == "plan" and isinstance(value, FootstepPlan):
        value = dataclasses.asdict(value)
        if value["stride"] < 0:
            value["stride"], value["backward"] = -value["stride"], True
        if value.get("target", 0) is None:
            del value["target"]
    keys = dotted.split(".")
    node = data
    for key in keys[:-1]:
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise InvalidArgumentError(f"override {dotted!r}: {key!r} is not a table")
        node = child
    node[keys[-1]] = value


# ---------------------------------------------------------------------- reading


def read_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The tables of a TOML file; a missing, unreadable or malformed file is a
    :class:`ConfigError` naming it."""
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such configuration file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot read: {e}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None


def load(path: str | os.PathLike[str]) -> Config:
    """Reads a TOML configuration file; raises :class:`ConfigError` naming the file and key."""
    return from_dict(read_toml(path), source=str(path))


def from_dict(data: Mapping[str, Any], *, source: str = "<dict>") -> Config:
    """A :class:`Config` from a mapping shaped like the TOML file (missing keys: defaults)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: a configuration is a table, got {type(data).__name__}")
    refuse_unknown(data, set(_TABLES) | {"name", "controller"}, source, "top level")
    name = data.get("name", "walk")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"{source}: name: expected a file-name-safe label (letters, digits, '_', '-', '.', "
            f"not starting with '.'), got {name!r}"
        )
    robot = _build(RobotConfig, _table(data, "robot", source), source, "robot")
    base_dir = pathlib.Path(source).parent if _is_file(source) else None
    try:
        robot = robot.resolved(base_dir)
        built = robot.build()
    except (InvalidArgumentError, InvalidModelError) as e:
        raise ConfigError(f"{source}: [robot] {e}") from None
    plan_data = dict(_table(data, "plan", source))
    backward = plan_data.pop("backward", False)
    if not isinstance(backward, bool):
        raise ConfigError(f"{source}: [plan] backward: expected true or false, got {backward!r}")
    stride = plan_data.get("stride")
    if isinstance(stride, int | float) and not isinstance(stride, bool) and stride < 0:
        raise ConfigError(
            f"{source}: [plan] stride: must be >= 0 (a step length [m]; set backward = true to "
            f"walk backwards), got {stride}"
        )
    values = _values(FootstepPlan, plan_data, source, "plan")
    try:
        plan = FootstepPlan.for_robot(built, robots.plan_defaults(robot, given=values), **values)
    except InvalidArgumentError as e:
        raise ConfigError(f"{source}: [plan] {e}") from None
    if backward:
        plan = dataclasses.replace(plan, stride=-plan.stride)
    return Config(
        name=name,
        robot=robot,
        plan=plan,
        generator=_build(GeneratorConfig, _table(data, "generator", source), source, "generator"),
        walk=_build(WalkConfig, _table(data, "walk", source), source, "walk"),
        controller=_controller(_table(data, "controller", source), source),
        source=source,
    )


def _table(data: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: [{key}] must be a table, got {type(value).__name__}")
    return value


def refuse_unknown(data: Mapping[str, Any], known: set[str], source: str, where: str) -> None:
    unknown = sorted(set(data) - known)
    if unknown:
        place = "top level" if where == "top level" else f"[{where}]"
        raise ConfigError(
            f"{source}: {place}: unknown key {unknown[0]!r}; known: {', '.join(sorted(known))}"
        )


def _values(cls: type[Any], data: Mapping[str, Any], source: str, section: str) -> dict[str, Any]:
    """``data`` with every key and value type checked against ``cls``'s fields."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: hints[f.name] for f in dataclasses.fields(cls)}
    extra = {"plan": {"backward"}}.get(section, set())
    refuse_unknown(data, set(fields) | extra, source, section)
    values: dict[str, Any] = {}
    for key, value in data.items():
        kind = fields[key]
        if dataclasses.is_dataclass(kind):
            if not isinstance(value, Mapping):
                raise ConfigError(
                    f"{source}: [{section}] {key}: expected a table such as "
                    f"{key} = {{ ... }}, got {value!r}"
                )
            values[key] = _build(kind, value, source, f"{section}.{key}")
        else:
            values[key] = _checked(kind, value, source, section, key)
    return values


def _build(cls: type[Any], data: Mapping[str, Any], source: str, section: str) -> Any:
    """``cls(**data)`` with every key and value type checked against ``cls``'s fields."""
    values = _values(cls, data, source, section)
    try:
        return cls(**values)
    except InvalidArgumentError as e:
        raise ConfigError(f"{source}: [{section}] {e}") from None


_UNBOUNDED = {("generator", "preview_time")}  # keys that may be inf (preview to the end)


def _checked(kind: Any, value: Any, source: str, section: str, key: str) -> Any:
    """``value`` if it has the TOML type that field type ``kind`` asks for."""
    where = f"{source}: [{section}] {key}"
    if typing.get_origin(kind) in (typing.Union, types.UnionType):
        kind = next(k for k in typing.get_args(kind) if k is not type(None))
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
    elif kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
    elif kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value) and not (value == math.inf and (section, key) in _UNBOUNDED):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        value = float(value)
    elif kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
    elif typing.get_origin(kind) is tuple:
        item = typing.get_args(kind)[0]
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        value = tuple(
            _checked(item, x, source, section, f"{key}[{i}]") for i, x in enumerate(value)
        )
    elif typing.get_origin(kind) in (Mapping, dict):
        item = typing.get_args(kind)[1]
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a table {{ name = value, ... }}, got {value!r}")
        value = {k: _checked(item, v, source, section, f"{key}.{k}") for k, v in value.items()}
    return value


def _controller(data: Mapping[str, Any], source: str) -> dict[str, Any]:
    """Overrides of :func:`gzmp.controller_defaults`, checked against its keys and types."""
    from gzmp._gzmp import controller_defaults

    defaults = controller_defaults()
    refuse_unknown(data, set(defaults), source, "controller")
    out: dict[str, Any] = {}
    for key, value in data.items():
        default = defaults[key]
        where = f"{source}: [controller] {key}"
        if isinstance(default, list | tuple):
            ok = (
                isinstance(value, list)
                and len(value) == len(default)
                and all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)
            )
            if not ok:
                raise ConfigError(
                    f"{where}: expected {len(default)} numbers [kp, kv, ki], got {value!r}"
                )
            out[key] = [float(x) for x in value]
        else:
            out[key] = _checked(type(default), value, source, "controller", key)
    return out


_TABLES: dict[str, type[Any]] = {
    "robot": RobotConfig,
    "plan": FootstepPlan,
    "generator": GeneratorConfig,
    "walk": WalkConfig,
}
"""The tables of a configuration and their schemas (``[controller]`` is checked against
:func:`gzmp.controller_defaults`)."""
