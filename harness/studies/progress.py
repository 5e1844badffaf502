"""A progress bar on stderr for a study's points."""

from __future__ import annotations

import sys
import time


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class ProgressBar:
    """One-line text progress on a stream: done/total, failures, elapsed time and ETA [min:s]."""

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True, width: int = 28):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.done, self.failed, self.width = total, done, 0, width
        self.start_done, self.t0 = done, time.perf_counter()

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw()

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        run = self.done - self.start_done
        eta = "?" if run == 0 else _hms(el / run * (self.total - self.done))
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(frac * self.width)
        return (f"[{bar:<{self.width}}] {self.done}/{self.total} points, {self.failed} failed, "
                f"{_hms(el)} elapsed, ETA {eta}")

    def draw(self) -> None:
        if self.enabled:
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
