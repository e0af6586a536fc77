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
    base = "base_link"                    # floating-base link (optional: the URDF root)
    posture = { arm_left_4_joint = -0.6 } # nominal joint values [rad] (optional, default 0)
    locked_joints = []                    # joints held at their posture value (optional)
    com_height = 0.85                     # walking COM height [m] (optional: the posture's)
    armature = 0.1                        # rotor inertia of every joint [kg·m²] (optional, 0)
    joint_armature = { head_1_joint = 0.01 }  # per joint (optional)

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
    "RobotConfig",
    "biped12",
    "example_robot_data",
    "folder",
    "load",
    "names",
    "package_dirs",
    "packaged",
    "plan_defaults",
    "resolve_path",
]

DESCRIPTION = "robot.toml"
"""File name of a packaged robot's description."""

PAPER_ROBOT = "biped12"
"""The robot of Park & Youm's experiments: what a plan or a configuration without a robot
describes."""


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise InvalidArgumentError(f"{key} {message}")


@dataclass(frozen=True)
class RobotConfig:
    """``[robot]``: the robot walked. Unset fields (None) come from the packaged description
    when ``urdf`` names a packaged robot; ``left_foot``, ``right_foot`` and ``sole_size`` are
    required otherwise."""

    urdf: str = PAPER_ROBOT  # URDF path, package://… URI, or a packaged robot's name
    package_dirs: tuple[str, ...] = ()  # where package:// paths resolve
    left_foot: str | None = None  # link or frame of the left sole
    right_foot: str | None = None
    sole_offset: tuple[float, ...] | None = None  # [m] (3,) for both soles, or (6,) left+right
    sole_size: tuple[float, ...] | None = None  # [m] (length, width)
    base: str | None = None  # floating-base link (None: the URDF root)
    posture: Mapping[str, float] = field(default_factory=dict)  # [rad] nominal joint values
    locked_joints: tuple[str, ...] = ()  # joints held at their posture value
    com_height: float | None = None  # [m] walking COM height (None: the posture's)
    armature: float | None = None  # [kg·m²] reflected rotor inertia of every joint (None: 0)
    joint_armature: Mapping[str, float] = field(default_factory=dict)  # [kg·m²] per joint

    def __post_init__(self) -> None:
        _require(
            isinstance(self.urdf, str) and bool(self.urdf),
            "urdf",
            f"must name a file or a packaged robot, got {self.urdf!r}",
        )
        for key in ("package_dirs", "locked_joints"):
            object.__setattr__(self, key, tuple(str(x) for x in getattr(self, key)))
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
                if f.name != "urdf"
                and getattr(self, f.name) != f.default
                and not (f.name in ("posture", "joint_armature") and not getattr(self, f.name))
            }
            return dataclasses.replace(base, urdf=name, **given)
        dirs = tuple(str((here / d).resolve()) for d in self.package_dirs)
        urdf = self.urdf
        if not urdf.startswith("package://"):
            urdf = str((here / urdf).resolve())
        out = dataclasses.replace(self, urdf=urdf, package_dirs=dirs)
        for key in ("left_foot", "right_foot", "sole_size"):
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
            return folder(name) / _packaged_tables(name)["robot"]["urdf"]
        return resolve_path(self.urdf, self.package_dirs)

    def build(self, base_dir: str | os.PathLike[str] | None = None) -> Robot:
        """The :class:`gzmp.Robot` (cached per description)."""
        return _build(self.resolved(base_dir))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the TOML table; unset values left out)."""
        out = dataclasses.asdict(self)
        out["posture"] = dict(self.posture)
        out["joint_armature"] = dict(self.joint_armature)
        return {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in out.items() if v is not None
        }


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


def plan_defaults(config: RobotConfig | None = None) -> dict[str, Any]:
    """The ``[plan]`` defaults of a description's packaged robot (``{}`` for a robot of one's
    own); of the paper's robot without a description."""
    name = PAPER_ROBOT if config is None else config.packaged_name
    return dict(packaged(name)[1]) if name is not None else {}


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
    from gzmp._gzmp import Robot

    data = json.loads(key)
    c = RobotConfig(**data["config"])
    path = c.urdf_path()
    if not path.is_file():
        raise InvalidArgumentError(f"urdf: no such file {str(path)!r}")
    model = _load_model(str(path), c.package_dirs)
    offset: Any = None if c.sole_offset is None else list(c.sole_offset)
    if offset is not None and len(offset) == 6:
        offset = [offset[:3], offset[3:]]
    return Robot(
        model,
        left_foot=c.left_foot,
        right_foot=c.right_foot,
        sole_size=list(c.sole_size or ()),
        sole_offset=offset,
        base=c.base,
        posture=dict(c.posture),
        locked_joints=list(c.locked_joints),
        com_height=c.com_height,
        armature=c.armature or 0.0,
        joint_armature=dict(c.joint_armature),
        name=data["name"],
    )


def _build(config: RobotConfig) -> Robot:
    name = config.packaged_name or pathlib.Path(config.urdf).stem
    return _build_cached(json.dumps({"name": name, "config": config.to_dict()}, sort_keys=True))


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
