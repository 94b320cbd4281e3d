"""Finding and loading the host-built core library (``fuzzydrive._fdcore``) with ctypes.

``load()`` finds the library built by the package's install step, declares the C prototypes and
refuses a library built from other sources than those on disk (``StaleLibraryError``).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
from functools import lru_cache
from pathlib import Path

from fuzzydrive.native.srchash import source_hash

__all__ = [
    "NativeLibraryError",
    "StaleLibraryError",
    "firmware_dir",
    "load",
]

_REBUILD_HINT = "run `make setup` (or `.venv/bin/pip install -e .`) to rebuild it"


class NativeLibraryError(RuntimeError):
    """The native core library is missing or unusable."""


class StaleLibraryError(NativeLibraryError):
    """The native core library was built from other C++ sources than those on disk."""


def firmware_dir() -> Path | None:
    """The source tree's ``firmware/`` folder, when running from a checkout (editable install)."""
    candidate = Path(__file__).resolve().parents[3] / "firmware"
    return candidate if (candidate / "core").is_dir() else None


def _library_path() -> Path:
    spec = importlib.util.find_spec("fuzzydrive._fdcore")
    if spec is not None and spec.origin and Path(spec.origin).is_file():
        return Path(spec.origin)
    pkg = Path(__file__).resolve().parents[1]
    found = sorted(pkg.glob("_fdcore*.so")) + sorted(pkg.glob("_fdcore*.pyd"))
    if found:
        return found[0]
    raise NativeLibraryError(f"native core library fuzzydrive._fdcore not found: {_REBUILD_HINT}")


_c_i8, _c_u8, _c_i16, _c_u16 = ctypes.c_int8, ctypes.c_uint8, ctypes.c_int16, ctypes.c_uint16
_c_i32, _c_u32, _vp = ctypes.c_int32, ctypes.c_uint32, ctypes.c_void_p
_pi32 = ctypes.POINTER(ctypes.c_int32)
_pi16 = ctypes.POINTER(ctypes.c_int16)
_pu8 = ctypes.POINTER(ctypes.c_uint8)

#: name -> (restype, argtypes) of the core's C ABI (firmware/host/core_abi.cpp, hal_host.cpp).
PROTOTYPES: dict[str, tuple[object, list[object]]] = {
    "fd_abi_version": (_c_u32, []),
    "fd_source_hash": (ctypes.c_char_p, []),
    "fd_core_sizeof": (_c_u32, []),
    "fd_core_alignof": (_c_u32, []),
    "fd_core_init": (_vp, [_vp, _c_u8, _c_u8]),
    "fd_core_feed": (None, [_vp, _pu8, _c_u16]),
    "fd_core_step": (None, [_vp, _c_i32, _c_i32, _c_u16, _pi16, _pi16]),
    "fd_core_take_tx": (_c_u16, [_vp, _pu8, _c_u16]),
    "fd_core_state_names": (ctypes.c_char_p, []),
    "fd_core_state": (_c_u16, [_vp, _pi32, _c_u16]),
    "fd_core_arm": (_c_u8, [_vp]),
    "fd_core_estop": (None, [_vp]),
    "fd_core_set_pose": (None, [_vp, _c_i32, _c_i32, _c_u32]),
    "fd_core_start_traj": (
        _c_u8,
        [_vp, _c_u8, _c_i32, _c_i32, _c_u32, _c_i32, _c_i32, _c_i32, _c_i8, _c_u16],
    ),
    "fd_core_twist": (None, [_vp, _c_i32, _c_i32]),
    "fd_bench_steps": (None, [_vp, _c_u32, ctypes.POINTER(ctypes.c_uint32)]),
    "fd_core_param_set": (_c_u8, [_vp, _c_u8, _c_i32]),
    "fd_core_param_get": (_c_i32, [_vp, _c_u8]),
    "fd_core_params_serialize": (_c_u16, [_vp, _pu8, _c_u16]),
    "fd_core_params_deserialize": (_c_u8, [_vp, _pu8, _c_u16]),
    "fd_params_block_max": (_c_u16, []),
    "fd_params_count": (_c_u8, []),
    "fd_params_info": (None, [_c_u8, _pi32]),
    "fd_sched_lookup": (_c_i32, [_c_u8, _c_i32, _c_i32]),
    "fd_sched_entry": (_c_i32, [_c_u8, _c_u8, _c_u8]),
    "fd_sched_grid": (_c_u8, [_c_u8]),
    "fd_sched_num_outputs": (_c_u8, []),
    "fd_sched_out_frac_bits": (_c_i8, [_c_u8]),
    "fd_sched_table_hash": (_c_u32, []),
    "fd_sched_eval": (None, [_c_i32, _c_i32, _pi16]),
    "fd_sched_lookup_many": (None, [_c_u8, _pi32, _pi32, _pi32, _c_u32]),
    "fd_motor_lookup": (_c_i32, [_c_i32]),
    "fd_motor_entry": (_c_i32, [_c_u8]),
    "fd_motor_grid": (_c_u8, []),
    "fd_motor_volts_q12": (_c_i32, [_c_i32]),
    "fd_motor_pos_q15": (_c_i32, [_c_i32]),
    "fd_trig_sin_q15": (_c_i32, [_c_u32]),
    "fd_trig_cos_q15": (_c_i32, [_c_u32]),
    "fd_trig_sincos_b16": (None, [_c_u16, _pi16]),
    "fd_trig_atan2_b32": (_c_u32, [_c_i32, _c_i32]),
    "fd_trig_sqrt_u32": (_c_u16, [_c_u32]),
    "fd_trig_hypot": (_c_u32, [_c_i32, _c_i32]),
    "fd_pid_sizeof_state": (_c_u32, []),
    "fd_pid_sizeof_config": (_c_u32, []),
    "fd_pid_config": (None, [_vp, _c_i16, _c_i16, _c_u32, _c_u16]),
    "fd_pid_reset": (None, [_vp]),
    "fd_pid_step": (
        _c_i16,
        [_vp, _vp, _c_u8, _c_u16, _c_u16, _c_u16, _c_i16, _c_i16, _c_i16, _c_i16],
    ),
    "fd_pid_preload": (None, [_vp, _vp, _c_u8, _c_u16, _c_i16, _c_i16]),
    "fd_pid_integral": (_c_i16, [_vp]),
    "fd_odo_sizeof_state": (_c_u32, []),
    "fd_odo_sizeof_config": (_c_u32, []),
    "fd_odo_config": (_c_u8, [_vp, _c_i32, _c_u16, _c_i32, _c_i32, _c_i32, _c_i32, _c_u16]),
    "fd_odo_reset": (None, [_vp]),
    "fd_odo_update": (None, [_vp, _vp, _c_i32, _c_i32]),
    "fd_odo_read": (None, [_vp, _pi32]),
    "fd_traj_sizeof": (_c_u32, []),
    "fd_traj_init": (None, [_vp, _c_u16, _c_i32, _c_i32]),
    "fd_traj_start": (
        _c_u8,
        [_vp, _c_u8, _c_i32, _c_i32, _c_u32, _c_i32, _c_i32, _c_i32, _c_i8, _c_u16],
    ),
    "fd_traj_twist": (None, [_vp, _c_i32, _c_i32]),
    "fd_traj_step": (None, [_vp, _pi32]),
    "fd_tracking_errors": (
        None,
        [_c_i32, _c_i32, _c_u32, _c_i32, _c_i32, _c_u32, _c_i32, _pi32],
    ),
    "fd_eeprom_sizeof": (_c_u32, []),
    "fd_eeprom_init": (None, [_vp]),
    "fd_eeprom_select": (None, [_vp]),
    "fd_eeprom_size": (_c_u16, []),
    "fd_eeprom_erase": (None, []),
    "fd_eeprom_peek": (_c_u8, [_c_u16]),
    "fd_eeprom_poke": (None, [_c_u16, _c_u8]),
    "fd_eeprom_fail_writes": (None, [_c_u8]),
}


def _declare(lib: ctypes.CDLL) -> None:
    for name, (restype, argtypes) in PROTOTYPES.items():
        try:
            fn = getattr(lib, name)
        except AttributeError as exc:
            raise StaleLibraryError(f"native core lacks {name}: {_REBUILD_HINT}") from exc
        fn.restype = restype
        fn.argtypes = argtypes


@lru_cache(maxsize=1)
def load() -> ctypes.CDLL:
    """Load ``fuzzydrive._fdcore`` (once), declare its prototypes and check it is current.

    Raises
    ------
    NativeLibraryError
        The library was not built.
    StaleLibraryError
        The library was built from other sources than those in ``firmware/`` (set
        ``FUZZYDRIVE_SKIP_STALE_CHECK=1`` to use it anyway).
    """
    path = _library_path()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as exc:
        raise NativeLibraryError(f"cannot load {path}: {exc}; {_REBUILD_HINT}") from exc
    _declare(lib)
    fw = firmware_dir()
    if fw is not None and not os.environ.get("FUZZYDRIVE_SKIP_STALE_CHECK"):
        built = lib.fd_source_hash().decode()
        current = source_hash(fw)
        if built != current:
            raise StaleLibraryError(
                f"native core {path.name} was built from other sources (built {built}, "
                f"on disk {current}): {_REBUILD_HINT}"
            )
    return lib
