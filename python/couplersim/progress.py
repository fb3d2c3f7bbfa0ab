"""A plain-text progress bar for runs, for the ``progress`` callback of
:func:`couplersim.simulate`.

On a terminal it redraws one line on stderr (simulated time, percent, elapsed wall time) at
most every ``interval`` seconds; elsewhere (a pipe, a log file) it stays silent during the run
and prints one final line. Disabled entirely with ``enabled=False``.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``bar = ProgressBar(t_end)``; pass ``bar`` as ``progress=`` and call ``bar.finish()``
    (or ``bar.close()`` on failure) afterwards. Never cancels the run."""

    def __init__(
        self,
        t_end: float,
        *,
        stream: TextIO | None = None,
        enabled: bool = True,
        tty: bool | None = None,
        width: int = 30,
        interval: float = 0.1,
        label: str = "simulating",
    ) -> None:
        self.t_end = float(t_end)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty()) if callable(isatty) else False
        self.tty = tty
        self.width = width
        self.interval = interval
        self.label = label
        self.start = time.monotonic()
        self._last_draw = -1e9
        self._drawn = False
        self.t = 0.0

    def elapsed(self) -> float:
        return time.monotonic() - self.start

    def line(self, t: float) -> str:
        frac = min(max(t / self.t_end, 0.0), 1.0) if self.t_end > 0 else 1.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        return (
            f"{self.label} [{bar}] {t:.3f} / {self.t_end:.3f} s  {100 * frac:5.1f} %  "
            f"elapsed {self.elapsed():.1f} s"
        )

    def __call__(self, t_s: float) -> None:
        self.t = float(t_s)
        if not (self.enabled and self.tty):
            return None
        now = time.monotonic()
        if now - self._last_draw >= self.interval:
            self._last_draw = now
            self.stream.write("\r" + self.line(self.t) + "\x1b[K")
            self.stream.flush()
            self._drawn = True
        return None

    def finish(self, t_s: float | None = None) -> None:
        """Print the final line (on a terminal: the completed bar)."""
        if t_s is not None:
            self.t = float(t_s)
        if not self.enabled:
            return
        text = self.line(self.t)
        if self.tty:
            self.stream.write("\r" + text + "\x1b[K\n")
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._drawn = False

    def close(self, message: str | None = None) -> None:
        """End the bar's line after a failure (so the error message starts on a new line)."""
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
        if message and self.enabled:
            self.stream.write(message + "\n")
            self.stream.flush()


__all__ = ["ProgressBar"]
