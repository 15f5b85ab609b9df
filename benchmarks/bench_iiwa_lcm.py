"""Benchmark of the iiwa over LCM (issue 16 item 2): nominal, learned and oracle through ``IIWA_STATUS`` /
``IIWA_COMMAND`` only, against Drake's own simulated torque-only driver (``BuildIiwaControl`` unchanged, on the true
iiwa, ``DrakeLcm("memq://")``, :class:`fl_drake.interfaces.SimulatedIiwaSession`).

Scenarios (``--scenarios``, all by default): ``ideal`` (exact positions, no friction), ``20bit_friction``
(``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20), friction=True)``: the simulated robot quantises the
status positions to ``2π/2**20`` rad and its true plant has the iiwa friction preset, unmodelled by every controller;
the controller is told what the plain simulation tells it -- the sensor-aware defaults of that sensor and friction)
and ``20bit_viscous`` (the same with the preset's viscous part only, Coulomb 0: which part of the friction costs).
For every scenario and seed: the per-joint RMS tracking error (true position against the reference) over the
second half of a ``--duration`` run (10 s by default; cabinet gravity compensation on, the bus's measured round-trip
delay of one 5 ms period stated), the ratios nominal/learned and learned/oracle on the moving joints 1–6 against the
issue's targets (learned/oracle <= 1.5, goal 1.2; nominal/learned >= 5 -- with a 20-bit encoder + friction the
issue asks nominal/learned >= 5), nominal/oracle (the ceiling of nominal/learned without friction; with friction the
oracle does not know it), the bus delay measured from the run (:func:`fl_drake.interfaces.measure_bus_delay`; its
actuation fit ignores the friction), for the learned controller the same run with the delay not stated
(``SensingConfig(delay_s=0)``), and for the 20-bit scenarios the encoder check (largest distance of a received
position from a multiple of the resolution, in counts, and from the true position, in counts). ``--plain`` adds,
per seed, the same scenario in the plain simulation (:func:`fl_drake.experiments.run_iiwa_tracking`) at the same
5 ms period without and with a one-period measurement delay (no cabinet there: its nominal controller also
carries its gravity error): which of the LCM path and the loop delay sets the figure. Wall time per run.

Measured (drake 1.51.1, mismatch 0.2, 10 s, seeds 0 1 2; ``docs/results/bench_iiwa_lcm.json`` from
``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_iiwa_lcm.py --plain --out docs/results/bench_iiwa_lcm.json``,
100 s wall in all), nominal/learned on the moving joints::

    scenario         seed   nominal/learned, joints 1-6            learned/oracle   nominal/learned >= 5
    ideal            0       7.97  5.47  6.45  5.85  6.85  4.68     0.89-1.03        missed
    ideal            1       5.21  3.04  7.08  4.14  1.62  5.28     0.89-1.03        missed
    ideal            2       3.22  4.15  4.91  5.18  1.93  2.80     0.89-1.03        missed
    20bit_friction   0       1.83  1.99  1.80  1.71  1.71  1.48     0.43-0.73        missed
    20bit_friction   1       2.47  2.66  2.57  2.30  2.17  1.85     0.41-0.63        missed
    20bit_friction   2       2.10  2.05  2.07  1.90  1.83  1.72     0.42-0.55        missed
    20bit_viscous    0      10.73  7.28  7.15 16.66 92.40 358.5     0.00-0.19        met
    20bit_viscous    1      11.46  4.97 12.19 19.53 75.88 80.25     0.01-0.23        missed
    20bit_viscous    2       9.28  6.55  6.91 17.33 72.41 194.4     0.00-0.19        met

* **The issue's 20-bit + friction target (nominal/learned >= 5) is missed through LCM**: 1.5–2.7 on every moving
  joint and seed. The encoder does what it says: every received position is a multiple of ``2π/2**20`` rad (within
  3e-11 counts) and within half a count of the true one at the same tick. With friction the oracle does not know
  it, so learned/oracle < 1 and nominal/oracle (0.77–1.16) is no ceiling.
* **Not the LCM path, the loop delay with the Coulomb part**: the plain simulation of the same scenario at the same
  5 ms period (``--plain``) gives nominal/learned 5.6–11.9 without a loop delay and 1.5–2.9 with a one-period
  measurement delay (the LCM robot's round trip is one period of actuation delay); viscous friction alone
  (``20bit_viscous``: the preset's viscous part, Coulomb 0) gives 5.0–358 and meets the target on seeds 0 and 2,
  so it is the Coulomb part (0.03–0.32 N·m on wrist links of 5e-4–1.2e-2 kg·m² in the reference posture) that the
  delayed loop does not learn; joint 7, which rests, is driven to 0.17–0.36 rad of error by the learned controller.
* ``ideal`` reproduces the earlier figures (learned/oracle 0.89–1.03; nominal/oracle, the ceiling, 1.7–7.5). The
  bus delay fit of ``20bit_friction`` reports actuation 0 periods: the fit leaves the friction out, not a delay.
* The learned controller with the bus delay not stated (the pairing's delay search): equal to the stated run
  (ratio 1.00) on every joint and seed of ``ideal``, within 14 % in ``20bit_friction`` and on seeds 0 and 2 of
  ``20bit_viscous``, 2.1–35× worse on seed 1 of ``20bit_viscous``: a stated 20-bit encoder brings a smoothing
  window, which turns the search off (it needs the unsmoothed acceleration), so there the delay must be stated.
  (Re-run after the search decided at every sample again, commit 184f589.)

Usage: ``python benchmarks/bench_iiwa_lcm.py [--scenarios ideal 20bit_friction 20bit_viscous] [--duration 10]
[--seeds 0 1 2] [--mismatch 0.2] [--plain] [--out PATH]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

import fl_drake  # noqa: E402
from fl_drake.config import SensingConfig  # noqa: E402
from fl_drake.experiments import IiwaTrackingConfig, run_iiwa_tracking  # noqa: E402
from fl_drake.interfaces import (  # noqa: E402
    SIMULATED_STATUS_PERIOD_S,
    measure_bus_delay,
    run_iiwa_lcm,
    simulated_robot_config,
)
from fl_drake.world import FrictionParameters  # noqa: E402

MOVING = slice(0, 6)
_IIWA_FRICTION = FrictionParameters.iiwa_default()
SCENARIOS = {"ideal": {}, "20bit_friction": {"sensing": SensingConfig(encoder_bits=20), "friction": True},
             "20bit_viscous": {"sensing": SensingConfig(encoder_bits=20), "friction": FrictionParameters(
                 viscous=_IIWA_FRICTION.viscous, coulomb=(0.0,) * len(_IIWA_FRICTION.coulomb))}}


def _tracking(scenario: str, controller: str, seed: int, mismatch: float) -> IiwaTrackingConfig:
    return IiwaTrackingConfig(controller=controller, seed=seed, mismatch=mismatch, **SCENARIOS[scenario])


def _run(scenario: str, controller: str, seed: int, mismatch: float, duration: float, stated: bool = True) -> dict:
    config = simulated_robot_config(_tracking(scenario, controller, seed, mismatch))
    if not stated:
        tracking = config.tracking
        config = replace(config, tracking=replace(tracking, sensing=replace(tracking.sensing, delay_s=0.0)))
    start = time.perf_counter()
    run = run_iiwa_lcm(config, duration)
    out = {"rms_error_rad": run.rms_error, "wall_s": time.perf_counter() - start, "delay": measure_bus_delay(run),
           "gp_points": run.num_gp_points}
    step = config.tracking.sensing.quantization_step
    if step > 0.0:
        counts = run.measured / step
        out["encoder_check_counts"] = {"off_grid_max": float(np.abs(counts - np.round(counts)).max()),
                                       "from_true_max": float(np.abs(run.measured - run.q).max() / step)}
    return out


def _plain(scenario: str, seed: int, mismatch: float, duration: float) -> dict:
    """nominal/learned of the plain simulation at the status period, without and with a one-period delay."""
    out = {}
    for label, delay in (("no_delay", 0.0), ("one_period_measurement_delay", SIMULATED_STATUS_PERIOD_S)):
        rms = {}
        for kind in ("nominal", "learned"):
            base = _tracking(scenario, kind, seed, mismatch)
            config = replace(base, period_s=SIMULATED_STATUS_PERIOD_S, duration_s=duration,
                             sensing=replace(base.sensing, delay_s=delay))
            rms[kind] = run_iiwa_tracking(config).rms_error
        out[label] = {"rms_error_rad": rms, "nominal/learned": (rms["nominal"] / rms["learned"])[MOVING]}
    return out


def _seed(scenario: str, seed: int, args: argparse.Namespace) -> dict:
    runs = {kind: _run(scenario, kind, seed, args.mismatch, args.duration) for kind in ("nominal", "learned", "oracle")}
    unstated = _run(scenario, "learned", seed, args.mismatch, args.duration, stated=False)
    rms = {kind: r["rms_error_rad"] for kind, r in runs.items()}
    ratios = {"nominal/learned": (rms["nominal"] / rms["learned"])[MOVING],
              "learned/oracle": (rms["learned"] / rms["oracle"])[MOVING],
              "nominal/oracle": (rms["nominal"] / rms["oracle"])[MOVING],
              "unstated/stated learned": (unstated["rms_error_rad"] / rms["learned"])[MOVING]}
    targets = {"learned/oracle <= 1.5": bool(np.all(ratios["learned/oracle"] <= 1.5)),
               "learned/oracle <= 1.2": bool(np.all(ratios["learned/oracle"] <= 1.2)),
               "nominal/learned >= 5": bool(np.all(ratios["nominal/learned"] >= 5.0))}
    out = {"runs": runs, "learned_delay_unstated": unstated, "ratios_moving_joints": ratios, "targets": targets}
    if args.plain:
        out["plain_simulation_at_status_period"] = _plain(scenario, seed, args.mismatch, args.duration)
    print(f"{scenario} seed {seed}: " + "; ".join(f"{k} {np.round(x, 2).tolist()}" for k, x in ratios.items()))
    if args.plain:
        plain = out["plain_simulation_at_status_period"]
        print("   plain simulation nominal/learned: " + "; ".join(
            f"{k} {np.round(x['nominal/learned'], 2).tolist()}" for k, x in plain.items()))
    return out


def main() -> None:
    """Run the benchmark and write its JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", choices=tuple(SCENARIOS), default=list(SCENARIOS))
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--mismatch", type=float, default=0.2)
    parser.add_argument("--plain", action="store_true",
                        help="also run the plain simulation at the status period, without and with a one-period delay")
    add_out_argument(parser, "iiwa_lcm.json")
    args = parser.parse_args()
    scenarios = {}
    for scenario in args.scenarios:
        seeds = {str(seed): _seed(scenario, seed, args) for seed in args.seeds}
        ratio = np.array([s["ratios_moving_joints"]["nominal/learned"] for s in seeds.values()])
        tracking = _tracking(scenario, "learned", 0, args.mismatch)
        scenarios[scenario] = {
            "sensing": {"encoder_bits": tracking.sensing.encoder_bits, "noise_std_rad": tracking.sensing.noise_std},
            "friction": None if not tracking.friction else {
                "viscous_N_m_s_per_rad": tracking.friction_parameters().viscous,
                "coulomb_N_m": tracking.friction_parameters().coulomb,
                "smoothing_velocity_rad_per_s": tracking.friction_parameters().smoothing_velocity},
            "seeds": seeds,
            "nominal/learned_min_over_seeds": ratio.min(axis=0),
            "nominal/learned >= 5 on every moving joint and seed": bool(np.all(ratio >= 5.0))}
    report = {"benchmark": "iiwa over LCM against Drake's simulated torque-only driver",
              "fl_drake": fl_drake.__version__, "python": platform.python_version(), "machine": platform.machine(),
              "duration_s": args.duration, "mismatch": args.mismatch, "status_period_s": SIMULATED_STATUS_PERIOD_S,
              "scenarios": scenarios}
    write_json(args.out, report, default=lambda x: np.asarray(x).tolist())


if __name__ == "__main__":
    main()
