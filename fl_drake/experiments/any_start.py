"""A learned policy made to start anywhere: :func:`build_swingup_library` and :func:`any_start_policy`.

The learning loop's policy swings up from hanging at rest. For a robot that may be anywhere (the RealAIGym
global protocol resets it 15 times to random configurations), the same planner -- the loop's collocation on the
policy's nominal model with its learned ε_u (and ε_a in the torque bound) -- plans ahead from a grid of rest states
(:class:`~fl_drake.planning.SwingUpLibraryConfig`), each with its TVLQR, and the controller
(:class:`~fl_drake.controller.LibraryStabilizer`) enters a plan that passes near. Then it grows where the
robot goes and the grid does not reach (``growth_plans``): global-protocol runs of the grid's library simulated on
the policy's nominal model give the states no plan passes near (the hand-backs of the reset PID, moving at up to
30 rad/s; the states it sheds energy through), and the states covering most of them are planned from too, in the
manner of LQR-trees. The library is made once, off line (about 3–10 s of planning per start on this machine,
20–40 s per simulated run); nothing is planned while the robot waits.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator

from fl_drake import _validation as v
from fl_drake.controller import LibraryStabilizer, LibrarySwitchingConfig, wrap_angle
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import _plan
from fl_drake.experiments.pendubot_policy import SwingUpPolicy
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.stabilization import swing_up_feedback
from fl_drake.planning.swing_up import PlanningError
from fl_drake.planning.swingup_library import (
    GROWTH_SEED,
    LIBRARY_PLAN_DEFAULTS,
    SwingUpLibrary,
    SwingUpLibraryConfig,
    cover_states,
    library_start_states,
)

__all__ = ["any_start_policy", "build_swingup_library"]


def _goal_for(start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The goal's copy (positions shifted by multiples of 2π) nearest to ``start``: the shorter way up."""
    out = goal.copy()
    out[:2] = start[:2] + wrap_angle(goal[:2] - start[:2])
    return out


def build_swingup_library(policy: SwingUpPolicy, config: PendubotSwingUpConfig,
                          library: SwingUpLibraryConfig | None = None, *,
                          progress: Callable[[int, int, float, bool], None] | None = None) -> SwingUpLibrary:
    """Plan the policy's swing-up from every start of a grid, with the policy's learned residuals.

    Plan 0 is the policy's own (from its plan's start, usually hanging at rest; planner time 0). For every grid
    start (:func:`~fl_drake.planning.swingup_library.library_start_states`, in snake order) the loop's planner
    (``config.planning``: its planner, seed cost, shorter horizons first, feedback weights, trust region; the cost,
    torque margin and minimum duration the library's own, :class:`~fl_drake.planning.SwingUpLibraryConfig`) plans to
    the nearer copy of the goal (q1 = ±π) on ``PendubotDynamics(policy.nominal_parameters, policy.passive_gp,
    policy.actuated_gp)``, warm-started from the previous grid start's plan (its neighbour; cold multi-starts are
    the fallback), and ``swing_up_feedback`` gives its gains. A start without a feasible plan is recorded in
    ``failures`` and left out (its neighbourhood is still covered by the other plans' samples). The fall-back
    regulator is the LQR (the feedback's goal weights) of the same model linearised at hanging rest. With
    ``growth_plans`` G > 0 (the Pendubot's default 12, :data:`~fl_drake.planning.LIBRARY_PLAN_DEFAULTS`), the
    grid's library then runs ``growth_runs`` times through the global protocol (``run_global_swingup`` on
    ``policy.nominal_parameters``, reset seeds :data:`~fl_drake.planning.GROWTH_SEED` + i, ``growth_resets`` resets
    in ``growth_duration_s``), the controlled states beyond the default ``entry_radius`` of every sample are
    collected (positions wrapped), and up to G of them chosen by :func:`~fl_drake.planning.cover_states` (the
    default switching radii and velocity weight) are planned from, cold (no neighbour to warm-start from); their
    failures are recorded as the grid's.

    Parameters
    ----------
    policy : SwingUpPolicy
        A learned policy (:attr:`~fl_drake.experiments.PendubotSwingUpResult.policy`).
    config : PendubotSwingUpConfig
        The config it was learned with (its planning stage; resolved here).
    library : SwingUpLibraryConfig or None
        The grid (None = the defaults: 6 × 6 starts).
    progress : callable or None
        Called after each start as ``progress(done, total, planner_time_s, feasible)``; ``total`` counts the grid's
        starts and G (the growth may find fewer states to plan from: ``done`` then ends below it).

    Returns
    -------
    SwingUpLibrary
        Plan 0 the policy's, then one plan per feasible grid start.

    Raises
    ------
    ValueError
        For a wrong type of ``policy``, ``config`` or ``library`` (named); a ``library.max_duration_s`` below the
        plans' minimum duration.
    """
    o = "build_swingup_library"
    v.instance(o, "policy", policy, SwingUpPolicy)
    config = v.instance(o, "config", config, PendubotSwingUpConfig).resolved()
    library = SwingUpLibraryConfig() if library is None else v.instance(o, "library", library, SwingUpLibraryConfig)
    if config.actuated_joint != policy.actuated_joint:
        raise v.fail(o, "config", f"the config of the policy's robot (actuated_joint {policy.actuated_joint})",
                     f"actuated_joint {config.actuated_joint}")
    planning = config.planning
    base = replace(planning.planner, seed=config.seed, residual_variance_weight=planning.trust_region_weight)
    defaults = LIBRARY_PLAN_DEFAULTS[policy.actuated_joint]
    chosen = {name: getattr(library, name) if getattr(library, name) is not None else defaults.get(name)
              for name in ("cost", "torque_margin", "min_duration_s", "growth_plans")}
    if chosen["cost"] is not None:
        base = replace(base, cost=chosen["cost"])
    if chosen["torque_margin"] is not None:
        base = replace(base, torque_margin=chosen["torque_margin"])
    if chosen["min_duration_s"] is not None:
        base = replace(base, min_duration=chosen["min_duration_s"],
                       max_duration=max(base.max_duration, chosen["min_duration_s"]))
    if library.max_duration_s is not None:
        if library.max_duration_s < base.min_duration:
            raise v.fail(o, "library.max_duration_s", f"at least the plans' minimum duration {base.min_duration:g} s "
                         "(SwingUpLibraryConfig.min_duration_s or the robot's default)", library.max_duration_s)
        base = replace(base, max_duration=library.max_duration_s)
    dynamics = PendubotDynamics(policy.nominal_parameters, policy.passive_gp, policy.actuated_gp,
                                policy.actuated_joint)
    goal = np.asarray(policy.schedule.goal_state, dtype=float)
    starts = library_start_states(library, goal)
    growth = chosen["growth_plans"] or 0
    grid = _Plans(dynamics, base, planning, goal, total=len(starts) + growth, progress=progress)
    grid.add(policy.schedule.states[0], policy.schedule, 0.0)
    for start in starts:
        grid.plan(start, warm=True)
    library_now = grid.library(_home_gain(dynamics, planning.feedback))
    if growth:
        uncovered = _uncovered_states(replace(policy, library=library_now), library)
        switching = LibrarySwitchingConfig()
        for start in cover_states(uncovered, switching.entry_radius, switching.velocity_weight_s, growth):
            grid.plan(start, warm=False)
        library_now = grid.library(library_now.home_gain)
    return library_now


class _Plans:
    """The plans made so far (schedules, starts, planner times, failures), and the planning call."""

    def __init__(self, dynamics, base, planning, goal, *, total, progress) -> None:
        self.dynamics, self.base, self.planning, self.goal = dynamics, base, planning, goal
        self.total, self.progress, self.done = total, progress, 0
        self.schedules, self.starts, self.times, self.failures = [], [], [], []
        self.previous, self.previous_goal = None, None

    def add(self, start, schedule, seconds: float) -> None:
        self.schedules.append(schedule)
        self.starts.append(np.asarray(start, dtype=float))
        self.times.append(seconds)

    def plan(self, start: np.ndarray, *, warm: bool) -> None:
        """Plan from ``start`` (warm-started from the previous plan when ``warm`` and the goal copy agrees)."""
        target = _goal_for(start, self.goal)
        planner = replace(self.base, x_start=tuple(start), x_goal=tuple(target))
        warm_plan = self.previous if warm and self.previous_goal is not None \
            and np.allclose(self.previous_goal, target) else None
        t0 = time.perf_counter()
        try:
            plan, _ = _plan(self.dynamics, planner, warm_plan, self.planning.horizons_s, self.planning.seed_cost)
            schedule = swing_up_feedback(self.dynamics, plan, self.planning.feedback)
        except (PlanningError, ValueError) as error:
            self.failures.append(f"start {np.round(start, 3).tolist()}: {str(error)[:300]}")
            self.previous, feasible = None, False
        else:
            self.add(start, schedule, time.perf_counter() - t0)
            self.previous, self.previous_goal, feasible = plan, target, True
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total, time.perf_counter() - t0, feasible)

    def library(self, home_gain: np.ndarray) -> SwingUpLibrary:
        return SwingUpLibrary(schedules=tuple(self.schedules), starts=np.array(self.starts),
                              planner_times_s=np.array(self.times), home_state=np.zeros(4), home_gain=home_gain,
                              failures=tuple(self.failures))


def _home_gain(dynamics: PendubotDynamics, feedback) -> np.ndarray:
    """The LQR of the PFL-linearised model at hanging rest (the feedback's goal weights)."""
    A, B = dynamics.pfl_linearization(np.zeros(4), 0.0)
    gain, _ = LinearQuadraticRegulator(A, B, np.diag(feedback.goal_state_weights),
                                       np.array([[feedback.goal_input_weight]]))
    return gain


def _uncovered_states(policy: SwingUpPolicy, library: SwingUpLibraryConfig) -> np.ndarray:
    """The controlled states of the library config's growth runs of ``policy`` on its nominal model (positions
    wrapped into [−π, π)) that no sample of its library is within the entry radius of; ``(N, 4)``."""
    from fl_drake.experiments.global_swingup import run_global_swingup  # noqa: PLC0415 (it imports this package)

    probe = LibraryStabilizer(policy.library, period_s=policy.settings.period_s,
                              actuated_joint=policy.actuated_joint, nominal_parameters=policy.nominal_parameters)
    found = []
    for i in range(library.growth_runs):
        record = run_global_swingup(policy, true_parameters=policy.nominal_parameters, seed=GROWTH_SEED + i,
                                    resets=library.growth_resets, duration_s=library.growth_duration_s)
        states = record.states[record.controlled].copy()
        states[:, :2] = wrap_angle(states[:, :2])
        found.append(states[probe.uncovered(states)])
    return np.concatenate(found)


def any_start_policy(policy: SwingUpPolicy, config: PendubotSwingUpConfig,
                     library: SwingUpLibraryConfig | None = None) -> SwingUpPolicy:
    """``policy`` with a library of swing-ups from anywhere (:func:`build_swingup_library`), so that its
    controller (:func:`~fl_drake.controller.build_pendubot_controller`,
    :class:`~fl_drake.interfaces.DfkiPendubotController`) swings up from any state.

    Parameters
    ----------
    policy : SwingUpPolicy
        A learned policy.
    config : PendubotSwingUpConfig
        The config it was learned with.
    library : SwingUpLibraryConfig or None
        The grid (None = the defaults).
    """
    return replace(policy, library=build_swingup_library(policy, config, library))

