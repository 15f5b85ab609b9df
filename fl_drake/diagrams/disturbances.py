"""Wiring of :class:`~fl_drake.config.disturbances.Disturbances` into a builder's diagram, one function per stage.

Each function adds *named* systems to a ``DiagramBuilder`` and returns the output port the builder connects on in
place of the one it passed in; with ``Disturbances()`` it adds nothing and returns that same port, so the builders'
diagrams stay as they are. Where they go in the loop (one control period Tc)::

    plant ─state─▶ encoder ─q─▶ [measurement: delay d, + position noise] ─▶ estimator ─(q, q̇)─▶ [+ velocity noise]
      ▲                                                                                              │
      │ applied generalized force ◀── [friction(b, f_c) + pulses + extra]  ◀── plant state           ▼
      └──── actuation ◀── [padding to the true plant's actuators] ◀── [torque response + torque noise] ◀── τ_des

=========================================  ==========================================================================
stage                                      systems (names)
=========================================  ==========================================================================
:func:`add_measurement_disturbances`       ``measurement_delay`` (an ideal :class:`~fl_drake.world.JointEncoder`
                                           with ``delay_steps = d`` on the positions), ``position_noise`` +
                                           ``position_noise_adder``
:func:`add_velocity_noise`                 ``velocity_noise`` + ``velocity_noise_adder`` (noise on the q̇ half)
:func:`add_actuation_disturbances`         ``torque_response`` (a :class:`~fl_drake.world.TorqueResponse`) or
                                           ``torque_noise_adder``, ``torque_noise``; ``actuation_padding``
:func:`add_generalized_force_disturbances` ``disturbance_friction``, ``torque_pulses``, ``generalized_force_adder``
=========================================  ==========================================================================

Why the delay is a JointEncoder and not Drake's ``DiscreteTimeDelay``: the latter updates in the discrete phase and
starts from a zero buffer; read by a discrete plant's step (unrestricted phase) at ``t_k`` it gives the sample of
step ``k − d − 1`` and zeros for the first d + 1 steps (measured). The encoder samples in the unrestricted phase,
holds within the step and repeats the oldest sample at the start, which is DFKI's delay (``x_values[-n]``, ``x0``
until enough samples exist).

Noise streams: position 1, velocity 2, torque 3 of :class:`~fl_drake.world.noise_source.GaussianNoiseSource`
with ``Disturbances.seed``.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Adder, MatrixGain

from fl_drake import _validation as v
from fl_drake.config.disturbances import Disturbances
from fl_drake.config.sensing import SensingConfig
from fl_drake.world._friction_law import DEFAULT_SMOOTHING_VELOCITY
from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.joint_friction import FrictionParameters, JointFriction
from fl_drake.world.noise_source import GaussianNoiseSource
from fl_drake.world.plant_disturbances import ROTOR_ACTUATOR_SUFFIX
from fl_drake.world.torque_pulses import TorquePulses
from fl_drake.world.torque_response import TorqueResponse

__all__ = [
    "POSITION_NOISE_STREAM",
    "TORQUE_NOISE_STREAM",
    "VELOCITY_NOISE_STREAM",
    "add_actuation_disturbances",
    "add_generalized_force_disturbances",
    "add_measurement_disturbances",
    "add_velocity_noise",
    "friction_parameters",
]

POSITION_NOISE_STREAM = 1
VELOCITY_NOISE_STREAM = 2
TORQUE_NOISE_STREAM = 3


def _check(builder: object, port: object, disturbances: object, port_name: str) -> Disturbances:
    if not isinstance(builder, DiagramBuilder):
        raise ValueError(f"builder: expected a DiagramBuilder, received {builder!r}")
    if not isinstance(port, OutputPort):
        raise ValueError(f"{port_name}: expected an OutputPort, received {port!r}")
    if not isinstance(disturbances, Disturbances):
        raise ValueError(f"disturbances: expected a Disturbances, received {disturbances!r}")
    return disturbances


def _noise(builder: DiagramBuilder, name: str, std: np.ndarray, period: float, seed: int, stream: int,
           signal: OutputPort) -> OutputPort:
    source = builder.AddSystem(GaussianNoiseSource(tuple(std), period, seed, stream))
    source.set_name(name)
    adder = builder.AddSystem(Adder(2, std.size))
    adder.set_name(name + "_adder")
    builder.Connect(signal, adder.get_input_port(0))
    builder.Connect(source.get_noise_output_port(), adder.get_input_port(1))
    return adder.get_output_port()


def add_measurement_disturbances(builder: DiagramBuilder, measured_position: OutputPort, disturbances: Disturbances,
                                 period_s: float) -> OutputPort:
    """Delay the measured positions by ``delay_s`` and add position noise (in that order, as DFKI does).

    During step k the returned port gives ``m_{max(k − d, 0)} + σ_q ⊙ z_k`` where m is ``measured_position``
    (the encoder's output), ``d = disturbances.delay_steps(period_s)`` and z_k the ``position_noise`` source's
    sample of step k.

    Parameters
    ----------
    builder : DiagramBuilder
        The builder of the diagram.
    measured_position : OutputPort
        The encoder's ``measured_position`` (n) [rad].
    disturbances : Disturbances
        ``delay_s``, ``position_noise_std`` (n), ``seed``.
    period_s : float
        Control period Tc [s].

    Returns
    -------
    OutputPort
        Connect to the estimator's ``measured_position`` input (``measured_position`` itself when neither is set).

    Raises
    ------
    ValueError
        ``Disturbances.delay_s`` not a whole number of periods; ``Disturbances.position_noise_std`` of the wrong size.
    """
    d = _check(builder, measured_position, disturbances, "measured_position")
    period = v.positive("add_measurement_disturbances", "period_s", period_s, unit="s")
    n = measured_position.size()
    steps = d.delay_steps(period)
    std = d.per_joint("position_noise_std", n)
    port = measured_position
    if steps > 0:
        delay = builder.AddSystem(JointEncoder(n, SensingConfig(delay_s=steps * period), num_velocities=0,
                                               period_s=period))
        delay.set_name("measurement_delay")
        builder.Connect(port, delay.get_plant_state_input_port())
        port = delay.get_measured_position_output_port()
    if np.any(std > 0.0):
        port = _noise(builder, "position_noise", std, period, d.seed, POSITION_NOISE_STREAM, port)
    return port


def add_velocity_noise(builder: DiagramBuilder, estimated_state: OutputPort, disturbances: Disturbances,
                       period_s: float) -> OutputPort:
    """Add velocity noise to the velocity half of an estimated state ``(q, q̇)``.

    During step k the returned port gives ``(q̂_k, q̂̇_k + σ_v ⊙ z_k)``, z_k the ``velocity_noise`` source's
    sample of step k (its first n elements have σ = 0).

    Parameters
    ----------
    builder : DiagramBuilder
        The builder of the diagram.
    estimated_state : OutputPort
        The estimator's ``estimated_state`` (2n) [rad, rad/s].
    disturbances : Disturbances
        ``velocity_noise_std`` (n), ``seed``.
    period_s : float
        Control period Tc [s].

    Returns
    -------
    OutputPort
        Connect wherever ``estimated_state`` went (controller, stabilizer, residual target, learner query).
    """
    d = _check(builder, estimated_state, disturbances, "estimated_state")
    period = v.positive("add_velocity_noise", "period_s", period_s, unit="s")
    size = estimated_state.size()
    if size % 2:
        raise ValueError(f"estimated_state: expected an output port of size 2n, received size {size}")
    std = d.per_joint("velocity_noise_std", size // 2)
    if not np.any(std > 0.0):
        return estimated_state
    return _noise(builder, "velocity_noise", np.concatenate([np.zeros(size // 2), std]), period, d.seed,
                  VELOCITY_NOISE_STREAM, estimated_state)


def add_actuation_disturbances(builder: DiagramBuilder, commanded_torque: OutputPort, plant: MultibodyPlant,
                               disturbances: Disturbances, period_s: float,
                               torque_limits: float | tuple[float, ...] | None = None) -> OutputPort:
    """Motor torque response and torque noise on the command, then zero padding to the true plant's actuators.

    During step k the motor torque is ``τ_k = clip(τ_{k−1} + k_r (τ_des,k − τ_{k−1}) + σ_τ ⊙ z_k, ±τ_max)`` (see
    :class:`~fl_drake.world.TorqueResponse`), the motor limit τ_max applied after response and noise as DFKI
    does; with ``k_r = 1`` and infinite limits it is ``τ_des,k + σ_τ ⊙ z_k`` (an ``Adder``). If the true plant has
    rotor-only actuators (:func:`~fl_drake.world.plant_disturbances.add_rotor_actuators`) their inputs are held at 0 by
    ``actuation_padding`` (``[I; 0]``).

    Parameters
    ----------
    builder : DiagramBuilder
        The builder of the diagram.
    commanded_torque : OutputPort
        The controller's saturated actuation (m) [N·m], in the true plant's order of its first m actuators.
    plant : MultibodyPlant
        The true plant (finalized); its actuators beyond the first m must be rotor-only ones.
    disturbances : Disturbances
        ``torque_response`` (m), ``torque_noise_std`` (m), ``seed``.
    period_s : float
        Control period Tc [s].
    torque_limits : float or tuple of float, optional
        Motor limits τ_max (m) [N·m], > 0 (``math.inf`` = none); None = the effort limits of the plant's first m
        actuators. Used only when the torque response or the torque noise is active.

    Returns
    -------
    OutputPort
        Connect to ``plant.get_actuation_input_port()``.
    """
    d = _check(builder, commanded_torque, disturbances, "commanded_torque")
    period = v.positive("add_actuation_disturbances", "period_s", period_s, unit="s")
    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ValueError(f"plant: expected a finalized MultibodyPlant, received {plant!r}")
    m, total = commanded_torque.size(), plant.get_actuation_input_port().size()
    actuators = [plant.get_joint_actuator(a) for a in plant.GetJointActuatorIndices()]
    ordered = sorted(actuators, key=lambda a: a.input_start())
    if total < m or any(not a.name().endswith(ROTOR_ACTUATOR_SUFFIX) for a in ordered[m:]):
        raise ValueError(f"commanded_torque: expected the size of the plant's model actuators ({total} actuators, "
                         f"rotor-only ones excluded), received size {m}")
    response = d.per_joint("torque_response", m)
    std = d.per_joint("torque_noise_std", m)
    if torque_limits is None:
        torque_limits = tuple(a.effort_limit() for a in ordered[:m])
    try:
        clipping = bool(np.any(np.isfinite(np.asarray(torque_limits, dtype=float))))
    except (TypeError, ValueError):
        clipping = True  # TorqueResponse names the bad value
    port = commanded_torque
    noisy = bool(np.any(std > 0.0))
    if np.any(response != 1.0) or (noisy and clipping):
        motor = builder.AddSystem(TorqueResponse(m, tuple(response), period, torque_limits))
        motor.set_name("torque_response")
        builder.Connect(port, motor.get_commanded_torque_input_port())
        if noisy:
            source = builder.AddSystem(GaussianNoiseSource(tuple(std), period, d.seed, TORQUE_NOISE_STREAM))
            source.set_name("torque_noise")
            builder.Connect(source.get_noise_output_port(), motor.get_torque_noise_input_port())
        port = motor.get_motor_torque_output_port()
    elif noisy:
        port = _noise(builder, "torque_noise", std, period, d.seed, TORQUE_NOISE_STREAM, port)
    if total > m:
        padding = builder.AddSystem(MatrixGain(np.vstack([np.eye(m), np.zeros((total - m, m))])))
        padding.set_name("actuation_padding")
        builder.Connect(port, padding.get_input_port())
        port = padding.get_output_port()
    return port


def friction_parameters(disturbances: Disturbances, num_velocities: int) -> FrictionParameters | None:
    """The friction of ``disturbances`` as :class:`~fl_drake.world.FrictionParameters` (the same law), or None.

    ``viscous = damping``, ``coulomb = coulomb_friction`` (scalars broadcast to ``num_velocities``),
    ``smoothing_velocity = coulomb_smoothing_velocity`` (None = 0.01 rad/s), ``allow_negative=True`` (the benchmark
    sweeps energy-injecting values).

    Parameters
    ----------
    disturbances : Disturbances
        ``damping`` [N·m·s/rad], ``coulomb_friction`` [N·m], ``coulomb_smoothing_velocity`` [rad/s].
    num_velocities : int
        nv of the true plant, >= 1.

    Returns
    -------
    FrictionParameters or None
        None when both damping and Coulomb friction are 0 on every joint.

    Raises
    ------
    ValueError
        ``Disturbances.damping`` or ``Disturbances.coulomb_friction`` a tuple of another length than nv.
    """
    if not isinstance(disturbances, Disturbances):
        raise ValueError(f"disturbances: expected a Disturbances, received {disturbances!r}")
    nv = v.integer("friction_parameters", "num_velocities", num_velocities, 1)
    b = disturbances.per_joint("damping", nv)
    f_c = disturbances.per_joint("coulomb_friction", nv)
    if not (np.any(b != 0.0) or np.any(f_c != 0.0)):
        return None
    v_s = disturbances.coulomb_smoothing_velocity
    return FrictionParameters(tuple(b), tuple(f_c), DEFAULT_SMOOTHING_VELOCITY if v_s is None else v_s,
                              allow_negative=True)


def add_generalized_force_disturbances(builder: DiagramBuilder, plant: MultibodyPlant, disturbances: Disturbances,
                                       extra: OutputPort | None = None) -> OutputPort | None:
    """Viscous + Coulomb friction from the plant state and torque pulses, summed with ``extra``.

    During step k the returned port gives ``−(b ⊙ v_k + f_c ⊙ s(v_k / v_s)) + Σ pulses(t_k) + extra_k``, the
    friction by the one law (``s = (2/π) arctan``, :func:`friction_parameters`, ``docs/friction.md``).

    Parameters
    ----------
    builder : DiagramBuilder
        The builder of the diagram.
    plant : MultibodyPlant
        The true plant (finalized, already added to ``builder``); its state feeds the friction.
    disturbances : Disturbances
        ``damping`` (nv), ``coulomb_friction`` (nv), ``coulomb_smoothing_velocity``, ``pulses``.
    extra : OutputPort, optional
        A generalized force (nv) the builder already applies (e.g. the iiwa's stated friction).

    Returns
    -------
    OutputPort or None
        Connect to ``plant.get_applied_generalized_force_input_port()``; ``extra`` itself when no disturbance adds a
        force, None when there is nothing to connect.
    """
    if not isinstance(builder, DiagramBuilder):
        raise ValueError(f"builder: expected a DiagramBuilder, received {builder!r}")
    if not isinstance(disturbances, Disturbances):
        raise ValueError(f"disturbances: expected a Disturbances, received {disturbances!r}")
    if not isinstance(plant, MultibodyPlant) or not plant.is_finalized():
        raise ValueError(f"plant: expected a finalized MultibodyPlant, received {plant!r}")
    nq, nv = plant.num_positions(), plant.num_velocities()
    if extra is not None and (not isinstance(extra, OutputPort) or extra.size() != nv):
        raise ValueError(f"extra: expected None or an OutputPort of size {nv} (nv), received {extra!r}")
    params = friction_parameters(disturbances, nv)
    ports = [] if extra is None else [extra]
    if params is not None:
        friction = builder.AddSystem(JointFriction(nq, params, nv))
        friction.set_name("disturbance_friction")
        builder.Connect(plant.get_state_output_port(), friction.get_plant_state_input_port())
        ports.append(friction.get_generalized_force_output_port())
    if disturbances.pulses:
        pulses = builder.AddSystem(TorquePulses(nv, disturbances.pulses))
        pulses.set_name("torque_pulses")
        ports.append(pulses.get_generalized_force_output_port())
    if len(ports) <= 1:
        return ports[0] if ports else None
    adder = builder.AddSystem(Adder(len(ports), nv))
    adder.set_name("generalized_force_adder")
    for i, port in enumerate(ports):
        builder.Connect(port, adder.get_input_port(i))
    return adder.get_output_port()
