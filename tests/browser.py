"""A real headless browser for the tests: Debian's Chromium driven through the DevTools
protocol (a websocket; no Playwright, no driver download).

Install it with ``apt-get install -y chromium`` (``.ci/run`` does). WebGL renders without a GPU
through SwiftShader (``--headless=new --use-gl=swiftshader --enable-unsafe-swiftshader``).
The browser dies with the test process (``PR_SET_PDEATHSIG``) and is killed on close.
"""

from __future__ import annotations

import base64
import ctypes
import io
import itertools
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from typing import Any

import numpy as np

INSTALL = "apt-get install -y chromium"
"""How the tests' browser is installed (Debian's package)."""


def executable() -> str | None:
    """The Chromium on PATH, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _die_with_parent() -> None:  # runs in the child between fork and exec
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    os.setsid()


class Browser:
    """One headless Chromium with one page; :meth:`call` sends a DevTools command."""

    def __init__(self, width: int = 1280, height: int = 800, timeout: float = 30.0) -> None:
        from websockets.sync.client import connect

        exe = executable()
        if exe is None:
            raise RuntimeError(f"no Chromium on PATH: {INSTALL}")
        self._profile = tempfile.mkdtemp(prefix="gzmp-chromium-")
        args = [
            exe,
            "--headless=new",
            "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader",
            "--ignore-gpu-blocklist",
            "--no-sandbox",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            f"--window-size={width},{height}",
            "--remote-debugging-port=0",
            "--remote-allow-origins=*",
            f"--user-data-dir={self._profile}",
            "about:blank",
        ]
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            preexec_fn=_die_with_parent,
        )
        self._port = self._devtools_port(timeout)
        self._timeout = timeout
        self._connect_to = connect
        self._ids = itertools.count(1)
        self.events: list[dict[str, Any]] = []
        self._enabled: list[str] = []
        self._lock = threading.Lock()
        self._ws: Any = None
        self._attach()

    def _attach(self) -> None:
        """Connects to the page (again: a navigation may move it to a new renderer)."""
        if self._ws is not None:
            self._ws.close()
        deadline = time.monotonic() + self._timeout
        page = None
        while page is None and time.monotonic() < deadline:
            url = f"http://127.0.0.1:{self._port}/json/list"
            with urllib.request.urlopen(url, timeout=5) as r:
                pages = [p for p in json.load(r) if p.get("type") == "page"]
            page = pages[0].get("webSocketDebuggerUrl") if pages else None
            if page is None:
                time.sleep(0.1)
        if page is None:
            self.close()
            raise RuntimeError("Chromium opened no page")
        self._ws = self._connect_to(page, max_size=None, open_timeout=self._timeout)
        for domain in self._enabled:  # what was enabled stays so
            self._send(domain, {}, self._timeout)

    def _devtools_port(self, timeout: float) -> int:
        assert self.proc.stderr is not None
        lines = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            line = self.proc.stderr.readline().decode(errors="replace")
            if not line and self.proc.poll() is not None:
                break
            lines.append(line)
            m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
            if m:
                threading.Thread(target=self._drain, daemon=True).start()
                return int(m.group(1))
        self.close()
        raise RuntimeError("Chromium did not start: " + "".join(lines[-20:]))

    def _drain(self) -> None:
        assert self.proc.stderr is not None
        for _ in iter(self.proc.stderr.readline, b""):
            pass

    def call(self, method: str, timeout: float = 30.0, **params: Any) -> dict[str, Any]:
        """Sends ``method`` and returns its result (events met meanwhile go to :attr:`events`);
        reattaches once if the page moved to another renderer."""
        with self._lock:
            if method.endswith(".enable") and method not in self._enabled:
                self._enabled.append(method)
            try:
                return self._send(method, params, timeout)
            except RuntimeError as e:
                if "Not attached" not in str(e) and "not found" not in str(e).lower():
                    raise
                self._attach()
                return self._send(method, params, timeout)

    def _send(self, method: str, params: dict[str, Any], timeout: float) -> dict[str, Any]:
        ident = next(self._ids)
        self._ws.send(json.dumps({"id": ident, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"DevTools {method} did not answer in {timeout} s")
            msg = json.loads(self._ws.recv(timeout=left))
            if msg.get("id") == ident:
                if "error" in msg:
                    raise RuntimeError(f"DevTools {method}: {msg['error']}")
                return dict(msg.get("result", {}))
            if "method" in msg:
                self.events.append(msg)

    def evaluate(self, expression: str) -> Any:
        """The value of a JavaScript expression in the page (promises awaited)."""
        r = self.call(
            "Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True
        )
        if "exceptionDetails" in r:
            raise RuntimeError(f"JavaScript error: {r['exceptionDetails']}")
        return r.get("result", {}).get("value")

    def screenshot(self) -> np.ndarray:
        """The page as an ``(H, W, 3)`` uint8 image."""
        from PIL import Image

        data = self.call("Page.captureScreenshot", format="png")["data"]
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))

    def requested_urls(self) -> list[str]:
        """Every URL the page asked for so far (``Network.enable`` first)."""
        self.call("Runtime.evaluate", expression="1")  # collect the pending events
        return [
            e["params"]["request"]["url"]
            for e in self.events
            if e.get("method") == "Network.requestWillBeSent"
        ]

    def close(self) -> None:
        """Ends the browser (and its child processes) and removes its profile."""
        try:
            ws = getattr(self, "_ws", None)  # may be unset when start-up failed
            if ws is not None:
                ws.close()
        finally:
            if self.proc.poll() is None:
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            self.proc.wait(timeout=10)
            shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
