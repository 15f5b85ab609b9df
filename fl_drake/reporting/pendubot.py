"""Every results table of the Pendubot swing-up, rendered from JSON-ready summaries with one renderer.

Each function takes the plain data a run writes to ``metrics.json`` (``SwingUpResult.summary()``, a benchmark's
per-seed summaries, a robustness summary), so the CLI, the reproduce report, the notebooks and the README render the
same text from a live result or from a committed file (:func:`fl_drake.reporting.tables.markdown_table`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fl_drake.reporting.tables import format_number, markdown_table

__all__ = ["cost_comparison_table", "robustness_table", "seed_table", "swingup_iterations_table"]

_LEADERBOARD_COLUMNS = (("swingup_time", "swing-up [s]"), ("energy", "energy [J]"), ("tau_cost", "τ-cost"),
                        ("tau_smoothness", "τ-smooth."), ("velocity_cost", "vel. cost"), ("score", "v2 score"))


def _leaderboard_cells(lb: Mapping[str, object] | None) -> list[object]:
    if lb is None:
        return [None] * len(_LEADERBOARD_COLUMNS)
    if not lb.get("success"):
        return ["–"] * (len(_LEADERBOARD_COLUMNS) - 1) + [0.0]
    return [lb[key] for key, _ in _LEADERBOARD_COLUMNS]


def swingup_iterations_table(summary: Mapping[str, object]) -> str:
    """One row per iteration of a learning run: plan, planner time, errors, both successes, leaderboard criteria.

    Parameters
    ----------
    summary : Mapping
        ``SwingUpResult.summary()`` (or the ``"pendubot"`` entry of a ``metrics.json``).
    """
    header = ["iteration", "plan T [s]", "planner [s]", "RMS q_a, q_u [rad]", "final |q|, |q̇| error", "success",
              "benchmark", *(title for _, title in _LEADERBOARD_COLUMNS)]
    rows = []
    for it in summary["iterations"]:
        if it.get("plan_duration_s") is None:
            rows.append([it["iteration"], "planning failed", it["planner_time_s"], "–", "–", False, False,
                         *([None] * len(_LEADERBOARD_COLUMNS))])
            continue
        rms = it["tracking_rms_rad"]
        fe = np.abs(np.asarray(it["final_state_error"], dtype=float))
        rows.append([it["iteration"], format_number(it["plan_duration_s"], ".2f"),
                     format_number(it["planner_time_s"], ".2f"), f"{rms[0]:.3f}, {rms[1]:.3f}",
                     f"{fe[:2].max():.3f}, {fe[2:].max():.3f}", it["success"], it["benchmark_success"],
                     *_leaderboard_cells(it.get("leaderboard"))])
    return markdown_table(header, rows)


def seed_table(runs: Sequence[Mapping[str, object]]) -> str:
    """One row per learning run (seed): success, trials needed, planner times, the v2 score of the success.

    Parameters
    ----------
    runs : sequence of Mapping
        ``SwingUpResult.summary()`` of each run.
    """
    header = ["seed", "success", "trials", "planner time per trial [s]", "v2 score", "swing-up [s]", "energy [J]",
              "wall [s]"]
    rows = []
    for run in runs:
        good = next((it for it in run["iterations"] if it["success"]), None)
        lb = None if good is None else good.get("leaderboard")
        times = ", ".join(format_number(it["planner_time_s"], ".1f") for it in run["iterations"])
        rows.append([run["seed"], run["success"], run["iterations_to_success"], times,
                     None if lb is None else lb["score"], None if lb is None else lb["swingup_time"],
                     None if lb is None else lb["energy"], format_number(run["wall_time_s"], ".0f")])
    return markdown_table(header, rows)


def cost_comparison_table(rows: Sequence[Mapping[str, object]]) -> str:
    """Planner cost options side by side: trials to success and v2 scores of the successful trials.

    Parameters
    ----------
    rows : sequence of Mapping
        One per (cost, robot) with ``cost``, ``robot``, ``runs`` (their ``SwingUpResult.summary()``).
    """
    header = ["cost", "robot", "successes", "trials (median, max)", "v2 score (median, min)", "planner [s] (median)"]
    body = []
    for row in rows:
        runs = row["runs"]
        trials = [r["iterations_to_success"] for r in runs if r["success"]]
        scores = [r["score_v2"] for r in runs if r["success"] and r.get("score_v2") is not None]
        planner = [it["planner_time_s"] for r in runs for it in r["iterations"]]
        body.append([row["cost"], row["robot"], f"{len(trials)}/{len(runs)}",
                     f"{np.median(trials):.1f}, {max(trials)}" if trials else "–",
                     f"{np.median(scores):.3f}, {min(scores):.3f}" if scores else "–",
                     float(np.median(planner)) if planner else None])
    return markdown_table(header, body)


def robustness_table(summaries: Mapping[str, Mapping[str, object]]) -> str:
    """Success fraction per condition (successes / runs), variants side by side, and the mean (the robustness score).

    A re-learn variant (its summary has ``trials``) gets a second table: the trials its successful runs needed.

    Parameters
    ----------
    summaries : Mapping
        Variant name → :func:`fl_drake.experiments.pendubot_robustness.summarize_robustness` output.
    """
    variants = list(summaries)
    conditions: list[str] = []
    for summary in summaries.values():
        conditions += [c for c in summary["fractions"] if c not in conditions]

    def cell(variant: str, condition: str) -> object:
        counts = summaries[variant].get("counts", {}).get(condition)
        fraction = summaries[variant]["fractions"].get(condition)
        return fraction if counts is None else f"{fraction:.3f} ({counts[0]}/{counts[1]})"

    rows = [[c, *(cell(v, c) for v in variants)] for c in conditions]
    rows.append(["**mean (score)**", *(summaries[v]["score"] for v in variants)])
    table = markdown_table(["condition", *variants], rows)
    for variant in variants:
        trials = summaries[variant].get("trials")
        if trials:
            body = [[c, len(t), max(t), sum(t) / len(t)] for c, t in trials.items()]
            table += (f"\n\nTrials needed by the successful runs of {variant}:\n\n"
                      + markdown_table(["condition", "successes", "max trials", "mean trials"], body))
    return table
