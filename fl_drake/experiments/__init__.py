"""Experiments as plain functions returning result dataclasses (the CLI and notebooks are thin layers on them)."""

from fl_drake.experiments.iiwa_baselines import BASELINE_SCENARIOS, BASELINES, baseline_config, run_iiwa_baselines
from fl_drake.experiments.iiwa_payload import run_iiwa_payload
from fl_drake.experiments.iiwa_results import IiwaComparison, PayloadMetrics, TrackingResult
from fl_drake.experiments.iiwa_reuse import ReuseResult, other_task, run_iiwa_reuse
from fl_drake.experiments.iiwa_robustness import (
    iiwa_robustness_configs,
    iiwa_robustness_points,
    summarize_iiwa_robustness,
)
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_comparison, run_iiwa_tracking
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig, TrialDataConfig
from fl_drake.experiments.pendubot_learning import IterationProgress, run_pendubot_swingup
from fl_drake.experiments.pendubot_policy import (
    PolicyTrialConfig,
    PolicyTrialRecord,
    SwingUpPolicy,
    run_policy_trial,
    run_policy_trial_config,
)
from fl_drake.experiments.pendubot_results import IterationResult, SwingUpResult, TrialRecord
from fl_drake.experiments.pendubot_robustness import (
    dfki_learning_config,
    robustness_points,
    run_robustness_point,
    summarize_robustness,
)
from fl_drake.experiments.pendubot_samples import actuated_residual_samples, passive_residual_samples
from fl_drake.experiments.robustness_runs import run_iiwa_robustness, run_pendubot_robustness

__all__ = [
    "BASELINES",
    "BASELINE_SCENARIOS",
    "IiwaComparison",
    "IiwaTrackingConfig",
    "IterationProgress",
    "IterationResult",
    "PayloadMetrics",
    "PendubotSwingUpConfig",
    "PolicyTrialConfig",
    "PolicyTrialRecord",
    "ReuseResult",
    "SwingUpPolicy",
    "SwingUpResult",
    "TrackingResult",
    "TrialDataConfig",
    "TrialRecord",
    "actuated_residual_samples",
    "baseline_config",
    "dfki_learning_config",
    "iiwa_robustness_configs",
    "iiwa_robustness_points",
    "other_task",
    "passive_residual_samples",
    "robustness_points",
    "run_iiwa_baselines",
    "run_iiwa_comparison",
    "run_iiwa_payload",
    "run_iiwa_reuse",
    "run_iiwa_robustness",
    "run_iiwa_tracking",
    "run_pendubot_robustness",
    "run_pendubot_swingup",
    "run_policy_trial",
    "run_policy_trial_config",
    "run_robustness_point",
    "summarize_iiwa_robustness",
    "summarize_robustness",
]
