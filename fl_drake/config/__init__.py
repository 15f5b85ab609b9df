"""The shared, composed configurations of fl_drake -- one per concept, used by both robots.

* :class:`SensingConfig` -- what the user states about the position sensors (resolution, noise, delay), and the rule
  that turns it into estimator and GP-noise defaults;
* :class:`EstimatorConfig` -- how positions are differentiated into the a-posteriori samples;
* :class:`ResidualLearningConfig` -- how one residual GP learns (training pairs, dataset, kernel, scaling);
* :class:`Disturbances` -- what a real robot brings that the controller is *not* told about (noise, delay, torque
  response and noise, friction, rotor inertia, torque pulses, scaled true-plant parameters); it never changes the
  sensor-aware defaults;
* :class:`Payload` -- a payload the *true* iiwa picks up during a run;
* :class:`SinusoidalTrajectoryConfig` -- the fully actuated task's desired motion.

The experiment configs (:class:`fl_drake.IiwaTrackingConfig`, :class:`fl_drake.PendubotSwingUpConfig`) hold these
instead of copying their fields. Every choice is an enum of :mod:`fl_drake.choices`; every config is frozen and
rejects a wrong type or value with a ``ValueError`` naming the config, the field, the expected and the received
value.
"""

from fl_drake.config.disturbances import Disturbances, ParameterScaling, TorquePulse, random_torque_pulses
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.learning import ResidualLearningConfig
from fl_drake.config.payload import Payload
from fl_drake.config.sensing import SensingConfig
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig

__all__ = [
    "Disturbances",
    "EstimatorConfig",
    "ParameterScaling",
    "Payload",
    "ResidualLearningConfig",
    "SensingConfig",
    "SinusoidalTrajectoryConfig",
    "TorquePulse",
    "random_torque_pulses",
]
