"""Builders: the only places that wire systems into Diagrams (one builder per diagram), and their wiring stages."""

from fl_drake.diagrams.disturbances import (
    add_actuation_disturbances,
    add_generalized_force_disturbances,
    add_measurement_disturbances,
    add_velocity_noise,
)
from fl_drake.diagrams.iiwa_replay import IiwaReplay, build_iiwa_replay, write_meshcat_html
from fl_drake.diagrams.swingup import SwingUpDiagram, SwingUpTrialConfig, build_swingup_diagram, nominal_pendubot_plant
from fl_drake.diagrams.swingup_replay import ReplayDiagram, build_replay_diagram, write_replay_html, write_swingup_html
from fl_drake.diagrams.tracking import TrackingDiagram, TrackingDiagramConfig, build_tracking_diagram

__all__ = [
    "IiwaReplay",
    "ReplayDiagram",
    "SwingUpDiagram",
    "SwingUpTrialConfig",
    "TrackingDiagram",
    "TrackingDiagramConfig",
    "add_actuation_disturbances",
    "add_generalized_force_disturbances",
    "add_measurement_disturbances",
    "add_velocity_noise",
    "build_iiwa_replay",
    "build_replay_diagram",
    "build_swingup_diagram",
    "build_tracking_diagram",
    "nominal_pendubot_plant",
    "write_meshcat_html",
    "write_replay_html",
    "write_swingup_html",
]
