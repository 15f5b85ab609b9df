"""The plant-free iiwa controller on Drake's iiwa LCM protocol: :func:`build_iiwa_lcm_controller`.

The Diagram (no ports; the one ``LcmInterfaceSystem(lcm)`` is the caller's, as for Drake's ``BuildIiwaControl``)::

    IIWA_STATUS ─▶ status_subscriber ─▶ status_receiver ─(position_measured, time_measured)─▶ status_check
                                                                                                  │ measured_position
                                                                                                  ▼
    IIWA_COMMAND ◀─ command_publisher ◀─ command_sender ◀─ [− ĝ(q̂), cabinet] ◀─ torque ─ controller (plant-free)

* **Torque-only.** ``IiwaCommandSender(7, kTorqueOnly)``: the command has ``num_joints = 0`` (no positions) and
  ``num_torques = 7``; its ``utime`` echoes the status the torque was computed from.
* **Timing.** The controller (:func:`~fl_drake.controller.build_iiwa_controller`) runs at the status period
  (``config.tracking.period_s`` == :attr:`IiwaLcmConfig.status_period_s`); at each of its ticks ``t_k`` it samples
  the *latest received* status, and the command publisher sends ``τ_k`` at the same tick. Its clock is the robot's:
  a status is ``t_k − (utime·1e-6 − origin)`` seconds old at tick ``t_k`` (``origin`` = 0 when both run on the same
  clock, as in the in-process simulation; see :meth:`IiwaLcmController.set_status_time_origin`). The bus adds a
  round-trip delay (status → controller → command → robot): state it in whole periods in
  ``config.tracking.sensing.delay_s`` so that the pairing matches each measured acceleration with the torque that
  caused it (:func:`fl_drake.interfaces.measure_bus_delay` measures it on Drake's simulated driver).
* **Refusals.** A status older than ``max_status_age_s``, a status more than one period ahead of the
  controller's clock, no status at all (Drake's
  receiver outputs zeros and ``utime = 0`` before the first message) or a non-finite position or time raise
  :class:`StatusError` from the tick that reads it -- before the estimator, the pairing or the learner update, so
  nothing is learned from it.
* **Cabinet gravity compensation.** The KUKA cabinet in torque mode, and Drake's simulated driver (with its own
  controller plant), add their gravity model ``g_cab(q)`` to the commanded torque. With
  ``cabinet_gravity_compensation`` the command leaves out the controller's nominal gravity: ``τ_cmd = τ − ĝ(q̂)``
  (``ĝ`` from a C++ ``InverseDynamics`` in gravity-compensation mode on the nominal plant context, at the same
  estimated position ``q̂`` the FL law used, so ``τ_cmd = M̂(q̂)u + Ĉ(q̂, q̂̇)q̂̇ + ε``). How ε absorbs the difference:
  the pairing records the controller's own torque τ (with ĝ), the robot applies ``τ − ĝ + g_cab``, so its target is
  ``Y = τ − ID_nom(q, q̇, q̈) = (M − M̂)q̈ + (C − Ĉ)q̇ + (g − g_cab)``: the inertial error of the nominal model plus
  the error of the *cabinet's* gravity model (zero for Drake's driver on the true plant; the payload or tool the
  cabinet does not know about on a real arm), which the GP learns like any other residual. Our own gravity error
  ``g − ĝ`` no longer appears: the cabinet removed it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status
from pydrake.lcm import DrakeLcmInterface
from pydrake.manipulation import IiwaCommandSender, IiwaControlMode, IiwaStatusReceiver
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.lcm import LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import Adder, Gain, VectorLogSink

from fl_drake import _validation as v
from fl_drake.controller.iiwa_controller import IiwaController, build_iiwa_controller
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig

__all__ = ["IIWA_JOINTS", "IiwaLcmConfig", "IiwaLcmController", "StatusCheck", "StatusError",
           "build_iiwa_lcm_controller"]

IIWA_JOINTS = 7
"""Joints of the iiwa status and command messages."""

_TOLERANCE_S = 1e-9
"""Seconds of round-off allowed on a status age (utime is in whole microseconds)."""


class StatusError(RuntimeError):
    """A refused ``lcmt_iiwa_status``: stale, from the future, missing or non-finite (the run stops)."""


@dataclass(frozen=True)
class IiwaLcmConfig:
    """How the plant-free iiwa controller meets Drake's iiwa LCM driver (see the module docstring).

    Parameters
    ----------
    tracking : TrackingDiagramConfig
        The controller (an :class:`~fl_drake.experiments.IiwaTrackingConfig` too): controller kind, nominal model,
        gains, trajectory, learning; its ``period_s`` must be ``status_period_s`` and its ``sensing.delay_s`` the
        bus's round-trip delay (or 0: the pairing's delay search finds it). On a real robot its world fields
        (``friction``, ``disturbances``, ``payload``) mean nothing; fl_drake's simulated robot
        (:class:`~fl_drake.interfaces.SimulatedIiwaSession`) applies ``sensing``'s encoder and ``friction`` and
        refuses the others.
    cabinet_gravity_compensation : bool
        The robot side adds its own gravity compensation (the KUKA cabinet in torque mode, Drake's simulated
        driver): the command leaves out the nominal gravity torque.
    max_status_age_s : float
        The oldest status the controller uses [s], > 0 (default 50 ms).
    status_period_s : float
        The driver's status period [s], > 0: 1 ms for the torque-only FRI driver; Drake 1.51.1's simulated driver
        publishes every 5 ms (``kIiwaLcmStatusPeriod``) whatever its ``lcm_status_period`` says.
    status_channel, command_channel : str
        LCM channels (``IIWA_STATUS``, ``IIWA_COMMAND``).
    """

    tracking: TrackingDiagramConfig
    cabinet_gravity_compensation: bool = True
    max_status_age_s: float = 0.05
    status_period_s: float = 1e-3
    status_channel: str = "IIWA_STATUS"
    command_channel: str = "IIWA_COMMAND"

    def __post_init__(self) -> None:
        o = "IiwaLcmConfig"
        v.instance(o, "tracking", self.tracking, TrackingDiagramConfig)
        object.__setattr__(self, "cabinet_gravity_compensation",
                           v.boolean(o, "cabinet_gravity_compensation", self.cabinet_gravity_compensation))
        object.__setattr__(self, "max_status_age_s", v.positive(o, "max_status_age_s", self.max_status_age_s,
                                                                unit="s"))
        period = v.positive(o, "status_period_s", self.status_period_s, unit="s")
        object.__setattr__(self, "status_period_s", period)
        if abs(self.tracking.period_s - period) > 1e-12:
            raise v.fail(o, "tracking.period_s", f"the status period {period:g} s", self.tracking.period_s)
        if self.max_status_age_s < period:
            raise v.fail(o, "max_status_age_s", f">= the status period {period:g} s", self.max_status_age_s)
        for name in ("status_channel", "command_channel"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise v.fail(o, name, "a non-empty channel name", getattr(self, name))
        if self.status_channel == self.command_channel:
            raise v.fail(o, "command_channel", f"a channel other than {self.status_channel!r}", self.command_channel)


class StatusCheck(LeafSystem):
    """Pass the latest status's positions to the controller, or stop the run with a :class:`StatusError`.

    Ports
    -----
    input ``position_measured`` : (7,) [rad], from ``IiwaStatusReceiver``.
    input ``time_measured`` : (1,) [s], the status's ``utime`` · 1e-6.
    output ``measured_position`` : (7,) [rad], live (direct feedthrough): the same positions once checked.

    Parameters
    ----------
    max_age_s : float
        The oldest status accepted at a tick [s], > 0.
    future_tolerance_s : float
        How far ahead of the controller's clock a status may be [s], >= 0 (a real bus's jitter: one period).

    Notes
    -----
    The check runs whenever the output is evaluated: by the command publisher at a tick (the torque) and by the
    controller's updates of that tick (estimator, pairing), which come after it -- a refused status raises before
    anything is learned from it. The context's numeric parameter ``status_time_origin`` [s] is the robot-clock
    time of the controller's t = 0 (:meth:`set_status_time_origin`).
    """

    def __init__(self, max_age_s: float, future_tolerance_s: float = 0.0) -> None:
        super().__init__()
        self._max_age = v.positive("StatusCheck", "max_age_s", max_age_s, unit="s")
        self._ahead = v.positive("StatusCheck", "future_tolerance_s", future_tolerance_s, allow_zero=True, unit="s")
        self._position = self.DeclareVectorInputPort("position_measured", IIWA_JOINTS)
        self._time = self.DeclareVectorInputPort("time_measured", 1)
        self._origin = self.DeclareNumericParameter(BasicVector([0.0]))
        self._output = self.DeclareVectorOutputPort("measured_position", IIWA_JOINTS, self._calc)

    @property
    def max_age_s(self) -> float:
        """The oldest status accepted [s]."""
        return self._max_age

    def get_position_measured_input_port(self):
        """Input port ``position_measured`` (7) [rad]."""
        return self._position

    def get_time_measured_input_port(self):
        """Input port ``time_measured`` (1) [s]."""
        return self._time

    def get_measured_position_output_port(self):
        """Output port ``measured_position`` (7) [rad]."""
        return self._output

    def set_status_time_origin(self, context: Context, origin_s: float) -> None:
        """Set the robot-clock time of the controller's t = 0.

        Parameters
        ----------
        context : Context
            This system's own context.
        origin_s : float
            ``utime · 1e-6`` at the controller's t = 0 [s].
        """
        origin = v.real("StatusCheck", "origin_s", origin_s, unit="s")
        context.get_mutable_numeric_parameter(self._origin).SetAtIndex(0, origin)

    def _calc(self, context: Context, output: BasicVector) -> None:
        q = self._position.Eval(context)
        stamp = float(self._time.Eval(context)[0])
        t = context.get_time()
        if not math.isfinite(stamp) or not np.isfinite(q).all():
            raise StatusError(f"StatusCheck: expected a finite lcmt_iiwa_status at t = {t:.6f} s, received "
                              f"utime {stamp * 1e6!r} us, joint_position_measured {q.tolist()}")
        if stamp == 0.0 and not q.any():
            raise StatusError(f"StatusCheck: expected an lcmt_iiwa_status by t = {t:.6f} s, received none "
                              "(the receiver's zeros)")
        age = t - (stamp - context.get_numeric_parameter(self._origin).GetAtIndex(0))
        if age > self._max_age + _TOLERANCE_S:
            raise StatusError(f"StatusCheck: expected a status at most {self._max_age:g} s old at t = {t:.6f} s, "
                              f"received one {age:.6f} s old (utime {round(stamp * 1e6)} us)")
        if age < -self._ahead - _TOLERANCE_S:
            raise StatusError(f"StatusCheck: expected a status at or before t = {t:.6f} s, received one from "
                              f"{-age:.6f} s later (utime {round(stamp * 1e6)} us)")
        output.SetFromVector(q)


class IiwaLcmController(Diagram):
    """The plant-free iiwa controller between an ``IIWA_STATUS`` subscriber and an ``IIWA_COMMAND`` publisher.

    A Diagram without ports (named ``"iiwa_lcm_controller"``); build it with :func:`build_iiwa_lcm_controller`
    and add it, with one ``LcmInterfaceSystem(lcm)``, to the caller's Diagram.

    Parameters
    ----------
    config : IiwaLcmConfig
        The controller and the protocol settings.
    lcm : DrakeLcmInterface
        The bus (e.g. ``DrakeLcm("memq://")`` in process, ``DrakeLcm()`` on the robot's network).
    log : bool
        Record what is read and sent at every tick (:meth:`logs`; 42 doubles a tick: ~1.2 MB per minute at 1 kHz).

    Attributes
    ----------
    controller : IiwaController
        The plant-free controller (subsystem ``"controller"``): ``gp(context)``, ``get_output_port(name)``.
    config : IiwaLcmConfig
        The configuration used (its tracking config resolved).
    """

    def __init__(self, config: IiwaLcmConfig, lcm: DrakeLcmInterface, log: bool = True) -> None:
        super().__init__()
        v.instance("IiwaLcmController", "config", config, IiwaLcmConfig)
        v.instance("IiwaLcmController", "lcm", lcm, DrakeLcmInterface)
        controller = build_iiwa_controller(config.tracking)
        if controller.num_positions != IIWA_JOINTS:
            raise v.fail("IiwaLcmConfig", "tracking", f"a model of {IIWA_JOINTS} joints (the iiwa's)",
                         f"{controller.num_positions} joints")
        period = controller.period_s
        builder = DiagramBuilder()
        subscriber = builder.AddNamedSystem("status_subscriber", LcmSubscriberSystem.Make(
            config.status_channel, lcmt_iiwa_status, lcm, use_cpp_serializer=True))
        receiver = builder.AddNamedSystem("status_receiver", IiwaStatusReceiver(IIWA_JOINTS))
        builder.Connect(subscriber.get_output_port(), receiver.get_input_port())
        check = builder.AddNamedSystem("status_check", StatusCheck(config.max_status_age_s, period))
        builder.Connect(receiver.get_position_measured_output_port(), check.get_position_measured_input_port())
        builder.Connect(receiver.get_time_measured_output_port(), check.get_time_measured_input_port())
        builder.AddNamedSystem("controller", controller.diagram)
        builder.Connect(check.get_measured_position_output_port(), controller.get_measured_position_input_port())
        torque = controller.get_torque_output_port()
        if config.cabinet_gravity_compensation:
            torque = self._without_gravity(builder, controller, torque)
        sender = builder.AddNamedSystem("command_sender", IiwaCommandSender(IIWA_JOINTS, IiwaControlMode.kTorqueOnly))
        builder.Connect(torque, sender.get_torque_input_port())
        builder.Connect(receiver.get_time_measured_output_port(), sender.get_time_input_port())
        publisher = builder.AddNamedSystem("command_publisher", LcmPublisherSystem.Make(
            config.command_channel, lcmt_iiwa_command, lcm, publish_period=period, use_cpp_serializer=True))
        builder.Connect(sender.get_output_port(), publisher.get_input_port())
        self._loggers = {}
        logged = (("measured", check.get_measured_position_output_port()),
                  ("desired", controller.get_output_port("desired_state")),
                  ("command", torque), ("torque", controller.get_torque_output_port()))
        for name, port in logged if v.boolean("IiwaLcmController", "log", log) else ():
            self._loggers[name] = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
            builder.Connect(port, self._loggers[name].get_input_port())
        builder.BuildInto(self)
        self.set_name("iiwa_lcm_controller")
        self.controller: IiwaController = controller
        self.config = IiwaLcmConfig(controller.config, config.cabinet_gravity_compensation, config.max_status_age_s,
                                    config.status_period_s, config.status_channel, config.command_channel)
        self._check, self._command = check, torque
        self._subscriber = subscriber

    @staticmethod
    def _without_gravity(builder: DiagramBuilder, controller: IiwaController, torque):
        """``τ − ĝ(q̂)``: the nominal gravity at the law's estimated position, by C++ blocks."""
        n = IIWA_JOINTS
        gravity = builder.AddNamedSystem("nominal_gravity", InverseDynamics(
            controller.nominal_plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation,
            controller.nominal_context))
        builder.Connect(controller.get_output_port("estimated_state"), gravity.get_input_port_estimated_state())
        negate = builder.AddNamedSystem("minus_gravity", Gain(-1.0, n))
        builder.Connect(gravity.get_output_port_generalized_force(), negate.get_input_port())
        adder = builder.AddNamedSystem("command_torque", Adder(2, n))
        builder.Connect(torque, adder.get_input_port(0))
        builder.Connect(negate.get_output_port(), adder.get_input_port(1))
        return adder.get_output_port()

    @property
    def status_check(self) -> StatusCheck:
        """The ``status_check`` system."""
        return self._check

    @property
    def status_subscriber(self) -> LcmSubscriberSystem:
        """The ``status_subscriber`` system (Drake's ``LcmSubscriberSystem`` of ``lcmt_iiwa_status``)."""
        return self._subscriber

    @property
    def period_s(self) -> float:
        """The controller's period = the status period [s]."""
        return self.controller.period_s

    def logs(self, root_context: Context) -> dict[str, np.ndarray]:
        """What the controller read and sent at its ticks: ``t`` (N,) [s] and (N, size) arrays.

        ``measured`` (7, the checked status positions [rad]), ``desired`` (21, the reference ``(q_d, q̇_d, q̈_d)``),
        ``torque`` (7, the controller's torque τ [N·m]) and ``command`` (7, the torque sent: ``τ − ĝ(q̂)`` when the
        cabinet compensates gravity). Loggers sample at the ticks, before the tick's updates.

        Parameters
        ----------
        root_context : Context
            The root context of the simulation that ran (a Diagram containing this one, or this Diagram's own).
        """
        if not self._loggers:
            raise ValueError("IiwaLcmController.logs: expected a controller built with log=True, received log=False")
        out = {}
        for name, logger in self._loggers.items():
            log = logger.FindLog(root_context)
            out["t"] = log.sample_times().copy()
            out[name] = log.data().T.copy()
        return out

    def set_status_time_origin(self, root_context: Context, origin_s: float) -> None:
        """Set the robot-clock time [s] at which the controller's clock reads 0 (a real driver's ``utime`` epoch).

        Parameters
        ----------
        root_context : Context
            A root context of a Diagram containing this one (or this Diagram's own).
        origin_s : float
            ``utime · 1e-6`` of the status that starts the run, minus the controller's start time.
        """
        try:
            context = self._check.GetMyMutableContextFromRoot(root_context)
        except RuntimeError:
            context = self.GetMutableSubsystemContext(self._check, root_context)
        self._check.set_status_time_origin(context, origin_s)


def build_iiwa_lcm_controller(config: IiwaLcmConfig | TrackingDiagramConfig, lcm: DrakeLcmInterface, *,
                              log: bool = True) -> IiwaLcmController:
    """The plant-free iiwa controller on ``IIWA_STATUS`` / ``IIWA_COMMAND`` (see the module docstring).

    Parameters
    ----------
    config : IiwaLcmConfig or TrackingDiagramConfig
        The protocol settings and the controller; a bare tracking config (e.g. an
        :class:`~fl_drake.experiments.IiwaTrackingConfig`) takes the defaults of :class:`IiwaLcmConfig` with its
        own period as the status period.
    lcm : DrakeLcmInterface
        The bus. Add one ``LcmInterfaceSystem(lcm)`` to the Diagram that holds the result.
    log : bool
        Record what is read and sent at every tick (:meth:`IiwaLcmController.logs`).

    Returns
    -------
    IiwaLcmController
        A Diagram without ports.

    Raises
    ------
    ValueError
        For a config that does not fit (period other than the status period, a model other than 7 joints).
    """
    if isinstance(config, TrackingDiagramConfig):
        config = IiwaLcmConfig(config, status_period_s=config.period_s)
    v.instance("build_iiwa_lcm_controller", "config", config, (IiwaLcmConfig, TrackingDiagramConfig))
    return IiwaLcmController(config, lcm, log=log)
