"""Robots as data: the ``[robot]`` table of a configuration (:class:`RobotConfig`), the
robots packaged with gzmp (``gzmp/robots/NAME/robot.toml`` beside their URDF) and loading
either into a :class:`gzmp.Robot`.

A description names what a walk needs beyond the URDF::

    [robot]
    urdf = "path/to/talos_reduced.urdf"   # or a packaged name ("biped12"), or package://…
    package_dirs = ["path/to/share"]      # where package:// files resolve (optional)
    left_foot = "left_sole_link"          # the link or frame of each sole (z up, x forward)
    right_foot = "right_sole_link"
    sole_offset = [0.0, 0.0, 0.0]         # sole centre in that frame [m] (optional)
    sole_size = [0.21, 0.13]              # length, width [m]
    sole_forward = "x"                    # the soles' forward axis: "x", "-x", "y", "-y" (optional)
    base = "base_link"                    # floating-base link (optional: the URDF root)
    srdf = "path/to/talos.srdf"           # reference configurations (optional: found, see below)
    reference = "half_sitting"            # the SRDF's configuration used as the posture
    posture = { arm_left_4_joint = -0.6 } # joint values [rad] (optional, over the reference)
    locked_joints = []                    # joints held at their posture value (optional)
    com_height = 0.85                     # walking COM height [m] (optional: the posture's)
    armature = 0.1                        # rotor inertia of every joint [kg·m²] (optional, 0)
    joint_armature = { head_1_joint = 0.01 }  # per joint (optional)
    # how far one step may go (optional; unset keys are derived from the leg length)
    step_limits = { forward = 0.3, backward = 0.2, outward = 0.35, inward = 0.16, turn = 0.4 }

Defaults follow from the robot (:class:`gzmp.Robot` derives them): the posture from the SRDF's
``reference`` configuration (:func:`find_srdf` looks for the SRDF the way robot packages lay
them out: ``../srdf/`` beside ``urdf/`` or ``robots/``, named after the URDF's stem, the robot's
name or the stem's leading words — ``talos_reduced.urdf`` → ``talos.srdf``; ``srdf = ""``
looks for none), the SRDF's rotor parameters as armature; with no posture at all the legs are
crouched; the walking frame from the soles (``sole_forward`` for soles whose x axis does not
point forward); the plan's stride, step width and swing height checked against the legs
(:func:`plan_defaults`, ``Robot.default_gait``).

A packaged robot's ``robot.toml`` holds this table and a ``[plan]`` table of defaults for its
walks; keys given in a configuration override it (``urdf = "biped12"`` plus ``sole_size = …``).
``package://NAME/…`` paths resolve through ``package_dirs``, ``ROS_PACKAGE_PATH`` and, when it is
installed, PyPI's ``example-robot-data`` (``gzmp[robots]``), as Pinocchio's ``package_dirs`` do.

>>> from gzmp import robots
>>> robots.names()
['biped12']
>>> robots.load("biped12").mass  # doctest: +ELLIPSIS
16.42...
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import pathlib
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from typing import TYPE_CHECKING, Any

from gzmp.errors import InvalidArgumentError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

if TYPE_CHECKING:
    from gzmp._gzmp import Model, Robot

__all__ = [
    "SOLE_FORWARD",
    "RobotConfig",
    "StepLimits",
    "biped12",
    "example_robot_data",
    "find_srdf",
    "folder",
    "load",
    "names",
    "package_dirs",
    "packaged",
    "plan_defaults",
    "resolve_path",
    "urdf_path",
]

DESCRIPTION = "robot.toml"
"""File name of a packaged robot's description."""

PAPER_ROBOT = "biped12"
"""The robot of Park & Youm's experiments: what a plan or a configuration without a robot
describes."""


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise InvalidArgumentError(f"{key} {message}")


SOLE_FORWARD = {"x": 0.0, "-x": math.pi, "y": math.pi / 2, "-y": -math.pi / 2}
"""``[robot] sole_forward``: the soles' forward axis in their frames, as the angle about their z
axis from x [rad]."""

STEP_SHAPES = ("box", "ellipse")
FORWARD_PER_LEG = 0.4
"""Default longest forward step of a robot without ``step_limits``, per leg length."""
BACKWARD_PER_LEG = 0.25
"""Default longest backward step, per leg length."""
LATERAL_PER_LEG = 0.15
"""Default widening of the stance beyond its nominal width in one step, per leg length."""
INWARD_PER_FOOT_WIDTH = 1.1
"""Default least distance between the sole centres, per sole width (the feet never touch)."""
TURN_PER_STEP = 0.4
"""Default largest heading change of one step [rad]."""


@dataclass(frozen=True)
class StepLimits:
    """``[robot] step_limits``: the region one step may reach, in the frame of the stance foot
    (x forward, y towards the swinging foot's side): ``-backward <= dx <= forward``,
    ``inward <= dy <= outward`` (the distance between the sole centres, side to side) and
    ``|d yaw| <= turn``. ``shape = "ellipse"`` (the default) also cuts the corners: the step
    lies in the ellipsoid through those extremes centred on (0, ``width``, 0), so a long step
    cannot also be a wide or a turning one. Unset values (None) are derived from the robot
    (:meth:`resolved`): forward 0.4, backward 0.25 and widening 0.15 leg lengths, inward 1.1
    sole widths, turn 0.4 rad, width the posture's step width."""

    forward: float | None = None  # [m] longest step forward (sole centre to sole centre)
    backward: float | None = None  # [m] longest step backward
    outward: float | None = None  # [m] widest stance (lateral distance of the sole centres)
    inward: float | None = None  # [m] narrowest stance
    turn: float | None = None  # [rad] largest heading change per step
    width: float | None = None  # [m] nominal stance width (the ellipse's centre)
    shape: str = "ellipse"  # "box" or "ellipse"

    def __post_init__(self) -> None:
        _require(
            self.shape in STEP_SHAPES,
            "step_limits.shape",
            f"must be one of {', '.join(map(repr, STEP_SHAPES))}, got {self.shape!r}",
        )
        for key in ("forward", "backward", "outward", "inward", "turn", "width"):
            value = getattr(self, key)
            if value is None:
                continue
            _require(
                isinstance(value, int | float)
                and not isinstance(value, bool)
                and math.isfinite(value)
                and value > 0,
                f"step_limits.{key}",
                f"must be a positive number, got {value!r}",
            )
            object.__setattr__(self, key, float(value))
        _require(
            self.turn is None or self.turn <= math.pi / 2,
            "step_limits.turn",
            f"must be at most pi/2 rad, got {self.turn}",
        )
        if self.inward is not None and self.outward is not None:
            _require(
                self.inward < self.outward,
                "step_limits.inward",
                f"must be below outward = {self.outward} m, got {self.inward}",
            )
        if None not in (self.inward, self.outward, self.width):
            _require(
                self.inward <= self.width <= self.outward,  # type: ignore[operator]
                "step_limits.width",
                f"must lie in [inward, outward] = [{self.inward}, {self.outward}] m, got "
                f"{self.width}",
            )

    def resolved(self, robot: Any) -> StepLimits:
        """Every value set: unset ones from ``robot`` (a :class:`gzmp.Robot`: its leg length,
        sole width and step width)."""
        leg = robot.leg_length
        sole_width = robot.sole_size[1]
        width = self.width if self.width is not None else robot.step_width
        inward = (
            self.inward
            if self.inward is not None
            else round(min(INWARD_PER_FOOT_WIDTH * sole_width, width), 3)
        )
        outward = (
            self.outward if self.outward is not None else round(width + LATERAL_PER_LEG * leg, 3)
        )
        return StepLimits(
            forward=self.forward if self.forward is not None else round(FORWARD_PER_LEG * leg, 3),
            backward=(
                self.backward if self.backward is not None else round(BACKWARD_PER_LEG * leg, 3)
            ),
            outward=outward,
            inward=inward,
            turn=self.turn if self.turn is not None else TURN_PER_STEP,
            width=min(max(width, inward), outward),
            shape=self.shape,
        )

    def merged(self, other: StepLimits) -> StepLimits:
        """These limits with the values set in ``other`` replacing them."""
        given = {
            f.name: getattr(other, f.name)
            for f in dataclasses.fields(other)
            if getattr(other, f.name) != f.default
        }
        return dataclasses.replace(self, **given)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (unset values left out)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: the robot walked. Unset fields (None) come from the packaged description
    when ``urdf`` names a packaged robot; ``left_foot`` and ``right_foot`` are required
    otherwise (``sole_size`` and ``sole_offset`` left unset are the bottom face of the feet's
    collision geometry)."""

    urdf: str = PAPER_ROBOT  # URDF path, package://… URI, or a packaged robot's name
    package_dirs: tuple[str, ...] = ()  # where package:// paths resolve
    left_foot: str | None = None  # link or frame of the left sole
    right_foot: str | None = None
    sole_offset: tuple[float, ...] | None = None  # [m] (3,) for both soles, or (6,) left+right
    sole_size: tuple[float, ...] | None = None  # [m] (length, width); None: from the geometry
    sole_forward: str = "x"  # the soles' forward axis in their frames: "x", "-x", "y", "-y"
    base: str | None = None  # floating-base link (None: the URDF root)
    srdf: str | None = None  # SRDF file (None: found beside the URDF, find_srdf; "": none)
    reference: str = "half_sitting"  # the SRDF's reference configuration used as the posture
    posture: Mapping[str, float] = field(default_factory=dict)  # [rad] nominal joint values
    locked_joints: tuple[str, ...] = ()  # joints held at their posture value
    com_height: float | None = None  # [m] walking COM height (None: the posture's)
    armature: float | None = None  # [kg·m²] reflected rotor inertia of every joint (None: 0)
    joint_armature: Mapping[str, float] = field(default_factory=dict)  # [kg·m²] per joint
    step_limits: StepLimits = field(default_factory=StepLimits)  # how far one step may go

    def __post_init__(self) -> None:
        if isinstance(self.step_limits, Mapping):
            object.__setattr__(self, "step_limits", StepLimits(**self.step_limits))
        _require(
            isinstance(self.step_limits, StepLimits),
            "step_limits",
            f"must be a table such as {{ forward = 0.3 }}, got {self.step_limits!r}",
        )
        _require(
            isinstance(self.urdf, str) and bool(self.urdf),
            "urdf",
            f"must name a file or a packaged robot, got {self.urdf!r}",
        )
        for key in ("package_dirs", "locked_joints"):
            object.__setattr__(self, key, tuple(str(x) for x in getattr(self, key)))
        _require(
            self.sole_forward in SOLE_FORWARD,
            "sole_forward",
            f"must be one of {', '.join(map(repr, SOLE_FORWARD))} (the soles' forward axis), "
            f"got {self.sole_forward!r}",
        )
        _require(
            self.srdf is None or isinstance(self.srdf, str),
            "srdf",
            f'must be a file name (or "" for none), got {self.srdf!r}',
        )
        _require(
            isinstance(self.reference, str) and bool(self.reference),
            "reference",
            f"must name a reference configuration of the SRDF, got {self.reference!r}",
        )
        if self.sole_size is not None:
            size = tuple(float(x) for x in self.sole_size)
            _require(
                len(size) == 2 and all(math.isfinite(x) and x > 0 for x in size),
                "sole_size",
                f"must be [length, width] > 0 [m], got {list(self.sole_size)}",
            )
            object.__setattr__(self, "sole_size", size)
        if self.sole_offset is not None:
            offset = tuple(float(x) for x in self.sole_offset)
            _require(
                len(offset) in (3, 6) and all(math.isfinite(x) for x in offset),
                "sole_offset",
                f"must be [x, y, z] [m] (both soles) or 6 numbers (left, right), got "
                f"{list(self.sole_offset)}",
            )
            object.__setattr__(self, "sole_offset", offset)
        object.__setattr__(self, "joint_armature", dict(self.joint_armature))
        if self.armature is not None:
            _require(
                math.isfinite(self.armature) and self.armature >= 0,
                "armature",
                f"must be finite and >= 0 [kg·m²], got {self.armature}",
            )
        posture = dict(self.posture)
        for joint, value in posture.items():
            _require(
                isinstance(value, int | float)
                and not isinstance(value, bool)
                and math.isfinite(value),
                f"posture.{joint}",
                f"must be a finite number [rad or m], got {value!r}",
            )
            posture[joint] = float(value)
        object.__setattr__(self, "posture", posture)
        if self.com_height is not None:
            _require(
                self.com_height > 0, "com_height", f"must be positive [m], got {self.com_height}"
            )

    @property
    def packaged_name(self) -> str | None:
        """The packaged robot ``urdf`` names, or None for a file."""
        return self.urdf if self.urdf in names() else None

    def resolved(self, base_dir: str | os.PathLike[str] | None = None) -> RobotConfig:
        """This description with a packaged robot's values filled in and paths made absolute
        (relative ones against ``base_dir``, default the working directory)."""
        here = pathlib.Path(base_dir) if base_dir is not None else pathlib.Path.cwd()
        name = self.packaged_name
        if name is not None:
            base, _ = packaged(name)
            given = {
                f.name: getattr(self, f.name)
                for f in dataclasses.fields(self)
                if f.name not in ("urdf", "step_limits")
                and getattr(self, f.name) != f.default
                and not (f.name in ("posture", "joint_armature") and not getattr(self, f.name))
            }
            limits = base.step_limits.merged(self.step_limits)
            return dataclasses.replace(base, urdf=name, step_limits=limits, **given)
        dirs = tuple(str((here / d).resolve()) for d in self.package_dirs)
        urdf = self.urdf
        if not urdf.startswith("package://"):
            urdf = str((here / urdf).resolve())
        srdf = self.srdf
        if srdf and not srdf.startswith("package://"):
            srdf = str((here / srdf).resolve())
        out = dataclasses.replace(self, urdf=urdf, package_dirs=dirs, srdf=srdf)
        for key in ("left_foot", "right_foot"):
            _require(
                getattr(out, key) is not None,
                key,
                f"is required for a robot of your own (urdf = {self.urdf!r})",
            )
        return out

    def urdf_path(self) -> pathlib.Path:
        """The URDF file (of a resolved description)."""
        name = self.packaged_name
        if name is not None:
            return urdf_path(name)
        return resolve_path(self.urdf, self.package_dirs)

    def srdf_path(self, model: Model | None = None) -> pathlib.Path | None:
        """The SRDF file (of a resolved description): ``srdf`` when given, else the one
        :func:`find_srdf` finds beside the URDF (``model``: the loaded URDF, for its robot
        name), else None."""
        if self.srdf == "":
            return None
        if self.srdf is not None:
            path = resolve_path(self.srdf, self.package_dirs)
            _require(path.is_file(), "srdf", f"no such file {str(path)!r}")
            return path
        return find_srdf(self.urdf_path(), model.name if model is not None else None)

    def build(self, base_dir: str | os.PathLike[str] | None = None) -> Robot:
        """The :class:`gzmp.Robot` (cached per description)."""
        return _build(self.resolved(base_dir))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the TOML table; unset values left out)."""
        out = dataclasses.asdict(self)
        out["posture"] = dict(self.posture)
        out["joint_armature"] = dict(self.joint_armature)
        out["step_limits"] = self.step_limits.to_dict()
        return {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in out.items() if v is not None
        }


def find_srdf(urdf: str | os.PathLike[str], robot_name: str | None = None) -> pathlib.Path | None:
    """The SRDF of a URDF where robot packages keep it: in ``srdf/`` beside the URDF's folder
    (``urdf/``, ``robots/``) or in the URDF's own folder, named after the URDF's stem, the
    robot's name (``<robot name>``), or the stem's leading words (``talos_reduced`` →
    ``talos``); None when there is none."""
    path = pathlib.Path(urdf)
    stem = path.stem
    words = stem.split("_")
    candidates = [stem, robot_name or ""] + [
        "_".join(words[:k]) for k in range(len(words) - 1, 0, -1)
    ]
    for place in (path.parent.parent / "srdf", path.parent):
        for name in candidates:
            srdf = place / f"{name}.srdf"
            if name and srdf.is_file():
                return srdf
    return None


def urdf_path(name: str = PAPER_ROBOT) -> pathlib.Path:
    """The URDF file of packaged robot ``name`` (a real file on disk, also inside a wheel).

    >>> urdf_path("biped12").name
    'biped12.urdf'
    """
    return folder(name) / _packaged_tables(name)["robot"]["urdf"]


def names() -> list[str]:
    """The packaged robots."""
    return _names()


@functools.cache
def _names() -> list[str]:
    root = resources.files(__name__)
    return sorted(
        p.name for p in root.iterdir() if p.is_dir() and p.joinpath(DESCRIPTION).is_file()
    )


def folder(name: str) -> pathlib.Path:
    """The folder of packaged robot ``name`` (a real folder, also inside a wheel)."""
    if name not in names():
        raise InvalidArgumentError(f"no packaged robot {name!r}; packaged: {', '.join(names())}")
    return pathlib.Path(str(resources.files(__name__).joinpath(name)))


@functools.cache
def _packaged_tables(name: str) -> dict[str, Any]:
    return tomllib.loads((folder(name) / DESCRIPTION).read_text(encoding="utf-8"))


def packaged(name: str) -> tuple[RobotConfig, dict[str, Any]]:
    """The description of packaged robot ``name`` (its ``urdf`` the name itself) and its
    ``[plan]`` defaults."""
    tables = _packaged_tables(name)
    robot = {**tables["robot"], "urdf": name}
    return RobotConfig(**robot), dict(tables.get("plan", {}))


def plan_defaults(
    config: RobotConfig | None = None, *, given: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """The ``[plan]`` defaults of a description: its packaged robot's table; for a robot of
    one's own, the stride, step width and swing height of ``Robot.default_gait`` (checked on
    the key poses of a walk at the paper's timing; when none reaches, a
    :class:`~gzmp.errors.ConfigWarning` says which setting to give, and the walk's reach check
    refuses the plan) — unless ``given`` (the plan's own fields) sets all three; of the paper's
    robot without a description."""
    name = PAPER_ROBOT if config is None else config.packaged_name
    if name is not None:
        return dict(packaged(name)[1])
    assert config is not None
    if given is not None and {"stride", "step_width", "swing_height"} <= set(given):
        return {}
    return dict(_gait(config.resolved()))


def _gait(config: RobotConfig) -> dict[str, float]:
    paper = packaged(PAPER_ROBOT)[1]
    robot = config.build()
    key = (id(robot), paper["single_support"], paper["double_support"])
    cached = _GAITS.get(key)
    if cached is None or cached[0] is not robot:
        try:
            gait = robot.default_gait(paper["single_support"], paper["double_support"])
        except InvalidArgumentError as e:
            import warnings

            from gzmp.errors import ConfigWarning

            warnings.warn(
                f"[plan] no default walk of robot {robot.name!r} reaches: {e}; give the "
                f"setting it names (the plan falls back to 0.25 leg-length strides, refused "
                f"when walked)",
                ConfigWarning,
                stacklevel=4,
            )
            gait = {}
        _GAITS[key] = cached = (robot, gait)
    return dict(cached[1])


_GAITS: dict[tuple[int, float, float], tuple[Any, dict[str, float]]] = {}


def example_robot_data() -> pathlib.Path | None:
    """The ``share`` folder of PyPI's ``example-robot-data`` when it is installed (its files are
    ``package://example-robot-data/robots/…``), else None."""
    from importlib import metadata

    try:
        share = metadata.distribution("example-robot-data").locate_file("cmeel.prefix/share")
    except metadata.PackageNotFoundError:
        return None
    path = pathlib.Path(str(share))
    return path if path.is_dir() else None


def package_dirs(extra: tuple[str, ...] | list[str] = ()) -> list[str]:
    """Where ``package://`` paths are looked for: ``extra``, and example-robot-data's share
    folder when installed (the loader adds ``ROS_PACKAGE_PATH``)."""
    dirs = [str(d) for d in extra]
    erd = example_robot_data()
    if erd is not None:
        dirs.append(str(erd))
    return dirs


def resolve_path(path: str, dirs: tuple[str, ...] | list[str] = ()) -> pathlib.Path:
    """A file path, or a ``package://NAME/rest`` URI resolved as the URDF loader resolves
    meshes, through :func:`package_dirs` (``dirs`` first)."""
    from gzmp._gzmp import resolve_path as resolve

    return pathlib.Path(resolve(path, package_dirs(dirs)))


@functools.lru_cache(maxsize=16)
def _load_model(urdf: str, dirs: tuple[str, ...]) -> Model:
    from gzmp._gzmp import Model

    return Model.from_urdf(urdf, package_dirs=package_dirs(dirs))


@functools.lru_cache(maxsize=16)
def _build_cached(key: str) -> Robot:
    import warnings

    from gzmp._gzmp import Robot
    from gzmp.errors import ModelWarning

    data = json.loads(key)
    c = RobotConfig(**data["config"])
    path = c.urdf_path()
    if not path.is_file():
        raise InvalidArgumentError(f"urdf: no such file {str(path)!r}")
    model = _load_model(str(path), c.package_dirs)
    offset: Any = None if c.sole_offset is None else list(c.sole_offset)
    if offset is not None and len(offset) == 6:
        offset = [offset[:3], offset[3:]]
    reference, rotors, notes = _srdf(c, model)
    joint_armature = {**(rotors if c.armature is None else {}), **c.joint_armature}
    robot = Robot(
        model,
        left_foot=c.left_foot,
        right_foot=c.right_foot,
        sole_size=None if c.sole_size is None else list(c.sole_size),
        sole_offset=offset,
        sole_forward=SOLE_FORWARD[c.sole_forward],
        base=c.base,
        reference=reference,
        posture=dict(c.posture),
        locked_joints=list(c.locked_joints),
        com_height=c.com_height,
        armature=c.armature or 0.0,
        joint_armature=joint_armature,
        name=data["name"],
    )
    notes += [n for n in robot.notes if "clamped" in n]
    if notes:
        warnings.warn(f"robot {robot.name!r}: " + "; ".join(notes), ModelWarning, stacklevel=4)
    return robot


def _srdf(c: RobotConfig, model: Model) -> tuple[Any, dict[str, float], list[str]]:
    """The reference configuration and rotor armatures of the description's SRDF (none without
    one), and what its reading tolerated."""
    path = c.srdf_path(model)
    if path is None:
        return None, {}, []
    srdf = _read_srdf(model, str(path))
    configurations = srdf["configurations"]
    notes = [f"{path.name}: {n}" for n in srdf["notes"]]
    if c.reference not in configurations:
        _require(
            c.srdf is None,
            "reference",
            f"{c.reference!r} is not a reference configuration of {str(path)!r} (it has: "
            f"{', '.join(map(repr, configurations)) or 'none'})",
        )
        return None, dict(srdf["armature"]), notes
    return configurations[c.reference], dict(srdf["armature"]), notes


def _read_srdf(model: Model, path: str) -> dict[str, Any]:
    return model.read_srdf(path)


def _build(config: RobotConfig) -> Robot:
    name = config.packaged_name or pathlib.Path(config.urdf).stem
    data = config.to_dict()
    data.pop("step_limits", None)  # the planner's, not the model's
    return _build_cached(json.dumps({"name": name, "config": data}, sort_keys=True))


def load(spec: str | RobotConfig = PAPER_ROBOT, **overrides: Any) -> Robot:
    """A :class:`gzmp.Robot` from a packaged robot's name or a :class:`RobotConfig` (a file's
    ``[robot]`` table: ``gzmp.config.load(path).robot``); ``overrides`` replace fields of the
    description."""
    if isinstance(spec, RobotConfig):
        return dataclasses.replace(spec, **overrides).build()
    if spec not in names():
        raise InvalidArgumentError(
            f"no packaged robot {spec!r} (packaged: {', '.join(names())}); for a file use "
            f"gzmp.config.load(path).robot or RobotConfig(urdf=...)"
        )
    return RobotConfig(urdf=spec, **overrides).build()


def biped12() -> Robot:
    """The paper's 12-dof biped (``docs/biped12.md``) as a :class:`gzmp.Robot`."""
    return load(PAPER_ROBOT)
