// hal_eeprom.h: EEPROM access, implemented once per platform (firmware/host/hal_host.cpp for the
// host build, the Uno HAL for the robot). Klipper style: free functions chosen at link time.
#pragma once
#include <stdint.h>

namespace fd {

constexpr uint16_t kEepromSize = 1024;  // ATmega328P

// Return 1 on success, 0 on failure (out of range, write/verify error). hal_eeprom_write
// returns 1 only when the bytes read back equal buf (the Uno HAL reads every byte back; the
// host's array cannot differ): params_save relies on it and does not verify again.
uint8_t hal_eeprom_read(uint16_t addr, uint8_t* buf, uint16_t len);
uint8_t hal_eeprom_write(uint16_t addr, const uint8_t* buf, uint16_t len);

}  // namespace fd
