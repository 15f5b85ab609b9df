"""Re-adaptation after a payload change on the iiwa 7 (issue 17, item 3): masses × flange places × seeds.

Every run is :func:`fl_drake.experiments.iiwa_payload.run_iiwa_payload` on the default task (20 % mismatch, ideal
sensing, 20 s) with a payload attached at 10 s: a point mass of ``--masses`` kg at each of two places on the flange
frame ``iiwa_link_ee`` -- ``axial`` (0, 0, 0.05) m (the default ``Payload``, on joint 7's axis) and ``offset``
(0.08, 0, 0.02) m (8 cm off the axis: it loads joint 7 too) -- for every seed of ``--seeds``. Per run and controller
the report holds :class:`~fl_drake.experiments.iiwa_results.PayloadMetrics` (error norm over joints: RMS over the
period before the change, peak after, recovery time as ``TrackingResult.recovery_time_s`` defines it, final-period
RMS and their ratio), the per-joint final / before ratios, and whether the issue-17 targets hold: recovery
<= 1 s (goal 0.3 s) and final / before <= 2 (goal 1.5).

Usage: ``python benchmarks/bench_payload.py [--masses 0.5 1 2 4] [--places axial offset] [--seeds 0 1 2]
[--controllers learned nominal oracle] [--duration 20] [--attach-at 10] [--out PATH]``
(``--out docs/results/bench_payload.json`` for the committed report).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake import Payload  # noqa: E402
from fl_drake.experiments.iiwa_payload import run_iiwa_payload  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402

PLACES = {"axial": (0.0, 0.0, 0.05), "offset": (0.08, 0.0, 0.02)}
"""Payload centres of mass in the flange frame ``iiwa_link_ee`` [m]."""
RECOVERY_TARGET_S, RECOVERY_GOAL_S = 1.0, 0.3
RATIO_TARGET, RATIO_GOAL = 2.0, 1.5


def _run(mass: float, place: str, seed: int, controllers: list[str], duration: float, attach: float) -> dict:
    config = IiwaTrackingConfig(seed=seed, duration_s=duration)
    payload = Payload(mass_kg=mass, com_m=PLACES[place], attach_at_s=attach)
    start = time.perf_counter()
    comparison = run_iiwa_payload(config, payload, controllers)
    out = {"mass_kg": mass, "place": place, "com_m": list(PLACES[place]), "seed": seed,
           "wall_s": time.perf_counter() - start, "controllers": {}}
    for label, result in comparison.results.items():
        p = result.payload
        t, e = result.t, result.error
        before = (t >= attach - config.trajectory.base_period_s - 1e-9) & (t < attach - 1e-9)
        final = t >= t[-1] - config.trajectory.base_period_s - 1e-9
        per_joint = np.sqrt(np.mean(e[final] ** 2, axis=0)) / np.sqrt(np.mean(e[before] ** 2, axis=0))
        out["controllers"][label] = {
            "pre_change_rms": p.pre_change_rms, "peak_after": p.peak_after, "recovery_time_s": p.recovery_time_s,
            "post_change_rms": p.post_change_rms, "post_over_pre": p.post_over_pre,
            "per_joint_post_over_pre": per_joint.tolist(),
            "recovery_target_met": p.recovery_time_s is not None and p.recovery_time_s <= RECOVERY_TARGET_S,
            "recovery_goal_met": p.recovery_time_s is not None and p.recovery_time_s <= RECOVERY_GOAL_S,
            "ratio_target_met": p.post_over_pre <= RATIO_TARGET, "ratio_goal_met": p.post_over_pre <= RATIO_GOAL,
        }
    return out


def _seconds(value: float | None) -> str:
    return "none" if value is None else f"{value:.3f} s"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--masses", type=float, nargs="+", default=[0.5, 1.0, 2.0, 4.0], help="payload masses [kg]")
    parser.add_argument("--places", nargs="+", choices=sorted(PLACES), default=list(PLACES), help="flange places")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="mismatch seeds")
    parser.add_argument("--controllers", nargs="+", default=["learned", "nominal", "oracle"],
                        help="baseline labels (fl_drake.experiments.iiwa_baselines.BASELINES)")
    parser.add_argument("--duration", type=float, default=20.0, help="run length [s]")
    parser.add_argument("--attach-at", type=float, default=10.0, help="attach time [s]")
    add_out_argument(parser, "bench_payload.json")
    args = parser.parse_args(argv)
    runs = []
    for place in args.places:
        for mass in args.masses:
            for seed in args.seeds:
                run = _run(mass, place, seed, args.controllers, args.duration, args.attach_at)
                runs.append(run)
                summary = "  ".join(f"{c}: rec {_seconds(m['recovery_time_s'])}, final/before {m['post_over_pre']:.2f}"
                                    for c, m in run["controllers"].items())
                print(f"{place:6s} {mass:4.1f} kg seed {seed}: {summary}", file=sys.stderr, flush=True)
    learned = [r["controllers"]["learned"] for r in runs if "learned" in r["controllers"]]
    report = {
        "command": "python benchmarks/bench_payload.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "task": "IiwaTrackingConfig() default task, 20 % mismatch (signs), ideal sensing",
        "duration_s": args.duration, "attach_at_s": args.attach_at, "places_m": PLACES,
        "targets": {"recovery_time_s": RECOVERY_TARGET_S, "recovery_goal_s": RECOVERY_GOAL_S,
                    "post_over_pre": RATIO_TARGET, "post_over_pre_goal": RATIO_GOAL},
        "learned_summary": {
            "runs": len(learned),
            "recovery_target_met": sum(m["recovery_target_met"] for m in learned),
            "recovery_goal_met": sum(m["recovery_goal_met"] for m in learned),
            "ratio_target_met": sum(m["ratio_target_met"] for m in learned),
            "ratio_goal_met": sum(m["ratio_goal_met"] for m in learned),
            "worst_recovery_time_s": (None if any(m["recovery_time_s"] is None for m in learned) or not learned
                                      else max(m["recovery_time_s"] for m in learned)),
            "worst_post_over_pre": max((m["post_over_pre"] for m in learned), default=None),
        },
        "runs": runs,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
    }
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
