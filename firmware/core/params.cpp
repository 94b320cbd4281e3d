// params.cpp: see params.h.
#include "params.h"

#include "hal_eeprom.h"
#include "link.h"

namespace fd {

namespace {

void put_u16(uint8_t* b, uint16_t v) {
    b[0] = (uint8_t)(v & 0xFFU);
    b[1] = (uint8_t)(v >> 8);
}
uint16_t get_u16(const uint8_t* b) { return (uint16_t)(b[0] | ((uint16_t)b[1] << 8)); }
void put_i32(uint8_t* b, int32_t v) {
    const uint32_t u = (uint32_t)v;
    b[0] = (uint8_t)(u & 0xFFU);
    b[1] = (uint8_t)((u >> 8) & 0xFFU);
    b[2] = (uint8_t)((u >> 16) & 0xFFU);
    b[3] = (uint8_t)(u >> 24);
}
int32_t get_i32(const uint8_t* b) {
    return (int32_t)((uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) |
                     ((uint32_t)b[3] << 24));
}

// index < kCount (from params_index). The two bounds straight from PROGMEM: params_info's
// 14-B copy through the stack cost more than the compares.
uint8_t in_range(uint8_t index, int32_t v) {
    const params::ParamInfo* row = &params::kTable[index];
    return v >= fd_pgm_read_i32(&row->min) && v <= fd_pgm_read_i32(&row->max);
}

}  // namespace

params::ParamInfo params_info(uint8_t index) {
    params::ParamInfo r;
    if (index >= params::kCount) {
        index = 0;
    }
    const params::ParamInfo* row = &params::kTable[index];
    r.id = fd_pgm_read_u8(&row->id);
    r.type = fd_pgm_read_u8(&row->type);
    r.min = fd_pgm_read_i32(&row->min);
    r.max = fd_pgm_read_i32(&row->max);
    r.def = fd_pgm_read_i32(&row->def);
    return r;
}

const params::ParamInfo* params_row(uint8_t index) { return &params::kTable[index]; }

namespace {
// index_of (the generated switch, for compile-time use) agrees with the table's id column.
constexpr bool index_of_matches_table(uint8_t i) {
    return i >= params::kCount ||
           (params::index_of(params::kTable[i].id) == i && index_of_matches_table(i + 1));
}
static_assert(index_of_matches_table(0), "params::index_of disagrees with params::kTable");
}  // namespace

// At run time a scan of the table's id column (~30 B) instead of the switch (~210 B on the AVR).
int16_t params_index(uint8_t id) {
    for (uint8_t i = 0; i < params::kCount; ++i) {
        if (fd_pgm_read_u8(&params::kTable[i].id) == id) {
            return i;
        }
    }
    return -1;
}

void params_defaults(ParamStore* p) {
    for (uint8_t i = 0; i < params::kCount; ++i) {
        p->values[i] = fd_pgm_read_i32(&params::kTable[i].def);
    }
    p->source = (uint8_t)proto::ParamSource::kDefaults;
}

uint8_t params_set(ParamStore* p, uint8_t id, int32_t value) {
    const int16_t idx = params_index(id);
    if (idx < 0) {
        return kParamBadId;
    }
    if (!in_range((uint8_t)idx, value)) {
        return kParamOutOfRange;
    }
    if (p->values[idx] != value) {
        p->values[idx] = value;
        p->source = (uint8_t)proto::ParamSource::kModified;
    }
    return kParamOk;
}

int32_t params_get(const ParamStore* p, uint8_t id) {
    const int16_t idx = params_index(id);
    return idx < 0 ? 0 : p->values[idx];
}

uint16_t params_serialize(const ParamStore* p, uint8_t* buf, uint16_t cap) {
    if (cap < kParamsBlockMax) {
        return 0;
    }
    put_u16(buf, kParamsMagic);
    buf[2] = kParamsVersion;
    buf[3] = params::kCount;
    uint16_t n = 4;
    for (uint8_t i = 0; i < params::kCount; ++i) {
        buf[n] = fd_pgm_read_u8(&params::kTable[i].id);
        put_i32(buf + n + 1, p->values[i]);
        n = (uint16_t)(n + 5U);
    }
    put_u16(buf + n, crc16(buf, n, (uint16_t)(kParamsCrcSeed ^ kParamsVersion)));
    return (uint16_t)(n + 2U);
}

uint8_t params_deserialize(ParamStore* p, const uint8_t* buf, uint16_t len) {
    if (len < 6 || get_u16(buf) != kParamsMagic || buf[2] != kParamsVersion) {
        return 0;
    }
    const uint8_t count = buf[3];
    const uint16_t n = (uint16_t)(4U + 5U * count);
    if (count > params::kCount || (uint16_t)(n + 2U) > len) {
        return 0;
    }
    if (crc16(buf, n, (uint16_t)(kParamsCrcSeed ^ kParamsVersion)) != get_u16(buf + n)) {
        return 0;
    }
    // Validate everything before changing anything.
    for (uint8_t k = 0; k < count; ++k) {
        const uint8_t* e = buf + 4 + 5U * k;
        const int16_t idx = params_index(e[0]);
        if (idx < 0 || !in_range((uint8_t)idx, get_i32(e + 1))) {
            return 0;
        }
    }
    params_defaults(p);
    for (uint8_t k = 0; k < count; ++k) {
        const uint8_t* e = buf + 4 + 5U * k;
        p->values[params_index(e[0])] = get_i32(e + 1);
    }
    p->source = (uint8_t)proto::ParamSource::kEeprom;
    return 1;
}

uint8_t params_load(ParamStore* p) {
    uint8_t buf[kParamsBlockMax];
    if (!hal_eeprom_read(kParamsEepromAddr, buf, kParamsBlockMax)) {
        return 0;
    }
    return params_deserialize(p, buf, kParamsBlockMax);
}

uint8_t params_save(const ParamStore* p) {
    uint8_t buf[kParamsBlockMax];
    const uint16_t n = params_serialize(p, buf, kParamsBlockMax);
    // hal_eeprom_write verifies what it wrote (hal_eeprom.h: 0 on a write/verify error; the Uno
    // HAL reads every byte back, the host's is a memcpy): a second read-back here cost ~100 B.
    return n != 0 && hal_eeprom_write(kParamsEepromAddr, buf, n);
}

}  // namespace fd
