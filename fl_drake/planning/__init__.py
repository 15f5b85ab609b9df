"""Swing-up planning: closed-form Pendubot / acrobot dynamics with learned residuals, Hermite–Simpson collocation
(fast, or Drake's ``DirectCollocation`` as a cross-check), Drake's TVLQR."""

from fl_drake.planning.collocation_base import CollocationProgram
from fl_drake.planning.config import SwingUpConfig
from fl_drake.planning.drake_transcription import DrakeCollocationTranscription
from fl_drake.planning.gradient_check import GradientCheck, check_planner_gradients
from fl_drake.planning.plan import PlanningAttempt, SwingUpPlan
from fl_drake.planning.residual_dynamics import (
    ACROBOT,
    PENDUBOT,
    PendubotDynamics,
    PendubotResidualDynamics_,
    actuated_joint_of_plant,
    pendubot_parameters_from_plant,
)
from fl_drake.planning.stabilization import (
    FeedbackConfig,
    FeedbackSchedule,
    swing_up_feedback,
)
from fl_drake.planning.swing_up import (
    PlanningError,
    SwingUpPlanner,
    sampled_plan_torque,
)
from fl_drake.planning.swingup_library import (
    GROWTH_SEED,
    LIBRARY_PLAN_DEFAULTS,
    SwingUpLibrary,
    SwingUpLibraryConfig,
    cover_states,
    library_start_states,
)
from fl_drake.planning.transcription import HermiteSimpsonTranscription

__all__ = [
    "GROWTH_SEED",
    "LIBRARY_PLAN_DEFAULTS",
    "SwingUpLibrary",
    "SwingUpLibraryConfig",
    "cover_states",
    "library_start_states",
    "ACROBOT",
    "CollocationProgram",
    "DrakeCollocationTranscription",
    "FeedbackConfig",
    "FeedbackSchedule",
    "GradientCheck",
    "HermiteSimpsonTranscription",
    "PENDUBOT",
    "PendubotDynamics",
    "PendubotResidualDynamics_",
    "PlanningAttempt",
    "PlanningError",
    "SwingUpConfig",
    "SwingUpPlan",
    "SwingUpPlanner",
    "actuated_joint_of_plant",
    "check_planner_gradients",
    "pendubot_parameters_from_plant",
    "sampled_plan_torque",
    "swing_up_feedback",
]
