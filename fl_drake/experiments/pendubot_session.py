"""The swing-up learning loop driven from outside: :class:`PendubotLearningSession` and :func:`save_trial_csv`.

On a robot the trial runs in the robot's loop, not in fl_drake's simulation. A session holds everything the loop
carries from one trial to the next (the nominal model, the trial data, the ε_u and ε_a GPs, the last plan) and
exposes the two halves of an iteration::

    session = PendubotLearningSession(config)          # plans the first trial
    while not session.done:
        controller = session.controller()              # a DfkiPendubotController of the next trial
        times, states, torques = robot_loop(controller, session.trial_duration_s)
        session.finish_trial(times, states, torques)   # score, learn ε_u (refit), re-plan
    session.policy                                      # the SwingUpPolicy of the last trial

:func:`~fl_drake.experiments.run_pendubot_swingup` is this loop with fl_drake's own simulation of each trial
(:meth:`PendubotLearningSession.trial_config` and :func:`~fl_drake.experiments.pendubot_trial.run_swingup_trial`):
one implementation. A trial's record is the robot loop's: ``times`` (N,) on the control period's grid,
``positions`` (N, 2) or states (N, 4) in the DFKI convention (q1 from hanging down, q2 relative to link 1),
``torques`` (N,) or (N, 2) with ``torques[k]`` held on ``[times[k], times[k+1])`` -- or the record exactly as DFKI's
``Simulator.simulate`` returns it (N + 1 times and states, N torques: the final state is kept for the benchmark's
final-state criterion at 10 s; :func:`save_trial_csv` drops it, as DFKI's ``save_trajectory`` does). In a
session ``config.true_parameters`` means nothing: the tip height of the scores uses the nominal model's link lengths.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from fl_drake import _validation as v
from fl_drake._blas import limit_for
from fl_drake.diagrams.swingup import SwingUpTrialConfig
from fl_drake.experiments._pendubot_records import loop_record, reference_states, save_trial_csv
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import (
    IterationProgress,
    _Datasets,
    _fit_offline,
    _iteration,
    _learn_between_trials,
    _plan,
    initial_nominal_parameters,
)
from fl_drake.experiments.pendubot_policy import SwingUpPolicy
from fl_drake.experiments.pendubot_results import IterationResult, SwingUpResult, TrialRecord, failed_iteration
from fl_drake.experiments.pendubot_samples import online_actuated_gp
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.stabilization import swing_up_feedback
from fl_drake.planning.swing_up import PlanningError, SwingUpPlan

__all__ = ["PendubotLearningSession", "loop_record", "save_trial_csv"]


@dataclass(frozen=True)
class _Next:
    """The planned next trial."""

    iteration: int
    plan: SwingUpPlan
    planner_time: float
    fallback: bool
    policy: SwingUpPolicy
    duration: float


class PendubotLearningSession:
    """The swing-up learning loop of a :class:`~fl_drake.experiments.PendubotSwingUpConfig`, one trial at a time.

    The session plans its first trial when it is made; each :meth:`finish_trial` scores the trial (the loop's
    ``success`` and the v2 leaderboard score of the record), and unless it succeeded or the last trial was run,
    learns between trials (ε_u, the ε_a dataset carried, the nominal refit when configured) and plans the next.
    A planning failure ends the session (its message is the last :attr:`history` entry's ``planning_error``).

    Parameters
    ----------
    config : PendubotSwingUpConfig, optional
        The loop (resolved with :meth:`~fl_drake.experiments.PendubotSwingUpConfig.resolved`); its ``period_s`` is
        the robot loop's period (2 ms for DFKI's benchmark). Default ``PendubotSwingUpConfig()``; an
        :class:`~fl_drake.experiments.AcrobotSwingUpConfig` makes it the acrobot's loop (its ``actuated_joint`` 1:
        the records' torque is the elbow's, an (N, 2) one read in its second column).
    progress : callable, optional
        Called with an :class:`~fl_drake.experiments.IterationProgress` as each trial is scored (or planning
        failed); None = print its line to stderr when ``config.verbose``.
    """

    @limit_for
    def __init__(self, config: PendubotSwingUpConfig | None = None,
                 progress: Callable[[IterationProgress], None] | None = None) -> None:
        o = "PendubotLearningSession"
        config = PendubotSwingUpConfig() if config is None else config
        v.instance(o, "config", config, PendubotSwingUpConfig)
        if progress is not None and not callable(progress):
            raise v.fail(o, "progress", "a callable or None", progress)
        self._config = config = config.resolved()
        self._report = progress or ((lambda p: print(p.line(), file=sys.stderr, flush=True))
                                    if config.verbose else None)
        self._start = time.perf_counter()
        self._initial = self._model = initial_nominal_parameters(config)
        self._planner_config = replace(config.planning.planner, seed=config.seed,
                                       residual_variance_weight=config.planning.trust_region_weight)
        self._data = _Datasets(config)
        self._passive_gp = self._planner_actuated_gp = None
        self._actuated_gp = online_actuated_gp(config.actuated) if config.learn else None
        self._previous: SwingUpPlan | None = None
        self._history: list[IterationResult] = []
        self._limit = config.max_iterations if config.learn else 1
        self._next: _Next | None = None
        self._executed: SwingUpPolicy | None = None
        self._controller = None
        self._prepare(1)

    # ------------------------------------------------------------------ state
    @property
    def config(self) -> PendubotSwingUpConfig:
        """The resolved config."""
        return self._config

    @property
    def period_s(self) -> float:
        """The control period of every trial [s] (``config.period_s``)."""
        return self._config.period_s

    @property
    def history(self) -> tuple[IterationResult, ...]:
        """Every scored trial (and a failed planning), in order; ``.leaderboard`` holds each trial's v2 scores."""
        return tuple(self._history)

    @property
    def trials(self) -> int:
        """Number of trials scored so far."""
        return sum(1 for it in self._history if it.plan is not None)

    @property
    def success(self) -> bool:
        """Some trial succeeded (the loop's criterion, :class:`~fl_drake.experiments.SuccessCriteria`)."""
        return any(it.success for it in self._history)

    @property
    def done(self) -> bool:
        """No next trial: a trial succeeded, the last one was run, or planning failed."""
        return self._next is None

    @property
    def policy(self) -> SwingUpPolicy | None:
        """The :class:`~fl_drake.experiments.SwingUpPolicy` of the next trial, or of the last one once
        :attr:`done` (None if no plan was ever found)."""
        return self._executed if self._next is None else self._next.policy

    @property
    def nominal_parameters(self) -> PendubotParameters:
        """The nominal model of the next (or last) trial (refitted between trials with ``refit_nominal``)."""
        return self._model

    @property
    def trial_duration_s(self) -> float:
        """How long the next trial must run [s] (at least the benchmark's 10 s; the plan plus the balance time)."""
        self._need_next("trial_duration_s")
        return self._next.duration

    def _need_next(self, name: str) -> None:
        if self._next is None:
            raise v.fail("PendubotLearningSession", name, "a session with a next trial (not done)",
                         f"done after {self.trials} trial(s), success {self.success}")

    # ------------------------------------------------------------------ the next trial
    def controller(self):
        """A :class:`~fl_drake.interfaces.DfkiPendubotController` of the next trial at ``period_s`` (its ``loop`` is
        the :class:`~fl_drake.controller.ControllerLoop`); the ε_a it learns is carried by :meth:`finish_trial`."""
        from fl_drake.interfaces.dfki import DfkiPendubotController  # the interface imports this module

        self._need_next("controller")
        return DfkiPendubotController(self, dt=self.period_s)

    def attach_controller(self, controller: object) -> None:
        """Remember ``controller`` as the one running the next trial (what DfkiPendubotController calls).

        Parameters
        ----------
        controller : DfkiPendubotController
            The controller an outside loop runs the next trial with.
        """
        self._controller = (self._next.iteration if self._next is not None else None, controller)

    def trial_config(self) -> SwingUpTrialConfig:
        """The next trial in fl_drake's own simulation (:func:`~fl_drake.diagrams.build_swingup_diagram`): on
        ``config.true_parameters`` with the config's disturbances, plant time step and seed."""
        self._need_next("trial_config")
        c = self._config
        return self._next.policy.trial_config(disturbances=c.disturbances, learn_online=c.learn, seed=c.seed,
                                              plant_time_step_s=c.plant_time_step_s)

    @limit_for
    def finish_trial(self, times: object, positions: object, torques: object) -> IterationResult:
        """Score the trial the robot's loop ran, then learn between trials and plan the next (unless done).

        Parameters
        ----------
        times : array_like
            (N,) [s] on the control period's grid (or N + 1, DFKI's ``Simulator.simulate``); the first time is
            the trial's start (the plan's t = 0).
        positions : array_like
            (N, 2) measured positions or (N, 4) states (q1, q2, q̇1, q̇2) [rad, rad/s], DFKI's convention.
        torques : array_like
            (N,) or (N, 2) torques [N·m], ``torques[k]`` held on ``[times[k], times[k+1])``.

        Returns
        -------
        IterationResult
            The scored trial (also the last entry of :attr:`history`).
        """
        o = "PendubotLearningSession.finish_trial"
        self._need_next("finish_trial")
        t, x, u = loop_record(o, times, positions, torques, self.period_s, keep_final=True,
                              actuated_joint=self._config.actuated_joint)
        t = t - t[0]
        schedule = self._next.policy.schedule
        limit = self._next.policy.nominal_parameters.torque_limit
        record = TrialRecord(times=t, states=x, measured=x[:, :2].copy(), torque=u, residual=np.zeros_like(u),
                             reference=reference_states(schedule, t),
                             saturated=(np.abs(u) >= limit - 1e-9).astype(float))
        learned = None
        iteration, controller = self._controller or (None, None)
        if controller is not None and iteration == self._next.iteration:
            loop = controller.loop
            gp = loop.controller.gp(loop.context)
            learned = None if gp is None else gp.copy()
        return self.finish_record(record, learned, self._initial)

    # ------------------------------------------------------------------ the loop
    def _progressed(self, iteration: int, planner_time: float, **fields: object) -> None:
        if self._report is not None:
            self._report(IterationProgress(iteration=iteration, max_iterations=self._limit, robot=self._config.ROBOT,
                                           planner_time=planner_time,
                                           elapsed_s=time.perf_counter() - self._start, **fields))

    def _prepare(self, iteration: int) -> None:
        """Plan trial ``iteration`` (or record the planning failure and end the session)."""
        c, planning = self._config, self._config.planning
        dynamics = PendubotDynamics(self._model, self._passive_gp, self._planner_actuated_gp, c.actuated_joint)
        t0 = time.perf_counter()
        message = None
        try:
            plan, fallback = _plan(dynamics, self._planner_config, self._previous, planning.horizons_s,
                                   planning.seed_cost)
        except PlanningError as error:
            message = str(error)
        planner_time = time.perf_counter() - t0
        if message is None:
            try:
                schedule = swing_up_feedback(dynamics, plan, planning.feedback)
            except ValueError as error:  # the Riccati equation along the plan could not be integrated
                message = f"feedback: {error}"
        if message is not None:
            self._next = None
            self._history.append(failed_iteration(iteration, message, planner_time, self._data.gp.size))
            self._progressed(iteration, planner_time, plan_duration=None, success=False, benchmark_success=False,
                             final_state_error=np.full(4, np.nan), score=None, planning_error=message)
            return
        policy = SwingUpPolicy(plan=plan, schedule=schedule, actuated_gp=self._actuated_gp,
                               passive_gp=self._passive_gp, nominal_parameters=self._model, settings=c.trial_settings,
                               learned_on=c.true_parameters, actuated_joint=c.actuated_joint)
        self._next = _Next(iteration=iteration, plan=plan, planner_time=planner_time, fallback=fallback,
                           policy=policy, duration=c.trial_length.duration(plan.duration))

    def finish_record(self, record: TrialRecord, learned: OnlineGaussianProcess | None,
                      lengths: PendubotParameters) -> IterationResult:
        """Score a :class:`TrialRecord` (what :meth:`finish_trial` makes of a loop's arrays, and what fl_drake's own
        simulation hands in directly), then learn and plan the next trial unless done.

        Parameters
        ----------
        record : TrialRecord
            The trial at the control period.
        learned : OnlineGaussianProcess or None
            The ε_a GP the trial ended with (None: the session's own is kept).
        lengths : PendubotParameters
            The robot whose link lengths score the tip height.
        """
        c, n = self._config, self._next
        result = _iteration(c, iteration=n.iteration, plan=n.plan, planner_time=n.planner_time, record=record,
                            duration=n.duration, num_points=self._data.gp.size, fallback=n.fallback,
                            model=self._model, true_parameters=lengths)
        self._history.append(result)
        executed = n.policy
        if result.success and learned is not None:  # what it learned on the way up: what a frozen replay predicts
            executed = replace(executed, actuated_gp=learned)
        self._executed, self._next, self._controller = executed, None, None
        lb = result.leaderboard
        self._progressed(n.iteration, n.planner_time, plan_duration=n.plan.duration, success=result.success,
                         benchmark_success=result.benchmark_success,
                         final_state_error=result.outcome.final_state_error,
                         score=None if lb is None else lb.score, planning_error=None)
        if result.success or not c.learn or n.iteration >= self._limit:
            return result
        if learned is not None and c.offline.trial_data.carry_actuated_dataset:
            self._actuated_gp = learned
        refit = _learn_between_trials(c, record, self._data, self._model)
        if refit is not self._model:  # the carried ε_a targets were formed with the old model
            self._model, self._actuated_gp = refit, online_actuated_gp(c.actuated)
        self._passive_gp, self._planner_actuated_gp = _fit_offline(c, self._data, self._model, self._passive_gp,
                                                                   self._planner_actuated_gp)
        self._previous = n.plan if c.planning.warm_start else None
        self._prepare(n.iteration + 1)
        return result

    def result(self, without_residual: IterationResult | None = None) -> SwingUpResult:
        """The session so far as a :class:`~fl_drake.experiments.SwingUpResult` (what ``run_pendubot_swingup``
        returns).

        Parameters
        ----------
        without_residual : IterationResult, optional
            Iteration 1 re-run without ε_a (``compare_without_residual``).
        """
        success_at = next((it.iteration for it in self._history if it.success), None)
        return SwingUpResult(config=self._config, iterations=self.history, success=success_at is not None,
                             iterations_to_success=success_at, true_parameters=self._config.true_parameters,
                             nominal_parameters=self._initial, without_residual=without_residual,
                             wall_time=time.perf_counter() - self._start, policy=self._executed)
