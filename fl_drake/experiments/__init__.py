"""Experiments as plain functions returning result dataclasses (the CLI and notebooks are thin layers on them)."""

from fl_drake.experiments.iiwa_tracking import (
    IiwaComparison,
    IiwaTrackingConfig,
    TrackingResult,
    run_iiwa_comparison,
    run_iiwa_tracking,
)
from fl_drake.experiments.pendubot_swingup import (
    IterationResult,
    PendubotSwingUpConfig,
    ResidualGPOptions,
    SwingUpResult,
    actuated_residual_samples,
    passive_residual_samples,
    run_pendubot_swingup,
)
from fl_drake.experiments.reproduce import (
    ReproduceConfig,
    ReproduceResult,
    reproduce,
)

__all__ = [
    "IiwaComparison",
    "IiwaTrackingConfig",
    "IterationResult",
    "PendubotSwingUpConfig",
    "ReproduceConfig",
    "ReproduceResult",
    "ResidualGPOptions",
    "SwingUpResult",
    "TrackingResult",
    "actuated_residual_samples",
    "passive_residual_samples",
    "reproduce",
    "run_iiwa_comparison",
    "run_iiwa_tracking",
    "run_pendubot_swingup",
]
