"""Which function runs a config: the table :data:`RUNNERS` (internal module of :mod:`fl_drake.robustness`).

Both sides of the table are import paths ``"module:qualname"``, so importing :mod:`fl_drake.robustness` imports
neither the experiments nor pydrake. To make a new config type sweepable, add one line::

    "fl_drake.experiments.my_module:MyConfig": "fl_drake.experiments.my_module:run_my_experiment",

The runner is called as ``runner(config)`` in a worker process and may return anything
:func:`fl_drake.robustness.run_sweep` can turn into JSON (see its ``runner`` parameter). A subclass of a listed
config type uses its parent's entry unless it has its own.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

__all__ = ["RUNNERS", "import_path", "resolve", "runner_for"]

RUNNERS: dict[str, str] = {
    "fl_drake.experiments.iiwa_tracking:IiwaTrackingConfig": "fl_drake.experiments.iiwa_tracking:run_iiwa_tracking",
    "fl_drake.experiments.pendubot_config:PendubotSwingUpConfig":
        "fl_drake.experiments.pendubot_learning:run_pendubot_swingup",
    "fl_drake.experiments.pendubot_policy:PolicyTrialConfig":
        "fl_drake.experiments.pendubot_policy:run_policy_trial_config",
    "fl_drake.experiments.pendubot_robustness:RobustnessPoint":
        "fl_drake.experiments.pendubot_robustness:run_robustness_point",
}
"""Config type ``"module:qualname"`` → runner ``"module:function"`` (one line per sweepable config type)."""


def resolve(path: str) -> Callable[[object], object]:
    """The object at an import path ``"package.module:name"`` (``name`` may be dotted, e.g. ``"Class.method"``).

    Parameters
    ----------
    path : str
        ``"module:qualname"``.

    Raises
    ------
    ImportError, AttributeError
        If the module or the name does not exist (the worker records this as an executor failure).
    """
    module_name, _, qualname = path.partition(":")
    if not module_name or not qualname:
        raise ImportError(f"runner: expected an import path 'module:function', received {path!r}")
    obj: object = importlib.import_module(module_name)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj  # type: ignore[return-value]


def import_path(runner: object) -> str:
    """The import path ``"module:qualname"`` of a module-level callable (or the path itself, checked).

    Parameters
    ----------
    runner : callable or str
        A function (or other callable) importable by name from its module, or its import path.

    Raises
    ------
    ValueError
        If ``runner`` is a lambda, a local function, a ``functools.partial``, a callable instance, or a path
        that does not import to a callable.
    """
    if isinstance(runner, str):
        try:
            obj = resolve(runner)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"runner: expected an importable 'module:function' path, received {runner!r} "
                             f"({type(exc).__name__}: {exc})") from None
        if not callable(obj):
            raise ValueError(f"runner: expected a path to a callable, received {runner!r} (a {type(obj).__name__})")
        return runner
    module = getattr(runner, "__module__", None)
    qualname = getattr(runner, "__qualname__", None)
    expected = "a module-level callable config -> result (picklable by name; not a lambda, local function or partial)"
    if not callable(runner) or not isinstance(module, str) or not isinstance(qualname, str) or "<" in qualname:
        raise ValueError(f"runner: expected {expected}, received {runner!r}")
    path = f"{module}:{qualname}"
    try:
        found = resolve(path)
    except (ImportError, AttributeError):
        found = None
    if found is not runner:
        raise ValueError(f"runner: expected {expected}, received {runner!r} ({path} does not import to it)")
    return path


def runner_for(config: object, where: str) -> str:
    """The runner path of ``config`` from :data:`RUNNERS` (the first entry along the type's MRO).

    Parameters
    ----------
    config : object
        A run config.
    where : str
        Its name in error messages (e.g. ``"configs[2]"``).

    Raises
    ------
    ValueError
        If no entry matches; the message says how to add one or pass ``runner=``.
    """
    for cls in type(config).__mro__:
        path = RUNNERS.get(f"{cls.__module__}:{cls.__qualname__}")
        if path is not None:
            return path
    name = f"{type(config).__module__}:{type(config).__qualname__}"
    raise ValueError(f"{where}: expected a config type listed in fl_drake.robustness.RUNNERS "
                     f"({sorted(RUNNERS)}), received a {name}; pass runner= or add "
                     f"'{name}': 'module:function' to RUNNERS in fl_drake/robustness/_runners.py")
