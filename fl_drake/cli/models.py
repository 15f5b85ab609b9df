"""``fl-drake models``: print a summary table of the robots that ship with fl_drake."""

from __future__ import annotations

import argparse
import math

from fl_drake.models import RobotSummary, robot_summaries

__all__ = ["add_parser", "format_summary", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``models`` subcommand on ``subparsers``."""
    parser = subparsers.add_parser("models", help="print each shipped robot's summary (dofs, mass, limits)")
    parser.set_defaults(func=run)


def _fmt(value: float) -> str:
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return f"{value:.4g}"


def format_summary(summary: RobotSummary) -> str:
    """Return a markdown table of one robot's joints and a header line with its totals.

    Parameters
    ----------
    summary : RobotSummary
        From :func:`fl_drake.models.summarize_robot`.

    Returns
    -------
    str
        Multi-line text.
    """
    lines = [
        f"## {summary.name}: {summary.num_dofs} dofs, actuated {len(summary.actuated_joints)} "
        f"({', '.join(summary.actuated_joints)}), passive {len(summary.passive_joints)}"
        f"{' (' + ', '.join(summary.passive_joints) + ')' if summary.passive_joints else ''}, "
        f"total mass {summary.total_mass:.4f} kg (moving bodies {summary.moving_mass:.4f} kg)",
        "",
        "| joint | actuated | lower [rad] | upper [rad] | velocity [rad/s] | torque limit [N·m] |",
        "|---|---|---|---|---|---|",
    ]
    torque = dict(zip(summary.actuated_joints, summary.torque_limits, strict=True))
    for name, (lower, upper), velocity in zip(
        summary.joint_names, summary.position_limits, summary.velocity_limits, strict=True
    ):
        limit = _fmt(torque[name]) if name in torque else "passive"
        lines.append(
            f"| {name} | {'yes' if name in torque else 'no'} | {_fmt(lower)} | {_fmt(upper)} | {_fmt(velocity)} "
            f"| {limit} |"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the summary tables; return 0."""
    del args
    print("\n\n".join(format_summary(s) for s in robot_summaries()))
    return 0
