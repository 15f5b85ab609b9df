"""Model files of fl_drake and the functions that add them to a MultibodyPlant.

Two robots ship with the package, both written from published numbers (see
``shared/reference/robot-parameters.md`` in the project) with primitive geometry only, so they load offline:

* ``models/iiwa7/iiwa7.urdf`` -- KUKA LBR iiwa 7 R800, 7 actuated revolute joints (Drake iiwa7 parameter set).
* ``models/pendubot/pendubot.urdf`` -- a Pendubot (actuated shoulder, passive elbow) generated from
  :class:`PendubotParameters` by :func:`pendubot_urdf`.

``models/package.xml`` names the package ``fl_drake_models`` so that users can refer to the files as
``package://fl_drake_models/iiwa7/iiwa7.urdf`` after :func:`register_model_package`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

from fl_drake._models_pendubot import PendubotParameters, pendubot_urdf

__all__ = [
    "IIWA7_URDF",
    "MODELS_DIR",
    "MODEL_PACKAGE_NAME",
    "PACKAGE_XML",
    "PENDUBOT_URDF",
    "IIWA7_END_EFFECTOR_FRAME",
    "PendubotParameters",
    "RobotSummary",
    "add_iiwa7",
    "add_pendubot",
    "pendubot_urdf",
    "register_model_package",
    "robot_summaries",
    "summarize_robot",
]


def _find_models_dir() -> Path:
    """Locate the model files: inside an installed wheel, else the source checkout's ``models/``."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "_model_files", here.parent / "models"):
        if (candidate / "package.xml").is_file():
            return candidate
    raise FileNotFoundError(
        "fl_drake model files not found: looked for package.xml in "
        f"{here / '_model_files'} and {here.parent / 'models'}"
    )


MODELS_DIR: Path = _find_models_dir()
"""Directory that holds ``package.xml`` and the robot folders."""
PACKAGE_XML: Path = MODELS_DIR / "package.xml"
MODEL_PACKAGE_NAME: str = "fl_drake_models"
IIWA7_URDF: Path = MODELS_DIR / "iiwa7" / "iiwa7.urdf"
PENDUBOT_URDF: Path = MODELS_DIR / "pendubot" / "pendubot.urdf"
IIWA7_END_EFFECTOR_FRAME: str = "iiwa_link_ee"


def register_model_package(parser: Parser) -> None:
    """Make ``package://fl_drake_models/...`` resolvable for ``parser``.

    Parameters
    ----------
    parser : pydrake.multibody.parsing.Parser
        The parser whose package map gains the ``fl_drake_models`` package (idempotent).
    """
    package_map = parser.package_map()
    if not package_map.Contains(MODEL_PACKAGE_NAME):
        package_map.AddPackageXml(str(PACKAGE_XML))


def _load_file(plant: MultibodyPlant, path: Path | str, model_name: str | None) -> ModelInstanceIndex:
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file: expected an existing URDF/SDF file, received {str(path)!r} (not found)")
    parser = Parser(plant, model_name) if model_name else Parser(plant)
    register_model_package(parser)
    (instance,) = parser.AddModels(str(path))
    return instance


def add_iiwa7(plant: MultibodyPlant, path: Path | str | None = None, weld_base: bool = True) -> ModelInstanceIndex:
    """Add the KUKA LBR iiwa 7 R800 to ``plant`` and weld ``iiwa_link_0`` to the world.

    Parameters
    ----------
    plant : MultibodyPlant
        An unfinalized plant.
    path : path-like, optional
        Model file to load instead of :data:`IIWA7_URDF` (same link names expected when ``weld_base``).
    weld_base : bool
        Weld ``iiwa_link_0`` to the world frame at the origin.

    Returns
    -------
    ModelInstanceIndex
        The new model instance (7 positions, 7 velocities, 7 actuators).
    """
    instance = _load_file(plant, IIWA7_URDF if path is None else path, None)
    if weld_base:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0", instance))
    return instance


def add_pendubot(plant: MultibodyPlant, params: PendubotParameters | None = None) -> ModelInstanceIndex:
    """Add a Pendubot to ``plant``, weld its base to the world and set the plant's gravity to ``params.gravity``.

    With ``params=None`` the shipped :data:`PENDUBOT_URDF` (the defaults) is loaded; otherwise the URDF is
    generated from ``params``.

    Parameters
    ----------
    plant : MultibodyPlant
        An unfinalized plant. Its uniform gravity field is set to (0, 0, -params.gravity) m/s².
    params : PendubotParameters, optional
        Physical parameters; defaults to ``PendubotParameters()``.

    Returns
    -------
    ModelInstanceIndex
        The new model instance (2 positions: shoulder, elbow; 1 actuator: shoulder).
    """
    if params is None:
        instance = _load_file(plant, PENDUBOT_URDF, None)
        gravity = PendubotParameters().gravity
    else:
        if not isinstance(params, PendubotParameters):
            raise ValueError(f"params: expected PendubotParameters or None, received {type(params).__name__}")
        parser = Parser(plant)
        register_model_package(parser)
        (instance,) = parser.AddModelsFromString(pendubot_urdf(params), "urdf")
        gravity = params.gravity
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -gravity])
    return instance


@dataclass(frozen=True)
class RobotSummary:
    """Summary of a finalized plant's robot, for tables.

    Attributes
    ----------
    name : str
        Model name.
    num_dofs : int
        Number of generalized velocities.
    actuated_joints : tuple[str, ...]
        Names of the joints that carry an actuator.
    passive_joints : tuple[str, ...]
        Names of the moving joints without an actuator.
    total_mass : float
        Mass of all bodies of the model, including a base welded to the world [kg].
    moving_mass : float
        Mass of the bodies that are not welded to the world [kg].
    joint_names : tuple[str, ...]
        Names of the moving joints, in generalized-velocity order.
    position_limits : tuple[tuple[float, float], ...]
        (lower, upper) per dof [rad]; infinite for continuous joints.
    velocity_limits : tuple[float, ...]
        Per dof [rad/s].
    torque_limits : tuple[float, ...]
        Effort limit per actuator [N·m].
    """

    name: str
    num_dofs: int
    actuated_joints: tuple[str, ...]
    passive_joints: tuple[str, ...]
    total_mass: float
    moving_mass: float
    joint_names: tuple[str, ...]
    position_limits: tuple[tuple[float, float], ...]
    velocity_limits: tuple[float, ...]
    torque_limits: tuple[float, ...]


def summarize_robot(plant: MultibodyPlant, instance: ModelInstanceIndex) -> RobotSummary:
    """Summarize one model instance of a finalized plant (see :class:`RobotSummary`)."""
    context = plant.CreateDefaultContext()
    bodies = [plant.get_body(b) for b in plant.GetBodyIndices(instance)]
    mass = float(sum(body.get_mass(context) for body in bodies))
    moving_mass = float(sum(body.get_mass(context) for body in bodies if not plant.IsAnchored(body)))
    actuated, torque_limits = [], []
    for index in plant.GetJointActuatorIndices(instance):
        actuator = plant.get_joint_actuator(index)
        actuated.append(actuator.joint().name())
        torque_limits.append(float(actuator.effort_limit()))
    moving = [plant.get_joint(j) for j in plant.GetJointIndices(instance) if plant.get_joint(j).num_velocities() > 0]
    passive = [j.name() for j in moving if j.name() not in actuated]
    moving.sort(key=lambda joint: joint.velocity_start())
    lower = [float(plant.GetPositionLowerLimits()[j.position_start()]) for j in moving]
    upper = [float(plant.GetPositionUpperLimits()[j.position_start()]) for j in moving]
    vel = [float(plant.GetVelocityUpperLimits()[j.velocity_start()]) for j in moving]
    return RobotSummary(
        name=plant.GetModelInstanceName(instance),
        num_dofs=plant.num_velocities(instance),
        actuated_joints=tuple(actuated),
        passive_joints=tuple(passive),
        total_mass=mass,
        moving_mass=moving_mass,
        joint_names=tuple(j.name() for j in moving),
        position_limits=tuple(zip(lower, upper, strict=True)),
        velocity_limits=tuple(vel),
        torque_limits=tuple(torque_limits),
    )


def robot_summaries() -> tuple[RobotSummary, RobotSummary]:
    """Return the summaries of the shipped iiwa 7 and the default Pendubot, each loaded into its own plant."""
    summaries = []
    for add in (add_iiwa7, add_pendubot):
        plant = MultibodyPlant(0.0)
        instance = add(plant)
        plant.Finalize()
        summaries.append(summarize_robot(plant, instance))
    return summaries[0], summaries[1]
