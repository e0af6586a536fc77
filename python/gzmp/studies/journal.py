"""A study's out folder: the ``rows.csv`` journal, the base it belongs to, a lock, Parquet.

Only the process that runs the study opens these files; its workers never hold a descriptor of
them (they send rows back, the parent writes). The lock keeps a second study out of a folder in
use, and the kernel releases it when its holder dies, however it dies.
"""

from __future__ import annotations

import csv
import json
import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

from gzmp.errors import InvalidArgumentError
from gzmp.studies.rows import FLOAT_METRICS
from gzmp.studies.runs import config_hash, plain

__all__ = ["FolderLock", "Journal", "claim_folder", "jsonable", "write_parquet"]


class FolderLock:
    """An exclusive lock on ``folder`` (``flock`` on ``folder/.lock``) while a study runs in it:
    a second sweep or study on the same folder is refused instead of interleaving its rows.
    No-op where ``fcntl`` is missing (Windows). Use as a context manager."""

    def __init__(self, folder: pathlib.Path) -> None:
        self.path = folder / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            return self
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)  # not inherited by children
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise InvalidArgumentError(
                f"{self.path.parent} is in use by another sweep or study (process {holder}); "
                f"wait for it to finish or use another out folder"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)  # releases the lock
            self._fd = None


def claim_folder(folder: pathlib.Path, base: Mapping[str, Any]) -> None:
    """Refuses to resume ``folder`` if it holds a sweep of another base configuration (its
    rows would be returned as this one's); records this base otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    marker = folder / "base.json"
    if marker.exists():
        try:
            stored = json.loads(marker.read_text()).get("base_hash")
        except (json.JSONDecodeError, AttributeError):
            stored = None
        if stored != config_hash(base):
            raise InvalidArgumentError(
                f"{folder} holds a sweep of another base configuration ({marker}); use another "
                f"out folder or remove it"
            )
    else:
        marker.write_text(json.dumps({"base_hash": config_hash(base), "base": base}, indent=2))


def jsonable(value: Any) -> Any:
    """A cell as JSON: numpy scalars as Python ones, NaN and ±inf as None (read back as NaN)."""
    value = plain(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class Journal:
    """``rows.csv``: one JSON-encoded cell per column, appended and synced row by row, so a
    killed study loses no finished row. ``done`` maps the run ids already there to their rows
    (a rerun skips them); a last line cut short by a crash is dropped (its run runs again)."""

    def __init__(self, folder: pathlib.Path, columns: list[str]) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "rows.csv"
        self.columns = columns
        self.done: dict[str, dict[str, Any]] = {}
        if self.path.exists() and self.path.stat().st_size > 0:
            self._read()
        self._drop_partial_line()
        self._file = self.path.open("a", newline="")
        self._writer = csv.writer(self._file)
        if self.path.stat().st_size == 0:
            self._write(columns)

    def _read(self) -> None:
        with self.path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != self.columns:
                raise InvalidArgumentError(
                    f"{self.path} holds another sweep (columns {header}); use another out "
                    f"folder or remove it"
                )
            for cells in reader:
                if len(cells) != len(self.columns):
                    continue  # a row cut short by a crash: run it again
                try:
                    row = {c: json.loads(v) for c, v in zip(self.columns, cells, strict=True)}
                except json.JSONDecodeError:
                    continue
                for c in FLOAT_METRICS:
                    if c in row and row[c] is None:
                        row[c] = math.nan  # JSON has no NaN
                self.done[row["run_id"]] = row

    def _drop_partial_line(self) -> None:
        """Cuts a last line a crash left unfinished (its run is simply run again)."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            os.truncate(self.path, data.rfind(b"\n") + 1)

    def _write(self, cells: list[str]) -> None:
        self._writer.writerow(cells)
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict[str, Any]) -> None:
        """Writes ``row`` and syncs it to disk."""
        self._write([json.dumps(jsonable(row.get(c))) for c in self.columns])
        self.done[row["run_id"]] = row

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_parquet(
    rows: Sequence[Mapping[str, Any]], columns: list[str], path: pathlib.Path
) -> None:
    """``rows`` as a Parquet table (nothing when pyarrow is missing)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return
    table = pa.table({c: [jsonable(r.get(c)) for r in rows] for c in columns})
    pq.write_table(table, path)
