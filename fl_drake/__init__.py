"""fl_drake: learning feedback-linearization control without torque measurements, on Drake.

The public names below are imported lazily (on first attribute access), so that ``fl-drake`` can set
``OPENBLAS_NUM_THREADS`` before numpy loads. Subpackages, world → measurement → controller → torque → world:
:mod:`fl_drake.world` (the true robot's side), :mod:`fl_drake.controller` (the plant-free controller),
:mod:`fl_drake.residual` (the learned residual's systems), :mod:`fl_drake.learning` (GP, numpy/scipy only),
:mod:`fl_drake.planning`, :mod:`fl_drake.diagrams` (simulation builders), :mod:`fl_drake.experiments`,
:mod:`fl_drake.analysis` (metrics), :mod:`fl_drake.robustness` (sweeps), :mod:`fl_drake.plotting`,
:mod:`fl_drake.reporting`, :mod:`fl_drake.config` and :mod:`fl_drake.choices` (every configuration and choice),
:mod:`fl_drake.cli`.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_EXPORTS = {
    # models and nominal models
    "PendubotParameters": "fl_drake.models",
    "add_iiwa7": "fl_drake.models",
    "add_pendubot": "fl_drake.models",
    "pendubot_urdf": "fl_drake.models",
    "register_model_package": "fl_drake.models",
    "IIWA7_URDF": "fl_drake.models",
    "PENDUBOT_URDF": "fl_drake.models",
    "MODELS_DIR": "fl_drake.models",
    "ParameterPerturbation": "fl_drake.perturbation",
    "perturb_inertial_parameters": "fl_drake.perturbation",
    # configuration (one config per concept) and the choices
    "SensingConfig": "fl_drake.config",
    "EstimatorConfig": "fl_drake.config",
    "ResidualLearningConfig": "fl_drake.config",
    "Disturbances": "fl_drake.config",
    "TorquePulse": "fl_drake.config",
    "Payload": "fl_drake.config",
    # learning
    "GPConfig": "fl_drake.learning",
    "OnlineGaussianProcess": "fl_drake.learning",
    "SquaredExponentialKernel": "fl_drake.learning",
    # systems
    "JointEncoder": "fl_drake.world",
    "FiniteDifferenceEstimator": "fl_drake.residual",
    "FrictionParameters": "fl_drake.world",
    "JointFriction": "fl_drake.world",
    "FLGains": "fl_drake.controller",
    "CollocatedPFLController": "fl_drake.controller",
    "TorqueResidualTarget": "fl_drake.residual",
    "ActuatedResidualTarget": "fl_drake.residual",
    "GaussianProcessResidualLearner": "fl_drake.residual",
    "SinusoidalTrajectory": "fl_drake.controller",
    "SinusoidalTrajectoryConfig": "fl_drake.controller",
    "TrajectoryStabilizer": "fl_drake.controller",
    "LibraryStabilizer": "fl_drake.controller",
    "AdaptiveComputedTorqueController": "fl_drake.controller",
    "AdaptiveGains": "fl_drake.controller",
    "FeedbackLinearizationLaw": "fl_drake.controller",
    "make_drake_idc": "fl_drake.controller",
    "InertialRegressor": "fl_drake.inertial_regressor",
    # planning
    "PlanningError": "fl_drake.planning",
    "SwingUpConfig": "fl_drake.planning",
    "SwingUpPlanner": "fl_drake.planning",
    # the plant-free controller
    "ControllerDiagram": "fl_drake.controller",
    "ControllerLoop": "fl_drake.controller",
    "build_iiwa_controller": "fl_drake.controller",
    "build_pendubot_controller": "fl_drake.controller",
    "build_tracking_controller": "fl_drake.controller",
    # diagrams
    "TrackingDiagramConfig": "fl_drake.diagrams",
    "build_tracking_diagram": "fl_drake.diagrams",
    "build_swingup_diagram": "fl_drake.diagrams",
    "SwingUpTrialConfig": "fl_drake.diagrams",
    "residual_gp_for_task": "fl_drake.residual",
    # experiments
    "TrackingConfig": "fl_drake.experiments",
    "run_tracking": "fl_drake.experiments",
    "run_tracking_comparison": "fl_drake.experiments",
    "IiwaTrackingConfig": "fl_drake.experiments",
    "TrackingResult": "fl_drake.experiments",
    "run_iiwa_tracking": "fl_drake.experiments",
    "run_iiwa_comparison": "fl_drake.experiments",
    "PendubotSwingUpConfig": "fl_drake.experiments",
    "SwingUpResult": "fl_drake.experiments",
    "run_pendubot_swingup": "fl_drake.experiments",
    "PendubotLearningSession": "fl_drake.experiments",
    "SwingUpPolicy": "fl_drake.experiments",
    "any_start_policy": "fl_drake.experiments",
    "run_global_swingup": "fl_drake.experiments",
    "run_policy_trial": "fl_drake.experiments",
    "run_iiwa_payload": "fl_drake.experiments",
    "run_iiwa_reuse": "fl_drake.experiments",
    "run_iiwa_baselines": "fl_drake.experiments",
    # analysis and sweeps
    "leaderboard_scores": "fl_drake.analysis",
    "run_sweep": "fl_drake.robustness",
    "ReproduceConfig": "fl_drake.reporting.reproduce",
    "reproduce": "fl_drake.reporting.reproduce",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    """Import a public name on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fl_drake' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """Public names plus the module's own attributes."""
    return sorted(set(globals()) | set(__all__))
