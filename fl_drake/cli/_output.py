"""What the CLI commands share about their output (internal module of :mod:`fl_drake.cli`): the ``--out`` check made
before a run, and the progress bar on stderr."""

from __future__ import annotations

import sys
from pathlib import Path

__all__ = ["progress_bar", "writable_out"]


def writable_out(command: str, out: Path | None) -> Path | None:
    """``out`` created and writable (None stays None), else a ValueError naming ``{command}.--out``.

    Parameters
    ----------
    command : str
        The subcommand (``"track"``, ``"iiwa-lcm"``), named in the error.
    out : Path or None
        The ``--out`` directory.
    """
    if out is None:
        return None
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".fl_drake_write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"{command}.--out: expected a writable directory, received {str(out)!r} ({error})") from None
    return out


def progress_bar(*labels_and_fraction: object) -> None:
    """Draw ``labels… [####....] fraction %`` on stderr (a progress callback: the labels, then the fraction in [0, 1]).

    Parameters
    ----------
    *labels_and_fraction : object
        The labels (joined by spaces) and, last, the fraction done.
    """
    *labels, fraction = labels_and_fraction
    width = 30
    filled = int(round(width * fraction))
    name = " ".join(str(x) for x in labels)
    sys.stderr.write(f"\r{name:>24} [{'#' * filled}{'.' * (width - filled)}] {100 * fraction:5.1f} %")
    if fraction >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()
