"""Rest-to-rest Pendubot / acrobot swing-up by direct collocation (SQP) on the nominal model plus learned residuals.

The planner is a pure function of (model, config, previous plan): :meth:`SwingUpPlanner.plan` solves the
Hermite–Simpson program of :class:`~fl_drake.planning.transcription.HermiteSimpsonTranscription` (the transcription
of Drake's ``DirectCollocation`` with analytic, vectorised Jacobians; ``SwingUpConfig.transcription="drake"`` poses
the same program with Drake's ``DirectCollocation`` itself, the cross-check) with boundary conditions x(0) = x_start,
x(T) = x_goal, T within the duration bounds and the cost of ``SwingUpConfig.cost``. Two input parametrisations
(``SwingUpConfig.input_kind``):

* ``"torque"``: the decision input is the torque τ on the model's actuated joint (the shoulder of the Pendubot,
  the elbow of the acrobot: ``PendubotDynamics.actuated_joint``), q̈_a = M̄⁻¹(τ − n̄) (nominal actuated row), and
  |τ| ≤ (1 − torque_margin)·limit at the knots bounds the first-order-hold torque everywhere;
* ``"acceleration"``: the decision input is u = q̈_a (what the collocated PFL imposes once ε_a is learned), the
  passive row is nominal + ε_u, and the torque the PFL will need, τ = M̄(q)u + n̄(q, q̇) + ε_a(q, q̇, u), is bounded
  at the knots and at ``torque_samples_per_interval`` interior points of every interval of the cubic-Hermite state /
  first-order-hold input that the stabilizer follows. τ is nonlinear in the state, so a bound at the knots alone let
  executed plans reach 4–5× the limit between knots (measured on the former DirectCollocation planner), and even
  3 interior points per interval left peaks up to 36 % over the bound (plans of 8 s, h = 0.2 s, where τ swings
  through a whole oscillation within one interval). So after the solve τ is sampled every ``torque_check_step``
  (1 ms, the plant's step) along the interpolated plan; while a sample exceeds the bound by more than
  ``torque_check_tolerance``, every offending interval's worst peak (and two points ±10 ms around it) becomes a
  bound point and the problem is re-solved from the solution (at most ``max_torque_refinements`` rounds, usually
  one). A warm start begins with the previous plan's bound points.

Many local optima exist, so cold starts are multi-started from seeded random guesses and the cheapest feasible
solution is kept; with a previous plan the warm start is tried first and the cold starts are the fallback (warm
starts can end infeasible).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.solvers import IpoptSolver, SnoptSolver, SolverOptions

from fl_drake import _validation as v
from fl_drake.choices import InputKind, Solver, Transcription
from fl_drake.planning.collocation_base import CollocationProgram
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.drake_transcription import DrakeCollocationTranscription
from fl_drake.planning.pendubot_derivatives import pfl_torque_values
from fl_drake.planning.plan import PlanningAttempt, SwingUpPlan
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.transcription import HermiteSimpsonTranscription

_NEAR = 0.02
"""Local torque maxima within this fraction below the bound also become bound points when refining."""
_CLUSTER = 0.01
"""Offset [s] of the two extra bound points on either side of every refined torque peak."""

__all__ = [
    "PlanningAttempt",
    "PlanningError",
    "SwingUpConfig",
    "SwingUpPlan",
    "SwingUpPlanner",
    "sampled_plan_torque",
]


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

    def __reduce__(self):
        return type(self), (str(self), self.status, self.attempts)


def sampled_plan_torque(dynamics: PendubotDynamics, plan: SwingUpPlan, step: float = 1e-3
                        ) -> tuple[np.ndarray, np.ndarray]:
    """The torque the plan needs along its interpolated trajectory, every ``step``.

    τ(t) = M̄(x(t)) u(t) + n̄(x(t)) + ε_a(x(t), u(t)) with x(t) the cubic-Hermite state and u(t) the first-order-hold
    input (for a torque plan: the first-order-hold torque itself).

    Parameters
    ----------
    dynamics : PendubotDynamics
        The planning model.
    plan : SwingUpPlan
        The plan.
    step : float
        Sample spacing [s], > 0 (the plant's time step, 1 ms, by default).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        Times (m,) [s] and torques (m,) [N·m].
    """
    step = v.positive("sampled_plan_torque", "step", step, unit="s")
    if not isinstance(plan, SwingUpPlan):
        raise v.fail("sampled_plan_torque", "plan", "a SwingUpPlan", plan)
    times = np.arange(0.0, plan.duration + 0.5 * step, step)
    states, inputs = plan.sample(times)
    if plan.input_kind == InputKind.TORQUE:
        return times, inputs
    return times, pfl_torque_values(dynamics, states, inputs)


class SwingUpPlanner:
    """Direct-collocation swing-up on a :class:`PendubotDynamics` model (nominal + learned ε_u, ε_a).

    The robot -- which joint carries the torque (the Pendubot's shoulder or the acrobot's elbow) -- is the model's
    (``dynamics.actuated_joint``); the config's boundary states and bounds are the same for both.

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
        self._program_type = (DrakeCollocationTranscription if config.transcription == Transcription.DRAKE
                              else HermiteSimpsonTranscription)
        self._transcription: CollocationProgram | None = None

    @property
    def config(self) -> SwingUpConfig:
        """The planner's settings."""
        return self._config

    @property
    def dynamics(self) -> PendubotDynamics:
        """The planning model."""
        return self._dynamics

    @property
    def planned_torque_limit(self) -> float:
        """Bound imposed on the planned torque, (1 − torque_margin)·limit [N·m]."""
        return self._limit

    @property
    def transcription(self) -> CollocationProgram:
        """The collocation program of ``config.transcription`` (built on first use, shared by every cold attempt):
        a :class:`~fl_drake.planning.transcription.HermiteSimpsonTranscription` or a
        :class:`~fl_drake.planning.drake_transcription.DrakeCollocationTranscription`."""
        if self._transcription is None:
            self._transcription = self._new_transcription()
        return self._transcription

    def _new_transcription(self, torque_points: tuple[np.ndarray, np.ndarray] | None = None) -> CollocationProgram:
        """A program of ``config.transcription`` with the given interior torque-bound points (default: uniform)."""
        return self._program_type(self._dynamics, self._config, self._limit, torque_points)

    # ------------------------------------------------------------------ initial guesses
    def _cold_guess(self, rng: np.random.Generator) -> np.ndarray:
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
        if cfg.input_kind == InputKind.TORQUE:
            inputs = rng.uniform(-0.5, 0.5, size=cfg.num_knots) * self._limit
        else:
            inputs = np.gradient(qd[self._dynamics.actuated_joint], times)
        tr = self.transcription
        return tr.clip_to_bounds(tr.join(duration / (cfg.num_knots - 1), np.vstack([q, qd]).T, inputs))

    def _warm_guess(self, previous: SwingUpPlan) -> np.ndarray:
        """``previous`` resampled to this planner's knots, its input in this planner's parametrisation."""
        cfg = self._config
        times = np.linspace(0.0, previous.duration, cfg.num_knots)
        if previous.times.size == cfg.num_knots and np.allclose(previous.times, times):
            states, inputs, torques = previous.states.T, previous.inputs[0], previous.torques[0]
        else:
            states, inputs = previous.sample(times)
            torques = np.interp(times, previous.times, previous.torques[0])
        if previous.input_kind != cfg.input_kind:
            if cfg.input_kind == InputKind.TORQUE:
                inputs = torques
            else:
                inputs = np.asarray(self._dynamics.actuated_acceleration(states.T, torques), dtype=float)
        tr = self.transcription
        return tr.clip_to_bounds(tr.join(previous.duration / (cfg.num_knots - 1), states, inputs))

    def _warm_transcription(self, previous: SwingUpPlan) -> CollocationProgram:
        """The program for a warm start: the uniform bound points plus the previous plan's (refined) ones when it has
        the same knots and input kind (its torque peaks are likely near the new ones); else the shared one."""
        cfg = self._config
        tr = self.transcription
        extra = previous.bound_points
        if (cfg.input_kind != InputKind.ACCELERATION or not cfg.bound_midpoint_torque or extra is None
                or previous.input_kind != cfg.input_kind or previous.times.size != cfg.num_knots):
            return tr
        base = tr.torque_points
        keys = sorted({(int(k), round(float(s), 9)) for k, s in zip(np.r_[base[0], extra[0]], np.r_[base[1], extra[1]],
                                                                     strict=True)})
        if len(keys) == base[0].size:
            return tr
        k_all, s_all = np.array(keys).T
        return self._new_transcription((k_all.astype(int), s_all))

    # ------------------------------------------------------------------ solving
    def _solve_once(self, z0: np.ndarray, kind: str, index: int,
                    transcription: CollocationProgram | None = None
                    ) -> tuple[PlanningAttempt, np.ndarray]:
        """One solve from ``z0``; returns the attempt and the solver's final point (feasible iff
        ``attempt.success``)."""
        cfg = self._config
        tr = self.transcription if transcription is None else transcription
        prog = tr.prog
        options = SolverOptions()
        if cfg.solver == Solver.SNOPT:
            solver = SnoptSolver()
            options.SetOption(solver.solver_id(), "Major iterations limit", cfg.max_solver_iterations)
            options.SetOption(solver.solver_id(), "Major optimality tolerance", 1e-4)
            options.SetOption(solver.solver_id(), "Major feasibility tolerance", cfg.feasibility_tolerance)
        else:
            solver = IpoptSolver()
            options.SetOption(solver.solver_id(), "max_iter", cfg.max_solver_iterations)
            options.SetOption(solver.solver_id(), "print_level", 0)
        start = time.perf_counter()
        result = solver.Solve(prog, tr.program_vector(z0), options)
        elapsed = time.perf_counter() - start
        details = result.get_solver_details()
        code = f"info {details.info}" if cfg.solver == Solver.SNOPT else f"status {details.status}"
        status = f"{cfg.solver} {code} ({result.get_solution_result().name})"
        success = bool(result.is_success())
        if not success and cfg.solver == Solver.SNOPT and details.info == 3:
            # "requested accuracy could not be achieved": accept the point if every constraint holds to 1e-4
            success = len(result.GetInfeasibleConstraintNames(prog, 1e-4)) == 0
            status += ", feasible to 1e-4: accepted" if success else ", infeasible"
        z = tr.solution(result)
        cost = float(tr.cost_value_and_gradient(z)[0]) if success else math.inf
        if success and not np.isfinite(cost):
            success, cost = False, math.inf
        attempt = PlanningAttempt(kind, index, status, success, cost, elapsed)
        return attempt, z

    def plan(self, previous: SwingUpPlan | None = None) -> SwingUpPlan:
        """Solve the swing-up; warm-start from ``previous`` when given, cold multi-start otherwise or on failure.

        Parameters
        ----------
        previous : SwingUpPlan, optional
            A plan (any knot count or input kind) whose trajectories seed the warm start.

        Returns
        -------
        SwingUpPlan
            The cheapest successful solution; ``solve_time`` is the wall time of this call.

        Raises
        ------
        PlanningError
            When no attempt succeeded; it lists every attempt and the last solver status.
        """
        if previous is not None and not isinstance(previous, SwingUpPlan):
            raise ValueError(f"previous: expected SwingUpPlan or None, received {type(previous).__name__}")
        begin = time.perf_counter()
        cfg = self._config
        attempts: list[PlanningAttempt] = []
        best: tuple[float, np.ndarray, CollocationProgram] | None = None
        if previous is not None:
            warm = self._warm_transcription(previous)
            attempt, z = self._solve_once(self._warm_guess(previous), "warm", 0, warm)
            attempts.append(attempt)
            if attempt.success:
                best = (attempt.cost, z, warm)
        num_cold = cfg.num_starts if best is None else cfg.cold_starts_with_warm
        limit = cfg.max_starts if best is None else num_cold
        rng = np.random.default_rng(cfg.seed)
        for index in range(limit):
            if index >= num_cold and best is not None:
                break
            attempt, z = self._solve_once(self._cold_guess(rng), "cold", index)
            attempts.append(attempt)
            if attempt.success and (best is None or attempt.cost < best[0]):
                best = (attempt.cost, z, self.transcription)
        if best is None:
            tried = "; ".join(f"{a.kind}#{a.index}: {a.status}" for a in attempts)
            raise PlanningError(
                f"SwingUpPlanner: no feasible swing-up from {cfg.x_start} to {cfg.x_goal} with |tau| <= "
                f"{self._limit:.3g} N*m and T in [{cfg.min_duration}, {cfg.max_duration}] s after "
                f"{len(attempts)} attempts ({tried})",
                attempts[-1].status,
                tuple(attempts),
            )
        cost, z, tr = best
        z, cost, max_torque, tr = self._refine(z, cost, attempts, tr)
        e = tr.evaluate(z)
        return SwingUpPlan(
            times=e.h * np.arange(cfg.num_knots),
            states=e.X.T.copy(),
            inputs=e.U[None, :].copy(),
            cost=cost,
            solve_time=time.perf_counter() - begin,
            solver=str(cfg.solver),
            attempts=tuple(attempts),
            torques=e.tau[None, :].copy(),
            input_kind=cfg.input_kind,
            state_derivatives=e.F.T.copy(),
            cost_kind=str(cfg.cost),
            max_torque=max_torque,
            bound_points=np.vstack(tr.torque_points) if cfg.input_kind == InputKind.ACCELERATION else None,
        )

    def _new_points(self, h: float, times: np.ndarray, magnitude: np.ndarray,
                    points: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Per interval, the largest local maximum of the sampled |τ| above (1 − _NEAR)·bound, unless a bound point
        already sits within one sample of it: (interval indices, normalised times)."""
        n = self._config.num_knots
        peak = np.r_[False, (magnitude[1:-1] >= magnitude[:-2]) & (magnitude[1:-1] >= magnitude[2:]), False]
        peak |= magnitude > self._limit
        candidates = np.flatnonzero(peak & (magnitude > (1.0 - _NEAR) * self._limit))
        position = times[candidates] / h
        intervals = np.minimum(np.floor(position).astype(int), n - 2)
        existing = points[0] + points[1]
        worst: dict[int, int] = {}
        for c, k, x in zip(candidates, intervals, position, strict=True):
            if existing.size and np.min(np.abs(existing - x)) * h < self._config.torque_check_step:
                continue
            if k not in worst or magnitude[c] > magnitude[worst[k]]:
                worst[k] = c
        peaks = np.array([times[worst[k]] for k in sorted(worst)])
        # each peak with neighbours ±_CLUSTER: a peak that slides a little after the re-solve stays bounded
        t_new = np.clip((peaks[:, None] + np.array([-_CLUSTER, 0.0, _CLUSTER])[None, :]).ravel(), 0.0, (n - 1) * h)
        k_new = np.minimum(np.floor(t_new / h).astype(int), n - 2)
        return k_new, np.clip(t_new / h - k_new, 0.0, 1.0)

    def _refine(self, z: np.ndarray, cost: float, attempts: list[PlanningAttempt], tr: CollocationProgram
                ) -> tuple[np.ndarray, float, float, CollocationProgram]:
        """Check |τ| every ``torque_check_step``; while it exceeds the bound (beyond the tolerance), add the torque
        peaks of :meth:`_new_points` as bound points and re-solve from ``z``, up to ``max_torque_refinements`` times.
        Returns the plan, its cost, the largest sampled |τ| and the transcription of the last solve."""
        cfg = self._config
        points = tr.torque_points
        for index in range(cfg.max_torque_refinements + 1):
            times, tau = tr.torque_profile(z, cfg.torque_check_step)
            magnitude = np.abs(tau)
            max_torque = float(magnitude.max())
            over = np.flatnonzero(magnitude > self._limit * (1.0 + cfg.torque_check_tolerance))
            if (cfg.input_kind == InputKind.TORQUE or not cfg.bound_midpoint_torque or over.size == 0
                    or index == cfg.max_torque_refinements):
                break
            k_new, s_new = self._new_points(tr.evaluate(z).h, times, magnitude, points)
            if k_new.size == 0:
                break
            points = (np.r_[points[0], k_new], np.r_[points[1], s_new])
            refined = self._new_transcription(points)
            attempt, z_new = self._solve_once(z, "refine", index, refined)
            attempts.append(attempt)
            if not attempt.success:  # continue once from where the solver stopped (fresh Hessian estimate)
                attempt, z_new = self._solve_once(z_new, "refine", index, refined)
                attempts.append(attempt)
            if not attempt.success:
                break
            z, cost, tr = z_new, attempt.cost, refined
        return z, cost, max_torque, tr
