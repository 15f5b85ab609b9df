"""What a tracking Diagram is made of: one config composed of the shared configs (see :class:`TrackingDiagramConfig`).

Composition (one config per concept, :mod:`fl_drake.config`):

* ``sensing`` -- what the user states about the position sensors (:class:`~fl_drake.config.SensingConfig`);
* ``estimator`` -- how positions are differentiated (:class:`~fl_drake.config.EstimatorConfig`; None =
  sensor-aware);
* ``learning`` -- how the torque residual is learned (:class:`~fl_drake.config.ResidualLearningConfig`; its ``gp``
  None = sensor-aware);
* ``disturbances`` -- what the real robot adds and the controller is *not* told
  (:class:`~fl_drake.config.disturbances.Disturbances`; never changes a default);
* ``friction`` -- the stated unmodeled friction of the true plant; ``payload`` -- a payload attached mid-run.

The sensor-aware defaults (:meth:`TrackingDiagramConfig.resolved`) follow the rule documented once, in
:class:`~fl_drake.config.SensingConfig`, with the task's acceleration scale (the largest acceleration range of the
desired trajectory).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

from fl_drake import _validation as v
from fl_drake.choices import Controller, Distribution
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.config.payload import Payload
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.controller.adaptive_computed_torque import AdaptiveGains
from fl_drake.controller.feedback_linearization import FLGains
from fl_drake.world.joint_friction import FrictionParameters

__all__ = ["IIWA7_BASE_FRAME", "TrackingDiagramConfig"]

IIWA7_BASE_FRAME = "iiwa_link_0"
"""The iiwa 7's base frame, welded to the world (:func:`fl_drake.models.add_iiwa7`)."""


@dataclass(frozen=True)
class TrackingDiagramConfig:
    """Everything :func:`~fl_drake.diagrams.build_tracking_diagram` needs, for any fully actuated model.

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig
        Desired motion (one sinusoid per joint; as many joints as the model).
    controller : Controller
        ``"nominal"`` FL on the perturbed model (ε = 0); ``"learned"`` + online GP ε; ``"oracle"`` FL on the true
        inertial model (unmodeled friction stays unmodeled; a payload becomes known when it attaches); ``"pd"`` PD
        with nominal gravity compensation; ``"adaptive"`` Slotine–Li; ``"drake_idc"`` Drake's C++
        ``InverseDynamicsController`` on the nominal model.
    mismatch : float
        Relative error of every inertial parameter of the nominal model, in [0, 1) (ignored by ``"oracle"``).
    seed : int
        Seed of the perturbation and of the encoder noise, >= 0.
    distribution : Distribution
        ``"signs"``: every mass, COM coordinate and principal second moment off by exactly ±mismatch (the paper's
        "deviation of about 20 %"); ``"uniform"``: each off by a uniform draw in [−mismatch, mismatch].
    period_s : float
        Control period Tc [s] of the controller (sensing, estimator, learner, law) and of the loggers; > 0.
    plant_time_step_s : float or None
        Time step of the simulated true plant [s]: None = ``period_s``; a whole divisor of ``period_s`` (the world
        steps finer than the controller); 0 = a continuous plant (the torque reaches it through a
        ``ZeroOrderHold``).
    gains : FLGains
        Outer-loop PD gains (FL, PD and the C++ IDC).
    encoder_bits : int or None
        The encoder's resolution [bits per revolution], the setting a user states first: applied to ``sensing``
        (whose own ``encoder_bits`` must then be None or the same); None = as ``sensing`` says.
    sensing : SensingConfig
        The stated position sensor (resolution, noise, delay); ideal by default.
    estimator : EstimatorConfig or None
        Differentiation of the a-posteriori samples; None = the sensor-aware rule.
    learning : ResidualLearningConfig
        Training pairs, GP and scaling (used by ``"learned"``); ``learning.gp`` None = the sensor-aware rule.
    friction : bool or FrictionParameters
        Stated unmodeled friction of the true plant; True = :meth:`FrictionParameters.iiwa_default` (the iiwa
        preset: refused for another model, which states ``FrictionParameters`` for its n joints).
    disturbances : Disturbances
        Robustness conditions the controller is not told about (:mod:`fl_drake.config.disturbances`).
    payload : Payload or None
        Payload attached to the true robot mid-run (see :meth:`TrackingDiagram.attach_payload`).
    adaptive_gains : AdaptiveGains or None
        Gains of ``"adaptive"``; None = ``AdaptiveGains()``.
    initial_gp : str or Path or None
        A GP file (``OnlineGaussianProcess.save`` with :func:`~fl_drake.residual.residual_gp_metadata`) the learner
        starts from instead of an empty GP; refused at build time if it was learned for another robot, input
        layout or period; a missing file is refused at build time naming ``initial_gp``.
    model_path : str or Path or None
        A URDF/SDF model file instead of the iiwa 7 (fully actuated, one actuator per joint: a URDF needs one
        ``<transmission>`` per joint).
    model_builder : callable or None
        ``f(plant) -> ModelInstanceIndex`` adding the robot to an unfinalized plant (welding its base); called for
        the true and the nominal plant. A module-level function (sweeps pickle the config). Exclusive with
        ``model_path``.
    weld_frame : str or None
        With ``model_path``: the frame to weld to the world (None = the file fixes its own base; a floating base is
        refused naming this field).
    nominal_model_path : str or Path or None
        The controller's own model: a URDF/SDF file of the same kinematic tree (the same moving joints, by name and
        order), welded like the true model (``weld_frame``; ``iiwa_link_0`` for the default iiwa). It replaces the
        ``(mismatch, seed, distribution)`` perturbation (``mismatch`` then only sets the learned GP's prior scale);
        the true plant stays ``model_path`` (or the iiwa). The oracle ignores it. None = the perturbed true model.
    end_effector_frame : str or None
        Frame whose origin path is reported; None = ``iiwa_link_ee`` for the default model, else the last body.
    log_period_s : float or None
        Logger period [s]; None = ``period_s``.
    log_training : bool
        Also log the training pairs (X, Y, valid) of the learned controller.
    """

    trajectory: SinusoidalTrajectoryConfig = field(default_factory=SinusoidalTrajectoryConfig.iiwa_default)
    controller: Controller = Controller.LEARNED
    mismatch: float = 0.2
    seed: int = 0
    distribution: Distribution = Distribution.SIGNS
    period_s: float = 1e-3
    plant_time_step_s: float | None = None
    gains: FLGains = field(default_factory=FLGains)
    encoder_bits: int | None = None
    sensing: SensingConfig = field(default_factory=SensingConfig)
    estimator: EstimatorConfig | None = None
    learning: ResidualLearningConfig = field(default_factory=ResidualLearningConfig)
    friction: bool | FrictionParameters = False
    disturbances: Disturbances = field(default_factory=Disturbances)
    payload: Payload | None = None
    adaptive_gains: AdaptiveGains | None = None
    initial_gp: str | Path | None = None
    model_path: str | Path | None = None
    model_builder: Callable | None = None
    weld_frame: str | None = None
    end_effector_frame: str | None = None
    log_period_s: float | None = None
    log_training: bool = False
    nominal_model_path: str | Path | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        set_ = object.__setattr__
        v.instance(o, "trajectory", self.trajectory, SinusoidalTrajectoryConfig)
        set_(self, "controller", v.choice(o, "controller", self.controller, Controller))
        set_(self, "mismatch", v.real(o, "mismatch", self.mismatch, 0.0, 1.0, high_open=True))
        set_(self, "seed", v.integer(o, "seed", self.seed, 0))
        set_(self, "distribution", v.choice(o, "distribution", self.distribution, Distribution))
        set_(self, "period_s", v.positive(o, "period_s", self.period_s, unit="s"))
        set_(self, "plant_time_step_s", v.plant_time_step(o, "plant_time_step_s", self.plant_time_step_s,
                                                          self.period_s))
        v.instance(o, "gains", self.gains, FLGains)
        v.instance(o, "sensing", self.sensing, SensingConfig)
        if self.encoder_bits is not None:
            bits = v.integer(o, "encoder_bits", self.encoder_bits, 1)
            if self.sensing.encoder_bits not in (None, bits):
                raise v.fail(o, "encoder_bits", f"None or sensing.encoder_bits = {self.sensing.encoder_bits}", bits)
            set_(self, "encoder_bits", bits)
            set_(self, "sensing", replace(self.sensing, encoder_bits=bits))
        v.instance(o, "estimator", self.estimator, EstimatorConfig, optional=True)
        v.instance(o, "learning", self.learning, ResidualLearningConfig)
        if self.friction is None:
            set_(self, "friction", False)
        if not isinstance(self.friction, bool | FrictionParameters):
            raise v.fail(o, "friction", "a bool or FrictionParameters", self.friction)
        if self.friction is True and not self.is_default_model:
            raise v.fail(o, "friction", "False or FrictionParameters for this model (`True` is the iiwa preset; pass "
                         "`FrictionParameters` for n joints)", True)
        v.instance(o, "disturbances", self.disturbances, Disturbances)
        v.instance(o, "payload", self.payload, Payload, optional=True)
        v.instance(o, "adaptive_gains", self.adaptive_gains, AdaptiveGains, optional=True)
        if self.initial_gp is not None and (not isinstance(self.initial_gp, str | Path) or not str(self.initial_gp)):
            raise v.fail(o, "initial_gp", "None or a path", self.initial_gp)
        try:
            self.sensing.delay_steps(self.period_s)
            self.disturbances.delay_steps(self.period_s)
        except ValueError as err:
            raise v.fail(o, "sensing.delay_s", f"whole control periods ({err})", self.sensing.delay_s) from None
        if self.model_path is not None and self.model_builder is not None:
            raise v.fail(o, "model_builder", "None when model_path is given", self.model_builder)
        if self.model_builder is not None and not callable(self.model_builder):
            raise v.fail(o, "model_builder", "a callable or None", self.model_builder)
        for name in ("model_path", "nominal_model_path"):
            path = getattr(self, name)
            if path is not None and (not isinstance(path, str | Path) or not Path(path).is_file()):
                raise v.fail(o, name, "an existing model file", str(path))
        for name in ("weld_frame", "end_effector_frame"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), str):
                raise v.fail(o, name, "None or a frame name", getattr(self, name))
        if self.weld_frame is not None and self.model_path is None and self.nominal_model_path is None:
            raise v.fail(o, "weld_frame", "None unless a model file is given (model_path or nominal_model_path; the "
                         "iiwa preset and a model_builder weld their own base)", self.weld_frame)
        if self.log_period_s is not None:
            set_(self, "log_period_s", v.positive(o, "log_period_s", self.log_period_s, unit="s"))
        set_(self, "log_training", v.boolean(o, "log_training", self.log_training))

    def add_model(self, plant: object) -> object:
        """Add the robot of this config to an unfinalized ``plant``; returns its ``ModelInstanceIndex``.

        Parameters
        ----------
        plant : MultibodyPlant
            Not finalized; the iiwa 7 (:func:`fl_drake.models.add_iiwa7`), ``model_path`` or ``model_builder``.

        Raises
        ------
        ValueError
            A model file that does not serve a fully actuated arm, naming the fix: no actuators (a URDF needs
            transmissions), a floating base (set ``weld_frame``), an unknown ``weld_frame`` (with the valid frames).
        """
        from pydrake.multibody.tree import ModelInstanceIndex

        from fl_drake.models import add_iiwa7

        o = type(self).__name__
        if self.model_builder is not None:
            instance = self.model_builder(plant)
            if not isinstance(instance, ModelInstanceIndex):
                raise v.fail(o, "model_builder", "a callable returning a ModelInstanceIndex", instance)
            return instance
        if self.model_path is None:
            return add_iiwa7(plant)
        return self.add_model_file(plant, self.model_path, "model_path", self.weld_frame)

    def add_nominal_model(self, plant: object) -> object:
        """Add the controller's model: ``nominal_model_path`` welded like the robot, else :meth:`add_model`.

        Parameters
        ----------
        plant : MultibodyPlant
            Not finalized.
        """
        if self.nominal_model_path is None:
            return self.add_model(plant)
        weld = self.weld_frame
        if weld is None and self.is_default_model:
            weld = IIWA7_BASE_FRAME
        return self.add_model_file(plant, self.nominal_model_path, "nominal_model_path", weld)

    def add_model_file(self, plant: object, path: str | Path, name: str, weld_frame: str | None) -> object:
        """Parse the model file ``path`` (the field ``name``) into ``plant``, weld ``weld_frame``, check it.

        Parameters
        ----------
        plant : MultibodyPlant
            Not finalized.
        path : str or Path
            A URDF/SDFormat file holding one model.
        name : str
            The config field that states ``path`` (named in the errors).
        weld_frame : str or None
            The frame welded to the world; None = the file fixes its own base.
        """
        from pydrake.multibody.parsing import Parser

        from fl_drake.models import register_model_package

        o = type(self).__name__
        parser = Parser(plant)
        register_model_package(parser)
        try:
            instances = parser.AddModels(str(path))
        except RuntimeError as err:
            raise v.fail(o, name, f"a URDF/SDFormat file Drake parses ({err})", str(path)) from None
        if len(instances) != 1:
            raise v.fail(o, name, "a file with one model", f"{len(instances)} models")
        instance = instances[0]
        frames = [plant.get_body(b).name() for b in plant.GetBodyIndices(instance)]  # the links: the frames to weld
        if weld_frame is not None:
            if not plant.HasFrameNamed(weld_frame, instance):
                raise v.fail(o, "weld_frame", f"a frame of the model in {name} (one of {', '.join(frames)})",
                             weld_frame)
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(weld_frame, instance))
        _check_model(plant, instance, o, name, path, frames)
        return instance

    def end_effector(self, plant: object, instance: object) -> str:
        """The reported frame: ``end_effector_frame``, ``iiwa_link_ee`` for the iiwa, else the model's last body.

        Parameters
        ----------
        plant : MultibodyPlant
            A finalized plant holding the model.
        instance : ModelInstanceIndex
            The model's instance.
        """
        from fl_drake.models import IIWA7_END_EFFECTOR_FRAME

        if self.end_effector_frame is not None:
            if not plant.HasFrameNamed(self.end_effector_frame, instance):
                raise v.fail(type(self).__name__, "end_effector_frame", "a frame of the model",
                             self.end_effector_frame)
            return self.end_effector_frame
        if self.is_default_model:
            return IIWA7_END_EFFECTOR_FRAME
        return plant.get_body(plant.GetBodyIndices(instance)[-1]).body_frame().name()

    def robot_name(self, plant: object, instance: object) -> str:
        """``"iiwa7"`` for the default model, else the model instance's name (stored with a learned GP).

        Parameters
        ----------
        plant : MultibodyPlant
            A plant holding the model.
        instance : ModelInstanceIndex
            The model's instance.
        """
        return "iiwa7" if self.is_default_model else plant.GetModelInstanceName(instance)

    @property
    def is_default_model(self) -> bool:
        """True for the iiwa 7 of :func:`fl_drake.models.add_iiwa7` (no model file or builder given)."""
        return self.model_path is None and self.model_builder is None

    @property
    def plant_time_step(self) -> float:
        """The true plant's time step [s]: ``plant_time_step_s``, or ``period_s`` when it is None (0: continuous)."""
        return self.period_s if self.plant_time_step_s is None else self.plant_time_step_s

    @property
    def velocity_scale(self) -> float:
        """The task's velocity scale v_s [rad/s]: the largest velocity range ``max 2A mω0``."""
        return float(max(self.trajectory.ranges()[1].max(), 1e-6))

    @property
    def acceleration_scale(self) -> float:
        """The task's acceleration scale a_s [rad/s²]: the largest acceleration range ``max 2A(mω0)²``."""
        return float(max(self.trajectory.ranges()[2].max(), 1e-6))

    def friction_parameters(self) -> FrictionParameters | None:
        """The true plant's stated friction (True = the iiwa's :meth:`FrictionParameters.iiwa_default`), or None."""
        if self.friction is True:
            return FrictionParameters.iiwa_default()
        return self.friction or None

    def resolved(self) -> TrackingDiagramConfig:
        """This config with the sensor-aware defaults filled in (what the builder uses; results carry it).

        ``estimator`` None → :meth:`SensingConfig.recommended_estimator`; ``learning.gp`` None →
        :meth:`SensingConfig.recommended_gp` for that estimator and the stated ``friction``; both with
        :attr:`acceleration_scale`. Explicit settings are kept; the disturbances never change them.
        """
        scale = self.acceleration_scale
        estimator = self.estimator or self.sensing.recommended_estimator(self.period_s, scale)
        gp = self.learning.gp or self.sensing.recommended_gp(estimator, self.period_s, scale,
                                                             friction=self.friction_parameters() is not None)
        return replace(self, estimator=estimator, learning=replace(self.learning, gp=gp))


def _check_model(plant: object, instance: object, owner: str, name: str, path: object, frames: list[str]) -> None:
    """The errors of a model file that cannot serve a fully actuated arm, each naming the fix."""
    from pydrake.multibody.tree import JointIndex

    actuated = [plant.get_joint_actuator(a).joint() for a in plant.GetJointActuatorIndices()]
    if not any(joint.model_instance() == instance for joint in actuated):
        raise v.fail(owner, name, "a model with one actuator per joint (the model has no actuators: URDF needs "
                     "transmissions, one <transmission> with a SimpleTransmission per joint)", str(path))
    joints = [plant.get_joint(JointIndex(j)) for j in range(plant.num_joints())]
    children = {joint.child_body().index() for joint in joints}
    floating = [plant.get_body(b).name() for b in plant.GetBodyIndices(instance) if b not in children]
    floating += [j.child_body().name() for j in joints
                 if j.model_instance() == instance and "floating" in j.type_name()]
    if floating:
        raise v.fail(owner, "weld_frame", f"the frame of the model in {name} to weld to the world: the model has a "
                     f"floating base (body {floating[0]}); set `weld_frame` (one of {', '.join(frames)})", None)
