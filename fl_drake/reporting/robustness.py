"""The Pendubot robustness table: success fraction per condition and variant (the iiwa grid: :mod:`.iiwa`)."""

from __future__ import annotations

from collections.abc import Mapping

from fl_drake.reporting.tables import markdown_table

__all__ = ["pendubot_robustness_table"]


def pendubot_robustness_table(summaries: Mapping[str, Mapping[str, object]]) -> str:
    """Success fraction per condition (rows) and variant (columns), the mean last (the benchmark's score).

    Parameters
    ----------
    summaries : Mapping[str, Mapping]
        Variant → :func:`fl_drake.experiments.pendubot_robustness.summarize_robustness` output (``fractions``,
        ``counts``, ``score``; ``trials`` for the re-learn variant).
    """
    variants = list(summaries)
    conditions: list[str] = []
    for summary in summaries.values():
        conditions += [c for c in summary["fractions"] if c not in conditions]
    rows = []
    for condition in conditions:
        row: list[object] = [condition]
        for variant in variants:
            counts = summaries[variant]["counts"].get(condition)
            row.append("–" if counts is None else f"{counts[0] / counts[1]:.3f} ({counts[0]}/{counts[1]})")
        rows.append(row)
    rows.append(["**mean (score)**", *[f"**{summaries[v]['score']:.3f}**" for v in variants]])
    table = markdown_table(["condition", *variants], rows)
    relearn = [v for v in variants if summaries[v].get("trials")]
    for variant in relearn:
        trials = summaries[variant]["trials"]
        cells = [[c, len(t), max(t), sum(t) / len(t)] for c, t in trials.items()]
        table += "\n\n" + f"Trials needed by the successful re-learn runs ({variant}):\n\n" + markdown_table(
            ["condition", "successes", "max trials", "mean trials"], cells)
    return table
