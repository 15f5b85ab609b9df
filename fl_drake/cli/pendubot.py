"""``fl-drake pendubot``: the learned Pendubot swing-up (Fig. 4–5 analogues, leaderboard table, metrics, policy).

``fl-drake acrobot`` (:mod:`fl_drake.cli.acrobot`) is the same command on the acrobot: one parser, config builder and
runner here, told which robot (``_ROBOTS``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from fl_drake.choices import Distribution, PlannerCost, values
from fl_drake.cli._disturbance_args import add_disturbance_arguments, disturbances_from_args

__all__ = ["add_parser", "config_from_args", "run"]

_ROBOTS = {
    "pendubot": ("PendubotSwingUpConfig", "default",
                 "Pendubot swing-up with learned PFL and re-planning, scored by the RealAIGym leaderboard",
                 "true Pendubot: PILCO-sized default (3.5 N*m) or the DFKI C.0 hardware model (6 N*m)"),
    "acrobot": ("AcrobotSwingUpConfig", "dfki_c0",
                "Acrobot (elbow actuated, shoulder passive) swing-up with learned PFL and re-planning, scored by the "
                "RealAIGym acrobot leaderboard",
                "true acrobot: the DFKI C.0 hardware model with 6 N*m on the elbow, or the PILCO-sized default "
                "(3.5 N*m on the elbow)"),
}
"""Per robot: the config class (in :mod:`fl_drake.experiments`), the default ``--robot``, the help texts."""


def _config_class(robot: str) -> type:
    import fl_drake.experiments as experiments

    return getattr(experiments, _ROBOTS[robot][0])


def _default(name: str, robot: str = "pendubot") -> object:
    return {f.name: f.default for f in dataclasses.fields(_config_class(robot))}[name]


def add_parser(subparsers, robot: str = "pendubot") -> None:
    """Register the ``pendubot`` subcommand (or, with ``robot="acrobot"``, ``acrobot``).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers object.
    robot : str
        ``"pendubot"`` or ``"acrobot"``: the subcommand's name and robot.
    """
    _, default_robot, help_text, robot_help = _ROBOTS[robot]
    parser = subparsers.add_parser(
        robot, help=help_text,
        description="Plan -> execute with PFL + online eps_a -> learn eps_u -> re-plan, until the swing-up succeeds. "
                    "Prints each iteration as it ends, then the per-iteration table (leaderboard v2 criteria).",
    )
    from fl_drake.choices import PendubotModel

    parser.add_argument("--robot", choices=values(PendubotModel), default=default_robot, help=robot_help)
    parser.add_argument("--mismatch", type=float, default=_default("mismatch", robot),
                        help="relative inertial-parameter error in [0, 1)")
    parser.add_argument("--seed", type=int, default=_default("seed", robot), help="perturbation / planner / noise seed")
    parser.add_argument("--max-iterations", type=int, default=_default("max_iterations", robot), help="trials at most")
    parser.add_argument("--encoder-bits", type=int, default=None, help="encoder resolution 2**bits (default ideal)")
    parser.add_argument("--distribution", "--perturbation", dest="distribution", choices=values(Distribution),
                        default=str(_default("distribution", robot)),
                        help="how the nominal parameters are drawn (signs: every one off by exactly the mismatch)")
    parser.add_argument("--cost", choices=values(PlannerCost), default=None,
                        help="planner cost (default: the library's)")
    parser.add_argument("--no-learning", action="store_true", help="baseline: no eps_a / eps_u (one trial)")
    parser.add_argument("--paper", action="store_true",
                        help="the paper's loop: GPs only (no model refit), measured q̈_a in ε_a, effort plans")
    add_disturbance_arguments(parser)
    parser.add_argument("--out", type=Path, default=Path(f"results/{robot}"), help="output directory")
    parser.add_argument("--html", action="store_true", help="also write a self-contained Meshcat animation")
    parser.add_argument("--global-protocol", action="store_true",
                        help="then plan a library of swing-ups from a grid of rest states and run RealAIGym's global "
                             "protocol (60 s, 15 random resets, seed = --seed)")
    parser.add_argument("--library-starts", type=int, default=6,
                        help="the library's starts per joint (with --global-protocol; n*n - 1 plans)")
    parser.add_argument("--library-growth", type=int, default=None, metavar="G",
                        help="plans added where simulated resets leave the grid's library uncovered (with "
                             "--global-protocol; default: the robot's, fl_drake.planning.LIBRARY_PLAN_DEFAULTS)")
    parser.set_defaults(func=run, robot_kind=robot)


def config_from_args(args: argparse.Namespace):
    """The :class:`~fl_drake.experiments.PendubotSwingUpConfig` of parsed ``pendubot`` arguments (the
    :class:`~fl_drake.experiments.AcrobotSwingUpConfig` of ``acrobot`` arguments).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``pendubot`` (or ``acrobot``) subcommand.
    """
    from fl_drake.models import PendubotParameters

    kind = _config_class(getattr(args, "robot_kind", "pendubot"))
    base = kind.paper() if args.paper else kind()
    planning = base.planning
    if args.cost is not None:
        planning = dataclasses.replace(planning, planner=dataclasses.replace(planning.planner, cost=args.cost))
    return dataclasses.replace(base, mismatch=args.mismatch, seed=args.seed, max_iterations=args.max_iterations,
                               true_parameters=PendubotParameters.named(args.robot),
                               sensing=dataclasses.replace(base.sensing, encoder_bits=args.encoder_bits),
                               disturbances=disturbances_from_args(args), distribution=args.distribution,
                               learn=not args.no_learning, compare_without_residual=not args.no_learning,
                               planning=planning)


def run(args: argparse.Namespace) -> int:
    """Run the experiment, print progress and the per-iteration table, write figures, metrics.json and the policy.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``pendubot`` (or ``acrobot``) subcommand.

    Returns
    -------
    int
        0 (the outcome is in the table and metrics.json).
    """
    from fl_drake.diagrams.swingup_replay import write_swingup_html
    from fl_drake.experiments import pendubot_learning
    from fl_drake.plotting.pendubot import plot_swingup_frames, plot_swingup_iterations, plot_swingup_scores
    from fl_drake.reporting.pendubot import swingup_iterations_table

    config = config_from_args(args)
    kind = getattr(args, "robot_kind", "pendubot")
    print(f"[{kind}] {args.robot} robot, mismatch {config.mismatch:g}, seed {config.seed}, up to "
          f"{config.max_iterations} trials; each trial reports as it ends", file=sys.stderr, flush=True)
    loop = getattr(pendubot_learning, f"run_{kind}_swingup")
    result = loop(config, progress=lambda p: print(p.line(), file=sys.stderr, flush=True))
    summary = result.summary()
    print(swingup_iterations_table(summary))
    print(f"success={result.success} iterations_to_success={result.iterations_to_success} "
          f"score_v2={summary['score_v2']} wall={result.wall_time:.1f} s")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if any(it.times.size for it in result.iterations):
        files.append(plot_swingup_iterations(result, out / "fig4_iterations.png"))
        files.append(plot_swingup_frames(result, out / "fig5_frames.png"))
        files.append(plot_swingup_scores(result, out / "scores.png"))
        if args.html:
            files.append(write_swingup_html(result, out / "swingup.html"))
    policy = result.policy
    if args.global_protocol and result.success:
        policy, summary["global"] = _global_protocol(result, config, args)
    if policy is not None:
        files.append(policy.save(out / "policy"))
    metrics = out / "metrics.json"
    metrics.write_text(json.dumps(summary, indent=2))
    files.append(metrics)
    for f in files:
        print(f"wrote {f}", file=sys.stderr)
    return 0


def _global_protocol(result, config, args: argparse.Namespace):
    """The learned policy with a library, and its global-protocol summary (printed)."""
    from fl_drake.experiments.any_start import build_swingup_library
    from fl_drake.experiments.global_swingup import run_global_swingup
    from fl_drake.planning.swingup_library import SwingUpLibraryConfig

    grid = SwingUpLibraryConfig(starts_per_joint=args.library_starts, growth_plans=args.library_growth)

    def said(done: int, total: int, seconds: float, feasible: bool) -> None:
        print(f"library start {done}/{total}: {seconds:.1f} s{'' if feasible else ' (no plan)'}", file=sys.stderr,
              flush=True)

    library = build_swingup_library(result.policy, config, grid, progress=said)
    policy = dataclasses.replace(result.policy, library=library)
    run = run_global_swingup(policy, seed=args.seed)
    g = run.summary()
    print(f"global protocol: score_v3={g['score']:.3f} uptime={g['uptime_s']:.1f} s swingups={g['swingups']}/"
          f"{g['segments']} call p50/p99={g['call_time_p50_ms']:.2f}/{g['call_time_p99_ms']:.2f} ms")
    return policy, g
