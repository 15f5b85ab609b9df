"""The Slotine–Li baseline's one gain set for the iiwa 7: a grid of Γ × Λ on the training scenario.

Training scenario: ideal sensing, the default task (``SinusoidalTrajectoryConfig.iiwa_default()``), mismatch 0.2,
seed 0, 20 s at 1 kHz -- ``IiwaTrackingConfig()`` with ``controller="adaptive"`` and only ``AdaptiveGains``'
``gamma`` and ``sliding_gain`` changed (K_D = Λ diag M̂(q_0), the dead zone from the sensor -- 0 here -- and the
projection box r = 1 at their defaults). Score of a candidate: nominal / adaptive of the final-period RMS error,
min and median over joints 1-6 (the baselines table's figure); the chosen set is the one with the largest min (the
median breaks ties). The result is :class:`~fl_drake.controller.AdaptiveGains`' default, used unchanged in every
scenario of the baselines table and in the payload experiment.

Measured (``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_adaptive_gains.py --workers 2``; shared 2-core machine)::

    Γ [SI]   Λ [1/s]   nominal/adaptive j1-6: min   median   max    RMS j1-6 [rad]   saturated
    0.1      5                              7.05     25.2   71.7           0.0025       0.000
    0.1      10                             16.1       63    158          0.00111       0.000
    0.1      20                             42.7      108    213         0.000488       0.000
    0.1      40                              116      237    377         0.000209       0.000
    0.1      80                              2.5     32.4    183           0.0034       0.251
    0.3      5                              9.15     25.4    117          0.00174       0.000
    0.3      10                             32.7     85.6    271         0.000553       0.000
    0.3      20                             83.9      289    644          0.00022       0.000
    0.3      40                              203      553 1.55e+03         9.45e-05       0.000
    0.3      80                             2.39     26.1     73          0.00339       0.250
    1        5                                13     34.9    128          0.00124       0.000
    1        10                             36.1     94.3    396         0.000437       0.000
    1        20                              129      303    910         0.000137       0.000
    1        40                              419      884 2.04e+03         4.89e-05       0.000
    1        80                             2.32     23.7   86.5          0.00343       0.247
    3        5                              10.9     31.7   60.4          0.00188       0.000
    3        10                             34.1     71.6   93.6         0.000884       0.000
    3        20                              161      252    728         0.000158       0.000
    3        40                              491      819 2.31e+03         4.28e-05       0.000
    3        80                             2.19     18.2   95.8          0.00337       0.250
    10       5                              20.5       58   91.7          0.00174       0.000
    10       10                             41.1     85.1    169          0.00116       0.000
    10       20                             76.6      148    357         0.000728       0.000
    10       40                              178      525    907         0.000282       0.000
    10       80                              2.2     18.4    112          0.00294       0.249
    chosen: gamma=3, sliding_gain=40 (min 491, median 819)

(joints 1-6; nominal FL's final-period RMS over joints 1-6: 0.061 rad.) Λ = 80 saturates the actuators a quarter
of the time, so along Λ the optimum (40) is inside the grid; along Γ it is inside (Γ = 3) at Λ = 20 and 40, and at
the grid's edge (Γ = 10) at Λ = 5 and 10, far below the Λ = 40 row. Λ = 40 is a 4× stiffer feedback than the FL
controllers' (K_P = 100, K_D = 20: poles at −10); with the FL's bandwidth (Λ = 10) the best min is 41 (Γ = 10).

Usage: ``python benchmarks/bench_adaptive_gains.py [--gammas 0.1 0.3 1 3 10] [--slidings 5 10 20 40 80] [--duration 20]
[--workers 1] [--out docs/results/bench_adaptive_gains.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from fl_drake.controller.adaptive_computed_torque import AdaptiveGains  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking  # noqa: E402

MOVING = slice(0, 6)
GAMMAS = (0.1, 0.3, 1.0, 3.0, 10.0)
SLIDINGS = (5.0, 10.0, 20.0, 40.0, 80.0)
RESULTS = Path(__file__).resolve().parent.parent / "docs" / "results"


def _run(job: tuple[float, float | None, float | None]) -> dict[str, object]:
    duration, gamma, sliding = job
    base = IiwaTrackingConfig(duration_s=duration, mismatch=0.2, seed=0)
    if gamma is None:
        config = replace(base, controller="nominal")
    else:
        config = replace(base, controller="adaptive",
                         adaptive_gains=AdaptiveGains(gamma=gamma, sliding_gain=sliding))
    result = run_iiwa_tracking(config)
    final = np.asarray(result.final_period_rms_error, dtype=float)
    return {"gamma": gamma, "sliding_gain": sliding, "final_period_rms_error": final.tolist(),
            "saturation_fraction": float(result.saturation_fraction),
            "real_time_factor": float(result.metrics()["real_time_factor"])}


def _table(rows: list[dict[str, object]]) -> str:
    lines = ["Γ [SI]   Λ [1/s]   nominal/adaptive j1-6: min   median   max    RMS j1-6 [rad]   saturated"]
    for row in rows:
        lines.append(f"{row['gamma']:<8g} {row['sliding_gain']:<9g} {row['min']:>25.3g} {row['median']:>8.3g} "
                     f"{row['max']:>6.3g} {row['rms']:>16.3g} {row['saturation_fraction']:>11.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the grid, print the table and the chosen set, write the JSON; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gammas", nargs="+", type=float, default=GAMMAS)
    parser.add_argument("--slidings", nargs="+", type=float, default=SLIDINGS)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=RESULTS / "bench_adaptive_gains.json")
    args = parser.parse_args(argv)
    jobs = [(args.duration, None, None)] + [(args.duration, g, s) for g in args.gammas for s in args.slidings]
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        results = list(pool.map(_run, jobs))
    nominal = np.asarray(results[0]["final_period_rms_error"])[MOVING]
    rows = []
    for row in results[1:]:
        final = np.asarray(row["final_period_rms_error"])[MOVING]
        ratio = np.where(np.isfinite(final), nominal / final, 0.0)
        rows.append({**row, "nominal_over_adaptive": ratio.tolist(), "min": float(ratio.min()),
                     "median": float(np.median(ratio)), "max": float(ratio.max()),
                     "rms": float(np.sqrt(np.mean(final**2)))})
    best = max(rows, key=lambda r: (r["min"], r["median"]))
    print(_table(rows))
    print(f"chosen: gamma={best['gamma']:g}, sliding_gain={best['sliding_gain']:g} (min {best['min']:.3g}, "
          f"median {best['median']:.3g})")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "scenario": {"sensing": "ideal", "mismatch": 0.2, "seed": 0, "duration_s": args.duration},
        "nominal_final_period_rms_error": results[0]["final_period_rms_error"],
        "rows": rows, "chosen": {"gamma": best["gamma"], "sliding_gain": best["sliding_gain"]},
    }, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
