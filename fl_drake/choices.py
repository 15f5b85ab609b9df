"""Every choice of fl_drake as an :class:`enum.StrEnum` (one place; configs, systems and the CLI read them here).

A member compares equal to its string value (``Controller.LEARNED == "learned"``), so configs accept plain strings:
:func:`fl_drake._validation.choice` turns a string into the member or raises ``ValueError`` naming the config, the
field, the expected values and the received one. The CLI's ``choices=`` come from :func:`values`.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = [
    "AccelerationInput",
    "AccelerationScale",
    "ControlMode",
    "Controller",
    "CoulombProfile",
    "Distribution",
    "FailureOrigin",
    "InputKind",
    "PendubotModel",
    "PlannerCost",
    "Robot",
    "RobustnessCondition",
    "RobustnessVariant",
    "SampleVelocity",
    "ScoreVersion",
    "Selection",
    "Solver",
    "StateSource",
    "Transcription",
    "values",
]


class Controller(StrEnum):
    """Controller of an iiwa tracking run.

    ``NOMINAL``: FL on the mismatched model (ε = 0); ``LEARNED``: FL + online GP ε (the paper); ``ORACLE``: FL on
    the true inertial model; ``PD``: PD with nominal gravity compensation; ``ADAPTIVE``: Slotine–Li adaptive
    computed torque; ``DRAKE_IDC``: Drake's C++ ``InverseDynamicsController`` on the nominal model.
    """

    NOMINAL = "nominal"
    LEARNED = "learned"
    ORACLE = "oracle"
    PD = "pd"
    ADAPTIVE = "adaptive"
    DRAKE_IDC = "drake_idc"


class ControlMode(StrEnum):
    """Control law of :class:`~fl_drake.controller.FeedbackLinearizationLaw`."""

    COMPUTED_TORQUE = "computed_torque"
    PD = "pd"


class AccelerationInput(StrEnum):
    """Acceleration block of a residual GP's training input: the finite-difference q̈ (the paper) or the command u."""

    MEASURED = "measured"
    COMMANDED = "commanded"


class StateSource(StrEnum):
    """(q, q̇) of a training input: the estimate the controller applied at that step, or the a-posteriori sample."""

    APPLIED = "applied"
    SAMPLE = "sample"


class AccelerationScale(StrEnum):
    """Input scale of the acceleration block: one common scale (the task's largest range) or per joint."""

    COMMON = "common"
    PER_JOINT = "per_joint"


class Distribution(StrEnum):
    """How nominal-model parameter errors are drawn: exactly ±e (``SIGNS``) or uniform in [−e, e]."""

    SIGNS = "signs"
    UNIFORM = "uniform"


class SampleVelocity(StrEnum):
    """Velocity of an a-posteriori sample: centred estimate, or the backward (semi-implicit Euler) velocity."""

    CENTRAL = "central"
    BACKWARD = "backward"


class Selection(StrEnum):
    """GP dataset admission: every kept sample (FIFO window) or only where the predictive std is large."""

    FIFO = "fifo"
    VARIANCE = "variance"


class InputKind(StrEnum):
    """Decision input of the swing-up planner: the shoulder torque or the actuated acceleration q̈_a."""

    TORQUE = "torque"
    ACCELERATION = "acceleration"


class Solver(StrEnum):
    """Nonlinear solver of the swing-up planner (SNOPT = SQP, the paper's)."""

    SNOPT = "snopt"
    IPOPT = "ipopt"


class Transcription(StrEnum):
    """Transcription of the swing-up planner's collocation program (see :class:`~fl_drake.planning.SwingUpConfig`).

    ``FAST``: Hermite–Simpson with vectorised analytic Jacobians (the default); ``DRAKE``: Drake's
    ``DirectCollocation`` of the same problem, the cross-check.
    """

    FAST = "fast"
    DRAKE = "drake"


class PlannerCost(StrEnum):
    """Running cost of the swing-up plan (see :class:`~fl_drake.planning.SwingUpConfig`)."""

    MIN_TIME = "min_time"
    EFFORT = "effort"
    ENERGY = "energy"
    LEADERBOARD = "leaderboard"


class ScoreVersion(StrEnum):
    """Version of the RealAIGym / DFKI pendubot leaderboard score."""

    V1 = "v1"
    V2 = "v2"


class CoulombProfile(StrEnum):
    """Smooth sign function s of Coulomb friction ``f_c s(q̇ / v_s)``.

    ``TANH``: tanh (reaches ``f_c``); ``ARCTAN``: arctan, DFKI's law (reaches ``π/2 · f_c``).
    """

    TANH = "tanh"
    ARCTAN = "arctan"


class FailureOrigin(StrEnum):
    """Where a sweep point failed.

    ``RUNNER``: the runner raised, or its result could not be converted to JSON (recorded as finished; resume
    retries it only with ``retry_failed=True``). ``EXECUTOR``: the point never reported back -- its worker died
    (``BrokenProcessPool``, Dask ``KilledWorker``), the task was cancelled, or the runner could not be imported in
    the worker (not finished: resume always recomputes it).
    """

    RUNNER = "runner"
    EXECUTOR = "executor"


class PendubotModel(StrEnum):
    """A named true Pendubot: the PILCO-sized default (3.5 N·m) or the DFKI C.0 hardware model (6 N·m)
    (:meth:`fl_drake.models.PendubotParameters.named`)."""

    DEFAULT = "default"
    DFKI_C0 = "dfki_c0"


class RobustnessVariant(StrEnum):
    """How the learned Pendubot controller meets a perturbed robot: its policy with the online ε_a on, frozen, or the
    whole learning loop re-run on the perturbed robot; the policy's plan alone, or its any-start controller (the
    plan library)."""

    ONLINE = "online"
    FROZEN = "frozen"
    RELEARN = "relearn"
    ONLINE_ANY_START = "online_any_start"
    FROZEN_ANY_START = "frozen_any_start"


class RobustnessCondition(StrEnum):
    """The RealAIGym robustness v2 conditions, varied one at a time (in the benchmark's order)."""

    M1R1 = "m1r1"
    I1 = "I1"
    M2R2 = "m2r2"
    M2 = "m2"
    I2 = "I2"
    ROTOR_INERTIA = "rotor_inertia"
    DAMPING = "damping"
    COULOMB_FRICTION = "coulomb_friction"
    VELOCITY_NOISE = "velocity_noise"
    TORQUE_NOISE = "torque_noise"
    TORQUE_RESPONSE = "torque_response"
    DELAY = "delay"
    PULSES = "pulses"


class Robot(StrEnum):
    """The robots of the experiments and sweeps."""

    IIWA = "iiwa"
    PENDUBOT = "pendubot"


def values(enum: type[StrEnum]) -> tuple[str, ...]:
    """The string values of an enum, in declaration order (for argparse ``choices=`` and messages).

    Parameters
    ----------
    enum : type[enum.StrEnum]
        One of the enums of this module.
    """
    return tuple(member.value for member in enum)
