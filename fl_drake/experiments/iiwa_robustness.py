"""The iiwa robustness grid: one condition varied at a time, nominal / learned / oracle at every point.

:func:`iiwa_robustness_points` lists the points of the grid (issue 10 §4) around a base config, each a picklable
:class:`~fl_drake.experiments.IiwaTrackingConfig` per controller; :func:`iiwa_robustness_configs` flattens them for
:func:`fl_drake.robustness.run_sweep`, and :func:`summarize_iiwa_robustness` turns the sweep's records back into one
row per point: nominal/learned and learned/oracle (final-period RMS, min / median / max over the moving joints).

Conditions (:data:`CONDITIONS`; the stated ones change the sensor-aware defaults, the disturbances do not):

==================  =====================================================  ========================================
condition           values                                                 how
==================  =====================================================  ========================================
``mismatch``        0, 0.1, 0.2, 0.3, 0.4, 0.5                             nominal-model error (stated by nobody)
``encoder_bits``    12, 14, 16, 18, 20, 22, 24                             ``sensing.encoder_bits`` (stated)
``delay_ms``        0, 1, 2, 3, 4, 5                                       ``Disturbances.delay_s`` (not told)
``torque_noise``    0, 0.1, 0.3, 1, 3 N·m                                  ``Disturbances.torque_noise_std``
``friction_scale``  0, 0.5, 1, 2, 3 × :meth:`FrictionParameters.iiwa_default`  ``friction`` of the true plant
``payload_kg``      0, 0.5, 1, 2, 4 kg                                     :class:`~fl_drake.Payload` (5 cm beyond
                                                                           the flange) picked up at half the run,
                                                                           unknown to all but the oracle
==================  =====================================================  ========================================

``quick=True`` keeps the ends and the middle of every range and shortens the runs to 8 s.

Measured (``python benchmarks/bench_robustness.py --robots iiwa --no-speedup``; default task, 20 s, seed 0, 20 %
mismatch unless varied; nominal/learned and learned/oracle, min – max over joints 1–6): mismatch 0.1–0.5: 61–1000,
learned within 1.07× of the oracle; stated encoders of 18–22 bit: ≥ 114, learned/oracle ≤ 1.34; 24 bit: 24–123,
learned/oracle 2.9–6.5 (the learner's trust region, widened by the targets' quantisation noise, no longer pins the
prediction to the newest sample: 1.3–2.4 pinned); 12–16 bit: 8.6–397, learned/oracle up to 27–35 on a joint, where
the rule's window smooths the task's accelerations too; an *unannounced* delay of 1–5 ms (the pairing's delay
search): 3.5–84, learned/oracle ≤ 1.43 / 1.57 / 1.63 / 1.67 / 1.69 at 1–5 ms; white torque noise of 0.1 / 0.3 / 1 /
3 N·m: 10–80 / 2.4–19 / 1.6–6 / 1.3–2.2, learned/oracle ≤ 3.1 / 4.5 / 4.0 / 4.0 (pinned to the newest sample it was
≤ 0.91: the narrow region acted as a time-delay estimate of the noise -- and diverged through LCM); stated friction
× 0.5–3: 45–348, far better than the oracle, which does not know it; a payload of 0.5–4 kg picked up at 10 s:
119–1950, learned/oracle ≤ 1.07 / 1.10 / 1.36 / 1.38 at 0.5 / 1 / 2 / 4 kg (final period).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from fl_drake import _validation as v
from fl_drake.config.payload import Payload
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig
from fl_drake.world.joint_friction import FrictionParameters

__all__ = ["CONDITIONS", "ROBUSTNESS_CONTROLLERS", "RobustnessPoint", "iiwa_robustness_configs",
           "iiwa_robustness_points", "summarize_iiwa_robustness"]

CONDITIONS: Mapping[str, tuple[float, ...]] = {
    "mismatch": (0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
    "encoder_bits": (12, 14, 16, 18, 20, 22, 24),
    "delay_ms": (0.0, 1.0, 2.0, 3.0, 4.0, 5.0),
    "torque_noise": (0.0, 0.1, 0.3, 1.0, 3.0),
    "friction_scale": (0.0, 0.5, 1.0, 2.0, 3.0),
    "payload_kg": (0.0, 0.5, 1.0, 2.0, 4.0),
}
"""Condition → swept values (units in the module docstring)."""
ROBUSTNESS_CONTROLLERS = ("nominal", "learned", "oracle")
_MOVING = 6  # joints 1-6 move on the default task


@dataclass(frozen=True)
class RobustnessPoint:
    """One point of the grid: a condition, its value and the config of each controller.

    Attributes
    ----------
    condition : str
        A key of :data:`CONDITIONS`.
    value : float
        Its value at this point.
    configs : Mapping[str, IiwaTrackingConfig]
        Controller → run config.
    """

    condition: str
    value: float
    configs: Mapping[str, IiwaTrackingConfig]


def _at(base: IiwaTrackingConfig, condition: str, value: float) -> IiwaTrackingConfig:
    if condition == "mismatch":
        return replace(base, mismatch=float(value))
    if condition == "encoder_bits":
        return replace(base, sensing=replace(base.sensing, encoder_bits=int(value)))
    if condition == "delay_ms":
        return replace(base, disturbances=replace(base.disturbances, delay_s=1e-3 * value))
    if condition == "torque_noise":
        return replace(base, disturbances=replace(base.disturbances, torque_noise_std=float(value)))
    if condition == "payload_kg":
        return replace(base, payload=None if value == 0 else Payload(mass_kg=float(value),
                                                                     attach_at_s=0.5 * base.duration_s))
    friction = FrictionParameters.iiwa_default()
    return replace(base, friction=False if value == 0 else FrictionParameters(
        tuple(value * b for b in friction.viscous), tuple(value * c for c in friction.coulomb),
        friction.smoothing_velocity))


def iiwa_robustness_points(base: IiwaTrackingConfig | None = None, quick: bool = False,
                           conditions: Sequence[str] = tuple(CONDITIONS),
                           controllers: Sequence[str] = ROBUSTNESS_CONTROLLERS) -> list[RobustnessPoint]:
    """The grid around ``base`` (see the module docstring).

    Parameters
    ----------
    base : IiwaTrackingConfig, optional
        Default ``IiwaTrackingConfig()`` (20 s; 8 s with ``quick``).
    quick : bool
        Three values per condition and 8-s runs.
    conditions : sequence of str
        Keys of :data:`CONDITIONS`.
    controllers : sequence of str
        Controllers run at every point.
    """
    quick = v.boolean("iiwa_robustness_points", "quick", quick)
    if base is None:
        base = IiwaTrackingConfig(duration_s=8.0 if quick else 20.0)
    v.instance("iiwa_robustness_points", "base", base, IiwaTrackingConfig)
    points = []
    for condition in conditions:
        if condition not in CONDITIONS:
            raise v.fail("iiwa_robustness_points", "conditions", f"names in {tuple(CONDITIONS)}", condition)
        values = CONDITIONS[condition]
        if quick:
            values = (values[0], values[len(values) // 2], values[-1])
        for value in values:
            config = _at(base, condition, value)
            points.append(RobustnessPoint(condition, float(value),
                                          {c: replace(config, controller=c) for c in controllers}))
    return points


def iiwa_robustness_configs(points: Sequence[RobustnessPoint]) -> list[IiwaTrackingConfig]:
    """The configs of ``points`` in order (point by point, controller by controller), for ``run_sweep``.

    Parameters
    ----------
    points : sequence of RobustnessPoint
        The grid (:func:`iiwa_robustness_points`).
    """
    return [config for point in points for config in point.configs.values()]


def summarize_iiwa_robustness(records: Sequence[object], points: Sequence[RobustnessPoint]) -> list[dict]:
    """One row per point from the records of ``run_sweep(iiwa_robustness_configs(points))``.

    Parameters
    ----------
    records : sequence of SweepRecord
        In the order of :func:`iiwa_robustness_configs` (``record.result`` = ``TrackingResult.metrics()``).
    points : sequence of RobustnessPoint
        The grid the records were run from.

    Returns
    -------
    list of dict
        ``condition``, ``value``, ``nominal_over_learned`` and ``learned_over_oracle`` (each ``(min, median,
        max)`` over joints 1-6, or None when a run failed), ``learned_real_time_factor`` and ``errors`` (the
        failures' messages).
    """
    configs = iiwa_robustness_configs(points)
    if len(records) != len(configs):
        raise v.fail("summarize_iiwa_robustness", "records", f"{len(configs)} records (one per config)",
                     f"{len(records)} records")
    rows, i = [], 0
    for point in points:
        finals, errors, rtf = {}, [], None
        for controller in point.configs:
            record = records[i]
            i += 1
            if record.error is not None:
                errors.append(f"{controller}: {record.error.type}: {record.error.message}")
                continue
            finals[controller] = np.asarray(record.result["final_period_rms_error"])[:_MOVING]
            if controller == "learned":
                rtf = record.result["real_time_factor"]
        rows.append({"condition": point.condition, "value": point.value,
                     "nominal_over_learned": _spread(finals, "nominal", "learned"),
                     "learned_over_oracle": _spread(finals, "learned", "oracle"),
                     "learned_real_time_factor": rtf, "errors": errors})
    return rows


def _spread(finals: dict, numerator: str, denominator: str) -> tuple[float, float, float] | None:
    if numerator not in finals or denominator not in finals:
        return None
    ratio = finals[numerator] / np.maximum(finals[denominator], 1e-12)
    return float(ratio.min()), float(np.median(ratio)), float(ratio.max())
