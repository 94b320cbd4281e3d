"""`fuzzydrive fis ...` as a user runs it: outputs, JSON, negative inputs, clear errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from fuzzydrive.cli import main


def test_eval_json_last_line(rules_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fis", "eval", "--json", str(rules_dir / "paper_gains.fis"), "-0.5", "0.3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    values = json.loads(lines[-1])
    assert len(values) == 3
    assert all(isinstance(v, float) for v in values)


@pytest.mark.parametrize("args", [["-1e-3", "-.5"], ["-1", "1"], ["0.25", "-0.75"]])
def test_eval_negative_inputs(rules_dir: Path, capsys: pytest.CaptureFixture[str],
                              args: list[str]) -> None:  # fmt: skip
    assert main(["fis", "eval", str(rules_dir / "paper_gains.fis"), *args, "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out.splitlines()[-1])) == 3


def test_eval_points_changes_result(rules_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = str(rules_dir / "paper_motor.fis")
    main(["fis", "eval", "--json", f, "200"])
    default = json.loads(capsys.readouterr().out.splitlines()[-1])[0]
    main(["fis", "eval", "--json", "--points", "1001", f, "200"])
    fine = json.loads(capsys.readouterr().out.splitlines()[-1])[0]
    assert default == pytest.approx(2.4474, abs=5e-5)
    assert fine != default


def test_eval_reports_clipping(rules_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main(["fis", "eval", str(rules_dir / "paper_motor.fis"), "350"])
    out = capsys.readouterr().out
    assert "clipped" in out
    assert "0.816667" in out


def test_eval_errors_are_clear(rules_dir: Path, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    assert main(["fis", "eval", str(rules_dir / "paper_gains.fis"), "0.1"]) == 2
    assert "has 2 inputs (e de); got 1 values" in capsys.readouterr().err
    bad = tmp_path / "bad.fis"
    bad.write_text("[System]\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n")
    assert main(["fis", "eval", str(bad), "1"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3: NumInputs=1 but there is no [Input1] section" in err
    assert "Traceback" not in err


def test_show_prints_rule_grid(rules_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fis", "show", str(rules_dir / "paper_gains.fis")]) == 0
    out = capsys.readouterr().out
    assert "rules for dKp (rows: e, columns: de)" in out
    rows = out.split("rules for dKp")[1].splitlines()
    assert rows[2].split() == ["NL", "VL", "VL", "L", "L", "M", "S", "VS"]


def test_show_lists_rules_for_or_rules(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fis", "show", str(data_dir / "tipper.fis")]) == 0
    assert "if service is poor or food is rancid then tip is cheap" in capsys.readouterr().out


@pytest.mark.slow
def test_plot_writes_png(rules_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "g.png"
    assert main(["fis", "plot", str(rules_dir / "paper_gains.fis"), "-o", str(out)]) == 0
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 20_000


@pytest.mark.slow
def test_module_and_console_script(rules_dir: Path) -> None:
    exe = Path(sys.executable).with_name("fuzzydrive")
    for cmd in ([sys.executable, "-m", "fuzzydrive"], [str(exe)]):
        res = subprocess.run(
            [*cmd, "fis", "eval", "--json", str(rules_dir / "paper_motor.fis"), "100"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        assert json.loads(res.stdout.splitlines()[-1])[0] == pytest.approx(2.7276, abs=5e-5)


def test_show_and_plot_edge_cases(
    rules_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A 2-input system whose second input has no MFs (NumMFs=0) and no rules yet.
    fis = tmp_path / "empty.fis"
    fis.write_text(
        "[System]\nName='e'\nType='mamdani'\nNumInputs=2\nNumOutputs=1\nNumRules=0\n"
        "[Input1]\nName='x'\nRange=[0 10]\nNumMFs=1\nMF1='high':'trimf',[0 10 10]\n"
        "[Input2]\nName='unused'\nRange=[0 1]\nNumMFs=0\n"
        "[Output1]\nName='y'\nRange=[0 10]\nNumMFs=1\nMF1='mid':'trimf',[4 5 6]\n"
    )
    assert main(["fis", "show", str(fis)]) == 0
    assert "input unused [0, 1]" in capsys.readouterr().out
    png = tmp_path / "m.png"
    assert main(["fis", "plot", "--points", "1", str(rules_dir / "paper_motor.fis"),
                 "-o", str(png)]) == 2  # fmt: skip
    assert "--points must be at least 2" in capsys.readouterr().err
    assert not png.exists()
