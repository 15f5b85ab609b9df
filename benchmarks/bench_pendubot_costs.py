"""Planner cost options compared on executed trials: trials to success and the v2 score of the successful trial.

For each cost of ``SwingUpConfig.cost`` and each robot, run the learning loop on the given seeds (30 % mismatch)
and score the executed true trajectory with the RealAIGym v2 leaderboard; prints the table that justifies the default
cost and writes JSON::

    python benchmarks/bench_pendubot_costs.py [--seeds 3] [--robots default dfki_c0]
        [--costs effort energy min_time leaderboard] [--max-iterations 5]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import add_out_argument, write_json  # noqa: E402
from bench_swingup import config_for  # noqa: E402

from fl_drake.choices import (  # noqa: E402
    PendubotModel,  # noqa: E402
    PlannerCost,
    values,
)
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup  # noqa: E402
from fl_drake.reporting.pendubot import cost_comparison_table  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--robots", nargs="+", choices=values(PendubotModel), default=list(values(PendubotModel)))
    parser.add_argument("--costs", nargs="+", choices=values(PlannerCost), default=list(values(PlannerCost)))
    parser.add_argument("--mismatch", type=float, default=0.3)
    parser.add_argument("--max-iterations", type=int, default=5)
    add_out_argument(parser, "bench_pendubot_costs.json")
    args = parser.parse_args(argv)
    rows = []
    for robot in args.robots:
        for cost in args.costs:
            runs = []
            for seed in range(args.seeds):
                result = run_pendubot_swingup(config_for(seed, robot, args.mismatch, args.max_iterations, None, cost))
                runs.append(result.summary())
                print(f"{robot} {cost} seed {seed}: success={result.success} trials={result.iterations_to_success} "
                      f"score={runs[-1]['score_v2']}", file=sys.stderr, flush=True)
            rows.append({"cost": cost, "robot": robot, "runs": runs})
    print(cost_comparison_table(rows))
    write_json(args.out, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
