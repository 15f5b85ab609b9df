"""Baselines side by side: PD, nominal FL, Drake's C++ IDC, Slotine–Li adaptive, learned FL (both GP inputs), oracle.

:func:`run_iiwa_baselines` runs every controller of :data:`BASELINES` on the same task, mismatch and seed for each
scenario of :data:`BASELINE_SCENARIOS` -- ideal sensing; a 20-bit encoder with unmodeled friction; a payload
attached mid-run -- and returns one :class:`~fl_drake.experiments.iiwa_results.IiwaComparison` per scenario (the
table: :func:`fl_drake.reporting.iiwa.baselines_table`).

* ``pd``: PD with nominal gravity compensation (the FL gains, scaled by ``diag M̂(q_0)``);
* ``nominal``: FL on the mismatched model, ε = 0 (C++ blocks);
* ``drake_idc``: Drake's own ``InverseDynamicsController`` on the same mismatched model
  (:func:`fl_drake.controller.drake_idc.make_drake_idc`) -- the same law as ``nominal``, Drake's implementation;
* ``adaptive``: Slotine–Li adaptive computed torque on the inertial-parameter regressor
  (:class:`~fl_drake.controller.adaptive_computed_torque.AdaptiveComputedTorqueController`, its default gains
  Λ = 40 1/s, K_D = Λ diag M̂(q_0), Γ = 3 -- one set, chosen on the ideal-sensing seed-0 scenario by
  ``benchmarks/bench_adaptive_gains.py`` -- with a dead zone on s sized from the stated sensor and a per-body
  parameter box; note Λ = 40 is a loop 4× stiffer than the FL's poles at −10 rad/s);
* ``learned``: FL + online GP, input ``(q, q̇, u)`` (the default); ``learned_measured``: the paper's input
  ``(q, q̇, q̈)``, everything else the same sensor-aware settings;
* ``oracle``: FL on the true inertial model (friction stays unmodeled; the payload becomes known when it attaches).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, Controller
from fl_drake.config import SensingConfig
from fl_drake.config.payload import Payload
from fl_drake.experiments.iiwa_results import IiwaComparison
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking

__all__ = ["BASELINES", "BASELINE_SCENARIOS", "baseline_config", "run_iiwa_baselines"]

BASELINES = ("pd", "nominal", "drake_idc", "adaptive", "learned", "learned_measured", "oracle")
"""Labels of the compared controllers, in table order."""

BASELINE_SCENARIOS: Mapping[str, Mapping[str, object]] = {
    "ideal": {},
    "20bit_friction": {"sensing": SensingConfig(encoder_bits=20), "friction": True},
    "payload": {"payload": Payload()},
}
"""Scenario name → the IiwaTrackingConfig fields it sets (the payload attaches half-way through the run)."""


def _scenario(base: IiwaTrackingConfig, name: str) -> IiwaTrackingConfig:
    fields = dict(BASELINE_SCENARIOS[name])
    if "payload" in fields:
        fields["payload"] = replace(fields["payload"], attach_at_s=0.5 * base.duration_s)
    return replace(base, **fields)


def baseline_config(base: IiwaTrackingConfig, label: str) -> IiwaTrackingConfig:
    """The config of one baseline label on ``base`` (``learned_measured``: learned with the paper's GP input).

    Parameters
    ----------
    base : IiwaTrackingConfig
        Shared settings.
    label : str
        One of :data:`BASELINES`.
    """
    if label not in BASELINES:
        raise v.fail("baseline_config", "label", f"one of {BASELINES}", label)
    if label == "learned_measured":
        return replace(base, controller=Controller.LEARNED,
                       learning=replace(base.learning, acceleration_input=AccelerationInput.MEASURED))
    return replace(base, controller=label)


def run_iiwa_baselines(base: IiwaTrackingConfig | None = None, scenarios: Sequence[str] = tuple(BASELINE_SCENARIOS),
                       labels: Sequence[str] = BASELINES,
                       progress: Callable[[str, str, float], None] | None = None) -> dict[str, IiwaComparison]:
    """Every baseline in every scenario (see the module docstring).

    Parameters
    ----------
    base : IiwaTrackingConfig, optional
        Task, mismatch, seed, duration; default ``IiwaTrackingConfig()`` (20 s, 20 % mismatch, seed 0).
    scenarios : sequence of str
        Keys of :data:`BASELINE_SCENARIOS`.
    labels : sequence of str
        Controllers (:data:`BASELINES`).
    progress : callable, optional
        ``progress(scenario, label, fraction)``.

    Returns
    -------
    dict[str, IiwaComparison]
        By scenario.
    """
    base = IiwaTrackingConfig() if base is None else v.instance("run_iiwa_baselines", "base", base,
                                                                IiwaTrackingConfig)
    for name in scenarios:
        if name not in BASELINE_SCENARIOS:
            raise v.fail("run_iiwa_baselines", "scenarios", f"names in {tuple(BASELINE_SCENARIOS)}", name)
    for label in labels:
        baseline_config(base, label)
    out = {}
    for name in scenarios:
        scenario = _scenario(base, name)
        results = {}
        for label in labels:
            callback = None if progress is None else (lambda f, s=name, c=label: progress(s, c, f))
            results[label] = run_iiwa_tracking(baseline_config(scenario, label), callback)
        out[name] = IiwaComparison(results=results)
    return out
