"""The residual GP of a tracking task: the scaling rule, and the GP file of one task reused in another.

:func:`residual_gp_for_task` builds the empty :class:`~fl_drake.learning.OnlineGaussianProcess` with input scales
from the task's ranges and an output scale from the nominal torques -- the rule :func:`build_tracking_diagram` uses,
public so that a user wiring the systems by hand gets the same GP.

Input scaling (the kernel sees ``x / input_scale``; every lengthscale is then ``lengthscale_factor``):

* ``q`` and ``q̇`` blocks: per joint, the range the task covers (``2A`` and ``2Amω0`` of the desired trajectory),
  floored at 10 % of the largest range of the same block so a joint at rest keeps a finite scale.
* acceleration block (``AccelerationScale.COMMON``, the default): one scale for all joints, the largest task
  acceleration range ``max_i 2A_i(m_iω0)²`` (9.87 rad/s² on the iiwa task). With the paper's input
  ``X = (q, q̇, q̈)`` and queries at ``(q, q̇, u)`` the data and the queries differ, before anything is learned, by
  ``q̈ − u = −M⁻¹(ΔM u + Δn)``, a gap that ``M⁻¹`` spreads over all joints and that does not shrink with a joint's own
  range: measured on the iiwa task, RMS (1.2, 2.8, 3.7, 2.5, 11.7, 8.0, 8.3) rad/s², 8.3 on the resting joint 7.
  Per-joint scales (``PER_JOINT``: 0.99 rad/s² for joint 7) put that gap ≈ 9 lengthscales away, the kernel between
  data and queries is ≈ e⁻³⁸, and learning never starts (nominal/learned 1.0 on every joint); the common scale
  brings it within ≈ 1.2 lengthscales, and learns to the oracle.

Targets are scaled per joint by ``max(mismatch, 0.05)`` times the RMS nominal torque along the desired trajectory
(floor 0.1 N·m), a prior size of the missing torque that needs no knowledge of the true model.

**Reuse.** :func:`residual_gp_metadata` describes what a GP was learned for (robot, joint names, input layout,
period, dimensions); it is stored in the GP file (``OnlineGaussianProcess.save(path, metadata=...)``), and
:func:`load_residual_gp` refuses a file whose description differs from the run's (:class:`GPFileError`) before the
run starts.
"""

from __future__ import annotations

import math
from os import PathLike

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex, MultibodyForces_
from pydrake.systems.framework import Context

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, AccelerationScale
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.learning import GPConfig, GPFileError, OnlineGaussianProcess, SquaredExponentialKernel

__all__ = ["load_residual_gp", "residual_gp_for_task", "residual_gp_metadata"]

def task_input_scale(trajectory: SinusoidalTrajectoryConfig, scale: AccelerationScale) -> np.ndarray:
    """``(3n,)`` GP input scales of a task: q, q̇ per joint (floored), the acceleration block common or per joint.

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig
        The desired motion.
    scale : AccelerationScale
        One common acceleration scale or per-joint scales.
    """
    blocks = [np.maximum(r, 0.1 * max(float(r.max()), 1e-6)) for r in trajectory.ranges()]
    if scale == AccelerationScale.COMMON:
        blocks[2] = np.full(trajectory.num_joints, blocks[2].max())
    return np.concatenate(blocks)


def residual_gp_for_task(
    trajectory: SinusoidalTrajectoryConfig,
    nominal_plant: MultibodyPlant,
    nominal_context: Context,
    mismatch: float,
    learning: ResidualLearningConfig | None = None,
) -> OnlineGaussianProcess:
    """An empty GP for the torque residual of a tracking task, with the library's scaling rule (module docstring).

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig
        The desired motion (n joints).
    nominal_plant : MultibodyPlant
        The controller's (finalized) nominal model, n positions.
    nominal_context : Context
        Its context with the nominal parameters (not modified: a clone is used).
    mismatch : float
        Expected relative parameter error, in [0, 1): sizes the output scale.
    learning : ResidualLearningConfig, optional
        Kernel, scaling and dataset settings; its ``gp`` must be set (a resolved config), default ``GPConfig()``.
        Explicit ``input_scale`` / ``output_scale`` replace the task's.

    Returns
    -------
    OnlineGaussianProcess
        Input dimension 3n, output dimension n, empty dataset.
    """
    o = "residual_gp_for_task"
    learning = ResidualLearningConfig() if learning is None else v.instance(o, "learning", learning,
                                                                            ResidualLearningConfig)
    v.instance(o, "trajectory", trajectory, SinusoidalTrajectoryConfig)
    mismatch = v.real(o, "mismatch", mismatch, 0.0, 1.0, high_open=True)
    n = trajectory.num_joints
    if nominal_plant.num_positions() != n:
        raise v.fail(o, "trajectory", f"{nominal_plant.num_positions()} joints (the plant's positions)",
                     f"{n} joints")
    if learning.input_scale is not None:
        input_scale = np.asarray(learning.input_scale)
        if input_scale.size != 3 * n:
            raise v.fail(o, "learning.input_scale", f"{3 * n} values", learning.input_scale)
    else:
        input_scale = task_input_scale(trajectory, learning.acceleration_scale)
    if learning.output_scale is not None:
        output_scale = v.broadcast(o, "learning.output_scale", learning.output_scale, n)
    else:
        output_scale = np.maximum(max(mismatch, 0.05) * _rms_nominal_torque(trajectory, nominal_plant,
                                                                            nominal_context), 0.1)
    kernel = SquaredExponentialKernel((learning.lengthscale_factor,) * (3 * n), learning.signal_variance)
    gp_config = GPConfig() if learning.gp is None else learning.gp
    return OnlineGaussianProcess(3 * n, n, kernel, gp_config, input_scale=input_scale, output_scale=output_scale)


def _rms_nominal_torque(trajectory: SinusoidalTrajectoryConfig, plant: MultibodyPlant, context: Context
                        ) -> np.ndarray:
    """``(n,)`` RMS nominal inverse-dynamics torque over one period of the desired trajectory [N·m]."""
    times = np.linspace(0.0, trajectory.base_period_s, 400, endpoint=False)
    qd, vd, ad = trajectory.evaluate(times)
    ctx = context.Clone()
    forces = MultibodyForces_[float](plant)
    torques = np.empty((times.size, trajectory.num_joints))
    for i in range(times.size):
        plant.SetPositionsAndVelocities(ctx, np.concatenate((qd[i], vd[i])))
        plant.CalcForceElementsContribution(ctx, forces)
        torques[i] = plant.CalcInverseDynamics(ctx, ad[i], forces)
    return np.sqrt(np.mean(torques**2, axis=0))


def residual_gp_metadata(robot: str, plant: MultibodyPlant, acceleration_input: AccelerationInput,
                         period_s: float) -> dict:
    """What a torque-residual GP was learned for: stored in its file, checked when it is loaded.

    Parameters
    ----------
    robot : str
        Name of the robot model (e.g. ``"iiwa7"``).
    plant : MultibodyPlant
        The (nominal) plant; its joint names are recorded.
    acceleration_input : AccelerationInput
        Acceleration block of the GP input (``"commanded"``: u, ``"measured"``: q̈).
    period_s : float
        Control period Tc [s].

    Returns
    -------
    dict
        ``{"kind", "robot", "joints", "inputs", "input_dim", "output_dim", "period_s"}`` (JSON-ready).
    """
    n = plant.num_positions()
    joints = [plant.get_joint(JointIndex(i)).name() for i in range(plant.num_joints())
              if plant.get_joint(JointIndex(i)).num_positions() > 0]
    acceleration = "u" if acceleration_input == AccelerationInput.COMMANDED else "qddot"
    return {"kind": "torque_residual", "robot": str(robot), "joints": joints,
            "inputs": ["q"] * n + ["qdot"] * n + [acceleration] * n, "input_dim": 3 * n, "output_dim": n,
            "period_s": float(period_s)}


def load_residual_gp(path: str | PathLike, expected: dict) -> OnlineGaussianProcess:
    """Load a GP file written for this kind of run, or refuse it with :class:`GPFileError` naming the difference.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by ``OnlineGaussianProcess.save(path, metadata=residual_gp_metadata(...))``.
    expected : dict
        :func:`residual_gp_metadata` of the run that loads it.

    Raises
    ------
    GPFileError
        Unreadable file, no metadata, another robot / joint set / input layout / period, or a GP whose dimensions
        differ from ``expected``.
    """
    metadata = OnlineGaussianProcess.read_metadata(path)
    for key in ("kind", "robot", "joints", "inputs", "input_dim", "output_dim"):
        if metadata.get(key) != expected[key]:
            raise GPFileError(f"{path}: a GP for {key} = {metadata.get(key)!r}, this run needs {expected[key]!r}")
    period = metadata.get("period_s")
    if not isinstance(period, int | float) or not math.isclose(period, expected["period_s"], rel_tol=1e-9):
        raise GPFileError(f"{path}: a GP for period_s = {period!r}, this run needs {expected['period_s']!r}")
    gp = OnlineGaussianProcess.load(path)
    if (gp.input_dim, gp.output_dim) != (expected["input_dim"], expected["output_dim"]):
        raise GPFileError(f"{path}: a GP of dimensions {(gp.input_dim, gp.output_dim)}, this run needs "
                          f"{(expected['input_dim'], expected['output_dim'])}")
    return gp
