"""One BLAS thread inside fl_drake's own hot loops, without ``OPENBLAS_NUM_THREADS`` (private module).

The learned loops call BLAS thousands of times per simulated second on small matrices (a GP window of a few hundred
samples). Threaded OpenBLAS gains nothing there, and when the machine is busy its worker threads spin for cores they
do not get: the loop runs several times slower (2.9x for a learned iiwa run beside one busy process, up to 19x for a
3-link arm). :func:`single_threaded_blas` limits every loaded BLAS library to one thread for the duration of a
region and restores the caller's own setting when the region ends; nothing is changed for good in the user's process.

Cost and granularity
--------------------
Changing a BLAS library's thread count is not free. Measured on a 2-core machine (two OpenBLAS libraries loaded,
numpy's and scipy's; the machine shared with other work): an outermost region costs 15-30 us when the counts have to
change, about 2-4 us when every library already runs one thread (``OPENBLAS_NUM_THREADS=1``: nothing is changed
then) and a nested region about 0.5 us (a ``nullcontext`` costs 0.2 us). That is a large part of one GP update
(20-150 us): the limit belongs around whole simulations, experiments and batch computations, not around each control
tick. ``benchmarks/bench_threads.py`` measures both placements on the README's learned iiwa loop.

Why threadpoolctl
-----------------
``threadpoolctl`` (a dependency of fl_drake: small, pure Python, from the joblib project, used by scikit-learn)
finds the BLAS libraries actually loaded in the process and knows each vendor's thread API (OpenBLAS with its symbol
prefixes and suffixes, e.g. numpy's ``scipy_openblas64_``; MKL; BLIS; FlexiBLAS) and OpenBLAS's rule that only one
Python thread may set a process-wide pool. Writing that ourselves would mean ctypes code per vendor; the environment
variable is no alternative because it is read once, when the library is loaded.

Scope
-----
The limit is per Python thread's region nesting but, for OpenBLAS built with pthreads (the PyPI wheels), the thread
count itself is process-wide: regions entered concurrently by several Python threads follow threadpoolctl's rule
(the first thread that set a limit controls OpenBLAS; the others' requests are ignored). The BLAS libraries are
found when an outermost region starts (numpy's and scipy's are loaded first); one loaded inside a region is not
limited by that region.
"""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Callable
from typing import Any, ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

__all__ = ["limit_for", "single_threaded_blas", "tick_region"]

_P = ParamSpec("_P")
_R = TypeVar("_R")


class _ThreadState(threading.local):
    """Region nesting of the current Python thread: depth and the limiter of its outermost region."""

    depth = 0
    limiter: Any = None


_STATE = _ThreadState()
_cache: tuple[ThreadpoolController | None, int] = (None, -1)
_cache_lock = threading.Lock()


def _blas_controller() -> ThreadpoolController:
    """The BLAS libraries loaded in the process, rediscovered when ``sys.modules`` has grown (about a millisecond).

    numpy and scipy.linalg are imported first, so that both of fl_drake's BLAS libraries are found; a module
    imported later may load another library, hence the rediscovery (threadpoolctl's own cache uses the same rule).
    """
    global _cache
    controller, n_modules = _cache
    if controller is None or n_modules != len(sys.modules):
        with _cache_lock:
            import numpy  # noqa: F401  - numpy's BLAS
            import scipy.linalg  # noqa: F401  - scipy's BLAS (a second library in the PyPI wheels)

            n_modules = len(sys.modules)
            controller = ThreadpoolController().select(user_api="blas")
            _cache = (controller, n_modules)
    return controller


def _limit_to_one() -> Any:
    """Limit every BLAS library to one thread; the limiter to exit later, or None if all already run one."""
    controller = _blas_controller()
    if all(lib.get_num_threads() in (1, None) for lib in controller.lib_controllers):
        return None
    limiter = controller.limit(limits=1)
    limiter.__enter__()
    return limiter


class _SingleThreadedBlas:
    """The context manager and decorator returned by :func:`single_threaded_blas` (one shared, stateless instance)."""

    __slots__ = ()

    def __enter__(self) -> _SingleThreadedBlas:
        state = _STATE
        if state.depth == 0:
            state.limiter = _limit_to_one()
        state.depth += 1
        return self

    def __exit__(self, *exc_info: object) -> None:
        state = _STATE
        state.depth -= 1
        if state.depth == 0:
            limiter, state.limiter = state.limiter, None
            if limiter is not None:
                limiter.__exit__(None, None, None)

    def __call__(self, fn: Callable[_P, _R]) -> Callable[_P, _R]:
        return limit_for(fn)

    def __repr__(self) -> str:
        return "single_threaded_blas()"


_REGION = _SingleThreadedBlas()


def single_threaded_blas() -> _SingleThreadedBlas:
    """A region in which every loaded BLAS library uses one thread; the previous counts come back on exit.

    Use it as a context manager (``with single_threaded_blas(): simulator.AdvanceTo(t)``) or as a decorator
    (``@single_threaded_blas()``, the same as :func:`limit_for`). Regions nest: only the outermost one of a Python
    thread changes and restores the thread counts, an inner one costs about half a microsecond. When every BLAS
    library already runs one thread (e.g. ``OPENBLAS_NUM_THREADS=1``) nothing is changed. The restore also happens
    when the region is left by an exception.

    Returns
    -------
    object
        A reusable, re-entrant context manager that is also a decorator.

    Notes
    -----
    An outermost region costs tens of microseconds (see the module notes): put it around a whole simulation,
    experiment or batch computation, not around each control tick. Python threads each have their own nesting; the
    thread count of OpenBLAS built with pthreads is process-wide (threadpoolctl lets one Python thread control it).
    """
    return _REGION


def limit_for(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """Decorate ``fn`` so that each call runs inside :func:`single_threaded_blas`.

    Parameters
    ----------
    fn : callable
        The function or method to wrap; its name, docstring and signature are kept (``functools.wraps``).

    Returns
    -------
    callable
        ``fn`` with one BLAS thread during each call (nested calls cost only the depth count).
    """

    @functools.wraps(fn)
    def limited(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        with _REGION:
            return fn(*args, **kwargs)

    return limited


_RECHECK_EVERY = 1000
"""Tick regions between two checks of the thread counts when every BLAS library was found at one thread."""


class _TickRegion:
    """The region of :func:`tick_region`: nothing while the libraries are known to run one thread, else a region."""

    __slots__ = ()

    def __enter__(self) -> _TickRegion:
        state = _STATE
        if state.depth == 0:
            known = getattr(state, "single_for", 0)
            if known > 0:  # checked recently: every library runs one thread (e.g. OPENBLAS_NUM_THREADS=1)
                state.single_for = known - 1
                state.tick_open = False
                return self
            state.limiter = _limit_to_one()
            if state.limiter is None:
                state.single_for = _RECHECK_EVERY
        state.depth += 1
        state.tick_open = True
        return self

    def __exit__(self, *exc_info: object) -> None:
        state = _STATE
        if not getattr(state, "tick_open", False):
            return
        state.tick_open = state.depth > 1
        _REGION.__exit__(*exc_info)


_TICK = _TickRegion()


def tick_region() -> _TickRegion:
    """A :func:`single_threaded_blas` region for one control tick's BLAS work, cheap when nothing must change.

    The learner's per-tick GP calls run in it, so that a user's own ``Simulator.AdvanceTo`` loop gets one BLAS
    thread without ``OPENBLAS_NUM_THREADS``. Inside an outer region (an experiment, :class:`ControllerLoop`) it costs
    the depth count; when every BLAS library was found at one thread it re-checks only every
    ``_RECHECK_EVERY`` ticks (a fraction of a microsecond per tick); otherwise it sets and restores the counts
    (the outermost-region cost of :func:`single_threaded_blas`).

    Returns
    -------
    object
        A reusable context manager (not re-entrant across Python threads' tick flags; one per thread).
    """
    return _TICK
