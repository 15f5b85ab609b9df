"""Every iiwa results table, rendered once, with :func:`fl_drake.reporting.tables.markdown_table`.

* :func:`comparison_table` -- per-joint final-period RMS of several controllers, nominal/learned, learned/oracle;
* :func:`baselines_table` -- the baselines of :mod:`fl_drake.experiments.iiwa_baselines`, scenario by scenario;
* :func:`sensing_table` -- nominal/learned per joint for several sensing scenarios;
* :func:`payload_table` -- the metrics around a payload change;
* :func:`reuse_table` -- warm vs from-scratch start of a second task;
* :func:`robustness_table` -- the rows of :func:`fl_drake.experiments.iiwa_robustness.summarize_iiwa_robustness`.

Every table renders from JSON-ready metrics (``TrackingResult.metrics()``, ``IiwaComparison.metrics()``,
``ReuseResult.metrics()``, or the same dicts read back from a ``metrics.json``), so the CLI, the reproduce report
and the README show the same text for the same numbers; result objects are accepted too and converted first.
A ratio whose denominator error is below 1e-9 rad (round-off: the oracle holds a joint at rest exactly) is "–".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fl_drake.reporting.tables import markdown_table

__all__ = ["baselines_table", "comparison_table", "payload_grid_table", "payload_table", "reuse_table",
           "robustness_table", "sensing_table"]

ROUND_OFF_RAD = 1e-9
"""Below this a denominator error is round-off (a joint held at rest), and its ratio is not shown."""
_MOVING = slice(0, 6)


def _ratios(numerator: np.ndarray, denominator: np.ndarray) -> list[object]:
    return [None if d <= ROUND_OFF_RAD else float(n / d) for n, d in zip(numerator, denominator, strict=True)]


def _runs(runs: object) -> dict[str, Mapping[str, object]]:
    """Label → metrics dict, from an ``IiwaComparison``, a mapping of results, or a mapping of metrics."""
    results = getattr(runs, "results", runs)
    out = {}
    for label, run in results.items():
        if label in ("nominal_over_learned", "learned_over_oracle"):
            continue  # the ratios stored beside the runs in IiwaComparison.metrics()
        out[label] = run.metrics() if hasattr(run, "metrics") else run
    return out


def _final(run: Mapping[str, object]) -> np.ndarray:
    return np.asarray(run["final_period_rms_error"], dtype=float)


def _spread(ratios: list[object]) -> str | None:
    values = [x for x in ratios if x is not None]
    return f"{min(values):.3g} – {np.median(values):.3g} – {max(values):.3g}" if values else None


def comparison_table(comparison: object) -> str:
    """Per-joint final-period RMS error of every run, real-time factor, and the nominal/learned, learned/oracle ratios.

    Parameters
    ----------
    comparison : IiwaComparison or Mapping
        Runs by label (results, or their metrics dicts).
    """
    runs = _runs(comparison)
    n = len(_final(next(iter(runs.values()))))
    header = ["quantity", *(f"j{j}" for j in range(1, n + 1)), "real-time factor"]
    rows = [[f"{name} RMS, last period [rad]", *(f"{x:.2e}" for x in _final(r)), r["real_time_factor"]]
            for name, r in runs.items()]
    for num, den in (("nominal", "learned"), ("learned", "oracle")):
        if {num, den} <= runs.keys():
            rows.append([f"{num} / {den}", *_ratios(_final(runs[num]), _final(runs[den])), ""])
    return markdown_table(header, rows)


def sensing_table(scenarios: Mapping[str, object]) -> str:
    """Nominal / learned per joint for each sensing scenario (last period).

    Parameters
    ----------
    scenarios : Mapping[str, IiwaComparison or Mapping]
        Scenario label → runs with at least "nominal" and "learned".
    """
    rows, n = [], 0
    for label, comparison in scenarios.items():
        runs = _runs(comparison)
        ratios = _ratios(_final(runs["nominal"]), _final(runs["learned"]))
        n = len(ratios)
        rows.append([label, *ratios])
    return markdown_table(["scenario", *(f"j{j}" for j in range(1, n + 1))], rows)


def baselines_table(scenarios: Mapping[str, object]) -> str:
    """One row per scenario and controller: final-period RMS over joints 1-6 and the ratios to nominal and oracle.

    ``nominal / X`` > 1 means X tracks better than nominal FL; ``X / oracle`` = 1 is the oracle's floor.
    Each ratio is given as min – median – max over joints 1-6; "joints where it beats learned" lists the joints
    (1-6) on which X's final-period error is below the learned controller's (where a baseline wins).

    Parameters
    ----------
    scenarios : Mapping[str, IiwaComparison or Mapping]
        By scenario (:func:`fl_drake.experiments.iiwa_baselines.run_iiwa_baselines`, or its metrics).
    """
    rows = []
    for scenario, comparison in scenarios.items():
        runs = _runs(comparison)
        for label, run in runs.items():
            final = _final(run)[_MOVING]
            cells = [scenario, label, float(np.sqrt(np.mean(final**2)))]
            for num, den in ((runs.get("nominal"), run), (run, runs.get("oracle"))):
                cells.append(None if num is None or den is None else
                             _spread(_ratios(_final(num)[_MOVING], _final(den)[_MOVING])))
            learned = runs.get("learned")
            wins = None
            if learned is not None and label != "learned":
                better = np.flatnonzero(final < _final(learned)[_MOVING]) + 1
                wins = ", ".join(str(j) for j in better) if better.size else "none"
            payload = run.get("payload")
            cells += [wins, run["real_time_factor"], None if payload is None else payload["recovery_time_s"]]
            rows.append(cells)
    return markdown_table(["scenario", "controller", "RMS j1-6 [rad]", "nominal / controller",
                           "controller / oracle", "joints where it beats learned", "real-time factor",
                           "payload recovery [s]"], rows)


def payload_table(comparison: object) -> str:
    """Per controller: error-norm RMS over the period before the change, peak after, recovery, final-period RMS.

    Parameters
    ----------
    comparison : IiwaComparison or Mapping
        Runs with the same payload (:func:`fl_drake.experiments.iiwa_payload.run_iiwa_payload`, or its metrics).
    """
    rows = []
    for label, run in _runs(comparison).items():
        p = run.get("payload")
        if p is None:
            rows.append([label, None, None, None, None, None])
            continue
        ratio = p["post_change_rms"] / p["pre_change_rms"] if p["pre_change_rms"] > 0 else float("inf")
        rows.append([label, p["pre_change_rms"], p["peak_after"], p["recovery_time_s"], p["post_change_rms"], ratio])
    return markdown_table(["controller", "RMS ‖e‖ before [rad]", "peak ‖e‖ after [rad]", "recovery [s]",
                           "RMS ‖e‖ final period [rad]", "final / before"], rows)


def payload_grid_table(report: Mapping[str, object], controller: str = "learned") -> str:
    """One row per payload run of ``benchmarks/bench_payload.py`` (place, mass, seed): recovery and final / before.

    Parameters
    ----------
    report : Mapping
        The benchmark's JSON report (``docs/results/bench_payload.json``).
    controller : str
        Which controller's metrics.
    """
    rows = []
    for run in report["runs"]:
        m = run["controllers"].get(controller)
        if m is None:
            continue
        rows.append([run["place"], run["mass_kg"], run["seed"], m["recovery_time_s"], m["post_over_pre"],
                     m["peak_after"]])
    return markdown_table(["place", "mass [kg]", "seed", "recovery [s]", "final / before", "peak ‖e‖ after [rad]"],
                          rows)


def reuse_table(reuse: object) -> str:
    """Warm (from the saved GP) vs from scratch on the second task: first-second and final-period RMS.

    Parameters
    ----------
    reuse : ReuseResult or Mapping
        :func:`fl_drake.experiments.iiwa_reuse.run_iiwa_reuse`, or its ``metrics()``.
    """
    metrics = reuse.metrics() if hasattr(reuse, "metrics") else reuse
    rows = []
    for which in ("scratch", "warm"):
        run = metrics[which]
        first = np.asarray(run["first_second_rms_error"], dtype=float)[_MOVING]
        final = _final(run)[_MOVING]
        rows.append([which, float(np.sqrt(np.mean(first**2))), float(first.max()),
                     float(np.sqrt(np.mean(final**2))), float(final.max())])
    return markdown_table(["start", "first second: RMS j1-6 [rad]", "worst joint [rad]",
                           "final period: RMS j1-6 [rad]", "worst joint [rad]"], rows)


def robustness_table(rows: Sequence[Mapping[str, object]]) -> str:
    """The iiwa robustness grid: one row per point, nominal/learned and learned/oracle (min – median – max).

    Parameters
    ----------
    rows : sequence of dict
        :func:`fl_drake.experiments.iiwa_robustness.summarize_iiwa_robustness`.
    """
    def spread(value: object) -> object:
        return None if value is None else "{:.3g} – {:.3g} – {:.3g}".format(*value)

    return markdown_table(
        ["condition", "value", "nominal / learned", "learned / oracle", "learned real-time factor", "failures"],
        [[r["condition"], r["value"], spread(r["nominal_over_learned"]), spread(r["learned_over_oracle"]),
          r["learned_real_time_factor"], "; ".join(r["errors"]) or None] for r in rows])
