"""Documentation quality: every public class and function has a numpydoc docstring that documents its parameters.

The public API is ``fl_drake.__all__`` plus the ``__all__`` of each subpackage. For a function or method every
parameter of the signature (except ``self``/``cls``, ``*args``/``**kwargs``) must appear in its ``Parameters``
section; for a class, the constructor's parameters must appear in the class or ``__init__`` docstring
(``Parameters`` or, for dataclasses, ``Attributes``).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import re

import pytest

import fl_drake

SUBPACKAGES = ("learning", "controller", "residual", "world", "interfaces", "planning", "diagrams", "experiments",
               "plotting", "cli", "analysis", "robustness", "config", "reporting", "choices")
_SECTION = re.compile(r"^\s*(Parameters|Attributes|Other Parameters)\s*\n\s*-{3,}\s*$", re.MULTILINE)
_ANY_SECTION = re.compile(r"^\s*[A-Z][A-Za-z ]+\s*\n\s*-{3,}\s*$", re.MULTILINE)


def _documented_names(doc: str) -> set[str]:
    names: set[str] = set()
    for match in _SECTION.finditer(doc):
        body = doc[match.end():]
        following = _ANY_SECTION.search(body)
        body = body[: following.start()] if following else body
        for line in body.splitlines():
            if not line.strip() or line.startswith(" " * 8) or line.startswith("\t\t"):
                continue
            head = line.split(" : ")[0] if " : " in line else line.strip()
            for name in head.split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _parameters(func) -> list[str]:
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return [p.name for p in signature.parameters.values() if p.name not in ("self", "cls") and p.kind not in skip]


def _public_objects():
    modules = [fl_drake] + [importlib.import_module(f"fl_drake.{name}") for name in SUBPACKAGES]
    seen = {}
    for module in modules:
        exported = getattr(module, "__all__", None)
        assert exported, f"{module.__name__} defines no __all__"
        for name in exported:
            obj = getattr(module, name)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                seen[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return sorted(seen.items())


PUBLIC = _public_objects()


def test_public_api_is_not_empty():
    assert len(PUBLIC) > 20


@pytest.mark.parametrize(("qualname", "obj"), PUBLIC, ids=[q for q, _ in PUBLIC])
def test_public_object_is_documented(qualname, obj):
    doc = inspect.getdoc(obj)
    assert doc and len(doc.strip()) > 10, f"{qualname}: missing docstring"
    problems = []
    if inspect.isclass(obj):
        if dataclasses.is_dataclass(obj):
            params = [f.name for f in dataclasses.fields(obj) if f.init]
        elif "__init__" in vars(obj):
            params = _parameters(obj.__init__)
        else:
            params = []
        init_doc = inspect.getdoc(vars(obj).get("__init__")) or ""
        documented = _documented_names(doc) | _documented_names(init_doc)
        missing = [p for p in params if p not in documented]
        if missing:
            problems.append(f"constructor parameters not documented: {missing}")
        # The class's own members and those it inherits from fl_drake's own bases (mixins), not Drake's or Python's.
        members = {}
        for base in reversed(obj.__mro__):
            if base is obj or base.__module__.startswith("fl_drake"):
                members.update(vars(base))
        for name, member in members.items():
            if name.startswith("_"):
                continue
            func = member.__func__ if isinstance(member, classmethod | staticmethod) else member
            if isinstance(member, property):
                if not inspect.getdoc(member):
                    problems.append(f"property {name}: missing docstring")
                continue
            if not inspect.isfunction(func):
                continue
            method_doc = inspect.getdoc(func)
            if not method_doc:
                problems.append(f"method {name}: missing docstring")
                continue
            missing = [p for p in _parameters(func) if p not in _documented_names(method_doc)]
            if missing:
                problems.append(f"method {name}: parameters not documented: {missing}")
    else:
        missing = [p for p in _parameters(obj) if p not in _documented_names(doc)]
        if missing:
            problems.append(f"parameters not documented: {missing}")
    assert not problems, f"{qualname}: " + "; ".join(problems)
