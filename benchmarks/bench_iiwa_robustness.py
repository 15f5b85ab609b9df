"""The iiwa robustness grid (issue 10 §4): one condition at a time, nominal / learned / oracle at every point.

Conditions and values: :mod:`fl_drake.experiments.iiwa_robustness` (mismatch 0 → 0.5, stated encoder bits
12 → 24, unannounced measurement delay 0 → 5 ms, torque noise 0 → 3 N·m, friction scale 0 → 3). Runs go through
:func:`fl_drake.robustness.run_sweep` on a local process pool (``--workers``), streamed to ``--results`` (re-running
resumes); prints :func:`fl_drake.reporting.iiwa.robustness_table` and the wall time.

Usage: ``python benchmarks/bench_iiwa_robustness.py [--quick] [--workers 2] [--results PATH]``
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fl_drake.experiments.iiwa_robustness import (  # noqa: E402
    iiwa_robustness_configs,
    iiwa_robustness_points,
    summarize_iiwa_robustness,
)
from fl_drake.reporting.iiwa import robustness_table  # noqa: E402
from fl_drake.robustness import run_sweep  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Run the grid, print the table; return 0 (1 if a point failed)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="three values per condition, 8-s runs")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--results", type=Path, default=Path(__file__).parent / "results" / "iiwa_robustness.jsonl")
    args = parser.parse_args(argv)
    points = iiwa_robustness_points(quick=args.quick)
    start = time.perf_counter()
    with cf.ProcessPoolExecutor(args.workers) as executor:
        records = run_sweep(iiwa_robustness_configs(points), executor=executor, results=args.results)
    rows = summarize_iiwa_robustness(records, points)
    print(robustness_table(rows))
    print(f"\n{len(records)} runs, {args.workers} workers, wall time {time.perf_counter() - start:.0f} s")
    args.results.with_suffix(".summary.json").write_text(json.dumps(rows, indent=2))
    return 1 if any(not r.ok for r in records) else 0


if __name__ == "__main__":
    sys.exit(main())
