"""Planar parameters of a Pendubot or acrobot plant (:func:`pendubot_parameters_from_plant`), internal module.

Public as :func:`fl_drake.planning.pendubot_parameters_from_plant` (re-exported by
:mod:`fl_drake.planning.residual_dynamics`).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from fl_drake.models import PendubotParameters

__all__ = ["actuated_joint_of_plant", "pendubot_parameters_from_plant"]


def pendubot_parameters_from_plant(
    plant: MultibodyPlant, context: Context, template: PendubotParameters | None = None
) -> PendubotParameters:
    """Read the planar Pendubot parameters that a (possibly perturbed) plant context holds.

    Mass, COM distance (``-p_com_z``) and central inertia about the joint axis (``I_yy``) of ``link1``/``link2``,
    joint damping, link length l1 (elbow frame on link 1), gravity and the effort limit of the plant's one actuator
    (the shoulder's for a Pendubot, the elbow's for an acrobot) come from the plant and ``context``; l2 (kinematic
    only) comes from ``template``.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized plant holding exactly one Pendubot (or acrobot) of :func:`fl_drake.models.add_pendubot`.
    context : Context
        A context of ``plant`` (e.g. one changed by :func:`fl_drake.perturbation.perturb_inertial_parameters`).
    template : PendubotParameters, optional
        Supplies ``l2``; defaults to ``PendubotParameters()``.

    Returns
    -------
    PendubotParameters
        The parameters the closed-form model needs.

    Raises
    ------
    ValueError
        If the plant is not a Pendubot (no bodies ``link1``/``link2`` or joints ``shoulder``/``elbow``).
    """
    for name in ("link1", "link2"):
        if not plant.HasBodyNamed(name):
            raise ValueError(f"plant: expected a Pendubot with a body {name!r}, received a plant without it")
    for name in ("shoulder", "elbow"):
        if not plant.HasJointNamed(name):
            raise ValueError(f"plant: expected a Pendubot with a joint {name!r}, received a plant without it")
    base = PendubotParameters() if template is None else template
    values = {}
    for i, name in ((1, "link1"), (2, "link2")):
        inertia = plant.GetBodyByName(name).CalcSpatialInertiaInBodyFrame(context)
        mass = float(inertia.get_mass())
        com = np.asarray(inertia.get_com())
        about_origin = inertia.CalcRotationalInertia().CopyToFullMatrix3()
        central = about_origin - mass * (np.dot(com, com) * np.eye(3) - np.outer(com, com))
        values[f"m{i}"] = mass
        values[f"lc{i}"] = float(-com[2])
        values[f"I{i}"] = float(central[1, 1])
    shoulder, elbow = plant.GetJointByName("shoulder"), plant.GetJointByName("elbow")
    values["b1"] = float(shoulder.GetDampingVector(context)[0])
    values["b2"] = float(elbow.GetDampingVector(context)[0])
    values["l1"] = float(-elbow.frame_on_parent().GetFixedPoseInBodyFrame().translation()[2])
    values["gravity"] = float(-plant.gravity_field().gravity_vector()[2])
    actuator = plant.get_joint_actuator(plant.GetJointActuatorIndices()[0])
    values["torque_limit"] = float(actuator.effort_limit())
    return PendubotParameters(l2=base.l2, **values)


def actuated_joint_of_plant(plant: MultibodyPlant) -> int:
    """Which joint of a Pendubot-layout plant carries the actuator: 0 = shoulder (Pendubot), 1 = elbow (acrobot).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized plant holding one double pendulum of :func:`fl_drake.models.add_pendubot` (joints ``shoulder``,
        ``elbow``) with exactly one actuator.

    Returns
    -------
    int
        The velocity index of the actuated joint (the ``actuated_joint`` of
        :class:`~fl_drake.planning.PendubotDynamics`).

    Raises
    ------
    ValueError
        If the plant does not have exactly one actuator, on the shoulder or on the elbow.
    """
    indices = plant.GetJointActuatorIndices()
    if len(indices) != 1:
        raise ValueError(f"plant: expected a double pendulum with exactly 1 actuator, received {len(indices)}")
    joint = plant.get_joint_actuator(indices[0]).joint().name()
    if joint not in ("shoulder", "elbow"):
        raise ValueError(f"plant: expected the actuator on the joint 'shoulder' or 'elbow', received {joint!r}")
    return 0 if joint == "shoulder" else 1
