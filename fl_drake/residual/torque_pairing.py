"""How the fully actuated residual target pairs samples with torques: :class:`TorquePairingConfig`.

The settings of one :class:`~fl_drake.residual.TorqueResidualTarget` (its pairing, delay search and inertia-error
estimate), apart from the system itself (:mod:`fl_drake.residual.residual_targets`, which states the pairing).
"""

from __future__ import annotations

from dataclasses import dataclass

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.config.sensing import acceleration_average_weights
from fl_drake.residual._pairing import check_pairing_fields, check_search_fields, pairing_for_estimator, unsmoothed

__all__ = ["TorquePairingConfig"]


@dataclass(frozen=True)
class TorquePairingConfig:
    """How :class:`~fl_drake.residual.TorqueResidualTarget` pairs the estimator's samples with the torques that acted.

    Not the user-facing learning choices (:class:`fl_drake.config.ResidualLearningConfig`, from which
    :meth:`for_estimator` takes three fields) nor the learner's settings
    (:class:`fl_drake.residual.GaussianProcessResidualLearner`): the period, lag and window of one pairing system.

    Parameters
    ----------
    period_s : float
        Control period Tc [s], > 0 (the estimator's and the controller's).
    lag : int
        Periods between the current step and the sample's physical step: the estimator's lag plus a stated
        measurement delay, >= 1.
    acceleration_input : AccelerationInput
        Last block of X: the measured q̈ (``"measured"``, the paper) or the command u of the sample's step
        (``"commanded"``).
    state_source : StateSource
        (q, q̇) of X and the q of M̂: the estimate the controller applied at the sample's step (``"applied"``) or the
        estimator's a-posteriori ``"sample"``.
    skip_saturated : bool
        Flag the pairs invalid when a step of the window requested more than the effort limits.
    acceleration_weights : tuple[float, ...] or None
        Weights of the steps ``k − lag − m … k − lag + m`` (oldest first, odd length 2m + 1 with m < lag) in the
        estimator's q̈ (see :mod:`fl_drake.residual.residual_targets`); None = the sample's step alone, ``(1.0,)``.
    max_extra_lag : int
        Largest unannounced delay searched online [periods], >= 0 (0: the stated ``lag`` is trusted). The pairs
        use ``lag + d`` with the extra lag d that best explains the measured accelerations
        (:mod:`fl_drake.residual._lag_search`).
    lag_memory_s : float
        Forgetting time constant of the search's statistics [s], > 0 (a switch needs that long of valid samples).
    lag_margin : float
        Correlation margin by which a candidate must beat the lag in use to replace it, in (0, 2].
    inertia_memory_s : float
        Forgetting time constant of the inertia-error estimate :class:`InertiaErrorEstimate` [s], >= 0 (0: off,
        the plain pairing ``Y``).
    inertia_excitation : float
        Its ridge level [rad/s²], > 0.
    """

    period_s: float = 1e-3
    lag: int = 1
    acceleration_input: AccelerationInput = AccelerationInput.MEASURED
    state_source: StateSource = StateSource.APPLIED
    skip_saturated: bool = True
    acceleration_weights: tuple[float, ...] | None = None
    max_extra_lag: int = 0
    lag_memory_s: float = 0.1
    lag_margin: float = 0.3
    inertia_memory_s: float = 0.0
    inertia_excitation: float = 1.0

    def __post_init__(self) -> None:
        o = check_pairing_fields(self)
        check_search_fields(self, o)
        object.__setattr__(self, "inertia_memory_s", v.positive(o, "inertia_memory_s", self.inertia_memory_s,
                                                                allow_zero=True, unit="s"))
        object.__setattr__(self, "inertia_excitation", v.positive(o, "inertia_excitation", self.inertia_excitation,
                                                                  unit="rad/s²"))
        if self.acceleration_weights is not None:
            weights = v.real_tuple(o, "acceleration_weights", self.acceleration_weights)
            if len(weights) % 2 == 0 or len(weights) // 2 >= self.lag:
                raise v.fail(o, "acceleration_weights", f"an odd number 2m + 1 of weights with m < lag = {self.lag}",
                             self.acceleration_weights)
            object.__setattr__(self, "acceleration_weights", weights)

    @classmethod
    def for_estimator(cls, estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig,
                      delay_steps: int = 0, average: bool = True) -> TorquePairingConfig:
        """The pairing of the samples of ``estimator`` (the learning choices of ``learning``).

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator whose samples the target reads.
        period_s : float
            Control period Tc [s].
        learning : ResidualLearningConfig
            ``acceleration_input``, ``state_source``, ``skip_saturated``.
        delay_steps : int
            Stated measurement delay in periods, >= 0 (added to the lag).
        average : bool
            Pair with the window average of u and ε (:mod:`fl_drake.residual.residual_targets`); False: the sample's
            step alone.

        Returns
        -------
        TorquePairingConfig
            ``lag = estimator.lag + delay_steps``, the estimator's window weights (with ``average``), and
            ``inertia_memory_s`` / ``inertia_excitation`` from ``learning`` (``inertia_memory_s`` 0 for a smoothing
            estimator, :func:`~fl_drake.residual._pairing.unsmoothed`), and
            ``max_extra_lag`` from ``learning.max_unannounced_delay_s``
            (:func:`~fl_drake.residual._pairing.searched_extra_lag`: 0 for a smoothing estimator).
        """
        def window() -> dict[str, object]:  # after the checks of estimator and learning
            weights = tuple(acceleration_average_weights(estimator, period_s)[::-1]) if average else None
            memory = learning.inertia_memory_s if unsmoothed(estimator) else 0.0
            return {"acceleration_weights": weights, "inertia_memory_s": memory,
                    "inertia_excitation": learning.inertia_excitation}

        return pairing_for_estimator(cls, estimator, period_s, learning, delay_steps=delay_steps, extra=window)
