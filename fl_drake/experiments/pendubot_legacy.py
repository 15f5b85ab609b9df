"""The first release's ``ResidualGPOptions`` as a deprecated factory of the composed Pendubot configs.

``ResidualGPOptions(...)`` still validates its old fields and maps them onto the configs that replaced it::

    options = ResidualGPOptions(passive_points_per_trial=200)        # DeprecationWarning
    config = PendubotSwingUpConfig(**options.configs(), seed=3)       # actuated, passive, trial_data

Old field → new place: ``actuated_capacity``, ``actuated_noise_variance`` → ``actuated.gp.capacity``,
``actuated.gp.noise_variance``; ``actuated_lengthscales`` → ``actuated.lengthscale_factor`` (equal lengthscales
only); ``actuated_input_scale``, ``actuated_output_scale``, ``acceleration_input`` → ``actuated.input_scale``,
``actuated.output_scale``, ``actuated.acceleration_input``; ``passive_capacity``, ``passive_noise_variance`` →
``passive.gp``; ``passive_input_scale`` → ``passive.input_scale``; ``fit_passive_hyperparameters`` →
``passive.fit_hyperparameters``; ``passive_lengthscale_bounds``, ``passive_signal_variance_bounds`` →
``passive.lengthscale_bounds``, ``passive.signal_variance_bounds``; ``passive_points_per_trial``,
``plan_with_actuated_residual``, ``carry_actuated_dataset``, ``data_error_limit``, ``smoothing_window``,
``smoothing_polyorder`` → ``trial_data.points_per_trial``, ... , ``trial_data.smoothing_polyorder``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

from fl_drake import _validation as v
from fl_drake.experiments.pendubot_config import (
    TrialDataConfig,
    default_actuated_learning,
    default_passive_learning,
)
from fl_drake.learning import GPConfig

__all__ = ["ResidualGPOptions"]


@dataclass(frozen=True)
class ResidualGPOptions:
    """Deprecated: the GP settings of the first release (see the module docstring for the mapping).

    Parameters
    ----------
    actuated_capacity, actuated_noise_variance, actuated_lengthscales, actuated_input_scale, actuated_output_scale
        The online ε_a GP.
    acceleration_input : str
        ``"measured"`` or ``"commanded"``.
    passive_capacity, passive_points_per_trial, passive_input_scale, passive_noise_variance
        The offline ε_u dataset and GP.
    fit_passive_hyperparameters : bool
        Fit ε_u's hyperparameters after each trial.
    passive_lengthscale_bounds, passive_signal_variance_bounds : tuple[float, float]
        Bounds of that fit.
    plan_with_actuated_residual, carry_actuated_dataset : bool
        See :class:`~fl_drake.experiments.pendubot_config.TrialDataConfig`.
    data_error_limit : float
        [rad].
    smoothing_window, smoothing_polyorder : int
        Offline Savitzky–Golay settings.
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
        warnings.warn("ResidualGPOptions is deprecated: use PendubotSwingUpConfig(actuated=..., passive=..., "
                      "trial_data=...) (ResidualGPOptions(...).configs() maps the old fields)",
                      DeprecationWarning, stacklevel=3)
        scales = v.real_tuple("ResidualGPOptions", "actuated_lengthscales", self.actuated_lengthscales, 5, 0.0, True)
        if len(set(scales)) != 1:
            raise v.fail("ResidualGPOptions", "actuated_lengthscales", "5 equal values (one lengthscale factor)",
                         self.actuated_lengthscales)
        self.configs()  # validates every field through the new configs

    def configs(self) -> dict[str, object]:
        """The new configs: ``{"actuated": ..., "passive": ..., "trial_data": ...}`` for ``PendubotSwingUpConfig``."""
        actuated = replace(default_actuated_learning(), acceleration_input=self.acceleration_input,
                           gp=GPConfig(capacity=self.actuated_capacity, noise_variance=self.actuated_noise_variance),
                           lengthscale_factor=self.actuated_lengthscales[0], input_scale=self.actuated_input_scale,
                           output_scale=self.actuated_output_scale)
        passive = replace(default_passive_learning(),
                          gp=GPConfig(capacity=self.passive_capacity, noise_variance=self.passive_noise_variance),
                          input_scale=self.passive_input_scale, fit_hyperparameters=self.fit_passive_hyperparameters,
                          lengthscale_bounds=self.passive_lengthscale_bounds,
                          signal_variance_bounds=self.passive_signal_variance_bounds)
        trial_data = TrialDataConfig(points_per_trial=self.passive_points_per_trial,
                                     smoothing_window=self.smoothing_window,
                                     smoothing_polyorder=self.smoothing_polyorder, sample_velocity="central",
                                     data_error_limit=self.data_error_limit,
                                     carry_actuated_dataset=self.carry_actuated_dataset,
                                     plan_with_actuated_residual=self.plan_with_actuated_residual)
        return {"actuated": actuated, "passive": passive, "trial_data": trial_data}
