"""``fl-drake robustness``: what the loops survive -- the benchmark's robustness protocol (Pendubot) and the iiwa grid.

Pendubot (DFKI C.0 robot, 30 % mismatch): learn a policy (or take ``--policy``), then run the robustness v2 grid for
the variants *online* (learned policy, online ε_a on), *frozen*, their any-start twins *online_any_start* and
*frozen_any_start* (the policy's plan library) and *relearn* (the full learning loop on every perturbed plant),
each a resumable sweep (``robustness_<variant>.jsonl`` in ``--out``). iiwa: the grid of
:mod:`fl_drake.experiments.iiwa_robustness`. Writes the markdown table (``robustness.md``), ``robustness.json`` and
the figures; the sweeps run on a local process pool (``--workers``) or a Dask scheduler (``--scheduler``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fl_drake.choices import Robot, RobustnessVariant, values

__all__ = ["add_parser", "run"]

_VARIANTS = values(RobustnessVariant)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``robustness`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser("robustness", help="robustness sweeps: the benchmark's protocol and the iiwa grid")
    parser.add_argument("--robot", choices=values(Robot), default=Robot.PENDUBOT.value)
    parser.add_argument("--quick", action="store_true", help="3 values per condition, 3 pulse runs (a smoke run)")
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: one per CPU)")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler address (needs fl_drake[cluster])")
    parser.add_argument("--out", type=Path, default=Path("results/robustness"), help="output directory")
    parser.add_argument("--variants", nargs="+", choices=_VARIANTS, default=list(_VARIANTS),
                        help="Pendubot variants to run (default all)")
    parser.add_argument("--policy", type=Path, default=None,
                        help="a saved SwingUpPolicy directory (default: learn one on the DFKI C.0 robot first)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the nominal model's error (0)")
    parser.set_defaults(func=run)


def _executor(args: argparse.Namespace):
    if args.scheduler is None:
        return None, None
    try:
        from distributed import Client
    except ImportError as error:  # pragma: no cover - depends on the optional extra
        raise ValueError("--scheduler: expected the optional dependency 'distributed' (pip install "
                         "'fl_drake[cluster]'), received an environment without it") from error
    client = Client(args.scheduler)
    return client, client.get_executor()


def _figures(report: dict, robot: str, out: Path) -> list[Path]:
    from fl_drake.plotting.robustness import plot_condition_curves, plot_robustness_bars

    if robot == Robot.PENDUBOT:
        summaries, curves = report["summaries"], report["curves"]
        swept = {c: per for c, per in curves.items() if c != "pulses"}
        figures = [plot_robustness_bars({v: s["fractions"] for v, s in summaries.items()}, out / "robustness_bars.png",
                                        "Pendubot (DFKI C.0, 30 % mismatch): robustness v2 success fraction")]
        if swept:
            figures.append(plot_condition_curves(swept, out / "robustness_curves.png"))
        return figures
    curves: dict = {}
    for row in report["rows"]:
        for key, label in (("nominal_over_learned", "nominal / learned (median)"),
                           ("learned_over_oracle", "learned / oracle (median)")):
            if row[key] is not None:
                xs, ys = curves.setdefault(row["condition"], {}).setdefault(label, ([], []))
                xs.append(row["value"])
                ys.append(row[key][1])
    return [plot_condition_curves(curves, out / "robustness_iiwa.png", ylabel="ratio", log_y=True)]


def run(args: argparse.Namespace) -> int:
    """Run the sweeps of ``--robot``, print the table, write ``robustness.json``, ``robustness.md`` and figures.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``robustness`` subcommand.
    """
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers: expected an int >= 1, received {args.workers}")
    from fl_drake.experiments.robustness_runs import run_iiwa_robustness, run_pendubot_robustness
    from fl_drake.reporting.iiwa import robustness_table as iiwa_table
    from fl_drake.reporting.pendubot import robustness_table as pendubot_table

    def say(message: str) -> None:
        print(f"[robustness] {message}", file=sys.stderr, flush=True)

    client, executor = _executor(args)
    try:
        if args.robot == Robot.PENDUBOT:
            report = run_pendubot_robustness(out, variants=args.variants, quick=args.quick, executor=executor,
                                             max_workers=args.workers, policy=args.policy, seed=args.seed,
                                             progress=say)
            table = pendubot_table(report["summaries"])
        else:
            report = run_iiwa_robustness(out, quick=args.quick, executor=executor, max_workers=args.workers,
                                         progress=say)
            table = iiwa_table(report["rows"])
    finally:
        if client is not None:
            client.close()
    figures = _figures(report, args.robot, out)
    (out / "robustness.md").write_text(table + "\n")
    (out / "robustness.json").write_text(json.dumps({"robot": args.robot, **report}, indent=2, default=str))
    print(table)
    for path in (*figures, out / "robustness.md", out / "robustness.json"):
        print(f"wrote {path}")
    return 0
