"""``fl-drake pendubot``: the learned Pendubot swing-up (Fig. 4–5 analogues, metrics JSON, optional Meshcat HTML)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> None:
    """Register the ``pendubot`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers object.
    """
    parser = subparsers.add_parser(
        "pendubot",
        help="Pendubot swing-up with learned PFL and DirectCollocation re-planning",
        description="Plan -> execute with PFL + online eps_a -> learn eps_u -> re-plan, until the swing-up succeeds.",
    )
    parser.add_argument("--mismatch", type=float, default=0.3, help="relative inertial-parameter error in [0, 1)")
    parser.add_argument("--seed", type=int, default=0, help="perturbation / planner seed")
    parser.add_argument("--max-iterations", type=int, default=6, help="trials at most")
    parser.add_argument("--encoder-bits", type=int, default=None, help="encoder resolution 2**bits (default ideal)")
    parser.add_argument("--estimator-window", type=int, default=None,
                        help="online Savitzky-Golay window of the estimator's sample (odd >= 5; default central "
                             "differences); use with --encoder-bits")
    parser.add_argument("--perturbation", choices=("uniform", "signs"), default="signs",
                        help="how the nominal parameters are drawn (signs: every one off by exactly the mismatch)")
    parser.add_argument("--no-learning", action="store_true", help="baseline: no eps_a / eps_u (one trial)")
    parser.add_argument("--out", type=Path, default=Path("results/pendubot"), help="output directory")
    parser.add_argument("--html", action="store_true", help="also write a self-contained Meshcat animation")
    parser.set_defaults(func=run)


def _table(result) -> str:
    lines = ["| iteration | plan T [s] | planner [s] | rms error q_a, q_u [rad] | final error |q|, |qdot| | "
             "min tip [m] | success |", "|---|---|---|---|---|---|---|"]
    for it in result.iterations:
        if it.plan is None:
            lines.append(f"| {it.iteration} | planning failed | {it.planner_time:.1f} | | | | False |")
            continue
        fe = it.final_state_error
        lines.append(
            f"| {it.iteration} | {it.plan.duration:.2f} | {it.planner_time:.1f} | {it.tracking_rms[0]:.3f}, "
            f"{it.tracking_rms[1]:.3f} | {max(abs(fe[0]), abs(fe[1])):.3f}, {max(abs(fe[2]), abs(fe[3])):.3f} | "
            f"{it.min_tip_height:.2f} | {it.success} |"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the experiment, print the per-iteration table, write figures and ``metrics.json``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``pendubot`` subcommand.

    Returns
    -------
    int
        0 (the outcome is in the table and metrics.json).
    """
    from fl_drake.experiments.pendubot_swingup import PendubotSwingUpConfig, run_pendubot_swingup
    from fl_drake.plotting.pendubot import plot_swingup_frames, plot_swingup_iterations, write_swingup_html

    config = PendubotSwingUpConfig(
        mismatch=args.mismatch,
        seed=args.seed,
        max_iterations=args.max_iterations,
        encoder_bits=args.encoder_bits,
        estimator_window=args.estimator_window,
        perturbation=args.perturbation,
        learn=not args.no_learning,
        compare_without_residual=not args.no_learning,
        verbose=True,
    )
    result = run_pendubot_swingup(config)
    print(_table(result))
    print(f"success={result.success} iterations_to_success={result.iterations_to_success} "
          f"wall={result.wall_time:.1f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if any(it.times.size for it in result.iterations):
        files.append(plot_swingup_iterations(result, out / "fig4_iterations.png"))
        files.append(plot_swingup_frames(result, out / "fig5_frames.png"))
        if args.html:
            files.append(write_swingup_html(result, out / "swingup.html"))
    metrics = out / "metrics.json"
    metrics.write_text(json.dumps(result.summary(), indent=2))
    files.append(metrics)
    for f in files:
        print(f"wrote {f}", file=sys.stderr)
    return 0
