"""What the user states about the robot's position sensors, and the defaults that follow from it.

See :class:`SensingConfig` for the rule that turns the stated sensor into estimator and GP-noise settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_coeffs

from fl_drake import _validation as v
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.learning import GPConfig

__all__ = ["SensingConfig"]

_WINDOWS = tuple(range(5, 102, 2))
# The rule's constants (measured; see the SensingConfig docstring).
_RELATIVE_ACCELERATION_NOISE = 0.02  # smoothed q̈ noise allowed, as a fraction of the task's acceleration scale
_IDEAL_NOISE_VARIANCE = 1e-4  # GP noise variance [scaled units²] with an ideal sensor (central differences)
_SMOOTHED_NOISE_VARIANCE = 1e-3  # floor with a smoothing window: pairs of averaged q̈ and one step's torque


@dataclass(frozen=True)
class SensingConfig:
    """The position sensor of every joint: resolution, additive noise, delay -- what the user states.

    The learning loop measures joint positions only; this config says how well. Unless the user sets them
    explicitly, the estimator's smoothing window and the residual GP's noise variance follow from it
    (:meth:`recommended_estimator`, :meth:`recommended_gp`); the experiment configs apply the rule when their
    ``estimator`` / ``learning.gp`` are None.

    **The rule.** Per-sample position error variance ``σ_m² = Δ²/12 + σ²`` (uniform quantisation of step
    ``Δ = 2π / 2**encoder_bits`` plus Gaussian noise σ). A finite-difference acceleration with FIR weights c has the
    noise ``σ_q̈ = ‖c‖₂ σ_m`` (central differences: ``√6 σ_m / Tc²``, 4.2 rad/s² at 20 bit and 68 rad/s² at 16 bit,
    1 ms). With an ideal sensor (``σ_m = 0``) the estimator uses central differences and the GP noise variance is
    1e-4 (scaled units). Otherwise the estimator uses the shortest centred Savitzky–Golay window (polyorder 2)
    whose ``σ_q̈`` is at most 2 % of the task's acceleration scale ``a_s`` (the iiwa task: 9.87 rad/s²), and the GP
    noise variance is ``max(1e-3, (σ_q̈ / a_s)²)``.

    Parameters
    ----------
    encoder_bits : int or None
        Resolution: ``2**encoder_bits`` counts per revolution on the joint side, 4 <= bits <= 32; None = ideal
        (unquantised) positions.
    noise_std : float
        Additive Gaussian noise of each position sample [rad], >= 0.
    delay_s : float
        Measurement delay [s], >= 0, a whole number of control periods (checked by :meth:`delay_steps`).
    """

    encoder_bits: int | None = None
    noise_std: float = 0.0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        o = "SensingConfig"
        object.__setattr__(self, "encoder_bits", v.optional_integer(o, "encoder_bits", self.encoder_bits, 4, 32))
        object.__setattr__(self, "noise_std", v.positive(o, "noise_std", self.noise_std, allow_zero=True,
                                                         unit="rad"))
        object.__setattr__(self, "delay_s", v.positive(o, "delay_s", self.delay_s, allow_zero=True, unit="s"))

    # ------------------------------------------------------------------ what the sensor is
    @property
    def counts_per_revolution(self) -> int | None:
        """``2**encoder_bits``, or None for an ideal sensor."""
        return None if self.encoder_bits is None else 2 ** self.encoder_bits

    @property
    def quantization_step(self) -> float:
        """``Δ = 2π / 2**encoder_bits`` [rad] (0.0 when ideal)."""
        return 0.0 if self.encoder_bits is None else 2.0 * math.pi / 2**self.encoder_bits

    @property
    def measurement_std(self) -> float:
        """``σ_m = sqrt(Δ²/12 + σ²)`` [rad]: the standard deviation of one position sample's error."""
        return math.sqrt(self.quantization_step**2 / 12.0 + self.noise_std**2)

    @property
    def is_ideal(self) -> bool:
        """No quantisation and no noise (the delay does not count)."""
        return self.measurement_std == 0.0

    def delay_steps(self, period_s: float) -> int:
        """The delay in whole control periods.

        Parameters
        ----------
        period_s : float
            Control period Tc [s], > 0.

        Raises
        ------
        ValueError
            If ``delay_s`` is not a whole number of periods (within 1e-9 of one).
        """
        period = v.positive("SensingConfig", "period_s", period_s, unit="s")
        steps = round(self.delay_s / period)
        if abs(steps * period - self.delay_s) > 1e-9:
            raise v.fail("SensingConfig", "delay_s", f"a whole number of control periods ({period:g} s)",
                         self.delay_s)
        return int(steps)

    # ------------------------------------------------------------------ the rule
    def acceleration_noise_std(self, estimator: EstimatorConfig, period_s: float) -> float:
        """``σ_q̈`` [rad/s²] of the a-posteriori acceleration that ``estimator`` forms from this sensor.

        Parameters
        ----------
        estimator : EstimatorConfig
            Central differences or a Savitzky–Golay window.
        period_s : float
            Sampling period Tc [s].
        """
        return self.measurement_std * _acceleration_gain(estimator, period_s)

    def recommended_estimator(self, period_s: float, acceleration_scale: float) -> EstimatorConfig:
        """The estimator of the rule (class docstring).

        Parameters
        ----------
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²] (the iiwa: the largest acceleration range of the desired
            trajectory; the Pendubot: the input scale of the acceleration block of its ε_a GP).
        """
        if self.is_ideal:
            return EstimatorConfig()
        target = _RELATIVE_ACCELERATION_NOISE * v.positive("SensingConfig", "acceleration_scale",
                                                           acceleration_scale, unit="rad/s²")
        for window in _WINDOWS:
            candidate = EstimatorConfig(smoothing_window=window, polyorder=2)
            if self.acceleration_noise_std(candidate, period_s) <= target:
                return candidate
        return EstimatorConfig(smoothing_window=_WINDOWS[-1], polyorder=2)

    def recommended_noise_variance(self, estimator: EstimatorConfig, period_s: float,
                                   acceleration_scale: float) -> float:
        """The GP noise variance of the rule [scaled output units²] for the given estimator.

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator in use (recommended or the user's).
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²].
        """
        if self.is_ideal and estimator.smoothing_window is None:
            return _IDEAL_NOISE_VARIANCE
        relative = self.acceleration_noise_std(estimator, period_s) / acceleration_scale
        floor = _SMOOTHED_NOISE_VARIANCE if estimator.smoothing_window is not None else _IDEAL_NOISE_VARIANCE
        return float(max(floor, relative**2))

    def recommended_gp(self, estimator: EstimatorConfig, period_s: float, acceleration_scale: float,
                       base: GPConfig | None = None) -> GPConfig:
        """``base`` (default ``GPConfig()``) with the noise variance of the rule.

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator in use.
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²].
        base : GPConfig, optional
            The other GP settings (capacity 200, FIFO by default).
        """
        from dataclasses import replace

        base = GPConfig() if base is None else base
        return replace(base, noise_variance=self.recommended_noise_variance(estimator, period_s,
                                                                            acceleration_scale))


def _acceleration_gain(estimator: EstimatorConfig, period_s: float) -> float:
    """‖c‖₂ of the acceleration weights of ``estimator`` at ``period_s`` [1/s²]."""
    h = v.positive("SensingConfig", "period_s", period_s, unit="s")
    if estimator.smoothing_window is None:
        return math.sqrt(6.0) / h**2
    c = savgol_coeffs(estimator.smoothing_window, estimator.polyorder, deriv=2, delta=h, use="dot")
    return float(np.linalg.norm(c))
