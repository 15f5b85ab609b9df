"""RealAIGym's boards for the double pendulum: the Pendubot and the acrobot on DFKI C.0, learned and then scored.

Per robot and seed (30 % mismatch, 5 trials at most; the Pendubot at the benchmark's 2-ms period, the acrobot at its
own 1 ms, see :data:`PERIOD_S`): the ordinary learning loop
(:func:`~fl_drake.experiments.run_pendubot_swingup` on ``bench_swingup.config_for(seed, "dfki_c0", ...)``) gives
the trials to learn and the v2 swing-up score of the successful trial; the learned policy then gets a library of
swing-ups from a grid of rest states (:func:`~fl_drake.experiments.any_start_policy`) and runs the global protocol
(:func:`~fl_drake.experiments.run_global_swingup`: 60 s, 15 random resets drawn with the same seed) for the v3
uptime score, the swing-ups after resets and the wall time of each controller call. Prints one line per run and the
table; writes JSON (``--out``)::

    python benchmarks/bench_boards.py [--seeds 10] [--first-seed 0] [--robots pendubot acrobot]
        [--starts-per-joint 6] [--workers 2] [--policies DIR] [--out docs/results/bench_boards.json]
    python benchmarks/bench_boards.py --rescore DIR [--robots ...] --out docs/results/bench_boards.json

``--policies DIR`` keeps each learned policy with its library (``SwingUpPolicy.save`` into ``DIR/<robot>_<seed>``),
so that a global-protocol run can be studied again without re-learning and re-planning the library (minutes per
seed). ``--rescore DIR`` then measures the global-protocol columns again on those kept policies, after a change to
the any-start controller's rules: the learning and library columns of the ``--out`` report are kept as they are,
and so are the kept libraries, although a full run would grow them anew under the new rules (the growth simulates
the controller); the report's rows, summary and ``rescored_wall_s`` are rewritten.

Runs are independent processes (``--workers``, default 2: the machine's cores); the controller-call times are
measured under that load (both workers busy), which is what the p99 column reports.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402
from bench_swingup import config_for  # noqa: E402

from fl_drake.experiments.any_start import build_swingup_library  # noqa: E402
from fl_drake.experiments.global_swingup import run_global_swingup  # noqa: E402
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup  # noqa: E402
from fl_drake.experiments.pendubot_policy import SwingUpPolicy  # noqa: E402
from fl_drake.planning.swingup_library import SwingUpLibraryConfig  # noqa: E402
from fl_drake.reporting.benchmarks import boards_table  # noqa: E402

PERIOD_S = {"pendubot": 0.002, "acrobot": None}
"""The controller's period per robot [s]: the benchmark's 2-ms step for the Pendubot; the acrobot's own default
(1 ms, ``AcrobotSwingUpConfig``), because at 2 ms its loop misses its own arrival criterion (0.05 rad at the plan's
end: 0.057–0.067 rad on seed 0 in all five trials, although the benchmark's criterion holds from trial 2 with v2
0.61–0.66; measured 2026-12-21 with ``run_pendubot_swingup(replace(config_for(0, "dfki_c0", 0.3, 5, None, None,
acrobot=True), period_s=0.002))``). The global protocol then runs at that period (the plant's RK4 step = the
controller's)."""


def run_one(robot: str, seed: int, starts_per_joint: int, policies: Path | None = None) -> dict[str, object]:
    """Learn, build the library, run the global protocol; the JSON-ready row.

    Parameters
    ----------
    robot : str
        ``"pendubot"`` or ``"acrobot"``.
    seed : int
        Mismatch / planner seed, and the seed of the reset schedule.
    starts_per_joint : int
        The library's grid (:class:`~fl_drake.planning.SwingUpLibraryConfig`).
    policies : pathlib.Path or None
        Where to save the policy with its library (``<robot>_<seed>`` inside it); None: not saved.
    """
    config = config_for(seed, "dfki_c0", 0.3, 5, None, None, acrobot=robot == "acrobot")
    if PERIOD_S[robot] is not None:
        config = dataclasses.replace(config, period_s=PERIOD_S[robot])
    t0 = time.perf_counter()
    result = run_pendubot_swingup(config)
    learn_s = time.perf_counter() - t0
    summary = result.summary()
    row: dict[str, object] = {
        "robot": robot, "seed": seed, "period_s": config.period_s, "learned": result.success,
        "trials": result.iterations_to_success,
        "score_v2": summary["score_v2"], "learn_wall_s": learn_s,
        "planner_times_s": [it["planner_time_s"] for it in summary["iterations"]],
    }
    if not result.success:
        return row | {"score_v3": None}
    t0 = time.perf_counter()
    library = build_swingup_library(result.policy, config, SwingUpLibraryConfig(starts_per_joint=starts_per_joint))
    row |= {"library_wall_s": time.perf_counter() - t0, "library_plans": library.size,
            "library_failures": len(library.failures),
            "library_planner_median_s": float(np.median(library.planner_times_s[1:]))
            if library.size > 1 else None}
    policy = dataclasses.replace(result.policy, library=library)
    if policies is not None:
        policy.save(policies / f"{robot}_{seed}")
    return row | score_v3(policy, seed)


def score_v3(policy: SwingUpPolicy, seed: int) -> dict[str, object]:
    """The global protocol's columns of a row: one run with reset seed ``seed`` (the policy's own seed)."""
    t0 = time.perf_counter()
    run = run_global_swingup(policy, seed=seed)
    g = run.summary()
    return {"score_v3": g["score"], "uptime_s": g["uptime_s"], "swingups": g["swingups"],
            "segments": g["segments"], "global_wall_s": time.perf_counter() - t0,
            "call_p50_ms": g["call_time_p50_ms"], "call_p99_ms": g["call_time_p99_ms"],
            "call_max_ms": g["call_time_max_ms"],
            "handback_speed_median": float(np.median(np.abs(run.hand_back_states[:, 2:]).max(axis=1)))}


def rescore_one(row: dict[str, object], policies: Path) -> dict[str, object]:
    """A row of an earlier report with its global-protocol columns measured again on its kept policy."""
    return row | score_v3(SwingUpPolicy.load(policies / f"{row['robot']}_{row['seed']}"), int(row["seed"]))


def _stats(values: list) -> dict[str, float | None]:
    v = [x for x in values if x is not None]
    if not v:
        return {"median": None, "min": None, "max": None, "mean": None}
    return {"median": float(np.median(v)), "min": float(np.min(v)), "max": float(np.max(v)),
            "mean": float(np.mean(v))}


def summarize(rows: list[dict[str, object]], robots: list[str]) -> dict[str, object]:
    """Per robot: learned within 5 trials, trials, v2, v3, swing-ups after resets, planner and call times."""
    out = {}
    for robot in robots:
        r = [x for x in rows if x["robot"] == robot]
        learned = [x for x in r if x["learned"]]
        out[robot] = {
            "runs": len(r), "learned": len(learned), "within_5": sum(1 for x in learned if x["trials"] <= 5),
            "trials": _stats([x["trials"] for x in learned]), "score_v2": _stats([x["score_v2"] for x in learned]),
            "score_v3": _stats([x.get("score_v3") for x in learned]),
            "swingups": sum(x.get("swingups") or 0 for x in learned),
            "segments": sum(x.get("segments") or 0 for x in learned),
            "learning_planner_s": _stats([t for x in r for t in x["planner_times_s"] if t is not None]),
            "library_planner_s": _stats([x.get("library_planner_median_s") for x in learned]),
            "library_wall_s": _stats([x.get("library_wall_s") for x in learned]),
            "call_p99_ms": _stats([x.get("call_p99_ms") for x in learned]),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--robots", nargs="+", choices=("pendubot", "acrobot"), default=["pendubot", "acrobot"])
    parser.add_argument("--starts-per-joint", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--policies", type=Path, default=None, help="keep each policy with its library here")
    parser.add_argument("--rescore", type=Path, default=None, metavar="DIR",
                        help="keep the learning and library columns of the --out report and run the global "
                             "protocol again on the policies kept in DIR (--policies of the run that wrote it), "
                             "for the report's rows of --robots (--seeds, --first-seed, --starts-per-joint: the "
                             "report's)")
    add_out_argument(parser, "bench_boards.json")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    if args.rescore is not None:
        report, todo = _rescore_plan(parser, args)
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            done = {(r["robot"], r["seed"]): _say(r) for r in pool.map(rescore_one, todo, [args.rescore] * len(todo))}
        rows = [done.get((x["robot"], x["seed"]), x) for x in report["rows"]]   # the report's order
        report |= {"rescored_wall_s": time.perf_counter() - start, "rescore_workers": args.workers,
                   "rescored_robots": sorted({x["robot"] for x in todo}), "rows": rows,
                   "summary": summarize(rows, list(dict.fromkeys(x["robot"] for x in rows)))}
    else:
        jobs = [(robot, seed, args.starts_per_joint, args.policies) for robot in args.robots
                for seed in range(args.first_seed, args.first_seed + args.seeds)]
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            rows = [_say(row) for row in pool.map(run_one, *zip(*jobs, strict=True))]
        report = {"robot": "dfki_c0", "mismatch": 0.3, "max_iterations": 5,
                  "starts_per_joint": args.starts_per_joint, "workers": args.workers,
                  "seeds": list(range(args.first_seed, args.first_seed + args.seeds)),
                  "wall_s": time.perf_counter() - start, "summary": summarize(rows, args.robots), "rows": rows}
    print(boards_table(report))
    write_json(args.out, report)
    return 0


def _rescore_plan(parser: argparse.ArgumentParser, args: argparse.Namespace
                  ) -> tuple[dict[str, object], list[dict[str, object]]]:
    """The report to rescore and its rows of ``--robots``, every kept policy checked before anything runs."""
    if args.policies is not None:
        parser.error("--rescore DIR reads the policies kept in DIR; --policies writes them (a full run): not both")
    if not args.out.is_file():
        parser.error(f"--rescore: no report {args.out} to rescore (--out names the report a full run wrote)")
    report = json.loads(args.out.read_text())
    todo = [x for x in report["rows"] if x["robot"] in args.robots and x.get("score_v3") is not None]
    missing = [f"{x['robot']}_{x['seed']}" for x in todo if not (args.rescore / f"{x['robot']}_{x['seed']}").is_dir()]
    if missing:
        parser.error(f"--rescore: no kept policy {', '.join(missing)} in {args.rescore} (run with --policies "
                     f"{args.rescore} first)")
    return report, todo


def _say(row: dict[str, object]) -> dict[str, object]:
    print(f"{row['robot']} seed {row['seed']}: trials {row['trials']} v2 {row['score_v2']} "
          f"v3 {row.get('score_v3')} swing-ups {row.get('swingups')}/{row.get('segments')} "
          f"call p99 {row.get('call_p99_ms')} ms", file=sys.stderr, flush=True)
    return row


if __name__ == "__main__":
    sys.exit(main())
