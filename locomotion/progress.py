"""The one progress bar of long runs (simulate, interpolate, headless renders, library loads,
the profiler): a single line on stderr, redrawn at most every REDRAW_S, and only when stderr is
a terminal, so logs, pipes and CI get nothing extra. Closing it clears the line, so what comes
next (a result, an error line) starts on a clean one.

    with Progress(steps, "simulate") as bar:
        for k in range(steps):
            ...
            bar.tick()
"""
import math
import sys
import time

WIDTH = 30          # characters of the bar
REDRAW_S = 0.1


def is_terminal(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):    # no isatty, or a closed stream
        return False


class Progress:
    """`total` units of work titled `title`; `tick(k, label)` marks k more done and shows
    `label` (e.g. the file being read) after the bar. `enabled` None (the default): on only
    when `stream` (default stderr) is a terminal; when off every call returns at once."""

    def __init__(self, total, title, stream=None, enabled=None):
        self.stream = sys.stderr if stream is None else stream
        self.on = is_terminal(self.stream) if enabled is None else bool(enabled)
        self.title, self.total, self.done, self.label = title, max(int(total), 1), 0, ""
        self._shown, self._drawn = -math.inf, 0

    def tick(self, k=1, label=None):
        self.done += k
        if label is not None:
            self.label = label
        if not self.on:
            return
        now = time.monotonic()
        if now - self._shown >= REDRAW_S or self.done >= self.total:
            f = min(1.0, self.done / self.total)
            n = int(WIDTH * f)
            line = f"{self.title} [{'#' * n}{'.' * (WIDTH - n)}] {f:4.0%} {self.label[:40]}"
            self.stream.write("\r" + line.ljust(self._drawn))
            self.stream.flush()
            self._shown, self._drawn = now, len(line)

    def close(self):
        if self.on and self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self.stream.flush()
            self._drawn = 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
