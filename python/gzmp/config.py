"""Configuration files: one TOML schema for ``gzmp plan``, ``gzmp simulate`` and Python.

A file has up to four tables, every key optional (defaults: the paper's walk at biped12's
reachable COM height, the general generator with the legs' momentum predicted)::

    name = "my_walk"                 # a label for outputs

    [plan]                           # gzmp.FootstepPlan's fields
    n_steps = 9
    stride = 0.15                    # [m] >= 0; set backward = true to walk backwards
    turn = 0.0                       # [rad] heading change per step

    [generator]                      # the pattern generator
    model = "general"                # or "table_cart"
    dt = 0.005                       # [s]
    com_height = 0.27                # [m]
    lambda_h = 10.0

    [walk]                           # the closed loop (gzmp simulate)
    predicted = true                 # preview the legs' predicted momentum
    track_ham = true
    feedback = "off"                 # "off", "raw" (the paper) or "filtered"
    push = { force = 5.0, angle = 0.0, start = 2.5, end = 2.8 }
    disturbance = { amplitude = 8.0, period = 0.005, probability = 0.5, seed = 0 }

    [controller]                     # overrides of gzmp.controller_defaults()
    com_weight = 10.0

:func:`load` reads a file, :func:`from_dict` a mapping; both return a frozen :class:`Config`.
Unknown keys, values of the wrong type and values out of range raise
:class:`gzmp.errors.ConfigError` naming the file, the table and the key.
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
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from gzmp.errors import ConfigError, InvalidArgumentError
from gzmp.footsteps import FootstepPlan

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "Config",
    "DisturbanceConfig",
    "GeneratorConfig",
    "PushConfig",
    "WalkConfig",
    "from_dict",
    "load",
]

GENERATOR_MODELS = ("table_cart", "general")
_NAME = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}")  # names output files
FEEDBACK_MODES = ("off", "raw", "filtered")


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise InvalidArgumentError(f"{key} {message}")


@dataclass(frozen=True)
class GeneratorConfig:
    """``[generator]``: the pattern generator (:class:`gzmp.Generator`)."""

    model: str = "general"  # "table_cart" or "general"
    dt: float = 0.005  # [s] sampling period
    com_height: float = 0.27  # [m] constant COM height z_c
    mass: float = 16.424  # [kg] (biped12's; `simulate` requires the robot's)
    gravity: float = 9.81  # [m/s²]
    q_e: float = 1.0  # weight of the ZMP error sum
    r: float = 1e-6  # weight of the inputs
    lambda_h: float = 10.0  # weight of the HAM (general model)
    preview_time: float = 2.0  # [s] preview horizon; inf: to the end of the plan (N_L → ∞)

    def __post_init__(self) -> None:
        _require(
            self.model in GENERATOR_MODELS,
            "model",
            f"must be one of {', '.join(map(repr, GENERATOR_MODELS))}, got {self.model!r}",
        )
        for key in ("dt", "com_height", "mass", "gravity", "q_e", "r", "preview_time"):
            _require(getattr(self, key) > 0.0, key, f"must be positive, got {getattr(self, key)}")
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

    def build(self) -> Any:
        """A :class:`gzmp.Generator` with these settings."""
        from gzmp._gzmp import Generator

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

    predicted: bool = True  # preview the legs' predicted momentum as the known ZMP offset
    track_ham: bool = True  # HAM task on (needs the general model or the prediction)
    feedback: str = "off"  # measured-ZMP feedback: "off", "raw" (the paper) or "filtered"
    cutoff: float = 20.0  # [Hz] low-pass of the "filtered" feedback
    single_support_only: bool = True  # "filtered": feed back in single support only
    sim_dt: float = 1e-3  # [s] simulator and controller period
    sim_iterations: int = 1  # rapier solver iterations
    push: PushConfig = field(default_factory=PushConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)

    def __post_init__(self) -> None:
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


@dataclass(frozen=True)
class Config:
    """A whole configuration: the plan, the generator, the closed loop and controller overrides."""

    name: str = "walk"
    plan: FootstepPlan = field(default_factory=FootstepPlan)
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)
    walk: WalkConfig = field(default_factory=WalkConfig)
    controller: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<defaults>"  # the file (or "<dict>") it was read from

    def experiment(self) -> Any:
        """The closed-loop walk as a :class:`gzmp.walking.WalkExperiment`."""
        from gzmp.walking import WalkExperiment, validate_experiment

        g, w = self.generator, self.walk
        if g.gravity != 9.81:
            raise ConfigError(
                f"{self.source}: [generator] gravity: the simulated biped uses 9.81 m/s², "
                f"got {g.gravity}"
            )
        try:
            exp = WalkExperiment(
                name=self.name,
                generator=g.model,
                predicted=w.predicted,
                track_ham=w.track_ham,
                feedback=w.feedback,
                cutoff=w.cutoff,
                single_support_only=w.single_support_only,
                push=w.push.force,
                push_angle=w.push.angle,
                push_start=w.push.start,
                push_end=w.push.end,
                random_amplitude=w.disturbance.amplitude,
                disturbance_period=w.disturbance.period,
                disturbance_probability=w.disturbance.probability,
                seed=w.disturbance.seed,
                n_steps=self.plan.n_steps,
                com_height=g.com_height,
                dt=g.dt,
                q_e=g.q_e,
                r=g.r,
                lambda_h=g.lambda_h,
                preview_time=g.preview_time,
                sim_dt=w.sim_dt,
                sim_iterations=w.sim_iterations,
                controller=dict(self.controller),
                footsteps=self.plan,
                mass=g.mass,
            )
            validate_experiment(exp)
            return exp
        except InvalidArgumentError as e:
            raise ConfigError(f"{self.source}: {e}") from None

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain data (JSON-ready), the inverse of :func:`from_dict`."""
        out = dataclasses.asdict(self)
        out.pop("source")
        out["controller"] = dict(self.controller)
        if out["plan"]["stride"] < 0:  # files give a step length and a direction
            out["plan"]["stride"], out["plan"]["backward"] = -out["plan"]["stride"], True
        return out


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
    top = {"name", "plan", "generator", "walk", "controller"}
    refuse_unknown(data, top, source, "top level")
    name = data.get("name", "walk")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"{source}: name: expected a file-name-safe label (letters, digits, '_', '-', '.', "
            f"not starting with '.'), got {name!r}"
        )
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
    plan = _build(FootstepPlan, plan_data, source, "plan")
    if backward:
        plan = dataclasses.replace(plan, stride=-plan.stride)
    return Config(
        name=name,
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


def _build(cls: type[Any], data: Mapping[str, Any], source: str, section: str) -> Any:
    """``cls(**data)`` with every key and value type checked against ``cls``'s fields."""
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
