"""``fl-drake reproduce``: both results of the paper in one command, with figures, metrics and a report."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``reproduce`` subcommand on ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser(
        "reproduce", help="run the iiwa tracking and the Pendubot swing-up experiments and write report.md"
    )
    parser.add_argument("--out", type=Path, default=Path("results/reproduce"),
                        help="output directory (results/reproduce)")
    parser.add_argument("--quick", action="store_true",
                        help="reduced run (shorter durations, fewer iterations), for tests")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run :func:`fl_drake.reporting.reproduce.reproduce`, print the report; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        ``out`` (Path) and ``quick`` (bool).
    """
    from fl_drake.reporting.reproduce import ReproduceConfig, reproduce

    start = time.perf_counter()

    def progress(message: str) -> None:
        print(f"[{time.perf_counter() - start:6.0f} s] {message}", file=sys.stderr, flush=True)

    result = reproduce(ReproduceConfig(out_dir=args.out, quick=args.quick), progress)
    print(result.report_path.read_text())
    print(f"report: {result.report_path}\nmetrics: {result.metrics_path}\nwall time: {result.wall_time_s:.0f} s")
    return 0
