"""``fl-drake iiwa``: learned feedback linearization on the iiwa 7 -- the paper's Fig. 2, baselines, payload, reuse.

Modes (tables from :mod:`fl_drake.reporting.iiwa`, figures from :mod:`fl_drake.plotting`, all into ``--out``):

* default: nominal, learned and oracle on one task -- ``fig2_iiwa.png``, ``rms_bars_iiwa.png``,
  ``iiwa_metrics.json`` (``--html``: ``iiwa_animation.html``);
* ``--compare``: PD, nominal FL, Drake's C++ IDC, Slotine–Li adaptive, learned FL (both GP inputs) and oracle, with
  ideal sensing, a 20-bit encoder + friction, and a payload change -- ``iiwa_baselines.json``, ``payload_iiwa.png``;
* ``--payload-kg KG [--payload-at S]``: a payload attached mid-run, every controller -- ``payload_iiwa.png``,
  ``iiwa_payload.json``;
* ``--save-gp PATH`` / ``--load-gp PATH``: save the learned GP after the run / start the learned controller from a
  saved one (refused before the run if it was learned for another robot, input layout or period).

The sensor is stated with ``--encoder-bits`` (and ``--friction`` for unmodeled friction in the true plant); the
estimator and the GP noise follow from it (:class:`fl_drake.config.SensingConfig`). Disturbances the controller is
not told about: ``--position-noise``, ``--velocity-noise``, ``--delay``, ``--torque-noise``, ``--torque-response``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

from fl_drake.choices import AccelerationInput, values
from fl_drake.cli._disturbance_args import add_disturbance_arguments, disturbances_from_args
from fl_drake.cli._output import progress_bar

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``iiwa`` subcommand on ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser("iiwa", help="learned FL on the iiwa 7 (paper Fig. 2), baselines, payload, reuse")
    parser.add_argument("--mismatch", type=float, default=0.2, help="relative inertial-parameter error (0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter perturbation (0)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per controller (20)")
    parser.add_argument("--encoder-bits", type=int, default=None, help="encoder resolution in bits (ideal)")
    parser.add_argument("--friction", action="store_true", help="unmodeled joint friction in the true plant")
    parser.add_argument("--gp-input", choices=values(AccelerationInput), default="commanded",
                        help="acceleration block of the GP input: commanded u (default) or measured q̈ (the paper's)")
    parser.add_argument("--compare", action="store_true", help="every baseline in three scenarios")
    parser.add_argument("--payload-kg", type=float, default=None, help="attach a payload of this mass [kg]")
    parser.add_argument("--payload-at", type=float, default=None, help="attach time [s] (half the run)")
    parser.add_argument("--save-gp", type=Path, default=None, help="save the learned GP to this file")
    parser.add_argument("--load-gp", type=Path, default=None, help="start the learned controller from this GP file")
    add_disturbance_arguments(parser)
    parser.add_argument("--out", type=Path, default=Path("results/iiwa"), help="output directory (results/iiwa)")
    parser.add_argument("--html", action="store_true", help="also write a self-contained Meshcat HTML animation")
    parser.set_defaults(func=run)


def _config(args: argparse.Namespace) -> object:
    from fl_drake.config import SensingConfig
    from fl_drake.config.payload import Payload
    from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig

    disturbances = disturbances_from_args(args)
    payload = None
    if args.payload_kg is not None:
        at = 0.5 * args.duration if args.payload_at is None else args.payload_at
        payload = Payload(mass_kg=args.payload_kg, attach_at_s=at)
    config = IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=args.encoder_bits), friction=args.friction,
                                mismatch=args.mismatch, seed=args.seed, duration_s=args.duration,
                                disturbances=disturbances, payload=payload, initial_gp=args.load_gp)
    return replace(config, learning=replace(config.learning, acceleration_input=args.gp_input))


def _write_json(path: Path, data: object) -> Path:
    path.write_text(json.dumps(data, indent=2))
    return path


def run(args: argparse.Namespace) -> int:
    """Run the chosen mode, print its table, write figures and metrics; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``iiwa`` subcommand.
    """
    from fl_drake.experiments.iiwa_results import config_summary
    from fl_drake.experiments.iiwa_tracking import run_iiwa_comparison
    from fl_drake.reporting import iiwa as tables

    config = _config(args)  # every setting is validated here, and a GP file before anything runs
    if args.load_gp is not None:
        from fl_drake.diagrams.tracking import build_tracking_diagram

        build_tracking_diagram(replace(config, controller="learned"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if args.compare:
        from fl_drake.experiments.iiwa_baselines import run_iiwa_baselines
        from fl_drake.plotting.iiwa import plot_payload_change

        scenarios = run_iiwa_baselines(replace(config, payload=None), progress=progress_bar)
        print(tables.baselines_table(scenarios))
        print("\npayload scenario:\n" + tables.payload_table(scenarios["payload"]))
        written.append(plot_payload_change(scenarios["payload"].results, out / "payload_iiwa.png"))
        written.append(_write_json(out / "iiwa_baselines.json",
                                   {name: c.metrics() for name, c in scenarios.items()}))
        comparison = scenarios["ideal"]
    elif config.payload is not None:
        from fl_drake.experiments.iiwa_payload import run_iiwa_payload
        from fl_drake.plotting.iiwa import plot_payload_change

        comparison = run_iiwa_payload(config, config.payload, progress=progress_bar)
        print(tables.payload_table(comparison))
        written.append(plot_payload_change(comparison.results, out / "payload_iiwa.png"))
        written.append(_write_json(out / "iiwa_payload.json", comparison.metrics()))
    else:
        from fl_drake.diagrams.iiwa_replay import write_meshcat_html
        from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_rms_bars

        comparison = run_iiwa_comparison(config, ("nominal", "learned", "oracle"), progress=progress_bar)
        print(tables.comparison_table(comparison))
        results = comparison.results
        written += [plot_fig2_analogue(results["nominal"], results["learned"], out / "fig2_iiwa.png"),
                    plot_rms_bars(results, out / "rms_bars_iiwa.png")]
        metrics = comparison.metrics()
        metrics["config"] = config_summary(results["learned"].config)
        metrics["perturbation"] = results["nominal"].perturbation.as_rows()
        written.append(_write_json(out / "iiwa_metrics.json", json.loads(json.dumps(metrics, default=_plain))))
        if args.html:
            written.append(write_meshcat_html({"nominal": results["nominal"], "learned": results["learned"]},
                                              out / "iiwa_animation.html"))
    if args.save_gp is not None:
        learned = comparison.results.get("learned")
        if learned is None:
            raise ValueError("--save-gp: expected a run of the learned controller, received none")
        written.append(learned.save_gp(args.save_gp))
    for path in written:
        print(f"wrote {path}")
    return 0


def _plain(value: object) -> object:
    import numpy as np

    return np.asarray(value).tolist()
