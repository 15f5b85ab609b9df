"""Pendubot swing-up learned trial by trial: plan with ε_u → execute with PFL + online ε_a → learn ε_u → re-plan.

The nominal model is the true Pendubot's model file with its inertial parameters perturbed
(:func:`~fl_drake.perturbation.perturb_inertial_parameters`, ``relative_error = mismatch``); the simulated plant uses
``true_parameters``. Each iteration:

1. plan a rest-to-rest swing-up (0, 0, 0, 0) → (π, 0, 0, 0) on nominal + ε_u (:class:`SwingUpPlanner`, warm-started
   from the previous plan, cold multi-start fallback); by default the decision input is q̈_a and the torque bound
   applies to τ = M̄u + n̄ + ε_a with the offline ε_a GP of the previous trials, i.e. to the torque the PFL will need,
   at the knots and the collocation midpoints (``SwingUpConfig.bound_midpoint_torque``); if no plan is found with
   the midpoint bound, the iteration re-plans once with the bound at the knots only (logged with ``verbose``);
2. compute time-varying LQR gains along it and the goal LQR on the same model (:func:`swing_up_feedback`);
3. execute one trial (:func:`~fl_drake.diagrams.swingup.build_swingup_diagram`): plan duration + ``balance_duration``;
4. success = at the plan's end |q − q_g| ≤ ``position_tolerance`` and |q̇| ≤ ``velocity_tolerance`` per joint, and the
   tip then stays above ``height_fraction``·(l1 + l2) for ``balance_duration``;
5. otherwise smooth the trial's measured positions non-causally (Savitzky–Golay), form
   X_u = (q, q̇, q̈_a), Y_u = q̈_u − q̈_u^pred and Y_a = τ − M̄ q̈_a − n̄ (:func:`actuated_residual_samples`),
   decimate, add to the ε_u / ε_a datasets (kept across trials), refit both GPs and re-plan.

With ``learn=False`` (the baseline) neither ε_a nor ε_u is learned: the same controller runs on the nominal model
for one trial (repeating it would reproduce the same trial exactly).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from fl_drake.diagrams.swingup import build_swingup_diagram
from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.planning.residual_dynamics import PendubotDynamics, pendubot_parameters_from_plant
from fl_drake.planning.stabilization import FeedbackConfig, swing_up_feedback
from fl_drake.planning.swing_up import PlanningError, SwingUpConfig, SwingUpPlan, SwingUpPlanner
from fl_drake.systems.finite_difference import FiniteDifferenceConfig, savgol_derivatives
from fl_drake.systems.joint_encoder import EncoderConfig
from fl_drake.systems.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle

__all__ = [
    "IterationResult",
    "PendubotSwingUpConfig",
    "ResidualGPOptions",
    "SwingUpResult",
    "actuated_residual_samples",
    "passive_residual_samples",
    "run_pendubot_swingup",
]


@dataclass(frozen=True)
class ResidualGPOptions:
    """GP settings of both regressors.

    Parameters
    ----------
    actuated_capacity : int
        Sliding-window size of the online ε_a GP (>= 2).
    actuated_noise_variance : float
        ε_a noise variance (scaled output units²), > 0.
    actuated_lengthscales : tuple[float, ...]
        ε_a lengthscales (5, scaled input units), > 0.
    actuated_input_scale : tuple[float, ...]
        Scale of (q1, q2, q̇1, q̇2, q̈_a) for ε_a [rad, rad/s, rad/s²], > 0.
    actuated_output_scale : float
        Scale of ε_a [N·m], > 0.
    acceleration_input : {"measured", "commanded"}
        Last block of the ε_a input (the paper: "measured").
    passive_capacity : int
        Maximum ε_u dataset size over all trials (most recent kept), >= 2.
    passive_points_per_trial : int
        ε_u samples taken (evenly in time) from each trial, >= 2.
    passive_input_scale : tuple[float, ...]
        Scale of X_u (5) for ε_u, > 0.
    passive_noise_variance : float
        Initial ε_u noise variance (scaled units²), > 0; refined by the hyperparameter fit.
    fit_passive_hyperparameters : bool
        Maximise the marginal likelihood of ε_u after each trial.
    passive_lengthscale_bounds : tuple[float, float]
        Bounds of the fitted ε_u lengthscales (scaled input units), 0 < low <= high. A finite upper bound keeps
        ε_u local: with long lengthscales the fit extrapolated tens of rad/s² to the (unvisited) goal and made the
        re-planned problem infeasible.
    passive_signal_variance_bounds : tuple[float, float]
        Bounds of the fitted ε_u signal variance (units of the data's variance), 0 < low <= high.
    plan_with_actuated_residual : bool
        Also fit, from each trial's whole record, an offline ε_a GP (same inputs X_u, target
        Y_a = τ − M̄ q̈_a − n̄ with the applied torque) and give it to the planner, whose torque bound then sees the
        torque the PFL will need (with ``SwingUpConfig.input_kind="acceleration"``). Uses the same selection,
        capacity and bounds as ε_u.
    carry_actuated_dataset : bool
        Start each trial's online ε_a GP from the dataset the previous trial ended with (its last
        ``actuated_capacity`` samples); False = every trial starts from an empty ε_a dataset.
    data_error_limit : float
        ε_u samples are taken up to the first time the tracking error exceeds this [rad] (plus 0.2 s); > 0.
    smoothing_window, smoothing_polyorder : int
        Offline Savitzky–Golay window (odd, >= 5) and degree (2 <= d < window) for the ε_u samples.
    """

    actuated_capacity: int = 200
    actuated_noise_variance: float = 1e-2
    actuated_lengthscales: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0)
    actuated_input_scale: tuple[float, ...] = (1.0, 1.0, 10.0, 10.0, 50.0)
    actuated_output_scale: float = 0.5
    acceleration_input: str = "measured"
    passive_capacity: int = 300
    passive_points_per_trial: int = 150
    passive_input_scale: tuple[float, ...] = (1.0, 1.0, 5.0, 5.0, 20.0)
    passive_noise_variance: float = 1e-2
    fit_passive_hyperparameters: bool = True
    passive_lengthscale_bounds: tuple[float, float] = (0.3, 2.0)
    passive_signal_variance_bounds: tuple[float, float] = (1e-3, 4.0)
    plan_with_actuated_residual: bool = True
    carry_actuated_dataset: bool = True
    data_error_limit: float = 1.0
    smoothing_window: int = 31
    smoothing_polyorder: int = 3

    def __post_init__(self) -> None:
        for name in ("actuated_capacity", "passive_capacity", "passive_points_per_trial"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 2:
                raise ValueError(f"ResidualGPOptions.{name}: expected an int >= 2, received {value!r}")
        for name in ("passive_lengthscale_bounds", "passive_signal_variance_bounds"):
            lo, hi = getattr(self, name)
            if not (0 < lo <= hi < math.inf):
                raise ValueError(
                    f"ResidualGPOptions.{name}: expected 0 < low <= high < inf, received {getattr(self, name)!r}"
                )
        for name in ("actuated_noise_variance", "actuated_output_scale", "passive_noise_variance", "data_error_limit"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ResidualGPOptions.{name}: expected a finite value > 0, received {value!r}")
        for name in ("actuated_lengthscales", "actuated_input_scale", "passive_input_scale"):
            value = getattr(self, name)
            if len(value) != 5 or not all(math.isfinite(v) and v > 0 for v in value):
                raise ValueError(f"ResidualGPOptions.{name}: expected 5 finite values > 0, received {value!r}")
        if self.acceleration_input not in ("measured", "commanded"):
            raise ValueError(
                "ResidualGPOptions.acceleration_input: expected 'measured' or 'commanded', "
                f"received {self.acceleration_input!r}"
            )
        w, d = self.smoothing_window, self.smoothing_polyorder
        if not (isinstance(w, int) and w >= 5 and w % 2 == 1 and isinstance(d, int) and 2 <= d < w):
            raise ValueError(
                "ResidualGPOptions.smoothing_window/smoothing_polyorder: expected an odd window >= 5 and "
                f"2 <= polyorder < window, received {w!r}, {d!r}"
            )


@dataclass(frozen=True)
class PendubotSwingUpConfig:
    """Scenario and settings of :func:`run_pendubot_swingup`.

    Parameters
    ----------
    mismatch : float
        Relative error of the nominal inertial parameters, in [0, 1).
    seed : int
        Seed of the perturbation (and of the planner's cold starts).
    max_iterations : int
        Trials at most (>= 1).
    true_parameters : PendubotParameters or None
        Simulated Pendubot; None = ``PendubotParameters()``.
    encoder_bits : int or None
        Encoder resolution 2**bits counts/rev; None = ideal.
    estimator_window : int or None
        Online Savitzky–Golay window of the estimator's sample (None = central differences).
    perturbation : {"uniform", "signs"}
        ``distribution`` of :func:`perturb_inertial_parameters`.
    learn : bool
        Learn ε_a online and ε_u between trials (False = the no-learning baseline, one trial).
    gp : ResidualGPOptions
        GP settings.
    planner : SwingUpConfig
        Planner settings (its ``seed`` is replaced by ``seed``); default: decision input q̈_a
        (``input_kind="acceleration"``), so the torque bound includes the learned ε_a, bounded at knots and interval
        midpoints, and a duration of at most 8 s (with 6 s seed 0 did not succeed within 5 iterations: the learned
        torque need no longer fits a 6 s swing-up inside the limit).
    feedback : FeedbackConfig
        TVLQR / goal LQR weights.
    period_s : float
        Control and plant period [s], > 0.
    balance_duration : float
        Time the goal LQR must keep the tip up after the plan [s], > 0.
    position_tolerance, velocity_tolerance : float
        Goal tolerances at the plan's end [rad], [rad/s], > 0.
    height_fraction : float
        Tip height threshold as a fraction of l1 + l2, in (0, 1].
    compare_without_residual : bool
        Also run iteration 1 without ε_a (for the Fig. 4 inset).
    verbose : bool
        Print progress to stderr.
    """

    mismatch: float = 0.3
    seed: int = 0
    max_iterations: int = 5
    true_parameters: PendubotParameters | None = None
    encoder_bits: int | None = None
    estimator_window: int | None = None
    perturbation: str = "signs"
    learn: bool = True
    gp: ResidualGPOptions = field(default_factory=ResidualGPOptions)
    planner: SwingUpConfig = field(default_factory=lambda: SwingUpConfig(input_kind="acceleration", max_duration=8.0))
    feedback: FeedbackConfig = field(default_factory=FeedbackConfig)
    period_s: float = 1e-3
    balance_duration: float = 3.0
    position_tolerance: float = 0.05
    velocity_tolerance: float = 0.5
    height_fraction: float = 0.9
    compare_without_residual: bool = False
    verbose: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.mismatch, int | float) and math.isfinite(self.mismatch) and 0 <= self.mismatch < 1):
            raise ValueError(f"PendubotSwingUpConfig.mismatch: expected a value in [0, 1), received {self.mismatch!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"PendubotSwingUpConfig.seed: expected an int >= 0, received {self.seed!r}")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise ValueError(
                f"PendubotSwingUpConfig.max_iterations: expected an int >= 1, received {self.max_iterations!r}"
            )
        if self.true_parameters is not None and not isinstance(self.true_parameters, PendubotParameters):
            raise ValueError(
                "PendubotSwingUpConfig.true_parameters: expected PendubotParameters or None, "
                f"received {type(self.true_parameters).__name__}"
            )
        bits = self.encoder_bits
        if bits is not None and (isinstance(bits, bool) or not isinstance(bits, int) or not 4 <= bits <= 32):
            raise ValueError(
                f"PendubotSwingUpConfig.encoder_bits: expected None or an int in [4, 32], received {bits!r}"
            )
        if self.perturbation not in ("uniform", "signs"):
            raise ValueError(
                f"PendubotSwingUpConfig.perturbation: expected 'uniform' or 'signs', received {self.perturbation!r}"
            )
        for name, cls in (("gp", ResidualGPOptions), ("planner", SwingUpConfig), ("feedback", FeedbackConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(
                    f"PendubotSwingUpConfig.{name}: expected {cls.__name__}, "
                    f"received {type(getattr(self, name)).__name__}"
                )
        for name in ("period_s", "balance_duration", "position_tolerance", "velocity_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"PendubotSwingUpConfig.{name}: expected a finite value > 0, received {value!r}")
        if not (0 < self.height_fraction <= 1):
            raise ValueError(
                f"PendubotSwingUpConfig.height_fraction: expected a value in (0, 1], received {self.height_fraction!r}"
            )


@dataclass(frozen=True)
class IterationResult:
    """One trial.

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
    times : numpy.ndarray
        (N,) log times [s].
    reference : numpy.ndarray
        (N, 4) reference state (plan, then the goal).
    actual : numpy.ndarray
        (N, 4) true plant state.
    torque : numpy.ndarray
        (N,) applied shoulder torque [N·m].
    residual : numpy.ndarray
        (N,) ε_a acting [N·m].
    tracking_rms, tracking_max : numpy.ndarray
        (2,) RMS / max |q − q_ref| over the plan [rad] (wrapped).
    final_state_error : numpy.ndarray
        (4,) x(T) − x_goal at the plan's end (positions wrapped).
    min_tip_height : float
        Lowest tip height during the balancing window [m] (−inf if the trial ended early).
    reached_goal, balanced, success : bool
        Goal tolerances met at T; tip above the threshold afterwards; both.
    saturation_fraction : float
        Fraction of steps with a clipped torque.
    num_passive_points : int
        ε_u dataset size used by this iteration's plan.
    planner_fallback : bool
        True if no plan was found with the midpoint torque bound and the executed plan bounds the torque at the
        knots only (see :func:`run_pendubot_swingup`).
    """

    iteration: int
    plan: SwingUpPlan | None
    planning_error: str | None
    planner_time: float
    times: np.ndarray
    reference: np.ndarray
    actual: np.ndarray
    torque: np.ndarray
    residual: np.ndarray
    tracking_rms: np.ndarray
    tracking_max: np.ndarray
    final_state_error: np.ndarray
    min_tip_height: float
    reached_goal: bool
    balanced: bool
    success: bool
    saturation_fraction: float
    num_passive_points: int
    planner_fallback: bool = False


@dataclass(frozen=True)
class SwingUpResult:
    """Outcome of :func:`run_pendubot_swingup`.

    Attributes
    ----------
    config : PendubotSwingUpConfig
    iterations : tuple[IterationResult, ...]
    success : bool
        Some iteration succeeded.
    iterations_to_success : int or None
        1-based index of the first successful iteration.
    true_parameters, nominal_parameters : PendubotParameters
        Simulated and nominal (perturbed) planar parameters.
    without_residual : IterationResult or None
        Iteration 1 re-run without ε_a (``compare_without_residual``).
    wall_time : float
        [s].
    """

    config: PendubotSwingUpConfig
    iterations: tuple[IterationResult, ...]
    success: bool
    iterations_to_success: int | None
    true_parameters: PendubotParameters
    nominal_parameters: PendubotParameters
    without_residual: IterationResult | None
    wall_time: float

    def summary(self) -> dict[str, object]:
        """JSON-ready metrics (no time series)."""
        rows = []
        for it in self.iterations:
            rows.append(
                {
                    "iteration": it.iteration,
                    "success": it.success,
                    "reached_goal": it.reached_goal,
                    "balanced": it.balanced,
                    "planner_time_s": it.planner_time,
                    "plan_cost": None if it.plan is None else it.plan.cost,
                    "plan_duration_s": None if it.plan is None else it.plan.duration,
                    "planning_error": it.planning_error,
                    "tracking_rms_rad": it.tracking_rms.tolist(),
                    "tracking_max_rad": it.tracking_max.tolist(),
                    "final_state_error": it.final_state_error.tolist(),
                    "min_tip_height_m": it.min_tip_height,
                    "saturation_fraction": it.saturation_fraction,
                    "num_passive_points": it.num_passive_points,
                    "planner_fallback": it.planner_fallback,
                }
            )
        return {
            "mismatch": self.config.mismatch,
            "seed": self.config.seed,
            "learn": self.config.learn,
            "encoder_bits": self.config.encoder_bits,
            "perturbation": self.config.perturbation,
            "success": self.success,
            "iterations_to_success": self.iterations_to_success,
            "true_parameters": self.true_parameters.as_dict(),
            "nominal_parameters": self.nominal_parameters.as_dict(),
            "wall_time_s": self.wall_time,
            "iterations": rows,
        }


def _log(config: PendubotSwingUpConfig, message: str) -> None:
    if config.verbose:
        print(message, file=sys.stderr, flush=True)


def _actuated_gp(options: ResidualGPOptions) -> OnlineGaussianProcess:
    return OnlineGaussianProcess(
        5,
        1,
        SquaredExponentialKernel(options.actuated_lengthscales, 1.0),
        GPConfig(capacity=options.actuated_capacity, noise_variance=options.actuated_noise_variance),
        input_scale=np.array(options.actuated_input_scale),
        output_scale=np.array([options.actuated_output_scale]),
    )


def passive_residual_samples(
    dynamics: PendubotDynamics, measured: np.ndarray, period_s: float, window: int, polyorder: int
) -> tuple[np.ndarray, np.ndarray]:
    """ε_u samples of a whole trial: X_u = (q, q̇, q̈_a), Y_u = q̈_u − q̈_u^pred (nominal model, no residual).

    Parameters
    ----------
    dynamics : PendubotDynamics
        Nominal model (its residual is ignored).
    measured : numpy.ndarray
        (N, 2) measured positions every ``period_s`` [rad].
    period_s : float
        [s].
    window, polyorder : int
        Savitzky–Golay settings (centred, non-causal).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        X (N, 5), Y (N, 1).
    """
    q, qd, qdd = savgol_derivatives(measured, period_s, window, polyorder)
    x = np.vstack([q.T, qd.T])
    nominal = PendubotDynamics(dynamics.params)
    pred = nominal.passive_acceleration_prediction(x, qdd[:, 0])
    return np.column_stack([q, qd, qdd[:, 0]]), (qdd[:, 1] - pred)[:, None]


def actuated_residual_samples(
    dynamics: PendubotDynamics, measured: np.ndarray, torque: np.ndarray, period_s: float, window: int, polyorder: int
) -> tuple[np.ndarray, np.ndarray]:
    """Offline ε_a samples of a whole trial: X = (q, q̇, q̈_a), Y_a = τ − M̄(q) q̈_a − n̄(q, q̇) (nominal model).

    The torque logged at step k is the one the discrete plant applied over [t_k, t_k+1], which is what the
    centred second difference of the positions at k measures, so the pairs are index-aligned.

    Parameters
    ----------
    dynamics : PendubotDynamics
        Nominal model (its residuals are ignored).
    measured : numpy.ndarray
        (N, 2) measured positions every ``period_s`` [rad].
    torque : numpy.ndarray
        (N,) applied (saturated) shoulder torque at the same steps [N·m].
    period_s : float
        [s].
    window, polyorder : int
        Savitzky–Golay settings (centred, non-causal).

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        X (N, 5), Y (N, 1) [N·m].
    """
    measured = np.asarray(measured, dtype=float)
    torque = np.asarray(torque, dtype=float).ravel()
    if torque.shape[0] != measured.shape[0]:
        raise ValueError(
            f"torque: expected {measured.shape[0]} samples (one per measured position), received {torque.shape[0]}"
        )
    q, qd, qdd = savgol_derivatives(measured, period_s, window, polyorder)
    x = np.vstack([q.T, qd.T])
    m_bar, n_bar = PendubotDynamics(dynamics.params).reduced_actuated_terms(x)
    return np.column_stack([q, qd, qdd[:, 0]]), (torque - m_bar * qdd[:, 0] - n_bar)[:, None]


def _fit_passive_gp(options: ResidualGPOptions, X: np.ndarray, Y: np.ndarray, seed: int) -> OnlineGaussianProcess:
    """GP of one offline trial dataset (ε_u or ε_a) with the bounded hyperparameter fit of ``options``."""
    scale = max(float(np.std(Y)), 1e-3)
    gp = OnlineGaussianProcess(
        5,
        1,
        SquaredExponentialKernel((1.0,) * 5, 1.0),
        GPConfig(capacity=options.passive_capacity, noise_variance=options.passive_noise_variance),
        input_scale=np.array(options.passive_input_scale),
        output_scale=np.array([scale]),
    )
    if options.fit_passive_hyperparameters and X.shape[0] >= 10:
        gp.fit_hyperparameters(
            X,
            Y,
            lengthscale_bounds=options.passive_lengthscale_bounds,
            signal_variance_bounds=options.passive_signal_variance_bounds,
            noise_variance_bounds=(1e-4, 1.0),
            seed=seed,
        )
    else:
        gp.add_batch(X, Y)
    return gp


def _plan_with_fallback(
    config: PendubotSwingUpConfig, dynamics: PendubotDynamics, planner: SwingUpPlanner, previous: SwingUpPlan | None
) -> tuple[SwingUpPlan, bool]:
    """Plan; if that fails with the midpoint torque bound, plan once more with the bound at the knots only.

    Returns the plan and whether the retry was needed (logged with ``verbose``, stored in the IterationResult). If
    both fail, the PlanningError of the retry is raised with the first failure's message prepended.
    """
    try:
        return planner.plan(previous), False
    except PlanningError as error:
        cfg = planner.config
        if not (cfg.input_kind == "acceleration" and cfg.bound_midpoint_torque):
            raise
        _log(config, f"[pendubot] planning with the midpoint torque bound failed; retrying with knots only: {error}")
        retry = SwingUpPlanner(dynamics, replace(cfg, bound_midpoint_torque=False))
        try:
            return retry.plan(previous), True
        except PlanningError as second:
            raise PlanningError(f"with midpoint torque bound: {error}; knots only: {second}", second.status,
                                second.attempts) from second


def _run_trial(
    config: PendubotSwingUpConfig,
    true_params: PendubotParameters,
    nominal_plant: MultibodyPlant,
    nominal_context,
    dynamics: PendubotDynamics,
    plan: SwingUpPlan,
    actuated_gp: OnlineGaussianProcess | None,
    learn: bool,
) -> tuple[dict, OnlineGaussianProcess | None]:
    """Simulate one trial; return its logs and the ε_a GP it ended with."""
    schedule = swing_up_feedback(dynamics, plan, config.feedback)
    stabilizer = TrajectoryStabilizer(
        schedule.times, schedule.states, schedule.commands, schedule.gains, schedule.goal_state, schedule.goal_gain
    )
    encoder = EncoderConfig.from_bits(config.encoder_bits, config.period_s)
    estimator = FiniteDifferenceConfig(
        period_s=config.period_s, smoothing_window=config.estimator_window, sample_velocity="backward"
    )
    trial = build_swingup_diagram(
        true_params, nominal_plant, nominal_context, stabilizer, actuated_gp, config.period_s, encoder, estimator,
        learn_residual=learn, acceleration_input=config.gp.acceleration_input,
    )
    simulator = Simulator(trial.diagram)
    plant_context = trial.plant.GetMyContextFromRoot(simulator.get_context())
    state_port = trial.plant.get_state_output_port()

    def monitor(root_context):
        x = state_port.Eval(plant_context)
        if not np.all(np.abs(x[2:]) < 60.0):
            return EventStatus.ReachedTermination(trial.diagram, "trial diverged (|qdot| >= 60 rad/s)")
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    simulator.AdvanceTo(plan.duration + config.balance_duration)
    context = simulator.get_context()
    learned = None
    if trial.learner is not None:
        learned = trial.learner.gp_in(trial.learner.GetMyContextFromRoot(context)).copy()
    logs = {name: getattr(trial, name).FindLog(context) for name in (
        "state_log", "measured_log", "actuation_log", "residual_log", "reference_log", "saturated_log")}
    return logs, learned


def _evaluate(
    config: PendubotSwingUpConfig,
    true_params: PendubotParameters,
    iteration: int,
    plan: SwingUpPlan,
    planner_time: float,
    logs: dict,
    num_points: int,
) -> IterationResult:
    """Tracking errors and the success test of one trial."""
    times = logs["state_log"].sample_times()
    actual = logs["state_log"].data().T
    reference = logs["reference_log"].data().T
    T = plan.duration
    in_plan = times <= T + 1e-9
    error = wrap_angle(actual[:, :2] - reference[:, :2])
    goal = np.array(config.planner.x_goal)
    ended = times[-1] >= T + config.balance_duration - 2 * config.period_s
    if times[-1] >= T - 1e-9:
        i = int(np.searchsorted(times, T - 1e-9))
        final = actual[i] - goal
        final[:2] = wrap_angle(final[:2])
    else:
        final = np.full(4, np.inf)
    reached = bool(np.all(np.abs(final[:2]) <= config.position_tolerance)
                   and np.all(np.abs(final[2:]) <= config.velocity_tolerance))
    tip = -true_params.l1 * np.cos(actual[:, 0]) - true_params.l2 * np.cos(actual[:, 0] + actual[:, 1])
    after = times >= T - 1e-9
    min_tip = float(tip[after].min()) if ended and after.any() else -math.inf
    balanced = bool(ended and min_tip >= config.height_fraction * (true_params.l1 + true_params.l2))
    return IterationResult(
        iteration=iteration,
        plan=plan,
        planning_error=None,
        planner_time=planner_time,
        times=times,
        reference=reference,
        actual=actual,
        torque=logs["actuation_log"].data()[0],
        residual=logs["residual_log"].data()[0],
        tracking_rms=np.sqrt(np.mean(error[in_plan] ** 2, axis=0)),
        tracking_max=np.max(np.abs(error[in_plan]), axis=0),
        final_state_error=final,
        min_tip_height=min_tip,
        reached_goal=reached,
        balanced=balanced,
        success=reached and balanced,
        saturation_fraction=float(np.mean(logs["saturated_log"].data())),
        num_passive_points=num_points,
    )


def _failed_iteration(iteration: int, message: str, planner_time: float, num_points: int) -> IterationResult:
    empty = np.zeros((0, 4))
    nan2 = np.full(2, np.nan)
    return IterationResult(iteration, None, message, planner_time, np.zeros(0), empty, empty, np.zeros(0),
                           np.zeros(0), nan2, nan2, np.full(4, np.nan), -math.inf, False, False, False, 0.0,
                           num_points)


def run_pendubot_swingup(config: PendubotSwingUpConfig | None = None) -> SwingUpResult:
    """Run the learning swing-up loop (see the module docstring).

    Parameters
    ----------
    config : PendubotSwingUpConfig, optional
        Defaults to ``PendubotSwingUpConfig()``.

    Returns
    -------
    SwingUpResult
    """
    config = PendubotSwingUpConfig() if config is None else config
    if not isinstance(config, PendubotSwingUpConfig):
        raise ValueError(f"config: expected PendubotSwingUpConfig, received {type(config).__name__}")
    start = time.perf_counter()
    true_params = PendubotParameters() if config.true_parameters is None else config.true_parameters
    nominal_plant = MultibodyPlant(0.0)
    add_pendubot(nominal_plant, true_params)
    nominal_plant.Finalize()
    nominal_context = nominal_plant.CreateDefaultContext()
    perturb_inertial_parameters(nominal_plant, nominal_context, config.mismatch, config.seed,
                                distribution=config.perturbation)
    nominal_params = pendubot_parameters_from_plant(nominal_plant, nominal_context, true_params)
    planner_config = replace(config.planner, seed=config.seed)
    X_u, Y_u = np.zeros((0, 5)), np.zeros((0, 1))
    Y_a = np.zeros((0, 1))
    passive_gp = None
    planner_actuated_gp = None
    actuated_gp = _actuated_gp(config.gp) if config.learn else None
    previous: SwingUpPlan | None = None
    iterations: list[IterationResult] = []
    without = None
    num_iterations = config.max_iterations if config.learn else 1
    for iteration in range(1, num_iterations + 1):
        dynamics = PendubotDynamics(nominal_params, passive_gp, planner_actuated_gp)
        planner = SwingUpPlanner(dynamics, planner_config)
        t0 = time.perf_counter()
        try:
            plan, fallback = _plan_with_fallback(config, dynamics, planner, previous)
        except PlanningError as error:
            iterations.append(_failed_iteration(iteration, str(error), time.perf_counter() - t0, X_u.shape[0]))
            _log(config, f"[pendubot] iteration {iteration}: planning failed: {error}")
            break
        planner_time = time.perf_counter() - t0
        _log(config, f"[pendubot] iteration {iteration}: planned T={plan.duration:.2f} s cost={plan.cost:.2f} "
                     f"in {planner_time:.1f} s; simulating ...")
        logs, learned = _run_trial(config, true_params, nominal_plant, nominal_context, dynamics, plan,
                                   actuated_gp, config.learn)
        result = replace(_evaluate(config, true_params, iteration, plan, planner_time, logs, X_u.shape[0]),
                         planner_fallback=fallback)
        iterations.append(result)
        _log(config, f"[pendubot] iteration {iteration}: success={result.success} final error="
                     f"{np.round(result.final_state_error, 3)} min tip={result.min_tip_height:.2f} m")
        if iteration == 1 and config.compare_without_residual and config.learn:
            logs0, _ = _run_trial(config, true_params, nominal_plant, nominal_context, dynamics, plan, None, False)
            without = _evaluate(config, true_params, iteration, plan, planner_time, logs0, X_u.shape[0])
        if result.success or not config.learn:
            break
        if learned is not None and config.gp.carry_actuated_dataset:
            actuated_gp = learned
        measured = logs["measured_log"].data().T
        opts = config.gp
        if measured.shape[0] >= opts.smoothing_window:
            X_new, Y_new = passive_residual_samples(dynamics, measured, config.period_s, opts.smoothing_window,
                                                    opts.smoothing_polyorder)
            _, Ya_new = actuated_residual_samples(dynamics, measured, result.torque[: measured.shape[0]],
                                                  config.period_s, opts.smoothing_window, opts.smoothing_polyorder)
            error = np.abs(wrap_angle(result.actual[:, :2] - result.reference[:, :2])).max(axis=1)
            beyond = np.flatnonzero(error > opts.data_error_limit)
            t_end = result.times[beyond[0]] + 0.2 if beyond.size else result.times[-1]
            keep = np.flatnonzero((result.times[: X_new.shape[0]] <= t_end)
                                  & np.all(np.abs(X_new[:, 2:4]) < 2.0 * planner_config.velocity_bound, axis=1))
            if keep.size >= 2:
                pick = keep[np.linspace(0, keep.size - 1, min(opts.passive_points_per_trial, keep.size)).astype(int)]
                X_u = np.vstack([X_u, X_new[pick]])[-opts.passive_capacity:]
                Y_u = np.vstack([Y_u, Y_new[pick]])[-opts.passive_capacity:]
                Y_a = np.vstack([Y_a, Ya_new[pick]])[-opts.passive_capacity:]
                passive_gp = _fit_passive_gp(opts, X_u, Y_u, config.seed)
                if opts.plan_with_actuated_residual:
                    planner_actuated_gp = _fit_passive_gp(opts, X_u, Y_a, config.seed)
        previous = plan
    success_at = next((it.iteration for it in iterations if it.success), None)
    return SwingUpResult(
        config=config,
        iterations=tuple(iterations),
        success=success_at is not None,
        iterations_to_success=success_at,
        true_parameters=true_params,
        nominal_parameters=nominal_params,
        without_residual=without,
        wall_time=time.perf_counter() - start,
    )
