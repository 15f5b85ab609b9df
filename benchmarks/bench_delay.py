"""The online search of an unannounced measurement delay (issue 17 item 2): iiwa and Pendubot.

iiwa (default task, ideal sensing, 20 % mismatch, 8 s): for each delay and seed, the final-period RMS of joints 1–6
of nominal FL, of the learned controller told nothing (the search finds the delay), of the learned controller with
the delay stated (the exact path), of the learned controller with the search off
(``ResidualLearningConfig(max_unannounced_delay_s=0)``, the behaviour before the search) and of the oracle told
nothing; the ratios learned/oracle (target ≤ 2, goal 1.5) and nominal/learned (target ≥ 1: never worse than
nominal), per joint. Pendubot: the online robustness row of DFKI's protocol (the committed robustness policy,
delays 0–40 ms in 21 steps, online learning, the benchmark's final-state success).

Usage: ``python benchmarks/bench_delay.py [--delays-ms 1 2 3 5] [--seeds 0 1 2] [--no-pendubot] [--workers 2]
[--out PATH]``

Measured (2026-12-21, drake 1.51.1, 2 shared cores; ``python benchmarks/bench_delay.py --out
docs/results/bench_delay.json``), iiwa, max / min over joints 1–6::

    delay  seed  learned/oracle  nominal/learned  found/stated  no-search/learned
    1 ms   0     1.43            16.0             1.000         59.3
    1 ms   1     1.41            15.6             1.000         70.9
    1 ms   2     1.44             3.3             1.000         35.0
    2 ms   0     1.57             8.3             1.000         42.7
    2 ms   1     1.56             8.1             1.000         37.5
    2 ms   2     1.57             2.0             1.000         15.6
    3 ms   0     1.63             5.6             1.000         15.8
    3 ms   1     1.62             5.6             1.000         32.8
    3 ms   2     1.64             1.6             1.000         18.7
    5 ms   0     1.69             3.5             1.000         15.3
    5 ms   1     1.68             3.5             1.000         22.3
    5 ms   2     73.5             0.1             43.4           0.6

Target (issue 17): never worse than nominal and learned/oracle ≤ 2 (goal 1.5): met on 11 of 12, the goal on none
of the 3–5 ms runs. The miss, 5 ms seed 2: no clear lag at the start, learning at the stated lag diverges within
~25 ms, the lag is found and the GP emptied at 49 ms, and the loop does not recover. Pendubot online delay row:
17/21 (0–32 ms succeed, 34–40 ms fail; 1/21 before the search).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.config import ResidualLearningConfig, SensingConfig  # noqa: E402
from fl_drake.config.disturbances import Disturbances  # noqa: E402
from fl_drake.experiments import IiwaTrackingConfig, run_iiwa_tracking  # noqa: E402
from fl_drake.experiments.pendubot_robustness import robustness_points, run_robustness_point  # noqa: E402

POLICY = Path(__file__).resolve().parents[1] / "docs" / "results" / "robustness" / "pendubot" / "policy"
VARIANTS = ("nominal", "learned", "learned_stated", "learned_no_search", "oracle")


def _iiwa_run(job: tuple[str, float, int, float]) -> dict[str, object]:
    """One iiwa run: (variant, delay [s], seed, duration [s]) → final-period RMS of joints 1–6."""
    variant, delay, seed, duration = job
    controller = "nominal" if variant == "nominal" else "oracle" if variant == "oracle" else "learned"
    config = IiwaTrackingConfig(controller=controller, seed=seed, duration_s=duration)
    if variant == "learned_stated":
        config = replace(config, sensing=SensingConfig(delay_s=delay))
    else:
        config = replace(config, disturbances=Disturbances(delay_s=delay))
    if variant == "learned_no_search":
        config = replace(config, learning=ResidualLearningConfig(max_unannounced_delay_s=0.0))
    start = time.perf_counter()
    result = run_iiwa_tracking(config)
    return {"variant": variant, "delay_s": delay, "seed": seed,
            "final_period_rms": [float(x) for x in result.final_period_rms_error[:6]],
            "wall_time_s": time.perf_counter() - start}


def _pendubot_run(point) -> dict[str, object]:
    record = run_robustness_point(point)
    return {"delay_s": float(point.value), "success": bool(record["success"])}


def _ratios(runs: list[dict], delays: list[float], seeds: list[int]) -> list[dict[str, object]]:
    table = {(r["variant"], r["delay_s"], r["seed"]): np.asarray(r["final_period_rms"]) for r in runs}
    rows = []
    for delay in delays:
        for seed in seeds:
            learned, oracle, nominal, stated, no_search = (
                table[(variant, delay, seed)]
                for variant in ("learned", "oracle", "nominal", "learned_stated", "learned_no_search"))
            rows.append({"delay_s": delay, "seed": seed,
                         "learned_over_oracle_max": float(np.max(learned / oracle)),
                         "nominal_over_learned_min": float(np.min(nominal / learned)),
                         "found_over_stated_max": float(np.max(learned / stated)),
                         "no_search_over_learned_min": float(np.min(no_search / learned))})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--delays-ms", type=float, nargs="+", default=[1.0, 2.0, 3.0, 5.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--duration", type=float, default=8.0)
    parser.add_argument("--no-pendubot", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    add_out_argument(parser, "bench_delay.json")
    args = parser.parse_args(argv)
    delays = [round(d * 1e-3, 6) for d in args.delays_ms]
    jobs = [(variant, d, s, args.duration) for d in delays for s in args.seeds for variant in VARIANTS]
    start = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        runs = list(pool.map(_iiwa_run, jobs))
        pendubot = []
        if not args.no_pendubot:
            points = robustness_points("online", policy_path=str(POLICY), conditions=["delay"])
            pendubot = list(pool.map(_pendubot_run, points))
    rows = _ratios(runs, delays, args.seeds)
    for row in rows:
        print(f"iiwa delay {1e3 * row['delay_s']:.0f} ms seed {row['seed']}: learned/oracle max "
              f"{row['learned_over_oracle_max']:.2f}, nominal/learned min {row['nominal_over_learned_min']:.1f}, "
              f"found/stated max {row['found_over_stated_max']:.3f}, no-search/learned min "
              f"{row['no_search_over_learned_min']:.1f}")
    if pendubot:
        ok = sum(p["success"] for p in pendubot)
        print(f"Pendubot online delay row: {ok}/{len(pendubot)} "
              + " ".join(f"{1e3 * p['delay_s']:.0f}:{'Y' if p['success'] else 'n'}" for p in pendubot))
    report = {"iiwa": {"runs": runs, "ratios": rows, "duration_s": args.duration},
              "pendubot_online_delay_row": pendubot, "wall_time_s": time.perf_counter() - start}
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
