"""The robot's looks from its URDF: each link's ``<visual>`` shapes (its ``<collision>`` shapes
for a link without visuals), meshes (STL, OBJ, COLLADA …) read with trimesh, one glTF binary
(GLB) per link for the browser.

Colours follow RViz: a mesh's own materials (COLLADA, OBJ with its MTL) when it has any, else the
URDF material's ``rgba`` (inline or named at the robot's top level), else grey.
"""

from __future__ import annotations

import functools
import math
import pathlib
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp.errors import InvalidArgumentError, ModelWarning

__all__ = ["Shape", "link_glb", "link_scene", "link_shapes", "rpy_matrix"]

FloatArray = NDArray[np.float64]

DEFAULT_RGBA = (0.62, 0.64, 0.68, 1.0)
"""The colour of a shape with no material of its own and none in the URDF."""


@dataclass(frozen=True)
class Shape:
    """One ``<visual>`` (or ``<collision>``) element of a link.

    Attributes:
        link: the link's name.
        origin: ``(4, 4)`` placement in the link frame.
        kind: ``"mesh"``, ``"box"``, ``"cylinder"`` or ``"sphere"``.
        filename: the mesh's URI (``package://…``, ``file://…`` or a path), for a mesh.
        scale: ``(3,)`` mesh scale; ``size (3,)`` [m] of a box; ``radius``, ``length`` [m].
        rgba: the URDF material's colour, or None.
        collision: True for a collision shape shown because the link has no visual.
    """

    link: str
    origin: FloatArray
    kind: str
    filename: str | None = None
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    rgba: tuple[float, float, float, float] | None = None
    collision: bool = False


def rpy_matrix(rpy: Sequence[float]) -> FloatArray:
    """``(3, 3)`` rotation of URDF roll-pitch-yaw angles (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _floats(text: str | None, n: int, default: float, what: str) -> tuple[float, ...]:
    if text is None or not text.strip():
        return (default,) * n
    try:
        values = tuple(float(x) for x in text.split())
    except ValueError:
        raise InvalidArgumentError(f"{what}: expected {n} numbers, got {text!r}") from None
    if len(values) == 1 and n == 3 and what.endswith("scale"):
        values = values * 3
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise InvalidArgumentError(f"{what}: expected {n} finite numbers, got {text!r}")
    return values


def _origin(el: ET.Element | None, what: str) -> FloatArray:
    m = np.eye(4)
    if el is not None:
        m[:3, 3] = _floats(el.get("xyz"), 3, 0.0, f"{what} origin xyz")
        m[:3, :3] = rpy_matrix(_floats(el.get("rpy"), 3, 0.0, f"{what} origin rpy"))
    return m


def _rgba(material: ET.Element | None, named: dict[str, tuple[float, ...]], what: str) -> Any:
    if material is None:
        return None
    color = material.find("color")
    if color is not None and color.get("rgba"):
        return _floats(color.get("rgba"), 4, 1.0, f"{what} material rgba")
    return named.get(material.get("name", ""))


def link_shapes(urdf_xml: str) -> dict[str, list[Shape]]:
    """``{link: [Shape, …]}`` of a URDF's text: each link's visuals, or its collision shapes
    where it has none (links with neither are left out). A shape the viewer cannot draw
    (an unknown geometry) is skipped with a :class:`gzmp.errors.ModelWarning`."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as e:
        raise InvalidArgumentError(f"the URDF is not valid XML: {e}") from None
    if root.tag != "robot":
        raise InvalidArgumentError(f"the URDF's root element is <{root.tag}>, not <robot>")
    named = {}
    for m in root.findall("material"):
        c = m.find("color")
        if m.get("name") and c is not None and c.get("rgba"):
            named[m.get("name", "")] = _floats(c.get("rgba"), 4, 1.0, f"material {m.get('name')}")
    out: dict[str, list[Shape]] = {}
    skipped = []
    for link in root.findall("link"):
        name = link.get("name", "")
        shapes = []
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                shape = _shape(name, el, named, collision=tag == "collision")
                if shape is None:
                    skipped.append(f"{name} ({tag})")
                else:
                    shapes.append(shape)
            if shapes:
                break
        if shapes:
            out[name] = shapes
    if skipped:
        warnings.warn(
            f"the viewer skips {len(skipped)} shapes it cannot draw: {', '.join(skipped[:8])}",
            ModelWarning,
            stacklevel=2,
        )
    return out


def _shape(link: str, el: ET.Element, named: dict[str, Any], *, collision: bool) -> Shape | None:
    what = f"link {link!r}"
    geometry = el.find("geometry")
    if geometry is None or len(geometry) == 0:
        return None
    g = geometry[0]
    common = {
        "link": link,
        "origin": _origin(el.find("origin"), what),
        "rgba": _rgba(el.find("material"), named, what),
        "collision": collision,
    }
    if g.tag == "mesh" and g.get("filename"):
        scale = _floats(g.get("scale"), 3, 1.0, f"{what} mesh scale")
        return Shape(kind="mesh", filename=g.get("filename"), scale=scale, **common)  # type: ignore[arg-type]
    if g.tag == "box":
        return Shape(kind="box", size=_floats(g.get("size"), 3, 0.0, f"{what} box size"), **common)  # type: ignore[arg-type]
    if g.tag == "cylinder":
        return Shape(
            kind="cylinder",
            radius=float(g.get("radius", 0)),
            length=float(g.get("length", 0)),
            **common,  # type: ignore[arg-type]
        )
    if g.tag == "sphere":
        return Shape(kind="sphere", radius=float(g.get("radius", 0)), **common)  # type: ignore[arg-type]
    return None


def resolve_mesh(
    filename: str, urdf_dir: pathlib.Path | None, package_dirs: Sequence[str]
) -> pathlib.Path:
    """The file of a mesh URI: ``package://NAME/…`` through ``package_dirs`` (as the URDF
    loader resolves it), ``file://…``, or a path relative to the URDF's folder."""
    if filename.startswith("package://"):
        from gzmp.robots import resolve_path

        return pathlib.Path(resolve_path(filename, list(package_dirs)))
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = pathlib.Path(filename)
    if not path.is_absolute() and urdf_dir is not None:
        path = urdf_dir / path
    return path


@functools.lru_cache(maxsize=256)
def _mesh_file(path: str) -> Any:
    """The mesh of a file as a trimesh Scene (cached: a robot's links share files)."""
    import trimesh

    try:
        loaded = trimesh.load(path, process=False)
    except Exception as e:  # trimesh raises many kinds; the caller warns
        raise InvalidArgumentError(f"cannot read mesh {path}: {type(e).__name__}: {e}") from None
    scene = loaded if isinstance(loaded, trimesh.Scene) else trimesh.Scene(loaded)
    if not scene.geometry:
        raise InvalidArgumentError(f"mesh {path} has no geometry")
    return scene


def _has_own_colour(geometry: Any) -> bool:
    """Whether a mesh brings its colours (materials, textures, vertex or face colours); an
    uncoloured file (e.g. STL) has none."""
    return getattr(getattr(geometry, "visual", None), "kind", None) in ("texture", "vertex", "face")


def link_scene(
    shapes: Sequence[Shape], urdf_dir: pathlib.Path | None, package_dirs: Sequence[str]
) -> tuple[Any, list[str]]:
    """The shapes of one link as a trimesh Scene in the link frame, and the problems met
    (missing or unreadable meshes, each skipped)."""
    import trimesh

    scene = trimesh.Scene()
    problems = []
    for k, s in enumerate(shapes):
        rgba = s.rgba if s.rgba is not None else DEFAULT_RGBA
        colour = np.clip(np.round(np.asarray(rgba) * 255), 0, 255).astype(np.uint8)
        if s.kind == "mesh":
            assert s.filename is not None
            try:
                path = resolve_mesh(s.filename, urdf_dir, package_dirs)
                source = _mesh_file(str(path))
            except (InvalidArgumentError, ValueError, OSError) as e:
                problems.append(f"{s.link}: {e}")
                continue
            scale = np.diag([*s.scale, 1.0])
            for node in source.graph.nodes_geometry:
                transform, geom_name = source.graph[node]
                geom = source.geometry[geom_name].copy()
                if not _has_own_colour(geom):
                    _paint(geom, colour)
                scene.add_geometry(
                    geom,
                    geom_name=f"{k}_{geom_name}",
                    transform=s.origin @ scale @ transform,
                )
            continue
        if s.kind == "box":
            geom = trimesh.creation.box(extents=s.size)
        elif s.kind == "cylinder":
            geom = trimesh.creation.cylinder(radius=s.radius, height=s.length, sections=32)
        else:
            geom = trimesh.creation.icosphere(subdivisions=2, radius=s.radius)
        _paint(geom, colour)
        scene.add_geometry(geom, geom_name=f"{k}_{s.kind}", transform=s.origin)
    return scene, problems


def _paint(geom: Any, colour: NDArray[np.uint8]) -> None:
    import trimesh

    faces = np.tile(colour, (len(geom.faces), 1))
    geom.visual = trimesh.visual.ColorVisuals(geom, face_colors=faces)


def link_glb(
    shapes: Sequence[Shape], urdf_dir: pathlib.Path | None, package_dirs: Sequence[str]
) -> tuple[bytes | None, list[str]]:
    """:func:`link_scene` as glTF binary (None when nothing could be drawn)."""
    scene, problems = link_scene(shapes, urdf_dir, package_dirs)
    if not scene.geometry:
        return None, problems
    return scene.export(file_type="glb"), problems
