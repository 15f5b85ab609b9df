"""A learned policy made to start anywhere: :func:`build_swingup_library` and :func:`any_start_policy`.

The learning loop's policy swings up from hanging at rest. For a robot that may be anywhere (the RealAIGym
global protocol resets it 15 times to random configurations), the same planner -- the loop's collocation on the
policy's nominal model with its learned ε_u (and ε_a in the torque bound) -- plans ahead from a grid of rest states
(:class:`~fl_drake.planning.SwingUpLibraryConfig`), each with its TVLQR, and the controller
(:class:`~fl_drake.controller.LibraryStabilizer`) enters whichever plan passes nearest. The library is made once,
off line (about 1–3 s of planning per start on this machine); nothing is planned while the robot waits.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from pydrake.systems.controllers import LinearQuadraticRegulator

from fl_drake import _validation as v
from fl_drake.controller import wrap_angle
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import _plan
from fl_drake.experiments.pendubot_policy import SwingUpPolicy
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.stabilization import swing_up_feedback
from fl_drake.planning.swing_up import PlanningError
from fl_drake.planning.swingup_library import (
    LIBRARY_PLAN_DEFAULTS,
    SwingUpLibrary,
    SwingUpLibraryConfig,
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
    regulator is the LQR (the feedback's goal weights) of the same model linearised at hanging rest.

    Parameters
    ----------
    policy : SwingUpPolicy
        A learned policy (:attr:`~fl_drake.experiments.PendubotSwingUpResult.policy`).
    config : PendubotSwingUpConfig
        The config it was learned with (its planning stage; resolved here).
    library : SwingUpLibraryConfig or None
        The grid (None = the defaults: 6 × 6 starts).
    progress : callable or None
        Called after each start as ``progress(done, total, planner_time_s, feasible)``.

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
              for name in ("cost", "torque_margin", "min_duration_s")}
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
    schedules, kept, times, failures = [policy.schedule], [policy.schedule.states[0]], [0.0], []
    previous, previous_goal = None, None
    for i, start in enumerate(starts):
        target = _goal_for(start, goal)
        planner = replace(base, x_start=tuple(start), x_goal=tuple(target))
        warm = previous if previous_goal is not None and np.allclose(previous_goal, target) else None
        t0 = time.perf_counter()
        try:
            plan, _ = _plan(dynamics, planner, warm, planning.horizons_s, planning.seed_cost)
            schedule = swing_up_feedback(dynamics, plan, planning.feedback)
        except (PlanningError, ValueError) as error:
            failures.append(f"start {np.round(start, 3).tolist()}: {str(error)[:300]}")
            previous = None
            feasible = False
        else:
            schedules.append(schedule)
            kept.append(start)
            times.append(time.perf_counter() - t0)
            previous, previous_goal = plan, target
            feasible = True
        if progress is not None:
            progress(i + 1, len(starts), time.perf_counter() - t0, feasible)
    home = np.zeros(4)
    A, B = dynamics.pfl_linearization(home, 0.0)
    feedback = planning.feedback
    home_gain, _ = LinearQuadraticRegulator(A, B, np.diag(feedback.goal_state_weights),
                                            np.array([[feedback.goal_input_weight]]))
    return SwingUpLibrary(schedules=tuple(schedules), starts=np.array(kept), planner_times_s=np.array(times),
                          home_state=home, home_gain=home_gain, failures=tuple(failures))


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

