"""Command-line interface ``fl-drake``: a thin argparse layer over :mod:`fl_drake.experiments`.

Each subcommand lives in its own module with ``add_parser(subparsers)``; :func:`main` wires them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

__all__ = ["build_parser", "main"]

_SUBCOMMAND_MODULES = ("models", "iiwa", "iiwa_lcm", "pendubot", "acrobot", "reproduce", "robustness", "track")


def build_parser() -> argparse.ArgumentParser:
    """Return the ``fl-drake`` argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="fl-drake",
        description="Learning feedback-linearization control without torque measurements, on Drake.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _SUBCOMMAND_MODULES:
        importlib.import_module(f"{__name__}.{name}").add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``fl-drake`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments without the program name.

    Returns
    -------
    int
        0 on success, non-zero on failure (2 for bad arguments).
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as error:
        print(f"fl-drake {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
