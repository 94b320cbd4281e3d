"""The AVR build of pid_step (firmware/core/pid.cpp) equals the host build of the same C
on the same configurations, states and inputs, output and state, step by step;
the AVR wheel-PI entry pid_step_pi8 equals the host pid_step for its configurations and
pid_preload its C form's arithmetic; the AVR table blend interp_lerp16 (firmware/core/interp.h)
equals the exact two-product formula and pid_mul_lo (firmware/core/pid.h) the low 32 bits of
the product;
gain_scheduler_eval on the AVR and on the host equals the Python model of the table lookup
(fuzzydrive.compiler.fixedpoint) at the positions the signed inputs map to, and so does
motor_flc_volts_q12 (the motor FLC's surface) at the position of its RPM input.

Configurations cover the firmware's two (outer loop: shift 8, in_max 32767, filtered or not;
wheel PI: shift 8, in_max 32767, kd 0) and random ones (any shift, in_max up to 2^31 - 1, which
pid_config clamps to the 16-bit range, N filters, rates); states and inputs are random with
the clamp edges (+-in_max, +-k_max and one beyond, 0) and saturation of the output and integral.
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
IN_STRIDE, OUT_STRIDE = 24, 20  # fd_t_in[i]: six int32; fd_t_out[i]: five int32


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
    # (i_max, out_max, n_milli, rate_hz, gain_shift, in_max)
    cfgs: list[tuple[int, ...]] = [
        (3000, 30000, 0, 50, 12, 32768),  # outer loop, unfiltered
        (3000, 30000, 20000, 50, 12, 32768),  # outer loop, N = 20 1/s
        (26214, 26214, 0, 50, 8, 1024),  # wheel PI
        (32767, 32767, 0, 50, 8, 1024),
        (0, 0, 0, 50, 0, 1),
        (0x3FFFFF, 2**31 - 1, 65535, 32, 20, 2**31 - 1),
        (-5, -5, 1, 1000, 25, 0),  # clamped by pid_config
        (100000, 100000, 0, 50, 12, 65535),
        (100000, 100000, 5000, 50, 12, 65536),
    ]
    for _ in range(30):
        cfgs.append(
            (
                rng.choice([0, 1, 100, 30000, 0x3FFFFF, rng.randint(0, 0x3FFFFF)]),
                rng.choice([0, 1, 8000, 32767, 2**31 - 1, rng.randint(0, 2**31 - 1)]),
                rng.choice([0, 0, 1, 1000, 20000, 65535, 100000, rng.randint(0, 2**32 - 1)]),
                rng.choice([32, 50, 50, 100, 1000, 65535, rng.randint(0, 65535)]),
                rng.choice([0, 1, 7, 8, 8, 12, 12, 15, 16, 20, 24]),
                rng.choice([1, 1024, 32768, 32768, 65535, 65536, 100000, 2**31 - 1])
                if rng.random() < 0.8
                else rng.randint(1, 2**31 - 1),
            )
        )
    return cfgs


def _value(rng: random.Random, lim: int) -> int:
    r = rng.random()
    if r < 0.15:
        return rng.choice([0, lim, -lim, lim + 1, -lim - 1, 1, -1])
    if r < 0.75:
        return rng.randint(-lim - lim // 4 - 1, lim + lim // 4 + 1)
    return rng.randint(*I32)


def _steps(rng: random.Random, cfg: tuple[int, ...], n: int) -> list[tuple[int, ...]]:
    in_max = max(cfg[5], 1)
    k_max = (2**31 - 1) // in_max
    kd_zero = rng.random() < 0.3
    steps = []
    for _ in range(n):
        kd = 0 if kd_zero or rng.random() < 0.1 else _value(rng, k_max)
        has_de = rng.choice([0, 1])
        kp, ki = _value(rng, k_max), _value(rng, k_max)
        steps.append((kp, ki, kd, _value(rng, in_max), _value(rng, in_max), has_de))
    return [tuple(max(I32[0], min(I32[1], v)) for v in s) for s in steps]


class _HostPid:
    """The host build's pid_step on the configuration and state the AVR program holds."""

    def __init__(self, prog: AvrProgram) -> None:
        self.prog = prog
        self.lib = load()
        self.cfg_buf = (ctypes.c_uint64 * 8)()
        self.st_buf = (ctypes.c_uint64 * 4)()
        self.st32 = ctypes.cast(self.st_buf, ctypes.POINTER(ctypes.c_int32))
        self.st8 = ctypes.cast(self.st_buf, ctypes.POINTER(ctypes.c_uint8))
        self.bad: list[tuple[object, ...]] = []
        self.steps_run = 0

    def configure(self, cfg: tuple[int, ...]) -> None:
        for j, v in enumerate(cfg):
            self.prog.put("fd_t_cfg", v, offset=4 * j)
        self.prog.command(1)
        self.lib.fd_pid_config(self.cfg_buf, *cfg)

    def random_state(self, rng: random.Random, cfg: tuple[int, ...], in_max: int) -> None:
        i_lim = max(0, min(cfg[0], 0x3FFFFF)) * 256
        st = (
            rng.choice([0, i_lim, -i_lim, rng.randint(-i_lim, i_lim)]),
            rng.choice([0, rng.randint(-(2**20), 2**20), rng.randint(*I32)]),
            _value(rng, in_max),
            rng.choice([0, 1]),
        )
        for j, v in enumerate(st):
            self.prog.put("fd_t_st", v, offset=4 * j)
        self.prog.command(2)
        for j in range(3):
            self.st32[j] = st[j]
        self.st8[12] = st[3]

    def compare(self, op: int, cfg: tuple[int, ...], steps: list[tuple[int, ...]]) -> None:
        """Run `steps` with the AVR's `op` and the host's pid_step: output and state."""
        prog = self.prog
        got = prog.map(op, steps, BATCH, lambda j, c: _put_case(prog, j, c),
                       lambda j, c: [_out(prog, j, k) for k in range(5)])  # fmt: skip
        for s, g in zip(steps, got, strict=True):
            want = [self.lib.fd_pid_step(self.st_buf, self.cfg_buf, *s)]
            want += [self.st32[0], self.st32[1], self.st32[2], self.st8[12]]
            g[4] &= 0xFF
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
                    host.random_state(rng, cfg, max(cfg[5], 1))
                host.compare(3, cfg, _steps(rng, cfg, BATCH))
    assert not host.bad, host.bad[:5]
    assert host.steps_run >= 3000


def _pi8_configs(rng: random.Random) -> list[tuple[int, ...]]:
    # pid_step_pi8's: gain_shift 8, n_milli 0, in_max <= 32768 (any limits and rate)
    cfgs: list[tuple[int, ...]] = [
        (26214, 26214, 0, 50, 8, 1024),
        (32767, 32767, 0, 50, 8, 1024),
        (0, 0, 0, 50, 8, 1),
        (0x3FFFFF, 2**31 - 1, 0, 32, 8, 32768),
    ]
    for _ in range(20):
        cfgs.append(
            (
                rng.choice([0, 1, 100, 32767, 0x3FFFFF, rng.randint(0, 0x3FFFFF)]),
                rng.choice([0, 1, 8000, 32767, 2**31 - 1, rng.randint(0, 2**31 - 1)]),
                0,
                rng.choice([32, 50, 50, 100, 1000, 65535, rng.randint(32, 65535)]),
                8,
                rng.choice([1, 1024, 1024, 32767, 32768, rng.randint(1, 32768)]),
            )
        )
    return cfgs


def test_pid_step_pi8_on_the_avr_equals_pid_step(pid_elf: Path, harness_lib: Path) -> None:
    """The AVR build of pid_step_pi8 against the host build's pid_step(e, de 0,
    has_de 1, kd 0), gains within +-k_max (its precondition), output and state."""
    rng = random.Random(15)
    with AvrProgram(pid_elf, harness_lib) as prog:
        host = _HostPid(prog)
        for cfg in _pi8_configs(rng):
            host.configure(cfg)
            in_max = cfg[5]
            k_max = (2**31 - 1) // in_max
            for rep in range(6):
                if rep % 2 == 0:
                    host.random_state(rng, cfg, in_max)
                steps = []
                # gains of every size (the wheel's defaults are ~16000 and ~66000): most products
                # then stay inside the output limit, so the rounding shows in the output
                lim = rng.choice([k_max, 1 << 20, 1 << 17, 1 << 14, 1 << 10])
                for _ in range(BATCH):
                    kp, ki = (max(-k_max, min(k_max, _value(rng, lim))) for _ in range(2))
                    e = max(I32[0], min(I32[1], _value(rng, in_max)))
                    if rep == 5 and in_max >= 256:
                        # the rounding edge: kp e = 127 or 128 mod 256 (kp odd, small ki)
                        kp, ki = rng.randrange(-4095, 4096, 2), rng.randint(-64, 64)
                        e = (
                            rng.choice([127, 128, -128, -127]) * pow(kp, -1, 256) + 128
                        ) % 256 - 128
                    steps.append((kp, ki, 0, e, 0, 1))
                host.compare(8, cfg, steps)
    assert not host.bad, host.bad[:5]
    assert host.steps_run >= 2000


def _wrap32(v: int) -> int:
    return (v + 2**31) % 2**32 - 2**31


def _preload_model(cfg: tuple[int, ...], st: tuple[int, ...], case: tuple[int, ...]) -> list[int]:
    """pid_preload's C form (pid.cpp) on pid_config's clamped fields: the state after it."""
    sh = min(cfg[4], 20)
    half = 1 << (sh - 1) if sh else 0
    in_max = max(1, min(cfg[5], 32767))  # 16-bit inputs and gains
    k_max = min((2**31 - 1) // in_max, 65535)
    i_max = max(0, min(cfg[0], 0x3FFFFF))
    kp, _, _, e, u = case
    e = max(-in_max, min(in_max, e))
    kp = max(0, min(k_max, kp))
    p = _wrap32(_wrap32(kp * e) + half) >> sh
    i = max(-i_max, min(i_max, _wrap32(u - p - st[1])))
    return [i * 256, st[1], st[2], st[3]]


def test_pid_preload_on_the_avr_equals_the_c_form(pid_elf: Path, harness_lib: Path) -> None:
    rng = random.Random(16)
    bad = []
    runs = 0
    with AvrProgram(pid_elf, harness_lib) as prog:
        for cfg in _configs(rng):
            for j, v in enumerate(cfg):
                prog.put("fd_t_cfg", v, offset=4 * j)
            prog.command(1)
            in_max = max(cfg[5], 1)
            k_max = (2**31 - 1) // in_max
            out_lim = max(0, min(cfg[1], 2**31 - 1))
            for _ in range(4):
                st = (
                    rng.randint(*I32),
                    rng.choice([0, rng.randint(-(2**20), 2**20), rng.randint(*I32)]),
                    max(I32[0], min(I32[1], _value(rng, in_max))),
                    rng.choice([0, 1]),
                )
                for j, v in enumerate(st):
                    prog.put("fd_t_st", v, offset=4 * j)
                lim = rng.choice([k_max, 1 << 16, 1 << 8])
                cases = [
                    (_value(rng, lim), 0, 0, _value(rng, in_max), _value(rng, max(out_lim, 1)))
                    for _ in range(BATCH)
                ]
                cases = [tuple(max(I32[0], min(I32[1], v)) for v in c) for c in cases]
                got = prog.map(9, cases, BATCH, lambda j, c: _put_case(prog, j, c),
                               lambda j, c: [_out(prog, j, k) for k in range(1, 5)])  # fmt: skip
                for c, g in zip(cases, got, strict=True):
                    g[3] &= 0xFF
                    runs += 1
                    want = _preload_model(cfg, st, c)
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


def _mul_cases() -> list[tuple[int, int]]:
    rng = random.Random(14)
    edges_a = [0, 1, -1, 255, -256, 65535, 65536, -65536, 2**31 - 1, -(2**31), 0x12345678]
    edges_b = [-65536, -65535, -4096, -256, -1, 0, 1, 255, 256, 4096, 32767, 32768, 65535]
    cases = [(a, b) for a in edges_a for b in edges_b]
    for _ in range(2000):
        cases.append((rng.randint(*I32), rng.randint(-65536, 65535)))
    return cases


def test_mul_lo_on_the_avr_is_exact(pid_elf: Path, harness_lib: Path) -> None:
    cases = _mul_cases()
    with AvrProgram(pid_elf, harness_lib) as prog:
        got = prog.map(6, cases, BATCH, lambda j, c: _put_case(prog, j, c),
                       lambda j, c: _out(prog, j) & 0xFFFFFFFF)  # fmt: skip
    bad = [(c, g) for c, g in zip(cases, got, strict=True) if g != (c[0] * c[1]) & 0xFFFFFFFF]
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
