"""Swing-up from any state: follow a library plan that passes near, then balance (:class:`LibraryStabilizer`).

The any-start outer loop of the Pendubot / acrobot controller. It holds a :class:`~fl_drake.planning.SwingUpLibrary`
(plans made ahead with the learned residuals, their TVLQR gains) and the goal LQR, and at every tick t_k chooses
what to follow from the state estimate x̂_k, with the choice kept in the Context:

* **entering** (the first tick after a start or a restart, checked again two ticks later when the velocity
  estimate exists; or after leaving):
  the goal regulator if x̂ is within ``enter_radius`` of the goal, else, of the library's samples (plan p, time τ)
  within ``entry_radius`` of x̂ in the distance d(x, y)² = |wrap(q_x − q_y)|² + w_v² |q̇_x − q̇_y|², the one
  that leaves least to do: least (T_p − τ) + β d (``entry_time_per_rad`` β; ``math.inf``: the nearest); the
  plan's clock is then set so that it reads that τ now (a plan's last sample scores β d alone: entered there,
  the goal regulator takes over at the next tick, up to ``entry_radius`` from the goal). With no sample that
  near, it **goes home**;
* **going home** (the fall-back): u = −K_home wrap(x̂ − x_home), the library's LQR of hanging at rest, until a
  sample comes within ``entry_radius`` (at the latest the first plan's start, hanging at rest). Entering a plan far
  from it makes the high TVLQR gains saturate the torque and spin the robot up (measured on the global protocol
  before the fall-back existed: shoulder speeds of 20 rad/s within 80 ms, the choice chattering between plans).
  While the joints move faster than ``brake_speed`` (|q̂̇|, both joints: the passive joint's energy too leaves
  through the actuated joint's motion) it **brakes** instead: u = −``brake_gain`` q̂̇_a, which the PFL saturates
  into τ_a ≈ −τ_max sign(q̇_a) unless q̇_a is small, the fastest way the actuated joint has to shed the energy
  (dE/dt = τ_a q̇_a). The hanging LQR far from hanging does not shed it: the global
  protocol's reset PID, whose errors are not wrapped, then unwinds the turns the robot made and hands it back
  faster at every reset (measured, the seed-2 policy on reset seed 2: hand-back speeds median 47, up to 110 rad/s,
  7 swing-ups of 16, uptime 0.246; braking above 5 rad/s: median 15.5 rad/s, 11 of 16, 0.455). Once the actuated
  joint is slow (|q̂̇_a| <= ``brake_speed``) while the passive one still spins, braking would lock the actuated joint
  and shed nothing (no power flows through a joint at rest: measured, the passive elbow spinning at 9–14 rad/s
  for the rest of a 5-s segment). It then **sheds through the coupling**: u = −``shed_damping`` q̂̇_a +
  ``shed_gain`` (M_ap / M_pp) q̂̇_p, with the nominal mass matrix at q̂. The passive joint obeys
  M_pp q̈_p = −M_pa u − n_p, so its energy changes at −M_pa u q̇_p (+ the terms of the actuated joint's motion) and
  this command draws it out at ``shed_gain`` M_pa² / M_pp q̇_p² (measured on the global protocol, Pendubot policies
  of seeds 0, 2, 4 on reset seeds 1, 3, 5, 7, with κ = 21.6 and c = 20 in a scratch variant of this command:
  segments stuck going home 16 of 192 → 10, mean uptime 0.554 → 0.584; the defaults κ = c = 20 are that rounded);
* **following** plan p: u = u_d(τ) − K(τ)(x̂ − x_d(τ)) (the TVLQR of :class:`TrajectoryStabilizer`, the same
  velocity lag), τ = t − t_start; at τ >= T_p the goal regulator takes over (as in :class:`TrajectoryStabilizer`);
  beyond ``track_radius`` from x_d(τ) it re-enters at the sample it would enter (as above) if that sample is
  nearer than ``switch_ratio`` times the current distance (hysteresis; a nearer sample that leaves more to do
  does not count: choosing only among the samples within ``switch_ratio`` times the distance did less well in
  the measurement of ``entry_time_per_rad``, β = 1 on reset seeds 100–109: +0.012 ± 0.013 mean uptime over the
  nearest rule, against +0.037 ± 0.018 for this one), and
  beyond ``abandon_radius`` without one it goes home;
* **balancing**: u = −K_goal wrap(x̂ − x_goal); beyond ``leave_radius`` from the goal (a push, a reset out of the
  LQR's basin) it re-enters or goes home as when following. With the defaults (leave 1.1 > abandon 1.0) a
  regulator that hands back with no sample to enter goes home at once, to the hanging LQR, even from near the top
  (seen after a −4 N·m, 0.1-s shoulder pulse: whether the robot is swung up again from there is chance).

No plan is made on line: every call costs one interpolation, and the ticks that look for a sample to enter one query
of a k-d tree over the library's samples (``scipy.spatial.cKDTree`` with the positions' periodic boundaries, about
20,000 samples for 36 plans: ~30 µs for the nearest, against ~1.8 ms for a vectorised brute-force distance; about
11,000 samples for 48 plans: ~70 µs for all those within 0.6, a median 14 and at most 190 of them over random
states; measured on this 2-core machine under load). Entered at a plan's start, the command is the
:class:`TrajectoryStabilizer`'s along that plan. From hanging at rest that plan need not be the first one (the
policy's own swing-up): a library whose grid holds hanging at rest (the 6 × 6 default) has a second plan from
there, and the committed robustness library enters that one under either entry rule.

Ports: input ``estimated_state`` (4); outputs ``acceleration_command`` (1) [rad/s²], ``reference_state`` (4) and
``active_plan`` (1: the plan followed, −1 while balancing, −2 while going home). Discrete state
``[k_held, plan, t_start, k_first]`` (step index of the tick it was updated at, −1 before the first; plan index,
−1 or −2; the plan's clock origin [s]; the first tick's index), updated at every tick; the choice for tick k is
formed once in a cache entry that the outputs and the update share, behind a one-entry memo keyed by the tick, the
held state and the estimate (outside the Context, but a pure function's: nothing to reset).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem, ValueProducer
from scipy.spatial import cKDTree

from fl_drake import _validation as v
from fl_drake._sampling import step_index
from fl_drake.controller._sampled_feedback import (
    SampledFeedback,
    check_schedule_arrays,
    feedback_command,
    wrap_angle,
)
from fl_drake.controller.library_switching import LibrarySwitchingConfig
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.swingup_library import SwingUpLibrary

__all__ = ["LibraryStabilizer"]

_GOAL = -1
_HOME = -2
_TWO_PI = 2.0 * math.pi
_TREE_MARGIN = 10.0
"""Weighted-velocity margin of the k-d tree's boxes beyond the samples' extremes [rad]."""
_SETTLE_TICKS = 2
"""Ticks after a (re)start at which the choice is checked again: the first tick's velocity estimate is 0 (the
estimator has one sample), not the robot's, so a choice made on it is re-examined once the velocity exists."""


class LibraryStabilizer(LeafSystem):
    """Any-start outer loop over a plan library, then the goal LQR (see the module docstring).

    Parameters
    ----------
    library : SwingUpLibrary
        The plans (their schedules' goal state and goal gain: the first plan's).
    period_s : float
        Control period Tc [s], > 0 (keyword): the choice and the command are those of the tick t_k.
    velocity_lag_s : float
        δ >= 0 [s] (keyword): the estimate's velocity lag (:attr:`FiniteDifferenceEstimator.velocity_lag_s`).
    switching : LibrarySwitchingConfig or None
        Radii and weights (keyword; None = the defaults).
    actuated_joint : int
        The joint whose acceleration the command is: 0 the shoulder (the Pendubot), 1 the elbow (the acrobot)
        (keyword, required: the braking command damps it; a policy's ``actuated_joint``).
    nominal_parameters : PendubotParameters
        The controller's nominal model (keyword, required): its mass matrix gives the shedding command's
        M_ap / M_pp (a policy's ``nominal_parameters``).
    """

    def __init__(self, library: SwingUpLibrary, *, period_s: float, actuated_joint: int,
                 nominal_parameters: PendubotParameters, velocity_lag_s: float = 0.0,
                 switching: LibrarySwitchingConfig | None = None) -> None:
        super().__init__()
        o = type(self).__name__
        v.instance(o, "library", library, SwingUpLibrary)
        v.instance(o, "nominal_parameters", nominal_parameters, PendubotParameters)
        self._home_state, self._home_gain = library.home_state, library.home_gain
        self._period = v.positive(o, "period_s", period_s, unit="s")
        lag = v.positive(o, "velocity_lag_s", velocity_lag_s, allow_zero=True, unit="s")
        self._actuated_velocity = 2 + v.integer(o, "actuated_joint", actuated_joint, 0, 1)
        self._mass_matrix = PendubotDynamics(nominal_parameters, actuated_joint=actuated_joint).mass_matrix_entries
        self._switching = switching = (LibrarySwitchingConfig() if switching is None
                                       else v.instance(o, "switching", switching, LibrarySwitchingConfig))
        self._plans = []
        for i, s in enumerate(library.schedules):
            arrays = check_schedule_arrays(s.times, s.states, s.commands, s.gains, prefix=f"library.schedules[{i}].")
            self._plans.append(SampledFeedback(*arrays, velocity_lag_s=lag))
        first = library.schedules[0]
        self._goal_state = np.asarray(first.goal_state, dtype=float).ravel()
        self._goal_gain = np.asarray(first.goal_gain, dtype=float)
        if self._goal_state.shape != (4,) or self._goal_gain.shape != (1, 4):
            raise v.fail(o, "library", "schedules with a (4,) goal state and a (1, 4) goal gain",
                         f"{self._goal_state.shape} and {self._goal_gain.shape}")
        refs = [p.reference_samples() for p in self._plans]
        self._sample_states = np.concatenate(refs)
        self._sample_plan = np.concatenate([np.full(len(r), i) for i, r in enumerate(refs)])
        self._sample_time = np.concatenate([p.times for p in self._plans])
        self._sample_left = np.array([p.end_time for p in self._plans])[self._sample_plan] - self._sample_time
        self._weights = np.array([1.0, 1.0, switching.velocity_weight_s, switching.velocity_weight_s])
        # the tree's space: positions in [0, 2π) (periodic), weighted velocities shifted into [0, 2V) with V beyond
        # every sample by a margin, so that the velocity boxes never wrap; queries are clipped into them
        scaled = self._sample_states[:, 2:] * self._weights[2:]
        self._half_box = float(np.abs(scaled).max(initial=0.0)) + _TREE_MARGIN
        self._box = np.array([2.0 * np.pi, 2.0 * np.pi, 2.0 * self._half_box, 2.0 * self._half_box])
        self._tree = cKDTree(self._embed(self._sample_states), boxsize=self._box)
        # a memo of the last tick's values keyed by everything they depend on (tick, held state, estimate): the
        # tick is computed two or three times per step otherwise (the update and the readers after the
        # estimator's update invalidate the cache with unchanged values). A pure function's memo: it holds no state
        # of a simulation, so two contexts can share it.
        self._memo: tuple[object, np.ndarray | None] = (None, None)
        self._state_index = self.DeclareDiscreteState(np.array([-1.0, _HOME, 0.0, 0.0]))
        self._state_port = self.DeclareVectorInputPort("estimated_state", 4)
        self._tick = self.DeclareCacheEntry(
            "choice, command and reference of the current tick",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(4 + 1 + 4)).Clone, calc=self._calc_tick),
            {self.time_ticket(), self.xd_ticket(), self._state_port.ticket()})
        prereqs = {self._tick.ticket()}
        self._command_port = self.DeclareVectorOutputPort("acceleration_command", 1, self._calc_command,
                                                          prerequisites_of_calc=prereqs)
        self._reference_port = self.DeclareVectorOutputPort("reference_state", 4, self._calc_reference,
                                                            prerequisites_of_calc=prereqs)
        self._plan_port = self.DeclareVectorOutputPort("active_plan", 1, self._calc_plan,
                                                       prerequisites_of_calc=prereqs)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    @property
    def switching(self) -> LibrarySwitchingConfig:
        """The switching rule's radii and weights."""
        return self._switching

    @property
    def actuated_joint(self) -> int:
        """The joint the command accelerates (0 the shoulder, 1 the elbow)."""
        return self._actuated_velocity - 2

    # ------------------------------------------------------------------ the choice
    def _embed(self, states: np.ndarray) -> np.ndarray:
        out = np.empty(np.shape(states))
        positions = np.mod(states[..., :2], 2.0 * np.pi)
        positions[positions >= 2.0 * np.pi] = 0.0  # np.mod(−1e−17, 2π) rounds to 2π: outside the periodic box
        out[..., :2] = positions
        v = np.clip(states[..., 2:] * self._weights[2:], -self._half_box, self._half_box * (1.0 - 1e-12))
        out[..., 2:] = v + self._half_box
        return out

    def _nearest(self, x: np.ndarray) -> tuple[int, float]:
        """(index, distance) of the library sample nearest to x (exact inside the tree's velocity box: up to
        ``_TREE_MARGIN`` / w_v beyond the fastest sample; beyond it the query is clipped into the box)."""
        _, j = self._tree.query(self._embed(x))
        return int(j), self._point_distance(x, self._sample_states[int(j)])

    def _entry_sample(self, x: np.ndarray, radius: float) -> int | None:
        """The sample to enter within ``radius`` of x (least time left + β·distance), or None."""
        beta = self._switching.entry_time_per_rad
        if math.isinf(beta):
            j, d = self._nearest(x)
            return j if d <= radius else None
        # the tree's ball holds every sample within radius (clipping a fast query's velocity only brings it nearer)
        found = np.asarray(self._tree.query_ball_point(self._embed(x), radius), dtype=int)
        if found.size == 0:
            return None
        e = x - self._sample_states[found]
        e[:, :2] = wrap_angle(e[:, :2])
        d = np.sqrt(((e * self._weights) ** 2).sum(axis=1))
        inside = d <= radius
        if not inside.any():
            return None
        found, d = found[inside], d[inside]
        return int(found[np.argmin(self._sample_left[found] + beta * d)])

    def _enter(self, t: float, x: np.ndarray, goal_distance: float, current: float | None) -> tuple[int, float]:
        """Goal, a library sample, or home (``current``: the distance to beat by ``switch_ratio``; None =
        nothing to beat)."""
        sw = self._switching
        if goal_distance <= sw.enter_radius:
            return _GOAL, t
        j = self._entry_sample(x, sw.entry_radius)
        if j is None or (current is not None
                         and not self._point_distance(x, self._sample_states[j]) < sw.switch_ratio * current):
            return _HOME, t
        return int(self._sample_plan[j]), t - float(self._sample_time[j])

    def choose(self, t: float, x: np.ndarray, plan: int, t_start: float, settled: bool = False) -> tuple[int, float]:
        """The (plan, clock origin) to follow at a tick, given the previous choice (the rules of the module docstring).

        Parameters
        ----------
        t : float
            The tick's time t_k [s].
        x : numpy.ndarray
            (4,) state estimate (q̂, q̂̇) [rad, rad/s].
        plan : int
            The previous choice: a plan index, −1 the goal regulator, −2 home (also before the first tick).
        t_start : float
            The previous choice's clock origin [s] (plan time τ = t − t_start).
        settled : bool
            The first tick with a velocity estimate after a (re)start: a choice made on the first tick's zero
            velocity is kept only if it still fits, else the library is entered afresh (no hysteresis).

        Returns
        -------
        tuple[int, float]
            (plan, clock origin): a plan index, −1 or −2, and the time its clock reads 0 [s].
        """
        sw = self._switching
        goal_distance = self._point_distance(x, self._goal_state)
        if plan == _HOME:
            return self._enter(t, x, goal_distance, None)
        if plan >= 0:
            follower = self._plans[plan]
            tau = t - t_start
            if tau >= follower.end_time:
                return _GOAL, t_start
            current = self._point_distance(x, follower.interpolate(tau)[0])
            if current <= sw.track_radius:
                return plan, t_start
        else:
            current = goal_distance
            if current <= sw.leave_radius:
                return plan, t_start
        if settled:
            return self._enter(t, x, goal_distance, None)
        choice = self._enter(t, x, goal_distance, current)
        if choice[0] == _HOME and current <= sw.abandon_radius:
            return plan, t_start
        return choice

    def _point_distance(self, x: np.ndarray, y: np.ndarray) -> float:
        """d(x, y) of two (4,) states, in scalar arithmetic (a tiny array costs more in numpy than in floats)."""
        w = self._weights[2]
        return math.sqrt(math.remainder(x[0] - y[0], _TWO_PI) ** 2 + math.remainder(x[1] - y[1], _TWO_PI) ** 2
                         + (w * (x[2] - y[2])) ** 2 + (w * (x[3] - y[3])) ** 2)

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        k = step_index(context.get_time(), self._period)
        held = context.get_discrete_state(self._state_index).get_value()
        x = np.asarray(self._state_port.Eval(context), dtype=float)
        key = (k, held.tobytes(), x.tobytes())
        out = value.get_mutable_value()
        if key == self._memo[0]:
            out[:] = self._memo[1]
            return
        self._tick_values(k, held, x, out)
        self._memo = (key, out.copy())

    def _tick_values(self, k: int, held: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
        t = k * self._period
        first = k if held[0] < 0 else int(held[3])
        if int(held[0]) == k:
            plan, t_start = int(held[1]), float(held[2])
        else:
            plan, t_start = self.choose(t, x, _HOME if held[0] < 0 else int(held[1]), float(held[2]),
                                        settled=k - first == _SETTLE_TICKS)
        out[:4] = (k, plan, t_start, first)
        if plan == _HOME:
            x_ref, u_ref, gain = self._home_state, np.zeros(1), self._home_gain
            if math.hypot(x[2], x[3]) > self._switching.brake_speed:  # shed the energy first
                out[4] = self._shedding_command(x)
                out[5:] = x_ref
                return
        elif plan >= 0:
            x_ref, u_ref, gain = self._plans[plan].interpolate(t - t_start)
        else:
            x_ref, u_ref, gain = self._goal_state, np.zeros(1), self._goal_gain
        out[4] = feedback_command(x_ref, u_ref, gain, x)[0]
        out[5:] = x_ref

    def _shedding_command(self, x: np.ndarray) -> float:
        """Going home too fast: brake the actuated joint, or (it slow, the passive joint not) shed through the
        coupling (module docstring)."""
        sw, a = self._switching, self._actuated_velocity
        if abs(x[a]) > sw.brake_speed or sw.shed_gain == 0.0:
            return -sw.brake_gain * x[a]
        _, m_ap, m_pp = self._mass_matrix(x[1])
        return -sw.shed_damping * x[a] + sw.shed_gain * float(m_ap / m_pp) * x[5 - a]

    def uncovered(self, states: np.ndarray) -> np.ndarray:
        """Which states no library sample is within ``entry_radius`` of (where the controller would go home).

        Parameters
        ----------
        states : numpy.ndarray
            ``(N, 4)`` states (q, q̇) [rad, rad/s].

        Returns
        -------
        numpy.ndarray
            ``(N,)`` bool.
        """
        states = np.asarray(states, dtype=float).reshape(-1, 4)
        distances, _ = self._tree.query(self._embed(states))
        return np.asarray(distances) > self._switching.entry_radius

    def _update(self, context: Context, state: DiscreteValues) -> None:
        state.get_mutable_vector(self._state_index).SetFromVector(self._tick.Eval(context)[:4])

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._tick.Eval(context)[4])

    def _calc_reference(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick.Eval(context)[5:])

    def _calc_plan(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._tick.Eval(context)[1])

    def get_estimated_state_input_port(self):
        """Input ``estimated_state`` (4): (q̂, q̂̇) [rad, rad/s]."""
        return self._state_port

    def get_acceleration_command_output_port(self):
        """Output ``acceleration_command`` (1) [rad/s²]."""
        return self._command_port

    def get_reference_state_output_port(self):
        """Output ``reference_state`` (4): the followed plan's reference, the goal, or home."""
        return self._reference_port

    def get_active_plan_output_port(self):
        """Output ``active_plan`` (1): the index of the plan followed, −1 while balancing."""
        return self._plan_port
