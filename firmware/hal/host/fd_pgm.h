// fd_pgm.h (host): program-memory shim for host builds — tables live in ordinary const memory.
#pragma once
#include <stdint.h>

#define FD_PROGMEM

static inline int16_t fd_pgm_read_i16(const int16_t* p) { return *p; }
static inline int8_t fd_pgm_read_i8(const int8_t* p) { return *p; }
static inline uint16_t fd_pgm_read_u16(const uint16_t* p) { return *p; }
static inline uint8_t fd_pgm_read_u8(const uint8_t* p) { return *p; }
static inline int32_t fd_pgm_read_i32(const int32_t* p) { return *p; }
static inline uint32_t fd_pgm_read_u32(const uint32_t* p) { return *p; }
