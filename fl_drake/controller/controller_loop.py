"""The plant-free controller stepped by any outside loop: :class:`ControllerLoop`.

A robot's real-time loop, Drake's LCM driver or another lab's simulator calls a controller with a measurement and
expects a torque back. :class:`ControllerLoop` runs the very same :class:`~fl_drake.controller.ControllerDiagram`
that the simulation builders compose with a true plant, under its own Drake ``Simulator`` with the measurement as a
fixed input: ``step(t_k, q_k)`` evaluates the torque of step k (the live value of the contract,
:mod:`fl_drake.controller.controller_diagram`), then advances the controller to ``t_{k+1}``, which runs its updates
of ``t_k`` (estimator, pairing, learner) and nothing else. What the loop returns is what the composed simulation
applies, to rounding (``tests/test_controller_loop.py`` holds it to 1e-9 on both robots).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.systems.analysis import Simulator

from fl_drake import _validation as v
from fl_drake._blas import single_threaded_blas
from fl_drake.controller.controller_diagram import ControllerDiagram

__all__ = ["ControllerLoop"]

_TIME_TOLERANCE = 1e-6
"""Seconds: how far a step's ``t`` may be from the previous one plus one period."""
_ADVANCE_GUARD = 1e-8
"""Fraction of a period short of the next tick that a step advances to (far below the 1e-6 tick tolerance of
:func:`fl_drake._sampling.step_index`, far above floating-point rounding)."""


class ControllerLoop:
    """Step a :class:`~fl_drake.controller.ControllerDiagram` from outside, one control period at a time.

    Memory lives in the loop's one Context (the controller's estimator history, records and GP datasets); a second
    ``ControllerLoop`` on the same controller has its own.

    Parameters
    ----------
    controller : ControllerDiagram
        A plant-free controller (e.g. :func:`~fl_drake.controller.build_iiwa_controller`). Extra inputs (such as
        ``estimate_perturbation``) are held at zero.

    Examples
    --------
    >>> loop = ControllerLoop(build_iiwa_controller(IiwaTrackingConfig()))  # doctest: +SKIP
    >>> loop.reset(q0)                                                        # doctest: +SKIP
    >>> tau = loop.step(0.0, q0)   # hold tau until t = period_s            # doctest: +SKIP
    """

    def __init__(self, controller: ControllerDiagram) -> None:
        v.instance("ControllerLoop", "controller", controller, ControllerDiagram)
        self._controller = controller
        self._period = float(controller.period_s)
        self._n = controller.num_positions
        self._simulator = Simulator(controller.diagram)
        self._context = self._simulator.get_mutable_context()
        self._input = controller.get_measured_position_input_port()
        self._torque = controller.get_torque_output_port()
        self._next_time: float | None = None
        self._measured = None
        self._t0, self._steps = 0.0, 0

    @property
    def period_s(self) -> float:
        """The control period Tc [s]: the time between two :meth:`step` calls."""
        return self._period

    @property
    def controller(self) -> ControllerDiagram:
        """The controller this loop steps."""
        return self._controller

    @property
    def context(self):
        """The loop's root context of the controller Diagram (e.g. for :meth:`ControllerDiagram.gp`)."""
        return self._context

    def _position(self, method: str, name: str, value: object) -> np.ndarray:
        try:
            q = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise v.fail(f"ControllerLoop.{method}", name, f"an array of shape ({self._n},)", value) from None
        if q.shape != (self._n,):
            raise v.fail(f"ControllerLoop.{method}", name, f"an array of shape ({self._n},)",
                         f"shape {q.shape}")
        if not math.isfinite(q @ q) and not np.isfinite(q).all():  # |q|² overflows for huge finite q only
            raise v.fail(f"ControllerLoop.{method}", name, "finite values", q.tolist())
        return q

    def reset(self, q0: np.ndarray, t0: float = 0.0) -> None:
        """Prepare the first :meth:`step`, at ``t0``, from the position ``q0``; what was learned is kept.

        The estimator's history, the pairing records and the held values start afresh (the first step's velocity
        estimate is 0); the learners' GP datasets stay as they are (a fresh ``ControllerLoop`` starts from the
        controller's initial GPs).

        Parameters
        ----------
        q0 : array_like
            ``(n,)`` measured position at ``t0`` [rad].
        t0 : float
            Time of the first step [s]: a whole multiple of :attr:`period_s` (the controller's ticks).
        """
        q0 = self._position("reset", "q0", q0)
        if not v.is_real(t0) or not math.isfinite(float(t0)):
            raise v.fail("ControllerLoop.reset", "t0", "a finite time [s]", t0)
        t0 = float(t0)
        if abs(t0 / self._period - round(t0 / self._period)) * self._period > _TIME_TOLERANCE:
            raise v.fail("ControllerLoop.reset", "t0", f"a whole multiple of the period {self._period:g} s", t0)
        fresh = self._controller.diagram.CreateDefaultContext()
        for learner in self._controller.learners.values():  # keep what was learned
            gp = learner.gp_in(self._controller.subsystem_context(learner, self._context))
            learner.reset_dataset(self._controller.subsystem_context(learner, fresh), gp)
        for name in self._controller.extra_inputs:
            port = self._controller.diagram.GetInputPort(name)
            port.FixValue(fresh, np.zeros(port.size()))
        fresh.SetTime(t0)
        self._simulator.reset_context(fresh)
        self._context = self._simulator.get_mutable_context()
        self._measured = self._input.FixValue(self._context, q0)  # its value is rewritten by each step
        self._simulator.Initialize()
        self._next_time, self._t0, self._steps = t0, t0, 0

    def step(self, t: float, q_measured: np.ndarray) -> np.ndarray:
        """The torque to hold from ``t`` until the next step, from the position measured at ``t``.

        Parameters
        ----------
        t : float
            The step's time [s]: the ``t0`` of :meth:`reset` for the first step, then the previous one plus
            :attr:`period_s` (within 1e-6 s).
        q_measured : array_like
            ``(n,)`` measured joint positions at ``t`` [rad], finite.

        Returns
        -------
        numpy.ndarray
            ``(n,)`` torque [N·m], generalized order (0 on passive joints).

        Raises
        ------
        ValueError
            Before :meth:`reset`; for a ``t`` off the step sequence, a wrong shape or a non-finite value (nothing
            is learned from a refused step).
        """
        if self._next_time is None:
            raise v.fail("ControllerLoop.step", "t", "a step after reset(q0, t0)", t)
        if not v.is_real(t) or abs(float(t) - self._next_time) > _TIME_TOLERANCE:
            raise v.fail("ControllerLoop.step", "t", f"{self._next_time:.9g} s (the previous step + one period)", t)
        q = self._position("step", "q_measured", q_measured)
        with single_threaded_blas():  # the step's GP work on one BLAS thread, whatever the environment says
            self._measured.GetMutableData().get_mutable_value().SetFromVector(q)
            torque = self._torque.Eval(self._context).copy()
            self._steps += 1
            self._next_time = self._t0 + self._steps * self._period
            # stop just short of t_{k+1}: its updates must wait for its measurement. t0 + steps·Tc can land an ulp
            # beyond the time Drake gives that tick's periodic events, and AdvanceTo(t_{k+1}) then ran them with the
            # old measurement (found after a restart at t0 = 4.224 s, period 1 ms: the estimator stored q_k as
            # q_{k+1}, a zero velocity, then a doubled one). Every system reads its tick as floor(t/Tc + 1e-6).
            self._simulator.AdvanceTo(self._next_time - _ADVANCE_GUARD * self._period)
        return torque
