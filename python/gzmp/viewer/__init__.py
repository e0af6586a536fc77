"""See a walk: an interactive 3D replay in the browser (``gzmp view LOG.npz``, ``gzmp.view``).

>>> import gzmp
>>> v = gzmp.view("walk/general_predicted_random.npz", block=False)  # doctest: +SKIP
>>> v.url, v.seek(3.0), v.play(speed=0.5), v.stop()                    # doctest: +SKIP

The replay is served on ``http://127.0.0.1:PORT`` only, by viser (``pip install
'gzmp[viewer]'``): the robot from the description the log carries, with its URDF's visual meshes
(STL, OBJ, COLLADA; the collision shapes of a link without visuals), a timeline (play, pause,
speed, scrubbing, steps), the desired and measured ZMP and the COM on the ground, the footprints
planned (outlines, numbered) and walked (filled), each foot's contact force as an arrow at its
CoP, the support polygon, pushes and replans marked at their times. :mod:`gzmp.viewer.source`
reads every form a walk comes in.
"""

from __future__ import annotations

from typing import Any

from gzmp.viewer.source import Footholds, Push, WalkRecord, load

__all__ = ["VIEWER_EXTRA", "Footholds", "Push", "WalkRecord", "load", "require", "view"]

VIEWER_EXTRA = "pip install 'gzmp[viewer]'"
"""The command that installs what the viewer needs."""


def require() -> None:
    """Raises ImportError, naming the pip command, when the viewer's packages are missing."""
    missing = []
    for module in ("viser", "trimesh"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    if missing:
        raise ImportError(f"the 3D viewer needs {', '.join(missing)}: {VIEWER_EXTRA}")


def view(
    walk: Any,
    *,
    port: int = 8080,
    block: bool = True,
    announce: bool = True,
    at: float | None = None,
) -> Any:
    """Serves the 3D replay of ``walk`` (a ``.npz`` path, a :class:`gzmp.Walk`, a log mapping
    of the log's arrays, or a :class:`WalkRecord`) on
    ``http://127.0.0.1:PORT``.

    ``port``: asked for (0: any free one; a busy one: the next free). ``announce``: print the
    URL (the first line, flushed). ``at``: the instant shown first [s]. ``block``: serve until
    Ctrl-C (then stop cleanly and return None); otherwise return the running
    :class:`gzmp.viewer.app.Viewer` at once (``.url``, ``.seek``, ``.play``, ``.stop``).
    """
    require()
    from gzmp.viewer.app import Viewer

    record = load(walk)
    viewer = Viewer(record, host="127.0.0.1", port=int(port))
    if announce:
        print(viewer.url, flush=True)
    viewer.start()
    if at is not None:
        viewer.seek(at)
    if not block:
        return viewer
    try:
        viewer.wait()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
    return None
