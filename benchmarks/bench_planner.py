"""Benchmark of the swing-up planner: planner time, cost and the torque along the executed plan, per robot and seed.

For every robot (the default Pendubot, 3.5 N·m, and the DFKI C.0, 6 N·m) and seed, as the experiment does: the
nominal model is the true one with inertial parameters perturbed by ``--mismatch`` (``distribution="signs"``), the
decision input is q̈_a and T ≤ 8 s. Three planner calls per seed:

* ``cold``: nominal model, no previous plan (cold multi-start);
* ``cold+gp``: nominal + ε_u + ε_a, cold;
* ``warm+gp``: nominal + ε_u + ε_a, warm-started from the ``cold`` plan (the re-plan after a trial).

The GPs are fitted (as the experiment's offline fits: 5 inputs, bounded marginal-likelihood fit) on a fabricated
trial dataset: 150 points along the ``cold`` plan's trajectory, perturbed (σ = 0.1 rad, 0.5 rad/s, 2 rad/s²), with
the true-minus-nominal passive acceleration (ε_u) and collocated torque (ε_a) as targets. Every plan's torque
M̄(x(t))u(t) + n̄ + ε_a is sampled every 1 ms along the cubic-Hermite / first-order-hold trajectory
(column "max τ / bound": over the planned bound (1 − margin)·limit). Wall and CPU time of each planner call are
reported (the machine is shared: CPU time is the steadier figure).

Prints a table and writes JSON (``--out``, default ``benchmarks/results/bench_planner.json``)::

    python benchmarks/bench_planner.py [--seeds 10] [--robots default dfki_c0] [--costs effort]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel  # noqa: E402
from fl_drake.models import PendubotParameters, add_pendubot  # noqa: E402
from fl_drake.perturbation import perturb_inertial_parameters  # noqa: E402
from fl_drake.planning import (  # noqa: E402
    PendubotDynamics,
    PlanningError,
    SwingUpConfig,
    SwingUpPlanner,
    pendubot_parameters_from_plant,
    sampled_plan_torque,
)
from fl_drake.reporting.benchmarks import planner_table  # noqa: E402

ROBOTS = {"default": PendubotParameters, "dfki_c0": PendubotParameters.dfki_c0}


def nominal_parameters(true: PendubotParameters, mismatch: float, seed: int) -> PendubotParameters:
    """The experiment's nominal model: ``true`` with its inertial parameters perturbed by ±mismatch (signs)."""
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, true)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, mismatch, seed, distribution="signs")
    return pendubot_parameters_from_plant(plant, context, true)


def _fit(X: np.ndarray, Y: np.ndarray, seed: int) -> OnlineGaussianProcess:
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5, 1.0),
                               GPConfig(capacity=300, noise_variance=1e-2),
                               input_scale=np.array([1.0, 1.0, 5.0, 5.0, 20.0]),
                               output_scale=np.array([max(float(np.std(Y)), 1e-3)]))
    gp.fit_hyperparameters(X, Y, lengthscale_bounds=(0.3, 2.0), signal_variance_bounds=(1e-3, 4.0),
                           noise_variance_bounds=(1e-4, 1.0), seed=seed)
    return gp


def fabricated_residuals(true: PendubotParameters, nominal: PendubotParameters, plan, seed: int,
                         num_points: int = 150) -> tuple[OnlineGaussianProcess, OnlineGaussianProcess]:
    """ε_u and ε_a GPs fitted on true-minus-nominal residuals at perturbed points along ``plan``."""
    rng = np.random.default_rng(seed)
    times = np.linspace(0.0, plan.duration, num_points)
    states, u = plan.sample(times)
    states = states + rng.normal(size=states.shape) * np.array([0.1, 0.1, 0.5, 0.5])
    u = u + 2.0 * rng.normal(size=u.shape)
    x = states.T
    true_dyn, nominal_dyn = PendubotDynamics(true), PendubotDynamics(nominal)
    y_u = true_dyn.passive_acceleration_prediction(x, u) - nominal_dyn.passive_acceleration_prediction(x, u)
    m_t, n_t = true_dyn.reduced_actuated_terms(x)
    m_n, n_n = nominal_dyn.reduced_actuated_terms(x)
    y_a = (m_t - m_n) * u + (n_t - n_n)
    X = np.column_stack([states, u])
    return _fit(X, y_u[:, None], seed), _fit(X, y_a[:, None], seed)


def _row(robot: str, seed: int, mode: str, planner: SwingUpPlanner, plan, elapsed: tuple[float, float],
         error: str | None):
    row = {"robot": robot, "seed": seed, "mode": mode, "cost_kind": str(planner.config.cost),
           "success": plan is not None, "planner_time_s": elapsed[0], "planner_cpu_s": elapsed[1], "error": error}
    if plan is not None:
        _, tau = sampled_plan_torque(planner.dynamics, plan, 1e-3)
        row.update(cost=plan.cost, duration_s=plan.duration, attempts=len(plan.attempts),
                   max_torque_ratio=float(np.abs(tau).max() / planner.planned_torque_limit))
    return row


def _timed(planner: SwingUpPlanner, previous=None):
    """(plan or None, (wall time, CPU time of this process) [s], error message or None)."""
    start, cpu = time.perf_counter(), time.process_time()
    try:
        plan, error = planner.plan(previous), None
    except PlanningError as exc:
        plan, error = None, str(exc)[:300]
    return plan, (time.perf_counter() - start, time.process_time() - cpu), error


def run_benchmark(robots: list[str], seeds: list[int], mismatch: float, costs: list[str]) -> dict[str, object]:
    """Plan cold, cold with GPs and warm with GPs for every robot, seed and cost; return the JSON-ready report."""
    rows = []
    for robot in robots:
        true = ROBOTS[robot]()
        for seed in seeds:
            nominal = nominal_parameters(true, mismatch, seed)
            for cost in costs:
                config = SwingUpConfig(input_kind="acceleration", max_duration=8.0, seed=seed, cost=cost)
                planner = SwingUpPlanner(PendubotDynamics(nominal), config)
                cold, elapsed, error = _timed(planner)
                rows.append(_row(robot, seed, "cold", planner, cold, elapsed, error))
                if cold is None:
                    continue
                eps_u, eps_a = fabricated_residuals(true, nominal, cold, seed)
                gp_planner = SwingUpPlanner(PendubotDynamics(nominal, eps_u, eps_a), replace(config))
                plan, elapsed, error = _timed(gp_planner)
                rows.append(_row(robot, seed, "cold+gp", gp_planner, plan, elapsed, error))
                plan, elapsed, error = _timed(gp_planner, cold)
                rows.append(_row(robot, seed, "warm+gp", gp_planner, plan, elapsed, error))
                last = rows[-3:]
                print("  ".join(f"{r['robot']} s{r['seed']} {r['mode']}: {r['planner_time_s']:.2f} s "
                                f"(cpu {r['planner_cpu_s']:.2f} s)"
                                for r in last), file=sys.stderr, flush=True)
    summary = {}
    for robot, cost, mode in ((r, c, m) for r in robots for c in costs for m in ("cold", "cold+gp", "warm+gp")):
        group = [r for r in rows if (r["robot"], r["cost_kind"], r["mode"]) == (robot, cost, mode)]
        times, cpu = [r["planner_time_s"] for r in group], [r["planner_cpu_s"] for r in group]
        ok = [r for r in group if r["success"]]
        if times:
            summary[f"{robot}/{cost}/{mode}"] = {
                "median_s": float(np.median(times)), "max_s": float(np.max(times)),
                "median_cpu_s": float(np.median(cpu)), "max_cpu_s": float(np.max(cpu)),
                "successes": len(ok), "runs": len(times),
                "max_torque_ratio": max((r["max_torque_ratio"] for r in ok), default=float("nan"))}
    return {"mismatch": mismatch, "seeds": seeds, "robots": robots, "costs": costs, "rows": rows, "summary": summary}


def _table(report: dict[str, object]) -> str:
    lines = ["| robot | seed | cost | mode | success | cost value | T [s] | planner wall [s] | planner CPU [s] | "
             "max τ / bound |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        head = f"| {r['robot']} | {r['seed']} | {r['cost_kind']} | {r['mode']} |"
        times = f"{r['planner_time_s']:.2f} | {r['planner_cpu_s']:.2f} |"
        if r["success"]:
            ratio = r["max_torque_ratio"]
            lines.append(f"{head} yes | {r['cost']:.3f} | {r['duration_s']:.2f} | {times} {ratio:.3f} |")
        else:
            lines.append(f"{head} no | | | {times} |")
    lines += ["", planner_table(report)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="seeds 0 .. n-1")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--mismatch", type=float, default=0.3)
    parser.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    parser.add_argument("--costs", nargs="+", default=["effort"],
                        choices=["effort", "energy", "min_time", "leaderboard"])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "bench_planner.json")
    args = parser.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    start = time.perf_counter()
    report = run_benchmark(args.robots, seeds, args.mismatch, args.costs)
    report["wall_time_s"] = time.perf_counter() - start
    print(_table(report))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2))
    print(f"\nwrote {args.out} ({report['wall_time_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
