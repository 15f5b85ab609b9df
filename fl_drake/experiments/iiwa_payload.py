"""A payload picked up mid-run: every controller on the same task, the payload unknown to all but the oracle.

:func:`run_iiwa_payload` runs the controllers of :data:`PAYLOAD_CONTROLLERS` with the same
:class:`~fl_drake.Payload` (default: 2 kg, 5 cm beyond the flange, at t = 10 s of a 20 s run) and returns an
:class:`~fl_drake.experiments.iiwa_results.IiwaComparison`; each result carries
:class:`~fl_drake.experiments.iiwa_results.PayloadMetrics` (RMS error norm over the trajectory period before the
change, peak after, recovery time -- the forward moving RMS over one trajectory period back within 2× its
pre-change value -- and the final-period RMS). Tables: :func:`fl_drake.reporting.iiwa.payload_table`; figure:
:func:`fl_drake.plotting.plot_payload_change`. The learned controller re-adapts through its pairing's estimate of
the inertia error and its learner's trust region (:class:`~fl_drake.config.ResidualLearningConfig`
``inertia_memory_s``, ``inertia_excitation``, ``extrapolation_limit``); the grid of masses, places and seeds is
``benchmarks/bench_payload.py`` (``docs/results/bench_payload.json``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from fl_drake import _validation as v
from fl_drake.config.payload import Payload
from fl_drake.experiments.iiwa_baselines import BASELINES, baseline_config
from fl_drake.experiments.iiwa_results import IiwaComparison
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking

__all__ = ["PAYLOAD_CONTROLLERS", "run_iiwa_payload"]

PAYLOAD_CONTROLLERS = BASELINES
"""Controllers of the payload experiment (every baseline label), in table order."""


def run_iiwa_payload(config: IiwaTrackingConfig | None = None, payload: Payload | None = None,
                     controllers: Sequence[str] = PAYLOAD_CONTROLLERS,
                     progress: Callable[[str, float], None] | None = None) -> IiwaComparison:
    """Run every controller with the same payload change.

    Parameters
    ----------
    config : IiwaTrackingConfig, optional
        Task, sensing, mismatch, seed, duration; default ``IiwaTrackingConfig()`` (20 s). Its payload is replaced.
    payload : Payload, optional
        Default ``Payload()`` (2 kg at (0, 0, 0.05) m in the flange frame, attached at 10 s).
    controllers : sequence of str
        Baseline labels (:data:`fl_drake.experiments.iiwa_baselines.BASELINES`) to run.
    progress : callable, optional
        ``progress(controller, fraction)``.

    Returns
    -------
    IiwaComparison
        By controller; ``results[c].payload`` holds the metrics around the change.
    """
    config = IiwaTrackingConfig() if config is None else v.instance("run_iiwa_payload", "config", config,
                                                                    IiwaTrackingConfig)
    payload = Payload() if payload is None else v.instance("run_iiwa_payload", "payload", payload, Payload)
    period = config.trajectory.base_period_s
    if not period <= payload.attach_at_s <= config.duration_s - period:
        raise v.fail("run_iiwa_payload", "payload", f"an attach time with a trajectory period ({period:g} s) "
                     f"before it and after it in the {config.duration_s:g}-s run", payload.attach_at_s)
    base = replace(config, payload=payload)
    configs = {label: baseline_config(base, label) for label in controllers}
    results = {}
    for label, run in configs.items():
        callback = None if progress is None else (lambda f, name=label: progress(name, f))
        results[label] = run_iiwa_tracking(run, callback)
    return IiwaComparison(results=results)
