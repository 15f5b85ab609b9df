"""The test robot of :mod:`fl_drake.interfaces.iiwa_lcm`: Drake's own simulated iiwa driver, in the same process.

:class:`SimulatedIiwaSession` holds two Diagrams on one bus (``DrakeLcm("memq://")`` by default), each with its
own ``LcmInterfaceSystem`` and ``Simulator`` -- the robot's process and the controller's, stepped in lockstep::

    robot:      true iiwa MultibodyPlant ◀─▶ BuildIiwaControl(IiwaDriver(control_mode="torque_only"))  (unchanged)
                [+ friction]  └─▶ [encoder] ─▶ status positions
                                                 │ IIWA_STATUS            ▲ IIWA_COMMAND
    controller:                                  ▼                        │
                build_iiwa_lcm_controller(config, lcm) + LcmInterfaceSystem(lcm)

The robot's world (optional, from the tracking config as in :func:`~fl_drake.diagrams.build_tracking_diagram`;
:mod:`fl_drake.interfaces._iiwa_lcm_world`): ``sensing``'s encoder quantises (and ``noise_std`` corrupts) the status
positions, ``friction`` adds unmodelled joint friction to the true plant. The two sides meet through LCM messages
only. The driver's controller plant is a second iiwa from :func:`fl_drake.models.add_iiwa7` (the true model: its
gravity compensation is exact, as a well-calibrated cabinet's).
One period k: the robot advances to ``t_k`` and publishes its status, the bus delivers it, the controller advances
to ``t_k`` and publishes ``τ_k`` computed from that status, the bus delivers it, and so on.

**Measured with drake 1.51.1** (``tests/test_iiwa_lcm.py``, :func:`measure_bus_delay`):

* Drake's simulated driver publishes ``IIWA_STATUS`` every 5 ms (``kIiwaLcmStatusPeriod``) even with
  ``lcm_status_period=0.001`` (``BuildIiwaControl`` and ``ApplyDriverConfig`` alike): the controller runs at 5 ms
  against it (:data:`SIMULATED_STATUS_PERIOD_S`), the true plant steps at the same period.
* The status the controller reads at its tick ``t_k`` is the plant's state at ``t_k`` (no measurement delay); the
  command it sends at ``t_k`` reaches the driver after the plant's update at ``t_k`` (Drake runs a subscriber's
  update after the periodic updates of the same time), so it acts on ``[t_{k+1}, t_{k+2})``: the bus adds one period
  of round-trip delay (:data:`SIMULATED_BUS_DELAY_PERIODS`), stated to the controller as
  ``SensingConfig(delay_s=Tc)`` by :func:`simulated_robot_config`. (In one Diagram with one ``LcmInterfaceSystem``
  it is two periods: the status published at ``t_k`` also arrives after the controller's updates of ``t_k``.)
* Over 10 s (``benchmarks/bench_iiwa_lcm.py``, ideal sensing, mismatch 0.2, seeds 0–4, joints 1–6): learned/oracle
  0.89–1.03 on every joint and seed; nominal/learned 1.6–8.1, equal to nominal/oracle within 6 % -- with the
  cabinet compensating gravity the nominal model's error is its inertial error only, and the one-period delay sets
  the oracle's floor, so nominal/oracle (the ceiling) is below 5 on 2–4 joints of every seed. With the delay not
  stated (``delay_s = 0``) the pairing's delay search finds it (the learned run equals the stated one on every joint
  and seed); with a stated coarse encoder the search is off, and an unstated delay then costs up to 35×: state it.
* With a 20-bit encoder and the iiwa friction preset (``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20),
  friction=True)``; ``benchmarks/bench_iiwa_lcm.py``, 10 s, seeds 0–2): every received position is a multiple of
  ``2π/2**20`` rad within half a count of the true one at the same tick; nominal/learned is 1.5–2.7 on joints 1–6,
  below the issue's 5 on every joint and seed. The plain simulation at the same 5 ms period gives 5.6–11.9 without
  a loop delay and 1.5–2.9 with a one-period one; the preset's viscous part alone gives 5.0–358 through LCM: the
  Coulomb part under the one-period round trip is what is not learned.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.manipulation import BuildIiwaControl, IiwaDriver
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem
from pydrake.systems.primitives import VectorLogSink

from fl_drake import _validation as v
from fl_drake._blas import single_threaded_blas
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.interfaces._iiwa_lcm_world import RobotWorld, add_robot_world, check_world
from fl_drake.interfaces.iiwa_lcm import IiwaLcmConfig, IiwaLcmController, build_iiwa_lcm_controller
from fl_drake.models import add_iiwa7

__all__ = ["SIMULATED_BUS_DELAY_PERIODS", "SIMULATED_STATUS_PERIOD_S", "IiwaLcmRun", "SimulatedIiwaSession",
           "measure_bus_delay", "nan_status", "run_iiwa_lcm", "simulated_robot_config"]

SIMULATED_STATUS_PERIOD_S = 0.005
"""Status period of Drake 1.51.1's simulated driver [s] (measured: it ignores ``lcm_status_period``)."""

SIMULATED_BUS_DELAY_PERIODS = 1
"""Round-trip delay the in-process bus adds, in controller periods (measured by :func:`measure_bus_delay`)."""


def simulated_robot_config(tracking: TrackingDiagramConfig, **overrides: object) -> IiwaLcmConfig:
    """``tracking`` at the simulated driver's status period with the bus's delay stated, as an IiwaLcmConfig.

    Parameters
    ----------
    tracking : TrackingDiagramConfig
        The controller and the simulated robot's world (its period is replaced by the status period, its
        ``sensing.delay_s`` by the bus's delay; ``sensing``'s resolution and noise and ``friction`` are what the
        robot applies, see :class:`SimulatedIiwaSession`).
    **overrides
        Other :class:`IiwaLcmConfig` fields (``cabinet_gravity_compensation``, ``max_status_age_s``, ...).

    Raises
    ------
    ValueError
        If ``tracking.sensing.delay_s`` is not 0: the bus's round trip is the simulated robot's only delay.
    """
    v.instance("simulated_robot_config", "tracking", tracking, TrackingDiagramConfig)
    if tracking.sensing.delay_s != 0.0:
        raise v.fail("simulated_robot_config", "tracking.sensing.delay_s", "0 s (the simulated robot's only delay "
                     "is the bus's, stated here)", tracking.sensing.delay_s)
    tc = SIMULATED_STATUS_PERIOD_S
    sensing = replace(tracking.sensing, delay_s=SIMULATED_BUS_DELAY_PERIODS * tc)
    return IiwaLcmConfig(replace(tracking, period_s=tc, sensing=sensing), status_period_s=tc, **overrides)


@dataclass(frozen=True)
class IiwaLcmRun:
    """One run of the LCM controller against the simulated driver.

    Attributes
    ----------
    t : numpy.ndarray
        (N,) controller ticks [s].
    q : numpy.ndarray
        (N, 7) true joint positions at the ticks [rad].
    v : numpy.ndarray
        (N, 7) true joint velocities at the ticks [rad/s].
    q_desired : numpy.ndarray
        (N, 7) the controller's reference at the ticks [rad].
    measured : numpy.ndarray
        (N, 7) the positions the controller read from the status at the ticks [rad].
    command : numpy.ndarray
        (N, 7) the torque sent at the ticks [N·m] (without the nominal gravity when the cabinet compensates).
    rms_error : numpy.ndarray
        (7,) RMS tracking error per joint over the second half of the run [rad].
    num_gp_points : int
        Points in the learner's GP at the end (0 without a learner).
    controller : IiwaLcmController
        The controller Diagram used.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_desired: np.ndarray
    measured: np.ndarray
    command: np.ndarray
    rms_error: np.ndarray
    num_gp_points: int
    controller: IiwaLcmController




class SimulatedIiwaSession:
    """Drake's simulated torque-only iiwa and the LCM controller, two Simulators on one bus, stepped in lockstep.

    The robot's world comes from ``config.tracking`` as :func:`~fl_drake.diagrams.build_tracking_diagram` builds it
    (:mod:`fl_drake.interfaces._iiwa_lcm_world`): ``sensing``'s resolution and noise quantise and corrupt the
    status positions (a :class:`~fl_drake.world.JointEncoder` seeded by ``seed``; ``sensing.delay_s`` is the bus's
    delay stated to the controller, not applied again), ``friction`` adds unmodelled joint friction to the true
    plant; ``disturbances``, a ``payload``, another true model or plant time step are refused.

    Parameters
    ----------
    config : IiwaLcmConfig
        The controller (e.g. :func:`simulated_robot_config`); its status period must be the simulated driver's
        (:data:`SIMULATED_STATUS_PERIOD_S`).
    lcm : DrakeLcmInterface, optional
        The bus; default a fresh ``DrakeLcm("memq://")``.

    Attributes
    ----------
    controller : IiwaLcmController
        The controller Diagram (its own Simulator: :attr:`controller_context`).
    plant : MultibodyPlant
        The true plant (discrete at the status period) in the robot's Diagram.
    world : RobotWorld
        The robot's encoder and friction systems (None where ideal / frictionless).

    Raises
    ------
    ValueError
        For a status period other than the simulated driver's, or a world field it cannot apply (named).
    """

    def __init__(self, config: IiwaLcmConfig, lcm: DrakeLcmInterface | None = None) -> None:
        v.instance("SimulatedIiwaSession", "config", config, IiwaLcmConfig)
        if abs(config.status_period_s - SIMULATED_STATUS_PERIOD_S) > 1e-12:
            raise v.fail("SimulatedIiwaSession", "config.status_period_s",
                         f"the simulated driver's {SIMULATED_STATUS_PERIOD_S:g} s", config.status_period_s)
        check_world("SimulatedIiwaSession", config.tracking, config.status_period_s)
        self._lcm = DrakeLcm("memq://") if lcm is None else lcm
        self._period = config.status_period_s
        self.controller = build_iiwa_lcm_controller(config, self._lcm)
        robot = DiagramBuilder()
        self.plant = robot.AddNamedSystem("plant", MultibodyPlant(self._period))
        instance = add_iiwa7(self.plant)
        self.plant.Finalize()
        self._controller_plant = MultibodyPlant(0.0)  # the driver keeps a reference only: alive with the session
        add_iiwa7(self._controller_plant)
        self._controller_plant.Finalize()
        BuildIiwaControl(robot, self._lcm, self.plant, instance,
                         IiwaDriver(control_mode="torque_only", lcm_status_period=0.001), self._controller_plant)
        self.world: RobotWorld = add_robot_world(robot, self.plant, instance, config.tracking, self._period)
        robot.AddNamedSystem("lcm_interface", LcmInterfaceSystem(self._lcm))
        self._state_log = robot.AddNamedSystem("log_plant_state", VectorLogSink(14, self._period))
        robot.Connect(self.plant.get_state_output_port(instance), self._state_log.get_input_port())
        self._robot = robot.Build()
        self._status_publisher = self._robot.GetSubsystemByName(
            f"{self.plant.GetModelInstanceName(instance)}_iiwa_status_publisher")
        side = DiagramBuilder()
        side.AddNamedSystem("lcm_interface", LcmInterfaceSystem(self._lcm))
        side.AddNamedSystem("iiwa_lcm_controller", self.controller)
        self._side = side.Build()
        self._robot_sim, self._side_sim = Simulator(self._robot), Simulator(self._side)
        q0, v0, _ = config.tracking.trajectory.evaluate(0.0)
        robot_context = self._robot_sim.get_mutable_context()
        self.plant.SetPositionsAndVelocities(self.plant.GetMyMutableContextFromRoot(robot_context), instance,
                                             np.concatenate((q0, v0)))
        self._status_publisher.ForcedPublish(self._status_publisher.GetMyContextFromRoot(robot_context))
        self._lcm.HandleSubscriptions(0)  # the status at t = 0 is in the controller's subscriber at Initialize
        with single_threaded_blas():
            self._robot_sim.Initialize()
            self._side_sim.Initialize()
        self._lcm.HandleSubscriptions(0)
        self._steps = 0

    @property
    def lcm(self) -> DrakeLcmInterface:
        """The bus."""
        return self._lcm

    @property
    def time(self) -> float:
        """The last tick reached [s]."""
        return self._steps * self._period

    @property
    def controller_context(self):
        """The root context of the controller's Diagram (for ``controller.controller.gp(context)``)."""
        return self._side_sim.get_context()

    def step(self, publish_after_status: lcmt_iiwa_status | None = None, robot_silent: bool = False) -> None:
        """One period: the robot reaches the next tick and publishes, then the controller does.

        Parameters
        ----------
        publish_after_status : lcmt_iiwa_status, optional
            A message published on the status channel after the robot's (the controller reads it instead).
        robot_silent : bool
            The robot does not advance (its status goes stale).

        Raises
        ------
        StatusError
            When the controller refuses the status it reads.
        """
        self._steps += 1
        t = self._steps * self._period
        with single_threaded_blas():
            if not robot_silent:
                self._robot_sim.AdvanceTo(t)
            if publish_after_status is not None:
                self._lcm.Publish(self.controller.config.status_channel, publish_after_status.encode())
            self._lcm.HandleSubscriptions(0)
            self._side_sim.AdvanceTo(t)
            self._lcm.HandleSubscriptions(0)

    def advance_to(self, t: float) -> None:
        """Step until the tick ``t`` (rounded to whole periods).

        Parameters
        ----------
        t : float
            The last tick to reach [s].
        """
        for _ in range(self._steps, int(round(t / self._period))):
            self.step()

    def result(self) -> IiwaLcmRun:
        """The logs so far and the RMS error per joint over the second half."""
        logs = self.controller.logs(self._side_sim.get_context())
        log = self._state_log.FindLog(self._robot_sim.get_context())
        n = min(len(logs["t"]), len(log.sample_times()))
        q = log.data().T[:n, :7].copy()
        velocity = log.data().T[:n, 7:].copy()
        q_desired = logs["desired"][:n, :7]
        t = logs["t"][:n]
        half = t >= 0.5 * t[-1]
        rms = np.sqrt(np.mean((q[half] - q_desired[half]) ** 2, axis=0))
        gp = self.controller.controller.gp(self._side_sim.get_context())
        return IiwaLcmRun(t=t, q=q, v=velocity, q_desired=q_desired, measured=logs["measured"][:n],
                          command=logs["command"][:n], rms_error=rms,
                          num_gp_points=0 if gp is None else int(gp.n_samples), controller=self.controller)


def run_iiwa_lcm(config: IiwaLcmConfig, duration_s: float, lcm: DrakeLcmInterface | None = None) -> IiwaLcmRun:
    """Run ``config``'s controller through LCM only against Drake's simulated torque-only driver.

    Parameters
    ----------
    config : IiwaLcmConfig
        The controller (e.g. :func:`simulated_robot_config`).
    duration_s : float
        Simulated time [s], > 0 (whole periods).
    lcm : DrakeLcmInterface, optional
        The bus; default a fresh ``DrakeLcm("memq://")``.

    Returns
    -------
    IiwaLcmRun
        Logs at the controller ticks and the per-joint RMS error.

    Raises
    ------
    StatusError
        When the controller refuses a status.
    """
    duration = v.positive("run_iiwa_lcm", "duration_s", duration_s, unit="s")
    session = SimulatedIiwaSession(config, lcm)
    session.advance_to(duration)
    return session.result()


def nan_status(utime: int, q: np.ndarray) -> lcmt_iiwa_status:
    """An ``lcmt_iiwa_status`` of 7 joints with the given positions (NaN allowed) and zeros elsewhere.

    Parameters
    ----------
    utime : int
        The message's time stamp [us].
    q : array_like
        (7,) ``joint_position_measured`` [rad].
    """
    message = lcmt_iiwa_status()
    message.utime, message.num_joints = int(utime), 7
    zeros = [0.0] * 7
    message.joint_position_measured = [float(x) for x in q]
    for name in ("joint_velocity_estimated", "joint_position_commanded", "joint_position_ipo",
                 "joint_torque_measured", "joint_torque_commanded", "joint_torque_external"):
        setattr(message, name, list(zeros))
    return message


def measure_bus_delay(run: IiwaLcmRun) -> dict[str, object]:
    """The delays the bus added in a run, in controller periods, from its logs.

    ``measurement_periods``: the shift d minimising ``max |measured[k] − q[k − d]|`` (the status read at tick k is
    the plant's state of tick k − d), ``measurement_error`` that minimum [rad]. ``actuation_periods``: the shift a
    minimising the RMS of ``M(q_j) (v_{j+1} − v_j)/Tc + C(q_j, v_j) v_j − command[j − a]`` on the true model (the
    command that explains the plant's step ``j → j + 1``; the driver adds the gravity), ``actuation_residuals`` those
    RMS values [N·m] for a = 0, 1, 2.

    Parameters
    ----------
    run : IiwaLcmRun
        A run of :func:`run_iiwa_lcm` (of the true iiwa; the driver's gravity is the true model's).
    """
    errors = [float(np.abs(run.measured[d:] - run.q[:len(run.q) - d]).max()) for d in range(3)]
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    h = float(run.t[1] - run.t[0])
    explained = []
    for j in range(len(run.t) - 1):
        plant.SetPositionsAndVelocities(context, np.concatenate((run.q[j], run.v[j])))
        tau = plant.CalcInverseDynamics(context, (run.v[j + 1] - run.v[j]) / h, forces)
        explained.append(tau)  # gravity is the driver's: M v̇ + C v = command
    explained = np.asarray(explained)
    residuals = []
    for a in range(3):
        rows = np.arange(2, len(explained))
        residuals.append(float(np.sqrt(np.mean((explained[rows] - run.command[rows - a]) ** 2))))
    return {"measurement_periods": int(np.argmin(errors)), "measurement_error": min(errors),
            "actuation_periods": int(np.argmin(residuals)), "actuation_residuals": residuals}
