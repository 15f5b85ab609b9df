"""Rest-to-rest Pendubot swing-up by DirectCollocation on the nominal model plus the learned passive residual.

The planner is a pure function of (model, config, previous plan): :meth:`SwingUpPlanner.plan` builds a
DirectCollocation problem on :class:`~fl_drake.planning.residual_dynamics.PendubotResidualDynamics`, with rest-to-rest
boundary conditions x(0) = x_start, x(T) = x_goal, |τ| ≤ (1 − torque_margin)·limit at every knot, T within the
duration bounds and the cost ∫ τ² dt + time_weight·T. Two input parametrisations (``SwingUpConfig.input_kind``):

* ``"torque"``: the decision input is the shoulder torque τ, q̈_a = M̄⁻¹(τ − n̄) (nominal actuated row);
* ``"acceleration"``: the decision input is u = q̈_a (what the collocated PFL imposes once ε_a is learned), the
  passive row is nominal + ε_u, and the torque the PFL will need, τ = M̄(q)u + n̄(q, q̇) + ε_a(q, q̇, u) with the
  model's learned ``actuated_residual``, is what the torque bound constrains (the cost uses the nominal
  M̄u + n̄, a smooth symbolic expression). That torque is nonlinear in the state, so by default
  (``bound_midpoint_torque``) it is also bounded at every interval's collocation midpoint: with 41 knots and the
  bound at the knots only, plans passed through 4–5× the limit between knots (measured: 15 N·m on seed 3, 19 N·m
  on seed 1 at 30 % mismatch) and their execution saturated and diverged. Many local optima exist, so cold
starts are multi-started from seeded random guesses and the cheapest feasible solution is kept; with a previous
plan the warm start is tried first and the cold starts are the fallback.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.planning import DirectCollocation
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions
from pydrake.trajectories import PiecewisePolynomial

from fl_drake.planning.residual_dynamics import PendubotDynamics, PendubotResidualDynamics

__all__ = ["PlanningAttempt", "PlanningError", "SwingUpConfig", "SwingUpPlan", "SwingUpPlanner"]

_SOLVERS = ("snopt", "ipopt")
_INPUT_KINDS = ("torque", "acceleration")


@dataclass(frozen=True)
class SwingUpConfig:
    """Settings of :class:`SwingUpPlanner`.

    Parameters
    ----------
    num_knots : int
        Collocation knots N (>= 5).
    min_duration, max_duration : float
        Bounds on the duration T [s]; 0 < min <= max.
    torque_margin : float
        Fraction of the torque limit kept for feedback: planned |τ| ≤ (1 − torque_margin)·limit; in [0, 1).
    torque_limit : float or None
        Actuator limit [N·m]; None = the model's ``params.torque_limit``.
    time_weight : float
        Weight w of the duration in the cost ∫τ² dt + w·T [N²·m²]; >= 0.
    solver : {"snopt", "ipopt"}
        Nonlinear solver (SNOPT = SQP, the default).
    num_starts : int
        Seeded random cold starts (>= 1) whose best is kept.
    max_starts : int
        If none of the ``num_starts`` succeeds, further cold starts are tried until one does, up to this total
        (>= num_starts).
    seed : int
        Seed of the cold-start guesses.
    cold_starts_with_warm : int
        Extra cold starts tried even when the warm start succeeds (0 = keep the warm result).
    velocity_bound : float
        |q̇_i| ≤ velocity_bound at every knot [rad/s] (> 0); keeps plans slow enough for the knot spacing.
    position_bound : float
        |q_i| ≤ position_bound at every knot [rad] (> 0); forbids spinning solutions.
    max_solver_iterations : int
        Major-iteration (SNOPT) / iteration (IPOPT) limit per solve.
    input_kind : {"torque", "acceleration"}
        Decision input of the collocation (see the module docstring).
    bound_midpoint_torque : bool
        With ``input_kind="acceleration"``, also bound the torque at every interval's collocation midpoint
        (x_c = (x_k + x_k+1)/2 + h (ẋ_k − ẋ_k+1)/8, u_c = (u_k + u_k+1)/2, the cubic-Hermite / first-order-hold
        values the executed plan passes through). The torque M̄(x)u + n̄(x) is nonlinear in x, so a bound at the
        knots alone let executed plans reach 4–5× the limit between knots (N = 41). No effect for ``"torque"``
        (a first-order-hold torque bounded at the knots is bounded everywhere).
    x_start, x_goal : tuple[float, float, float, float]
        Boundary states (q1, q2, q̇1, q̇2) [rad, rad/s].
    """

    num_knots: int = 41
    min_duration: float = 2.0
    max_duration: float = 6.0
    torque_margin: float = 0.1
    torque_limit: float | None = None
    time_weight: float = 1.0
    solver: str = "snopt"
    num_starts: int = 2
    max_starts: int = 12
    seed: int = 0
    cold_starts_with_warm: int = 0
    velocity_bound: float = 12.0
    position_bound: float = 2.0 * math.pi
    max_solver_iterations: int = 150
    x_start: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    x_goal: tuple[float, float, float, float] = (math.pi, 0.0, 0.0, 0.0)
    input_kind: str = "torque"
    bound_midpoint_torque: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.bound_midpoint_torque, bool):
            raise ValueError(
                f"SwingUpConfig.bound_midpoint_torque: expected a bool, received {self.bound_midpoint_torque!r}"
            )
        if self.input_kind not in _INPUT_KINDS:
            raise ValueError(f"SwingUpConfig.input_kind: expected one of {_INPUT_KINDS}, received {self.input_kind!r}")
        if not isinstance(self.num_knots, int) or self.num_knots < 5:
            raise ValueError(f"SwingUpConfig.num_knots: expected an int >= 5, received {self.num_knots!r}")
        if not (math.isfinite(self.min_duration) and 0.0 < self.min_duration <= self.max_duration < math.inf):
            raise ValueError(
                "SwingUpConfig.min_duration/max_duration: expected 0 < min_duration <= max_duration < inf, "
                f"received {self.min_duration!r}, {self.max_duration!r}"
            )
        if not (0.0 <= self.torque_margin < 1.0):
            raise ValueError(
                f"SwingUpConfig.torque_margin: expected a value in [0, 1), received {self.torque_margin!r}"
            )
        if self.torque_limit is not None and not (math.isfinite(self.torque_limit) and self.torque_limit > 0):
            raise ValueError(
                f"SwingUpConfig.torque_limit: expected None or a value > 0, received {self.torque_limit!r}"
            )
        if not (math.isfinite(self.time_weight) and self.time_weight >= 0):
            raise ValueError(f"SwingUpConfig.time_weight: expected a finite value >= 0, received {self.time_weight!r}")
        if self.solver not in _SOLVERS:
            raise ValueError(f"SwingUpConfig.solver: expected one of {_SOLVERS}, received {self.solver!r}")
        for name in ("num_starts", "max_solver_iterations"):
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"SwingUpConfig.{name}: expected an int >= 1, received {value!r}")
        if not isinstance(self.max_starts, int) or self.max_starts < self.num_starts:
            raise ValueError(
                f"SwingUpConfig.max_starts: expected an int >= num_starts={self.num_starts}, "
                f"received {self.max_starts!r}"
            )
        if not isinstance(self.cold_starts_with_warm, int) or self.cold_starts_with_warm < 0:
            raise ValueError(
                f"SwingUpConfig.cold_starts_with_warm: expected an int >= 0, received {self.cold_starts_with_warm!r}"
            )
        for name in ("velocity_bound", "position_bound"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"SwingUpConfig.{name}: expected a finite value > 0, received {value!r}")
        for name in ("x_start", "x_goal"):
            value = getattr(self, name)
            if len(value) != 4 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"SwingUpConfig.{name}: expected 4 finite values, received {value!r}")


@dataclass(frozen=True)
class PlanningAttempt:
    """One solve of the planner.

    Attributes
    ----------
    kind : str
        ``"warm"`` (from the previous plan) or ``"cold"`` (seeded random guess).
    index : int
        Start index (cold starts) or 0.
    status : str
        Solver status (SNOPT ``info`` code or IPOPT status) and Drake's solution result.
    success : bool
        Whether the solver reported success.
    cost : float
        Objective value [N²·m²·s + w·s] (inf when unsuccessful).
    solve_time : float
        Wall time of this solve [s].
    """

    kind: str
    index: int
    status: str
    success: bool
    cost: float
    solve_time: float


@dataclass(frozen=True)
class SwingUpPlan:
    """A feasible swing-up.

    Attributes
    ----------
    times : numpy.ndarray
        Knot times (N,) [s], starting at 0.
    states : numpy.ndarray
        Knot states (4, N) = (q1, q2, q̇1, q̇2) [rad, rad/s].
    inputs : numpy.ndarray
        Knot values (1, N) of the decision input: torques [N·m] (``input_kind="torque"``) or q̈_a [rad/s²].
    state_trajectory : PiecewisePolynomial
        Cubic-Hermite state trajectory x(t), (4,).
    input_trajectory : PiecewisePolynomial
        First-order-hold trajectory of the decision input, (1,): τ(t) [N·m] or q̈_a(t) [rad/s²].
    cost : float
        Objective value.
    solve_time : float
        Wall time of all attempts [s].
    solver : str
        Solver name.
    attempts : tuple[PlanningAttempt, ...]
        Every solve that was tried, in order.
    torques : numpy.ndarray
        Knot torques (1, N) the planning model needs [N·m] (= ``inputs`` for ``input_kind="torque"``).
    input_kind : {"torque", "acceleration"}
        What ``inputs`` and ``input_trajectory`` hold.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    state_trajectory: PiecewisePolynomial
    input_trajectory: PiecewisePolynomial
    cost: float
    solve_time: float
    solver: str
    attempts: tuple[PlanningAttempt, ...]
    torques: np.ndarray
    input_kind: str = "torque"

    @property
    def duration(self) -> float:
        """Plan duration T [s]."""
        return float(self.times[-1])


class PlanningError(RuntimeError):
    """No attempt of :class:`SwingUpPlanner` found a feasible plan.

    Parameters
    ----------
    message : str
        What was asked (boundary states, torque bound, duration bounds) and every attempt with its status.
    status : str
        Status of the last attempt.
    attempts : tuple[PlanningAttempt, ...]
        Everything that was tried.

    Attributes
    ----------
    status : str
        Status of the last attempt.
    attempts : tuple[PlanningAttempt, ...]
        Everything that was tried.
    """

    def __init__(self, message: str, status: str, attempts: tuple[PlanningAttempt, ...]) -> None:
        super().__init__(message)
        self.status = status
        self.attempts = attempts


class SwingUpPlanner:
    """DirectCollocation swing-up on a :class:`PendubotDynamics` model (nominal + learned ε_u).

    Parameters
    ----------
    dynamics : PendubotDynamics
        The planning model.
    config : SwingUpConfig, optional
        Defaults to ``SwingUpConfig()``.
    """

    def __init__(self, dynamics: PendubotDynamics, config: SwingUpConfig | None = None) -> None:
        if not isinstance(dynamics, PendubotDynamics):
            raise ValueError(f"dynamics: expected PendubotDynamics, received {type(dynamics).__name__}")
        config = SwingUpConfig() if config is None else config
        if not isinstance(config, SwingUpConfig):
            raise ValueError(f"config: expected SwingUpConfig, received {type(config).__name__}")
        self._dynamics = dynamics
        self._config = config
        limit = dynamics.params.torque_limit if config.torque_limit is None else config.torque_limit
        self._limit = (1.0 - config.torque_margin) * limit

    @property
    def config(self) -> SwingUpConfig:
        """The planner's settings."""
        return self._config

    @property
    def planned_torque_limit(self) -> float:
        """Bound imposed on the planned torque, (1 − torque_margin)·limit [N·m]."""
        return self._limit

    def _build(self):
        cfg = self._config
        system = PendubotResidualDynamics(self._dynamics, input_kind=cfg.input_kind)
        context = system.CreateDefaultContext()
        n = cfg.num_knots
        dircol = DirectCollocation(
            system,
            context,
            num_time_samples=n,
            minimum_time_step=cfg.min_duration / (n - 1),
            maximum_time_step=cfg.max_duration / (n - 1),
            input_port_index=system.get_torque_input_port().get_index(),
        )
        prog = dircol.prog()
        dircol.AddEqualTimeIntervalsConstraints()
        dircol.AddDurationBounds(cfg.min_duration, cfg.max_duration)
        u = dircol.input()
        x = dircol.state()
        if cfg.input_kind == "torque":
            tau = u[0]
            dircol.AddConstraintToAllKnotPoints(u[0] <= self._limit)
            dircol.AddConstraintToAllKnotPoints(-self._limit <= u[0])
        else:
            tau = PendubotDynamics(self._dynamics.params).pfl_torque(x, u[0])
            torque = self._dynamics.pfl_torque
            for k in range(n):
                prog.AddConstraint(
                    lambda z: np.array([torque(z[:4], z[4])]),
                    [-self._limit],
                    [self._limit],
                    np.r_[dircol.state(k), dircol.input(k)],
                    description=f"torque_{k}",
                )
            if cfg.bound_midpoint_torque:
                for k in range(n - 1):
                    prog.AddConstraint(
                        self._midpoint_torque,
                        [-self._limit],
                        [self._limit],
                        np.r_[dircol.state(k), dircol.input(k), dircol.state(k + 1), dircol.input(k + 1),
                              dircol.time_step(k)],
                        description=f"midpoint_torque_{k}",
                    )
        for i in range(2):
            dircol.AddConstraintToAllKnotPoints(x[i] <= cfg.position_bound)
            dircol.AddConstraintToAllKnotPoints(-cfg.position_bound <= x[i])
            dircol.AddConstraintToAllKnotPoints(x[2 + i] <= cfg.velocity_bound)
            dircol.AddConstraintToAllKnotPoints(-cfg.velocity_bound <= x[2 + i])
        prog.AddBoundingBoxConstraint(np.array(cfg.x_start), np.array(cfg.x_start), dircol.initial_state())
        prog.AddBoundingBoxConstraint(np.array(cfg.x_goal), np.array(cfg.x_goal), dircol.final_state())
        dircol.AddRunningCost(tau * tau)
        if cfg.time_weight > 0:
            dircol.AddFinalCost(cfg.time_weight * dircol.time()[0])
        return system, dircol, prog

    def _midpoint_torque(self, z: np.ndarray) -> np.ndarray:
        """PFL torque at the collocation midpoint of one interval, z = (x_k, u_k, x_k+1, u_k+1, h), (1,) [N·m]."""
        x0, u0, x1, u1, h = z[:4], z[4], z[5:9], z[9], z[10]
        f0 = self._dynamics.pfl_state_derivative(x0, u0)
        f1 = self._dynamics.pfl_state_derivative(x1, u1)
        xc = 0.5 * (x0 + x1) + (h / 8.0) * (f0 - f1)
        return np.array([self._dynamics.pfl_torque(xc, 0.5 * (u0 + u1))])

    def _cold_guess(self, rng: np.random.Generator) -> tuple[PiecewisePolynomial, PiecewisePolynomial]:
        cfg = self._config
        duration = rng.uniform(cfg.min_duration, cfg.max_duration)
        times = np.linspace(0.0, duration, cfg.num_knots)
        s = times / duration
        x0, xg = np.array(cfg.x_start), np.array(cfg.x_goal)
        swings = rng.uniform(0.3, 1.5, size=2) * rng.choice([-1.0, 1.0], size=2)
        cycles = rng.integers(1, 4)
        q = x0[:2, None] + (xg - x0)[:2, None] * s[None, :]
        q += swings[:, None] * np.sin(np.pi * s)[None, :] * np.sin(2 * np.pi * cycles * s)[None, :]
        qd = np.gradient(q, times, axis=1)
        states = np.vstack([q, qd])
        if cfg.input_kind == "torque":
            inputs = rng.uniform(-0.5, 0.5, size=(1, cfg.num_knots)) * self._limit
        else:
            inputs = np.gradient(qd[:1], times, axis=1)
        return PiecewisePolynomial.FirstOrderHold(times, inputs), PiecewisePolynomial.FirstOrderHold(times, states)

    def _warm_input(self, previous: SwingUpPlan) -> PiecewisePolynomial:
        """``previous``'s input in this planner's parametrisation (knot torques or knot q̈_a)."""
        if previous.input_kind == self._config.input_kind:
            return previous.input_trajectory
        if self._config.input_kind == "torque":
            return PiecewisePolynomial.FirstOrderHold(previous.times, previous.torques)
        qdd = [float(self._dynamics.actuated_acceleration(previous.states[:, i], previous.inputs[0, i]))
               for i in range(previous.times.size)]
        return PiecewisePolynomial.FirstOrderHold(previous.times, np.array([qdd]))

    def _solve_once(self, guess, kind: str, index: int):
        cfg = self._config
        _, dircol, prog = self._build()
        dircol.SetInitialTrajectory(*guess)
        options = SolverOptions()
        if cfg.solver == "snopt":
            solver = SnoptSolver()
            options.SetOption(solver.solver_id(), "Major iterations limit", cfg.max_solver_iterations)
            options.SetOption(solver.solver_id(), "Major optimality tolerance", 1e-4)
            options.SetOption(solver.solver_id(), "Major feasibility tolerance", 1e-6)
        else:
            solver = IpoptSolver()
            options.SetOption(solver.solver_id(), "max_iter", cfg.max_solver_iterations)
            options.SetOption(solver.solver_id(), "print_level", 0)
        start = time.perf_counter()
        result = solver.Solve(prog, None, options)
        elapsed = time.perf_counter() - start
        details = result.get_solver_details()
        code = f"info {details.info}" if cfg.solver == "snopt" else f"status {details.status}"
        status = f"{cfg.solver} {code} ({result.get_solution_result().name})"
        success = bool(result.is_success())
        if not success and cfg.solver == "snopt" and details.info == 3:
            # "requested accuracy could not be achieved": accept the point if every constraint holds to 1e-4
            success = len(result.GetInfeasibleConstraintNames(prog, 1e-4)) == 0
            status += ", feasible to 1e-4: accepted" if success else ", infeasible"
        cost = float(result.get_optimal_cost()) if success else math.inf
        if success and not np.isfinite(cost):
            success, cost = False, math.inf
        attempt = PlanningAttempt(kind, index, status, success, cost, elapsed)
        return attempt, (dircol, result) if success else None

    def plan(self, previous: SwingUpPlan | None = None) -> SwingUpPlan:
        """Solve the swing-up; warm-start from ``previous`` when given, cold multi-start otherwise or on failure.

        Parameters
        ----------
        previous : SwingUpPlan, optional
            A plan whose trajectories seed the warm start.

        Returns
        -------
        SwingUpPlan
            The cheapest successful solution.

        Raises
        ------
        PlanningError
            When no attempt succeeded; it lists every attempt and the last solver status.
        """
        if previous is not None and not isinstance(previous, SwingUpPlan):
            raise ValueError(f"previous: expected SwingUpPlan or None, received {type(previous).__name__}")
        cfg = self._config
        attempts: list[PlanningAttempt] = []
        best = None
        if previous is not None:
            guess = (self._warm_input(previous), previous.state_trajectory)
            attempt, solution = self._solve_once(guess, "warm", 0)
            attempts.append(attempt)
            if solution is not None:
                best = (attempt.cost, solution)
        num_cold = cfg.num_starts if best is None else cfg.cold_starts_with_warm
        limit = cfg.max_starts if best is None else num_cold
        rng = np.random.default_rng(cfg.seed)
        for index in range(limit):
            if index >= num_cold and best is not None:
                break
            attempt, solution = self._solve_once(self._cold_guess(rng), "cold", index)
            attempts.append(attempt)
            if solution is not None and (best is None or attempt.cost < best[0]):
                best = (attempt.cost, solution)
        total = float(sum(a.solve_time for a in attempts))
        if best is None:
            tried = "; ".join(f"{a.kind}#{a.index}: {a.status}" for a in attempts)
            raise PlanningError(
                f"SwingUpPlanner: no feasible swing-up from {cfg.x_start} to {cfg.x_goal} with |tau| <= "
                f"{self._limit:.3g} N*m and T in [{cfg.min_duration}, {cfg.max_duration}] s after "
                f"{len(attempts)} attempts ({tried})",
                attempts[-1].status,
                tuple(attempts),
            )
        cost, (dircol, result) = best
        times = np.asarray(dircol.GetSampleTimes(result))
        states = np.asarray(dircol.GetStateSamples(result))
        inputs = np.asarray(dircol.GetInputSamples(result))
        if cfg.input_kind == "torque":
            torques = inputs.copy()
        else:
            torques = np.array([[float(self._dynamics.pfl_torque(states[:, i], inputs[0, i]))
                                 for i in range(times.size)]])
        return SwingUpPlan(
            times=times - times[0],
            states=states,
            inputs=inputs,
            state_trajectory=dircol.ReconstructStateTrajectory(result),
            input_trajectory=dircol.ReconstructInputTrajectory(result),
            cost=cost,
            solve_time=total,
            solver=cfg.solver,
            attempts=tuple(attempts),
            torques=torques,
            input_kind=cfg.input_kind,
        )
