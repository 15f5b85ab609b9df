"""The robustness sweeps as plain functions: the Pendubot's benchmark protocol and the iiwa grid, run end to end.

:func:`run_pendubot_robustness` learns (or loads) a swing-up policy on the DFKI C.0 robot at 30 % mismatch, then
sweeps the robustness v2 conditions of :mod:`~fl_drake.experiments.pendubot_robustness` for each variant (online ε_a,
frozen, their any-start twins, re-learn); :func:`run_iiwa_robustness` sweeps
:mod:`~fl_drake.experiments.iiwa_robustness`. Both go through :func:`fl_drake.robustness.run_sweep` (any executor;
resumable JSON-lines files in ``out``) and return JSON-ready reports; ``fl-drake robustness`` and
``benchmarks/bench_robustness.py`` are thin layers on them.
"""

from __future__ import annotations

import concurrent.futures as cf
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from fl_drake import _validation as v
from fl_drake.choices import RobustnessVariant, values

if TYPE_CHECKING:
    from fl_drake.planning.swingup_library import SwingUpLibraryConfig

__all__ = ["QUICK_RELEARN_CONDITIONS", "run_iiwa_robustness", "run_pendubot_robustness"]

QUICK_RELEARN_CONDITIONS = ("m2", "damping", "torque_noise", "delay")
"""Conditions of a quick re-learn sweep (2 values each)."""


def _say(progress: Callable[[str], None] | None, message: str) -> None:
    if progress is not None:
        progress(message)


def run_pendubot_robustness(out: str | Path, *, variants: Sequence[str] = values(RobustnessVariant),
                            quick: bool = False, executor: cf.Executor | None = None, max_workers: int | None = None,
                            policy: str | Path | None = None, seed: int = 0,
                            library: SwingUpLibraryConfig | None = None,
                            progress: Callable[[str], None] | None = None) -> dict[str, object]:
    """The benchmark's robustness protocol on the learned Pendubot controller (see the module docstring).

    Parameters
    ----------
    out : str or Path
        Directory for the policy (``policy/``) and the sweep files (``robustness_<variant>.jsonl``; re-running
        resumes).
    variants : sequence of str
        Among ``"online"``, ``"frozen"``, ``"online_any_start"``, ``"frozen_any_start"``, ``"relearn"``.
    quick : bool
        3 values per condition and 3 pulse runs (re-learn: 2 values of :data:`QUICK_RELEARN_CONDITIONS`; a plan
        library built here: the 2 × 2 grid without growth unless ``library`` is given): a check that the grid runs,
        not the benchmark's figures.
    executor : concurrent.futures.Executor, optional
        Where the sweeps run (default: a local spawned process pool).
    max_workers : int, optional
        Size of the default pool.
    policy : str or Path, optional
        A saved :class:`~fl_drake.experiments.SwingUpPolicy`; default: learn one (seed ``seed``), save it in
        ``out/policy``, or reuse the one already there.
    seed : int
        Seed of the nominal model's error of the learning runs (>= 0).
    library : SwingUpLibraryConfig or None
        The grid of the plan library the any-start variants need (None = the defaults): a policy without one gets
        it (:func:`~fl_drake.experiments.any_start_policy` with the learning run's config, about 10 min of planning
        on this machine, once), saved with it in ``out/policy_any_start`` (``out/policy_any_start_quick`` in a
        quick run; the policy's own directory is never written to) and reused from there while it holds the same
        plan (a re-learned policy gets a new one).
    progress : callable, optional
        Called with status lines.

    Returns
    -------
    dict
        ``summaries`` (variant → :func:`~fl_drake.experiments.pendubot_robustness.summarize_robustness`),
        ``curves`` (condition → variant → (values, successes)), ``runs`` and ``wall_time_s`` per variant,
        ``policy`` (its path), ``learning`` (the learning run's summary when a policy was learned here),
        ``any_start_policy`` (the directory the any-start variants ran) and ``library_build_s`` (the planning time
        of a library built here, else None).
    """
    from fl_drake.experiments.pendubot_learning import run_pendubot_swingup
    from fl_drake.experiments.pendubot_robustness import (
        CONDITIONS,
        dfki_learning_config,
        robustness_points,
        summarize_robustness,
    )
    from fl_drake.robustness import run_sweep

    o = "run_pendubot_robustness"
    variants = [v.choice(o, "variants", name, RobustnessVariant).value for name in variants]
    quick = v.boolean(o, "quick", quick)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    learning = dfki_learning_config(seed)
    report: dict[str, object] = {"quick": quick, "seed": seed, "learning": None}
    if policy is None and set(variants) - {"relearn"}:
        policy = out / "policy"
        if not (policy / "policy.json").is_file():
            _say(progress, "learning the policy on the DFKI C.0 robot (30 % mismatch)")
            result = run_pendubot_swingup(learning, progress=None if progress is None else
                                          (lambda p: progress(p.line())))
            if not result.success:
                raise ValueError(f"{o}.policy: expected a successful learning run to take the policy from, received "
                                 f"one that failed after {len(result.iterations)} trials (seed {seed})")
            result.policy.save(policy)
            report["learning"] = result.summary()
    report["library_build_s"], any_policy = None, None
    if policy is not None and {"online_any_start", "frozen_any_start"} & set(variants):
        if quick and library is None:
            from fl_drake.planning.swingup_library import SwingUpLibraryConfig

            library = SwingUpLibraryConfig(starts_per_joint=2, growth_plans=0)
        target = out / ("policy_any_start_quick" if quick else "policy_any_start")
        any_policy, report["library_build_s"] = _any_start(Path(policy), target, learning, library, progress)
    report["policy"] = None if policy is None else str(policy)
    report["any_start_policy"] = None if any_policy is None else str(any_policy)
    summaries, curves, runs, wall = {}, {}, {}, {}
    for variant in variants:
        relearn_quick = quick and variant == "relearn"
        path = any_policy if variant.endswith("_any_start") else policy
        points = robustness_points(variant, policy_path=None if path is None else str(path), learning=learning,
                                   conditions=QUICK_RELEARN_CONDITIONS if relearn_quick else CONDITIONS,
                                   num_values=(2 if relearn_quick else 3) if quick else 21,
                                   num_pulse_runs=3 if quick else 50)
        _say(progress, f"{variant}: {len(points)} runs")
        start = time.perf_counter()
        records = run_sweep(points, executor=executor, results=out / f"robustness_{variant}.jsonl",
                            progress=progress is not None, max_workers=max_workers)
        wall[variant] = time.perf_counter() - start
        runs[variant] = len(points)
        summaries[variant] = summarize_robustness(records)
        for record in records:
            if record.result is not None:
                xs, ys = curves.setdefault(record.result["condition"], {}).setdefault(variant, ([], []))
                xs.append(record.result["value"])
                ys.append(float(bool(record.result["success"])))
        _say(progress, f"{variant}: score {summaries[variant]['score']:.3f} in {wall[variant]:.0f} s")
    report.update(summaries=summaries, curves=curves, runs=runs, wall_time_s=wall)
    return report


def _any_start(policy: Path, target: Path, learning, library, progress) -> tuple[Path, float | None]:
    """The directory of ``policy`` with a plan library (itself when it holds one, else ``target``, built there
    unless the same policy's library is there already), and the seconds spent building it here (None: none
    built)."""
    import numpy as np

    from fl_drake.experiments import any_start as _library_of
    from fl_drake.experiments.pendubot_policy import SwingUpPolicy
    from fl_drake.planning.swingup_library import SwingUpLibraryConfig

    v.instance("run_pendubot_robustness", "library", library, SwingUpLibraryConfig, optional=True)
    loaded = SwingUpPolicy.load(policy)
    if loaded.library is not None:
        return policy, None
    if (target / "policy.json").is_file():
        kept = SwingUpPolicy.load(target)
        same = all(np.array_equal(a, b) for a, b in zip(kept.schedule.to_arrays().values(),
                                                         loaded.schedule.to_arrays().values(), strict=True))
        if kept.library is not None and same:
            return target, None
    _say(progress, "building the any-start plan library of the policy (once)")
    start = time.perf_counter()
    _library_of.any_start_policy(loaded, learning, library).save(target)
    return target, time.perf_counter() - start


def run_iiwa_robustness(out: str | Path, *, quick: bool = False, executor: cf.Executor | None = None,
                        max_workers: int | None = None, progress: Callable[[str], None] | None = None
                        ) -> dict[str, object]:
    """The iiwa grid of :mod:`~fl_drake.experiments.iiwa_robustness` (nominal, learned, oracle at every point).

    Parameters
    ----------
    out : str or Path
        Directory of the sweep file ``robustness_iiwa.jsonl`` (re-running resumes).
    quick : bool
        Three values per condition and 8-s runs.
    executor : concurrent.futures.Executor, optional
        Where the sweep runs (default: a local spawned process pool).
    max_workers : int, optional
        Size of the default pool.
    progress : callable, optional
        Called with status lines (and enables the sweep's progress line).

    Returns
    -------
    dict
        ``rows`` (:func:`~fl_drake.experiments.iiwa_robustness.summarize_iiwa_robustness`), ``runs``,
        ``wall_time_s``.
    """
    from fl_drake.experiments.iiwa_robustness import (
        iiwa_robustness_configs,
        iiwa_robustness_points,
        summarize_iiwa_robustness,
    )
    from fl_drake.robustness import run_sweep

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    points = iiwa_robustness_points(quick=v.boolean("run_iiwa_robustness", "quick", quick))
    configs = iiwa_robustness_configs(points)
    _say(progress, f"iiwa: {len(configs)} runs")
    start = time.perf_counter()
    records = run_sweep(configs, executor=executor, results=out / "robustness_iiwa.jsonl",
                        progress=progress is not None, max_workers=max_workers)
    wall = time.perf_counter() - start
    return {"quick": quick, "rows": summarize_iiwa_robustness(records, points), "runs": len(configs),
            "wall_time_s": wall}
