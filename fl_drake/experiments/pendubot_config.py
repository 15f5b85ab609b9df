"""Configuration of the Pendubot swing-up learning loop: :class:`PendubotSwingUpConfig`, :class:`TrialDataConfig`.

:class:`PendubotSwingUpConfig` composes the shared configs of :mod:`fl_drake.config` instead of copying their fields:
the stated sensor (:class:`~fl_drake.config.SensingConfig`), the estimator (:class:`~fl_drake.config.EstimatorConfig`,
None = the sensor-aware rule), one :class:`~fl_drake.config.ResidualLearningConfig` per residual (``actuated``: ε_a,
learned online during a trial; ``passive``: ε_u, fitted between trials), the planner
(:class:`~fl_drake.planning.SwingUpConfig`), the feedback (:class:`~fl_drake.planning.FeedbackConfig`) and the
disturbances of the true robot (:class:`~fl_drake.Disturbances`). :meth:`PendubotSwingUpConfig.resolved` applies the
sensor-aware rule; every result carries the resolved config.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, Distribution, PendubotModel, PlannerCost, SampleVelocity
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.aliases import into, keyword_aliases, rename
from fl_drake.config.disturbances import Disturbances
from fl_drake.experiments._pendubot_defaults import (
    DEFAULT_ACCELERATION_SCALE,
    default_actuated_learning,
    default_passive_learning,
    default_planner,
)
from fl_drake.learning import GPConfig
from fl_drake.models import PendubotParameters
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.stabilization import FeedbackConfig

__all__ = [
    "DEFAULT_ACCELERATION_SCALE",
    "PendubotModel",
    "PendubotSwingUpConfig",
    "TrialDataConfig",
    "default_actuated_learning",
    "default_passive_learning",
    "default_planner",
]

_OFFLINE_NOISE = 0.02  # offline q̈ noise allowed, as a fraction of the acceleration scale (the online rule's)


@dataclass(frozen=True)
class TrialDataConfig:
    """What the loop takes from each executed trial for the offline residuals (ε_u, and the planner's ε_a).

    Parameters
    ----------
    points_per_trial : int
        Samples taken (evenly in time) from each trial for the GPs, >= 2.
    smoothing_window : int or None
        Offline, centred Savitzky–Golay window over the measured positions (odd, 5 <= w <= 101); None = the
        sensor-aware rule (:meth:`recommended_window`): the shortest window whose q̈ noise is at most 2 % of the
        task's acceleration scale -- 5 with an ideal sensor. A long window biases fast motion: with 31 samples the
        refit of the DFKI C.0 robot's elbow terms was 1.5 % low and the learning stalled 0.06 rad from the goal
        (seed 7); with 5 it is within 0.2 %.
    smoothing_polyorder : int
        Its polynomial degree, 2 <= d < window.
    sample_velocity : SampleVelocity
        ``"backward"``: q̇ − Tc/2·q̈, the velocity of the discrete (semi-implicit Euler) plant's state at the sample
        (default; the simulated robot is such a plant), or ``"central"``: the centred estimate of a continuous q̇(t).
    data_error_limit : float
        Samples are taken up to the first time the tracking error exceeds this [rad] (plus 0.2 s); > 0.
    carry_actuated_dataset : bool
        Start each trial's online ε_a GP from the dataset the previous trial ended with; False = an empty one.
    plan_with_actuated_residual : bool
        Also fit an offline ε_a GP (same inputs as ε_u, target Y_a = τ − M̄ q̈_a − n̄ of the applied torque) from
        every trial and give it to the planner, whose torque bound then sees the torque the PFL will need.
    refit_nominal : bool
        Before the GPs, refit the nominal model's six planar base parameters by least squares on every trial's
        samples (:mod:`~fl_drake.experiments.pendubot_identification`); the GPs then learn what remains. False =
        the paper's loop (a fixed nominal model, GPs only).
    refit_capacity : int
        Samples of all trials kept for the refit (most recent), >= 50.
    """

    points_per_trial: int = 150
    smoothing_window: int | None = None
    smoothing_polyorder: int = 3
    sample_velocity: SampleVelocity = SampleVelocity.BACKWARD
    data_error_limit: float = 1.0
    carry_actuated_dataset: bool = True
    plan_with_actuated_residual: bool = True
    refit_nominal: bool = True
    refit_capacity: int = 20000

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "points_per_trial", v.integer(o, "points_per_trial", self.points_per_trial, 2))
        window = v.optional_integer(o, "smoothing_window", self.smoothing_window, 5, 101)
        if window is not None and window % 2 == 0:
            raise v.fail(o, "smoothing_window", "None or an odd int in [5, 101]", self.smoothing_window)
        object.__setattr__(self, "smoothing_window", window)
        object.__setattr__(self, "smoothing_polyorder", v.integer(o, "smoothing_polyorder", self.smoothing_polyorder,
                                                                  2, 4 if window is None else window - 1))
        object.__setattr__(self, "sample_velocity", v.choice(o, "sample_velocity", self.sample_velocity,
                                                             SampleVelocity))
        object.__setattr__(self, "data_error_limit",
                           v.positive(o, "data_error_limit", self.data_error_limit, unit="rad"))
        for name in ("carry_actuated_dataset", "plan_with_actuated_residual", "refit_nominal"):
            object.__setattr__(self, name, v.boolean(o, name, getattr(self, name)))
        object.__setattr__(self, "refit_capacity", v.integer(o, "refit_capacity", self.refit_capacity, 50))

    @property
    def estimator(self) -> EstimatorConfig:
        """The offline smoothing as an :class:`~fl_drake.config.EstimatorConfig` (window 5 while unresolved)."""
        return EstimatorConfig(smoothing_window=self.smoothing_window or 5, polyorder=self.smoothing_polyorder,
                               sample_velocity=self.sample_velocity)

    def recommended_window(self, sensing: SensingConfig, period_s: float, acceleration_scale: float) -> int:
        """The shortest odd window >= 5 whose offline q̈ noise is at most 2 % of ``acceleration_scale``.

        Parameters
        ----------
        sensing : SensingConfig
            The stated sensor.
        period_s : float
            Sampling period [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²].
        """
        first = max(5, self.smoothing_polyorder + 1 + self.smoothing_polyorder % 2)
        for window in range(first, 102, 2):
            estimator = EstimatorConfig(smoothing_window=window, polyorder=self.smoothing_polyorder)
            if sensing.acceleration_noise_std(estimator, period_s) <= _OFFLINE_NOISE * acceleration_scale:
                return window
        return 101


@keyword_aliases(
    encoder_bits=into("sensing", "encoder_bits", SensingConfig),
    perturbation=rename("distribution"),
    estimator_window=into("estimator", "smoothing_window", EstimatorConfig, deprecated=True),
)
@dataclass(frozen=True)
class PendubotSwingUpConfig:
    """Scenario and settings of :func:`~fl_drake.experiments.run_pendubot_swingup`.

    Keyword shortcuts: ``encoder_bits=B`` sets ``sensing.encoder_bits``; the old names ``perturbation``
    (→ ``distribution``) and ``estimator_window`` (→ ``estimator.smoothing_window``) still work for one release,
    with a ``DeprecationWarning``.

    **Sensor-aware defaults** (:meth:`resolved`): what the user states about the sensor (``sensing``) decides, unless
    set explicitly, the online estimator and the ε_a GP's noise variance (the rule of
    :class:`~fl_drake.config.SensingConfig`, with the acceleration scale a_s = 50 rad/s² of ε_a's input scale) and
    the offline smoothing of the trial data (:meth:`TrialDataConfig.recommended_window`). Measured with the defaults
    (30 % mismatch, ``python benchmarks/bench_swingup.py [--robot dfki_c0] [--encoder-bits 16] [--seeds N]``):

    ============================  ========================  =====================  =========================
    robot, sensor                 estimator, offline w.     trials to success     v2 score of the success
    ============================  ========================  =====================  =========================
    default, ideal (seeds 0–9)    central differences, 5    1–2 (10/10 within 2)  median 0.58, min 0.40
    DFKI C.0, ideal (seeds 0–9)   central differences, 5    2 (10/10)             median 0.67, min 0.67
    default, 16 bit (seed 0)      SG 11 (lag 5), 15         2                     0.43
    DFKI C.0, 16 bit (seeds 0–2)  SG 11 (lag 5), 15         2, –, 2               0.51, –, 0.51
    ============================  ========================  =====================  =========================

    Parameters
    ----------
    mismatch : float
        Relative error of the nominal inertial parameters, in [0, 1).
    seed : int
        Seed of the perturbation, of the planner's cold starts and of the encoder noise (>= 0).
    distribution : Distribution
        How the nominal parameters are drawn: ``"signs"`` (every one off by exactly ±mismatch) or ``"uniform"``.
    max_iterations : int
        Trials at most (>= 1; the CLI uses the same default).
    true_parameters : PendubotParameters or None
        The simulated Pendubot; None = ``PendubotParameters()``.
    sensing : SensingConfig
        The stated position sensor (resolution, noise, delay).
    estimator : EstimatorConfig or None
        None = the sensor-aware rule (:meth:`~fl_drake.config.SensingConfig.recommended_estimator` with the
        acceleration scale of ``actuated``'s input scale).
    actuated : ResidualLearningConfig
        ε_a, learned online (:func:`default_actuated_learning`); its ``gp`` None = the sensor-aware noise variance.
    passive : ResidualLearningConfig
        ε_u, fitted between trials with bounded hyperparameters (:func:`default_passive_learning`).
    trial_data : TrialDataConfig
        What is taken from each trial for the offline fits.
    planner : SwingUpConfig
        Planner settings (its ``seed`` is replaced by ``seed``); :func:`default_planner`.
    warm_start : bool
        Warm-start each re-plan from the previous plan (its cold starts stay the fallback); False = cold multi-starts
        only.
    seed_cost : PlannerCost or None
        Plan first with this cost and warm-start the planner's own cost from the result (a continuation: the effort
        cost finds short swing-ups reliably, the leaderboard cost then improves them); None = the planner's cost
        alone.
    horizons_s : tuple of float
        Shorter upper bounds of the plan's duration [s] tried, in order, before ``planner.max_duration`` (each
        > 0; those >= ``planner.max_duration`` are skipped); () = plan over the planner's range only.
    feedback : FeedbackConfig
        TVLQR / goal LQR weights.
    disturbances : Disturbances
        Conditions of the true robot the controller is not told about.
    learn : bool
        Learn ε_a online and ε_u between trials (False = the no-learning baseline, one trial).
    period_s : float
        Control and plant period [s], > 0.
    balance_duration : float
        Time the goal LQR must keep the tip up after the plan [s], > 0.
    trial_duration_s : float
        Shortest trial record [s], > 0: a trial lasts max(T + balance_duration, trial_duration_s), so that the
        benchmark's 10-s window is always covered.
    position_tolerance, velocity_tolerance : float
        Goal tolerances at the plan's end [rad], [rad/s], > 0.
    height_fraction : float
        Tip height threshold as a fraction of l1 + l2, in (0, 1].
    compare_without_residual : bool
        Also run iteration 1 without ε_a (for the Fig. 4 inset).
    verbose : bool
        Print each iteration's progress line to stderr (when no ``progress`` callback is given).
    """

    mismatch: float = 0.3
    seed: int = 0
    distribution: Distribution = Distribution.SIGNS
    max_iterations: int = 5
    true_parameters: PendubotParameters | None = None
    sensing: SensingConfig = field(default_factory=SensingConfig)
    estimator: EstimatorConfig | None = None
    actuated: ResidualLearningConfig = field(default_factory=default_actuated_learning)
    passive: ResidualLearningConfig = field(default_factory=default_passive_learning)
    trial_data: TrialDataConfig = field(default_factory=TrialDataConfig)
    planner: SwingUpConfig = field(default_factory=default_planner)
    warm_start: bool = True
    seed_cost: PlannerCost | None = PlannerCost.EFFORT
    horizons_s: tuple[float, ...] = (4.0,)
    feedback: FeedbackConfig = field(default_factory=FeedbackConfig)
    disturbances: Disturbances = field(default_factory=Disturbances)
    learn: bool = True
    period_s: float = 1e-3
    balance_duration: float = 3.0
    trial_duration_s: float = 10.0
    position_tolerance: float = 0.05
    velocity_tolerance: float = 0.5
    height_fraction: float = 0.9
    compare_without_residual: bool = False
    verbose: bool = False

    def __post_init__(self) -> None:
        o = type(self).__name__
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        put("mismatch", v.real(o, "mismatch", self.mismatch, 0.0, 1.0, high_open=True))
        put("seed", v.integer(o, "seed", self.seed, 0))
        put("distribution", v.choice(o, "distribution", self.distribution, Distribution))
        put("max_iterations", v.integer(o, "max_iterations", self.max_iterations, 1))
        v.instance(o, "true_parameters", self.true_parameters, PendubotParameters, optional=True)
        v.instance(o, "sensing", self.sensing, SensingConfig)
        v.instance(o, "estimator", self.estimator, EstimatorConfig, optional=True)
        for name, cls in (("actuated", ResidualLearningConfig), ("passive", ResidualLearningConfig),
                          ("trial_data", TrialDataConfig), ("planner", SwingUpConfig), ("feedback", FeedbackConfig),
                          ("disturbances", Disturbances)):
            v.instance(o, name, getattr(self, name), cls)
        for name, value in (("actuated", self.actuated), ("passive", self.passive)):
            if value.input_scale is not None and len(value.input_scale) != 5:
                raise v.fail(o, f"{name}.input_scale", "None or 5 scales (q1, q2, q̇1, q̇2, q̈_a)", value.input_scale)
        horizons = self.horizons_s
        put("horizons_s", () if isinstance(horizons, tuple | list) and not horizons else
            v.real_tuple(o, "horizons_s", horizons, low=0.0, low_open=True))
        put("warm_start", v.boolean(o, "warm_start", self.warm_start))
        if self.seed_cost is not None:
            put("seed_cost", v.choice(o, "seed_cost", self.seed_cost, PlannerCost))
        put("learn", v.boolean(o, "learn", self.learn))
        put("period_s", v.positive(o, "period_s", self.period_s, unit="s"))
        for name in ("balance_duration", "trial_duration_s"):
            put(name, v.positive(o, name, getattr(self, name), unit="s"))
        put("position_tolerance", v.positive(o, "position_tolerance", self.position_tolerance, unit="rad"))
        put("velocity_tolerance", v.positive(o, "velocity_tolerance", self.velocity_tolerance, unit="rad/s"))
        put("height_fraction", v.real(o, "height_fraction", self.height_fraction, 0.0, 1.0, low_open=True))
        for name in ("compare_without_residual", "verbose"):
            put(name, v.boolean(o, name, getattr(self, name)))
        self.sensing.delay_steps(self.period_s)
        self.disturbances.delay_steps(self.period_s)

    @property
    def acceleration_scale(self) -> float:
        """``a_s`` of the sensor-aware rule: the acceleration block of ε_a's input scale [rad/s²]."""
        scale = self.actuated.input_scale
        return DEFAULT_ACCELERATION_SCALE if scale is None else scale[4]

    @classmethod
    def paper(cls, **overrides: object) -> PendubotSwingUpConfig:
        """The paper's loop: a fixed nominal model corrected by the GPs alone, the paper's ε_a input, ∫τ² + T plans.

        No base-parameter refit between trials (``trial_data.refit_nominal=False``), ε_a input X = (q, q̇, q̈_a) with
        the measured q̈_a, the planner's effort cost with no seed cost and no shorter horizon first. Everything else
        (sensor-aware defaults, 10-s trial records, leaderboard scores per trial) as the default. Measured at 30 %
        mismatch (``python benchmarks/bench_swingup.py --paper [--robot dfki_c0]``): see the closing table of
        :class:`PendubotSwingUpConfig`'s benchmark in the README.

        Parameters
        ----------
        **overrides
            Any other field.
        """
        base = cls()
        options: dict[str, object] = {
            "trial_data": replace(base.trial_data, refit_nominal=False),
            "actuated": replace(base.actuated, acceleration_input=AccelerationInput.MEASURED),
            "planner": replace(base.planner, cost=PlannerCost.EFFORT),
            "seed_cost": None,
            "horizons_s": (),
        }
        options.update(overrides)
        return cls(**options)

    def resolved(self) -> PendubotSwingUpConfig:
        """A copy with every "None = the rule" setting made explicit.

        ``true_parameters`` None → ``PendubotParameters()``; ``estimator`` None →
        :meth:`~fl_drake.config.SensingConfig.recommended_estimator` at ``period_s`` and ``a_s``;
        ``actuated.gp`` None → :meth:`~fl_drake.config.SensingConfig.recommended_gp` for that estimator (capacity
        200); ``trial_data.smoothing_window`` None → :meth:`TrialDataConfig.recommended_window`; ``passive.gp``
        None → the noise rule for that offline smoothing (capacity 300). Idempotent.
        """
        a_s = self.acceleration_scale
        estimator = self.estimator or self.sensing.recommended_estimator(self.period_s, a_s)
        actuated, passive = self.actuated, self.passive
        if actuated.gp is None:
            actuated = replace(actuated, gp=self.sensing.recommended_gp(estimator, self.period_s, a_s))
        data = self.trial_data
        if data.smoothing_window is None:
            data = replace(data, smoothing_window=data.recommended_window(self.sensing, self.period_s, a_s))
        if passive.gp is None:
            scale = passive.input_scale[4] if passive.input_scale is not None else a_s
            passive = replace(passive, gp=self.sensing.recommended_gp(data.estimator, self.period_s, scale,
                                                                      GPConfig(capacity=300)))
        return replace(self, true_parameters=self.true_parameters or PendubotParameters(), estimator=estimator,
                       actuated=actuated, passive=passive, trial_data=data)

    def trial_duration(self, plan_duration: float) -> float:
        """Length of a trial whose plan lasts ``plan_duration`` [s]: max(T + balance_duration, trial_duration_s).

        Parameters
        ----------
        plan_duration : float
            The plan's duration T [s], > 0.
        """
        T = v.positive(type(self).__name__, "plan_duration", plan_duration, unit="s")
        return max(T + self.balance_duration, self.trial_duration_s)
