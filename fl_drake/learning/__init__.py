"""Learning components of fl_drake (numpy/scipy only, no Drake)."""

from fl_drake.learning.gaussian_process import GPConfig, GPFileError, OnlineGaussianProcess, SquaredExponentialKernel

__all__ = ["GPConfig", "GPFileError", "OnlineGaussianProcess", "SquaredExponentialKernel"]
