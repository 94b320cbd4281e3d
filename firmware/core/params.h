// params.h: every tunable in one table (id, type, unit, range, default: the generated
// fd::params::kTable in protocol.h, from host/fuzzydrive/protocol/messages.toml) and the
// versioned, CRC-protected EEPROM block.
//
// Block layout (little-endian), at kParamsEepromAddr:
//   magic u16 'F''D' (0x4446) | version u8 | count u8 | count x { id u8, value i32 } | crc16 u16
// crc16 = CRC-16/CCITT (link.h) over everything before it, seeded with kParamsCrcSeed ^ version.
// A block is valid when magic, version and CRC match and every stored id is known and in range;
// unknown ids are an error too (a block from another firmware). Ids missing from a valid block
// keep their defaults. Loading never changes anything unless the whole block is valid.
#pragma once
#include <stdint.h>

#include "fd_pgm.h"  // before protocol.h: FD_PROGMEM is PROGMEM on the AVR
#include "../generated/protocol.h"

namespace fd {

constexpr uint16_t kParamsMagic = 0x4446;
constexpr uint8_t kParamsVersion = 1;
constexpr uint16_t kParamsCrcSeed = 0x5AA5;
constexpr uint16_t kParamsEepromAddr = 0;
constexpr uint16_t kParamsBlockMax = 4 + 5 * params::kCount + 2;

enum ParamResult : uint8_t {
    kParamOk = 0,
    kParamBadId = 1,
    kParamOutOfRange = 2,
};

struct ParamStore {
    int32_t values[params::kCount];  // by table index
    uint8_t source;                  // proto::ParamSource
};

// Table row by index (reads PROGMEM on the AVR).
params::ParamInfo params_info(uint8_t index);
// The row itself (index < kCount), a PROGMEM address on the AVR: read it with fd_pgm_read_*.
// params::kTable has internal linkage (protocol.h), so taking its address in another file
// would link a second 434-B copy of it.
const params::ParamInfo* params_row(uint8_t index);
int16_t params_index(uint8_t id);

void params_defaults(ParamStore* p);
// Set a value: refused (nothing changed) when the id is unknown or the value out of range.
uint8_t params_set(ParamStore* p, uint8_t id, int32_t value);
// Value by id; the default when unknown (use params_index to check).
int32_t params_get(const ParamStore* p, uint8_t id);
static inline int32_t params_get(const ParamStore* p, params::ParamId id) {
    return params_get(p, (uint8_t)id);
}

uint16_t params_serialize(const ParamStore* p, uint8_t* buf, uint16_t cap);
// 1 when the block is valid (then *p holds it, source = eeprom); 0 leaves *p unchanged.
uint8_t params_deserialize(ParamStore* p, const uint8_t* buf, uint16_t len);

// EEPROM through hal_eeprom.h. load: 1 valid, 0 invalid (*p unchanged). save: 1 written+verified.
uint8_t params_load(ParamStore* p);
uint8_t params_save(const ParamStore* p);

}  // namespace fd
