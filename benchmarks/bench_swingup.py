"""Benchmark of the learned Pendubot swing-up over seeds: trials to success, planner times, v2 leaderboard scores.

Prints each iteration as it ends, then a table, and writes JSON (``--out``)::

    python benchmarks/bench_swingup.py [--seeds 10] [--first-seed 0] [--robot default|dfki_c0] [--mismatch 0.3]
        [--max-iterations 5] [--encoder-bits B] [--cost effort|energy|min_time|leaderboard] [--baseline]
        [--paper | --no-refit] [--acrobot]

``--paper`` runs :meth:`~fl_drake.experiments.PendubotSwingUpConfig.paper` (the paper's loop: GPs only),
``--no-refit`` the default loop without the base-parameter refit (its GP-only variant), ``--acrobot`` the same loop
on the acrobot (:class:`~fl_drake.experiments.AcrobotSwingUpConfig`: the elbow actuated; ``--robot dfki_c0`` is
the RealAIGym acrobot board's robot).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.choices import (  # noqa: E402
    PendubotModel,  # noqa: E402
    PlannerCost,
    values,
)
from fl_drake.experiments.acrobot_config import AcrobotSwingUpConfig  # noqa: E402
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig  # noqa: E402
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup  # noqa: E402
from fl_drake.models import PendubotParameters  # noqa: E402
from fl_drake.reporting.benchmarks import swingup_seeds_table  # noqa: E402


def config_for(seed: int, robot: str, mismatch: float, max_iterations: int, encoder_bits: int | None,
               cost: str | None, *, learn: bool = True, paper: bool = False, refit: bool = True,
               acrobot: bool = False) -> PendubotSwingUpConfig:
    """The run of one seed (also used by ``bench_pendubot_costs.py``).

    Parameters
    ----------
    seed : int
        Perturbation / planner seed.
    robot : str
        ``"default"`` or ``"dfki_c0"``.
    mismatch : float
        Relative parameter error in [0, 1).
    max_iterations : int
        Trials at most.
    encoder_bits : int or None
        Encoder resolution (None = ideal).
    cost : str or None
        Planner cost (None = the library's default).
    learn : bool
        False = the no-learning baseline.
    paper : bool
        Start from :meth:`PendubotSwingUpConfig.paper` (the paper's loop: GPs only) instead of the defaults.
    refit : bool
        False = no base-parameter refit of the nominal model between trials (``refit_nominal=False``; the paper's
        loop never refits).
    acrobot : bool
        The acrobot's loop (:class:`~fl_drake.experiments.AcrobotSwingUpConfig`, its own defaults) instead of the
        Pendubot's.
    """
    cls = AcrobotSwingUpConfig if acrobot else PendubotSwingUpConfig
    base = cls.paper() if paper else cls()
    if not refit:
        data = dataclasses.replace(base.offline.trial_data, refit_nominal=False)
        base = dataclasses.replace(base, offline=dataclasses.replace(base.offline, trial_data=data))
    planning = base.planning
    if cost is not None:
        planning = dataclasses.replace(planning, planner=dataclasses.replace(planning.planner, cost=cost))
    return dataclasses.replace(base, mismatch=mismatch, seed=seed, max_iterations=max_iterations,
                               true_parameters=PendubotParameters.named(robot),
                               sensing=dataclasses.replace(base.sensing, encoder_bits=encoder_bits), learn=learn,
                               planning=planning)


def run_benchmark(seeds: list[int], robot: str, *, mismatch: float, max_iterations: int, encoder_bits: int | None,
                  cost: str | None, baseline: bool, paper: bool = False, refit: bool = True,
                  acrobot: bool = False) -> dict[str, object]:
    """Run the learning loop (and optionally the no-learning baseline) for every seed; return the JSON report.

    Parameters
    ----------
    seeds : list[int]
        Seeds.
    robot, mismatch, max_iterations, encoder_bits, cost
        See :func:`config_for`.
    baseline : bool
        Also run the no-learning baseline of each seed.
    paper : bool
        The paper's loop (:meth:`PendubotSwingUpConfig.paper`).
    refit : bool
        False = the loop without the nominal refit (see :func:`config_for`).
    acrobot : bool
        The acrobot's loop (see :func:`config_for`).
    """
    runs, baselines = [], []
    for seed in seeds:
        start = time.perf_counter()
        run = config_for(seed, robot, mismatch=mismatch, max_iterations=max_iterations, encoder_bits=encoder_bits,
                         cost=cost, paper=paper, refit=refit, acrobot=acrobot)
        result = run_pendubot_swingup(run, progress=lambda p, s=seed: print(f"seed {s}: {p.line()}", file=sys.stderr,
                                                                            flush=True))
        runs.append(result.summary())
        if baseline:
            base = run_pendubot_swingup(config_for(seed, robot, mismatch=mismatch, max_iterations=1,
                                                   encoder_bits=encoder_bits, cost=cost, learn=False, paper=paper,
                                                   refit=refit, acrobot=acrobot))
            baselines.append(base.summary())
        print(f"seed {seed}: success={result.success} trials={result.iterations_to_success} "
              f"score={runs[-1]['score_v2']} ({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    successes = [r["iterations_to_success"] for r in runs if r["success"]]
    scores = [r["score_v2"] for r in runs if r["success"]]
    planner = [it["planner_time_s"] for r in runs for it in r["iterations"]]
    first = [r["iterations"][0]["planner_time_s"] for r in runs]
    warm = [it["planner_time_s"] for r in runs for it in r["iterations"][1:]]
    return {
        "robot": robot, "acrobot": acrobot, "paper": paper, "refit": refit and not paper, "mismatch": mismatch,
        "encoder_bits": encoder_bits, "cost": cost or "default",
        "seeds": seeds, "max_iterations": max_iterations,
        "successes": len(successes), "within_5": sum(1 for n in successes if n <= 5),
        "within_3": sum(1 for n in successes if n <= 3),
        "trials_median": float(np.median(successes)) if successes else None,
        "trials_max": int(max(successes)) if successes else None,
        "score_v2_median": float(np.median(scores)) if scores else None,
        "score_v2_min": float(np.min(scores)) if scores else None,
        "planner_time_median_s": float(np.median(planner)) if planner else None,
        "planner_time_max_s": float(np.max(planner)) if planner else None,
        "planner_time_first_median_s": float(np.median(first)) if first else None,
        "planner_time_replan_median_s": float(np.median(warm)) if warm else None,
        "baseline_successes": sum(1 for b in baselines if b["success"]) if baseline else None,
        "runs": runs, "baselines": baselines,
    }


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--robot", choices=values(PendubotModel), default=str(PendubotModel.DEFAULT))
    parser.add_argument("--mismatch", type=float, default=0.3)
    parser.add_argument("--max-iterations", type=int, default=PendubotSwingUpConfig().max_iterations)
    parser.add_argument("--encoder-bits", type=int, default=None)
    parser.add_argument("--cost", choices=values(PlannerCost), default=None)
    parser.add_argument("--baseline", action="store_true", help="also run the no-learning baseline")
    variant = parser.add_mutually_exclusive_group()
    variant.add_argument("--paper", action="store_true", help="the paper's loop (GPs only, no model refit)")
    variant.add_argument("--no-refit", action="store_true",
                         help="the default loop without the nominal model's refit (GPs only)")
    parser.add_argument("--acrobot", action="store_true", help="the acrobot (elbow actuated) instead of the Pendubot")
    add_out_argument(parser, "bench_swingup.json")
    args = parser.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    report = run_benchmark(seeds, args.robot, mismatch=args.mismatch, max_iterations=args.max_iterations,
                           encoder_bits=args.encoder_bits, cost=args.cost, baseline=args.baseline, paper=args.paper,
                           refit=not args.no_refit, acrobot=args.acrobot)
    print(swingup_seeds_table(report))
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
