// fd_pgm.h (AVR): program-memory shim — tables in flash, read with pgm_read_* (avr-libc).
// The only place the portable core's tables meet <avr/pgmspace.h>; the core includes "fd_pgm.h".
#pragma once
#include <stdint.h>
#include <avr/pgmspace.h>

#ifdef FD_PROGMEM
#error "fd_pgm.h must be included before generated/protocol.h (which defaults FD_PROGMEM to nothing)"
#endif
#define FD_PROGMEM PROGMEM

static inline int16_t fd_pgm_read_i16(const int16_t* p) { return (int16_t)pgm_read_word(p); }
static inline int8_t fd_pgm_read_i8(const int8_t* p) { return (int8_t)pgm_read_byte(p); }
static inline uint16_t fd_pgm_read_u16(const uint16_t* p) { return (uint16_t)pgm_read_word(p); }
static inline uint8_t fd_pgm_read_u8(const uint8_t* p) { return (uint8_t)pgm_read_byte(p); }
static inline int32_t fd_pgm_read_i32(const int32_t* p) { return (int32_t)pgm_read_dword(p); }
static inline uint32_t fd_pgm_read_u32(const uint32_t* p) { return (uint32_t)pgm_read_dword(p); }
