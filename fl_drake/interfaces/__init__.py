"""Robot interfaces of the plant-free controller: Drake's iiwa LCM protocol (:mod:`fl_drake.interfaces.iiwa_lcm`)
and its in-process test robot, Drake's own simulated torque-only driver (:mod:`fl_drake.interfaces.iiwa_lcm_sim`)."""

from fl_drake.interfaces.dfki import DfkiPendubotController, save_trial_csv
from fl_drake.interfaces.iiwa_lcm import (
    IIWA_JOINTS,
    IiwaLcmConfig,
    IiwaLcmController,
    StatusCheck,
    StatusError,
    build_iiwa_lcm_controller,
)
from fl_drake.interfaces.iiwa_lcm_sim import (
    SIMULATED_BUS_DELAY_PERIODS,
    SIMULATED_STATUS_PERIOD_S,
    IiwaLcmRun,
    SimulatedIiwaSession,
    measure_bus_delay,
    nan_status,
    run_iiwa_lcm,
    simulated_robot_config,
)

__all__ = [
    "DfkiPendubotController",
    "save_trial_csv",
    "IIWA_JOINTS",
    "SIMULATED_BUS_DELAY_PERIODS",
    "SIMULATED_STATUS_PERIOD_S",
    "IiwaLcmConfig",
    "IiwaLcmController",
    "IiwaLcmRun",
    "SimulatedIiwaSession",
    "StatusCheck",
    "StatusError",
    "build_iiwa_lcm_controller",
    "measure_bus_delay",
    "nan_status",
    "run_iiwa_lcm",
    "simulated_robot_config",
]
