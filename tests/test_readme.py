"""The README's code example runs, and the README states the two set-up commands that CI uses."""

from __future__ import annotations

import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
CI = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, flags=re.DOTALL)


def test_readme_has_the_two_setup_commands_and_ci_uses_them():
    commands = _blocks("bash")
    assert len(commands) >= 2
    install, tests = commands[0].strip(), commands[1].strip()
    assert "pip install" in install and "fl-drake reproduce" in install
    assert "pytest" in tests
    pip_part = re.search(r"pip install [^&]+", install).group(0).strip()
    assert pip_part in CI
    assert "python -m pytest -q" in tests and "python -m pytest -q" in CI


def test_readme_python_examples_run(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    examples = [b for b in _blocks("python") if "# README example" in b]
    assert len(examples) >= 2
    for i, example in enumerate(examples):
        namespace: dict[str, object] = {}
        exec(compile(example, f"README-example-{i}", "exec"), namespace)  # noqa: S102 - the point is to run it


def test_readme_tables_are_the_rendering_of_the_committed_results():
    from fl_drake.reporting.readme import RESULTS_DIR, readme_blocks, readme_drift, readme_renderers

    path = Path(__file__).resolve().parents[1] / "README.md"
    blocks = readme_blocks(README)
    assert {"iiwa-ideal", "pendubot-default", "robustness", "planner", "tracking-speed"} <= set(blocks)
    drift = readme_drift(path, readme_renderers(RESULTS_DIR))
    assert drift == {}, f"README tables differ from docs/results (run update_readme): {sorted(drift)}"


def test_readme_states_no_hand_typed_timings():
    # Times and speed figures come from the results files (tables), never from prose.
    prose = re.sub(r"<!-- fl_drake:table .*?<!-- /fl_drake:table -->", "", README, flags=re.DOTALL)
    assert not re.search(r"\b\d+(\.\d+)?\s*(minutes|min|µs|us)\b", prose)
    assert not re.search(r"\b\d+(\.\d+)?\s*×\s*real time", prose)


def test_a_new_empty_block_is_filled_without_touching_the_next(tmp_path):
    from fl_drake.reporting.readme import readme_blocks, update_readme

    path = tmp_path / "README.md"
    path.write_text("# x\n\n<!-- fl_drake:table a -->\n<!-- /fl_drake:table -->\n\ntext\n\n"
                    "<!-- fl_drake:table b -->\nold b\n<!-- /fl_drake:table -->\n")
    changed = update_readme(path, {"a": lambda: "| A |", "b": lambda: "| B |"})
    assert sorted(changed) == ["a", "b"]
    text = path.read_text()
    assert readme_blocks(text) == {"a": "| A |", "b": "| B |"}
    assert "text" in text and update_readme(path, {"a": lambda: "| A |", "b": lambda: "| B |"}) == []
