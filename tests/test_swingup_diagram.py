"""The swing-up trial builder: nominal plant from parameters, named systems and ports, disturbance stages, bad input."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from fl_drake.config import SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.diagrams.swingup import SwingUpTrialConfig, build_swingup_diagram, nominal_pendubot_plant
from fl_drake.experiments.pendubot_learning import nominal_parameters
from fl_drake.experiments.pendubot_settings import TrialSettings
from fl_drake.learning import OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.planning.stabilization import FeedbackSchedule


def _dynamics(plant: MultibodyPlant, context, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    plant.SetPositionsAndVelocities(context, x)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcMassMatrix(context), plant.CalcInverseDynamics(context, np.zeros(2), forces)


@pytest.mark.parametrize("seed", [0, 3])
def test_nominal_plant_from_parameters_has_the_perturbed_contexts_dynamics(seed):
    true = PendubotParameters()
    perturbed = MultibodyPlant(0.0)
    add_pendubot(perturbed, true)
    perturbed.Finalize()
    context = perturbed.CreateDefaultContext()
    perturb_inertial_parameters(perturbed, context, 0.3, seed, distribution="signs")
    rebuilt, rebuilt_context = nominal_pendubot_plant(nominal_parameters(true, 0.3, seed, "signs"))
    rng = np.random.default_rng(seed)
    for _ in range(5):
        x = np.r_[rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5, 5, 2)]
        M_ref, n_ref = _dynamics(perturbed, context, x)
        M, n = _dynamics(rebuilt, rebuilt_context, x)
        assert np.allclose(M, M_ref, rtol=1e-12, atol=1e-14)
        assert np.allclose(n, n_ref, rtol=1e-11, atol=1e-12)
    assert not np.allclose(M_ref, _dynamics(*nominal_pendubot_plant(true), x)[0])  # the mismatch is there


def _schedule(duration: float = 0.5) -> FeedbackSchedule:
    times = np.linspace(0.0, duration, 11)
    zeros = np.zeros((times.size, 4))
    gains = np.tile(np.array([[[20.0, 0.0, 5.0, 0.0]]]), (times.size, 1, 1))
    return FeedbackSchedule(times=times, states=zeros, commands=np.zeros((times.size, 1)),
                            torques=np.zeros((times.size, 1)), gains=gains, goal_state=np.zeros(4),
                            goal_gain=gains[-1])


def _config(**changes) -> SwingUpTrialConfig:
    params = PendubotParameters()
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5))
    return SwingUpTrialConfig(**{"true_parameters": params, "nominal_parameters": params, "schedule": _schedule(),
                                 "actuated_gp": gp, **changes})


def test_trial_config_holds_the_shared_settings_resolved():
    stated = TrialSettings(sensing=SensingConfig(encoder_bits=16))
    config = _config(settings=stated)
    assert config.settings == stated.resolved() and config.settings.estimator.smoothing_window is not None
    # what the builder reads are the settings' own objects
    assert config.period_s == stated.period_s and config.sensing is config.settings.sensing
    assert config.estimator is config.settings.estimator and config.actuated is config.settings.actuated
    with pytest.raises(TypeError):
        SwingUpTrialConfig(PendubotParameters(), PendubotParameters(), _schedule())  # keyword arguments only


def test_systems_are_named_ports_exported_and_loggers_returned():
    trial = build_swingup_diagram(_config())
    names = {s.get_name() for s in trial.diagram.GetSystems()}
    assert {"plant", "encoder", "controller", "to_actuators"} <= names
    inside = {s.get_name() for s in trial.controller.diagram.GetSystems()}
    assert {"estimator", "stabilizer", "law", "pairing", "learner", "query", "to_joints"} <= inside
    assert trial.diagram.get_name() == "swingup"
    for port, size in (("plant_state", 4), ("torque", 2), ("reference_state", 4)):
        assert trial.diagram.GetOutputPort(port).size() == size
    assert set(trial.loggers) == {"state", "measured", "torque", "residual", "command", "reference", "saturated"}
    assert set(trial.controller.learners) == {"actuated"}
    plain = build_swingup_diagram(_config(actuated_gp=None))
    assert plain.learner is None and plain.target is None and not plain.controller.learners
    assert "zero_residual" in {s.get_name() for s in plain.controller.diagram.GetSystems()}


@pytest.mark.parametrize("delay_steps", [0, 2])
def test_a_stated_delay_shifts_the_pairing_by_its_periods(delay_steps):
    trial = build_swingup_diagram(_config(settings=TrialSettings(sensing=SensingConfig(delay_s=delay_steps * 1e-3))))
    assert trial.encoder.delay_steps == delay_steps
    assert trial.target.config.lag == trial.estimator.lag + delay_steps


def test_trial_config_pickles():
    config = _config(settings=TrialSettings(sensing=SensingConfig(encoder_bits=16)),
                     disturbances=Disturbances(torque_noise_std=0.1))
    again = pickle.loads(pickle.dumps(config))
    assert again.settings == config.settings and again.disturbances == config.disturbances
    assert np.array_equal(again.schedule.gains, config.schedule.gains)


def test_disturbance_stages_are_wired_on_the_true_plant_only():
    d = Disturbances(torque_noise_std=0.2, velocity_noise_std=0.1, delay_s=0.002, damping=0.05,
                     rotor_inertia=1e-4, gear_ratio=6.0, plant_scaling={"m2": 1.2})
    trial = build_swingup_diagram(_config(disturbances=d))
    names = {s.get_name() for s in trial.diagram.GetSystems()}
    assert {"torque_noise", "velocity_noise", "measurement_delay", "disturbance_friction",
            "actuation_padding"} <= names
    # reflected inertia gr² Ir on both joints of the true plant, not on the controller's nominal plant
    context = trial.plant.CreateDefaultContext()
    q = np.array([0.3, 0.7])
    trial.plant.SetPositions(context, q)
    scaled = MultibodyPlant(0.0)
    base = PendubotParameters()
    pivot = base.I2 + base.m2 * base.lc2**2  # DFKI's "m2": m2 × 1.2 at fixed r2 and fixed inertia about the joint
    add_pendubot(scaled, PendubotParameters(m2=1.2 * base.m2, I2=pivot - 1.2 * base.m2 * base.lc2**2))
    scaled.Finalize()
    scaled_context = scaled.CreateDefaultContext()
    scaled.SetPositions(scaled_context, q)
    expected = scaled.CalcMassMatrix(scaled_context) + 36.0 * 1e-4 * np.eye(2)
    assert np.allclose(trial.plant.CalcMassMatrix(context), expected, rtol=1e-9)
    nominal_context = trial.nominal_plant.CreateDefaultContext()
    trial.nominal_plant.SetPositions(nominal_context, q)
    assert np.allclose(trial.nominal_plant.CalcMassMatrix(nominal_context),
                       _dynamics(*nominal_pendubot_plant(PendubotParameters()), np.r_[q, 0, 0])[0])


def test_bad_trial_config_is_rejected():
    with pytest.raises(ValueError, match="TrialSettings.period_s"):
        _config(settings=TrialSettings(period_s="1e-3"))
    with pytest.raises(ValueError, match="SwingUpTrialConfig.settings"):
        _config(settings=None)
    with pytest.raises(ValueError, match="SwingUpTrialConfig.schedule"):
        _config(schedule=None)
    with pytest.raises(ValueError, match="SwingUpTrialConfig.actuated_gp"):
        _config(actuated_gp=OnlineGaussianProcess(3, 1, SquaredExponentialKernel((1.0,) * 3)))
    with pytest.raises(ValueError, match="delay_s"):
        _config(disturbances=Disturbances(delay_s=0.0015))
    with pytest.raises(ValueError, match="config"):
        build_swingup_diagram("trial")


def _policy(actuated_gp, passive_gp):
    from fl_drake.experiments.pendubot_policy import SwingUpPolicy
    from fl_drake.planning.plan import SwingUpPlan

    times = np.linspace(0.0, 0.5, 11)
    plan = SwingUpPlan(times=times, states=np.zeros((4, 11)), inputs=np.zeros((1, 11)), cost=0.0, solve_time=0.0,
                       solver="none", attempts=(), torques=np.zeros((1, 11)))
    return SwingUpPolicy(plan=plan, schedule=_schedule(), actuated_gp=actuated_gp, passive_gp=passive_gp,
                         nominal_parameters=PendubotParameters())


def test_a_trial_states_what_it_relearns_and_a_policy_replay_relearns_eps_a_only():
    """ε_a online (with learn_online and a GP), never ε_u or the plan: the statement, the built learner, the policy."""
    assert _config().relearns == {"eps_a": True, "eps_u": False, "plan": False}
    assert _config(learn_online=False).relearns == {"eps_a": False, "eps_u": False, "plan": False}
    assert _config(actuated_gp=None).relearns["eps_a"] is False
    assert build_swingup_diagram(_config()).learner.learns
    assert not build_swingup_diagram(_config(learn_online=False)).learner.learns
    assert not any("passive" in name or "eps_u" in name for name in SwingUpTrialConfig.__dataclass_fields__)
    # A replay of a saved policy (run_policy_trial builds this config): its ε_u GP does not enter the trial.
    X = np.random.default_rng(1).normal(size=(8, 5))
    actuated = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5))
    passive = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5))
    passive.add_batch(X, np.cos(X[:, :1]))
    policy = _policy(actuated, passive)
    online, frozen = policy.trial_config(), policy.trial_config(learn_online=False)
    assert online.relearns == {"eps_a": True, "eps_u": False, "plan": False} and not frozen.relearns["eps_a"]
    assert online.schedule is policy.schedule and online.actuated_gp is policy.actuated_gp
    from fl_drake.experiments.pendubot_policy import run_policy_trial

    with pytest.warns(UserWarning):
        run_policy_trial(policy, duration_s=0.05)
    assert passive.n_samples == 8 and np.array_equal(passive.X, X)  # ε_u untouched by the replay
