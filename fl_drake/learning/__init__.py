"""Learning components of fl_drake (numpy/scipy only, no Drake)."""

from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel

__all__ = ["GPConfig", "OnlineGaussianProcess", "SquaredExponentialKernel"]
