"""The rule compiler: the fixed-point model, the header, --check, and the error report."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.cli import main
from fuzzydrive.compiler import (
    POS_ONE,
    CompileError,
    compile_table,
    lookup,
    lookup_batch,
    measure_error,
    position,
)
from fuzzydrive.fuzzy import FIS, Engine, MembershipFunction, Rule, Variable, format_fis, read_fis


@pytest.fixture(scope="module")
def gains() -> object:
    return read_fis(Path(__file__).resolve().parents[2] / "rules" / "paper_gains.fis")


def test_nodes_are_exact(gains: object) -> None:
    t = compile_table(gains, 17)  # type: ignore[arg-type]
    n = 17
    for i in range(n):
        for j in range(n):
            u0, u1 = i * POS_ONE // (n - 1), j * POS_ONE // (n - 1)
            # A node position is exact when (N-1) divides 32768*i: true for N = 17.
            assert lookup(t.values, u0, u1) == [int(t.values[k, i, j]) for k in range(3)]


def test_model_against_float_bilinear() -> None:
    rng = np.random.default_rng(0)
    for n0, n1 in ((2, 2), (5, 9), (17, 17), (33, 7)):
        table = rng.integers(-32768, 32768, (2, n0, n1))
        u0 = rng.integers(-100, POS_ONE + 100, 2000)
        u1 = rng.integers(-100, POS_ONE + 100, 2000)
        got = lookup_batch(table, u0, u1)
        x = np.clip(u0, 0, POS_ONE) / POS_ONE * (n0 - 1)
        y = np.clip(u1, 0, POS_ONE) / POS_ONE * (n1 - 1)
        i = np.minimum(x.astype(int), n0 - 2)
        j = np.minimum(y.astype(int), n1 - 2)
        fx, fy = x - i, y - j
        t = table.astype(float)
        exact = (
            t[:, i, j] * (1 - fx) * (1 - fy) + t[:, i + 1, j] * fx * (1 - fy)
            + t[:, i, j + 1] * (1 - fx) * fy + t[:, i + 1, j + 1] * fx * fy
        )  # fmt: skip
        # Two intermediate roundings of half an LSB each, plus the weights' Q15 quantisation.
        assert np.max(np.abs(got - exact)) <= 1.5
        lo = np.minimum.reduce([table[:, i, j], table[:, i + 1, j], table[:, i, j + 1],
                                table[:, i + 1, j + 1]])  # fmt: skip
        hi = np.maximum.reduce([table[:, i, j], table[:, i + 1, j], table[:, i, j + 1],
                                table[:, i + 1, j + 1]])  # fmt: skip
        assert np.all((got >= lo) & (got <= hi))  # never leaves the cell's range: no overflow


def test_model_integer_rules_by_hand() -> None:
    # 1-D, two nodes 0 and 3: at u = 16384 (half way) (0*16384 + 3*16384 + 16384) >> 15 = 2.
    assert lookup(np.array([[0, 3]]), 16384) == [2]
    # Negative values floor like an arithmetic shift: (-3*16384 + 16384) >> 15 = -1.
    assert lookup(np.array([[0, -3]]), 16384) == [-1]
    assert lookup(np.array([[10, 20]]), POS_ONE) == [20]
    assert lookup(np.array([[10, 20]]), 99999) == [20]
    assert lookup(np.array([[10, 20]]), -5) == [10]


def test_position_mapping() -> None:
    assert position([-1.0, 0.0, 1.0, 2.0, -3.0], -1.0, 1.0).tolist() == [0, 16384, 32768, 32768, 0]
    assert position([150.0], 0.0, 300.0).tolist() == [16384]


@pytest.mark.slow
def test_error_report_paper_gains(gains: object) -> None:
    t = compile_table(gains, 17)  # type: ignore[arg-type]
    rep = measure_error(t, 201)
    by = {r.name: r for r in rep}
    # Figures recorded in docs/rule-compiler.md (0.19 / 0.019 for dKp).
    assert by["dKp"].max_error == pytest.approx(0.1925, abs=2e-3)
    assert by["dKp"].rms_error == pytest.approx(0.0210, abs=5e-4)
    assert all(r.rms_error < 0.025 for r in rep)
    coarse = {r.name: r for r in measure_error(compile_table(gains, 9), 201)}  # type: ignore[arg-type]
    assert coarse["dKp"].rms_error > 2 * by["dKp"].rms_error
    assert t.nbytes == 3 * 17 * 17 * 2


def test_quantisation_error_is_below_one_lsb(gains: object) -> None:
    t = compile_table(gains, 17)  # type: ignore[arg-type]
    for k, f in enumerate(t.frac_bits):
        assert np.max(np.abs(t.values[k] / 2.0**f - t.exact[k])) <= 0.5 / 2.0**f + 1e-12
    assert t.frac_bits == (13, 14, 14)  # 2.0 needs Q13 in int16; 1.5 fits Q14
    t8 = compile_table(gains, 17, "int8")  # type: ignore[arg-type]
    assert t8.frac_bits == (5, 6, 6)
    assert t8.values.max() <= 127


def test_compile_rejects_bad_requests(gains: object, data_dir: Path) -> None:
    with pytest.raises(CompileError, match="between 2 and 255"):
        compile_table(gains, 1)  # type: ignore[arg-type]
    with pytest.raises(CompileError, match="unknown format"):
        compile_table(gains, 17, "int32")  # type: ignore[arg-type]
    from tests.fuzzy.randfis import random_fis

    rng = np.random.default_rng(3)
    fis = random_fis(rng)
    while len(fis.inputs) != 3:
        fis = random_fis(rng)
    with pytest.raises(CompileError, match="1- or 2-input"):
        compile_table(fis, 5)


@pytest.mark.slow
def test_header_banner_and_check(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    header = root / "firmware" / "generated" / "gain_table.h"
    text = header.read_text()
    assert "DO NOT EDIT" in text
    sha = re.search(r"source sha256: ([0-9a-f]{64})", text)
    assert sha is not None
    import hashlib

    assert (
        sha.group(1)
        == hashlib.sha256((root / "rules" / "paper_gains.fis").read_bytes()).hexdigest()
    )
    regen = re.search(r"//   (fuzzydrive compile .*)", text)
    assert regen is not None
    assert regen.group(1) == (
        "fuzzydrive compile rules/paper_gains.fis --grid 17 --format int8 "
        "-o firmware/generated/gain_table.h"
    )
    # --check passes on the committed header and fails once it is touched.
    fis = root / "rules" / "paper_gains.fis"
    assert main(["compile", str(fis), "--format", "int8", "-o", str(header), "--check", "-q"]) == 0
    # In a scratch project: write, check, tamper, check again.
    (tmp_path / "pyproject.toml").write_text("")
    (tmp_path / "rules").mkdir()
    shutil.copy(fis, tmp_path / "rules" / "g.fis")
    src, out = tmp_path / "rules" / "g.fis", tmp_path / "gen" / "g.h"
    assert main(["compile", str(src), "-o", str(out), "-q"]) == 0
    assert (
        "//   fuzzydrive compile rules/g.fis --grid 17 --format int16 -o gen/g.h" in out.read_text()
    )
    assert main(["compile", str(src), "-o", str(out), "--check", "-q"]) == 0
    out.write_text(out.read_text().replace("14787", "14788", 1))
    assert main(["compile", str(src), "-o", str(out), "--check", "-q"]) == 1
    assert "gen/g.h is out of date; regenerate with" in capsys.readouterr().err
    assert main(["compile", str(src), "-o", str(tmp_path / "none.h"), "--check", "-q"]) == 1
    assert "is missing" in capsys.readouterr().err


def test_header_table_values_match_model(root: Path, gains: object) -> None:
    text = (root / "firmware" / "generated" / "gain_table.h").read_text()
    body = text.split("FD_PROGMEM = {", 1)[1].split("};", 1)[0]
    blocks = re.findall(r"\{\s*//[^\n]*\n(.*?)\}", body, re.S)
    values = [list(map(int, re.findall(r"-?\d+", b))) for b in blocks]
    t = compile_table(gains, 17, "int8")  # type: ignore[arg-type]
    assert values == [t.values[k].ravel().tolist() for k in range(3)]
    assert f"kTableHash32 = 0x{t.table_hash32:08x}u" in text


def test_compile_json_and_one_input_table(root: Path, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    out = tmp_path / "motor.h"
    code = main(["compile", str(root / "rules" / "paper_motor.fis"), "--grid", "33",
                 "-o", str(out), "--json"])  # fmt: skip
    assert code == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["grid"] == [33]
    assert summary["bytes"] == 66
    assert summary["outputs"][0]["name"] == "voltage"
    assert summary["outputs"][0]["max_error"] < 0.02
    text = out.read_text()
    assert "namespace motor {" in text
    assert "kGrid1 = 1;" in text
    # The 1-D model at 100 RPM against the engine.
    fis = read_fis(root / "rules" / "paper_motor.fis")
    t = compile_table(fis, 33)
    u = int(position([100.0], 0, 300)[0])
    approx = lookup(t.values, u)[0] / 2.0 ** t.frac_bits[0]
    assert approx == pytest.approx(Engine(fis)([100.0])[0], abs=0.02)


def test_compile_errors_are_clear(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", str(tmp_path / "nope.fis"), "-o", str(tmp_path / "x.h")]) == 2
    assert "No such file" in capsys.readouterr().err
    bad = tmp_path / "bad.fis"
    bad.write_text("[System]\nType=mamdani\n")
    assert main(["compile", str(bad), "-o", str(tmp_path / "x.h")]) == 2
    assert f"{bad}:2:" in capsys.readouterr().err
    assert not (tmp_path / "x.h").exists()


def _sugeno_line(lo: float, hi: float, slope: float, offset: float) -> FIS:
    x = Variable("x", (lo, hi), (MembershipFunction("all", "trapmf", (lo, lo, hi, hi)),))
    y = Variable("y", (0.0, 1.0), (MembershipFunction("l", "linear", (slope, offset)),))
    return FIS("line", "sugeno", (x,), (y,), (Rule((1,), (1,)),), defuzz_method="wtaver")


def test_sugeno_values_beyond_the_output_range_are_not_saturated() -> None:
    # MATLAB does not clip a Sugeno output to its Range: y = 3x - 2 on x in [-1, 3] goes from
    # -5 to 7 while the declared range is [0, 1]. The stored format must hold the values.
    t = compile_table(_sugeno_line(-1.0, 3.0, 3.0, -2.0), 9)
    f = t.frac_bits[0]
    np.testing.assert_allclose(t.values[0] / 2.0**f, np.linspace(-5, 7, 9), atol=0.5 / 2.0**f)
    (report,) = measure_error(t, 101)
    assert report.max_error < 1e-3  # Q15 positions and one LSB; saturated at +-2, it was 5


def test_output_range_must_fit_q16() -> None:
    # kOutMinQ16 / kOutMaxQ16 are int32_t: a range beyond +-32768 would not compile in C++.
    fis = _sugeno_line(0.0, 1.0, 1.0, 0.0)
    wide = replace(fis, outputs=(replace(fis.outputs[0], range=(0.0, 40000.0)),))
    with pytest.raises(CompileError, match=r"output 'y' range .* does not fit Q16.16"):
        compile_table(wide, 5)


def test_output_names_become_distinct_ascii_identifiers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fis = _sugeno_line(0.0, 1.0, 1.0, 0.0)
    y = fis.outputs[0]
    clash = replace(
        fis,
        outputs=(replace(y, name="speed l"), replace(y, name="speed-l")),
        rules=(Rule((1,), (1, 1)),),
    )
    src, out = tmp_path / "names.fis", tmp_path / "names.h"
    src.write_text(format_fis(clash))
    assert main(["compile", str(src), "--grid", "3", "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert "kOut_speed_l" in err and "'speed l'" in err and "'speed-l'" in err
    assert not out.exists()
    # GCC before 10 (avr-gcc 5.4 here) takes no UTF-8 identifiers: non-ASCII becomes '_'.
    accented = replace(clash, outputs=(replace(y, name="vélo"), replace(y, name="y")))
    src.write_text(format_fis(accented), encoding="utf-8")
    assert main(["compile", str(src), "--grid", "3", "-o", str(out), "-q"]) == 0
    assert "enum Output : uint8_t { kOut_v_lo = 0, kOut_y = 1 };" in out.read_text()


def test_too_few_output_samples_is_a_clear_error(
    root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fis = root / "rules" / "paper_motor.fis"
    out = tmp_path / "m.h"
    assert main(["compile", str(fis), "--points", "1", "-o", str(out), "-q"]) == 2
    assert "--points must be at least 2, got 1" in capsys.readouterr().err
    assert not out.exists()


def test_cpp_keyword_names_get_an_underscore(root: Path, tmp_path: Path) -> None:
    # The namespace defaults to the header's stem: 'default.h' must not give 'namespace default'.
    out = tmp_path / "default.h"
    assert main(["compile", str(root / "rules" / "paper_motor.fis"), "--grid", "5",
                 "-o", str(out), "-q"]) == 0  # fmt: skip
    text = out.read_text()
    assert "namespace default_ {" in text
    assert "#ifndef FD_GENERATED_DEFAULT__H" in text
