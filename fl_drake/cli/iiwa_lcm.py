"""``fl-drake iiwa-lcm``: the plant-free iiwa controller over Drake's iiwa LCM protocol (torque-only).

* ``--lcm-url URL --duration S``: a real driver (``drake-iiwa-driver`` in torque-only mode, or any process that
  speaks ``IIWA_STATUS`` / ``IIWA_COMMAND``). The controller waits ``--wait`` seconds for the first status, refuses
  to start if the arm is farther than ``--max-start-error`` from the task's first point, takes that status's
  ``utime`` as its clock's origin and runs in real time (Drake's ``Simulator`` at rate 1) for ``S`` seconds.
* ``--simulated-robot``: both sides in this process on ``memq://`` -- Drake's own simulated torque-only driver
  (``BuildIiwaControl``) on the true iiwa, and the controller (:class:`fl_drake.interfaces.SimulatedIiwaSession`);
  ``--compare`` runs nominal, learned and oracle through the same path and prints the per-joint ratios.

The status period (``--status-period``, 1 ms for the FRI torque-only driver; the simulated driver's 5 ms with
``--simulated-robot``) is the controller's period; ``--delay-periods`` states the bus's round-trip delay to the
controller's pairing (default 1, the delay measured on the simulated driver). ``--out DIR`` writes
``iiwa_lcm.json``; a directory it cannot write is refused before the run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from fl_drake.choices import Controller
from fl_drake.cli._output import writable_out

__all__ = ["add_parser", "run", "run_with_driver"]

_KINDS = (Controller.NOMINAL.value, Controller.LEARNED.value, Controller.ORACLE.value)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register the ``iiwa-lcm`` subcommand on ``subparsers``.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``fl-drake`` subparsers.
    """
    parser = subparsers.add_parser("iiwa-lcm", help="the iiwa controller over Drake's iiwa LCM protocol "
                                   "(torque-only), against a driver or Drake's simulated one")
    parser.add_argument("--lcm-url", default=None, help="LCM URL of the driver's bus (Drake's default; "
                        "--simulated-robot: memq://)")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds to run (10)")
    parser.add_argument("--simulated-robot", action="store_true",
                        help="run Drake's simulated torque-only driver in this process on memq://")
    parser.add_argument("--controller", choices=_KINDS, default="learned", help="controller (learned)")
    parser.add_argument("--compare", action="store_true", help="with --simulated-robot: nominal, learned, oracle")
    parser.add_argument("--mismatch", type=float, default=0.2, help="relative inertial-parameter error (0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the parameter perturbation (0)")
    parser.add_argument("--no-cabinet-gravity", action="store_true",
                        help="the robot side does not compensate gravity: send the full torque")
    parser.add_argument("--max-status-age", type=float, default=0.05, help="oldest usable status [s] (0.05)")
    parser.add_argument("--status-period", type=float, default=None,
                        help="the driver's status period [s] (0.001; --simulated-robot: 0.005)")
    parser.add_argument("--delay-periods", type=int, default=1, help="stated round-trip bus delay in periods (1)")
    parser.add_argument("--wait", type=float, default=5.0, help="real driver: seconds to wait for a status (5)")
    parser.add_argument("--max-start-error", type=float, default=0.05,
                        help="real driver: largest joint distance to the task's first point [rad] (0.05)")
    parser.add_argument("--out", type=Path, default=None, help="write iiwa_lcm.json into this directory")
    parser.set_defaults(func=run)


def _config(args: argparse.Namespace, controller: str):
    from fl_drake.config import SensingConfig
    from fl_drake.experiments import IiwaTrackingConfig
    from fl_drake.interfaces import SIMULATED_STATUS_PERIOD_S, IiwaLcmConfig

    if args.delay_periods < 0:
        raise ValueError(f"iiwa-lcm.--delay-periods: expected an int >= 0, received {args.delay_periods!r}")
    period = args.status_period
    if period is None:
        period = SIMULATED_STATUS_PERIOD_S if args.simulated_robot else 1e-3
    elif args.simulated_robot and abs(period - SIMULATED_STATUS_PERIOD_S) > 1e-12:
        raise ValueError(f"iiwa-lcm.--status-period: expected the simulated driver's {SIMULATED_STATUS_PERIOD_S:g} s "
                         f"with --simulated-robot, received {period!r}")
    tracking = IiwaTrackingConfig(controller=controller, mismatch=args.mismatch, seed=args.seed, period_s=period,
                                  sensing=SensingConfig(delay_s=args.delay_periods * period),
                                  duration_s=args.duration)
    return IiwaLcmConfig(tracking, cabinet_gravity_compensation=not args.no_cabinet_gravity,
                         max_status_age_s=args.max_status_age, status_period_s=period)


def _simulated(args: argparse.Namespace) -> dict:
    from pydrake.lcm import DrakeLcm

    from fl_drake.interfaces import SimulatedIiwaSession, measure_bus_delay

    url = args.lcm_url or "memq://"
    if not url.startswith("memq://"):
        raise ValueError(f"iiwa-lcm.--lcm-url: expected memq:// with --simulated-robot, received {url!r}")
    kinds = _KINDS if args.compare else (args.controller,)
    report = {"mode": "simulated-robot", "lcm_url": url, "duration_s": args.duration, "controllers": {}}
    for kind in kinds:
        start = time.perf_counter()
        session = SimulatedIiwaSession(_config(args, kind), DrakeLcm(url))
        session.advance_to(args.duration)
        result = session.result()
        report["controllers"][kind] = {"rms_error_rad": result.rms_error.tolist(),
                                       "gp_points": result.num_gp_points,
                                       "wall_s": time.perf_counter() - start}
        report["bus_delay"] = measure_bus_delay(result)
        report["status_period_s"] = session.controller.period_s
        print(f"{kind:>8}: RMS error per joint [mrad] " + " ".join(f"{1e3 * e:7.3f}" for e in result.rms_error))
    delay = report["bus_delay"]
    print(f"bus delay: measurement {delay['measurement_periods']} period(s), actuation {delay['actuation_periods']} "
          f"period(s) of {report['status_period_s'] * 1e3:g} ms; stated {args.delay_periods}")
    rms = {k: np.asarray(v["rms_error_rad"]) for k, v in report["controllers"].items()}
    if {"nominal", "learned", "oracle"} <= set(rms):
        moving = slice(0, 6)
        ratios = {"nominal/learned": (rms["nominal"] / rms["learned"])[moving].tolist(),
                  "learned/oracle": (rms["learned"] / rms["oracle"])[moving].tolist()}
        report["ratios_moving_joints"] = ratios
        for name, values in ratios.items():
            print(f"{name:>16} (joints 1-6): " + " ".join(f"{x:6.2f}" for x in values))
    return report


def run_with_driver(config, lcm, duration_s: float, wait_s: float = 5.0, max_start_error: float = 0.05,
                    on_listening=None) -> dict:
    """Run the LCM controller in real time against whatever speaks ``IIWA_STATUS`` on ``lcm``.

    Parameters
    ----------
    config : IiwaLcmConfig
        The controller and the protocol settings.
    lcm : DrakeLcmInterface
        The driver's bus.
    duration_s : float
        Seconds to run [s] (wall clock, Drake's ``Simulator`` at real-time rate 1).
    wait_s : float
        Seconds to wait for the first status.
    max_start_error : float
        Largest joint distance of the first status to the task's first point [rad].
    on_listening : callable, optional
        Called without arguments once the controller is subscribed, before the wait (e.g. to start a driver).

    Returns
    -------
    dict
        The report: ``mode``, ``lcm_url``, ``duration_s`` and the RMS of ``measured − desired`` per joint over the
        second half.

    Raises
    ------
    ValueError
        No status within ``wait_s``, or the arm too far from the task's start (nothing was sent).
    StatusError
        A stale or non-finite status during the run.
    """
    from drake import lcmt_iiwa_status
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.lcm import LcmInterfaceSystem

    from fl_drake.interfaces import build_iiwa_lcm_controller

    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    controller = builder.AddSystem(build_iiwa_lcm_controller(config, lcm))
    first = []
    lcm.Subscribe(config.status_channel,  # the first status only (the handler stays subscribed: keep it cheap)
                  lambda data: None if first else first.append(lcmt_iiwa_status.decode(data)))
    if on_listening is not None:
        on_listening()
    deadline = time.monotonic() + wait_s
    while True:
        lcm.HandleSubscriptions(0 if first else 20)
        if first or time.monotonic() >= deadline:
            break
    if not first:
        raise ValueError(f"iiwa-lcm.--lcm-url: expected an {config.status_channel} status within {wait_s:g} s on "
                         f"{lcm.get_lcm_url()!r}, received none")
    status = first[-1]
    q0 = np.asarray(config.tracking.trajectory.evaluate(0.0)[0])
    distance = float(np.max(np.abs(np.asarray(status.joint_position_measured, dtype=float) - q0)))
    if not distance <= max_start_error:
        raise ValueError(f"iiwa-lcm.--max-start-error: expected the arm within {max_start_error:g} rad of the "
                         f"task's first point {q0.round(3).tolist()}, received {distance:.3f} rad away")
    simulator = Simulator(builder.Build())
    controller.set_status_time_origin(simulator.get_mutable_context(), status.utime * 1e-6)
    simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    simulator.AdvanceTo(duration_s)
    logs = controller.logs(simulator.get_context())
    error = logs["measured"] - logs["desired"][:, :7]
    rms = np.sqrt(np.mean(error[error.shape[0] // 2:] ** 2, axis=0))
    print("RMS error per joint [mrad] " + " ".join(f"{1e3 * e:7.3f}" for e in rms))
    return {"mode": "driver", "lcm_url": lcm.get_lcm_url(), "duration_s": duration_s,
            "controllers": {config.tracking.controller.value: {"rms_error_rad": rms.tolist()}}}


def _real_driver(args: argparse.Namespace) -> dict:
    from pydrake.lcm import DrakeLcm

    config = _config(args, args.controller)
    lcm = DrakeLcm(args.lcm_url) if args.lcm_url else DrakeLcm()
    return run_with_driver(config, lcm, args.duration, args.wait, args.max_start_error)


def run(args: argparse.Namespace) -> int:
    """Run the controller against the chosen robot; print the RMS errors (and ratios); return 0 (3: a refused
    status stopped the run, :class:`~fl_drake.interfaces.StatusError`).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of the ``iiwa-lcm`` subcommand.
    """
    out = writable_out("iiwa-lcm", args.out)  # refused before the run
    if args.duration <= 0:
        raise ValueError(f"iiwa-lcm.--duration: expected a number > 0 [s], received {args.duration!r}")
    if args.compare and not args.simulated_robot:
        raise ValueError("iiwa-lcm.--compare: expected --simulated-robot (one controller drives a real arm), "
                         "received a real driver")
    from fl_drake.interfaces import StatusError

    try:
        report = _simulated(args) if args.simulated_robot else _real_driver(args)
    except StatusError as error:
        print(f"fl-drake iiwa-lcm: stopped: {error}", file=sys.stderr)
        return 3
    if out is not None:
        path = out / "iiwa_lcm.json"
        path.write_text(json.dumps(report, indent=2))
        print(f"wrote {path}")
    return 0
