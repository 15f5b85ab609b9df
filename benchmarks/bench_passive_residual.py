"""Where the GP-only loop's ε_u goes wrong: its error along the *next* plan against its error on its own data.

For each seed and robot, the paper's loop (:meth:`~fl_drake.experiments.PendubotSwingUpConfig.paper`, 30 %) runs its
first trial; ε_u is then fitted on that trial's samples twice -- the plain squared-exponential GP of the paper and
the GP with the passive row's basis (``OfflineLearningConfig.passive_basis``) -- and each plans trial 2. Measured
at the knots of each new plan (x, q̈_a of the planning model) against the true ε_u (the true model's passive
acceleration minus the nominal one's, same (x, q̈_a)): the RMS and max error, the GP part's variance ratio
(1 = no data), and the same error on the training samples. Writes JSON (``--out``)::

    python benchmarks/bench_passive_residual.py [--seeds 10] [--robot default|dfki_c0] [--out FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _common import add_out_argument, write_json  # noqa: E402

from fl_drake.choices import PendubotModel, values  # noqa: E402
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig  # noqa: E402
from fl_drake.experiments.pendubot_session import PendubotLearningSession  # noqa: E402
from fl_drake.experiments.pendubot_trial import run_swingup_trial  # noqa: E402
from fl_drake.models import PendubotParameters  # noqa: E402
from fl_drake.planning.residual_dynamics import PendubotDynamics  # noqa: E402


def _true_error(true: PendubotParameters, nominal: PendubotParameters, X: np.ndarray) -> np.ndarray:
    """ε_u of the true model at (m, 5) inputs (q, q̇, q̈_a) [rad/s²]."""
    s = X[:, :4].T
    return (PendubotDynamics(true).passive_acceleration_prediction(s, X[:, 4])
            - PendubotDynamics(nominal).passive_acceleration_prediction(s, X[:, 4]))


def measure(seed: int, robot: str, basis: bool) -> dict:
    """One seed: trial 1 of the paper's loop, ε_u fitted with or without the basis, the error along plan 2."""
    true = PendubotParameters.named(robot)
    base = PendubotSwingUpConfig.paper(seed=seed, true_parameters=true, max_iterations=2)
    config = dataclasses.replace(base, offline=dataclasses.replace(base.offline, passive_basis=basis))
    session = PendubotLearningSession(config)
    trial = session.trial_config()
    record, learned = run_swingup_trial(trial, session.trial_duration_s)
    first = session.finish_record(record, learned, session.config.true_parameters)
    row = {"seed": seed, "robot": robot, "basis": basis, "trial_1_success": bool(first.success)}
    if first.success or session.done:
        return row
    nominal = session.nominal_parameters
    gp = session._passive_gp  # noqa: SLF001 -- the benchmark reads the loop's fitted ε_u
    data = session._data.gp  # noqa: SLF001
    plan = session._next.plan  # noqa: SLF001
    X_plan = np.column_stack([plan.states.T, plan.state_derivatives[2]])
    err_plan = gp.predict(X_plan)[:, 0] - _true_error(config.resolved().true_parameters, nominal, X_plan)
    ratio, _ = gp.variance_ratio_with_gradient(X_plan)
    X_data = np.column_stack([data.q, data.qd, data.qdd[:, 0]])
    err_data = gp.predict(X_data)[:, 0] - _true_error(config.resolved().true_parameters, nominal, X_data)
    row.update(plan_rms=float(np.sqrt(np.mean(err_plan**2))), plan_max=float(np.max(np.abs(err_plan))),
               data_rms=float(np.sqrt(np.mean(err_data**2))), variance_ratio_max=float(np.max(ratio)),
               variance_ratio_mean=float(np.mean(ratio)),
               true_rms_on_plan=float(np.sqrt(np.mean(_true_error(config.resolved().true_parameters, nominal,
                                                                  X_plan) ** 2))))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--robot", choices=values(PendubotModel), default=str(PendubotModel.DEFAULT))
    add_out_argument(parser, "bench_passive_residual.json")
    args = parser.parse_args()
    rows = []
    for seed in range(args.seeds):
        for basis in (False, True):
            t0 = time.perf_counter()
            row = measure(seed, args.robot, basis)
            rows.append(row)
            print({k: (round(val, 4) if isinstance(val, float) else val) for k, val in row.items()},
                  f"({time.perf_counter() - t0:.0f} s)", flush=True)
    write_json(args.out, {"robot": args.robot, "mismatch": 0.3, "rows": rows})


if __name__ == "__main__":
    main()
