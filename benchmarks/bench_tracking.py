"""Benchmark of the learned tracking loop on the iiwa 7 against Drake's C++ ``InverseDynamicsController``, in one run.

* learned: :func:`fl_drake.diagrams.build_tracking_diagram` with the learned controller (C++ FL law, trajectory and
  loggers; Python encoder if quantised, the fused estimator + residual target, the GP learner with a 200-point
  moving window updated every period) on the discrete true plant at 1 kHz;
* nominal: the same loop without learning (ε = 0);
* peer: a loop without any Python system -- the same discrete true plant, Drake's C++ ``InverseDynamicsController``
  on the same perturbed nominal model (:func:`fl_drake.systems.drake_idc.make_drake_idc`, as Drake ships it: its
  ``PidController`` carries inert integral states) fed by the plant state directly, the C++ trajectory source and
  one logger of the plant state.

Real-time factors come from uninstrumented runs (wall time and, less sensitive to other processes on the machine,
CPU time of this process). The per-system cost comes from one more learned run under :mod:`cProfile`: the
exclusive time of every Python function is summed by the module it lives in (``fl_drake/systems/<module>.py`` →
that system; ``fl_drake/learning`` → the GP); the rest -- the simulator loop, the plant step and every C++ block
-- is what the profile attributes to ``Simulator.AdvanceTo`` itself. Profiling inflates Python time, so the table
gives shares of the profiled period, scaled to the uninstrumented CPU time per period.

Usage: ``python benchmarks/bench_tracking.py [--duration 5] [--encoder-bits N] [--out benchmarks/results/...]``
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import platform
import pstats
import sys
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import LogVectorOutput  # noqa: E402

from fl_drake.diagrams.tracking import build_tracking_diagram  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402
from fl_drake.models import add_iiwa7  # noqa: E402
from fl_drake.reporting.tables import markdown_table  # noqa: E402
from fl_drake.systems.drake_idc import make_drake_idc  # noqa: E402
from fl_drake.systems.trajectory_source import SinusoidalTrajectorySource  # noqa: E402

_WARM_UP_S = 0.5  # the GP fills its 200-point window in the first 0.2 s


def _simulator(config: IiwaTrackingConfig):
    tracking = build_tracking_diagram(config)
    simulator = Simulator(tracking.diagram)
    tracking.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    return tracking, simulator


def _timed(config: IiwaTrackingConfig) -> dict[str, float]:
    tracking, simulator = _simulator(config)
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(config.duration_s)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    span = config.duration_s - _WARM_UP_S
    gp = tracking.gp(simulator.get_context())
    return {"wall_s": wall, "cpu_s": cpu, "real_time_factor": span / wall, "cpu_real_time_factor": span / cpu,
            "us_per_period": 1e6 * cpu / (span / config.period_s), "gp_samples": 0 if gp is None else gp.n_samples}


def _peer(config: IiwaTrackingConfig) -> dict[str, float]:
    reference = build_tracking_diagram(replace(config, controller="nominal"))  # the same perturbed nominal model
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(config.period_s))
    add_iiwa7(plant)
    plant.Finalize()
    controller = builder.AddSystem(make_drake_idc(reference.nominal_plant, reference.nominal_context, config.gains))
    trajectory = builder.AddSystem(SinusoidalTrajectorySource(config.trajectory))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(trajectory.get_desired_state_output_port(), controller.GetInputPort("desired_state"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    LogVectorOutput(plant.get_state_output_port(), builder, config.period_s)
    simulator = Simulator(builder.Build())
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                                    reference.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    wall, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(config.duration_s)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    span = config.duration_s - _WARM_UP_S
    return {"wall_s": wall, "cpu_s": cpu, "real_time_factor": span / wall, "cpu_real_time_factor": span / cpu,
            "us_per_period": 1e6 * cpu / (span / config.period_s), "gp_samples": 0}


def _group(filename: str) -> str:
    path = filename.replace("\\", "/")
    if "/fl_drake/learning/" in path:
        return "learner: GP (fl_drake.learning)"
    if "/fl_drake/systems/" in path:
        return f"system: {Path(path).stem}"
    if "/fl_drake/" in path:
        return f"fl_drake: {Path(path).stem}"
    return "Python and numpy glue"


def _profiled_costs(config: IiwaTrackingConfig, cpu_us_per_period: float) -> dict[str, float]:
    _, simulator = _simulator(config)
    profile = cProfile.Profile()
    profile.enable()
    simulator.AdvanceTo(config.duration_s)
    profile.disable()
    shares: dict[str, float] = defaultdict(float)
    for (filename, _line, name), (_cc, _nc, tottime, _ct, _callers) in pstats.Stats(profile).stats.items():
        if filename == "~" and "AdvanceTo" in name:
            shares["Drake: simulator, plant step, C++ blocks, loggers"] += tottime
        elif filename == "~":
            shares["pydrake bindings (Eval, contexts, ...)"] += tottime
        else:
            shares[_group(filename)] += tottime
    total = sum(shares.values())
    return {name: cpu_us_per_period * value / total for name, value in sorted(shares.items(), key=lambda x: -x[1])}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the tables and write the JSON file; return 0.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (5)")
    parser.add_argument("--encoder-bits", type=int, default=None, help="stated encoder resolution (ideal)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_tracking.json")
    args = parser.parse_args(argv)
    config = IiwaTrackingConfig(duration_s=args.duration, controller="learned", encoder_bits=args.encoder_bits)
    runs = {"learned (FL + GP, 200 points)": _timed(config),
            "nominal (FL, no GP)": _timed(replace(config, controller="nominal")),
            "Drake IDC in the tracking builder (Python estimator)": _timed(replace(config, controller="drake_idc")),
            "peer: Drake's C++ InverseDynamicsController": _peer(config)}
    learned, peer = runs["learned (FL + GP, 200 points)"], runs["peer: Drake's C++ InverseDynamicsController"]
    costs = _profiled_costs(config, learned["us_per_period"])
    print(f"iiwa 7, 1 kHz discrete plant, {args.duration:g} s simulated per run (after {_WARM_UP_S} s warm-up), "
          f"encoder {'ideal' if args.encoder_bits is None else f'{args.encoder_bits} bit'}")
    print(markdown_table(["loop", "real-time factor (wall)", "real-time factor (CPU)", "CPU µs per period"],
                         [[name, r["real_time_factor"], r["cpu_real_time_factor"], r["us_per_period"]]
                          for name, r in runs.items()]))
    ratio = learned["cpu_real_time_factor"] / peer["cpu_real_time_factor"]
    print(f"\nlearned / peer real-time factor (CPU): {ratio:.3f}; (wall): "
          f"{learned['real_time_factor'] / peer['real_time_factor']:.3f}\n")
    print(markdown_table(["learned loop, per period (profiled shares of the CPU time)", "µs"],
                         [[name, value] for name, value in costs.items()], spec=".1f"))
    out = {"duration_s": args.duration, "encoder_bits": args.encoder_bits, "runs": runs,
           "learned_over_peer_cpu": ratio, "per_period_cost_us": costs,
           "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "load_average": os.getloadavg()}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
