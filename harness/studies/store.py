"""The result store of a study folder: ``points.jsonl`` (one record per finished point, written as it
arrives; fsynced no more often than every :data:`SYNC_EVERY_S`, and at the end)
and ``sweep.json``; reading them back, repaired and compacted, as records or a DataFrame."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Iterable, Sequence

import pandas as pd

from eecosim.studies.errors import SweepError, SweepStorageError
from eecosim.studies.task import Task, _jsonable, point_id

POINTS_FILE = "points.jsonl"

SWEEP_FILE = "sweep.json"

#: the shortest time between two fsyncs of points.jsonl [s]. A record is written (in the file, whatever happens to
#: the process) as it arrives; it is fsynced then, or, when the last fsync was less than SYNC_EVERY_S ago, with the
#: next record or at the end of the run: an fsync per record (~1 ms) kept the parent from handing the next point to
#: the other worker. A crash of the machine itself may lose the records not yet synced, which a resumed sweep
#: computes again
SYNC_EVERY_S = 0.05


def read_records(out_dir: str | Path, repair: bool = False) -> list[dict]:
    """The records of ``out_dir/points.jsonl`` in file order ([] if absent).

    An unparsable *last* line (a write cut short by a kill) is ignored, and with ``repair=True`` cut off the
    file. An unparsable line elsewhere raises :class:`SweepError` naming the file and line.
    """
    path = Path(out_dir) / POINTS_FILE
    if not path.exists():
        return []
    data = path.read_bytes()
    complete, _, tail = data.rpartition(b"\n")  # anything after the last newline is a torn write
    good_end = len(complete) + 1 if complete or data.startswith(b"\n") else 0
    lines = complete.split(b"\n") if good_end else []
    records = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or "id" not in rec or "status" not in rec or "point" not in rec:
                raise ValueError("not a point record")
        except ValueError:
            if n == len(lines) and not tail.strip():  # torn inside the last line before its newline
                good_end -= len(line) + 1
                break
            raise SweepError(f"{path}: line {n} is not a point record (a corrupted file?)") from None
        records.append(rec)
    if repair and good_end < len(data):
        with open(path, "r+b") as f:
            f.truncate(good_end)
            f.flush()
            os.fsync(f.fileno())
    return records


def _latest(records: Iterable[dict]) -> dict[str, dict]:
    """One record per id: an "ok" record wins over a failed one, else the last one in the file."""
    out: dict[str, dict] = {}
    for r in records:
        old = out.get(r["id"])
        if old is None or not (old["status"] == "ok" and r["status"] != "ok"):
            out[r["id"]] = r
    return out


def _write_json_atomic(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w") as f:
        f.write(json.dumps(_jsonable(obj), indent=2) + "\n")
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


def _rewrite_records(path: Path, records: list[dict]) -> None:
    tmp = path.with_suffix(".jsonl.tmp")
    with open(tmp, "w") as f:
        for r in records:
            f.write(json.dumps(r, allow_nan=False) + "\n")
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


class _Store:
    """Appends records to points.jsonl, one line each, written before the next point is stored; fsynced when the
    last fsync is :data:`SYNC_EVERY_S` old, else with a later record, and when closed.

    A write that fails (ENOSPC, EIO, ...) is cut back off the file, so no torn line is left behind, and raises
    :class:`SweepStorageError` naming the file; the records before it stay as they were. An fsync that fails cuts
    the file back to its last synced length (what the disk may not hold is not trusted) and says how many records
    that removed.
    """

    def __init__(self, path: Path):
        self.path = path
        try:
            self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise SweepStorageError(exc.errno, f"cannot open {path} to store sweep results: {exc.strerror}",
                                    str(path)) from None
        self.count = 0
        self.synced = os.lseek(self.fd, 0, os.SEEK_END)   # bytes known to be on disk (what was there before)
        self.synced_count = 0
        self.t_sync = time.monotonic()

    @staticmethod
    def _write(fd: int, data: bytes) -> int:
        return os.write(fd, data)

    @staticmethod
    def _fsync(fd: int) -> None:
        os.fsync(fd)

    def _error(self, exc: OSError, what: str, cut: int) -> SweepStorageError:
        try:
            os.ftruncate(self.fd, cut)  # no torn record: shrinking needs no free space
        except OSError:
            pass  # read_records cuts a torn last line off on resume
        why = exc.strerror or str(exc)
        return SweepStorageError(exc.errno, f"{what} {self.path}: [Errno {exc.errno}] {why}; the sweep stopped, the "
                                 f"{self.count} record(s) stored by this run before it are intact; free space (or "
                                 f"fix the folder) and run the sweep again to resume", str(self.path))

    def append(self, rec: dict) -> None:
        data = (json.dumps(rec, allow_nan=False) + "\n").encode()
        start = os.lseek(self.fd, 0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                n = self._write(self.fd, view)
                view = view[n:]
        except OSError as exc:
            raise self._error(exc, f"cannot append the record of point {rec.get('id')} to", start) from None
        self.count += 1
        if time.monotonic() - self.t_sync >= SYNC_EVERY_S:
            self.sync()

    def sync(self) -> None:
        """fsync what was written; on failure the file is cut back to its last synced length (SweepStorageError)."""
        try:
            self._fsync(self.fd)
        except OSError as exc:
            lost = self.count - self.synced_count
            self.count = self.synced_count
            raise self._error(exc, f"cannot sync {lost} record(s) to", self.synced) from None
        self.synced, self.synced_count = os.lseek(self.fd, 0, os.SEEK_END), self.count
        self.t_sync = time.monotonic()

    def close(self) -> None:
        try:
            if self.count != self.synced_count:
                self.sync()
        finally:
            os.close(self.fd)


def load_results(out_dir: str | Path):
    """The stored points of ``out_dir`` as a pandas DataFrame, one row per point (its latest record).

    Columns: the parameters (names as in the points), the metrics (units in :data:`eecosim.paper.metrics.UNITS`),
    then ``status``, ``category`` (failure category, None for "ok"), ``error``, ``wall_s`` [s], ``pid``, ``host``, ``id``. Rows follow the point list of
    ``sweep.json`` where the point is in it, then file order.
    """
    out = Path(out_dir)
    if not (out / POINTS_FILE).exists():
        raise SweepError(f"{out} holds no {POINTS_FILE}: not a sweep folder, or no point has finished yet")
    latest = _latest(read_records(out))
    order: dict[str, int] = {}
    try:
        sw = json.loads((out / SWEEP_FILE).read_text())
        task = Task(sw["task"], sw.get("options") or {})
        order = {point_id(task, p): n for n, p in enumerate(sw.get("points", []))}
    except (OSError, ValueError, KeyError, SweepError):
        pass
    recs = sorted(latest.values(), key=lambda r: order.get(r["id"], len(order)))
    params = list(dict.fromkeys(k for r in recs for k in r["point"]))
    mkeys = list(dict.fromkeys(k for r in recs for k in (r.get("metrics") or {})))
    rows = []
    for r in recs:
        row = {k: r["point"].get(k) for k in params}
        m = r.get("metrics") or {}
        row.update({k: m.get(k) for k in mkeys})
        row.update(status=r["status"], category=r.get("category"), error=r.get("error"), wall_s=r.get("wall_s"),
                   pid=r.get("pid"), host=r.get("host"), id=r["id"])
        rows.append(row)
    return pd.DataFrame(rows, columns=params + mkeys + ["status", "category", "error", "wall_s", "pid", "host",
                                                        "id"])


def format_results(records: Sequence[dict], max_rows: int = 20,
                   columns: Sequence[str] = ("peak_contact_force", "peak_robot_force", "mode")) -> str:
    """A short text table of sweep records: parameters, a few metrics, status (first/last rows if many)."""
    if not records:
        return "(no points)"
    params = list(dict.fromkeys(k for r in records for k in r["point"]))
    head = params + list(columns) + ["status"]

    def cell(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    rows = []
    for r in records:
        m = r.get("metrics") or {}
        rows.append([cell(r["point"].get(k)) for k in params] + [cell(m.get(c)) for c in columns]
                    + [r["status"] if r["status"] == "ok" else
                       f"failed ({r.get('category') or '?'}): {(r.get('error') or '')[:60]}"])
    shown = rows if len(rows) <= max_rows else rows[:max_rows // 2] + [None] + rows[-(max_rows // 2):]
    w = [max([len(h)] + [len(row[i]) for row in rows]) for i, h in enumerate(head[:-1])]
    lines = ["  ".join(h.rjust(w[i]) for i, h in enumerate(head[:-1])) + "  status"]
    for row in shown:
        if row is None:
            lines.append(f"  ... {len(rows) - 2 * (max_rows // 2)} more points ...")
        else:
            lines.append("  ".join(c.rjust(w[i]) for i, c in enumerate(row[:-1])) + "  " + row[-1])
    return "\n".join(lines)
