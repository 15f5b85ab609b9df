"""Benchmark of the iiwa over LCM (issue 16 item 2): nominal, learned and oracle through ``IIWA_STATUS`` /
``IIWA_COMMAND`` only, against Drake's own simulated torque-only driver (``BuildIiwaControl`` unchanged, on the true
iiwa, ``DrakeLcm("memq://")``, :class:`fl_drake.interfaces.SimulatedIiwaSession`).

For every seed: the per-joint RMS tracking error over the second half of a ``--duration`` run (10 s by default;
ideal sensing, cabinet gravity compensation on, the bus's measured round-trip delay stated), the ratios
nominal/learned and learned/oracle on the moving joints 1–6 against the issue's targets (learned/oracle <= 1.5, goal
1.2; nominal/learned >= 5), nominal/oracle (the ceiling of nominal/learned), the bus delay measured from the run
(:func:`fl_drake.interfaces.measure_bus_delay`) and, for the learned controller, the same run with the delay not
stated (``SensingConfig(delay_s=0)``). Wall time per run.

Usage: ``python benchmarks/bench_iiwa_lcm.py [--duration 10] [--seeds 0 1 2] [--mismatch 0.2] [--out PATH]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

import fl_drake  # noqa: E402
from fl_drake.experiments import IiwaTrackingConfig  # noqa: E402
from fl_drake.interfaces import measure_bus_delay, run_iiwa_lcm, simulated_robot_config  # noqa: E402

MOVING = slice(0, 6)


def _run(controller: str, seed: int, mismatch: float, duration: float, stated: bool = True) -> dict:
    config = simulated_robot_config(IiwaTrackingConfig(controller=controller, seed=seed, mismatch=mismatch))
    if not stated:
        tracking = config.tracking
        config = replace(config, tracking=replace(tracking, sensing=replace(tracking.sensing, delay_s=0.0)))
    start = time.perf_counter()
    run = run_iiwa_lcm(config, duration)
    return {"rms_error_rad": run.rms_error, "wall_s": time.perf_counter() - start, "delay": measure_bus_delay(run),
            "gp_points": run.num_gp_points}


def main() -> None:
    """Run the benchmark and write its JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--mismatch", type=float, default=0.2)
    add_out_argument(parser, "iiwa_lcm.json")
    args = parser.parse_args()
    seeds = {}
    for seed in args.seeds:
        runs = {kind: _run(kind, seed, args.mismatch, args.duration) for kind in ("nominal", "learned", "oracle")}
        unstated = _run("learned", seed, args.mismatch, args.duration, stated=False)
        rms = {kind: r["rms_error_rad"] for kind, r in runs.items()}
        ratios = {"nominal/learned": (rms["nominal"] / rms["learned"])[MOVING],
                  "learned/oracle": (rms["learned"] / rms["oracle"])[MOVING],
                  "nominal/oracle": (rms["nominal"] / rms["oracle"])[MOVING],
                  "unstated/stated learned": (unstated["rms_error_rad"] / rms["learned"])[MOVING]}
        targets = {"learned/oracle <= 1.5": bool(np.all(ratios["learned/oracle"] <= 1.5)),
                   "learned/oracle <= 1.2": bool(np.all(ratios["learned/oracle"] <= 1.2)),
                   "nominal/learned >= 5": bool(np.all(ratios["nominal/learned"] >= 5.0))}
        seeds[str(seed)] = {"runs": runs, "learned_delay_unstated": unstated, "ratios_moving_joints": ratios,
                            "targets": targets}
        print(f"seed {seed}: " + "; ".join(f"{k} {np.round(v, 2).tolist()}" for k, v in ratios.items()))
    report = {"benchmark": "iiwa over LCM against Drake's simulated torque-only driver",
              "fl_drake": fl_drake.__version__, "python": platform.python_version(), "machine": platform.machine(),
              "duration_s": args.duration, "mismatch": args.mismatch, "seeds": seeds}
    write_json(args.out, report, default=lambda x: np.asarray(x).tolist())


if __name__ == "__main__":
    main()
