"""The report's own arithmetic: suites merge by entry point, and any bad count fails the render."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

from tests import _reliability

ROOT = Path(__file__).resolve().parent.parent


def _script() -> Any:
    spec = importlib.util.spec_from_file_location("reliability_report", ROOT / "scripts" / "reliability_report.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(suite: str, inputs: int, tracebacks: int = 0, failed: int = 0) -> dict[str, Any]:
    return {
        "suite": suite,
        "python": "3.11.7",
        "platform": "linux",
        "duration_s": 1.5,
        "outcomes": {"passed": 3, "failed": failed, "skipped": 0},
        "fuzz": {"move": {"inputs": inputs, "tracebacks": tracebacks, "unexpected_motions": 0, "corrupt_states": 0}},
        "faults": [
            {
                "backend": suite,
                "fault": "kill -9",
                "injected": 2,
                "tracebacks": 0,
                "unexpected_motions": 0,
                "corrupt_states": 0,
            }
        ],
        "known": {},
    }


def test_suites_add_up_per_entry_point_and_per_fault() -> None:
    merged = _reliability.merge([_run("main", 10), _run("ros1", 5)])
    assert merged["fuzz"]["move"]["inputs"] == 15
    assert merged["faults"][("main", "kill -9")]["injected"] == 2
    assert merged["faults"][("ros1", "kill -9")]["injected"] == 2
    assert merged["outcomes"]["passed"] == 6
    text = _reliability.render(merged, command="bash scripts/check.sh")
    assert "| `move` | 15 | 0 | 0 | 0 |" in text
    assert "**15 fuzzed inputs: 0 tracebacks" in text
    assert "**4 faults injected" in text
    assert "Not in this run: ros2" in text


def test_render_fails_on_a_traceback_or_a_failed_test(tmp_path: Path) -> None:
    script = _script()
    for name, runs, expected in (
        ("clean", [_run("main", 4), _run("ros1", 1), _run("ros2", 1)], 0),
        ("traceback", [_run("main", 4, tracebacks=1)], 1),
        ("failed", [_run("main", 4, failed=1)], 1),
    ):
        d = tmp_path / name
        d.mkdir()
        for run in runs:
            (d / f"{run['suite']}.json").write_text(json.dumps(run))
        out = tmp_path / f"{name}.md"
        assert script.render_from(d, out, "bash scripts/check.sh") == expected, name
        assert out.read_text().startswith("# Reliability")
    assert "Not in this run" not in (tmp_path / "clean.md").read_text()
    assert script.render_from(tmp_path / "clean.md.missing", tmp_path / "x.md", "c") == 1


def test_the_readme_line_carries_the_merged_figures_between_its_markers(tmp_path: Path) -> None:
    script = _script()
    merged = _reliability.merge([_run("main", 10), _run("ros2", 5)])
    line = _reliability.summary_line(merged)
    assert line.startswith("15 fuzzed inputs over 1 entry points and 4 faults injected (main 2, ros2 2): 0 tracebacks")
    readme = tmp_path / "README.md"
    readme.write_text(f"before\nLast run: {script.START}old{script.END}.\nafter\n")
    script.update_readme(readme, line)
    assert readme.read_text() == f"before\nLast run: {script.START}{line}{script.END}.\nafter\n"
    plain = tmp_path / "plain.md"
    plain.write_text("no markers\n")
    script.update_readme(plain, line)
    assert plain.read_text() == "no markers\n"
