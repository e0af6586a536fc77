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

__all__ = ["Skeleton", "animate_walk", "plot_robot", "skeleton", "write_walk_animation"]

FloatArray = NDArray[np.float64]

_VIEWS = {"side": (0, 2), "front": (1, 2), "top": (0, 1)}  # (horizontal, vertical) axes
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


class _RobotArtist:
    """The lines of one view of the stick figure, updated per frame."""

    def __init__(self, ax: Axes, skel: Skeleton, view: str) -> None:
        self.skel = skel
        self.h, self.v = _VIEWS[view]
        self.links = [
            ax.plot([], [], color=_colour(int(s)), linewidth=2.2, solid_capstyle="round")[0]
            for s in skel.sides
        ]
        self.joints = ax.plot([], [], "o", color="black", markersize=2.5)[0]
        n_soles = skel.soles.shape[1]
        self.soles = [
            ax.plot([], [], color=(_LEFT, _RIGHT)[k % 2], linewidth=1.6)[0] for k in range(n_soles)
        ]

    def draw(self, b: int) -> None:
        p = self.skel.points[b]
        for line, (i, j) in zip(self.links, self.skel.segments, strict=True):
            line.set_data([p[i, self.h], p[j, self.h]], [p[i, self.v], p[j, self.v]])
        self.joints.set_data(p[:, self.h], p[:, self.v])
        for line, c in zip(self.soles, self.skel.soles[b], strict=True):
            closed = np.vstack([c, c[:1]])
            line.set_data(closed[:, self.h], closed[:, self.v])

    def artists(self) -> list[Any]:
        return [*self.links, self.joints, *self.soles]


def _view_axes(fig: Figure, *, walk: bool) -> dict[str, Axes]:
    """Side, front and top views: a wide side and top view for a walk, one row for a still."""
    if walk:
        grid = fig.add_gridspec(2, 3, width_ratios=(1.0, 1.0, 0.55))
        slots = {"side": grid[0, :2], "front": grid[0, 2], "top": grid[1, :]}
    else:
        grid = fig.add_gridspec(1, 3)
        slots = {"side": grid[0, 0], "front": grid[0, 1], "top": grid[0, 2]}
    axes = {key: fig.add_subplot(slot) for key, slot in slots.items()}
    labels = {"side": ("x [m]", "z [m]"), "front": ("y [m]", "z [m]"), "top": ("x [m]", "y [m]")}
    titles = {
        "side": "side view",
        "front": "front view",
        "top": "top view: feet, ZMP and COM" if walk else "top view",
    }
    for key, ax in axes.items():
        ax.set_xlabel(labels[key][0])
        ax.set_ylabel(labels[key][1])
        ax.set_title(titles[key], fontsize="medium")
        ax.grid(True, linewidth=0.4, alpha=0.5)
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
        h, v = _VIEWS[view]
        ax.plot(com[h], com[v], marker="o", color="tab:blue", markersize=7, label="COM")
    _apply_limits(axes, _limits(skel))
    axes["side"].legend(loc="upper right", fontsize="small")
    fig.suptitle(
        title
        or f"{model.name}: {model.nv - 6 if model.floating_base else model.nv} "
        f"joints, M = {model.mass:.3f} kg"
    )
    from gzmp.plotting import _save

    return _save(fig, path, dpi)


def animate_walk(
    robot: Any,
    log: Any,
    path: str | os.PathLike[str],
    *,
    plan: Any | None = None,
    title: str | None = None,
    fps: float = 20.0,
    speed: float = 1.0,
    dpi: int = 70,
    progress: Callable[[int, int], Any] | None = None,
) -> pathlib.Path:
    """Animates a closed-loop walk of ``robot`` (a :class:`gzmp.Robot`): side and front views,
    and a top view with the planned footprints, the desired (dashed) and measured (red) ZMP
    and the COM (blue) tracks drawn up to the current time; pushes are marked.

    ``log``: a walk log (``t (N,)``, ``q (N, nq)``, ``zmp``, ``zmp_ref``, ``com``,
    ``external_force``) as :func:`gzmp.walking.run` returns. ``path``: a ``.gif``.
    ``speed``: simulated seconds per wall second. ``progress(done, total)`` is called per
    frame. Frames are blitted over a static background drawn once (about 15 ms a frame).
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
    skel = skeleton(robot, np.asarray(log["q"])[frames])
    zmp, zmp_ref = np.asarray(log["zmp"]), np.asarray(log["zmp_ref"])
    com = np.asarray(log["com"])
    force = np.asarray(log["external_force"])

    fig = Figure(figsize=(10.0, 6.2), layout="constrained")
    axes = _view_axes(fig, walk=True)
    _apply_limits(axes, _limits(skel, zmp_ref))
    if plan is not None:
        from gzmp.plotting import _draw_feet

        _draw_feet(axes["top"], plan)
    robots = [_RobotArtist(axes[v], skel, v) for v in ("side", "front", "top")]
    top = axes["top"]
    (ref_line,) = top.plot(
        [], [], color="black", linestyle="--", linewidth=1.0, label="ZMP reference"
    )
    (zmp_line,) = top.plot([], [], color="tab:red", linewidth=0.8, label="ZMP (measured)")
    (com_line,) = top.plot([], [], color="tab:blue", linewidth=1.2, label="COM")
    top.legend(loc="upper left", fontsize="x-small", ncols=3)
    markers = {}
    for view in ("side", "front"):
        h = _VIEWS[view][0]
        ax = axes[view]
        markers[view] = (
            ax.plot([], [], "o", color="tab:blue", markersize=6)[0],  # COM
            ax.plot([], [], "^", color="tab:red", markersize=6)[0],  # measured ZMP on the ground
            h,
        )
    push_text = axes["side"].text(
        0.01,
        0.95,
        "",
        transform=axes["side"].transAxes,
        va="top",
        color="darkgoldenrod",
        fontsize="small",
    )
    heading = fig.suptitle("")
    name = title or "closed-loop walk"

    def draw(k: int) -> None:
        i = int(frames[k])
        for robot in robots:
            robot.draw(k)
        ref_line.set_data(zmp_ref[: i + 1, 0], zmp_ref[: i + 1, 1])
        zmp_line.set_data(zmp[: i + 1, 0], zmp[: i + 1, 1])
        com_line.set_data(com[: i + 1, 0], com[: i + 1, 1])
        for com_marker, zmp_marker, h in markers.values():
            com_marker.set_data([com[i, h]], [com[i, 2]])
            zmp_marker.set_data([zmp[i, h]], [0.0])
        f = force[i, :2]
        push_text.set_text(f"push {np.hypot(*f):.1f} N" if np.any(f != 0) else "")
        heading.set_text(f"{name}   t = {t[i]:5.2f} s")

    dynamic = [
        *(a for r in robots for a in r.artists()),
        ref_line,
        zmp_line,
        com_line,
        *(m for c, z, _ in markers.values() for m in (c, z)),
        push_text,
        heading,
    ]
    for artist in dynamic:
        artist.set_animated(True)
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(dpi)
    draw(0)  # texts at their full length, so the layout leaves room for them
    canvas.draw()  # the static part (axes, ticks, footprints), laid out once
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(len(frames)):
        canvas.restore_region(background)
        draw(k)
        for artist in dynamic:
            fig.draw_artist(artist)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        images.append(Image.fromarray(rgb).quantize(colors=64, method=Image.Quantize.MEDIANCUT))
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
