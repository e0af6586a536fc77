"""The 3D replay of a walk in the browser, on viser (:class:`Viewer`).

The server holds the whole log and sends a browser only what the current instant shows: the
placements of the robot's links (computed once for every sample with :meth:`gzmp.Model.
frame_placement`), the ZMP, COM and contact-force markers, the support polygon. The traces and
footprints are sent once. So a frame costs the same on an 11,000-sample log as on a short one.

Colours: left foot cyan, right foot orange (as the figures); desired ZMP black, measured ZMP red,
COM blue, pushes gold, replans purple.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gzmp.errors import InvalidArgumentError, ModelWarning
from gzmp.viewer import meshes
from gzmp.viewer.source import WalkRecord

__all__ = ["SPEEDS", "Viewer"]

FloatArray = NDArray[np.float64]

SPEEDS = ("0.1×", "0.25×", "0.5×", "1×", "2×", "4×")
"""The playback speeds offered (simulated seconds per wall second)."""

_FPS = 30.0
_STILL = 1e-4
"""A body that moved less than this since the frame last sent [m, and quaternion components:
0.2 mrad] is not sent again."""
_LEFT, _RIGHT = (23, 190, 207), (255, 127, 14)  # tab:cyan, tab:orange
_REF, _ZMP, _COM = (20, 20, 20), (214, 39, 40), (31, 119, 180)
_PUSH, _REPLAN, _FALL = (200, 150, 0), (148, 103, 189), (200, 0, 0)
_SUPPORT = (44, 160, 44)


def quaternions_wxyz(r: FloatArray) -> FloatArray:
    """``(…, 4)`` unit quaternions (w, x, y, z) of rotation matrices ``(…, 3, 3)``."""
    r = np.asarray(r, dtype=np.float64)
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    q = np.empty((*r.shape[:-2], 4))
    q[..., 0] = np.sqrt(np.maximum(0.0, 1.0 + m00 + m11 + m22)) / 2
    q[..., 1] = np.sqrt(np.maximum(0.0, 1.0 + m00 - m11 - m22)) / 2
    q[..., 2] = np.sqrt(np.maximum(0.0, 1.0 - m00 + m11 - m22)) / 2
    q[..., 3] = np.sqrt(np.maximum(0.0, 1.0 - m00 - m11 + m22)) / 2
    q[..., 1] = np.copysign(q[..., 1], r[..., 2, 1] - r[..., 1, 2])
    q[..., 2] = np.copysign(q[..., 2], r[..., 0, 2] - r[..., 2, 0])
    q[..., 3] = np.copysign(q[..., 3], r[..., 1, 0] - r[..., 0, 1])
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _inverse(m: FloatArray) -> FloatArray:
    """``(…, 4, 4)`` inverses of rigid transforms."""
    out = np.zeros_like(m)
    rt = np.swapaxes(m[..., :3, :3], -1, -2)
    out[..., :3, :3] = rt
    out[..., :3, 3] = -(rt @ m[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def _node(name: str) -> str:
    """A URDF name as one level of viser's scene tree ("/" separates levels)."""
    return name.replace("/", "_") or "_"


@dataclass(frozen=True)
class _Event:
    time: float
    kind: str  # "push", "replan", "fall"
    text: str
    where: FloatArray  # (3,) [m] a point on the ground to mark


class Viewer:
    """A replay of ``record`` served on ``http://host:port`` (viser's web client; every asset
    comes from the Python package, nothing from the network).

    ``port``: the port asked for (0: any free one; a busy one: the next free, as viser does);
    :attr:`url` is the one served. The scene is built after the server starts, so the URL is
    known at once and a browser that connects early sees it fill. :meth:`seek`,
    :meth:`play`, :meth:`pause` and :attr:`time` drive it from Python as the GUI does;
    :meth:`stop` ends it.
    """

    def __init__(self, record: WalkRecord, *, host: str = "127.0.0.1", port: int = 8080) -> None:
        try:
            import viser
        except ImportError:  # pragma: no cover - the extra is installed in tests
            raise ImportError("the 3D viewer needs viser: pip install 'gzmp[viewer]'") from None
        self.record = record
        self._lock = threading.RLock()
        self._stopped = threading.Event()
        self._ready = threading.Event()
        self._shown = -1
        self._want: int | None = None
        self._wake = threading.Condition()
        self._nodes: dict[str, list[Any]] = {"traces": [], "footprints": [], "events": []}
        self._playing = False
        self._speed = 1.0
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner: the URL is ours to print
            self._server = viser.ViserServer(
                host=host, port=port, label=f"gzmp · {record.name}", verbose=False
            )
        self.url = f"http://{host}:{self._server.get_port()}"
        self._builder = threading.Thread(target=self._build, name="gzmp-viewer-build", daemon=True)
        self._player: threading.Thread | None = None
        self._error: BaseException | None = None

    # -- public -----------------------------------------------------------------------------

    def start(self) -> Viewer:
        """Builds the scene (in a thread) and starts the playback clock; returns self."""
        self._builder.start()
        return self

    def wait_ready(self, timeout: float | None = None) -> bool:
        """Waits until the scene is built (True), or ``timeout`` [s] passes (False); raises what
        building it raised."""
        ok = self._ready.wait(timeout)
        if self._error is not None:
            raise self._error
        return ok

    @property
    def time(self) -> float:
        """[s] the instant shown."""
        return float(self.record.t[max(self._shown, 0)])

    @property
    def playing(self) -> bool:
        return self._playing

    def seek(self, t: float, timeout: float = 10.0) -> None:
        """Shows instant ``t`` [s] (the nearest sample); returns once it is sent."""
        self.wait_ready()
        t = float(min(max(t, self._t0), self._t1))
        self._time_slider.value = t
        k = self.record.index(t)
        self._request(k)
        deadline = time.monotonic() + timeout
        with self._wake:
            while self._shown != k and time.monotonic() < deadline and not self._stopped.is_set():
                self._wake.wait(0.05)

    def play(self, speed: float | None = None) -> None:
        """Plays from the instant shown, at ``speed`` (simulated per wall second)."""
        self.wait_ready()
        if speed is not None:
            if not (speed > 0 and math.isfinite(speed)):
                raise InvalidArgumentError(f"speed must be positive, got {speed}")
            self._speed = float(speed)
        self._set_playing(True)

    def pause(self) -> None:
        self.wait_ready()
        self._set_playing(False)

    def stop(self) -> None:
        """Stops the playback and the server (idempotent)."""
        if self._stopped.is_set():
            return
        self._stopped.set()
        with self._wake:
            self._wake.notify_all()
        for thread in (self._player, getattr(self, "_renderer", None)):
            if thread is not None:
                thread.join(timeout=2.0)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's "Server stopped"
            self._server.stop()

    def wait(self) -> None:
        """Blocks until :meth:`stop` (from another thread) or Ctrl-C (then stops)."""
        try:
            while not self._stopped.wait(0.2):
                if self._error is not None:
                    raise self._error
        finally:
            self.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- building ---------------------------------------------------------------------------

    def _build(self) -> None:
        try:
            self._build_scene()
            self._ready.set()
            self._player = threading.Thread(
                target=self._play_loop, name="gzmp-viewer-play", daemon=True
            )
            self._player.start()
            self._renderer = threading.Thread(
                target=self._render_loop, name="gzmp-viewer-render", daemon=True
            )
            self._renderer.start()
        except BaseException as e:  # surfaced by wait()/wait_ready()
            self._error = e
            self._ready.set()

    def _build_scene(self) -> None:
        rec, server = self.record, self._server
        robot = rec.robot()
        model = robot.model
        t = rec.t
        self._t0, self._t1 = float(t[0]), float(t[-1])
        q = np.ascontiguousarray(rec["q"], dtype=np.float64)
        base0 = q[0, :3]
        self._scale = float(max(robot.com_height, 0.1))  # [m] the robot's size
        self._weight = float(robot.mass * robot.gravity)
        server.scene.set_up_direction("+z")
        self._status = server.gui.add_markdown("Loading the robot …")
        self._build_camera(base0)
        self._build_ground()
        self._build_robot(rec, model, q)
        self._build_traces()
        self._build_footprints()
        self._build_markers()
        self._events = self._find_events()
        self._build_event_marks()
        self._build_gui()
        self._show(0, force=True)

    def _build_camera(self, base0: FloatArray) -> None:
        s = self._scale
        look = np.array([base0[0] + 0.3 * s, base0[1], 0.75 * s])
        cam = self._server.initial_camera
        cam.look_at = tuple(look)
        cam.position = tuple(look + s * np.array([1.0, -2.3, 0.8]))
        cam.up = (0.0, 0.0, 1.0)
        self._follow_origin = base0[:2].copy()

    def _xy_extent(self) -> tuple[FloatArray, FloatArray]:
        rec = self.record
        pts = [rec["com"][:, :2], rec["zmp_ref"]]
        if rec.footholds is not None:
            pts.append(rec.footholds.position)
        allp = np.concatenate([p[np.all(np.isfinite(p), axis=1)] for p in pts])
        return allp.min(axis=0), allp.max(axis=0)

    def _build_ground(self) -> None:
        lo, hi = self._xy_extent()
        pad = 1.5 * self._scale
        centre = (lo + hi) / 2
        size = hi - lo + 2 * pad
        cell = 0.1 if self._scale < 0.6 else 0.25
        self._server.scene.add_grid(
            "/ground",
            width=float(size[0]),
            height=float(size[1]),
            plane="xy",
            cell_size=cell,
            section_size=1.0,
            position=(float(centre[0]), float(centre[1]), 0.0),
            shadow_opacity=0.2,
        )

    def _build_robot(self, rec: WalkRecord, model: Any, q: FloatArray) -> None:
        """The robot as a tree of scene nodes, one per body, each placed relative to its
        parent body (so a frame updates only the bodies whose joints moved, and the base), with
        each link's meshes under its body (a link merged into its body by a fixed joint at its
        fixed placement)."""
        shapes = meshes.link_shapes(rec.urdf_xml())
        try:
            urdf_dir = rec.urdf_path().parent
        except (InvalidArgumentError, OSError):
            urdf_dir = None
        dirs = rec.package_dirs()
        bodies, parents = list(model.body_names), list(model.body_parents)
        body_of = dict(zip(model.frame_names, model.frame_bodies, strict=True))
        body_of.update({b: i for i, b in enumerate(bodies)})
        world = np.stack(
            [np.asarray(model.frame_placement(q, b)).reshape(len(q), 4, 4) for b in bodies], axis=1
        )  # (N, B, 4, 4)
        relative = world.copy()
        for i, p in enumerate(parents):
            if p >= 0:
                relative[:, i] = _inverse(world[:, p]) @ world[:, i]
        self._body_pos = relative[..., :3, 3].astype(np.float32)  # (N, B, 3)
        self._body_wxyz = quaternions_wxyz(relative[..., :3, :3]).astype(np.float32)  # (N, B, 4)
        scene = self._server.scene
        paths: list[str] = []
        self._bodies = []
        for i, name in enumerate(bodies):
            path = (paths[parents[i]] if parents[i] >= 0 else "/robot") + f"/{_node(name)}"
            paths.append(path)
            self._bodies.append(
                scene.add_frame(
                    path, show_axes=False, position=tuple(self._body_pos[0, i]),
                    wxyz=tuple(self._body_wxyz[0, i]),
                )
            )  # fmt: skip
        self._sent_pos = self._body_pos[0].copy()
        self._sent_wxyz = self._body_wxyz[0].copy()
        problems: list[str] = []
        missing = [link for link in shapes if link not in body_of or body_of[link] < 0]
        drawn = 0
        for link, link_shapes in shapes.items():
            if link in missing:
                continue
            glb, probs = meshes.link_glb(link_shapes, urdf_dir, dirs)
            problems += probs
            if glb is None:
                continue
            b = body_of[link]
            fixed = _inverse(world[0, b]) @ np.asarray(model.frame_placement(q[0], link))
            scene.add_glb(
                f"{paths[b]}/{_node(link)}.visual", glb, position=tuple(fixed[:3, 3]),
                wxyz=tuple(quaternions_wxyz(fixed[:3, :3])),
            )  # fmt: skip
            drawn += 1
        if missing:
            problems.append(f"links not in the model (skipped): {', '.join(missing[:6])}")
        if problems:
            warnings.warn(
                f"{rec.source}: the viewer drew the robot without {len(problems)} shapes: "
                + "; ".join(problems[:6]),
                ModelWarning,
                stacklevel=2,
            )
        if not drawn:
            raise InvalidArgumentError(f"{rec.source}: the robot's URDF has no shape to draw")
        self._base_xy = np.asarray(q[:, :2], dtype=np.float64)
        self.links_drawn = drawn

    def _show_robot(self, k: int) -> None:
        """Sends the placements of the bodies that moved since the last frame sent."""
        pos, wxyz = self._body_pos[k], self._body_wxyz[k]
        moved = (np.abs(pos - self._sent_pos).max(axis=1) > _STILL) | (
            np.abs(wxyz - self._sent_wxyz).max(axis=1) > _STILL
        )
        for i in np.flatnonzero(moved):
            handle = self._bodies[i]
            handle.position = pos[i]
            handle.wxyz = wxyz[i]
        self._sent_pos[moved], self._sent_wxyz[moved] = pos[moved], wxyz[moved]

    def _segments(self, xy: FloatArray, every: int, z: float) -> NDArray[np.float32]:
        p = xy[::every]
        if len(xy) and (len(xy) - 1) % every:
            p = np.vstack([p, xy[-1:]])
        seg = np.stack([p[:-1], p[1:]], axis=1)
        seg = seg[np.all(np.isfinite(seg), axis=(1, 2))]
        out = np.zeros((len(seg), 2, 3), dtype=np.float32)
        out[..., :2] = seg
        out[..., 2] = z
        return out

    def _build_traces(self) -> None:
        rec = self.record
        every = max(1, len(rec) // 2500)
        w = 0.012 * self._scale
        for name, xy, colour, z in (
            ("zmp_ref", rec["zmp_ref"], _REF, 0.002),
            ("zmp", rec["zmp"], _ZMP, 0.003),
            ("com", rec["com"][:, :2], _COM, 0.004),
        ):
            seg = self._segments(np.asarray(xy, dtype=np.float64), every, z)
            if len(seg):
                self._nodes["traces"].append(
                    self._server.scene.add_line_segments(
                        f"/traces/{name}", seg, colour, thickness=w
                    )
                )

    def _sole_outline(self, centre: FloatArray, yaw: float, z: float) -> FloatArray:
        length, width = self.record.sole_size
        half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float) * [length / 2, width / 2]
        c, s = math.cos(yaw), math.sin(yaw)
        corners = centre[:2] + half @ np.array([[c, -s], [s, c]]).T
        loop = np.concatenate([corners, corners[:1]])
        seg = np.zeros((4, 2, 3))
        seg[:, 0, :2], seg[:, 1, :2] = loop[:-1], loop[1:]
        seg[..., 2] = z
        return seg

    def _build_footprints(self) -> None:
        rec, scene = self.record, self._server.scene
        w = 0.008 * self._scale
        holds = rec.footholds
        if holds is not None:
            for side, colour in ((1, _LEFT), (-1, _RIGHT)):
                sel = np.flatnonzero(holds.side == side)
                if not len(sel):
                    continue
                seg = np.concatenate(
                    [self._sole_outline(holds.position[k], holds.yaw[k], 0.001) for k in sel]
                ).astype(np.float32)
                name = "left" if side == 1 else "right"
                self._nodes["footprints"].append(
                    scene.add_line_segments(f"/footprints/planned/{name}", seg, colour, thickness=w)
                )
            for k in range(len(holds)):
                offset = holds.side[k] * 0.5 * rec.sole_size[1] * 1.6
                c, s = math.cos(holds.yaw[k]), math.sin(holds.yaw[k])
                p = holds.position[k] + offset * np.array([-s, c])
                label = scene.add_label(
                    f"/footprints/index/{k}", str(k), position=(p[0], p[1], 0.002),
                    font_screen_scale=0.7,
                )  # fmt: skip
                self._nodes["footprints"].append(label)
        # walked: each foot's sole where it rests, at the middle of every stance on the ground
        poses = rec.sole_poses()
        length, width = rec.sole_size
        for j, (name, colour) in enumerate((("left", _LEFT), ("right", _RIGHT))):
            for k in self._stance_midpoints(j):
                m = poses[k, j]
                box = scene.add_box(
                    f"/footprints/walked/{name}/{k}",
                    colour,
                    dimensions=(length, width, 0.004),
                    opacity=0.45,
                    position=tuple(m[:3, 3] + m[:3, :3] @ [0.0, 0.0, 0.002]),
                    wxyz=tuple(quaternions_wxyz(m[:3, :3])),
                    cast_shadow=False,
                )
                self._nodes["footprints"].append(box)

    def _stance_midpoints(self, foot: int) -> list[int]:
        """Sample indices at the middle of each stretch where ``foot`` bears weight."""
        rec = self.record
        wrench = rec.get("foot_wrench")
        if wrench is not None:
            on = wrench[:, foot, 2] > 0.05 * self._weight
        else:
            on = np.asarray(rec["contact"][:, foot], dtype=bool)
        edges = np.diff(np.concatenate([[0], on.astype(np.int8), [0]]))
        starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
        keep = (ends - starts) * rec.dt > 0.05
        return [int((a + b) // 2) for a, b in zip(starts[keep], ends[keep], strict=True)]

    def _build_markers(self) -> None:
        scene, s = self._server.scene, self._scale
        r = 0.025 * s
        self._zmp_dot = scene.add_icosphere("/now/zmp", radius=r, color=_ZMP, position=(0, 0, 0.01))
        self._ref_dot = scene.add_icosphere("/now/zmp_ref", radius=0.8 * r, color=_REF)
        self._com_dot = scene.add_icosphere("/now/com", radius=1.6 * r, color=_COM)
        self._com_ground = scene.add_icosphere("/now/com_ground", radius=0.8 * r, color=_COM)
        shaft, head = 0.012 * s, 0.03 * s
        self._force_scale = 0.5 * s / self._weight  # [m/N]: the robot's weight is 0.5 z_c
        self._force_arrows = [
            scene.add_arrows(
                f"/forces/{name}", np.zeros((1, 2, 3), np.float32), colour,
                shaft_radius=shaft, head_radius=head, head_length=2 * head,
            )
            for name, colour in (("left", _LEFT), ("right", _RIGHT))
        ]  # fmt: skip
        self._push_scale = s / (0.1 * self._weight)  # [m/N]: a tenth of the weight is z_c
        self._push_arrow = scene.add_arrows(
            "/forces/push", np.zeros((1, 2, 3), np.float32), _PUSH,
            shaft_radius=shaft, head_radius=head, head_length=2 * head, visible=False,
        )  # fmt: skip
        self._support = scene.add_line_segments(
            "/now/support_polygon", np.zeros((1, 2, 3), np.float32), _SUPPORT,
            thickness=0.008 * s,
        )  # fmt: skip

    def _find_events(self) -> list[_Event]:
        rec = self.record
        com = rec["com"]
        events = []

        def ground(time_: float) -> FloatArray:
            k = rec.index(time_)
            return np.array([com[k, 0], com[k, 1], 0.0])

        pushes = rec.pushes()
        if len(pushes) <= 12:
            for p in pushes:
                mag = float(np.linalg.norm(p.peak))
                events.append(
                    _Event(
                        p.start,
                        "push",
                        f"push {mag:.1f} N, {p.start:.2f}–{p.end:.2f} s",
                        ground(p.start),
                    )
                )
        else:  # a random disturbance: one event, its span
            mag = max(float(np.linalg.norm(p.peak)) for p in pushes)
            events.append(
                _Event(
                    pushes[0].start, "push",
                    f"disturbance up to {mag:.1f} N, {pushes[0].start:.2f}–{pushes[-1].end:.2f} s",
                    ground(pushes[0].start),
                )
            )  # fmt: skip
        for r in rec.replans:
            at = float(r.get("time", math.nan))
            if math.isfinite(at):
                why = str(r.get("reason", "replan"))
                events.append(_Event(at, "replan", f"replan at {at:.2f} s: {why}", ground(at)))
        if rec.fell_at is not None:
            why = f" ({rec.stop_reason})" if rec.stop_reason else ""
            events.append(
                _Event(
                    rec.fell_at, "fall", f"fell at {rec.fell_at:.2f} s{why}", ground(rec.fell_at)
                )
            )
        return sorted(events, key=lambda e: e.time)

    def _build_event_marks(self) -> None:
        scene = self._server.scene
        colours = {"push": _PUSH, "replan": _REPLAN, "fall": _FALL}
        for k, e in enumerate(self._events):
            dot = scene.add_icosphere(
                f"/events/{k}", radius=0.03 * self._scale, color=colours[e.kind],
                position=(float(e.where[0]), float(e.where[1]), 0.005),
            )  # fmt: skip
            label = scene.add_label(
                f"/events/{k}/label", e.text, position=(0.0, 0.0, 0.06 * self._scale)
            )
            self._nodes["events"] += [dot, label]

    # -- GUI --------------------------------------------------------------------------------

    def _build_gui(self) -> None:
        gui, rec = self._server.gui, self.record
        marks = tuple((round(e.time, 3), e.kind) for e in self._events[:8])
        with gui.add_folder("Timeline"):
            self._play_button = gui.add_button("Play", hint="play / pause (the GUI's clock)")
            self._speed_box = gui.add_dropdown("Speed", SPEEDS, initial_value="1×")
            self._time_slider = gui.add_slider(
                "Time [s]", min=self._t0, max=self._t1, step=rec.dt, initial_value=self._t0,
                marks=marks or None,
            )  # fmt: skip
            self._steps = gui.add_button_group("Step", ("−0.1 s", "−1 ms", "+1 ms", "+0.1 s"))
            self._loop = gui.add_checkbox("Loop", False)
            self._follow = gui.add_checkbox("Follow the robot", True)
        with gui.add_folder("Show"):
            self._toggles = {
                key: gui.add_checkbox(label, True)
                for key, label in (
                    ("robot", "Robot"),
                    ("traces", "ZMP and COM traces"),
                    ("footprints", "Footprints"),
                    ("forces", "Contact forces"),
                    ("now", "ZMP, COM, support polygon"),
                    ("events", "Pushes, replans"),
                )
            }
        if self._events:
            with gui.add_folder("Events"):
                for e in self._events:
                    button = gui.add_button(e.text[:48])
                    button.on_click(self._jump(e.time))
        with gui.add_folder("Walk", expand_by_default=False):
            gui.add_markdown(self._summary())

        self._time_slider.on_update(
            lambda _: self._request(self.record.index(self._time_slider.value))
        )
        self._play_button.on_click(lambda _: self._set_playing(not self._playing))
        self._speed_box.on_update(lambda _: self._set_speed(self._speed_box.value))
        self._steps.on_click(self._on_step)
        for key, box in self._toggles.items():
            box.on_update(self._toggler(key, box))
        self._nodes["robot"] = [self._bodies[0]]  # the root: its subtree hides with it
        self._nodes["forces"] = [*self._force_arrows]
        self._nodes["now"] = [
            self._zmp_dot, self._ref_dot, self._com_dot, self._com_ground, self._support
        ]  # fmt: skip

    def _summary(self) -> str:
        rec = self.record
        robot = rec.robot()
        fell = f"fell at {rec.fell_at:.2f} s" if rec.fell_at is not None else "no fall"
        lines = [
            f"**{rec.name}** — {robot.name}, {robot.mass:.1f} kg, {robot.model.nv - 6} joints",
            f"{len(rec)} samples, {rec.t[-1] - rec.t[0] + rec.dt:.2f} s at "
            f"{1e3 * rec.dt:g} ms; {fell}",
        ]
        m = rec.metrics or {}
        if "zmp_error_rms_m" in m:
            lines.append(f"ZMP error RMS {1e3 * m['zmp_error_rms_m']:.2f} mm")
        lines.append(
            "Arrows: each foot's contact force at its CoP (the robot's weight = "
            f"{0.5 * self._scale:.2f} m); pushes gold."
        )
        return "\n\n".join(lines)

    def _jump(self, at: float) -> Callable[[Any], None]:
        return lambda _: self.seek(max(self._t0, at - 0.2))

    def _toggler(self, key: str, box: Any) -> Callable[[Any], None]:
        def toggle(_: Any) -> None:
            self._set_visible(key, bool(box.value))

        return toggle

    def _set_visible(self, key: str, visible: bool) -> None:
        with self._lock:
            for h in self._nodes.get(key, ()):
                h.visible = visible
            self._show(self._shown, force=True)

    def _set_playing(self, playing: bool) -> None:
        if playing and self.record.index(self._time_slider.value) >= len(self.record) - 1:
            self._time_slider.value = self._t0
        self._playing = playing
        self._play_button.label = "Pause" if playing else "Play"

    def _set_speed(self, label: str) -> None:
        self._speed = float(label.rstrip("×"))

    def _on_step(self, event: Any) -> None:
        step = {"−0.1 s": -0.1, "−1 ms": -0.001, "+1 ms": 0.001, "+0.1 s": 0.1}[event.target.value]
        self._set_playing(False)
        k = self._shown + round(step / self.record.dt)
        self.seek(float(self.record.t[min(max(k, 0), len(self.record) - 1)]))

    # -- the frame --------------------------------------------------------------------------

    def _request(self, k: int) -> None:
        """Asks for sample ``k`` to be shown; the render thread sends the latest asked for, so
        a scrub faster than frames are sent skips frames instead of queueing them."""
        with self._wake:
            self._want = k
            self._wake.notify_all()

    def _render_loop(self) -> None:
        while not self._stopped.is_set():
            with self._wake:
                while self._want is None and not self._stopped.is_set():
                    self._wake.wait(0.2)
                k, self._want = self._want, None
            if k is not None and not self._stopped.is_set():
                self._show(k)
                with self._wake:
                    self._wake.notify_all()

    def _play_loop(self) -> None:
        last = time.monotonic()
        while not self._stopped.wait(1.0 / _FPS):
            now = time.monotonic()
            elapsed, last = now - last, now
            if not self._playing:
                continue
            t = self._time_slider.value + self._speed * elapsed
            if t > self._t1:
                if self._loop.value:
                    t = self._t0
                else:
                    t = self._t1
                    self._set_playing(False)
            self._time_slider.value = t

    def _show(self, k: int, *, force: bool = False) -> None:
        """Sends the scene at sample ``k``."""
        with self._lock:
            if k < 0 or (k == self._shown and not force):
                return
            with self._server.atomic():
                if self._toggles_on("robot"):
                    self._show_robot(k)
                if self._toggles_on("now"):
                    self._show_now(k)
                if self._toggles_on("forces"):
                    self._show_forces(k)
                self._show_push(k)
                if self._follow_on():
                    self._follow_to(k)
                self._status.content = self._status_text(k)
            self._shown = k

    def _toggles_on(self, key: str) -> bool:
        toggles = getattr(self, "_toggles", None)
        return toggles is None or bool(toggles[key].value)

    def _follow_on(self) -> bool:
        follow = getattr(self, "_follow", None)
        return follow is not None and bool(follow.value)

    def _show_now(self, k: int) -> None:
        rec = self.record
        zmp, ref, com = rec["zmp"][k], rec["zmp_ref"][k], rec["com"][k]
        ok = bool(np.all(np.isfinite(zmp)))
        self._zmp_dot.visible = ok
        if ok:
            self._zmp_dot.position = (float(zmp[0]), float(zmp[1]), 0.004)
        self._ref_dot.position = (float(ref[0]), float(ref[1]), 0.004)
        self._com_dot.position = tuple(float(x) for x in com)
        self._com_ground.position = (float(com[0]), float(com[1]), 0.004)
        poly = rec.get("support_polygon")
        seg = np.zeros((1, 2, 3), np.float32)
        if poly is not None:
            p = poly[k]
            p = p[np.all(np.isfinite(p), axis=1)]
            if len(p) >= 2:
                loop = np.concatenate([p, p[:1]])
                seg = np.zeros((len(p), 2, 3), np.float32)
                seg[:, 0, :2], seg[:, 1, :2] = loop[:-1], loop[1:]
                seg[..., 2] = 0.003
        self._support.points = seg

    def _show_forces(self, k: int) -> None:
        rec = self.record
        wrench, cop = rec.get("foot_wrench"), rec.get("foot_cop")
        for j, arrow in enumerate(self._force_arrows):
            if wrench is None or cop is None:
                arrow.visible = False
                continue
            f, p = wrench[k, j, :3], cop[k, j]
            on = bool(
                np.all(np.isfinite(p)) and np.all(np.isfinite(f)) and f[2] > 1e-3 * self._weight
            )
            arrow.visible = on
            if on:
                arrow.points = np.array([[p, p + self._force_scale * f]], dtype=np.float32)

    def _show_push(self, k: int) -> None:
        f = self.record.get("external_force")
        on = f is not None and bool(np.linalg.norm(f[k]) > 1e-9) and self._toggles_on("events")
        self._push_arrow.visible = on
        if on:
            base = self._links_base(k)
            end = base
            start = base - self._push_scale * f[k]
            self._push_arrow.points = np.array([[start, end]], dtype=np.float32)

    def _links_base(self, k: int) -> FloatArray:
        return np.asarray(self.record["q"][k, :3], dtype=np.float64)

    def _follow_to(self, k: int) -> None:
        target = self._base_xy[k]
        delta = target - self._follow_origin
        if float(np.hypot(*delta)) < 1e-4:
            return
        self._follow_origin = target.copy()
        d = np.array([delta[0], delta[1], 0.0])
        for client in self._server.get_clients().values():
            cam = client.camera
            with client.atomic():
                cam.look_at = np.asarray(cam.look_at) + d
                cam.position = np.asarray(cam.position) + d

    def _status_text(self, k: int) -> str:
        rec = self.record
        t = float(rec.t[k])
        parts = [f"**t = {t:.3f} s**"]
        wrench = rec.get("foot_wrench")
        if wrench is not None:
            fl, fr = wrench[k, 0, 2], wrench[k, 1, 2]
            phase = (
                "double support" if fl > 0.05 * self._weight and fr > 0.05 * self._weight
                else "left stance" if fl > fr else "right stance"
            )  # fmt: skip
            parts.append(f"{phase} · F<sub>z</sub> L {fl:.0f} N, R {fr:.0f} N")
        zmp, ref = rec["zmp"][k], rec["zmp_ref"][k]
        if np.all(np.isfinite(zmp)):
            parts.append(f"ZMP error {1e3 * float(np.hypot(*(zmp - ref))):.1f} mm")
        d = rec.get("support_polygon_distance")
        if d is not None and math.isfinite(float(d[k])):
            parts.append(f"support margin {1e3 * float(d[k]):.0f} mm")
        recent = [e.text for e in self._events if e.time <= t < e.time + 1.0]
        if recent:
            parts.append(recent[-1])
        return "  \n".join(parts)
