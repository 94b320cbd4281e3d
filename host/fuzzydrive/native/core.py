"""Pythonic wrappers over the native core: a whole ``Core`` and its modules for unit tests.

Units follow the C++ (see docs/control-law.md): positions mm Q10, angles binary (2^32 = a turn),
rates rad/s Q15, speeds mm/s Q10, motor commands duty/255.
"""

from __future__ import annotations

import ctypes
import math
from typing import Final

from fuzzydrive.native.library import load
from fuzzydrive.protocol.trajectory import TrajectorySpec

Q10: Final = 1024.0
B32_PER_RAD: Final = 2.0**32 / (2.0 * math.pi)

# fd::TrajKind
TRAJ_NONE: Final = 0
TRAJ_LINE: Final = 1
TRAJ_CIRCLE: Final = 2
TRAJ_EIGHT: Final = 3
TRAJ_TWIST: Final = 4


def rad_to_b32(rad: float) -> int:
    """Radians to a binary angle (uint32, 2^32 = one turn)."""
    return round(rad * B32_PER_RAD) % (1 << 32)


def pose_to_core(x_m: float, y_m: float, theta_rad: float) -> tuple[int, int, int]:
    """A pose in the core's formats: x, y [mm Q10] and heading [binary angle]."""
    return round(x_m * 1000 * Q10), round(y_m * 1000 * Q10), rad_to_b32(theta_rad)


def b32_to_rad(b32: int) -> float:
    """A binary angle (any int, taken modulo 2^32) to radians in [-pi, pi)."""
    v = b32 % (1 << 32)
    if v >= 1 << 31:
        v -= 1 << 32
    return v / B32_PER_RAD


def _buf(size: int) -> ctypes.Array[ctypes.c_uint64]:
    # 8-byte aligned storage for a C++ object of `size` bytes.
    return (ctypes.c_uint64 * ((size + 7) // 8))()


class Eeprom:
    """One EEPROM image of the host build (1 KB, erased = 0xFF), in a Python-owned buffer.

    Every `Core` has its own (a robot's EEPROM); give a new core the old one's to model a
    restart of the same robot: ``Core(reset_cause=3, eeprom=old.eeprom)``.
    """

    def __init__(self) -> None:
        self._lib = load()
        self._mem = _buf(self._lib.fd_eeprom_sizeof())
        self._lib.fd_eeprom_init(self._mem)
        self.size = int(self._lib.fd_eeprom_size())

    def select(self) -> None:
        """Make this image the one the core calls of this thread read and write."""
        self._lib.fd_eeprom_select(self._mem)

    def read(self, addr: int = 0, n: int | None = None) -> bytes:
        """``n`` bytes from ``addr`` (default: to the end)."""
        self.select()
        end = self.size if n is None else addr + n
        return bytes(self._lib.fd_eeprom_peek(i) for i in range(addr, end))

    def poke(self, addr: int, value: int) -> None:
        """Overwrite one byte (a test corrupting the stored block)."""
        self.select()
        self._lib.fd_eeprom_poke(addr, value)

    def erase(self) -> None:
        self.select()
        self._lib.fd_eeprom_erase()

    def fail_writes(self, on: bool) -> None:
        """Make every write fail (a worn-out EEPROM), or work again."""
        self.select()
        self._lib.fd_eeprom_fail_writes(1 if on else 0)


class Core:
    """One control-core instance (the firmware's ``fd::App``) in a Python-owned buffer.

    ``eeprom``: the robot's EEPROM (default: a new, erased one); the core boots from it.
    """

    def __init__(
        self, reset_cause: int = 0, simulator: bool = True, eeprom: Eeprom | None = None
    ) -> None:
        self._lib = load()
        if self._lib.fd_core_alignof() > 8:
            raise RuntimeError("fd::App needs more than 8-byte alignment")
        self.eeprom = eeprom if eeprom is not None else Eeprom()
        self._select = self._lib.fd_eeprom_select
        self._eeprom_mem = self.eeprom._mem
        self._mem = _buf(self._lib.fd_core_sizeof())
        self._select(self._eeprom_mem)
        self._ptr = self._lib.fd_core_init(self._mem, reset_cause, 1 if simulator else 0)
        names = self._lib.fd_core_state_names().decode()
        self._names = names.split(",")
        self._state_buf = (ctypes.c_int32 * len(self._names))()
        self._pl = ctypes.c_int16()
        self._pr = ctypes.c_int16()
        self._tx = (ctypes.c_uint8 * 4096)()

    # ---- the HAL entry points ----
    def step(self, enc_left: int, enc_right: int, prev_exec_us: int = 0) -> tuple[int, int]:
        """One 50 Hz tick from cumulative encoder counts; returns (pwm_left, pwm_right) [/255]."""
        self._select(self._eeprom_mem)  # what the tick does with the EEPROM is this robot's
        self._lib.fd_core_step(
            self._ptr,
            enc_left,
            enc_right,
            prev_exec_us,
            ctypes.byref(self._pl),
            ctypes.byref(self._pr),
        )
        return self._pl.value, self._pr.value

    def feed(self, data: bytes) -> None:
        """Bytes received from the host (any chunking)."""
        self._select(self._eeprom_mem)
        for off in range(0, len(data), 0xFFFF):
            chunk = data[off : off + 0xFFFF]
            arr = (ctypes.c_uint8 * len(chunk)).from_buffer_copy(chunk)
            self._lib.fd_core_feed(self._ptr, arr, len(chunk))

    def take_tx(self, max_bytes: int | None = None) -> bytes:
        """The bytes queued for transmission: all, or the first ``max_bytes`` (the rest stays
        in the TX ring, as bytes the UART has not sent yet)."""
        out = bytearray()
        while max_bytes is None or len(out) < max_bytes:
            cap = len(self._tx) if max_bytes is None else min(len(self._tx), max_bytes - len(out))
            n = self._lib.fd_core_take_tx(self._ptr, self._tx, cap)
            if n == 0:
                break
            out += bytes(self._tx[:n])
        return bytes(out)

    # ---- state and direct controls ----
    def state(self) -> dict[str, int]:
        """Internal state by name (see fd_core_state_names in core_abi.cpp)."""
        n = self._lib.fd_core_state(self._ptr, self._state_buf, len(self._names))
        return dict(zip(self._names[:n], self._state_buf[:n], strict=True))

    def pose(self) -> tuple[float, float, float]:
        """Odometry pose (x [m], y [m], theta [rad])."""
        s = self.state()
        return s["x_mm_q10"] / Q10 / 1000, s["y_mm_q10"] / Q10 / 1000, b32_to_rad(s["theta_b32"])

    def arm(self) -> bool:
        return bool(self._lib.fd_core_arm(self._ptr))

    def estop(self) -> None:
        self._lib.fd_core_estop(self._ptr)

    def set_pose(self, x_m: float, y_m: float, theta_rad: float) -> None:
        self._lib.fd_core_set_pose(self._ptr, *pose_to_core(x_m, y_m, theta_rad))

    def start_trajectory(
        self,
        kind: int,
        *,
        speed_mm_s: int,
        radius_mm: int = 0,
        length_mm: int = 0,
        direction: int = 1,
        laps: int = 0,
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> bool:
        """Start a trajectory with its origin at ``origin`` (x [m], y [m], theta [rad])."""
        return bool(
            self._lib.fd_core_start_traj(
                self._ptr,
                kind,
                *pose_to_core(*origin),
                speed_mm_s,
                radius_mm,
                length_mm,
                direction,
                laps,
            )
        )

    def start(
        self, spec: TrajectorySpec, origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> bool:
        """Start ``spec`` (SI units, as START_TRAJECTORY would) with its origin at ``origin``.

        The origin is given directly (x [m], y [m], theta [rad]); the spec's offsets and
        duration are the protocol's and not used here. `TrajectoryError` if it cannot run.
        """
        f = spec.wire_fields()
        return self.start_trajectory(
            f["kind"],
            speed_mm_s=f["speed_mm_s"],
            radius_mm=f["radius_mm"],
            length_mm=f["length_mm"],
            direction=f["direction"],
            laps=f["laps"],
            origin=origin,
        )

    def twist(self, v_mm_s: int, omega_mrad_s: int) -> None:
        self._lib.fd_core_twist(self._ptr, v_mm_s, omega_mrad_s)

    def param_set(self, pid: int, value: int) -> int:
        """0 ok, 1 unknown id, 2 out of range (nothing changed)."""
        return int(self._lib.fd_core_param_set(self._ptr, pid, value))

    def param_get(self, pid: int) -> int:
        return int(self._lib.fd_core_param_get(self._ptr, pid))

    def params_block(self) -> bytes:
        """The EEPROM image of the current parameters."""
        cap = self._lib.fd_params_block_max()
        buf = (ctypes.c_uint8 * cap)()
        n = self._lib.fd_core_params_serialize(self._ptr, buf, cap)
        return bytes(buf[:n])

    def params_load_block(self, block: bytes) -> bool:
        """Load an EEPROM image; False (nothing changed) when it is invalid."""
        arr = (ctypes.c_uint8 * max(1, len(block))).from_buffer_copy(block or b"\0")
        return bool(self._lib.fd_core_params_deserialize(self._ptr, arr, len(block)))


class Pid:
    """fd::PidState + fd::PidConfig, stepped in one loop's format (firmware/core/pid.h):
    ``loop="outer"`` (OuterPid: e, de Q15, K_p, K_d Q10, K_i T Q16, output Q10) or
    ``loop="wheel"`` (WheelPid: e Q4, K_p Q4, K_i T Q8, output Q0)."""

    LOOPS: Final = {"outer": 0, "wheel": 1}

    def __init__(
        self, *, i_max: int, out_max: int, n_milli: int = 0, rate_hz: int = 50, loop: str = "outer"
    ) -> None:
        if loop not in self.LOOPS:
            raise ValueError(f"loop must be one of {sorted(self.LOOPS)}, not {loop!r}")
        self._lib = load()
        self._loop = self.LOOPS[loop]
        self._st = _buf(self._lib.fd_pid_sizeof_state())
        self._cfg = _buf(self._lib.fd_pid_sizeof_config())
        self._lib.fd_pid_config(self._cfg, i_max, out_max, n_milli, rate_hz)
        self._lib.fd_pid_reset(self._st)

    def step(
        self,
        kp: int,
        ki: int,
        kd: int,
        e: int,
        de: int = 0,
        *,
        ff: int = 0,
        cmd_max: int = 32767,
    ) -> int:
        return int(
            self._lib.fd_pid_step(self._st, self._cfg, self._loop, kp, ki, kd, e, de, ff, cmd_max)
        )

    def preload(self, kp: int, e: int, u_target: int) -> None:
        self._lib.fd_pid_preload(self._st, self._cfg, self._loop, kp, e, u_target)

    @property
    def integral(self) -> int:
        return int(self._lib.fd_pid_integral(self._st))


class Odometry:
    """fd::OdometryState + fd::OdometryConfig."""

    def __init__(
        self,
        *,
        wheel_diam_um: int = 85000,
        counts_per_rev: int = 360,
        wheelbase_um: int = 250000,
        corr_left_ppm: int = 0,
        corr_right_ppm: int = 0,
        corr_base_ppm: int = 0,
        rate_hz: int = 50,
    ) -> None:
        self._lib = load()
        self._st = _buf(self._lib.fd_odo_sizeof_state())
        self._cfg = _buf(self._lib.fd_odo_sizeof_config())
        ok = self._lib.fd_odo_config(
            self._cfg,
            wheel_diam_um,
            counts_per_rev,
            wheelbase_um,
            corr_left_ppm,
            corr_right_ppm,
            corr_base_ppm,
            rate_hz,
        )
        if not ok:
            raise ValueError(
                "odometry configuration refused: unusable geometry or corrections, "
                f"or rate_hz={rate_hz} outside 1..255"
            )
        self._lib.fd_odo_reset(self._st)
        self._out = (ctypes.c_int32 * 7)()

    def update(self, enc_left: int, enc_right: int) -> None:
        self._lib.fd_odo_update(self._st, self._cfg, enc_left, enc_right)

    def read(self) -> dict[str, int]:
        self._lib.fd_odo_read(self._st, self._out)
        keys = ("x_mm_q10", "y_mm_q10", "theta_b32", "v_l_q3", "v_r_q3", "omega_q10", "fault")
        return dict(zip(keys, self._out, strict=True))

    def pose(self) -> tuple[float, float, float]:
        """(x [m], y [m], theta [rad])."""
        r = self.read()
        return r["x_mm_q10"] / Q10 / 1000, r["y_mm_q10"] / Q10 / 1000, b32_to_rad(r["theta_b32"])


class Trajectory:
    """fd::TrajState."""

    KEYS: Final = ("x_mm_q10", "y_mm_q10", "theta_b32", "v_mm_s_q10", "omega_q15", "has_pose")

    def __init__(
        self, *, timeout_ms: int = 500, accel_mm_s2: int = 1000, ang_accel_mrad_s2: int = 20000
    ) -> None:
        self._lib = load()
        self._st = _buf(self._lib.fd_traj_sizeof())
        self._lib.fd_traj_init(self._st, timeout_ms, accel_mm_s2, ang_accel_mrad_s2)
        self._out = (ctypes.c_int32 * 8)()

    def start(
        self,
        kind: int,
        *,
        speed_mm_s: int,
        radius_mm: int = 0,
        length_mm: int = 0,
        direction: int = 1,
        laps: int = 0,
        origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> bool:
        return bool(
            self._lib.fd_traj_start(
                self._st,
                kind,
                *pose_to_core(*origin),
                speed_mm_s,
                radius_mm,
                length_mm,
                direction,
                laps,
            )
        )

    def twist(self, v_mm_s: int, omega_mrad_s: int) -> None:
        self._lib.fd_traj_twist(self._st, v_mm_s, omega_mrad_s)

    def step(self) -> dict[str, int]:
        """The reference for this tick (then time advances by one tick)."""
        self._lib.fd_traj_step(self._st, self._out)
        d = dict(zip(self.KEYS, self._out[:6], strict=True))
        d["done"] = self._out[6]
        d["timed_out"] = self._out[7]
        return d


def tracking_errors(
    pose: tuple[int, int, int], ref: tuple[int, int, int], alpha_mm_per_rad: int
) -> dict[str, int]:
    """fd::tracking_errors for poses (x_mm_q10, y_mm_q10, theta_b32)."""
    out = (ctypes.c_int32 * 5)()
    load().fd_tracking_errors(
        pose[0],
        pose[1],
        pose[2] % (1 << 32),
        ref[0],
        ref[1],
        ref[2] % (1 << 32),
        alpha_mm_per_rad,
        out,
    )
    keys = ("ex_mm_q4", "ey_mm_q4", "eth_b16", "eth_rad_q15", "e_comp_mm_q4")
    return dict(zip(keys, out, strict=True))
