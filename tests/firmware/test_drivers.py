"""Every motor driver option builds and drives its pins as docs/firmware.md says."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from fuzzydrive.protocol import DEFAULT
from fuzzydrive_sim.simavr import SimAVR

from .fwlink import FwLink

pytestmark = pytest.mark.slow  # simavr / many simulated runs: `make test-fast` skips them

COM0A0, COM0A1, COM0B0, COM0B1 = 6, 7, 4, 5


def drive(elf: Path, v: int, w: int) -> tuple[SimAVR, FwLink]:
    sim = SimAVR(elf)
    fw = FwLink(sim)
    fw.boot()
    fw.without_encoders()
    fw.ack("ARM")
    fw.stream_twist(v, w, 800)
    return sim, fw


@pytest.mark.parametrize("driver", ["TB6612", "DRV8833"])
def test_driver_builds_and_reports(driver: str, driver_elf: Callable[[str], Path]) -> None:
    elf = driver_elf(driver)
    sim = SimAVR(elf)
    hello = FwLink(sim).boot()
    flags = DEFAULT.enums["BuildFlags"]
    want = flags["DRIVER_TB6612"] if driver == "TB6612" else flags["DRIVER_DRV8833"]
    assert hello["build_flags"] == want
    assert sim.read("PORTC") & 1 == 1  # STBY / nSLEEP high on A0
    assert sim.read("DDRC") & 1 == 1


def test_tb6612_direction_pins(driver_elf: Callable[[str], Path]) -> None:
    sim, _ = drive(driver_elf("TB6612"), 300, 0)
    portb = sim.read("PORTB")
    assert (portb & 0b10111) == 0b00101  # AIN1, BIN1 high: forward
    assert sim.read("OCR0A") > 0 and sim.read("OCR0B") > 0


def test_drv8833_reverse_uses_inverted_pwm(driver_elf: Callable[[str], Path]) -> None:
    elf = driver_elf("DRV8833")
    sim, _ = drive(elf, 300, 0)
    tccr = sim.read("TCCR0A")
    assert (tccr >> COM0A1) & 1 and not (tccr >> COM0A0) & 1  # non-inverted forward
    assert sim.read("PORTB") & 0b101 == 0  # IN2 low
    sim.close()
    sim, _ = drive(elf, -300, 0)
    tccr = sim.read("TCCR0A")
    assert (tccr >> COM0A0) & 1 and (tccr >> COM0A1) & 1  # inverted: low = drive reverse
    assert (tccr >> COM0B0) & 1 and (tccr >> COM0B1) & 1
    assert sim.read("PORTB") & 0b101 == 0b101  # IN2 high
    assert sim.read("OCR0A") > 0


def test_tb6612_direct_reversal_has_a_dead_time(driver_elf: Callable[[str], Path]) -> None:
    # As test_firmware_sim's L298N case: a sign change without a zero step releases AIN1 with
    # PWMA low and sets AIN2 only after the Timer0 overflow (at most one 7.8 kHz period).
    elf = driver_elf("TB6612")

    def edges(pin: str) -> list[tuple[int, int]]:
        sim = SimAVR(elf)
        fw = FwLink(sim)
        fw.boot()
        fw.without_encoders()
        fw.ack("ARM")
        fw.stream_twist(295, 0, 400)
        sim.watch_pin(pin)
        fw.stream_twist(-300, 0, 800)
        out = sim.edges()
        sim.close()
        return out

    in1, in2, pwm = edges("B0"), edges("B1"), edges("D6")
    off = next(c for c, level in in1 if level == 0)
    on = next(c for c, level in in2 if level == 1)
    assert 0 < on - off <= 256 * 8 + 400
    before = [level for c, level in pwm if c <= off]
    assert before and before[-1] == 0
    assert not [e for e in pwm if off <= e[0] < on]
