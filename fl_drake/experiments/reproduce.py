"""Deprecated location of :mod:`fl_drake.reporting.reproduce` (reporting sits above the experiments)."""

from __future__ import annotations

import warnings

from fl_drake.reporting.reproduce import ReproduceConfig, ReproduceResult, reproduce

__all__ = ["ReproduceConfig", "ReproduceResult", "reproduce"]

warnings.warn("fl_drake.experiments.reproduce is deprecated: use fl_drake.reporting.reproduce", DeprecationWarning,
              stacklevel=2)
