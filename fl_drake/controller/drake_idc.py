"""Drake's C++ ``InverseDynamicsController`` on a nominal model, wrapped with the ports of our FL controller.

:func:`make_drake_idc` returns a small Diagram of Drake's own C++ blocks that computes

    τ = M̂(q) (q̈_d + K_D (q̇_d − q̇) + K_P (q_d − q)) + n̂(q, q̇),    actuation = clip(B⁻¹ τ, ±effort_limit),

with ``M̂``, ``n̂`` (Coriolis, gravity and every force element, joint damping included) from the *nominal*
parameters held in a plant context -- the control law of
:class:`~fl_drake.controller.FeedbackLinearizationLaw` in ``computed_torque`` mode with ``ε = 0``, without any
Python system in the loop.

Blocks (pydrake 1.51.1), two equivalent variants:

* ``with_pid_integrator=True`` (default, the literal baseline): ``Demultiplexer`` splits ``(q_d, q̇_d | q̈_d)``;
  ``InverseDynamicsController(plant, K_P, K_I = 0, K_D, has_reference_acceleration=True, plant_context)`` -- it
  does accept a plant context, copied at construction, so its internal ``InverseDynamics`` uses the perturbed
  parameters -- computes ``B⁻¹ τ``. Its ``PidController`` keeps the integral of the position error as
  *continuous* state (n states that never affect the output with ``K_I = 0``), so a Simulator integrates them
  between the ticks of a discrete plant and re-evaluates the inputs at every integrator stage: measured on the
  1 kHz iiwa loop (discrete plant, Python trajectory source, plant state as estimate, 8 s), real-time factor
  ≈ 15-16 against ≈ 24-31 without (our Python FL controller in the same loop: 10-15).
* ``with_pid_integrator=False``: a ``Multiplexer`` and a ``MatrixGain`` ``[−K_P, −K_D, K_P, K_D, 1]`` form
  ``u`` from ``(q, q̇, q_d, q̇_d, q̈_d)``, then ``InverseDynamics(plant, kInverseDynamics, plant_context)`` (the
  block inside the InverseDynamicsController) and a ``MatrixGain`` ``Bᵀ`` (= ``B⁻¹``, a permutation). No state
  at all; the same plant trajectory as the other variant to 2e-15 rad over 8 s.

In both, ``Saturation`` clips the actuation and a ``MatrixGain`` ``B`` maps it back to generalized order. The
outer-loop ``MatrixGain`` also feeds the exported ``commanded_acceleration`` (in the first variant it recomputes the
``u`` that the PID and adder form inside the InverseDynamicsController, equal to rounding).

Timing: direct feedthrough from ``estimated_state`` and ``desired_state`` to ``actuation``, as our FL.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex
from pydrake.systems.controllers import InverseDynamics, InverseDynamicsController
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer, MatrixGain, Multiplexer, Saturation

from fl_drake._validation import boolean, check_plant, instance
from fl_drake.controller.feedback_linearization import FLGains

__all__ = ["make_drake_idc"]


def make_drake_idc(nominal_plant: MultibodyPlant, nominal_context: Context | None = None,
                   gains: FLGains | None = None, saturate: bool = True, with_pid_integrator: bool = True) -> Diagram:
    """Build the C++ computed-torque controller on the nominal model (see the module docstring).

    Exported ports (named as those of :class:`~fl_drake.controller.FeedbackLinearizationLaw`):

    * input ``estimated_state`` (2n): ``(q, q̇)`` [rad, rad/s];
    * input ``desired_state`` (3n): ``(q_d, q̇_d, q̈_d)`` [rad, rad/s, rad/s²];
    * output ``actuation`` (n): τ in actuator order, clipped at ``±effort_limit`` [N·m];
    * output ``generalized_force`` (n): the same clipped τ in generalized-velocity order [N·m];
    * output ``commanded_acceleration`` (n): ``u`` [rad/s²].

    Parameters
    ----------
    nominal_plant : MultibodyPlant
        Finalized nominal plant, fully actuated (``nq = nv = n``, actuation matrix a permutation), without floating
        base. It must outlive the returned Diagram (Drake keeps a reference to it).
    nominal_context : Context, optional
        Context of ``nominal_plant`` holding the nominal parameters (copied by Drake at construction). Default:
        the plant's default context.
    gains : FLGains, optional
        ``K_P`` [1/s²], ``K_D`` [1/s]; ``FLGains()`` by default.
    saturate : bool
        Clip at the actuators' effort limits (non-positive or infinite limits mean unlimited).
    with_pid_integrator : bool
        True: Drake's ``InverseDynamicsController`` (with n continuous, inert integral states); False: the
        stateless ``InverseDynamics`` + ``MatrixGain`` equivalent (see the module docstring).

    Returns
    -------
    Diagram
        Named ``"drake_idc"``. Subsystems ``"state_mux"`` and ``"outer_loop"`` (u); ``"idc"``
        (InverseDynamicsController) and ``"desired_split"``, or ``"inverse_dynamics"`` and ``"to_actuation"``;
        ``"saturation"`` and ``"to_generalized"``.

    Raises
    ------
    ValueError
        On a plant that is not finalized, not fully actuated or floating, a context of another system, gains that
        are not an :class:`FLGains` of the plant's size, or a non-bool flag.
    """
    n = check_plant(nominal_plant, fully_actuated=True)
    if nominal_plant.GetFloatingBaseBodies():
        raise ValueError("nominal_plant: expected no floating base, received a plant with floating bodies")
    B = nominal_plant.MakeActuationMatrix()
    if not (np.all((B == 0.0) | (B == 1.0)) and np.all(B.sum(0) == 1.0) and np.all(B.sum(1) == 1.0)):
        raise ValueError("nominal_plant: expected an actuation matrix that is a permutation (one unit actuator per "
                         "joint)")
    if nominal_context is None:
        nominal_context = nominal_plant.CreateDefaultContext()
    else:
        try:
            nominal_plant.ValidateContext(nominal_context)
        except (RuntimeError, TypeError):
            raise ValueError(f"nominal_context: expected a Context of nominal_plant or None, "
                             f"received {nominal_context!r}") from None
    gains = FLGains() if gains is None else instance("make_drake_idc", "gains", gains, FLGains)
    kp, kd = gains.as_arrays(n)
    saturate = boolean("make_drake_idc", "saturate", saturate)
    with_pid_integrator = boolean("make_drake_idc", "with_pid_integrator", with_pid_integrator)

    builder = DiagramBuilder()
    mux = builder.AddSystem(Multiplexer([2 * n, 3 * n]))
    mux.set_name("state_mux")
    eye = np.eye(n)
    outer = builder.AddSystem(MatrixGain(np.hstack((-kp * eye, -kd * eye, kp * eye, kd * eye, eye))))
    outer.set_name("outer_loop")
    builder.Connect(mux.get_output_port(), outer.get_input_port())
    estimated_inputs, desired_inputs = [mux.get_input_port(0)], [mux.get_input_port(1)]
    if with_pid_integrator:
        idc = builder.AddSystem(InverseDynamicsController(nominal_plant, kp, np.zeros(n), kd, True, nominal_context))
        idc.set_name("idc")
        split = builder.AddSystem(Demultiplexer([2 * n, n]))
        split.set_name("desired_split")
        builder.Connect(split.get_output_port(0), idc.get_input_port_desired_state())
        builder.Connect(split.get_output_port(1), idc.get_input_port_desired_acceleration())
        estimated_inputs.append(idc.get_input_port_estimated_state())
        desired_inputs.append(split.get_input_port())
        actuation = idc.get_output_port_control()
    else:
        inverse = builder.AddSystem(InverseDynamics(nominal_plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics,
                                                    nominal_context))
        inverse.set_name("inverse_dynamics")
        to_actuation = builder.AddSystem(MatrixGain(B.T))
        to_actuation.set_name("to_actuation")
        builder.Connect(outer.get_output_port(), inverse.get_input_port_desired_acceleration())
        builder.Connect(inverse.get_output_port_generalized_force(), to_actuation.get_input_port())
        estimated_inputs.append(inverse.get_input_port_estimated_state())
        actuation = to_actuation.get_output_port()

    limits = np.array([nominal_plant.get_joint_actuator(JointActuatorIndex(i)).effort_limit()
                       for i in range(nominal_plant.num_actuators())])
    limits = np.where((limits > 0.0) & np.isfinite(limits), limits, np.inf) if saturate else np.full(n, np.inf)
    saturation = builder.AddSystem(Saturation(-limits, limits))
    saturation.set_name("saturation")
    to_generalized = builder.AddSystem(MatrixGain(B))
    to_generalized.set_name("to_generalized")
    builder.Connect(actuation, saturation.get_input_port())
    builder.Connect(saturation.get_output_port(), to_generalized.get_input_port())
    for name, ports in (("estimated_state", estimated_inputs), ("desired_state", desired_inputs)):
        exported = builder.ExportInput(ports[0], name)
        for port in ports[1:]:
            builder.ConnectInput(exported, port)
    builder.ExportOutput(saturation.get_output_port(), "actuation")
    builder.ExportOutput(to_generalized.get_output_port(), "generalized_force")
    builder.ExportOutput(outer.get_output_port(), "commanded_acceleration")
    diagram = builder.Build()
    diagram.set_name("drake_idc")
    return diagram
