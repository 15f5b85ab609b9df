"""The Pendubot robustness grids of the RealAIGym / DFKI benchmark (robustness v2) as picklable run configs.

One condition varies at a time over 21 values (``benchmarks.md`` §1): the true plant's ``m1r1, I1, m2r2, m2, I2``
× [0.75, 1.25], rotor inertia Ir 0 → 1e-4 kg·m² (gear ratio 6), damping b ∈ [−0.1, 0.1] N·m·s/rad and Coulomb
friction cf ∈ [−0.2, 0.2] N·m on both joints, velocity noise σ 0 → 0.5 rad/s, torque noise σ 0 → 1.1 N·m, torque
response k 0.1 → 2.0, delay 0 → 0.04 s (whole control periods: each value is rounded to the nearest period), and 50
runs of 3 Gaussian torque pulses per joint (σ ∈ [0.05, 0.1] s, |a| ∈ [0.5, 5] N·m; the elbow's are dropped, as
DFKI's pendubot plant multiplies them by B = diag(1, 0): see :mod:`fl_drake.config.disturbances`). A run succeeds
when its final state is within (0.35, 0.35, 1, 1) of the goal; a condition's score is its success fraction, the
overall score their mean. Five variants:

* ``"online"`` -- the learned policy's plan with the online ε_a on (:class:`~fl_drake.experiments.PolicyTrialConfig`);
* ``"frozen"`` -- the same with ε_a frozen;
* ``"online_any_start"``, ``"frozen_any_start"`` -- the same two with the policy's any-start controller (its plan
  library, :class:`~fl_drake.controller.LibraryStabilizer`: it swings the robot up again from where a pulse or an
  unmodelled effect threw it; ``PolicyTrialConfig(any_start=True)``);
* ``"relearn"`` -- the full learning loop on each perturbed plant (success within ``max_iterations`` trials, and how
  many it needed), from a :class:`~fl_drake.experiments.PendubotSwingUpConfig`.

:func:`robustness_points` returns the :class:`RobustnessPoint` list for :func:`fl_drake.robustness.run_sweep` (runner
:func:`run_robustness_point`); :func:`summarize_robustness` turns the sweep's records into fractions per condition.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from fl_drake import _validation as v
from fl_drake.analysis import BENCHMARK_T_FINAL
from fl_drake.choices import RobustnessCondition, RobustnessVariant, values
from fl_drake.config.disturbances import (
    PENDUBOT_SCALING_NAMES,
    Disturbances,
    dfki_coulomb_friction,
    random_torque_pulses,
)
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import run_pendubot_swingup
from fl_drake.experiments.pendubot_policy import PolicyTrialConfig, run_policy_trial_config
from fl_drake.models import PendubotParameters

__all__ = [
    "CONDITIONS",
    "VARIANTS",
    "RobustnessCondition",
    "RobustnessPoint",
    "RobustnessVariant",
    "dfki_learning_config",
    "condition_disturbances",
    "robustness_points",
    "run_robustness_point",
    "summarize_robustness",
]

VARIANTS = values(RobustnessVariant)
"""The variants' names."""
_NUM_VALUES = 21
_NUM_PULSE_RUNS = 50
_GEAR_RATIO = 6.0
_SWEEPS: dict[str, tuple[float, float]] = {
    **{name: (0.75, 1.25) for name in PENDUBOT_SCALING_NAMES},
    "rotor_inertia": (0.0, 1e-4), "damping": (-0.1, 0.1), "coulomb_friction": (-0.2, 0.2),
    "velocity_noise": (0.0, 0.5), "torque_noise": (0.0, 1.1), "torque_response": (0.1, 2.0), "delay": (0.0, 0.04),
}
CONDITIONS: tuple[str, ...] = values(RobustnessCondition)
"""The conditions' names."""


def _values(condition: str, count: int) -> np.ndarray:
    if condition == "pulses":
        return np.arange(count, dtype=float)
    low, high = _SWEEPS[condition]
    return np.linspace(low, high, count)


def condition_disturbances(condition: RobustnessCondition | str, value: float, period_s: float = 1e-3,
                           seed: int = 0) -> Disturbances:
    """The :class:`~fl_drake.Disturbances` of one point of a condition.

    Parameters
    ----------
    condition : RobustnessCondition
        One of :data:`CONDITIONS`.
    value : float
        The condition's value (a factor, σ, k, seconds, ...); for ``"pulses"`` the run index (its pulse seed).
    period_s : float
        Control period [s] (the delay is rounded to whole periods).
    seed : int
        Noise seed of the run.
    """
    o = "condition_disturbances"
    condition = v.choice(o, "condition", condition, RobustnessCondition).value
    value = v.real(o, "value", value)
    if condition in PENDUBOT_SCALING_NAMES:
        return Disturbances(plant_scaling={condition: value}, seed=seed)
    fields = {"rotor_inertia": {"rotor_inertia": value, "gear_ratio": _GEAR_RATIO}, "damping": {"damping": value},
              "coulomb_friction": {"coulomb_friction": dfki_coulomb_friction(value)},
              "velocity_noise": {"velocity_noise_std": value},
              "torque_noise": {"torque_noise_std": value}, "torque_response": {"torque_response": value},
              "delay": {"delay_s": round(value / period_s) * period_s}}
    if condition == "pulses":
        pulses = random_torque_pulses(int(value), num_joints=2, per_joint=3, duration_s=BENCHMARK_T_FINAL,
                                      joints=(0,))
        return Disturbances(pulses=pulses, seed=seed)
    return Disturbances(**fields[condition], seed=seed)


@dataclass(frozen=True)
class RobustnessPoint:
    """One run of a robustness grid (picklable, JSON-convertible).

    Parameters
    ----------
    variant : RobustnessVariant
        ``"online"``, ``"frozen"`` or ``"relearn"``.
    condition : RobustnessCondition
        One of :data:`CONDITIONS`.
    value : float
        The condition's value (for ``"pulses"``: the run index).
    trial : PolicyTrialConfig or None
        The policy trial (``"online"``, ``"frozen"``).
    learning : PendubotSwingUpConfig or None
        The learning run (``"relearn"``).
    """

    variant: RobustnessVariant
    condition: RobustnessCondition
    value: float
    trial: PolicyTrialConfig | None = None
    learning: PendubotSwingUpConfig | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "variant", v.choice(o, "variant", self.variant, RobustnessVariant))
        object.__setattr__(self, "condition", v.choice(o, "condition", self.condition, RobustnessCondition))
        object.__setattr__(self, "value", v.real(o, "value", self.value))
        relearn = self.variant == RobustnessVariant.RELEARN
        v.instance(o, "trial", self.trial, PolicyTrialConfig, optional=True)
        v.instance(o, "learning", self.learning, PendubotSwingUpConfig, optional=True)
        if (self.learning is None) == relearn or (self.trial is None) != relearn:
            raise v.fail(o, "trial" if not relearn else "learning",
                         "a PolicyTrialConfig for online/frozen, a PendubotSwingUpConfig for relearn", self)


def dfki_learning_config(seed: int = 0) -> PendubotSwingUpConfig:
    """The benchmark's learning run: the DFKI C.0 robot (6 N·m) at 30 % mismatch, 5 trials at most.

    Parameters
    ----------
    seed : int
        Seed of the nominal model's perturbation (>= 0).
    """
    return PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), mismatch=0.3, seed=seed,
                                 max_iterations=5)


def robustness_points(variant: RobustnessVariant | str, *, policy_path: str | None = None,
                      learning: PendubotSwingUpConfig | None = None, conditions: Sequence[str] = CONDITIONS,
                      num_values: int = _NUM_VALUES, num_pulse_runs: int = _NUM_PULSE_RUNS) -> list[RobustnessPoint]:
    """The run configs of one variant of the robustness grid.

    Parameters
    ----------
    variant : RobustnessVariant
        ``"online"``, ``"frozen"``, ``"online_any_start"`` or ``"frozen_any_start"`` (need ``policy_path``) or
        ``"relearn"``.
    policy_path : str, optional
        A saved :class:`~fl_drake.experiments.SwingUpPolicy` (learned on the DFKI C.0 robot at 30 % mismatch for the
        benchmark's protocol; with a plan library for the any-start variants); it is run on each perturbed plant.
    learning : PendubotSwingUpConfig, optional
        The learning run repeated on each perturbed plant (its ``disturbances`` are replaced per point); default
        :func:`dfki_learning_config`.
    conditions : sequence of str
        Subset of :data:`CONDITIONS` (all by default).
    num_values : int
        Values per swept condition (the benchmark: 21), >= 2.
    num_pulse_runs : int
        Runs of the ``"pulses"`` condition (the benchmark: 50), >= 1.
    """
    o = "robustness_points"
    variant = v.choice(o, "variant", variant, RobustnessVariant)
    num_values = v.integer(o, "num_values", num_values, 2)
    num_pulse_runs = v.integer(o, "num_pulse_runs", num_pulse_runs, 1)
    if variant == RobustnessVariant.RELEARN:
        learning = dfki_learning_config() if learning is None else learning
        v.instance(o, "learning", learning, PendubotSwingUpConfig)
        period = learning.period_s
    else:
        if policy_path is None:
            raise v.fail(o, "policy_path", "a saved policy directory for the online / frozen / any-start variants",
                     None)
        base = PolicyTrialConfig(policy_path=str(policy_path),
                                 learn_online=variant in (RobustnessVariant.ONLINE, RobustnessVariant.ONLINE_ANY_START),
                                 any_start=variant in (RobustnessVariant.ONLINE_ANY_START,
                                                       RobustnessVariant.FROZEN_ANY_START))
        period = 1e-3
    points = []
    for condition in conditions:
        condition = v.choice(o, "conditions", condition, RobustnessCondition)
        for value in _values(condition, num_pulse_runs if condition == "pulses" else num_values):
            d = condition_disturbances(condition, float(value), period)
            if variant == RobustnessVariant.RELEARN:
                run = {"learning": replace(learning, disturbances=d)}
            else:
                run = {"trial": base.with_disturbances(d)}
            points.append(RobustnessPoint(variant=variant, condition=condition, value=float(value), **run))
    return points


def run_robustness_point(point: RobustnessPoint) -> dict[str, object]:
    """Runner of :class:`RobustnessPoint` for :func:`fl_drake.robustness.run_sweep`.

    Parameters
    ----------
    point : RobustnessPoint
        The run.

    Returns
    -------
    dict
        ``variant``, ``condition``, ``value``, ``success`` -- what the robustness score counts: for ``"online"`` /
        ``"frozen"`` the trial's ``benchmark_success`` (the benchmark's final-state criterion), for ``"relearn"``
        the learning run's ``success`` (the loop's criterion met within ``max_iterations``) --, and the trial's
        summary (``trial``) or the learning run's (``iterations_to_success``, ``learning``).
    """
    v.instance("run_robustness_point", "point", point, RobustnessPoint)
    head = {"variant": str(point.variant), "condition": str(point.condition), "value": point.value}
    if point.trial is not None:
        trial = run_policy_trial_config(point.trial)
        return {**head, "success": trial["benchmark_success"], "trial": trial}
    result = run_pendubot_swingup(point.learning)
    summary = result.summary()
    return {**head, "success": result.success, "iterations_to_success": result.iterations_to_success,
            "learning": summary}


def summarize_robustness(records: Sequence[object]) -> dict[str, object]:
    """Success fraction per condition and their mean from the records of one variant's sweep.

    Parameters
    ----------
    records : sequence
        :class:`fl_drake.robustness.SweepRecord` s (or their ``result`` dicts); a failed point (``error``) counts as
        a failure.

    Returns
    -------
    dict
        ``fractions`` (condition → fraction), ``counts`` (condition → [successes, runs]), ``score`` (mean of the
        fractions), ``errors`` (points that raised) and, for ``"relearn"``, ``trials`` (condition → trials needed
        by each successful run).
    """
    counts: dict[str, list[int]] = {}
    trials: dict[str, list[int]] = {}
    errors = 0
    for record in records:
        result = record if isinstance(record, Mapping) else getattr(record, "result", None)
        config = None if isinstance(record, Mapping) else getattr(record, "config", None)
        if result is None:
            errors += 1
            if not isinstance(config, RobustnessPoint):
                continue
            result = {"condition": config.condition, "success": False}
        entry = counts.setdefault(str(result["condition"]), [0, 0])
        entry[0] += int(bool(result["success"]))
        entry[1] += 1
        if result.get("iterations_to_success") is not None:
            trials.setdefault(str(result["condition"]), []).append(int(result["iterations_to_success"]))
    fractions = {c: s / n for c, (s, n) in counts.items()}
    score = float(np.mean(list(fractions.values()))) if fractions else float("nan")
    out: dict[str, object] = {"fractions": fractions, "counts": counts, "score": score, "errors": errors}
    if trials:
        out["trials"] = trials
    return out
