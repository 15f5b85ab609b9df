"""The disturbance flags shared by ``fl-drake iiwa`` and ``fl-drake pendubot`` (internal module of the CLI)."""

from __future__ import annotations

import argparse

__all__ = ["add_disturbance_arguments", "disturbances_from_args"]


def add_disturbance_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the group "disturbances (not told to the controller)" to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A subcommand's parser.
    """
    group = parser.add_argument_group("disturbances (not told to the controller)")
    group.add_argument("--position-noise", type=float, default=0.0, help="σ of position noise [rad]")
    group.add_argument("--velocity-noise", type=float, default=0.0, help="σ of velocity-estimate noise [rad/s]")
    group.add_argument("--delay", type=float, default=0.0, help="measurement delay [s], whole periods")
    group.add_argument("--torque-noise", type=float, default=0.0, help="σ of motor torque noise [N·m]")
    group.add_argument("--torque-response", type=float, default=1.0, help="torque response factor k in (0, 2]")
    group.add_argument("--damping", type=float, default=0.0, help="extra viscous damping of every joint [N·m·s/rad]")
    group.add_argument("--coulomb", type=float, default=0.0,
                       help="Coulomb friction level f_c of every joint [N·m], the force at speed of the law "
                            "-(b q̇ + f_c (2/π) arctan(q̇/0.01)) (docs/friction.md); DFKI's cf is (2/π)·f_c")


def disturbances_from_args(args: argparse.Namespace):
    """The :class:`~fl_drake.Disturbances` of the parsed flags (seeded with ``args.seed``).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of a subcommand that called :func:`add_disturbance_arguments`.
    """
    from fl_drake.config.disturbances import Disturbances

    return Disturbances(position_noise_std=args.position_noise, velocity_noise_std=args.velocity_noise,
                        delay_s=args.delay, torque_noise_std=args.torque_noise, torque_response=args.torque_response,
                        damping=args.damping, coulomb_friction=args.coulomb, seed=args.seed)
