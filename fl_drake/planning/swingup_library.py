"""A library of swing-up plans from many start states: :class:`SwingUpLibrary` and :class:`SwingUpLibraryConfig`.

A robot reset to an arbitrary configuration (the RealAIGym global protocol) cannot wait seconds for a collocation
solve. The library holds swing-ups planned ahead, with the learned residuals, from a grid of rest states over the
torus; :class:`~fl_drake.controller.LibraryStabilizer` enters a plan that passes near the current state (of those
samples, the one that leaves least to do), at that sample, so every plan's every sample is a start (rest states
from the grid, moving states from the plans' middles). :func:`~fl_drake.experiments.build_swingup_library` makes
one from a learned policy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from fl_drake import _validation as v
from fl_drake.choices import PlannerCost
from fl_drake.planning.stabilization import FeedbackSchedule

__all__ = ["GROWTH_SEED", "LIBRARY_PLAN_DEFAULTS", "SwingUpLibrary", "SwingUpLibraryConfig", "cover_states",
           "library_start_states"]

LIBRARY_PLAN_DEFAULTS: Mapping[int, Mapping[str, object]] = MappingProxyType({
    0: MappingProxyType({"cost": PlannerCost.MIN_TIME, "min_duration_s": 0.7, "torque_margin": 0.25,
                         "growth_plans": 12}),
    1: MappingProxyType({}),
})
"""How the library plans by default, per actuated joint (0: the Pendubot, 1: the acrobot); a missing entry is the
learning loop's planner's own value (the v2 leaderboard cost, 1 s at least, 10 % margin on the DFKI robots) and no
growth plans.

The global protocol scores the time up only. Measured on the DFKI C.0 robots at 30 % mismatch with
``run_global_swingup`` (uptime score, mean over the reset seeds named; swing-ups in brackets):

* Pendubot, seed-0 policy, reset seeds 1, 3, 5: the loop's leaderboard cost 0.447 (34 of 48), effort + 10·T 0.464
  (33), min_time 0.500 (41); min_time with ``min_duration_s`` 0.7 0.514 (42), with ``torque_margin`` 0.25 0.544
  (42), with both **0.582** (41), with margin 0.4 0.474 (38). The seed-2 and seed-4 policies, reset seeds 1, 3:
  0.415 → 0.552 and 0.441 → 0.495 from the loop's settings to these.
* acrobot, seed-0 policy, reset seeds 1, 3: the loop's settings 0.458 (24 of 32), the Pendubot's 0.375 (17): the
  acrobot keeps its loop's.
* Growth (``growth_plans``), Pendubot, seed-0, -2 and -4 policies, reset seeds 1, 3, 5, 7 (192 segments), with
  the shedding command of :class:`~fl_drake.controller.LibraryStabilizer` at κ = 21.6 (its measurement): the grid
  alone 0.584 (21 segments without a swing-up, 10 of them stuck going home), with 12 growth plans 0.602 (8, none
  stuck); the same grown libraries with the default κ = 20: 0.587 (13, none stuck) — one run's spread is about
  ±0.04. The acrobot's growth is not measured: it has none by default.
"""


GROWTH_SEED = 1_000_000
"""The first reset seed of a library's growth runs (:class:`SwingUpLibraryConfig`)."""


@dataclass(frozen=True)
class SwingUpLibraryConfig:
    """Which start states a library plans from, and how (validated: ``ValueError`` naming the field).

    Parameters
    ----------
    starts_per_joint : int
        n >= 1: the rest states ``(q1, q2, 0, 0)`` with ``q1, q2 ∈ {−π + 2πi/n}`` (i = 0 … n−1, n² states, the
        goal's own grid point skipped) [rad]. 6 gives steps of 60°.
    max_duration_s : float or None
        Upper bound of every library plan's duration [s] (None = the learning loop's planner's ``max_duration``).
    min_duration_s : float or None
        Lower bound of every library plan's duration [s] (a min-time plan ends on it when the robot could swing up
        faster); above the learning loop's ``max_duration`` it raises that bound to itself.
    cost : PlannerCost or None
        The library plans' cost. The policy's own plan (plan 0) is kept whatever it is.
    torque_margin : float or None
        Fraction of the torque limit the library plans leave to the feedback, in [0, 1): a plan entered off its
        start needs authority to correct.

    goal_radius : float
        Grid starts within this distance of the goal (wrapped position error norm [rad]) are not planned: the
        goal regulator starts there.
    growth_plans : int or None
        G >= 0: plans added from the states the grid's library leaves uncovered (0 = none; None = the robot's
        default, :data:`LIBRARY_PLAN_DEFAULTS`, else 0). :func:`~fl_drake.experiments.build_swingup_library`
        simulates ``growth_runs`` global-protocol runs of the grid's library on the policy's *nominal* model
        (never the true robot), collects the controlled states no library sample is within the controller's
        ``entry_radius`` of, and plans from the G states that cover most of them (greedy: the state with most
        uncovered states within ``entry_radius``, those removed, again). In the manner of LQR-trees: plans where
        the robot goes and the library does not.
    growth_runs : int
        R >= 1: the simulated runs (reset seeds :data:`GROWTH_SEED` + i, i < R: never a benchmark's 0–9).
    growth_resets : int
        Resets per simulated run, >= 1 (the benchmark's 15).
    growth_duration_s : float
        Duration of each simulated run [s], > 0 (the benchmark's 60), a whole number of the policy's periods.

    Notes
    -----
    ``None`` in ``min_duration_s``, ``cost`` or ``torque_margin`` is the robot's default
    (:data:`LIBRARY_PLAN_DEFAULTS`, by actuated joint), and where the robot has none the learning loop's planner's
    own value (its ``min_duration``, ``cost``, ``torque_margin``). A ``max_duration_s`` below the minimum duration
    that results is refused by :func:`~fl_drake.experiments.build_swingup_library` (``ValueError``).
    """

    starts_per_joint: int = 6
    max_duration_s: float | None = None
    min_duration_s: float | None = None
    cost: PlannerCost | None = None
    torque_margin: float | None = None
    goal_radius: float = 0.3
    growth_plans: int | None = None
    growth_runs: int = 2
    growth_resets: int = 15
    growth_duration_s: float = 60.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "starts_per_joint", v.integer(o, "starts_per_joint", self.starts_per_joint, 1))
        for name in ("max_duration_s", "min_duration_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, v.positive(o, name, getattr(self, name), unit="s"))
        if self.min_duration_s is not None and self.max_duration_s is not None \
                and self.min_duration_s > self.max_duration_s:
            raise v.fail(o, "min_duration_s", f"at most max_duration_s = {self.max_duration_s:g} s",
                         self.min_duration_s)
        if self.cost is not None:
            object.__setattr__(self, "cost", v.choice(o, "cost", self.cost, PlannerCost))
        if self.torque_margin is not None:
            object.__setattr__(self, "torque_margin", v.real(o, "torque_margin", self.torque_margin, 0.0, 1.0,
                                                             high_open=True))
        object.__setattr__(self, "goal_radius", v.positive(o, "goal_radius", self.goal_radius, unit="rad"))
        if self.growth_plans is not None:
            object.__setattr__(self, "growth_plans", v.integer(o, "growth_plans", self.growth_plans, 0))
        object.__setattr__(self, "growth_runs", v.integer(o, "growth_runs", self.growth_runs, 1))
        object.__setattr__(self, "growth_resets", v.integer(o, "growth_resets", self.growth_resets, 1))
        object.__setattr__(self, "growth_duration_s", v.positive(o, "growth_duration_s", self.growth_duration_s,
                                                                 unit="s"))


def library_start_states(config: SwingUpLibraryConfig, goal: np.ndarray) -> np.ndarray:
    """The grid's rest states in a snake order (neighbours consecutive, for warm starts), the goal's skipped.

    Parameters
    ----------
    config : SwingUpLibraryConfig
        The grid (``starts_per_joint``) and the radius around the goal left out (``goal_radius``).
    goal : numpy.ndarray
        (4,) the goal state [rad, rad/s] (positions compared wrapped).

    Returns
    -------
    numpy.ndarray
        ``(P, 4)`` start states ``(q1, q2, 0, 0)`` [rad, rad/s].
    """
    n = config.starts_per_joint
    grid = -math.pi + 2.0 * math.pi * np.arange(n) / n
    starts = []
    for i, q1 in enumerate(grid):
        for q2 in (grid if i % 2 == 0 else grid[::-1]):
            error = np.pi - np.mod(np.pi - (np.array([q1, q2]) - goal[:2]), 2.0 * np.pi)
            if np.linalg.norm(error) > config.goal_radius:
                starts.append((q1, q2, 0.0, 0.0))
    return np.array(starts, dtype=float).reshape(-1, 4)


def cover_states(states: np.ndarray, radius: float, velocity_weight_s: float, count: int,
                 stride: int = 5) -> np.ndarray:
    """Up to ``count`` states that cover most of ``states``, greedily: the candidate with the most states within
    ``radius``, those removed, again, until none is left.

    Distances are the library's, d(x, y) = sqrt(|wrap(q_x − q_y)|² + w_v²|q̇_x − q̇_y|²) [rad].

    Parameters
    ----------
    states : numpy.ndarray
        ``(N, 4)`` states (q, q̇) [rad, rad/s].
    radius : float
        A state covers those within this distance [rad], > 0.
    velocity_weight_s : float
        w_v [s], > 0.
    count : int
        Most states returned, >= 0.
    stride : int
        Every ``stride``-th remaining state is a candidate, >= 1 (all are counted).

    Returns
    -------
    numpy.ndarray
        ``(M, 4)`` chosen states, M <= count, in the order chosen (most covered first).
    """
    o = "cover_states"
    remaining = np.asarray(states, dtype=float).reshape(-1, 4)
    radius = v.positive(o, "radius", radius, unit="rad")
    w = v.positive(o, "velocity_weight_s", velocity_weight_s, unit="s")
    count, stride = v.integer(o, "count", count, 0), v.integer(o, "stride", stride, 1)

    def distances(x: np.ndarray) -> np.ndarray:
        e = np.remainder(remaining[:, :2] - x[:2] + np.pi, 2.0 * np.pi) - np.pi
        return np.sqrt((e ** 2).sum(axis=1) + (w ** 2) * ((remaining[:, 2:] - x[2:]) ** 2).sum(axis=1))

    chosen = []
    while remaining.shape[0] and len(chosen) < count:
        candidates = remaining[::stride]
        covered = [int((distances(x) <= radius).sum()) for x in candidates]
        best = candidates[int(np.argmax(covered))].copy()
        chosen.append(best)
        remaining = remaining[distances(best) > radius]
    return np.array(chosen, dtype=float).reshape(-1, 4)


@dataclass(frozen=True, eq=False)
class SwingUpLibrary:
    """Swing-up plans with their TVLQR schedules, entered at any sample (numpy arrays only; picklable).

    Attributes
    ----------
    schedules : tuple[FeedbackSchedule, ...]
        P >= 1 schedules; all share the goal state (up to 2π in the positions) and the goal gain of the first.
    starts : numpy.ndarray
        ``(P, 4)`` the state each plan starts from [rad, rad/s].
    planner_times_s : numpy.ndarray
        ``(P,)`` wall time of each plan's solve and gains [s] (0 for a plan made elsewhere).
    home_state : numpy.ndarray
        ``(4,)`` the fall-back's equilibrium (hanging at rest, (0, 0, 0, 0)) [rad, rad/s].
    home_gain : numpy.ndarray
        ``(1, 4)`` its LQR gain (on the PFL-linearised model with the learned residuals), u = −K wrap(x − home).
    failures : tuple[str, ...]
        One line per grid start that no plan was found from (its start state and the planner's message).
    """

    schedules: tuple[FeedbackSchedule, ...]
    starts: np.ndarray
    planner_times_s: np.ndarray
    home_state: np.ndarray
    home_gain: np.ndarray
    failures: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        o = type(self).__name__
        schedules = tuple(self.schedules)
        if not schedules or not all(isinstance(s, FeedbackSchedule) for s in schedules):
            raise v.fail(o, "schedules", "a non-empty sequence of FeedbackSchedule", self.schedules)
        starts = np.array(self.starts, dtype=float)
        if starts.shape != (len(schedules), 4) or not np.isfinite(starts).all():
            raise v.fail(o, "starts", f"a finite ({len(schedules)}, 4) array", f"shape {starts.shape}")
        times = np.array(self.planner_times_s, dtype=float)
        if times.shape != (len(schedules),) or not (times >= 0.0).all():
            raise v.fail(o, "planner_times_s", f"({len(schedules)},) wall times >= 0 [s]", self.planner_times_s)
        home, gain = np.array(self.home_state, dtype=float), np.array(self.home_gain, dtype=float)
        if home.shape != (4,) or not np.isfinite(home).all():
            raise v.fail(o, "home_state", "a finite (4,) state", self.home_state)
        if gain.shape != (1, 4) or not np.isfinite(gain).all():
            raise v.fail(o, "home_gain", "a finite (1, 4) gain", self.home_gain)
        object.__setattr__(self, "home_state", home)
        object.__setattr__(self, "home_gain", gain)
        object.__setattr__(self, "schedules", schedules)
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "planner_times_s", times)
        object.__setattr__(self, "failures", tuple(str(f) for f in self.failures))

    @property
    def size(self) -> int:
        """Number of plans P."""
        return len(self.schedules)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Every plan's arrays under ``"<field>_<i>"`` plus ``starts``, ``planner_times_s``, ``failures`` (for
        ``numpy.savez``; no pickle)."""
        out = {"starts": self.starts, "planner_times_s": self.planner_times_s, "home_state": self.home_state,
               "home_gain": self.home_gain, "failures": np.array(self.failures, dtype=str)}
        for i, schedule in enumerate(self.schedules):
            out.update({f"{name}_{i}": value for name, value in schedule.to_arrays().items()})
        return out

    @classmethod
    def from_arrays(cls, arrays) -> SwingUpLibrary:
        """Rebuild a library written by :meth:`to_arrays`.

        Parameters
        ----------
        arrays : Mapping[str, numpy.ndarray]
            The entries of :meth:`to_arrays`.
        """
        starts = np.asarray(arrays["starts"], dtype=float)
        names = [f for f in FeedbackSchedule.__dataclass_fields__]
        schedules = tuple(FeedbackSchedule.from_arrays({n: arrays[f"{n}_{i}"] for n in names})
                          for i in range(starts.shape[0]))
        return cls(schedules=schedules, starts=starts, planner_times_s=arrays["planner_times_s"],
                   home_state=arrays["home_state"], home_gain=arrays["home_gain"],
                   failures=tuple(str(f) for f in np.asarray(arrays["failures"]).ravel()))
