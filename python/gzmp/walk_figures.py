"""Figures of one closed-loop walk beyond the paper's: the contacts per foot, the joints against
their limits, the swing feet's tracking, and one overview (all re-exported by
:mod:`gzmp.plotting`).

Each takes a walk in any form :func:`gzmp.viewer.load` reads (a ``.npz`` path, a
:class:`gzmp.Walk`, a mapping of the log's arrays) and writes a PNG
(Agg, no display). Left foot cyan, right orange, as the footprints; pushes shaded gold, replans
purple, a fall red, on every time axis.
"""

from __future__ import annotations

import os
import pathlib
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import NDArray

from gzmp.plotting import _COM, _ZMP_REF, _draw_feet, _save, mark_events, push_spans

__all__ = ["limit_usage", "plot_contacts", "plot_joints", "plot_overview", "plot_swing"]

FloatArray = NDArray[np.float64]

_FEET = (("left", "tab:cyan"), ("right", "tab:orange"))
_HIGHLIGHT = 4
"""How many joints the joint figure singles out (the closest approaches to a limit)."""


def _record(walk: Any) -> Any:
    from gzmp.viewer.source import load

    return load(walk)


def _events(ax: Axes, rec: Any) -> None:
    spans = push_spans(rec.t, rec["external_force"]) if "external_force" in rec else []
    mark_events(ax, spans, [float(r["time"]) for r in rec.replans], rec.fell_at)


def _sole_frame_cop(rec: Any) -> FloatArray:
    """``(N, 2, 2)`` [m] each foot's CoP in its sole's frame (x forward, y left of the sole
    centre); NaN where the foot bears no weight."""
    poses = rec.sole_poses()
    cop = np.asarray(rec["foot_cop"], dtype=np.float64)
    local = np.einsum("nfji,nfj->nfi", poses[..., :3, :3], cop - poses[..., :3, 3])[..., :2]
    local[~rec.stance()] = np.nan
    return local


def plot_contacts(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """Each foot's contact: the normal force [N] against the robot's weight, the tangential
    force [N] and its ratio to the normal force (the friction the contact needs), the CoP in
    sole coordinates [mm] against time with the sole's half length and width, and the CoP's
    path inside each sole's outline (colour: time). Planned single supports are shaded."""
    rec = _record(walk)
    robot = rec.robot()
    weight = robot.mass * robot.gravity
    t = rec.t
    wrench = np.asarray(rec["foot_wrench"], dtype=np.float64)
    stance = rec.stance()
    cop = _sole_frame_cop(rec)
    length, width = rec.sole_size
    fig = Figure(figsize=(15.0, 10.0), layout="constrained")
    grid = fig.add_gridspec(4, 3, width_ratios=(2.2, 2.2, 1.0))
    normal = fig.add_subplot(grid[0, :2])
    tangential = fig.add_subplot(grid[1, :2], sharex=normal)
    cop_x = fig.add_subplot(grid[2, :2], sharex=normal)
    cop_y = fig.add_subplot(grid[3, :2], sharex=normal)
    for j, (name, colour) in enumerate(_FEET):
        fz = wrench[:, j, 2]
        ft = np.hypot(wrench[:, j, 0], wrench[:, j, 1])
        normal.plot(t, fz, color=colour, linewidth=1.0, label=f"{name} $F_z$")
        tangential.plot(t, ft, color=colour, linewidth=1.0, label=f"{name} $|F_{{xy}}|$")
        ratio = np.where(stance[:, j], ft / np.maximum(fz, 1e-9), np.nan)
        cop_x.plot(t, 1e3 * cop[:, j, 0], color=colour, linewidth=1.0, label=name)
        cop_y.plot(t, 1e3 * cop[:, j, 1], color=colour, linewidth=1.0, label=name)
        if np.isfinite(ratio).any():
            k = int(np.nanargmax(ratio))
            tangential.annotate(
                f"{name}: max $|F_{{xy}}|/F_z$ = {ratio[k]:.2f} at {t[k]:.2f} s",
                xy=(0.01, 0.92 - 0.12 * j), xycoords="axes fraction", color=colour,
                fontsize="small",
            )  # fmt: skip
    normal.axhline(weight, color="gray", linestyle="--", linewidth=0.9, label="weight $Mg$")
    normal.set_ylabel("normal force [N]")
    normal.set_title("normal force per foot")
    tangential.set_ylabel("tangential force [N]")
    tangential.set_title("tangential force per foot (the annotations: the friction it needs)")
    for ax, half, axis in ((cop_x, length / 2, "x (forward)"), (cop_y, width / 2, "y (left)")):
        ax.axhline(1e3 * half, color="gray", linestyle="--", linewidth=0.9, label="sole edge")
        ax.axhline(-1e3 * half, color="gray", linestyle="--", linewidth=0.9)
        ax.set_ylabel(f"CoP {axis.split()[0]} [mm]")
        ax.set_title(f"CoP in sole coordinates, {axis}")
    for ax in (normal, tangential, cop_x, cop_y):
        _shade_single_support(ax, rec)
        _events(ax, rec)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="upper right", fontsize="small", ncols=3)
    cop_y.set_xlabel("time [s]")
    for j, (name, colour) in enumerate(_FEET):
        ax = fig.add_subplot(grid[2 * j : 2 * j + 2, 2])
        ax.add_patch(
            Rectangle(
                (-500 * length, -500 * width), 1e3 * length, 1e3 * width,
                fill=False, edgecolor=colour, linewidth=1.5, label="sole",
            )
        )  # fmt: skip
        ok = np.all(np.isfinite(cop[:, j]), axis=1)
        sc = ax.scatter(
            1e3 * cop[ok, j, 0], 1e3 * cop[ok, j, 1], c=t[ok], s=2, cmap="viridis",
            rasterized=True,
        )  # fmt: skip
        ax.set_aspect("equal")
        pad = 0.15 * 1e3 * length
        ax.set_xlim(-500 * length - pad, 500 * length + pad)
        ax.set_ylim(-500 * width - pad, 500 * width + pad)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(f"{name} sole: CoP while loaded")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        fig.colorbar(sc, ax=ax, label="time [s]", shrink=0.8)
    fig.suptitle(title or f"{rec.name}: contact forces and CoP per foot")
    return _save(fig, path, dpi)


def _shade_single_support(ax: Axes, rec: Any) -> None:
    """Light shading where the plan has one foot on the ground."""
    contact = np.asarray(rec["contact"], dtype=bool) if "contact" in rec else None
    if contact is None:
        return
    single = contact.sum(axis=1) == 1
    edges = np.diff(np.concatenate([[0], single.astype(np.int8), [0]]))
    t, dt = rec.t, rec.dt
    for i, (a, b) in enumerate(
        zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True)
    ):
        ax.axvspan(
            t[a], t[b] + dt, color="0.5", alpha=0.08, linewidth=0,
            label="single support (plan)" if i == 0 else None,
        )  # fmt: skip


def limit_usage(values: FloatArray, lower: FloatArray, upper: FloatArray) -> FloatArray:
    """``(N, J)`` how far each of ``values (N, J)`` is from the middle of ``[lower, upper]``
    towards a limit: 0 in the middle, ±1 at the limits (beyond: > 1), NaN without limits."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    finite = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo, hi = np.where(finite, lo, -1.0), np.where(finite, hi, 1.0)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    out = (np.asarray(values, dtype=float) - mid) / half
    out[:, ~finite] = np.nan
    return out


def _closest(usage: FloatArray, moved: NDArray[np.bool_], n: int) -> list[int]:
    """The ``n`` joints whose usage came closest to ±1, among those that ``moved``."""
    peak = np.nanmax(np.abs(np.nan_to_num(usage, nan=0.0)), axis=0, initial=0.0)
    ok = moved & np.isfinite(usage).any(axis=0)
    order = [int(j) for j in np.argsort(-peak) if ok[j]]
    return order[:n]


def plot_joints(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """Every joint against its limits: left, the range of positions each joint used within its
    URDF limits and the range of torques within its effort limit (0 the middle, the bar ends
    the limits; the closest approaches in red, named); right, against time, the
    :data:`_HIGHLIGHT` joints that came closest to a position limit and to an effort limit,
    with their limits dashed (and the commanded torque where the log has it)."""
    rec = _record(walk)
    model = rec.robot().model
    names = list(model.joint_names)
    angles = rec.joint_positions()
    tau = np.asarray(rec["tau"], dtype=np.float64)
    commanded = rec.get("tau_commanded")
    lower, upper = np.asarray(model.lower_limits), np.asarray(model.upper_limits)
    effort = np.asarray(model.effort_limits)
    pos_use = limit_usage(angles, lower, upper)
    eff_use = limit_usage(tau, -effort, effort)
    n = len(names)
    moved = np.ptp(angles, axis=0) > 1e-3  # [rad] a joint held still is not approaching
    top_pos = _closest(pos_use, moved, _HIGHLIGHT)
    top_eff = _closest(eff_use, np.ones(n, dtype=bool), _HIGHLIGHT)
    still_at_limit = [
        j for j in range(n) if not moved[j] and np.nanmax(np.abs(pos_use[:, j]), initial=0) > 0.98
    ]
    height = max(8.0, 0.22 * n + 2.5)
    fig = Figure(figsize=(16.0, height), layout="constrained")
    grid = fig.add_gridspec(2 * _HIGHLIGHT, 3, width_ratios=(1.0, 1.0, 2.4))
    ax_pos = fig.add_subplot(grid[:, 0])
    ax_eff = fig.add_subplot(grid[:, 1], sharey=ax_pos)
    y = np.arange(n)[::-1]
    for ax, use, top, what in (
        (ax_pos, pos_use, top_pos, "position"),
        (ax_eff, eff_use, top_eff, "torque"),
    ):
        lo, hi = np.nanmin(use, axis=0, initial=np.inf), np.nanmax(use, axis=0, initial=-np.inf)
        ax.barh(y, 2.0, left=-1.0, height=0.7, color="0.92", edgecolor="0.7", linewidth=0.5)
        colours = ["tab:red" if j in top else "tab:blue" for j in range(n)]
        ok = np.isfinite(lo) & np.isfinite(hi)
        ax.barh(y[ok], (hi - lo)[ok], left=lo[ok], height=0.7, color=np.array(colours)[ok])
        for j in np.flatnonzero(~ok):
            ax.text(
                0.0, y[j], "no limit", ha="center", va="center", fontsize="x-small", color="0.4"
            )
        if what == "position":
            for j in still_at_limit:
                ax.text(1.05, y[j], "held at it", va="center", fontsize="small", color="0.4")
        for j in top:
            peak = max(abs(lo[j]), abs(hi[j]))
            ax.text(
                1.05, y[j], f"{100 * peak:.0f} %", va="center", fontsize="small", color="tab:red"
            )
        ax.axvline(0.0, color="0.6", linewidth=0.6)
        ax.set_xlim(-1.15, 1.45)
        ax.set_xticks(
            [-1, 0, 1],
            ["lower", "middle", "upper"] if what == "position" else ["−max", "0", "+max"],
        )
        ax.set_title(f"{what} used / limits")
        ax.grid(True, axis="x", linewidth=0.4, alpha=0.6)
    ax_pos.set_yticks(y, names, fontsize="small")
    ax_eff.tick_params(labelleft=False)
    t = rec.t
    first = None
    for i, j in enumerate(top_pos):
        ax = fig.add_subplot(grid[i, 2], sharex=first)
        first = first or ax
        ax.plot(t, angles[:, j], color="tab:blue", linewidth=1.0, label="position")
        for limit in (lower[j], upper[j]):
            ax.axhline(limit, color="tab:red", linestyle="--", linewidth=0.9)
        lo, hi = float(angles[:, j].min()), float(angles[:, j].max())
        near = lower[j] if abs(lo - lower[j]) < abs(upper[j] - hi) else upper[j]
        lo, hi = min(lo, near), max(hi, near)
        pad = 0.1 * max(hi - lo, 1e-3)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_ylabel("[rad]")
        ax.set_title(f"{names[j]}: position (limits dashed)", fontsize="medium", loc="left")
        _events(ax, rec)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.tick_params(labelbottom=False)
    for i, j in enumerate(top_eff):
        ax = fig.add_subplot(grid[_HIGHLIGHT + i, 2], sharex=first)
        first = first or ax
        if commanded is not None:
            ax.plot(t, commanded[:, j], color="0.55", linewidth=0.8, label="commanded")
        ax.plot(t, tau[:, j], color="tab:green", linewidth=1.0, label="applied")
        for limit in (-effort[j], effort[j]):
            ax.axhline(limit, color="tab:red", linestyle="--", linewidth=0.9)
        ax.set_ylabel("[N·m]")
        ax.set_title(f"{names[j]}: torque (effort limit dashed)", fontsize="medium", loc="left")
        _events(ax, rec)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        if i == 0:
            ax.legend(loc="upper right", fontsize="small", ncols=2)
        if i < len(top_eff) - 1:
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("time [s]")
    fig.suptitle(title or f"{rec.name}: joints against their limits ({n} joints)")
    return _save(fig, path, dpi)


def _swing_errors(rec: Any) -> tuple[FloatArray, NDArray[np.bool_]]:
    """``(N, 2, 4)`` measured minus planned sole centre (x, y, z [m], yaw [rad]) and ``(N, 2)``
    where each foot swings (the plan's contact off)."""
    err = rec.sole_centres() - rec.foot_target()
    err[..., 3] = (err[..., 3] + np.pi) % (2 * np.pi) - np.pi
    swinging = ~np.asarray(rec["contact"], dtype=bool)
    return err, swinging


def _landings(rec: Any) -> list[tuple[int, int, FloatArray]]:
    """Per foothold after the initial two: ``(k, foot, error (3,))`` the sole centre where it
    rests after touchdown minus the foothold (x, y [m], yaw [rad])."""
    holds = rec.footholds
    if holds is None:
        return []
    centres = rec.sole_centres()
    out = []
    settle = 0.05  # [s] after touchdown
    for k in range(2, len(holds)):
        if holds.time[k] + settle > rec.t[-1]:
            break
        i = rec.index(holds.time[k] + settle)
        j = 0 if holds.side[k] > 0 else 1
        c = centres[i, j]
        e = np.array(
            [c[0] - holds.position[k, 0], c[1] - holds.position[k, 1], c[3] - holds.yaw[k]]
        )
        e[2] = (e[2] + np.pi) % (2 * np.pi) - np.pi
        out.append((k, j, e))
    return out


def plot_swing(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """The swing feet's tracking: each sole's height planned (dashed) and measured, its
    position error (horizontal and vertical [mm]) and yaw error [°] while it swings, and where
    each step landed against its foothold (50 ms after touchdown)."""
    rec = _record(walk)
    t = rec.t
    target, measured = rec.foot_target(), rec.sole_centres()
    err, swinging = _swing_errors(rec)
    fig = Figure(figsize=(15.0, 9.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(2.4, 1.0))
    height = fig.add_subplot(grid[0, 0])
    position = fig.add_subplot(grid[1, 0], sharex=height)
    yaw = fig.add_subplot(grid[2, 0], sharex=height)
    for j, (name, colour) in enumerate(_FEET):
        height.plot(
            t,
            1e3 * target[:, j, 2],
            color=colour,
            linestyle="--",
            linewidth=1.0,
            label=f"{name} planned",
        )
        height.plot(
            t, 1e3 * measured[:, j, 2], color=colour, linewidth=1.0, label=f"{name} measured"
        )
        e = np.where(swinging[:, j, None], err[:, j], np.nan)
        position.plot(
            t,
            1e3 * np.hypot(e[:, 0], e[:, 1]),
            color=colour,
            linewidth=1.0,
            label=f"{name} horizontal",
        )
        position.plot(
            t, 1e3 * e[:, 2], color=colour, linestyle=":", linewidth=1.0, label=f"{name} vertical"
        )
        yaw.plot(t, np.degrees(e[:, 3]), color=colour, linewidth=1.0, label=name)
    height.set_ylabel("sole height [mm]")
    height.set_title("sole centre height, planned and measured")
    position.set_ylabel("error [mm]")
    position.set_title("swing foot position error (measured − planned), while swinging")
    yaw.set_ylabel("yaw error [°]")
    yaw.set_title("swing foot yaw error, while swinging")
    yaw.set_xlabel("time [s]")
    for ax in (height, position, yaw):
        _events(ax, rec)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="upper right", fontsize="small", ncols=4)
    landings = _landings(rec)
    for row, (what, unit, value) in enumerate(
        (
            ("position", "mm", lambda e: 1e3 * np.hypot(e[:, 0], e[:, 1])),
            ("yaw", "°", lambda e: np.degrees(np.abs(e[:, 2]))),
        )
    ):
        ax = fig.add_subplot(grid[row, 1])
        if landings:
            ks = np.array([k for k, _, _ in landings])
            e = np.array([x for _, _, x in landings])
            ax.bar(ks, value(e), color=[_FEET[j][1] for _, j, _ in landings], width=0.7)
            ax.set_xticks(ks)
        ax.set_ylabel(f"[{unit}]")
        ax.set_title(f"landing {what} error to the foothold (50 ms after touchdown)")
        ax.grid(True, axis="y", linewidth=0.4, alpha=0.6)
        if row == 1:
            ax.set_xlabel("footstep")
    table = fig.add_subplot(grid[2, 1])
    table.axis("off")
    rows = []
    for j, (name, _) in enumerate(_FEET):
        e = err[swinging[:, j], j]
        if len(e) and np.isfinite(e).any():
            rows.append(
                f"{name}: max horizontal {1e3 * np.nanmax(np.hypot(e[:, 0], e[:, 1])):.1f} mm, "
                f"vertical {1e3 * np.nanmax(np.abs(e[:, 2])):.1f} mm, yaw "
                f"{np.degrees(np.nanmax(np.abs(e[:, 3]))):.2f}°"
            )
    table.text(
        0.0,
        0.95,
        "while swinging\n" + "\n".join(rows),
        va="top",
        fontsize="medium",
        family="monospace",
        wrap=True,
    )
    fig.suptitle(title or f"{rec.name}: swing foot tracking")
    return _save(fig, path, dpi)


class _Holds:
    """The footholds of a record as :func:`gzmp.plotting._draw_feet` draws a plan's."""

    def __init__(self, rec: Any) -> None:
        self._holds = rec.footholds
        self.foot_length, self.foot_width = rec.sole_size

    def footsteps(self) -> Any:
        return self._holds


def _summary(rec: Any) -> str:
    robot = rec.robot()
    t = rec.t
    zmp, ref = np.asarray(rec["zmp"]), np.asarray(rec["zmp_ref"])
    ok = np.all(np.isfinite(zmp), axis=1)
    e = np.hypot(*(zmp[ok] - ref[ok]).T) if ok.any() else np.array([np.nan])
    lines = [
        f"{robot.name}: {robot.mass:.1f} kg, {len(robot.model.joint_names)} joints",
        f"{t[-1] - t[0] + rec.dt:.2f} s, {len(t)} samples at {1e3 * rec.dt:g} ms",
        f"ZMP error RMS {1e3 * np.sqrt(np.mean(e**2)):.2f} mm, max {1e3 * np.max(e):.1f} mm",
    ]
    if "support_polygon_distance" in rec:
        lines.append(
            f"least support margin {1e3 * np.nanmin(rec['support_polygon_distance']):.1f} mm"
        )
    if "com_ref" in rec:
        ce = np.asarray(rec["com"])[:, :2] - np.asarray(rec["com_ref"])[:, :2]
        lines.append(f"COM error RMS {1e3 * np.sqrt(np.mean(np.sum(ce**2, axis=1))):.2f} mm")
    if "tilt" in rec:
        lines.append(f"base tilt max {np.degrees(np.max(rec['tilt'])):.2f}°")
    pushes = push_spans(t, rec["external_force"]) if "external_force" in rec else []
    if pushes:
        lines.append(
            f"external force: {len(pushes)} stretch{'es' if len(pushes) > 1 else ''}, "
            f"{pushes[0][0]:.2f}–{pushes[-1][1]:.2f} s"
        )
    if rec.replans:
        lines.append(f"replans: {len(rec.replans)} (first at {rec.replans[0]['time']:.2f} s)")
    lines.append(
        f"FELL at {rec.fell_at:.2f} s ({rec.stop_reason})" if rec.fell_at is not None else "no fall"
    )
    clamps = rec.extras.get("effort_clamped")
    if clamps is not None and np.any(clamps > 0):
        lines.append(f"effort clamped: {int(np.sum(clamps > 0))} joints")
    return "\n".join(lines)


def plot_overview(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """One figure of a walk: the top view (footprints planned, filled, and walked, outlined;
    the desired and measured ZMP; the COM; replans ×, the fall ✕), its numbers, and against
    time the ZMP (x, y), the ZMP error with the support margin, each foot's normal force, the
    swing feet's tracking error and how close the joints came to their limits."""
    rec = _record(walk)
    t = rec.t
    fig = Figure(figsize=(16.0, 11.0))  # margins by hand: a constrained layout costs 40 %
    grid = fig.add_gridspec(
        3, 3, height_ratios=(1.25, 1.0, 1.0), left=0.05, right=0.985, bottom=0.055, top=0.93,
        hspace=0.32, wspace=0.2,
    )  # fmt: skip
    top = fig.add_subplot(grid[0, :2])
    handles: list[Any] = []
    if rec.footholds is not None:
        handles += _draw_feet(top, _Holds(rec))
    length, width = rec.sole_size
    poses = rec.sole_poses()
    stance = rec.stance()
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1], [1, 1]], dtype=float) * [
        length / 2,
        width / 2,
    ]
    for j in range(2):
        edges = np.diff(np.concatenate([[0], stance[:, j].astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            if (b - a) * rec.dt < 0.05:
                continue
            m = poses[(a + b) // 2, j]
            corners = m[:2, 3] + half @ m[:2, :2].T
            top.plot(*corners.T, color="0.15", linewidth=0.9, linestyle="--")
    (line,) = top.plot(
        [], [], color="0.15", linewidth=0.9, linestyle="--", label="walked (sole at mid-stance)"
    )
    handles.append(line)
    (line,) = top.plot(*np.asarray(rec["zmp_ref"]).T, **_ZMP_REF)
    handles.append(line)
    (line,) = top.plot(
        *np.asarray(rec["zmp"]).T, color="tab:red", linewidth=0.6, label="ZMP (measured)"
    )
    handles.append(line)
    com = np.asarray(rec["com"])
    (line,) = top.plot(*com[:, :2].T, **_COM)
    handles.append(line)
    if rec.replans:
        at = [rec.index(float(r["time"])) for r in rec.replans]
        (line,) = top.plot(
            *com[at, :2].T,
            "x",
            color="tab:purple",
            markersize=9,
            markeredgewidth=2,
            linestyle="none",
            label="replan",
        )
        handles.append(line)
    if rec.fell_at is not None:
        k = rec.index(rec.fell_at)
        (line,) = top.plot(
            com[k, 0], com[k, 1], "X", color="red", markersize=12, linestyle="none", label="fall"
        )
        handles.append(line)
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("top view")
    top.grid(True, linewidth=0.4, alpha=0.6)
    top.legend(handles=handles, loc="best", fontsize="small", ncols=2)
    text = fig.add_subplot(grid[0, 2])
    text.axis("off")
    text.text(0.0, 1.0, _summary(rec), va="top", fontsize="medium", linespacing=1.5)
    zmp, ref = np.asarray(rec["zmp"]), np.asarray(rec["zmp_ref"])
    axes = []
    for i, axis in enumerate("xy"):
        ax = fig.add_subplot(grid[1, i], sharex=axes[0] if axes else None)
        ax.plot(t, ref[:, i], **_ZMP_REF)
        ax.plot(t, zmp[:, i], color="tab:red", linewidth=0.8, label="ZMP (measured)")
        ax.plot(t, com[:, i], color="tab:blue", linewidth=1.0, label="COM")
        ax.set_ylabel(f"{axis} [m]")
        ax.set_title(f"ZMP and COM, {axis}")
        axes.append(ax)
    ax = fig.add_subplot(grid[1, 2], sharex=axes[0])
    ok = np.all(np.isfinite(zmp), axis=1)
    e = np.where(ok, np.hypot(*(zmp - ref).T), np.nan)
    ax.plot(t, 1e3 * e, color="tab:red", linewidth=0.8, label="|ZMP error|")
    if "support_polygon_distance" in rec:
        ax.plot(
            t,
            1e3 * np.asarray(rec["support_polygon_distance"]),
            color="tab:green",
            linewidth=1.0,
            label="support margin",
        )
    ax.axhline(0.0, color="0.5", linewidth=0.6)
    ax.set_ylabel("[mm]")
    ax.set_title("ZMP error and its distance to the support edge")
    axes.append(ax)
    ax = fig.add_subplot(grid[2, 0], sharex=axes[0])
    robot = rec.robot()
    wrench = np.asarray(rec["foot_wrench"])
    for j, (name, colour) in enumerate(_FEET):
        ax.plot(t, wrench[:, j, 2], color=colour, linewidth=1.0, label=name)
    ax.axhline(
        robot.mass * robot.gravity, color="gray", linestyle="--", linewidth=0.9, label="weight"
    )
    ax.set_ylabel("[N]")
    ax.set_title("normal force per foot")
    axes.append(ax)
    ax = fig.add_subplot(grid[2, 1], sharex=axes[0])
    err, swinging = _swing_errors(rec)
    for j, (name, colour) in enumerate(_FEET):
        ej = np.where(swinging[:, j], np.linalg.norm(err[:, j, :3], axis=1), np.nan)
        ax.plot(t, 1e3 * ej, color=colour, linewidth=1.0, label=name)
    ax.set_ylabel("[mm]")
    ax.set_title("swing foot position error")
    axes.append(ax)
    ax = fig.add_subplot(grid[2, 2], sharex=axes[0])
    model = robot.model
    names = list(model.joint_names)
    angles = rec.joint_positions()
    pos_use = np.abs(limit_usage(angles, model.lower_limits, model.upper_limits))
    pos_use[:, np.ptp(angles, axis=0) <= 1e-3] = np.nan  # held still (e.g. a closed gripper)
    eff = np.asarray(model.effort_limits)
    eff_use = np.abs(limit_usage(np.asarray(rec["tau"]), -eff, eff))
    for use, colour, what in ((pos_use, "tab:blue", "position"), (eff_use, "tab:green", "torque")):
        if np.isfinite(use).any():
            filled = np.nan_to_num(use, nan=-np.inf)
            worst = filled.max(axis=1)
            j = int(np.argmax(filled.max(axis=0)))
            ax.plot(
                t, 100 * worst, color=colour, linewidth=1.0, label=f"{what} (worst: {names[j]})"
            )
    ax.axhline(100, color="tab:red", linestyle="--", linewidth=0.9, label="limit")
    ax.set_ylabel("[% of the way to a limit]")
    ax.set_title("closest joint to its limit (of those that moved)")
    axes.append(ax)
    for ax in axes:
        _events(ax, rec)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="upper right", fontsize="small", ncols=2)
    for ax in axes[3:]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title or f"{rec.name}: overview of the walk")
    return _save(fig, path, dpi)
