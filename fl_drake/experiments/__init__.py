"""Experiments as plain functions returning result dataclasses (the CLI and notebooks are thin layers on them).

The names below are imported on first access (so that the configs can be imported by the diagram builders without
importing every experiment first).
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "BASELINES": "fl_drake.experiments.iiwa_baselines",
    "BASELINE_SCENARIOS": "fl_drake.experiments.iiwa_baselines",
    "baseline_config": "fl_drake.experiments.iiwa_baselines",
    "run_iiwa_baselines": "fl_drake.experiments.iiwa_baselines",
    "run_iiwa_payload": "fl_drake.experiments.iiwa_payload",
    "IiwaComparison": "fl_drake.experiments.iiwa_results",
    "PayloadMetrics": "fl_drake.experiments.iiwa_results",
    "TrackingResult": "fl_drake.experiments.iiwa_results",
    "ReuseResult": "fl_drake.experiments.iiwa_reuse",
    "other_task": "fl_drake.experiments.iiwa_reuse",
    "run_iiwa_reuse": "fl_drake.experiments.iiwa_reuse",
    "iiwa_robustness_configs": "fl_drake.experiments.iiwa_robustness",
    "iiwa_robustness_points": "fl_drake.experiments.iiwa_robustness",
    "summarize_iiwa_robustness": "fl_drake.experiments.iiwa_robustness",
    "IiwaTrackingConfig": "fl_drake.experiments.iiwa_tracking",
    "run_iiwa_comparison": "fl_drake.experiments.iiwa_tracking",
    "run_iiwa_tracking": "fl_drake.experiments.iiwa_tracking",
    "TrackingConfig": "fl_drake.experiments.tracking",
    "model_trajectory": "fl_drake.experiments.tracking",
    "run_tracking": "fl_drake.experiments.tracking",
    "run_tracking_comparison": "fl_drake.experiments.tracking",
    "GlobalSwingUpResult": "fl_drake.experiments.global_swingup",
    "run_global_swingup": "fl_drake.experiments.global_swingup",
    "simulate_global_protocol": "fl_drake.experiments.global_swingup",
    "PendubotSwingUpConfig": "fl_drake.experiments.pendubot_config",
    "AcrobotSwingUpConfig": "fl_drake.experiments.acrobot_config",
    "SuccessCriteria": "fl_drake.experiments.pendubot_settings",
    "TrialSettings": "fl_drake.experiments.pendubot_settings",
    "OfflineLearningConfig": "fl_drake.experiments.pendubot_stages",
    "ReplanningConfig": "fl_drake.experiments.pendubot_stages",
    "TrialDataConfig": "fl_drake.experiments.pendubot_stages",
    "TrialLengthConfig": "fl_drake.experiments.pendubot_stages",
    "IterationProgress": "fl_drake.experiments.pendubot_learning",
    "run_pendubot_swingup": "fl_drake.experiments.pendubot_learning",
    "run_acrobot_swingup": "fl_drake.experiments.pendubot_learning",
    "PendubotLearningSession": "fl_drake.experiments.pendubot_session",
    "save_trial_csv": "fl_drake.experiments.pendubot_session",
    "PolicyTrialConfig": "fl_drake.experiments.pendubot_policy",
    "any_start_policy": "fl_drake.experiments.any_start",
    "build_swingup_library": "fl_drake.experiments.any_start",
    "PolicyTrialRecord": "fl_drake.experiments.pendubot_policy",
    "SwingUpPolicy": "fl_drake.experiments.pendubot_policy",
    "run_policy_trial": "fl_drake.experiments.pendubot_policy",
    "run_policy_trial_config": "fl_drake.experiments.pendubot_policy",
    "IterationResult": "fl_drake.experiments.pendubot_results",
    "SwingUpResult": "fl_drake.experiments.pendubot_results",
    "TrialRecord": "fl_drake.experiments.pendubot_results",
    "dfki_learning_config": "fl_drake.experiments.pendubot_robustness",
    "robustness_points": "fl_drake.experiments.pendubot_robustness",
    "run_robustness_point": "fl_drake.experiments.pendubot_robustness",
    "summarize_robustness": "fl_drake.experiments.pendubot_robustness",
    "actuated_residual_samples": "fl_drake.experiments.pendubot_samples",
    "passive_residual_samples": "fl_drake.experiments.pendubot_samples",
    "run_iiwa_robustness": "fl_drake.experiments.robustness_runs",
    "run_pendubot_robustness": "fl_drake.experiments.robustness_runs",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
