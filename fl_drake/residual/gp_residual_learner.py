"""Drake LeafSystem that learns a residual online with :class:`~fl_drake.learning.OnlineGaussianProcess`.

**The step contract** (the one of every sampled system inside the plant-free controller,
:mod:`fl_drake.controller.controller_diagram`). Steps are ``t_k = k Tc``. During step k -- from ``t_k`` until the
next tick, before *and* after the updates at ``t_k`` -- the output ``prediction`` is ε_k, the posterior mean at the
query of step k, ``(q̂_k, q̂̇_k, u_k)``, of the GP holding the pairs added up to ``t_{k−1}``:

* before this system's update at ``t_k`` it is computed live from the ``query`` input (direct feedthrough), so a
  discrete plant that steps at ``t_k`` -- in whatever phase -- and an outside loop that evaluates the controller at
  ``t_k`` get ε_k;
* the periodic *discrete* update at ``t_k`` holds ε_k with its step index in discrete state (the output is then the
  held value until the next tick: an integrator or a finer plant step inside the period sees ε_k too), and only then
  adds the training pair on the ``training_pair`` input (of step ``k − lag``, formed from what the controller
  output; see :mod:`fl_drake.residual.residual_targets`).

The update is a discrete (not an unrestricted) update because Drake copies a system's abstract state -- here the
GP -- at every unrestricted update of that system, an O(n²) copy per tick.

*Where the dataset lives.* Each context owns its own GP, held in an abstract-state box (``_GPHandle``), mutated *in
place* by the discrete update (Drake does not see that write; nothing cached depends on it but this system's own
prediction, which is keyed by the step). Guarantees: the ``gp`` passed in is copied at construction and never
mutated (the template); every fresh context starts from an independent copy of the template; ``context.Clone()``
deep-copies the dataset (once); :meth:`reset_dataset` puts a context back to a copy of the template.

*The step's prediction in the box* (documented exception to "memory lives in the Context" state -- it lives in
the context's own box, not in the system): the box keeps the prediction of the current step (step index, mean,
std) from its first evaluation until the step changes. That saves the update a second prediction, and it is what
keeps ε_k fixed through the tick: the GP is updated in place inside the discrete update, while other systems'
discrete updates of the same tick (a world's ``ZeroOrderHold``) may still read this output. It is keyed by the
step index alone: within a step the query is the step's (the contract). :meth:`reset_dataset` and a fresh context
start without it. (Fixing a different query by hand at the same time without stepping would reuse it: step the
Simulator instead.)

Samples with non-finite entries are skipped (counted in :meth:`skipped_samples_in`).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, EventStatus, LeafSystem

from fl_drake._blas import tick_region
from fl_drake._sampling import step_index
from fl_drake._validation import boolean, fail, instance, positive
from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.residual.residual_targets import RESTART, RESTART_AND_ADD

__all__ = ["GaussianProcessResidualLearner"]


_SPREAD_WINDOW = 200
"""Consecutive-target differences behind the targets' tick-to-tick noise estimate (the latest ones) [pairs]."""
TARGET_NOISE_WIDENING = 1.0
"""Multiple of the targets' tick-to-tick noise σ_y added to the extrapolation limit's half width: one standard
deviation. Measured on a grid {0, 0.1, 0.2, 0.5, 1} (iiwa, 20 % mismatch, seed 0 unless said): through LCM with a
20-bit encoder and friction (2 s) 0 and 0.1 let the run diverge (nominal/learned 0.13-0.78), 0.2 left seed 2 at
0.91, 0.5 and 1 gave >= 1.97 on seeds 0-2; with the iiwa friction preset unmodelled (20 s) 0.5 fell to 10-17 where 1
gives 122-305; white torque noise of 0.1 N·m: learned/oracle <= 0.91 (0), 1.62 (0.5), 3.12 (1) -- the narrow
region acts as a time-delay estimate of the disturbance, which helps there and is what diverged through LCM."""


class _TargetNoise:
    """Robust tick-to-tick noise of the targets added, per output: ``1.4826 / √2 · median |y_k − y_{k−1}|`` over
    the latest :data:`_SPREAD_WINDOW` consecutive pairs (a one-off jump -- a regime change -- barely moves it)."""

    __slots__ = ("last", "steps", "count", "std")

    def __init__(self, p: int) -> None:
        self.last: np.ndarray | None = None  # the latest target added (None: none since the dataset (re)started)
        self.steps = np.zeros((_SPREAD_WINDOW, p))
        self.count = 0
        self.std = np.zeros(p)

    def add(self, y: np.ndarray) -> None:
        if self.last is not None:
            self.steps[self.count % _SPREAD_WINDOW] = np.abs(y - self.last)
            self.count += 1
            n = min(self.count, _SPREAD_WINDOW)
            middle = np.partition(self.steps[:n], ((n - 1) // 2, n // 2), axis=0)  # np.median without its wrapper
            self.std = (1.4826 / math.sqrt(2.0) / 2.0) * (middle[(n - 1) // 2] + middle[n // 2])
        self.last = y.copy()

    def copy(self) -> _TargetNoise:
        out = _TargetNoise(self.steps.shape[1])
        out.last = None if self.last is None else self.last.copy()
        out.steps, out.count, out.std = self.steps.copy(), self.count, self.std.copy()
        return out


class _GPHandle:
    """Box around one context's GP (the system's abstract state), with the memo of the step's prediction and the
    latest targets' noise (:class:`_TargetNoise`, the extrapolation limit's centre and width).

    ``copy.deepcopy`` (what pydrake's ``Value[object].Clone()`` calls) returns a new box holding an independent
    ``gp.copy()`` and no memo.
    """

    __slots__ = ("gp", "skipped", "memo_step", "memo_mean", "memo_std", "targets")

    def __init__(self, gp: OnlineGaussianProcess, skipped: int = 0, targets: _TargetNoise | None = None) -> None:
        self.gp = gp
        self.skipped = skipped
        self.targets = _TargetNoise(gp.output_dim) if targets is None else targets
        self.clear()

    def clear(self) -> None:
        """Forget the memoised prediction."""
        self.memo_step = None
        self.memo_mean = self.memo_std = None

    def __deepcopy__(self, memo: dict) -> _GPHandle:
        return _GPHandle(self.gp.copy(), self.skipped, self.targets.copy())

    def __copy__(self) -> _GPHandle:
        return self.__deepcopy__({})


class GaussianProcessResidualLearner(LeafSystem):
    """Online GP regression of a residual: ε_k at the query of step k, learning from the pairs of past steps.

    Ports
    -----
    input ``training_pair`` : (d + p + 1,)
        ``[X (d), Y (p), valid (1)]``, the layout of the residual targets' ``training_pair`` output; added at the
        update of ``t_k`` when ``valid > 0.5`` (and ``config.learn``). ``valid`` exactly −1 or 2 (a residual
        target's lag search changed the pairing: :data:`~fl_drake.residual.residual_targets.RESTART`,
        ``RESTART_AND_ADD``) first puts the dataset back to a copy of the initial ``gp`` (with 2 the pair is then
        added).
    input ``query`` : (d,)
        Where ε of the current step is predicted.
    input ``inertia_correction`` : (p²,)
        Only with ``inertia_correction=True``: ``ΔM̂`` (row-major, [N·m per rad/s²]) of the pairing
        (:class:`~fl_drake.residual.TorqueResidualTarget`, whose pairs are then ``Y − ΔM̂ q̈``); the prediction adds
        ``ΔM̂ u`` with ``u`` the last p entries of the query (the commanded acceleration).
    output ``prediction`` : (p,)
        ε_k, posterior mean [units of the GP targets] (plus ``ΔM̂ u_k`` with ``inertia_correction``; see the module
        docstring for the timing).
    output ``prediction_std`` : (p,)
        Its latent std (only with ``config.output_std``).

    Parameters
    ----------
    gp : OnlineGaussianProcess
        Initial dataset and hyperparameters (copied; the object passed in is never mutated).
    period_s : float
        Control period Tc [s], finite and > 0 (keyword). The first tick is at t = 0.
    learn : bool
        ``False`` = prediction only from the given (pre-trained) GP; the dataset never changes (keyword).
    output_std : bool
        Declare the ``prediction_std`` output port (keyword).
    inertia_correction : bool
        Declare the ``inertia_correction`` input port and add ``ΔM̂ u`` to the prediction (keyword; needs
        ``input_dim >= output_dim``).
    extrapolation_limit : float
        Largest departure of the GP mean at the query from the target of the latest pair added, per output, in
        units of the GP's output scale, >= 0 (keyword; 0 = no limit): the mean is clipped to
        ``last_y ± (extrapolation_limit · max(output_scale, |last_y|) + w σ_y)`` (before ``ΔM̂ u``), ``σ_y`` the
        targets' tick-to-tick noise (``1.4826/√2 · median |y_k − y_{k−1}|`` over the latest 200 pairs, robust to
        one jump), ``w`` :data:`TARGET_NOISE_WIDENING`. Measured on the iiwa: in steady tracking the departure
        stays below 0.005 output scales; in the first 50 ms after a 2-kg payload the GP, fitting the old and the
        new regime side by side with its small noise, extrapolated up to 32 output scales (22 N·m) away from its
        newest sample, alternating in sign from tick to tick. Without ``σ_y`` the clip passed the noise of single
        targets on to the command: through LCM with a 20-bit encoder and friction (the GP departing by a median
        0.53 output scales from the noisy newest target) it made the learned controller 2.4–7.7× *worse* than
        nominal; with it 1.9–12.7× better.
    """

    def __init__(self, gp: OnlineGaussianProcess, *, period_s: float, learn: bool = True,
                 output_std: bool = False, inertia_correction: bool = False,
                 extrapolation_limit: float = 0.0) -> None:
        super().__init__()
        owner = "GaussianProcessResidualLearner"
        instance(owner, "gp", gp, OnlineGaussianProcess)
        d, p = gp.input_dim, gp.output_dim
        self._template, self._d, self._p = gp.copy(), d, p
        self._period = positive(owner, "period_s", period_s, unit="s")
        self._learn, self._std = boolean(owner, "learn", learn), boolean(owner, "output_std", output_std)
        self._training_pair = self.DeclareVectorInputPort("training_pair", d + p + 1)
        self._query = self.DeclareVectorInputPort("query", d)
        limit = positive(owner, "extrapolation_limit", extrapolation_limit, allow_zero=True)
        self._limit = None if limit == 0.0 else limit
        self._scale = np.asarray(gp.output_scale, dtype=float)
        self._inertia = None
        if boolean(owner, "inertia_correction", inertia_correction):
            if d < p:
                raise fail(owner, "inertia_correction", f"False for a GP with input_dim {d} < output_dim {p}", True)
            self._inertia = self.DeclareVectorInputPort("inertia_correction", p * p)
        self._gp_index = self.DeclareAbstractState(AbstractValue.Make(_GPHandle(self._template.copy())))
        # [held step (−1: none), mean (p), std (p)]
        self._held_index = self.DeclareDiscreteState(np.concatenate(([-1.0], np.zeros(2 * p))))
        tickets = {self.time_ticket(), self._query.ticket(), self.discrete_state_ticket(self._held_index),
                   self.abstract_state_ticket(self._gp_index)}
        if self._inertia is not None:
            tickets.add(self._inertia.ticket())
        self._prediction = self.DeclareVectorOutputPort("prediction", p, self._calc_mean,
                                                        prerequisites_of_calc=tickets)
        self._prediction_std = None
        if self._std:
            self._prediction_std = self.DeclareVectorOutputPort("prediction_std", p, self._calc_std,
                                                                prerequisites_of_calc=tickets)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)

    # ------------------------------------------------------------------ the step's prediction
    def _step_prediction(self, context: Context, k: int) -> tuple[np.ndarray, np.ndarray | None]:
        """``(mean, std)`` of step k: held after this system's update at ``t_k``, else live (memoised)."""
        held = context.get_discrete_state(self._held_index).get_value()
        p = self._p
        if held[0] == k:
            return held[1:1 + p], held[1 + p:] if self._std else None
        handle = context.get_abstract_state(self._gp_index).get_value()
        if handle.memo_step == k:  # predicted at this step's query already (the query is the step's, by contract)
            return handle.memo_mean, handle.memo_std
        query = self._query.Eval(context)
        with tick_region():  # one BLAS thread without OPENBLAS_NUM_THREADS (fl_drake._blas)
            if self._std:
                mean, std = handle.gp.predict(query, return_std=True)
            else:
                mean, std = handle.gp.predict(query, validate=False), None
        last = handle.targets.last
        if self._limit is not None and last is not None:  # the trust region around the newest sample
            bound = self._limit * np.maximum(self._scale, np.abs(last)) + TARGET_NOISE_WIDENING * handle.targets.std
            mean = np.clip(mean, last - bound, last + bound)
        if self._inertia is not None:  # + ΔM̂ u: the slope in u the window cannot show the GP
            p = self._p
            mean = mean + self._inertia.Eval(context).reshape(p, p) @ query[self._d - p:]
        handle.memo_step, handle.memo_mean, handle.memo_std = k, mean, std
        return mean, std

    def _calc_mean(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._step_prediction(context, step_index(context.get_time(), self._period))[0])

    def _calc_std(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._step_prediction(context, step_index(context.get_time(), self._period))[1])

    def _update(self, context: Context, discrete_state) -> EventStatus:
        k = step_index(context.get_time(), self._period)
        held = context.get_discrete_state(self._held_index).get_value()
        if held[0] == k:  # this step was handled already (time did not advance)
            return EventStatus.Succeeded()
        mean, std = self._step_prediction(context, k)
        out = discrete_state.get_mutable_value(self._held_index)
        p = self._p
        out[0] = k
        out[1:1 + p] = mean
        if std is not None:
            out[1 + p:] = std
        if self._learn:
            pair = self._training_pair.Eval(context)
            d = self._d
            flag = pair[d + p]
            if flag == RESTART or flag == RESTART_AND_ADD:  # the pairing changed: the earlier pairs are wrong
                handle = context.get_abstract_state(self._gp_index).get_value()
                handle.gp, handle.targets = self._template.copy(), _TargetNoise(p)
            if flag > 0.5:
                handle = context.get_abstract_state(self._gp_index).get_value()
                if math.isfinite(pair @ pair) or np.isfinite(pair).all():
                    with tick_region():
                        handle.gp.add(pair[:d], pair[d:d + p], validate=False)  # the memo of step k stays
                    handle.targets.add(pair[d:d + p])
                else:
                    handle.skipped += 1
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
        """Give a context a fresh copy of the template GP (or of ``gp``) and forget the held prediction.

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
        held = np.zeros(1 + 2 * self._p)
        held[0] = -1.0
        context.get_mutable_discrete_state(self._held_index).SetFromVector(held)

    @property
    def template_gp(self) -> OnlineGaussianProcess:
        """A copy of the initial GP every fresh context starts from."""
        return self._template.copy()

    @property
    def period_s(self) -> float:
        """The control period Tc [s]."""
        return self._period

    @property
    def learns(self) -> bool:
        """Whether the update adds the training pairs (False: prediction only)."""
        return self._learn

    # ------------------------------------------------------------------ ports
    def get_training_pair_input_port(self):
        """Input port ``training_pair`` ``(d + p + 1,)``: ``[X, Y, valid]``."""
        return self._training_pair

    def get_inertia_correction_input_port(self):
        """Input port ``inertia_correction`` ``(p²,)``; raises ``RuntimeError`` if not declared."""
        if self._inertia is None:
            raise RuntimeError("inertia_correction is not declared: construct with inertia_correction=True")
        return self._inertia

    def get_query_input_port(self):
        """Input port ``query`` ``(d,)``: where ε of the current step is predicted."""
        return self._query

    def get_prediction_output_port(self):
        """Output port ``prediction`` ``(p,)``: ε of the current step."""
        return self._prediction

    def get_prediction_std_output_port(self):
        """Output port ``prediction_std`` ``(p,)`` (latent std); raises ``RuntimeError`` if not declared."""
        if self._prediction_std is None:
            raise RuntimeError("prediction_std is not declared: construct with output_std=True")
        return self._prediction_std
