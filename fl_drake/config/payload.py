"""A payload picked up mid-run: mass, centre of mass and inertia attached to the *true* robot at a given time.

The controller is not told (its nominal model stays as designed); the oracle learns of it at that instant. A run
(:func:`fl_drake.experiments.run_iiwa_tracking`) advances the simulator to ``attach_at_s``, adds the payload's
spatial inertia to the body that carries ``frame`` in the true plant's context
(:meth:`fl_drake.diagrams.TrackingDiagram.attach_payload`, i.e. :meth:`Payload.attach`), and continues.

On the iiwa the flange ``iiwa_link_ee`` is a massless body welded to ``iiwa_link_7``: giving it the payload's
spatial inertia is the same rigid body as adding the payload to link 7's inertia (the mass matrix is that of the
composite).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fl_drake import _validation as v

__all__ = ["Payload"]


@dataclass(frozen=True)
class Payload:
    """A rigid payload rigidly attached to the robot's flange at ``attach_at_s``.

    Default: a 2-kg point mass 5 cm beyond the iiwa's flange along its z axis, attached at t = 10 s.

    Parameters
    ----------
    mass_kg : float
        Mass [kg], > 0.
    com_m : tuple[float, float, float]
        Centre of mass in ``frame`` [m] (the iiwa's flange frame ``iiwa_link_ee``: z along the tool axis).
    inertia : tuple[float, ...] or None
        Rotational inertia about the payload's centre of mass, expressed in ``frame``, as
        ``(Ixx, Iyy, Izz, Ixy, Ixz, Iyz)`` [kg·m²] (a physically valid inertia); None = a point mass.
    attach_at_s : float
        Time of attachment [s], >= 0.
    frame : str
        Name of the frame the payload is attached to; its body receives the payload's spatial inertia.
    """

    mass_kg: float = 2.0
    com_m: tuple[float, float, float] = (0.0, 0.0, 0.05)
    inertia: tuple[float, float, float, float, float, float] | None = None
    attach_at_s: float = 10.0
    frame: str = "iiwa_link_ee"

    def __post_init__(self) -> None:
        o = "Payload"
        object.__setattr__(self, "mass_kg", v.positive(o, "mass_kg", self.mass_kg, unit="kg"))
        object.__setattr__(self, "com_m", v.real_tuple(o, "com_m", self.com_m, size=3))
        if self.inertia is not None:
            inertia = v.real_tuple(o, "inertia", self.inertia, size=6)
            if not _physically_valid(inertia):
                raise v.fail(o, "inertia", "a physically valid (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) [kg·m²] or None",
                             self.inertia)
            object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "attach_at_s", v.positive(o, "attach_at_s", self.attach_at_s, allow_zero=True,
                                                           unit="s"))
        if not isinstance(self.frame, str) or not self.frame:
            raise v.fail(o, "frame", "a non-empty frame name", self.frame)

    def inertia_matrix(self) -> np.ndarray:
        """``(3, 3)`` rotational inertia about the payload's centre of mass, in ``frame`` [kg·m²] (zeros: point)."""
        if self.inertia is None:
            return np.zeros((3, 3))
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def spatial_inertia(self, plant: object) -> tuple[object, object]:
        """``(body, M_PBo_B)``: the body carrying ``frame`` and the payload's spatial inertia about its origin.

        Parameters
        ----------
        plant : pydrake.multibody.plant.MultibodyPlant
            A finalized plant with a frame named ``frame``.

        Returns
        -------
        tuple
            The :class:`~pydrake.multibody.tree.RigidBody` and a
            :class:`~pydrake.multibody.tree.SpatialInertia` about the body origin, expressed in the body frame.
        """
        from pydrake.multibody.tree import RotationalInertia, SpatialInertia

        if not plant.HasFrameNamed(self.frame):
            raise v.fail("Payload", "frame", "a frame of the plant", self.frame)
        frame = plant.GetFrameByName(self.frame)
        X_BF = frame.GetFixedPoseInBodyFrame()
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia if self.inertia is not None else (0.0,) * 6
        M_PFo_F = SpatialInertia.MakeFromCentralInertia(self.mass_kg, np.asarray(self.com_m),
                                                        RotationalInertia(ixx, iyy, izz, ixy, ixz, iyz))
        M_PFo_B = M_PFo_F.ReExpress(X_BF.rotation())
        return frame.body(), M_PFo_B.Shift(-X_BF.translation())

    def attach(self, plant: object, context: object) -> None:
        """Add the payload to the body carrying ``frame`` in ``context`` (the body's parameters change in place).

        Parameters
        ----------
        plant : pydrake.multibody.plant.MultibodyPlant
            The plant (finalized).
        context : pydrake.systems.framework.Context
            A context of ``plant`` (modified).
        """
        body, payload = self.spatial_inertia(plant)
        inertia = body.CalcSpatialInertiaInBodyFrame(context)
        inertia += payload
        body.SetSpatialInertiaInBodyFrame(context, inertia)


def _physically_valid(inertia: tuple[float, ...]) -> bool:
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    eig = np.linalg.eigvalsh(matrix)
    tol = 1e-12 * max(1.0, float(np.abs(eig).max()))
    return bool(eig.min() >= -tol and eig[0] + eig[1] >= eig[2] - tol)
