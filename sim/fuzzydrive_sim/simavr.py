"""The real firmware in simavr: a ctypes wrapper of the harness library ``libfd_simavr.so``.

The library (``sim/harness/fd_simavr.c``, built by ``make harness`` or on first use, see
`fuzzydrive_sim.harness`) runs an ATmega328P at
16 MHz from an ELF, deterministically: time advances only in :meth:`SimAVR.run`, counted in CPU
cycles. UART bytes both ways, input pins, output pin levels, I/O registers, EEPROM, a
cycle-stamped record of one pin's edges and two quadrature generators.

Examples
--------
>>> sim = SimAVR("build/firmware/firmware.elf")            # doctest: +SKIP
>>> sim.run_ms(100)                                         # doctest: +SKIP
>>> sim.uart_read()[:1]                                     # doctest: +SKIP
b'...'
"""

from __future__ import annotations

import ctypes
import enum
import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from fuzzydrive_sim import harness

__all__ = [
    "REG",
    "CpuState",
    "HarnessMissingError",
    "SimAVR",
    "SimAVRError",
    "find_library",
]

F_CPU = 16_000_000

#: Data-space addresses of the ATmega328P registers the tests read (I/O address + 0x20).
REG: dict[str, int] = {
    "PINB": 0x23,
    "DDRB": 0x24,
    "PORTB": 0x25,
    "PINC": 0x26,
    "DDRC": 0x27,
    "PORTC": 0x28,
    "PIND": 0x29,
    "DDRD": 0x2A,
    "PORTD": 0x2B,
    "TIFR1": 0x36,
    "EIMSK": 0x3D,
    "TCCR0A": 0x44,
    "TCCR0B": 0x45,
    "OCR0A": 0x47,
    "OCR0B": 0x48,
    "MCUSR": 0x54,
    "SREG": 0x5F,
    "WDTCSR": 0x60,
    "PCICR": 0x68,
    "TIMSK0": 0x6E,
    "EICRA": 0x69,
    "PCMSK2": 0x6D,
    "TIMSK1": 0x6F,
    "TCCR1A": 0x80,
    "TCCR1B": 0x81,
    "OCR1AL": 0x88,
    "OCR1AH": 0x89,
    "TCCR2A": 0xB0,
    "TCCR2B": 0xB1,
    "OCR2A": 0xB3,
    "OCR2B": 0xB4,
    "UCSR0A": 0xC0,
    "UCSR0B": 0xC1,
    "UBRR0L": 0xC4,
}


class CpuState(enum.IntEnum):
    """simavr's CPU states."""

    LIMBO = 0
    STOPPED = 1
    RUNNING = 2
    SLEEPING = 3
    STEP = 4
    STEP_DONE = 5
    DONE = 6
    CRASHED = 7


class SimAVRError(RuntimeError):
    """The harness refused an operation (bad pin, ELF not loadable, ...)."""


class HarnessMissingError(SimAVRError):
    """``libfd_simavr.so`` was not found and could not be built (`fuzzydrive_sim.harness`)."""


def find_library() -> Path:
    """Path of the harness library (`fuzzydrive_sim.harness.find_library`: the environment,
    the checkout's ``make harness`` build, else a build of the packaged sources in the cache).

    Raises
    ------
    HarnessMissingError
        None exists and none can be built.
    """
    try:
        return harness.find_library()
    except harness.HarnessUnavailable as exc:
        raise HarnessMissingError(str(exc)) from None


_u8p = ctypes.POINTER(ctypes.c_uint8)
_u64p = ctypes.POINTER(ctypes.c_uint64)
_SIGS: dict[str, tuple[object, list[object]]] = {
    "fd_sim_create": (ctypes.c_void_p, [ctypes.c_char_p, ctypes.c_uint32]),
    "fd_sim_destroy": (None, [ctypes.c_void_p]),
    "fd_sim_load_bootloader": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_char_p]),
    "fd_sim_last_error": (ctypes.c_char_p, []),
    "fd_sim_run": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_uint64]),
    "fd_sim_cycle": (ctypes.c_uint64, [ctypes.c_void_p]),
    "fd_sim_frequency": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_state": (ctypes.c_int, [ctypes.c_void_p]),
    "fd_sim_reset": (None, [ctypes.c_void_p]),
    "fd_sim_reset_count": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_pc": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_set_pc": (None, [ctypes.c_void_p, ctypes.c_uint32]),
    "fd_sim_uart_write": (ctypes.c_uint32, [ctypes.c_void_p, _u8p, ctypes.c_uint32]),
    "fd_sim_uart_input_pending": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_uart_output_available": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_uart_read": (ctypes.c_uint32, [ctypes.c_void_p, _u8p, ctypes.c_uint32]),
    "fd_sim_uart_tx_total": (ctypes.c_uint64, [ctypes.c_void_p]),
    "fd_sim_pin_set": (
        ctypes.c_int,
        [ctypes.c_void_p, ctypes.c_char, ctypes.c_uint8, ctypes.c_int],
    ),
    "fd_sim_pin_get": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_char, ctypes.c_uint8]),
    "fd_sim_read_mem": (ctypes.c_uint8, [ctypes.c_void_p, ctypes.c_uint16]),
    "fd_sim_write_mem": (None, [ctypes.c_void_p, ctypes.c_uint16, ctypes.c_uint8]),
    "fd_sim_watch_pin": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_char, ctypes.c_uint8]),
    "fd_sim_edges": (ctypes.c_uint32, [ctypes.c_void_p, _u64p, _u8p, ctypes.c_uint32]),
    "fd_sim_edges_pending": (ctypes.c_uint32, [ctypes.c_void_p]),
    "fd_sim_quad_config": (
        ctypes.c_int,
        [
            ctypes.c_void_p,
            ctypes.c_int,
            ctypes.c_char,
            ctypes.c_uint8,
            ctypes.c_char,
            ctypes.c_uint8,
        ],
    ),
    "fd_sim_quad_rate": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]),
    "fd_sim_quad_edges": (ctypes.c_int64, [ctypes.c_void_p, ctypes.c_int]),
    "fd_sim_quad_schedule": (
        ctypes.c_int,
        [ctypes.c_void_p, ctypes.c_int, _u64p, ctypes.POINTER(ctypes.c_int8), ctypes.c_uint32],
    ),
    "fd_sim_quad_scheduled": (ctypes.c_uint32, [ctypes.c_void_p, ctypes.c_int]),
    "fd_sim_quad_set_phase": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_int, ctypes.c_int]),
    "fd_sim_run_until_edges": (
        ctypes.c_int,
        [ctypes.c_void_p, ctypes.c_uint64, ctypes.c_uint32],
    ),
    "fd_sim_eeprom_read": (ctypes.c_int, [ctypes.c_void_p, ctypes.c_uint16, _u8p, ctypes.c_uint16]),
    "fd_sim_eeprom_write": (
        ctypes.c_int,
        [ctypes.c_void_p, ctypes.c_uint16, _u8p, ctypes.c_uint16],
    ),
    "fd_sim_eeprom_size": (ctypes.c_uint16, [ctypes.c_void_p]),
    "fd_sim_profile": (
        ctypes.c_int,
        [ctypes.c_void_p, _u64p, ctypes.c_uint32, ctypes.c_uint16, ctypes.c_uint8],
    ),
}

_lib_cache: dict[Path, ctypes.CDLL] = {}


def _load(path: Path | None) -> ctypes.CDLL:
    p = (path or find_library()).resolve()
    lib = _lib_cache.get(p)
    if lib is None:
        lib = ctypes.CDLL(str(p))
        for name, (res, args) in _SIGS.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        _lib_cache[p] = lib
    return lib


def _pin(name: str) -> tuple[bytes, int]:
    """``"D2"`` -> (b"D", 2): AVR port letter and bit (not Arduino numbers)."""
    if len(name) != 2 or name[0].upper() not in "BCD" or not name[1].isdigit():
        raise SimAVRError(f"bad pin {name!r}: expected a port letter and bit, e.g. 'D2'")
    return name[0].upper().encode(), int(name[1])


class SimAVR:
    """One simulated ATmega328P running an ELF, or a board that starts in its bootloader.

    Parameters
    ----------
    elf : str or Path, optional
        Firmware ELF (``build/firmware/firmware.elf``). None: an erased flash (only with
        ``bootloader``, for a board that is flashed through it).
    frequency_hz : int
        CPU clock [Hz].
    lib : Path, optional
        Harness library (default: :func:`find_library`).
    bootloader : str or Path, optional
        Intel-hex bootloader (``build/bootloader/optiboot_atmega328.hex``, ``make bootloader``)
        written into the boot section, which then holds the reset vector (the BOOTRST fuse):
        the board starts in the loader as after pressing reset, and after avrdude is done the
        loader starts the application it wrote.
    """

    def __init__(
        self,
        elf: str | os.PathLike[str] | None,
        frequency_hz: int = F_CPU,
        lib: Path | None = None,
        bootloader: str | os.PathLike[str] | None = None,
    ) -> None:
        self._h: int | None = None  # before any raise: __del__ closes what was opened
        self._lib = _load(lib)
        path = None if elf is None else Path(elf)
        if path is None and bootloader is None:
            raise SimAVRError("nothing to run: give an ELF, a bootloader, or both")
        if path is not None and not path.is_file():
            raise SimAVRError(f"{path}: no such ELF (run `make firmware-elf`)")
        boot = None if bootloader is None else Path(bootloader)
        if boot is not None and not boot.is_file():
            raise SimAVRError(f"{boot}: no such bootloader hex (run `make bootloader`)")
        handle = self._lib.fd_sim_create(None if path is None else str(path).encode(), frequency_hz)
        if not handle:
            raise SimAVRError(self._lib.fd_sim_last_error().decode())
        self._h = handle
        if boot is not None and self._lib.fd_sim_load_bootloader(handle, str(boot).encode()) != 0:
            error = self._lib.fd_sim_last_error().decode()
            self.close()
            raise SimAVRError(error)
        self.frequency_hz = frequency_hz
        self.elf = path
        self.bootloader = boot
        self._prof: ctypes.Array[ctypes.c_uint64] | None = None

    # ---- life cycle ----
    def close(self) -> None:
        """Free the simulator (also done when garbage-collected)."""
        if self._h is not None:
            self._lib.fd_sim_destroy(self._h)
            self._h = None

    def __enter__(self) -> SimAVR:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __del__(self) -> None:
        self.close()

    @property
    def _handle(self) -> int:
        if self._h is None:
            raise SimAVRError("simulator closed")
        return self._h

    # ---- time ----
    def run(self, cycles: int) -> CpuState:
        """Run at least ``cycles`` CPU cycles (stops early if the CPU is done or crashed)."""
        return CpuState(self._lib.fd_sim_run(self._handle, cycles))

    def run_ms(self, ms: float) -> CpuState:
        """Run ``ms`` milliseconds of simulated time."""
        return self.run(round(ms * self.frequency_hz / 1000))

    @property
    def cycle(self) -> int:
        """Current CPU cycle."""
        return int(self._lib.fd_sim_cycle(self._handle))

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return self.cycle / self.frequency_hz

    @property
    def state(self) -> CpuState:
        """CPU state (running, sleeping, crashed, done...)."""
        return CpuState(self._lib.fd_sim_state(self._handle))

    def reset(self) -> None:
        """Reset the MCU as its reset pin would; EEPROM is kept."""
        self._lib.fd_sim_reset(self._handle)

    @property
    def reset_count(self) -> int:
        """Resets since creation (watchdog resets included)."""
        return int(self._lib.fd_sim_reset_count(self._handle))

    @property
    def pc(self) -> int:
        """Program counter [byte address]."""
        return int(self._lib.fd_sim_pc(self._handle))

    def jump(self, byte_addr: int) -> None:
        """Set the program counter (e.g. to ``_exit`` to simulate a hung loop)."""
        self._lib.fd_sim_set_pc(self._handle, byte_addr)

    # ---- UART ----
    def uart_write(self, data: bytes) -> None:
        """Queue bytes for the MCU's UART (delivered at the UART's pace, respecting XON/XOFF)."""
        buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        self._lib.fd_sim_uart_write(self._handle, buf, len(data))

    @property
    def uart_input_pending(self) -> int:
        """Queued bytes the MCU has not taken yet."""
        return int(self._lib.fd_sim_uart_input_pending(self._handle))

    def uart_read(self) -> bytes:
        """All bytes the MCU transmitted since the last read."""
        n = int(self._lib.fd_sim_uart_output_available(self._handle))
        if n == 0:
            return b""
        buf = (ctypes.c_uint8 * n)()
        got = int(self._lib.fd_sim_uart_read(self._handle, buf, n))
        return bytes(buf[:got])

    @property
    def uart_tx_total(self) -> int:
        """Bytes the MCU transmitted since creation."""
        return int(self._lib.fd_sim_uart_tx_total(self._handle))

    # ---- pins and registers ----
    def pin_set(self, pin: str, level: bool | int) -> None:
        """Drive input pin ``pin`` (AVR name, e.g. ``"D2"``) to ``level`` from outside."""
        port, bit = _pin(pin)
        if self._lib.fd_sim_pin_set(self._handle, port, bit, int(bool(level))) != 0:
            raise SimAVRError(f"cannot drive {pin}")

    def pin_get(self, pin: str) -> int:
        """Last level (0/1) on ``pin``, driven by the MCU or from outside."""
        port, bit = _pin(pin)
        v = int(self._lib.fd_sim_pin_get(self._handle, port, bit))
        if v < 0:
            raise SimAVRError(f"bad pin {pin}")
        return v

    def read(self, reg: str | int) -> int:
        """Data-space byte: a register name from :data:`REG` or an address."""
        addr = REG[reg] if isinstance(reg, str) else reg
        return int(self._lib.fd_sim_read_mem(self._handle, addr))

    def write(self, reg: str | int, value: int) -> None:
        """Write a data-space byte (registers go through simavr's I/O handlers)."""
        addr = REG[reg] if isinstance(reg, str) else reg
        self._lib.fd_sim_write_mem(self._handle, addr, value & 0xFF)

    # ---- cycle profile ----
    def profile_start(self, gate_reg: str | int, gate_mask: int, words: int = 16384) -> None:
        """Count the cycles of every instruction executed while ``gate_reg & gate_mask`` is
        set, per flash word (``profile()`` reads them). Restarting clears the counts."""
        addr = REG[gate_reg] if isinstance(gate_reg, str) else gate_reg
        self._prof = (ctypes.c_uint64 * words)()
        if self._lib.fd_sim_profile(self._handle, self._prof, words, addr, gate_mask) != 0:
            self._prof = None
            raise SimAVRError(self._lib.fd_sim_last_error().decode())

    def profile(self) -> dict[int, int]:
        """Cycles per instruction byte address since ``profile_start`` (non-zero entries)."""
        if self._prof is None:
            return {}
        return {2 * i: int(c) for i, c in enumerate(self._prof) if c}

    def profile_stop(self) -> None:
        """Stop counting (the counts stay readable until the next ``profile_start``)."""
        self._lib.fd_sim_profile(self._handle, None, 0, 0, 0)

    def watch_pin(self, pin: str) -> None:
        """Start recording ``pin``'s level changes with their cycle (one pin at a time)."""
        port, bit = _pin(pin)
        if self._lib.fd_sim_watch_pin(self._handle, port, bit) != 0:
            raise SimAVRError(f"cannot watch {pin}")

    def edges(self) -> list[tuple[int, int]]:
        """Recorded (cycle, level) edges of the watched pin since the last call."""
        n = int(self._lib.fd_sim_edges_pending(self._handle))
        if n == 0:
            return []
        cyc = (ctypes.c_uint64 * n)()
        lev = (ctypes.c_uint8 * n)()
        got = int(self._lib.fd_sim_edges(self._handle, cyc, lev, n))
        return [(int(cyc[i]), int(lev[i])) for i in range(got)]

    # ---- quadrature encoders ----
    def quad_config(self, idx: int, pin_a: str, pin_b: str) -> None:
        """Attach quadrature generator ``idx`` (0 or 1) to pins A and B (both start low)."""
        pa, ba = _pin(pin_a)
        pb, bb = _pin(pin_b)
        if self._lib.fd_sim_quad_config(self._handle, idx, pa, ba, pb, bb) != 0:
            raise SimAVRError(f"bad quadrature generator {idx} or pins {pin_a}/{pin_b}")

    def quad_rate(self, idx: int, edges_per_s: float) -> None:
        """Edge rate of generator ``idx`` [edges/s]; positive: A leads B; 0 stops."""
        if self._lib.fd_sim_quad_rate(self._handle, idx, float(edges_per_s)) != 0:
            raise SimAVRError(f"quadrature generator {idx} not configured")

    def quad_edges(self, idx: int) -> int:
        """Net edges emitted by generator ``idx`` (forward positive)."""
        return int(self._lib.fd_sim_quad_edges(self._handle, idx))

    def quad_set_phase(self, idx: int, phase: int) -> None:
        """Put generator ``idx`` at quadrature phase 0..3 ((A, B) = 00, 10, 11, 01), driving
        both pins (its edge count unchanged). Use phase 2 (both high) before the firmware has
        configured INT0/INT1: simavr polls a pin that went low in the power-on low-level mode
        every cycle while it stays low, and the whole simulation runs about 50 times slower."""
        if self._lib.fd_sim_quad_set_phase(self._handle, idx, phase) != 0:
            raise SimAVRError(self._lib.fd_sim_last_error().decode())

    def quad_schedule(self, idx: int, cycles: Sequence[int], steps: Sequence[int]) -> None:
        """Queue edges of generator ``idx`` at absolute CPU cycles (non-decreasing, not in the
        past), each one quadrature step forward (+1) or back (-1). Not with :meth:`quad_rate`."""
        n = len(cycles)
        if len(steps) != n:
            raise SimAVRError("quad_schedule: cycles and steps differ in length")
        c = (ctypes.c_uint64 * n)(*cycles)
        st = (ctypes.c_int8 * n)(*steps)
        if self._lib.fd_sim_quad_schedule(self._handle, idx, c, st, n) != 0:
            raise SimAVRError(self._lib.fd_sim_last_error().decode())

    def quad_scheduled(self, idx: int) -> int:
        """Scheduled edges of generator ``idx`` not applied yet."""
        return int(self._lib.fd_sim_quad_scheduled(self._handle, idx))

    def run_until_edges(self, max_cycles: int, edges: int = 1) -> CpuState:
        """Run until the watched pin has ``edges`` recorded edges pending (see :meth:`edges`)
        or ``max_cycles`` cycles have passed."""
        return CpuState(self._lib.fd_sim_run_until_edges(self._handle, max_cycles, edges))

    # ---- EEPROM ----
    @property
    def eeprom_size(self) -> int:
        """EEPROM size [bytes]."""
        return int(self._lib.fd_sim_eeprom_size(self._handle))

    def eeprom_read(self, addr: int = 0, length: int | None = None) -> bytes:
        """EEPROM bytes (all of it by default)."""
        n = self.eeprom_size - addr if length is None else length
        buf = (ctypes.c_uint8 * n)()
        if self._lib.fd_sim_eeprom_read(self._handle, addr, buf, n) != 0:
            raise SimAVRError(f"EEPROM read {addr}+{n} out of range")
        return bytes(buf)

    def eeprom_write(self, addr: int, data: bytes) -> None:
        """Overwrite EEPROM bytes."""
        buf = (ctypes.c_uint8 * len(data)).from_buffer_copy(data)
        if self._lib.fd_sim_eeprom_write(self._handle, addr, buf, len(data)) != 0:
            raise SimAVRError(f"EEPROM write {addr}+{len(data)} out of range")
