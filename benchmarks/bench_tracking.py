"""Benchmark of the learned tracking loop on the iiwa 7 against a C++ peer, measured in one run.

* learned: the full Python loop of ``build_tracking_diagram`` (encoder, estimator, FL controller, residual target,
  GP learner with a 200-point moving window, loggers) on the discrete true plant at 1 kHz;
* nominal: the same loop without learning (ε = 0);
* peer: the same discrete true plant driven by Drake's C++ ``InverseDynamicsController`` on the same perturbed
  nominal model (K_P = 100, K_D = 20, no learning), fed the plant state directly, with the same trajectory source
  and state/desired loggers.

Real-time factors come from uninstrumented runs. The per-period cost of each Python system comes from a separate
instrumented learned run: every calc/update callback is wrapped with a timer and its *exclusive* time (minus the
nested evaluations of upstream systems) is summed per system and divided by the number of control periods; the
remainder of the wall time is the Drake framework, the plant step and the loggers.

Usage: ``python benchmarks/bench_tracking.py [--duration 5] [--out benchmarks/results/bench_tracking.json]``
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.controllers import InverseDynamicsController  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import Demultiplexer, LogVectorOutput  # noqa: E402

from fl_drake.diagrams.tracking import build_tracking_diagram  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402
from fl_drake.models import add_iiwa7  # noqa: E402
from fl_drake.systems.feedback_linearization import FeedbackLinearizationController  # noqa: E402
from fl_drake.systems.finite_difference import FiniteDifferenceEstimator  # noqa: E402
from fl_drake.systems.gp_residual_learner import GaussianProcessResidualLearner  # noqa: E402
from fl_drake.systems.joint_encoder import JointEncoder  # noqa: E402
from fl_drake.systems.residual_targets import TorqueResidualTarget  # noqa: E402
from fl_drake.systems.trajectory_source import SinusoidalTrajectory  # noqa: E402

_INSTRUMENTED = {
    "encoder": (JointEncoder, ("_calc_tick", "_calc_measured_position", "_shift")),
    "estimator": (FiniteDifferenceEstimator, ("_calc_tick", "_calc_estimated_state", "_calc_sample",
                                              "_calc_sample_valid", "_shift")),
    "controller": (FeedbackLinearizationController, ("_calc_u_cache", "_calc_tau_cache", "_calc_actuation",
                                                     "_calc_generalized_force", "_calc_commanded_acceleration",
                                                     "_calc_saturated")),
    "trajectory": (SinusoidalTrajectory, ("_calc_desired_state",)),
    "residual_target": (TorqueResidualTarget, ("_store_record", "_calc_pair", "_calc_query", "_calc_training_input",
                                               "_calc_training_target", "_calc_training_valid")),
    "learner": (GaussianProcessResidualLearner, ("_update",)),
}


def _simulate(diagram, set_state, duration: float) -> tuple[float, object]:
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    set_state(context)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start, context


def _learned_rtf(config: IiwaTrackingConfig) -> dict[str, float]:
    tracking = build_tracking_diagram(config.diagram_config())
    wall, context = _simulate(tracking.diagram, tracking.set_initial_state, config.duration_s)
    gp = tracking.learner.gp_in(tracking.learner.GetMyContextFromRoot(context)) if tracking.learner else None
    return {"wall_s": wall, "real_time_factor": config.duration_s / wall,
            "gp_samples": 0 if gp is None else gp.n_samples}


def _peer_rtf(config: IiwaTrackingConfig) -> dict[str, float]:
    reference = build_tracking_diagram(config.diagram_config())  # for the same perturbed nominal context
    n = 7
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(config.control_period_s))
    add_iiwa7(plant)
    plant.Finalize()
    nominal = reference.nominal_plant
    kp, kd = config.gains.as_arrays(n)
    controller = builder.AddSystem(InverseDynamicsController(nominal, kp, np.zeros(n), kd, True,
                                                             reference.nominal_context))
    trajectory = builder.AddSystem(SinusoidalTrajectory(config.trajectory))
    split = builder.AddSystem(Demultiplexer([2 * n, n]))
    builder.Connect(trajectory.get_desired_state_output_port(), split.get_input_port(0))
    builder.Connect(plant.get_state_output_port(), controller.get_input_port_estimated_state())
    builder.Connect(split.get_output_port(0), controller.get_input_port_desired_state())
    builder.Connect(split.get_output_port(1), controller.get_input_port_desired_acceleration())
    builder.Connect(controller.get_output_port_control(), plant.get_actuation_input_port())
    LogVectorOutput(plant.get_state_output_port(), builder, config.control_period_s)
    LogVectorOutput(trajectory.get_desired_state_output_port(), builder, config.control_period_s)
    diagram = builder.Build()

    def set_state(context):
        plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), reference.initial_state)

    wall, _ = _simulate(diagram, set_state, config.duration_s)
    return {"wall_s": wall, "real_time_factor": config.duration_s / wall}


def _instrumented_costs(config: IiwaTrackingConfig) -> dict[str, float]:
    totals = dict.fromkeys(_INSTRUMENTED, 0.0)
    stack: list[list[float]] = []  # [start, child time]
    originals = []

    def wrap(system: str, func):
        @functools.wraps(func)
        def timed(*args):
            stack.append([time.perf_counter(), 0.0])
            try:
                return func(*args)
            finally:
                start, child = stack.pop()
                elapsed = time.perf_counter() - start
                totals[system] += elapsed - child
                if stack:
                    stack[-1][1] += elapsed
        return timed

    for system, (cls, names) in _INSTRUMENTED.items():
        for name in names:
            original = getattr(cls, name)
            originals.append((cls, name, original))
            setattr(cls, name, wrap(system, original))
    try:
        tracking = build_tracking_diagram(config.diagram_config())
        wall, _ = _simulate(tracking.diagram, tracking.set_initial_state, config.duration_s)
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    periods = round(config.duration_s / config.control_period_s)
    costs = {system: 1e6 * total / periods for system, total in totals.items()}
    costs["drake_framework_plant_loggers"] = 1e6 * wall / periods - sum(costs.values())
    costs["total_instrumented"] = 1e6 * wall / periods
    return costs


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print a table and write the JSON file; return 0.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (5)")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_tracking.json")
    args = parser.parse_args(argv)
    config = IiwaTrackingConfig.recommended(duration_s=args.duration, controller="learned")
    learned = _learned_rtf(config)
    nominal = _learned_rtf(IiwaTrackingConfig.recommended(duration_s=args.duration, controller="nominal"))
    peer = _peer_rtf(config)
    costs = _instrumented_costs(config)
    ratio = learned["real_time_factor"] / peer["real_time_factor"]
    print(f"iiwa 7, 1 kHz discrete plant, {args.duration:g} s simulated per run")
    print("| loop | real-time factor | µs per period |")
    print("|---|---|---|")
    for name, result in (("learned (Python FL + GP, 200 points)", learned), ("nominal (Python FL, no GP)", nominal),
                         ("peer: C++ InverseDynamicsController", peer)):
        print(f"| {name} | {result['real_time_factor']:.2f} | {1e6 * result['wall_s'] / (args.duration * 1e3):.0f} |")
    print(f"| learned / peer (real-time factor ratio) | {ratio:.3f} | |")
    print()
    print("| learned-loop system (instrumented run) | exclusive µs per period |")
    print("|---|---|")
    for name, value in costs.items():
        print(f"| {name} | {value:.1f} |")
    out = {
        "duration_s": args.duration,
        "control_period_s": config.control_period_s,
        "gp_samples": learned["gp_samples"],
        "learned": learned,
        "nominal": nominal,
        "peer_inverse_dynamics_controller": peer,
        "learned_over_peer_real_time_factor": ratio,
        "per_period_cost_us": costs,
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
