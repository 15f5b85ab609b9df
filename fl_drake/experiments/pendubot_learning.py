"""Pendubot swing-up learned trial by trial: plan → execute with PFL + online ε_a → refit, learn ε_u → re-plan.

The nominal model is the user's own (``PendubotSwingUpConfig.nominal_parameters``) or else the true Pendubot's model
with its inertial parameters perturbed (:func:`~fl_drake.perturbation.perturb_inertial_parameters`,
``relative_error = mismatch``); the simulated plant uses ``true_parameters`` (and the :class:`~fl_drake.Disturbances`,
which the controller is not told about). The loop itself is a :class:`~fl_drake.PendubotLearningSession`
(:mod:`fl_drake.experiments.pendubot_session`), which a robot's own loop drives the same way; this module holds the
stages it runs and :func:`run_pendubot_swingup`, the session with fl_drake's simulation of each trial. Each
iteration:

1. plan a rest-to-rest swing-up (0, 0, 0, 0) → (π, 0, 0, 0) on nominal + ε_u (:class:`~fl_drake.planning.
   SwingUpPlanner`, warm-started from the previous plan, cold multi-start fallback); by default the decision input is
   q̈_a and the torque bound applies to τ = M̄u + n̄ + ε_a with the offline ε_a GP of the previous trials, i.e. to
   the torque the PFL will need, densely along every interval. The durations are searched in the horizons
   ``planning.horizons_s`` first (a short swing-up scores better and its local optima are not found from long
   initial guesses), then up to ``planner.max_duration``; if no plan is found, once more with the bound at the knots
   only. With ``planning.seed_cost`` each solve is a continuation: first that cost (effort: reliable short
   swing-ups), then the planner's own (the leaderboard score) warm-started from it. With
   ``planning.trust_region_weight`` (the rule: on when the nominal model is never refitted) the cost also pays for
   the plan's time where ε_u's posterior variance is high, i.e. where the trials have no samples;
2. compute time-varying LQR gains along it and the goal LQR on the same model
   (:func:`~fl_drake.planning.swing_up_feedback`);
3. execute one trial of the iteration's :class:`~fl_drake.experiments.SwingUpPolicy`
   (:func:`~fl_drake.experiments.pendubot_trial.run_swingup_trial`, the loop's
   :class:`~fl_drake.experiments.pendubot_settings.TrialSettings`) for ``trial_length.duration(T)`` -- at least the
   benchmark's 10-s window;
4. score it (:func:`~fl_drake.experiments.pendubot_results.evaluate_trial`): the loop's ``success`` (the
   ``criteria``: goal tolerances at T, then the tip above ``height_fraction``·(l1 + l2) to the end), the benchmark's
   final-state ``benchmark_success`` and the v2 leaderboard score of the executed true trajectory; report it through
   ``progress``;
5. otherwise take the trial's samples (:func:`~fl_drake.experiments.pendubot_samples.trial_samples`, kept across
   trials), refit the nominal model's planar base parameters on all of them
   (:func:`~fl_drake.experiments.pendubot_identification.refit_parameters`, ``TrialDataConfig.refit_nominal``;
   the online ε_a dataset restarts when the model changes), fit ε_u and the planner's ε_a to what the model still
   misses and re-plan.

With ``learn=False`` (the baseline) neither ε_a nor ε_u is learned: the same controller runs on the nominal model
for one trial (repeating it would reproduce the same trial exactly).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from fl_drake import _validation as v
from fl_drake._blas import limit_for
from fl_drake.choices import InputKind, PlannerCost
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_identification import refit_parameters
from fl_drake.experiments.pendubot_results import (
    IterationResult,
    SwingUpResult,
    TrialRecord,
    evaluate_trial,
)
from fl_drake.experiments.pendubot_samples import (
    PASSIVE_BASIS,
    TrialSamples,
    evenly,
    fit_offline_gp,
    residual_targets,
    trial_samples,
)
from fl_drake.experiments.pendubot_trial import run_swingup_trial
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.planning.residual_dynamics import PendubotDynamics, pendubot_parameters_from_plant
from fl_drake.planning.swing_up import PlanningError, SwingUpPlan, SwingUpPlanner

__all__ = ["IterationProgress", "initial_nominal_parameters", "nominal_parameters", "run_acrobot_swingup",
           "run_pendubot_swingup"]


@dataclass(frozen=True, kw_only=True)
class IterationProgress:
    """What the learning loop reports as each iteration ends.

    Attributes
    ----------
    iteration, max_iterations : int
        1-based index and the limit.
    planner_time : float
        Planner wall time of the iteration [s].
    plan_duration : float or None
        The plan's T [s] (None if planning failed).
    success : bool
        The loop's criterion (the config's :class:`~fl_drake.experiments.pendubot_settings.SuccessCriteria`).
    benchmark_success : bool
        The DFKI robustness benchmark's: the state at t = 10 s within (0.35, 0.35, 1, 1) of the goal.
    final_state_error : numpy.ndarray
        (4,) x(T) − x_goal.
    score : float or None
        v2 leaderboard score of the executed trial (None without a trial).
    planning_error : str or None
        The planner's message when it failed.
    elapsed_s : float
        Wall time since the loop started [s].
    robot : str
        ``"pendubot"`` or ``"acrobot"`` (the config's ``ROBOT``; the prefix of :meth:`line`).
    """

    iteration: int
    max_iterations: int
    planner_time: float
    plan_duration: float | None
    success: bool
    benchmark_success: bool
    final_state_error: np.ndarray
    score: float | None
    planning_error: str | None
    elapsed_s: float
    robot: str = "pendubot"

    def line(self) -> str:
        """One human-readable line, e.g. for stderr."""
        head = f"[{self.robot}] iteration {self.iteration}/{self.max_iterations}: planner {self.planner_time:.1f} s, "
        if self.planning_error is not None:
            return head + f"planning failed ({self.planning_error[:120]}) [{self.elapsed_s:.0f} s]"
        error = np.array2string(np.asarray(self.final_state_error), precision=3, suppress_small=True)
        score = "–" if self.score is None else f"{self.score:.3f}"
        return (head + f"T = {self.plan_duration:.2f} s, success {self.success} (benchmark {self.benchmark_success}), "
                f"final error {error}, v2 score {score} [{self.elapsed_s:.0f} s]")


def nominal_parameters(true_parameters: PendubotParameters, mismatch: float, seed: int,
                       distribution: str = "signs", actuated_joint: int = 0) -> PendubotParameters:
    """The controller's planar parameters: the true Pendubot's model with its inertial parameters perturbed.

    Parameters
    ----------
    true_parameters : PendubotParameters
        The true robot.
    mismatch : float
        Relative error in [0, 1).
    seed : int
        Seed of the perturbation.
    distribution : str
        ``"signs"`` or ``"uniform"`` (:func:`~fl_drake.perturbation.perturb_inertial_parameters`).
    actuated_joint : int
        0 = the Pendubot (shoulder actuated), 1 = the acrobot (elbow actuated; ``torque_limit`` is the elbow's).
    """
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, true_parameters, actuated_joint=actuated_joint)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, mismatch, seed, distribution=str(distribution))
    return pendubot_parameters_from_plant(plant, context, true_parameters)


def _plan(dynamics: PendubotDynamics, planner_config, previous: SwingUpPlan | None, horizons: tuple[float, ...],
          seed_cost: PlannerCost | None = None) -> tuple[SwingUpPlan, bool]:
    """The first feasible plan of: each shorter horizon, the planner's own, then its own with the bound at the knots.

    With ``seed_cost`` (other than the planner's cost), each try first plans with that cost and warm-starts the
    planner's own cost from the result (kept if the second solve fails). Returns the plan and whether it needed the
    knots-only torque bound. Raises the last PlanningError, with every failure's message, when none is feasible.
    """
    full = planner_config.max_duration
    tries = [(replace(planner_config, max_duration=max(h, planner_config.min_duration)), False)
             for h in horizons if h < full]
    tries.append((planner_config, False))
    if planner_config.input_kind == InputKind.ACCELERATION and planner_config.bound_midpoint_torque:
        tries.append((replace(planner_config, bound_midpoint_torque=False), True))
    failures = []
    seeded = seed_cost is not None and seed_cost != planner_config.cost
    for config, knots_only in tries:
        try:
            start = SwingUpPlanner(dynamics, replace(config, cost=seed_cost)).plan(previous) if seeded else previous
            try:
                return SwingUpPlanner(dynamics, config).plan(start), knots_only
            except PlanningError:
                if not seeded:
                    raise
                return start, knots_only
        except PlanningError as error:
            failures.append(f"T <= {config.max_duration:g} s{' (knots only)' if knots_only else ''}: {error}")
            last = error
    raise PlanningError("; ".join(failures), last.status, last.attempts)


class _Datasets:
    """The samples of all trials so far: every kept one for the refit, ``points_per_trial`` per trial for the GPs."""

    def __init__(self, config: PendubotSwingUpConfig) -> None:
        self.config = config
        self.fit = self.gp = TrialSamples.empty()

    def add(self, samples: TrialSamples) -> None:
        offline = self.config.offline
        d = offline.trial_data
        self.fit = self.fit.join(samples, d.refit_capacity)
        self.gp = self.gp.join(samples.take(evenly(samples.size, d.points_per_trial)), offline.passive.gp.capacity)


def initial_nominal_parameters(config: PendubotSwingUpConfig) -> PendubotParameters:
    """The nominal model the loop starts from: ``config.nominal_parameters`` when stated, else the true model
    perturbed by ``(mismatch, seed, distribution)`` (:func:`nominal_parameters`).

    Parameters
    ----------
    config : PendubotSwingUpConfig
        A resolved config (``true_parameters`` set).
    """
    if config.nominal_parameters is not None:
        return config.nominal_parameters
    return nominal_parameters(config.true_parameters, config.mismatch, config.seed, config.distribution,
                              config.actuated_joint)


@limit_for  # one BLAS thread for the trials, the planner's GP gradients and the fits (fl_drake._blas)
def run_pendubot_swingup(config: PendubotSwingUpConfig | None = None,
                         progress: Callable[[IterationProgress], None] | None = None) -> SwingUpResult:
    """Run the learning swing-up loop (see the module docstring).

    The loop is a :class:`~fl_drake.experiments.PendubotLearningSession` whose trials fl_drake simulates
    (:meth:`~fl_drake.experiments.PendubotLearningSession.trial_config`, :func:`run_swingup_trial`). The robot is the
    config's: an :class:`~fl_drake.experiments.AcrobotSwingUpConfig` runs the acrobot
    (:func:`run_acrobot_swingup`, the same loop).

    Parameters
    ----------
    config : PendubotSwingUpConfig, optional
        Defaults to ``PendubotSwingUpConfig()``; resolved with :meth:`PendubotSwingUpConfig.resolved`.
    progress : callable, optional
        Called with an :class:`IterationProgress` as each iteration ends; None = print its line to stderr when
        ``config.verbose``.

    Returns
    -------
    SwingUpResult
        Every iteration, the resolved config and the policy of the last executed trial.
    """
    return _run_swingup("run_pendubot_swingup", PendubotSwingUpConfig, config, progress)


@limit_for
def run_acrobot_swingup(config: PendubotSwingUpConfig | None = None,
                        progress: Callable[[IterationProgress], None] | None = None) -> SwingUpResult:
    """Run the learning swing-up loop on the acrobot (elbow actuated, shoulder passive): :func:`run_pendubot_swingup`
    with an :class:`~fl_drake.experiments.AcrobotSwingUpConfig`.

    The same results (:class:`~fl_drake.experiments.SwingUpResult`: every trial's record and v2 leaderboard score,
    the acrobot board's, with the elbow torque), the same :class:`~fl_drake.experiments.SwingUpPolicy` (its
    ``actuated_joint`` is 1; it saves and loads as the Pendubot's).

    Parameters
    ----------
    config : AcrobotSwingUpConfig, optional
        Defaults to ``AcrobotSwingUpConfig()`` (DFKI C.0, 6 N·m on the elbow, 30 % mismatch).
    progress : callable, optional
        As for :func:`run_pendubot_swingup`.

    Returns
    -------
    SwingUpResult
        Every iteration, the resolved config and the policy of the last executed trial.
    """
    from fl_drake.experiments.acrobot_config import AcrobotSwingUpConfig

    return _run_swingup("run_acrobot_swingup", AcrobotSwingUpConfig, config, progress)


def _run_swingup(owner: str, kind: type, config: PendubotSwingUpConfig | None,
                 progress: Callable[[IterationProgress], None] | None) -> SwingUpResult:
    """The loop of :func:`run_pendubot_swingup` / :func:`run_acrobot_swingup` (``kind`` the config class)."""
    from fl_drake.experiments.pendubot_session import PendubotLearningSession  # it imports this module's stages

    config = kind() if config is None else config
    v.instance(owner, "config", config, kind)
    if progress is not None and not callable(progress):
        raise v.fail(owner, "progress", "a callable or None", progress)
    session = PendubotLearningSession(config, progress)
    config = session.config
    without = None
    while not session.done:
        trial, duration = session.trial_config(), session.trial_duration_s
        record, learned = run_swingup_trial(trial, duration)
        result = session.finish_record(record, learned, config.true_parameters)
        if result.iteration == 1 and config.compare_without_residual and config.learn:
            record0, _ = run_swingup_trial(replace(trial, actuated_gp=None), duration)
            without = _iteration(config, iteration=1, plan=result.plan, planner_time=result.planner_time,
                                 record=record0, duration=duration, num_points=result.num_passive_points,
                                 fallback=False, model=result.nominal_parameters,
                                 true_parameters=config.true_parameters)
    return session.result(without)


def _iteration(config: PendubotSwingUpConfig, *, iteration: int, plan: SwingUpPlan, planner_time: float,
               record: TrialRecord, duration: float, num_points: int, fallback: bool,
               model: PendubotParameters, true_parameters: PendubotParameters) -> IterationResult:
    """The :class:`IterationResult` of an executed trial, scored with the config's criteria (the tip height of
    ``true_parameters``' link lengths)."""
    outcome = evaluate_trial(record, plan.duration, planned_end=duration, goal=config.planning.planner.x_goal,
                             true_parameters=true_parameters, criteria=config.criteria,
                             actuated_joint=config.actuated_joint)
    return IterationResult(iteration=iteration, plan=plan, planner_time=planner_time, record=record, outcome=outcome,
                           num_passive_points=num_points, planner_fallback=fallback, nominal_parameters=model)


def _learn_between_trials(config: PendubotSwingUpConfig, record: TrialRecord, data: _Datasets,
                          model: PendubotParameters) -> PendubotParameters:
    """Add the trial's samples to the datasets; return the refitted model (``model`` itself if not refitted)."""
    d = config.offline.trial_data
    samples = trial_samples(record, period_s=config.period_s, smoothing=d.smoothing, error_limit=d.data_error_limit,
                            velocity_limit=2.0 * config.planning.planner.velocity_bound)
    if samples.size < 2:
        return model
    data.add(samples)
    if not d.refit_nominal:
        return model
    f = data.fit
    return refit_parameters(f.q, f.qd, f.qdd, f.torque, model, actuated_joint=config.actuated_joint) or model


def _fit_offline(config: PendubotSwingUpConfig, data: _Datasets, model: PendubotParameters,
                 passive_gp: OnlineGaussianProcess | None, planner_actuated_gp: OnlineGaussianProcess | None
                 ) -> tuple[OnlineGaussianProcess | None, OnlineGaussianProcess | None]:
    """The offline ε_u (and planner ε_a) GPs of every trial's samples, for the current model."""
    if data.gp.size < 2:
        return passive_gp, planner_actuated_gp
    X, Y_u, Y_a = residual_targets(PendubotDynamics(model, actuated_joint=config.actuated_joint), data.gp)
    passive = config.offline.passive
    basis = PASSIVE_BASIS if config.offline.passive_basis and config.actuated_joint == 0 else None
    passive_gp = fit_offline_gp(passive, X, Y_u, config.seed, basis)
    if config.offline.trial_data.plan_with_actuated_residual:
        planner_actuated_gp = fit_offline_gp(passive, X, Y_a, config.seed)
    return passive_gp, planner_actuated_gp
