"""The plant-free controller's parts: reference, FL / PFL laws, stabilizer, baselines (one system per module)."""

from fl_drake.controller.adaptive_computed_torque import AdaptiveComputedTorqueController, AdaptiveGains
from fl_drake.controller.drake_idc import make_drake_idc
from fl_drake.controller.feedback_linearization import FeedbackLinearizationController, FLGains
from fl_drake.controller.fl_law import FeedbackLinearizationLaw
from fl_drake.controller.model_change_correction import ModelChangeCorrection
from fl_drake.controller.partial_feedback_linearization import (
    CollocatedPFLController,
    ReducedActuatedModel,
    actuated_and_passive_indices,
)
from fl_drake.controller.trajectory_source import (
    SinusoidalTrajectory,
    SinusoidalTrajectoryConfig,
    SinusoidalTrajectorySource,
)
from fl_drake.controller.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle

__all__ = [
    "AdaptiveComputedTorqueController",
    "AdaptiveGains",
    "CollocatedPFLController",
    "FLGains",
    "FeedbackLinearizationController",
    "FeedbackLinearizationLaw",
    "ModelChangeCorrection",
    "ReducedActuatedModel",
    "SinusoidalTrajectory",
    "SinusoidalTrajectoryConfig",
    "SinusoidalTrajectorySource",
    "TrajectoryStabilizer",
    "actuated_and_passive_indices",
    "make_drake_idc",
    "wrap_angle",
]
