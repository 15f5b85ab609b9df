"""Drake systems of fl_drake, one per module: sensing, controllers, residual targets, the GP learner, disturbances."""

from fl_drake.systems.actuated_residual_target import ActuatedResidualTarget, ActuatedResidualTargetConfig
from fl_drake.systems.adaptive_computed_torque import AdaptiveComputedTorqueController, AdaptiveGains
from fl_drake.systems.drake_idc import make_drake_idc
from fl_drake.systems.feedback_linearization import CONTROL_MODES, FeedbackLinearizationController, FLGains
from fl_drake.systems.finite_difference import FiniteDifferenceConfig, FiniteDifferenceEstimator, savgol_derivatives
from fl_drake.systems.fl_law import FeedbackLinearizationLaw
from fl_drake.systems.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig
from fl_drake.systems.joint_encoder import EncoderConfig, JointEncoder
from fl_drake.systems.joint_friction import FrictionParameters, JointFriction
from fl_drake.systems.model_change_correction import ModelChangeCorrection
from fl_drake.systems.noise_source import GaussianNoiseSource
from fl_drake.systems.partial_feedback_linearization import (
    CollocatedPFLController,
    ReducedActuatedModel,
    actuated_and_passive_indices,
)
from fl_drake.systems.residual_targets import (
    ACCELERATION_INPUTS,
    STATE_SOURCES,
    ResidualTargetConfig,
    TorqueResidualTarget,
)
from fl_drake.systems.step_records import StepRecords, step_index
from fl_drake.systems.torque_pulses import TorquePulses
from fl_drake.systems.torque_residual_sampler import TorqueResidualSampler
from fl_drake.systems.torque_response import TorqueResponse
from fl_drake.systems.trajectory_source import (
    SinusoidalTrajectory,
    SinusoidalTrajectoryConfig,
    SinusoidalTrajectorySource,
)
from fl_drake.systems.trajectory_stabilizer import TrajectoryStabilizer, wrap_angle

__all__ = [
    "ACCELERATION_INPUTS",
    "ActuatedResidualTarget",
    "ActuatedResidualTargetConfig",
    "AdaptiveComputedTorqueController",
    "AdaptiveGains",
    "CONTROL_MODES",
    "CollocatedPFLController",
    "EncoderConfig",
    "FLGains",
    "FeedbackLinearizationController",
    "FeedbackLinearizationLaw",
    "FiniteDifferenceConfig",
    "FiniteDifferenceEstimator",
    "FrictionParameters",
    "GaussianNoiseSource",
    "GaussianProcessResidualLearner",
    "JointEncoder",
    "JointFriction",
    "ModelChangeCorrection",
    "ReducedActuatedModel",
    "ResidualLearnerConfig",
    "ResidualTargetConfig",
    "STATE_SOURCES",
    "SinusoidalTrajectory",
    "SinusoidalTrajectoryConfig",
    "SinusoidalTrajectorySource",
    "StepRecords",
    "TorquePulses",
    "TorqueResidualSampler",
    "TorqueResidualTarget",
    "TorqueResponse",
    "TrajectoryStabilizer",
    "actuated_and_passive_indices",
    "make_drake_idc",
    "savgol_derivatives",
    "step_index",
    "wrap_angle",
]
