"""The true robot's side: encoder, noise, torque response, pulses, friction (docs/friction.md), plant disturbances."""

from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.joint_friction import FrictionParameters, JointFriction
from fl_drake.world.noise_source import GaussianNoiseSource
from fl_drake.world.torque_pulses import TorquePulses
from fl_drake.world.torque_response import TorqueResponse

__all__ = [
    "FrictionParameters",
    "GaussianNoiseSource",
    "JointEncoder",
    "JointFriction",
    "TorquePulses",
    "TorqueResponse",
]
