"""Command-line pieces shared by the benchmark scripts: the ``--out`` option and the JSON report.

A script run as ``python benchmarks/bench_x.py`` has its own folder on ``sys.path``, so ``import _common`` works.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
"""Default folder of the benchmark reports (``benchmarks/results``)."""


def add_out_argument(parser: argparse.ArgumentParser, default_name: str) -> None:
    """Add ``--out`` (a path, default ``benchmarks/results/<default_name>``)."""
    parser.add_argument("--out", type=Path, default=RESULTS / default_name)


def write_json(path: Path, report: object, *, default: Callable[[object], object] | None = None,
               say: Callable[[str], None] | None = None) -> None:
    """Write ``report`` as indented JSON to ``path`` (creating its folder) and say ``wrote <path>`` (stderr).

    ``default`` is passed to ``json.dumps``; ``say`` replaces the message printer.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2, default=default))
    message = f"wrote {path}"
    if say is None:
        print(message, file=sys.stderr)
    else:
        say(message)
