"""Pendubot robustness (DFKI robustness v2 conditions) of the learned policy: online ε_a, frozen, and re-learning.

Learns a policy on the DFKI C.0 robot at 30 % mismatch (seed 0), saves it, then sweeps every condition of the
benchmark with :func:`fl_drake.robustness.run_sweep` and prints the success fraction per condition (and the mean) of
each variant; writes JSON, the JSON-lines sweep files (resumable) and DFKI-style bars::

    python benchmarks/bench_pendubot_robustness.py [--quick] [--variants online frozen relearn] [--workers N]
        [--out benchmarks/results/pendubot_robustness]

``--quick`` runs 3 values per condition, 3 pulse runs and re-learns on 2 values of 4 conditions (a check that the
grid works, not the benchmark's figures).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fl_drake.experiments.pendubot_learning import run_pendubot_swingup  # noqa: E402
from fl_drake.experiments.pendubot_robustness import (  # noqa: E402
    CONDITIONS,
    VARIANTS,
    dfki_learning_config,
    robustness_points,
    run_robustness_point,
    summarize_robustness,
)
from fl_drake.plotting.pendubot import plot_robustness_bars  # noqa: E402
from fl_drake.reporting.pendubot import robustness_table  # noqa: E402
from fl_drake.robustness import run_sweep  # noqa: E402

_QUICK_RELEARN = ("m2", "damping", "torque_noise", "delay")


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parent / "results" / "pendubot_robustness")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    learning = dfki_learning_config()
    policy_dir = out / "policy"
    if not (policy_dir / "policy.json").exists():
        result = run_pendubot_swingup(learning, progress=lambda p: print(p.line(), file=sys.stderr, flush=True))
        if not result.success:
            print("the learning run did not succeed; sweeping its last policy anyway", file=sys.stderr)
        result.policy.save(policy_dir)
    values, pulses = (3, 3) if args.quick else (21, 50)
    summaries, timings = {}, {}
    with ProcessPoolExecutor(args.workers) as pool:
        for variant in args.variants:
            conditions = _QUICK_RELEARN if (args.quick and variant == "relearn") else CONDITIONS
            points = robustness_points(variant, policy_path=str(policy_dir), learning=learning,
                                       conditions=conditions, num_values=2 if variant == "relearn" and args.quick
                                       else values, num_pulse_runs=pulses)
            start = time.perf_counter()
            records = run_sweep(points, executor=pool, runner=run_robustness_point,
                                results=out / f"sweep_{variant}.jsonl")
            timings[variant] = time.perf_counter() - start
            summaries[variant] = summarize_robustness(records)
            print(f"{variant}: score {summaries[variant]['score']:.3f} ({len(points)} runs, "
                  f"{timings[variant]:.0f} s)", file=sys.stderr, flush=True)
    print(robustness_table(summaries))
    (out / "summary.json").write_text(json.dumps({"quick": args.quick, "workers": args.workers, "wall_time_s": timings,
                                                  "summaries": summaries}, indent=2))
    plot_robustness_bars({v: s["fractions"] for v, s in summaries.items()}, out / "robustness.png")
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
