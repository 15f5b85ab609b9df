"""Every iiwa results table, rendered once, with :func:`fl_drake.reporting.tables.markdown_table`.

* :func:`comparison_table` -- per-joint final-period RMS of several controllers, nominal/learned, learned/oracle;
* :func:`baselines_table` -- the baselines of :mod:`fl_drake.experiments.iiwa_baselines`, scenario by scenario;
* :func:`payload_table` -- the metrics around a payload change;
* :func:`reuse_table` -- warm vs from-scratch start of a second task;
* :func:`robustness_table` -- the rows of :func:`fl_drake.experiments.iiwa_robustness.summarize_iiwa_robustness`.

A ratio whose denominator error is below 1e-9 rad (round-off: the oracle holds a joint at rest exactly) is "–".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from fl_drake.reporting.tables import markdown_table

__all__ = ["baselines_table", "comparison_table", "payload_table", "reuse_table", "robustness_table"]

ROUND_OFF_RAD = 1e-9
"""Below this a denominator error is round-off (a joint held at rest), and its ratio is not shown."""
_MOVING = slice(0, 6)


def _ratios(numerator: np.ndarray, denominator: np.ndarray) -> list[object]:
    return [None if d <= ROUND_OFF_RAD else float(n / d) for n, d in zip(numerator, denominator, strict=True)]


def comparison_table(comparison: object) -> str:
    """Per-joint final-period RMS error of every run, real-time factor, and the nominal/learned, learned/oracle ratios.

    Parameters
    ----------
    comparison : IiwaComparison
        Runs by label.
    """
    results = comparison.results
    n = next(iter(results.values())).q.shape[1]
    header = ["quantity", *(f"j{j}" for j in range(1, n + 1)), "real-time factor"]
    rows = [[f"{name} RMS, last period [rad]", *(f"{x:.2e}" for x in r.final_period_rms_error), r.real_time_factor]
            for name, r in results.items()]
    for num, den in (("nominal", "learned"), ("learned", "oracle")):
        if {num, den} <= results.keys():
            rows.append([f"{num} / {den}", *_ratios(results[num].final_period_rms_error,
                                                    results[den].final_period_rms_error), ""])
    return markdown_table(header, rows)


def baselines_table(scenarios: Mapping[str, object]) -> str:
    """One row per scenario and controller: final-period RMS over joints 1-6 and the ratios to nominal and oracle.

    ``nominal / X`` > 1 means X tracks better than nominal FL; ``X / oracle`` = 1 is the oracle's floor.
    Each ratio is given as min – median – max over joints 1-6; "joints where it beats learned" lists the joints
    (1-6) on which X's final-period error is below the learned controller's (where a baseline wins).

    Parameters
    ----------
    scenarios : Mapping[str, IiwaComparison]
        By scenario (:func:`fl_drake.experiments.iiwa_baselines.run_iiwa_baselines`).
    """
    rows = []
    for scenario, comparison in scenarios.items():
        results = comparison.results
        for label, result in results.items():
            final = result.final_period_rms_error[_MOVING]
            cells = [scenario, label, float(np.sqrt(np.mean(final**2)))]
            for num, den in ((results.get("nominal"), result), (result, results.get("oracle"))):
                if num is None or den is None:
                    cells.append(None)
                    continue
                ratio = [x for x in _ratios(num.final_period_rms_error[_MOVING], den.final_period_rms_error[_MOVING])
                         if x is not None]
                cells.append(f"{min(ratio):.3g} – {np.median(ratio):.3g} – {max(ratio):.3g}" if ratio else None)
            learned = results.get("learned")
            wins = None
            if learned is not None and label != "learned":
                better = np.flatnonzero(final < learned.final_period_rms_error[_MOVING]) + 1
                wins = ", ".join(str(j) for j in better) if better.size else "none"
            cells += [wins, result.real_time_factor,
                      None if result.payload is None else result.payload.recovery_time_s]
            rows.append(cells)
    return markdown_table(["scenario", "controller", "RMS j1-6 [rad]", "nominal / controller",
                           "controller / oracle", "joints where it beats learned", "real-time factor",
                           "payload recovery [s]"], rows)


def payload_table(comparison: object) -> str:
    """Per controller: error-norm RMS over the period before the change, peak after, recovery, final-period RMS.

    Parameters
    ----------
    comparison : IiwaComparison
        Runs with the same payload (:func:`fl_drake.experiments.iiwa_payload.run_iiwa_payload`).
    """
    rows = []
    for label, result in comparison.results.items():
        p = result.payload
        if p is None:
            rows.append([label, None, None, None, None, None])
            continue
        rows.append([label, p.pre_change_rms, p.peak_after, p.recovery_time_s, p.post_change_rms, p.post_over_pre])
    return markdown_table(["controller", "RMS ‖e‖ before [rad]", "peak ‖e‖ after [rad]", "recovery [s]",
                           "RMS ‖e‖ final period [rad]", "final / before"], rows)


def reuse_table(reuse: object) -> str:
    """Warm (from the saved GP) vs from scratch on the second task: first-second and final-period RMS.

    Parameters
    ----------
    reuse : ReuseResult
        :func:`fl_drake.experiments.iiwa_reuse.run_iiwa_reuse`.
    """
    rows = []
    for which in ("scratch", "warm"):
        first, final = reuse.first_second_rms(which)[_MOVING], reuse.final_period_rms(which)[_MOVING]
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
