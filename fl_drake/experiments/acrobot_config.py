"""The acrobot's swing-up learning loop: :class:`AcrobotSwingUpConfig` (the Pendubot's loop, the elbow actuated).

The acrobot is the Pendubot's double pendulum with the torque on the *elbow* and the shoulder passive
(:func:`~fl_drake.models.add_pendubot` with ``actuated_joint=1``). Its loop is the Pendubot's one implementation
(:class:`~fl_drake.experiments.PendubotLearningSession`, :func:`~fl_drake.experiments.run_acrobot_swingup`), told
which joint is actuated by the config's class (:attr:`AcrobotSwingUpConfig.ACTUATED_JOINT`, handed to every
:class:`~fl_drake.experiments.SwingUpPolicy` and trial as ``actuated_joint``): the plants, the collocated PFL of
q̈_2, the online ε_a pairs (τ_2 and q̈_2), the offline samples X = (q, q̇, q̈_2), Y_u = q̈_1 − q̈_1^pred,
Y_a = τ_2 − M̄ q̈_2 − n̄, the planner's model, the nominal refit (the torque on the elbow row) and the leaderboard's
energy (ΔQ_2 τ_2) all follow it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_stages import OfflineLearningConfig
from fl_drake.models import PendubotParameters

__all__ = ["AcrobotSwingUpConfig", "acrobot_offline_learning"]


def acrobot_offline_learning() -> OfflineLearningConfig:
    """The acrobot's offline stage: the Pendubot's (ε_u as a plain GP, the trial data and the nominal refit) with
    ``passive_basis=False`` (the basis ``"pendubot_passive"`` assumes the elbow passive)."""
    return OfflineLearningConfig(passive_basis=False)


@dataclass(frozen=True, kw_only=True)
class AcrobotSwingUpConfig(PendubotSwingUpConfig):
    """Scenario and settings of :func:`~fl_drake.experiments.run_acrobot_swingup` (keyword arguments only).

    Every field and rule of :class:`~fl_drake.experiments.PendubotSwingUpConfig` (``mismatch``, ``seed``,
    ``max_iterations``, ``true_parameters``, ``nominal_parameters``, ``sensing``, ``planning``, ``offline``, ...,
    :meth:`resolved`, :meth:`paper`), with the acrobot's fixed actuated joint and defaults:

    * :attr:`actuated_joint` = :attr:`ACTUATED_JOINT` = 1: the elbow carries the torque, the shoulder is passive
      (every policy and trial the loop makes has ``actuated_joint=1``);
    * ``true_parameters`` None = :meth:`default_true_parameters`, the DFKI C.0 geometry
      (:meth:`~fl_drake.models.PendubotParameters.dfki_c0`) with its 6-N·m ``torque_limit`` on the elbow -- the
      RealAIGym acrobot board's robot. A :class:`~fl_drake.models.PendubotParameters` of either robot has the same
      fields; for the acrobot ``torque_limit`` is the elbow's;
    * ``offline`` = :func:`acrobot_offline_learning`: ``passive_basis=False``; ``passive_basis=True`` is refused
      (ValueError), its features are the Pendubot's passive (elbow) row.

    Parameters
    ----------
    mismatch, seed, max_iterations
        Relative error of the nominal inertial parameters in [0, 1); the seed of the perturbation, the planner's
        cold starts and the encoder noise (>= 0); trials at most (>= 1).
    true_parameters : PendubotParameters or None
        The simulated acrobot (``torque_limit`` on the elbow [N·m]); None = :meth:`default_true_parameters` (the
        ``nominal_parameters`` when only those are stated).
    nominal_parameters : PendubotParameters or None
        Your own nominal model (link lengths those of ``true_parameters``); None = the perturbation.
    period_s, sensing, estimator, actuated, criteria
        Control period [s], stated sensor, online estimator, ε_a (input (q, q̇, q̈_2 or u), output the elbow torque
        residual [N·m]) and success criteria of every trial (:class:`~fl_drake.experiments.TrialSettings`).
    disturbances, plant_time_step_s, distribution, learn, compare_without_residual, verbose
        As for :class:`~fl_drake.experiments.PendubotSwingUpConfig` (the rotor inertia, friction and torque
        disturbances act on the acrobot's joints the same way).
    planning, trial_length
        The plan of each trial on the acrobot's model (:class:`~fl_drake.experiments.ReplanningConfig`: the torque
        bound on the elbow) and the trial's length (:class:`~fl_drake.experiments.TrialLengthConfig`).
    offline : OfflineLearningConfig
        ε_u (the shoulder's acceleration error [rad/s²], a plain GP) and the trial data, with the nominal refit on
        the elbow row (:func:`acrobot_offline_learning`).
    """

    ACTUATED_JOINT: ClassVar[int] = 1
    """The actuated joint of this robot (1 = the elbow: the acrobot)."""
    ROBOT: ClassVar[str] = "acrobot"
    """The robot's name (progress lines, CLI)."""

    offline: OfflineLearningConfig = field(default_factory=acrobot_offline_learning)

    @classmethod
    def default_true_parameters(cls) -> PendubotParameters:
        """The simulated acrobot when neither ``true_parameters`` nor ``nominal_parameters`` is stated: the DFKI
        C.0 geometry, 6 N·m on the elbow (:meth:`~fl_drake.models.PendubotParameters.dfki_c0`)."""
        return PendubotParameters.dfki_c0()
