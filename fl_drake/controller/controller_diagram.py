"""The plant-free controller: one Diagram from ``measured_position`` to ``torque``, and its timing contract.

:class:`ControllerDiagram` is what :func:`~fl_drake.controller.build_iiwa_controller` and
:func:`~fl_drake.controller.build_pendubot_controller` return: everything that would run on the robot's computer
(reference, estimator, sample pairing, GP learner(s), FL / PFL law) and nothing of the robot. Whatever drives it --
Drake's Simulator with a true plant (:func:`~fl_drake.diagrams.build_tracking_diagram`,
:func:`~fl_drake.diagrams.build_swingup_diagram`), a Python loop (:class:`~fl_drake.controller.ControllerLoop`),
Drake's LCM driver, another lab's simulator -- sees the same Diagram.

**The timing contract** (one control period Tc, steps ``t_k = k Tc``; the same for both robots):

1. The torque applied on ``[t_k, t_{k+1})`` is computed from the measured positions up to ``t_k`` and nothing
   later. The ``torque`` output is ``τ_k`` during the whole step k: before the controller's own updates at ``t_k``
   (computed live from ``measured_position`` -- direct feedthrough) and after them (every system holds its value
   of step k until the next tick). So the world may read it at any phase of ``t_k`` or anywhere inside the step.
2. The training sample of step ``k − lag`` is formed from measured positions and the torques (``u``, ``ε``) *this
   controller output* at the steps it spans -- never from the plant's state. ``lag`` is the estimator's lag plus a
   *stated* measurement delay in whole periods (``SensingConfig.delay_s``): a stated delay shifts the pairing.
3. No builder compensates for Drake's event order: the systems with memory update at ``t_k`` from the values of
   step k (the estimator and the pairing in the unrestricted phase, the GP learner in the discrete phase, after
   them), and every one of them outputs the same values before and after its update.

A world that steps a *discrete* plant at ``t_k`` gets ``τ_k`` (it reads the live value); a *continuous* plant must
see ``τ_k`` over the closed step, the endpoint stage of its integrator included: the simulation builders put a
``ZeroOrderHold`` (the world's D/A converter) between the two for a continuous plant.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, Diagram, InputPort, OutputPort, System

from fl_drake import _validation as v
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner

__all__ = ["ControllerDiagram"]


@dataclass(frozen=True)
class ControllerDiagram:
    """A plant-free controller Diagram and handles to its parts (see the module docstring for the contract).

    Attributes
    ----------
    diagram : Diagram
        The controller, named ``"controller"``. Input ``measured_position`` (n,) [rad]; output ``torque`` (n,)
        [N·m], generalized (joint) order, saturated at the nominal model's effort limits, 0 on passive joints.
        Further outputs, for logging: ``estimated_state`` (2n) ``(q̂, q̂̇)``, ``desired_state`` (the reference:
        3n ``(q_d, q̇_d, q̈_d)`` for the iiwa, 2n ``x_ref`` for the Pendubot), ``commanded_acceleration`` (u),
        ``correction`` (ε acting, the size of the actuated joints), ``requested_torque`` (n, before clipping) and,
        with a learner, ``training_pair`` ([X, Y, valid] added at the step).
    period_s : float
        Control period Tc [s].
    nominal_plant : MultibodyPlant
        The controller's model (continuous, not in any Diagram).
    nominal_context : Context
        Its context holding the nominal parameters.
    learners : Mapping[str, GaussianProcessResidualLearner]
        The online GP learners by name (``"torque"`` for the iiwa's ε, ``"actuated"`` for the Pendubot's ε_a);
        empty for a controller that learns nothing online.
    systems : Mapping[str, System]
        The named systems of the controller (``trajectory``, ``estimator``, ``law``, ``pairing``, ...).
    extra_inputs : tuple[str, ...]
        Input ports besides ``measured_position`` (e.g. ``estimate_perturbation`` (2n), which a robustness test's
        world drives with velocity noise); empty for a plain controller.
    """

    diagram: Diagram
    period_s: float
    nominal_plant: MultibodyPlant
    nominal_context: Context
    learners: Mapping[str, GaussianProcessResidualLearner] = field(default_factory=dict)
    systems: Mapping[str, System] = field(default_factory=dict)
    extra_inputs: tuple[str, ...] = ()

    @property
    def num_positions(self) -> int:
        """n: the size of ``measured_position`` and ``torque``."""
        return self.diagram.GetInputPort("measured_position").size()

    def get_measured_position_input_port(self) -> InputPort:
        """Input port ``measured_position`` (n) [rad]."""
        return self.diagram.GetInputPort("measured_position")

    def get_torque_output_port(self) -> OutputPort:
        """Output port ``torque`` (n) [N·m], generalized order: the torque to hold over the current step."""
        return self.diagram.GetOutputPort("torque")

    def get_output_port(self, name: str) -> OutputPort:
        """One of the exported outputs by name (see :attr:`diagram`).

        Parameters
        ----------
        name : str
            ``torque``, ``estimated_state``, ``desired_state``, ``commanded_acceleration``, ``correction``,
            ``requested_torque`` or ``training_pair``.
        """
        if not self.diagram.HasOutputPort(name):
            names = [self.diagram.get_output_port(i).get_name() for i in range(self.diagram.num_output_ports())]
            raise v.fail("ControllerDiagram.get_output_port", "name", f"one of {names}", name)
        return self.diagram.GetOutputPort(name)

    def gp(self, context: Context, name: str | None = None) -> OnlineGaussianProcess | None:
        """The live GP of a learner in a root context (None without learner); ``.copy()`` it to keep a snapshot.

        Parameters
        ----------
        context : Context
            A root context of :attr:`diagram` or of any Diagram that contains it.
        name : str, optional
            The learner (a key of :attr:`learners`); None = the only one.
        """
        if not self.learners:
            return None
        if name is None:
            if len(self.learners) != 1:
                raise v.fail("ControllerDiagram.gp", "name", f"one of {sorted(self.learners)}", name)
            name = next(iter(self.learners))
        if name not in self.learners:
            raise v.fail("ControllerDiagram.gp", "name", f"one of {sorted(self.learners)}", name)
        learner = self.learners[name]
        return learner.gp_in(self.subsystem_context(learner, context))

    def subsystem_context(self, system: System, context: Context) -> Context:
        """The (mutable) context of one of the controller's systems in ``context``.

        Parameters
        ----------
        system : System
            A system of :attr:`diagram`.
        context : Context
            A context of :attr:`diagram` itself (e.g. :attr:`ControllerLoop.context`, also when the Diagram sits
            in another one) or a root context of a Diagram that contains it.
        """
        try:
            return self.diagram.GetMutableSubsystemContext(system, context)
        except RuntimeError:  # not this Diagram's own context: a root context that contains it
            return system.GetMyMutableContextFromRoot(context)
