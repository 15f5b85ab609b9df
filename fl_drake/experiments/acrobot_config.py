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

from dataclasses import dataclass, field, replace
from typing import ClassVar

from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_stages import OfflineLearningConfig, ReplanningConfig
from fl_drake.models import PendubotParameters

__all__ = ["ACROBOT_HORIZONS_S", "ACROBOT_VELOCITY_BOUND", "AcrobotSwingUpConfig", "acrobot_offline_learning",
           "acrobot_planning"]

ACROBOT_VELOCITY_BOUND = 9.0
"""The acrobot plan's joint-speed bound [rad/s] (the Pendubot's planner: 12)."""
ACROBOT_HORIZONS_S = (2.5,)
"""The acrobot's shorter horizon tried first [s] (the Pendubot's: 4)."""


def acrobot_offline_learning() -> OfflineLearningConfig:
    """The acrobot's offline stage: the Pendubot's (ε_u as a plain GP, the trial data and the nominal refit) with
    ``passive_basis=False`` (the basis ``"pendubot_passive"`` assumes the elbow passive)."""
    return OfflineLearningConfig(passive_basis=False)


def acrobot_planning() -> ReplanningConfig:
    """The acrobot's re-planning: the Pendubot's (:class:`~fl_drake.experiments.ReplanningConfig`: the leaderboard
    cost seeded by the effort cost, T in [1, 8] s, 6 cold starts) with |q̇| <= :data:`ACROBOT_VELOCITY_BOUND` and the
    horizons :data:`ACROBOT_HORIZONS_S`.

    With the Pendubot's 12 rad/s and 4-s horizon the acrobot's plans are slow pumping swing-ups at the horizon
    (T = 4.0 s, v2 0.544 on the exact DFKI C.0 model, velocity cost 138 and energy 9.7 the largest terms). Measured
    on the exact model (one trial, seed 0; ``run_acrobot_swingup(AcrobotSwingUpConfig(mismatch=0, max_iterations=1,
    planning=...))``): v2 0.544 with 12 rad/s, 0.642 with 8, 0.621 with 9, 0.655 with 10, 0.660 with 9 and a 2.5-s
    horizon (T = 2.0 s); with a 3.5-s horizon and 12 rad/s 0.611. At 30 % mismatch (seeds 0, 1): 9 rad/s and 2.5 s
    learned in 2 trials both (0.657, 0.621), 10 rad/s and 4 s in 3 and 2 (0.655, 0.617).
    """
    base = ReplanningConfig()
    return replace(base, planner=replace(base.planner, velocity_bound=ACROBOT_VELOCITY_BOUND),
                   horizons_s=ACROBOT_HORIZONS_S)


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
      (ValueError), its features are the Pendubot's passive (elbow) row;
    * ``planning`` = :func:`acrobot_planning`: joint speeds within 9 rad/s and a 2.5-s horizon first (the
      Pendubot's 12 rad/s and 4 s give the acrobot slow pumping plans).

    Measured with the defaults (30 % mismatch, seeds 0–9, ``run_acrobot_swingup(AcrobotSwingUpConfig(seed=s))``,
    ideal encoder): learned on 10/10 seeds, in 2 trials on 9 (seed 7: 3; its second trial scored 0.669 but missed
    the loop's goal tolerance at T); v2 score of the successful trial 0.657, 0.621, 0.681, 0.592, 0.592, 0.657,
    0.629, 0.620, 0.676, 0.656 (median 0.643, min 0.592; the best published acrobot v2 entry, TVLQR with the exact
    model, 0.504); 22–52 s of wall time per seed.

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
    planning : ReplanningConfig
        The plan of each trial on the acrobot's model, the torque bound on the elbow (:func:`acrobot_planning`).
    trial_length : TrialLengthConfig
        How long each trial runs (at least the benchmark's 10-s window).
    offline : OfflineLearningConfig
        ε_u (the shoulder's acceleration error [rad/s²], a plain GP) and the trial data, with the nominal refit on
        the elbow row (:func:`acrobot_offline_learning`).
    """

    ACTUATED_JOINT: ClassVar[int] = 1
    """The actuated joint of this robot (1 = the elbow: the acrobot)."""
    ROBOT: ClassVar[str] = "acrobot"
    """The robot's name (progress lines, CLI)."""

    planning: ReplanningConfig = field(default_factory=acrobot_planning)
    offline: OfflineLearningConfig = field(default_factory=acrobot_offline_learning)

    @classmethod
    def default_true_parameters(cls) -> PendubotParameters:
        """The simulated acrobot when neither ``true_parameters`` nor ``nominal_parameters`` is stated: the DFKI
        C.0 geometry, 6 N·m on the elbow (:meth:`~fl_drake.models.PendubotParameters.dfki_c0`)."""
        return PendubotParameters.dfki_c0()
