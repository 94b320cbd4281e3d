// hal_host.cpp: the host build's platform functions — an in-memory EEPROM (erased = 0xFF), shared
// by all core instances of the process, with hooks for tests to inspect and corrupt it.
#include <string.h>

#include "hal_eeprom.h"

namespace {
uint8_t g_eeprom[fd::kEepromSize];
bool g_eeprom_init = false;
bool g_eeprom_fail_writes = false;

void ensure_init() {
    if (!g_eeprom_init) {
        memset(g_eeprom, 0xFF, sizeof(g_eeprom));
        g_eeprom_init = true;
    }
}
}  // namespace

namespace fd {

uint8_t hal_eeprom_read(uint16_t addr, uint8_t* buf, uint16_t len) {
    ensure_init();
    if ((uint32_t)addr + len > kEepromSize) {
        return 0;
    }
    memcpy(buf, g_eeprom + addr, len);
    return 1;
}

uint8_t hal_eeprom_write(uint16_t addr, const uint8_t* buf, uint16_t len) {
    ensure_init();
    if ((uint32_t)addr + len > kEepromSize || g_eeprom_fail_writes) {
        return 0;
    }
    memcpy(g_eeprom + addr, buf, len);
    return 1;
}

}  // namespace fd

extern "C" {

// Test hooks (prefix fd_): whole-image access and a failing-write switch.
uint16_t fd_eeprom_size(void) { return fd::kEepromSize; }

void fd_eeprom_erase(void) {
    ensure_init();
    memset(g_eeprom, 0xFF, sizeof(g_eeprom));
}

uint8_t fd_eeprom_peek(uint16_t addr) {
    ensure_init();
    return addr < fd::kEepromSize ? g_eeprom[addr] : 0;
}

void fd_eeprom_poke(uint16_t addr, uint8_t value) {
    ensure_init();
    if (addr < fd::kEepromSize) {
        g_eeprom[addr] = value;
    }
}

void fd_eeprom_fail_writes(uint8_t on) { g_eeprom_fail_writes = on != 0; }

}  // extern "C"
