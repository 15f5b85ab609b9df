"""GP options of the learned FL controller and the rule that scales the residual GP to a task.

:class:`LearnerOptions` says how the residual is learned (dataset, hyperparameters, training-pair choices);
:func:`residual_gp_for_task` builds the empty :class:`~fl_drake.learning.OnlineGaussianProcess` with input scales from
the task's ranges and an output scale from the nominal torques -- the same rule :func:`build_tracking_diagram` uses,
public so that a user wiring the systems by hand gets the same GP.

Why one common scale for the acceleration block: with the paper's input ``X = (q, q̇, q̈)`` and queries at
``(q, q̇, u)`` the data and the queries differ, before anything is learned, by ``q̈ - u = -M⁻¹(ΔM u + Δn)``, a gap
that ``M⁻¹`` spreads over all joints (8 rad/s² RMS on the iiwa's resting joint 7); per-joint scales made it ≈ 9
lengthscales there and the GP never started learning (nominal/learned 1.0 on every joint), the common scale learns to
the oracle (nominal/learned 109-361 on joints 1-6, ideal encoder, 20 s; see :mod:`fl_drake.experiments.iiwa_tracking`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.systems.framework import Context

from fl_drake._validation import _check_choice, _positive, _positive_int
from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.systems.residual_targets import ACCELERATION_INPUTS, STATE_SOURCES
from fl_drake.systems.trajectory_source import SinusoidalTrajectoryConfig

__all__ = ["ACCELERATION_SCALES", "LearnerOptions", "residual_gp_for_task"]

ACCELERATION_SCALES = ("common", "per_joint")


@dataclass(frozen=True)
class LearnerOptions:
    """How the GP residual is learned (dataset, hyperparameters, training-pair choices).

    Input scaling (the kernel sees ``x / input_scale``; every lengthscale is then ``lengthscale_factor``):

    * ``q`` and ``q̇`` blocks: per joint, the range the task covers (``2A`` and ``2Amω0`` of the desired trajectory),
      floored at 10 % of the largest range of the same block so a joint at rest keeps a finite scale.
    * acceleration block (``acceleration_scale="common"``, the default): one scale for all joints, the largest task
      acceleration range ``max_i 2A_i(m_iω0)²``. With ``acceleration_input="measured"`` the data sit at the measured
      ``q̈`` and the queries at the command ``u``; while ε = 0 they differ by ``q̈ - u = -M⁻¹(ΔM u + Δn)``, which
      ``M⁻¹`` couples across joints and which does not shrink with a joint's own task range: measured on the iiwa
      task, ``|q̈ - u|`` RMS = (1.2, 2.8, 3.7, 2.5, 11.7, 8.0, 8.3) rad/s², 8.3 rad/s² on the resting joint 7. Per-joint
      scales (``"per_joint"``: ``2A(mω0)²`` with the 10 % floor, 0.99 rad/s² for joint 7) put that gap ≈ 9
      lengthscales away, the kernel between data and queries is ≈ e⁻³⁸, the prediction stays 0 and learning never
      starts (nominal/learned = 1.0 on every joint). The common scale (9.87 rad/s² on the iiwa task) brings the gap
      within ≈ 1.2 lengthscales (RMS) on every joint, so the first predictions are non-zero, ε closes the gap and the
      data move onto the queries. With the commanded ``u`` as input (no gap) the common scale also measured better
      than per-joint scales, clearly so with quantised encoders (see
      :mod:`fl_drake.experiments.iiwa_tracking`).

    Targets are scaled per joint by ``max(mismatch, 0.05)`` times the RMS nominal torque along the desired trajectory
    (floor 0.1 N·m), a prior size of the missing torque that needs no knowledge of the true model.

    Parameters
    ----------
    capacity : int
        Moving-window size of the GP dataset (>= 1).
    noise_variance : float
        GP noise variance in scaled output units² (>= 0).
    signal_variance : float
        GP signal variance in scaled output units² (> 0).
    lengthscale_factor : float
        Lengthscale of every input, in units of that input's scale (> 0).
    decimation : int
        Keep every ``decimation``-th training pair (>= 1).
    refactor_every : int
        Full GP refactorisation period in dataset updates (>= 1).
    acceleration_input : {"measured", "commanded"}
        Third block of the GP input: finite-difference q̈ (the paper) or the commanded u.
    acceleration_scale : {"common", "per_joint"}
        Input scale of the acceleration block: the largest task acceleration range for every joint, or each joint's
        own range (floored at 10 % of the largest; kept to reproduce the failure described above).
    state_source : {"applied", "sample"}
        (q, q̇) of the GP input: the controller's estimate of that step, or the estimator's a-posteriori sample.
    skip_saturated : bool
        Drop pairs of steps whose actuation was clipped.
    """

    capacity: int = 200
    noise_variance: float = 1e-4
    signal_variance: float = 1.0
    lengthscale_factor: float = 1.0
    decimation: int = 1
    refactor_every: int = 200
    acceleration_input: str = "measured"
    acceleration_scale: str = "common"
    state_source: str = "applied"
    skip_saturated: bool = True

    def __post_init__(self) -> None:
        for name in ("capacity", "decimation", "refactor_every"):
            object.__setattr__(self, name, _positive_int("LearnerOptions", name, getattr(self, name)))
        object.__setattr__(self, "noise_variance",
                           _positive("LearnerOptions", "noise_variance", self.noise_variance, allow_zero=True))
        for name in ("signal_variance", "lengthscale_factor"):
            object.__setattr__(self, name, _positive("LearnerOptions", name, getattr(self, name)))
        _check_choice("LearnerOptions", "acceleration_input", self.acceleration_input, ACCELERATION_INPUTS)
        _check_choice("LearnerOptions", "acceleration_scale", self.acceleration_scale, ACCELERATION_SCALES)
        _check_choice("LearnerOptions", "state_source", self.state_source, STATE_SOURCES)
        if not isinstance(self.skip_saturated, bool):
            raise ValueError(f"LearnerOptions.skip_saturated: expected a bool, received {self.skip_saturated!r}")


def residual_gp_for_task(
    trajectory: SinusoidalTrajectoryConfig,
    nominal_plant: MultibodyPlant,
    nominal_context: Context,
    mismatch: float,
    options: LearnerOptions | None = None,
) -> OnlineGaussianProcess:
    """An empty GP for the torque residual of a tracking task, with the library's scaling rule.

    Input scales (GP input ``(q, q̇, a)``, ``a`` = q̈ or u): ``q`` and ``q̇`` per joint by the task's range
    (``2A``, ``2Amω0`` of :meth:`SinusoidalTrajectoryConfig.ranges`), floored at 10 % of the block's largest range so
    a joint at rest keeps a finite scale; the acceleration block by one common scale, the largest acceleration range
    (``options.acceleration_scale = "common"``; ``"per_joint"`` scales it like the other blocks). Output scale per
    joint: ``max(mismatch, 0.05)`` times the RMS nominal inverse-dynamics torque along the desired trajectory
    (floor 0.1 N·m), a prior size of the missing torque that needs no knowledge of the true model. Every
    lengthscale is ``options.lengthscale_factor`` in these scaled units.

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig
        The desired motion (n joints).
    nominal_plant : MultibodyPlant
        The controller's (finalized) nominal model, n positions.
    nominal_context : Context
        Its context with the nominal parameters (not modified: a clone is used).
    mismatch : float
        Expected relative parameter error, sizes the output scale.
    options : LearnerOptions, optional
        Dataset size, noise, lengthscale factor, acceleration scaling; default ``LearnerOptions()``.

    Returns
    -------
    OnlineGaussianProcess
        Input dimension 3n, output dimension n, empty dataset.
    """
    opts = LearnerOptions() if options is None else options
    if not isinstance(opts, LearnerOptions):
        raise ValueError(f"options: expected a LearnerOptions or None, received {type(opts).__name__}")
    traj, nominal = trajectory, nominal_plant
    if nominal_plant.num_positions() != traj.num_joints:
        raise ValueError(f"trajectory: expected {nominal_plant.num_positions()} joints (the plant's positions), "
                         f"received {traj.num_joints}")
    n = traj.num_joints
    blocks = [np.maximum(r, 0.1 * max(float(r.max()), 1e-6)) for r in traj.ranges()]
    if opts.acceleration_scale == "common":
        blocks[2] = np.full(n, blocks[2].max())
    input_scale = np.concatenate(blocks)
    times = np.linspace(0.0, traj.base_period_s, 400, endpoint=False)
    qd, vd, ad = traj.evaluate(times)
    ctx = nominal_context.Clone()
    torques = np.empty((times.size, n))
    forces = MultibodyForces_[float](nominal)
    for i in range(times.size):
        nominal.SetPositionsAndVelocities(ctx, np.concatenate((qd[i], vd[i])))
        nominal.CalcForceElementsContribution(ctx, forces)
        torques[i] = nominal.CalcInverseDynamics(ctx, ad[i], forces)
    rms = np.sqrt(np.mean(torques**2, axis=0))
    output_scale = np.maximum(max(mismatch, 0.05) * rms, 0.1)
    kernel = SquaredExponentialKernel((opts.lengthscale_factor,) * (3 * n), opts.signal_variance)
    gp_config = GPConfig(capacity=opts.capacity, noise_variance=opts.noise_variance, decimation=opts.decimation,
                         refactor_every=opts.refactor_every)
    return OnlineGaussianProcess(3 * n, n, kernel, gp_config, input_scale=input_scale, output_scale=output_scale)
