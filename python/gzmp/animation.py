"""Drawings of the robot from :class:`gzmp.Model` kinematics: a still (the paper's Fig. 4) and
an animation of a closed-loop walk (GIF, written by Pillow).

The links are drawn as segments between the origins of each body and its parent (and from a
body to each of its frames, e.g. the soles); the soles as their rectangles. Placements come from
:meth:`gzmp.Model.frame_placement` on the logged configurations. Rendering uses the Agg canvas
(no display needed) and never touches pyplot's figure registry.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray
from PIL import Image

from gzmp.errors import InvalidArgumentError

__all__ = ["Skeleton", "animate_walk", "plot_robot", "project", "skeleton", "write_walk_animation"]

FloatArray = NDArray[np.float64]

_LEFT, _RIGHT = "tab:cyan", "tab:orange"


@dataclass(frozen=True)
class Skeleton:
    """Stick-figure geometry of a configuration sequence.

    Attributes:
        points: ``(B, P, 3)`` [m] world positions of the body origins, then the frames.
        segments: ``(S, 2)`` int, pairs of point indices joined by a link.
        sides: ``(S,)`` int, +1 on the left leg, -1 on the right, 0 elsewhere (colours).
        soles: ``(B, F, 4, 3)`` [m] corners of each sole rectangle.
    """

    points: FloatArray
    segments: NDArray[np.int64]
    sides: NDArray[np.int64]
    soles: FloatArray


def _leg_sides(parents: list[int], feet: tuple[int, int]) -> list[int]:
    """Per body: +1 on the chain above the left foot only, -1 above the right foot only, 0
    elsewhere (the legs' colours; found from the tree, not from names)."""

    def chain(b: int) -> set[int]:
        out = set()
        while b >= 0:
            out.add(b)
            b = parents[b]
        return out

    left, right = chain(feet[0]), chain(feet[1])
    return [1 if b in left - right else -1 if b in right - left else 0 for b in range(len(parents))]


def skeleton(robot: Any, q: Any) -> Skeleton:
    """The stick figure of ``robot`` (a :class:`gzmp.Robot`) at configurations ``q``
    ``(B, nq)`` (or ``(nq,)``), its soles drawn as rectangles of its sole size."""
    model = robot.model
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    bodies = list(model.body_names)
    parents = list(model.body_parents)
    frame_names = list(model.frame_names)
    frame_bodies = list(model.frame_bodies)
    soles = list(robot.sole_frames)
    extra = [
        (f, b) for f, b in zip(frame_names, frame_bodies, strict=True) if f not in bodies and b >= 0
    ]
    names = bodies + [f for f, _ in extra]
    points = np.stack([model.frame_placement(q, n)[:, :3, 3] for n in names], axis=1)
    segments = [(p, b) for b, p in enumerate(parents) if p >= 0]
    segments += [(b, len(bodies) + i) for i, (_, b) in enumerate(extra)]
    body_of = dict(zip(frame_names, frame_bodies, strict=True))
    leg = _leg_sides(parents, (body_of[soles[0]], body_of[soles[1]]))
    point_body = list(range(len(bodies))) + [b for _, b in extra]
    sides = [leg[point_body[j]] or leg[point_body[i]] for i, j in segments]
    length, width = robot.sole_size
    half = np.array([[1, 1, 0], [1, -1, 0], [-1, -1, 0], [-1, 1, 0]], dtype=float)
    half *= [length / 2, width / 2, 0.0]
    corners = []
    for sole in soles:
        placement = model.frame_placement(q, sole)
        corners.append(placement[:, None, :3, 3] + half @ np.swapaxes(placement[:, :3, :3], 1, 2))
    return Skeleton(
        points=points,
        segments=np.asarray(segments, dtype=np.int64).reshape(-1, 2),
        sides=np.asarray(sides, dtype=np.int64),
        soles=np.stack(corners, axis=1),
    )


def _colour(side: int) -> str:
    return {1: _LEFT, -1: _RIGHT}.get(side, "dimgray")


def project(
    points: FloatArray, view: str, origin: Any = (0.0, 0.0, 0.0), yaw: float = 0.0
) -> FloatArray:
    """``(…, 2)`` the view's (horizontal, vertical) coordinates of world ``points (…, 3)``:
    ``"side"`` (the plane of heading ``yaw`` [rad] and z), ``"front"`` (the lateral axis and z)
    or ``"top"`` (x, y), relative to ``origin (3,)`` in the side and front views."""
    p = np.asarray(points, dtype=np.float64)
    if view == "top":
        return p[..., :2]
    rel = p - np.asarray(origin, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    h = rel[..., 0] * c + rel[..., 1] * s if view == "side" else -rel[..., 0] * s + rel[..., 1] * c
    return np.stack([h, p[..., 2]], axis=-1)


class _RobotArtist:
    """The lines of one view of the stick figure, updated per frame."""

    def __init__(self, ax: Axes, skel: Skeleton, view: str) -> None:
        self.skel = skel
        self.view = view
        self.links = [
            ax.plot([], [], color=_colour(int(s)), linewidth=2.4, solid_capstyle="round")[0]
            for s in skel.sides
        ]
        self.joints = ax.plot([], [], "o", color="black", markersize=2.8)[0]
        n_soles = skel.soles.shape[1]
        self.soles = [
            ax.plot([], [], color=(_LEFT, _RIGHT)[k % 2], linewidth=1.8)[0] for k in range(n_soles)
        ]

    def draw(self, b: int, origin: Any = (0.0, 0.0, 0.0), yaw: float = 0.0) -> None:
        p = project(self.skel.points[b], self.view, origin, yaw)
        for line, (i, j) in zip(self.links, self.skel.segments, strict=True):
            line.set_data([p[i, 0], p[j, 0]], [p[i, 1], p[j, 1]])
        self.joints.set_data(p[:, 0], p[:, 1])
        soles = project(self.skel.soles[b], self.view, origin, yaw)
        for line, c in zip(self.soles, soles, strict=True):
            closed = np.vstack([c, c[:1]])
            line.set_data(closed[:, 0], closed[:, 1])

    def artists(self) -> list[Any]:
        return [*self.links, self.joints, *self.soles]


def _view_axes(fig: Figure, *, walk: bool, font: float | None = None) -> dict[str, Axes]:
    """Side, front and top views: a wide side and top view for a walk, one row for a still.
    In a walk the side and front views are the robot's (its heading's plane and the lateral
    one, centred on the base), the top view the world's."""
    if walk:
        grid = fig.add_gridspec(2, 3, width_ratios=(1.0, 1.0, 0.8), height_ratios=(1.25, 1.0))
        slots = {"side": grid[0, :2], "front": grid[0, 2], "top": grid[1, :]}
        labels = {
            "side": ("forward from the base [m]", "z [m]"),
            "front": ("left of the base [m]", "z [m]"),
            "top": ("x [m]", "y [m]"),
        }
        titles = {
            "side": "side view (the robot's sagittal plane)",
            "front": "front view",
            "top": "top view: feet, ZMP and COM",
        }
    else:
        grid = fig.add_gridspec(1, 3)
        slots = {"side": grid[0, 0], "front": grid[0, 1], "top": grid[0, 2]}
        labels = {
            "side": ("x [m]", "z [m]"),
            "front": ("y [m]", "z [m]"),
            "top": ("x [m]", "y [m]"),
        }
        titles = {"side": "side view", "front": "front view", "top": "top view"}
    axes = {key: fig.add_subplot(slot) for key, slot in slots.items()}
    size = {} if font is None else {"fontsize": font}
    for key, ax in axes.items():
        ax.set_xlabel(labels[key][0], **size)
        ax.set_ylabel(labels[key][1], **size)
        ax.set_title(titles[key], fontsize=font if font is not None else "medium")
        if font is not None:
            ax.tick_params(labelsize=font)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        if not walk:  # a walk's views get equal aspects by _fill, once laid out
            ax.set_aspect("equal")
    return axes


def _limits(skel: Skeleton, extra_xy: FloatArray | None = None) -> dict[str, Any]:
    pts = np.concatenate([skel.points.reshape(-1, 3), skel.soles.reshape(-1, 3)])
    if extra_xy is not None and len(extra_xy):
        ok = np.all(np.isfinite(extra_xy), axis=1)
        pts = np.concatenate([pts, np.column_stack([extra_xy[ok], np.zeros(ok.sum())])])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05
    return {
        "x": (lo[0] - pad, hi[0] + pad),
        "y": (min(lo[1], -0.15) - pad, max(hi[1], 0.15) + pad),
        "z": (-0.01, hi[2] + pad),
    }


def _apply_limits(axes: dict[str, Axes], lim: dict[str, Any]) -> None:
    axes["side"].set_xlim(*lim["x"])
    axes["side"].set_ylim(*lim["z"])
    axes["front"].set_xlim(*lim["y"])
    axes["front"].set_ylim(*lim["z"])
    axes["top"].set_xlim(*lim["x"])
    axes["top"].set_ylim(*lim["y"])
    for key in ("side", "front"):
        axes[key].axhline(0.0, color="saddlebrown", linewidth=1.0)


def plot_robot(
    robot: Any,
    q: Any,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """``robot`` (a :class:`gzmp.Robot`) at configuration ``q`` ``(nq,)`` in side, front and
    top views (PNG; the paper's Fig. 4 is its biped), with the COM marked."""
    model = robot.model
    skel = skeleton(robot, np.asarray(q, dtype=np.float64)[None])
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    axes = _view_axes(fig, walk=False)
    com = np.asarray(model.center_of_mass(np.asarray(q, dtype=np.float64)))
    for view, ax in axes.items():
        artist = _RobotArtist(ax, skel, view)
        artist.draw(0)
        h, v = project(com, view)
        ax.plot(h, v, marker="o", color="tab:blue", markersize=7, label="COM")
    _apply_limits(axes, _limits(skel))
    axes["side"].legend(loc="upper right", fontsize="small")
    fig.suptitle(
        title
        or f"{model.name}: {model.nv - 6 if model.floating_base else model.nv} "
        f"joints, M = {model.mass:.3f} kg"
    )
    from gzmp.plotting import _save

    return _save(fig, path, dpi)


GIF_FONT = 9.5
"""[pt] the animation's smallest text: 13 px at its 100 dpi."""


def _headings(q: FloatArray) -> FloatArray:
    """``(B,)`` [rad] the base's heading (yaw of its x axis) at configurations ``q (B, nq)``
    (Pinocchio's quaternion x, y, z, w at ``q[:, 3:7]``), unwrapped."""
    x, y, z, w = (q[:, 3 + i] for i in range(4))
    return np.unwrap(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def animate_walk(
    robot: Any,
    log: Any,
    path: str | os.PathLike[str],
    *,
    plan: Any | None = None,
    title: str | None = None,
    fps: float = 20.0,
    speed: float = 1.0,
    dpi: int = 100,
    progress: Callable[[int, int], Any] | None = None,
) -> pathlib.Path:
    """Animates a closed-loop walk of ``robot`` (a :class:`gzmp.Robot`): the side view in the
    robot's sagittal plane and the front view, both turning with its heading and centred on its
    base, with the COM and the measured ZMP; a top view of the world with the planned
    footprints, the desired (dashed) and measured (red) ZMP and the COM (blue) tracks drawn up
    to the current time; pushes and replans (``log["replans"]``, for a second after each)
    marked. 1040 × 620 px at the default ``dpi``, no text under 13 px.

    ``log``: a walk log (``t (N,)``, ``q (N, nq)``, ``zmp``, ``zmp_ref``, ``com``,
    ``external_force``) as :func:`gzmp.walking.run` returns. ``path``: a ``.gif``.
    ``speed``: simulated seconds per wall second. ``progress(done, total)`` is called per
    frame. Frames are blitted over a static background drawn once, and mapped to one palette
    made from the first frame.
    """
    out = pathlib.Path(path)
    if out.suffix.lower() != ".gif":
        raise InvalidArgumentError(f"path must end in .gif, got {str(out)!r}")
    if not (fps > 0 and speed > 0):
        raise InvalidArgumentError(f"fps and speed must be positive, got fps={fps}, speed={speed}")
    t = np.asarray(log["t"], dtype=np.float64)
    if len(t) < 2:
        raise InvalidArgumentError(f"log has {len(t)} samples; an animation needs at least 2")
    dt = float(t[1] - t[0])
    every = max(1, round(speed / (fps * dt)))
    frames = np.arange(0, len(t), every)
    q = np.asarray(log["q"], dtype=np.float64)[frames]
    skel = skeleton(robot, q)
    base, yaw = q[:, :3], _headings(q)
    zmp, zmp_ref = np.asarray(log["zmp"]), np.asarray(log["zmp_ref"])
    com = np.asarray(log["com"])
    force = np.asarray(log["external_force"])
    font = GIF_FONT

    fig = Figure(figsize=(10.4, 6.2), layout="constrained")
    axes = _view_axes(fig, walk=True, font=font)
    _robot_limits(axes, skel, base, yaw, zmp_ref)
    if plan is not None:
        from gzmp.plotting import _draw_feet

        _draw_feet(axes["top"], plan)
    robots = {v: _RobotArtist(axes[v], skel, v) for v in ("side", "front", "top")}
    top = axes["top"]
    (ref_line,) = top.plot(
        [], [], color="black", linestyle="--", linewidth=1.0, label="ZMP reference"
    )
    (zmp_line,) = top.plot([], [], color="tab:red", linewidth=0.8, label="ZMP (measured)")
    (com_line,) = top.plot([], [], color="tab:blue", linewidth=1.2, label="COM")
    top.legend(loc="upper left", fontsize=font, ncols=3)
    markers = {}
    for view in ("side", "front"):
        ax = axes[view]
        ax.axhline(0.0, color="saddlebrown", linewidth=1.0)
        markers[view] = (
            ax.plot([], [], "o", color="tab:blue", markersize=7)[0],  # COM
            ax.plot([], [], "^", color="tab:red", markersize=7)[0],  # measured ZMP on the ground
        )
    push_text = axes["side"].text(
        0.01, 0.96, "", transform=axes["side"].transAxes, va="top", color="darkgoldenrod",
        fontsize=font,
    )  # fmt: skip
    replan_text = axes["top"].text(
        0.01, 0.03, "", transform=axes["top"].transAxes, va="bottom", color="tab:purple",
        fontsize=font,
    )  # fmt: skip
    replans = [(float(r["time"]), str(r["reason"])) for r in log.get("replans", ())]
    heading = fig.suptitle("", fontsize=font + 2)
    name = title or "closed-loop walk"

    def draw(k: int) -> None:
        i = int(frames[k])
        for artist in robots.values():
            artist.draw(k, base[k], yaw[k])
        ref_line.set_data(zmp_ref[: i + 1, 0], zmp_ref[: i + 1, 1])
        zmp_line.set_data(zmp[: i + 1, 0], zmp[: i + 1, 1])
        com_line.set_data(com[: i + 1, 0], com[: i + 1, 1])
        ground = np.array([zmp[i, 0], zmp[i, 1], 0.0])
        for view, (com_marker, zmp_marker) in markers.items():
            h, v = project(com[i], view, base[k], yaw[k])
            com_marker.set_data([h], [v])
            h, _ = project(ground, view, base[k], yaw[k])
            zmp_marker.set_data([h], [0.0])
        f = force[i, :2]
        push_text.set_text(f"push {np.hypot(*f):.1f} N" if np.any(f != 0) else "")
        recent = [why for at, why in replans if at <= t[i] < at + 1.0]
        replan_text.set_text(f"replan: {recent[-1][:70]}" if recent else "")
        heading.set_text(f"{name}   t = {t[i]:5.2f} s")

    dynamic = [
        *(a for r in robots.values() for a in r.artists()),
        ref_line,
        zmp_line,
        com_line,
        *(m for pair in markers.values() for m in pair),
        push_text,
        replan_text,
        heading,
    ]
    for artist in dynamic:
        artist.set_animated(True)
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(dpi)
    draw(0)  # texts at their full length, so the layout leaves room for them
    canvas.draw()  # laid out once
    fig.set_layout_engine("none")
    for ax in axes.values():
        _fill(ax)
    canvas.draw()  # the static part (axes, ticks, footprints)
    background = canvas.copy_from_bbox(fig.bbox)
    images: list[Image.Image] = []
    palette: Image.Image | None = None
    for k in range(len(frames)):
        canvas.restore_region(background)
        draw(k)
        for artist in dynamic:
            fig.draw_artist(artist)
        frame = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
        if palette is None:  # one palette for the whole walk: the colours do not change
            palette = frame.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
        images.append(frame.quantize(palette=palette, dither=Image.Dither.NONE))
        if progress is not None:
            progress(k + 1, len(frames))
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        out,
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
        optimize=False,
    )
    return out


def _fill(ax: Axes) -> None:
    """Grows one of the axes' ranges so that a metre is as long across as up and the data
    fill the laid-out box (the vertical one upward only: the ground stays at the bottom)."""
    fig = ax.get_figure()
    assert fig is not None
    box = ax.get_position()
    width, height = box.width * fig.get_figwidth(), box.height * fig.get_figheight()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    if (x1 - x0) / (y1 - y0) < width / height:
        grow = (y1 - y0) * width / height - (x1 - x0)
        ax.set_xlim(x0 - grow / 2, x1 + grow / 2)
    else:
        ax.set_ylim(y0, y0 + (x1 - x0) * height / width)
    ax.set_aspect("equal", adjustable="box")


def _robot_limits(
    axes: dict[str, Axes], skel: Skeleton, base: FloatArray, yaw: FloatArray, zmp_ref: FloatArray
) -> None:
    """The side and front views' extent (the robot's, about its base, over the walk) and the
    top view's (the world: the robot, the soles and the ZMP reference)."""
    pad = 0.05
    for view in ("side", "front"):
        pts = np.concatenate(
            [
                project(skel.points[k], view, base[k], yaw[k])
                for k in range(0, len(base), max(1, len(base) // 60))
            ]
        )
        reach = max(float(np.abs(pts[:, 0]).max()), 0.1) + pad
        axes[view].set_xlim(-reach, reach)
        axes[view].set_ylim(-0.02, float(pts[:, 1].max()) + pad)
    world = np.concatenate([skel.points.reshape(-1, 3)[:, :2], skel.soles.reshape(-1, 3)[:, :2]])
    ok = np.all(np.isfinite(zmp_ref), axis=1)
    world = np.concatenate([world, zmp_ref[ok]])
    lo, hi = world.min(axis=0) - pad, world.max(axis=0) + pad
    axes["top"].set_xlim(lo[0], hi[0])
    axes["top"].set_ylim(min(lo[1], -0.15), max(hi[1], 0.15))


def write_walk_animation(
    log: Any,
    plan: Any,
    path: str | os.PathLike[str],
    title: str,
    progress: bool | None = False,
    *,
    robot: Any,
) -> pathlib.Path:
    """:func:`animate_walk` of a walk of ``robot`` at 10 frames per second, with a progress bar
    (``progress``: True, False, or None for "when stderr is a terminal")."""
    from gzmp.progress import ProgressBar

    bar = ProgressBar(f"animating {pathlib.Path(path).name}", enabled=progress)
    try:
        return animate_walk(robot, log, path, plan=plan, title=title, fps=10.0, progress=bar.update)
    finally:
        bar.close()
