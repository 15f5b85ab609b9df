"""What the two pairing configs share (private): the checks of their common fields and their ``for_estimator``.

:class:`~fl_drake.residual.torque_pairing.TorquePairingConfig` (fully actuated, ε) and
:class:`~fl_drake.residual.actuated_residual_target.ActuatedPairingConfig` (collocated PFL, ε_a) both hold
``period_s``, ``lag``, ``acceleration_input``, ``state_source`` and ``skip_saturated``, and both take them from the
estimator's lag, a stated delay and the learning choices of a :class:`~fl_drake.config.ResidualLearningConfig`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig

__all__ = ["check_pairing_fields", "check_search_fields", "pairing_for_estimator", "searched_extra_lag"]


def check_pairing_fields(config: Any) -> str:
    """Check and normalise, in place, the five common fields of a frozen pairing dataclass ``config``.

    Parameters
    ----------
    config : TorquePairingConfig or ActuatedPairingConfig
        The instance being initialised (``__post_init__``).

    Returns
    -------
    str
        The owner name of the messages (the class name), for the class's own checks.
    """
    o = type(config).__name__
    object.__setattr__(config, "period_s", v.positive(o, "period_s", config.period_s, unit="s"))
    object.__setattr__(config, "lag", v.integer(o, "lag", config.lag, 1))
    object.__setattr__(config, "acceleration_input",
                       v.choice(o, "acceleration_input", config.acceleration_input, AccelerationInput))
    object.__setattr__(config, "state_source", v.choice(o, "state_source", config.state_source, StateSource))
    object.__setattr__(config, "skip_saturated", v.boolean(o, "skip_saturated", config.skip_saturated))
    return o


def check_search_fields(config: Any, owner: str) -> None:
    """Check and normalise, in place, the three fields of the online delay search (``max_extra_lag``,
    ``lag_memory_s``, ``lag_margin``; :mod:`fl_drake.residual._lag_search`).

    Parameters
    ----------
    config : TorquePairingConfig or ActuatedPairingConfig
        The instance being initialised.
    owner : str
        Its class name (of the messages).
    """
    object.__setattr__(config, "max_extra_lag", v.integer(owner, "max_extra_lag", config.max_extra_lag, 0))
    object.__setattr__(config, "lag_memory_s", v.positive(owner, "lag_memory_s", config.lag_memory_s, unit="s"))
    object.__setattr__(config, "lag_margin", v.real(owner, "lag_margin", config.lag_margin, 0.0, 2.0,
                                                    low_open=True))


def unsmoothed(estimator: EstimatorConfig) -> bool:
    """Whether the samples' q̈ is the raw central difference (no smoothing window): what the online mechanisms that
    read single-step changes of the samples need -- the delay search (:func:`searched_extra_lag`), the inertia-error
    estimate and the learner's extrapolation limit. Measured on the iiwa with a stated 16-bit encoder (window 21,
    seed 0, 20 % mismatch): the last two on give a final-period RMS of 1.5e-4–7.9e-4 rad on joints 1–6, off
    9.1e-5–2.9e-4.

    Parameters
    ----------
    estimator : EstimatorConfig
        The estimator of the samples.
    """
    return estimator.smoothing_window is None


def searched_extra_lag(estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig) -> int:
    """``learning.max_unannounced_delay_s`` in whole periods (rounded down) for an unsmoothed estimator, else 0.

    The search reads a step change of the torque in the same step's acceleration: a smoothed q̈ spreads it over
    the window, and a coarse encoder's alternating quantisation then outscores the true lag (measured on the iiwa:
    20-bit encoder + friction, wrist RMS 9.0e-3 rad with the search against 6.4e-4 without).

    Parameters
    ----------
    estimator : EstimatorConfig
        The estimator of the samples.
    period_s : float
        Tc [s].
    learning : ResidualLearningConfig
        Its ``max_unannounced_delay_s``.
    """
    if not unsmoothed(estimator):
        return 0
    return int(math.floor(learning.max_unannounced_delay_s / period_s + 1e-9))


def pairing_for_estimator(cls: type, estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig, *,
                          delay_steps: int, extra: Callable[[], dict[str, Any]] | None = None) -> Any:
    """The pairing config ``cls`` of the samples of ``estimator``: ``lag = estimator.lag + delay_steps``, the
    learning choices of ``learning`` and the extra lags searched online (:func:`searched_extra_lag`).

    Parameters
    ----------
    cls : type
        The pairing config class.
    estimator, period_s, learning, delay_steps
        As for :meth:`~fl_drake.residual.torque_pairing.TorquePairingConfig.for_estimator`.
    extra : callable, optional
        The class's further fields, as keyword arguments (called once ``estimator`` and ``learning`` are checked).
    """
    o = f"{cls.__name__}.for_estimator"
    v.instance(o, "estimator", estimator, EstimatorConfig)
    v.instance(o, "learning", learning, ResidualLearningConfig)
    more = {} if extra is None else extra()
    return cls(period_s=period_s, lag=estimator.lag + v.integer(o, "delay_steps", delay_steps, 0),
               acceleration_input=learning.acceleration_input, state_source=learning.state_source,
               skip_saturated=learning.skip_saturated,
               max_extra_lag=searched_extra_lag(estimator, period_s, learning), **more)
