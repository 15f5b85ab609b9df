"""Benchmark: sliding-window GP update and prediction cost, fl_drake vs scikit-learn; batched mean gradients.

Steady state (dataset full and sliding), 21 inputs, 7 outputs, n in {100, 200, 500, 1000}. For each n:
microseconds per ``add`` (including the amortised refactorisation every ``refactor_every = 1000`` updates, the
default; the slide alone is also shown), per ``predict`` (mean only, and mean + std) of one point, per step of add +
predict (target 150 us at n = 500; wall clock, and process CPU time, which other processes on the machine disturb
less) and of the learner's hot path ``add_and_predict(x, y, query, validate=False)`` (one kernel product for both); the
peer is scikit-learn's ``GaussianProcessRegressor`` refitted (``optimizer=None``) on the window and queried at every
step. Each figure is the median over 5 blocks of the mean time per call (the best block is kept in the JSON).

Batched gradients: the swing-up planner's case (d = 5, p = 1, n = 300, m = 100 points per call):
``mean_gradient`` on ``(m, d)``, ``predict_with_gradient``, ``predict`` + ``mean_gradient``, and the same with a
Python loop over the points (reference).

Usage::

    python benchmarks/bench_gp.py [--quick] [--sizes 200 500] [--no-system] [--out benchmarks/results/bench_gp.json]
"""

from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel  # noqa: E402

D, P = 21, 7
NOISE = 1e-4
LENGTHSCALE = 3.0
TARGETS_US = {500: 150.0}  # add + predict
BLOCKS = 5


def _blocks(fn, reps: int) -> tuple[list[float], list[float]]:
    """Mean wall and process-CPU time per call in microseconds, for each of ``BLOCKS`` blocks of ``reps`` calls."""
    wall, cpu = [], []
    for _ in range(BLOCKS):
        t0, c0 = time.perf_counter(), time.process_time()
        for i in range(reps):
            fn(i)
        wall.append((time.perf_counter() - t0) / reps * 1e6)
        cpu.append((time.process_time() - c0) / reps * 1e6)
    return wall, cpu


def _time_per_call(fn, reps: int) -> float:
    """Median over the blocks of the mean wall time per call, in microseconds."""
    return float(np.median(_blocks(fn, reps)[0]))


def _filled_gp(n: int, rng: np.random.Generator, extra: int, refactor_every: int = 1000):
    gp = OnlineGaussianProcess(
        D, P, SquaredExponentialKernel((LENGTHSCALE,) * D),
        GPConfig(capacity=n, noise_variance=NOISE, refactor_every=refactor_every),
    )
    X = rng.normal(size=(n + extra, D))
    Y = np.sin(X[:, :P]) + 0.1 * X[:, P : 2 * P]
    for i in range(n):
        gp.add(X[i], Y[i])
    return gp, X, Y


def _adder(gp: OnlineGaussianProcess, X: np.ndarray, Y: np.ndarray, start: int):
    offset = [start]

    def add(i):
        gp.add(X[offset[0]], Y[offset[0]])
        offset[0] += 1

    return add


def bench_fl_drake(n: int, reps: int, rng: np.random.Generator) -> dict:
    gp, X, Y = _filled_gp(n, rng, 2 * BLOCKS * reps + 10)
    Xq = rng.normal(size=(reps, D))
    add = _adder(gp, X, Y, n)
    add_us = _time_per_call(add, reps)  # each block holds reps / refactor_every refactorisations

    def step(i):
        add(i)
        gp.predict(Xq[i])

    step_wall, step_cpu = _blocks(step, reps)
    offset = [n + 2 * BLOCKS * reps]
    X2 = rng.normal(size=(BLOCKS * reps + 10, D))
    Y2 = np.sin(X2[:, :P]) + 0.1 * X2[:, P: 2 * P]

    def fused(i):
        j = offset[0] - n - 2 * BLOCKS * reps
        gp.add_and_predict(X2[j], Y2[j], Xq[i], validate=False)
        offset[0] += 1

    fused_wall, _ = _blocks(fused, reps)
    slide_gp, Xs, Ys = _filled_gp(n, rng, BLOCKS * reps + 10, refactor_every=10**9)
    slide_us = _time_per_call(_adder(slide_gp, Xs, Ys, n), reps)
    predict_us = _time_per_call(lambda i: gp.predict(Xq[i]), reps)
    predict_std_us = _time_per_call(lambda i: gp.predict(Xq[i], return_std=True), reps)
    refactor_us = _time_per_call(lambda i: gp.refactor(), 3)  # reference: what refactor_every amortises
    return {
        "add_us": add_us,
        "slide_only_us": slide_us,
        "predict_us": predict_us,
        "predict_std_us": predict_std_us,
        "add_predict_us": float(np.median(step_wall)),
        "add_predict_cpu_us": float(np.median(step_cpu)),
        "add_predict_best_block_us": min(step_wall),
        "add_and_predict_fast_us": float(np.median(fused_wall)),
        "full_refactor_us": refactor_us,
        "reps": reps,
        "refactor_every": gp.config.refactor_every,
        "gp": gp,
    }


def bench_batched_gradient(rng: np.random.Generator, reps: int, d: int = 5, n: int = 300, m: int = 100) -> dict:
    """Swing-up planner case: single-output GP, ``m`` query points per call."""
    gp = OnlineGaussianProcess(d, 1, SquaredExponentialKernel((1.0, 1.0, 2.0, 2.0, 5.0)), GPConfig(capacity=n))
    X = rng.normal(size=(n, d))
    gp.add_batch(X, np.sin(X[:, :1]) * X[:, 1:2])
    Q = rng.normal(size=(m, d))
    loop_reps = max(3, reps // 10)
    return {
        "d": d, "p": 1, "n": n, "m": m,
        "mean_gradient_us": _time_per_call(lambda i: gp.mean_gradient(Q), reps),
        "predict_with_gradient_us": _time_per_call(lambda i: gp.predict_with_gradient(Q), reps),
        "predict_plus_mean_gradient_us": _time_per_call(lambda i: (gp.predict(Q), gp.mean_gradient(Q)), reps),
        "loop_mean_gradient_us": _time_per_call(lambda i: [gp.mean_gradient(q) for q in Q], loop_reps),
        "loop_predict_and_gradient_us": _time_per_call(
            lambda i: [(gp.predict(q), gp.mean_gradient(q)) for q in Q], loop_reps
        ),
    }


def bench_sklearn(n: int, reps: int, rng: np.random.Generator, gp_ours: OnlineGaussianProcess) -> dict | None:
    try:
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel
    except ImportError:  # pragma: no cover
        return None
    kernel = ConstantKernel(1.0, "fixed") * RBF(np.full(D, LENGTHSCALE), "fixed")
    Xw, Yw = gp_ours.X.copy(), gp_ours.Y.copy()
    Xnew = rng.normal(size=(reps, D))
    Ynew = np.sin(Xnew[:, :P]) + 0.1 * Xnew[:, P : 2 * P]
    Xq = rng.normal(size=(reps, D))
    reg = GaussianProcessRegressor(kernel, alpha=NOISE + gp_ours.config.jitter, optimizer=None)

    def step(i):
        Xw[:-1], Yw[:-1] = Xw[1:], Yw[1:]  # slide the window
        Xw[-1], Yw[-1] = Xnew[i], Ynew[i]
        reg.fit(Xw, Yw)
        reg.predict(Xq[i : i + 1])

    reg.fit(Xw, Yw)
    agreement = float(np.abs(reg.predict(Xq[:5]) - gp_ours.predict(Xq[:5])).max())
    step_us = _time_per_call(step, reps)
    return {"refit_predict_us": step_us, "reps": reps, "max_abs_mean_diff_vs_fl_drake": agreement}


def bench_system(n: int, steps: int, rng: np.random.Generator) -> dict:
    """Per-step wall time of a Simulator running GaussianProcessResidualLearner (1 kHz, window full).

    The learner's ``training_pair`` ``[X, Y, valid = 1]`` is a Multiplexer of two Sines and a constant, its
    ``query`` the same X Sine; ``learn=False`` measures the prediction alone (the dataset does not slide).
    """
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, Multiplexer, Sine

    from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner

    gp = OnlineGaussianProcess(
        D, P, SquaredExponentialKernel((LENGTHSCALE,) * D), GPConfig(capacity=n, noise_variance=NOISE)
    )
    X = rng.normal(size=(n, D))
    gp.add_batch(X, np.sin(X[:, :P]))
    timings = {}
    for learn in (True, False):
        builder = DiagramBuilder()
        learner = builder.AddSystem(GaussianProcessResidualLearner(gp, period_s=1e-3, learn=learn))
        sine_x = builder.AddSystem(Sine(np.ones(D), 1.0 + np.arange(D), np.zeros(D)))
        sine_y = builder.AddSystem(Sine(np.ones(P), 2.0 + np.arange(P), np.zeros(P)))
        valid = builder.AddSystem(ConstantVectorSource([1.0]))
        pair = builder.AddSystem(Multiplexer([D, P, 1]))  # [X, Y, valid]
        builder.Connect(sine_x.get_output_port(0), pair.get_input_port(0))
        builder.Connect(sine_y.get_output_port(0), pair.get_input_port(1))
        builder.Connect(valid.get_output_port(), pair.get_input_port(2))
        builder.Connect(pair.get_output_port(0), learner.get_training_pair_input_port())
        builder.Connect(sine_x.get_output_port(0), learner.get_query_input_port())
        sim = Simulator(builder.Build())
        sim.Initialize()
        sim.AdvanceTo(0.01)
        t0 = time.perf_counter()
        sim.AdvanceTo(0.01 + steps * 1e-3)
        timings["learn_step_us" if learn else "predict_only_step_us"] = (time.perf_counter() - t0) / steps * 1e6
    return {"steps": steps, **timings}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (about 10 s)")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results" / "bench_gp.json")
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 200, 500, 1000])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-system", action="store_true", help="skip the Drake Simulator per-step measurement")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    rows = []
    gradient = bench_batched_gradient(rng, 50 if args.quick else 500)
    for n in args.sizes:
        reps = (400 if n <= 200 else 200) if args.quick else (2000 if n <= 200 else 1000 if n <= 500 else 400)
        ours = bench_fl_drake(n, reps, rng)
        sk_reps = max(3, (5 if args.quick else 30) * 200 // n)
        peer = bench_sklearn(n, sk_reps, rng, ours.pop("gp"))
        system = None if args.no_system else bench_system(n, 300 if args.quick else 1000, rng)
        rows.append(
            {
                "n": n,  # the flat keys of fl_drake.reporting.benchmarks.gp_table, then the details
                "add_us": ours["add_us"],
                "predict_us": ours["predict_us"],
                "add_predict_us": ours["add_predict_us"],
                "target_us": TARGETS_US.get(n),
                "sklearn_us": None if peer is None else peer["refit_predict_us"],
                "fl_drake": ours,
                "sklearn": peer,
                "drake_system": system,
                "target_add_predict_us": TARGETS_US.get(n),
            }
        )

    print(f"\nSliding-window GP, d={D}, p={P}, OPENBLAS_NUM_THREADS=1, {'quick' if args.quick else 'full'} run\n")
    print(
        "| n | add [us] | slide only [us] | predict [us] | predict+std [us] | add+predict [us] | add+predict CPU [us] "
        "| add_and_predict, fast [us] | target [us] | full refactor [us] | sklearn refit+predict [us] | speed-up "
        "| Simulator step, learn / predict-only [us] |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        o, s, tgt = r["fl_drake"], r["sklearn"], r["target_add_predict_us"]
        tgt_txt = "-" if tgt is None else f"{tgt:.0f} ({'ok' if o['add_predict_us'] <= tgt else 'MISSED'})"
        sk = s["refit_predict_us"] if s else float("nan")
        sy = r["drake_system"]
        sys_txt = "-" if sy is None else f"{sy['learn_step_us']:.0f} / {sy['predict_only_step_us']:.0f}"
        print(
            f"| {r['n']} | {o['add_us']:.1f} | {o['slide_only_us']:.1f} | {o['predict_us']:.1f} | "
            f"{o['predict_std_us']:.1f} | {o['add_predict_us']:.1f} | {o['add_predict_cpu_us']:.1f} | "
            f"{o['add_and_predict_fast_us']:.1f} | {tgt_txt} | {o['full_refactor_us']:.0f} | {sk:.0f} | "
            f"{sk / o['add_predict_us']:.0f}x | {sys_txt} |"
        )
    print("\nadd+predict: one add (window full, sliding) then one predict per step, wall clock (CPU: process time, "
          f"insensitive to other processes; load average {os.getloadavg()[0]:.2f})")
    g = gradient
    print(f"\nBatched mean gradient, d={g['d']}, p={g['p']}, n={g['n']}, m={g['m']} points per call [us per call]\n")
    print("| mean_gradient (m, d) | predict_with_gradient | predict + mean_gradient | loop: mean_gradient "
          "| loop: predict + mean_gradient |")
    print("|---:|---:|---:|---:|---:|")
    print(f"| {g['mean_gradient_us']:.0f} | {g['predict_with_gradient_us']:.0f} | "
          f"{g['predict_plus_mean_gradient_us']:.0f} | {g['loop_mean_gradient_us']:.0f} | "
          f"{g['loop_predict_and_gradient_us']:.0f} |")
    result = {
        "benchmark": "bench_gp",
        "input_dim": D,
        "output_dim": P,
        "noise_variance": NOISE,
        "quick": args.quick,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg(),
        "rows": rows,
        "batched_gradient": gradient,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
