"""Records of a sweep and their JSON form (internal module of :mod:`fl_drake.robustness`, public names inside).

Nothing here imports numpy or pydrake: a spawned worker imports this module before its initializer has set
``OPENBLAS_NUM_THREADS``. numpy values are recognised through ``sys.modules`` (a value cannot be a numpy array
unless numpy is already loaded).
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from fl_drake.choices import FailureOrigin

__all__ = [
    "FailureOrigin",
    "SweepError",
    "SweepRecord",
    "canonical_json",
    "config_key",
    "read_lines",
    "to_json",
]


@dataclass(frozen=True)
class SweepError:
    """The exception of a failed point, as plain text.

    Attributes
    ----------
    type : str
        Qualified exception type, e.g. ``"ValueError"`` or ``"concurrent.futures.process.BrokenProcessPool"``.
    message : str
        ``str(exception)``.
    traceback : str
        The formatted traceback (from the worker for a runner failure, from the parent for an executor failure).
    origin : FailureOrigin
        ``"runner"`` or ``"executor"`` (see :class:`FailureOrigin`).
    """

    type: str
    message: str
    traceback: str
    origin: FailureOrigin = FailureOrigin.RUNNER

    @classmethod
    def from_exception(cls, exc: BaseException, origin: FailureOrigin | str) -> SweepError:
        """The record of ``exc``.

        Parameters
        ----------
        exc : BaseException
            The exception (with its ``__traceback__``).
        origin : FailureOrigin or str
            ``"runner"`` or ``"executor"``.
        """
        import traceback

        kind = type(exc)
        name = kind.__qualname__ if kind.__module__ == "builtins" else f"{kind.__module__}.{kind.__qualname__}"
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        return cls(type=name, message=str(exc), traceback=text, origin=FailureOrigin(origin))

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> SweepError:
        """The record read back from its JSON form (:meth:`to_json`).

        Parameters
        ----------
        data : mapping
            ``{"type", "message", "traceback", "origin"}``.
        """
        return cls(type=str(data["type"]), message=str(data["message"]), traceback=str(data["traceback"]),
                   origin=FailureOrigin(data.get("origin", FailureOrigin.RUNNER)))

    def to_json(self) -> dict[str, str]:
        """``{"type", "message", "traceback", "origin"}``."""
        return {"type": self.type, "message": self.message, "traceback": self.traceback, "origin": self.origin.value}


@dataclass(frozen=True)
class SweepRecord:
    """The outcome of one point of a sweep (see :func:`fl_drake.robustness.run_sweep`).

    A record computed now and the same record read back from a results file compare equal: ``result`` went
    through ``json.dumps`` / ``json.loads`` in both cases.

    Attributes
    ----------
    index : int
        Position of the point in ``configs``.
    key : str
        SHA-256 (hex) of the canonical JSON of the config, its type name and the runner's import path
        (:func:`config_key`); equal keys = the same run.
    config : object
        The run config, the very object passed in ``configs``.
    runner : str
        Import path ``"module:function"`` of the function that ran it.
    result : object or None
        JSON-ready data (dicts with string keys, lists, str, int, float, bool, None) returned by the runner;
        None if the point failed.
    error : SweepError or None
        None if the point succeeded.
    wall_time_s : float or None
        Wall-clock time of the runner call in its worker [s]; None if the worker never reported back.
    """

    index: int
    key: str
    config: object
    runner: str
    result: object
    error: SweepError | None
    wall_time_s: float | None

    @property
    def ok(self) -> bool:
        """True if the point succeeded (``error is None``)."""
        return self.error is None


def _json_key(key: object, where: str) -> str:
    if isinstance(key, enum.Enum):
        key = key.value
    if isinstance(key, str):
        return key
    if key is None or isinstance(key, bool | int | float):
        return json.dumps(key)
    raise ValueError(f"{where}: expected mapping keys of type str, int, float, bool or None, received {key!r}")


def to_json(value: object, where: str = "value") -> object:
    """``value`` as JSON-ready data.

    Dataclasses become dicts of their fields (recursively), enums their values, tuples / lists / sets lists (sets
    sorted by their canonical JSON), paths strings, numpy arrays nested lists, numpy scalars Python numbers,
    mappings dicts with string keys (int/float/bool/None keys as their JSON text).

    Parameters
    ----------
    value : object
        The value to convert.
    where : str
        Name of the value in error messages (e.g. ``"configs[3]"``); nested fields are appended.

    Raises
    ------
    ValueError
        For any other type, naming the path of the offending part (e.g. ``configs[3].gains.kp``).
    """
    if isinstance(value, enum.Enum):
        return to_json(value.value, where)
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, str):
        return str(value)
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_json(getattr(value, f.name), f"{where}.{f.name}") for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {_json_key(k, where): to_json(v, f"{where}[{k!r}]") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, set | frozenset):
        items = [to_json(v, f"{where}{{...}}") for v in value]
        return sorted(items, key=canonical_json)
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    np = sys.modules.get("numpy")
    if np is not None:
        if isinstance(value, np.ndarray):
            return to_json(value.tolist(), where)
        if isinstance(value, np.bool_ | np.integer | np.floating):
            return value.item()
    raise ValueError(f"{where}: expected data convertible to JSON (dataclasses, numbers, strings, enums, tuples, "
                     f"paths, numpy arrays, mappings), received a {type(value).__module__}.{type(value).__qualname__}")


def _normalise_numbers(value: object) -> object:
    """Integral floats as ints (``20.0`` and ``20`` give the same key)."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer() and abs(value) < 2.0**53:
        return int(value)
    if isinstance(value, dict):
        return {k: _normalise_numbers(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_normalise_numbers(v) for v in value]
    return value


def canonical_json(value: object) -> str:
    """Compact JSON text with sorted keys (of data already converted by :func:`to_json`).

    Parameters
    ----------
    value : object
        JSON-ready data.
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def config_key(config_json: object, config_type: str, runner: str) -> str:
    """The key of a point: SHA-256 (hex) of the canonical JSON of ``{"config", "config_type", "runner"}``.

    Integral floats are written as ints before hashing, so ``duration_s=20`` and ``duration_s=20.0`` are the same
    point. ``config_type`` is the class name without its module, so moving a config class between modules keeps
    its keys; renaming the class or the runner's import path changes them (a new sweep).

    Parameters
    ----------
    config_json : object
        The config converted by :func:`to_json`.
    config_type : str
        ``type(config).__qualname__``.
    runner : str
        Import path ``"module:function"`` of the runner.
    """
    text = canonical_json({"config": _normalise_numbers(config_json), "config_type": config_type, "runner": runner})
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def read_lines(path: Path) -> tuple[dict[str, dict[str, object]], bool]:
    """The records of a results file by key (the last line of a key wins), and whether it ends without a newline.

    Lines that are not a JSON object with a string ``"key"`` (an interrupted write) are skipped with a
    ``RuntimeWarning`` that gives their line numbers.

    Parameters
    ----------
    path : pathlib.Path
        A JSON-lines file written by :func:`fl_drake.robustness.run_sweep`; a missing file has no records.
    """
    if not path.exists():
        return {}, False
    data = path.read_bytes()
    records: dict[str, dict[str, object]] = {}
    corrupt = []
    for number, raw in enumerate(data.splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            line = json.loads(raw)
        except (ValueError, UnicodeDecodeError):
            line = None
        if not isinstance(line, dict) or not isinstance(line.get("key"), str):
            corrupt.append(number)
            continue
        records[line["key"]] = line
    if corrupt:
        warnings.warn(f"results file {path}: ignored {len(corrupt)} unreadable line(s) (numbers {corrupt[:10]}), "
                      "probably an interrupted write; those points are recomputed", RuntimeWarning, stacklevel=3)
    return records, bool(data) and not data.endswith(b"\n")
