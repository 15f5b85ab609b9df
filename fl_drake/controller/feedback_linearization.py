"""The outer-loop gains and the actuator helpers of the feedback-linearization laws (numpy only, no system).

:class:`FLGains` (``u = q̈_d + K_D (q̇_d − q̇) + K_P (q_d − q)``), the actuator permutation and effort limits of a
fully actuated plant, and the saturation helper shared by every controller that clips its torque. The law itself is
:class:`~fl_drake.controller.fl_law.FeedbackLinearizationLaw`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex

__all__ = ["FLGains", "actuation_permutation", "effort_limits", "saturate_into"]

def actuation_permutation(plant: MultibodyPlant) -> np.ndarray:
    """``(n, n)`` matrix P with ``actuation = P @ τ`` (τ in velocity order) for a one-actuator-per-joint plant.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized, fully actuated plant.

    Raises
    ------
    ValueError
        If the actuation matrix ``B`` (``τ = B @ actuation``) is not a permutation.
    """
    B = plant.MakeActuationMatrix()
    if not (np.all((B == 0.0) | (B == 1.0)) and np.all(B.sum(0) == 1.0) and np.all(B.sum(1) == 1.0)):
        raise ValueError("plant: expected an actuation matrix that is a permutation (one unit actuator per joint)")
    return np.asarray(B).T.copy()


def effort_limits(plant: MultibodyPlant) -> np.ndarray:
    """``(num_actuators,)`` effort limits in actuator order [N·m]; inf where the model gives none (<= 0 or inf)."""
    limits = np.array([plant.get_joint_actuator(JointActuatorIndex(i)).effort_limit()
                       for i in range(plant.num_actuators())])
    return np.where((limits > 0.0) & np.isfinite(limits), limits, np.inf)


def saturate_into(out: np.ndarray, actuation: np.ndarray, limit: np.ndarray, saturate: bool) -> None:
    """``out[:n]`` = ``actuation`` clipped at ``±limit`` if ``saturate``, ``out[n]`` = 1.0 if it clipped, else 0.0."""
    n = actuation.shape[0]
    if saturate and not (np.abs(actuation) <= limit).all():  # NaN counts as clipped, as np.clip
        np.clip(actuation, -limit, limit, out=out[:n])
        out[n] = 1.0
    else:
        out[:n] = actuation
        out[n] = 0.0


def _gain_tuple(name: str, value: object) -> float | tuple[float, ...]:
    if isinstance(value, bool):
        raise ValueError(f"FLGains.{name}: expected a positive float or a tuple of positive floats, received {value!r}")
    try:
        values = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"FLGains.{name}: expected a positive float or a tuple of positive floats, "
                         f"received {value!r}") from err
    if values.ndim > 1 or values.size == 0 or not np.all(np.isfinite(values)) or np.any(values <= 0.0):
        raise ValueError(f"FLGains.{name}: expected a positive float or a tuple of positive floats, received {value!r}")
    return float(values) if values.ndim == 0 else tuple(float(v) for v in values)


@dataclass(frozen=True)
class FLGains:
    """Diagonal PD gains of the outer loop ``u = q̈_d + K_D (q̇_d - q̇) + K_P (q_d - q)``.

    The iiwa defaults ``K_P = 100 1/s²`` and ``K_D = 20 1/s`` give every joint of the linearized loop a critically
    damped double pole at -10 rad/s (settling ≈ 0.5 s), slow against the 1 kHz control rate and fast against the
    0.25-0.5 Hz task sinusoids.

    Parameters
    ----------
    kp : float or tuple[float, ...]
        Position gain(s) [1/s²], > 0; a scalar applies to every joint.
    kd : float or tuple[float, ...]
        Velocity gain(s) [1/s], > 0; a scalar applies to every joint.
    """

    kp: float | tuple[float, ...] = 100.0
    kd: float | tuple[float, ...] = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", _gain_tuple("kp", self.kp))
        object.__setattr__(self, "kd", _gain_tuple("kd", self.kd))

    def as_arrays(self, num_joints: int) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(K_P, K_D)`` as ``(n,)`` arrays, broadcasting scalars.

        Parameters
        ----------
        num_joints : int
            n.

        Raises
        ------
        ValueError
            If a tuple gain does not have ``num_joints`` entries.
        """
        out = []
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if isinstance(value, tuple) and len(value) != num_joints:
                raise ValueError(f"FLGains.{name}: expected {num_joints} values (one per joint), received {len(value)}")
            out.append(np.broadcast_to(np.asarray(value, dtype=float), (num_joints,)).copy())
        return out[0], out[1]
