"""The swing-up controller behind DFKI's ``double_pendulum`` controller interface: :class:`DfkiPendubotController`.

DFKI's pendubot hardware loop (500 Hz) and their simulator call a controller object derived from
``double_pendulum.controller.abstract_controller.AbstractController``: ``init_()`` before a run, ``reset_()``
between runs and ``get_control_output_(x, t)`` once per step. :class:`DfkiPendubotController` offers the same three
methods (duck-typed: their package is not imported) around a :class:`~fl_drake.controller.ControllerLoop` of the
plant-free swing-up controller (:func:`~fl_drake.controller.build_pendubot_controller`: estimator, TVLQR along the
plan then the goal LQR, collocated PFL, online ε_a).

* **Convention.** DFKI's state ``x = (q1, q2, q̇1, q̇2)`` has q1 from hanging down and q2 relative to link 1, upright
  = (π, 0): fl_drake's (:class:`~fl_drake.models.PendubotParameters`). Only the positions are used (the controller
  estimates its velocities from them, as on the robot). The output is ``(τ1, 0)`` [N·m] (``(0, τ2)`` for an
  acrobot policy).
* **Clock.** The controller runs at the caller's ``dt``, which must be the period the policy was learned at. The
  first call after :meth:`~DfkiPendubotController.init_` (or :meth:`~DfkiPendubotController.reset_`) sets the
  caller's time origin ``t₀``: the plan starts there. The caller's clock is a float sum of ``dt`` steps: a ``t``
  within 1e-6 s of the next grid point ``t₀ + k dt`` is that point. A ``t`` on a later grid point means the
  controller was off (DFKI's reset wrapper stops calling it while it moves the robot): the estimator restarts from
  the measured position at that point (the plan's clock keeps running), and no training pair spans the gap. A ``t``
  behind the next grid point or off the grid is refused with a ``ValueError`` naming it, before anything is learned.
* **Any start.** A policy with a plan library (:func:`~fl_drake.experiments.any_start_policy`) runs the
  :class:`~fl_drake.controller.LibraryStabilizer`: after a gap it takes over from wherever the robot is (a library
  plan that passes near, or home first), so DFKI's reset wrapper ``GlobalPolicyTestingControllerV2`` can drive it
  through the global protocol (:func:`~fl_drake.experiments.run_global_swingup` simulates that protocol). Without a
  library the plan's clock keeps running across a gap.
"""

from __future__ import annotations

import math

import numpy as np

from fl_drake import _validation as v
from fl_drake.controller.controller_loop import ControllerLoop
from fl_drake.controller.pendubot_controller import build_pendubot_controller
from fl_drake.experiments.pendubot_policy import SwingUpPolicy
from fl_drake.experiments.pendubot_session import PendubotLearningSession, save_trial_csv

__all__ = ["DfkiPendubotController", "save_trial_csv"]

_TIME_TOLERANCE = 1e-6
"""Seconds: a caller's time this close to a grid point is that grid point."""


class DfkiPendubotController:
    """A swing-up policy (or the next trial of a learning session) as a DFKI ``AbstractController``.

    Parameters
    ----------
    policy_or_session : SwingUpPolicy or PendubotLearningSession
        A policy (its ε_a keeps learning during the run unless ``learn_online`` is False) or a session, whose next
        trial this controller runs (the session carries what it learned into :meth:`finish_trial
        <fl_drake.experiments.PendubotLearningSession.finish_trial>`).
    dt : float
        The caller's step [s], > 0: the policy's control period (DFKI's benchmark: 0.002).
    learn_online : bool
        Keep learning ε_a during the run (a session's controller follows ``config.learn``).

    Attributes
    ----------
    loop : ControllerLoop
        The loop stepping the plant-free controller (its ``context`` holds the live ε_a GP).
    policy : SwingUpPolicy
        The policy run.
    dt : float
        The step [s].
    restarts : int
        How many times the controller restarted after a gap since :meth:`init_`.

    Raises
    ------
    ValueError
        ``DfkiPendubotController.dt`` when ``dt`` is not the policy's period; a session that is done.
    """

    def __init__(self, policy_or_session: SwingUpPolicy | PendubotLearningSession, dt: float = 0.002, *,
                 learn_online: bool = True) -> None:
        o = "DfkiPendubotController"
        session = None
        if isinstance(policy_or_session, PendubotLearningSession):
            session = policy_or_session
            if session.done:
                raise v.fail(o, "policy_or_session", "a session with a next trial (not done)",
                             f"done after {session.trials} trial(s)")
            policy, learn_online = session.policy, session.config.learn
        elif isinstance(policy_or_session, SwingUpPolicy):
            policy = policy_or_session
            learn_online = v.boolean(o, "learn_online", learn_online)
        else:
            raise v.fail(o, "policy_or_session", "a SwingUpPolicy or a PendubotLearningSession",
                         type(policy_or_session).__name__)
        dt = v.positive(o, "dt", dt, unit="s")
        period = policy.settings.period_s
        if abs(dt - period) > 1e-9 * period:
            raise v.fail(o, "dt", f"the policy's control period {period:g} s (a policy learned at another period "
                         "is refused: learn it at the caller's dt)", dt)
        self.policy, self.dt, self._learn = policy, float(dt), learn_online
        self.loop = ControllerLoop(build_pendubot_controller(policy, learn_online))
        self._fresh_loop = True
        self._origin: float | None = None
        self._next = 0
        self.restarts = 0
        if session is not None:
            session.attach_controller(self)

    def init_(self) -> None:
        """Start a run: the next :meth:`get_control_output_` is the plan's t = 0 (at the caller's time), with the
        ε_a GP of the policy (what an earlier run of this object learned is dropped)."""
        if not self._fresh_loop:
            self.loop = ControllerLoop(build_pendubot_controller(self.policy, self._learn))
            self._fresh_loop = True
        self._origin, self._next, self.restarts = None, 0, 0

    def reset_(self) -> None:
        """Start again at the next call, as :meth:`init_`, but keep the ε_a learned so far."""
        self._origin, self._next, self.restarts = None, 0, 0

    def _positions(self, x: object) -> np.ndarray:
        o = "DfkiPendubotController.get_control_output_"
        try:
            state = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise v.fail(o, "x", "a state (q1, q2, q̇1, q̇2) of shape (4,)", x) from None
        if state.shape != (4,):
            raise v.fail(o, "x", "a state (q1, q2, q̇1, q̇2) of shape (4,)", f"shape {state.shape}")
        q = state[:2].copy()
        if not np.isfinite(q).all():
            raise v.fail(o, "x", "finite positions (q1, q2)", state.tolist())
        return q

    def get_control_output_(self, x: np.ndarray, t: float | None = None) -> np.ndarray:
        """The torque to apply from ``t`` for one step ``dt``.

        Parameters
        ----------
        x : array_like
            (4,) state (q1, q2, q̇1, q̇2) [rad, rad/s] in DFKI's convention; only the positions are used.
        t : float
            The caller's time [s]: the next grid point (within 1e-6 s), or a later one after a gap (the controller
            restarts from ``x``).

        Returns
        -------
        numpy.ndarray
            (2,) torque [N·m]: (τ1, 0) for a Pendubot policy, (0, τ2) for an acrobot's.

        Raises
        ------
        ValueError
            For a ``t`` behind the next grid point or off the grid, a missing or non-finite ``t``, a state of
            another shape or non-finite positions (nothing is learned from a refused call).
        """
        o = "DfkiPendubotController.get_control_output_"
        q = self._positions(x)
        if not v.is_real(t) or not math.isfinite(float(t)):
            raise v.fail(o, "t", "the caller's finite time [s]", t)
        t = float(t)
        if self._origin is None:
            self._origin, self._next = t, 0
            self.loop.reset(q, 0.0)
        else:
            steps = (t - self._origin) / self.dt
            k = round(steps)
            expected = self._origin + self._next * self.dt
            if abs(t - self._origin - k * self.dt) > _TIME_TOLERANCE:
                raise v.fail(o, "t", f"a time on the {self.dt:g}-s grid from {self._origin:.9g} s (the next is "
                             f"{expected:.9g} s)", t)
            if k < self._next:
                raise v.fail(o, "t", f"{expected:.9g} s or later on the grid (the next step; it went back in time)", t)
            if k > self._next:  # the controller was off: restart from the measured state, nothing across the gap
                self.loop.reset(q, k * self.dt)
                self.restarts += 1
            self._next = k
        torque = self.loop.step(self._next * self.dt, q)
        self._next += 1
        self._fresh_loop = False
        return np.array(torque, dtype=float)  # joint order, 0 on the passive joint
