"""The collocated (actuated-row) dynamics of an underactuated nominal plant: M̄(q), n̄(q, q̇) (no LeafSystem).

Shared by the collocated PFL law (:class:`~fl_drake.controller.CollocatedPFLController`) and the ε_a pairing
(:class:`~fl_drake.residual.ActuatedResidualTarget`), so it lives here, below both. With q = (q_a, q_u) and the
nominal M̂, n̂ partitioned accordingly, M̄ = M̂_aa − M̂_au M̂_uu⁻¹ M̂_ua and n̄ = n̂_a − M̂_au M̂_uu⁻¹ n̂_u
(:func:`fl_drake.residual.formulas.collocated_terms`).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import Context

from fl_drake.residual.formulas import collocated_terms

__all__ = ["ReducedActuatedModel", "actuated_and_passive_indices"]


def actuated_and_passive_indices(plant: MultibodyPlant) -> tuple[np.ndarray, np.ndarray]:
    """Velocity indices of the actuated and passive joints, from the plant's actuation matrix.

    The Pendubot (shoulder actuated) gives ``([0], [1])``, the acrobot (elbow actuated,
    ``add_pendubot(..., actuated_joint=1)``) ``([1], [0])``: the PFL and the ε_a pairs follow whichever it is.

    Parameters
    ----------
    plant : MultibodyPlant
        A finalized plant.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        (actuated, passive) index arrays into v; lengths m and n − m.

    Raises
    ------
    ValueError
        If the plant has no actuator, no passive joint, or its actuated rows of B are not invertible.
    """
    if not plant.is_finalized():
        raise ValueError("plant: expected a finalized MultibodyPlant, received an unfinalized one")
    B = plant.MakeActuationMatrix()
    rows = np.flatnonzero(np.any(B != 0.0, axis=1))
    passive = np.flatnonzero(~np.any(B != 0.0, axis=1))
    if B.shape[1] == 0 or rows.size == 0:
        raise ValueError("plant: expected at least one actuated joint, received a plant without actuators")
    if passive.size == 0:
        raise ValueError(
            f"plant: expected an underactuated plant (at least one passive joint), received all {B.shape[0]} "
            "velocities actuated (use the fully actuated FL controller)"
        )
    if rows.size != B.shape[1] or abs(np.linalg.det(B[rows, :])) < 1e-12:
        raise ValueError(
            f"plant: expected one actuator per actuated joint (square invertible B_a), received B of shape {B.shape} "
            f"with {rows.size} actuated rows"
        )
    return rows, passive


class ReducedActuatedModel:
    """M̄(q) and n̄(q, q̇) of the collocated (actuated-row) dynamics of a nominal plant.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant, nq == nv, with m actuated and n − m > 0 passive joints.
    context : Context, optional
        Context with the nominal parameters; cloned (a performance cache overwritten at each call).

    Notes
    -----
    :meth:`terms` is a pure function of ``x`` (the parameters are fixed at construction) and remembers the terms of
    the last :data:`MEMO_SIZE` distinct states it computed (first in, first out): a controller tick asks for the
    same state two or three times (its output, then each update phase after the clock reaches the tick). The memo
    changes no result; it is per instance, outside any Context, and holds nothing a simulation could see
    (:meth:`clear_memo` empties it).
    """

    MEMO_SIZE = 8
    """States whose (M̄, n̄) are kept."""

    def __init__(self, plant: MultibodyPlant, context: Context | None = None) -> None:
        self.actuated, self.passive = actuated_and_passive_indices(plant)
        if plant.num_positions() != plant.num_velocities():
            raise ValueError(
                f"plant: expected nq == nv, received nq={plant.num_positions()}, nv={plant.num_velocities()}"
            )
        self._plant = plant
        self._context = plant.CreateDefaultContext() if context is None else context.Clone()
        self._forces = MultibodyForces(plant)
        B = plant.MakeActuationMatrix()
        self.num_velocities, self.num_actuators = plant.num_velocities(), B.shape[1]
        self.actuated_rows_of_B = B[self.actuated, :]
        self._memo: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def clear_memo(self) -> None:
        """Forget the remembered terms (results are unchanged either way)."""
        self._memo.clear()

    def terms(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M̄, n̄): shapes (m, m) [kg·m²] and (m,) [N·m], read-only arrays.

        Parameters
        ----------
        x : numpy.ndarray
            State (q, q̇), (2n,).
        """
        n = self.num_velocities
        x = np.asarray(x, dtype=float).ravel()
        if x.shape != (2 * n,):
            raise ValueError(f"x: expected shape ({2 * n},), received {x.shape}")
        key = x.tobytes()
        terms = self._memo.get(key)
        if terms is not None:
            return terms
        self._plant.SetPositionsAndVelocities(self._context, x)
        M = self._plant.CalcMassMatrix(self._context)
        self._plant.CalcForceElementsContribution(self._context, self._forces)
        bias = self._plant.CalcInverseDynamics(self._context, np.zeros(n), self._forces)
        terms = collocated_terms(M, bias, self.actuated, self.passive)
        for array in terms:
            array.setflags(write=False)
        if len(self._memo) >= self.MEMO_SIZE:
            del self._memo[next(iter(self._memo))]
        self._memo[key] = terms
        return terms
