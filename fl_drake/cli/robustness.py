"""``fl-drake robustness``: what the loops survive -- the benchmark's robustness protocol (Pendubot) and the iiwa grid.

Pendubot (DFKI C.0 robot, 30 % mismatch): learn a policy (or take ``--policy``), then run the robustness v2 grid for
the variants *online* (learned policy, online ε_a on), *frozen* and *relearn* (the full learning loop on every
perturbed plant), each a resumable sweep (``robustness_<variant>.jsonl`` in ``--out``). iiwa: the grid of
:mod:`fl_drake.experiments.iiwa_robustness`. Writes the markdown table (``robustness.md``), ``robustness.json`` and
the figures; the sweeps run on a local process pool (``--workers``) or a Dask scheduler (``--scheduler``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from fl_drake.choices import Robot, values

__all__ = ["add_parser", "run"]

_VARIANTS = ("online", "frozen", "relearn")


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


def _pendubot(args: argparse.Namespace, executor, out: Path) -> dict:
    from fl_drake.experiments.pendubot_robustness import robustness_points, summarize_robustness
    from fl_drake.plotting.robustness import plot_condition_curves, plot_success_bars
    from fl_drake.reporting.robustness import pendubot_robustness_table
    from fl_drake.robustness import run_sweep

    learning = _pendubot_learning(args.seed)
    policy = args.policy
    if policy is None and ({"online", "frozen"} & set(args.variants)):
        policy = out / "policy"
        if not (policy / "policy.json").is_file():
            from fl_drake.experiments.pendubot_learning import run_pendubot_swingup

            print("[robustness] learning the policy on the DFKI C.0 robot (30 % mismatch) ...", flush=True)
            result = run_pendubot_swingup(learning)
            if not result.success:
                raise ValueError(f"--policy: expected a learned policy, received a learning run that failed after "
                                 f"{len(result.iterations)} trials (seed {args.seed})")
            result.policy.save(policy)
    quick = {"num_values": 3, "num_pulse_runs": 3} if args.quick else {}
    summaries, curves, timing = {}, {}, {}
    for variant in args.variants:
        points = robustness_points(variant, policy_path=None if policy is None else str(policy),
                                   learning=learning, **quick)
        start = time.perf_counter()
        records = run_sweep(points, executor=executor, results=out / f"robustness_{variant}.jsonl",
                            max_workers=args.workers)
        timing[variant] = time.perf_counter() - start
        summaries[variant] = summarize_robustness(records)
        for record in records:
            if record.result is None:
                continue
            entry = curves.setdefault(record.result["condition"], {}).setdefault(variant, ([], []))
            entry[0].append(record.result["value"])
            entry[1].append(float(bool(record.result["success"])))
    figures = [plot_success_bars({v: s["fractions"] for v, s in summaries.items()}, out / "robustness_bars.png",
                                 "Pendubot (DFKI C.0, 30 % mismatch): robustness v2 success fraction"),
               plot_condition_curves({c: {v: curves[c][v] for v in curves[c] if c != "pulses"}
                                      for c in curves if c != "pulses"}, out / "robustness_curves.png")]
    return {"robot": "pendubot", "summaries": summaries, "wall_time_s": timing,
            "table": pendubot_robustness_table(summaries), "figures": [str(f) for f in figures],
            "policy": None if policy is None else str(policy)}


def _pendubot_learning(seed: int):
    from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
    from fl_drake.models import PendubotParameters

    return PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), mismatch=0.3, seed=seed,
                                 max_iterations=5)


def _iiwa(args: argparse.Namespace, executor, out: Path) -> dict:
    from fl_drake.experiments.iiwa_robustness import (
        iiwa_robustness_configs,
        iiwa_robustness_points,
        summarize_iiwa_robustness,
    )
    from fl_drake.plotting.robustness import plot_condition_curves
    from fl_drake.reporting.iiwa import robustness_table
    from fl_drake.robustness import run_sweep

    points = iiwa_robustness_points(quick=args.quick)
    start = time.perf_counter()
    records = run_sweep(iiwa_robustness_configs(points), executor=executor, results=out / "robustness_iiwa.jsonl",
                        max_workers=args.workers)
    wall = time.perf_counter() - start
    rows = summarize_iiwa_robustness(records, points)
    curves: dict = {}
    for row in rows:
        for key, label in (("nominal_over_learned", "nominal / learned (median)"),
                           ("learned_over_oracle", "learned / oracle (median)")):
            if row[key] is not None:
                entry = curves.setdefault(row["condition"], {}).setdefault(label, ([], []))
                entry[0].append(row["value"])
                entry[1].append(row[key][1])
    figure = plot_condition_curves(curves, out / "robustness_iiwa.png", ylabel="ratio", log_y=True)
    return {"robot": "iiwa", "rows": rows, "wall_time_s": wall, "table": robustness_table(rows),
            "figures": [str(figure)]}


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
    client, executor = _executor(args)
    try:
        report = _pendubot(args, executor, out) if args.robot == Robot.PENDUBOT else _iiwa(args, executor, out)
    finally:
        if client is not None:
            client.close()
    (out / "robustness.md").write_text(report["table"] + "\n")
    (out / "robustness.json").write_text(json.dumps(report, indent=2, default=str))
    print(report["table"])
    for path in (*report["figures"], out / "robustness.md", out / "robustness.json"):
        print(f"wrote {path}")
    return 0
