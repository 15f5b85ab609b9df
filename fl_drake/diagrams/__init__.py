"""Builders: the only places that wire systems into Diagrams (one builder per diagram)."""

from fl_drake.diagrams.residual_gp import (
    ACCELERATION_SCALES,
    LearnerOptions,
    residual_gp_for_task,
)
from fl_drake.diagrams.swingup import (
    SwingUpDiagram,
    build_swingup_diagram,
)
from fl_drake.diagrams.tracking import (
    CONTROLLERS,
    TrackingDiagram,
    TrackingDiagramConfig,
    build_tracking_diagram,
)

__all__ = [
    "ACCELERATION_SCALES",
    "CONTROLLERS",
    "LearnerOptions",
    "SwingUpDiagram",
    "TrackingDiagram",
    "TrackingDiagramConfig",
    "build_swingup_diagram",
    "build_tracking_diagram",
    "residual_gp_for_task",
]
