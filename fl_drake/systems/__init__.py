"""Drake LeafSystems of fl_drake, one per module: sensing, controllers, residual targets, the GP learner."""

from fl_drake.systems.actuated_residual_target import (
    ActuatedResidualTarget,
    ActuatedResidualTargetConfig,
)
from fl_drake.systems.feedback_linearization import (
    CONTROL_MODES,
    FeedbackLinearizationController,
    FLGains,
)
from fl_drake.systems.finite_difference import (
    FiniteDifferenceConfig,
    FiniteDifferenceEstimator,
    savgol_derivatives,
)
from fl_drake.systems.gp_residual_learner import (
    GaussianProcessResidualLearner,
    ResidualLearnerConfig,
)
from fl_drake.systems.joint_encoder import (
    EncoderConfig,
    JointEncoder,
)
from fl_drake.systems.joint_friction import (
    FrictionParameters,
    JointFriction,
)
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
from fl_drake.systems.trajectory_source import (
    SinusoidalTrajectory,
    SinusoidalTrajectoryConfig,
)
from fl_drake.systems.trajectory_stabilizer import (
    TrajectoryStabilizer,
    wrap_angle,
)

__all__ = [
    "ACCELERATION_INPUTS",
    "ActuatedResidualTarget",
    "ActuatedResidualTargetConfig",
    "CONTROL_MODES",
    "CollocatedPFLController",
    "EncoderConfig",
    "FLGains",
    "FeedbackLinearizationController",
    "FiniteDifferenceConfig",
    "FiniteDifferenceEstimator",
    "FrictionParameters",
    "GaussianProcessResidualLearner",
    "JointEncoder",
    "JointFriction",
    "ReducedActuatedModel",
    "ResidualLearnerConfig",
    "ResidualTargetConfig",
    "STATE_SOURCES",
    "SinusoidalTrajectory",
    "SinusoidalTrajectoryConfig",
    "TorqueResidualTarget",
    "TrajectoryStabilizer",
    "actuated_and_passive_indices",
    "savgol_derivatives",
    "wrap_angle",
]
