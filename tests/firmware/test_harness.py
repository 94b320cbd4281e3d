"""The simavr harness itself, on a tiny test program (no control core involved)."""

from __future__ import annotations

import itertools
import os
import subprocess
import threading
from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive_sim.simavr import CpuState, SimAVR
from fuzzydrive_sim.simavr_cli import PtyBridge

from .conftest import _need_tools

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

HERE = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def selftest_elf(tmp_path_factory: pytest.TempPathFactory, harness_lib: Path) -> Path:
    _need_tools()
    out = tmp_path_factory.mktemp("selftest") / "selftest.elf"
    subprocess.run(
        [
            "avr-gcc",
            "-mmcu=atmega328p",
            "-DF_CPU=16000000L",
            "-Os",
            "-Wall",
            "-Werror",
            str(HERE / "selftest_fw.c"),
            "-o",
            str(out),
        ],
        check=True,
    )
    return out


@pytest.fixture()
def sim(selftest_elf: Path, harness_lib: Path) -> SimAVR:
    return SimAVR(selftest_elf, lib=harness_lib)


def test_timer1_tick_is_320000_cycles_exactly(sim: SimAVR) -> None:
    sim.watch_pin("B1")  # OC1A, toggled by the compare match itself
    sim.run(320_000 * 12)
    edges = sim.edges()
    assert len(edges) >= 10
    # simavr fires timer events between instructions: a single gap may be off by one cycle, the
    # long-run period is exact (no drift).
    gaps = {b[0] - a[0] for a, b in itertools.pairwise(edges)}
    assert gaps <= {319_999, 320_000, 320_001}
    assert abs((edges[-1][0] - edges[0][0]) - 320_000 * (len(edges) - 1)) <= 1
    assert [lv for _, lv in edges[:4]] == [1, 0, 1, 0]
    sim.watch_pin("B5")  # toggled in the ISR: the interrupt latency jitters by a cycle
    sim.run(320_000 * 6)
    isr = sim.edges()
    assert {b[0] - a[0] for a, b in itertools.pairwise(isr)} <= {319_999, 320_000, 320_001}


def test_uart_both_ways_and_xon(sim: SimAVR) -> None:
    sim.run_ms(1)
    data = bytes(range(200))  # more than simavr's UART FIFO: paced by XON/XOFF
    sim.uart_write(data)
    sim.run_ms(40)  # 200 bytes at 11.5 kB/s = 17 ms each way
    assert sim.uart_input_pending == 0
    assert sim.uart_read() == bytes((b + 1) & 0xFF for b in data)
    assert sim.uart_tx_total == 200


def test_input_pins_and_outputs(sim: SimAVR) -> None:
    sim.run_ms(1)
    sim.pin_set("D2", 1)
    sim.run_ms(1)
    assert sim.pin_get("B0") == 1 and sim.read("PORTB") & 1
    sim.pin_set("D2", 0)
    sim.run_ms(1)
    assert sim.pin_get("B0") == 0
    assert sim.read("TCCR1B") == 0x0A and sim.read("OCR1AL") | sim.read("OCR1AH") << 8 == 39999


def test_eeprom_kept_across_reset(sim: SimAVR) -> None:
    sim.eeprom_write(100, b"\x01\x02\x03")
    sim.run_ms(1)
    sim.uart_write(b"\xee")
    sim.run_ms(10)
    assert sim.eeprom_read(7, 1) == b"\x5a"
    sim.reset()
    assert sim.eeprom_read(100, 3) == b"\x01\x02\x03"
    assert sim.eeprom_read(7, 1) == b"\x5a"
    assert sim.reset_count == 1
    assert sim.run_ms(1) in (CpuState.RUNNING, CpuState.SLEEPING)


def test_quadrature_generator_rate(sim: SimAVR) -> None:
    sim.quad_config(0, "D2", "D4")
    sim.quad_rate(0, 3000.0)
    sim.run(16_000_000 // 10)  # 0.1 s
    assert abs(sim.quad_edges(0) - 300) <= 1
    sim.quad_rate(0, -3000.0)
    sim.run(16_000_000 // 10)
    assert abs(sim.quad_edges(0)) <= 2


def test_quadrature_generator_follows_a_rate_change_at_once(sim: SimAVR) -> None:
    # A wheel that crawls (1 edge/s: its next edge a second away) and then speeds up: the new
    # rate applies from the part of the step still to go, not after the crawl's edge.
    sim.quad_config(0, "D2", "D4")
    sim.quad_rate(0, 1.0)
    sim.run(16_000_000 // 100)
    sim.quad_rate(0, 3000.0)
    sim.run(16_000_000 // 10)
    assert abs(sim.quad_edges(0) - 300) <= 1
    # ticks of rates in one direction keep the position within a step: 100 x 1 ms at 500 edges/s
    # is 50 edges whatever the rate is set to in between
    before = sim.quad_edges(0)
    for _ in range(100):
        sim.quad_rate(0, 500.0)
        sim.run(16_000_000 // 1000)
    assert abs(sim.quad_edges(0) - before - 50) <= 1
    # a reversal mid-step crosses the last edge again first: 0.5 ms back at 1000 edges/s
    sim.quad_rate(0, 0.0)
    at = sim.quad_edges(0)
    sim.quad_rate(0, -1000.0)
    sim.run(16_000_000 // 2000)
    assert at - sim.quad_edges(0) in (0, 1)


def test_pty_bridge_serves_the_firmware(firmware_elf: Path, harness_lib: Path) -> None:
    sim = SimAVR(firmware_elf, lib=harness_lib)
    bridge = PtyBridge(sim)
    got = bytearray()
    fd = os.open(bridge.path, os.O_RDWR | os.O_NOCTTY)
    try:
        stop = threading.Event()

        def reader() -> None:
            while not stop.is_set():
                try:
                    got.extend(os.read(fd, 4096))
                except OSError:
                    return

        t = threading.Thread(target=reader, daemon=True)
        t.start()
        os.write(fd, DEFAULT.encode_frame("HELLO_REQUEST", 1))
        for _ in range(300):
            bridge.step()
        stop.set()
        os.write(bridge.master, b"\x00")  # wake the reader
        t.join(1)
    finally:
        os.close(fd)
        bridge.close()
        sim.close()
    hellos = [m for m in DEFAULT.decode_frames(bytes(got)) if m.name == "HELLO"]
    assert len(hellos) >= 2  # boot + the requested one


def test_profile_counts_the_cycles_while_the_gate_bit_is_set(sim: SimAVR) -> None:
    # The selftest toggles B5 (PORTB bit 5) every tick: the profile gated on it must hold the
    # cycles of the high intervals, and nothing while the gate is off or after profile_stop.
    sim.run(320_000 * 2)
    sim.watch_pin("B5")
    sim.profile_start("PORTB", 1 << 5)
    sim.run(320_000 * 8 + 1000)
    sim.profile_stop()
    edges = sim.edges()
    high = sum(b[0] - a[0] for a, b in itertools.pairwise(edges) if a[1] == 1)
    if edges and edges[-1][1] == 1:
        high += sim.cycle - edges[-1][0]
    if edges and edges[0][1] == 0:  # high since before the watch started
        high += edges[0][0] - (sim.cycle - 320_000 * 8 - 1000)
    counted = sum(sim.profile().values())
    assert high > 320_000 * 3
    assert abs(counted - high) <= 8 * len(edges) + 8  # an instruction either side of an edge
    sim.run(320_000 * 2)
    assert sum(sim.profile().values()) == counted
    assert all(addr % 2 == 0 for addr in sim.profile())
