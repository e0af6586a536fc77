"""Figures of walking patterns, written as PNG files (headless).

The functions take a trajectory by duck typing: any object with the attributes below,
or a mapping with those keys (plain numpy arrays), e.g. the generator's trajectory
object or a ``types.SimpleNamespace`` / ``dict`` built by hand:

* ``time (N,) [s]``
* ``com (N, 2) [m]``, ``zmp (N, 2) [m]`` (generated pattern ZMP),
  ``zmp_ref (N, 2) [m]``
* ``ham (N, 2) [kg m^2/s]`` and ``ham_rate (N, 2) [kg m^2/s^2]`` (general pattern
  only; ``ham_rate`` may be absent)
* ``model`` (optional str, ``"table_cart"`` or ``"general"``), used in default titles.

Figures are built with the object-oriented API (:class:`matplotlib.figure.Figure`) and
rendered by the Agg canvas when saved as PNG: no display is needed, pyplot's global
figure registry is never touched (no figure is left open, nothing leaks across calls)
and the caller's matplotlib backend is not switched by importing this module.
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Polygon
from numpy.typing import NDArray

__all__ = [
    "mark_events",
    "plot_contacts",
    "plot_footprints",
    "plot_general_pattern",
    "plot_joints",
    "plot_overview",
    "plot_predicted_momentum",
    "plot_sweep",
    "plot_swing",
    "plot_table_cart_pattern",
    "plot_walk",
    "plot_walk_footprints",
    "push_spans",
]

FloatArray = NDArray[np.float64]

_ZMP_REF: dict[str, Any] = {
    "color": "black",
    "linestyle": "--",
    "linewidth": 1.2,
    "label": "ZMP reference",
}
_ZMP: dict[str, Any] = {"color": "tab:red", "linewidth": 1.2, "label": "ZMP (generated)"}
_COM: dict[str, Any] = {"color": "tab:blue", "linewidth": 1.5, "label": "COM"}
_AXES = ("x", "y")
_MODEL_NAMES = {"table_cart": "table-cart model", "general": "general model"}


def _get(traj: Any, name: str, *, optional: bool = False) -> FloatArray | None:
    if isinstance(traj, Mapping):
        value = traj.get(name)
    else:
        value = getattr(traj, name, None)
    if value is None:
        if optional:
            return None
        raise ValueError(f"trajectory has no {name!r}")
    return np.asarray(value, dtype=np.float64)


def _series(traj: Any, names: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict[str, Any]:
    """Fetch ``time (N,)`` and the ``(N, 2)`` series ``names``; check their shapes."""
    time = _get(traj, "time")
    assert time is not None
    if time.ndim != 1 or time.shape[0] < 2:
        raise ValueError(f"time must have shape (N,) with N >= 2, got {time.shape}")
    out: dict[str, Any] = {"time": time}
    for name in (*names, *optional):
        value = _get(traj, name, optional=name in optional)
        if value is not None and value.shape != (time.shape[0], 2):
            raise ValueError(f"{name} must have shape ({time.shape[0]}, 2), got {value.shape}")
        out[name] = value
    return out


def _model_name(traj: Any, fallback: str) -> str:
    model = traj.get("model") if isinstance(traj, Mapping) else getattr(traj, "model", None)
    return _MODEL_NAMES.get(str(model), fallback) if model is not None else fallback


def _walk(log: Any) -> Any:
    """A walk as :class:`gzmp.viewer.WalkRecord` (every form :func:`gzmp.viewer.load` reads)."""
    from gzmp.viewer.source import load

    return load(log)


def _save(fig: Figure, path: str | os.PathLike[str], dpi: int) -> pathlib.Path:
    out = pathlib.Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png", dpi=dpi)
    fig.clear()
    return out


def push_spans(t: FloatArray, force: FloatArray, gap: float = 0.05) -> list[tuple[float, float]]:
    """The stretches ``[(start, end)]`` [s] of a non-zero horizontal external force
    ``force (N, 3)`` at times ``t (N,)``, those less than ``gap`` [s] apart merged (a random
    disturbance resampled every few ms is one stretch)."""
    on = np.linalg.norm(np.asarray(force)[:, :2], axis=1) > 0
    if not on.any():
        return []
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    spans = [[float(t[starts[0]]), float(t[ends[0]]) + dt]]
    for a, b in zip(starts[1:], ends[1:], strict=True):
        if t[a] - spans[-1][1] <= gap:
            spans[-1][1] = float(t[b]) + dt
        else:
            spans.append([float(t[a]), float(t[b]) + dt])
    return [(a, b) for a, b in spans]


def mark_events(
    ax: Axes,
    spans: list[tuple[float, float]],
    replans: list[float] = (),  # type: ignore[assignment]
    fell_at: float | None = None,
) -> None:
    """Shades the pushes ``spans`` (gold), draws the replans (purple, dotted) and the fall (red)
    on a time axis; labelled once for a legend."""
    for i, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="gold", alpha=0.18, linewidth=0, label="push" if i == 0 else None)
    for i, at in enumerate(replans):
        ax.axvline(
            at, color="tab:purple", linestyle=":", linewidth=1.0,
            label="replan" if i == 0 else None,
        )  # fmt: skip
    if fell_at is not None:
        ax.axvline(fell_at, color="red", linewidth=1.2, label="fall")


def _zmp_com_row(axes: NDArray[Any], d: dict[str, Any]) -> None:
    for j, ax in enumerate(axes):
        ax.plot(d["time"], d["zmp_ref"][:, j], **_ZMP_REF)
        ax.plot(d["time"], d["zmp"][:, j], **_ZMP)
        ax.plot(d["time"], d["com"][:, j], **_COM)
        ax.set_ylabel(f"{_AXES[j]} [m]")
        ax.set_title(f"ZMP and COM, {_AXES[j]}")


def _error_row(axes: NDArray[Any], d: dict[str, Any]) -> None:
    error_mm = 1e3 * (d["zmp"] - d["zmp_ref"])
    for j, ax in enumerate(axes):
        ax.plot(
            d["time"],
            error_mm[:, j],
            color="tab:red",
            linewidth=1.0,
            label=f"$p_{_AXES[j]} - p_{{d,{_AXES[j]}}}$",
        )
        ax.axhline(0.0, color="gray", linewidth=0.6)
        ax.set_ylabel(f"ZMP error {_AXES[j]} [mm]")
        ax.set_title(f"ZMP error (generated - reference), {_AXES[j]}")


def _finish(fig: Figure, axes: NDArray[Any], title: str) -> None:
    for ax in axes.flat:
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(loc="best", fontsize="small")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)


def plot_table_cart_pattern(
    traj: Any,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """The paper's Fig. 2: ZMP reference, generated ZMP and COM; ZMP error.

    Columns x and y; row 1: ``zmp_ref``, ``zmp`` and ``com`` [m] against ``time`` [s];
    row 2: ``zmp - zmp_ref`` [mm]. ``traj`` needs ``time (N,)`` and ``com``, ``zmp``,
    ``zmp_ref``, each ``(N, 2)``.

    Returns:
        The PNG path written (parent directories are created).
    """
    d = _series(traj, ("com", "zmp", "zmp_ref"))
    fig = Figure(figsize=(11.0, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, squeeze=False)
    _zmp_com_row(axes[0], d)
    _error_row(axes[1], d)
    default = f"ZMP preview control ({_model_name(traj, 'table-cart model')})"
    _finish(fig, axes, title or default)
    return _save(fig, path, dpi)


def plot_general_pattern(
    traj: Any,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """The paper's Fig. 3 (general ZMP preview control, e.g. lambda_H = 10).

    Columns x and y; rows: (a) ``zmp_ref``, ``zmp`` and ``com`` [m]; (b) generated HAM
    ``ham`` [kg m^2/s]; its rate ``ham_rate`` [kg m^2/s^2] (row omitted when ``traj``
    has none); ZMP error ``zmp - zmp_ref`` [mm]. All against ``time (N,)`` [s].

    Returns:
        The PNG path written (parent directories are created).
    """
    d = _series(traj, ("com", "zmp", "zmp_ref", "ham"), optional=("ham_rate",))
    has_rate = d["ham_rate"] is not None
    rows = 4 if has_rate else 3
    fig = Figure(figsize=(11.0, 2.6 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, 2, sharex=True, squeeze=False)
    _zmp_com_row(axes[0], d)
    for j, ax in enumerate(axes[1]):
        ax.plot(d["time"], d["ham"][:, j], color="tab:green", label=f"$H_{_AXES[j]}$")
        ax.set_ylabel(f"$H_{_AXES[j]}$ [kg m$^2$/s]")
        ax.set_title(f"generated HAM about the COM, {_AXES[j]}")
    if has_rate:
        for j, ax in enumerate(axes[2]):
            ax.plot(
                d["time"],
                d["ham_rate"][:, j],
                color="tab:olive",
                label=rf"$\dot H_{_AXES[j]}$",
            )
            ax.set_ylabel(rf"$\dot H_{_AXES[j]}$ [kg m$^2$/s$^2$]")
            ax.set_title(f"generated HAM rate, {_AXES[j]}")
    _error_row(axes[-1], d)
    _finish(fig, axes, title or "General ZMP preview control")
    return _save(fig, path, dpi)


def _draw_feet(ax: Axes, plan: Any) -> list[Patch]:
    steps = plan.footsteps()
    length, width = float(plan.foot_length), float(plan.foot_width)
    half = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float) * [
        length / 2,
        width / 2,
    ]
    colours = {1: "tab:cyan", -1: "tab:orange"}
    for k in range(len(steps.yaw)):
        c, s = np.cos(steps.yaw[k]), np.sin(steps.yaw[k])
        corners = steps.position[k] + half @ np.array([[c, -s], [s, c]]).T
        side = int(steps.side[k])
        ax.add_patch(
            Polygon(
                corners,
                closed=True,
                facecolor=colours[side],
                alpha=0.25,
                edgecolor=colours[side],
                linewidth=1.0,
            )
        )
        # footstep index just outside the sole, on the foot's outer side
        outward = side * (0.5 * width + 0.015) * np.array([-s, c])
        ax.annotate(
            str(k),
            steps.position[k] + outward,
            fontsize=7,
            ha="center",
            va="center",
            color="dimgray",
        )
    return [
        Patch(facecolor=colours[1], alpha=0.4, label="left foot"),
        Patch(facecolor=colours[-1], alpha=0.4, label="right foot"),
    ]


def plot_footprints(
    plan: Any,
    traj: Any | None,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """Top view (the paper's Fig. 6): footprints, ZMP reference, generated ZMP, COM.

    ``plan`` is a :class:`gzmp.footsteps.FootstepPlan` (or anything with
    ``footsteps()``, ``foot_length`` and ``foot_width``); sole boxes are numbered by
    footstep index. ``traj`` supplies ``zmp_ref``, ``zmp`` and ``com`` ``(N, 2)`` [m];
    with ``traj=None`` only the footprints and the plan's ZMP reference (at 5 ms) are
    drawn. Axes x [m], y [m] at equal aspect.

    Returns:
        The PNG path written (parent directories are created).
    """
    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    ax = fig.subplots()
    handles: list[Any] = _draw_feet(ax, plan)
    if traj is None:
        (line,) = ax.plot(*plan.zmp_reference(0.005).T, **_ZMP_REF)
        handles.append(line)
    else:
        d = _series(traj, ("com", "zmp", "zmp_ref"))
        for key, style in (("zmp_ref", _ZMP_REF), ("zmp", _ZMP), ("com", _COM)):
            (line,) = ax.plot(d[key][:, 0], d[key][:, 1], **style)
            handles.append(line)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(handles=handles, loc="best", fontsize="small")
    if title is None:
        title = "Footprints" if traj is None else f"Footprints ({_model_name(traj, 'pattern')})"
    ax.set_title(title)
    return _save(fig, path, dpi)


def plot_predicted_momentum(
    time: Any,
    predicted_ham: Any,
    zmp_offset: Any,
    pattern_ham: Any,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """The legs' angular momentum predicted from the plan against the general pattern's.

    Columns x and y; rows: predicted HAM of the whole robot ``predicted_ham (N, 2)`` and the
    generated pattern's ``pattern_ham (N, 2)`` [kg m^2/s]; the ZMP offset it causes,
    ``zmp_offset (N, 2)`` = S Ḣ/(M g) [mm]. Against ``time (N,)`` [s].

    Returns:
        The PNG path written (parent directories are created).
    """
    t = np.asarray(time, dtype=np.float64)
    series = {
        "predicted_ham": np.asarray(predicted_ham, dtype=np.float64),
        "zmp_offset": np.asarray(zmp_offset, dtype=np.float64),
        "pattern_ham": np.asarray(pattern_ham, dtype=np.float64),
    }
    for name, value in series.items():
        if value.shape != (t.shape[0], 2):
            raise ValueError(f"{name} must have shape ({t.shape[0]}, 2), got {value.shape}")
    fig = Figure(figsize=(11.0, 6.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True, squeeze=False)
    for j, ax in enumerate(axes[0]):
        ax.plot(t, series["predicted_ham"][:, j], color="tab:purple", label="predicted (legs)")
        ax.plot(t, series["pattern_ham"][:, j], color="tab:green", label="general pattern")
        ax.set_ylabel(f"$H_{_AXES[j]}$ [kg m$^2$/s]")
        ax.set_title(f"HAM about the COM, {_AXES[j]}")
    for j, ax in enumerate(axes[1]):
        ax.plot(t, 1e3 * series["zmp_offset"][:, j], color="tab:orange", label="$S\\dot H/(Mg)$")
        ax.set_ylabel(f"ZMP offset {_AXES[j]} [mm]")
        ax.set_title(f"ZMP shift of the predicted HAM, {_AXES[j]}")
    _finish(fig, axes, title or "Angular momentum predicted from the walking plan")
    return _save(fig, path, dpi)


def plot_walk(
    log: Any,
    path: str | os.PathLike[str],
    title: str,
    *,
    every: int = 5,
    dpi: int = 110,
) -> pathlib.Path:
    """Time series of a closed-loop walk (the paper's Figs. 5, 7, 9): desired vs measured
    ZMP, their difference, COM reference vs actual, HAM target vs actual, x and y.

    ``log``: a walk in any form :func:`gzmp.viewer.load` reads (the mapping
    ``gzmp.walking.run`` returns: ``t (N,)``, ``zmp``, ``zmp_ref``, ``com``, ``com_ref``,
    ``ham``, ``ham_ref``, ``external_force``; a ``.npz`` path; a :class:`gzmp.Walk`); every
    ``every``-th sample is drawn. The push / disturbance, when present, is shaded; replans are
    dotted vertical lines, a fall a red one.
    """
    log = _walk(log)
    t = np.asarray(log["t"])[::every]
    sl = slice(None, None, every)
    fig = Figure(figsize=(12.0, 10.5), layout="constrained")
    axes = fig.subplots(4, 2, sharex=True)
    spans = push_spans(np.asarray(log["t"]), np.asarray(log["external_force"]))
    for j in range(2):
        ax = axes[0, j]
        ax.plot(t, log["zmp"][sl, j], color="tab:red", linewidth=0.8, label="ZMP (measured)")
        ax.plot(t, log["zmp_ref"][sl, j], **_ZMP_REF)
        ax.set_ylabel(f"ZMP {_AXES[j]} [m]")
        ax = axes[1, j]
        error_mm = 1e3 * (log["zmp"][sl, j] - log["zmp_ref"][sl, j])
        ax.plot(t, error_mm, color="tab:red", linewidth=0.7, label="measured - desired")
        ax.axhline(0.0, color="gray", linewidth=0.6)
        ax.set_ylabel(f"ZMP error {_AXES[j]} [mm]")
        ax = axes[2, j]
        ax.plot(t, log["com_ref"][sl, j], **{**_ZMP_REF, "label": "COM reference"})
        ax.plot(t, log["com"][sl, j], **_COM)
        ax.set_ylabel(f"COM {_AXES[j]} [m]")
        ax = axes[3, j]
        ax.plot(t, log["ham_ref"][sl, j], **{**_ZMP_REF, "label": "HAM target"})
        ax.plot(t, log["ham"][sl, j], color="tab:green", linewidth=1.0, label="HAM (measured)")
        ax.set_ylabel(f"H_{_AXES[j]} [kg m²/s]")
        for ax in axes[:, j]:
            mark_events(ax, spans, [r["time"] for r in log.replans], log.fell_at)
    _finish(fig, axes, title)
    return _save(fig, path, dpi)


def plot_walk_footprints(
    plan: Any,
    log: Any,
    path: str | os.PathLike[str],
    title: str,
    *,
    dpi: int = 120,
) -> pathlib.Path:
    """Top view of a closed-loop walk (the paper's Figs. 6, 8, 10): footprints, ZMP
    reference, measured ZMP and COM paths; the COM where the walk replanned is marked.
    ``plan``: the plan walked (``footsteps()``, ``foot_length``, ``foot_width``); ``log``: a
    walk in any form :func:`gzmp.viewer.load` reads."""
    log = _walk(log)
    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    ax = fig.subplots()
    handles: list[Any] = _draw_feet(ax, plan)
    (line,) = ax.plot(*np.asarray(log["zmp_ref"]).T, **_ZMP_REF)
    handles.append(line)
    (line,) = ax.plot(
        *np.asarray(log["zmp"]).T, color="tab:red", linewidth=0.6, label="ZMP (measured)"
    )
    handles.append(line)
    (line,) = ax.plot(*np.asarray(log["com"])[:, :2].T, **_COM)
    handles.append(line)
    replans = log.replans
    if replans:
        at = np.searchsorted(np.asarray(log["t"]), [r["time"] for r in replans])
        at = np.minimum(at, len(log["t"]) - 1)
        (line,) = ax.plot(
            *np.asarray(log["com"])[at, :2].T, "x", color="tab:purple", markersize=8,
            markeredgewidth=2, linestyle="none", label="replan",
        )  # fmt: skip
        handles.append(line)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, linewidth=0.4, alpha=0.6)
    ax.legend(handles=handles, loc="best", fontsize="small")
    ax.set_title(title)
    return _save(fig, path, dpi)


def plot_sweep(
    rows: Any,
    key: str,
    path: str | os.PathLike[str],
    title: str | None = None,
    *,
    dpi: int = 110,
) -> pathlib.Path:
    """A sweep's measured ZMP error and the pattern's angular momentum against one swept
    ``key`` (e.g. ``"generator.lambda_h"``): the median over the other keys (seeds …) with
    their range, and the share of runs that fell. ``rows``: as :func:`gzmp.sweep` returns."""
    good = [r for r in rows if not r.get("error")]
    xs = sorted({r[key] for r in good})
    if not xs:
        raise ValueError(f"no successful run to plot against {key!r}")
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    ax_zmp, ax_ham = fig.subplots(1, 2)
    stats: dict[str, list[tuple[float, float, float]]] = {}
    for metric in ("zmp_error_rms_m", "zmp_error_max_m", "pattern_ham_max", "ham_max"):
        stats[metric] = []
        for x in xs:
            v = np.array([r[metric] for r in good if r[key] == x], dtype=float)
            stats[metric].append((np.median(v), v.min(), v.max()))
    fell = [np.mean([bool(r["fell"]) for r in good if r[key] == x]) for x in xs]
    for metric, label, colour in (
        ("zmp_error_max_m", "max", "tab:red"),
        ("zmp_error_rms_m", "RMS", "tab:orange"),
    ):
        med, lo, hi = (np.array(c) * 1e3 for c in zip(*stats[metric], strict=True))
        ax_zmp.plot(xs, med, "o-", color=colour, label=f"ZMP error {label} (median)")
        ax_zmp.fill_between(xs, lo, hi, color=colour, alpha=0.2, label=f"{label}: range")
    ax_zmp.set_ylabel("measured ZMP error [mm]")
    ax_zmp.set_title("ZMP tracking")
    for metric, label, colour in (
        ("pattern_ham_max", "pattern (generated)", "tab:green"),
        ("ham_max", "measured (whole body)", "tab:gray"),
    ):
        med, lo, hi = (np.array(c) for c in zip(*stats[metric], strict=True))
        ax_ham.plot(xs, med, "o-", color=colour, label=f"max |H|, {label}")
        ax_ham.fill_between(xs, lo, hi, color=colour, alpha=0.2)
    ax_ham.set_yscale("log")
    ax_ham.set_ylabel("max |H| [kg·m²/s]")
    ax_ham.set_title("angular momentum")
    for ax in (ax_zmp, ax_ham):
        ax.set_xlabel(key)
        if all(isinstance(x, int | float) and x > 0 for x in xs):
            ax.set_xscale("log")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(fontsize="small")
    n = len(good) // len(xs)
    fell_text = ", ".join(f"{f:.0%}" for f in fell)
    fig.suptitle(title or f"sweep over {key}: {n} runs per value; fell: {fell_text}")
    return _save(fig, path, dpi)


# the figures of one walk beyond the paper's live in gzmp.walk_figures (it draws on the helpers
# above); these load it on first use


def plot_overview(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """One figure of a walk (:func:`gzmp.walk_figures.plot_overview`)."""
    from gzmp import walk_figures

    return walk_figures.plot_overview(walk, path, title, dpi=dpi)


def plot_contacts(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """Each foot's contact forces and CoP (:func:`gzmp.walk_figures.plot_contacts`)."""
    from gzmp import walk_figures

    return walk_figures.plot_contacts(walk, path, title, dpi=dpi)


def plot_joints(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """Every joint against its limits (:func:`gzmp.walk_figures.plot_joints`)."""
    from gzmp import walk_figures

    return walk_figures.plot_joints(walk, path, title, dpi=dpi)


def plot_swing(
    walk: Any, path: str | os.PathLike[str], title: str | None = None, *, dpi: int = 100
) -> pathlib.Path:
    """The swing feet's tracking (:func:`gzmp.walk_figures.plot_swing`)."""
    from gzmp import walk_figures

    return walk_figures.plot_swing(walk, path, title, dpi=dpi)
