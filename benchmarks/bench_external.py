"""The Pendubot swing-up learned in a foreign loop, side by side with fl_drake's own simulation, over seeds.

The foreign loop is not Drake: a fixed-step RK4 (2 ms, the benchmark's) on DFKI's closed-form double-pendulum
equations (pivot inertias, q1 from hanging down, q2 relative) with the identified C.0 / 3.0 parameters and their
viscous damping (no Coulomb friction or rotor inertia, as the simulation board), the torque clipped at 6 N·m and held
over each step. It drives a :class:`~fl_drake.PendubotLearningSession` through
:class:`~fl_drake.interfaces.DfkiPendubotController` (``get_control_output_(x, t)`` once per step, the caller's float
clock) and hands each trial back in DFKI's ``Simulator.simulate`` layout. The same config (DFKI C.0, 30 % mismatch,
2 ms) also runs in :func:`~fl_drake.experiments.run_pendubot_swingup` (fl_drake's Drake simulation of each trial).
Two criteria per trial: the loop's ``success`` (:class:`~fl_drake.experiments.SuccessCriteria`: within 0.05 rad of
the goal at the plan's end T, then the tip above the line to the end) and the benchmark's ``benchmark_success`` (the
state at 10 s within (0.35, 0.35, 1, 1) of the goal). Prints one line per trial and a table; writes JSON (``--out``)::

    python benchmarks/bench_external.py [--seeds 10] [--first-seed 0] [--mismatch 0.3] [--max-iterations 5]
        [--damping 0.001] [--no-own]

Measured (seeds 0–9, 30 % mismatch, 5 trials at most, 2 ms; 2026-12-21, ``cd benchmarks && python
bench_external.py --out ../docs/results/bench_external.json``):

=================================  ======================  ======================
                                   foreign 2-ms RK4 loop   fl_drake's simulation
=================================  ======================  ======================
loop success (within 5 trials)     10/10, median trial 2   10/10, median trial 2
                                   (max 3)                 (max 3)
v2 of the successful trial         median 0.667, min 0.635 median 0.671, min 0.631
                                   (≥ 0.65 on 9/10)        (≥ 0.65 on 9/10)
benchmark success                  10/10, median trial 2   10/10, median trial 2
|q − q_goal| at T, successful      median 0.010 rad        median 0.007 rad
=================================  ======================  ======================

Two fixes made the 2-ms loop work (before them: loop success 2/10, the swing-up arriving ~0.076 rad off the goal at
T on every seed): the TVLQR compared the backward-difference velocity -- the velocity of t_k − Tc/2 -- with the
plan's velocity at t_k (:class:`~fl_drake.controller.TrajectoryStabilizer`'s ``velocity_lag_s``; with the exact
model the arrival error fell from 0.074 to 0.005 rad at 2 ms), and on a continuous plant ε_a paired each central
q̈ with one step's torque where it averages two (:class:`~fl_drake.residual.ActuatedPairingConfig`'s
``discrete_plant``; the foreign loop went from median trial 3, v2 min 0.44, to median 2, v2 min 0.63).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig  # noqa: E402
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup  # noqa: E402
from fl_drake.experiments.pendubot_session import PendubotLearningSession  # noqa: E402
from fl_drake.models import PendubotParameters  # noqa: E402

DT = 0.002
"""The foreign loop's step [s] (DFKI's benchmark)."""
C0 = {"m1": 0.64169, "m2": 0.56394, "l1": 0.2, "l2": 0.3, "r1": 0.2, "r2": 0.32127, "I1": 0.026711,
      "I2": 0.053878, "g": 9.81, "torque_limit": 6.0}
"""DFKI C.0 / 3.0 identified parameters (``benchmarks.md`` §2; I about the pivots)."""


def derivative(x: np.ndarray, tau: float, damping: float) -> np.ndarray:
    """ẋ of DFKI's double pendulum, M(q) q̈ + C(q, q̇) q̇ − τ_g(q) + b q̇ = (τ, 0).

    Parameters
    ----------
    x : numpy.ndarray
        (4,) state (q1, q2, q̇1, q̇2) [rad, rad/s].
    tau : float
        Shoulder torque [N·m].
    damping : float
        Viscous damping b of both joints [N·m·s/rad].
    """
    p = C0
    q1, q2, w1, w2 = x
    c2, s2 = np.cos(q2), np.sin(q2)
    h = p["m2"] * p["l1"] * p["r2"]
    M = np.array([[p["I1"] + p["I2"] + p["m2"] * p["l1"] ** 2 + 2 * h * c2, p["I2"] + h * c2],
                  [p["I2"] + h * c2, p["I2"]]])
    coriolis = np.array([-2 * h * s2 * w1 * w2 - h * s2 * w2**2, h * s2 * w1**2])
    gravity = np.array([-p["m1"] * p["g"] * p["r1"] * np.sin(q1)
                        - p["m2"] * p["g"] * (p["l1"] * np.sin(q1) + p["r2"] * np.sin(q1 + q2)),
                        -p["m2"] * p["g"] * p["r2"] * np.sin(q1 + q2)])
    qdd = np.linalg.solve(M, np.array([tau, 0.0]) - coriolis + gravity - damping * np.array([w1, w2]))
    return np.array([w1, w2, qdd[0], qdd[1]])


def foreign_trial(controller: object, duration_s: float, damping: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One trial from rest hanging down: (N + 1) times and states, N torques (DFKI's ``Simulator.simulate``).

    Parameters
    ----------
    controller : DfkiPendubotController
        The trial's controller (``init_`` is called first).
    duration_s : float
        [s].
    damping : float
        Joint damping of the robot [N·m·s/rad].
    """
    x, t = np.zeros(4), 0.0
    times, states, torques = [t], [x], []
    controller.init_()
    limit = C0["torque_limit"]
    for _ in range(int(round(duration_s / DT))):
        u = np.clip(controller.get_control_output_(x, t), -limit, limit)
        k1 = derivative(x, u[0], damping)
        k2 = derivative(x + 0.5 * DT * k1, u[0], damping)
        k3 = derivative(x + 0.5 * DT * k2, u[0], damping)
        k4 = derivative(x + DT * k3, u[0], damping)
        x = x + DT / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += DT
        times.append(t)
        states.append(x)
        torques.append(u)
        if np.abs(x[2:]).max() > 60.0:  # diverged
            break
    return np.array(times), np.array(states), np.array(torques)


def _summary(results: list, success: bool, wall: float) -> dict[str, object]:
    trials = [it for it in results if it.plan is not None]
    good = next((it for it in results if it.success), None)
    bench = next((it for it in results if it.benchmark_success), None)
    return {"success": success, "trials": len(trials), "trials_to_success": None if good is None else good.iteration,
            "score_v2": None if good is None or good.leaderboard is None else good.leaderboard.score,
            "trials_to_benchmark_success": None if bench is None else bench.iteration,
            "benchmark_success_score_v2": None if bench is None else bench.leaderboard.score,
            "final_state_error_at_T": [it.outcome.final_state_error.tolist() for it in trials],
            "scores_v2": [None if it.leaderboard is None else it.leaderboard.score for it in trials],
            "planning_error": next((it.planning_error for it in results if it.planning_error), None),
            "wall_time_s": wall}


def run_seed(seed: int, *, mismatch: float, max_iterations: int, damping: float, own: bool) -> dict[str, object]:
    """The foreign loop (and fl_drake's own simulation) of one seed.

    Parameters
    ----------
    seed : int
        Perturbation / planner seed.
    mismatch : float
        Relative error of the nominal inertial parameters.
    max_iterations : int
        Trials at most.
    damping : float
        The foreign robot's joint damping [N·m·s/rad].
    own : bool
        Also run :func:`run_pendubot_swingup` on the same config.
    """
    config = PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), mismatch=mismatch, seed=seed,
                                   period_s=DT, max_iterations=max_iterations)
    start = time.perf_counter()
    session = PendubotLearningSession(config, lambda p: print(f"seed {seed} foreign: {p.line()}", file=sys.stderr,
                                                              flush=True))
    while not session.done:
        session.finish_trial(*foreign_trial(session.controller(), session.trial_duration_s, damping))
    report = {"seed": seed, "foreign": _summary(session.history, session.success, time.perf_counter() - start)}
    if own:
        start = time.perf_counter()
        result = run_pendubot_swingup(config, progress=lambda p: print(f"seed {seed} own: {p.line()}",
                                                                       file=sys.stderr, flush=True))
        report["own"] = _summary(list(result.iterations), result.success, time.perf_counter() - start)
    return report


def _stats(runs: list[dict], key: str) -> dict[str, object]:
    done = [r[key] for r in runs if key in r]
    wins = [r for r in done if r["success"]]
    trials = [r["trials_to_success"] for r in wins]
    scores = [r["score_v2"] for r in wins if r["score_v2"] is not None]
    bench = [r for r in done if r["trials_to_benchmark_success"] is not None]
    bench_scores = [r["benchmark_success_score_v2"] for r in bench]
    return {"runs": len(done), "successes": len(wins), "within_5": sum(1 for n in trials if n <= 5),
            "benchmark_successes": len(bench),
            "trials_to_benchmark_success_median": float(np.median([r["trials_to_benchmark_success"] for r in bench]))
            if bench else None,
            "benchmark_success_score_v2_median": float(np.median(bench_scores)) if bench_scores else None,
            "benchmark_success_score_v2_min": float(np.min(bench_scores)) if bench_scores else None,
            "trials_median": float(np.median(trials)) if trials else None,
            "trials_max": int(max(trials)) if trials else None,
            "score_v2_median": float(np.median(scores)) if scores else None,
            "score_v2_min": float(np.min(scores)) if scores else None,
            "score_v2_at_least_0.65": sum(1 for s in scores if s >= 0.65)}


def table(report: dict[str, object]) -> str:
    """The per-seed table (Markdown) of a report.

    Parameters
    ----------
    report : dict
        What :func:`main` writes.
    """
    def cell(r: dict | None) -> str:
        if r is None:
            return "– | –"
        loop = f"{r['trials_to_success']} / {r['score_v2']:.3f}" if r["success"] else f"– ({r['trials']} trials)"
        k = r["trials_to_benchmark_success"]
        return loop + " | " + ("–" if k is None else f"{k} / {r['benchmark_success_score_v2']:.3f}")

    lines = ["| seed | foreign: success (trials / v2) | foreign: benchmark success (trials / v2) | "
             "own: success | own: benchmark success |", "|---|---|---|---|---|"]
    lines += [f"| {r['seed']} | {cell(r['foreign'])} | {cell(r.get('own'))} |" for r in report["runs"]]
    for key in ("foreign", "own"):
        s = report[key]
        if s["runs"]:
            lines.append(f"\n{key}: {s['successes']}/{s['runs']} successes, trials median {s['trials_median']} "
                         f"(max {s['trials_max']}), v2 median {s['score_v2_median']} (min {s['score_v2_min']}), "
                         f"{s['score_v2_at_least_0.65']} at v2 >= 0.65; benchmark success {s['benchmark_successes']}"
                         f"/{s['runs']}, trials median {s['trials_to_benchmark_success_median']}, v2 median "
                         f"{s['benchmark_success_score_v2_median']} (min {s['benchmark_success_score_v2_min']})")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point (see the module docstring).

    Parameters
    ----------
    argv : list[str], optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--mismatch", type=float, default=0.3)
    parser.add_argument("--max-iterations", type=int, default=5)
    parser.add_argument("--damping", type=float, default=0.001, help="the foreign robot's b [N·m·s/rad]")
    parser.add_argument("--no-own", action="store_true", help="skip fl_drake's own simulation")
    add_out_argument(parser, "bench_external.json")
    args = parser.parse_args(argv)
    runs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        runs.append(run_seed(seed, mismatch=args.mismatch, max_iterations=args.max_iterations, damping=args.damping,
                             own=not args.no_own))
        print(f"seed {seed}: {runs[-1]}", file=sys.stderr, flush=True)
    report = {"robot": "dfki_c0", "dt_s": DT, "mismatch": args.mismatch, "max_iterations": args.max_iterations,
              "damping": args.damping, "runs": runs, "foreign": _stats(runs, "foreign"), "own": _stats(runs, "own")}
    print(table(report))
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
