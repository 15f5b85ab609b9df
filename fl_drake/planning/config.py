"""Settings of the swing-up planner (:class:`SwingUpConfig`), validated on construction."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fl_drake import _validation as v
from fl_drake.choices import InputKind, PlannerCost, Solver, Transcription

__all__ = ["SwingUpConfig"]


@dataclass(frozen=True)
class SwingUpConfig:
    """Settings of :class:`~fl_drake.planning.SwingUpPlanner`.

    Every field is checked in ``__post_init__``: a wrong type or value raises ``ValueError`` naming the field.
    ``solver``, ``input_kind``, ``cost`` and ``transcription`` accept their enum members or the plain strings.

    Parameters
    ----------
    num_knots : int
        Collocation knots N (>= 5); N − 1 equal intervals of length h, T = (N − 1) h.
    min_duration, max_duration : float
        Bounds on the duration T [s]; 0 < min_duration <= max_duration.
    torque_margin : float
        Fraction of the torque limit kept for feedback: planned |τ| ≤ (1 − torque_margin)·limit; in [0, 1).
    torque_limit : float or None
        Actuator limit [N·m] (> 0); None = the model's ``params.torque_limit``.
    time_weight : float
        Weight w of the duration T in the ``effort`` and ``energy`` costs [cost unit per s]; >= 0.
    solver : Solver
        Nonlinear solver: ``"snopt"`` (SQP, the default and the paper's) or ``"ipopt"``.
    num_starts : int
        Seeded random cold starts (>= 1) whose best is kept.
    max_starts : int
        If none of the ``num_starts`` succeeds, further cold starts are tried until one does, up to this total
        (>= num_starts).
    seed : int
        Seed of the cold-start guesses (>= 0).
    cold_starts_with_warm : int
        Extra cold starts tried even when the warm start succeeds (>= 0; 0 = keep the warm result).
    velocity_bound : float
        |q̇_i| ≤ velocity_bound at every knot [rad/s] (> 0).
    position_bound : float
        |q_i| ≤ position_bound at every knot [rad] (> 0); forbids spinning solutions.
    max_solver_iterations : int
        Major-iteration (SNOPT) / iteration (IPOPT) limit per solve (>= 1).
    x_start, x_goal : tuple[float, float, float, float]
        Boundary states (q1, q2, q̇1, q̇2) [rad, rad/s].
    input_kind : InputKind
        Decision input: ``"torque"`` (shoulder torque τ [N·m]) or ``"acceleration"`` (u = q̈_a [rad/s²], with the
        torque τ = M̄u + n̄ + ε_a the collocated PFL will need bounded).
    bound_midpoint_torque : bool
        Kept for compatibility: False bounds the torque at the knots only (as if ``torque_samples_per_interval``
        were 0, and without the refinement of ``max_torque_refinements``); True (default) bounds it along the
        interpolated plan. No effect for ``"torque"``.
    torque_samples_per_interval : int
        With ``input_kind="acceleration"``: interior points per interval, at s = j/(S + 1), j = 1..S of the
        cubic-Hermite state and first-order-hold input (what the stabilizer follows), where |τ| is bounded in
        addition to the knots (>= 0; odd values include the collocation midpoint; default 2, the refinement below
        adds points where the 1-ms check finds peaks: measured faster than 1 or 3 at the same final bound). A
        first-order-hold torque (``"torque"``) bounded at the knots is bounded everywhere, so it needs none.
    torque_check_step : float
        After a solve, the planned torque is sampled every ``torque_check_step`` along the interpolated plan
        [s] (> 0; the plant's time step, 1 ms, by default) ...
    torque_check_tolerance : float
        ... and, where it exceeds the bound by more than this fraction of it (>= 0), the worst sample of every
        offending interval becomes an extra bound point and the problem is re-solved from the solution.
    max_torque_refinements : int
        Such refinement rounds at most (>= 0; 0 = none). The plan's ``max_torque`` reports the final check.
    cost : PlannerCost
        ``"effort"`` ∫τ² dt + w·T [N²·m²·s] (default); ``"energy"`` ∫|q̇_a τ| dt (smoothed) + w·T [J];
        ``"min_time"`` T [s]; ``"leaderboard"`` a smooth surrogate 1 − score of the RealAIGym v2 pendubot score
        (see :mod:`fl_drake.planning.costs`). ``"energy"`` and ``"min_time"`` add ``effort_regularization``·∫τ² dt.
        Minimum-time problems are the hardest (bang-bang torques): cold starts may need many attempts; warm-start
        them from an ``effort`` plan.
    effort_regularization : float
        Weight of ∫τ² dt added to the ``energy`` and ``min_time`` costs [cost unit per N²·m²·s]; >= 0.
    power_smoothing : float
        δ of the smooth |p| ≈ √(p² + δ²) − δ of the mechanical power p = q̇_a τ [W] (``energy``, ``leaderboard``);
        > 0. The smooth value is below |p| by at most δ; 0.3 W solved faster than 0.05 W on seed 0 of both robots
        (a smaller δ makes the cost nearly non-smooth where the power changes sign).
    feasibility_tolerance : float
        SNOPT's "Major feasibility tolerance" (> 0, < 1): the largest nonlinear constraint violation SNOPT accepts,
        relative to the size of the solution vector, so the violation in physical units can be a few times larger
        (measured up to 5e-6 at the default 1e-6 on rest-to-rest problems with |q̇| up to ~10 rad/s). IPOPT keeps
        its own defaults.
    residual_variance_weight : float
        Weight w_σ of the ε_u trust-region penalty (>= 0; 0 = none): the cost gains w_σ·∫ r dt, priced as squared
        torque [N²·m²] (each cost weighs it as it weighs ∫τ² dt: 1 for ``effort``, ``effort_regularization`` for
        ``energy`` and ``min_time``, the τ-cost slope π/(5·20) at 0 for ``leaderboard``), where
        r = σ²_u(x, u)/σ²_prior ∈ [0, 1] is ε_u's posterior variance relative to its prior's at the knots: ~0 where the
        trials' samples pin ε_u down, 1 where it only extrapolates. It keeps re-plans where the learned model is
        known (acceleration input only; no effect without an ε_u with samples).
    transcription : Transcription
        How the program is transcribed: ``"fast"`` (default) the Hermite–Simpson program of
        :class:`~fl_drake.planning.transcription.HermiteSimpsonTranscription` (one shared step, vectorised analytic
        Jacobians); ``"drake"`` the same problem -- dynamics with ε_u, cost, bounds, torque bound points,
        refinement, starts -- with Drake's ``DirectCollocation`` defects
        (:class:`~fl_drake.planning.drake_transcription.DrakeCollocationTranscription`), a cross-check: 5–20× slower
        per solve (measured with 100-point GPs: rest-to-rest moves on 21 knots 0.3–1 s against 0.05–0.12 s,
        swing-ups on 41 knots 3–10 s against 0.3–0.5 s), and its cold starts hit ``max_solver_iterations`` more
        often. From the same guess the two may end in different local optima of the swing-up; each keeps the
        other's optimum when warm-started from it.
    """

    num_knots: int = 41
    min_duration: float = 2.0
    max_duration: float = 6.0
    torque_margin: float = 0.1
    torque_limit: float | None = None
    time_weight: float = 1.0
    solver: Solver = Solver.SNOPT
    num_starts: int = 2
    max_starts: int = 12
    seed: int = 0
    cold_starts_with_warm: int = 0
    velocity_bound: float = 12.0
    position_bound: float = 2.0 * math.pi
    max_solver_iterations: int = 150
    x_start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    x_goal: tuple[float, float, float, float] = (math.pi, 0.0, 0.0, 0.0)
    input_kind: InputKind = InputKind.TORQUE
    bound_midpoint_torque: bool = True
    torque_samples_per_interval: int = 2
    torque_check_step: float = 1e-3
    torque_check_tolerance: float = 0.002
    max_torque_refinements: int = 5
    cost: PlannerCost = PlannerCost.EFFORT
    effort_regularization: float = 1e-3
    power_smoothing: float = 0.3
    feasibility_tolerance: float = 1e-6
    residual_variance_weight: float = 0.0
    transcription: Transcription = Transcription.FAST

    def __post_init__(self) -> None:
        owner = type(self).__name__

        def put(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        put("num_knots", v.integer(owner, "num_knots", self.num_knots, 5))
        put("min_duration", v.positive(owner, "min_duration", self.min_duration, unit="s"))
        if not (v.is_real(self.max_duration) and self.min_duration <= float(self.max_duration) < math.inf):
            raise v.fail(owner, "max_duration", f"a finite number >= min_duration = {self.min_duration:g} [s]",
                         self.max_duration)
        put("max_duration", float(self.max_duration))
        put("torque_margin", v.real(owner, "torque_margin", self.torque_margin, 0.0, 1.0, high_open=True))
        if self.torque_limit is not None:
            put("torque_limit", v.positive(owner, "torque_limit", self.torque_limit, unit="N*m"))
        put("time_weight", v.positive(owner, "time_weight", self.time_weight, allow_zero=True))
        put("solver", v.choice(owner, "solver", self.solver, Solver))
        put("num_starts", v.integer(owner, "num_starts", self.num_starts, 1))
        put("max_starts", v.integer(owner, "max_starts", self.max_starts, self.num_starts))
        put("seed", v.integer(owner, "seed", self.seed, 0))
        put("cold_starts_with_warm", v.integer(owner, "cold_starts_with_warm", self.cold_starts_with_warm, 0))
        put("velocity_bound", v.positive(owner, "velocity_bound", self.velocity_bound, unit="rad/s"))
        put("position_bound", v.positive(owner, "position_bound", self.position_bound, unit="rad"))
        put("max_solver_iterations", v.integer(owner, "max_solver_iterations", self.max_solver_iterations, 1))
        put("x_start", v.real_tuple(owner, "x_start", self.x_start, 4))
        put("x_goal", v.real_tuple(owner, "x_goal", self.x_goal, 4))
        put("input_kind", v.choice(owner, "input_kind", self.input_kind, InputKind))
        put("bound_midpoint_torque", v.boolean(owner, "bound_midpoint_torque", self.bound_midpoint_torque))
        put("torque_samples_per_interval",
            v.integer(owner, "torque_samples_per_interval", self.torque_samples_per_interval, 0, 50))
        put("torque_check_step", v.positive(owner, "torque_check_step", self.torque_check_step, unit="s"))
        put("torque_check_tolerance",
            v.positive(owner, "torque_check_tolerance", self.torque_check_tolerance, allow_zero=True))
        put("max_torque_refinements", v.integer(owner, "max_torque_refinements", self.max_torque_refinements, 0))
        put("cost", v.choice(owner, "cost", self.cost, PlannerCost))
        put("effort_regularization",
            v.positive(owner, "effort_regularization", self.effort_regularization, allow_zero=True))
        put("power_smoothing", v.positive(owner, "power_smoothing", self.power_smoothing, unit="W"))
        put("feasibility_tolerance",
            v.real(owner, "feasibility_tolerance", self.feasibility_tolerance, 0.0, 1.0, low_open=True, high_open=True))
        put("residual_variance_weight",
            v.positive(owner, "residual_variance_weight", self.residual_variance_weight, allow_zero=True))
        if self.residual_variance_weight > 0.0 and InputKind(self.input_kind) != InputKind.ACCELERATION:
            raise v.fail(owner, "residual_variance_weight", "0 with input_kind 'torque' (the trust region needs the "
                         "acceleration input, ε_u's own input)", self.residual_variance_weight)
        put("transcription", v.choice(owner, "transcription", self.transcription, Transcription))

    @property
    def interior_torque_samples(self) -> int:
        """Interior torque-bound points per interval actually used: 0 for ``"torque"`` input or without
        ``bound_midpoint_torque``, else ``torque_samples_per_interval``."""
        if self.input_kind == InputKind.TORQUE or not self.bound_midpoint_torque:
            return 0
        return self.torque_samples_per_interval
