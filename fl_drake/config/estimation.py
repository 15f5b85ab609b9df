"""How positions are differentiated: the estimator configuration shared by both robots (no period: the run has one)."""

from __future__ import annotations

from dataclasses import dataclass

from fl_drake import _validation as v
from fl_drake.choices import SampleVelocity

__all__ = ["EstimatorConfig"]


@dataclass(frozen=True)
class EstimatorConfig:
    """Finite-difference estimation of the a-posteriori samples ``(q, q̇, q̈)`` from sampled positions.

    The controller's own state estimate is always the causal backward difference ``q̇_k = (q_k − q_{k−1}) / Tc``;
    this config shapes the *a-posteriori* training samples of step ``k − lag``
    (:class:`~fl_drake.residual.FiniteDifferenceEstimator`).

    Parameters
    ----------
    smoothing_window : int or None
        None = central differences (lag 1 period); else the length w of a centred Savitzky–Golay window, odd,
        5 <= w <= 101 (lag (w − 1)/2 periods).
    polyorder : int
        Degree of the Savitzky–Golay polynomial, 2 <= polyorder < smoothing_window (ignored without a window).
    sample_velocity : SampleVelocity
        ``"central"`` (the centred derivative estimate) or ``"backward"`` (``q̇ − Tc/2·q̈``: the velocity of a
        discrete semi-implicit-Euler plant's state at the sample's step).
    """

    smoothing_window: int | None = None
    polyorder: int = 2
    sample_velocity: SampleVelocity = SampleVelocity.CENTRAL

    def __post_init__(self) -> None:
        owner = type(self).__name__
        window = v.optional_integer(owner, "smoothing_window", self.smoothing_window, 5, 101)
        if window is not None and window % 2 == 0:
            raise v.fail(owner, "smoothing_window", "None or an odd int in [5, 101]", self.smoothing_window)
        object.__setattr__(self, "smoothing_window", window)
        high = (window - 1) if window is not None else 100
        object.__setattr__(self, "polyorder", v.integer(owner, "polyorder", self.polyorder, 2, high))
        object.__setattr__(self, "sample_velocity", v.choice(owner, "sample_velocity", self.sample_velocity,
                                                             SampleVelocity))

    @property
    def lag(self) -> int:
        """Periods between the current step and the sample's step: 1, or (w − 1)/2 with a window."""
        return 1 if self.smoothing_window is None else (self.smoothing_window - 1) // 2

    @property
    def history_length(self) -> int:
        """Samples in the stencil: 3, or w with a window."""
        return 3 if self.smoothing_window is None else self.smoothing_window
