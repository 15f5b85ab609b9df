"""Versioned ``.npz`` file format of :class:`~fl_drake.learning.OnlineGaussianProcess` (private module, public names).

A file is a zip archive of ``.npy`` members, read with ``allow_pickle=False``:

- ``format``: 0-d unicode array holding JSON ``{"format": FORMAT_NAME, "version": FORMAT_VERSION, "writer": ...}``;
- ``metadata``: JSON of the caller's dict (e.g. robot, input names, period), readable without building the GP;
- ``state_meta``: JSON of the ``meta`` part of ``OnlineGaussianProcess.to_state()`` (dims, kernel, config,
  counters);
- one member per array of ``to_state()["arrays"]``.

Every failure to read (missing, truncated or non-zip file, missing or damaged member, other format, other version,
inconsistent state) raises :class:`GPFileError` naming the path and what is wrong.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from os import PathLike
from typing import Any

import numpy as np

from fl_drake import __version__

FORMAT_NAME = "fl_drake.OnlineGaussianProcess"
FORMAT_VERSION = 1
_JSON_MEMBERS = ("format", "metadata", "state_meta")


class GPFileError(ValueError):
    """A Gaussian-process file that cannot be used: missing, truncated, not ``.npz``, other format or version.

    The message names the path and the problem. Subclass of ``ValueError``.
    """


def metadata_json(metadata: object, owner: str) -> str:
    """``metadata`` (None or a dict with string keys, JSON-serialisable, finite numbers) as JSON text."""
    if metadata is None:
        metadata = {}
    if not isinstance(metadata, dict) or not all(isinstance(key, str) for key in metadata):
        raise ValueError(f"{owner}.metadata: expected None or a dict with str keys, received {metadata!r}")
    try:
        return json.dumps(metadata, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{owner}.metadata: expected a JSON-serialisable dict ({err}), "
                         f"received {metadata!r}") from None


def write_npz(path: str | PathLike, meta: dict, arrays: dict[str, np.ndarray], metadata_text: str) -> None:
    """Write the archive atomically (temporary file in the same folder, then rename); ``path`` is used as given."""
    header = {"format": FORMAT_NAME, "version": FORMAT_VERSION, "writer": f"fl_drake {__version__}"}
    members = {
        "format": np.array(json.dumps(header)),
        "metadata": np.array(metadata_text),
        "state_meta": np.array(json.dumps(meta, allow_nan=False)),
    }
    clash = set(arrays) & set(members)
    if clash:  # pragma: no cover - guarded by the state layout
        raise ValueError(f"array names {sorted(clash)} clash with the file's JSON members")
    target = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(target))
    fd, tmp = tempfile.mkstemp(prefix=".gp-", suffix=".npz.tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **members, **arrays)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def _open(path: str | PathLike) -> tuple[str, np.lib.npyio.NpzFile]:
    p = os.fspath(path)
    if not os.path.exists(p):
        raise GPFileError(f"{p}: no such file")
    if not os.path.isfile(p):
        raise GPFileError(f"{p}: not a regular file")
    if not zipfile.is_zipfile(p):
        raise GPFileError(f"{p}: not an .npz archive (not a zip file, or truncated)")
    try:
        data = np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise GPFileError(f"{p}: not a readable .npz archive ({err})") from None
    if not isinstance(data, np.lib.npyio.NpzFile):  # pragma: no cover - is_zipfile said zip
        raise GPFileError(f"{p}: not an .npz archive")
    return p, data


def _member(p: str, data: np.lib.npyio.NpzFile, name: str) -> np.ndarray:
    if name not in data.files:
        raise GPFileError(f"{p}: member {name!r} is missing")
    try:
        return data[name]
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as err:
        raise GPFileError(f"{p}: member {name!r} is damaged ({err})") from None


def _json_member(p: str, data: np.lib.npyio.NpzFile, name: str) -> object:
    arr = _member(p, data, name)
    if arr.shape != () or arr.dtype.kind != "U":
        raise GPFileError(f"{p}: member {name!r} is not a JSON text (dtype {arr.dtype}, shape {arr.shape})")
    try:
        return json.loads(str(arr))
    except json.JSONDecodeError as err:
        raise GPFileError(f"{p}: member {name!r} is not valid JSON ({err})") from None


def _json_object_member(p: str, data: np.lib.npyio.NpzFile, name: str) -> dict:
    value = _json_member(p, data, name)
    if not isinstance(value, dict):
        raise GPFileError(f"{p}: member {name!r} is not a JSON object")
    return value


def _check_format(p: str, data: np.lib.npyio.NpzFile) -> None:
    if "format" not in data.files:
        raise GPFileError(f"{p}: no 'format' member: not a file written by OnlineGaussianProcess.save")
    header = _json_member(p, data, "format")
    name = header.get("format") if isinstance(header, dict) else None
    if name != FORMAT_NAME:
        raise GPFileError(f"{p}: format {name!r} is not {FORMAT_NAME!r}")
    version = header.get("version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise GPFileError(f"{p}: format version {version!r} is not supported (this fl_drake reads version "
                          f"{FORMAT_VERSION}; written by {header.get('writer', 'an unknown writer')})")


def read_metadata_file(path: str | PathLike) -> dict:
    """The caller's metadata dict of a GP file, after checking the format name and version."""
    p, data = _open(path)
    with data:
        _check_format(p, data)
        return _json_object_member(p, data, "metadata")


def read_state(path: str | PathLike) -> tuple[str, dict]:
    """``(path string, state)`` of a GP file, ``state = {"meta": dict, "arrays": dict}`` (format checked)."""
    p, data = _open(path)
    with data:
        _check_format(p, data)
        meta = _json_object_member(p, data, "state_meta")
        arrays = {name: _member(p, data, name) for name in data.files if name not in _JSON_MEMBERS}
    return p, {"meta": meta, "arrays": arrays}


class GPFileMixin:
    """File methods of :class:`~fl_drake.learning.OnlineGaussianProcess`, built on its public ``to_state()`` and
    ``from_state(state)`` (which the class using this mixin defines)."""

    def save(self, path: str | PathLike, metadata: dict | None = None) -> None:
        """Write the complete state and ``metadata`` to a versioned ``.npz`` file (no pickle; written atomically).

        Parameters
        ----------
        path : str or os.PathLike
            Destination file, written as given (no suffix is appended); an existing file is replaced.
        metadata : dict, optional
            JSON-serialisable dict with str keys stored in the file (e.g. ``{"robot": "iiwa7", "inputs": ["q",
            "qdot", "u"], "period_s": 0.001}``), read back by :meth:`read_metadata` (tuples come back as lists).
        """
        text = metadata_json(metadata, f"{type(self).__name__}.save")
        state = self.to_state()
        write_npz(path, state["meta"], state["arrays"], text)

    @classmethod
    def load(cls, path: str | PathLike) -> Any:
        """Read a GP written by :meth:`save`; predictions and later updates match the saved object bit for bit.

        Parameters
        ----------
        path : str or os.PathLike
            File written by :meth:`save`.

        Returns
        -------
        OnlineGaussianProcess
            The restored GP.

        Raises
        ------
        GPFileError
            Missing, truncated or non-``.npz`` file, other format name or version, or inconsistent content.
        """
        p, state = read_state(path)
        try:
            return cls.from_state(state)
        except ValueError as err:
            raise GPFileError(f"{p}: inconsistent GP state ({err})") from None

    @staticmethod
    def read_metadata(path: str | PathLike) -> dict:
        """The ``metadata`` dict stored by :meth:`save`, without building the GP (format and version checked).

        Use it to refuse a mismatched file (other robot, inputs or period) before a run starts.

        Parameters
        ----------
        path : str or os.PathLike
            File written by :meth:`save`.

        Returns
        -------
        dict
            The metadata (``{}`` if none was given).

        Raises
        ------
        GPFileError
            Missing, truncated or non-``.npz`` file, or other format name or version.
        """
        return read_metadata_file(path)
