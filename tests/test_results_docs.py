"""The README's comparison table quotes the generated report, not numbers typed by hand.

`make results` regenerates docs/results/; when the control law, the plant or the tuner change
and the report is regenerated, this test fails until the README quotes the new figures.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPORT = ROOT / "docs" / "results" / "paper" / "report.md"
HEADING = "## tuned gains, disturbance `nominal`, against odometry"


def _report_row(path: str) -> list[str]:
    text = REPORT.read_text(encoding="utf-8")
    assert HEADING in text, f"{REPORT}: no table {HEADING!r}"
    table = text.split(HEADING, 1)[1]
    row = next(ln for ln in table.splitlines() if ln.startswith(f"| {path} | Average error (cm) |"))
    return [c.strip() for c in row.strip("|").split("|")]


def _readme_row(label: str) -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    row = next(ln for ln in text.splitlines() if ln.startswith(f"| {label}, average error (cm) |"))
    return [c.strip() for c in row.strip("|").split("|")]


def test_the_readme_quotes_the_generated_report() -> None:
    for path, label in (("Circle (1 m)", "circle"), ("Line (2 m)", "line")):
        rep = _report_row(path)
        pid, flc, hybrid = (c.split(" ± ")[0] for c in rep[2:5])
        diff = re.match(r"([+-][\d.]+ \[[+-][\d.]+, [+-][\d.]+\])", rep[6])
        assert diff is not None, rep[6]
        assert _readme_row(label)[1:5] == [pid, flc, hybrid, diff.group(1)], (path, rep)
