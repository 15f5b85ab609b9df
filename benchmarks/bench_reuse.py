"""Reuse of a learned GP on the iiwa: warm start vs from scratch on another task, and on another nominal model.

Learns on the default task (20 s, 20 % mismatch, seed 0), saves the GP, then runs (a) another task
(:func:`fl_drake.experiments.iiwa_reuse.other_task`: amplitudes × 0.75, base period 5 s) and (b) the same task with
another seed of the nominal model's error (seed 1), each warm (from the saved GP) and from scratch, and prints
:func:`fl_drake.reporting.iiwa.reuse_table` for both.

Usage: ``python benchmarks/bench_reuse.py [--duration 20] [--encoder-bits N] [--out DIR]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fl_drake.config import SensingConfig  # noqa: E402
from fl_drake.experiments.iiwa_reuse import other_task, run_iiwa_reuse  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402
from fl_drake.reporting.iiwa import reuse_table  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Run both reuse cases, print their tables, write a JSON file; return 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--encoder-bits", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "reuse")
    args = parser.parse_args(argv)
    source = IiwaTrackingConfig(duration_s=args.duration, sensing=SensingConfig(encoder_bits=args.encoder_bits))
    cases = {"another task (amplitudes × 0.75, period 5 s)": replace(source, trajectory=other_task()),
             "another nominal model (seed 1)": replace(source, seed=1)}
    out = {}
    for label, target in cases.items():
        reuse = run_iiwa_reuse(source, target, gp_path=args.out / "iiwa_gp.npz")
        print(f"\n### {label}")
        print(reuse_table(reuse))
        out[label] = reuse.metrics()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reuse.json").write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
