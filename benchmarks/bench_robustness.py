"""Robustness sweeps, full grids: the Pendubot's benchmark protocol and the iiwa grid, with the 1- vs 2-worker speed-up.

Runs :func:`fl_drake.experiments.robustness_runs.run_pendubot_robustness` (online / frozen / re-learn, 21 values per
condition and 50 pulse runs: about 1,000 runs) and :func:`~fl_drake.experiments.robustness_runs.run_iiwa_robustness`
on a local pool of 2 workers, then re-runs one sweep per robot with 1 worker (Pendubot: the *online* variant; iiwa:
the whole grid) into a fresh directory for the speed-up. Prints the tables and writes ``bench_robustness.json``::

    python benchmarks/bench_robustness.py [--robots pendubot iiwa] [--variants online frozen relearn] [--quick]
        [--no-speedup] [--speedup-points N] [--relearn-policy] [--resume] [--out DIR]

Every sweep streams to a JSON-lines file under ``--out``; the Pendubot variants re-run start from empty files
unless ``--resume`` (an interrupted run then resumes); the iiwa and speed-up directories are always emptied first.
A robot left out of ``--robots`` keeps its entry of the existing ``bench_robustness.json`` (same ``--quick``), so
one robot can be re-measured alone; so does a Pendubot variant left out of ``--variants`` (its summary, curve, run
count and wall time). ``--relearn-policy`` learns the online / frozen variants' policy afresh. The any-start
variants (``online_any_start``, ``frozen_any_start``) need the policy's plan library: built once (about 10 min) and
saved with the policy when it has none.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.experiments.pendubot_robustness import VARIANTS  # noqa: E402
from fl_drake.experiments.robustness_runs import run_iiwa_robustness, run_pendubot_robustness  # noqa: E402
from fl_drake.reporting.iiwa import robustness_table as iiwa_table  # noqa: E402
from fl_drake.reporting.pendubot import robustness_table as pendubot_table  # noqa: E402


def _say(message: str) -> None:
    print(f"[bench_robustness {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def _subset_speedup(out: Path, policy: str, points: int) -> dict[str, object]:
    """Wall time of the first ``points`` points of a frozen-policy sweep on 2 workers and on 1 (fresh files)."""
    from fl_drake.experiments.pendubot_robustness import dfki_learning_config, robustness_points
    from fl_drake.robustness import run_sweep

    subset = robustness_points("frozen", policy_path=policy, learning=dfki_learning_config(0), num_values=2,
                               num_pulse_runs=1)[:points]
    walls = {}
    for workers in (2, 1):
        folder = out / f"pendubot_speedup_{workers}"
        shutil.rmtree(folder, ignore_errors=True)
        folder.mkdir(parents=True)
        start = time.perf_counter()
        run_sweep(subset, results=folder / "frozen.jsonl", max_workers=workers, progress=False)
        walls[workers] = time.perf_counter() - start
    return {"variant": f"frozen ({len(subset)}-point subset)", "runs": len(subset), "wall_1_worker_s": walls[1],
            "wall_2_workers_s": walls[2], "speedup": walls[1] / walls[2]}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="+", choices=("pendubot", "iiwa"), default=["pendubot", "iiwa"])
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS),
                        help="Pendubot variants to re-run")
    parser.add_argument("--relearn-policy", action="store_true", help="learn the Pendubot policy afresh")
    parser.add_argument("--resume", action="store_true", help="keep the Pendubot sweep files (an interrupted run)")
    parser.add_argument("--quick", action="store_true", help="reduced grids (a check, not the figures)")
    parser.add_argument("--no-speedup", action="store_true", help="skip the 1-worker re-runs")
    parser.add_argument("--speedup-points", type=int, default=None,
                        help="measure the speed-up on the first N points of a frozen Pendubot sweep (on 2 workers, "
                             "then 1) instead of re-running the whole online sweep and the iiwa grid on 1 worker")
    add_out_argument(parser, "robustness")
    args = parser.parse_args(argv)
    previous = args.out / "bench_robustness.json"
    report: dict[str, object] = json.loads(previous.read_text()) if previous.is_file() else {}
    if report.get("quick", args.quick) != args.quick:  # a robot not re-run keeps its figures only from a like run
        report = {}
    report.update({"quick": args.quick, "cpus": os.cpu_count()})
    if "pendubot" in args.robots:
        folder = args.out / "pendubot"
        if args.relearn_policy:
            shutil.rmtree(folder / "policy", ignore_errors=True)
            shutil.rmtree(folder / "policy_any_start", ignore_errors=True)
        for variant in [] if args.resume else args.variants:  # re-measured from scratch
            (folder / f"robustness_{variant}.jsonl").unlink(missing_ok=True)
        full = run_pendubot_robustness(folder, variants=args.variants, quick=args.quick, max_workers=2,
                                       progress=_say)
        kept = report.get("pendubot") or {}
        for key in ("summaries", "curves", "runs", "wall_time_s"):
            merged = {k: v for k, v in (kept.get(key) or {}).items() if key == "curves" or k not in args.variants}
            if key == "curves":  # condition -> variant -> curve
                merged = {c: {w: curve for w, curve in per.items() if w not in args.variants}
                          for c, per in merged.items()}
                for c, per in full[key].items():
                    merged.setdefault(c, {}).update(per)
            else:
                merged.update(full[key])
            full[key] = merged
        if full.get("learning") is None and not args.relearn_policy:
            full["learning"] = kept.get("learning")
        report["pendubot"] = full
        if not args.no_speedup:
            report.pop("pendubot_speedup", None)  # of the old sweeps: re-measured below
        total = sum(full["wall_time_s"].values())
        _say(f"pendubot: {sum(full['runs'].values())} runs on 2 workers in {total:.0f} s")
        print(pendubot_table(full["summaries"]))
        if not args.no_speedup and args.speedup_points:
            report["pendubot_speedup"] = _subset_speedup(args.out, full["policy"], args.speedup_points)
        elif not args.no_speedup:
            single = args.out / "pendubot_1worker"
            shutil.rmtree(single, ignore_errors=True)
            one = run_pendubot_robustness(single, variants=["online"], quick=args.quick, max_workers=1,
                                          policy=full["policy"], progress=_say)
            report["pendubot_speedup"] = {"variant": "online", "runs": one["runs"]["online"],
                                          "wall_1_worker_s": one["wall_time_s"]["online"],
                                          "wall_2_workers_s": full["wall_time_s"]["online"],
                                          "speedup": one["wall_time_s"]["online"] / full["wall_time_s"]["online"]}
    if "iiwa" in args.robots:
        two = args.out / "iiwa_2workers"
        shutil.rmtree(two, ignore_errors=True)
        grid = run_iiwa_robustness(two, quick=args.quick, max_workers=2, progress=_say)
        report["iiwa"] = grid
        report.pop("iiwa_speedup", None)  # of the old grid
        print(iiwa_table(grid["rows"]))
        if not args.no_speedup and not args.speedup_points:
            single = args.out / "iiwa_1worker"
            shutil.rmtree(single, ignore_errors=True)
            one = run_iiwa_robustness(single, quick=args.quick, max_workers=1, progress=_say)
            report["iiwa_speedup"] = {"runs": one["runs"], "wall_1_worker_s": one["wall_time_s"],
                                      "wall_2_workers_s": grid["wall_time_s"],
                                      "speedup": one["wall_time_s"] / grid["wall_time_s"]}
    for key in ("pendubot_speedup", "iiwa_speedup"):
        if key in report:
            s = report[key]
            print(f"{key}: {s['runs']} runs, 1 worker {s['wall_1_worker_s']:.0f} s, 2 workers "
                  f"{s['wall_2_workers_s']:.0f} s, speed-up {s['speedup']:.2f}")
    write_json(args.out / "bench_robustness.json", report, default=str, say=_say)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
