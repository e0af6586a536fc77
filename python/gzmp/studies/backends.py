"""Where a study's walks run: worker processes on this machine, or Ray tasks.

``"local"``: a pool of worker processes (:mod:`gzmp.studies._worker`), each a fresh interpreter
started with ``subprocess`` (fork + exec, which cannot deadlock on a lock some thread of the
caller holds, and never re-runs the caller's script), each with its own socket. A worker never
outlives the pool: closing the pool, or the pool's process dying, ends it (see the worker). A
worker that dies under a walk (abort, segfault, the out-of-memory killer) makes that walk a row
with an ``error``; the next walk gets a fresh worker. A worker stopped by SIGTERM, SIGINT or
SIGHUP was stopped from outside, not crashed by its walk: that walk runs again once (it becomes
an error row if that happens twice).

``"ray"``: remote tasks on a Ray cluster (``pip install 'gzmp[ray]'``), at most ``workers`` in
flight. A task whose worker dies is retried by Ray (:data:`RAY_MAX_RETRIES`), then becomes a
row with the error Ray reports.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections import deque
from collections.abc import Iterator, Mapping, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any

from gzmp.errors import InternalError, InvalidArgumentError
from gzmp.studies import _worker
from gzmp.studies.rows import error_row
from gzmp.studies.runs import run_id

__all__ = ["BACKENDS", "RAY_MAX_RETRIES", "Backend", "check_backend"]

BACKENDS = ("local", "ray")

RAY_MAX_RETRIES = 3
"""Times Ray runs a task again after its worker died (Ray's default), before it becomes a row."""

_STOP_SIGNALS = {signal.SIGTERM, signal.SIGINT, signal.SIGHUP}  # stopped from outside


def check_backend(kind: str, workers: int | None) -> None:
    """Raises :class:`InvalidArgumentError` for an unknown backend or a bad worker count."""
    if kind not in BACKENDS:
        raise InvalidArgumentError(f"backend must be one of {BACKENDS}, got {kind!r}")
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise InvalidArgumentError(f"workers must be an integer >= 1, got {workers!r}")


class Backend:
    """Where runs execute: ``"local"`` (worker processes) or ``"ray"`` (remote tasks on a Ray
    cluster). ``unordered(base, runs)`` yields rows as they finish; ``map`` returns them in
    order. ``workers``: local processes (default: the cores) or Ray's in-flight cap (default:
    the cluster's CPUs). Use as a context manager: leaving it stops every worker."""

    def __init__(
        self, kind: str = "local", workers: int | None = None, ray_address: str | None = None
    ) -> None:
        check_backend(kind, workers)
        self.kind = kind
        self._pool: _LocalPool | None = None
        self._ray: Any = None
        self._started_ray = False
        if kind == "ray":
            try:
                import ray
            except ImportError:
                raise InvalidArgumentError(
                    "backend='ray' needs Ray: pip install 'gzmp[ray]' (or pip install ray)"
                ) from None
            self._started_ray = not ray.is_initialized()
            if self._started_ray:
                ray.init(
                    address=ray_address,
                    include_dashboard=False,
                    log_to_driver=False,
                    runtime_env={"env_vars": {"GZMP_NO_PROGRESS": "1"}},
                )
            self._ray = ray
            self._remote = ray.remote(num_cpus=1, max_retries=RAY_MAX_RETRIES)(_worker.run_one)
            self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        else:
            if os.name != "posix":  # pragma: no cover
                raise InvalidArgumentError(
                    "the local backend needs a POSIX system (Linux, macOS); use backend='ray'"
                )
            self.workers = workers or os.cpu_count() or 1
            self._pool = _LocalPool(self.workers)

    def unordered(
        self, base: Mapping[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> Iterator[dict[str, Any]]:
        """The rows of ``runs`` on ``base``, as they finish."""
        if self._ray is not None:
            return self._ray_rows(dict(base), runs)
        if self._pool is None:
            raise InvalidArgumentError("this Backend is closed")
        return self._pool.rows(dict(base), runs)

    def map(
        self, base: Mapping[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> list[dict[str, Any]]:
        """The rows of ``runs`` on ``base``, in order."""
        rows = {row["run_id"]: row for row in self.unordered(base, runs)}
        return [rows[run_id(r)] for r in runs]

    def _ray_rows(
        self, base: dict[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> Iterator[dict[str, Any]]:
        ray = self._ray
        died = tuple(
            getattr(ray.exceptions, name)
            for name in ("WorkerCrashedError", "OutOfMemoryError", "NodeDiedError")
            if hasattr(ray.exceptions, name)
        )
        base_ref = ray.put(base)
        queue = deque(runs)
        started: dict[Any, tuple[Mapping[str, Any], float]] = {}
        try:
            while queue or started:
                while queue and len(started) < self.workers:
                    r = queue.popleft()
                    started[self._remote.remote(base_ref, r)] = (r, time.perf_counter())
                (ref,), _ = ray.wait(list(started), num_returns=1)
                r, t0 = started.pop(ref)
                try:
                    row = ray.get(ref)
                except died as e:
                    text = str(e).strip().splitlines()[0] if str(e).strip() else ""
                    row = error_row(
                        r,
                        f"{type(e).__name__}: the Ray worker running this walk died "
                        f"(tried {1 + RAY_MAX_RETRIES} times): {text}",
                        time.perf_counter() - t0,
                    )
                yield row
        finally:
            for ref in started:  # abandoned (interrupted, or an exception above)
                try:
                    ray.cancel(ref, force=True)
                except Exception:  # already finished or gone
                    pass

    def close(self) -> None:
        """Stops the workers (abandoning their walks) and a Ray instance this backend started."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        if self._ray is not None and self._started_ray:
            self._ray.shutdown()
        self._ray = None

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------- local worker processes


class _InWorkerError(Exception):
    """The traceback of an exception raised in a worker (shown as its cause)."""

    def __str__(self) -> str:
        return f"\n\nin the worker process:\n{self.args[0]}"


class _Worker:
    """One worker process, its socket and the write end of its liveness pipe."""

    def __init__(self) -> None:
        alive_r, alive_w = os.pipe()
        self._alive: Any = os.fdopen(alive_w, "wb", buffering=0)  # closed when dropped, too
        ours, theirs = socket.socketpair()
        try:
            self.proc = subprocess.Popen(
                [
                    sys.executable,
                    "-c",
                    _worker.BOOT,
                    json.dumps(sys.path),
                    str(alive_r),
                    str(theirs.fileno()),
                    str(os.getpid()),
                ],
                pass_fds=(alive_r, theirs.fileno()),  # and no other descriptor
                stdin=subprocess.DEVNULL,
                env={**os.environ, "GZMP_NO_PROGRESS": "1"},
            )
        except BaseException:
            self._alive.close()
            ours.close()
            raise
        finally:
            os.close(alive_r)
            theirs.close()
        self.conn = Connection(ours.detach())
        self.ready = False  # it has started (imports done, parent watch on)
        self.task: tuple[int, Mapping[str, Any]] | None = None
        self.delivered = False  # its task reached it
        self.since = 0.0

    def send(self, message: tuple[Any, ...]) -> bool:
        try:
            self.conn.send(message)
        except OSError:  # it died; wait() reports its end
            return False
        return True

    def give(self, task: tuple[int, Mapping[str, Any]]) -> None:
        self.task, self.since = task, time.perf_counter()
        self.delivered = self.send(("run", *task))

    def release(self) -> None:
        """Lets go of it: closing the liveness pipe ends it (mid-walk too)."""
        self._alive.close()
        self.conn.close()

    def end(self, timeout: float) -> int:
        """Waits for its exit (SIGKILL after ``timeout`` s); returns its exit status."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()


def _describe(status: int) -> str:
    if status >= 0:
        return f"exited with status {status}"
    try:
        sig = signal.Signals(-status)
    except ValueError:
        return f"was killed by signal {-status}"
    text = f"was killed by {sig.name} ({signal.strsignal(sig) or sig.name})"
    if sig == signal.SIGKILL:
        text += ", e.g. by the out-of-memory killer"
    return text


class _LocalPool:
    """Up to ``size`` worker processes, started on demand and replaced when one dies."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.workers: list[_Worker] = []

    def _start(self, base: Mapping[str, Any]) -> _Worker:
        w = _Worker()
        self.workers.append(w)
        w.send(("base", base))
        return w

    def rows(
        self, base: Mapping[str, Any], runs: Sequence[Mapping[str, Any]]
    ) -> Iterator[dict[str, Any]]:
        for w in self.workers:  # a pool reused (e.g. by each trial of a study)
            w.send(("base", base))
        queue: deque[tuple[int, Mapping[str, Any]]] = deque(enumerate(runs))
        stopped: set[int] = set()  # tasks whose worker was stopped from outside once
        try:
            while queue or any(w.task is not None for w in self.workers):
                while queue:
                    idle = next((w for w in self.workers if w.task is None), None)
                    if idle is None and len(self.workers) >= self.size:
                        break
                    (idle or self._start(base)).give(queue.popleft())
                by_conn = {w.conn: w for w in self.workers}
                for conn in wait(list(by_conn)):
                    w = by_conn[conn]
                    try:
                        message = w.conn.recv()
                    except (EOFError, OSError):
                        row = self._lost(w, queue, stopped)
                        if row is not None:
                            yield row
                        continue
                    if message[0] == "ready":
                        w.ready = True
                    elif message[0] == "row" and w.task is not None and message[1] == w.task[0]:
                        w.task = None
                        yield message[2]
                    elif message[0] == "raise":  # a bug, not a fault of the walk
                        raise message[2] from _InWorkerError(message[3])
                    else:
                        raise InternalError(f"unexpected message from a sweep worker: {message!r}")
        finally:  # left early (interrupted, an error, the caller stopped): abandon the walks
            busy = [w for w in self.workers if w.task is not None]
            for w in busy:
                self.workers.remove(w)
                w.release()
            for w in busy:
                w.end(timeout=2.0)

    def _lost(
        self,
        w: _Worker,
        queue: deque[tuple[int, Mapping[str, Any]]],
        stopped: set[int],
    ) -> dict[str, Any] | None:
        """A worker's socket closed: it died. Its walk becomes a row (or runs again)."""
        self.workers.remove(w)
        w.release()
        status = w.end(timeout=5.0)
        if not w.ready:
            raise InternalError(
                f"a sweep worker process failed to start: it {_describe(status)} (its messages, "
                f"if any, are above)"
            )
        if w.task is None:
            return None  # it was idle: a fresh one starts when needed
        task, w.task = w.task, None
        if not w.delivered or (-status in _STOP_SIGNALS and task[0] not in stopped):
            if w.delivered:
                stopped.add(task[0])
            queue.appendleft(task)
            return None
        return error_row(
            task[1],
            f"WorkerDied: the worker process running this walk {_describe(status)}",
            time.perf_counter() - w.since,
        )

    def close(self) -> None:
        """Ends every worker: released ones exit at once; SIGKILL for any left after 2 s."""
        workers, self.workers = self.workers, []
        for w in workers:
            w.release()
        deadline = time.monotonic() + 2.0
        for w in workers:
            w.end(timeout=max(0.0, deadline - time.monotonic()))
