"""The groups of the Pendubot learning loop's config, one per stage of an iteration.

:class:`~fl_drake.experiments.PendubotSwingUpConfig` holds one of each:

* ``planning`` -- :class:`ReplanningConfig`: how each trial's plan and gains are made;
* ``trial_length`` -- :class:`TrialLengthConfig`: how long each trial runs;
* ``offline`` -- :class:`OfflineLearningConfig`: what is learned between trials (ε_u, the planner's ε_a, the nominal
  model's refit) from the :class:`TrialDataConfig` samples of every trial.

The trial itself is configured by the loop config's :class:`~fl_drake.experiments.pendubot_settings.TrialSettings`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from fl_drake import _validation as v
from fl_drake.choices import PlannerCost, SampleVelocity
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.experiments._pendubot_defaults import default_passive_learning, default_planner
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.stabilization import FeedbackConfig

__all__ = [
    "GP_ONLY_TRUST_REGION_WEIGHT",
    "OFFLINE_POLYORDER",
    "OFFLINE_SAMPLE_VELOCITY",
    "OfflineLearningConfig",
    "ReplanningConfig",
    "TrialDataConfig",
    "TrialLengthConfig",
]

OFFLINE_POLYORDER = 3
"""Polynomial degree of the offline smoothing the sensor-aware rule picks (``TrialDataConfig.smoothing`` None)."""
OFFLINE_SAMPLE_VELOCITY = SampleVelocity.BACKWARD
"""Sample velocity of the offline smoothing the rule picks: the state velocity of the discrete (semi-implicit Euler)
plant."""
GP_ONLY_TRUST_REGION_WEIGHT = 10.0
"""Weight of the ε_u trust region [N²·m², priced as squared torque] the rule of ``ReplanningConfig.trust_region_weight``
gives a loop whose nominal model stays fixed (GPs only). Measured with the paper's loop (30 % mismatch, trials to
success over seeds 0, 2, 3 of the default robot): 4, 5, 4 without, 3, 4, 3 with 10, 4, 4, 4 with 50."""
_OFFLINE_NOISE = 0.02  # offline q̈ noise allowed, as a fraction of the acceleration scale (the online rule's)


@dataclass(frozen=True, kw_only=True)
class TrialDataConfig:
    """What the loop takes from each executed trial for the offline residuals (ε_u, and the planner's ε_a).

    Parameters
    ----------
    points_per_trial : int
        Samples taken (evenly in time) from each trial for the GPs, >= 2.
    smoothing : EstimatorConfig or None
        The offline, centred Savitzky–Golay smoothing of the measured positions: an
        :class:`~fl_drake.config.EstimatorConfig` with a ``smoothing_window`` (its ``polyorder`` and
        ``sample_velocity`` apply as they are; note that ``EstimatorConfig``'s own default sample velocity is
        ``"central"``). None = the sensor-aware rule (:meth:`recommended_window`): the shortest window whose q̈ noise
        is at most 2 % of the task's acceleration scale -- 5 with an ideal sensor --, degree
        :data:`OFFLINE_POLYORDER` and the ``"backward"`` sample velocity (:data:`OFFLINE_SAMPLE_VELOCITY`: q̇ − Tc/2·q̈,
        the velocity of the discrete plant's state at the sample; the simulated robot is such a plant). A long window
        biases fast motion: with 31 samples the refit of the DFKI C.0 robot's elbow terms was 1.5 % low and the
        learning stalled 0.06 rad from the goal (seed 7); with 5 it is within 0.2 %.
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
    smoothing: EstimatorConfig | None = None
    data_error_limit: float = 1.0
    carry_actuated_dataset: bool = True
    plan_with_actuated_residual: bool = True
    refit_nominal: bool = True
    refit_capacity: int = 20000

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "points_per_trial", v.integer(o, "points_per_trial", self.points_per_trial, 2))
        v.instance(o, "smoothing", self.smoothing, EstimatorConfig, optional=True)
        if self.smoothing is not None and self.smoothing.smoothing_window is None:
            raise v.fail(o, "smoothing", "None (the sensor-aware rule) or an EstimatorConfig with a smoothing_window "
                         "(the offline smoothing is a centred Savitzky-Golay fit)", self.smoothing)
        object.__setattr__(self, "data_error_limit",
                           v.positive(o, "data_error_limit", self.data_error_limit, unit="rad"))
        for name in ("carry_actuated_dataset", "plan_with_actuated_residual", "refit_nominal"):
            object.__setattr__(self, name, v.boolean(o, name, getattr(self, name)))
        object.__setattr__(self, "refit_capacity", v.integer(o, "refit_capacity", self.refit_capacity, 50))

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
        polyorder = OFFLINE_POLYORDER if self.smoothing is None else self.smoothing.polyorder
        first = max(5, polyorder + 1 + polyorder % 2)
        for window in range(first, 102, 2):
            estimator = EstimatorConfig(smoothing_window=window, polyorder=polyorder)
            if sensing.acceleration_noise_std(estimator, period_s) <= _OFFLINE_NOISE * acceleration_scale:
                return window
        return 101

    def resolved(self, sensing: SensingConfig, period_s: float, acceleration_scale: float) -> TrialDataConfig:
        """A copy with ``smoothing`` None made explicit (the rule of ``smoothing``); idempotent.

        Parameters
        ----------
        sensing, period_s, acceleration_scale
            As for :meth:`recommended_window`.
        """
        if self.smoothing is not None:
            return self
        window = self.recommended_window(sensing, period_s, acceleration_scale)
        return replace(self, smoothing=EstimatorConfig(smoothing_window=window, polyorder=OFFLINE_POLYORDER,
                                                       sample_velocity=OFFLINE_SAMPLE_VELOCITY))


@dataclass(frozen=True, kw_only=True)
class OfflineLearningConfig:
    """What the loop learns between trials, from the samples of every trial so far.

    Parameters
    ----------
    passive : ResidualLearningConfig
        ε_u (and the planner's offline ε_a), fitted between trials with bounded hyperparameters
        (:func:`~fl_drake.experiments.pendubot_config.default_passive_learning`); ``gp`` None = the noise rule for
        the offline smoothing (capacity 300). Its ``input_scale`` has 5 entries (q1, q2, q̇1, q̇2, q̈_a).
    trial_data : TrialDataConfig
        What is taken from each trial (samples, smoothing, the nominal model's refit).
    passive_basis : bool
        ε_u as a GP with explicit basis functions (:class:`~fl_drake.learning.basis_gp.BasisGaussianProcess`): a
        linear part in the passive row's rigid-body features (``"pendubot_passive"``, in which the passive
        acceleration error of any parameter error is exactly linear), fitted by least squares on every trial's
        samples, plus the squared-exponential GP of what it leaves. The nominal model stays as it is; ε_u then
        carries over to states the trials have not visited. False = the plain GP of the paper, which reverts to
        zero away from its data.
    """

    passive: ResidualLearningConfig = field(default_factory=default_passive_learning)
    trial_data: TrialDataConfig = field(default_factory=TrialDataConfig)
    passive_basis: bool = True

    def __post_init__(self) -> None:
        o = type(self).__name__
        v.instance(o, "passive", self.passive, ResidualLearningConfig)
        if self.passive.input_scale is not None and len(self.passive.input_scale) != 5:
            raise v.fail(o, "passive.input_scale", "None or 5 scales (q1, q2, q̇1, q̇2, q̈_a)",
                         self.passive.input_scale)
        v.instance(o, "trial_data", self.trial_data, TrialDataConfig)
        v.boolean(o, "passive_basis", self.passive_basis)


@dataclass(frozen=True, kw_only=True)
class ReplanningConfig:
    """How each trial's plan and its gains are made (the first plan and every re-plan).

    Parameters
    ----------
    planner : SwingUpConfig
        Planner settings (its ``seed`` is replaced by the loop's ``seed``);
        :func:`~fl_drake.experiments.pendubot_config.default_planner`.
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
    trust_region_weight : float or None
        The ε_u trust region of every plan (the planner's ``residual_variance_weight``, which it replaces: the plan
        pays this weight times ∫ σ²_u/σ²_prior dt, as squared torque [N²·m²]), >= 0. None = the rule
        (:meth:`~fl_drake.experiments.PendubotSwingUpConfig.resolved`): :data:`GP_ONLY_TRUST_REGION_WEIGHT` when
        the nominal model is never refitted (``TrialDataConfig.refit_nominal=False``: ε_u is then the model's only
        correction, fitted on trials that seldom pass where the next plan goes), 0 with the refit (the default
        loop's plans and scores were measured without it).
    """

    planner: SwingUpConfig = field(default_factory=default_planner)
    warm_start: bool = True
    seed_cost: PlannerCost | None = PlannerCost.EFFORT
    horizons_s: tuple[float, ...] = (4.0,)
    feedback: FeedbackConfig = field(default_factory=FeedbackConfig)
    trust_region_weight: float | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        v.instance(o, "planner", self.planner, SwingUpConfig)
        object.__setattr__(self, "warm_start", v.boolean(o, "warm_start", self.warm_start))
        if self.seed_cost is not None:
            object.__setattr__(self, "seed_cost", v.choice(o, "seed_cost", self.seed_cost, PlannerCost))
        horizons = self.horizons_s
        object.__setattr__(self, "horizons_s", () if isinstance(horizons, tuple | list) and not horizons else
                           v.real_tuple(o, "horizons_s", horizons, low=0.0, low_open=True))
        v.instance(o, "feedback", self.feedback, FeedbackConfig)
        if self.trust_region_weight is not None:
            object.__setattr__(self, "trust_region_weight", v.positive(o, "trust_region_weight",
                                                                       self.trust_region_weight, allow_zero=True))
            if self.trust_region_weight > 0.0:
                replace(self.planner, residual_variance_weight=self.trust_region_weight)  # the planner's own check


@dataclass(frozen=True, kw_only=True)
class TrialLengthConfig:
    """How long each trial of the loop runs: max(T + ``balance_duration_s``, ``min_duration_s``) for a plan of T.

    Parameters
    ----------
    balance_duration_s : float
        Time the goal LQR must keep the tip up after the plan [s], > 0.
    min_duration_s : float
        Shortest trial record [s], > 0. The default, 10 s, is the benchmark's window; a shorter record has no
        ``benchmark_success`` and a v2 score of 0 (with a ``UserWarning``).
    """

    balance_duration_s: float = 3.0
    min_duration_s: float = 10.0

    def __post_init__(self) -> None:
        o = type(self).__name__
        for name in ("balance_duration_s", "min_duration_s"):
            object.__setattr__(self, name, v.positive(o, name, getattr(self, name), unit="s"))

    def duration(self, plan_duration: float) -> float:
        """Length of a trial whose plan lasts ``plan_duration`` [s]: max(T + balance_duration_s, min_duration_s).

        Parameters
        ----------
        plan_duration : float
            The plan's duration T [s], > 0.
        """
        T = v.positive(type(self).__name__, "plan_duration", plan_duration, unit="s")
        return max(T + self.balance_duration_s, self.min_duration_s)
