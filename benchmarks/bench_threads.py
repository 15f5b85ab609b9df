"""Benchmark: the README's learned iiwa loop used from Python without ``OPENBLAS_NUM_THREADS``, idle and busy machine.

Every run is a fresh interpreter (OpenBLAS reads the variable once, when it loads) that executes the README's own
Python example of the library-built diagram (the ``# README example`` block with ``build_tracking_diagram`` and
``Simulator.AdvanceTo``) for the learned controller only, for ``--duration`` simulated seconds, and times ``AdvanceTo``
(wall and process-CPU seconds per simulated second) and the whole example (build + run); the learned RMS errors it
computes are compared with those of the ``env1`` runs (bit-identical when BLAS ran one thread). Variants:

* ``env1`` -- ``OPENBLAS_NUM_THREADS=1``, what the CLI and the other benchmarks set;
* ``unset`` -- no thread variable (``OPENBLAS_NUM_THREADS``, ``GOTO_NUM_THREADS``, ``OMP_NUM_THREADS`` removed): the
  README as a user runs it in a script or a notebook;
* ``unset_region`` -- no variable, ``AdvanceTo`` inside :func:`fl_drake._blas.single_threaded_blas`: what an entry
  point of the library that limits BLAS once around the whole run gives;
* ``unset_per_tick`` -- no variable, the GP's per-sample methods (``add``, ``predict``, ``add_and_predict``) each
  wrapped in :func:`fl_drake._blas.limit_for`: what limiting BLAS inside the learner's tick would give (the limit
  changed and restored at every control period).

Each variant runs with ``--busy`` background processes (a Python busy loop each) sharing the machine: 0 and 1 by
default. The loops run in ``--repeats`` interleaved rounds; each figure is the median over the rounds, the slowdown is
relative to ``env1`` under the same load. The load average before each run is recorded: on a shared machine other
users' processes add to the stated background load.

**Per call** (once per background load, a fresh interpreter without thread variables; skip with ``--no-per-call``):
the microseconds per call of ``threadpool_limits`` as a context, a cached ``ThreadpoolController().limit``, the
library controllers' own get/set (set only where the count differs), :func:`fl_drake._blas.single_threaded_blas`
(outermost, nested, with BLAS already at one thread) and, for scale, one GP update of the README loop.

Usage: ``python benchmarks/bench_threads.py [--duration 2] [--repeats 3] [--busy 0 1] [--variants ...]
[--no-per-call] [--out docs/results/bench_threads.json]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
VARIANTS = {
    "env1": "OPENBLAS_NUM_THREADS=1",
    "unset": "no thread variable, the README as is",
    "unset_region": "no variable, AdvanceTo inside single_threaded_blas()",
    "unset_per_tick": "no variable, GP add/predict/add_and_predict each wrapped in limit_for",
}
CHILD_TIMEOUT_S = 900.0


# ---------------------------------------------------------------------------------------------------- child side
def readme_example() -> str:
    """The README's ``build_tracking_diagram`` example, learned controller only, ``AdvanceTo`` timed by ``_advance``.

    Raises ``RuntimeError`` if the block no longer has the one controller loop and the one ``AdvanceTo`` this
    rewrite expects (then this benchmark must follow the README).
    """
    blocks = [b for b in re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.DOTALL)
              if "# README example" in b and "build_tracking_diagram(" in b]
    if len(blocks) != 1:
        raise RuntimeError(f"expected one '# README example' block with build_tracking_diagram in {README}, found "
                           f"{len(blocks)}")
    code = blocks[0]
    code, n_loops = re.subn(r"for controller in \([^)]*\):", 'for controller in ("learned",):', code)
    code, n_runs = re.subn(r"simulator\.AdvanceTo\([^)]*\)", "_advance(simulator)", code)
    if n_loops != 1 or n_runs != 1:
        raise RuntimeError(f"README example: expected one controller loop and one AdvanceTo, found {n_loops} and "
                           f"{n_runs}")
    # the closing assert compares learned with nominal, which is not run here
    return "\n".join(line for line in code.splitlines() if not line.startswith("assert "))


def child(variant: str, duration_s: float) -> dict:
    """Run the example once in this (fresh) interpreter; the measurements as a dict."""
    import contextlib
    import io

    sys.path.insert(0, str(ROOT))
    t_import = time.perf_counter()
    import numpy as np
    import scipy.linalg  # noqa: F401  - load scipy's BLAS now, so that the thread counts below see both libraries
    from threadpoolctl import threadpool_info

    from fl_drake._blas import limit_for, single_threaded_blas

    blas = [{"library": lib["filepath"].rsplit("/", 1)[-1], "num_threads": lib["num_threads"]}
            for lib in threadpool_info() if lib["user_api"] == "blas"]
    if variant == "unset_per_tick":
        from fl_drake.learning import OnlineGaussianProcess

        for name in ("add", "predict", "add_and_predict"):
            setattr(OnlineGaussianProcess, name, limit_for(getattr(OnlineGaussianProcess, name)))
    region = single_threaded_blas() if variant == "unset_region" else contextlib.nullcontext()
    timing: dict[str, float] = {}

    def _advance(simulator) -> None:
        w0, c0 = time.perf_counter(), time.process_time()
        with region:
            simulator.AdvanceTo(duration_s)
        timing["advance_wall_s"] = time.perf_counter() - w0
        timing["advance_cpu_s"] = time.process_time() - c0

    code = compile(readme_example(), "README-example", "exec")
    namespace: dict[str, object] = {"_advance": _advance}
    import_s = time.perf_counter() - t_import
    w0 = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        exec(code, namespace)  # noqa: S102 - the point is to run the README's example
    example_wall = time.perf_counter() - w0
    rms = namespace["results"]["learned"]
    return {
        "variant": variant,
        "advance_wall_s": timing["advance_wall_s"],
        "advance_cpu_s": timing["advance_cpu_s"],
        "example_wall_s": example_wall,
        "import_s": import_s,
        "blas_at_start": blas,
        "learned_rms_rad": [float(x) for x in np.asarray(rms)],
    }


def per_call_costs() -> dict[str, float]:
    """Microseconds per call of each way to limit BLAS to one thread (median of 7 blocks), in this interpreter.

    Run without a thread variable, so that a limit has to change the counts (except where stated); the GP update of
    the README loop (window 200, 21 inputs, 7 outputs, one thread) is the reference the costs compare with.
    """
    import contextlib

    sys.path.insert(0, str(ROOT))
    import numpy as np
    import scipy.linalg  # noqa: F401  - both OpenBLAS libraries loaded, as in a simulation
    from threadpoolctl import ThreadpoolController, threadpool_limits

    from fl_drake._blas import limit_for, single_threaded_blas
    from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel

    def median_us(fn, reps: int) -> float:
        blocks = []
        for _ in range(7):
            t0 = time.perf_counter()
            for _ in range(reps):
                fn()
            blocks.append((time.perf_counter() - t0) / reps * 1e6)
        return statistics.median(blocks)

    controller = ThreadpoolController()
    libs = controller.select(user_api="blas").lib_controllers
    region = single_threaded_blas()

    def get_set_restore() -> None:
        counts = [lib.get_num_threads() for lib in libs]
        for lib, n in zip(libs, counts, strict=True):
            if n != 1:
                lib.set_num_threads(1)
        for lib, n in zip(libs, counts, strict=True):
            if n != 1:
                lib.set_num_threads(n)

    def threadpool_limits_region() -> None:
        with threadpool_limits(limits=1, user_api="blas"):
            pass

    def controller_region() -> None:
        with controller.limit(limits=1, user_api="blas"):
            pass

    def ours() -> None:
        with region:
            pass

    null = contextlib.nullcontext()

    def null_region() -> None:
        with null:
            pass

    costs = {
        "threadpool_limits(limits=1, user_api='blas') context": median_us(threadpool_limits_region, 200),
        "cached ThreadpoolController().limit(limits=1, user_api='blas') context": median_us(controller_region, 2000),
        "cached LibController get_num_threads, set_num_threads(1) where it differs, restore":
            median_us(get_set_restore, 5000),
        "fl_drake._blas.single_threaded_blas() outermost": median_us(ours, 2000),
        "fl_drake._blas.limit_for(fn) outermost": median_us(limit_for(lambda: None), 2000),
        "contextlib.nullcontext() (reference)": median_us(null_region, 100000),
    }
    with region:
        costs["single_threaded_blas() nested in a region"] = median_us(ours, 100000)
    with threadpool_limits(limits=1, user_api="blas"):
        costs["single_threaded_blas() outermost, BLAS already one thread"] = median_us(ours, 20000)
        costs["LibController get_num_threads only (BLAS already one thread)"] = median_us(get_set_restore, 20000)
        rng = np.random.default_rng(0)
        gp = OnlineGaussianProcess(21, 7, SquaredExponentialKernel((3.0,) * 21), GPConfig(capacity=200))
        X = rng.normal(size=(200 + 7 * 2000 + 1, 21))
        Y = np.sin(X[:, :7])
        gp.add_batch(X[:200], Y[:200])
        k = [200]

        def update() -> None:
            i = k[0]
            k[0] = i + 1
            gp.add_and_predict(X[i], Y[i], X[i - 1], validate=False)

        costs["reference: GP add_and_predict, window 200, one thread"] = median_us(update, 2000)
    return costs


# ---------------------------------------------------------------------------------------------------- parent side
def _environment(variant: str) -> dict[str, str]:
    """The parent's environment without thread variables; ``OPENBLAS_NUM_THREADS=1`` for ``env1``."""
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    if variant == "env1":
        env["OPENBLAS_NUM_THREADS"] = "1"
    return env


def _run(variant: str, duration_s: float) -> dict:
    """One fresh interpreter running :func:`child`; its JSON line, plus the load average before it started."""
    load = os.getloadavg()[0]
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", variant, "--duration",
                           repr(duration_s)], env=_environment(variant), capture_output=True, text=True,
                          timeout=CHILD_TIMEOUT_S, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{variant} run failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["load_average_before"] = load
    return result


def _start_busy(n: int) -> list[subprocess.Popen]:
    """``n`` background processes, each a Python busy loop (no BLAS)."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL) for _ in range(n)]


def _stop(processes: list[subprocess.Popen]) -> None:
    """Kill and reap the background processes this script started."""
    for p in processes:
        p.kill()
    for p in processes:
        p.wait()


def _rows(runs: list[dict], duration_s: float) -> list[dict]:
    """One row per background load and variant: medians over the rounds, slowdown and RMS identity vs ``env1``."""
    rows = []
    for busy in sorted({r["busy"] for r in runs}):
        same_load = [r for r in runs if r["busy"] == busy]
        medians = {}
        for variant in VARIANTS:
            mine = [r for r in same_load if r["variant"] == variant]
            if not mine:
                continue
            per_s = [r["advance_wall_s"] / duration_s for r in mine]
            medians[variant] = statistics.median(per_s)
            rows.append({
                "busy": busy,
                "variant": variant,
                "what": VARIANTS[variant],
                "wall_s_per_sim_s": medians[variant],
                "cpu_s_per_sim_s": statistics.median(r["advance_cpu_s"] / duration_s for r in mine),
                "example_wall_s": statistics.median(r["example_wall_s"] for r in mine),
                "wall_s_per_sim_s_all": per_s,
                "blas_threads_at_start": sorted({lib["num_threads"] for lib in mine[0]["blas_at_start"]}),
                "load_average_before": [r["load_average_before"] for r in mine],
            })
        reference = next((r["learned_rms_rad"] for r in runs if r["variant"] == "env1"), None)
        for row in rows:
            if row["busy"] == busy and "env1" in medians:
                row["slowdown_vs_env1"] = row["wall_s_per_sim_s"] / medians["env1"]
            if row["busy"] == busy and reference is not None:
                row["rms_bit_identical_to_env1"] = all(
                    r["learned_rms_rad"] == reference for r in same_load if r["variant"] == row["variant"])
    return rows


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments; as ``--child`` run once and print JSON, else run every variant and write the report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds per run (> 1)")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved rounds per background load")
    parser.add_argument("--busy", type=int, nargs="+", default=[0, 1], help="background busy processes")
    parser.add_argument("--variants", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    parser.add_argument("--no-per-call", action="store_true", help="skip the per-call cost table")
    parser.add_argument("--child", choices=[*VARIANTS, "per_call"], help=argparse.SUPPRESS)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from _common import add_out_argument, write_json

    add_out_argument(parser, "bench_threads.json")
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(per_call_costs() if args.child == "per_call" else child(args.child, args.duration)))
        return 0
    if args.duration <= 1.0:
        parser.error("--duration must exceed 1 s (the README example evaluates its error after 1 s)")
    readme_example()  # fail now, not in every child, if the README changed shape
    runs, per_call = [], {}
    for busy in args.busy:
        background = _start_busy(busy)
        try:
            time.sleep(0.5 if busy else 0.0)
            if not args.no_per_call:
                per_call[busy] = _run("per_call", args.duration)
                for name, us in per_call[busy].items():
                    if name != "load_average_before":
                        print(f"busy={busy} per call: {name}: {us:.2f} us", file=sys.stderr)
            for round_ in range(args.repeats):
                for variant in args.variants:
                    run = _run(variant, args.duration)
                    run.update(busy=busy, round=round_)
                    runs.append(run)
                    print(f"busy={busy} round={round_} {variant:15s} {run['advance_wall_s'] / args.duration:.3f} "
                          f"s/s (load {run['load_average_before']:.2f})", file=sys.stderr)
        finally:
            _stop(background)
    rows = _rows(runs, args.duration)
    loads = [r["load_average_before"] for r in runs]
    print(f"\nREADME learned iiwa loop, {args.duration:g} s simulated, median of {args.repeats} fresh runs "
          f"(load average {min(loads):.2f}-{max(loads):.2f} before the runs, {os.cpu_count()} CPUs)\n")
    print("| background busy processes | variant | wall s / simulated s | CPU s / simulated s | vs env1 "
          "| RMS bit-identical to env1 |")
    print("| ---: | --- | ---: | ---: | ---: | --- |")
    for r in rows:
        print(f"| {r['busy']} | {r['variant']} | {r['wall_s_per_sim_s']:.3f} | {r['cpu_s_per_sim_s']:.3f} | "
              f"{r.get('slowdown_vs_env1', float('nan')):.2f}x | {r.get('rms_bit_identical_to_env1', '-')} |")
    for busy, costs in per_call.items():
        print(f"\nPer call, {busy} background busy process(es), no thread variable (load average "
              f"{costs['load_average_before']:.2f})\n\n| way | us per call |\n| --- | ---: |")
        for name, us in costs.items():
            if name != "load_average_before":
                print(f"| {name} | {us:.2f} |")
    import numpy as np
    import threadpoolctl

    report = {
        "benchmark": "bench_threads",
        "example": "README '# README example' block, learned controller only",
        "duration_s": args.duration,
        "repeats": args.repeats,
        "busy": args.busy,
        "variants": {v: VARIANTS[v] for v in args.variants},
        "python": platform.python_version(),
        "numpy": np.__version__,
        "threadpoolctl": threadpoolctl.__version__,
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average_range": [min(loads), max(loads)],
        "rows": rows,
        "per_call_us": {f"busy={busy}": costs for busy, costs in per_call.items()},
        "runs": runs,
    }
    write_json(args.out, report)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
