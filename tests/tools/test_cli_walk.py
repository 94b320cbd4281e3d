"""Every subcommand, bad input: NaN and infinities for each numeric option, and an output path
that cannot be written. Each is one line on stderr and exit 2, never a traceback.

The subcommands are read from the real parser, so a new command or option is walked too; a new
command with an output option must be given a base command line in ``OUTPUT_RUNS``.
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest

from fuzzydrive.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
URL = "sim://?seed=1&speed=max"
TYPES_WITHOUT_NUMBERS = (None, str, Path)


def commands(
    parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from commands(sub, (*prefix, name))
            return
    yield prefix, parser


COMMANDS = dict(commands(build_parser()))


def numeric_options() -> list[tuple[tuple[str, ...], str]]:
    out = []
    for cmd, p in COMMANDS.items():
        for a in p._actions:
            if a.option_strings and a.type not in TYPES_WITHOUT_NUMBERS and a.nargs != 0:
                out.append((cmd, max(a.option_strings, key=len)))
    return out


@pytest.mark.parametrize(
    ("cmd", "option"), numeric_options(), ids=lambda v: " ".join(v) if isinstance(v, tuple) else v
)
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_a_number_that_is_not_finite_is_refused_by_the_parser(
    cmd: tuple[str, ...], option: str, value: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args([*cmd, f"{option}={value}"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "Traceback" not in err


def test_positional_numbers_too(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["fis", "eval", "rules/paper_motor.fis", "nan"])
    assert info.value.code == 2
    assert "must be a finite number" in capsys.readouterr().err


@pytest.fixture(scope="module")
def a_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("log") / "run.csv"
    assert main(["log", "--port", URL, "-o", str(out), "--duration", "0.2", "-q"]) == 0
    return out


#: A short, valid command line for each subcommand that writes a file, with BAD where the
#: output goes.
OUTPUT_RUNS: dict[tuple[str, ...], list[str]] = {
    ("fis", "plot"): ["rules/paper_gains.fis", "-o", "BAD"],
    ("compile",): ["rules/paper_gains.fis", "-o", "BAD"],
    ("protocol", "header"): ["-o", "BAD"],
    ("protocol", "docs"): ["BAD"],
    ("log",): ["--port", URL, "-o", "BAD", "--duration", "0.1", "-q"],
    ("param", "dump"): ["--port", URL, "-o", "BAD"],
    ("run",): ["--port", URL, "-t", "line", "--length", "0.1", "-o", "BAD", "-q"],
    ("plot",): ["LOG", "-o", "BAD"],
    ("sim",): ["--link", "BAD"],
    ("simavr",): ["--link", "BAD"],
    ("experiment",): ["--seeds", "1", "--scenario", "line", "--out", "BAD"],
    ("tune",): ["--budget", "2", "--scenario", "line", "-o", "BAD"],
    ("demo",): ["--out", "BAD", "--no-experiment"],
    ("identify",): ["--port", URL, "-o", "BAD", "--yes"],
}

OUTPUT_OPTIONS = {"-o", "--output", "--out", "--logs", "--link"}


def test_every_command_with_an_output_is_walked() -> None:
    writes = {
        cmd
        for cmd, p in COMMANDS.items()
        if any(set(a.option_strings) & OUTPUT_OPTIONS for a in p._actions)
    }
    writes.add(("protocol", "docs"))  # a positional output
    assert writes <= set(OUTPUT_RUNS), (
        f"give these a base command line: {writes - set(OUTPUT_RUNS)}"
    )


@pytest.mark.parametrize("cmd", sorted(OUTPUT_RUNS), ids=" ".join)
def test_an_output_under_a_regular_file_is_one_line_and_exit_2(
    cmd: tuple[str, ...],
    a_log: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    if cmd == ("simavr",) and not (ROOT / "build" / "firmware" / "firmware.elf").is_file():
        pytest.skip("no firmware ELF (make firmware-elf)")
    if cmd == ("simavr",) and shutil.which("simavr") is None:
        pytest.skip("simavr not installed")
    monkeypatch.chdir(ROOT)
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory\n")
    bad = blocker / "out" / ("x.png" if cmd in (("fis", "plot"), ("plot",)) else "x")
    argv = [
        *cmd,
        *(str(bad) if a == "BAD" else str(a_log) if a == "LOG" else a for a in OUTPUT_RUNS[cmd]),
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "Traceback" not in "\n".join(err)
    want = "not found" if cmd == ("protocol", "docs") else f"{blocker} is not a directory"
    assert want in err[-1], err


@pytest.mark.parametrize("cmd", [("fis", "plot"), ("plot",)], ids=" ".join)
def test_an_image_format_matplotlib_lacks_is_one_line(
    cmd: tuple[str, ...], a_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["rules/paper_gains.fis"] if cmd == ("fis", "plot") else [str(a_log)]
    assert main([*cmd, *base, "-o", str(tmp_path / "m.xyz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Format 'xyz' is not supported" in err[0]
