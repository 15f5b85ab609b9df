"""Nominal models: perturb the inertial parameters of a plant's context, keeping them physically valid.

The *true* plant carries the model file's parameters. A controller believes in a *nominal* model: a second
MultibodyPlant built from the same file whose context parameters are changed by
:func:`perturb_inertial_parameters`. The record it returns lists true and nominal values per body.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, RigidBody, RotationalInertia, SpatialInertia
from pydrake.systems.framework import Context

__all__ = ["BodyPerturbation", "ParameterPerturbation", "inertial_difference", "perturb_inertial_parameters"]


@dataclass(frozen=True)
class BodyPerturbation:
    """True and nominal inertial parameters of one body.

    Attributes
    ----------
    body : str
        Body name.
    true_mass, nominal_mass : float
        Mass [kg].
    true_com, nominal_com : numpy.ndarray
        Centre of mass in the body frame, shape (3,) [m].
    true_inertia, nominal_inertia : numpy.ndarray
        Rotational inertia about the centre of mass, expressed in the body frame, shape (3, 3) [kg·m²].
    """

    body: str
    true_mass: float
    nominal_mass: float
    true_com: np.ndarray
    nominal_com: np.ndarray
    true_inertia: np.ndarray
    nominal_inertia: np.ndarray

    @property
    def mass_ratio(self) -> float:
        """nominal_mass / true_mass."""
        return self.nominal_mass / self.true_mass


@dataclass(frozen=True)
class ParameterPerturbation:
    """Record of a nominal-model perturbation (see :func:`perturb_inertial_parameters`).

    Attributes
    ----------
    relative_error : float
        The bound used: every perturbed quantity changed by a factor in [1 - e, 1 + e] (for a stated nominal model,
        :func:`inertial_difference`: the largest relative difference found).
    bodies : tuple[BodyPerturbation, ...]
        One entry per perturbed body.
    """

    relative_error: float
    bodies: tuple[BodyPerturbation, ...]

    def as_rows(self) -> list[dict[str, object]]:
        """Rows for a report table: body, masses, COM and principal-moment diagonals (true vs nominal)."""
        return [
            {
                "body": b.body,
                "true_mass": b.true_mass,
                "nominal_mass": b.nominal_mass,
                "true_com": b.true_com.tolist(),
                "nominal_com": b.nominal_com.tolist(),
                "true_inertia_diag": np.diag(b.true_inertia).tolist(),
                "nominal_inertia_diag": np.diag(b.nominal_inertia).tolist(),
            }
            for b in self.bodies
        ]


def _central_parameters(body: RigidBody, context: Context) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM in the body frame and rotational inertia about the COM (body frame) of ``body`` in ``context``."""
    spatial = body.CalcSpatialInertiaInBodyFrame(context)
    mass = float(spatial.get_mass())
    com = np.array(spatial.get_com())
    about_origin = spatial.CalcRotationalInertia().CopyToFullMatrix3()
    return mass, com, about_origin - mass * (np.dot(com, com) * np.eye(3) - np.outer(com, com))


def _relative(true: np.ndarray, nominal: np.ndarray) -> float:
    true, nominal = np.ravel(true), np.ravel(nominal)
    scale = np.abs(true)
    known = scale > 1e-12
    largest = float(np.max(np.abs(nominal[known] / true[known] - 1.0))) if np.any(known) else 0.0
    return largest if np.all(np.abs(nominal[~known]) <= 1e-12) else float("inf")


def inertial_difference(true_plant: MultibodyPlant, true_context: Context, nominal_plant: MultibodyPlant,
                        nominal_context: Context) -> ParameterPerturbation:
    """The real difference between two models of one kinematic tree: true vs nominal parameters per moving body.

    Each moving body of ``true_plant`` (as :func:`perturb_inertial_parameters` perturbs them: not welded to the
    world, with mass) is paired with the nominal body of the same inboard joint name (else of the same body name).
    ``relative_error`` is the largest ``|nominal / true − 1|`` of the masses, COM coordinates and principal-moment
    diagonals (a quantity zero in the true model and not in the nominal one makes it infinite).

    Parameters
    ----------
    true_plant, nominal_plant : MultibodyPlant
        Finalized plants of the two models.
    true_context, nominal_context : Context
        Their contexts (the parameters compared).

    Returns
    -------
    ParameterPerturbation
        True vs nominal values per body.

    Raises
    ------
    ValueError
        If a moving body of the true model has no counterpart in the nominal one.
    """
    from pydrake.multibody.tree import JointIndex

    inboard = {}
    for j in range(true_plant.num_joints()):
        joint = true_plant.get_joint(JointIndex(j))
        inboard[joint.child_body().index()] = joint.name()
    records, error = [], 0.0
    for body in _moving_bodies(true_plant):
        joint = inboard.get(body.index())
        if joint is not None and nominal_plant.HasJointNamed(joint):
            other = nominal_plant.GetJointByName(joint).child_body()
        elif nominal_plant.HasBodyNamed(body.name()):
            other = nominal_plant.GetBodyByName(body.name())
        else:
            raise ValueError(f"nominal_plant: expected a body for {body.name()!r} (inboard joint {joint!r}) of the "
                             "true model, received a model without it")
        mass, com, central = _central_parameters(body, true_context)
        n_mass, n_com, n_central = _central_parameters(other, nominal_context)
        error = max(error, _relative(np.array([mass]), np.array([n_mass])), _relative(com, n_com),
                    _relative(np.diag(central), np.diag(n_central)))
        records.append(BodyPerturbation(body=body.name(), true_mass=mass, nominal_mass=n_mass, true_com=com,
                                        nominal_com=n_com, true_inertia=central, nominal_inertia=n_central))
    return ParameterPerturbation(relative_error=error, bodies=tuple(records))


def _moving_bodies(plant: MultibodyPlant) -> list[RigidBody]:
    world = plant.world_body()
    bodies = []
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        if body.index() == world.index() or plant.IsAnchored(body) or body.default_mass() == 0.0:
            continue
        bodies.append(body)
    return bodies


def _perturb_inertia(inertia: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Scale the principal second moments of ``inertia`` (about its COM) by ``factors`` (3,).

    With principal moments (I1, I2, I3) and second moments L_i = (I_j + I_k - I_i) / 2 >= 0, I_i = L_j + L_k.
    Scaling each L_i by a positive factor keeps them non-negative, hence the tensor positive and the triangle
    inequality satisfied; each principal moment changes by a factor within the range of the L factors.
    """
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    second = 0.5 * (moments.sum() - 2.0 * moments)
    second = np.maximum(second, 0.0) * factors
    new_moments = second.sum() - second
    return axes @ np.diag(new_moments) @ axes.T


def perturb_inertial_parameters(
    plant: MultibodyPlant,
    context: Context,
    relative_error: float,
    rng: np.random.Generator | int,
    bodies: Iterable[RigidBody | str] | None = None,
    distribution: str = "uniform",
) -> ParameterPerturbation:
    """Change each moving body's mass, centre of mass and rotational inertia in ``context`` by up to ±relative_error.

    For every body: mass m' = m(1 + δ_m); each COM coordinate c_i' = c_i(1 + δ_i) (zero coordinates stay zero);
    the rotational inertia about the COM keeps its principal axes while its principal second moments scale by
    (1 + δ_j), so it stays positive and satisfies the triangle inequality. All δ are drawn uniformly from
    [-relative_error, relative_error]. The full spatial inertia is set (``SetMass`` alone would scale the inertia
    with the mass). The plant itself and other contexts are untouched.

    Parameters
    ----------
    plant : MultibodyPlant
        A finalized plant, typically the nominal copy of the true plant.
    context : Context
        A context of ``plant``; its parameters are changed in place (values before the call are the "true" ones).
    relative_error : float
        Bound e in [0, 1).
    rng : numpy.random.Generator or int
        Random generator or seed; the result is deterministic for a seed.
    bodies : iterable of RigidBody or str, optional
        Bodies to perturb (by object or name); default: every body that is not welded to the world and has mass.
    distribution : {"uniform", "signs"}
        How each relative change δ is drawn (see above).

    Returns
    -------
    ParameterPerturbation
        True vs nominal values per body.

    Raises
    ------
    ValueError
        If ``relative_error`` is outside [0, 1) or a body name is unknown.
    """
    error = float(relative_error)
    if not (np.isfinite(error) and 0.0 <= error < 1.0):
        raise ValueError(f"relative_error: expected a value in [0, 1), received {relative_error!r}")
    if distribution not in ("uniform", "signs"):
        raise ValueError(f"distribution: expected 'uniform' or 'signs', received {distribution!r}")
    if not plant.is_finalized():
        raise ValueError("plant: expected a finalized MultibodyPlant, received an unfinalized one")
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    if bodies is None:
        targets = _moving_bodies(plant)
    else:
        targets = []
        for body in bodies:
            if isinstance(body, str):
                if not plant.HasBodyNamed(body):
                    raise ValueError(f"bodies: expected names of bodies of the plant, received unknown {body!r}")
                body = plant.GetBodyByName(body)
            targets.append(body)
    records = []
    for body in targets:
        mass, com, central = _central_parameters(body, context)
        if distribution == "uniform":
            deltas = generator.uniform(-error, error, size=7)
        else:
            deltas = error * generator.choice([-1.0, 1.0], size=7)
            deltas[5:7] = deltas[4]  # one factor for the whole rotational inertia: every moment off by exactly e
        new_mass = mass * (1.0 + deltas[0])
        new_com = com * (1.0 + deltas[1:4])
        new_central = _perturb_inertia(central, 1.0 + deltas[4:7])
        inertia = RotationalInertia(
            new_central[0, 0], new_central[1, 1], new_central[2, 2],
            new_central[0, 1], new_central[0, 2], new_central[1, 2],
        )
        body.SetSpatialInertiaInBodyFrame(context, SpatialInertia.MakeFromCentralInertia(new_mass, new_com, inertia))
        records.append(
            BodyPerturbation(
                body=body.name(),
                true_mass=mass,
                nominal_mass=float(new_mass),
                true_com=com,
                nominal_com=new_com,
                true_inertia=central,
                nominal_inertia=new_central,
            )
        )
    return ParameterPerturbation(relative_error=error, bodies=tuple(records))
