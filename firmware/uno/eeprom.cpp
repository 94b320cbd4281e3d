// eeprom.cpp: fd::hal_eeprom_* (firmware/core/hal_eeprom.h) on the ATmega328P's 1 KB EEPROM.
// Writes only bytes that differ (eeprom_update_byte: 3.4 ms each, busy-waiting), kick the
// watchdog per byte, and verify by reading back. The core refuses PARAM_SAVE while armed, so
// the blocking write never stalls a moving robot's control loop.
#include <avr/eeprom.h>

#include "hal_eeprom.h"
#include "reset.h"

namespace fd {

static_assert(kEepromSize == E2END + 1, "EEPROM size of the ATmega328P");

uint8_t hal_eeprom_read(uint16_t addr, uint8_t* buf, uint16_t len) {
    if (addr > kEepromSize || len > kEepromSize - addr) {
        return 0;
    }
    eeprom_read_block(buf, (const void*)addr, len);
    return 1;
}

uint8_t hal_eeprom_write(uint16_t addr, const uint8_t* buf, uint16_t len) {
    if (addr > kEepromSize || len > kEepromSize - addr) {
        return 0;
    }
    for (uint16_t i = 0; i < len; ++i) {
        watchdog_kick();
        eeprom_update_byte((uint8_t*)(addr + i), buf[i]);
    }
    for (uint16_t i = 0; i < len; ++i) {
        if (eeprom_read_byte((const uint8_t*)(addr + i)) != buf[i]) {
            return 0;
        }
    }
    return 1;
}

}  // namespace fd
