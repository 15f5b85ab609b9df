"""The plant-free controller's parts: reference, FL / PFL laws, stabilizer, baselines (one system per module)."""

from fl_drake.controller.adaptive_computed_torque import AdaptiveComputedTorqueController, AdaptiveGains
from fl_drake.controller.controller_diagram import ControllerDiagram
from fl_drake.controller.controller_loop import ControllerLoop
from fl_drake.controller.drake_idc import make_drake_idc
from fl_drake.controller.feedback_linearization import FLGains
from fl_drake.controller.fl_law import FeedbackLinearizationLaw
from fl_drake.controller.iiwa_controller import IiwaController, build_iiwa_controller, build_tracking_controller
from fl_drake.controller.library_stabilizer import LibraryStabilizer
from fl_drake.controller.library_switching import LibrarySwitchingConfig
from fl_drake.controller.model_change_correction import ModelChangeCorrection
from fl_drake.controller.partial_feedback_linearization import CollocatedPFLController
from fl_drake.controller.pendubot_controller import build_pendubot_controller
from fl_drake.controller.trajectory_source import (
    SinusoidalTrajectory,
    SinusoidalTrajectoryConfig,
)
from fl_drake.controller.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle

__all__ = [
    "AdaptiveComputedTorqueController",
    "AdaptiveGains",
    "CollocatedPFLController",
    "ControllerDiagram",
    "ControllerLoop",
    "FLGains",
    "FeedbackLinearizationLaw",
    "IiwaController",
    "LibraryStabilizer",
    "LibrarySwitchingConfig",
    "ModelChangeCorrection",
    "SinusoidalTrajectory",
    "SinusoidalTrajectoryConfig",
    "TrajectoryStabilizer",
    "build_iiwa_controller",
    "build_pendubot_controller",
    "build_tracking_controller",
    "make_drake_idc",
    "wrap_angle",
]
