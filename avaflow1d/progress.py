"""The one-line progress bar of the commands (a run's time, a sweep's members)."""

from __future__ import annotations

import sys
import time

__all__ = ["ProgressBar"]


class ProgressBar:
    """A one-line progress bar, drawn on a terminal only (nothing on a pipe or a file).

    Parameters
    ----------
    label : str
        Written before the bar (``"sweep "``).
    stream : file, optional
        Where to draw (default stderr).
    delay : float
        Seconds before the bar first shows (a short run shows none).
    width : int
        Characters of the bar.
    """

    #: Seconds between two redraws.
    interval = 0.1

    def __init__(self, label="", stream=None, delay=0.0, width=30):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.delay = delay
        self.width = width
        self.start = time.perf_counter()
        self.last = -float("inf")
        self.on = self.stream.isatty()
        self.shown = False

    def update(self, fraction, text, final=False):
        """Redraw with `fraction` (0 to 1) done and ``text()`` after the bar.

        `text` is called only when the bar is drawn; the bar is redrawn at most
        every `interval` seconds unless `final`.
        """
        if not self.on:
            return
        now = time.perf_counter()
        if now - self.start < self.delay or (now - self.last < self.interval and not final):
            return
        self.last = now
        bar = "#" * int(self.width * min(max(fraction, 0.0), 1.0))
        self.stream.write(f"\r  {self.label}[{bar:<{self.width}}] {text()}  {now - self.start:5.1f} s")
        self.stream.flush()
        self.shown = True

    def close(self):
        """End the bar's line (if it was drawn)."""
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
