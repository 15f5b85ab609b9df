"""Progress of a sweep: :class:`SweepProgress` and the stderr line (internal module of :mod:`fl_drake.robustness`)."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import TextIO

from fl_drake.robustness._records import SweepRecord

__all__ = ["StderrProgress", "SweepProgress", "format_duration"]


@dataclass(frozen=True)
class SweepProgress:
    """State of a running sweep, passed to a ``progress`` callable after the start and after every point.

    Attributes
    ----------
    done : int
        Points with a record (resumed from the file + finished now, failures included).
    total : int
        Points of the sweep (``len(configs)``).
    failed : int
        Points whose record has an error (resumed ones included).
    resumed : int
        Points taken from the results file without recomputing.
    elapsed_s : float
        Wall-clock time since the sweep started [s].
    eta_s : float or None
        Estimated time to the end [s]: ``elapsed / computed * remaining``; None before the first computed point.
    record : SweepRecord or None
        The record that just finished (None on the first call, and for every point of a duplicate config
        after the first).
    """

    done: int
    total: int
    failed: int
    resumed: int
    elapsed_s: float
    eta_s: float | None
    record: SweepRecord | None

    @property
    def finished(self) -> bool:
        """True once every point has a record."""
        return self.done >= self.total


def format_duration(seconds: float | None) -> str:
    """``"h:mm:ss"`` (``"?"`` for None).

    Parameters
    ----------
    seconds : float or None
        A duration [s].
    """
    if seconds is None:
        return "?"
    whole = int(round(seconds))
    return f"{whole // 3600}:{whole // 60 % 60:02d}:{whole % 60:02d}"


class StderrProgress:
    """Writes :class:`SweepProgress` as one updating line (``\\r``) on a terminal, and a final line.

    On a stream that is not a terminal (a log file, a captured stream) it writes a full line at most every
    ``interval_s`` seconds, plus the final line.

    Parameters
    ----------
    stream : TextIO, optional
        Where to write; default ``sys.stderr`` at each call.
    interval_s : float
        Minimum time between two lines on a non-terminal stream [s].
    """

    def __init__(self, stream: TextIO | None = None, interval_s: float = 10.0) -> None:
        self._stream = stream
        self._interval_s = interval_s
        self._last = -float("inf")
        self._width = 0

    def __call__(self, progress: SweepProgress) -> None:
        """Write the line of ``progress``.

        Parameters
        ----------
        progress : SweepProgress
            The current state.
        """
        stream = self._stream if self._stream is not None else sys.stderr
        text = (f"sweep: {progress.done}/{progress.total} done, {progress.failed} failed"
                f"{f', {progress.resumed} resumed' if progress.resumed else ''}, "
                f"elapsed {format_duration(progress.elapsed_s)}, ETA {format_duration(progress.eta_s)}")
        tty = bool(getattr(stream, "isatty", lambda: False)())
        if tty:
            stream.write("\r" + text.ljust(self._width) + ("\n" if progress.finished else ""))
            self._width = len(text)
        else:
            now = time.monotonic()
            if not progress.finished and now - self._last < self._interval_s:
                return
            self._last = now
            stream.write(text + "\n")
        stream.flush()
