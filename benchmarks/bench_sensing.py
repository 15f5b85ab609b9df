"""The sensor-aware rule on the default iiwa task: nominal/learned per seed, the table of ``SensingConfig``'s docstring.

For each stated sensor (``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20), friction=True)``,
``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=16))``, ideal sensing) and each point (mismatch 0.2 with
seeds 0-4, mismatch 0.3 with seeds 0-2; 20 s, the default task) it runs the nominal, the oracle and the learned
controller with *no other setting* (the rule picks the estimator and the GP noise) and prints, per point, the window
and noise variance the rule chose, the min and the median over joints 1-6 of nominal/learned (final-period RMS), the
min of nominal/oracle (what the FL law on the true model reaches with the same encoder: a ceiling of nominal/learned
where friction is absent) and the max of learned/oracle (the oracle does not know the friction).

``--candidates W/NV ...`` runs explicit estimator windows (``cd`` = central differences) and GP noise variances
instead of the rule (how its constants were chosen). Runs go through :func:`fl_drake.robustness.run_sweep` on a
local process pool (``--workers``), streamed to ``--results`` (re-running resumes).

Writes the rows as JSON (``--out``; the table of the README is rendered from it by
:func:`fl_drake.reporting.benchmarks.sensing_seeds_table`).

Usage: ``python benchmarks/bench_sensing.py [--scenarios 20bit_friction 16bit ideal] [--workers 2]
[--candidates 11/1e-4 21/1e-3] [--duration 20] [--out PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from fl_drake.config import EstimatorConfig, SensingConfig  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402
from fl_drake.reporting.benchmarks import sensing_seeds_table  # noqa: E402
from fl_drake.robustness import run_sweep  # noqa: E402

SCENARIOS = {"20bit_friction": {"sensing": SensingConfig(encoder_bits=20), "friction": True},
             "16bit": {"sensing": SensingConfig(encoder_bits=16)}, "ideal": {}, "ideal_friction": {"friction": True},
             "16bit_friction": {"sensing": SensingConfig(encoder_bits=16), "friction": True},
             "delay_2ms": {"sensing": SensingConfig(delay_s=2e-3)}}
POINTS = tuple((0.2, seed) for seed in range(5)) + tuple((0.3, seed) for seed in range(3))
MOVING = slice(0, 6)


def _learned(base: IiwaTrackingConfig, candidate: str | None) -> IiwaTrackingConfig:
    if candidate is None:
        return base.resolved()
    window, noise = candidate.split("/")
    estimator = EstimatorConfig() if window == "cd" else EstimatorConfig(smoothing_window=int(window))
    return replace(base, estimator=estimator, learning=base.learning.with_gp(noise_variance=float(noise))).resolved()


def main(argv: list[str] | None = None) -> int:
    """Run the sweep, print one table per scenario; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", choices=tuple(SCENARIOS), default=("20bit_friction", "16bit"))
    parser.add_argument("--candidates", nargs="*", default=None, help="W/NV pairs instead of the rule")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--results", type=Path, default=Path(__file__).parent / "results" / "bench_sensing.jsonl")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_sensing.json")
    args = parser.parse_args(argv)
    candidates = args.candidates or [None]
    configs, index = [], {}
    for scenario in args.scenarios:
        for mismatch, seed in POINTS:
            base = IiwaTrackingConfig(mismatch=mismatch, seed=seed, duration_s=args.duration,
                                      **SCENARIOS[scenario])
            for name in ("nominal", "oracle"):
                index[(scenario, mismatch, seed, name)] = len(configs)
                configs.append(replace(base, controller=name).resolved())
            for candidate in candidates:
                index[(scenario, mismatch, seed, candidate)] = len(configs)
                configs.append(_learned(base, candidate))
    records = run_sweep(configs, results=args.results, max_workers=args.workers)
    failed = [r for r in records if not r.ok]
    for record in failed:
        print(f"failed: {record.error}", file=sys.stderr)
    rows = []
    for scenario in args.scenarios:
        for mismatch, seed in POINTS:
            nominal = records[index[(scenario, mismatch, seed, "nominal")]]
            oracle = records[index[(scenario, mismatch, seed, "oracle")]]
            for candidate in candidates:
                learned = records[index[(scenario, mismatch, seed, candidate)]]
                if not (nominal.ok and oracle.ok and learned.ok):
                    continue
                final = {name: np.asarray(r.result["final_period_rms_error"])[MOVING]
                         for name, r in (("nominal", nominal), ("oracle", oracle), ("learned", learned))}
                rows.append({"scenario": scenario, "candidate": candidate, "mismatch": mismatch, "seed": seed,
                             "window": learned.config.estimator.smoothing_window,
                             "noise_variance": learned.config.learning.gp.noise_variance,
                             "nominal_over_learned": (final["nominal"] / final["learned"]).tolist(),
                             "nominal_over_oracle": (final["nominal"] / final["oracle"]).tolist(),
                             "learned_over_oracle": (final["learned"] / final["oracle"]).tolist(),
                             "real_time_factor": learned.result["real_time_factor"]})
    print(sensing_seeds_table(rows))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"duration_s": args.duration, "rows": rows}, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
