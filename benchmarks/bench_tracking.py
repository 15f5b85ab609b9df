"""Benchmark of the learned tracking loop on the iiwa 7 against Drake's C++ ``InverseDynamicsController``, in one run.

* learned: :func:`fl_drake.diagrams.build_tracking_diagram` with the learned controller (C++ FL law, trajectory and
  logger; Python encoder if quantised; the discrete-phase estimator + residual target
  :class:`~fl_drake.residual.TorqueResidualSampler` and the GP learner with a 200-point moving window updated every
  period: two Python update events per period, no Python output port) on the discrete true plant at 1 kHz;
* nominal: the same loop without learning (ε = 0; the unrestricted-phase Python estimator);
* peer: a loop without any Python system -- the same discrete true plant, Drake's C++ ``InverseDynamicsController``
  on the same perturbed nominal model (:func:`fl_drake.controller.drake_idc.make_drake_idc`, as Drake ships it: its
  ``PidController`` carries inert integral states) fed by the plant state directly, the C++ trajectory source and
  one logger of the plant state.

Real-time factors come from uninstrumented runs: wall time and CPU time of this process, over the whole run and for the
best of its half-second blocks (the machine is shared: the best block is the least disturbed). The loops run in
``--repeats`` interleaved rounds (learned, peer, nominal, IDC, learned, ...); each figure is the median over the rounds,
and the learned/peer ratio is the median of the rounds' ratios (both measured in the same round). **Ablation**: the same
loop built up one system at a time (ideal sensing; each row adds one system to the previous: the C++ FL law on the plant
state, + the Python estimator, the sampler in its place, + the learner with a 2-point GP, + the 200-point GP), CPU time
around ``Simulator.AdvanceTo``; the differences are what each system costs per period. **Profile**: one more learned run
under :mod:`cProfile`: the exclusive time of every Python function summed by the module it lives in
(``fl_drake/systems/<module>.py`` → that system; ``fl_drake/learning`` → the GP); the rest -- the simulator loop, the
plant step and every C++ block -- is what the profile attributes to ``Simulator.AdvanceTo`` itself. Profiling inflates
Python time, so that table gives shares of the profiled period, scaled to the uninstrumented CPU time per period.

Usage: ``python benchmarks/bench_tracking.py [--duration 5] [--repeats 3] [--encoder-bits N] [--no-ablation]
[--out PATH]``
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

import numpy as np  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, MatrixGain, Multiplexer  # noqa: E402

from fl_drake.config import SensingConfig  # noqa: E402
from fl_drake.controller.drake_idc import make_drake_idc  # noqa: E402
from fl_drake.controller.fl_law import FeedbackLinearizationLaw  # noqa: E402
from fl_drake.controller.trajectory_source import SinusoidalTrajectorySource  # noqa: E402
from fl_drake.diagrams.tracking import build_tracking_diagram  # noqa: E402
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig  # noqa: E402
from fl_drake.learning import OnlineGaussianProcess  # noqa: E402
from fl_drake.models import add_iiwa7  # noqa: E402
from fl_drake.reporting.tables import markdown_table  # noqa: E402
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator  # noqa: E402
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig  # noqa: E402
from fl_drake.residual.residual_targets import ResidualTargetConfig  # noqa: E402
from fl_drake.residual.torque_residual_sampler import TorqueResidualSampler  # noqa: E402

_WARM_UP_S = 0.5  # the GP fills its 200-point window in the first 0.2 s
_BLOCK_S = 0.5
_ABLATION = ("C++ FL law on the plant state (no Python)", "+ Python estimator (the nominal loop)",
             "estimator and residual target (sampler) instead", "+ learner, GP of 2 points",
             "+ learner, GP of 200 points (the learned loop)")


def _advance(simulator: Simulator, until: float, period: float) -> dict[str, float]:
    """Advance in blocks; whole-run and best-block wall and CPU time per period."""
    start = simulator.get_context().get_time()
    wall, cpu, best = time.perf_counter(), time.process_time(), np.inf
    t = start
    while t < until - 1e-12:
        stop = min(t + _BLOCK_S, until)
        c = time.process_time()
        simulator.AdvanceTo(stop)
        best = min(best, (time.process_time() - c) / (stop - t))
        t = stop
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    span = until - start
    return {"wall_s": wall, "cpu_s": cpu, "real_time_factor": span / wall, "cpu_real_time_factor": span / cpu,
            "us_per_period": 1e6 * cpu / (span / period), "best_block_us_per_period": 1e6 * best * period,
            "best_block_real_time_factor": 1.0 / best}


def _simulator(config: IiwaTrackingConfig):
    tracking = build_tracking_diagram(config)
    simulator = Simulator(tracking.diagram)
    tracking.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    return tracking, simulator


def _timed(config: IiwaTrackingConfig) -> dict[str, float]:
    tracking, simulator = _simulator(config)
    result = _advance(simulator, config.duration_s, config.period_s)
    gp = tracking.gp(simulator.get_context())
    return {**result, "gp_samples": 0 if gp is None else gp.n_samples}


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
    return {**_advance(simulator, config.duration_s, config.period_s), "gp_samples": 0}


def _ablation_loop(config: IiwaTrackingConfig, stage: int) -> Simulator:
    """The learned loop (ideal sensing) with the systems of ``_ABLATION[:stage + 1]`` (the builder's wiring)."""
    reference = build_tracking_diagram(replace(config, sensing=replace(config.sensing, encoder_bits=None)).resolved())
    n, tc = 7, config.period_s
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(tc))
    add_iiwa7(plant)
    plant.Finalize()
    trajectory = builder.AddSystem(SinusoidalTrajectorySource(config.trajectory))
    law = builder.AddSystem(FeedbackLinearizationLaw(reference.nominal_plant, reference.nominal_context,
                                                     config.gains))
    builder.Connect(trajectory.get_desired_state_output_port(), law.GetInputPort("desired_state"))
    builder.Connect(law.GetOutputPort("actuation"), plant.get_actuation_input_port())
    correction = builder.AddSystem(ConstantVectorSource(np.zeros(n))).get_output_port()
    u = law.GetOutputPort("commanded_acceleration")
    estimate = plant.get_state_output_port()
    if stage >= 1:
        encoder = builder.AddSystem(MatrixGain(np.hstack([np.eye(n), np.zeros((n, n))])))
        builder.Connect(plant.get_state_output_port(), encoder.get_input_port())
        resolved = reference.config
        if stage == 1:
            estimator = builder.AddSystem(FiniteDifferenceEstimator(n, resolved.estimator, period_s=tc))
        else:
            target_config = ResidualTargetConfig.for_estimator(resolved.estimator, tc, resolved.learning)
            estimator = builder.AddSystem(TorqueResidualSampler(reference.nominal_plant, reference.nominal_context,
                                                                resolved.estimator, target_config,
                                                                packed_applied=True))
        builder.Connect(encoder.get_output_port(), estimator.get_measured_position_input_port())
        estimate = estimator.get_estimated_state_output_port()
        if stage >= 3:
            template = reference.learner.template_gp
            gp = template if stage == 4 else OnlineGaussianProcess(
                3 * n, n, template.kernel, replace(template.config, capacity=2), template.input_scale,
                template.output_scale)
            learner = builder.AddSystem(GaussianProcessResidualLearner(gp, ResidualLearnerConfig(
                period_s=tc, packed_input=True)))
            correction = learner.get_prediction_output_port()
            sample = builder.AddSystem(Multiplexer([4 * n + 1, 2 * n, n]))
            for i, port in enumerate((estimator.get_training_pair_output_port(), estimate, u)):
                builder.Connect(port, sample.get_input_port(i))
            builder.Connect(sample.get_output_port(0), learner.get_learning_sample_input_port())
        if stage >= 2:
            applied = builder.AddSystem(Multiplexer([2 * n, n, n, n]))
            for i, port in enumerate((estimate, u, correction, law.GetOutputPort("requested_force"))):
                builder.Connect(port, applied.get_input_port(i))
            builder.Connect(applied.get_output_port(0), estimator.get_applied_input_port())
    builder.Connect(estimate, law.GetInputPort("estimated_state"))
    builder.Connect(correction, law.GetInputPort("correction"))
    signals = (plant.get_state_output_port(), trajectory.get_desired_state_output_port(),
               law.GetOutputPort("generalized_force"), correction, u)
    stack = builder.AddSystem(Multiplexer([port.size() for port in signals]))
    for i, port in enumerate(signals):
        builder.Connect(port, stack.get_input_port(i))
    LogVectorOutput(stack.get_output_port(0), builder, tc)
    simulator = Simulator(builder.Build())
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()),
                                    reference.initial_state)
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    return simulator


def _ablation(config: IiwaTrackingConfig) -> list[list]:
    rows, previous = [], None
    for stage, name in enumerate(_ABLATION):
        result = _advance(_ablation_loop(config, stage), config.duration_s, config.period_s)
        cost = result["best_block_us_per_period"]
        rows.append([name, cost, None if previous is None else cost - previous, result["best_block_real_time_factor"]])
        previous = cost
    return rows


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
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds of every loop (3)")
    parser.add_argument("--no-ablation", action="store_true", help="skip the system-by-system table")
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_tracking.json")
    args = parser.parse_args(argv)
    config = IiwaTrackingConfig(duration_s=args.duration, controller="learned",
                                sensing=SensingConfig(encoder_bits=args.encoder_bits))
    loops = {"learned (FL + GP, 200 points)": lambda: _timed(config),
             "peer: Drake's C++ InverseDynamicsController": lambda: _peer(config),
             "nominal (FL, no GP)": lambda: _timed(replace(config, controller="nominal")),
             "Drake IDC in the tracking builder (Python estimator)": lambda: _timed(replace(config,
                                                                                       controller="drake_idc"))}
    rounds = [{name: run() for name, run in loops.items()} for _ in range(max(1, args.repeats))]
    runs = {name: {key: float(np.median([r[name][key] for r in rounds])) for key in rounds[0][name]}
            for name in loops}
    learned = runs["learned (FL + GP, 200 points)"]
    per_round = [(r["learned (FL + GP, 200 points)"], r["peer: Drake's C++ InverseDynamicsController"])
                 for r in rounds]
    ablation = [] if args.no_ablation else _ablation(config)
    costs = _profiled_costs(config, learned["us_per_period"])
    print(f"iiwa 7, 1 kHz discrete plant, {args.duration:g} s simulated per run (after {_WARM_UP_S} s warm-up), "
          f"encoder {'ideal' if args.encoder_bits is None else f'{args.encoder_bits} bit'}; medians of "
          f"{len(rounds)} interleaved rounds")
    print(markdown_table(["loop", "real-time factor (wall)", "real-time factor (CPU)", "CPU µs per period",
                          "best block: µs per period", "best block: real-time factor"],
                         [[name, r["real_time_factor"], r["cpu_real_time_factor"], r["us_per_period"],
                           r["best_block_us_per_period"], r["best_block_real_time_factor"]]
                          for name, r in runs.items()]))
    ratio = float(np.median([a["cpu_real_time_factor"] / b["cpu_real_time_factor"] for a, b in per_round]))
    wall_ratio = float(np.median([a["real_time_factor"] / b["real_time_factor"] for a, b in per_round]))
    best_ratio = float(np.median([a["best_block_real_time_factor"] / b["best_block_real_time_factor"]
                                  for a, b in per_round]))
    print(f"\nlearned / peer real-time factor, median of the rounds (CPU): {ratio:.3f}; (wall): {wall_ratio:.3f}; "
          f"(best blocks): {best_ratio:.3f}\n")
    if ablation:
        print(markdown_table(["ablation: the loop built up one system at a time (ideal sensing)",
                              "best block: CPU µs per period", "added by this system [µs]", "real-time factor"],
                             ablation, spec=".1f"))
        print()
    print(markdown_table(["learned loop, per period (profiled shares of the CPU time)", "µs"],
                         [[name, value] for name, value in costs.items()], spec=".1f"))
    keys = dict(zip(runs, ("learned", "drake_idc_cpp", "nominal", "drake_idc_tracking"), strict=True))
    loops = {keys[name]: {"name": name, "real_time_factor": r["cpu_real_time_factor"],
                          "us_per_period": r["us_per_period"]} for name, r in runs.items()}
    systems = {}
    if ablation:  # the learned loop's systems, from the ablation's cumulative costs
        cost = [row[1] for row in ablation]
        systems = {"plant, C++ FL law, trajectory, logger": cost[0],
                   "estimator and residual target (Python, one discrete event)": cost[2] - cost[0],
                   "learner: event and a 2-point GP": cost[3] - cost[2],
                   "learner: a 200-point window instead of 2": cost[4] - cost[3]}
    out = {"loops": loops, "peer": "drake_idc_cpp", "systems": systems,
           "real_time_factor_basis": "CPU time of this process over the run (the best block: runs[...])",
           "duration_s": args.duration, "encoder_bits": args.encoder_bits, "repeats": len(rounds), "runs": runs,
           "rounds": rounds, "learned_over_peer_cpu": ratio, "learned_over_peer_wall": wall_ratio,
           "learned_over_peer_best_blocks": best_ratio,
           "ablation_us_per_period": {row[0]: row[1] for row in ablation}, "per_period_cost_us": costs,
           "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                       "cpus": os.cpu_count(), "load_average": os.getloadavg()}}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
