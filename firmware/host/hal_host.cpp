// hal_host.cpp: the host build's platform functions — in-memory EEPROMs (erased = 0xFF), one per
// core: the caller owns each image (fd_eeprom_sizeof bytes, fd_eeprom_init) and selects the one
// the next core calls of its thread read and write (fd_eeprom_select; NULL: the process-wide
// image, for the module tests). Hooks let tests inspect and corrupt the selected image.
#include <new>
#include <string.h>

#include "hal_eeprom.h"

namespace {

struct Eeprom {
    uint8_t bytes[fd::kEepromSize];
    bool fail_writes;
};

Eeprom g_process;  // the image used while none is selected
bool g_process_init = false;
// Per thread: two threads may each run their own core at the same time.
thread_local Eeprom* t_selected = nullptr;

void erase(Eeprom* e) {
    memset(e->bytes, 0xFF, sizeof(e->bytes));
    e->fail_writes = false;
}

Eeprom* current() {
    if (t_selected != nullptr) {
        return t_selected;
    }
    if (!g_process_init) {
        erase(&g_process);
        g_process_init = true;
    }
    return &g_process;
}

}  // namespace

namespace fd {

uint8_t hal_eeprom_read(uint16_t addr, uint8_t* buf, uint16_t len) {
    const Eeprom* e = current();
    if ((uint32_t)addr + len > kEepromSize) {
        return 0;
    }
    memcpy(buf, e->bytes + addr, len);
    return 1;
}

uint8_t hal_eeprom_write(uint16_t addr, const uint8_t* buf, uint16_t len) {
    Eeprom* e = current();
    if ((uint32_t)addr + len > kEepromSize || e->fail_writes) {
        return 0;
    }
    memcpy(e->bytes + addr, buf, len);
    return 1;
}

}  // namespace fd

extern "C" {

// An EEPROM image in a caller-provided buffer (fd_eeprom_sizeof() bytes, 8-byte aligned).
uint32_t fd_eeprom_sizeof(void) { return (uint32_t)sizeof(Eeprom); }

void fd_eeprom_init(void* buf) { erase(new (buf) Eeprom()); }

// The image this thread's core calls use from now on (NULL: the process-wide one).
void fd_eeprom_select(void* buf) { t_selected = static_cast<Eeprom*>(buf); }

// Test hooks (prefix fd_) on the selected image: whole-image access and a failing-write switch.
uint16_t fd_eeprom_size(void) { return fd::kEepromSize; }

void fd_eeprom_erase(void) { erase(current()); }

uint8_t fd_eeprom_peek(uint16_t addr) {
    return addr < fd::kEepromSize ? current()->bytes[addr] : 0;
}

void fd_eeprom_poke(uint16_t addr, uint8_t value) {
    if (addr < fd::kEepromSize) {
        current()->bytes[addr] = value;
    }
}

void fd_eeprom_fail_writes(uint8_t on) { current()->fail_writes = on != 0; }

}  // extern "C"
