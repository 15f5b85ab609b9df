"""Benchmark of the learned Pendubot swing-up: 10 seeds at 30 % mismatch, with learning and the no-learning baseline.

Prints a table and writes JSON (``--out``, default ``benchmarks/results/bench_swingup.json``)::

    python benchmarks/bench_swingup.py [--seeds 10] [--mismatch 0.3] [--max-iterations 5] [--encoder-bits B]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from fl_drake.experiments.pendubot_swingup import PendubotSwingUpConfig, run_pendubot_swingup  # noqa: E402


def run_benchmark(seeds: list[int], mismatch: float, max_iterations: int, encoder_bits: int | None,
                  perturbation: str) -> dict[str, object]:
    """Run learning and baseline for every seed; return the JSON-ready report.

    Parameters
    ----------
    seeds : list[int]
        Perturbation seeds.
    mismatch : float
        Relative parameter error in [0, 1).
    max_iterations : int
        Trials per learning run.
    encoder_bits : int or None
        Encoder resolution (None = ideal).
    perturbation : str
        "uniform" or "signs".

    Returns
    -------
    dict
        Per-seed summaries and the aggregate metrics.
    """
    runs, baselines = [], []
    for seed in seeds:
        common = dict(mismatch=mismatch, seed=seed, encoder_bits=encoder_bits, perturbation=perturbation)
        start = time.perf_counter()
        learned = run_pendubot_swingup(PendubotSwingUpConfig(max_iterations=max_iterations, **common))
        base = run_pendubot_swingup(PendubotSwingUpConfig(learn=False, **common))
        runs.append(learned.summary())
        baselines.append(base.summary())
        planner_times = [it["planner_time_s"] for it in runs[-1]["iterations"]]
        print(f"seed {seed:2d}: learned success={learned.success} iterations={learned.iterations_to_success} "
              f"planner {np.round(planner_times, 1).tolist()} s | baseline success={base.success} "
              f"({time.perf_counter() - start:.0f} s)", file=sys.stderr, flush=True)
    successes = [r["iterations_to_success"] for r in runs if r["success"]]
    within5 = sum(1 for r in runs if r["success"] and r["iterations_to_success"] <= 5)
    planner_times = [it["planner_time_s"] for r in runs for it in r["iterations"]]
    return {
        "mismatch": mismatch,
        "perturbation": perturbation,
        "encoder_bits": encoder_bits,
        "seeds": seeds,
        "max_iterations": max_iterations,
        "learned_success_rate": len(successes) / len(seeds),
        "learned_success_within_5": within5,
        "iterations_to_success_median": float(np.median(successes)) if successes else None,
        "iterations_to_success_max": int(max(successes)) if successes else None,
        "planner_time_per_iteration_median_s": float(np.median(planner_times)) if planner_times else None,
        "planner_time_per_iteration_max_s": float(np.max(planner_times)) if planner_times else None,
        "baseline_success_rate": sum(1 for b in baselines if b["success"]) / len(seeds),
        "runs": runs,
        "baselines": baselines,
    }


def _table(report: dict[str, object]) -> str:
    lines = ["| seed | learned: success | iterations | planner time per iteration [s] | baseline: success |",
             "|---|---|---|---|---|"]
    for run, base in zip(report["runs"], report["baselines"], strict=True):
        times = ", ".join(f"{it['planner_time_s']:.1f}" for it in run["iterations"])
        lines.append(f"| {run['seed']} | {run['success']} | {run['iterations_to_success']} | {times} | "
                     f"{base['success']} |")
    lines.append("")
    lines.append(f"learned success rate {report['learned_success_rate']:.0%} "
                 f"({report['learned_success_within_5']}/{len(report['seeds'])} within 5 iterations); iterations to "
                 f"success median {report['iterations_to_success_median']}, max {report['iterations_to_success_max']};"
                 f" planner time per iteration median {report['planner_time_per_iteration_median_s']:.2f} s, max "
                 f"{report['planner_time_per_iteration_max_s']:.2f} s; baseline success rate "
                 f"{report['baseline_success_rate']:.0%}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code 0.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="number of seeds (0 .. N-1)")
    parser.add_argument("--mismatch", type=float, default=0.3)
    parser.add_argument("--max-iterations", type=int, default=5)
    parser.add_argument("--encoder-bits", type=int, default=None)
    parser.add_argument("--perturbation", choices=("uniform", "signs"), default="signs")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "bench_swingup.json")
    args = parser.parse_args(argv)
    report = run_benchmark(list(range(args.seeds)), args.mismatch, args.max_iterations, args.encoder_bits,
                           args.perturbation)
    print(_table(report))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
