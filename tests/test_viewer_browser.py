"""The 3D replay as a user sees it: `gzmp view LOG.npz` served, opened in a real headless
Chromium (Debian's package, WebGL through SwiftShader, driven over the DevTools protocol), its
timeline moved from the page, then Ctrl-C.

Needs Chromium: ``apt-get install -y chromium`` (``.ci/run`` installs it; on CI a missing
browser fails the test instead of skipping it).
"""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import numpy as np
import pytest

from browser import INSTALL, Browser, executable

pytest.importorskip("viser", reason="the viewer extra: pip install 'gzmp[viewer]'")

if executable() is None:
    if os.environ.get("CI"):
        raise RuntimeError(f"the browser tests need Chromium on CI: {INSTALL}")
    pytest.skip(f"no Chromium on PATH: {INSTALL}", allow_module_level=True)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def log_path(tmp_path_factory: pytest.TempPathFactory) -> str:
    import gzmp

    walk = gzmp.run(gzmp.experiments.configuration("general_predicted", n_steps=2))
    return str(walk.save(tmp_path_factory.mktemp("view") / "walk.npz"))


def _label_click(browser: Browser, label: str) -> None:
    browser.evaluate(
        "(() => { const l = [...document.querySelectorAll('label')]"
        f".find(e => e.innerText.trim() === {label!r});"
        " document.getElementById(l.htmlFor).click(); })()"
    )


def _status(browser: Browser) -> str:
    text = browser.evaluate("document.body.innerText")
    return next((line for line in text.splitlines() if line.startswith("t = ")), "")


def _settled(browser: Browser, timeout: float = 120.0) -> np.ndarray:
    """A screenshot once the 3D scene shows something (not a blank canvas) and three in a row
    (0.7 s apart) agree: the scene has loaded and faded in (slow on a loaded machine)."""
    deadline = time.monotonic() + timeout
    shots = [browser.screenshot()]
    while time.monotonic() < deadline:
        time.sleep(0.7)
        shots = [*shots[-2:], browser.screenshot()]
        if len(shots) == 3 and _scene(shots[-1]).std() > 10:
            diffs = [np.abs(a.astype(int) - b).mean() for a, b in itertools.pairwise(shots)]
            if max(diffs) < 0.05:
                return shots[-1]
    raise AssertionError("the scene kept changing (or stayed blank) for two minutes")


def _scene(shot: np.ndarray) -> np.ndarray:
    """The 3D part of a screenshot: left of the GUI panel, below the notifications."""
    h, w, _ = shot.shape
    return shot[int(0.25 * h) :, : int(0.7 * w)].astype(int)


def _port_open(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_replay_renders_in_a_browser_moves_with_its_timeline_and_stops_on_ctrl_c(
    log_path: str,
) -> None:
    start = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "gzmp", "view", log_path, "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = proc.stdout.readline().strip()  # type: ignore[union-attr]
        assert time.monotonic() - start < 10.0, "the URL came after 10 s"
        assert url.startswith("http://127.0.0.1:"), url
        port = int(url.rsplit(":", 1)[1])
        with urllib.request.urlopen(url, timeout=10) as r:
            assert b"<html" in r.read(2000).lower()
        with Browser(1280, 800) as browser:
            browser.call("Network.enable")
            browser.call("Page.navigate", url=url)
            shot = _settled(browser)
            scene = _scene(shot)
            assert scene.std() > 10, "a blank scene"
            assert _status(browser).startswith("t = 0.000 s")

            _label_click(browser, "Robot")  # hide the robot: its links leave the picture
            hidden = _scene(_settled(browser))
            changed = np.abs(hidden - scene).max(axis=2) > 40
            assert changed.sum() > 2000, f"hiding the robot changed {changed.sum()} pixels"
            rows, _ = np.nonzero(changed)
            assert np.ptp(rows) > 100, "the robot's links should span the scene vertically"
            _label_click(browser, "Robot")
            shown = _scene(_settled(browser))
            assert np.abs(shown - scene).mean() < 1.0, "showing it again gives the same picture"

            # the timeline, from the page: focus the slider's thumb, press End
            browser.evaluate("document.querySelector('[role=slider]').focus()")
            for kind in ("keyDown", "keyUp"):
                browser.call(
                    "Input.dispatchKeyEvent", type=kind, key="End", code="End",
                    windowsVirtualKeyCode=35,
                )  # fmt: skip
            moved = _scene(_settled(browser))
            assert np.abs(moved - scene).mean() > 1.0, "the same frame after moving the timeline"
            status = _status(browser)
            assert status.startswith("t = ") and not status.startswith("t = 0.000"), status

            hosts = {
                u.split("/")[2]
                for u in browser.requested_urls()
                if u.startswith(("http:", "https:", "ws:", "wss:"))
            }
            assert hosts == {f"127.0.0.1:{port}"}, f"assets from elsewhere: {hosts}"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15)
        assert proc.returncode == 0, err[-2000:]
        assert "stopped" in err and "Traceback" not in err, err[-2000:]
        assert not _port_open(port), "the server still answers after Ctrl-C"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
