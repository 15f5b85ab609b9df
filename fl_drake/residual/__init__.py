"""The learned residual's systems: estimator, sample pairing / targets, step records, GP learner; the formulas."""

from fl_drake.residual.actuated_residual_target import ActuatedPairingConfig, ActuatedResidualTarget
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator, savgol_derivatives
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner
from fl_drake.residual.reduced_model import ReducedActuatedModel, actuated_and_passive_indices
from fl_drake.residual.residual_gp import load_residual_gp, residual_gp_for_task, residual_gp_metadata
from fl_drake.residual.residual_targets import TorqueResidualTarget
from fl_drake.residual.step_records import StepRecords, step_index
from fl_drake.residual.torque_pairing import TorquePairingConfig

__all__ = [
    "ActuatedResidualTarget",
    "ActuatedPairingConfig",
    "FiniteDifferenceEstimator",
    "GaussianProcessResidualLearner",
    "ReducedActuatedModel",
    "StepRecords",
    "TorquePairingConfig",
    "TorqueResidualTarget",
    "actuated_and_passive_indices",
    "load_residual_gp",
    "residual_gp_for_task",
    "residual_gp_metadata",
    "savgol_derivatives",
    "step_index",
]
