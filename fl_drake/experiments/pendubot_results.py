"""Results of the Pendubot swing-up and the success metrics of one trial (numpy only, no simulation).

* :class:`TrialRecord` -- the logs of one executed trial at the control period;
* :func:`evaluate_trial` -- tracking errors, the loop's ``success`` (the
  :class:`~fl_drake.experiments.pendubot_settings.SuccessCriteria`: goal tolerances at the plan's end, then the tip
  kept above ``height_fraction``·(l1 + l2) to the end of the record), the benchmark's ``benchmark_success``
  (:func:`~fl_drake.analysis.benchmark_final_state_success`, (0.35, 0.35, 1, 1) at t = 10 s) and the leaderboard
  criteria and v2 score of the executed true trajectory (:func:`~fl_drake.analysis.leaderboard_scores`, on the
  benchmark's 2-ms grid over 10 s);
* :class:`IterationResult` (one trial of the learning loop) and :class:`SwingUpResult` (the loop).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from fl_drake.analysis import (
    BENCHMARK_T_FINAL,
    LeaderboardScores,
    benchmark_final_state_success,
    leaderboard_scores,
)
from fl_drake.controller.trajectory_stabilizer import wrap_angle
from fl_drake.experiments.pendubot_settings import SuccessCriteria
from fl_drake.models import PendubotParameters
from fl_drake.planning.plan import SwingUpPlan

__all__ = ["IterationResult", "SwingUpResult", "TrialOutcome", "TrialRecord", "evaluate_trial", "failed_iteration"]

_SUCCESS_DOC = ("The loop's criterion (:class:`~fl_drake.experiments.pendubot_settings.SuccessCriteria`): within the "
                "goal tolerances at the plan's end, then the tip above ``height_fraction``·(l1 + l2) to the end of "
                "the record.")
_BENCHMARK_DOC = ("The DFKI robustness benchmark's criterion: the state at t = 10 s within (0.35, 0.35, 1, 1) of the "
                  "goal (False for a record shorter than the 10-s window).")


@dataclass(frozen=True)
class TrialRecord:
    """The logs of one trial, one row per control period from t = 0.

    Attributes
    ----------
    times : numpy.ndarray
        (N,) [s].
    states : numpy.ndarray
        (N, 4) true plant state (q1, q2, q̇1, q̇2) [rad, rad/s].
    measured : numpy.ndarray
        (N, 2) positions the estimator received [rad].
    torque : numpy.ndarray
        (N,) commanded (saturated) torque of the actuated joint (the shoulder of the Pendubot, the elbow of the
        acrobot), applied over [t_k, t_k+1) [N·m].
    residual : numpy.ndarray
        (N,) ε_a acting [N·m].
    reference : numpy.ndarray
        (N, 4) the stabilizer's reference (plan, then the goal).
    saturated : numpy.ndarray
        (N,) 1.0 where the torque was clipped.
    """

    times: np.ndarray
    states: np.ndarray
    measured: np.ndarray
    torque: np.ndarray
    residual: np.ndarray
    reference: np.ndarray
    saturated: np.ndarray

    @classmethod
    def empty(cls) -> TrialRecord:
        """A record of no samples (a trial that was never run)."""
        return cls(times=np.zeros(0), states=np.zeros((0, 4)), measured=np.zeros((0, 2)), torque=np.zeros(0),
                   residual=np.zeros(0), reference=np.zeros((0, 4)), saturated=np.zeros(0))


@dataclass(frozen=True, kw_only=True)
class TrialOutcome:
    """The metrics of one trial (see :func:`evaluate_trial`).

    Attributes
    ----------
    tracking_rms, tracking_max : numpy.ndarray
        (2,) RMS / max |q − q_ref| over the plan [rad] (wrapped).
    final_state_error : numpy.ndarray
        (4,) x(T) − x_goal at the plan's end (positions wrapped); inf if the record ends before T.
    min_tip_height : float
        Lowest tip height from T to the end of the record [m] (−inf if the record ends early).
    reached_goal, balanced : bool
        Goal tolerances met at T; tip above the threshold from T to the planned end.
    success : bool
        Both: the loop's criterion (:class:`~fl_drake.experiments.pendubot_settings.SuccessCriteria`).
    benchmark_success : bool
        The DFKI robustness benchmark's criterion: the state at t = 10 s within (0.35, 0.35, 1, 1) of (π, 0, 0, 0)
        (False for a record shorter than the 10-s window).
    saturation_fraction : float
        Fraction of steps with a clipped torque.
    leaderboard : LeaderboardScores or None
        v2 criteria and score of the executed true trajectory (None for an empty record).
    """

    tracking_rms: np.ndarray
    tracking_max: np.ndarray
    final_state_error: np.ndarray
    min_tip_height: float
    reached_goal: bool
    balanced: bool
    success: bool
    benchmark_success: bool
    saturation_fraction: float
    leaderboard: LeaderboardScores | None

    @classmethod
    def none(cls, final_state_error: float = math.inf) -> TrialOutcome:
        """The outcome of no trial (an empty record, or planning failed): every criterion False.

        Parameters
        ----------
        final_state_error : float
            Value of the (4,) final-state error (inf: the record ended early; nan: no trial was run).
        """
        nan2 = np.full(2, np.nan)
        return cls(tracking_rms=nan2, tracking_max=nan2.copy(), final_state_error=np.full(4, final_state_error),
                   min_tip_height=-math.inf, reached_goal=False, balanced=False, success=False,
                   benchmark_success=False, saturation_fraction=0.0, leaderboard=None)


def evaluate_trial(record: TrialRecord, plan_duration: float, *, planned_end: float, goal: tuple[float, ...],
                   true_parameters: PendubotParameters, criteria: SuccessCriteria | None = None,
                   actuated_joint: int = 0) -> TrialOutcome:
    """Tracking errors, the loop's success, the benchmark's success and the v2 leaderboard score of one trial.

    Warns (``UserWarning``) when the trial was run for less than the benchmark's 10-s window: its
    ``benchmark_success`` is then False and its leaderboard score 0 whatever it did.

    Parameters
    ----------
    record : TrialRecord
        The trial.
    plan_duration : float
        T [s]: the plan ends and the goal regulator takes over.
    planned_end : float
        The time the trial was meant to run to [s] (a record ending earlier than one period before it diverged).
    goal : tuple of float
        (4,) goal state.
    true_parameters : PendubotParameters
        The true Pendubot (l1, l2 of the tip height).
    criteria : SuccessCriteria, optional
        The loop's success criterion; None = ``SuccessCriteria()``.
    actuated_joint : int
        The joint ``record.torque`` acts on (0 = shoulder, the Pendubot; 1 = elbow, the acrobot): the leaderboard's
        energy pairs it with that joint's motion.
    """
    criteria = SuccessCriteria() if criteria is None else criteria
    times, actual = record.times, record.states
    if planned_end < BENCHMARK_T_FINAL - 1e-9:
        warnings.warn(f"the trial record is {planned_end:g} s long, shorter than the benchmark's "
                      f"{BENCHMARK_T_FINAL:g}-s window: benchmark_success is False and the v2 leaderboard score 0",
                      UserWarning, stacklevel=3)
    if times.size < 2:
        return TrialOutcome.none()
    T = float(plan_duration)
    in_plan = times <= T + 1e-9
    error = wrap_angle(actual[:, :2] - record.reference[:, :2])
    ended = times[-1] >= planned_end - 2.0 * (times[1] - times[0])
    final = np.full(4, np.inf)
    if times[-1] >= T - 1e-9:
        final = actual[int(np.searchsorted(times, T - 1e-9))] - np.asarray(goal, dtype=float)
        final[:2] = wrap_angle(final[:2])
    reached = bool(np.all(np.abs(final[:2]) <= criteria.position_tolerance)
                   and np.all(np.abs(final[2:]) <= criteria.velocity_tolerance))
    p = true_parameters
    tip = -p.l1 * np.cos(actual[:, 0]) - p.l2 * np.cos(actual[:, 0] + actual[:, 1])
    after = times >= T - 1e-9
    min_tip = float(tip[after].min()) if ended and after.any() else -math.inf
    balanced = bool(ended and min_tip >= criteria.height_fraction * (p.l1 + p.l2))
    window_ok = times[-1] >= BENCHMARK_T_FINAL - 1e-9
    bench = bool(window_ok and benchmark_final_state_success(
        [np.interp(BENCHMARK_T_FINAL, times, actual[:, i]) for i in range(4)]))
    scores = leaderboard_scores(times, actual, record.torque, p.l1, p.l2, version="v2", actuated_joint=actuated_joint)
    return TrialOutcome(
        tracking_rms=np.sqrt(np.mean(error[in_plan] ** 2, axis=0)), tracking_max=np.max(np.abs(error[in_plan]), axis=0),
        final_state_error=final, min_tip_height=min_tip, reached_goal=reached, balanced=balanced,
        success=reached and balanced, benchmark_success=bench,
        saturation_fraction=float(np.mean(record.saturated)) if record.saturated.size else 0.0, leaderboard=scores)


@dataclass(frozen=True, kw_only=True)
class IterationResult:
    """One trial of the learning loop: its plan, its logs (``record``) and its metrics (``outcome``).

    ``times``, ``actual``, ``torque``, ``success``, ``benchmark_success`` and ``leaderboard`` read the record and
    the outcome; every other log and metric is in ``record`` (:class:`TrialRecord`) and ``outcome``
    (:class:`TrialOutcome`).

    Attributes
    ----------
    iteration : int
        1-based.
    plan : SwingUpPlan or None
        The executed plan (None if planning failed).
    planning_error : str or None
        The PlanningError message when planning failed.
    planner_time : float
        Wall time of the planner [s].
    record : TrialRecord
        The trial's logs (empty if planning failed).
    outcome : TrialOutcome
        Its metrics.
    num_passive_points : int
        ε_u dataset size used by this iteration's plan.
    planner_fallback : bool
        True if no plan was found with the dense torque bound and the executed plan bounds it at the knots only.
    nominal_parameters : PendubotParameters or None
        The controller's and planner's model of this trial (refitted between trials with
        ``TrialDataConfig.refit_nominal``).
    """

    iteration: int
    plan: SwingUpPlan | None
    planning_error: str | None = None
    planner_time: float
    record: TrialRecord
    outcome: TrialOutcome
    num_passive_points: int
    planner_fallback: bool = False
    nominal_parameters: PendubotParameters | None = None

    times = property(lambda self: self.record.times, doc="(N,) log times [s] (``record.times``).")
    actual = property(lambda self: self.record.states, doc="(N, 4) true plant state (``record.states``).")
    torque = property(lambda self: self.record.torque,
                      doc="(N,) applied actuated-joint torque [N·m] (``record.torque``).")
    success = property(lambda self: self.outcome.success, doc=_SUCCESS_DOC)
    benchmark_success = property(lambda self: self.outcome.benchmark_success, doc=_BENCHMARK_DOC)
    leaderboard = property(lambda self: self.outcome.leaderboard, doc="v2 leaderboard record (or None).")

    def summary(self) -> dict[str, object]:
        """JSON-ready metrics of the trial (no time series)."""
        o, lb = self.outcome, self.leaderboard
        return {
            "iteration": self.iteration, "success": o.success, "benchmark_success": o.benchmark_success,
            "reached_goal": o.reached_goal, "balanced": o.balanced, "planner_time_s": self.planner_time,
            "plan_cost": None if self.plan is None else self.plan.cost,
            "plan_duration_s": None if self.plan is None else self.plan.duration,
            "planning_error": self.planning_error, "tracking_rms_rad": o.tracking_rms.tolist(),
            "tracking_max_rad": o.tracking_max.tolist(), "final_state_error": o.final_state_error.tolist(),
            "min_tip_height_m": o.min_tip_height, "saturation_fraction": o.saturation_fraction,
            "num_passive_points": self.num_passive_points, "planner_fallback": self.planner_fallback,
            "record_duration_s": float(self.times[-1]) if self.times.size else 0.0,
            "leaderboard": None if lb is None else lb.as_dict(),
            "nominal_parameters": None if self.nominal_parameters is None else self.nominal_parameters.as_dict(),
        }


def failed_iteration(iteration: int, message: str, planner_time: float, num_points: int) -> IterationResult:
    """The :class:`IterationResult` of an iteration whose planning failed (no trial was run).

    Parameters
    ----------
    iteration : int
        1-based index.
    message : str
        The PlanningError message.
    planner_time : float
        Wall time of the failed planner call [s].
    num_points : int
        ε_u dataset size at that iteration.
    """
    return IterationResult(iteration=iteration, plan=None, planning_error=message, planner_time=planner_time,
                           record=TrialRecord.empty(), outcome=TrialOutcome.none(math.nan),
                           num_passive_points=num_points)


@dataclass(frozen=True)
class SwingUpResult:
    """Outcome of :func:`~fl_drake.experiments.run_pendubot_swingup`.

    Attributes
    ----------
    config : PendubotSwingUpConfig
        The resolved configuration (:meth:`~fl_drake.experiments.PendubotSwingUpConfig.resolved`).
    iterations : tuple[IterationResult, ...]
        Every trial, in order.
    success : bool
        Some iteration succeeded (the loop's criterion, every record's ``success``).
    iterations_to_success : int or None
        1-based index of the first successful iteration.
    true_parameters, nominal_parameters : PendubotParameters
        Simulated and nominal (perturbed) planar parameters.
    without_residual : IterationResult or None
        Iteration 1 re-run without ε_a (``compare_without_residual``).
    wall_time : float
        [s].
    policy : SwingUpPolicy or None
        The policy of the last executed trial (plan, gains, the GPs it ended with), or None if no plan was found.
    """

    config: object
    iterations: tuple[IterationResult, ...]
    success: bool
    iterations_to_success: int | None
    true_parameters: PendubotParameters
    nominal_parameters: PendubotParameters
    without_residual: IterationResult | None
    wall_time: float
    policy: object = None

    @property
    def successful_iteration(self) -> IterationResult | None:
        """The first successful iteration, or None."""
        return next((it for it in self.iterations if it.success), None)

    def summary(self) -> dict[str, object]:
        """JSON-ready metrics (no time series), with each iteration's leaderboard record."""
        c = self.config
        good = self.successful_iteration
        return {
            "robot": getattr(c, "ROBOT", "pendubot"), "actuated_joint": getattr(c, "actuated_joint", 0),
            "mismatch": c.mismatch, "seed": c.seed, "learn": c.learn, "encoder_bits": c.sensing.encoder_bits,
            "distribution": str(c.distribution), "max_iterations": c.max_iterations,
            "planner_cost": str(c.planning.planner.cost), "disturbances": c.disturbances.active,
            "success": self.success, "iterations_to_success": self.iterations_to_success,
            "score_v2": None if good is None or good.leaderboard is None else good.leaderboard.score,
            "true_parameters": self.true_parameters.as_dict(), "nominal_parameters": self.nominal_parameters.as_dict(),
            "wall_time_s": self.wall_time, "iterations": [it.summary() for it in self.iterations],
        }
