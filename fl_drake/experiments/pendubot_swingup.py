"""The Pendubot swing-up experiment, one import away: the names of its rooms.

The experiment lives in modules by concern:

* :mod:`~fl_drake.experiments.pendubot_settings` -- :class:`TrialSettings`, :class:`SuccessCriteria`: what every
  trial needs, held by the loop's config, the policy and each trial;
* :mod:`~fl_drake.experiments.pendubot_config` -- :class:`PendubotSwingUpConfig` (a :class:`TrialSettings` plus the
  scenario and the groups of :mod:`~fl_drake.experiments.pendubot_stages`: :class:`ReplanningConfig`,
  :class:`TrialLengthConfig`, :class:`OfflineLearningConfig`, :class:`TrialDataConfig`);
* :mod:`~fl_drake.experiments.pendubot_results` -- :class:`TrialRecord`, :class:`IterationResult`,
  :class:`SwingUpResult` and the success metrics (:func:`evaluate_trial`);
* :mod:`~fl_drake.experiments.pendubot_samples` -- the offline residual samples and the GPs of the loop;
* :mod:`~fl_drake.experiments.pendubot_trial` -- one simulated trial;
* :mod:`~fl_drake.experiments.pendubot_learning` -- the learning loop :func:`run_pendubot_swingup` (and
  :func:`run_acrobot_swingup`, the same loop with the elbow actuated);
* :mod:`~fl_drake.experiments.acrobot_config` -- :class:`AcrobotSwingUpConfig` (the acrobot's fixed actuated joint
  and defaults);
* :mod:`~fl_drake.experiments.pendubot_policy` -- :class:`SwingUpPolicy` and :func:`run_policy_trial`;
* :mod:`~fl_drake.experiments.pendubot_robustness` -- the robustness grids of the DFKI benchmark.
"""

from fl_drake.experiments.acrobot_config import AcrobotSwingUpConfig
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import (
    IterationProgress,
    nominal_parameters,
    run_acrobot_swingup,
    run_pendubot_swingup,
)
from fl_drake.experiments.pendubot_policy import (
    PolicyTrialConfig,
    PolicyTrialRecord,
    SwingUpPolicy,
    run_policy_trial,
    run_policy_trial_config,
)
from fl_drake.experiments.pendubot_results import (
    IterationResult,
    SwingUpResult,
    TrialOutcome,
    TrialRecord,
    evaluate_trial,
)
from fl_drake.experiments.pendubot_samples import actuated_residual_samples, passive_residual_samples
from fl_drake.experiments.pendubot_settings import SuccessCriteria, TrialSettings
from fl_drake.experiments.pendubot_stages import (
    OfflineLearningConfig,
    ReplanningConfig,
    TrialDataConfig,
    TrialLengthConfig,
)

__all__ = [
    "AcrobotSwingUpConfig",
    "IterationProgress",
    "IterationResult",
    "OfflineLearningConfig",
    "PendubotSwingUpConfig",
    "PolicyTrialConfig",
    "PolicyTrialRecord",
    "ReplanningConfig",
    "SuccessCriteria",
    "SwingUpPolicy",
    "SwingUpResult",
    "TrialDataConfig",
    "TrialLengthConfig",
    "TrialOutcome",
    "TrialRecord",
    "TrialSettings",
    "actuated_residual_samples",
    "evaluate_trial",
    "nominal_parameters",
    "passive_residual_samples",
    "run_acrobot_swingup",
    "run_pendubot_swingup",
    "run_policy_trial",
    "run_policy_trial_config",
]
