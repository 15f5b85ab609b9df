"""``fl-drake iiwa``: nominal vs learned vs oracle feedback linearization on the iiwa 7 (the paper's Fig. 2).

Runs the three controllers on the same task with :meth:`IiwaTrackingConfig.recommended` learning options for the
chosen sensing, prints a metrics table, and writes ``fig2_iiwa.png``, ``rms_bars_iiwa.png`` and
``iiwa_metrics.json`` (plus ``iiwa_animation.html`` with ``--html``) into ``--out``.

``--gp-input measured`` replaces only the acceleration block of the GP input by the finite-difference ``q̈`` (the
paper's ``X = (q, q̇, q̈)``; queries stay at ``(q, q̇, u)``). With the ideal encoder that is exactly
:meth:`IiwaTrackingConfig.paper`; with ``--encoder-bits`` the recommended smoothing and noise variance are kept.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from fl_drake.experiments.iiwa_tracking import IiwaComparison, IiwaTrackingConfig, run_iiwa_comparison

__all__ = ["GP_INPUTS", "add_parser", "format_table", "run"]

CONTROLLERS = ("nominal", "learned", "oracle")
_ROUND_OFF_RAD = 1e-9  # a denominator error below this is round-off (a joint held at rest): its ratio is shown as –
GP_INPUTS = ("commanded", "measured")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``iiwa`` subcommand on ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser("iiwa", help="nominal vs learned vs oracle FL on the iiwa 7 (paper Fig. 2)")
    parser.add_argument("--mismatch", type=float, default=0.2, help="relative inertial-parameter error (0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter perturbation (0)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds per controller (20)")
    parser.add_argument("--encoder-bits", type=int, default=None, help="encoder resolution in bits (ideal)")
    parser.add_argument("--friction", action="store_true", help="unmodeled joint friction in the true plant")
    parser.add_argument("--gp-input", choices=GP_INPUTS, default="commanded",
                        help="acceleration block of the GP input: commanded u (default) or measured q̈ (the paper's)")
    parser.add_argument("--out", type=Path, default=Path("results/iiwa"), help="output directory (results/iiwa)")
    parser.add_argument("--html", action="store_true", help="also write a self-contained Meshcat HTML animation")
    parser.set_defaults(func=run)


def format_table(comparison: IiwaComparison) -> str:
    """Markdown table of the per-joint final-period RMS errors and the nominal/learned, learned/oracle ratios.

    A ratio whose denominator error is below 1e-9 rad (round-off: the oracle holds a joint at rest exactly) is
    shown as "–".

    Parameters
    ----------
    comparison : IiwaComparison
        Results of nominal, learned and oracle (any subset).

    Returns
    -------
    str
        Multi-line text.
    """
    results = comparison.results
    n = next(iter(results.values())).q.shape[1]
    header = "| quantity | " + " | ".join(f"j{j}" for j in range(1, n + 1)) + " | real-time factor |"
    lines = [header, "|---" * (n + 2) + "|"]
    for name, result in results.items():
        cells = " | ".join(f"{v:.2e}" for v in result.final_period_rms_error)
        lines.append(f"| {name} RMS, last period [rad] | {cells} | {result.real_time_factor:.2f} |")
    for num, den in (("nominal", "learned"), ("learned", "oracle")):
        if {num, den} <= results.keys():
            floor = results[den].final_period_rms_error <= _ROUND_OFF_RAD
            cells = " | ".join("–" if at_floor else f"{v:.3g}"
                               for v, at_floor in zip(comparison.ratio(num, den), floor, strict=True))
            lines.append(f"| {num} / {den} | {cells} | |")
    return "\n".join(lines)


def _progress(name: str, fraction: float) -> None:
    width = 30
    filled = int(round(width * fraction))
    sys.stderr.write(f"\r{name:>8} [{'#' * filled}{'.' * (width - filled)}] {100 * fraction:5.1f} %")
    if fraction >= 1.0:
        sys.stderr.write("\n")
    sys.stderr.flush()


def run(args: argparse.Namespace) -> int:
    """Run the comparison, print the table, write figures and metrics; return 0.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``iiwa`` subcommand.
    """
    from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_rms_bars, write_meshcat_html

    config = IiwaTrackingConfig.recommended(encoder_bits=args.encoder_bits, friction=args.friction,
                                            mismatch=args.mismatch, seed=args.seed, duration_s=args.duration)
    config = replace(config, gp=replace(config.gp, acceleration_input=args.gp_input))
    comparison = run_iiwa_comparison(config, CONTROLLERS, progress=_progress)
    print(format_table(comparison))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = comparison.results
    written = [
        plot_fig2_analogue(results["nominal"], results["learned"], out / "fig2_iiwa.png"),
        plot_rms_bars(results, out / "rms_bars_iiwa.png"),
    ]
    metrics = comparison.metrics()
    metrics["config"] = {"mismatch": config.mismatch, "seed": config.seed, "duration_s": config.duration_s,
                         "encoder_bits": config.encoder_bits, "friction": config.friction,
                         "smoothing_window": config.smoothing_window,
                         "gp": {k: getattr(config.gp, k) for k in config.gp.__dataclass_fields__},
                         "perturbation_distribution": config.perturbation_distribution}
    metrics["perturbation"] = results["nominal"].perturbation.as_rows()
    metrics_path = out / "iiwa_metrics.json"
    metrics_path.write_text(json.dumps(metrics, indent=2, default=lambda v: np.asarray(v).tolist()))
    written.append(metrics_path)
    if args.html:
        written.append(write_meshcat_html({"nominal": results["nominal"], "learned": results["learned"]},
                                          out / "iiwa_animation.html"))
    for path in written:
        print(f"wrote {path}")
    return 0
