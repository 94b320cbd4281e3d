"""The firmware's control core built for the host (``fuzzydrive._fdcore``), loaded with ctypes.

`load` gives the library (`fuzzydrive.native.library`); `Core` wraps one core instance for tests
and the simulator (`fuzzydrive.native.core`).
"""

from fuzzydrive.native.core import Core, Eeprom
from fuzzydrive.native.library import (
    NativeLibraryError,
    StaleLibraryError,
    firmware_dir,
    load,
)

__all__ = ["Core", "Eeprom", "NativeLibraryError", "StaleLibraryError", "firmware_dir", "load"]
