"""The learned residual's systems: estimator, sample pairing / targets, step records, GP learner; the formulas."""

from fl_drake.residual.actuated_residual_target import ActuatedResidualTarget, ActuatedResidualTargetConfig
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator, savgol_derivatives
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner
from fl_drake.residual.residual_targets import TorquePairingConfig, TorqueResidualTarget
from fl_drake.residual.step_records import StepRecords, step_index

__all__ = [
    "ActuatedResidualTarget",
    "ActuatedResidualTargetConfig",
    "FiniteDifferenceEstimator",
    "GaussianProcessResidualLearner",
    "StepRecords",
    "TorquePairingConfig",
    "TorqueResidualTarget",
    "savgol_derivatives",
    "step_index",
]
