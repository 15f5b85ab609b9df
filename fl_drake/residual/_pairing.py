"""What the two pairing configs share (private): the checks of their common fields and their ``for_estimator``.

:class:`~fl_drake.residual.residual_targets.TorquePairingConfig` (fully actuated, ε) and
:class:`~fl_drake.residual.actuated_residual_target.ActuatedPairingConfig` (collocated PFL, ε_a) both hold
``period_s``, ``lag``, ``acceleration_input``, ``state_source`` and ``skip_saturated``, and both take them from the
estimator's lag, a stated delay and the learning choices of a :class:`~fl_drake.config.ResidualLearningConfig`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig

__all__ = ["check_pairing_fields", "pairing_for_estimator"]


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


def pairing_for_estimator(cls: type, estimator: EstimatorConfig, period_s: float, learning: ResidualLearningConfig, *,
                          delay_steps: int, extra: Callable[[], dict[str, Any]] | None = None) -> Any:
    """The pairing config ``cls`` of the samples of ``estimator``: ``lag = estimator.lag + delay_steps`` and the
    learning choices of ``learning``.

    Parameters
    ----------
    cls : type
        The pairing config class.
    estimator, period_s, learning, delay_steps
        As for :meth:`~fl_drake.residual.residual_targets.TorquePairingConfig.for_estimator`.
    extra : callable, optional
        The class's further fields, as keyword arguments (called once ``estimator`` and ``learning`` are checked).
    """
    o = f"{cls.__name__}.for_estimator"
    v.instance(o, "estimator", estimator, EstimatorConfig)
    v.instance(o, "learning", learning, ResidualLearningConfig)
    more = {} if extra is None else extra()
    return cls(period_s=period_s, lag=estimator.lag + v.integer(o, "delay_steps", delay_steps, 0),
               acceleration_input=learning.acceleration_input, state_source=learning.state_source,
               skip_saturated=learning.skip_saturated, **more)
