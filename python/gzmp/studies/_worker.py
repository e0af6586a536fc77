"""The worker process of the local backend, started by :mod:`gzmp.studies.backends` as
``python -c BOOT SYS_PATH ALIVE_FD CONN_FD PARENT_PID`` (:data:`BOOT` sets the parent's
``sys.path`` and calls :func:`main`).

A fresh interpreter whose entry point is this module — never a fork of the caller, so it cannot
inherit a lock that a thread of the caller held at fork time, and never a re-run of the caller's
script (which ``multiprocessing``'s spawn and forkserver do for a script without an
``if __name__ == "__main__":`` guard). It

* dies with its parent: on Linux ``PR_SET_PDEATHSIG`` has the kernel SIGKILL it the moment the
  parent dies, and on any POSIX system a thread watching ``ALIVE_FD`` (the read end of a pipe
  whose write end only the parent holds) ends it as soon as the parent closes that pipe or dies;
* ignores SIGINT: a Ctrl-C reaches the whole process group, and the parent decides what stops;
* holds no descriptor but these two (the journal stays the parent's alone);
* speaks over ``CONN_FD``: it sends ``("ready",)``, receives ``("base", mapping)`` once, then
  ``("run", task, overrides)`` and answers ``("row", task, row)`` — or ``("raise", task,
  exception, traceback)`` for a Python exception that is not a gzmp error (a bug).
"""

from __future__ import annotations

import ctypes
import json
import os
import pickle
import signal
import sys
import threading
import traceback
from collections.abc import Mapping
from multiprocessing.connection import Connection
from typing import Any

from gzmp.studies.rows import evaluate

CRASH_ENV = "GZMP_TEST_CRASH"
"""Test hook (see :func:`run_one`); unset in normal use."""

BOOT = (
    "import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "import json, sys; sys.path[:] = json.loads(sys.argv[1]); "
    "from gzmp.studies._worker import main; sys.exit(main(sys.argv[2:]))"
)
"""The worker's ``python -c`` program: SIGINT ignored from the start (before the imports), the
parent's import path, then :func:`main`."""

_PR_SET_PDEATHSIG = 1


def run_one(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`gzmp.studies.rows.evaluate` as a worker runs it (local processes and Ray tasks).

    Test hook, for tests/test_sweep_faults.py only: with the environment variable
    ``GZMP_TEST_CRASH='{"on": {"dotted.key": value, ...}, "how": "abort"}'`` a run whose
    overrides contain every ``on`` item crashes its process the hard way instead of walking —
    ``"abort"`` (``os.abort()``), ``"segfault"`` or ``"sigkill"`` (as the out-of-memory killer
    does); with ``"once": PATH`` only the first such run of all processes does (it creates PATH).
    """
    hook = os.environ.get(CRASH_ENV)
    if hook:
        _crash_if_asked(json.loads(hook), overrides)
    return evaluate(base, overrides)


def _crash_if_asked(hook: Mapping[str, Any], overrides: Mapping[str, Any]) -> None:
    missing = object()
    if any(overrides.get(k, missing) != v for k, v in hook["on"].items()):
        return
    if hook.get("once"):
        try:
            os.close(os.open(hook["once"], os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
    import resource

    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # no core file
    how = hook.get("how", "abort")
    if how == "abort":
        os.abort()
    elif how == "segfault":
        ctypes.string_at(0)
    elif how == "sigkill":
        os.kill(os.getpid(), signal.SIGKILL)
    raise ValueError(f"{CRASH_ENV}: unknown how {how!r}")


def _die_with_parent(parent: int) -> None:
    """Asks the kernel for SIGKILL when the parent dies (Linux), then checks that the parent
    is still the one that started us (it may have died before the request)."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(
                ctypes.c_int(_PR_SET_PDEATHSIG),
                ctypes.c_ulong(signal.SIGKILL),
                ctypes.c_ulong(0),
                ctypes.c_ulong(0),
                ctypes.c_ulong(0),
            )
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the pipe still works
            pass
    if os.getppid() != parent:
        os._exit(1)


def _watch_parent(alive_fd: int) -> None:
    """Ends the process when the parent's end of the liveness pipe closes (EOF)."""
    while True:
        try:
            if not os.read(alive_fd, 1):
                break
        except InterruptedError:
            continue
        except OSError:
            break
    os._exit(0)


def _portable(e: BaseException) -> BaseException:
    """``e`` if it pickles, else a RuntimeError with its text."""
    try:
        pickle.loads(pickle.dumps(e))
    except Exception:
        return RuntimeError(f"{type(e).__name__}: {e}")
    return e


def main(argv: list[str]) -> int:
    alive_fd, conn_fd, parent = (int(a) for a in argv)
    _die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # again, for a main() called otherwise
    threading.Thread(target=_watch_parent, args=(alive_fd,), daemon=True).start()
    conn = Connection(conn_fd)
    conn.send(("ready",))
    base: Mapping[str, Any] = {}
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return 0  # the parent is done with us
        if msg[0] == "base":
            base = msg[1]
        elif msg[0] == "run":
            _, task, overrides = msg
            try:
                reply = ("row", task, run_one(base, overrides))
            except Exception as e:
                reply = ("raise", task, _portable(e), traceback.format_exc())
            try:
                conn.send(reply)
            except OSError:
                return 0  # the parent abandoned this walk
