"""``fl-drake track``: learned feedback linearization on a fully actuated robot of your own (a URDF/SDFormat file).

``fl-drake track --model my_arm.urdf --weld-frame base`` runs the nominal, learned and oracle controllers on the
model's default motion (:func:`fl_drake.experiments.model_trajectory`) and prints the per-joint RMS table; check the
file first with ``fl-drake models my_arm.urdf --weld-frame base``. ``--nominal-model FILE`` states your own model of
the robot instead of the ``--mismatch`` / ``--seed`` perturbation; ``--out DIR`` writes ``track_metrics.json``
(refused before the run if it cannot be written).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fl_drake.choices import Controller, values
from fl_drake.cli._output import progress_bar, writable_out

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``track`` subcommand on ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser("track", help="learned FL tracking on your own fully actuated robot (model file)")
    parser.add_argument("--model", type=Path, required=True, help="URDF/SDFormat file of the robot")
    parser.add_argument("--weld-frame", default=None, help="frame welded to the world (the robot's base link)")
    parser.add_argument("--nominal-model", type=Path, default=None,
                        help="your own model of the robot (same joints) instead of the perturbed one")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per controller (10)")
    parser.add_argument("--controller", nargs="+", choices=values(Controller), default=["nominal", "learned", "oracle"],
                        help="controllers to run, in order (nominal learned oracle)")
    parser.add_argument("--mismatch", type=float, default=0.2, help="relative inertial-parameter error (0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter perturbation (0)")
    parser.add_argument("--encoder-bits", type=int, default=None, help="encoder resolution in bits (ideal)")
    parser.add_argument("--end-effector-frame", default=None, help="frame whose path is reported (the last body)")
    parser.add_argument("--out", type=Path, default=None, help="write track_metrics.json into this directory")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the model and the settings, run the controllers, print the table (and write the metrics); return 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``track`` subcommand.
    """
    from fl_drake.config import SensingConfig
    from fl_drake.experiments.tracking import TrackingConfig, run_tracking_comparison
    from fl_drake.reporting import iiwa as tables

    if not Path(args.model).is_file():
        raise ValueError(f"--model: expected an existing URDF/SDFormat file, received {str(args.model)!r}")
    config = TrackingConfig(model_path=args.model, weld_frame=args.weld_frame, nominal_model_path=args.nominal_model,
                            duration_s=args.duration, mismatch=args.mismatch, seed=args.seed,
                            sensing=SensingConfig(encoder_bits=args.encoder_bits),
                            end_effector_frame=args.end_effector_frame)
    out = writable_out("track", args.out)
    from fl_drake.controller import build_tracking_controller

    build_tracking_controller(config)  # the model, the nominal model and the task meet here, before any run
    comparison = run_tracking_comparison(config, tuple(args.controller), progress=progress_bar)
    print(tables.comparison_table(comparison))
    if out is not None:
        metrics = comparison.metrics()
        path = out / "track_metrics.json"
        path.write_text(json.dumps(metrics, indent=2, default=_plain))
        print(f"wrote {path}")
    return 0


def _plain(value: object) -> object:
    import numpy as np

    if isinstance(value, Path):
        return str(value)
    return np.asarray(value).tolist()
