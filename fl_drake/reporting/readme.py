"""README figures that cannot drift: tables between markers, rendered from committed machine-written files.

A README block ::

    <!-- fl_drake:table NAME -->
    ...table text...
    <!-- /fl_drake:table -->

holds the table ``NAME`` exactly as a renderer produces it from a committed results file (``docs/results/*.json``,
written by ``fl-drake reproduce`` or a benchmark). :func:`update_readme` rewrites every block; :func:`readme_drift`
lists the blocks that differ (the test suite fails on any). A block whose name has no renderer is an error, so a
figure cannot be typed by hand between markers.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["BLOCK", "readme_blocks", "readme_drift", "update_readme"]

BLOCK = re.compile(r"(<!-- fl_drake:table (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(\n<!-- /fl_drake:table -->)", re.S)
"""The marker pattern of a generated README block."""


def readme_blocks(text: str) -> dict[str, str]:
    """Name → body of every generated block in ``text``.

    Parameters
    ----------
    text : str
        README contents.
    """
    blocks: dict[str, str] = {}
    for match in BLOCK.finditer(text):
        name = match.group("name")
        if name in blocks:
            raise ValueError(f"README: expected each table block once, received {name!r} twice")
        blocks[name] = match.group("body")
    return blocks


def _render_all(names: list[str], renderers: Mapping[str, Callable[[], str]]) -> dict[str, str]:
    missing = [name for name in names if name not in renderers]
    if missing:
        raise ValueError(f"README: expected table blocks with a renderer ({sorted(renderers)}), received {missing}")
    return {name: renderers[name]().strip("\n") for name in names}


def readme_drift(readme: str | Path, renderers: Mapping[str, Callable[[], str]]) -> dict[str, tuple[str, str]]:
    """Blocks whose text differs from what their renderer produces now: name → (in README, rendered).

    Parameters
    ----------
    readme : str or Path
        The README file.
    renderers : Mapping[str, callable]
        Block name → zero-argument function returning the table text (from a committed results file).
    """
    text = Path(readme).read_text(encoding="utf-8")
    blocks = readme_blocks(text)
    rendered = _render_all(list(blocks), renderers)
    return {name: (blocks[name], rendered[name]) for name in blocks if blocks[name].strip("\n") != rendered[name]}


def update_readme(readme: str | Path, renderers: Mapping[str, Callable[[], str]]) -> list[str]:
    """Rewrite every block of ``readme`` with its renderer's text; return the names that changed.

    Parameters
    ----------
    readme : str or Path
        The README file (rewritten in place).
    renderers : Mapping[str, callable]
        Block name → zero-argument function returning the table text.
    """
    path = Path(readme)
    text = path.read_text(encoding="utf-8")
    rendered = _render_all(list(readme_blocks(text)), renderers)
    changed = [name for name, body in readme_blocks(text).items() if body.strip("\n") != rendered[name]]

    def replace(match: re.Match) -> str:
        return match.group(1) + rendered[match.group("name")] + match.group(4)

    path.write_text(BLOCK.sub(replace, text), encoding="utf-8")
    return changed
