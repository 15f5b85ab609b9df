"""``fl-drake acrobot``: the learned acrobot swing-up (elbow actuated), the ``pendubot`` command told the robot.

The same flags as ``fl-drake pendubot`` (:mod:`fl_drake.cli.pendubot`) with the acrobot's defaults
(:class:`~fl_drake.experiments.AcrobotSwingUpConfig`: ``--robot dfki_c0``, 6 N·m on the elbow; ``--out
results/acrobot``); it runs :func:`~fl_drake.experiments.run_acrobot_swingup` and writes the same table, figures,
``metrics.json`` and policy.
"""

from __future__ import annotations

import argparse

from fl_drake.cli import pendubot as _shared

__all__ = ["add_parser", "config_from_args", "run"]


def add_parser(subparsers) -> None:
    """Register the ``acrobot`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers object.
    """
    _shared.add_parser(subparsers, robot="acrobot")


def config_from_args(args: argparse.Namespace):
    """The :class:`~fl_drake.experiments.AcrobotSwingUpConfig` of parsed ``acrobot`` arguments.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``acrobot`` subcommand.
    """
    return _shared.config_from_args(args)


def run(args: argparse.Namespace) -> int:
    """Run the acrobot loop; print progress and the table; write figures, ``metrics.json`` and the policy.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``acrobot`` subcommand.

    Returns
    -------
    int
        0 (the outcome is in the table and metrics.json).
    """
    return _shared.run(args)
