"""Configuration of the Pendubot swing-up learning loop: :class:`PendubotSwingUpConfig` and its groups.

The loop's config *is* the settings of its trials (:class:`~fl_drake.experiments.pendubot_settings.TrialSettings`:
period, stated sensor, estimator, ε_a, success criteria), which its policy and every trial hold unchanged, plus the
scenario (mismatch, seed, true robot, disturbances) and one group per stage of an iteration
(:mod:`~fl_drake.experiments.pendubot_stages`)::

    PendubotSwingUpConfig
    ├── mismatch, seed, max_iterations, true_parameters, period_s, sensing, disturbances   what a user states first
    ├── distribution, learn, compare_without_residual, verbose
    ├── estimator, actuated, criteria          the rest of TrialSettings (with period_s, sensing)
    ├── planning: ReplanningConfig             planner, warm_start, seed_cost, horizons_s, feedback, trust_region_weight
    ├── trial_length: TrialLengthConfig        balance_duration_s, min_duration_s
    └── offline: OfflineLearningConfig         passive (ε_u), trial_data: TrialDataConfig (smoothing: EstimatorConfig)

:meth:`PendubotSwingUpConfig.resolved` applies the sensor-aware rule; every result carries the resolved config.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, Distribution, PendubotModel, PlannerCost
from fl_drake.config.disturbances import Disturbances
from fl_drake.experiments._pendubot_defaults import (
    DEFAULT_ACCELERATION_SCALE,
    default_actuated_learning,
    default_passive_learning,
    default_planner,
)
from fl_drake.experiments.pendubot_settings import SuccessCriteria, TrialSettings
from fl_drake.experiments.pendubot_stages import (
    GP_ONLY_TRUST_REGION_WEIGHT,
    OfflineLearningConfig,
    ReplanningConfig,
    TrialDataConfig,
    TrialLengthConfig,
)
from fl_drake.learning import GPConfig
from fl_drake.models import PendubotParameters

__all__ = [
    "DEFAULT_ACCELERATION_SCALE",
    "OfflineLearningConfig",
    "PendubotModel",
    "PendubotSwingUpConfig",
    "ReplanningConfig",
    "SuccessCriteria",
    "TrialDataConfig",
    "TrialLengthConfig",
    "TrialSettings",
    "default_actuated_learning",
    "default_passive_learning",
    "default_planner",
]


@dataclass(frozen=True, kw_only=True)
class PendubotSwingUpConfig(TrialSettings):
    """Scenario and settings of :func:`~fl_drake.experiments.run_pendubot_swingup` (keyword arguments only).

    A :class:`~fl_drake.experiments.pendubot_settings.TrialSettings` (``period_s``, ``sensing``, ``estimator``,
    ``actuated``, ``criteria``: what every trial of the loop and the policy it learns use, see
    :attr:`trial_settings`) plus the scenario and the loop's stages.

    **Sensor-aware defaults** (:meth:`resolved`): what the user states about the sensor (``sensing``) decides, unless
    set explicitly, the online estimator and the ε_a GP's noise variance (the rule of
    :class:`~fl_drake.config.SensingConfig`, with the acceleration scale a_s = 50 rad/s² of ε_a's input scale) and
    the offline smoothing of the trial data (:meth:`TrialDataConfig.recommended_window`). Measured with the defaults
    (30 % mismatch, ``python benchmarks/bench_swingup.py [--robot dfki_c0] [--encoder-bits 16] [--seeds N]``; when the
    defaults were chosen -- the current figures are in ``docs/results/bench_swingup_*.json`` and the README):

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
    max_iterations : int
        Trials at most (>= 1; the CLI uses the same default).
    true_parameters : PendubotParameters or None
        The simulated Pendubot; None = ``PendubotParameters()`` (the ``nominal_parameters`` when only those are
        stated). Only fl_drake's own simulation of a trial uses it
        (in a :class:`~fl_drake.experiments.PendubotLearningSession` the robot is the caller's).
    nominal_parameters : PendubotParameters or None
        Your own nominal model: the controller's and planner's model of the first trial, overriding the
        ``(mismatch, seed, distribution)`` perturbation of ``true_parameters`` (the results then report the real
        difference between the two). Its link lengths must be those of ``true_parameters`` when both are stated
        (the tip height and the kinematics are not learned). None = the perturbation.
    period_s, sensing
        Control period [s] and the stated sensor (:class:`TrialSettings`).
    disturbances : Disturbances
        Conditions of the true robot the controller is not told about.
    plant_time_step_s : float or None
        Time step of the simulated true Pendubot [s]: None = ``period_s``; a whole divisor of it; 0 = continuous
        (behind a ``ZeroOrderHold``). The controller's period stays ``period_s``.
    distribution : Distribution
        How the nominal parameters are drawn: ``"signs"`` (every one off by exactly ±mismatch) or ``"uniform"``.
    learn : bool
        Learn ε_a online and ε_u between trials (False = the no-learning baseline, one trial).
    compare_without_residual : bool
        Also run iteration 1 without ε_a (for the Fig. 4 inset).
    verbose : bool
        Print each iteration's progress line to stderr (when no ``progress`` callback is given).
    estimator, actuated, criteria
        The online estimator (None = the sensor-aware rule), ε_a (:func:`default_actuated_learning`) and the
        success criteria (:class:`SuccessCriteria`) of every trial (:class:`TrialSettings`).
    planning : ReplanningConfig
        How each trial's plan and gains are made (planner :func:`default_planner`, warm start, seed cost, horizons,
        feedback weights).
    trial_length : TrialLengthConfig
        How long each trial runs (at least the benchmark's 10-s window by default).
    offline : OfflineLearningConfig
        What is learned between trials: ε_u (:func:`default_passive_learning`) and the trial data
        (:class:`TrialDataConfig`). ``offline.passive_basis`` (the basis ``"pendubot_passive"``) is for the
        Pendubot only: a config whose ``actuated_joint`` is the elbow refuses it.

    The robot's actuated joint is the class's (:attr:`ACTUATED_JOINT`, read as :attr:`actuated_joint`): 0 here,
    the shoulder; 1 in :class:`~fl_drake.experiments.AcrobotSwingUpConfig`. The loop hands it to every policy and
    trial it makes (``SwingUpPolicy.actuated_joint``).
    """

    ACTUATED_JOINT: ClassVar[int] = 0
    """The actuated joint of this robot (0 = the shoulder: the Pendubot)."""
    ROBOT: ClassVar[str] = "pendubot"
    """The robot's name (progress lines, CLI)."""

    mismatch: float = 0.3
    seed: int = 0
    max_iterations: int = 5
    true_parameters: PendubotParameters | None = None
    nominal_parameters: PendubotParameters | None = None
    disturbances: Disturbances = field(default_factory=Disturbances)
    plant_time_step_s: float | None = None
    distribution: Distribution = Distribution.SIGNS
    learn: bool = True
    compare_without_residual: bool = False
    verbose: bool = False
    planning: ReplanningConfig = field(default_factory=ReplanningConfig)
    trial_length: TrialLengthConfig = field(default_factory=TrialLengthConfig)
    offline: OfflineLearningConfig = field(default_factory=OfflineLearningConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        o = type(self).__name__
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        put("mismatch", v.real(o, "mismatch", self.mismatch, 0.0, 1.0, high_open=True))
        put("seed", v.integer(o, "seed", self.seed, 0))
        put("max_iterations", v.integer(o, "max_iterations", self.max_iterations, 1))
        v.instance(o, "true_parameters", self.true_parameters, PendubotParameters, optional=True)
        v.instance(o, "nominal_parameters", self.nominal_parameters, PendubotParameters, optional=True)
        true, nominal = self.true_parameters, self.nominal_parameters
        if true is not None and nominal is not None and (nominal.l1, nominal.l2) != (true.l1, true.l2):
            raise v.fail(o, "nominal_parameters", f"the link lengths of true_parameters (l1, l2) = "
                         f"({true.l1:g}, {true.l2:g}) m", f"(l1, l2) = ({nominal.l1:g}, {nominal.l2:g}) m")
        v.instance(o, "disturbances", self.disturbances, Disturbances)
        put("plant_time_step_s", v.plant_time_step(o, "plant_time_step_s", self.plant_time_step_s, self.period_s))
        put("distribution", v.choice(o, "distribution", self.distribution, Distribution))
        for name in ("learn", "compare_without_residual", "verbose"):
            put(name, v.boolean(o, name, getattr(self, name)))
        for name, cls in (("planning", ReplanningConfig), ("trial_length", TrialLengthConfig),
                          ("offline", OfflineLearningConfig)):
            v.instance(o, name, getattr(self, name), cls)
        if self.offline.passive_basis and self.actuated_joint != 0:
            raise v.fail(o, "offline.passive_basis", "False with the elbow actuated (the basis 'pendubot_passive' "
                         "assumes the elbow passive: it is the Pendubot's only)", True)
        self.disturbances.delay_steps(self.period_s)

    @property
    def actuated_joint(self) -> int:
        """The robot's actuated joint, :attr:`ACTUATED_JOINT` (0 = the shoulder: the Pendubot; 1 = the elbow: the
        acrobot)."""
        return self.ACTUATED_JOINT

    @classmethod
    def default_true_parameters(cls) -> PendubotParameters:
        """The simulated robot when neither ``true_parameters`` nor ``nominal_parameters`` is stated:
        ``PendubotParameters()`` (the acrobot's: DFKI C.0)."""
        return PendubotParameters()

    @classmethod
    def paper(cls, **overrides: object) -> PendubotSwingUpConfig:
        """The paper's loop: a fixed nominal model corrected by the GPs alone, the paper's ε_a input, ∫τ² + T plans.

        What it is, and stays: the nominal model of the first trial is never changed (no base-parameter refit
        between trials, ``offline.trial_data.refit_nominal=False``; every trial's ``nominal_parameters`` is the
        first one's); the only learned parts are the two GP residuals -- ε_a online in every trial, with the
        paper's input X = (q, q̇, q̈_a) of the measured q̈_a, and ε_u offline between trials, on
        X_u = (q, q̇, q̈_a) of every trial's positions, planned through; the planner minimises the paper's effort
        cost ∫τ² dt + w·T with no seed cost and no shorter horizon first. ε_u is a GP with explicit basis functions
        (``offline.passive_basis``, the default): a linear part in the passive row's rigid-body features, in which
        the passive-acceleration error of any parameter error is exactly linear, plus the squared-exponential GP of
        what it leaves -- a GP residual still (Rasmussen & Williams §2.7), the nominal model untouched; with
        ``passive_basis=False`` it is the paper's plain GP. Without the refit the rule of
        ``planning.trust_region_weight`` keeps each re-plan near where ε_u's GP part has data
        (:data:`~fl_drake.experiments.pendubot_stages.GP_ONLY_TRUST_REGION_WEIGHT`). Everything else (sensor-aware
        defaults, 10-s trial records, leaderboard scores per trial) as the default. Measured at 30 % mismatch, seeds
        0–9 (``python benchmarks/bench_swingup.py --paper [--robot dfki_c0]``,
        ``docs/results/bench_swingup_paper_*.json``): default robot 10/10 within 3 trials (2, 1, 2, 2, 3, 2, 2, 2,
        2, 1), DFKI C.0 10/10 in 2. With the plain GP: 10/10 within 5 (median 3, 6/10 within 3) and 9/10 within 5
        (median 5): fitted on one trial it is right on its data (RMS 0.004–0.05 rad/s²) and wrong by 0.8–9.9 rad/s²
        RMS along the next plan, which leaves the data; with the basis 0.002–0.013
        (``benchmarks/bench_passive_residual.py``, ``docs/results/bench_passive_residual_*.json``).

        Parameters
        ----------
        **overrides
            Any other field (a group given here replaces the paper's group as a whole).
        """
        base = cls()
        offline = base.offline
        options: dict[str, object] = {
            "offline": replace(offline, trial_data=replace(offline.trial_data, refit_nominal=False)),
            "actuated": replace(base.actuated, acceleration_input=AccelerationInput.MEASURED),
            "planning": replace(base.planning, planner=replace(base.planning.planner, cost=PlannerCost.EFFORT),
                                seed_cost=None, horizons_s=()),
        }
        options.update(overrides)
        return cls(**options)

    def resolved(self) -> PendubotSwingUpConfig:
        """A copy with every "None = the rule" setting made explicit; idempotent.

        ``true_parameters`` None → :meth:`default_true_parameters` (or ``nominal_parameters`` when stated);
        ``estimator`` and ``actuated.gp`` as
        :meth:`TrialSettings.resolved`; ``offline.trial_data.smoothing`` None → :meth:`TrialDataConfig.resolved`;
        ``offline.passive.gp`` None → the noise rule for that offline smoothing (capacity 300);
        ``planning.trust_region_weight`` None →
        :data:`~fl_drake.experiments.pendubot_stages.GP_ONLY_TRUST_REGION_WEIGHT` without the nominal refit, 0 with it.
        """
        config = super().resolved()
        a_s = config.acceleration_scale
        offline = config.offline
        data = offline.trial_data.resolved(config.sensing, config.period_s, a_s)
        passive = offline.passive
        if passive.gp is None:
            scale = passive.input_scale[4] if passive.input_scale is not None else a_s
            passive = replace(passive, gp=config.sensing.recommended_gp(data.smoothing, config.period_s, scale,
                                                                        GPConfig(capacity=300)))
        if data is not offline.trial_data or passive is not offline.passive:
            offline = replace(offline, passive=passive, trial_data=data)
        true = config.true_parameters or config.nominal_parameters or self.default_true_parameters()
        planning = config.planning
        if planning.trust_region_weight is None:
            weight = 0.0 if data.refit_nominal else GP_ONLY_TRUST_REGION_WEIGHT
            planning = replace(planning, trust_region_weight=weight)
        return replace(config, true_parameters=true, offline=offline, planning=planning)
