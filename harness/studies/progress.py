"""Progress of a study's points on stderr: a bar redrawn in place on a terminal; without one (a log file, CI, a
pipe) a plain line every :data:`LINE_INTERVAL` seconds and a last one at the end. Each says what it counts (its
``label``: which figure or study, reference or co-simulation)."""

from __future__ import annotations

import sys
import time

LINE_INTERVAL = 5.0   # s between progress lines when the stream is not a terminal


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class ProgressBar:
    """One-line text progress on a stream: what it counts, done/total, failures, elapsed time and ETA [min:s].

    On a terminal the line is redrawn in place at every point; on any other stream (``isatty()`` false) a line is
    written once ``interval`` seconds of ``clock`` time have passed since the start or the last line (checked as
    points finish) and at :meth:`close` with the final count (nothing when no point ran). ``enabled=False``
    writes nothing."""

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True, width: int = 28,
                 label: str = "", interval: float = LINE_INTERVAL, clock=time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = bool(enabled)
        self.total, self.done, self.failed, self.width = total, done, 0, width
        self.label, self.interval, self.clock = label, float(interval), clock
        self.start_done, self.t0 = done, clock()
        self.last = None       # clock time of the last line written (not on a terminal)
        self.last_done = None  # points done at that line

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw()

    def line(self) -> str:
        el = self.clock() - self.t0
        run = self.done - self.start_done
        eta = "?" if run == 0 else _hms(el / run * (self.total - self.done))
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(frac * self.width)
        head = f"{self.label}: " if self.label else ""
        return (f"{head}[{bar:<{self.width}}] {self.done}/{self.total} points, {self.failed} failed, "
                f"{_hms(el)} elapsed, ETA {eta}")

    def draw(self) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()
            return
        now = self.clock()
        if now - (self.t0 if self.last is None else self.last) >= self.interval:
            self._write_line(now)

    def _write_line(self, now: float) -> None:
        self.stream.write(self.line() + "\n")
        self.stream.flush()
        self.last, self.last_done = now, self.done

    def close(self) -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
        elif self.done != (self.start_done if self.last is None else self.last_done):
            self._write_line(self.clock())   # the final count, unless the last line already said it
