"""One renderer for every results table of fl_drake (CLI output, report.md, README): markdown, fixed formats."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

__all__ = ["format_number", "markdown_table"]


def format_number(value: object, spec: str = ".3g") -> str:
    """A table cell: numbers with ``spec``, None as "–", non-finite as "inf" / "nan", bools as yes/no.

    Parameters
    ----------
    value : object
        The value.
    spec : str
        A format spec for finite numbers (``".3g"``, ``".2e"``, ``".1f"``, ...).
    """
    if value is None:
        return "–"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | float | np.integer | np.floating):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return format(v, spec)
    return str(value)


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[object]], spec: str = ".3g") -> str:
    """A GitHub-markdown table.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequences
        One sequence per row, as long as ``header``; cells go through :func:`format_number` with ``spec``
        (strings are kept as they are).
    spec : str
        Number format of every numeric cell.

    Returns
    -------
    str
        The table, lines joined by ``\\n`` (no trailing newline).
    """
    header = [str(h) for h in header]
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    for row in rows:
        cells = [format_number(c, spec) for c in row]
        if len(cells) != len(header):
            raise ValueError(f"rows: expected {len(header)} cells per row (the header's), received {len(cells)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
