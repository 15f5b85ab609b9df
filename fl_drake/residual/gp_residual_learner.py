"""Drake LeafSystem that learns a residual online with :class:`~fl_drake.learning.OnlineGaussianProcess`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, EventStatus, LeafSystem

from fl_drake._validation import boolean, fail, instance, is_int, positive
from fl_drake.learning.gaussian_process import OnlineGaussianProcess

__all__ = ["GaussianProcessResidualLearner", "ResidualLearnerConfig"]


@dataclass(frozen=True)
class ResidualLearnerConfig:
    """Settings of :class:`GaussianProcessResidualLearner`.

    Parameters
    ----------
    period_s : float
        Update/prediction period [s]; finite and > 0. The first tick is at t = 0.
    learn : bool
        ``False`` = prediction only from the given (pre-trained) GP; the dataset never changes.
    output_std : bool
        Declare the ``prediction_std`` output port.
    packed_input : bool
        One input port ``learning_sample`` ``(2d + p + 1,)`` = ``[x, y, valid, query]`` instead of the four
        ``training_input``, ``training_target``, ``training_valid``, ``query`` (the layout of
        :class:`~fl_drake.residual.residual_targets.TorqueResidualTargetBase`'s ``learning_sample``): one port
        evaluation per tick instead of four.
    """

    period_s: float = 1e-3
    learn: bool = True
    output_std: bool = False
    packed_input: bool = False

    def __post_init__(self) -> None:
        owner = "ResidualLearnerConfig"
        object.__setattr__(self, "period_s", positive(owner, "period_s", self.period_s, unit="s"))
        for name in ("learn", "output_std", "packed_input"):
            object.__setattr__(self, name, boolean(owner, name, getattr(self, name)))


def _finite(v: np.ndarray) -> bool:
    """All entries finite (``|v|^2`` is finite only then; the exact check runs only if it is not)."""
    return math.isfinite(v @ v) or bool(np.isfinite(v).all())


class _GPHandle:
    """Box around one context's GP, stored as the system's abstract state.

    ``copy.deepcopy`` (what pydrake's ``Value[object].Clone()`` calls) returns a new box holding an independent
    ``gp.copy()``. Drake clones abstract state only when a context is created or cloned (and for unrestricted
    updates, which this system does not declare), so the per-step cost is zero.
    """

    __slots__ = ("gp", "skipped")

    def __init__(self, gp: OnlineGaussianProcess, skipped: int = 0) -> None:
        self.gp = gp
        self.skipped = skipped

    def __deepcopy__(self, memo: dict) -> _GPHandle:
        return _GPHandle(self.gp.copy(), self.skipped)

    def __copy__(self) -> _GPHandle:
        return self.__deepcopy__({})


class GaussianProcessResidualLearner(LeafSystem):
    """Online GP regression from a stream of samples ``(x, y)``, predicting a ZOH-held residual at a query.

    At every periodic tick ``t_k = k * period_s`` (one discrete-update event) the system first adds the training
    sample present on its inputs if ``training_valid > 0.5`` (and ``config.learn``), then predicts at ``query`` and
    stores mean (and std) in its discrete state; the outputs hold these values until the next tick. Before the
    first tick the outputs are the prior: mean 0 and std ``sqrt(signal_variance) * output_scale``.
    Samples with non-finite entries are skipped (counted in :meth:`skipped_samples_in`).

    With ZOH neighbours updated at the same period, the sample read at ``t_k`` is what they computed at ``t_{k-1}``.

    *Where the dataset lives.* Each context owns its own GP, held in an abstract-state box (``_GPHandle``).
    The box is mutated *in place* inside the discrete-update event (Drake does not see that write; nothing
    cached depends on it, the outputs read the discrete state). Drake copies abstract state only when a context
    is allocated or cloned -- never per step for discrete-update events -- so the O(n^2) update is the only
    per-step cost. Guarantees:

    - the ``gp`` passed in is copied at construction and never mutated; it is the template;
    - every fresh context (``CreateDefaultContext``, ``SetDefaultContext``/``SetDefaultState``) starts from an
      independent copy of the template, so two simulations never share data;
    - ``context.Clone()`` deep-copies the dataset (an O(n^2) copy, once), so clones are independent too;
    - :meth:`reset_dataset` puts a context back to a copy of the template.

    Measured here (d = 21, p = 7, 1 kHz, ``benchmarks/bench_gp.py --quick``): a Simulator tick with learning costs
    about 70 us at n = 200 and 120 us at n = 500 (the GP's own add + predict alone: about 55 and 130 us); a
    prediction-only tick about 20 us. In the iiwa loop (``benchmarks/bench_tracking.py``) the learner with a
    200-point GP adds about 90 us per period: between ticks the rest of the simulation evicts the inverse and the
    interpreter's working set from the CPU caches, so every Python operation there costs about twice its isolated
    time. With ``packed_input`` and no std the event reads one port, checks finiteness once and calls
    :meth:`~fl_drake.learning.OnlineGaussianProcess.add_and_predict`.

    Because the GP mutation is a side effect of the event, evaluating the discrete update by hand (for example
    ``CalcForcedDiscreteVariableUpdate``) also adds the current sample. Use the Simulator.

    Parameters
    ----------
    gp : OnlineGaussianProcess
        Initial dataset and hyperparameters (copied; the object passed in is never mutated).
    config : ResidualLearnerConfig, optional
        Period, learning switch and std port; defaults to ``ResidualLearnerConfig()``.
    query_dim : int, optional
        Size of the ``query`` port; must equal ``gp.input_dim`` (default) -- a cross-check for the wiring.

    Notes
    -----
    Input ports: ``training_input`` ``(d,)``, ``training_target`` ``(p,)``, ``training_valid`` ``(1,)``,
    ``query`` ``(d,)``; with ``config.packed_input`` the one port ``learning_sample`` ``(2d + p + 1,)`` instead.
    Output ports: ``prediction`` ``(p,)`` and, if ``config.output_std``, ``prediction_std`` ``(p,)``; units are
    those of the GP targets.
    """

    def __init__(
        self,
        gp: OnlineGaussianProcess,
        config: ResidualLearnerConfig | None = None,
        query_dim: int | None = None,
    ) -> None:
        super().__init__()
        owner = "GaussianProcessResidualLearner"
        instance(owner, "gp", gp, OnlineGaussianProcess)
        config = ResidualLearnerConfig() if config is None else instance(owner, "config", config, ResidualLearnerConfig)
        d, p = gp.input_dim, gp.output_dim
        query_dim = d if query_dim is None else query_dim
        if not is_int(query_dim) or query_dim != d:
            raise fail(owner, "query_dim", f"None or gp.input_dim = {d}", query_dim)
        self._config = config
        self._template = gp.copy()
        self._d, self._p = d, p

        self._learn = config.learn
        self._training_input = self._training_target = self._training_valid = self._query = None
        self._learning_sample = None
        if config.packed_input:
            self._learning_sample = self.DeclareVectorInputPort("learning_sample", 2 * d + p + 1)
        else:
            self._training_input = self.DeclareVectorInputPort("training_input", d)
            self._training_target = self.DeclareVectorInputPort("training_target", p)
            self._training_valid = self.DeclareVectorInputPort("training_valid", 1)
            self._query = self.DeclareVectorInputPort("query", d)

        self._gp_index = self.DeclareAbstractState(AbstractValue.Make(_GPHandle(self._template.copy())))
        self._mean_index = self.DeclareDiscreteState(np.zeros(p))
        self._prediction = self.DeclareStateOutputPort("prediction", self._mean_index)
        self._prior_std = math.sqrt(gp.kernel.signal_variance) * gp.output_scale
        self._std_index = None
        self._prediction_std = None
        if config.output_std:
            self._std_index = self.DeclareDiscreteState(BasicVector(self._prior_std))
            self._prediction_std = self.DeclareStateOutputPort("prediction_std", self._std_index)
        packed = config.packed_input and not config.output_std
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._update_packed if packed else self._update)

    # ------------------------------------------------------------------ event
    def _update_packed(self, context: Context, discrete_state) -> EventStatus:
        """The event with ``packed_input`` and no std: one port evaluation, one finiteness check."""
        handle = context.get_abstract_state(self._gp_index).get_value()
        sample = self._learning_sample.Eval(context)
        d, p = self._d, self._p
        gp = handle.gp
        if not math.isfinite(sample @ sample):
            return self._update(context, discrete_state, sample)
        if self._learn and sample[d + p] > 0.5:
            mean = gp.add_and_predict(sample[:d], sample[d:d + p], sample[d + p + 1:], validate=False)
        else:
            mean = gp.predict(sample[d + p + 1:], validate=False)
        discrete_state.get_mutable_value(self._mean_index)[:] = mean
        return EventStatus.Succeeded()

    def _inputs(self, context: Context, sample: np.ndarray | None = None) -> tuple:
        """``(x, y, valid, query)`` from the four ports or the packed one (``sample`` if already evaluated)."""
        if self._learning_sample is None:
            return (self._training_input.Eval(context), self._training_target.Eval(context),
                    self._training_valid.Eval(context)[0] > 0.5, self._query.Eval(context))
        d, p = self._d, self._p
        sample = self._learning_sample.Eval(context) if sample is None else sample
        return sample[:d], sample[d:d + p], sample[d + p] > 0.5, sample[d + p + 1:]

    def _update(self, context: Context, discrete_state, sample: np.ndarray | None = None) -> EventStatus:
        handle = context.get_abstract_state(self._gp_index).get_value()
        gp = handle.gp
        x, y, valid, query = self._inputs(context, sample)
        if self._learn and valid:
            if _finite(x) and _finite(y):
                gp.add(x, y, validate=False)  # port sizes fix the shapes and finiteness is checked here
            else:
                handle.skipped += 1
        if self._std_index is None:
            discrete_state.get_mutable_vector(self._mean_index).SetFromVector(gp.predict(query))
        else:
            mean, std = gp.predict(query, return_std=True)
            discrete_state.get_mutable_vector(self._mean_index).SetFromVector(mean)
            discrete_state.get_mutable_vector(self._std_index).SetFromVector(std)
        return EventStatus.Succeeded()

    # ------------------------------------------------------------------ context access
    def gp_in(self, context: Context) -> OnlineGaussianProcess:
        """The live GP (dataset) belonging to a context, for inspection or export after a run.

        Parameters
        ----------
        context : pydrake.systems.framework.Context
            This system's context (use ``GetMyContextFromRoot`` on a diagram context).

        Returns
        -------
        OnlineGaussianProcess
            The context's own GP, not a copy: call ``.copy()`` on it to keep a snapshot.
        """
        self.ValidateContext(context)
        return context.get_abstract_state(self._gp_index).get_value().gp

    def skipped_samples_in(self, context: Context) -> int:
        """Number of valid-flagged samples skipped because they were not finite.

        Parameters
        ----------
        context : pydrake.systems.framework.Context
            This system's context.
        """
        self.ValidateContext(context)
        return context.get_abstract_state(self._gp_index).get_value().skipped

    def reset_dataset(self, context: Context, gp: OnlineGaussianProcess | None = None) -> None:
        """Give a context a fresh copy of the template GP (or of ``gp``) and reset the held outputs to the prior.

        Parameters
        ----------
        context : pydrake.systems.framework.Context
            This system's context.
        gp : OnlineGaussianProcess, optional
            Dataset to copy instead of the template; same input and output dimensions.
        """
        self.ValidateContext(context)
        source = self._template if gp is None else gp
        if not isinstance(source, OnlineGaussianProcess) or (source.input_dim, source.output_dim) != (self._d, self._p):
            raise fail("GaussianProcessResidualLearner.reset_dataset", "gp",
                       f"None or an OnlineGaussianProcess with input_dim {self._d} and output_dim {self._p}", gp)
        context.get_mutable_abstract_state(self._gp_index).set_value(_GPHandle(source.copy()))
        context.get_mutable_discrete_state(self._mean_index).SetFromVector(np.zeros(self._p))
        if self._std_index is not None:
            context.get_mutable_discrete_state(self._std_index).SetFromVector(self._prior_std)

    @property
    def template_gp(self) -> OnlineGaussianProcess:
        """A copy of the initial GP every fresh context starts from."""
        return self._template.copy()

    @property
    def config(self) -> ResidualLearnerConfig:
        """The learner configuration."""
        return self._config

    # ------------------------------------------------------------------ ports
    def _port(self, port, name: str):
        if port is None:
            raise RuntimeError(f"{name} is not declared: the learner was built with ResidualLearnerConfig("
                               f"packed_input={self._config.packed_input})")
        return port

    def get_training_input_input_port(self):
        """Input port ``training_input`` ``(d,)``: GP input of the training sample (not with ``packed_input``)."""
        return self._port(self._training_input, "training_input")

    def get_training_target_input_port(self):
        """Input port ``training_target`` ``(p,)``: GP target of the training sample (not with ``packed_input``)."""
        return self._port(self._training_target, "training_target")

    def get_training_valid_input_port(self):
        """Input port ``training_valid`` ``(1,)``: the sample is used when > 0.5 (not with ``packed_input``)."""
        return self._port(self._training_valid, "training_valid")

    def get_query_input_port(self):
        """Input port ``query`` ``(d,)``: where the residual is predicted (not with ``packed_input``)."""
        return self._port(self._query, "query")

    def get_learning_sample_input_port(self):
        """Input port ``learning_sample`` ``(2d + p + 1,)`` = ``[x, y, valid, query]`` (``packed_input`` only)."""
        return self._port(self._learning_sample, "learning_sample")

    def get_prediction_output_port(self):
        """Output port ``prediction`` ``(p,)``: posterior mean at the last tick's query (ZOH)."""
        return self._prediction

    def get_prediction_std_output_port(self):
        """Output port ``prediction_std`` ``(p,)`` (latent std); raises ``RuntimeError`` if not declared."""
        if self._prediction_std is None:
            raise RuntimeError("prediction_std is not declared: construct with ResidualLearnerConfig(output_std=True)")
        return self._prediction_std
