"""The AVR build of the PID (firmware/core/pid.cpp) equals the host build of the same C on the
same configurations, states and inputs, output and state, step by step, in both loops' formats
(OuterPid, WheelPid), and so does its preload; the AVR table blend interp_lerp16
(firmware/core/interp.h) equals the exact two-product formula; gain_scheduler_eval on the AVR
and on the host equals the Python model of the table lookup (fuzzydrive.compiler.fixedpoint)
at the positions the signed inputs map to, and so does motor_flc_volts_q12 (the motor FLC's
surface) at the position of its RPM input.

Configurations cover the firmware's (outer loop: i_max, out_max up to 10 rad/s, filtered or
not; wheel PI: the whole duty range) and random ones (any limits, N filters, rates, negative
limits that pid_config clamps); states and inputs are random with the 16-bit edges and
saturation of the output and integral, the feed-forward at and beyond the command limit.
"""

from __future__ import annotations

import ctypes
import random
import re
from pathlib import Path

import numpy as np
import pytest

from fuzzydrive.compiler import fixedpoint
from fuzzydrive.native import load

from .avrprog import ROOT, AvrProgram, build

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

BATCH = 16
I32 = (-(2**31), 2**31 - 1)
IN_STRIDE, OUT_STRIDE = 32, 12  # fd_t_in[i]: eight int32; fd_t_out[i]: three int32
I16 = (-(2**15), 2**15 - 1)


@pytest.fixture(scope="module")
def pid_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    sources = ["pid.cpp", "gain_scheduler.cpp", "motor_flc.cpp", "fixed.cpp"]
    return build(tmp_path_factory, "pid_selftest.cpp", sources)


def _put_case(prog: AvrProgram, j: int, case: tuple[int, ...]) -> None:
    for k, v in enumerate(case):
        prog.put("fd_t_in", v, offset=IN_STRIDE * j + 4 * k)


def _out(prog: AvrProgram, j: int, k: int = 0, size: int = 4) -> int:
    return prog.get("fd_t_out", size=size, offset=OUT_STRIDE * j + 4 * k)


def _configs(rng: random.Random) -> list[tuple[int, ...]]:
    # (i_max, out_max, n_milli, rate_hz)
    cfgs: list[tuple[int, ...]] = [
        (1024, 3072, 0, 50),  # outer loop, unfiltered (Q10: 1 rad/s, 3 rad/s)
        (1024, 3072, 20000, 50),  # outer loop, N = 20 1/s
        (10240, 8192, 65000, 50),
        (32767, 32767, 0, 50),  # wheel PI: the whole duty range
        (0, 0, 0, 50),
        (-5, -5, 1, 1000),  # clamped by pid_config
    ]
    for _ in range(30):
        cfgs.append(
            (
                rng.choice([0, 1, 100, 1024, 32767, rng.randint(0, 32767)]),
                rng.choice([0, 1, 3072, 8192, 32767, rng.randint(0, 32767)]),
                rng.choice([0, 0, 1, 1000, 20000, 65535, 100000, rng.randint(0, 2**32 - 1)]),
                rng.choice([1, 32, 50, 50, 100, 1000, 65535, rng.randint(0, 65535)]),
            )
        )
    return cfgs


def _value(rng: random.Random, lim: int, top: tuple[int, int] = I16) -> int:
    r = rng.random()
    if r < 0.15:
        v = rng.choice([0, lim, -lim, lim + 1, -lim - 1, 1, -1])
    elif r < 0.75:
        v = rng.randint(-lim - lim // 4 - 1, lim + lim // 4 + 1)
    else:
        v = rng.randint(*top)
    return max(top[0], min(top[1], v))


def _gain(rng: random.Random) -> int:
    return rng.choice([0, 65535, rng.randint(0, 255), rng.randint(0, 4095), rng.randint(0, 65535)])


def _steps(rng: random.Random, cfg: tuple[int, ...], n: int) -> list[tuple[int, ...]]:
    loop = rng.choice([0, 1])
    out_max = max(cfg[1], 1)
    kd_zero = loop == 1 or rng.random() < 0.3
    steps = []
    for _ in range(n):
        kd = 0 if kd_zero or rng.random() < 0.1 else _gain(rng)
        e = _value(rng, rng.choice([32767, 4096, 256]))
        de = _value(rng, 32767)
        ff = _value(rng, out_max)
        cmd_max = rng.choice([out_max, 32767, rng.randint(0, 32767)])
        steps.append((loop, _gain(rng), _gain(rng), kd, e, de, ff, cmd_max))
    return steps


class _State(ctypes.Structure):
    _fields_ = [("acc", ctypes.c_int32), ("d_filt", ctypes.c_int16)]


class _HostPid:
    """The host build's PID on the configuration and state the AVR program holds."""

    def __init__(self, prog: AvrProgram) -> None:
        self.prog = prog
        self.lib = load()
        self.cfg_buf = (ctypes.c_uint64 * 8)()
        self.st = _State()
        self.bad: list[tuple[object, ...]] = []
        self.steps_run = 0

    def configure(self, cfg: tuple[int, ...]) -> None:
        for j, v in enumerate(cfg):
            self.prog.put("fd_t_cfg", v, offset=4 * j)
        self.prog.command(1)
        self.lib.fd_pid_config(self.cfg_buf, *cfg)

    def set_state(self, st: tuple[int, int]) -> None:
        for j, v in enumerate(st):
            self.prog.put("fd_t_st", v, offset=4 * j)
        self.prog.command(2)
        self.st.acc, self.st.d_filt = st

    def random_state(self, rng: random.Random, cfg: tuple[int, ...]) -> None:
        lim = max(0, cfg[0]) * 65536
        self.set_state(
            (
                rng.choice([0, lim, -lim, rng.randint(-lim, lim), rng.randint(*I32)]),
                _value(rng, max(cfg[1], 1)),
            )
        )

    def compare(self, cfg: tuple[int, ...], steps: list[tuple[int, ...]]) -> None:
        """Run `steps` on the AVR and the host: output and state."""
        prog = self.prog

        def read(j: int, c: tuple[int, ...]) -> list[int]:
            return [_out(prog, j, 0, 2), _out(prog, j, 1), _out(prog, j, 2, 2)]

        got = prog.map(3, steps, BATCH, lambda j, c: _put_case(prog, j, c), read)
        for s, g in zip(steps, got, strict=True):
            want = [self.lib.fd_pid_step(ctypes.byref(self.st), self.cfg_buf, *s)]
            want += [self.st.acc, self.st.d_filt]
            self.steps_run += 1
            if g != want:
                self.bad.append((cfg, s, g, want))


def test_pid_step_on_the_avr_equals_the_host_build(pid_elf: Path, harness_lib: Path) -> None:
    rng = random.Random(11)
    with AvrProgram(pid_elf, harness_lib) as prog:
        host = _HostPid(prog)
        for cfg in _configs(rng):
            host.configure(cfg)
            for rep in range(6):
                if rep % 2 == 0:  # a fresh random state (else: carry on from the last step)
                    host.random_state(rng, cfg)
                host.compare(cfg, _steps(rng, cfg, BATCH))
    assert not host.bad, host.bad[:5]
    assert host.steps_run >= 3000


def test_pid_preload_on_the_avr_equals_the_host_build(pid_elf: Path, harness_lib: Path) -> None:
    rng = random.Random(16)
    bad = []
    runs = 0
    with AvrProgram(pid_elf, harness_lib) as prog:
        host = _HostPid(prog)
        for cfg in _configs(rng):
            host.configure(cfg)
            for _ in range(4):
                host.random_state(rng, cfg)
                st = (host.st.acc, host.st.d_filt)
                cases = [
                    (rng.choice([0, 1]), _gain(rng), _value(rng, 32767), _value(rng, 32767))
                    for _ in range(BATCH)
                ]
                got = prog.map(9, cases, BATCH, lambda j, c: _put_case(prog, j, c),
                               lambda j, c: [_out(prog, j, 1), _out(prog, j, 2, 2)])  # fmt: skip
                for c, g in zip(cases, got, strict=True):
                    host.st.acc, host.st.d_filt = st
                    host.lib.fd_pid_preload(ctypes.byref(host.st), host.cfg_buf, *c)
                    runs += 1
                    want = [host.st.acc, host.st.d_filt]
                    if g != want:
                        bad.append((cfg, st, c, g, want))
    assert not bad, bad[:5]
    assert runs >= 2000


def _lerp_cases() -> list[tuple[int, int, int]]:
    rng = random.Random(12)
    edges_v = [-32768, -32767, -1, 0, 1, 255, 256, 4096, 16384, 32767]
    edges_f = [0, 1, 2, 255, 256, 16383, 16384, 16385, 32767, 32768]
    cases = [(a, b, f) for a in edges_v for b in edges_v for f in edges_f]
    for _ in range(3000):
        lo, hi = (0, 32767) if rng.random() < 0.5 else (-32768, 32767)
        cases.append((rng.randint(lo, hi), rng.randint(lo, hi), rng.randint(0, 32768)))
    return cases


def test_lerp16_on_the_avr_is_exact(pid_elf: Path, harness_lib: Path) -> None:
    cases = _lerp_cases()
    with AvrProgram(pid_elf, harness_lib) as prog:
        got = prog.map(4, cases, BATCH, lambda j, c: _put_case(prog, j, c),
                       lambda j, c: _out(prog, j, size=2))  # fmt: skip
    want = [(a * (32768 - f) + b * f + 16384) >> 15 for a, b, f in cases]
    bad = [(c, g, w) for c, g, w in zip(cases, got, want, strict=True) if g != w]
    assert not bad, bad[:10]


def _eval_reference(lib: ctypes.CDLL, e: int, de: int) -> list[int]:
    """The Python model's bilinear lookup at the mapped positions, as a Q13 factor: an int16
    table (>= 13 fraction bits) rounded to Q13; an int8 one (<= 12) blended on its nodes widened
    to Q12, then doubled."""
    shape = [lib.fd_sched_num_outputs(), lib.fd_sched_grid(0), lib.fd_sched_grid(1)]
    table = np.array(
        [
            [[lib.fd_sched_entry(k, i, j) for j in range(shape[2])] for i in range(shape[1])]
            for k in range(shape[0])
        ],
        dtype=np.int64,
    )
    frac = [lib.fd_sched_out_frac_bits(k) for k in range(shape[0])]
    widened = np.array([t << max(0, 12 - fb) for t, fb in zip(table, frac, strict=True)])
    pos = [(max(-32768, min(32768, x)) + 32769) >> 1 for x in (e, de)]
    out = []
    for k, raw in enumerate(fixedpoint.lookup(widened, pos[0], pos[1])):
        fb = frac[k]
        v = 2 * raw if fb <= 12 else (raw + (1 << (fb - 14))) >> (fb - 13) if fb > 13 else raw
        out.append(max(0, min(32767, v)))
    return out


def _eval_cases() -> list[tuple[int, int]]:
    rng = random.Random(13)
    edges = [-(2**31), -(2**20), -32769, -32768, -32767, -2049, -2048, -2047, -1, 0, 1, 2047,
             2048, 2049, 32765, 32766, 32767, 32768, 32769, 2**20, 2**31 - 1]  # fmt: skip
    cases = [(e, de) for e in edges for de in edges]
    for _ in range(600):
        cases.append((rng.randint(-33000, 33000), rng.randint(-33000, 33000)))
    return cases


def test_gain_scheduler_eval_on_the_avr_and_host_equals_the_model(
    pid_elf: Path, harness_lib: Path
) -> None:
    lib = load()
    cases = _eval_cases()
    with AvrProgram(pid_elf, harness_lib) as prog:
        got = prog.map(5, cases, BATCH, lambda j, c: _put_case(prog, j, c),
                       lambda j, c: [_out(prog, j, k, size=2) for k in range(3)])  # fmt: skip
    host = (ctypes.c_int16 * 3)()
    bad = []
    for (e, de), g in zip(cases, got, strict=True):
        lib.fd_sched_eval(e, de, host)
        want = _eval_reference(lib, e, de)
        if g != want or list(host) != want:
            bad.append((e, de, g, list(host), want))
    assert not bad, bad[:10]


def _volts_reference(rpm_q4: int, table: np.ndarray, span: int) -> int:
    """motor_flc_pos_q15 (rpm 0..300 in Q4: min 0, span 4800) then the Python lookup model."""
    d = rpm_q4
    k = (1 << 31) // span
    pos = 0 if d <= 0 else 32768 if d >= span else (d * k + 32768) >> 16
    raw = fixedpoint.lookup(table, pos)[0]
    return raw >> (_motor_frac_bits() - 12)


def _motor_frac_bits() -> int:
    header = (ROOT / "firmware/generated/motor_table.h").read_text()
    m = re.search(r"kOutFracBits\[kNumOutputs\] = \{(\d+)\}", header)
    assert m is not None
    return int(m.group(1))


def test_motor_flc_volts_on_the_avr_and_host_equals_the_model(
    pid_elf: Path, harness_lib: Path
) -> None:
    lib = load()
    table = np.array([[lib.fd_motor_entry(i) for i in range(lib.fd_motor_grid())]], dtype=np.int64)
    span = 300 * 16
    assert lib.fd_motor_pos_q15(span) == 32768 and lib.fd_motor_pos_q15(span // 2) == 16384
    nodes = [(i * span) // 32 + o for i in range(33) for o in (-1, 0, 1)]
    cases = [-(2**31), -1000, -1, 0, 1, span - 1, span, span + 1, 2**31 - 1, *nodes]
    cases += list(range(-20, span + 20, 7))
    with AvrProgram(pid_elf, harness_lib) as prog:
        got = prog.map(7, cases, BATCH, lambda j, c: _put_case(prog, j, (c,)),
                       lambda j, c: _out(prog, j))  # fmt: skip
    bad = []
    for rpm, g in zip(cases, got, strict=True):
        want = _volts_reference(rpm, table, span)
        host = lib.fd_motor_volts_q12(rpm)
        if g != want or host != want:
            bad.append((rpm, g, host, want))
    assert not bad, bad[:10]
