"""``fl-drake models [FILE [--weld-frame NAME]]``: the shipped robots' summaries, or a pre-flight check of a model file.

With ``FILE`` the model is loaded as ``fl-drake track`` loads it (:class:`fl_drake.experiments.TrackingConfig`):
its dofs, actuators, limits and weld are printed, then whether ``fl-drake track`` can serve it; a model-file error
(no actuators, a floating base, an unknown ``--weld-frame``) is printed naming the fix (exit code 2).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from fl_drake.models import RobotSummary, robot_summaries

__all__ = ["add_parser", "format_summary", "preflight", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``models`` subcommand on ``subparsers``."""
    parser = subparsers.add_parser("models", help="print each shipped robot's summary (dofs, mass, limits), or check "
                                   "a model file for `fl-drake track`")
    parser.add_argument("file", nargs="?", type=Path, default=None,
                        help="a URDF/SDFormat file to check (pre-flight of `fl-drake track`)")
    parser.add_argument("--weld-frame", default=None, help="with FILE: the frame welded to the world")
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


def preflight(path: Path | str, weld_frame: str | None = None) -> tuple[str, bool]:
    """The pre-flight report of a model file for ``fl-drake track``, and whether the run can start.

    Parameters
    ----------
    path : path-like
        The URDF/SDFormat file.
    weld_frame : str or None
        The frame welded to the world (None = the file fixes its own base).

    Returns
    -------
    tuple[str, bool]
        The summary table with its weld and readiness lines, and True when the model is fully actuated.

    Raises
    ------
    ValueError
        A model-file error naming the fix (see :meth:`fl_drake.diagrams.TrackingDiagramConfig.add_model`).
    """
    from pydrake.multibody.plant import MultibodyPlant

    from fl_drake.experiments.tracking import TrackingConfig
    from fl_drake.models import summarize_robot

    if not Path(path).is_file():
        raise ValueError(f"models FILE: expected an existing URDF/SDFormat file, received {str(path)!r}")
    config = TrackingConfig(model_path=path, weld_frame=weld_frame)  # parses, welds and checks the model
    plant = MultibodyPlant(0.0)
    instance = config.add_model(plant)
    plant.Finalize()
    summary = summarize_robot(plant, instance)
    weld = (f"weld: {weld_frame} welded to the world" if weld_frame is not None
            else "weld: the file fixes its own base to the world")
    ready = not summary.passive_joints and plant.num_positions() == plant.num_velocities()
    center = ", ".join(f"{c:.3g}" for c in config.trajectory.center)
    amplitude = ", ".join(f"{a:.3g}" for a in config.trajectory.amplitude)
    if ready:
        flags = f"--model {path}" + (f" --weld-frame {weld_frame}" if weld_frame is not None else "")
        verdict = (f"fl-drake track: ready ({flags}); default motion: centre ({center}) rad, amplitude "
                   f"({amplitude}) rad, period {config.trajectory.base_period_s:g} s")
    else:
        verdict = (f"fl-drake track: not served: a fully actuated model is needed (passive joints: "
                   f"{', '.join(summary.passive_joints) or 'none'}; nq={plant.num_positions()}, "
                   f"nv={plant.num_velocities()})")
    return "\n".join([format_summary(summary), "", weld, verdict]), ready


def run(args: argparse.Namespace) -> int:
    """Print the shipped robots' summary tables (0), or the pre-flight report of ``args.file`` (0 if ready, else 1).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``models`` subcommand.
    """
    if args.file is None:
        if args.weld_frame is not None:
            raise ValueError("--weld-frame: expected a model FILE to weld, received none")
        print("\n\n".join(format_summary(s) for s in robot_summaries()))
        return 0
    report, ready = preflight(args.file, args.weld_frame)
    print(report)
    return 0 if ready else 1
