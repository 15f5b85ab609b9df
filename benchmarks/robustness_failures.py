"""Which part of the swing-up fails first, per robustness condition: the committed sweep records, classified.

Reads the JSON-lines files of ``bench_robustness.py`` (``docs/results/robustness/pendubot/robustness_*.jsonl[.gz]``)
and, for every failed run of the chosen conditions, names the phase that failed (of the last trial, for re-learn):

- ``swing-up``: the tip never reached the goal region (the leaderboard's swing-up time is infinite or the run
  ended early: the stabilizer lost the robot on the way up);
- ``catch``: it reached the top but was not held there (the final state is far from upright: |q − goal| > 0.5 rad
  or |q̇| > 2 rad/s);
- ``balance``: it is held near upright at the end, but outside the success tolerance (a steady offset or a slow
  limit cycle).

Prints one line per (variant, condition) with the counts and the failing values::

    python benchmarks/robustness_failures.py [--conditions damping coulomb_friction] [--dir DIR]
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
from collections import Counter
from pathlib import Path

_DIR = Path(__file__).resolve().parents[1] / "docs" / "results" / "robustness" / "pendubot"


def _records(path: Path) -> list[dict]:
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as f:
        return [json.loads(line) for line in f if line.strip()]


def _phase(trial: dict) -> str:
    """The failed phase of one trial summary (see the module docstring)."""
    lb = trial.get("leaderboard") or {}
    if "final_state_error" in trial:  # a learning iteration
        err = trial["final_state_error"]
        reached = trial.get("min_tip_height_m", -math.inf) > -math.inf and trial.get("record_duration_s", 0) >= 10.0
    else:  # a policy trial
        s = trial.get("final_state") or [math.nan] * 4
        err = [s[0] - math.pi, s[1], s[2], s[3]]
        reached = math.isfinite(lb.get("swingup_time", math.inf)) and lb.get("swingup_time", math.inf) < 9.0
    if not reached:
        return "swing-up"
    if max(abs(err[0]), abs(err[1])) > 0.5 or max(abs(err[2]), abs(err[3])) > 2.0:
        return "catch"
    return "balance"


def classify(directory: Path, conditions: list[str]) -> list[dict]:
    """Per variant and condition: successes, runs and the failed phases with their values."""
    rows = []
    for path in sorted(directory.glob("robustness_*.jsonl*")):
        variant = path.name.split(".")[0].removeprefix("robustness_")
        records = _records(path)
        for condition in conditions:
            runs = sorted((r for r in records if r["config"]["condition"] == condition),
                          key=lambda r: r["config"]["value"])
            phases: dict[str, list[float]] = {}
            ok = 0
            for r in runs:
                res, value = r.get("result"), round(float(r["config"]["value"]), 4)
                if res is None:
                    phases.setdefault("error", []).append(value)
                    continue
                if res["success"]:
                    ok += 1
                    continue
                trial = res.get("trial") or res["learning"]["iterations"][-1]
                phases.setdefault(_phase(trial), []).append(value)
            rows.append({"variant": variant, "condition": condition, "successes": ok, "runs": len(runs),
                         "failed_phases": phases, "counts": dict(Counter({k: len(v) for k, v in phases.items()}))})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--conditions", nargs="+", default=["damping", "coulomb_friction"])
    parser.add_argument("--dir", type=Path, default=_DIR)
    args = parser.parse_args()
    for row in classify(args.dir, args.conditions):
        print(f"{row['variant']:8s} {row['condition']:17s} {row['successes']:2d}/{row['runs']:2d}  "
              + "; ".join(f"{k} {len(v)} at {v}" for k, v in row["failed_phases"].items()))


if __name__ == "__main__":
    main()
