"""Tests of fl_drake.residual.gp_residual_learner: learning in a Diagram, per-context datasets, ports."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig

PERIOD = 0.01


def x_of_t(t):
    return np.array([np.sin(t), np.cos(1.3 * t)])


def f(x):
    return np.array([np.sin(x[0]) + 0.5 * x[1], x[0] * x[1]])


class TrajectorySource(LeafSystem):
    """x(t) on output 0, y = f(x(t)) on output 1."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("x", 2, lambda c, o: o.SetFromVector(x_of_t(c.get_time())))
        self.DeclareVectorOutputPort("y", 2, lambda c, o: o.SetFromVector(f(x_of_t(c.get_time()))))


def make_gp(capacity=150):
    return OnlineGaussianProcess(2, 2, SquaredExponentialKernel((0.7, 0.7), 1.0), GPConfig(capacity=capacity))


def build(gp, config=None):
    """Diagram: source feeds training_input, query and training_target; training_valid is exported."""
    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(gp, config or ResidualLearnerConfig(period_s=PERIOD)))
    src = builder.AddSystem(TrajectorySource())
    builder.Connect(src.get_output_port(0), learner.get_training_input_input_port())
    builder.Connect(src.get_output_port(0), learner.get_query_input_port())
    builder.Connect(src.get_output_port(1), learner.get_training_target_input_port())
    builder.ExportInput(learner.get_training_valid_input_port(), "valid")
    builder.ExportOutput(learner.get_prediction_output_port(), "prediction")
    return builder.Build(), learner


def start(diagram, valid=1.0):
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, [valid])
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    return simulator


def test_learns_f_along_the_trajectory():
    gp = make_gp()
    diagram, learner = build(gp)
    sim = start(diagram)
    sim.AdvanceTo(3.0)
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    learned = learner.gp_in(ctx)
    # AdvanceTo(T) processes the ticks t_k < T (the tick at T belongs to the next step): 300 samples here,
    # the window keeps the last 150.
    assert learned.n_samples == 150
    assert gp.n_samples == 0  # the gp passed in is never mutated
    # Held prediction = prediction at the query of the last processed tick (t = T - period).
    t_last = 3.0 - PERIOD
    np.testing.assert_allclose(diagram.get_output_port(0).Eval(sim.get_context()), f(x_of_t(t_last)), atol=1e-3)
    np.testing.assert_allclose(
        diagram.get_output_port(0).Eval(sim.get_context()), learned.predict(x_of_t(t_last)), rtol=1e-9
    )
    for t in (1.7, 2.33, 2.91):  # test points on the trajectory covered by the window, between the samples
        np.testing.assert_allclose(learned.predict(x_of_t(t)), f(x_of_t(t)), atol=1e-3)


def test_fresh_contexts_are_independent():
    gp = make_gp()
    diagram, learner = build(gp)
    fed, starved = start(diagram, valid=1.0), start(diagram, valid=0.0)
    for t in (0.5, 1.0, 1.5):  # interleave the two simulations
        fed.AdvanceTo(t)
        starved.AdvanceTo(t)
    gp_fed = learner.gp_in(learner.GetMyContextFromRoot(fed.get_context()))
    gp_starved = learner.gp_in(learner.GetMyContextFromRoot(starved.get_context()))
    assert gp_fed is not gp_starved
    assert gp_fed.n_samples == 150 and gp_starved.n_samples == 0
    np.testing.assert_array_equal(diagram.get_output_port(0).Eval(starved.get_context()), np.zeros(2))
    third = diagram.CreateDefaultContext()  # a new context starts from the initial dataset again
    assert learner.gp_in(learner.GetMyContextFromRoot(third)).n_samples == 0


def test_context_clone_copies_the_dataset_and_reset_restores_the_template():
    diagram, learner = build(make_gp())
    sim = start(diagram)
    sim.AdvanceTo(0.5)
    clone = sim.get_context().Clone()
    original_gp = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    cloned_gp = learner.gp_in(learner.GetMyContextFromRoot(clone))
    assert cloned_gp is not original_gp
    np.testing.assert_array_equal(cloned_gp.X, original_gp.X)
    sim.AdvanceTo(1.0)
    assert cloned_gp.n_samples == 50 and original_gp.n_samples == 100
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    learner.reset_dataset(ctx)
    assert learner.gp_in(ctx).n_samples == 0
    np.testing.assert_array_equal(learner.get_prediction_output_port().Eval(ctx), np.zeros(2))
    diagram.SetDefaultContext(clone)  # SetDefaultState also restores the template dataset
    assert learner.gp_in(learner.GetMyContextFromRoot(clone)).n_samples == 0


class CopyCounter:
    """Counts OnlineGaussianProcess.copy calls (what a deep copy of the learner's abstract state makes)."""

    def __init__(self, monkeypatch):
        self.calls = 0
        original = OnlineGaussianProcess.copy

        def counting_copy(gp):
            self.calls += 1
            return original(gp)

        monkeypatch.setattr(OnlineGaussianProcess, "copy", counting_copy)


def test_no_dataset_copies_per_step(monkeypatch):
    diagram, learner = build(make_gp())
    sim = start(diagram)
    sim.AdvanceTo(0.05)
    live = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    counter = CopyCounter(monkeypatch)
    sim.AdvanceTo(1.0)
    assert counter.calls == 0
    after = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    assert after is live and after.n_samples == 100  # the same object learned all 95 later samples in place
    sim.get_context().Clone()  # the counter does see a copy of the dataset
    assert counter.calls == 1


def test_learn_false_keeps_the_pretrained_dataset():
    rng = np.random.default_rng(0)
    pretrained = make_gp(capacity=60)
    X = rng.uniform(-1, 1, size=(60, 2))
    pretrained.add_batch(X, np.array([f(x) for x in X]))
    config = ResidualLearnerConfig(period_s=PERIOD, learn=False, output_std=True)
    diagram, learner = build(pretrained, config)
    sim = start(diagram)
    sim.AdvanceTo(0.8)
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    used = learner.gp_in(ctx)
    np.testing.assert_array_equal(used.X, X)
    mean, std = pretrained.predict(x_of_t(0.8 - PERIOD), return_std=True)
    np.testing.assert_allclose(learner.get_prediction_output_port().Eval(ctx), mean, rtol=1e-9)
    np.testing.assert_allclose(learner.get_prediction_std_output_port().Eval(ctx), std, rtol=1e-9)
    np.testing.assert_array_equal(pretrained.X, X)


def test_gp_saved_after_a_run_predicts_identically_in_another_diagram(tmp_path):
    diagram, learner = build(make_gp(capacity=40))
    sim = start(diagram)
    sim.AdvanceTo(0.7)  # 70 samples: window full and sliding
    learned = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    path = tmp_path / "residual.npz"
    learned.save(path, metadata={"period_s": PERIOD, "inputs": ["x0", "x1"]})
    assert OnlineGaussianProcess.read_metadata(path) == {"period_s": PERIOD, "inputs": ["x0", "x1"]}
    config = ResidualLearnerConfig(period_s=PERIOD, learn=False, output_std=True)
    diagram2, learner2 = build(OnlineGaussianProcess.load(path), config)
    sim2 = start(diagram2)
    sim2.AdvanceTo(0.35)
    ctx2 = learner2.GetMyContextFromRoot(sim2.get_context())
    mean, std = learned.predict(x_of_t(0.35 - PERIOD), return_std=True)  # the query of the last tick (to 1 ulp)
    np.testing.assert_allclose(learner2.get_prediction_output_port().Eval(ctx2), mean, rtol=1e-12)
    np.testing.assert_allclose(learner2.get_prediction_std_output_port().Eval(ctx2), std, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(learner2.gp_in(ctx2).X, learned.X)


def test_non_finite_samples_are_skipped():
    class NanTarget(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorOutputPort("y", 2, lambda c, o: o.SetFromVector([np.nan, 0.0]))

    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(make_gp(), ResidualLearnerConfig(period_s=0.1)))
    src, nan = builder.AddSystem(TrajectorySource()), builder.AddSystem(NanTarget())
    builder.Connect(src.get_output_port(0), learner.get_training_input_input_port())
    builder.Connect(src.get_output_port(0), learner.get_query_input_port())
    builder.Connect(nan.get_output_port(0), learner.get_training_target_input_port())
    builder.ExportInput(learner.get_training_valid_input_port(), "valid")
    diagram = builder.Build()
    sim = start(diagram)
    sim.AdvanceTo(0.45)
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    assert learner.gp_in(ctx).n_samples == 0 and learner.skipped_samples_in(ctx) == 5


class PackedSource(LeafSystem):
    """[x, y, valid, query] of the trajectory, with the sample invalid every third tick and non-finite at t = 0.25."""

    def __init__(self, period):
        super().__init__()
        self._period = period
        self.DeclareVectorOutputPort("sample", 7, self._calc)

    def _calc(self, context, output):
        t = context.get_time()
        k = round(t / self._period)
        x = x_of_t(t)
        y = f(x) if k != 25 else np.array([np.nan, 0.0])
        output.SetFromVector(np.concatenate([x, y, [0.0 if k % 3 == 2 else 1.0], x_of_t(t + 0.5 * self._period)]))


def test_packed_input_learns_and_predicts_as_the_four_ports():
    """The packed port [x, y, valid, query]: the same dataset and the same held prediction, computed independently
    here by replaying the samples into a copy of the GP."""
    period = 0.01
    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(make_gp(capacity=40), ResidualLearnerConfig(
        period_s=period, packed_input=True)))
    source = builder.AddSystem(PackedSource(period))
    builder.Connect(source.get_output_port(0), learner.get_learning_sample_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = learner.GetMyContextFromRoot(simulator.get_context())
    replay = make_gp(capacity=40)
    for k in range(100):  # ticks t_k < 1.0
        x = x_of_t(k * period)
        if k % 3 != 2 and k != 25:
            replay.add(x, f(x))
    assert learner.skipped_samples_in(context) == 1 and learner.gp_in(context).n_samples == replay.n_samples
    np.testing.assert_array_equal(learner.gp_in(context).X, replay.X)
    query = x_of_t(99 * period + 0.5 * period)
    np.testing.assert_allclose(learner.get_prediction_output_port().Eval(context), replay.predict(query),
                               rtol=0, atol=1e-9)  # add_and_predict vs add + predict: round-off only
    assert learner.get_learning_sample_input_port().size() == 2 * 2 + 2 + 1
    with pytest.raises(RuntimeError, match="training_input is not declared"):
        learner.get_training_input_input_port()
    with pytest.raises(RuntimeError, match="learning_sample is not declared"):
        GaussianProcessResidualLearner(make_gp()).get_learning_sample_input_port()


def test_ports_and_validation():
    learner = GaussianProcessResidualLearner(make_gp(), ResidualLearnerConfig(output_std=True))
    names = {
        "training_input": learner.get_training_input_input_port(),
        "training_target": learner.get_training_target_input_port(),
        "training_valid": learner.get_training_valid_input_port(),
        "query": learner.get_query_input_port(),
        "prediction": learner.get_prediction_output_port(),
        "prediction_std": learner.get_prediction_std_output_port(),
    }
    for name, port in names.items():
        assert port.get_name() == name
    assert [learner.get_input_port(i).size() for i in range(4)] == [2, 2, 1, 2]
    ctx = learner.CreateDefaultContext()
    np.testing.assert_allclose(learner.get_prediction_std_output_port().Eval(ctx), np.ones(2))  # prior std
    with pytest.raises(RuntimeError, match="output_std=True"):
        GaussianProcessResidualLearner(make_gp()).get_prediction_std_output_port()


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ResidualLearnerConfig(period_s=0.0),
         "ResidualLearnerConfig.period_s: expected a finite number > 0 [s], received 0.0"),
        (lambda: ResidualLearnerConfig(period_s="1e-3"),
         "ResidualLearnerConfig.period_s: expected a finite number > 0 [s], received '1e-3'"),
        (lambda: ResidualLearnerConfig(learn=1), "ResidualLearnerConfig.learn: expected a bool, received 1"),
        (lambda: ResidualLearnerConfig(output_std="no"),
         "ResidualLearnerConfig.output_std: expected a bool, received 'no'"),
        (lambda: ResidualLearnerConfig(packed_input=None),
         "ResidualLearnerConfig.packed_input: expected a bool, received None"),
        (lambda: GaussianProcessResidualLearner(make_gp(), query_dim=3),
         "GaussianProcessResidualLearner.query_dim: expected None or gp.input_dim = 2, received 3"),
        (lambda: GaussianProcessResidualLearner(make_gp(), query_dim="2"),
         "GaussianProcessResidualLearner.query_dim: expected None or gp.input_dim = 2, received '2'"),
        (lambda: GaussianProcessResidualLearner(make_gp(), config={"period_s": 1e-3}),
         "GaussianProcessResidualLearner.config: expected a ResidualLearnerConfig, received {'period_s': 0.001}"),
    ],
)
def test_bad_configuration_raises(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert str(info.value) == message


def test_bad_gp_raises():
    with pytest.raises(ValueError, match=r"^GaussianProcessResidualLearner\.gp: expected a OnlineGaussianProcess, "
                                         r"received <object object"):
        GaussianProcessResidualLearner(object())
    learner = GaussianProcessResidualLearner(make_gp())
    ctx = learner.CreateDefaultContext()
    other = OnlineGaussianProcess(3, 2, SquaredExponentialKernel((1.0,) * 3), GPConfig(capacity=5))
    with pytest.raises(ValueError, match=r"^GaussianProcessResidualLearner\.reset_dataset\.gp: expected None or an "
                                         r"OnlineGaussianProcess with input_dim 2 and output_dim 2, received "
                                         r"OnlineGaussianProcess\(input_dim=3, output_dim=2, n_samples=0"):
        learner.reset_dataset(ctx, other)
    assert learner.gp_in(ctx).n_samples == 0


def test_fresh_context_starts_from_a_copy_of_the_initial_dataset():
    rng = np.random.default_rng(1)
    gp = make_gp(capacity=20)
    X = rng.normal(size=(5, 2))
    gp.add_batch(X, np.array([f(x) for x in X]))
    diagram, learner = build(gp)
    gp.add(np.zeros(2), np.zeros(2))  # later changes to the object passed in do not reach the system
    sim = start(diagram)
    sim.AdvanceTo(0.1)
    learned = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    assert learned.n_samples == 15
    np.testing.assert_array_equal(learned.X[:5], X)
    fresh = learner.gp_in(learner.GetMyContextFromRoot(diagram.CreateDefaultContext()))
    assert fresh.n_samples == 5 and fresh is not learned
    np.testing.assert_array_equal(fresh.X, X)
    np.testing.assert_array_equal(learner.template_gp.X, X)


def test_sibling_unrestricted_update_does_not_copy_the_dataset(monkeypatch):
    class Unrestricted(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractState(AbstractValue.Make(0))
            self.DeclarePeriodicUnrestrictedUpdateEvent(PERIOD, 0.0, lambda context, state: None)

    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(make_gp(), ResidualLearnerConfig(period_s=PERIOD)))
    src = builder.AddSystem(TrajectorySource())
    builder.AddSystem(Unrestricted())
    builder.Connect(src.get_output_port(0), learner.get_training_input_input_port())
    builder.Connect(src.get_output_port(0), learner.get_query_input_port())
    builder.Connect(src.get_output_port(1), learner.get_training_target_input_port())
    builder.ExportInput(learner.get_training_valid_input_port(), "valid")
    sim = start(builder.Build())
    sim.AdvanceTo(0.05)
    live = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    counter = CopyCounter(monkeypatch)
    sim.AdvanceTo(0.5)
    assert counter.calls == 0
    after = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    assert after is live and after.n_samples == 50
