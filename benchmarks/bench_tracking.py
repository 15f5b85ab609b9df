"""Benchmark of the learned iiwa tracking loop against a pure C++ peer, and of ControllerLoop, in one process.

Loops, each on the discrete true iiwa 7 plant at 1 kHz, simulated by a Drake ``Simulator``:

* **peer** (no Python system): a ``MultibodyPlant`` (:func:`fl_drake.models.add_iiwa7`), Drake's C++
  ``InverseDynamicsController`` on the perturbed nominal model
  (:func:`fl_drake.controller.drake_idc.make_drake_idc` on
  :func:`fl_drake.controller.iiwa_controller.nominal_model`; as Drake ships it, its ``PidController`` carries inert
  integral states), fed by the plant state directly, the default task ``q_d = c − A cos(mω0 t)`` from Drake's
  ``Sine``, ``Adder``, ``Multiplexer`` and ``ConstantVectorSource`` blocks, and one logger of the plant state;
* **learned**: ``build_tracking_diagram(IiwaTrackingConfig())`` as a user gets it (the plant-free learned
  controller: reference, estimator, pairing, GP learner with its 200-point window, FL law; 20 % mismatch), with the
  builder's world and logger; **nominal** and **oracle**: the same with those controllers.

**ControllerLoop**: the learned controller stepped by :class:`fl_drake.controller.ControllerLoop` against its own
discrete plant Simulator (the plant alone, its actuation input fixed each step): µs per 1-ms step of ``loop.step``
alone (wall time around each call) and of the loop plus the plant step (CPU time of the whole run).

Real-time factors come from uninstrumented runs: CPU time of this process over the run (the figure reported), wall
time, and the best of its half-second blocks (the machine may be shared: the best block is the least disturbed). The
loops run in ``--repeats`` alternating rounds (learned, peer, nominal, oracle, ControllerLoop, learned, ...); each
figure is the median over the rounds and the learned/peer ratio is the median of the rounds' ratios (both measured in
the same round). **Profile**: one more learned run (and one ControllerLoop run) under :mod:`cProfile`: the exclusive
time of every function, a Python function's charged to the controller system whose module defines it (``learner``,
``pairing``, ``estimator``, ``law``, ``trajectory``), to the GP (``fl_drake.learning``) or to its ``fl_drake``
module, and a pydrake / numpy call's shared among the callers it was made from; what the profile attributes to
``Simulator.AdvanceTo`` itself is Drake (the simulator loop, the plant step, every C++ block, the logger). Profiling
inflates Python time, so those tables give shares of the profiled period, scaled to the uninstrumented CPU time.

Usage: ``python benchmarks/bench_tracking.py [--duration 5] [--repeats 5] [--loop-duration S] [--encoder-bits N]
[--no-profile] [--out PATH]``
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import platform
import pstats
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402
from pydrake.systems.analysis import Simulator  # noqa: E402
from pydrake.systems.framework import DiagramBuilder  # noqa: E402
from pydrake.systems.primitives import Adder, ConstantVectorSource, LogVectorOutput, Multiplexer, Sine  # noqa: E402

import fl_drake  # noqa: E402
from fl_drake.config import SensingConfig  # noqa: E402
from fl_drake.controller import ControllerLoop, build_iiwa_controller  # noqa: E402
from fl_drake.controller.drake_idc import make_drake_idc  # noqa: E402
from fl_drake.controller.iiwa_controller import nominal_model  # noqa: E402
from fl_drake.controller.trajectory_source import SinusoidalTrajectoryConfig  # noqa: E402
from fl_drake.diagrams import build_tracking_diagram  # noqa: E402
from fl_drake.experiments import IiwaTrackingConfig  # noqa: E402
from fl_drake.models import add_iiwa7  # noqa: E402
from fl_drake.reporting.benchmarks import tracking_speed_table  # noqa: E402
from fl_drake.world.joint_encoder import JointEncoder  # noqa: E402

_WARM_UP_S = 0.5  # the GP fills its 200-point window in the first 0.2 s
_BLOCK_S = 0.5
_PEER = "peer"
_LOOPS = {"learned": "learned (build_tracking_diagram, FL + GP, 200 points)",
          _PEER: "peer: plant + Drake's C++ InverseDynamicsController + C++ Sine reference",
          "nominal": "nominal (build_tracking_diagram, FL, no GP)",
          "oracle": "oracle (build_tracking_diagram, FL on the true model)"}
_RATIO_TARGET, _RATIO_GOAL, _STEP_TARGET_US = 0.35, 0.5, 300.0
_DRAKE = "Drake: Simulator.AdvanceTo (simulator loop, plant step, C++ blocks, logger)"
_SMALL_US = 0.5
_ROOT = Path(fl_drake.__file__).resolve().parent


def _advance(simulator: Simulator, until: float, period: float) -> dict[str, float]:
    """Advance in blocks; whole-run and best-block wall and CPU time per period."""
    start = simulator.get_context().get_time()
    wall, cpu, best = time.perf_counter(), time.process_time(), math.inf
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


# ---------------------------------------------------------------------------------------------------------- loops
def _tracking_simulator(config: IiwaTrackingConfig):
    tracking = build_tracking_diagram(config)
    simulator = Simulator(tracking.diagram)
    tracking.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    return tracking, simulator


def _tracking(config: IiwaTrackingConfig) -> dict[str, float]:
    tracking, simulator = _tracking_simulator(config)
    result = _advance(simulator, config.duration_s, config.period_s)
    gp = tracking.gp(simulator.get_context())
    return {**result, "gp_samples": 0 if gp is None else gp.n_samples}


def _cpp_reference(builder: DiagramBuilder, trajectory: SinusoidalTrajectoryConfig):
    """``(q_d, q̇_d, q̈_d)`` (3n) of ``q_d = c − A cos(mω0 t) = c + A sin(mω0 t − π/2)`` from Drake's C++ blocks."""
    n = trajectory.num_joints
    sine = builder.AddSystem(Sine(np.asarray(trajectory.amplitude), trajectory.angular_frequencies,
                                  np.full(n, -math.pi / 2)))
    center = builder.AddSystem(ConstantVectorSource(np.asarray(trajectory.center)))
    position = builder.AddSystem(Adder(2, n))
    builder.Connect(center.get_output_port(), position.get_input_port(0))
    builder.Connect(sine.get_output_port(0), position.get_input_port(1))
    desired = builder.AddSystem(Multiplexer([n, n, n]))
    builder.Connect(position.get_output_port(), desired.get_input_port(0))
    builder.Connect(sine.get_output_port(1), desired.get_input_port(1))
    builder.Connect(sine.get_output_port(2), desired.get_input_port(2))
    return desired.get_output_port(0)


def _peer_simulator(config: IiwaTrackingConfig):
    """The pure C++ loop; returns the simulator and what must outlive it (Drake keeps a reference to the model)."""
    nominal, nominal_context, _, _ = nominal_model(config.resolved())
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(config.period_s))
    add_iiwa7(plant)
    plant.Finalize()
    controller = builder.AddSystem(make_drake_idc(nominal, nominal_context, config.gains))
    desired = _cpp_reference(builder, config.trajectory)
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(desired, controller.GetInputPort("desired_state"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    LogVectorOutput(plant.get_state_output_port(), builder, config.period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    q0, v0, _ = config.trajectory.evaluate(0.0)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), np.concatenate((q0, v0)))
    context.SetTime(0.3)  # the C++ reference is the task's
    reference = desired.Eval(diagram.GetSubsystemContext(desired.get_system(), context))
    np.testing.assert_allclose(reference, np.concatenate(config.trajectory.evaluate(0.3)), rtol=0, atol=1e-12)
    context.SetTime(0.0)
    simulator.Initialize()
    simulator.AdvanceTo(_WARM_UP_S)
    return simulator, (nominal, nominal_context, diagram)


def _peer(config: IiwaTrackingConfig) -> dict[str, float]:
    simulator, _keep = _peer_simulator(config)
    return {**_advance(simulator, config.duration_s, config.period_s), "gp_samples": 0}


def _loop_setup(config: IiwaTrackingConfig):
    """ControllerLoop on the learned controller and the plant alone in its own Simulator, at t = 0."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(config.plant_time_step))
    config.add_model(plant)
    plant.Finalize()
    builder.ExportInput(plant.get_actuation_input_port(), "actuation")
    world = builder.Build()
    simulator = Simulator(world)
    context = simulator.get_mutable_context()
    q0, v0, _ = config.trajectory.evaluate(0.0)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, np.concatenate((q0, v0)))
    simulator.Initialize()
    loop = ControllerLoop(build_iiwa_controller(config))
    sensing = config.resolved().sensing
    encoder = None if sensing.is_ideal else JointEncoder(plant.num_positions(), sensing, period_s=config.period_s,
                                                         seed=config.seed)
    return loop, simulator, world.get_input_port(0), plant, plant_context, encoder


def _run_loop(setup, steps: int, first: int, timed: bool) -> dict[str, float]:
    """Steps ``first .. first + steps − 1`` of the loop + plant; per-step ``loop.step`` times when ``timed``.

    Each ``loop.step`` is timed in CPU time of this thread (what the call costs; a descheduled call does not count)
    and in wall time (what a real-time loop would see on this shared machine).
    """
    loop, simulator, actuation, plant, plant_context, encoder = setup
    context, tc = simulator.get_mutable_context(), loop.period_s
    walls, cpus = np.empty(steps), np.empty(steps)
    clock, thread = time.perf_counter, time.thread_time
    wall, cpu = clock(), time.process_time()
    for i in range(steps):
        k = first + i
        q = plant.GetPositions(plant_context)
        if encoder is not None:
            q = encoder.measure(q, k)
        c, w = thread(), clock()
        torque = loop.step(k * tc, q)
        walls[i], cpus[i] = clock() - w, thread() - c
        actuation.FixValue(context, torque)
        simulator.AdvanceTo((k + 1) * tc)
    wall, cpu = clock() - wall, time.process_time() - cpu
    if not timed:
        return {}
    return {"step_us": 1e6 * float(cpus.mean()), "step_us_median": 1e6 * float(np.median(cpus)),
            "step_wall_us_mean": 1e6 * float(walls.mean()), "step_wall_us_median": 1e6 * float(np.median(walls)),
            "step_wall_us_p99": 1e6 * float(np.quantile(walls, 0.99)), "step_wall_us_max": 1e6 * float(walls.max()),
            "loop_and_plant_us": 1e6 * cpu / steps, "loop_and_plant_wall_us": 1e6 * wall / steps,
            "real_time_factor": steps * tc / cpu, "steps": steps}


def _controller_loop(config: IiwaTrackingConfig, duration_s: float) -> dict[str, float]:
    setup = _loop_setup(config)
    loop = setup[0]
    loop.reset(setup[3].GetPositions(setup[4]))
    warm = round(_WARM_UP_S / config.period_s)
    _run_loop(setup, warm, 0, timed=False)
    result = _run_loop(setup, round(duration_s / config.period_s), warm, timed=True)
    return {**result, "gp_samples": loop.controller.gp(loop.context).n_samples}


# ------------------------------------------------------------------------------------------------------- profile
def _system_modules(config: IiwaTrackingConfig) -> dict[str, str]:
    """Source file → group for the systems of the learned controller, the GP and ControllerLoop.

    A system's group holds the modules of its class and of the ``fl_drake`` base classes no other system shares;
    every other ``fl_drake`` module (helpers: formulas, step indices, validation, ...) is charged to its callers.
    """
    controller = build_iiwa_controller(config)
    users: dict[str, set[str]] = defaultdict(set)
    for name, system in controller.systems.items():
        for cls in type(system).__mro__:
            module = sys.modules.get(cls.__module__)
            path = getattr(module, "__file__", None)
            if path and Path(path).resolve().is_relative_to(_ROOT):
                users[str(Path(path).resolve())].add(f"system: {name} ({type(system).__name__})")
    out = {path: next(iter(names)) for path, names in users.items() if len(names) == 1}
    for path in (_ROOT / "learning").rglob("*.py"):
        out[str(path.resolve())] = "GP (fl_drake.learning)"
    out[str(Path(sys.modules[ControllerLoop.__module__].__file__).resolve())] = "ControllerLoop (Python)"
    out[str(Path(__file__).resolve())] = "benchmark driver"
    return out


def _owner(filename: str, systems: dict[str, str]) -> str | None:
    """The group of a Python function's file; None for code charged to its callers (helpers, libraries, bindings)."""
    if filename == "~" or not filename.endswith(".py"):
        return None
    return systems.get(str(Path(filename).resolve()))


def _short(name: str) -> str:
    """``AdvanceTo`` of ``<built-in method pydrake.systems.analysis.AdvanceTo>`` or ``<method 'copy' of ...>``."""
    if name.count("'") >= 2:
        return name.split("'")[1]
    return name.strip("<>").split(" ")[-1].split(".")[-1]


_ENTRY_POINTS = ("ControllerLoop (Python)", "benchmark driver")
"""Callers whose direct pydrake / numpy calls are shown one by one (``<caller>: <call>``), not charged to them."""


def _grouped(stats: pstats.Stats, systems: dict[str, str]) -> dict[str, float]:
    """Exclusive time per group: a function's own group, or shared among its callers' by the time it spent for each.

    A built-in called straight from an entry point (``Simulator.AdvanceTo``, ``Eval``, ``FixValue``) is its own row.
    """
    memo: dict[tuple, dict[str, float]] = {}

    def shares(func: tuple, seen: frozenset) -> dict[str, float]:
        if func in memo:
            return memo[func]
        filename, _line, name = func
        group = _owner(filename, systems)
        if group is not None:
            return {group: 1.0}
        callers = stats.stats[func][4]
        total = sum(c[2] for c in callers.values())
        if func in seen or not callers or total <= 0.0:
            return {"Python, numpy and pydrake glue (no fl_drake caller)": 1.0}
        out: dict[str, float] = defaultdict(float)
        for caller, c in callers.items():
            caller_group = _owner(caller[0], systems)
            if filename == "~" and caller_group in _ENTRY_POINTS:
                out[f"{caller_group}: {_short(name)}"] += c[2] / total
                continue
            for group, share in shares(caller, seen | {func}).items():
                out[group] += share * c[2] / total
        memo[func] = dict(out)
        return memo[func]

    times: dict[str, float] = defaultdict(float)
    for func, (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        for group, share in shares(func, frozenset()).items():
            times[group] += share * tottime
    return times


def _scaled(times: dict[str, float], us_per_period: float, names: dict[str, str]) -> dict[str, float]:
    """Times renamed by ``names`` (to "" drops), scaled to sum to ``us_per_period``, largest first."""
    times = {names.get(k, k): t for k, t in times.items() if names.get(k, k)}  # "" drops a row (profiler calls)
    total = sum(times.values())
    scaled = {k: us_per_period * t / total for k, t in sorted(times.items(), key=lambda x: -x[1])}
    out = {k: t for k, t in scaled.items() if t >= _SMALL_US}
    rest = sum(t for t in scaled.values() if t < _SMALL_US)
    if rest >= 0.05:
        out[f"the rest (each < {_SMALL_US:g} µs)"] = rest
    return out


def _profiled(run: Callable[[], None], systems: dict[str, str]) -> dict[str, float]:
    profile = cProfile.Profile()
    profile.enable()
    run()
    profile.disable()
    return _grouped(pstats.Stats(profile), systems)


def _profile_diagram(config: IiwaTrackingConfig, systems: dict[str, str], us_per_period: float) -> dict[str, float]:
    _, simulator = _tracking_simulator(config)
    times = _profiled(lambda: simulator.AdvanceTo(config.duration_s), systems)
    return _scaled(times, us_per_period, {"benchmark driver: AdvanceTo": _DRAKE, "benchmark driver": "",
                                          "benchmark driver: disable": ""})


def _profile_loop(config: IiwaTrackingConfig, duration_s: float, systems: dict[str, str],
                  us_per_step: float) -> dict[str, float]:
    setup = _loop_setup(config)
    setup[0].reset(setup[3].GetPositions(setup[4]))
    warm = round(_WARM_UP_S / config.period_s)
    _run_loop(setup, warm, 0, timed=False)
    times = _profiled(lambda: _run_loop(setup, round(duration_s / config.period_s), warm, timed=False), systems)
    return _scaled(times, us_per_step, {
        "benchmark driver: AdvanceTo": "Drake: the plant's Simulator.AdvanceTo (plant step)",
        "ControllerLoop (Python): AdvanceTo": "Drake: the controller's Simulator.AdvanceTo (events, C++ blocks)",
        "benchmark driver": "benchmark driver (encoder, per-step timing)", "benchmark driver: disable": ""})


# ---------------------------------------------------------------------------------------------------------- main
def _median(rounds: list[dict], name: str) -> dict[str, float]:
    return {key: float(np.median([r[name][key] for r in rounds])) for key in rounds[0][name]}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the tables and write the JSON report; return 0.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0,
                        help="simulated seconds per run, after a 0.5 s warm-up (5)")
    parser.add_argument("--loop-duration", type=float, default=None,
                        help="simulated seconds per ControllerLoop run (default: --duration)")
    parser.add_argument("--repeats", type=int, default=5, help="alternating rounds of every loop (5)")
    parser.add_argument("--encoder-bits", type=int, default=None, help="stated encoder resolution (ideal)")
    parser.add_argument("--no-profile", action="store_true", help="skip the per-system profiles")
    add_out_argument(parser, "bench_tracking.json")
    args = parser.parse_args(argv)
    duration = _WARM_UP_S + args.duration
    loop_duration = args.duration if args.loop_duration is None else args.loop_duration
    config = IiwaTrackingConfig(duration_s=duration, sensing=SensingConfig(encoder_bits=args.encoder_bits))
    runs: dict[str, Callable[[], dict]] = {
        "learned": lambda: _tracking(config), _PEER: lambda: _peer(config),
        "nominal": lambda: _tracking(replace(config, controller="nominal")),
        "oracle": lambda: _tracking(replace(config, controller="oracle")),
        "controller_loop": lambda: _controller_loop(config, loop_duration)}
    rounds = []
    for i in range(max(1, args.repeats)):
        rounds.append({name: run() for name, run in runs.items()})
        print(f"round {i + 1}: learned / peer (CPU) "
              f"{rounds[-1]['learned']['cpu_real_time_factor'] / rounds[-1][_PEER]['cpu_real_time_factor']:.3f}, "
              f"loop.step {rounds[-1]['controller_loop']['step_us']:.0f} µs (CPU)", file=sys.stderr)
    medians = {name: _median(rounds, name) for name in runs}

    def ratio(key: str) -> float:
        return float(np.median([r["learned"][key] / r[_PEER][key] for r in rounds]))

    loop = medians["controller_loop"]
    systems, loop_systems = {}, {}
    if not args.no_profile:
        modules = _system_modules(config)
        systems = _profile_diagram(config, modules, medians["learned"]["us_per_period"])
        loop_systems = _profile_loop(config, loop_duration, modules, loop["loop_and_plant_us"])
    report = {
        "loops": {key: {"name": name, "real_time_factor": medians[key]["cpu_real_time_factor"],
                        "us_per_period": medians[key]["us_per_period"]} for key, name in _LOOPS.items()},
        "peer": _PEER,
        "learned_over_peer": ratio("cpu_real_time_factor"),
        "learned_over_peer_target": _RATIO_TARGET, "learned_over_peer_goal": _RATIO_GOAL,
        "learned_over_peer_wall": ratio("real_time_factor"),
        "learned_over_peer_best_blocks": ratio("best_block_real_time_factor"),
        "controller_loop": {key: loop[key] for key in ("step_us", "step_us_median", "step_wall_us_median",
                                                        "step_wall_us_p99", "loop_and_plant_us", "real_time_factor")}
        | {"step_target_us": _STEP_TARGET_US, "duration_s": loop_duration},
        "systems": systems, "controller_loop_systems": loop_systems,
        "real_time_factor_basis": "CPU time of this process over the run (wall and best block: runs[...]); "
                                  "loop.step: CPU time of the thread around each call (wall: step_wall_*)",
        "duration_s": args.duration, "warm_up_s": _WARM_UP_S, "encoder_bits": args.encoder_bits,
        "repeats": len(rounds), "runs": medians, "rounds": rounds,
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count(), "load_average": os.getloadavg(), "shared": True},
    }
    print(f"iiwa 7, 1 kHz discrete plant, {args.duration:g} s simulated per run (after {_WARM_UP_S} s warm-up), "
          f"encoder {'ideal' if args.encoder_bits is None else f'{args.encoder_bits} bit'}; medians of "
          f"{len(rounds)} alternating rounds\n")
    print(tracking_speed_table(report))
    print(f"\nlearned / peer real-time factor, median of the rounds: CPU {report['learned_over_peer']:.3f}, "
          f"wall {report['learned_over_peer_wall']:.3f}, best blocks {report['learned_over_peer_best_blocks']:.3f}"
          f"; ControllerLoop step: CPU mean {loop['step_us']:.0f} µs, wall median {loop['step_wall_us_median']:.0f} "
          f"µs, wall p99 {loop['step_wall_us_p99']:.0f} µs\n")
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
