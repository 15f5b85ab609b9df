"""What every Pendubot trial needs, declared once: :class:`TrialSettings` and its :class:`SuccessCriteria`.

A swing-up trial runs a plan's feedback schedule with the collocated PFL and an online ε_a GP; besides the robot it
runs on and the plan, it needs the control period, the stated sensor, the estimator of its a-posteriori samples, the
ε_a training-pair settings and the criterion it is judged by. Those five live in one frozen :class:`TrialSettings`,
held unchanged by

* the learning loop's config -- :class:`~fl_drake.experiments.PendubotSwingUpConfig` *is* a :class:`TrialSettings`
  (its ``period_s``, ``sensing``, ``estimator``, ``actuated`` and ``criteria`` fields);
* the policy it learns -- :attr:`SwingUpPolicy.settings <fl_drake.experiments.SwingUpPolicy>`;
* each simulated trial -- :attr:`SwingUpTrialConfig.settings <fl_drake.diagrams.SwingUpTrialConfig>`.

**Two meanings of success, two names.** Every record of a trial (``IterationResult``, ``PolicyTrialRecord``, the
progress lines) carries

* ``success`` -- the loop's criterion, :class:`SuccessCriteria`: within ``position_tolerance`` / ``velocity_tolerance``
  of the goal when the plan ends, then the tip above ``height_fraction`` · (l1 + l2) to the end of the record;
* ``benchmark_success`` -- the DFKI robustness benchmark's: the state at t = 10 s within (0.35, 0.35, 1, 1) of the goal
  (:func:`~fl_drake.analysis.benchmark_final_state_success`); a record shorter than the 10-s window has none.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from fl_drake import _validation as v
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.experiments._pendubot_defaults import DEFAULT_ACCELERATION_SCALE, default_actuated_learning

__all__ = ["SuccessCriteria", "TrialSettings"]


@dataclass(frozen=True, kw_only=True)
class SuccessCriteria:
    """The loop's success criterion of one trial: the ``success`` of every trial record.

    A trial succeeds when the state at the plan's end T is within the goal tolerances (positions wrapped) and the
    tip height −l1 cos q1 − l2 cos(q1 + q2) stays at or above ``height_fraction`` · (l1 + l2) from T to the end of
    the record, which must run to its planned end (a trial that diverged and stopped early fails). The benchmark's
    own criterion is separate (``benchmark_success``, see :mod:`~fl_drake.experiments.pendubot_settings`).

    Parameters
    ----------
    position_tolerance : float
        |q − q_goal| allowed at T on each joint [rad], > 0.
    velocity_tolerance : float
        |q̇| allowed at T on each joint [rad/s], > 0.
    height_fraction : float
        Tip threshold after T as a fraction of l1 + l2, in (0, 1] (the benchmark's swing-up line is 0.9).
    """

    position_tolerance: float = 0.05
    velocity_tolerance: float = 0.5
    height_fraction: float = 0.9

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "position_tolerance",
                           v.positive(o, "position_tolerance", self.position_tolerance, unit="rad"))
        object.__setattr__(self, "velocity_tolerance",
                           v.positive(o, "velocity_tolerance", self.velocity_tolerance, unit="rad/s"))
        object.__setattr__(self, "height_fraction",
                           v.real(o, "height_fraction", self.height_fraction, 0.0, 1.0, low_open=True))


@dataclass(frozen=True, kw_only=True)
class TrialSettings:
    """The settings of a Pendubot trial that do not depend on the robot it runs on or on the plan.

    Parameters
    ----------
    period_s : float
        Control and plant period Tc [s], > 0.
    sensing : SensingConfig
        The stated position sensor (resolution, noise, delay).
    estimator : EstimatorConfig or None
        The finite-difference estimator of the a-posteriori samples; None = the sensor-aware rule
        (:meth:`~fl_drake.config.SensingConfig.recommended_estimator` at ``period_s`` and
        :attr:`acceleration_scale`), made explicit by :meth:`resolved`.
    actuated : ResidualLearningConfig
        ε_a: the training-pair choices of the online GP and its kernel settings
        (:func:`~fl_drake.experiments._pendubot_defaults.default_actuated_learning`); ``gp`` None = the sensor-aware
        noise variance (capacity 200), made explicit by :meth:`resolved`. Its ``input_scale`` has 5 entries
        (q1, q2, q̇1, q̇2, q̈_a or u).
    criteria : SuccessCriteria
        The loop's success criterion (every record's ``success``).
    """

    period_s: float = 1e-3
    sensing: SensingConfig = field(default_factory=SensingConfig)
    estimator: EstimatorConfig | None = None
    actuated: ResidualLearningConfig = field(default_factory=default_actuated_learning)
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "period_s", v.positive(o, "period_s", self.period_s, unit="s"))
        v.instance(o, "sensing", self.sensing, SensingConfig)
        v.instance(o, "estimator", self.estimator, EstimatorConfig, optional=True)
        v.instance(o, "actuated", self.actuated, ResidualLearningConfig)
        if self.actuated.input_scale is not None and len(self.actuated.input_scale) != 5:
            raise v.fail(o, "actuated.input_scale", "None or 5 scales (q1, q2, q̇1, q̇2, q̈_a or u)",
                         self.actuated.input_scale)
        v.instance(o, "criteria", self.criteria, SuccessCriteria)
        self.sensing.delay_steps(self.period_s)  # a stated delay must be whole periods

    @property
    def acceleration_scale(self) -> float:
        """``a_s`` of the sensor-aware rule: the acceleration entry of ε_a's input scale [rad/s²]."""
        scale = self.actuated.input_scale
        return DEFAULT_ACCELERATION_SCALE if scale is None else scale[4]

    def resolved(self) -> TrialSettings:
        """A copy (of the same class) with the sensor-aware rule made explicit; idempotent.

        ``estimator`` None → :meth:`~fl_drake.config.SensingConfig.recommended_estimator` at ``period_s`` and
        :attr:`acceleration_scale`; ``actuated.gp`` None → :meth:`~fl_drake.config.SensingConfig.recommended_gp` for
        that estimator.
        """
        a_s = self.acceleration_scale
        estimator = self.estimator or self.sensing.recommended_estimator(self.period_s, a_s)
        actuated = self.actuated
        if actuated.gp is None:
            actuated = replace(actuated, gp=self.sensing.recommended_gp(estimator, self.period_s, a_s))
        if estimator is self.estimator and actuated is self.actuated:
            return self
        return replace(self, estimator=estimator, actuated=actuated)

    @property
    def trial_settings(self) -> TrialSettings:
        """These settings as a plain :class:`TrialSettings` (a subclass such as the loop's config drops its own
        fields): what a policy and each trial hold."""
        if type(self) is TrialSettings:
            return self
        return TrialSettings(**{f.name: getattr(self, f.name) for f in fields(TrialSettings)})
