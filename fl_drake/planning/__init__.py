"""Swing-up planning: AutoDiff Pendubot dynamics with a learned passive residual, DirectCollocation, TVLQR."""

from fl_drake.planning.residual_dynamics import (
    PendubotDynamics,
    PendubotResidualDynamics_,
    pendubot_parameters_from_plant,
)
from fl_drake.planning.stabilization import (
    FeedbackConfig,
    FeedbackSchedule,
    swing_up_feedback,
)
from fl_drake.planning.swing_up import (
    PlanningAttempt,
    PlanningError,
    SwingUpConfig,
    SwingUpPlan,
    SwingUpPlanner,
)

__all__ = [
    "FeedbackConfig",
    "FeedbackSchedule",
    "PendubotDynamics",
    "PendubotResidualDynamics_",
    "PlanningAttempt",
    "PlanningError",
    "SwingUpConfig",
    "SwingUpPlan",
    "SwingUpPlanner",
    "pendubot_parameters_from_plant",
    "swing_up_feedback",
]
