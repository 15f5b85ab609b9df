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

import json
import re
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["BLOCK", "RESULTS_DIR", "readme_blocks", "readme_drift", "readme_renderers", "update_readme"]

RESULTS_DIR = Path(__file__).resolve().parents[2] / "docs" / "results"
"""The committed results files the README's tables are rendered from (a source checkout's ``docs/results``)."""

BLOCK = re.compile(r"(<!-- fl_drake:table (?P<name>[\w.-]+) -->\n)(?P<body>(?:(?!<!-- fl_drake:table ).)*?)"
                   r"(\n?<!-- /fl_drake:table -->)", re.S)
"""The marker pattern of a generated README block. A body never spans another block's opening marker, and may be
empty (a new block written as its two markers): before, an empty block's match ran on to the *next* block's closing
marker and :func:`update_readme` replaced both blocks with the first one's table."""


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
        return match.group(1) + rendered[match.group("name")] + "\n" + match.group(4).lstrip("\n")

    path.write_text(BLOCK.sub(replace, text), encoding="utf-8")
    return changed


def _load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _payload_grid(report: dict) -> str:
    """The payload grid of ``bench_payload.json``, the learned controller's runs."""
    from fl_drake.reporting.iiwa import payload_grid_table

    return payload_grid_table(report)


def readme_renderers(results_dir: str | Path = RESULTS_DIR) -> dict[str, Callable[[], str]]:
    """Block name → renderer for every committed results file found in ``results_dir``.

    ``reproduce/metrics.json`` (``fl-drake reproduce --out docs/results/reproduce``) gives the blocks of
    :func:`fl_drake.reporting.reproduce.report_tables`; the benchmark JSONs give ``iiwa-seeds``
    (``bench_sensing.json``), ``swingup-seeds-<name>`` (``bench_swingup_<name>.json``), ``planner``
    (``bench_planner.json``), ``robustness`` (``robustness/bench_robustness.json``), ``tracking-speed``
    (``bench_tracking.json``), ``gp`` (``bench_gp.json``), ``blas-threads`` (``bench_threads.json``), ``iiwa-reuse``
    (``reuse/reuse.json``), ``payload-grid`` (``bench_payload.json``) and ``boards`` (``bench_boards.json``).

    Parameters
    ----------
    results_dir : str or Path
        The directory of the committed results.
    """
    from fl_drake.reporting import benchmarks
    from fl_drake.reporting.reproduce import report_tables

    root = Path(results_dir)
    renderers: dict[str, Callable[[], str]] = {}
    metrics = root / "reproduce" / "metrics.json"
    if metrics.is_file():
        tables = report_tables(_load(metrics))
        renderers.update({name: (lambda t=table: t) for name, table in tables.items()})
    simple = {"iiwa-seeds": ("bench_sensing.json", lambda r: benchmarks.sensing_seeds_table(r["rows"])),
              "planner": ("bench_planner.json", benchmarks.planner_table),
              "robustness": ("robustness/bench_robustness.json", benchmarks.robustness_tables),
              "tracking-speed": ("bench_tracking.json", benchmarks.tracking_speed_table),
              "gp": ("bench_gp.json", benchmarks.gp_table),
              "blas-threads": ("bench_threads.json", benchmarks.threads_table),
              "iiwa-reuse": ("reuse/reuse.json", benchmarks.reuse_tables),
              "payload-grid": ("bench_payload.json", _payload_grid),
              "boards": ("bench_boards.json", benchmarks.boards_table)}
    for name, (file, render) in simple.items():
        if (root / file).is_file():
            renderers[name] = lambda f=root / file, r=render: r(_load(f))
    for path in sorted(root.glob("bench_swingup_*.json")):
        name = "swingup-seeds-" + path.stem.removeprefix("bench_swingup_")
        renderers[name] = lambda f=path: benchmarks.swingup_seeds_table(_load(f))
    return renderers
