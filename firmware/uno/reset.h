// reset.h: why the MCU started (MCUSR, saved before main) and the watchdog.
#pragma once
#include <stdint.h>

// proto::ResetCause of this start.
uint8_t reset_cause(void);
// Raw MCUSR bits as found at start (0 when a bootloader cleared them; see reset.cpp).
uint8_t reset_mcusr_raw(void);
void watchdog_start(void);
void watchdog_kick(void);
