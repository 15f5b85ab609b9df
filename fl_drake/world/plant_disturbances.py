"""Changes to the *true* plant only: reflected rotor inertia and scaled inertial parameters.

The controller's nominal model is never touched by anything here; these functions take the true plant (or the
true Pendubot's parameters) alone.

Rotor inertia (DFKI ``Ir``, ``gr``): Drake's joint actuators carry a rotor inertia Ir and a gear ratio gr and add the
reflected inertia ``gr² Ir`` to the diagonal of M(q). :func:`add_rotor_actuators` (before ``Finalize``) gives every
passive one-dof joint -- the Pendubot elbow -- an actuator named ``<joint>_rotor`` whose input the wiring holds at 0
(:func:`fl_drake.diagrams.disturbances.add_actuation_disturbances` pads the command with zeros), so the joint gets
the inertia and no torque; :func:`apply_rotor_inertia` (after ``Finalize``) sets the plant's default rotor inertias so
that ``M = M_0 + diag(gr² Ir)`` in every context created afterwards. See :mod:`fl_drake.config.disturbances` for how
this differs from DFKI's own mass matrix.

Parameter scaling: :func:`scaled_pendubot_parameters` applies DFKI's ``m1r1, I1, m2r2, m2, I2`` factors and returns a
physical :class:`~fl_drake.models.PendubotParameters` with exactly those planar dynamics;
:func:`apply_body_scaling` scales ``<body>.mass``, ``<body>.com`` or ``<body>.inertia`` of any MultibodyPlant in a
context.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, RotationalInertia, SpatialInertia
from pydrake.systems.framework import Context

from fl_drake.config.disturbances import PENDUBOT_SCALING_NAMES, Disturbances, ParameterScaling
from fl_drake.models import PendubotParameters

__all__ = [
    "ROTOR_ACTUATOR_SUFFIX",
    "add_rotor_actuators",
    "apply_body_scaling",
    "apply_rotor_inertia",
    "scaled_pendubot_parameters",
]

ROTOR_ACTUATOR_SUFFIX = "_rotor"
"""Name suffix of the zero-input actuators :func:`add_rotor_actuators` gives to passive joints."""

_RELATIVE_TOLERANCE = 1e-9


def _check_disturbances(value: object) -> Disturbances:
    if not isinstance(value, Disturbances):
        raise ValueError(f"disturbances: expected a Disturbances, received {value!r}")
    return value


def _one_dof_joints(plant: MultibodyPlant) -> list:
    return [plant.get_joint(j) for j in plant.GetJointIndices() if plant.get_joint(j).num_velocities() == 1]


def add_rotor_actuators(plant: MultibodyPlant, disturbances: Disturbances) -> tuple[JointActuatorIndex, ...]:
    """Give every passive one-dof joint an actuator ``<joint>_rotor`` if ``disturbances`` has a rotor inertia.

    Call it on the true plant after the model is added and before ``Finalize`` (the new actuators come after the
    model's own, so the actuation vector is ``(model actuators, rotor-only actuators)``). With all rotor inertias 0
    nothing is added.

    Parameters
    ----------
    plant : MultibodyPlant
        The true plant, not finalized.
    disturbances : Disturbances
        Only ``rotor_inertia`` is read.

    Returns
    -------
    tuple of JointActuatorIndex
        The added actuators (empty if none).
    """
    disturbances = _check_disturbances(disturbances)
    if not isinstance(plant, MultibodyPlant) or plant.is_finalized():
        raise ValueError(f"plant: expected a MultibodyPlant that is not finalized, received {plant!r}")
    if not np.any(np.asarray(disturbances.rotor_inertia) != 0.0):
        return ()
    actuated = {plant.get_joint_actuator(a).joint().index() for a in plant.GetJointActuatorIndices()}
    added = []
    for joint in _one_dof_joints(plant):
        if joint.index() not in actuated:
            added.append(plant.AddJointActuator(joint.name() + ROTOR_ACTUATOR_SUFFIX, joint).index())
    return tuple(added)


def apply_rotor_inertia(plant: MultibodyPlant, disturbances: Disturbances) -> np.ndarray:
    """Add the reflected inertia ``gr² Ir`` of ``disturbances`` to every one-dof joint of the finalized true plant.

    Sets the actuators' *default* rotor inertia and gear ratio (contexts created afterwards carry them): the joint
    of velocity index i gets gear ratio ``gr_i`` and rotor inertia ``Ir_i + R0_i / gr_i²``, where R0_i is the
    reflected inertia its actuator already had, so ``M = M_before + diag(gr² Ir)``.

    Parameters
    ----------
    plant : MultibodyPlant
        The true plant, finalized, with an actuator on every joint whose Ir is not 0 (see
        :func:`add_rotor_actuators`).
    disturbances : Disturbances
        ``rotor_inertia`` and ``gear_ratio``, scalars or one value per velocity.

    Returns
    -------
    numpy.ndarray
        ``(nv,)`` reflected inertia added per velocity [kg·m²].
    """
    disturbances = _check_disturbances(disturbances)
    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ValueError(f"plant: expected a finalized MultibodyPlant, received {plant!r}")
    nv = plant.num_velocities()
    rotor = disturbances.per_joint("rotor_inertia", nv)
    gear = disturbances.per_joint("gear_ratio", nv)
    added = np.zeros(nv)
    if not np.any(rotor != 0.0):
        return added
    by_joint = {plant.get_joint_actuator(a).joint().index(): plant.get_joint_actuator(a)
                for a in plant.GetJointActuatorIndices()}
    for joint in _one_dof_joints(plant):
        i = joint.velocity_start()
        if rotor[i] == 0.0:
            continue
        actuator = by_joint.get(joint.index())
        if actuator is None:
            raise ValueError(f"plant: expected an actuator on joint {joint.name()!r} (velocity {i}) to carry its rotor "
                             f"inertia, received none (call add_rotor_actuators before Finalize)")
        before = actuator.default_reflected_inertia()
        actuator.set_default_gear_ratio(float(gear[i]))
        actuator.set_default_rotor_inertia(float(rotor[i] + before / gear[i] ** 2))
        added[i] = gear[i] ** 2 * rotor[i]
    return added


def scaled_pendubot_parameters(params: PendubotParameters, scaling: Mapping[str, float]) -> PendubotParameters:
    """A physical Pendubot whose planar dynamics are those of ``params`` with DFKI's parameters scaled.

    With DFKI's parameters (m, r = joint-to-COM distance, I = inertia about the joint): ``m1r1`` multiplies r1
    (m1 and I1 kept), ``I1`` multiplies I1, ``m2r2`` multiplies r2 (m2 and I2 kept), ``m2`` multiplies m2 (r2 and
    I2 kept), ``I2`` multiplies I2. The result is built with
    :meth:`~fl_drake.models.PendubotParameters.from_pivot_inertias`; link 1's own mass does not enter the planar
    dynamics (only m1 r1 and I1 do), so where the scaled values would need a link 1 with ``I1 < m1 r1²`` its mass is
    raised to the smallest physical one. The returned fields may therefore differ from the scaled DFKI values;
    M(q) and g(q) do not (checked here to 1e-9 relative).

    Parameters
    ----------
    params : PendubotParameters
        The unscaled true Pendubot.
    scaling : Mapping[str, float]
        Factors (> 0) with keys among ``("m1r1", "I1", "m2r2", "m2", "I2")``; empty = ``params`` unchanged.

    Raises
    ------
    ValueError
        For another key, or if no physical Pendubot has the scaled dynamics.
    """
    if not isinstance(params, PendubotParameters):
        raise ValueError(f"params: expected PendubotParameters, received {params!r}")
    factors = ParameterScaling(scaling, "scaling")
    unknown = [k for k in factors if k not in PENDUBOT_SCALING_NAMES]
    if unknown:
        raise ValueError(f"scaling: expected keys among {PENDUBOT_SCALING_NAMES}, received {unknown}")
    if not factors:
        return params
    f = {name: factors.get(name, 1.0) for name in PENDUBOT_SCALING_NAMES}
    i1, i2 = params.pivot_inertias
    m1, m2, l1 = params.m1, params.m2 * f["m2"], params.l1
    r1, r2 = params.lc1 * f["m1r1"], params.lc2 * f["m2r2"]
    i1, i2 = i1 * f["I1"], i2 * f["I2"]
    target = (m1 * r1, m2 * r2, i1, i2, m2)  # what M(q) and g(q) depend on (with l1)
    # Mass that from_pivot_inertias will move from link 1 to the elbow when link 2 is not physical.
    surplus = (m2 * r2) ** 2 / i2 - m2 if i2 < m2 * r2**2 else 0.0
    i1_left, mr1_left = i1 - surplus * l1**2, m1 * r1 - surplus * l1
    if i1_left <= 0.0 or mr1_left <= 0.0:
        raise ValueError(f"scaling: expected factors that leave a physical Pendubot, received {dict(factors)} "
                         f"(link 1 would keep I1 = {i1_left:.6g} kg·m², m1 r1 = {mr1_left:.6g} kg·m)")
    m1 = max(m1, (surplus + mr1_left**2 / i1_left) * (1.0 + 1e-12))  # link 1 physical after the move
    others = {name: getattr(params, name) for name in ("b1", "b2", "torque_limit", "gravity")}
    result = PendubotParameters.from_pivot_inertias(m1=m1, m2=m2, l1=l1, l2=params.l2, r1=target[0] / m1, r2=r2,
                                                    I1_pivot=i1, I2_pivot=i2, **others)
    # Planar invariants: I1 + m2 l1² (M11 without I2), m2 l1 r2, I2, m1 r1 + m2 l1 and m2 r2 (gravity).
    got_i1, got_i2 = result.pivot_inertias
    pairs = ((got_i1 + result.m2 * l1**2, target[2] + target[4] * l1**2), (result.m2 * result.lc2, target[1]),
             (got_i2, target[3]), (result.m1 * result.lc1 + result.m2 * l1, target[0] + target[4] * l1))
    for got, want in pairs:
        if abs(got - want) > _RELATIVE_TOLERANCE * max(abs(want), 1e-12):
            raise ValueError(f"scaling: expected factors that leave a physical Pendubot, received {dict(factors)}")
    return result


def apply_body_scaling(plant: MultibodyPlant, context: Context, scaling: Mapping[str, float]) -> None:
    """Scale inertial parameters of bodies of ``plant`` in ``context`` (the true plant's; modified in place).

    ``<body>.mass`` multiplies the mass at fixed COM and rotational inertia about the COM; ``<body>.com``
    multiplies the COM position vector in the body frame at fixed mass and central inertia; ``<body>.inertia``
    multiplies the rotational inertia about the COM at fixed mass and COM. Factors of one body combine.

    Parameters
    ----------
    plant : MultibodyPlant
        A finalized plant (the true plant; never the controller's nominal one).
    context : Context
        Its context (e.g. ``plant.GetMyMutableContextFromRoot(root_context)``).
    scaling : Mapping[str, float]
        Factors (> 0) with keys ``"<body>.<mass|com|inertia>"``; body names must be unique in the plant.
    """
    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ValueError(f"plant: expected a finalized MultibodyPlant, received {plant!r}")
    if not isinstance(context, Context):
        raise ValueError(f"context: expected a Context of plant, received {context!r}")
    plant.ValidateContext(context)
    factors = ParameterScaling(scaling, "scaling")
    per_body: dict[str, dict[str, float]] = {}
    for key, factor in factors.items():
        body, _, attribute = key.rpartition(".")
        if key in PENDUBOT_SCALING_NAMES or plant.NumBodiesWithName(body) != 1:
            raise ValueError(f"scaling: expected keys '<body>.<attribute>' naming one body of the plant, "
                             f"received {key!r}")
        per_body.setdefault(body, {})[attribute] = factor
    for name, attrs in per_body.items():
        body = plant.GetBodyByName(name)
        spatial = body.CalcSpatialInertiaInBodyFrame(context)
        mass, com = spatial.get_mass(), spatial.get_com()
        central = spatial.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
        mass *= attrs.get("mass", 1.0)
        com = com * attrs.get("com", 1.0)
        central = central * attrs.get("inertia", 1.0)
        body.SetSpatialInertiaInBodyFrame(context, SpatialInertia.MakeFromCentralInertia(
            mass, com, RotationalInertia(central[0, 0], central[1, 1], central[2, 2], central[0, 1], central[0, 2],
                                         central[1, 2])))
