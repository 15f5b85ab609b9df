"""Tables of the benchmark scripts, rendered from the JSON they write (the scripts print them, the README shows them).

One function per benchmark output: :func:`planner_table` (``bench_planner.py``), :func:`swingup_seeds_table`
(``bench_swingup.py``), :func:`sensing_seeds_table` (``bench_sensing.py``), :func:`robustness_tables`
(``bench_robustness.py`` / ``fl-drake robustness``), :func:`tracking_speed_table` (``bench_tracking.py``),
:func:`gp_table` (``bench_gp.py``) and :func:`boards_table` (``bench_boards.py``). Each takes the JSON-ready
report the script writes.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from fl_drake.reporting.iiwa import reuse_table
from fl_drake.reporting.iiwa import robustness_table as iiwa_robustness_table
from fl_drake.reporting.pendubot import robustness_table as pendubot_robustness_table
from fl_drake.reporting.pendubot import seed_table
from fl_drake.reporting.tables import markdown_table

__all__ = ["boards_table", "gp_table", "planner_table", "reuse_tables", "robustness_tables", "sensing_seeds_table",
           "swingup_seeds_table", "tracking_speed_table"]


def planner_table(report: Mapping[str, object]) -> str:
    """Planner time per robot, cost and mode (cold, cold with GP residuals, warm re-plan with them) over the seeds.

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_planner.py`` (``summary``: ``"robot/cost/mode"`` → statistics).
    """
    rows = []
    for key, s in report["summary"].items():
        robot, cost, mode = key.split("/")
        rows.append([robot, cost, mode, f"{s['successes']}/{s['runs']}", s["median_s"], s["max_s"],
                     s["median_cpu_s"], s["max_cpu_s"], s["max_torque_ratio"]])
    return markdown_table(["robot", "cost", "mode", "success", "median wall [s]", "max wall [s]", "median CPU [s]",
                           "max CPU [s]", "max τ / bound (1-ms check)"], rows)


def _loop_label(report: dict) -> str:
    """The loop column of a swing-up benchmark: the paper's, the default without its refit, or the default."""
    if report.get("paper"):
        return "paper (GPs only)"
    return "default, no refit (GPs only)" if report.get("refit") is False else "default"


def swingup_seeds_table(report: Mapping[str, object]) -> str:
    """One row per seed of a learning-loop benchmark, then the totals (trials, scores, planner times).

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_swingup.py``.
    """
    n = len(report["seeds"])
    total = markdown_table(
        ["robot", "loop", "encoder bits", "learned", "within 3 / 5 trials", "trials (median, max)",
         "v2 score (median, min)", "planner [s] (median, max)", "no-learning baseline"],
        [[report["robot"] + (" acrobot" if report.get("acrobot") else ""), _loop_label(report),
          report["encoder_bits"] or "ideal",
          f"{report['successes']}/{n}", f"{report['within_3']} / {report['within_5']}",
          f"{report['trials_median']}, {report['trials_max']}",
          None if report["score_v2_median"] is None else
          f"{report['score_v2_median']:.3f}, {report['score_v2_min']:.3f}",
          f"{report['planner_time_median_s']:.2f}, {report['planner_time_max_s']:.2f}",
          None if report.get("baseline_successes") is None else f"{report['baseline_successes']}/{n}"]])
    return seed_table(report["runs"]) + "\n\n" + total


def sensing_seeds_table(rows: list[Mapping[str, object]]) -> str:
    """The stated-sensor seed table: the rule's choices and nominal/learned per point.

    Parameters
    ----------
    rows : list of Mapping
        One per (scenario, mismatch, seed), as ``benchmarks/bench_sensing.py`` writes them: ``scenario``,
        ``mismatch``, ``seed``, ``window`` (None = central differences), ``noise_variance``, ``nominal_over_learned``
        (joints 1-6), ``nominal_over_oracle``, ``learned_over_oracle``, ``real_time_factor``.
    """
    body = []
    for r in rows:
        ratio = np.asarray(r["nominal_over_learned"], dtype=float)
        body.append([r["scenario"], r["mismatch"], r["seed"], r["window"] or "central", r["noise_variance"],
                     float(ratio.min()), float(np.median(ratio)), float(np.min(r["nominal_over_oracle"])),
                     float(np.max(r["learned_over_oracle"]))])
    return markdown_table(["stated sensor", "mismatch", "seed", "window", "GP noise", "min nominal/learned",
                           "median", "min nominal/oracle", "max learned/oracle"], body)


def robustness_tables(report: Mapping[str, object]) -> str:
    """The robustness report of ``fl-drake robustness`` / ``bench_robustness.py``: tables and wall times.

    Parameters
    ----------
    report : Mapping
        ``robustness.json`` (one robot: ``summaries`` or ``rows``) or ``bench_robustness.json`` (``pendubot``,
        ``iiwa`` and the speed-ups).
    """
    parts = []
    pendubot = report.get("pendubot", report if "summaries" in report else None)
    if pendubot is not None:
        runs, wall = sum(pendubot["runs"].values()), sum(pendubot["wall_time_s"].values())
        parts += [pendubot_robustness_table(pendubot["summaries"]), "",
                  f"{runs} runs in {wall / 60:.0f} min."]
    iiwa = report.get("iiwa", report if "rows" in report else None)
    if iiwa is not None:
        parts += ["", iiwa_robustness_table(iiwa["rows"]), "",
                  f"{iiwa['runs']} runs in {iiwa['wall_time_s'] / 60:.0f} min."]
    speed = [[key.split("_")[0], s["runs"], s["wall_1_worker_s"], s["wall_2_workers_s"], s["speedup"]]
             for key, s in report.items() if key.endswith("_speedup")]
    if speed:
        parts += ["", markdown_table(["robot", "runs", "1 worker [s]", "2 workers [s]", "speed-up"], speed)]
    return "\n".join(parts).strip("\n")


def tracking_speed_table(report: Mapping[str, object]) -> str:
    """Real-time factor of each loop, the learned loop's ratio to the C++ peer and the ControllerLoop cost, in one run.

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_tracking.py``: ``loops`` (key → ``name``, ``real_time_factor``,
        ``us_per_period``) and ``peer`` (a key of ``loops``); optional ``learned_over_peer`` (the median of the
        rounds' ratios) with ``learned_over_peer_target`` / ``_goal``, ``controller_loop`` (``step_us``: CPU
        µs per ``loop.step``, ``step_us_median``, ``step_wall_us_median``, ``step_wall_us_p99``,
        ``loop_and_plant_us``, ``step_target_us``), ``systems`` and
        ``controller_loop_systems`` (name → µs per period).
    """
    loops = report["loops"]
    peer = report.get("peer", "drake_idc_cpp")
    rows = [[loop.get("name", key), loop["real_time_factor"], loop["us_per_period"],
             loop["real_time_factor"] / loops[peer]["real_time_factor"] if peer in loops else None]
            for key, loop in loops.items()]
    parts = [markdown_table(["loop", "real-time factor", "µs per 1-ms period", "ratio to the C++ peer"], rows)]
    if report.get("learned_over_peer") is not None:
        target, goal = report.get("learned_over_peer_target"), report.get("learned_over_peer_goal")
        parts.append(markdown_table(["learned / peer real-time factor (median of the rounds)", "target", "goal"],
                                    [[report["learned_over_peer"], target, goal]]))
    loop = report.get("controller_loop")
    if loop:
        target = loop.get("step_target_us")
        parts.append(markdown_table(
            ["ControllerLoop, learned controller, per 1-ms step", "µs", "target [µs]"],
            [["loop.step (CPU, mean)", loop["step_us"], target],
             ["loop.step (CPU, median)", loop.get("step_us_median"), None],
             ["loop.step (wall, median)", loop.get("step_wall_us_median"), None],
             ["loop.step (wall, 99th percentile)", loop.get("step_wall_us_p99"), None],
             ["loop.step + plant step (CPU, mean)", loop["loop_and_plant_us"], None]]))
    for key, title in (("systems", "learned loop (build_tracking_diagram), per period (profiled shares)"),
                       ("controller_loop_systems", "ControllerLoop + plant, per step (profiled shares)")):
        if report.get(key):
            parts.append(markdown_table([title, "µs"], list(report[key].items())))
    return "\n\n".join(parts)


def gp_table(report: Mapping[str, object]) -> str:
    """GP add / predict cost per dataset size against scikit-learn's refit + predict.

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_gp.py`` (``rows``: one per n with ``n``, ``add_us``, ``predict_us``,
        ``add_predict_us``, optional ``target_us`` and ``sklearn_us``).
    """
    return markdown_table(["n", "add [µs]", "predict [µs]", "add + predict [µs]", "target [µs]",
                           "scikit-learn refit + predict [µs]"],
                          [[r["n"], r["add_us"], r["predict_us"], r["add_predict_us"], r.get("target_us"),
                            r.get("sklearn_us")] for r in report["rows"]])


def threads_table(report: Mapping[str, object]) -> str:
    """The README example's learned loop with and without ``OPENBLAS_NUM_THREADS=1``, idle and beside busy processes.

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_threads.py`` (``rows``: one per background load and variant with ``busy``,
        ``what``, ``wall_s_per_sim_s``, ``cpu_s_per_sim_s``, ``slowdown_vs_env1``, ``rms_bit_identical_to_env1``).
    """
    return markdown_table(["busy background processes", "environment", "wall s per simulated s",
                           "CPU s per simulated s", "against OPENBLAS_NUM_THREADS=1", "same numbers"],
                          [[r["busy"], r["what"], r["wall_s_per_sim_s"], r["cpu_s_per_sim_s"], r["slowdown_vs_env1"],
                            "yes" if r["rms_bit_identical_to_env1"] else "no"] for r in report["rows"]])


def reuse_tables(report: Mapping[str, object]) -> str:
    """Warm vs from-scratch tables of ``benchmarks/bench_reuse.py``, one per second task.

    Parameters
    ----------
    report : Mapping
        Second-task label → ``ReuseResult.metrics()``.
    """
    return "\n\n".join(f"{label}:\n\n{reuse_table(metrics)}" for label, metrics in report.items())


_PUBLISHED_V3 = {"pendubot": "VIMPPI 0.799, AR-EAPO 0.759, AcadosMPC 0.726", "acrobot": "AR-EAPO 0.658, VIMPPI 0.648"}
"""The best published global-protocol (v3) scores, all with the exact model (``benchmarks.md``)."""


def _span(s: Mapping[str, object], keys: tuple[str, ...], fmt: str) -> str | None:
    if s.get(keys[0]) is None:
        return None
    return ", ".join(format(s[k], fmt) for k in keys)


def boards_table(report: Mapping[str, object]) -> str:
    """Per seed, then per robot: trials to learn, v2 and v3 scores, swing-ups after resets, planner and call times.

    Parameters
    ----------
    report : Mapping
        The JSON of ``benchmarks/bench_boards.py``.
    """
    seeds = markdown_table(
        ["robot", "seed", "trials", "v2", "v3 uptime", "swing-ups / segments", "library plans", "call p99 [ms]"],
        [[r["robot"], r["seed"], r["trials"], r["score_v2"], r.get("score_v3"),
          None if r.get("swingups") is None else f"{r['swingups']}/{r['segments']}", r.get("library_plans"),
          r.get("call_p99_ms")] for r in report["rows"]])
    rows = []
    for robot, s in report["summary"].items():
        rows.append([robot, f"{s['within_5']}/{s['runs']}", _span(s["trials"], ("median", "max"), "g"),
                     _span(s["score_v2"], ("median", "min"), ".3f"),
                     _span(s["score_v3"], ("median", "min", "mean"), ".3f"),
                     f"{s['swingups']}/{s['segments']}",
                     _span(s["learning_planner_s"], ("median", "max"), ".2f"),
                     _span(s["library_planner_s"], ("median", "max"), ".2f"),
                     _span(s["library_wall_s"], ("median", "max"), ".0f"),
                     _span(s["call_p99_ms"], ("median", "max"), ".2f"), _PUBLISHED_V3.get(robot)])
    total = markdown_table(
        ["robot", "learned within 5", "trials (median, max)", "v2 (median, min)", "v3 uptime (median, min, mean)",
         "swing-ups / segments", "learning planner [s] (median, max)", "library planner per start [s]",
         "library build [s]", "call p99 [ms] (median, max)", "best published v3 (exact model)"], rows)
    return seeds + "\n\n" + total
