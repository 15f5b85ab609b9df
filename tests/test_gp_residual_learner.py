"""Tests of fl_drake.residual.gp_residual_learner: the step contract, per-context datasets, ports and validation.

Three levels: one system with fixed inputs against an :class:`OnlineGaussianProcess` fed by hand here (the
prediction of step k is the GP of the pairs fed at ticks 0..k−1, at the query of step k); the timing contract in a
Simulator (live before the update at ``t_k``, held after it, the same value; independent of the pair of step k; a
``ZeroOrderHold`` sampling it at ``t_k`` in either subsystem order sees it); the datasets of contexts (independent,
cloned, reset, the template never mutated).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ZeroOrderHold

from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.residual.gp_residual_learner import TARGET_NOISE_WIDENING, GaussianProcessResidualLearner

PERIOD = 0.01
D = P = 2
TOL = {"rtol": 1e-12, "atol": 1e-12}


def x_of_t(t):
    return np.array([np.sin(t), np.cos(1.3 * t)])


def x_of_step(k):
    """x at t_k = k Tc (the query and sample of step k)."""
    return x_of_t(k * PERIOD)


def f(x):
    return np.array([np.sin(x[0]) + 0.5 * x[1], x[0] * x[1]])


def make_gp(capacity=150):
    return OnlineGaussianProcess(D, P, SquaredExponentialKernel((0.7, 0.7), 1.0), GPConfig(capacity=capacity))


def step_of(context, period=PERIOD):
    return math.floor(context.get_time() / period + 1e-6)


def random_steps(n, seed, invalid_every=4):
    """``(pairs (n, d + p + 1), queries (n, d))`` of n steps; every ``invalid_every``-th pair flagged invalid."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.5, 1.5, size=(n, D))
    valid = np.array([0.0 if k % invalid_every == invalid_every - 1 else 1.0 for k in range(n)])
    pairs = np.column_stack([X, np.array([f(x) for x in X]), valid])
    return pairs, rng.uniform(-1.5, 1.5, size=(n, D))


def reference(gp, pairs, k):
    """An independent GP: a copy of ``gp`` given, by hand, the valid finite pairs of ticks 0..k−1."""
    ref = gp.copy()
    for pair in pairs[:k]:
        if pair[D + P] > 0.5 and np.isfinite(pair).all():
            ref.add(pair[:D], pair[D:D + P])
    return ref


class StepSource(LeafSystem):
    """Row k of the tables during step k: ``training_pair`` (``pairs[k]``) and ``query`` (``queries[k]``)."""

    def __init__(self, pairs, queries):
        super().__init__()
        self.DeclareVectorOutputPort("training_pair", pairs.shape[1],
                                     lambda c, o: o.SetFromVector(pairs[min(step_of(c), len(pairs) - 1)]))
        self.DeclareVectorOutputPort("query", queries.shape[1],
                                     lambda c, o: o.SetFromVector(queries[min(step_of(c), len(queries) - 1)]))


class TrajectorySource(LeafSystem):
    """x_k = x(t_k) of the step: ``training_pair`` ``[x_k, f(x_k), valid]`` (valid: input port 0), ``query`` x_k."""

    def __init__(self):
        super().__init__()
        self._valid = self.DeclareVectorInputPort("valid", 1)
        self.DeclareVectorOutputPort("training_pair", D + P + 1, self._pair)
        self.DeclareVectorOutputPort("query", D, lambda c, o: o.SetFromVector(x_of_step(step_of(c))))

    def _pair(self, context, output):
        x = x_of_step(step_of(context))
        output.SetFromVector(np.concatenate([x, f(x), self._valid.Eval(context)]))


def wire(builder, learner, source):
    builder.Connect(source.GetOutputPort("training_pair"), learner.get_training_pair_input_port())
    builder.Connect(source.GetOutputPort("query"), learner.get_query_input_port())


def build(gp, **kwargs):
    """Diagram: TrajectorySource feeds the learner; input 0 = valid; output 0 = prediction."""
    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(gp, period_s=PERIOD, **kwargs))
    source = builder.AddSystem(TrajectorySource())
    wire(builder, learner, source)
    builder.ExportInput(source.get_input_port(0), "valid")
    builder.ExportOutput(learner.get_prediction_output_port(), "prediction")
    return builder.Build(), learner


def build_steps(gp, pairs, queries, **kwargs):
    """Diagram: StepSource feeds the learner; output 0 = prediction."""
    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(gp, period_s=PERIOD, **kwargs))
    wire(builder, learner, builder.AddSystem(StepSource(pairs, queries)))
    builder.ExportOutput(learner.get_prediction_output_port(), "prediction")
    return builder.Build(), learner


def start(diagram, valid=1.0):
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, [valid])
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    return simulator


# ---------------------------------------------------------------------------------------------- one system
def test_prediction_of_step_k_is_the_gp_of_the_pairs_of_the_earlier_ticks():
    """The learner alone, inputs fixed at each t_k: mean and std of step k, read before and after the update,
    equal the hand-fed GP of the pairs of ticks 0..k−1 (window of 5: sliding from step 7 on)."""
    pairs, queries = random_steps(14, seed=3)
    gp = make_gp(capacity=5)
    learner = GaussianProcessResidualLearner(gp, period_s=PERIOD, output_std=True)
    simulator = Simulator(learner)
    simulator.Initialize()
    context = simulator.get_mutable_context()
    mean_port, std_port = learner.get_prediction_output_port(), learner.get_prediction_std_output_port()
    for k in range(len(pairs)):
        if k:  # at t_k, the update of t_k not yet processed (AdvanceTo(0) would process the tick at 0)
            simulator.AdvanceTo(k * PERIOD)
        learner.get_query_input_port().FixValue(context, queries[k])
        learner.get_training_pair_input_port().FixValue(context, pairs[k])
        mean, std = reference(gp, pairs, k).predict(queries[k], return_std=True)
        np.testing.assert_allclose(mean_port.Eval(context), mean, **TOL)
        np.testing.assert_allclose(std_port.Eval(context), std, **TOL)
        assert learner.gp_in(context).n_samples == reference(gp, pairs, k).n_samples
        simulator.AdvanceTo((k + 0.5) * PERIOD)  # the update of t_k processed: held, same value
        assert learner.gp_in(context).n_samples == reference(gp, pairs, k + 1).n_samples
        np.testing.assert_allclose(mean_port.Eval(context), mean, **TOL)
        np.testing.assert_allclose(std_port.Eval(context), std, **TOL)
    final = reference(gp, pairs, len(pairs))
    assert final.n_samples == 5
    np.testing.assert_array_equal(learner.gp_in(context).X, final.X)
    np.testing.assert_array_equal(learner.gp_in(context).Y, final.Y)
    assert gp.n_samples == 0 and learner.skipped_samples_in(context) == 0


def test_learns_f_along_the_trajectory():
    gp = make_gp()
    diagram, learner = build(gp)
    sim = start(diagram)
    sim.AdvanceTo(3.0)
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    learned = learner.gp_in(ctx)
    # AdvanceTo(T) processes the ticks t_k < T (the tick at T is pending): 300 samples, the window keeps 150.
    assert learned.n_samples == 150
    np.testing.assert_allclose(learned.X, np.array([x_of_step(k) for k in range(150, 300)]), **TOL)
    assert gp.n_samples == 0  # the gp passed in is never mutated
    # At t = T (step 300, before its update): ε of the query of step 300 from the pairs of ticks 0..299.
    prediction = diagram.get_output_port(0).Eval(sim.get_context())
    np.testing.assert_allclose(prediction, learned.predict(x_of_step(300)), **TOL)
    np.testing.assert_allclose(prediction, f(x_of_step(300)), atol=1e-3)
    for t in (1.7, 2.33, 2.91):  # test points on the trajectory covered by the window, between the samples
        np.testing.assert_allclose(learned.predict(x_of_t(t)), f(x_of_t(t)), atol=1e-3)


# ---------------------------------------------------------------------------------------------- the contract
def test_output_before_the_update_equals_the_output_after_it():
    """In a Simulator: read at t_k (live) and at t_k + Tc/2 (held) -- the same ε_k, the reference; a second
    Simulator read only after the updates (nothing evaluated live before) and a clone of the context taken after the
    update get the same values."""
    pairs, queries = random_steps(12, seed=5)
    gp = make_gp(capacity=6)
    diagram, learner = build_steps(gp, pairs, queries)
    both, after_only = Simulator(diagram), Simulator(diagram)
    for sim in (both, after_only):
        sim.Initialize()
    for k in range(len(pairs)):
        expected = reference(gp, pairs, k).predict(queries[k])
        dataset = learner.gp_in(learner.GetMyContextFromRoot(both.get_context()))
        if k:  # after Initialize the time is t_0 already (AdvanceTo(0) would process the tick at 0)
            both.AdvanceTo(k * PERIOD)
        np.testing.assert_array_equal(dataset.X, reference(gp, pairs, k).X)  # the update of t_k not yet processed
        before = diagram.get_output_port(0).Eval(both.get_context()).copy()
        both.AdvanceTo((k + 0.5) * PERIOD)
        clone = both.get_context().Clone()  # before any evaluation: no output cached in it
        np.testing.assert_array_equal(dataset.X, reference(gp, pairs, k + 1).X)  # processed
        after = diagram.get_output_port(0).Eval(both.get_context())
        after_only.AdvanceTo((k + 0.5) * PERIOD)
        np.testing.assert_array_equal(before, after)
        np.testing.assert_allclose(after, expected, **TOL)
        np.testing.assert_array_equal(diagram.get_output_port(0).Eval(after_only.get_context()), after)
        # A clone taken after the update (its GP holds the pair of step k; the step's memo is not copied) still
        # outputs ε_k: the held value.
        np.testing.assert_array_equal(diagram.get_output_port(0).Eval(clone), after)


def test_prediction_of_step_k_does_not_depend_on_the_pair_of_step_k():
    pairs, queries = random_steps(10, seed=7, invalid_every=100)
    k0 = 6
    changed = pairs.copy()
    changed[k0, D:D + P] = [40.0, -25.0]  # another target at step k0 only
    outputs = []
    for table in (pairs, changed):
        diagram, learner = build_steps(make_gp(), table, queries)
        sim = Simulator(diagram)
        sim.Initialize()
        rows = []
        for k in range(k0 + 2):
            if k:
                sim.AdvanceTo(k * PERIOD)  # before the update of t_k
            rows.append(diagram.get_output_port(0).Eval(sim.get_context()).copy())
            sim.AdvanceTo((k + 0.5) * PERIOD)
            rows.append(diagram.get_output_port(0).Eval(sim.get_context()).copy())
        outputs.append(np.array(rows))
    np.testing.assert_array_equal(outputs[0][:2 * (k0 + 1)], outputs[1][:2 * (k0 + 1)])  # steps 0..k0
    assert np.abs(outputs[0][2 * (k0 + 1):] - outputs[1][2 * (k0 + 1):]).min() > 1e-3  # step k0 + 1 sees it
    np.testing.assert_allclose(outputs[1][-1], reference(make_gp(), changed, k0 + 1).predict(queries[k0 + 1]), **TOL)


@pytest.mark.parametrize("hold_first", [True, False])
def test_a_zero_order_hold_sampling_at_t_k_sees_the_prediction_of_step_k(hold_first):
    """Another system's discrete update of the same tick reads ε_k, whether it runs before or after the learner's
    (the learner adds the pair in place during its update; the step's prediction is kept)."""
    pairs, queries = random_steps(10, seed=11)
    gp = make_gp(capacity=4)
    builder = DiagramBuilder()
    zoh = builder.AddSystem(ZeroOrderHold(PERIOD, P)) if hold_first else None
    learner = builder.AddSystem(GaussianProcessResidualLearner(gp, period_s=PERIOD))
    if not hold_first:
        zoh = builder.AddSystem(ZeroOrderHold(PERIOD, P))
    wire(builder, learner, builder.AddSystem(StepSource(pairs, queries)))
    builder.Connect(learner.get_prediction_output_port(), zoh.get_input_port())
    builder.ExportOutput(zoh.get_output_port(), "held")
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.Initialize()
    for k in range(len(pairs)):
        sim.AdvanceTo((k + 0.5) * PERIOD)  # only after the updates: nothing was evaluated live at t_k before
        np.testing.assert_allclose(diagram.get_output_port(0).Eval(sim.get_context()),
                                   reference(gp, pairs, k).predict(queries[k]), **TOL)


# ---------------------------------------------------------------------------------------------- per-context datasets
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
    np.testing.assert_array_equal(diagram.get_output_port(0).Eval(starved.get_context()), np.zeros(P))
    np.testing.assert_allclose(diagram.get_output_port(0).Eval(fed.get_context()), gp_fed.predict(x_of_step(150)),
                               **TOL)
    third = diagram.CreateDefaultContext()  # a new context starts from the initial dataset again
    assert learner.gp_in(learner.GetMyContextFromRoot(third)).n_samples == 0
    assert gp.n_samples == 0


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
    # The clone goes on from where it was, on its own: a Simulator on it learns the same 50 later samples.
    sim_clone = Simulator(diagram, clone)
    sim_clone.AdvanceTo(1.0)
    np.testing.assert_array_equal(learner.gp_in(learner.GetMyContextFromRoot(clone)).X, original_gp.X)
    np.testing.assert_array_equal(diagram.get_output_port(0).Eval(clone),
                                  diagram.get_output_port(0).Eval(sim.get_context()))
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    learner.reset_dataset(ctx)
    assert learner.gp_in(ctx).n_samples == 0 and learner.gp_in(ctx) is not original_gp
    np.testing.assert_array_equal(learner.get_prediction_output_port().Eval(ctx), np.zeros(P))
    assert learner.gp_in(learner.GetMyContextFromRoot(clone)).n_samples == 100  # the clone keeps its own
    diagram.SetDefaultContext(clone)  # SetDefaultState also restores the template dataset
    assert learner.gp_in(learner.GetMyContextFromRoot(clone)).n_samples == 0


def test_reset_dataset_to_a_given_gp_copies_it_and_forgets_the_held_prediction():
    rng = np.random.default_rng(2)
    pretrained = make_gp(capacity=30)
    X = rng.uniform(-1, 1, size=(20, D))
    pretrained.add_batch(X, np.array([f(x) for x in X]))
    diagram, learner = build(make_gp(capacity=30))
    sim = start(diagram)
    sim.AdvanceTo(0.205)  # step 20, after its update: the held ε_20 of the dataset learned so far
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    learned = learner.gp_in(ctx).copy()
    learner.reset_dataset(ctx, pretrained)
    assert learner.gp_in(ctx) is not pretrained
    np.testing.assert_array_equal(learner.gp_in(ctx).X, X)
    # The held prediction is forgotten: the output is live again, from the new dataset at the step's query.
    np.testing.assert_allclose(learner.get_prediction_output_port().Eval(ctx), pretrained.predict(x_of_step(20)),
                               **TOL)
    assert np.abs(learned.predict(x_of_step(20)) - pretrained.predict(x_of_step(20))).max() > 1e-6
    sim.AdvanceTo(0.5)  # the next ticks learn into the copy, not into the GP passed in
    assert learner.gp_in(ctx).n_samples == 30
    assert pretrained.n_samples == 20
    np.testing.assert_array_equal(pretrained.X, X)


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
    sim.get_context().Clone()  # the counter does see a copy of the dataset: one per Clone
    assert counter.calls == 1


def test_sibling_unrestricted_update_does_not_copy_the_dataset(monkeypatch):
    class Unrestricted(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractState(AbstractValue.Make(0))
            self.DeclarePeriodicUnrestrictedUpdateEvent(PERIOD, 0.0, lambda context, state: None)

    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(make_gp(), period_s=PERIOD))
    source = builder.AddSystem(TrajectorySource())
    builder.AddSystem(Unrestricted())
    wire(builder, learner, source)
    builder.ExportInput(source.get_input_port(0), "valid")
    sim = start(builder.Build())
    sim.AdvanceTo(0.05)
    live = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    counter = CopyCounter(monkeypatch)
    sim.AdvanceTo(0.5)
    assert counter.calls == 0
    after = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    assert after is live and after.n_samples == 50


def test_fresh_context_starts_from_a_copy_of_the_initial_dataset():
    rng = np.random.default_rng(1)
    gp = make_gp(capacity=20)
    X = rng.normal(size=(5, D))
    gp.add_batch(X, np.array([f(x) for x in X]))
    diagram, learner = build(gp)
    gp.add(np.zeros(D), np.zeros(P))  # later changes to the object passed in do not reach the system
    sim = start(diagram)
    sim.AdvanceTo(0.1)
    learned = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    assert learned.n_samples == 15
    np.testing.assert_array_equal(learned.X[:5], X)
    fresh = learner.gp_in(learner.GetMyContextFromRoot(diagram.CreateDefaultContext()))
    assert fresh.n_samples == 5 and fresh is not learned
    np.testing.assert_array_equal(fresh.X, X)
    template = learner.template_gp
    np.testing.assert_array_equal(template.X, X)
    template.add(np.ones(D), np.ones(P))  # template_gp is a copy: changing it does not reach the system
    assert learner.template_gp.n_samples == 5
    assert learner.gp_in(learner.GetMyContextFromRoot(diagram.CreateDefaultContext())).n_samples == 5


# ---------------------------------------------------------------------------------------------- options
def test_learn_false_keeps_the_pretrained_dataset():
    rng = np.random.default_rng(0)
    pretrained = make_gp(capacity=60)
    X = rng.uniform(-1, 1, size=(60, D))
    pretrained.add_batch(X, np.array([f(x) for x in X]))
    diagram, learner = build(pretrained, learn=False, output_std=True)
    assert not learner.learns and learner.period_s == PERIOD
    sim = start(diagram)
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    for t, k in ((0.3, 30), (0.805, 80)):  # at a tick (before its update) and inside a step (after it)
        sim.AdvanceTo(t)
        np.testing.assert_array_equal(learner.gp_in(ctx).X, X)
        mean, std = pretrained.predict(x_of_step(k), return_std=True)
        np.testing.assert_allclose(learner.get_prediction_output_port().Eval(ctx), mean, **TOL)
        np.testing.assert_allclose(learner.get_prediction_std_output_port().Eval(ctx), std, **TOL)
    assert learner.skipped_samples_in(ctx) == 0
    np.testing.assert_array_equal(pretrained.X, X)


def test_gp_saved_after_a_run_predicts_identically_in_another_diagram(tmp_path):
    diagram, learner = build(make_gp(capacity=40))
    sim = start(diagram)
    sim.AdvanceTo(0.7)  # 70 samples: window full and sliding
    learned = learner.gp_in(learner.GetMyContextFromRoot(sim.get_context()))
    path = tmp_path / "residual.npz"
    learned.save(path, metadata={"period_s": PERIOD, "inputs": ["x0", "x1"]})
    assert OnlineGaussianProcess.read_metadata(path) == {"period_s": PERIOD, "inputs": ["x0", "x1"]}
    diagram2, learner2 = build(OnlineGaussianProcess.load(path), learn=False, output_std=True)
    sim2 = start(diagram2)
    sim2.AdvanceTo(0.355)  # step 35, after its update
    ctx2 = learner2.GetMyContextFromRoot(sim2.get_context())
    mean, std = learned.predict(x_of_step(35), return_std=True)  # the query of step 35 (to the bit: a query 1 ulp
    # away already moves this std, sqrt of the cancelling sf² − k'K⁻¹k ≈ 8e-6, by 5e-10)
    np.testing.assert_allclose(learner2.get_prediction_output_port().Eval(ctx2), mean, **TOL)
    np.testing.assert_allclose(learner2.get_prediction_std_output_port().Eval(ctx2), std, **TOL)
    np.testing.assert_array_equal(learner2.gp_in(ctx2).X, learned.X)


def test_non_finite_valid_samples_are_skipped_and_counted():
    """Valid pairs with a NaN or an infinity are skipped and counted; invalid ones are neither added nor counted
    (a NaN flag is not > 0.5: invalid); the count is per context (cloned with it, reset by reset_dataset)."""
    pairs, queries = random_steps(9, seed=13, invalid_every=100)
    pairs[1, 0] = np.nan  # valid, NaN input: skipped
    pairs[3, D + 1] = np.inf  # valid, infinite target: skipped
    pairs[4, D] = -np.inf  # idem
    pairs[5, D + P] = np.nan  # NaN flag: invalid
    pairs[6, :D + P] = np.nan  # invalid (flag 0) and NaN: not counted
    pairs[6, D + P] = 0.0
    pairs[7, D + P] = np.inf  # an infinite flag is > 0.5, and not finite: skipped
    gp = make_gp()
    diagram, learner = build_steps(gp, pairs, queries)
    sim = Simulator(diagram)
    sim.AdvanceTo(len(pairs) * PERIOD)  # ticks 0..8 processed
    ctx = learner.GetMyContextFromRoot(sim.get_context())
    assert learner.skipped_samples_in(ctx) == 4
    assert learner.gp_in(ctx).n_samples == 3  # steps 0, 2 and 8
    np.testing.assert_array_equal(learner.gp_in(ctx).X, pairs[[0, 2, 8], :D])
    np.testing.assert_allclose(diagram.get_output_port(0).Eval(sim.get_context()),
                               reference(gp, pairs, len(pairs)).predict(queries[-1]), **TOL)
    clone = sim.get_context().Clone()
    assert learner.skipped_samples_in(learner.GetMyContextFromRoot(clone)) == 4
    learner.reset_dataset(ctx)
    assert learner.skipped_samples_in(ctx) == 0
    assert learner.skipped_samples_in(learner.GetMyContextFromRoot(clone)) == 4


def test_ports():
    learner = GaussianProcessResidualLearner(make_gp(), period_s=PERIOD, output_std=True)
    names = {
        "training_pair": learner.get_training_pair_input_port(),
        "query": learner.get_query_input_port(),
        "prediction": learner.get_prediction_output_port(),
        "prediction_std": learner.get_prediction_std_output_port(),
    }
    for name, port in names.items():
        assert port.get_name() == name
    assert learner.num_input_ports() == 2 and learner.num_output_ports() == 2
    assert [learner.get_input_port(i).size() for i in range(2)] == [D + P + 1, D]
    assert [learner.get_output_port(i).size() for i in range(2)] == [P, P]
    ctx = learner.CreateDefaultContext()
    learner.get_query_input_port().FixValue(ctx, np.zeros(D))
    np.testing.assert_allclose(learner.get_prediction_std_output_port().Eval(ctx), np.ones(P))  # prior std
    np.testing.assert_array_equal(learner.get_prediction_output_port().Eval(ctx), np.zeros(P))  # prior mean
    plain = GaussianProcessResidualLearner(make_gp(), period_s=PERIOD)
    assert plain.num_output_ports() == 1 and plain.learns
    with pytest.raises(RuntimeError, match=r"^prediction_std is not declared: construct with output_std=True$"):
        plain.get_prediction_std_output_port()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"period_s": 0.0}, "GaussianProcessResidualLearner.period_s: expected a finite number > 0 [s], received 0.0"),
        ({"period_s": -1e-3},
         "GaussianProcessResidualLearner.period_s: expected a finite number > 0 [s], received -0.001"),
        ({"period_s": math.inf},
         "GaussianProcessResidualLearner.period_s: expected a finite number > 0 [s], received inf"),
        ({"period_s": "1e-3"},
         "GaussianProcessResidualLearner.period_s: expected a finite number > 0 [s], received '1e-3'"),
        ({"period_s": PERIOD, "learn": 1}, "GaussianProcessResidualLearner.learn: expected a bool, received 1"),
        ({"period_s": PERIOD, "output_std": "no"},
         "GaussianProcessResidualLearner.output_std: expected a bool, received 'no'"),
    ],
)
def test_bad_arguments_raise(kwargs, message):
    with pytest.raises(ValueError) as info:
        GaussianProcessResidualLearner(make_gp(), **kwargs)
    assert str(info.value) == message


def test_period_is_keyword_only():
    with pytest.raises(TypeError):
        GaussianProcessResidualLearner(make_gp(), PERIOD)


def test_bad_gp_raises():
    with pytest.raises(ValueError, match=r"^GaussianProcessResidualLearner\.gp: expected a OnlineGaussianProcess, "
                                         r"received <object object"):
        GaussianProcessResidualLearner(object(), period_s=PERIOD)
    learner = GaussianProcessResidualLearner(make_gp(), period_s=PERIOD)
    ctx = learner.CreateDefaultContext()
    expected = (r"^GaussianProcessResidualLearner\.reset_dataset\.gp: expected None or an OnlineGaussianProcess with "
                r"input_dim 2 and output_dim 2, received ")
    wrong_input = OnlineGaussianProcess(3, 2, SquaredExponentialKernel((1.0,) * 3), GPConfig(capacity=5))
    with pytest.raises(ValueError, match=expected + r"OnlineGaussianProcess\(input_dim=3, output_dim=2, n_samples=0"):
        learner.reset_dataset(ctx, wrong_input)
    wrong_output = OnlineGaussianProcess(2, 1, SquaredExponentialKernel((1.0,) * 2), GPConfig(capacity=5))
    with pytest.raises(ValueError, match=expected + r"OnlineGaussianProcess\(input_dim=2, output_dim=1"):
        learner.reset_dataset(ctx, wrong_output)
    with pytest.raises(ValueError, match=expected + r"'gp'$"):
        learner.reset_dataset(ctx, "gp")
    assert learner.gp_in(ctx).n_samples == 0


# ------------------------------------------------------------------------ inertia correction and trust region
@pytest.mark.parametrize("limit", [0.0, 0.05])
def test_prediction_adds_the_inertia_correction_and_clips_to_the_trust_region(limit):
    """Step k: clip(GP mean of the pairs of ticks 0..k−1, last target ± (limit·max(scale, |last target|) + w σ_y))
    + ΔM̂ u_k, u_k the last p query entries, σ_y = 1.4826/√2 · median |Δ target| of the targets added so far (0
    with one), w = TARGET_NOISE_WIDENING; against a GP fed by hand."""
    pairs, queries = random_steps(30, seed=11)
    gp = make_gp()
    theta = np.array([[0.4, -0.1], [-0.1, 0.2]])
    builder = DiagramBuilder()
    learner = builder.AddSystem(GaussianProcessResidualLearner(gp, period_s=PERIOD, inertia_correction=True,
                                                               extrapolation_limit=limit))
    wire(builder, learner, builder.AddSystem(StepSource(pairs, queries)))
    builder.ExportInput(learner.get_inertia_correction_input_port(), "inertia")
    builder.ExportOutput(learner.get_prediction_output_port(), "prediction")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port(0).FixValue(context, theta.ravel())
    simulator = Simulator(diagram, context)
    clipped = 0
    for k in range(len(pairs)):
        simulator.AdvanceTo(k * PERIOD)
        got = diagram.get_output_port(0).Eval(context)
        ref = reference(gp, pairs, k)
        mean = ref.predict(queries[k])
        added = [p for p in pairs[:k] if p[D + P] > 0.5]
        if limit and added:
            last = added[-1][D:D + P]
            targets = np.array([p[D:D + P] for p in added])
            spread = 1.4826 / np.sqrt(2.0) * np.median(np.abs(np.diff(targets, axis=0)), axis=0) \
                if len(added) > 1 else 0.0
            bound = limit * np.maximum(gp.output_scale, np.abs(last)) + TARGET_NOISE_WIDENING * spread
            clipped += bool(np.any(np.abs(mean - last) > bound))
            mean = np.clip(mean, last - bound, last + bound)
        np.testing.assert_allclose(got, mean + theta @ queries[k][D - P:], rtol=1e-9, atol=1e-9)
    assert (clipped > 0) == (limit > 0)


def test_bad_inertia_and_trust_region_arguments_raise():
    with pytest.raises(ValueError, match=re.escape("GaussianProcessResidualLearner.extrapolation_limit: expected a "
                                                   "finite number >= 0, received -0.1")):
        GaussianProcessResidualLearner(make_gp(), period_s=PERIOD, extrapolation_limit=-0.1)
    with pytest.raises(ValueError, match=re.escape("GaussianProcessResidualLearner.inertia_correction: expected a "
                                                   "bool, received 1")):
        GaussianProcessResidualLearner(make_gp(), period_s=PERIOD, inertia_correction=1)
    narrow = OnlineGaussianProcess(1, 2, SquaredExponentialKernel((1.0,), 1.0), GPConfig())
    with pytest.raises(ValueError, match=re.escape("GaussianProcessResidualLearner.inertia_correction: expected "
                                                   "False for a GP with input_dim 1 < output_dim 2, received True")):
        GaussianProcessResidualLearner(narrow, period_s=PERIOD, inertia_correction=True)
    with pytest.raises(RuntimeError, match="inertia_correction=True"):
        GaussianProcessResidualLearner(make_gp(), period_s=PERIOD).get_inertia_correction_input_port()
