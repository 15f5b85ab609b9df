"""Where the global protocol's uptime goes: per segment after a reset, the hand-back speed and the time to up.

Re-runs :func:`~fl_drake.experiments.run_global_swingup` (same reset seed as the boards bench: the policy's seed)
for every policy that ``bench_boards.py --policies DIR`` kept, and splits the time each segment after a reset is
not up into the segments that end swung up (the swing-up's own time) and those that do not, by the speed the reset
PID handed the robot back at (max |q̇| of ``GlobalSwingUpResult.hand_back_states``). The runs are deterministic:
the scores are the boards bench's. Prints the table; writes JSON (``--out``)::

    python benchmarks/bench_boards.py --policies /tmp/boards_policies
    python benchmarks/bench_global_segments.py /tmp/boards_policies [--robots pendubot acrobot] [--workers 2]
        [--out docs/results/global_segments.json]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.experiments.global_swingup import run_global_swingup  # noqa: E402
from fl_drake.experiments.pendubot_policy import SwingUpPolicy  # noqa: E402

SPEED_BINS = (5.0, 15.0)
"""Hand-back speed bin edges [rad/s]: at most 5 (the any-start controller does not brake), 5–15, beyond 15."""
_BINS = tuple(zip((-math.inf, *SPEED_BINS), (*SPEED_BINS, math.inf), strict=True))
"""(low, high] of each bin."""


def _bin_key(low: float, high: float) -> str:
    return f"speed_{low:g}_{high:g}"


def run_segments(folder: Path) -> dict[str, object]:
    """One saved policy (``<robot>_<seed>``) through the global protocol: its segments after resets.

    Parameters
    ----------
    folder : pathlib.Path
        A policy with a library, saved by ``bench_boards.py --policies``; the seed is the name's suffix.
    """
    robot, seed = folder.name.rsplit("_", 1)
    run = run_global_swingup(SwingUpPolicy.load(folder), seed=int(seed))
    bounds = run.segment_bounds_s[1:]  # segment 0 starts at rest, before any reset
    lengths = bounds[:, 1] - bounds[:, 0]
    up = run.segment_uptimes_s[1:]
    time_to_up = run.time_to_up_s[1:]
    speeds = np.abs(run.hand_back_states[:, 2:]).max(axis=1)
    return {"robot": robot, "seed": int(seed), "score": run.score, "swingups": run.swingups,
            "segments": [{"length_s": float(n), "up_s": float(u), "hand_back_speed": float(s),
                          "time_to_up_s": None if math.isnan(t) else float(t)}
                         for n, u, s, t in zip(lengths, up, speeds, time_to_up, strict=True)]}


def summarize(runs: list[dict[str, object]], robot: str) -> dict[str, object]:
    """Lost time (segment length − uptime) of one robot's segments after resets, split as the module says."""
    segs = [s for r in runs if r["robot"] == robot for s in r["segments"]]
    out: dict[str, object] = {"runs": sum(1 for r in runs if r["robot"] == robot), "segments": len(segs)}
    for low, high in _BINS:
        part = [s for s in segs if low < s["hand_back_speed"] <= high]
        done = [s for s in part if s["time_to_up_s"] is not None]
        out[_bin_key(low, high)] = {
            "segments": len(part), "swingups": len(done),
            "lost_s": float(sum(s["length_s"] - s["up_s"] for s in part)),
            "time_to_up_median_s": float(np.median([s["time_to_up_s"] for s in done])) if done else None}
    done = [s for s in segs if s["time_to_up_s"] is not None]
    out["lost_s"] = float(sum(s["length_s"] - s["up_s"] for s in segs))
    out["lost_in_swingups_s"] = float(sum(s["length_s"] - s["up_s"] for s in done))
    out["time_to_up_median_s"] = float(np.median([s["time_to_up_s"] for s in done])) if done else None
    out["length_s"] = float(sum(s["length_s"] for s in segs))
    return out


def table(summary: dict[str, dict[str, object]]) -> str:
    """Markdown: per robot, the segments after resets, the time lost and where."""
    lines = ["| robot | segments (swing-ups) | time lost [s] of | in swing-ups [s] (median time to up) | "
             "hand-back ≤ 5 / 5–15 / > 15 rad/s: segments, lost [s], median time to up [s] |",
             "| --- | --- | --- | --- | --- |"]
    for robot, s in summary.items():
        bins = [s[_bin_key(low, high)] for low, high in _BINS]
        cells = " / ".join(f"{b['segments']}, {b['lost_s']:.0f}, "
                           f"{'–' if b['time_to_up_median_s'] is None else format(b['time_to_up_median_s'], '.2f')}"
                           for b in bins)
        swingups = sum(b["swingups"] for b in bins)
        ttu = "–" if s["time_to_up_median_s"] is None else f"{s['time_to_up_median_s']:.2f}"
        lines.append(f"| {robot} | {s['segments']} ({swingups}) | {s['lost_s']:.0f} of {s['length_s']:.0f} | "
                     f"{s['lost_in_swingups_s']:.0f} ({ttu}) | {cells} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policies", type=Path, help="the folder bench_boards.py --policies wrote")
    parser.add_argument("--robots", nargs="+", choices=("pendubot", "acrobot"), default=["pendubot", "acrobot"])
    parser.add_argument("--workers", type=int, default=2)
    add_out_argument(parser, "global_segments.json")
    args = parser.parse_args(argv)
    folders = sorted((p for p in args.policies.iterdir() if p.is_dir() and p.name.rsplit("_", 1)[0] in args.robots),
                     key=lambda p: (p.name.rsplit("_", 1)[0], int(p.name.rsplit("_", 1)[1])))
    if not folders:
        parser.error(f"policies: no <robot>_<seed> folder of {args.robots} in {args.policies}")
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        runs = list(pool.map(run_segments, folders))
    for r in runs:
        print(f"{r['robot']} seed {r['seed']}: v3 {r['score']:.3f}, {r['swingups']} swing-ups", file=sys.stderr)
    summary = {robot: summarize(runs, robot) for robot in args.robots if any(r["robot"] == robot for r in runs)}
    print(table(summary))
    write_json(args.out, {"summary": summary, "runs": runs})
    return 0


if __name__ == "__main__":
    sys.exit(main())
