"""Benchmark: sliding-window GP update and prediction cost, fl_drake vs scikit-learn.

Steady state (dataset full and sliding), 21 inputs, 7 outputs, n in {100, 200, 500, 1000}. For each n:
microseconds per ``add``, per ``predict`` (mean only, and mean + std) of one point, and per add + predict; the peer is
scikit-learn's ``GaussianProcessRegressor`` refitted (``optimizer=None``) on the window and queried at every step.

Usage::

    python benchmarks/bench_gp.py [--quick] [--out benchmarks/results/bench_gp.json]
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
TARGETS_US = {200: 100.0, 500: 500.0}  # add + predict


def _time_per_call(fn, reps: int) -> float:
    """Median over 3 blocks of the mean wall time per call, in microseconds."""
    blocks = []
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(reps):
            fn(i)
        blocks.append((time.perf_counter() - t0) / reps * 1e6)
    return float(np.median(blocks))


def bench_fl_drake(n: int, reps: int, rng: np.random.Generator) -> dict:
    gp = OnlineGaussianProcess(
        D, P, SquaredExponentialKernel((LENGTHSCALE,) * D), GPConfig(capacity=n, noise_variance=NOISE)
    )
    m = n + 3 * reps + 10
    X = rng.normal(size=(m, D))
    Y = np.sin(X[:, :P]) + 0.1 * X[:, P : 2 * P]
    for i in range(n):
        gp.add(X[i], Y[i])
    offset = [n]

    def add(i):
        gp.add(X[offset[0]], Y[offset[0]])
        offset[0] += 1

    add_us = _time_per_call(add, reps)
    Xq = rng.normal(size=(reps, D))
    predict_us = _time_per_call(lambda i: gp.predict(Xq[i]), reps)
    predict_std_us = _time_per_call(lambda i: gp.predict(Xq[i], return_std=True), reps)
    refactor_us = _time_per_call(lambda i: gp._refactor(), 3)  # reference: what refactor_every amortises
    return {
        "add_us": add_us,
        "predict_us": predict_us,
        "predict_std_us": predict_std_us,
        "add_predict_us": add_us + predict_us,
        "full_refactor_us": refactor_us,
        "reps": reps,
        "refactor_every": gp.config.refactor_every,
        "gp": gp,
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
    """Per-step wall time of a Simulator running GaussianProcessResidualLearner (1 kHz, window full)."""
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, Sine

    from fl_drake.systems.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig

    gp = OnlineGaussianProcess(
        D, P, SquaredExponentialKernel((LENGTHSCALE,) * D), GPConfig(capacity=n, noise_variance=NOISE)
    )
    X = rng.normal(size=(n, D))
    gp.add_batch(X, np.sin(X[:, :P]))
    timings = {}
    for learn in (True, False):
        builder = DiagramBuilder()
        learner = builder.AddSystem(GaussianProcessResidualLearner(gp, ResidualLearnerConfig(1e-3, learn=learn)))
        sine_x = builder.AddSystem(Sine(np.ones(D), 1.0 + np.arange(D), np.zeros(D)))
        sine_y = builder.AddSystem(Sine(np.ones(P), 2.0 + np.arange(P), np.zeros(P)))
        valid = builder.AddSystem(ConstantVectorSource([1.0]))
        builder.Connect(sine_x.get_output_port(0), learner.get_training_input_input_port())
        builder.Connect(sine_x.get_output_port(0), learner.get_query_input_port())
        builder.Connect(sine_y.get_output_port(0), learner.get_training_target_input_port())
        builder.Connect(valid.get_output_port(), learner.get_training_valid_input_port())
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
    for n in args.sizes:
        reps = (300 if n <= 200 else 100) if args.quick else (3000 if n <= 200 else 1000 if n <= 500 else 300)
        ours = bench_fl_drake(n, reps, rng)
        sk_reps = max(3, (5 if args.quick else 30) * 200 // n)
        peer = bench_sklearn(n, sk_reps, rng, ours.pop("gp"))
        system = None if args.no_system else bench_system(n, 300 if args.quick else 1000, rng)
        rows.append(
            {
                "n": n,
                "fl_drake": ours,
                "sklearn": peer,
                "drake_system": system,
                "target_add_predict_us": TARGETS_US.get(n),
            }
        )

    print(f"\nSliding-window GP, d={D}, p={P}, OPENBLAS_NUM_THREADS=1, {'quick' if args.quick else 'full'} run\n")
    print(
        "| n | add [us] | predict [us] | predict+std [us] | add+predict [us] | target [us] | full refactor [us] "
        "| sklearn refit+predict [us] | speed-up | Simulator step, learn / predict-only [us] |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        o, s, tgt = r["fl_drake"], r["sklearn"], r["target_add_predict_us"]
        tgt_txt = "-" if tgt is None else f"{tgt:.0f} ({'ok' if o['add_predict_us'] <= tgt else 'MISSED'})"
        sk = s["refit_predict_us"] if s else float("nan")
        sy = r["drake_system"]
        sys_txt = "-" if sy is None else f"{sy['learn_step_us']:.0f} / {sy['predict_only_step_us']:.0f}"
        print(
            f"| {r['n']} | {o['add_us']:.1f} | {o['predict_us']:.1f} | {o['predict_std_us']:.1f} | "
            f"{o['add_predict_us']:.1f} | {tgt_txt} | {o['full_refactor_us']:.0f} | {sk:.0f} | "
            f"{sk / o['add_predict_us']:.0f}x | {sys_txt} |"
        )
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
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
